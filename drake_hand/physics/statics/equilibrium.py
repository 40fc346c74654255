r"""Equilibrium of the finger closing on fixed cylinders (all joints free).

Unknowns: the joint angles q (PRB joints deflect too) and the normal force
lambda_c of every (link, object) pair c. Conditions, with the gaps phi_c(q) of
`drake_hand.physics.geometry.objects` (palmar faces against cylinders):

    tau(q) + sum_c lambda_c dphi_c/dq - sum_c mu lambda_c J_Pc^T t_c = 0   (1, equilibrium)
    phi_c(q) >= 0                                                        (no penetration)
    lambda_c >= 0,  lambda_c phi_c = 0                                   (complementarity)

where tau = T r - K (q - q0) - dV_g/dq is the tendon, the springs and the
optional gravity, and the last sum is the article's fixed-ratio friction: the
finger pushes the object with mu lambda along t_c (x_j on a face).

Without friction these are exactly the KKT conditions of

    min_q  V(q) = 1/2 (q - q0)^T K (q - q0) - T r^T q + V_g(q)   s.t.  phi_c(q) >= 0,

the lambda_c being the multipliers, so that `MathematicalProgram` (SNOPT, or
IPOPT) is what we solve.

Joint limits. Every joint stays inside the model's position limits,
q_lo,i <= q_i <= q_hi,i: bounds of every program. With them the equilibrium
equations (1) gain the limits' reaction torques rho_i (friction term as in (1)),

    tau(q) + sum_c lambda_c dphi_c/dq + rho = 0,                              (2)
    rho_i >= 0 at q_i = q_lo,i,  rho_i <= 0 at q_i = q_hi,i,  rho_i = 0 inside,

the bounds' multipliers of the energy minimisation: a joint at a limit is held
there by rho_i = -(tau + sum_c lambda_c dphi_c/dq)_i, which the result reports
(`EquilibriumResult.at_limit`, `EquilibriumResult.limit_torque_Nm`). Equilibria are not unique (a
cylinder can be wrapped in several ways), so the solve follows the closing finger: from the open
finger T is ramped up in steps, and within a step every joint may move at
most delta per program (a trust box), small enough that no link point moves
more than the smallest cylinder's diameter: the finger cannot tunnel through
an object between two solves, and it stops where a quasi-static closing would.

The active set found (phi_c ~ 0, lambda_c > 0, and the joints at a limit) is
then polished by Newton's method on the square system [equilibrium rows of the
free joints; phi_C = 0] with the limited joints held at their limits (their rows
of Eq. (2) then give rho), which also carries the fixed-ratio friction (ramped
in from mu = 0); the set is adjusted until every condition holds (a negative
force or a limit torque of the wrong sign releases it, a penetration or a joint
past its limit adds it), and every condition is checked explicitly: the
residual of Eq. (2) is reported in N m.

Contacts within `drake_hand.physics.geometry.contact.JOINT_ZONE_m` of a joint are
reported at that joint with both links (`Contact.links`); their split between
the two links is the force of each link's own (link, object) pair as solved
(with both capsules' points at the joint the split is not determined by rigid
statics, and the solver's is one of many).

Friction. With ``friction="fixed"`` and mu > 0 the answer is the article's
fixed-ratio model (f_t = mu f along +x_j, its direction assumed). With Coulomb
friction (|f_t| <= mu f) the equilibrium is not determined by statics: what a
real finger reaches depends on its history (which contact stuck first, how it
slid). That closing is `drake_hand.physics.quasistatic.finger` (one convex program per
step of the tendon ramp, rolling resistance too, checked exactly by
`drake_hand.physics.statics.coulomb`), which ``drake-hand equilibrium --friction cone``
runs. Here ``friction="cone"`` still returns the frictionless equilibrium,
admissible in every cone (f_t = 0) and flagged in ``EquilibriumResult.friction``:
the mu = 0 case of that closing.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from drake_hand.errors import InputError, SolverError
from drake_hand.physics.geometry.contact import FRICTION_MODES, Contact, CONTACT_GAP_m, ContactsAtRest, touched_links
from drake_hand.physics.geometry.objects import Cylinder, FaceGaps, face_gaps, validate_cylinders
from drake_hand.physics.model.finger import Finger, check_tendon_N
from drake_hand.physics.model.kinematics import applied_torques, chain_pose, gravity_potential_and_gradient

# Newton stops at this residual (N m) of the equilibrium equations, and gives up
# (an error) when 30 iterations leave more than NEWTON_ACCEPT_Nm.
NEWTON_TOLERANCE_Nm = 1e-12
NEWTON_ACCEPT_Nm = 1e-9
MAX_PROGRAMS = 4000
# A joint of the programs' answer this close to a limit (rad) starts the polish held at it.
AT_LIMIT_rad = 1e-7


def free_closing_within_limits(finger: Finger, tendon_N: float) -> np.ndarray:
    """The contact-free closing inside the joint limits: q_i = clip(q0_i + T r_i / k_i, q_lo,i, q_hi,i).

    Without contact and gravity the energy is a sum of one-joint parabolas, so the
    bounded minimum clips each joint on its own."""
    return np.clip(finger.free_closing_angles(tendon_N), finger.lower_limits_rad, finger.upper_limits_rad)


@dataclasses.dataclass(frozen=True)
class EquilibriumResult(ContactsAtRest):
    """The equilibrium a closing finger reaches.

    Args:
        q_rad: joint angles.
        tendon_N: tendon tension.
        contacts: contacts with positive force, by link.
        residual_Nm: max |equilibrium equation| over the joints.
        max_penetration_m: max(0, -min gap) over all pairs.
        complementarity: max lambda_c * phi_c (N m).
        solver: the solver of the programs (and "+newton").
        programs: number of programs solved along the continuation.
        path: (tendon_N, q_rad) after every tendon step, from the start.
        friction: ``none``, ``fixed`` or ``cone (frictionless equilibrium)``.
        gravity: whether gravity was included.
        solve_time_s: wall time.
        limit_torque_Nm: rho_i of Eq. (2) of every joint resting on a position limit, by 1-based
            joint (= its link): >= 0 at a lower limit, <= 0 at an upper one.
    """

    q_rad: np.ndarray
    tendon_N: float
    contacts: tuple[Contact, ...]
    residual_Nm: float
    max_penetration_m: float
    complementarity: float
    solver: str
    programs: int
    path: tuple[tuple[float, np.ndarray], ...]
    friction: str
    gravity: bool
    solve_time_s: float
    limit_torque_Nm: dict[int, float] = dataclasses.field(default_factory=dict)

    @property
    def at_limit(self) -> tuple[int, ...]:
        """The joints (1-based, = their link) resting on a limit."""
        return tuple(sorted(self.limit_torque_Nm))

    def as_dict(self) -> dict:
        """The JSON of ``drake-hand equilibrium`` (without the objects, which the caller adds)."""
        return {
            **self.rest_state_dict(),
            "at_limit": list(self.at_limit),
            "limit_torque_Nm": {str(joint): torque for joint, torque in sorted(self.limit_torque_Nm.items())},
            "max_penetration_m": self.max_penetration_m,
            "complementarity_Nm": self.complementarity,
            "solver": self.solver,
            "programs": self.programs,
            "friction": self.friction,
            "gravity": self.gravity,
            "solve_time_s": self.solve_time_s,
        }

    @property
    def limit_torques_Nm(self) -> np.ndarray:
        """rho of Eq. (2) at every joint (0 off the limits)."""
        rho = np.zeros(len(self.q_rad))
        for joint, torque in self.limit_torque_Nm.items():
            rho[joint - 1] = torque
        return rho


def equilibrium_residual(finger: Finger, q: np.ndarray, tendon_N: float, gaps: FaceGaps | None,
                         forces: np.ndarray, *, mu: float = 0.0, gravity: bool = False) -> np.ndarray:
    """The equilibrium equations (N m): tau(q) + sum_c lambda_c dphi_c/dq - sum_c mu lambda_c J_Pc^T t_c.

    ``gaps`` are the pairs' gaps at q (`face_gaps`), ``forces`` their normal forces
    lambda_c; ``mu`` > 0 adds the article's fixed-ratio friction along t_c.
    """
    tau = applied_torques(finger, q, tendon_N, gravity)
    if gaps is None:
        return tau
    tau = tau + gaps.gradient.T @ forces
    if mu:
        pose = chain_pose(finger, q)
        for row, (link, _) in enumerate(gaps.pairs):
            if forces[row]:
                J_P = pose.point_jacobian(link, gaps.points_m[row])
                tau -= mu * forces[row] * (gaps.tangents[row] @ J_P)
    return tau


class EquilibriumSolver:
    """Equilibria of ``finger`` against fixed ``cylinders`` (see module docstring).

    Args:
        finger: the finger parameters.
        cylinders: the objects; validated (size, palm, open finger).
        mu: friction ratio.
        friction: ``fixed`` (the article's ratio) or ``cone``.
        gravity: include gravity in the finger plane (along -y).
        solver: ``snopt`` or ``ipopt``.
        from_open_finger: the closing starts from the straight finger, so objects
            must not overlap it; False when every solve gives its own ``q_start``
            (pins at a planned grasp), which is then checked for penetration.
    """

    def __init__(
        self,
        finger: Finger,
        cylinders: Sequence[Cylinder],
        *,
        mu: float = 0.0,
        friction: str = "fixed",
        gravity: bool = False,
        solver: str = "snopt",
        from_open_finger: bool = True,
    ) -> None:
        if friction not in FRICTION_MODES:
            raise InputError(f"unknown friction model {friction!r}: use one of {FRICTION_MODES}")
        if not math.isfinite(mu) or mu < 0:
            raise InputError(f"mu must be finite and >= 0, got {mu}")
        if np.any(finger.stiffness_Nm_per_rad <= 0):
            raise InputError("the equilibrium needs a positive spring stiffness at every joint")
        self.finger = finger
        self.cylinders = validate_cylinders(finger, cylinders, open_finger=from_open_finger)
        self.mu = float(mu)
        self.friction = friction
        self.gravity = gravity
        snopt_options = SolverOptions()
        for name, value in (("Major feasibility tolerance", 1e-10), ("Major optimality tolerance", 1e-8),
                            ("Major iterations limit", 500)):
            snopt_options.SetOption(SnoptSolver.id(), name, value)
        ipopt_options = SolverOptions()
        ipopt_options.SetOption(IpoptSolver.id(), "tol", 1e-10)
        ipopt_options.SetOption(IpoptSolver.id(), "print_level", 0)
        solvers = {"snopt": (SnoptSolver(), snopt_options), "ipopt": (IpoptSolver(), ipopt_options)}
        if solver not in solvers:
            raise InputError(f"unknown solver {solver!r}: use snopt or ipopt")
        # The chosen solver first; the other one takes over a program the first gives up on
        # (SNOPT's "cannot improve the current point" near tight tolerances, say).
        self._solvers = [solvers[solver]] + [value for key, value in solvers.items() if key != solver]
        self._solvers = [(s, o) for s, o in self._solvers if s.available()]
        if not self._solvers or self._solvers[0][0].solver_id() != solvers[solver][0].solver_id():
            raise SolverError(f"{solver} is not available in this drake build")
        self.solver_name = solver
        # Trust box: a joint step of delta moves a point on link j by at most
        # delta * sum_k |P - p_k| <= delta * sum_k (distance from O_k to the tip).
        reach = float(np.sum(np.cumsum(finger.link_lengths_m[::-1])))
        smallest = min((c.radius_m for c in self.cylinders), default=math.inf)
        self.trust_rad = min(0.3, 2.0 * smallest / reach)
        self.lower_rad, self.upper_rad = finger.lower_limits_rad, finger.upper_limits_rad

    # -- the potential and the equations ---------------------------------------------------------

    def applied_torques(self, q: np.ndarray, tendon_N: float) -> np.ndarray:
        """tau(q) = T r - K (q - q0) - dV_g/dq."""
        return applied_torques(self.finger, q, tendon_N, self.gravity)

    def residual(self, q: np.ndarray, tendon_N: float, forces: np.ndarray, gaps: FaceGaps | None = None,
                 mu: float | None = None) -> np.ndarray:
        """The equilibrium equations (N m) with normal forces ``forces`` on every pair."""
        mu = self.mu if mu is None else mu
        if self.cylinders:
            gaps = gaps or face_gaps(self.finger, q, self.cylinders)
        return equilibrium_residual(self.finger, q, tendon_N, gaps if self.cylinders else None, forces,
                                    mu=mu if self.friction == "fixed" else 0.0, gravity=self.gravity)

    # -- one program of the continuation ---------------------------------------------------------

    def _program(self, tendon_N: float, q_center: np.ndarray, trust: float):
        finger = self.finger
        n = finger.num_links
        prog = MathematicalProgram()
        q = prog.NewContinuousVariables(n, "q")
        k = finger.stiffness_Nm_per_rad
        prog.AddQuadraticCost(np.diag(k), -(k * finger.spring_reference_rad) - tendon_N * finger.pulley_radii_m,
                              q, is_convex=True)
        if self.gravity:
            def gravity_cost(x):
                if x.dtype == object:
                    value, derivative = gravity_potential_and_gradient(finger, ExtractValue(x).ravel())
                    return AutoDiffXd(value, derivative @ ExtractGradient(x))
                return gravity_potential_and_gradient(finger, x)[0]

            prog.AddCost(gravity_cost, q)
        binding = None
        if self.cylinders:
            cylinders = self.cylinders

            def gap_constraint(x):
                if x.dtype == object:
                    gaps = face_gaps(finger, ExtractValue(x).ravel(), cylinders)
                    return InitializeAutoDiff(gaps.gap_m, gaps.gradient @ ExtractGradient(x)).ravel()
                return face_gaps(finger, x, cylinders).gap_m

            rows = n * len(cylinders)
            binding = prog.AddConstraint(gap_constraint, np.zeros(rows), np.full(rows, np.inf), q)
        # The trust box inside the joint limits (q_center is inside them).
        lower, upper = np.maximum(q_center - trust, self.lower_rad), np.minimum(q_center + trust, self.upper_rad)
        if np.any(np.isfinite(lower)) or np.any(np.isfinite(upper)):
            prog.AddBoundingBoxConstraint(lower, upper, q)
        failures = []
        for solver, options in self._solvers:
            result = solver.Solve(prog, q_center, options)
            if result.is_success():
                break
            detail = f" (info {result.get_solver_details().info})" if solver.solver_id() == SnoptSolver.id() else ""
            failures.append(f"{solver.solver_id().name()} returned {result.get_solution_result().name}{detail}")
        else:
            raise SolverError(f"equilibrium program at T = {tendon_N:.4g} N: {'; '.join(failures)}")
        q_value = result.GetSolution(q)
        duals = np.maximum(result.GetDualSolution(binding), 0.0) if binding is not None else np.zeros(0)
        return q_value, duals

    # -- Newton polish of the active set ---------------------------------------------------------

    def _newton(self, q: np.ndarray, tendon_N: float, forces: np.ndarray, active: list[int], mu: float,
                held: dict[int, float] | None = None):
        """Newton on [Eq. (2) rows of the free joints; gaps of ``active``] with the joints of ``held``
        (index -> limit angle) fixed there; returns q and the forces."""
        n = self.finger.num_links
        held = held or {}
        free = [i for i in range(n) if i not in held]
        q = np.asarray(q, dtype=float).copy()
        q[list(held)] = list(held.values())
        m = len(free)

        def configuration(z):
            q_z = q.copy()
            q_z[free] = z[:m]
            return q_z

        def equations(z):
            q_z = configuration(z)
            full = np.zeros_like(forces)
            full[active] = z[m:]
            gaps = face_gaps(self.finger, q_z, self.cylinders) if self.cylinders else None
            rest = gaps.gap_m[active] if gaps is not None else np.zeros(0)
            return np.concatenate([self.residual(q_z, tendon_N, full, gaps, mu)[free], rest])

        z = np.concatenate([q[free], forces[active]])
        for _ in range(30):
            F = equations(z)
            if np.max(np.abs(F)) < NEWTON_TOLERANCE_Nm:
                break
            # Central differences of the exact equations; the residual stays exact.
            step = 1e-7 * np.maximum(1.0, np.abs(z))
            jacobian = np.empty((len(F), len(z)))
            for i in range(len(z)):
                dz = np.zeros_like(z)
                dz[i] = step[i]
                jacobian[:, i] = (equations(z + dz) - equations(z - dz)) / (2 * step[i])
            try:
                z = z - np.linalg.solve(jacobian, F)
            except np.linalg.LinAlgError:
                raise SolverError("the equilibrium's contact Jacobian is singular (a contact normal through "
                                  "a joint); move the object slightly") from None
        else:
            residual = float(np.max(np.abs(equations(z))))
            if residual > NEWTON_ACCEPT_Nm:
                raise SolverError(
                    f"the equilibrium's Newton polish did not converge (residual {residual:.2e} N m"
                    + (f" with mu = {mu:g}" if mu else "") + "): "
                    + ("the fixed-ratio friction may admit no equilibrium here; try a smaller mu"
                       if mu else "try a smaller tendon step or another placement")
                )
        full = np.zeros_like(forces)
        full[active] = z[m:]
        return configuration(z), full

    def _limit_torques(self, q: np.ndarray, tendon_N: float, forces: np.ndarray, held, mu: float) -> np.ndarray:
        """rho of Eq. (2): minus the residual on the held joints, 0 elsewhere."""
        rho = np.zeros(self.finger.num_links)
        if held:
            rows = list(held)
            rho[rows] = -self.residual(q, tendon_N, forces, mu=mu)[rows]
        return rho

    def _held_at_start(self, q: np.ndarray) -> dict[int, float]:
        held = {}
        for i in range(self.finger.num_links):
            for limit in (self.lower_rad[i], self.upper_rad[i]):
                if math.isfinite(limit) and abs(q[i] - limit) < AT_LIMIT_rad:
                    held[i] = float(limit)
        return held

    def _polish(self, q: np.ndarray, tendon_N: float, duals: np.ndarray, mu: float,
                held: dict[int, float] | None = None):
        """Newton on the active set (contacts and joints at a limit), adjusted until every condition holds.
        Returns q, the forces and the held joints (index -> limit angle)."""
        held = self._held_at_start(q) if held is None else dict(held)
        if self.cylinders:
            gaps = face_gaps(self.finger, q, self.cylinders)
            active = [i for i in range(len(duals)) if gaps.gap_m[i] < CONTACT_GAP_m and duals[i] > 0]
        else:
            active = []
        forces = duals.copy()
        for _ in range(2 * (len(duals) + self.finger.num_links) + 2):
            q_new, forces_new = self._newton(q, tendon_N, forces, active, mu, held)
            rho = self._limit_torques(q_new, tendon_N, forces_new, held, mu)
            gaps = face_gaps(self.finger, q_new, self.cylinders) if self.cylinders else None
            negative = [i for i in active if forces_new[i] < 0]
            penetrating = [] if gaps is None else \
                [i for i in range(len(duals)) if i not in active and gaps.gap_m[i] < -1e-12]
            # A limit pulls (rho on the wrong side): the joint leaves it.
            pulling = [i for i, limit in held.items()
                       if (rho[i] > 1e-12 if limit == self.upper_rad[i] else rho[i] < -1e-12)]
            beyond = [i for i in range(self.finger.num_links) if i not in held and
                      (q_new[i] > self.upper_rad[i] + 1e-12 or q_new[i] < self.lower_rad[i] - 1e-12)]
            if not negative and not penetrating and not pulling and not beyond:
                return q_new, forces_new, held
            if negative:
                active.remove(min(negative, key=lambda i: forces_new[i]))
            elif pulling:
                del held[max(pulling, key=lambda i: abs(rho[i]))]
            elif penetrating:
                active.append(min(penetrating, key=lambda i: gaps.gap_m[i]))
                q_new = q
            else:
                worst = max(beyond, key=lambda i: max(q_new[i] - self.upper_rad[i], self.lower_rad[i] - q_new[i]))
                held[worst] = float(self.upper_rad[worst] if q_new[worst] > self.upper_rad[worst]
                                    else self.lower_rad[worst])
                q_new = q
            q, forces = q_new, np.maximum(forces_new, 0.0)
        raise SolverError("the equilibrium's contact set did not settle (contacts or joint limits keep opening "
                          "and closing); try a smaller tendon step")

    # -- the continuation ------------------------------------------------------------------------

    def solve(
        self,
        tendon_N: float,
        *,
        q_start: np.ndarray | None = None,
        tendon_start_N: float = 0.0,
        tendon_steps: int = 10,
    ) -> EquilibriumResult:
        """The equilibrium reached by ramping T from ``tendon_start_N`` (at ``q_start``) to ``tendon_N``."""
        finger = self.finger
        tendon_N = check_tendon_N(tendon_N)
        if not 0 <= tendon_start_N <= tendon_N:
            raise InputError(f"the ramp must start at 0 <= T_start <= T, got {tendon_start_N} and {tendon_N}")
        if tendon_steps < 1:
            raise InputError(f"tendon_steps must be >= 1, got {tendon_steps}")
        q = np.zeros(finger.num_links) if q_start is None else np.asarray(q_start, dtype=float).copy()
        if q.shape != (finger.num_links,) or not np.all(np.isfinite(q)):
            raise InputError(f"q_start must hold {finger.num_links} finite joint angles")
        outside = [i + 1 for i in range(finger.num_links)
                   if not self.lower_rad[i] - 1e-9 <= q[i] <= self.upper_rad[i] + 1e-9]
        if outside:
            raise InputError(f"the start configuration puts joint(s) {outside} beyond the model's joint limits: "
                             "start inside them")
        q = np.clip(q, self.lower_rad, self.upper_rad)
        if self.cylinders and np.min(face_gaps(finger, q, self.cylinders).gap_m) < -1e-9:
            raise InputError("the start configuration penetrates an object: start from a configuration "
                             "where every link is outside the cylinders")
        started = time.perf_counter()
        duals = np.zeros(finger.num_links * len(self.cylinders))
        path = [(float(tendon_start_N), q.copy())]
        programs = 0
        for step in range(1, tendon_steps + 1):
            tension = tendon_start_N + (tendon_N - tendon_start_N) * step / tendon_steps
            while True:
                q_new, duals = self._program(tension, q, self.trust_rad)
                programs += 1
                if programs > MAX_PROGRAMS:
                    raise SolverError(f"the closing did not settle after {MAX_PROGRAMS} programs")
                at_box = np.any(np.abs(q_new - q) >= self.trust_rad * (1 - 1e-6))
                q = q_new
                if not at_box:
                    break  # a true local minimum inside the trust box
            path.append((float(tension), q.copy()))

        # Newton polish, with fixed-ratio friction ramped in from the frictionless answer.
        q, forces, held = self._polish(q, tendon_N, duals, 0.0)
        if self.mu and self.friction == "fixed":
            for fraction in np.linspace(0.125, 1.0, 8):
                q, forces, held = self._polish(q, tendon_N, forces, self.mu * fraction, held)
        return self._result(q, tendon_N, forces, held, programs, path, time.perf_counter() - started)

    def _result(self, q, tendon_N, forces, held, programs, path, elapsed) -> EquilibriumResult:
        friction_on = self.mu and self.friction == "fixed"
        contacts = []
        penetration = complementarity = 0.0
        if self.cylinders:
            gaps = face_gaps(self.finger, q, self.cylinders)
            penetration = max(0.0, -float(np.min(gaps.gap_m)))
            complementarity = float(np.max(np.abs(forces * gaps.gap_m)))
            for row, (link, index) in enumerate(gaps.pairs):
                if forces[row] <= 0:
                    continue
                along = float(gaps.along_m[row])
                contacts.append(Contact(
                    link=link,
                    object=index,
                    normal_force_N=float(forces[row]),
                    tangential_force_N=float(self.mu * forces[row]) if friction_on else 0.0,
                    point_m=(float(gaps.points_m[row, 0]), float(gaps.points_m[row, 1])),
                    along_link_m=along,
                    on_face=bool(0.0 < along < self.finger.link_lengths_m[link - 1]),
                    links=touched_links(self.finger, link, along),
                ))
        mu = self.mu if friction_on else 0.0
        rho = self._limit_torques(q, tendon_N, forces, held, mu)
        limit_torque = {i + 1: float(rho[i]) for i in sorted(held)}
        residual = float(np.max(np.abs(self.residual(q, tendon_N, forces) + rho)))
        friction = "none" if not self.mu else self.friction if self.friction == "fixed" \
            else "cone (frictionless equilibrium, admissible in every cone)"
        return EquilibriumResult(
            q_rad=q,
            tendon_N=float(tendon_N),
            contacts=tuple(contacts),
            residual_Nm=residual,
            max_penetration_m=penetration,
            complementarity=complementarity,
            solver=f"{self.solver_name}+newton",
            programs=programs,
            path=tuple(path),
            friction=friction,
            gravity=self.gravity,
            solve_time_s=elapsed,
            limit_torque_Nm=limit_torque,
        )


def solve_equilibrium(
    finger: Finger,
    cylinders: Sequence[Cylinder],
    tendon_N: float,
    **options,
) -> EquilibriumResult:
    """`EquilibriumSolver` in one call; ``options`` split between its constructor and `solve`."""
    solve_keys = {"q_start", "tendon_start_N", "tendon_steps"}
    solver = EquilibriumSolver(finger, cylinders, **{k: v for k, v in options.items() if k not in solve_keys})
    return solver.solve(tendon_N, **{k: v for k, v in options.items() if k in solve_keys})
