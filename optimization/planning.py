r"""Contact planning: where to put a cylinder so that a chosen contact set holds best.

For a cylinder of diameter D and a target contact set S (say {3, 5, 7}, or the
best of the 8 three-contact sets), find the placement c = (x, y) that
maximises the smallest contact force of S at tendon T, subject to the
finger's equilibrium. It is a `MathematicalProgram` solved by SNOPT:

    max  s   over q, c, lambda_S, s
    s.t. tau(q) + sum_{j in S} lambda_j dphi_j/dq (q, c) = 0       (equilibrium, every joint free)
         phi_j(q, c) = 0,  lambda_j >= s              for j in S   (touching and pressed)
         phi_k(q, c) >= 0                              for k not in S
         delta <= s_j(q, c) <= l_j - delta             for j in S   (inside the link)
         q_lo <= q <= q_hi                                          (joint limits)
         the cylinder clear of the palm, c in the search box.

s_j is the contact's position along link j from its joint and delta
`drake_hand.physics.geometry.contact.JOINT_ZONE_m`: a contact closer to a joint touches
both links there, so a planned contact keeps that distance inside its link (the
fingertip end of the last link is no joint: s_n <= l_n). The verification below
counts a contact at a joint on both links (`drake_hand.physics.geometry.contact.forces_by_link`),
so a placement whose contact slides into a joint zone does not pass for the target.

The gaps phi are those of `drake_hand.physics.geometry.objects`; the constraints' gradients are exact:
SNOPT evaluates them on pydrake AutoDiffXd scalars, which `face_gaps`, the chain kinematics and
`equilibrium_residual` carry through (the equilibrium's gradient needs d2phi/dq dz, which the
AutoDiff pass of the analytic dphi/dq gives).
Equilibria are not unique, so a program's answer is then *verified*: the
closing finger (`drake_hand.physics.statics.equilibrium`, from the open finger) must reach S
at that placement, and the verified forces are what is reported. Starts come
from a coarse placement grid (the closing equilibria reaching S, or the ones
touching most links of S); if no verified placement reaches S, the answer is
"not achievable" with the best placement found.

The minimum tendon force that keeps S pressed at the chosen placement is
found by bisection on T with the closing solver.

Other shapes (``object_text``, the CLI's ``--object``: a sphere, a box, a capsule or a
cylinder along z, a convex mesh; its frame's axes along the finger base's, its centre in the
finger plane, the search box that of its extent along y): every closing is the contact
solver's on that shape (frictionless or Coulomb). Where the shape's section touches the
finger's links as a circle does (a sphere, and a cylinder or a capsule along z, centred in
the plane: the closest point of each link lies in the plane), the program above runs on that
circle and its answer is verified on the shape. A box or a mesh has no such section: the
seeds' best placements are refined by Nelder-Mead on the verified margin itself (at most
`SEARCH_CLOSINGS` closings per start; the margin is piecewise smooth, so no gradient),

    minimise  -min_{j in S} f_j(c)             when the closing reaches S,
              |S xor L(c)| - min_{j in S & L(c)} f_j(c) / (1 N)   otherwise (L(c) the links reached),

so a search that starts off the target is drawn toward placements that reach more of S.

Friction: with ``friction="cone"`` and mu (eta) every closing above (the seeds,
the verification and the bisection) is the quasi-static Coulomb closing
(`drake_hand.physics.quasistatic.finger`), so a plan is verified on the finger with
friction; the program itself stays frictionless (its answer is only a
candidate). ``friction="fixed"`` with mu > 0 is the article's fixed ratio.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.solvers import MathematicalProgram, SnoptSolver, SolverOptions
from scipy.optimize import minimize

from drake_hand.errors import DrakeHandError, InputError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.contact import JOINT_ZONE_m
from drake_hand.physics.geometry.objects import Cylinder, MAX_DIAMETER_m, face_gaps, palm_clearance_m
from drake_hand.physics.model.finger import Finger, check_tendon_N
from drake_hand.physics.quasistatic.finger import QuasistaticSolver
from drake_hand.physics.statics.closed_form import one_contact_per_phalanx, validate_contacts
from drake_hand.physics.statics.equilibrium import equilibrium_residual, solve_equilibrium
from drake_hand.studies.executor import worker_cache
from drake_hand.studies.friction import coulomb_parameters
from drake_hand.studies.placement import half_height_m, placed_object, placement_box, placement_shape
from drake_hand.studies.progress import track

# The planning NLP bounds its margin variable (N) so that SNOPT never wanders off to infinity.
MARGIN_BOUND_N = 100.0
# Closings of one Nelder-Mead refinement (a box or a mesh), and its first simplex's size (m).
SEARCH_CLOSINGS = 40
SEARCH_STEP_m = 0.003


@dataclasses.dataclass(frozen=True)
class Placement:
    center_m: tuple[float, float]
    contacts: tuple[int, ...]
    forces_N: tuple[float, ...]

    @property
    def margin_N(self) -> float:
        return min(self.forces_N) if self.forces_N else 0.0

    def presses(self, goal) -> bool:
        """The closing touches exactly ``goal``, each link pressed (a link touched only at a joint by its
        neighbour's contact carries 0 N: it does not press)."""
        return self.contacts == tuple(goal) and self.margin_N > 0


@dataclasses.dataclass(frozen=True)
class PlanResult:
    """The plan: the best verified placement for the target set (or the best found)."""

    diameter_m: float
    tendon_N: float
    target: tuple[int, ...]
    achievable: bool
    placement: Placement | None
    best_found: Placement | None
    min_tendon_N: float | None
    equilibrium_solves: int
    programs: int
    wall_time_s: float
    message: str
    friction: dict | None = None
    object_text: str | None = None

    def placed(self, center_m):
        """The planned object at ``center_m`` (the planar cylinder, or the ``object_text``'s shape)."""
        return placed_object(self.diameter_m, self.object_text, center_m)

    @property
    def object_label(self) -> str:
        return f"D = {1e3 * self.diameter_m:.0f} mm cylinder" if self.object_text is None else self.object_text

    def as_dict(self) -> dict:
        def placement(p):
            return None if p is None else {"center_m": list(p.center_m), "contacts": list(p.contacts),
                                           "forces_N": list(p.forces_N), "margin_N": p.margin_N}
        return {"diameter_m": self.diameter_m, "tendon_N": self.tendon_N, "target": list(self.target),
                "achievable": self.achievable, "placement": placement(self.placement),
                "best_found": placement(self.best_found), "min_tendon_N": self.min_tendon_N,
                "equilibrium_solves": self.equilibrium_solves, "programs": self.programs,
                "wall_time_s": self.wall_time_s, "message": self.message} | (
                    {} if self.friction is None else {"friction": self.friction}) | (
                    {} if self.object_text is None else {"object": {
                        "text": self.object_text, "shape": placement_shape(self.object_text).as_dict()}})


def _closing(finger: Finger, diameter: float, center, tendon: float, friction: str = "fixed", mu: float = 0.0,
             eta_m: float = 0.0, object_text: str | None = None) -> Placement | None:
    """The closing from the open finger at ``center`` (Coulomb with ``friction="cone"``; the contact solver
    on an ``object_text`` shape, frictionless without); None if it fails."""
    placed = placed_object(diameter, object_text, center)
    try:
        coulomb = coulomb_parameters(friction, mu, eta_m)
        if coulomb is None and object_text is not None:
            coulomb = coulomb_parameters("cone", 0.0)   # the contact solver's rest state is the equilibrium
        if coulomb is None:
            result = solve_equilibrium(finger, [placed], tendon, mu=mu)
        else:
            # One solver per process and (model, object, parameters), moved from placement to placement.
            solver = worker_cache(("planning closing", finger.model, float(diameter), object_text, coulomb),
                                  lambda: QuasistaticSolver([placed], coulomb, model=finger.model))
            solver.move_objects([placed])
            result = solver.close(tendon)
    except DrakeHandError:
        return None
    forces = result.forces_by_link()
    return Placement((float(center[0]), float(center[1])), tuple(forces), tuple(forces.values()))


def _program(finger: Finger, diameter: float, target: tuple[int, ...], tendon: float, box, start_q, start_c,
             start_forces):
    n, m = finger.num_links, len(target)
    others = [k for k in range(1, n + 1) if k not in target]
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(n + 2 + m + 1, "z")
    q, c, lam, s = z[:n], z[n:n + 2], z[n + 2:n + 2 + m], z[-1]

    def unpack(values):
        return values[:n], values[n:n + 2], values[n + 2:n + 2 + m]

    def gaps(values):
        q_v, c_v, _ = unpack(values)
        return face_gaps(finger, q_v, [Cylinder(diameter, (c_v[0], c_v[1]))])

    def equilibrium(values):
        q_v, _, lam_v = unpack(values)
        forces = np.zeros(n, dtype=values.dtype)  # one pair per link (one cylinder); only the target links press
        forces[np.asarray(target) - 1] = lam_v
        return equilibrium_residual(finger, q_v, tendon, gaps(values), forces)

    def touching(values):
        return gaps(values).gap_m[np.asarray(target) - 1]

    def clear(values):
        return gaps(values).gap_m[np.asarray(others) - 1]

    def along(values):
        return gaps(values).along_m[np.asarray(target) - 1]

    lengths = finger.link_lengths_m[np.asarray(target) - 1]
    inner_lower = np.full(m, JOINT_ZONE_m)
    inner_upper = np.where(np.asarray(target) == n, lengths, lengths - JOINT_ZONE_m)

    prog.AddConstraint(equilibrium, np.zeros(n), np.zeros(n), z[:n + 2 + m])
    prog.AddConstraint(touching, np.zeros(m), np.zeros(m), z[:n + 2 + m])
    if others:
        prog.AddConstraint(clear, np.zeros(len(others)), np.full(len(others), np.inf),
                           z[:n + 2 + m])
    prog.AddConstraint(along, inner_lower, inner_upper, z[:n + 2 + m])
    if finger.palm_box_m is not None:
        def palm_clearance(values):
            return np.array([palm_clearance_m(finger, values[:2], 0.5 * diameter)])

        prog.AddConstraint(palm_clearance, [0.0], [np.inf], c)
    for j in range(m):
        prog.AddLinearConstraint(lam[j] - s >= 0)
    prog.AddBoundingBoxConstraint([box[0][0], box[1][0]], [box[0][1], box[1][1]], c)
    # The joint limits, inside a loose [-0.5, 2.5] rad box for joints without any.
    prog.AddBoundingBoxConstraint(np.maximum(-0.5, finger.lower_limits_rad), np.minimum(2.5, finger.upper_limits_rad),
                                  q)
    prog.AddBoundingBoxConstraint(-MARGIN_BOUND_N, MARGIN_BOUND_N, s)
    prog.AddLinearCost(-s)
    start_q = np.clip(start_q, finger.lower_limits_rad, finger.upper_limits_rad)
    guess = np.concatenate([start_q, start_c, start_forces, [min(start_forces)]])
    options = SolverOptions()
    options.SetOption(SnoptSolver.id(), "Major feasibility tolerance", 1e-9)
    options.SetOption(SnoptSolver.id(), "Major optimality tolerance", 1e-6)
    options.SetOption(SnoptSolver.id(), "Major iterations limit", 300)
    result = SnoptSolver().Solve(prog, guess, options)
    if not result.is_success():
        return None
    return result.GetSolution(c)


def circle_section_diameter_m(object_text: str | None, diameter_m: float | None) -> float | None:
    """The diameter of the circle whose planar gaps are the object's (the planar cylinder; a sphere, or a
    cylinder or capsule along z, centred in the finger plane); None for a box or a mesh."""
    if object_text is None:
        return diameter_m
    shape = placement_shape(object_text)
    if isinstance(shape, (shapes.Sphere, shapes.Cylinder, shapes.Capsule)):
        return 2.0 * shape.radius_m   # a cylinder's and a capsule's axis lies along z, normal to the finger plane
    return None


def plan_placement(finger: Finger, diameter_m: float | None, target, tendon_N: float = 5.0, *, box=None,
                   seed_grid: tuple[int, int] = (9, 6), programs_per_target: int = 3,
                   find_min_tendon: bool = True, progress: bool = True, friction: str = "fixed", mu: float = 0.0,
                   eta_m: float = 0.0, object_text: str | None = None) -> PlanResult:
    """The best placement for ``target`` (a contact set, or "best": every three-contact set) of a cylinder of
    ``diameter_m``, or of the ``object_text``'s shape (``diameter_m`` None); ``progress``: a line per finished
    row of the seed grid and per target set; closings with ``friction`` (``cone``: Coulomb, mu and eta;
    ``fixed``: the fixed ratio mu, 0 frictionless)."""
    started = time.perf_counter()
    tendon_N = check_tendon_N(tendon_N)
    if coulomb_parameters(friction, mu, eta_m) is not None and finger.model is None:
        raise InputError("the Coulomb closing needs a finger loaded from its SDF (finger.model)")
    if object_text is not None:
        if diameter_m is not None:
            raise InputError("give the object's size in its text (e.g. sphere,0.05), not a diameter as well")
        if friction == "fixed" and mu:
            raise InputError("an object of another shape closes with Coulomb friction (friction='cone') or none: "
                             "the fixed ratio's equilibrium solver takes cylinders")
        diameter_m = 2.0 * half_height_m(placement_shape(object_text))   # its extent along y
        if finger.model is None:
            raise InputError("the contact solver needs a finger loaded from its SDF (finger.model)")
    friction_record = {"friction": friction, "mu": float(mu), "eta_m": float(eta_m)}
    closing = {**friction_record, "object_text": object_text}   # every closing's options
    if diameter_m is None or not np.isfinite(diameter_m) or not 0 < diameter_m <= MAX_DIAMETER_m:
        what = "cylinder diameter" if object_text is None else "the object's extent along y"
        raise InputError(f"{what} must be in (0, {MAX_DIAMETER_m}] m (60 mm is 0.06), got {diameter_m}")
    circle_m = circle_section_diameter_m(object_text, diameter_m)
    box = box or placement_box(finger, diameter_m)
    (x_lo, x_hi), (y_lo, y_hi) = box
    if not (np.all(np.isfinite([x_lo, x_hi, y_lo, y_hi])) and x_lo < x_hi and y_lo < y_hi):
        raise InputError(f"infeasible search box {box}: need finite lower < upper")
    targets = one_contact_per_phalanx(finger) if target == "best" else [validate_contacts(finger, target)]

    # Starts: the closing equilibrium on a coarse grid of the box.
    seeds, solves = [], 0
    for y in track(np.linspace(y_lo, y_hi, seed_grid[1]), total=seed_grid[1], description="plan: seed grid",
                   unit="row", enabled=progress):
        for x in np.linspace(x_lo, x_hi, seed_grid[0]):
            solves += 1
            placement = _closing(finger, diameter_m, (x, y), tendon_N, **closing)
            if placement is not None:
                seeds.append(placement)

    best_verified: Placement | None = None
    best_target: tuple[int, ...] = targets[0]
    best_any: Placement | None = None
    programs = 0
    for goal in track(targets, total=len(targets), description="plan: programs", unit="target set",
                      enabled=progress):
        reaching = sorted((p for p in seeds if p.presses(goal)), key=lambda p: -p.margin_N)
        closest = sorted(seeds, key=lambda p: (-len(set(p.contacts) & set(goal)), -p.margin_N))
        for p in reaching[:1] + closest[:1]:
            if best_any is None or _score(p, goal) > _score(best_any, best_target):
                best_any, best_target = p, goal if best_verified is None else best_target
        if reaching and (best_verified is None or reaching[0].margin_N > best_verified.margin_N):
            best_verified, best_target = reaching[0], goal
        for start in (reaching or closest)[:programs_per_target]:
            if circle_m is None:
                verified, closings = _search(finger, diameter_m, goal, tendon_N, box, start, closing)
                solves += closings
            else:
                center = _planned_center(finger, circle_m, goal, tendon_N, box, start)
                solves, programs = solves + 1, programs + 1
                if center is None:
                    continue
                solves += 1
                verified = _closing(finger, diameter_m, center, tendon_N, **closing)
            if verified is not None and verified.presses(goal) and (
                    best_verified is None or verified.margin_N > best_verified.margin_N):
                best_verified, best_target = verified, goal
    achievable = best_verified is not None
    minimum = None
    if achievable and find_min_tendon:
        minimum, extra = _min_tendon(finger, diameter_m, best_verified, tendon_N, closing)
        solves += extra
    wanted = "any three-contact set" if target == "best" else str(list(targets[0]))
    touched = str(list(best_any.contacts)) if best_any else "nothing"
    message = "" if achievable else (
        f"not achievable: no placement in the box makes the closing finger reach {wanted}; "
        f"the best found touches {touched}")
    return PlanResult(float(diameter_m), float(tendon_N), best_target, achievable, best_verified,
                      best_verified or best_any, minimum, solves, programs, time.perf_counter() - started, message,
                      friction=None if friction == "fixed" and mu == 0 else friction_record, object_text=object_text)


def _planned_center(finger: Finger, circle_m: float, goal, tendon_N: float, box, start: Placement):
    """The program's placement for ``goal`` from ``start`` (on the object's circular section), or None."""
    result = solve_equilibrium(finger, [Cylinder(circle_m, start.center_m)], tendon_N)
    forces = np.full(len(goal), 0.1)
    for contact in result.contacts:
        if contact.link in goal:
            forces[goal.index(contact.link)] = max(contact.normal_force_N, 1e-3)
    return _program(finger, circle_m, goal, tendon_N, box, result.q_rad, np.array(start.center_m), forces)


def _search(finger: Finger, diameter_m: float, goal, tendon_N: float, box, start: Placement,
            closing: dict) -> tuple[Placement | None, int]:
    """Nelder-Mead from ``start`` on the verified closing (the module's cost); the best placement reaching
    ``goal`` it met (None if none), and the closings it took."""
    (x_lo, x_hi), (y_lo, y_hi) = box
    found: list[Placement] = []

    def cost(center) -> float:
        if not (x_lo <= center[0] <= x_hi and y_lo <= center[1] <= y_hi):
            return float(len(goal) + finger.num_links)   # outside the box: worse than any placement in it
        placement = _closing(finger, diameter_m, center, tendon_N, **closing)
        if placement is None:
            return float(len(goal) + finger.num_links)
        if placement.presses(goal):
            found.append(placement)
            return -placement.margin_N
        shared = [f for link, f in zip(placement.contacts, placement.forces_N) if link in goal]
        return float(len(set(goal) ^ set(placement.contacts))) - (min(shared) if shared else 0.0)

    simplex = np.array(start.center_m) + np.array([[0.0, 0.0], [SEARCH_STEP_m, 0.0], [0.0, SEARCH_STEP_m]])
    solution = minimize(cost, np.array(start.center_m), method="Nelder-Mead",
                        options={"maxfev": SEARCH_CLOSINGS, "initial_simplex": simplex, "xatol": 1e-4,
                                 "fatol": 1e-4})
    return max(found, key=lambda p: p.margin_N, default=None), int(solution.nfev)


def _score(placement: Placement, goal) -> tuple:
    return (len(set(placement.contacts) & set(goal)), placement.margin_N)


def _min_tendon(finger: Finger, diameter: float, placement: Placement, tendon: float, closing: dict,
                tolerance: float = 0.05):
    """Smallest T (bisection) at which the closing still reaches the planned set with every force > 0."""
    low, high, solves = 0.0, tendon, 0
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        solves += 1
        reached = _closing(finger, diameter, placement.center_m, middle, **closing)
        if reached is not None and reached.presses(placement.contacts):
            high = middle
        else:
            low = middle
    return high, solves
