r"""The hand's quasi-static frictional grasp of one cylinder, in 3D (DESIGN.md §6, §7).

The single finger's closing (`drake_hand.physics.quasistatic`) carried to the whole hand:
every digit's tendon and joint springs act as an impedance, each ramp step is one convex
program whose duals are the contact forces, and the rest state satisfies Coulomb's law
on a linearised cone. Unknowns: the joint steps dq of the active digits (the thumb's
abduction included, held by its servo, a stiff spring at the commanded angle) and, for a
free object, its 6 velocity coordinates dv_O = (dw, dp) (world = palm frame P):

    min  1/2 dq^T K dq + 1/2 dv_O^T (M / h^2) dv_O - tau(q)^T dq - f_g^T dv_O          (1)
    s.t. phi_i + (J_n,i + mu e_ik^T J_rel,i) dv >= 0,   k = 1..m                       (2)
         |dq_j| <= delta,   |dp_j| <= delta_O,   |dw_j| <= delta_O / R                  (3)

with tau = T_d r_d - K (q - q0) per digit d (its tendon's moment arms r_d; 0 at the servo)
plus the links' gravity from the plant (`link_gravity`), f_g = (0, m g) the object's
weight, M its spatial inertia about its centre and h the "time step" of the
regularisation (Pang and Tedrake's convex quasi-static model: the object moves by
f h^2 / m per program under an unbalanced force f; at rest dv_O = 0 and it drops out).
Per pair i (a link's capsule or the palmar face against the cylinder's side, closed
form in `drake_hand.physics.distance`): phi_i its signed distance, n_i its normal from
the hand into the object, J_rel,i = J_O,i - J_H,i the plant's translational Jacobians
(`CalcJacobianTranslationalVelocity`, w.r.t. v) of the object's and the hand's witness
points, J_n,i = n_i^T J_rel,i = dphi_i/dv (envelope theorem), and e_ik the m =
``cone_edges`` unit directions of the tangent plane at angles 2 pi k / m from t_i (the
link axis projected on the tangent plane; the palm's x). By the KKT conditions the duals
lambda_ik >= 0 are the edge forces: the hand pushes the object with

    F_i = sum_k lambda_ik (n_i + mu e_ik),   f_n = sum_k lambda_ik,   f_t = mu sum_k lambda_ik e_ik    (4)

so the friction lies in the polygon inscribed in the circle |f_t| <= mu f_n (an inner
approximation: in the directions between edges it reaches mu cos(pi/m) f_n, 0.924 mu for
m = 8). For a finger whose plane is normal to the cylinder's axis, t_i lies in that plane
and the edges k = 0, m/2 are the planar finger's two cone sides, so the feasible steps of
(2) are the planar program's exactly (the other edges lie between them) and the hand's
finger closes as the single finger does. Rolling resistance is omitted in 3D (eta = 0).

Fixed object (default): the cylinder is held at its pose, no object unknowns. Free object
(``free=True``): phase 1 closes with the object held (a robot arm placing it: its box (3)
is zero), phase 2 releases it under gravity (``gravity_m_per_s2``, palm frame) and
iterates (1)-(3) at the final tension until at rest, or stops as soon as the object's
centre has moved more than ``held_displacement_m`` from where it was placed. "Held"
means: the released object came to rest (the programs' steps below the rest
tolerances) within that displacement of its placement. A grasp that never settles raises
`SolverError`.

Steps, trust boxes and rest as in the finger's solver: within a ramp step the program is
repeated while a trust box binds; whenever a step reverses the previous one (a link
sliding on the curved surface, whose curvature (2) lacks, bouncing past its rest and
back) the cost's matrix is scaled by 1 + c, c doubling from 1 (a proximal term: the rest
states are unchanged, the rest test uses the scaled matrix); at the final tension it is repeated until the step
changes no spring torque by more than ``rest_tolerance_Nm`` (max |K dq|) and, for a
free object, leaves no unbalanced force above ``rest_tolerance_N`` (max |m dp| / h^2,
torque |I dw| / h^2 below ``rest_tolerance_N`` R), with the same Aitken extrapolation of
a creeping iteration (capped at the trust box).

Digits outside ``digits`` stay open (their spring references, zero tension) and have no
contact rows; the open hand (every digit) must clear the cylinder. The cylinder's flat
ends are not contact surfaces: a link nearest its end raises `InputError`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, SpatialInertia
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions

from drake_hand.errors import InputError, SolverError
from drake_hand.physics.contact import HandContact
from drake_hand.physics.distance import SurfaceDistance, capsule_cylinder, palm_face_cylinder
from drake_hand.physics.hand_model import (
    HAND_MODEL,
    GLASS_GRAVITY_P_m_per_s2,
    Hand,
    add_hand,
    digit_tensions,
    hand_from_plant,
)
from drake_hand.physics.model import check_tendon_N
from drake_hand.physics.objects import GraspCylinder, MAX_DIAMETER_m, check_held_displacement_m, held_limit_m
from drake_hand.physics.quasistatic import EDGE_TOLERANCE, FORCE_TOLERANCE_N, MAX_EXTRAPOLATION

PALM = "palm"
# The finger solver's tolerances (a loaded pair, impending slip) and its cap on Aitken's
# extrapolation of a creeping iteration serve the hand's programs unchanged.
# Palm contact rows (the two ends of the support line).
PALM_ROWS = 2


@dataclasses.dataclass(frozen=True)
class HandQuasistaticParameters:
    """Parameters of the hand's quasi-static grasp.

    Args:
        mu: Coulomb friction coefficient (>= 0; 0.5 is the hand model's contact mu).
        cone_edges: m, edges of the inscribed polygonal friction cone (>= 3; 1 row at mu = 0).
        steps: equal steps of the tendon ramp from 0 (>= 1).
        link_gravity: the links' weight (``gravity_m_per_s2``) in tau.
        gravity_m_per_s2: gravity in the palm frame, on the free object (and the links when
            ``link_gravity``); default the glass pose (along +y, the cylinder's axis vertical).
        time_step_s: h of the object's regularisation M / h^2 (s, > 0).
        trust_region_rad: delta of (3); None: min(0.05, R / reach) with reach the largest
            sum over a digit's joints of their distance to its tip.
        object_trust_m: delta_O of (3), the object's largest step per program (m).
        rest_tolerance_Nm: at rest when max |K dq| stays below this (N m).
        rest_tolerance_N: and the free object's unbalanced force below this (N).
        max_rest_programs: programs at the final tension before "never comes to rest".
        max_programs_per_step: programs per ramp step (sub-steps of the trust box).
        max_release_programs: programs after releasing a free object.
        held_displacement_m: a released object that moves further is dropped (m); None: its radius
            (`drake_hand.physics.objects.held_limit_m`).
        solver: ``clarabel`` (interior point, accurate duals) or ``osqp``.
    """

    mu: float = 0.5
    cone_edges: int = 8
    steps: int = 20
    link_gravity: bool = False
    gravity_m_per_s2: tuple[float, float, float] = GLASS_GRAVITY_P_m_per_s2
    time_step_s: float = 0.02
    trust_region_rad: float | None = None
    object_trust_m: float = 0.002
    rest_tolerance_Nm: float = 1e-8
    rest_tolerance_N: float = 1e-6
    max_rest_programs: int = 400
    max_programs_per_step: int = 200
    max_release_programs: int = 1500
    held_displacement_m: float | None = None
    solver: str = "clarabel"

    def __post_init__(self) -> None:
        if isinstance(self.mu, bool) or not isinstance(self.mu, (int, float)) or not math.isfinite(self.mu) \
                or self.mu < 0:
            raise InputError(f"mu (friction coefficient) must be a finite number >= 0, got {self.mu!r}")
        for name, lowest in (("cone_edges", 3), ("steps", 1), ("max_rest_programs", 1),
                             ("max_programs_per_step", 1), ("max_release_programs", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < lowest:
                raise InputError(f"{name} must be an integer >= {lowest}, got {value!r}")
        gravity = np.asarray(self.gravity_m_per_s2, dtype=float)
        if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
            raise InputError(f"gravity_m_per_s2 must be a finite 3-vector (palm frame), got {self.gravity_m_per_s2!r}")
        object.__setattr__(self, "gravity_m_per_s2", tuple(float(v) for v in gravity))
        if self.held_displacement_m is not None:
            check_held_displacement_m(self.held_displacement_m)
        for name in ("time_step_s", "object_trust_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a finite number > 0, got {value!r}")
        if self.trust_region_rad is not None and not (0 < self.trust_region_rad <= 1):
            raise InputError(f"trust_region_rad must be in (0, 1] rad, got {self.trust_region_rad}")
        if not (0 < self.rest_tolerance_Nm < 1e-3) or not (0 < self.rest_tolerance_N < 1e-1):
            raise InputError(f"rest tolerances must be in (0, 1e-3) N m and (0, 0.1) N, got "
                             f"{self.rest_tolerance_Nm} and {self.rest_tolerance_N}")
        if self.solver not in ("clarabel", "osqp"):
            raise InputError(f"unknown solver {self.solver!r}: use clarabel or osqp")


@dataclasses.dataclass(frozen=True, eq=False)
class HandGraspResult:
    """The hand's grasp at rest (or where a released object was given up).

    Vectors in the palm frame P, SI units.

    Args:
        q_rad: per active digit, its tendon chain's joint angles (Finger.joint_names order).
        servo_rad: per active digit with servos, their joint angles (the thumb's abduction).
        tendon_N: per active digit, its final tension.
        contacts: loaded contacts (digit, 1-based link; ``palm`` link 0), by digit then link.
        contact_links: per active digit (and ``palm`` if it touches), its loaded links.
        object_center_m: the cylinder's centre at rest (3,).
        object_axis: its axis at rest (3,).
        object_displacement_m: centre at rest minus centre placed (3,).
        displacement_m: its norm.
        rotation_rad: the object's rotation angle from its placement.
        held: free object: True when it came to rest within ``held_displacement_m``; None fixed.
        residual_Nm: max |tau + sum J_H^T (-F)| over the active joints, plant Jacobians at rest.
        object_residual_N: free object: |m g + sum F| (N); fixed: None.
        object_residual_Nm: free object: |sum (p - c) x F| (N m); fixed: None.
        max_penetration_m: max(0, -phi) over every pair at rest.
        joint_labels: (digit, joint) per column of ``hand_jacobian`` and row of ``joint_stiffness``.
        hand_jacobian: J (3k x nq), velocities of the hand's contact points w.r.t. the joints
            (rows 3i..3i+2 the i-th contact; zero rows for the palm).
        joint_stiffness: Kq (nq x nq), the joint springs and the servo, diagonal.
        programs: number of programs.
        release_programs: those after the release (free object).
        solve_time_s: wall time of `HandGraspSolver.grasp`.
        cylinder: the cylinder as placed.
        parameters: what was solved.
        free: whether the object was free.
        axis_tilt_rad: the angle between the object's axis at rest and as placed (the rest of
            ``rotation_rad`` is rolling about its axis).
        max_contact_gap_m: largest |phi| of a loaded contact at rest (the relaxation's lift-off).
    """

    q_rad: dict[str, np.ndarray]
    servo_rad: dict[str, np.ndarray]
    tendon_N: dict[str, float]
    contacts: tuple[HandContact, ...]
    contact_links: dict[str, tuple[int, ...]]
    object_center_m: np.ndarray
    object_axis: np.ndarray
    object_displacement_m: np.ndarray
    displacement_m: float
    rotation_rad: float
    held: bool | None
    residual_Nm: float
    object_residual_N: float | None
    object_residual_Nm: float | None
    max_penetration_m: float
    joint_labels: tuple[tuple[str, str], ...]
    hand_jacobian: np.ndarray
    joint_stiffness: np.ndarray
    programs: int
    release_programs: int
    solve_time_s: float
    cylinder: GraspCylinder
    parameters: HandQuasistaticParameters
    free: bool
    axis_tilt_rad: float = 0.0
    max_contact_gap_m: float = 0.0

    @property
    def contact_points_m(self) -> np.ndarray:
        """(k, 3) contact points on the hand's surface."""
        return np.array([c.point_m for c in self.contacts]).reshape(-1, 3)

    @property
    def contact_normals(self) -> np.ndarray:
        """(k, 3) unit normals, hand into object."""
        return np.array([c.normal for c in self.contacts]).reshape(-1, 3)

    def forces_by_link(self, digit: str) -> dict[int, float]:
        """Normal force on each loaded link of ``digit`` (N)."""
        forces: dict[int, float] = {}
        for contact in self.contacts:
            if contact.digit == digit:
                forces[contact.link] = forces.get(contact.link, 0.0) + contact.normal_force_N
        return dict(sorted(forces.items()))

    def as_dict(self) -> dict:
        """A JSON-ready summary (per digit its contacts; the object's motion)."""
        fingers = [{"name": name, "tendon_N": self.tendon_N.get(name), "q_rad": q.tolist(),
                    "contacts": [{"link": link, "normal_force_N": force}
                                 for link, force in self.forces_by_link(name).items()]}
                   for name, q in self.q_rad.items()]
        return {
            "fingers": fingers,
            "palm_contacts": [{"normal_force_N": c.normal_force_N, "point_m": list(c.point_m)}
                              for c in self.contacts if c.digit == PALM],
            "contacts": [c.as_dict() for c in self.contacts],
            "object_center_m": self.object_center_m.tolist(),
            "object_displacement_m": self.displacement_m,
            "object_displacement_vector_m": self.object_displacement_m.tolist(),
            "object_rotation_rad": self.rotation_rad,
            "object_axis_tilt_rad": self.axis_tilt_rad,
            "max_contact_gap_m": self.max_contact_gap_m,
            "held": self.held,
            "free": self.free,
            "residual_Nm": self.residual_Nm,
            "object_residual_N": self.object_residual_N,
            "max_penetration_m": self.max_penetration_m,
            "programs": self.programs,
            "solve_time_s": self.solve_time_s,
            "cylinder": self.cylinder.as_dict(),
            "mu": self.parameters.mu,
            "cone_edges": self.parameters.cone_edges,
        }


@dataclasses.dataclass(frozen=True)
class _Capsule:
    digit: str
    link: int                 # 1-based
    body: object
    length_m: float
    radius_m: float


@dataclasses.dataclass(frozen=True)
class _Pairs:
    """Every candidate pair's geometry at one state; Jacobians only for the near ones."""

    distances: tuple[SurfaceDistance | None, ...]   # None: an absent palm row
    gap_m: np.ndarray
    near: np.ndarray
    normals: np.ndarray
    tangents: np.ndarray       # t_i (m, 3)
    J_rel: np.ndarray          # (m, 3, nvar)
    J_hand: np.ndarray         # (m, 3, nvar): the hand witness point


def _rotation_angle(R: np.ndarray) -> float:
    return float(math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(R) - 1.0)))))


def _exp_so3(w: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if angle < 1e-12:
        return np.eye(3) + W
    return np.eye(3) + math.sin(angle) / angle * W + (1 - math.cos(angle)) / angle ** 2 * W @ W


class HandGraspSolver:
    """The hand's quasi-static frictional grasp of ``cylinder`` (see the module docstring).

    Builds the hand's plant (and the object's body when free) once; `grasp` runs one grasp.

    Args:
        cylinder: the cylinder in the palm frame; it must clear the palm and the open hand.
        parameters: friction, cone, ramp, tolerances.
        model: the hand's SDF.
        free: the object is released under gravity after the closing (phase 2).
        digits: the active digits (default all); the others stay open without contacts.
    """

    def __init__(self, cylinder: GraspCylinder, parameters: HandQuasistaticParameters | None = None, *,
                 model: str = HAND_MODEL, free: bool = False, digits: Sequence[str] | None = None) -> None:
        if not isinstance(cylinder, GraspCylinder):
            raise InputError(f"the hand grasps a GraspCylinder, got {type(cylinder).__name__}")
        self.parameters = parameters = parameters or HandQuasistaticParameters()
        self.free = bool(free)
        plant = MultibodyPlant(0.0)
        instances = add_hand(plant, model)
        self._object_body = None
        if self.free:
            objects = plant.AddModelInstance("grasped_object")
            self._object_body = plant.AddRigidBody(
                "cylinder", objects, SpatialInertia.SolidCylinderWithMass(
                    cylinder.mass_kg, cylinder.radius_m, cylinder.length_m, np.asarray(cylinder.axis)))
        # The plant's gravity acts on the links only when asked; the object's weight is m g in (1)
        # (its body in the plant serves the Jacobians: kinematics only).
        plant.mutable_gravity_field().set_gravity_vector(
            np.asarray(parameters.gravity_m_per_s2) if parameters.link_gravity else np.zeros(3))
        plant.Finalize()
        self.plant = plant
        self.hand: Hand = hand_from_plant(plant, model, instances)
        names = self.hand.digit_names
        active = names if digits is None else tuple(digits)
        unknown = [name for name in active if name not in names]
        if unknown or not active or len(set(active)) != len(active):
            raise InputError(f"digits must be distinct names of the hand's digits {list(names)}, got {list(active)}")
        self.digits = tuple(name for name in names if name in active)
        self._context = plant.CreateDefaultContext()
        # Joint bookkeeping: every digit's joints at their open (spring reference) angles; the
        # program's unknowns are the active digits' joints, servos first, then the chain.
        positions = plant.GetPositions(self._context).copy()
        labels, q_index, v_index, K, q0, r, owner = [], [], [], [], [], [], []
        self._capsules: list[_Capsule] = []
        self._open_capsules: list[_Capsule] = []
        reach = 0.0
        for digit in self.hand.digits:
            instance = plant.GetModelInstanceByName(digit.instance)
            finger = digit.finger
            entries = [(servo.joint, servo.stiffness_Nm_per_rad, servo.command_rad, 0.0) for servo in digit.servos]
            entries += list(zip(finger.joint_names, finger.stiffness_Nm_per_rad, finger.spring_reference_rad,
                                finger.pulley_radii_m))
            for joint_name, k, reference, radius in entries:
                joint = plant.GetJointByName(joint_name, instance)
                positions[joint.position_start()] = reference
                if digit.name in self.digits:
                    labels.append((digit.name, joint_name))
                    q_index.append(joint.position_start())
                    v_index.append(joint.velocity_start())
                    K.append(k)
                    q0.append(reference)
                    r.append(radius)
                    owner.append(digit.name)
            capsules = [_Capsule(digit.name, j + 1, plant.GetBodyByName(name, instance),
                                 float(finger.link_lengths_m[j]), float(finger.contact_surface_offset_m[j]))
                        for j, name in enumerate(finger.link_names)]
            self._open_capsules += capsules
            if digit.name in self.digits:
                self._capsules += capsules
                lengths = np.asarray(finger.link_lengths_m)
                digit_reach = float(np.sum(np.cumsum(lengths[::-1])))
                if digit.servos:
                    digit_reach += float(np.sum(lengths))
                reach = max(reach, digit_reach)
        if np.any(np.asarray(K) <= 0):
            raise InputError("the quasi-static grasp needs a positive spring stiffness at every joint")
        self.joint_labels = tuple(labels)
        self._q_index, self._v_index = np.array(q_index), np.array(v_index)
        self._K, self._q0, self._r = np.array(K), np.array(q0), np.array(r)
        self._owner = np.array(owner)
        self._num_joints = len(labels)
        self._positions = positions
        self._open_positions = positions.copy()   # every digit open: the placement checks' state
        self._reach_m = reach
        self._object_v = np.zeros(0, dtype=int)
        if self.free:
            start = self._object_body.floating_velocities_start_in_v()
            self._object_v = np.arange(start, start + 6)      # (w_WO, v_WO), world = palm frame
        self._num_vars = self._num_joints + len(self._object_v)
        self._columns = np.concatenate([self._v_index, self._object_v]).astype(int)
        edges = parameters.cone_edges if parameters.mu > 0 else 1
        angles = 2 * math.pi * np.arange(edges) / edges
        self._edge_cos, self._edge_sin = np.cos(angles), np.sin(angles)
        self._num_pairs = len(self._capsules) + PALM_ROWS
        self._palm_face = (self.hand.palm_box_m[0], self.hand.palm_box_m[1])
        self._place(cylinder)
        self._damping = 0.0
        self._build_program()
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

    # -- placement ------------------------------------------------------------------------------------

    def _place(self, cylinder: GraspCylinder) -> None:
        if not isinstance(cylinder, GraspCylinder):
            raise InputError(f"the hand grasps a GraspCylinder, got {type(cylinder).__name__}")
        if cylinder.diameter_m > MAX_DIAMETER_m:
            raise InputError(f"the cylinder's diameter {cylinder.diameter_m} m is above {MAX_DIAMETER_m} m "
                             "(SI units: 60 mm is 0.06)")
        self.cylinder = cylinder
        self.trust_rad = self.parameters.trust_region_rad or min(0.05, cylinder.radius_m / self._reach_m)
        # The object's body frame is the palm frame's orientation at the placement.
        self._inertia_B = SpatialInertia.SolidCylinderWithMass(
            cylinder.mass_kg, cylinder.radius_m, cylinder.length_m,
            np.asarray(cylinder.axis)).CalcRotationalInertia().CopyToFullMatrix3()
        self._p_object, self._R_object = np.asarray(cylinder.center_m, dtype=float), np.eye(3)
        self._check_placement()

    def move_cylinder(self, cylinder: GraspCylinder) -> None:
        """Grasps another cylinder (any size, pose or mass) without rebuilding the plant (placement sweeps).

        A rejected placement (`InputError`) leaves the previous cylinder in place.
        """
        previous = self.cylinder
        try:
            self._place(cylinder)
        except InputError:
            self._place(previous)
            raise

    def _check_placement(self) -> None:
        cylinder = self.cylinder
        (x0, x1), (y0, y1), (z0, z1) = self.hand.palm_box_m
        # The palm box against the cylinder (conservatively its swept sphere: points of the axis
        # closer to the box than R).
        a = np.asarray(cylinder.axis)
        for t in np.linspace(-0.5, 0.5, 201) * cylinder.length_m:
            point = self._p_object + t * a
            nearest = np.clip(point, [x0, y0, z0], [x1, y1, z1])
            if np.linalg.norm(point - nearest) < cylinder.radius_m - 1e-12:
                raise InputError(f"the cylinder (D = {cylinder.diameter_m} m at {cylinder.center_m}) overlaps the "
                                 "palm: move it out along the palm's normal (z > D/2)")
        # Against the open hand, whatever an earlier grasp left in the positions (`move_cylinder`).
        self._positions[:] = self._open_positions
        self._set_state(self._open_positions[self._q_index] if self._num_joints else np.zeros(0))
        for capsule in self._open_capsules:
            distance = self._capsule_distance(capsule)
            if distance.distance_m < 0:
                raise InputError(f"the cylinder overlaps the open hand ({capsule.digit} link {capsule.link}): "
                                 "place it clear of the open digits")

    def _set_state(self, q: np.ndarray) -> None:
        positions = self._positions
        positions[self._q_index] = q
        self.plant.SetPositions(self._context, positions)
        if self.free:
            self.plant.SetFreeBodyPose(self._context, self._object_body,
                                       RigidTransform(RotationMatrix(self._R_object), self._p_object))

    @property
    def _axis(self) -> np.ndarray:
        return self._R_object @ np.asarray(self.cylinder.axis)

    def _capsule_distance(self, capsule: _Capsule) -> SurfaceDistance:
        X_WB = self.plant.EvalBodyPoseInWorld(self._context, capsule.body)
        A = X_WB.translation()
        B = A + capsule.length_m * X_WB.rotation().matrix()[:, 0]
        return capsule_cylinder(A, B, capsule.radius_m, self._p_object, self._axis, self.cylinder.radius_m,
                                self.cylinder.length_m)

    def reaches(self, tendon_N: float, samples: int = 40) -> bool:
        """Whether some active digit's link touches the cylinder on its free closing up to ``tendon_N``.

        The free closing (no contact) of the impedance is q(T) = q0 + T r / K per joint, sampled
        at ``samples`` tensions in (0, T].
        """
        tendon_N = check_tendon_N(tendon_N)
        for T in np.linspace(tendon_N / samples, tendon_N, samples):
            self._set_state(self._q0 + T * self._r / self._K)
            if any(self._capsule_distance(capsule).distance_m <= 0 for capsule in self._capsules):
                return True
        return False

    # -- geometry ---------------------------------------------------------------------------------------

    def _near_m(self) -> float:
        mu = self.parameters.mu
        step = self.trust_rad * self._reach_m * (1 + mu)
        if self.free:
            step += 2 * self.parameters.object_trust_m * (1 + mu)
        return 2 * step + 1e-3

    def _pairs(self, q: np.ndarray) -> _Pairs:
        self._set_state(q)
        plant, context = self.plant, self._context
        world = plant.world_frame()
        m, nvar = self._num_pairs, self._num_vars
        near_m = self._near_m()
        distances: list[SurfaceDistance | None] = []
        gaps = np.full(m, np.inf)
        near = np.zeros(m, dtype=bool)
        normals, tangents = np.zeros((m, 3)), np.zeros((m, 3))
        J_rel, J_hand = np.zeros((m, 3, nvar)), np.zeros((m, 3, nvar))
        row = 0
        for capsule in self._capsules:
            distance = self._capsule_distance(capsule)
            distances.append(distance)
            gaps[row] = distance.distance_m
            if distance.distance_m < near_m:
                if not distance.on_side:
                    raise InputError(f"the hand touches the cylinder's end ({capsule.digit} link {capsule.link}): "
                                     "use a longer cylinder or another pose")
                near[row] = True
                X_WB = plant.EvalBodyPoseInWorld(context, capsule.body)
                p_BoC_B = X_WB.inverse() @ distance.p_hand_m
                J_hand[row] = plant.CalcJacobianTranslationalVelocity(
                    context, JacobianWrtVariable.kV, capsule.body.body_frame(), p_BoC_B, world, world)[:, self._columns]
                axis = X_WB.rotation().matrix()[:, 0]
                tangents[row] = self._tangent(distance.normal, axis)
            row += 1
        palm = palm_face_cylinder(*self._palm_face, self._p_object, self._axis, self.cylinder.radius_m,
                                  self.cylinder.length_m)
        for k in range(PALM_ROWS):
            distance = palm[k] if k < len(palm) else None
            distances.append(distance)
            if distance is not None:
                gaps[row] = distance.distance_m
                if distance.distance_m < near_m:
                    near[row] = True
                    tangents[row] = self._tangent(distance.normal, np.array([1.0, 0.0, 0.0]))
            row += 1
        for row in np.flatnonzero(near):
            distance = distances[row]
            normals[row] = distance.normal
            J_object = np.zeros((3, nvar))
            if self.free:
                X_WO = plant.EvalBodyPoseInWorld(context, self._object_body)
                J_object = plant.CalcJacobianTranslationalVelocity(
                    context, JacobianWrtVariable.kV, self._object_body.body_frame(),
                    X_WO.inverse() @ distance.p_object_m, world, world)[:, self._columns]
            J_rel[row] = J_object - J_hand[row]
        return _Pairs(tuple(distances), gaps, near, normals, tangents, J_rel, J_hand)

    @staticmethod
    def _tangent(normal: np.ndarray, direction: np.ndarray) -> np.ndarray:
        t = direction - (direction @ normal) * normal
        if np.linalg.norm(t) < 1e-9:
            t = np.cross(normal, [0.0, 0.0, 1.0] if abs(normal[2]) < 0.9 else [1.0, 0.0, 0.0])
        return t / np.linalg.norm(t)

    def _edges(self, pairs: _Pairs) -> np.ndarray:
        """e_ik (m, edges, 3)."""
        bitangents = np.cross(pairs.normals, pairs.tangents)
        return (self._edge_cos[None, :, None] * pairs.tangents[:, None, :]
                + self._edge_sin[None, :, None] * bitangents[:, None, :])

    # -- the program (1)-(3) ----------------------------------------------------------------------------

    def _build_program(self) -> None:
        n = self._num_vars
        prog = MathematicalProgram()
        self._dv = prog.NewContinuousVariables(n, "dv")
        self._cost = prog.AddQuadraticCost(np.eye(n), np.zeros(n), self._dv, is_convex=True)
        rows = self._num_pairs * len(self._edge_cos)
        self._rows = prog.AddLinearConstraint(np.zeros((rows, n)), np.full(rows, -np.inf), np.full(rows, np.inf),
                                              self._dv)
        self._box = prog.AddBoundingBoxConstraint(-np.ones(n), np.ones(n), self._dv)
        self._program = prog

    def _object_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """M / h^2 (6 x 6, for (w, p)) and the weight f_g (6,)."""
        h = self.parameters.time_step_s
        inertia_W = self._R_object @ self._inertia_B @ self._R_object.T
        M = np.zeros((6, 6))
        M[:3, :3] = inertia_W
        M[3:, 3:] = self.cylinder.mass_kg * np.eye(3)
        weight = np.concatenate([np.zeros(3), self.cylinder.mass_kg * np.asarray(self.parameters.gravity_m_per_s2)])
        return M / h ** 2, weight

    def _applied(self, q: np.ndarray, tensions: np.ndarray) -> np.ndarray:
        """tau (nvar,): tendons, springs, the links' gravity; the object's weight."""
        tau = np.zeros(self._num_vars)
        tau[:self._num_joints] = self._r * tensions - self._K * (q - self._q0)
        if self.parameters.link_gravity:
            tau[:self._num_joints] += self.plant.CalcGravityGeneralizedForces(self._context)[self._v_index]
        if self.free:
            tau[self._num_joints:] = self._object_matrices()[1]
        return tau

    def _solve(self, q: np.ndarray, pairs: _Pairs, tensions: np.ndarray, object_free: bool, label: str):
        parameters, n, nj = self.parameters, self._num_vars, self._num_joints
        Q = np.zeros((n, n))
        Q[:nj, :nj] = np.diag(self._K)
        if self.free:
            Q[nj:, nj:] = self._object_matrices()[0]
        Q *= 1.0 + self._damping
        tau = self._applied(q, tensions)
        self._cost.evaluator().UpdateCoefficients(Q, -tau)
        edges = self._edges(pairs)                                         # (m, e, 3)
        directions = pairs.normals[:, None, :] + parameters.mu * edges     # n + mu e
        A = np.einsum("mek,mkv->mev", directions, pairs.J_rel).reshape(-1, n)
        lower = np.repeat(-pairs.gap_m, len(self._edge_cos))
        far = np.repeat(~pairs.near, len(self._edge_cos))
        A[far] = 0.0
        lower[far] = -np.inf
        self._rows.evaluator().UpdateCoefficients(A, lower, np.full(len(lower), np.inf))
        bound = np.full(n, self.trust_rad)
        if self.free:
            box = parameters.object_trust_m if object_free else 0.0
            bound[nj:nj + 3] = box / self.cylinder.radius_m
            bound[nj + 3:] = box
        self._bound = bound
        self._box.evaluator().set_bounds(-bound, bound)
        result = self._solver.Solve(self._program, None, self._options)
        if not result.is_success():
            raise SolverError(f"the hand's quasi-static program of {label} failed: "
                              f"{self._solver.solver_id().name()} returned {result.get_solution_result().name}; "
                              "try more steps or a smaller trust region")
        dv = result.GetSolution(self._dv)
        duals = np.maximum(result.GetDualSolution(self._rows), 0.0).reshape(self._num_pairs, len(self._edge_cos))
        return dv, duals

    def _unbalanced(self, dv: np.ndarray) -> tuple[float, float]:
        """(max |K dq| in N m, the object's unbalanced force and torque/R in N)."""
        nj, scale = self._num_joints, 1.0 + self._damping
        torque = scale * float(np.max(np.abs(self._K * dv[:nj]))) if nj else 0.0
        if not self.free:
            return torque, 0.0
        M = self._object_matrices()[0]
        wrench = scale * M @ dv[nj:]
        return torque, max(float(np.max(np.abs(wrench[3:]))),
                           float(np.max(np.abs(wrench[:3]))) / self.cylinder.radius_m)

    def _move(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        nj = self._num_joints
        if self.free:
            self._R_object = _exp_so3(dv[nj:nj + 3]) @ self._R_object
            self._p_object = self._p_object + dv[nj + 3:]
        return q + dv[:nj]

    # -- the grasp --------------------------------------------------------------------------------------

    def _iterate(self, q, pairs, tensions, budget, *, at_rest, object_free, label, counter, watch=None):
        """Programs until the trust box stops binding (a ramp step) or at rest (or ``watch`` says dropped).

        Returns q, the pairs at q, the last step, its duals, the pairs it was solved at, the outcome.
        """
        parameters = self.parameters
        previous = previous_rho = None
        self._damping = 0.0
        for _ in range(budget):
            dv, duals = self._solve(q, pairs, tensions, object_free, label)
            counter[0] += 1
            torque_Nm, force_N = self._unbalanced(dv)
            if previous is not None and float(dv @ previous) < -0.5 * float(previous @ previous):
                # Steps bouncing back and forth: the surface's curvature, absent from (2), holds a
                # sliding link that the linearised program sends past its rest and back. A proximal
                # term c (K + P) damps the iteration (its fixed points are unchanged).
                self._damping = max(2.0 * self._damping, 1.0)
            if at_rest and previous is not None:
                # Aitken, as the finger's solver (its docstring): overshoot (rho < 0) damped, creep
                # (rho -> 1, settled) extrapolated; capped at the trust box.
                rho = float(dv @ previous) / float(previous @ previous) if float(previous @ previous) > 0 else 0.0
                if -1.0 < rho < 0:
                    dv = dv * max(0.5, 1.0 / (1.0 - rho))
                elif 0 < rho < 1.0 and previous_rho is not None and abs(rho - previous_rho) < 0.02 * (1 - rho):
                    scale = min(MAX_EXTRAPOLATION, 1.0 / (1.0 - rho))
                    ratio = np.max(np.abs(dv) / np.maximum(self._bound, 1e-300)) * scale
                    dv = dv * (scale / ratio if ratio > 1 else scale)
                previous_rho = rho
            previous = dv
            used = pairs
            q = self._move(q, dv)
            pairs = self._pairs(q)
            movable = self._bound > 0
            at_box = bool(np.any(np.abs(dv[movable]) >= self._bound[movable] * (1 - 1e-6)))
            if watch is not None and watch():
                return q, pairs, dv, duals, used, "dropped"
            if at_rest and torque_Nm < parameters.rest_tolerance_Nm and force_N < parameters.rest_tolerance_N:
                return q, pairs, dv, duals, used, "rest"
            if not at_rest and not at_box:
                return q, pairs, dv, duals, used, "step"
        if at_rest:
            raise SolverError(f"the grasp never comes to rest: {budget} programs {label} still change a joint "
                              f"torque by {torque_Nm:.2e} N m (object {force_N:.2e} N); try more steps, a larger "
                              "rest tolerance or another placement")
        raise SolverError(f"{label} did not finish within {budget} programs of the trust box {self.trust_rad:.3g} rad; "
                          "try more steps")

    def grasp(self, tendon_N: float | Mapping[str, float]) -> HandGraspResult:
        """Ramps every active digit's tendon from 0 to ``tendon_N`` (N; one value or by digit) and settles."""
        parameters = self.parameters
        targets = digit_tensions(tendon_N, self.digits)
        target = np.array([targets[name] for name in self._owner]) if self._num_joints else np.zeros(0)
        started = time.perf_counter()
        self._p_object, self._R_object = np.asarray(self.cylinder.center_m, dtype=float), np.eye(3)
        q = self._q0.copy()
        pairs = self._pairs(q)
        counter = [0]
        dv = duals = used = None
        for step in range(1, parameters.steps + 1):
            final = step == parameters.steps
            label = f"step {step}/{parameters.steps}" + (" (at rest)" if final else "")
            q, pairs, dv, duals, used, _ = self._iterate(
                q, pairs, target * step / parameters.steps,
                parameters.max_rest_programs if final else parameters.max_programs_per_step,
                at_rest=final, object_free=False, label=label, counter=counter)
        loaded = duals.sum(axis=1) > FORCE_TOLERANCE_N
        if not np.any(loaded[:len(self._capsules)]):
            raise InputError(f"the cylinder is out of reach of every digit at the tendon "
                             f"{max(targets.values()):.4g} N: "
                             "move it closer to the digits or pull harder")
        closing_programs = counter[0]
        held = None
        if self.free:
            placed = np.asarray(self.cylinder.center_m, dtype=float)
            limit = held_limit_m(self.cylinder, parameters.held_displacement_m)
            q, pairs, dv, duals, used, outcome = self._iterate(
                q, pairs, target, parameters.max_release_programs, at_rest=True, object_free=True,
                label="after the release", counter=counter,
                watch=lambda: float(np.linalg.norm(self._p_object - placed)) > limit)
            held = outcome == "rest"
        return self._result(q, pairs, used, duals, dv, targets, counter[0], counter[0] - closing_programs, held,
                            time.perf_counter() - started)

    # -- the result -------------------------------------------------------------------------------------

    def _contacts(self, pairs: _Pairs, duals: np.ndarray) -> list[tuple[int, HandContact]]:
        mu, edges_count = self.parameters.mu, len(self._edge_cos)
        edges = self._edges(pairs)
        contacts = []
        for row in np.flatnonzero(duals.sum(axis=1) > FORCE_TOLERANCE_N):
            if not pairs.near[row]:
                continue
            f_n = float(duals[row].sum())
            friction = mu * duals[row] @ edges[row]
            if mu == 0:
                mode = "sliding"
            else:
                # The inscribed polygon's boundary in the friction's direction.
                angle = math.atan2(float(friction @ np.cross(pairs.normals[row], pairs.tangents[row])),
                                   float(friction @ pairs.tangents[row]))
                sector = 2 * math.pi / edges_count
                middle = (math.floor(angle / sector) + 0.5) * sector
                boundary = mu * f_n * math.cos(sector / 2) / math.cos(angle - middle)
                mode = "sliding" if np.linalg.norm(friction) >= (1 - EDGE_TOLERANCE) * boundary else "sticking"
            distance = pairs.distances[row]
            if row < len(self._capsules):
                digit, link = self._capsules[row].digit, self._capsules[row].link
            else:
                digit, link = PALM, 0
            contacts.append((row, HandContact(digit=digit, link=link, normal_force_N=f_n,
                                              friction_N=tuple(float(v) for v in friction),
                                              point_m=tuple(float(v) for v in distance.p_hand_m),
                                              normal=tuple(float(v) for v in pairs.normals[row]), mode=mode)))
        return contacts

    def _result(self, q, pairs, used, duals, dv, targets, programs, release_programs, held, solve_time_s):
        nj = self._num_joints
        order = {name: i for i, name in enumerate((*self.hand.digit_names, PALM))}
        # Forces (edge duals) of the last program, directions and points at the rest state (the last
        # step is below the rest tolerance); a contact the last step lifted out of range (only after
        # a drop) keeps the geometry it was solved at.
        final = {row for row in np.flatnonzero(pairs.near)}
        recorded = [(row, contact) for row, contact in self._contacts(pairs, duals) if row in final]
        recorded += [(row, contact) for row, contact in self._contacts(used, duals) if row not in final]
        rows_contacts = sorted(recorded, key=lambda rc: (order[rc[1].digit], rc[1].link, rc[0]))
        contacts = tuple(contact for _, contact in rows_contacts)
        # Equilibrium at rest with the plant's Jacobians at the final state (pairs), forces of the last program.
        tau = self._applied(q, np.array([targets[name] for name in self._owner]) if nj else np.zeros(0))
        residual = tau.copy()
        object_torque = np.zeros(3)
        jacobian_rows = []
        for row, contact in rows_contacts:
            F = contact.force_N
            if not pairs.near[row]:
                continue  # only after a drop: the contact left in the last program
            residual[:nj] -= pairs.J_hand[row][:, :nj].T @ F
            if self.free:
                residual[nj:] += np.concatenate([np.zeros(3), F])
                object_torque += np.cross(pairs.distances[row].p_object_m - self._p_object, F)
            jacobian_rows.append(pairs.J_hand[row][:, :nj])
        hand_jacobian = np.vstack(jacobian_rows) if jacobian_rows else np.zeros((0, nj))
        contact_links: dict[str, tuple[int, ...]] = {}
        for name in (*self.digits, PALM):
            links = tuple(sorted({c.link for c in contacts if c.digit == name}))
            if name != PALM or links:
                contact_links[name] = links
        q_rad, servo_rad = {}, {}
        for name in self.digits:
            digit = self.hand.digit(name)
            values = q[self._owner == name]
            servo_rad_values, chain = values[:len(digit.servos)], values[len(digit.servos):]
            q_rad[name] = chain.copy()
            if digit.servos:
                servo_rad[name] = servo_rad_values.copy()
        displacement = self._p_object - np.asarray(self.cylinder.center_m, dtype=float)
        gaps = pairs.gap_m[np.isfinite(pairs.gap_m)]
        return HandGraspResult(
            q_rad=q_rad, servo_rad=servo_rad, tendon_N=dict(targets), contacts=contacts, contact_links=contact_links,
            object_center_m=self._p_object.copy(), object_axis=self._axis.copy(),
            object_displacement_m=displacement, displacement_m=float(np.linalg.norm(displacement)),
            rotation_rad=_rotation_angle(self._R_object), held=held,
            residual_Nm=float(np.max(np.abs(residual[:nj]))) if nj else 0.0,
            object_residual_N=float(np.linalg.norm(residual[nj + 3:])) if self.free else None,
            object_residual_Nm=float(np.linalg.norm(object_torque)) if self.free else None,
            max_penetration_m=max(0.0, -float(np.min(gaps))) if len(gaps) else 0.0,
            joint_labels=self.joint_labels, hand_jacobian=hand_jacobian, joint_stiffness=np.diag(self._K),
            programs=programs, release_programs=release_programs, solve_time_s=solve_time_s,
            cylinder=self.cylinder, parameters=self.parameters, free=self.free,
            axis_tilt_rad=float(math.acos(max(-1.0, min(1.0, float(self._axis @ np.asarray(self.cylinder.axis)))))),
            max_contact_gap_m=max((abs(float(pairs.gap_m[row])) for row, _ in rows_contacts if pairs.near[row]),
                                  default=0.0))


def hand_grasp(cylinder: GraspCylinder, tendon_N: float | Mapping[str, float],
               parameters: HandQuasistaticParameters | None = None, *, model: str = HAND_MODEL,
               free: bool = False, digits: Sequence[str] | None = None) -> HandGraspResult:
    """`HandGraspSolver` in one call."""
    return HandGraspSolver(cylinder, parameters, model=model, free=free, digits=digits).grasp(tendon_N)


# The tension (N) at which the default placements of 40-60 mm cylinders are held (tuned with
# `HandGraspSolver`, free object, mu = 0.5: see tests/test_hand_quasistatic.py).
DEFAULT_GRASP_TENDON_N = 10.0
# The default placement's offset of the cylinder's distal side beyond the palm's distal edge
# (m): 5 mm makes the proximal phalanges and the thumb's tip both reach it (tuned, D 40-60 mm).
DEFAULT_DISTAL_OFFSET_m = 0.005


def default_cylinder(hand: Hand, diameter_m: float, *, length_m: float = 0.15, mass_kg: float = 0.2,
                     clearance_m: float = 0.002, distal_offset_m: float = DEFAULT_DISTAL_OFFSET_m,
                     reach_tendon_N: float = DEFAULT_GRASP_TENDON_N) -> GraspCylinder:
    """A cylinder in front of the palm that the fingers and the thumb both wrap.

    Axis along the palm's y (across the palm, the fingers wrap it), centre over the palm's
    centre line at z = R + ``clearance_m`` above the palmar face, and at x = L/2 - R +
    ``distal_offset_m`` (its distal side that far beyond the palm's distal edge, where the
    fingers rise). Raises `InputError` when it overlaps the palm or the open hand, or when no
    digit's link touches it on the free closing up to ``reach_tendon_N`` (out of reach).
    """
    if isinstance(diameter_m, bool) or not isinstance(diameter_m, (int, float)) or not math.isfinite(diameter_m) \
            or not 0 < diameter_m <= MAX_DIAMETER_m:
        raise InputError(f"the cylinder's diameter must be in (0, {MAX_DIAMETER_m}] m, got {diameter_m!r}")
    if not (math.isfinite(clearance_m) and clearance_m >= 0):
        raise InputError(f"clearance_m must be a finite number >= 0 (m), got {clearance_m!r}")
    (x0, x1), (y0, y1), _ = hand.palm_box_m
    radius = 0.5 * diameter_m
    cylinder = GraspCylinder(float(diameter_m), (x1 - radius + distal_offset_m, 0.5 * (y0 + y1), radius + clearance_m),
                             length_m=length_m, mass_kg=mass_kg)
    if not HandGraspSolver(cylinder, model=hand.model).reaches(reach_tendon_N):
        raise InputError(f"the cylinder (D = {diameter_m} m) is out of reach of every digit up to "
                         f"{reach_tendon_N:.4g} N: use a larger diameter or a stronger tendon")
    return cylinder
