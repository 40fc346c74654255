r"""Quasi-static closing with Coulomb friction and rolling resistance (DESIGN.md §6).

With Coulomb friction statics does not decide where a closing finger stops: the
history does (which contact stuck first, how it slid). The tendon and the joint
springs act as an impedance, tau(q) = T r - K (q - q0) (- dV_g/dq with gravity,
`drake_hand.physics.kinematics.applied_torques`), and a slowly driven closing is
a sequence of quasi-static steps, each one convex program (the convex
quasi-static contact model of Pang and Tedrake, our springs as the stiffness):

    min_dq  1/2 dq^T (K + P) dq - tau(q)^T dq
    s.t.    phi_i + (J_n,i + s mu J_t,i + w eta J_w,i) dq >= 0,   s, w in {-1, +1}     (1)
            |dq_k| <= delta                                                           (2)

per (link, cylinder) pair i: phi_i its signed distance, J_n,i = dphi_i/dq = -n_i^T J_P,i
(n_i from the contact point P_i on the finger toward the object), J_t,i = t_i^T J_P,i
with t_i = -E n_i (the link axis, distal, on a palmar face) and J_w,i the link's
angular velocity about z (the cylinders are fixed). By the KKT conditions of (1)
the duals lambda_i,sw >= 0 are the contact forces on the link:

    f_n = sum lambda,   f_t = mu sum s lambda,   tau_roll = eta sum w lambda            (3)

so |f_t| <= mu f_n and |tau_roll| <= eta f_n exactly (in the plane the polyhedral
cone is the true one), and (K + P) dq = tau + sum lambda (J_n + s mu J_t + w eta J_w)^T
is the equilibrium after the step, with the contact linearised at its start.
A contact that slides by u in a step has only the cone edge opposing u loaded and,
by complementarity, lifts off by mu |u| (the relaxation); small steps keep that
small, and at rest (dq -> 0) it vanishes: the final state satisfies Coulomb's law
exactly, which `drake_hand.physics.coulomb` checks independently.

Contacts come from the SceneGraph of the finger's `MultibodyPlant`
(`QueryObject.ComputeSignedDistancePairClosestPoints` per (link, cylinder) pair)
and the plant's `CalcJacobianTranslationalVelocity` / `CalcJacobianAngularVelocity`
at the witness points, so the same program serves a 3D hand. For the planar
finger each cylinder's proximity geometry is a sphere of the cylinder's radius
centred on its axis in the finger plane: for a capsule whose axis lies in that
plane the signed distance, witness points and normal are the cylinder's exactly,
and sphere-capsule is closed form in Drake, while its capsule-cylinder distance
is iterative (GJK/EPA) and was measured 1e-5 to 3e-4 m off near contact, too
coarse for complementarity at micrometres. A 3D hand needs the cylinders
themselves (or a finer distance query).

Drive. ``drive="tension"`` ramps T from T0 to T in ``steps`` equal steps. The
motor drive ``drive="excursion"`` prescribes the tendon excursion s = r^T q
(tendon reeled in, from the straight finger) instead: the row
r^T dq + e >= s_k - r^T q with a slack e >= 0 costing T_stall e makes the tension
the row's multiplier with 0 <= T <= T_stall: a taut tendon follows the motor,
a slack one (the finger flexed further by the objects) carries nothing, and past
the stall force the tension saturates and the excursion falls short.

Steps: within a ramp step the program is repeated while the trust box (2) binds
(a box of delta rad moves no point by more than a few mm, so no contact is
tunnelled and the linearisation error stays below ~0.1 mm); at the final drive
value it is repeated until at rest, max |K dq| < ``rest_tolerance_Nm`` (the step
changes no spring torque by more: the state is static to that torque), or a
`SolverError` says the closing never comes to rest.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import ProximityProperties, SceneGraph, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable, PlanarJoint, SpatialInertia
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import InputError, SolverError
from drake_hand.physics.contact import Contact, ContactsAtRest
from drake_hand.physics.coulomb import CoulombCheck, check_coulomb
from drake_hand.physics.kinematics import applied_torques
from drake_hand.physics.model import DEFAULT_MODEL, Finger, check_tendon_N, load_plant
from drake_hand.physics.objects import Cylinder, validate_cylinders

DRIVES = ("tension", "excursion")
MODES = ("sticking", "sliding", "separated")
# A pair carries force when its normal force exceeds this (N); below it is separated
# (inactive rows have duals ~1e-12 N; a contact the relaxation lifted by ~1e-7 m keeps ~1e-7 N).
FORCE_TOLERANCE_N = 1e-6
# A loaded contact is on its cone's edge (sliding, or at impending slip) when the
# dual of its inner cone side is below this fraction of its normal force.
EDGE_TOLERANCE = 1e-5
# Largest scaling of a step at rest (Aitken extrapolation of a creeping iteration).
MAX_EXTRAPOLATION = 1000.0


@dataclasses.dataclass(frozen=True)
class QuasistaticParameters:
    """Parameters of the quasi-static frictional closing.

    Args:
        mu: Coulomb friction coefficient, |f_t| <= mu f_n (>= 0).
        eta_m: rolling-resistance length, |tau_roll| <= eta f_n (m, >= 0).
        steps: equal steps of the drive ramp (>= 1).
        gravity: include gravity in the finger plane (along -y).
        drive: ``tension`` (T prescribed) or ``excursion`` (a motor prescribes s = r^T q).
        stall_N: the motor's stall force (excursion drive): 0 <= T <= stall_N.
        trust_region_rad: largest joint step per program, delta of (2); None: 0.05 rad,
            less for cylinders so small that a point could cross their radius.
        rest_tolerance_Nm: at rest when a program at the final drive changes no joint's spring
            torque by more (max |K dq|; 1e-8 N m is ~1e-6 N at a contact 1 cm from a joint).
        max_rest_programs: programs allowed at the final drive before "never comes to rest".
        max_programs_per_step: programs allowed per ramp step (sub-steps of the trust box).
        regularization: P = regularization * K in the cost (0 for the fixed finger).
        solver: ``clarabel`` (interior point, accurate duals) or ``osqp``.
    """

    mu: float = 0.0
    eta_m: float = 0.0
    steps: int = 40
    gravity: bool = False
    drive: str = "tension"
    stall_N: float = math.inf
    trust_region_rad: float | None = None
    rest_tolerance_Nm: float = 1e-8
    max_rest_programs: int = 200
    max_programs_per_step: int = 200
    regularization: float = 0.0
    solver: str = "clarabel"

    def __post_init__(self) -> None:
        for name, label in (("mu", "mu (friction coefficient)"), ("eta_m", "eta (rolling resistance, m)"),
                            ("regularization", "regularization")):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0:
                raise InputError(f"{label} must be a finite number >= 0, got {value!r}")
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps < 1:
            raise InputError(f"the ramp needs at least one step (steps >= 1), got {self.steps!r}")
        if self.drive not in DRIVES:
            raise InputError(f"unknown drive {self.drive!r}: use one of {DRIVES}")
        if math.isnan(self.stall_N) or self.stall_N <= 0:
            raise InputError(f"stall_N must be > 0 N (inf: no stall), got {self.stall_N}")
        if self.trust_region_rad is not None and not (0 < self.trust_region_rad <= 1):
            raise InputError(f"trust_region_rad must be in (0, 1] rad, got {self.trust_region_rad}")
        if not (0 < self.rest_tolerance_Nm < 1e-3):
            raise InputError(f"rest_tolerance_Nm must be in (0, 1e-3) N m, got {self.rest_tolerance_Nm}")
        for name in ("max_rest_programs", "max_programs_per_step"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.solver not in ("clarabel", "osqp"):
            raise InputError(f"unknown solver {self.solver!r}: use clarabel or osqp")


@dataclasses.dataclass(frozen=True)
class PairGeometry:
    """Signed distances and contact Jacobians of every (link, cylinder) pair at one q.

    Args:
        pairs: (1-based link, 0-based object) per row, link-major.
        gap_m: phi (m,).
        points_m: witness point on the finger, finger base frame (m, 2).
        normals: n, finger toward the object (m, 2).
        along_m: the witness point's distance from its link's joint along the link (m,).
        J_n, J_t, J_w: (m, n) rows of (1): dphi/dq, t^T J_P and the link's angular velocity.
    """

    pairs: tuple[tuple[int, int], ...]
    gap_m: np.ndarray
    points_m: np.ndarray
    normals: np.ndarray
    along_m: np.ndarray
    J_n: np.ndarray
    J_t: np.ndarray
    J_w: np.ndarray


@dataclasses.dataclass(frozen=True)
class QuasistaticStep:
    """One program of the closing.

    Args:
        tendon_N: the tension (prescribed, or the motor's multiplier).
        excursion_m: s = r^T q after the step.
        q_rad: joint angles after the step.
        step_rad: max |dq| of the step.
        contacts: every pair that carries force or touches, with its mode.
        slip_m: tangential displacement t^T J_P dq of each of those contacts in the step.
    """

    tendon_N: float
    excursion_m: float
    q_rad: np.ndarray
    step_rad: float
    contacts: tuple[Contact, ...]
    slip_m: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class QuasistaticResult(ContactsAtRest):
    """The rest state of the closing and its history.

    Args:
        q_rad: joint angles at rest.
        tendon_N: the final tension.
        excursion_m: the final tendon excursion r^T q.
        contacts: the loaded contacts at rest, by link, with modes.
        history: every program, in order.
        programs: number of programs.
        rest_step_rad: max |dq| of the last program (below the rest tolerance).
        residual_Nm: max |tau(q) + sum J^T f| at rest (plant Jacobians).
        max_penetration_m: max(0, -phi) over all pairs at rest.
        max_contact_gap_m: largest gap of a loaded contact at rest (the relaxation's lift-off).
        parameters: what was solved.
        solve_time_s: wall time.
    """

    q_rad: np.ndarray
    tendon_N: float
    excursion_m: float
    contacts: tuple[Contact, ...]
    history: tuple[QuasistaticStep, ...]
    programs: int
    rest_step_rad: float
    residual_Nm: float
    max_penetration_m: float
    max_contact_gap_m: float
    parameters: QuasistaticParameters
    solve_time_s: float



    def contact_forces(self) -> dict[tuple[int, int], tuple[float, float, float]]:
        """(f_n, f_t, tau_roll) of every loaded contact, by (link, object)."""
        return {(c.link, c.object): (c.normal_force_N, c.tangential_force_N, c.rolling_moment_Nm)
                for c in self.contacts}


class QuasistaticSolver:
    """The frictional closing of the finger on fixed ``cylinders`` (see module docstring).

    Builds the diagram (the finger's plant, its SceneGraph, one proximity sphere per
    cylinder) and the program once; `close` runs one closing.

    Args:
        cylinders: the fixed objects; validated against the open finger and the palm.
        parameters: friction, ramp, drive and tolerances.
        model: the finger's SDF.
        from_open_finger: the objects must clear the straight finger (the closing starts open);
            False when the closing starts from its own ``q_start`` (pins at a planned grasp).
    """

    def __init__(self, cylinders: Sequence[Cylinder], parameters: QuasistaticParameters | None = None,
                 *, model: str = DEFAULT_MODEL, from_open_finger: bool = True) -> None:
        self.parameters = parameters = parameters or QuasistaticParameters()
        builder = DiagramBuilder()
        plant, finger = load_plant(model, gravity=parameters.gravity, builder=builder)
        if np.any(finger.stiffness_Nm_per_rad <= 0):
            raise InputError("the quasi-static closing needs a positive spring stiffness at every joint")
        self.finger: Finger = finger
        self._open_finger = from_open_finger
        self.cylinders = validate_cylinders(finger, cylinders, open_finger=from_open_finger)
        # Each object is a body on a planar joint (x, y in the finger plane), its proximity sphere
        # on that body: placing the objects is then setting positions, without a new diagram.
        self._object_geometries, self._object_joints = [], []
        objects = plant.AddModelInstance("objects")
        for index, cylinder in enumerate(self.cylinders):
            body = plant.AddRigidBody(f"cylinder_{index}", objects,
                                      SpatialInertia.SolidSphereWithMass(1.0, cylinder.radius_m))
            self._object_joints.append(plant.AddJoint(PlanarJoint(f"cylinder_{index}_placement",
                                                                  plant.world_frame(), body.body_frame())))
            self._object_geometries.append(plant.RegisterCollisionGeometry(
                body, RigidTransform(), Sphere(cylinder.radius_m), f"cylinder_{index}", ProximityProperties()))
        plant.Finalize()
        self.plant = plant
        self._scene_graph = next(system for system in builder.GetSystems() if isinstance(system, SceneGraph))
        self.diagram = builder.Build()
        self._context = self.diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyContextFromRoot(self._context)
        joints = [plant.GetJointByName(name) for name in finger.joint_names]
        self._q_index = np.array([joint.position_start() for joint in joints])
        self._place(self.cylinders)
        self._v_index = np.array([joint.velocity_start() for joint in joints])
        inspector = plant.get_geometry_query_input_port().Eval(self._plant_context).inspector()
        self._links = []  # (link, body frame, geometry id, (R_BG, p_BG)) per link collision geometry
        for j, name in enumerate(finger.link_names):
            body = plant.GetBodyByName(name)
            for geometry in plant.GetCollisionGeometriesForBody(body):
                X_BG = inspector.GetPoseInFrame(geometry)
                self._links.append((j + 1, body.body_frame(), geometry, (X_BG.rotation().matrix(), X_BG.translation())))
        n = finger.num_links
        # Trust box: a joint step of delta moves a point by at most delta * reach.
        self._reach_m = float(np.sum(np.cumsum(finger.link_lengths_m[::-1])))
        self._set_trust_region()
        # Cone sides of (1): (s, w) per row of every pair.
        signs_t = (-1.0, 1.0) if parameters.mu > 0 else (0.0,)
        signs_w = (-1.0, 1.0) if parameters.eta_m > 0 else (0.0,)
        self._sides = np.array([(s, w) for s in signs_t for w in signs_w])
        self._num_pairs = n * len(self.cylinders)
        self._build_program()
        self._solver = ClarabelSolver() if parameters.solver == "clarabel" else OsqpSolver()
        self._options = SolverOptions()
        if parameters.solver == "clarabel":
            # Joint steps at rest are ~1e-9 rad; the default 1e-8 gaps would leave them unresolved.
            for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"):
                self._options.SetOption(ClarabelSolver.id(), name, 1e-12)
        if parameters.solver == "osqp":
            for name, value in (("eps_abs", 1e-10), ("eps_rel", 1e-10), ("max_iter", 20000), ("polish", 1)):
                self._options.SetOption(OsqpSolver.id(), name, value)
        if not self._solver.available():
            raise SolverError(f"{parameters.solver} is not available in this drake build")

    def _place(self, cylinders: Sequence[Cylinder]) -> None:
        for joint, cylinder in zip(self._object_joints, cylinders):
            joint.set_translation(self._plant_context, np.asarray(cylinder.center_m, dtype=float))
            joint.set_rotation(self._plant_context, 0.0)
        self._positions = self.plant.GetPositions(self._plant_context).copy()
        self._object_origins = [np.array([*cylinder.center_m, 0.0]) for cylinder in cylinders]

    def _set_trust_region(self) -> None:
        smallest = min((c.radius_m for c in self.cylinders), default=math.inf)
        self.trust_rad = self.parameters.trust_region_rad or min(0.05, smallest / self._reach_m)

    def move_objects(self, cylinders: Sequence[Cylinder]) -> None:
        """Replaces the cylinders (as many as before) without rebuilding the diagram (placement maps)."""
        cylinders = validate_cylinders(self.finger, cylinders, open_finger=self._open_finger)
        if len(cylinders) != len(self.cylinders):
            raise InputError(f"move_objects needs {len(self.cylinders)} cylinders, got {len(cylinders)}")
        scene_graph_context = self._scene_graph.GetMyMutableContextFromRoot(self._context)
        for geometry, cylinder in zip(self._object_geometries, cylinders):
            self._scene_graph.ChangeShape(scene_graph_context, self.plant.get_source_id(), geometry,
                                          Sphere(cylinder.radius_m))
        self._place(cylinders)
        self.cylinders = cylinders
        self._set_trust_region()

    # -- geometry ----------------------------------------------------------------------------------

    def pair_geometry(self, q: np.ndarray) -> PairGeometry:
        """Signed distances, witness points and Jacobians of every (link, cylinder) pair at ``q``."""
        plant, context = self.plant, self._plant_context
        positions = self._positions
        positions[self._q_index] = q
        plant.SetPositions(context, positions)
        query = plant.get_geometry_query_input_port().Eval(context)
        world = plant.world_frame()
        rows = []
        for link, frame, geometry, X_BG in self._links:
            for index, object_geometry in enumerate(self._object_geometries):
                result = query.ComputeSignedDistancePairClosestPoints(geometry, object_geometry)
                if result.id_A == geometry:
                    p_GC, p_OC, nhat_object_to_finger = result.p_ACa, result.p_BCb, result.nhat_BA_W
                else:
                    p_GC, p_OC, nhat_object_to_finger = result.p_BCb, result.p_ACa, -result.nhat_BA_W
                p_BoC_B = X_BG[0] @ p_GC + X_BG[1]
                # The finger's witness in the world: the object's (fixed) witness moved by phi along n.
                p_WC = self._object_origins[index] + p_OC + result.distance * nhat_object_to_finger
                # One call gives both rows at the point: angular (0..2) and translational (3..5).
                J_V = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, p_BoC_B,
                                                        world, world)[:, self._v_index]
                normal = -nhat_object_to_finger[:2] / math.hypot(nhat_object_to_finger[0], nhat_object_to_finger[1])
                tangent = np.array([normal[1], -normal[0]])  # t = -E n (`contact.contact_tangent`)
                J_P = J_V[3:5]
                # The link frame has its joint at the origin and x along the link (model.py checks).
                rows.append(((link, index), result.distance, p_WC[:2], normal, float(p_BoC_B[0]),
                             -normal @ J_P, tangent @ J_P, J_V[2]))
        if not rows:
            empty = np.zeros((0, self.finger.num_links))
            return PairGeometry((), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), empty, empty, empty)
        pairs, gaps, points, normals, along, J_n, J_t, J_w = zip(*rows)
        return PairGeometry(tuple(pairs), np.array(gaps), np.array(points), np.array(normals), np.array(along),
                            np.array(J_n), np.array(J_t), np.array(J_w))

    # -- the program (1)-(2), built once, coefficients updated per step -------------------------------

    def _build_program(self) -> None:
        n = self.finger.num_links
        prog = MathematicalProgram()
        self._dq = prog.NewContinuousVariables(n, "dq")
        self._cost = prog.AddQuadraticCost(np.eye(n), np.zeros(n), self._dq, is_convex=True)
        rows = self._num_pairs * len(self._sides)
        self._contact_rows = None
        if rows:
            self._contact_rows = prog.AddLinearConstraint(np.zeros((rows, n)), np.full(rows, -np.inf),
                                                          np.full(rows, np.inf), self._dq)
        self._box = prog.AddBoundingBoxConstraint(-np.ones(n), np.ones(n), self._dq)
        self._tendon_row = self._slack = None
        if self.parameters.drive == "excursion":
            r = self.finger.pulley_radii_m
            if math.isfinite(self.parameters.stall_N):
                self._slack = prog.NewContinuousVariables(1, "stall_slack")
                prog.AddLinearCost(np.array([self.parameters.stall_N]), 0.0, self._slack)
                prog.AddBoundingBoxConstraint(0.0, np.inf, self._slack)
                self._tendon_row = prog.AddLinearConstraint(np.concatenate([r, [1.0]])[None, :], [0.0], [np.inf],
                                                            np.concatenate([self._dq, self._slack]))
            else:
                self._tendon_row = prog.AddLinearConstraint(r[None, :], [0.0], [np.inf], self._dq)
        self._program = prog

    def _solve_step(self, q: np.ndarray, geometry: PairGeometry, tendon_N: float, excursion_target_m: float | None,
                    step_label: str, gap_m: np.ndarray | None = None):
        finger, parameters = self.finger, self.parameters
        K = np.diag(finger.stiffness_Nm_per_rad)
        drive_tension = tendon_N if excursion_target_m is None else 0.0
        tau = applied_torques(finger, q, drive_tension, parameters.gravity)
        self._cost.evaluator().UpdateCoefficients((1.0 + parameters.regularization) * K, -tau)
        if self._contact_rows is not None:
            s, w = self._sides[:, 0], self._sides[:, 1]
            A = (geometry.J_n[:, None, :] + parameters.mu * s[None, :, None] * geometry.J_t[:, None, :]
                 + parameters.eta_m * w[None, :, None] * geometry.J_w[:, None, :]).reshape(-1, finger.num_links)
            gap_m = geometry.gap_m if gap_m is None else gap_m
            lower = np.repeat(-gap_m, len(self._sides))
            # A pair that cannot close within the trust box keeps an inactive row.
            reach = self.trust_rad * (self._reach_m * (1.0 + parameters.mu) + parameters.eta_m * finger.num_links)
            far = np.repeat(geometry.gap_m > 2.0 * reach + 1e-3, len(self._sides))
            A[far] = 0.0
            lower[far] = -np.inf
            self._contact_rows.evaluator().UpdateCoefficients(A, lower, np.full(len(lower), np.inf))
        self._box.evaluator().set_bounds(np.full(finger.num_links, -self.trust_rad),
                                         np.full(finger.num_links, self.trust_rad))
        if self._tendon_row is not None:
            r = finger.pulley_radii_m
            needed = excursion_target_m - float(r @ q)
            coefficients = np.concatenate([r, [1.0]]) if self._slack is not None else r
            self._tendon_row.evaluator().UpdateCoefficients(coefficients[None, :], [needed], [np.inf])
        result = self._solver.Solve(self._program, None, self._options)
        if not result.is_success():
            raise SolverError(
                f"the quasi-static program of {step_label} (tendon {tendon_N:.4g} N) failed: "
                f"{self._solver.solver_id().name()} returned {result.get_solution_result().name}; "
                "try more steps (--steps) or a smaller trust region")
        dq = result.GetSolution(self._dq)
        duals = np.zeros((len(geometry.gap_m), len(self._sides)))
        if self._contact_rows is not None:
            duals = np.maximum(result.GetDualSolution(self._contact_rows), 0.0).reshape(duals.shape)
        if self._tendon_row is not None:
            tendon_N = float(max(result.GetDualSolution(self._tendon_row)[0], 0.0))
        return dq, duals, tendon_N

    def _contacts(self, geometry: PairGeometry, duals: np.ndarray, dq: np.ndarray):
        """Contact records of (3), with modes, for every loaded or touching pair."""
        parameters = self.parameters
        s, w = self._sides[:, 0], self._sides[:, 1]
        normal = duals.sum(axis=1)
        tangential = parameters.mu * duals @ s
        rolling = parameters.eta_m * duals @ w
        # The side resisting the other way: on the edge when its duals vanish.
        inner = np.minimum(duals[:, s > 0].sum(axis=1), duals[:, s < 0].sum(axis=1)) if parameters.mu > 0 \
            else np.zeros(len(normal))
        slip_all = geometry.J_t @ dq
        contacts, slips = [], []
        for row in np.flatnonzero((normal > FORCE_TOLERANCE_N) | (geometry.gap_m < 1e-9)):
            link, index = geometry.pairs[row]
            f_n = float(normal[row])
            if f_n <= FORCE_TOLERANCE_N:
                mode = "separated"
            else:
                mode = "sliding" if inner[row] <= EDGE_TOLERANCE * f_n else "sticking"
            f_t, tau_roll = float(tangential[row]), float(rolling[row])
            length = self.finger.link_lengths_m[link - 1]
            along = float(geometry.along_m[row])
            contacts.append(Contact(
                link=link, object=index, normal_force_N=f_n, tangential_force_N=f_t,
                point_m=(float(geometry.points_m[row, 0]), float(geometry.points_m[row, 1])),
                along_link_m=along, on_face=bool(1e-9 < along < length - 1e-9),
                rolling_moment_Nm=tau_roll, mode=mode))
            slips.append(float(slip_all[row]))
        return tuple(contacts), tuple(slips)

    # -- the closing ---------------------------------------------------------------------------------

    def close(self, target: float, *, start: float = 0.0, q_start: np.ndarray | None = None) -> QuasistaticResult:
        """Drives the closing from ``start`` to ``target`` (tension in N, or excursion in m) until at rest."""
        finger, parameters = self.finger, self.parameters
        tension_drive = parameters.drive == "tension"
        if tension_drive:
            target = check_tendon_N(target)
            start = check_tendon_N(start, "the ramp's start tension")
        elif not (math.isfinite(target) and math.isfinite(start)):
            raise InputError(f"the tendon excursion must be finite (m), got {start} -> {target}")
        q = np.zeros(finger.num_links) if q_start is None else np.asarray(q_start, dtype=float).copy()
        if q.shape != (finger.num_links,) or not np.all(np.isfinite(q)):
            raise InputError(f"q_start must hold {finger.num_links} finite joint angles")
        started = time.perf_counter()
        geometry = self.pair_geometry(q)
        if len(geometry.gap_m) and np.min(geometry.gap_m) < -1e-9:
            raise InputError("the start configuration penetrates an object: start where every link is outside")
        history: list[QuasistaticStep] = []
        tendon_N = target if tension_drive else 0.0
        programs = 0
        for step in range(1, parameters.steps + 1):
            value = start + (target - start) * step / parameters.steps
            final = step == parameters.steps
            budget = parameters.max_rest_programs if final else parameters.max_programs_per_step
            previous = previous_rho = None
            for _ in range(budget):
                label = f"step {step}/{parameters.steps}" + (" (at rest)" if final else "")
                dq, duals, tendon_N = self._solve_step(q, geometry, value if tension_drive else 0.0,
                                                       None if tension_drive else value, label)
                programs += 1
                step_rad = float(np.max(np.abs(dq)))
                unbalanced_Nm = float(np.max(np.abs(finger.stiffness_Nm_per_rad * dq)))
                if final and previous is not None:
                    # At rest the iteration converges linearly: the contact's curvature is not in
                    # (1), so it can overshoot and alternate (ratio rho < 0 between successive
                    # steps) or, where the curvature nearly cancels the springs (a link rolling on
                    # a convex object), creep (rho -> 1); a contact the relaxation lifted by
                    # mu |slip| creeps back too. Scaling the step by 1/(1 - rho) removes that
                    # mode (Aitken). A shorter step stays feasible (0 and dq are, and (1) is
                    # convex); a longer one only when rho has settled, and the next program
                    # corrects its second-order error. The forces at rest are those of the last
                    # program, whose step is below the rest tolerance.
                    rho = float(dq @ previous) / float(previous @ previous)
                    if -1.0 < rho < 0:
                        dq = dq * max(0.5, 1.0 / (1.0 - rho))
                    elif 0 < rho < 1.0 and previous_rho is not None and abs(rho - previous_rho) < 0.02 * (1 - rho):
                        dq = dq * min(MAX_EXTRAPOLATION, 1.0 / (1.0 - rho))
                    previous_rho = rho
                previous = dq
                contacts, slips = self._contacts(geometry, duals, dq)
                q = q + dq
                history.append(QuasistaticStep(float(tendon_N), float(finger.pulley_radii_m @ q), q.copy(),
                                               step_rad, contacts, slips))
                geometry = self.pair_geometry(q)
                at_box = step_rad >= self.trust_rad * (1 - 1e-6)
                if final and unbalanced_Nm < parameters.rest_tolerance_Nm:
                    break
                if not final and not at_box:
                    break
            else:
                if final:
                    raise SolverError(
                        f"the closing never comes to rest: {budget} programs at the final "
                        f"{'tension' if tension_drive else 'excursion'} {value:.4g} "
                        f"({tendon_N:.4g} N) still change a joint torque by {unbalanced_Nm:.2e} N m; try more steps, "
                        "a larger rest tolerance or another placement")
                raise SolverError(
                    f"step {step}/{parameters.steps} (tendon {tendon_N:.4g} N) did not finish within "
                    f"{budget} programs of the trust box {self.trust_rad:.3g} rad; try more steps")
        # The rest state: forces of the last program, geometry at the final q.
        last = history[-1]
        loaded = tuple(c for c in last.contacts if c.mode != "separated")
        rows = {pair: row for row, pair in enumerate(geometry.pairs)}
        residual = applied_torques(finger, q, tendon_N, parameters.gravity)
        contact_gaps = []
        for contact in loaded:
            row = rows[(contact.link, contact.object)]
            residual = residual + (geometry.J_n[row] * contact.normal_force_N + geometry.J_t[row]
                                   * contact.tangential_force_N + geometry.J_w[row] * contact.rolling_moment_Nm)
            contact_gaps.append(abs(float(geometry.gap_m[row])))
        return QuasistaticResult(
            q_rad=q,
            tendon_N=float(tendon_N),
            excursion_m=float(finger.pulley_radii_m @ q),
            contacts=tuple(sorted(loaded, key=lambda c: (c.link, c.object))),
            history=tuple(history),
            programs=programs,
            rest_step_rad=last.step_rad,
            residual_Nm=float(np.max(np.abs(residual))),
            max_penetration_m=max(0.0, -float(np.min(geometry.gap_m))) if len(geometry.gap_m) else 0.0,
            max_contact_gap_m=max(contact_gaps, default=0.0),
            parameters=parameters,
            solve_time_s=time.perf_counter() - started,
        )


def check_rest_state(result: QuasistaticResult, cylinders: Sequence[Cylinder], finger: Finger) -> CoulombCheck:
    """The exact Coulomb check (`drake_hand.physics.coulomb`) of a closing's rest state."""
    last = result.history[-1]
    slips = {(c.link, c.object): slip for c, slip in zip(last.contacts, last.slip_m)}
    return check_coulomb(finger, cylinders, result.q_rad, result.tendon_N, result.contact_forces(),
                         mu=result.parameters.mu, eta_m=result.parameters.eta_m,
                         gravity=result.parameters.gravity, slips_m=slips)


def quasistatic_closing(cylinders: Sequence[Cylinder], target: float,
                        parameters: QuasistaticParameters | None = None, *, model: str = DEFAULT_MODEL,
                        start: float = 0.0) -> QuasistaticResult:
    """`QuasistaticSolver` in one call: the closing from ``start`` to ``target`` (N, or m for a motor)."""
    return QuasistaticSolver(cylinders, parameters, model=model).close(target, start=start)
