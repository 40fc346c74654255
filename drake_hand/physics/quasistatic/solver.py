r"""The one quasi-static contact solver: any tendon-driven plant, fixed or free objects, Coulomb friction.

A finger is a hand with one digit. This module holds the physics both use; the planar
finger (`drake_hand.physics.quasistatic.finger`) and the hand (`drake_hand.physics.quasistatic.hand`)
are adapters that build a `Mechanism` from their model and turn the rest state into their
records.

The model (the convex quasi-static contact model of Pang and Tedrake, with the joint springs
as the stiffness). Unknowns of one program: the steps dq of the mechanism's joints and, for
each free object, its 6 velocity coordinates dv_O = (dw, dp) (world frame):

    min  1/2 dq^T K dq + 1/2 dv_O^T (M / h^2) dv_O - tau(q)^T dq - f_g^T dv_O            (1)
    s.t. phi_i + [(n_i + mu e_ik)^T J_rel,i + w eta b_i^T Jw_rel,i] dv >= 0               (2)
         max(-delta, q_lower - q) <= dq <= min(delta, q_upper - q)                         (3)
         |dp| <= delta_O,  |dw| <= delta_O / R                                             (4)
         r_c^T dq + e_c >= s_c - r_c^T q,  e_c >= 0      (excursion-driven tendons)        (5)

tau = sum_c T_c r_c - K (q - q0) + the links' gravity, per tendon c its moment arms r_c
(zero at a servo, a stiff spring at its commanded angle); M the object's spatial inertia
about its centre, f_g = (0, m g) its weight, h the regularisation's "time step" (the object
moves by f h^2 / m per program under an unbalanced force f; at rest dv_O -> 0 and it drops
out). Per pair i (a link's capsule, or the palm's face, against an object; closed-form
distances of `drake_hand.physics.geometry.distance`): phi_i its signed distance, n_i the unit normal
from the hand into the object, J_rel,i = J_O,i - J_H,i and Jw_rel,i the plant's translational
and angular Jacobians (w.r.t. v) of the object's and the hand's witness points, so
n^T J_rel = dphi/dv (envelope theorem); e_ik the m = ``cone_edges`` unit directions of the
tangent plane at angles 2 pi k / m from t_i (the link axis projected on the tangent plane,
the palm's x), b_i = t_i x n_i the rolling axis (+z for the planar finger), and w in {-1, +1}
when eta > 0. By the KKT conditions of (1)-(2) the duals lambda_ikw >= 0 are the contact's
generators: the hand presses the object with the force and the moment (about the point)

    F_i = sum lambda (n_i + mu e_ik),   M_i = eta sum w lambda b_i,                        (6)

so f_n = sum lambda, the friction lies in the m-gon inscribed in |f_t| <= mu f_n (exact in the
plane with m = 2: e = +-t) and |M . b| <= eta f_n. The dual of a joint limit in (3) is the
stop's reaction torque, of (5) the tendon's tension (0 <= T_c <= stall).

A relaxation and its correction. A contact sliding by u in a step of (2) has the cone edge
opposing u loaded and lifts off by mu |u| (the relaxation); over a tendon ramp that makes the
forces first-order wrong in the step size (8 % of the largest force at 40 steps in a measured
finger closing). After each ramp program the solver therefore solves the exact Coulomb step in
the modes the program found (`_corrected_step`): per loaded contact, sticking (J_rel dv =
-phi n: no slip, the force free) or sliding (n^T J_rel dv = -phi: no lift-off, F = f (n + mu d)
with d the program's friction direction), per variable at a bound (trust box, joint limit,
held object) dv fixed there, and the balance

    Q dv - sum_i (J_rel,i^T F_i + Jw_rel,i^T M_i) - sum_bound nu_j e_j = tau               (7)

a square linear system. Its step is taken when its modes are consistent (f_n >= 0, sticking
friction inside the cone, sliding friction opposing the slip, no other pair penetrating, the
bounds' reactions pushing inward); otherwise (a mode changes within the step) the program's.

Exact steps between events (the default for a tension drive with friction and no rolling
resistance, ``events``). The program is needed only to find modes: between the events of a
closing its modes do not change and (7) in them is the Coulomb step itself. Each step therefore
solves (7) in the modes of the last step at the state's drive T_a and at the increment's end
T_b; tau is affine in T, so the step and the forces are affine in the fraction theta of the
increment, and the first event

    a new contact (phi + n^T J_rel dv(theta) = 0), a separation (f_n(theta) = 0), a sticking
    contact reaching its cone (mu^2 f_n^2 = |f_t|^2, the first crossing where it leaves), a
    sliding contact whose slip rate turns along its friction (it sticks from the step's start),
    a joint reaching its limit, or the trust box                                           (8)

ends the step at theta*. At a mode event the old modes are then iterated at the event's drive
(Newton iterations of (7) with theta free, so that the event's condition holds: the point where
a contact starts to stick is where the equilibrium puts it, not where the linearised step did;
each scaled by (11) below) until a step moves no joint by more than `EVENT_STEP_rad`, and the mode
is switched by its rule (a new contact sticks, a sticking one past its cone slides along its
friction, a separating one leaves, a sliding one whose slip would reverse sticks); an event at a
step's start switches at once (up to `RULE_SWITCHES` times, then a program decides), but a pair
that the state's own correction (theta = 0) drives into the object and that pulls once in contact
(the correction of a step that overshot, linearised far from where it ends) takes the correction
up to that pair's contact, to be linearised again there. The step (7)
is linear in dv, so a sticking contact's point slips by the second order of the step; that slip
is measured after each step on the contact's material points (the hand's in its body frame, the
object's) and undone by the next one's no-slip condition (J_rel dv tangential = the slip so far) (9)
so that what a sticking contact keeps does not depend on the steps. Where the rules do not decide
the modes a program does, over `PROBE_FRACTION` of the rest of its increment (over all of it the
relaxation can pick another branch) and from its own modes (at the final drive too: the modes the
exact steps kept there are for the rest iterations, not for a new event); once: if the exact
steps still cannot go on, the program takes the increment. Sliding contacts are history-free
(their state at T is the equilibrium at T), so a closing's answer depends on its increments only
through the events' positions, which (8) and its Newton iterations fix, and through the programs'
decisions: measured on the benchmark closing (mu 0.5, D 84 mm), 1 to 40 increments change no rest
force by more than 3e-4 of the largest, where a program per step is off by 14 % (5 steps) to
1.8 % (160 steps); on the seven reference closings of the tests every force is within 1.7e-4 of
the largest of the independent reference at 1, 2, 4, 8, 16 and 40 increments.

Converged by default. `ContactSolver.close` runs the ramp with ``steps`` equal increments (by
default `EVENT_STEPS` = 8 for the exact steps between events, `PROGRAM_STEPS` = 40 for a program
per step), then with twice as many, until the rest forces of the last two runs differ by at most
``tolerance`` times the largest force (``converged``); that difference is the reported
``error_estimate_N``. The refined runs take the first run's steps up to the start of the
increment in which it solved its first program, and their own increments from there           (10)
(before it every step is an exact step between events, which the increments do not change; the
programs' decisions are what the refinement checks). A closing without a program is therefore one
run, its ``error_estimate_N`` 0: the benchmark closing is one run of 8 increments, 25 exact steps.
``tolerance=None`` runs ``steps`` once, and so does a frictionless closing (its rest state, a
minimum of the potential energy, does not depend on the ramp). A program per step
(``events=False``, a motor drive, rolling resistance) is first order in the step: 0.5-7 % of the
largest force at 40 steps, 0.2-1.6 % at 80 on four finger closings at mu 0.2-0.8.

Steps, trust boxes and rest: within a ramp increment steps are repeated while the trust box
binds (delta moves no point by more than a few mm, so nothing tunnels; an exact step's box is
`EXACT_TRUST_SCALE` times a program's, the pairs kept near covering it). The new contact an exact
step stopped at may penetrate by the linearisation's second order (up to `EVENT_PENETRATION_m`;
the Newton iterations at the event take it back); another pair that penetrates by more than
`MISSED_PENETRATION_m` was missed, and the step is taken again in a box a quarter as large. A
program that reverses the previous program scales the cost's matrix by 1 + c, c doubling from 1
(a proximal term: the rest states are unchanged). At the final drive the steps are repeated until
the step changes no spring torque by more than ``rest_tolerance_Nm`` (leaves no free object's force
above ``rest_tolerance_N``, and an exact step slides no contact by more than `REST_SLIP_m`), with an
Aitken extrapolation of a creeping iteration of programs. The exact steps there, like the Newton
iterations at an event, converge linearly (the Jacobian of (7) lacks the contacts' curvature, the
normals and points turning with q): along the slowest mode a step is gamma times the error, and a
step dv against the previous one, taken scaled by s_k, gives gamma and the next scale

    rho = dv . dv_prev / |dv_prev|^2 = (1 - s_k gamma) / s_k,    s_(k+1) = 1 / gamma          (11)

(a secant step: always when gamma > 1, the steps overshooting and bouncing; when gamma < 1 only
once two gains agree within 2 %, and within the bounds). The hand's rest, which bounced by -0.57
per step into damped programs (7 per run), comes to rest in 8 exact steps; its events take 3
iterations instead of 6-8. A free object is held while the hand closes (its box (4) is zero), then
released at the final drive and iterated to rest by programs, or given up once it moved more than
``held_displacement_m``. ``programs`` counts the convex programs solved.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions

from drake_hand.errors import InputError, SolverError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.distance import (
    SurfaceDistance,
    SurfaceDistances,
    capsules_shape_distances,
    face_shape_distances,
)

DRIVES = ("tension", "excursion")
MODES = ("sticking", "sliding", "separated")
# A pair carries force when its normal force exceeds this (N); below it is separated
# (inactive rows have duals ~1e-12 N; a contact the relaxation lifted by ~1e-7 m keeps ~1e-7 N).
FORCE_TOLERANCE_N = 1e-6
# A loaded contact is on its cone's edge (sliding, or at impending slip) when its friction
# reaches this fraction of the cone's boundary in its direction.
EDGE_TOLERANCE = 1e-5
# Largest scaling of a step at rest (Aitken extrapolation of a creeping iteration).
MAX_EXTRAPOLATION = 1000.0
# Mode switches of the exact Coulomb step before it gives up (the program's step is taken then).
MODE_SWITCHES = 6
# An exact step after which a pair outside its modes, open before it, penetrates by more than this (m)
# missed a new contact: it is taken again in a box a quarter as large (which then doubles per step).
MISSED_PENETRATION_m = 1e-7
# The pair an exact step stopped at (a new contact) may penetrate by up to this after it (m): the linearisation's
# second order, which the Newton iterations at the event undo.
EVENT_PENETRATION_m = 1e-4
# At rest an exact step slides no loaded contact by more than this (m).
REST_SLIP_m = 1e-10
# Default ramp increments: of a closing by exact steps between events (on the tests' reference
# closings 16 and 40 increments are within 2e-4 of the largest force; from 8 down a program deciding
# the modes after an event can take another branch, which the refinement's doubling catches), and of
# one by programs (first order in the step).
EVENT_STEPS = 8
PROGRAM_STEPS = 40
# The exact steps' trust box, in units of the programs' (the pairs kept near cover twice the programs' box).
EXACT_TRUST_SCALE = 2.0
# A program that decides the modes for the exact steps covers this fraction of the rest of the increment.
PROBE_FRACTION = 1.0 / 32
# Modes switched by rule at a step's start (a new contact sticks, then slides) before a program decides.
RULE_SWITCHES = 2
# At an event the old modes are iterated to equilibrium until a step moves no joint by more than this (rad).
EVENT_STEP_rad = 1e-6
# A joint is reported at its limit when within this of it (rad) with a reaction.
AT_LIMIT_rad = 1e-9
PALM = "palm"


@dataclasses.dataclass(frozen=True)
class ContactParameters:
    """Parameters of the quasi-static closing, for any mechanism.

    Args:
        mu: Coulomb friction coefficient, |f_t| <= mu f_n (>= 0).
        eta_m: rolling-resistance length, |M . b| <= eta f_n (m, >= 0).
        cone_edges: m, edges of the inscribed polygonal cone; None: exact in the plane (2 edges
            along the link axis) for a planar mechanism, else 8.
        steps: equal increments of the drive ramp (of the first run when refined; >= 1), each divided
            at its events and where the trust box binds; None: `EVENT_STEPS` for a closing by exact steps
            between events (tension drive, friction, no rolling resistance), else `PROGRAM_STEPS`.
        tolerance: the rest forces are converged when doubling the steps changes none by more
            than this fraction of the largest (default 1 %); None: one run of ``steps``.
        max_steps: the ramp is refined up to this many steps; beyond, ``converged`` is False.
        drive: ``tension`` (T prescribed) or ``excursion`` (a motor prescribes s = r^T q).
        stall_N: the motor's stall force (excursion drive): 0 <= T <= stall_N.
        gravity: the links' weight (the plant's gravity field) in tau.
        gravity_m_per_s2: gravity on free objects (world frame).
        time_step_s: h of the objects' regularisation M / h^2 (s, > 0).
        trust_region_rad: delta of (3); None: min(0.05, R / reach), R the smallest object size.
        object_trust_m: delta_O of (4), a free object's largest step per program (m).
        rest_tolerance_Nm: at rest when max |K dq| stays below this (N m).
        rest_tolerance_N: and every free object's unbalanced force below this (N).
        max_rest_programs: programs at the final drive before "never comes to rest".
        max_programs_per_step: programs per ramp step (sub-steps of the trust box).
        max_release_programs: programs after releasing a free object.
        held_displacement_m: a released object that moves further is given up (m); None: its size.
        correct: solve the exact Coulomb step in the program's modes after each ramp program.
        events: take the ramp by exact Coulomb steps between events (8) where that applies (tension drive,
            friction, no rolling resistance, ``correct``); False: a program per step.
        solver: ``clarabel`` (interior point, accurate duals) or ``osqp``.
    """

    mu: float = 0.0
    eta_m: float = 0.0
    cone_edges: int | None = None
    steps: int | None = None
    tolerance: float | None = 0.01
    max_steps: int = 320
    drive: str = "tension"
    stall_N: float = math.inf
    gravity: bool = False
    gravity_m_per_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    time_step_s: float = 0.02
    trust_region_rad: float | None = None
    object_trust_m: float = 0.002
    rest_tolerance_Nm: float = 1e-8
    rest_tolerance_N: float = 1e-6
    max_rest_programs: int = 400
    max_programs_per_step: int = 200
    max_release_programs: int = 1500
    held_displacement_m: float | None = None
    correct: bool = True
    events: bool = True
    solver: str = "clarabel"

    def __post_init__(self) -> None:
        for name, label in (("mu", "mu (friction coefficient)"), ("eta_m", "eta (rolling resistance, m)")):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0:
                raise InputError(f"{label} must be a finite number >= 0, got {value!r}")
        if self.steps is not None and (isinstance(self.steps, bool) or not isinstance(self.steps, int)
                                       or self.steps < 1):
            raise InputError(f"steps must be an integer >= 1 (or None), got {self.steps!r}")
        for name, lowest in (("max_steps", 1), ("max_rest_programs", 1),
                             ("max_programs_per_step", 1), ("max_release_programs", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < lowest:
                raise InputError(f"{name} must be an integer >= {lowest}, got {value!r}")
        if self.cone_edges is not None and (isinstance(self.cone_edges, bool) or not isinstance(self.cone_edges, int)
                                            or self.cone_edges < 2):
            raise InputError(f"cone_edges must be an integer >= 2 (or None), got {self.cone_edges!r}")
        if self.tolerance is not None and not (isinstance(self.tolerance, (int, float)) and 0 < self.tolerance < 1):
            raise InputError(f"the convergence tolerance must be a fraction in (0, 1) of the largest force "
                             f"(0.01 is 1 %), got {self.tolerance!r}")
        if self.drive not in DRIVES:
            raise InputError(f"unknown drive {self.drive!r}: use one of {DRIVES}")
        if math.isnan(self.stall_N) or self.stall_N <= 0:
            raise InputError(f"stall_N must be > 0 N (inf: no stall), got {self.stall_N}")
        gravity = np.asarray(self.gravity_m_per_s2, dtype=float)
        if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
            raise InputError(f"gravity_m_per_s2 must be a finite 3-vector, got {self.gravity_m_per_s2!r}")
        object.__setattr__(self, "gravity_m_per_s2", tuple(float(v) for v in gravity))
        for name in ("time_step_s", "object_trust_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a finite number > 0, got {value!r}")
        if self.held_displacement_m is not None and not (
                isinstance(self.held_displacement_m, (int, float)) and not isinstance(self.held_displacement_m, bool)
                and math.isfinite(self.held_displacement_m) and self.held_displacement_m > 0):
            raise InputError(f"the held displacement must be a finite number > 0 (m), got {self.held_displacement_m!r}")
        if self.trust_region_rad is not None and not (0 < self.trust_region_rad <= 1):
            raise InputError(f"trust_region_rad must be in (0, 1] rad, got {self.trust_region_rad}")
        if not (0 < self.rest_tolerance_Nm < 1e-3) or not (0 < self.rest_tolerance_N < 1e-1):
            raise InputError(f"rest tolerances must be in (0, 1e-3) N m and (0, 0.1) N, got "
                             f"{self.rest_tolerance_Nm} and {self.rest_tolerance_N}")
        if self.solver not in ("clarabel", "osqp"):
            raise InputError(f"unknown solver {self.solver!r}: use clarabel or osqp")


@dataclasses.dataclass(frozen=True)
class LinkCapsule:
    """A link's contact surface: the capsule around the segment from its frame's origin along its x.

    Args:
        chain: the digit (tendon) it belongs to.
        link: its 1-based number in the digit.
        body: the plant's body.
        length_m: the segment's length.
        radius_m: the capsule's radius (the contact surface's offset from the link axis).
    """

    chain: str
    link: int
    body: object
    length_m: float
    radius_m: float


@dataclasses.dataclass(frozen=True)
class PalmFace:
    """The palm's contact face: the rectangle z = 0 of the world frame, the palm below (z < 0)."""

    x_m: tuple[float, float]
    y_m: tuple[float, float]


@dataclasses.dataclass(frozen=True, eq=False)
class Mechanism:
    """What the solver needs of a plant: its joints (springs, tendons, limits) and contact surfaces.

    Args:
        plant: a finalized continuous plant; free objects' bodies among its floating bodies.
        labels: (chain, joint name) per unknown joint, in the order of the program's dq.
        q_index, v_index: the joints' position and velocity indices in the plant.
        stiffness_Nm_per_rad: K per joint (> 0).
        reference_rad: the springs' rest angles q0 (a servo: its command).
        moment_arms_m: per joint its tendon's moment arm (0 at a servo).
        chain_index: per joint the index of its tendon in ``chains``.
        chains: the tendons' (digits') names.
        lower_rad, upper_rad: the joints' limits (-inf/inf without).
        capsules: the links' contact surfaces.
        palm: the palm's face, if the hand has one.
        open_positions: the plant's positions of the open mechanism (every joint at its reference).
        reach_m: the largest sum over a chain's joints of their distance to its tip (trust box scale).
        planar: every capsule moves in the plane z = 0 (the planar finger): 2 cone edges are exact.
    """

    plant: MultibodyPlant
    labels: tuple[tuple[str, str], ...]
    q_index: np.ndarray
    v_index: np.ndarray
    stiffness_Nm_per_rad: np.ndarray
    reference_rad: np.ndarray
    moment_arms_m: np.ndarray
    chain_index: np.ndarray
    chains: tuple[str, ...]
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    capsules: tuple[LinkCapsule, ...]
    palm: PalmFace | None
    open_positions: np.ndarray
    reach_m: float
    planar: bool = False

    @property
    def num_joints(self) -> int:
        return len(self.labels)


def capsule_frames(plant: MultibodyPlant, context, capsules: Sequence[LinkCapsule]):
    """World end points A, B (k, 3) of the capsules' segments and their bodies' rotations R_WB (k, 3, 3)."""
    X = np.array([plant.EvalBodyPoseInWorld(context, capsule.body).GetAsMatrix34() for capsule in capsules]
                 ).reshape(-1, 3, 4)
    A, R = X[:, :, 3], X[:, :, :3]
    lengths = np.array([capsule.length_m for capsule in capsules], dtype=float)
    return A, A + lengths[:, None] * R[:, :, 0], R


def joint_limits(plant: MultibodyPlant, joints) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper position limits of single-DOF ``joints`` (rad; +-inf where there is none)."""
    lower = np.array([float(joint.position_lower_limits()[0]) for joint in joints])
    upper = np.array([float(joint.position_upper_limits()[0]) for joint in joints])
    return lower, upper


@dataclasses.dataclass(frozen=True, eq=False)
class SolverObject:
    """An object the mechanism touches, as the solver sees it.

    Args:
        name: for messages.
        capsule_distances: (p_A (k, 3), p_B (k, 3), capsule radii (k,), p_WO, R_WO) ->
            `SurfaceDistances` of k capsules (closed form).
        face_distances: (palm face, p_WO, R_WO) -> the face's point contacts with the object.
        size_m: a length scale (the radius): the trust box and the rotation step's scale.
        position_m: its centre's position in the world when placed (3,).
        rotation: its orientation when placed (3 x 3).
        mass_kg: its mass (free objects).
        inertia_kg_m2: its rotational inertia about its centre, object frame (3 x 3).
        body: its floating body in the plant when free, else None (fixed).
    """

    name: str
    capsule_distances: Callable[..., SurfaceDistances]
    face_distances: Callable[..., tuple[SurfaceDistance, ...]]
    size_m: float
    position_m: np.ndarray
    rotation: np.ndarray
    mass_kg: float = 0.0
    inertia_kg_m2: np.ndarray | None = None
    body: object = None
    face_rows: int = 4

    @property
    def free(self) -> bool:
        return self.body is not None


def grasp_size_m(shape: shapes.Shape) -> float:
    """An object's smallest half-size (m): the trust box's and the rotation step's scale, the distance
    past which a released object counts as dropped (a radius for the round shapes, half the smallest side of a box
    or a mesh)."""
    if isinstance(shape, (shapes.Cylinder, shapes.Sphere, shapes.Capsule)):
        return float(shape.radius_m)
    if isinstance(shape, shapes.Box):
        return 0.5 * float(min(shape.size_m))
    vertices = shape.vertices_m
    return 0.5 * float(np.min(np.max(vertices, axis=0) - np.min(vertices, axis=0)))


def _face_rows(shape: shapes.Shape) -> int:
    """The most point contacts the palm's face can have with ``shape`` (`distance.face_shape_distances`)."""
    if isinstance(shape, shapes.Sphere):
        return 1
    if isinstance(shape, (shapes.Cylinder, shapes.Capsule)):
        return 2
    if isinstance(shape, shapes.Box):
        return 8
    return max(len(facet) for facet in shape.hull.facet_vertices) + 4


def solver_object(obj: shapes.GraspObject, body=None, name: str | None = None) -> SolverObject:
    """A `shapes.GraspObject` for the solver: closed-form distances of its shape, its pose taken at its
    centre of mass (where its weight acts), its inertia about that centre; ``body`` when free."""
    shape = obj.shape
    inertia = obj.spatial_inertia()                          # about O's origin, in O
    p_OC = np.asarray(inertia.get_com(), dtype=float)
    about_com = inertia.Shift(p_OC).CalcRotationalInertia().CopyToFullMatrix3()

    def capsules(p_A, p_B, radii, p_WC, R_WO):
        return capsules_shape_distances(shape, p_A, p_B, radii, p_WC - R_WO @ p_OC, R_WO)

    def face(palm: PalmFace, p_WC, R_WO):
        return face_shape_distances(shape, RigidTransform(), palm.x_m, palm.y_m, p_WC - R_WO @ p_OC, R_WO)

    return SolverObject(name=name or f"the {shape.kind}", capsule_distances=capsules, face_distances=face,
                        size_m=grasp_size_m(shape), position_m=obj.p_WO + obj.R_WO @ p_OC, rotation=obj.R_WO.copy(),
                        mass_kg=float(obj.mass_kg), inertia_kg_m2=about_com, body=body, face_rows=_face_rows(shape))


def object_pose(obj: shapes.GraspObject, p_WC: np.ndarray, R_WO: np.ndarray) -> shapes.GraspObject:
    """``obj`` moved to the solver's pose (its centre of mass at p_WC, orientation R_WO)."""
    p_OC = np.asarray(obj.spatial_inertia().get_com(), dtype=float)
    return obj.moved(RigidTransform(RotationMatrix(R_WO), p_WC - R_WO @ p_OC))


@dataclasses.dataclass(frozen=True)
class PairContact:
    """One loaded (or touching) pair at a program, in the world frame.

    Args:
        pair: row of the pair (capsules x objects, then palm rows x objects).
        chain: the digit, or ``palm``.
        link: 1-based link (0 for the palm).
        object: 0-based object index.
        normal_force_N: f_n = sum lambda.
        friction_N: the friction the hand applies on the object (3,).
        rolling_moment_Nm: M . b, the rolling moment the hand applies on the object about b.
        point_m: the contact point on the hand's surface (3,).
        object_point_m: the object's witness point (3,).
        normal: n, hand into object (3,).
        tangent: t (3,); b = t x n is the rolling axis.
        along_m: the point's distance along its link's segment from the joint (0 for the palm).
        gap_m: phi at the state the program was solved at.
        slip_m: the object's tangential displacement relative to the hand's point in the program (3,).
        mode: ``sticking``, ``sliding`` or ``separated``.
    """

    pair: int
    chain: str
    link: int
    object: int
    normal_force_N: float
    friction_N: np.ndarray
    rolling_moment_Nm: float
    point_m: np.ndarray
    object_point_m: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    along_m: float
    gap_m: float
    slip_m: np.ndarray
    mode: str

    @property
    def force_N(self) -> np.ndarray:
        """The whole force the hand applies on the object at this contact (3,)."""
        return self.normal_force_N * self.normal + self.friction_N


@dataclasses.dataclass(frozen=True)
class ProgramRecord:
    """One program of a closing: the drive, the state after it, its loaded contacts."""

    tensions_N: np.ndarray
    excursions_m: np.ndarray
    q_rad: np.ndarray
    step_rad: float
    contacts: tuple[PairContact, ...]
    corrected: bool


@dataclasses.dataclass(frozen=True, eq=False)
class RestState:
    """The rest state of a closing (the finest run), in the world frame.

    Args:
        q_rad: the joints at rest (mechanism order).
        tensions_N: per chain its final tension.
        contacts: the loaded contacts at rest (forces of the last program, geometry at rest).
        object_poses: per object (p, R) at rest.
        history: the finest run's programs.
        programs: programs of every run.
        release_programs: programs after releasing the free objects (finest run).
        held: free objects: whether they came to rest within the held displacement; None if none free.
        steps: ramp steps of the reported run.
        converged: the last two runs agree within the tolerance (True when no tolerance was asked).
        error_estimate_N: largest difference of a rest force between the last two runs (N; None: one run).
        at_limit: (joint index, reaction torque N m) of every joint at a limit at rest.
        residual_Nm: max |tau + sum J_H^T (-F) + limit reactions| over the joints at rest.
        object_residual_N: per free object |m g + sum F|.
        object_residual_Nm: per free object |sum (p - c) x F + M|.
        max_penetration_m: max(0, -phi) over every pair at rest.
        max_contact_gap_m: largest |phi| of a loaded contact at rest.
        corrected_programs: ramp programs whose exact Coulomb step was taken.
        solve_time_s: wall time of every run.
    """

    q_rad: np.ndarray
    tensions_N: np.ndarray
    contacts: tuple[PairContact, ...]
    object_poses: tuple[tuple[np.ndarray, np.ndarray], ...]
    history: tuple[ProgramRecord, ...]
    programs: int
    release_programs: int
    held: bool | None
    steps: int
    converged: bool
    error_estimate_N: float | None
    at_limit: tuple[tuple[int, float], ...]
    residual_Nm: float
    object_residual_N: tuple[float, ...]
    object_residual_Nm: tuple[float, ...]
    max_penetration_m: float
    max_contact_gap_m: float
    corrected_programs: int
    solve_time_s: float


@dataclasses.dataclass(frozen=True)
class _Pairs:
    """Every pair's geometry at one state; Jacobians only for the near ones."""

    gap_m: np.ndarray
    near: np.ndarray
    normals: np.ndarray        # (m, 3)
    tangents: np.ndarray       # (m, 3)
    J_rel: np.ndarray          # (m, 3, nvar)
    Jw_rel: np.ndarray         # (m, 3, nvar)
    J_hand: np.ndarray         # (m, 3, nvar)
    bitangents: np.ndarray     # n x t = -b (m, 3)
    p_hand: np.ndarray         # the hand's witness points (m, 3)
    p_object: np.ndarray       # the object's witness points (m, 3)
    along: np.ndarray          # the hand's witness along its capsule's segment (m,)
    in_plane: np.ndarray       # the relative motion has no b component: friction along t only (m,)
    generators: Callable[[], tuple[np.ndarray, np.ndarray]]   # the two below, computed when a program needs them

    @functools.cached_property
    def _directions(self) -> tuple[np.ndarray, np.ndarray]:
        return self.generators()

    @functools.cached_property
    def gap_rates(self) -> np.ndarray:
        """n^T J_rel per pair (m, nvar): the gaps' first order in the step, phi + gap_rates @ dv."""
        return np.einsum("mk,mkv->mv", self.normals, self.J_rel)

    @functools.cached_property
    def near_gaps(self) -> np.ndarray:
        """phi of the near pairs, 1 m for the others (finite: they take no part in the gaps' first order)."""
        return np.where(self.near, self.gap_m, 1.0)

    @property
    def force_directions(self) -> np.ndarray:
        """n + mu e per generator (m, g, 3)."""
        return self._directions[0]

    @property
    def moment_directions(self) -> np.ndarray:
        """w eta b per generator (m, g, 3)."""
        return self._directions[1]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (m, 3) arrays (numpy's cross is slow on small arrays)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _exp_so3(w: np.ndarray) -> np.ndarray:
    """The rotation by the vector w (angle |w| about w / |w|)."""
    angle = float(np.linalg.norm(w))
    if angle < 1e-15:
        return np.eye(3)
    return RotationMatrix(AngleAxis(angle, w / angle)).matrix()


def _tangents(normals: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Unit t per row: ``directions`` projected on the plane normal to n (another tangent where it is n)."""
    t = directions - np.einsum("ij,ij->i", directions, normals)[:, None] * normals
    norm = np.sqrt(np.einsum("ij,ij->i", t, t))
    for i in np.flatnonzero(norm < 1e-9):
        t[i] = np.cross(normals[i], [0.0, 0.0, 1.0] if abs(normals[i, 2]) < 0.9 else [1.0, 0.0, 0.0])
        norm[i] = np.linalg.norm(t[i])
    return t / norm[:, None]


class ContactSolver:
    """The quasi-static closing of a `Mechanism` on `SolverObject` s (see the module docstring).

    Builds the program once; `close` runs a closing (refined until converged).
    """

    def __init__(self, mechanism: Mechanism, objects: Sequence[SolverObject],
                 parameters: ContactParameters | None = None) -> None:
        self.mechanism = mechanism
        self.parameters = parameters = parameters or ContactParameters()
        if np.any(mechanism.stiffness_Nm_per_rad <= 0):
            raise InputError("the quasi-static closing needs a positive spring stiffness at every joint")
        self.plant = mechanism.plant
        self._context = self.plant.CreateDefaultContext()
        self._world = self.plant.world_frame()
        self._capsule_frames = [capsule.body.body_frame() for capsule in mechanism.capsules]
        self._positions = mechanism.open_positions.copy()
        self._nj = mechanism.num_joints
        self._capsule_radii = np.array([c.radius_m for c in mechanism.capsules], dtype=float)
        self._K = np.asarray(mechanism.stiffness_Nm_per_rad, dtype=float)
        # Per chain its tendon's moment arms over the joints (s_c = r_c^T q).
        self._chain_arms = np.array([np.where(mechanism.chain_index == c, mechanism.moment_arms_m, 0.0)
                                     for c in range(len(mechanism.chains))], dtype=float).reshape(-1, self._nj)
        self._q0 = np.asarray(mechanism.reference_rad, dtype=float)
        edges = parameters.cone_edges or (2 if mechanism.planar else 8)
        edges = edges if parameters.mu > 0 else 1
        angles = 2 * math.pi * np.arange(edges) / edges
        self._edge_cos, self._edge_sin = np.cos(angles), np.sin(angles)
        self._rolling = (-1.0, 1.0) if parameters.eta_m > 0 else (0.0,)
        self._generators = len(self._edge_cos) * len(self._rolling)
        self._num_objects_max = 0
        self.objects: tuple[SolverObject, ...] = ()
        self.set_objects(objects)
        self._solver = ClarabelSolver() if parameters.solver == "clarabel" else OsqpSolver()
        if not self._solver.available():
            raise SolverError(f"{parameters.solver} is not available in this drake build")
        self._options = SolverOptions()
        if parameters.solver == "clarabel":
            # Steps at rest are ~1e-9 rad; the default 1e-8 gaps would leave them unresolved.
            for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"):
                self._options.SetOption(ClarabelSolver.id(), name, 1e-12)
        else:
            for name, value in (("eps_abs", 1e-10), ("eps_rel", 1e-10), ("max_iter", 20000), ("polish", 1)):
                self._options.SetOption(OsqpSolver.id(), name, value)

    @property
    def event_driven(self) -> bool:
        """Whether the ramp is taken by exact Coulomb steps between events (programs only where they do
        not decide the modes): a tension drive with friction and without rolling resistance."""
        p = self.parameters
        return p.events and p.correct and p.drive == "tension" and p.mu > 0 and p.eta_m == 0

    @property
    def ramp_steps(self) -> int:
        """The ramp's equal increments of the first run (``steps``, or its default for this closing)."""
        if self.parameters.steps is not None:
            return self.parameters.steps
        return EVENT_STEPS if self.event_driven else PROGRAM_STEPS

    # -- objects ---------------------------------------------------------------------------------------

    def set_objects(self, objects: Sequence[SolverObject]) -> None:
        """Places (other) objects; the program is rebuilt only when their number or freedom changes."""
        objects = tuple(objects)
        layout = tuple((o.free, o.face_rows) for o in objects)
        rebuild = layout != tuple((o.free, o.face_rows) for o in self.objects) or not hasattr(self, "_program")
        self.objects = objects
        self._object_v = []
        for obj in objects:
            if obj.free:
                start = obj.body.floating_velocities_start_in_v()
                self._object_v.append(np.arange(start, start + 6))
        self._columns = np.concatenate([self.mechanism.v_index, *self._object_v]).astype(int) \
            if self._object_v else np.asarray(self.mechanism.v_index, dtype=int)
        self._nvar = len(self._columns)
        mech = self.mechanism
        palm_rows = 0 if mech.palm is None else max((o.face_rows for o in objects), default=0)
        self._palm_rows = palm_rows
        self._num_pairs = (len(mech.capsules) + palm_rows) * len(objects)
        smallest = min((o.size_m for o in objects), default=math.inf)
        self.trust_rad = self.parameters.trust_region_rad or min(0.05, smallest / max(mech.reach_m, 1e-9))
        self._poses = [(np.asarray(o.position_m, dtype=float).copy(), np.asarray(o.rotation, dtype=float).copy())
                       for o in objects]
        if rebuild:
            self._build_program()

    def _pair_owner(self, row: int) -> tuple[str, int, int]:
        """(chain or palm, link, object) of a pair row."""
        per_object = len(self.mechanism.capsules) + self._palm_rows
        obj, local = divmod(int(row), per_object)
        if local < len(self.mechanism.capsules):
            capsule = self.mechanism.capsules[local]
            return capsule.chain, capsule.link, obj
        return PALM, 0, obj

    # -- state and geometry ----------------------------------------------------------------------------

    def _set_state(self, q: np.ndarray) -> None:
        self._positions[self.mechanism.q_index] = q
        self.plant.SetPositions(self._context, self._positions)
        for obj, (p, R) in zip(self.objects, self._poses):
            if obj.free:
                self.plant.SetFreeBodyPose(self._context, obj.body, RigidTransform(RotationMatrix(R), p))

    def capsule_segments(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World end points A, B (k, 3) of every capsule's segment at ``q``."""
        self._set_state(q)
        return capsule_frames(self.plant, self._context, self.mechanism.capsules)[:2]

    def _near_m(self) -> float:
        mu, eta = self.parameters.mu, self.parameters.eta_m
        step = self.trust_rad * (self.mechanism.reach_m * (1 + mu) + eta * max(self._nj, 1))
        if self._object_v:
            step += 2 * self.parameters.object_trust_m * (1 + mu)
        return 2 * step + 1e-3

    def _pairs(self, q: np.ndarray) -> _Pairs:
        self._set_state(q)
        plant, context, mech = self.plant, self._context, self.mechanism
        world, frames, columns = self._world, self._capsule_frames, self._columns
        m, nvar, k = self._num_pairs, self._nvar, len(mech.capsules)
        near_m = self._near_m()
        gaps = np.full(m, np.inf)
        near = np.zeros(m, dtype=bool)
        normals, tangents = np.zeros((m, 3)), np.zeros((m, 3))
        p_hand, p_object, along = np.zeros((m, 3)), np.zeros((m, 3)), np.zeros(m)
        J_rel, Jw_rel, J_hand = np.zeros((m, 3, nvar)), np.zeros((m, 3, nvar)), np.zeros((m, 3, nvar))
        origins, ends, rotations = capsule_frames(plant, context, mech.capsules)
        axes = rotations[:, :, 0]
        row = 0
        for obj, (p, R) in zip(self.objects, self._poses):
            if k:
                batch = obj.capsule_distances(origins, ends, self._capsule_radii, p, R)
                rows = slice(row, row + k)
                gaps[rows] = batch.distance_m
                p_hand[rows], p_object[rows], normals[rows] = batch.p_hand_m, batch.p_object_m, batch.normal
                along[rows] = batch.along_m
                close = batch.distance_m < near_m
                indices = np.flatnonzero(close)
                if not np.all(batch.on_side[indices]):
                    capsule = mech.capsules[indices[~batch.on_side[indices]][0]]
                    raise InputError(f"the hand touches the end of {obj.name} ({capsule.chain} link "
                                     f"{capsule.link}): the solver models its side only; use a longer "
                                     "object or another pose")
                # The hand's witness points in their bodies' frames: p_BoC_B = R_WB^T (p_WC - p_WBo).
                points = [rotations[i].T @ (batch.p_hand_m[i] - origins[i]) for i in indices]
                if len(indices):
                    J_V = np.array([plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frames[i],
                                                                      p_BoC_B, world, world)
                                    for i, p_BoC_B in zip(indices, points)])[:, :, columns]
                    J_hand[row + indices] = J_V[:, 3:]
                    Jw_rel[row + indices] = -J_V[:, :3]
                if np.any(close):
                    tangents[row:row + k][close] = _tangents(batch.normal[close], axes[close])
                near[rows] = close
                row += k
            if mech.palm is not None:
                face = obj.face_distances(mech.palm, p, R)
                for j in range(self._palm_rows):
                    if j < len(face):
                        distance = face[j]
                        gaps[row] = distance.distance_m
                        p_hand[row], p_object[row] = distance.p_hand_m, distance.p_object_m
                        normals[row] = distance.normal
                        if distance.distance_m < near_m:
                            near[row] = True
                            tangents[row] = _tangents(distance.normal[None, :], np.array([[1.0, 0.0, 0.0]]))[0]
                    row += 1
            if obj.free:
                X_WO = plant.EvalBodyPoseInWorld(context, obj.body)
                R_OW, p_WO = X_WO.rotation().matrix().T, X_WO.translation()
                for r in range(row - k - self._palm_rows, row):
                    if near[r]:
                        J_V = plant.CalcJacobianSpatialVelocity(
                            context, JacobianWrtVariable.kV, obj.body.body_frame(), R_OW @ (p_object[r] - p_WO),
                            world, world)[:, self._columns]
                        J_rel[r] += J_V[3:]
                        Jw_rel[r] += J_V[:3]
        normals[~near] = 0.0
        J_rel[near] -= J_hand[near]
        bitangents = _cross(normals, tangents)
        # A pair whose relative motion has no component along b (a planar digit against a fixed
        # object) cannot load friction along b: statics leaves it undecided, so its cone is the
        # plane's, the edges' b components dropped (the program would spread its duals arbitrarily).
        along_b = np.linalg.norm(np.einsum("mk,mkv->mv", bitangents, J_rel), axis=1)
        along_t = np.linalg.norm(np.einsum("mk,mkv->mv", tangents, J_rel), axis=1)
        in_plane = near & (along_b <= 1e-12 + 1e-9 * along_t)
        def generators():
            return self._generator_directions(normals, tangents, np.where(in_plane[:, None], 0.0, bitangents))

        return _Pairs(gaps, near, normals, tangents, J_rel, Jw_rel, J_hand, bitangents, p_hand, p_object, along,
                      in_plane, generators)

    def _generator_directions(self, normals: np.ndarray, tangents: np.ndarray,
                              bitangents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n + mu e_k) (m, g, 3) and w eta b (m, g, 3) per generator (edge-major, rolling sign minor)."""
        mu, eta = self.parameters.mu, self.parameters.eta_m
        edges = (self._edge_cos[None, :, None] * tangents[:, None, :]
                 + self._edge_sin[None, :, None] * bitangents[:, None, :])
        force = normals[:, None, :] + mu * edges                                  # (m, e, 3)
        b = -_cross(normals, tangents)                                            # t x n
        w = np.asarray(self._rolling)
        force = np.repeat(force, len(w), axis=1)
        moment = np.tile(w, len(self._edge_cos))[None, :, None] * eta * b[:, None, :]
        return force, moment

    # -- the program (1)-(5) ---------------------------------------------------------------------------

    def _build_program(self) -> None:
        n = self._nvar
        prog = MathematicalProgram()
        self._dv = prog.NewContinuousVariables(n, "dv")
        self._cost = prog.AddQuadraticCost(np.eye(n), np.zeros(n), self._dv, is_convex=True)
        rows = self._num_pairs * self._generators
        self._rows = None
        if rows:
            self._rows = prog.AddLinearConstraint(np.zeros((rows, n)), np.full(rows, -np.inf),
                                                  np.full(rows, np.inf), self._dv)
        self._box = prog.AddBoundingBoxConstraint(-np.ones(n), np.ones(n), self._dv)
        self._tendon_rows, self._slacks = [], []
        if self.parameters.drive == "excursion":
            for c in range(len(self.mechanism.chains)):
                r = np.where(self.mechanism.chain_index == c, self.mechanism.moment_arms_m, 0.0)
                r = np.concatenate([r, np.zeros(n - self._nj)])
                if math.isfinite(self.parameters.stall_N):
                    slack = prog.NewContinuousVariables(1, f"stall_slack_{c}")
                    prog.AddLinearCost(np.array([self.parameters.stall_N]), 0.0, slack)
                    prog.AddBoundingBoxConstraint(0.0, np.inf, slack)
                    self._tendon_rows.append(prog.AddLinearConstraint(
                        np.concatenate([r, [1.0]])[None, :], [0.0], [np.inf], np.concatenate([self._dv, slack])))
                    self._slacks.append(slack)
                else:
                    self._tendon_rows.append(prog.AddLinearConstraint(r[None, :], [0.0], [np.inf], self._dv))
        self._program = prog

    def _object_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Block-diagonal M / h^2 of the free objects (6k x 6k, each (w, p)) and their weights (6k,)."""
        h = self.parameters.time_step_s
        blocks, weights = [], []
        for obj, (_, R) in zip(self.objects, self._poses):
            if not obj.free:
                continue
            M = np.zeros((6, 6))
            M[:3, :3] = R @ np.asarray(obj.inertia_kg_m2) @ R.T
            M[3:, 3:] = obj.mass_kg * np.eye(3)
            blocks.append(M / h ** 2)
            weights.append(np.concatenate([np.zeros(3), obj.mass_kg * np.asarray(self.parameters.gravity_m_per_s2)]))
        if not blocks:
            return np.zeros((0, 0)), np.zeros(0)
        k = len(blocks)
        M = np.zeros((6 * k, 6 * k))
        for i, block in enumerate(blocks):
            M[6 * i:6 * i + 6, 6 * i:6 * i + 6] = block
        return M, np.concatenate(weights)

    def applied(self, q: np.ndarray, tensions_N: np.ndarray) -> np.ndarray:
        """tau (nvar,): tendons, springs, the links' gravity; the free objects' weights."""
        mech = self.mechanism
        tau = np.zeros(self._nvar)
        tau[:self._nj] = mech.moment_arms_m * np.asarray(tensions_N)[mech.chain_index] - self._K * (q - self._q0)
        if self.parameters.gravity:
            self._set_state(q)
            tau[:self._nj] += self.plant.CalcGravityGeneralizedForces(self._context)[mech.v_index]
        if self._object_v:
            tau[self._nj:] = self._object_matrices()[1]
        return tau

    def _bounds(self, q: np.ndarray, objects_free: bool, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        mech, n, nj = self.mechanism, self._nvar, self._nj
        lower, upper = np.full(n, -scale * self.trust_rad), np.full(n, scale * self.trust_rad)
        lower[:nj] = np.maximum(lower[:nj], np.minimum(mech.lower_rad - q, 0.0))
        upper[:nj] = np.minimum(upper[:nj], np.maximum(mech.upper_rad - q, 0.0))
        column = nj
        for obj in self.objects:
            if not obj.free:
                continue
            box = self.parameters.object_trust_m if objects_free else 0.0
            lower[column:column + 3], upper[column:column + 3] = -box / obj.size_m, box / obj.size_m
            lower[column + 3:column + 6], upper[column + 3:column + 6] = -box, box
            column += 6
        return lower, upper

    def _solve(self, q: np.ndarray, pairs: _Pairs, tensions: np.ndarray, excursions: np.ndarray | None,
               objects_free: bool, damping: float, label: str):
        n, nj = self._nvar, self._nj
        Q = np.zeros((n, n))
        Q[:nj, :nj] = np.diag(self._K)
        if self._object_v:
            Q[nj:, nj:] = self._object_matrices()[0]
        Q *= 1.0 + damping
        drive = tensions if excursions is None else np.zeros(len(self.mechanism.chains))
        tau = self.applied(q, drive)
        self._cost.evaluator().UpdateCoefficients(Q, -tau)
        if self._rows is not None:
            force, moment = pairs.force_directions, pairs.moment_directions
            A = (np.einsum("mgk,mkv->mgv", force, pairs.J_rel)
                 + np.einsum("mgk,mkv->mgv", moment, pairs.Jw_rel)).reshape(-1, n)
            lower = np.repeat(-pairs.gap_m, self._generators)
            far = np.repeat(~pairs.near, self._generators)
            A[far] = 0.0
            lower[far] = -np.inf
            self._rows.evaluator().UpdateCoefficients(A, lower, np.full(len(lower), np.inf))
        lower_bound, upper_bound = self._bounds(q, objects_free)
        self._box.evaluator().set_bounds(lower_bound, upper_bound)
        if excursions is not None:
            mech = self.mechanism
            for c, row in enumerate(self._tendon_rows):
                r = np.where(mech.chain_index == c, mech.moment_arms_m, 0.0)
                needed = float(excursions[c] - r @ q)
                coefficients = np.concatenate([r, np.zeros(n - nj)])
                if self._slacks:
                    coefficients = np.concatenate([coefficients, [1.0]])
                row.evaluator().UpdateCoefficients(coefficients[None, :], [needed], [np.inf])
        result = self._solver.Solve(self._program, None, self._options)
        if not result.is_success() and self._rows is not None and np.any(pairs.near & (pairs.gap_m < 0)):
            # A penetrating link that moves nearly along the object's surface (a finger along a box's
            # side) cannot lift off by the relaxation's mu |slip|: the program without the penetrations
            # (the step dv = 0 is then feasible; the exact steps push the link out).
            self._rows.evaluator().UpdateLowerBound(np.where(far, -np.inf, np.maximum(lower, 0.0)))
            result = self._solver.Solve(self._program, None, self._options)
        if not result.is_success() and self.parameters.solver == "clarabel":
            # Clarabel's tight gaps (1e-12) can stall on a nearly degenerate program: its defaults then.
            result = self._solver.Solve(self._program, None, SolverOptions())
        if not result.is_success():
            touching = [self._pair_owner(row) for row in np.flatnonzero(pairs.near & (pairs.gap_m < 1e-6))]
            names = ", ".join(f"{chain} link {link}" if chain != PALM else PALM for chain, link, _ in touching)
            where = (f" with {names} touching {self.objects[touching[0][2]].name} (a link pressing an edge of the "
                     "object while it moves along the object's face has no well-posed step); move the object by a few "
                     "mm or change its size" if touching else "; try more steps or a smaller trust region")
            raise SolverError(f"the quasi-static program of {label} failed: {self._solver.solver_id().name()} "
                              f"returned {result.get_solution_result().name}{where}")
        dv = result.GetSolution(self._dv)
        duals = np.zeros((self._num_pairs, self._generators))
        if self._rows is not None:
            duals = np.maximum(result.GetDualSolution(self._rows), 0.0).reshape(duals.shape)
        box_duals = result.GetDualSolution(self._box)
        if excursions is not None:
            tensions = np.array([max(float(result.GetDualSolution(row)[0]), 0.0) for row in self._tendon_rows])
        return dv, duals, box_duals, np.asarray(tensions, dtype=float), Q, tau, (lower_bound, upper_bound)

    # -- contacts of a program -------------------------------------------------------------------------

    def _contacts(self, pairs: _Pairs, duals: np.ndarray, dv: np.ndarray | None,
                  corrected: dict | None = None) -> list[PairContact]:
        """The contacts of a program: from its duals, or from the exact step's forces (``corrected``)."""
        mu = self.parameters.mu
        bitangents = pairs.bitangents
        if corrected is None:   # (the generators only for a program's duals)
            force, moment = pairs.force_directions, pairs.moment_directions
            loaded = duals.sum(axis=1) > FORCE_TOLERANCE_N
        else:
            loaded = np.zeros(len(pairs.near), dtype=bool)
            loaded[list(corrected)] = True
        contacts = []
        for row in np.flatnonzero(pairs.near & (loaded | (pairs.gap_m <= 1e-9))):
            if corrected is not None:
                F, rolling, mode = corrected.get(row, (np.zeros(3), 0.0, "separated"))
                f_n = float(F @ pairs.normals[row])
            else:
                f_n = float(duals[row].sum())
                F = duals[row] @ force[row]
                rolling = float((duals[row] @ moment[row]) @ -bitangents[row])
                mode = None
            if f_n <= FORCE_TOLERANCE_N and pairs.gap_m[row] > 1e-9:
                continue
            friction = F - f_n * pairs.normals[row]
            if f_n <= FORCE_TOLERANCE_N:
                mode = "separated"
            elif mode is None:   # from the duals: on the cone's boundary (within EDGE_TOLERANCE) or inside
                mode = "sliding" if mu == 0 or np.linalg.norm(friction) >= (1 - EDGE_TOLERANCE) * self._cone_boundary(
                    pairs, row, friction, f_n) else "sticking"
            chain, link, obj = self._pair_owner(row)
            slip = (pairs.J_rel[row] @ dv) if dv is not None else np.zeros(3)
            slip = slip - (slip @ pairs.normals[row]) * pairs.normals[row]
            contacts.append(PairContact(
                pair=int(row), chain=chain, link=link, object=obj, normal_force_N=f_n, friction_N=friction,
                rolling_moment_Nm=rolling, point_m=pairs.p_hand[row].copy(),
                object_point_m=pairs.p_object[row].copy(), normal=pairs.normals[row].copy(),
                tangent=pairs.tangents[row].copy(), along_m=float(pairs.along[row]), gap_m=float(pairs.gap_m[row]),
                slip_m=slip, mode=mode))
        return contacts

    # -- the exact Coulomb step in the program's modes (7) ---------------------------------------------

    def _corrected_step(self, pairs: _Pairs, duals: np.ndarray, dv: np.ndarray, Q: np.ndarray, tau: np.ndarray,
                        bounds: tuple[np.ndarray, np.ndarray], kept: dict | None = None):
        """The exact Coulomb step (7) from the program's modes, or from ``kept`` (row -> (mode, friction
        direction, slip so far), the modes of an earlier step): (step, per loaded pair (F, rolling moment,
        mode), the bounds' duals, the modes), or None. An inconsistent mode is switched (sticking past its
        cone -> sliding, sliding with the slip along its friction -> sticking, pulling -> separated, a
        penetrating pair -> sticking) and the system solved again, up to MODE_SWITCHES times."""
        mu = self.parameters.mu
        if kept is None:
            loaded = [row for row in np.flatnonzero(pairs.near) if duals[row].sum() > FORCE_TOLERANCE_N]
            # Only a sliding (or rolling) contact lifts off in the program: with none, its step is exact.
            if not any(self._on_edge(pairs, duals, row) for row in loaded):
                return None
            modes = {}
            for row in loaded:
                f_n = float(duals[row].sum())
                friction = duals[row] @ pairs.force_directions[row] - f_n * pairs.normals[row]
                if mu > 0 and np.linalg.norm(friction) < (1 - 1e-4) * self._cone_boundary(pairs, row, friction, f_n):
                    modes[row] = ("sticking", None, np.zeros(3))
                else:
                    norm = float(np.linalg.norm(friction))
                    modes[row] = ("sliding", friction / norm if norm > 0 else np.zeros(3), np.zeros(3))
            rolling = {row: (float((duals[row] @ pairs.moment_directions[row]) @ -pairs.bitangents[row]),
                             float(duals[row].sum())) for row in loaded}
        else:
            if any(not pairs.near[row] for row in kept) or self.parameters.eta_m > 0:
                return None
            modes, rolling = dict(kept), {}
        for _ in range(MODE_SWITCHES):
            outcome = self._exact_step(pairs, dv, Q, tau, bounds, modes, rolling)
            if outcome is None or outcome[0] == "exact":
                return None if outcome is None else outcome[1:]
            modes = outcome[1]
        return None

    def _exact_step(self, pairs: _Pairs, dv: np.ndarray, Q: np.ndarray, tau: np.ndarray,
                    bounds: tuple[np.ndarray, np.ndarray], modes: dict, rolling: dict):
        """One solve of (7) in ``modes``: ("exact", step, forces, bound duals, modes), ("switch", modes) or None.
        The variables the program's step ``dv`` left at a bound are held there."""
        lower, upper = bounds
        tight = 1e-12 + 1e-9 * np.abs(dv)
        fixed = np.flatnonzero((np.abs(dv - lower) <= tight) | (np.abs(dv - upper) <= tight) | (lower == upper))
        at_lower = np.abs(dv - lower) <= np.abs(dv - upper)
        system = self._mode_system(pairs, Q, bounds, modes, rolling, fixed, at_lower[fixed])
        if system is None:
            return None
        solution = self._mode_solve(system, tau[:, None])
        return None if solution is None else self._mode_outcome(pairs, system, solution[:, 0], modes)

    def _mode_system(self, pairs: _Pairs, Q: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], modes: dict,
                     rolling: dict, fixed: np.ndarray, at_lower: np.ndarray, slips: dict | None = None) -> dict | None:
        """The square system (7) in ``modes``, the variables ``fixed`` held at their lower (``at_lower``) or
        upper bound; None where the modes do not give one (a rolling contact neither locked nor riding).
        ``slips``: per sticking row the slip its point accumulated, undone by the step (9)."""
        slips = slips or {}
        mu, eta = self.parameters.mu, self.parameters.eta_m
        n, planar = self._nvar, self.mechanism.planar and not self._object_v
        bitangents = pairs.bitangents
        lower, upper = bounds
        blocks_eq, blocks_rhs = [], []      # constraint rows on dv
        columns = []                        # generalised-force columns of the unknown forces
        kinds = []                          # per contact: (row, mode, column slice, basis or direction)
        rolling_kinds = {}                  # per contact with eta: ("locked", column) or ("riding", sign)
        for row, (mode, direction, _) in modes.items():
            normal = pairs.normals[row]
            b = -bitangents[row]
            start = len(columns)
            if mode == "sticking":
                # The points do not move relative to each other; the force (in the basis n, t and,
                # off the plane, b) is free.
                basis = np.array([normal, pairs.tangents[row]] + ([] if planar or pairs.in_plane[row]
                                                                  else [bitangents[row]]))
                rows = basis @ pairs.J_rel[row]
                blocks_eq.append(rows)
                slip = slips.get(row)
                blocks_rhs.append(np.concatenate([[-pairs.gap_m[row]], np.zeros(len(basis) - 1) if slip is None
                                                  else basis[1:] @ slip]))   # J_rel: object minus hand
                columns += list(rows)
                kinds.append((row, "sticking", slice(start, start + len(basis)), basis))
            else:
                # Sliding: no lift-off; the friction on its cone's edge along the (kept) direction,
                # moved into the current tangent plane.
                direction = direction - (direction @ normal) * normal
                norm = float(np.linalg.norm(direction))
                direction = direction / norm if norm > 0 else direction
                blocks_eq.append(normal[None, :] @ pairs.J_rel[row])
                blocks_rhs.append(np.array([-pairs.gap_m[row]]))
                columns.append(pairs.J_rel[row].T @ (normal + mu * direction))
                kinds.append((row, "sliding", slice(start, start + 1), direction))
            if eta > 0:
                # The program's rolling moment and normal force: inside its bound the rolling is locked.
                moment, program_f_n = rolling.get(row, (0.0, 0.0))
                if abs(moment) < (1 - 1e-4) * eta * program_f_n:
                    blocks_eq.append(b[None, :] @ pairs.Jw_rel[row])
                    blocks_rhs.append(np.zeros(1))
                    columns.append(pairs.Jw_rel[row].T @ b)
                    rolling_kinds[row] = ("locked", len(columns) - 1)
                elif mode == "sliding":
                    # The rolling moment rides on the normal force: add it to that contact's column.
                    sign = math.copysign(1.0, moment)
                    columns[start] = columns[start] + eta * sign * (pairs.Jw_rel[row].T @ b)
                    rolling_kinds[row] = ("riding", sign)
                else:
                    return None
        k, nf = len(columns), len(fixed)
        if sum(block.shape[0] for block in blocks_eq) != k:
            return None
        size = n + k + nf
        S = np.zeros((size, size))
        rhs = np.zeros(size)
        S[:n, :n] = Q
        if k:
            S[:n, n:n + k] = -np.column_stack(columns)
            S[n:n + k, :n] = np.vstack(blocks_eq)
            rhs[n:n + k] = np.concatenate(blocks_rhs)
        S[fixed, n + k + np.arange(nf)] = -1.0
        S[n + k + np.arange(nf), fixed] = 1.0
        rhs[n + k:] = np.where(at_lower, lower[fixed], upper[fixed])
        return {"S": S, "rhs": rhs, "n": n, "k": k, "fixed": fixed, "at_lower": at_lower, "kinds": kinds,
                "rolling_kinds": rolling_kinds, "bounds": bounds}

    def _anchors(self, pairs: _Pairs, rows) -> dict:
        """Per capsule row: (its body, the hand's contact point in the body frame, the object's point)."""
        anchors = {}
        per_object = len(self.mechanism.capsules) + self._palm_rows
        for row in rows:
            local = int(row) % per_object
            if local >= len(self.mechanism.capsules) or self.objects[int(row) // per_object].free:
                continue   # the palm does not move; a held object's own points are not tracked
            body = self.mechanism.capsules[local].body
            X_WB = self.plant.EvalBodyPoseInWorld(self._context, body)
            anchors[int(row)] = (body, X_WB.inverse() @ pairs.p_hand[row], pairs.p_object[row].copy())
        return anchors

    def _measure_slips(self, state: dict, pairs: _Pairs) -> None:
        """After an exact step: the slip of each sticking contact's material points (9), accumulated while
        it sticks (second order in the step: the no-slip condition (7) is linearised)."""
        anchors, slips, modes = state.get("anchors", {}), state.get("stick_slips", {}), state["modes"]
        measured = {}
        for row, (body, p_B, p_object) in anchors.items():
            if modes.get(row, (None,))[0] != "sticking" or not pairs.near[row]:
                continue
            moved = self.plant.EvalBodyPoseInWorld(self._context, body) @ p_B - p_object
            normal = pairs.normals[row]
            measured[row] = slips.get(row, np.zeros(3)) + moved - (moved @ normal) * normal
        state["stick_slips"] = measured

    @staticmethod
    def _mode_solve(system: dict, tau: np.ndarray) -> np.ndarray | None:
        """Solutions (size, c) of the system for c generalised forces ``tau`` (n, c); None if it has none."""
        S, n = system["S"], system["n"]
        rhs = np.repeat(system["rhs"][:, None], tau.shape[1], axis=1)
        rhs[:n] = tau
        try:
            solution = np.linalg.solve(S, rhs)
        except np.linalg.LinAlgError:
            # Singular: forces the statics does not decide.
            solution = np.linalg.lstsq(S, rhs, rcond=1e-12)[0]
        if not np.all(np.isfinite(solution)) or np.max(np.abs(S @ solution - rhs)) > 1e-9 * (1 + np.max(np.abs(rhs))):
            return None
        return solution

    def _mode_values(self, pairs: _Pairs, system: dict, solution: np.ndarray):
        """Per contact of the system (row, mode, f_n, the force F (3,), its slip in the step (3,), the basis
        or friction direction), and the step."""
        n, k = system["n"], system["k"]
        step, forces = solution[:n], solution[n:n + k]
        mu = self.parameters.mu
        values = []
        for row, mode, where, basis in system["kinds"]:
            normal = pairs.normals[row]
            slip = pairs.J_rel[row] @ step
            slip = slip - (slip @ normal) * normal
            if mode == "sticking":
                F = forces[where] @ basis
                f_n = float(F @ normal)
            else:
                f_n = float(forces[where][0])
                F = f_n * (normal + mu * basis)
            values.append((row, mode, f_n, F, slip, basis))
        return values, step

    def _mode_outcome(self, pairs: _Pairs, system: dict, solution: np.ndarray, modes: dict, reversal: bool = True):
        """Consistency of a solution of (7) in ``modes``, and the forces they give: ("exact", step, forces,
        bound duals, modes), ("switch", modes) with the inconsistent modes switched, or None. Without
        ``reversal`` a sliding contact's slip is not checked (`_first_event` checks its rate)."""
        mu, eta = self.parameters.mu, self.parameters.eta_m
        n, k, fixed, at_lower = system["n"], system["k"], system["fixed"], system["at_lower"]
        lower, upper = system["bounds"]
        forces, reactions = solution[n:n + k], solution[n + k:]
        values, step = self._mode_values(pairs, system, solution)
        rolling_kinds = system["rolling_kinds"]
        result, switched, changed = {}, dict(modes), False
        for row, mode, f_n, F, slip, basis in values:
            normal = pairs.normals[row]
            slip = slip + modes[row][2]
            if f_n < -FORCE_TOLERANCE_N:
                del switched[row]
                changed = True
                continue
            if mode == "sticking":
                friction = F - f_n * normal
                if mu == 0 or np.linalg.norm(friction) > mu * f_n * (1 + 1e-6) + FORCE_TOLERANCE_N:
                    norm = float(np.linalg.norm(friction))
                    switched[row] = ("sliding", friction / norm if norm > 0 else np.zeros(3), modes[row][2])
                    changed = True
                    continue
            # The slip since the modes were set opposes the friction (a Newton iteration at rest
            # may undo part of the drive's last increment: its linearisation error, not a reversal).
            elif reversal and mu > 0 and float(basis @ slip) > 1e-9 * (1 + np.linalg.norm(slip)) \
                    and np.linalg.norm(slip) > 1e-12:
                switched[row] = ("sticking", None, modes[row][2])
                changed = True
                continue
            moment = 0.0
            if row in rolling_kinds:
                kind, value = rolling_kinds[row]
                moment = float(forces[value]) if kind == "locked" else value * eta * f_n
                if kind == "locked" and abs(moment) > eta * max(f_n, 0.0) * (1 + 1e-6) + 1e-12:
                    return None
            result[row] = (F, moment, mode)
            switched[row] = (mode, basis if mode == "sliding" else None, slip)
        # Pairs outside the system must not penetrate.
        gaps = pairs.near_gaps + pairs.gap_rates @ step
        for row in np.flatnonzero(pairs.near & (gaps < -1e-9)):
            if row not in modes:
                switched[row] = ("sticking", None, np.zeros(3))
                changed = True
        if changed:
            return "switch", switched
        # Bounds: the step stays inside, the reactions push inward.
        if np.any(step < lower - 1e-9) or np.any(step > upper + 1e-9):
            return None
        for j, var in enumerate(fixed):
            if lower[var] == upper[var]:
                continue
            if (at_lower[j] and reactions[j] < -1e-9) or (not at_lower[j] and reactions[j] > 1e-9):
                return None
        bound_duals = np.zeros(n)
        bound_duals[fixed] = reactions
        return "exact", step, result, bound_duals, switched

    def _on_edge(self, pairs: _Pairs, duals: np.ndarray, row: int) -> bool:
        """Whether a loaded pair's friction (or rolling moment) is on its cone's boundary."""
        f_n = float(duals[row].sum())
        F = duals[row] @ pairs.force_directions[row]
        friction = F - f_n * pairs.normals[row]
        if np.linalg.norm(friction) >= (1 - 1e-4) * self._cone_boundary(pairs, row, friction, f_n):
            return True
        if self.parameters.eta_m > 0:
            rolling = float((duals[row] @ pairs.moment_directions[row]) @ -pairs.bitangents[row])
            return abs(rolling) >= (1 - 1e-4) * self.parameters.eta_m * f_n
        return False

    def _cone_boundary(self, pairs: _Pairs, row: int, friction: np.ndarray, f_n: float) -> float:
        mu, edges_count = self.parameters.mu, len(self._edge_cos)
        if edges_count == 2:
            return mu * f_n
        bitangent = pairs.bitangents[row]
        angle = math.atan2(float(friction @ bitangent), float(friction @ pairs.tangents[row]))
        sector = 2 * math.pi / edges_count
        middle = (math.floor(angle / sector) + 0.5) * sector
        return mu * f_n * math.cos(sector / 2) / math.cos(angle - middle)

    # -- exact steps between events ----------------------------------------------------------------------

    def _program_modes(self, pairs: _Pairs, duals: np.ndarray) -> dict:
        """The modes of a program's loaded contacts (row -> (mode, friction direction, slip so far))."""
        modes = {}
        for row in np.flatnonzero(pairs.near):
            f_n = float(duals[row].sum())
            if f_n <= FORCE_TOLERANCE_N:
                continue
            friction = duals[row] @ pairs.force_directions[row] - f_n * pairs.normals[row]
            norm = float(np.linalg.norm(friction))
            if self.parameters.mu > 0 and norm < (1 - 1e-4) * self._cone_boundary(pairs, row, friction, f_n):
                modes[row] = ("sticking", None, np.zeros(3))
            else:
                modes[row] = ("sliding", friction / norm if norm > 0 else np.zeros(3), np.zeros(3))
        return modes

    def _mode_step(self, state: dict, q: np.ndarray, pairs: _Pairs, target: np.ndarray):
        """The exact Coulomb step (7) in the modes of the state's last step, from its drive towards
        ``target`` and stopped at the first event (8); an event at the step's start switches its mode
        (up to MODE_SWITCHES times). (step, forces, bound duals, modes for the next step, the drive
        reached, bounds), or None where it does not apply (a program decides then)."""
        modes = state.get("modes")
        if modes is None or any(not pairs.near[row] for row in modes):
            return None
        mech, nj = self.mechanism, self._nj
        drive = state["drive"]
        n = self._nvar
        Q = np.zeros((n, n))
        Q[:nj, :nj] = np.diag(self._K)
        if self._object_v:
            Q[nj:, nj:] = self._object_matrices()[0]
        scale = state.get("box_scale", EXACT_TRUST_SCALE)
        slips = state.setdefault("stick_slips", {})
        # The sticking contacts' points on the hand (body frame) and the object, to measure their slip (9).
        state["anchors"] = self._anchors(pairs, [row for row, (mode, _, _) in modes.items() if mode == "sticking"])
        bounds = self._bounds(q, objects_free=False, scale=scale)
        lower, upper = bounds
        # Held objects and the joints at a limit are held there (a pulling stop sends the step to a program).
        at_lower = np.abs(lower) <= np.abs(upper)
        fixed = np.flatnonzero((lower == upper) | (np.minimum(np.abs(lower), np.abs(upper)) <= 1e-15))
        tau_a = self.applied(q, drive)
        tau_b = tau_a.copy()
        tau_b[:nj] += mech.moment_arms_m * (np.asarray(target) - drive)[mech.chain_index]
        modes = dict(modes)
        pending = state.get("event")
        if pending is not None:
            # Newton iterations at the event: the equilibrium in the old modes with the event's condition
            # (its drive free), so that what the new modes keep (a sticking contact's point) is exact.
            system = self._mode_system(pairs, Q, bounds, modes, {}, fixed, at_lower[fixed], slips)
            if system is not None:
                system["box"] = scale * self.trust_rad
            solutions = None if system is None else self._mode_solve(system, np.column_stack([tau_a, tau_b]))
            if solutions is None:
                return None
            h_a, h_b = self._event_condition(pairs, system, solutions, pending)
            theta = 0.0 if h_a == h_b else float(np.clip(h_a / (h_a - h_b), -1.0, 1.0))
            # Another pair that closes before it (two contacts closing together): the earlier is the event.
            _, step_a = self._mode_values(pairs, system, solutions[:, 0])
            _, step_b = self._mode_values(pairs, system, solutions[:, 1])
            gaps_a, gaps_b = pairs.near_gaps + pairs.gap_rates @ step_a, pairs.near_gaps + pairs.gap_rates @ step_b
            for row in np.flatnonzero(pairs.near & (gaps_a + theta * (gaps_b - gaps_a) < -1e-9)):
                if row in modes or (pending[0] == "new" and row == pending[1]):
                    continue
                g_a, g_b = gaps_a[row], gaps_b[row]
                if g_a != g_b:
                    earlier = float(np.clip(g_a / (g_a - g_b), -1.0, 1.0))
                    if earlier < theta:
                        theta, pending = earlier, ("new", int(row))
                        state["event"] = pending
            solution = solutions[:, 0] + theta * (solutions[:, 1] - solutions[:, 0])
            outcome = self._mode_outcome(pairs, system, solution, modes, reversal=False)
            if outcome is None or outcome[0] != "exact":
                return None
            _, step, forces, bound_duals, switched = outcome
            state["event_iterations"] += 1
            if float(np.max(np.abs(step[:nj]), initial=0.0)) <= EVENT_STEP_rad or state["event_iterations"] >= 8:
                state["event"] = None
                switched = self._switch(switched, pending, pairs, system, solution)
            return step, forces, bound_duals, switched, drive + theta * (np.asarray(target) - drive), bounds
        switches = 0
        closing = None
        for _ in range(RULE_SWITCHES + 1):
            system = self._mode_system(pairs, Q, bounds, modes, {}, fixed, at_lower[fixed], slips)
            if system is not None:
                system["box"] = scale * self.trust_rad
            if system is None:
                return None
            solutions = self._mode_solve(system, np.column_stack([tau_a, tau_b]))
            if solutions is None:
                return None
            theta, event = self._first_event(pairs, system, solutions, modes)
            if event is not None and theta <= 1e-9 and event[0] == "separate" and closing is not None \
                    and closing[3] == event[1]:
                # A pair the state's own correction (theta = 0) drives into the object and that pulls once in
                # contact: the correction, linearised far from where it ends (after a step that overshot), is
                # taken up to that pair's contact, and linearised again there.
                system, solutions, modes, row = closing
                _, step_a = self._mode_values(pairs, system, solutions[:, 0])
                gap_a = float(pairs.gap_m[row] + pairs.gap_rates[row] @ step_a)
                if not pairs.gap_m[row] > 0 > gap_a:
                    return None
                solution = solutions[:, 0].copy()
                solution[:system["n"]] *= (1 - 1e-6) * pairs.gap_m[row] / (pairs.gap_m[row] - gap_a)
                outcome = self._mode_outcome(pairs, system, solution, modes, reversal=False)
                if outcome is None or outcome[0] != "exact":
                    return None
                _, step, forces, bound_duals, switched = outcome
                return step, forces, bound_duals, switched, drive.copy(), bounds
            if event is not None and theta <= 1e-9:
                if event[0] in ("box", "limit") or switches == RULE_SWITCHES:
                    return None
                if event[0] == "new":
                    closing = (system, solutions, modes, event[1])
                modes = self._switch(modes, event)
                switches += 1
                continue
            solution = solutions[:, 0] + theta * (solutions[:, 1] - solutions[:, 0])
            outcome = self._mode_outcome(pairs, system, solution, modes, reversal=False)
            if outcome is None or outcome[0] != "exact":
                return None
            _, step, forces, bound_duals, switched = outcome
            reached = target if event is None else drive + theta * (np.asarray(target) - drive)
            if event is not None and event[0] != "box":
                state["event"], state["event_iterations"] = event, 0
            return step, forces, bound_duals, switched, reached, bounds
        return None

    def _event_condition(self, pairs: _Pairs, system: dict, solutions: np.ndarray, event: tuple) -> tuple[float, float]:
        """The event's condition (zero at the event) at the two solutions of `_mode_step`."""
        kind, index = event[0], event[1]
        values = []
        for column in range(2):
            contacts, step = self._mode_values(pairs, system, solutions[:, column])
            if kind == "new":
                values.append(float(pairs.gap_m[index] + pairs.normals[index] @ (pairs.J_rel[index] @ step)))
            elif kind == "limit":
                lower, upper = system["bounds"]
                high = abs(upper[index] - step[index]) < abs(lower[index] - step[index])
                bound = upper[index] if high else lower[index]
                values.append(float(bound - step[index]))
            else:
                row, _, f_n, F, _, _ = next(c for c in contacts if c[0] == index)
                friction = F - f_n * pairs.normals[row]
                values.append(f_n if kind == "separate" else self.parameters.mu * f_n - float(np.linalg.norm(friction)))
        return values[0], values[1]

    def _switch(self, modes: dict, event: tuple, pairs: _Pairs | None = None, system: dict | None = None,
                solution: np.ndarray | None = None) -> dict:
        """``modes`` after ``event``: a new contact sticks, a separating one leaves, a sticking one at its
        cone's edge slides along its friction (at ``solution`` when given), a sliding one whose slip would
        reverse sticks."""
        modes = dict(modes)
        kind, row = event[0], event[1]
        if kind == "new":
            modes[row] = ("sticking", None, np.zeros(3))
        elif kind == "separate":
            modes.pop(row, None)
        elif kind == "slide":
            direction = event[2]
            if solution is not None:
                _, _, f_n, F, _, _ = next(c for c in self._mode_values(pairs, system, solution)[0] if c[0] == row)
                friction = F - f_n * pairs.normals[row]
                if np.linalg.norm(friction) > 0:
                    direction = friction / np.linalg.norm(friction)
            modes[row] = ("sliding", direction, modes[row][2])
        elif kind == "stick":
            modes[row] = ("sticking", None, modes[row][2])
        return modes

    def _first_event(self, pairs: _Pairs, system: dict, solutions: np.ndarray, modes: dict):
        """The first event (8) of the step affine in the drive's fraction theta between the solutions at
        the state's drive (theta = 0) and at the target (theta = 1): (theta, event) with event one of
        ("new", row), ("separate", row), ("slide", row, direction), ("stick", row), ("limit" | "box",
        variable), or (1, None) without one."""
        mu = self.parameters.mu
        values_a, step_a = self._mode_values(pairs, system, solutions[:, 0])
        values_b, step_b = self._mode_values(pairs, system, solutions[:, 1])
        best_theta, best = 1.0, None

        def crossing(g_a: float, g_b: float) -> float:
            """theta where the affine g (>= 0 allowed) turns negative, g_b < 0."""
            return 0.0 if g_a <= 0 else g_a / (g_a - g_b)

        events = []
        for (row, mode, f_a, F_a, s_a, basis), (_, _, f_b, F_b, s_b, _) in zip(values_a, values_b):
            normal = pairs.normals[row]
            if f_b < -FORCE_TOLERANCE_N:
                events.append((crossing(f_a, f_b), ("separate", row), f_b))
            if mode == "sticking":
                r_a, r_b = F_a - f_a * normal, F_b - f_b * normal
                if np.linalg.norm(r_b) > mu * f_b * (1 + 1e-6) + FORCE_TOLERANCE_N:
                    theta = _cone_crossing(mu, f_a, r_a, f_b, r_b)
                    # The friction it slides with: at the crossing, or at the target for an event at the start
                    # (where the force is the residual's, not the drive's).
                    friction = r_a + theta * (r_b - r_a) if theta > 1e-9 else r_b
                    events.append((theta, ("slide", row, friction / max(float(np.linalg.norm(friction)), 1e-300)), 0.0))
            else:
                # The drive's slip rate along the friction: the contact sticks from the step's start. (The
                # slip at theta = 0, and at rest, is the Newton iteration's correction of the last step's
                # linearisation, not a motion: it does not decide a mode.)
                rate = s_b - s_a
                if float(basis @ rate) > 1e-9 * (1 + np.linalg.norm(rate)) and np.linalg.norm(rate) > 1e-12:
                    events.append((0.0, ("stick", row), 0.0))
        gaps_a, gaps_b = pairs.near_gaps + pairs.gap_rates @ step_a, pairs.near_gaps + pairs.gap_rates @ step_b
        for row in np.flatnonzero(pairs.near & (gaps_b < -1e-9)):
            if row not in modes:
                events.append((crossing(float(gaps_a[row]), float(gaps_b[row])), ("new", int(row)), 0.0))
        lower, upper = system["bounds"]
        box = system.get("box", self.trust_rad)
        free = np.ones(len(lower), dtype=bool)
        free[system["fixed"]] = False
        for var in np.flatnonzero(free & ((step_b > upper + 1e-12) | (step_b < lower - 1e-12))):
            high = step_b[var] > upper[var]
            bound = upper[var] if high else lower[var]
            g_a, g_b = ((bound - step_a[var], bound - step_b[var]) if high
                        else (step_a[var] - bound, step_b[var] - bound))
            kind = "box" if var >= self._nj or abs(bound) >= box * (1 - 1e-12) else "limit"
            events.append((crossing(g_a, g_b), (kind, int(var)), 0.0))
        # The first; of events together (at the step's start) a separation first, the most pulling one
        # (a contact just added that pulls leaves before it drags the others off), then the others.
        order = {"separate": 0, "slide": 1, "stick": 2, "limit": 3, "new": 4, "box": 5}
        if events:
            theta, event, _ = min(events, key=lambda e: (max(e[0], 0.0), order[e[1][0]], e[2]))
            if theta < best_theta:
                best_theta, best = theta, event
        return min(max(best_theta, 0.0), 1.0), best


    # -- iterations ------------------------------------------------------------------------------------

    def _unbalanced(self, dv: np.ndarray, damping: float) -> tuple[float, float]:
        """(max |K dq| in N m, the free objects' largest unbalanced force, torques / size, in N)."""
        nj, scale = self._nj, 1.0 + damping
        torque = scale * float(np.max(np.abs(self._K * dv[:nj]))) if nj else 0.0
        if not self._object_v:
            return torque, 0.0
        wrench = scale * self._object_matrices()[0] @ dv[nj:]
        force = 0.0
        column = 0
        for obj in self.objects:
            if obj.free:
                w = wrench[column:column + 6]
                force = max(force, float(np.max(np.abs(w[3:]))), float(np.max(np.abs(w[:3]))) / obj.size_m)
                column += 6
        return torque, force

    def _move(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        column = self._nj
        for index, obj in enumerate(self.objects):
            if obj.free:
                p, R = self._poses[index]
                self._poses[index] = (p + dv[column + 3:column + 6], _exp_so3(dv[column:column + 3]) @ R)
                column += 6
        return q + dv[:self._nj]

    def _iterate(self, state, budget: int, *, at_rest: bool, objects_free: bool, label: str, watch=None):
        """Programs until the trust box stops binding (a ramp step) or at rest (or ``watch`` says given up)."""
        parameters = self.parameters
        q, pairs, tensions, excursions = state["q"], state["pairs"], state["tensions"], state["excursions"]
        previous = previous_rho = None
        previous_scale, previous_exact = 1.0, False
        event_previous, event_scale, event_gain, previous_gain = None, 1.0, None, None
        damping = 0.0
        kept_modes = None
        fast = self.event_driven and excursions is None and not objects_free
        if fast and state.get("modes"):
            # The slip a sliding contact may not reverse is counted from the increment's start.
            state["modes"] = {row: (mode, direction, np.zeros(3)) for row, (mode, direction, _) in
                              state["modes"].items()}
        for _ in range(budget):
            saved = (q, pairs, state["modes"], state["drive"], state.get("event"), state.get("event_iterations"))
            box_scale = state.get("box_scale", EXACT_TRUST_SCALE)
            pending = state.get("event")
            step = self._mode_step(state, q, pairs, tensions) if fast and damping == 0 else None
            event_iteration = step is not None and pending is not None
            if step is not None:
                state["probed"] = False
                # The exact step in the modes of the last step, to the drive or to its first event.
                dv, corrected, box_duals, modes, used_tensions, bounds = step
                duals = np.zeros((self._num_pairs, self._generators))
                state["exact_steps"] += 1
            else:
                state["took_program"] = True
                drive = tensions
                if fast and damping == 0 and not state.get("probed"):
                    # The modes the exact steps could not decide, from a program over a small part of
                    # the increment (over all of it the relaxation can pick another branch); once: if
                    # the exact steps still cannot go on, the program takes the increment.
                    drive = state["drive"] + PROBE_FRACTION * (np.asarray(tensions) - state["drive"])
                state["probed"] = drive is not tensions
                dv, duals, box_duals, used_tensions, Q, tau, bounds = self._solve(
                    q, pairs, drive, excursions, objects_free, damping, label)
                state["programs"] += 1
                corrected = modes = None
                # Every program takes the exact Coulomb step in its modes when they are consistent; at
                # rest in the modes of the drive's last increment first (a Newton iteration of the exact
                # equilibrium: the program's own modes there would let a sliding contact stick on the
                # linearisation's small imbalance).
                if parameters.correct and excursions is None and parameters.mu > 0:
                    exact = None
                    if at_rest and kept_modes and drive is tensions:   # (a probe decides its own modes)
                        exact = self._corrected_step(pairs, duals, dv, Q, tau, bounds, kept=kept_modes)
                    if exact is None:
                        exact = self._corrected_step(pairs, duals, dv, Q, tau, bounds)
                    if exact is not None:
                        dv, corrected, box_duals, kept_modes = exact
                        modes = kept_modes
                        state["corrected"] += 1
                if modes is None:
                    modes = self._program_modes(pairs, duals)
                state["event"] = None
            state["modes"], state["drive"] = modes, np.asarray(used_tensions, dtype=float).copy()
            reached = excursions is not None or bool(np.all(state["drive"] == tensions))
            if not reached:
                # On the way to the drive: no extrapolation of the steps.
                previous = previous_rho = previous_gain = None
            if at_rest and corrected is not None:
                kept_modes = modes
            torque_Nm, force_N = self._unbalanced(dv, damping)
            exact_at_rest = at_rest and step is not None
            if previous is not None and float(dv @ previous) < -0.5 * float(previous @ previous) and step is None \
                    and not previous_exact:
                # Programs bouncing back and forth: the surface's curvature, absent from (2), holds a
                # sliding link that the linearised program sends past its rest and back. A proximal
                # term c Q damps the iteration (its fixed points are unchanged; exact steps are scaled instead).
                damping = max(2.0 * damping, 1.0)
            scaled = 1.0
            if event_iteration and event_previous is not None:
                # The Newton iterations at an event converge like those at rest (below): the secant scaling (11).
                scaled, event_gain = _secant_scale(dv, event_previous, event_scale, event_gain, bounds)
                dv = dv * scaled
            elif at_rest and previous is not None and float(previous @ previous) > 0 and exact_at_rest:
                # The exact steps at rest are Newton steps of the equilibrium without the contacts' curvature
                # (the normals and points turning with q), scaled by the secant of their gain (11).
                scaled, previous_gain = _secant_scale(dv, previous, previous_scale, previous_gain, bounds)
                dv = dv * scaled
            elif at_rest and previous is not None and float(previous @ previous) > 0:
                # At rest the iteration converges linearly: it can overshoot and alternate (rho < 0)
                # or, where the contact's curvature nearly cancels the springs, creep (rho -> 1).
                # Scaling the step by 1/(1 - rho) removes that mode (Aitken); a shorter step stays
                # feasible (the program is convex), a longer one is capped at the bounds.
                rho = float(dv @ previous) / float(previous @ previous)
                if -1.0 < rho < 0:
                    dv = dv * max(0.5, 1.0 / (1.0 - rho))
                elif 0 < rho < 1.0 and previous_rho is not None and abs(rho - previous_rho) < 0.02 * (1 - rho):
                    scale = min(MAX_EXTRAPOLATION, 1.0 / (1.0 - rho))
                    lower, upper = bounds
                    moving = np.abs(dv) > 0
                    room = np.where(dv > 0, upper, -lower)[moving] / np.abs(dv[moving])
                    dv = dv * min(scale, float(np.min(room, initial=scale)))
                previous_rho = rho
            if step is not None:
                event_previous, event_scale = (dv, scaled) if event_iteration else (None, 1.0)
                event_gain = event_gain if event_iteration else None
            previous_scale, previous_exact = scaled, step is not None
            previous = dv if reached else None
            contacts = self._contacts(pairs, duals, dv, corrected)
            q = self._move(q, dv)
            step_rad = float(np.max(np.abs(dv[:self._nj]))) if self._nj else 0.0
            state["history"].append(ProgramRecord(used_tensions.copy(), self._excursions(q), q.copy(), step_rad,
                                                  tuple(contacts), corrected is not None))
            state.update(used=pairs, duals=duals, corrected_forces=corrected, box_duals=box_duals, bounds=bounds, dv=dv,
                         tensions_used=used_tensions)
            pairs = self._pairs(q)
            state.update(q=q, pairs=pairs)
            # The new contact a step stopped at may penetrate by the linearisation's second order: the Newton
            # iterations at the event take it back to the contact (up to EVENT_PENETRATION_m).
            pending = state.get("event")
            closing_row = pending[1] if step is not None and pending is not None and pending[0] == "new" else None
            if step is not None and step_rad > 1e-6 and any(
                    pairs.gap_m[row] < -(EVENT_PENETRATION_m if row == closing_row else MISSED_PENETRATION_m)
                    < saved[1].gap_m[row] for row in np.flatnonzero(pairs.near) if row not in state["modes"]):
                # A contact the step's linearisation did not see closing (a large step past a curved
                # surface): the step is taken again in a smaller box.
                q, pairs, state["modes"], state["drive"], state["event"], state["event_iterations"] = saved
                state["history"].pop()
                state.update(q=q, pairs=pairs)
                state["box_scale"] = 0.25 * state.get("box_scale", EXACT_TRUST_SCALE)
                previous = previous_rho = previous_gain = None
                continue
            if step is not None:
                state["box_scale"] = min(EXACT_TRUST_SCALE, 2.0 * state.get("box_scale", EXACT_TRUST_SCALE))
                self._measure_slips(state, pairs)
            else:
                state["stick_slips"], state["anchors"] = {}, {}
            lower, upper = bounds
            movable = upper > lower
            # An exact step's box is box_scale times a program's.
            trust = np.full(self._nvar, self.trust_rad * (1.0 if step is None else box_scale))
            trust[self._nj:] = np.inf
            at_box = bool(np.any((np.abs(dv) >= trust * (1 - 1e-6))[movable]))
            if watch is not None and watch():
                return "given up"
            # An exact step at rest also slides no contact by more than REST_SLIP_m (the Newton iteration's
            # correction may slip a sliding contact back: soft joints leave ~1e-8 m at the torque tolerance).
            settled = step is None or all(float(np.linalg.norm(c.slip_m)) <= REST_SLIP_m for c in contacts)
            if at_rest and reached and settled and torque_Nm < parameters.rest_tolerance_Nm \
                    and force_N < parameters.rest_tolerance_N:
                return "rest"
            if not at_rest and reached and not at_box:
                return "step"
        if at_rest:
            raise SolverError(f"the closing never comes to rest: {budget} programs {label} still change a joint "
                              f"torque by {torque_Nm:.2e} N m (object {force_N:.2e} N); try more steps, a larger "
                              "rest tolerance or another placement")
        raise SolverError(f"{label} did not finish within {budget} programs of the trust box {self.trust_rad:.3g} rad; "
                          "try more steps")

    def _snapshot(self, state: dict) -> dict:
        """A copy of a closing's state (and the objects' poses) that `_restore` returns to."""
        copy = {key: list(value) if isinstance(value, list) else dict(value) if isinstance(value, dict) else value
                for key, value in state.items() if key not in ("first_program", "took_program")}
        copy["poses"] = list(self._poses)
        return copy

    def _restore(self, state: dict, snapshot: dict) -> None:
        """Returns a closing's state to a `_snapshot` of it."""
        kept = {key: state[key] for key in ("programs", "first_program", "took_program") if key in state}
        state.clear()
        state.update(self._snapshot(snapshot))
        self._poses = list(state.pop("poses"))
        state.update(kept)

    def _excursions(self, q: np.ndarray) -> np.ndarray:
        return self._chain_arms @ q

    # -- the closing -----------------------------------------------------------------------------------

    def close(self, target, *, start=None, q_start: np.ndarray | None = None) -> RestState:
        """Drives every chain from ``start`` to ``target`` (per chain: tension N, or excursion m) to rest.

        With a ``tolerance`` the ramp is refined, doubling its steps, until the rest forces of the
        last two runs differ by at most the tolerance times the largest force (module docstring).
        """
        parameters = self.parameters
        chains = len(self.mechanism.chains)
        target = np.broadcast_to(np.asarray(target, dtype=float), (chains,)).copy()
        start = np.zeros(chains) if start is None else np.broadcast_to(np.asarray(start, dtype=float), (chains,)).copy()
        if not (np.all(np.isfinite(target)) and np.all(np.isfinite(start))):
            raise InputError(f"the drive must be finite, got {start} -> {target}")
        started = time.perf_counter()
        steps, programs, previous, error = self.ramp_steps, 0, None, None
        # Without friction the rest state does not depend on the ramp (a minimum of the potential energy).
        refine = parameters.tolerance is not None and (parameters.mu > 0 or parameters.eta_m > 0)
        resume = None
        while True:
            run = self._run(target, start, q_start, steps, resume=resume, record=refine and previous is None)
            programs += run["programs"]
            if not refine:
                break
            scale = max((float(np.linalg.norm(c.force_N)) for c in run["rest"]), default=0.0)
            if previous is None:
                # The refined runs take the first run's steps up to the increment of its first program (10);
                # without one, it is the only run.
                resume = run.get("first_program")
                if resume is None:
                    error = 0.0
                    break
            else:
                error = _force_difference(previous["rest"], run["rest"])
                if error <= parameters.tolerance * max(scale, FORCE_TOLERANCE_N):
                    break
            if 2 * steps > parameters.max_steps:
                break
            previous, steps = run, 2 * steps
        converged = not refine or (error is not None and error <= parameters.tolerance * max(scale, FORCE_TOLERANCE_N))
        return self._rest_state(run, programs, steps, converged, error, time.perf_counter() - started)

    def _run(self, target: np.ndarray, start: np.ndarray, q_start, steps: int, *, resume: dict | None = None,
             record: bool = False) -> dict:
        """One closing: ``steps`` equal ramp steps, the rest at the final drive, then the release. ``record``: the
        state at the start of the increment of the run's first program is kept as ``first_program`` (with the
        increment); ``resume``: such a state of another run, the run starts there (at the same fraction of the ramp)."""
        parameters = self.parameters
        tension_drive = parameters.drive == "tension"
        mech = self.mechanism
        first = 1
        if resume is None:
            self._poses = [(np.asarray(o.position_m, dtype=float).copy(), np.asarray(o.rotation, dtype=float).copy())
                           for o in self.objects]
            q = self._q0.copy() if q_start is None else np.asarray(q_start, dtype=float).copy()
            if q.shape != (self._nj,) or not np.all(np.isfinite(q)):
                raise InputError(f"q_start must hold {self._nj} finite joint angles")
            if np.any(q < mech.lower_rad - 1e-12) or np.any(q > mech.upper_rad + 1e-12):
                raise InputError("the start configuration is beyond a joint limit")
            pairs = self._pairs(q)
            if len(pairs.gap_m) and np.min(pairs.gap_m) < -1e-9:
                raise InputError("the start configuration penetrates an object: start where every link is outside")
            state = {"q": q, "pairs": pairs, "programs": 0, "corrected": 0, "exact_steps": 0, "history": [],
                     "release_programs": 0, "held": None, "modes": {}, "drive": start.copy(), "event": None,
                     "event_iterations": 0}
        else:
            state = {}
            self._restore(state, resume)
            increment, increments = resume["increment"]
            first = (increment - 1) * steps // increments + 1
        for step in range(first, steps + 1):
            if record and "first_program" not in state and state.get("event") is None:
                # (an increment that starts in the Newton iterations of an event is not a refined run's start)
                start_of_increment = self._snapshot(state)
                start_of_increment["increment"] = (step, steps)
            value = start + (target - start) * step / steps
            final = step == steps
            state["tensions"] = value if tension_drive else np.zeros(len(mech.chains))
            state["excursions"] = None if tension_drive else value
            label = (f"step {step}/{steps}" + (f" (tendon {value.max():.4g} N)" if tension_drive else "")
                     + (" (at rest)" if final else ""))
            state["last_increment"] = len(state["history"])
            self._iterate(state, parameters.max_rest_programs if final else parameters.max_programs_per_step,
                          at_rest=final, objects_free=False, label=label)
            if record and "first_program" not in state and state.pop("took_program", False):
                state["first_program"] = start_of_increment
        if any(o.free for o in self.objects):
            placed = [np.asarray(o.position_m, dtype=float) for o in self.objects]
            limits = [parameters.held_displacement_m or o.size_m for o in self.objects]
            before = state["programs"]

            def given_up() -> bool:
                return any(obj.free and float(np.linalg.norm(self._poses[i][0] - placed[i])) > limits[i]
                           for i, obj in enumerate(self.objects))

            outcome = self._iterate(state, parameters.max_release_programs, at_rest=True, objects_free=True,
                                    label="after the release", watch=given_up)
            state["held"] = outcome == "rest"
            state["release_programs"] = state["programs"] - before
        state["rest"] = self._rest_contacts(state)
        return state

    def _rest_contacts(self, state: dict) -> tuple[PairContact, ...]:
        """Forces of the last program, geometry at the rest state (a pair the last step lifted out of
        range, only after a release, keeps the geometry it was solved at)."""
        pairs, used, duals, dv = state["pairs"], state["used"], state["duals"], state["dv"]
        corrected = state["corrected_forces"]
        final = self._contacts(pairs, duals, dv, corrected)
        rows = {c.pair for c in final}
        final += [c for c in self._contacts(used, duals, dv, corrected)
                  if c.pair not in rows and not pairs.near[c.pair]]
        # A contact that slid in the drive's last increment (in any of its steps) and rests within the accuracy
        # (the tolerance, at least 1 %) of its cone's edge is at impending slip: sliding.
        slid = {c.pair for record in state["history"][state["last_increment"]:] for c in record.contacts
                if c.mode == "sliding"}
        accuracy = max(self.parameters.tolerance or 0.0, 0.01)
        final = [dataclasses.replace(c, mode="sliding") if c.mode == "sticking" and c.pair in slid and
                 np.linalg.norm(c.friction_N) >= (1 - accuracy) * self.parameters.mu * c.normal_force_N else c
                 for c in final]
        return tuple(c for c in sorted(final, key=lambda c: c.pair) if c.mode != "separated")

    def _rest_state(self, run: dict, programs: int, steps: int, converged: bool, error_estimate: float | None,
                    solve_time_s: float) -> RestState:
        q, pairs, contacts = run["q"], run["pairs"], run["rest"]
        nj = self._nj
        tensions = run["tensions_used"]
        tau = self.applied(q, tensions)
        residual = tau.copy()
        torques = {i: np.zeros(3) for i, o in enumerate(self.objects) if o.free}
        for contact in contacts:
            if not pairs.near[contact.pair]:
                continue
            F = contact.force_N
            b = np.cross(contact.tangent, contact.normal)
            M = contact.rolling_moment_Nm * b
            residual += pairs.J_rel[contact.pair].T @ F + pairs.Jw_rel[contact.pair].T @ M
            if contact.object in torques:
                p = self._poses[contact.object][0]
                torques[contact.object] += np.cross(contact.object_point_m - p, F) + M
        # The joints at a limit: their reaction (the box dual) balances the rest.
        mech = self.mechanism
        at_limit = []
        box = run["box_duals"]
        for j in range(nj):
            near_lower = q[j] - mech.lower_rad[j] <= AT_LIMIT_rad
            near_upper = mech.upper_rad[j] - q[j] <= AT_LIMIT_rad
            if near_lower or near_upper:
                reaction = float(box[j])
                at_limit.append((j, reaction))
                residual[j] += reaction
        object_residual_N, object_residual_Nm = [], []
        column = nj
        for i, obj in enumerate(self.objects):
            if obj.free:
                object_residual_N.append(float(np.linalg.norm(residual[column + 3:column + 6])))
                object_residual_Nm.append(float(np.linalg.norm(torques[i])))
                column += 6
        gaps = pairs.gap_m[np.isfinite(pairs.gap_m)]
        return RestState(
            q_rad=q.copy(), tensions_N=np.asarray(tensions, dtype=float).copy(), contacts=contacts,
            object_poses=tuple((p.copy(), R.copy()) for p, R in self._poses), history=tuple(run["history"]),
            programs=programs, release_programs=run["release_programs"], held=run["held"], steps=steps,
            converged=converged, error_estimate_N=error_estimate, at_limit=tuple(at_limit),
            residual_Nm=float(np.max(np.abs(residual[:nj]))) if nj else 0.0,
            object_residual_N=tuple(object_residual_N), object_residual_Nm=tuple(object_residual_Nm),
            max_penetration_m=max(0.0, -float(np.min(gaps))) if len(gaps) else 0.0,
            max_contact_gap_m=max((abs(float(pairs.gap_m[c.pair])) for c in contacts if pairs.near[c.pair]),
                                  default=0.0),
            corrected_programs=run["corrected"], solve_time_s=solve_time_s)


def _secant_scale(dv: np.ndarray, previous: np.ndarray, previous_scale: float, previous_gain: float | None,
                  bounds: tuple[np.ndarray, np.ndarray]) -> tuple[float, float]:
    """The scale (11) of a step of a linearly converging Newton iteration (its Jacobian without the contacts'
    curvature), and its gain. Along the iteration's slowest mode the step is the gain gamma times the error;
    from the step against the last one, taken scaled by s_k, rho = dv . prev / |prev|^2 = (1 - s_k gamma) / s_k.
    The step is scaled by 1 / gamma (a secant step): always when it overshoots (gamma > 1), when it falls short
    (gamma < 1) only if two gains agree within 2 % (and up to the bounds)."""
    norm = float(previous @ previous)
    if norm <= 0:
        return 1.0, None
    rho = float(dv @ previous) / norm
    gain = (1.0 - rho * previous_scale) / previous_scale
    if gain > 1.0:
        return 1.0 / gain, gain
    if 0.0 < gain < 1.0 and previous_gain is not None and abs(gain - previous_gain) < 0.02 * gain:
        lower, upper = bounds
        moving = np.abs(dv) > 0
        room = np.where(dv > 0, upper, -lower)[moving] / np.abs(dv[moving])
        return min(MAX_EXTRAPOLATION, 1.0 / gain, float(np.min(room, initial=1.0 / gain))), gain
    return 1.0, gain


def _cone_crossing(mu: float, f_a: float, r_a: np.ndarray, f_b: float, r_b: np.ndarray) -> float:
    """The first theta in [0, 1] where the affine friction r_a + theta (r_b - r_a) leaves the cone mu f
    (f affine from f_a to f_b), outside at 1: the first root of g = mu^2 f^2 - |r|^2 where g decreases
    (a contact on its cone's edge at 0 that moves inside first leaves it later, or not at all)."""
    dr, df = r_b - r_a, f_b - f_a
    c0 = mu * mu * f_a * f_a - float(r_a @ r_a)
    c1 = 2.0 * (mu * mu * f_a * df - float(r_a @ dr))
    c2 = mu * mu * df * df - float(dr @ dr)
    # On the edge at 0 within 5e-5 of the cone (a contact that slid up to the step: the Newton residual's part).
    tolerance = 1e-4 * mu * mu * f_a * f_a + 1e-30
    if c0 < -tolerance or f_a <= 0:
        return 0.0
    if abs(c2) <= 1e-12 * (abs(c1) + abs(c0) + tolerance):
        roots = [-c0 / c1] if c1 != 0 else []
    else:
        root = math.sqrt(max(c1 * c1 - 4.0 * c2 * c0, 0.0))
        roots = [(-c1 - root) / (2.0 * c2), (-c1 + root) / (2.0 * c2)]
    exits = [t for t in roots if 0.0 <= t <= 1.0 and 2.0 * c2 * t + c1 < 0]
    if c0 <= tolerance and c1 < 0:
        exits.append(0.0)
    return min(exits, default=1.0)


def _force_difference(first: Sequence[PairContact], second: Sequence[PairContact]) -> float:
    """Largest difference of a contact's force vector between two rest states (a contact in one only counts whole)."""
    a = {c.pair: c.force_N for c in first}
    b = {c.pair: c.force_N for c in second}
    return max((float(np.linalg.norm(a.get(key, np.zeros(3)) - b.get(key, np.zeros(3)))) for key in {*a, *b}),
               default=0.0)
