r"""The hand's quasi-static frictional grasp of one cylinder, in 3D.

The hand is a mechanism of the one contact solver (`drake_hand.physics.quasistatic.solver`,
whose docstring holds the program, the exact Coulomb correction and the ramp's refinement
until the rest forces converge): every digit's tendon and joint springs act as an
impedance (the thumb's abduction held by its servo, a stiff spring at the commanded
angle), each program's duals are the contact forces, the friction lies in an m-gon
inscribed in the cone (``cone_edges``, 8 by default: between edges it reaches
mu cos(pi/m) f_n, 0.924 mu for m = 8), the joints stay inside their limits. For a finger
whose plane is normal to the cylinder's axis the edges k = 0, m/2 are the planar finger's
two cone sides, so the hand's finger closes as the single finger does. Rolling resistance
is kept (``eta_m``, about b = t x n).

Fixed object (default): the cylinder is held at its pose. Free object (``free=True``): the
hand closes with the object held (a robot arm placing it), then releases it under gravity
(``gravity_m_per_s2``, palm frame) and iterates at the final tension until at rest, or gives
it up (dropped) once its centre moved more than its size (or the held displacement, if larger)
from where it was placed. "Held" is `drake_hand.physics.geometry.objects.HeldRule`, the simulation's
rule too: the released object came to rest with its centre within ``held_displacement_m``
(10 mm) and its frame turned by at most ``held_rotation_rad`` (10 deg) from its placement,
relative to the palm. A grasp that never settles raises `SolverError`.

Converged by default. The closing is the finger's: exact Coulomb steps between events, the ramp
doubled from 8 increments until no rest force changes by more than ``tolerance`` (1 %) of the
largest (``converged``, ``error_estimate_N``; the solver's refinement). A free object is closed on
held and released once:

    N* = the refined closing's increments with the object held fixed at its placement,
    rest = the free grasp at N* increments (held while closing, then released)              (2)

so ``converged`` and ``error_estimate_N`` are the closing's. The release is not refined by the ramp
(its rest is reached by programs whose step is the object's trust box): a released object that slides
comes to one of many frictional rests, and the forces of a contact that comes or goes on the way
differ between closings that agree to 1 % (measured, the default free 50 mm cylinder released after 8
and after 16 increments: at rest 2.2 mm apart, 5.1 mm and 10.2 deg against 7.2 mm and 14.8 deg from its
placement, both not held, the middle finger's link 3 at 0.72 against 0.08 N; the 60 mm one released
after 16 increments does not come to rest within 1500 programs, after 8 it is held, 4.6 mm and 6.5 deg,
where SAP lets it slide 28 mm). On envelope grasps (several contacts per
finger, the thumb at 25-40 N) the refinement often reaches its ``max_steps`` without meeting the
tolerance (measured on the envelope plans: 2 of 24 verified placements converged, the others ended at 256 increments
0.02-9.8 N apart, the thumb's force alternating between two branches), and some such closings never come to rest
(`SolverError`); the result then says ``converged`` False with its ``error_estimate_N``.
``SURROGATE`` is the cheaper closing of the searches (one ramp of 20 corrected programs, not refined),
never the reported answer.

The object's record (`HandGraspResult.object_record`, JSON ``object``): its shape and mass, its
final pose (position, quaternion w x y z and rotation matrix of X_PO; the centre of mass), its
displacement and rotation, and the wrench balance at rest about its centre of mass c,

    F = sum_i (f_n,i n_i + f_t,i) + m g,    M = sum_i (p_i - c) x (f_n,i n_i + f_t,i),        (1)

the contacts' forces on the object (hand's points p_i) and its weight (free objects; a fixed
object's F, M is what its support takes). At a quasi-static rest of a free object F and M vanish
to the solver's tolerance.

Size. A power grasp needs the digits to reach around the object: a finger of length L_f wraps
a quarter of the circumference of an object of diameter D when L_f = pi D / 4, beyond which the
finger's tip cannot pass the object's equator to oppose the thumb and the palm. The largest
object the hand holds is therefore D_max = 4 L_f / pi with L_f the longest finger
(`hand_span_m`; 112 mm for the default hand's 88 mm middle finger); an object whose smallest
width across (`solver.grasp_size_m` x 2) exceeds it is refused with "larger than the
hand can hold".

Digits outside ``digits`` stay open (their spring references, zero tension) and have no
contact rows; the open hand (every digit) must clear the cylinder. The cylinder's flat
ends are not contact surfaces: a link nearest its end raises `InputError`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, SpatialInertia

from drake_hand.errors import InputError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.contact import HandContact, digit_answers, touched_links
from drake_hand.physics.geometry.objects import (
    GraspCylinder,
    HeldRule,
    check_held_displacement_m,
    held_rule,
    object_record,
    object_wrench,
    pose_change,
)
from drake_hand.physics.model.finger import check_tendon_N
from drake_hand.physics.model.hand import (
    HAND_MODEL,
    GLASS_GRAVITY_P_m_per_s2,
    Hand,
    add_hand,
    digit_tensions,
    hand_from_plant,
)
from drake_hand.physics.quasistatic.solver import (
    PALM,
    ContactParameters,
    ContactSolver,
    LinkCapsule,
    Mechanism,
    PalmFace,
    RestState,
    SolverObject,
    capsule_frames,
    grasp_size_m,
    joint_limits,
    object_pose,
    solver_object,
)

# The cheap closing of a search (`HandQuasistaticParameters.surrogate`): one ramp of 20 programs, each
# followed by the exact Coulomb step in its modes, not refined.
SURROGATE_STEPS = 20
SURROGATE = {"events": False, "steps": SURROGATE_STEPS, "tolerance": None}


@dataclasses.dataclass(frozen=True)
class HandQuasistaticParameters(ContactParameters):
    """Parameters of the hand's quasi-static grasp: `ContactParameters` with the hand's defaults.

    The default closing is the finger's: exact Coulomb steps between events, the ramp doubled from
    8 increments until its rest forces agree to 1 % of the largest (``converged``, ``error_estimate_N``).
    A free object's closing (object held) is the one refined; its release then runs once from that
    closing (`HandGraspSolver.grasp`).

    Args:
        mu: Coulomb friction coefficient (0.5 is the hand model's contact mu).
        cone_edges: edges of the inscribed polygonal friction cone (8).
        steps: the ramp's increments of the first run (None: 8 for exact steps between events).
        tolerance: the closing is converged when doubling its increments changes no rest force by
            more than this fraction of the largest (default 0.01); None: one run of ``steps``.
        link_gravity: the links' weight (``gravity_m_per_s2``) in tau.
        gravity_m_per_s2: gravity in the palm frame, on the free object (and the links when
            ``link_gravity``); default the glass pose (along +y, the cylinder's axis vertical).
        held_displacement_m: the `HeldRule`'s bound on the released object's final displacement (m); None:
            the rule's default (10 mm).
        held_rotation_rad: its bound on the final rotation (rad); None: the rule's default (10 deg).
        events: True (default): exact Coulomb steps between events; False: a program per ramp step, each
            corrected (first order in the step: `surrogate`).
    """

    mu: float = 0.5
    cone_edges: int | None = 8
    steps: int | None = None
    tolerance: float | None = 0.01
    link_gravity: bool = False
    gravity_m_per_s2: tuple[float, float, float] = GLASS_GRAVITY_P_m_per_s2
    held_rotation_rad: float | None = None
    events: bool = True

    def surrogate(self) -> HandQuasistaticParameters:
        """The cheap closing a search may rank placements with: one ramp of `SURROGATE_STEPS` corrected programs,
        not refined (`SURROGATE` ; not converged: its verdicts are checked by the default closing)."""
        return dataclasses.replace(self, **SURROGATE)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.cone_edges is None or self.cone_edges < 3:
            raise InputError(f"cone_edges must be an integer >= 3 for the hand, got {self.cone_edges!r}")
        if self.held_displacement_m is not None:
            check_held_displacement_m(self.held_displacement_m)
        held_rule(self.held_displacement_m, self.held_rotation_rad)  # checks the rotation bound

    @property
    def held_rule(self) -> HeldRule:
        """The rule a released object is held by (`drake_hand.physics.geometry.objects.HeldRule`)."""
        return held_rule(self.held_displacement_m, self.held_rotation_rad)


@dataclasses.dataclass(frozen=True, eq=False)
class HandGraspResult:
    """The hand's grasp at rest (or where a released object was given up).

    Vectors in the palm frame P, SI units.

    Args:
        q_rad: per active digit, its tendon chain's joint angles (Finger.joint_names order).
        servo_rad: per active digit with servos, their joint angles (the thumb's abduction).
        tendon_N: per active digit, its final tension.
        contacts: loaded contacts (digit, 1-based link; ``palm`` link 0), by digit then link.
        contact_links: per active digit (and ``palm`` if it touches), the links its loaded contacts touch
            (both links of a contact at a joint).
        object_center_m: the cylinder's centre at rest (3,).
        object_axis: its axis at rest (3,).
        object_displacement_m: centre at rest minus centre placed (3,).
        displacement_m: its norm.
        rotation_rad: the object's rotation angle from its placement.
        held: free object: True when it came to rest within the `HeldRule` (displacement and rotation);
            None fixed.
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
        steps: ramp steps of the reported run.
        converged: its rest forces agree with the run of half as many steps within the tolerance (a free
            object: its closing's, the object held; module docstring (2)).
        error_estimate_N: the largest difference of a contact force between those runs (None: one run).
        limit_torque_Nm: "digit/joint" of every joint at a limit at rest -> the stop's reaction (N m).
        object_at_rest: the object (shape, mass) at its rest pose.
        object_placed: the object as placed.
        not_held_reason: free object not held: why (the rule's broken bound, or dropped), else None.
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
    steps: int = 0
    converged: bool = True
    error_estimate_N: float | None = None
    limit_torque_Nm: dict[str, float] = dataclasses.field(default_factory=dict)
    object_at_rest: shapes.GraspObject | None = None
    object_placed: shapes.GraspObject | None = None
    not_held_reason: str | None = None

    @property
    def contact_points_m(self) -> np.ndarray:
        """(k, 3) contact points on the hand's surface."""
        return np.array([c.point_m for c in self.contacts]).reshape(-1, 3)

    @property
    def contact_normals(self) -> np.ndarray:
        """(k, 3) unit normals, hand into object."""
        return np.array([c.normal for c in self.contacts]).reshape(-1, 3)

    def forces_by_link(self, digit: str) -> dict[int, float]:
        """Normal force on each loaded link of ``digit`` (N); the other link of a contact at a joint with 0 N."""
        forces: dict[int, float] = {}
        for contact in self.contacts:
            if contact.digit == digit:
                forces[contact.link] = forces.get(contact.link, 0.0) + contact.normal_force_N
                for link in contact.links:
                    forces.setdefault(link, 0.0)
        return dict(sorted(forces.items()))

    @property
    def gravity_m_per_s2(self) -> np.ndarray:
        """The gravity on the object (palm frame; zero for a fixed object)."""
        return np.asarray(self.parameters.gravity_m_per_s2, dtype=float) if self.free else np.zeros(3)

    def object_wrench(self) -> dict:
        """The wrench balance (1) on the object at rest about its centre of mass (module docstring)."""
        return object_wrench(self.object_at_rest, self.contacts, self.gravity_m_per_s2)

    def object_record(self) -> dict | None:
        """The object's JSON record (`drake_hand.physics.geometry.objects.object_record`): shape, size, mass, final pose
        (position, quaternion w x y z, rotation matrix; palm frame), displacement and rotation from its placement,
        held and the rule, the wrench."""
        if self.object_at_rest is None:
            return None
        placed = self.object_placed if self.object_placed is not None else self.object_at_rest
        return object_record(placed, self.object_at_rest, self.contacts, self.gravity_m_per_s2, free=self.free,
                             held=self.held, not_held_reason=self.not_held_reason, rule=self.parameters.held_rule)

    def as_dict(self) -> dict:
        """The grasp's JSON (every command's): per digit its contacts and whether its state is stable
        (`contact.digit_answers`), the palm's contacts, the object's motion and rest pose, the checks."""
        return {
            "fingers": digit_answers(self.contacts, list(self.q_rad), frictionless=self.parameters.mu == 0),
            "palm_contacts": [c.as_dict() for c in self.contacts if c.digit == PALM],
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
            "object": self.object_record(),
            "held_rule": self.parameters.held_rule.as_dict(),
            "not_held_reason": self.not_held_reason,
            "mu": self.parameters.mu,
            "cone_edges": self.parameters.cone_edges,
            "tendon_N": dict(self.tendon_N),
            "q_rad": {name: q.tolist() for name, q in self.q_rad.items()},
            "servo_rad": {name: np.atleast_1d(q).tolist() for name, q in self.servo_rad.items()},
            "converged": self.converged,
            "error_estimate_N": self.error_estimate_N,
            "tolerance": self.parameters.tolerance,
            "steps": self.steps,
            "release_programs": self.release_programs,
            "at_limit": sorted(self.limit_torque_Nm),
            "limit_torque_Nm": dict(sorted(self.limit_torque_Nm.items())),
        }


def hand_span_m(hand: Hand) -> float:
    """The largest object width the hand holds, D_max = 4 L_f / pi, L_f its longest finger (module docstring)."""
    lengths = [float(np.sum(digit.finger.link_lengths_m)) for digit in hand.digits if not digit.is_thumb]
    return 4.0 * max(lengths) / math.pi


def check_object_size(hand: Hand, obj: shapes.GraspObject) -> float:
    """``obj``'s width across (twice its smallest half-size, m); InputError when the hand cannot hold it."""
    width, span = 2.0 * grasp_size_m(obj.shape), hand_span_m(hand)
    if width > span:
        raise InputError(f"the {obj.kind} is larger than the hand can hold: {width:.4g} m > {span:.4g} m "
                         f"(its smallest width across against the largest its longest finger wraps a quarter of)")
    return width


def grasped_object(obj: GraspCylinder | shapes.GraspObject) -> shapes.GraspObject:
    """The hand's object as a `shapes.GraspObject` (a `GraspCylinder` converted)."""
    if isinstance(obj, GraspCylinder):
        return shapes.from_grasp_cylinder(obj)
    if isinstance(obj, shapes.GraspObject):
        return obj
    raise InputError(f"the hand grasps a GraspCylinder or a shapes.GraspObject, got {type(obj).__name__}")


def hand_mechanism(plant: MultibodyPlant, hand: Hand, digits: Sequence[str]) -> tuple[Mechanism, tuple]:
    """The hand's active ``digits`` as a `Mechanism` (servos first in each digit, then its chain), and
    every digit's capsules (the open hand's placement check)."""
    positions = plant.GetPositions(plant.CreateDefaultContext()).copy()
    labels, q_index, v_index, K, q0, r, owner, joints = [], [], [], [], [], [], [], []
    capsules, open_capsules = [], []
    reach = 0.0
    for digit in hand.digits:
        instance = plant.GetModelInstanceByName(digit.instance)
        finger = digit.finger
        entries = [(servo.joint, servo.stiffness_Nm_per_rad, servo.command_rad, 0.0) for servo in digit.servos]
        entries += list(zip(finger.joint_names, finger.stiffness_Nm_per_rad, finger.spring_reference_rad,
                            finger.pulley_radii_m))
        for joint_name, k, reference, radius in entries:
            joint = plant.GetJointByName(joint_name, instance)
            positions[joint.position_start()] = reference
            if digit.name in digits:
                labels.append((digit.name, joint_name))
                q_index.append(joint.position_start())
                v_index.append(joint.velocity_start())
                K.append(k)
                q0.append(reference)
                r.append(radius)
                owner.append(digits.index(digit.name))
                joints.append(joint)
        links = tuple(LinkCapsule(digit.name, j + 1, plant.GetBodyByName(name, instance),
                                  float(finger.link_lengths_m[j]), float(finger.contact_surface_offset_m[j]))
                      for j, name in enumerate(finger.link_names))
        open_capsules += links
        if digit.name in digits:
            capsules += links
            lengths = np.asarray(finger.link_lengths_m)
            digit_reach = float(np.sum(np.cumsum(lengths[::-1])))
            if digit.servos:
                digit_reach += float(np.sum(lengths))
            reach = max(reach, digit_reach)
    lower, upper = joint_limits(plant, joints)
    (x0, x1), (y0, y1), _ = hand.palm_box_m
    mechanism = Mechanism(
        plant=plant, labels=tuple(labels), q_index=np.array(q_index, dtype=int), v_index=np.array(v_index, dtype=int),
        stiffness_Nm_per_rad=np.array(K), reference_rad=np.array(q0), moment_arms_m=np.array(r),
        chain_index=np.array(owner, dtype=int), chains=tuple(digits), lower_rad=lower, upper_rad=upper,
        capsules=tuple(capsules), palm=PalmFace((x0, x1), (y0, y1)), open_positions=positions, reach_m=reach)
    return mechanism, tuple(open_capsules)


class HandGraspSolver:
    """The hand's quasi-static frictional grasp of ``cylinder`` (see the module docstring).

    Builds the hand's plant (and the object's body when free) once; `grasp` runs one grasp.

    Args:
        cylinder: the cylinder in the palm frame; it must clear the palm and the open hand.
        parameters: friction, cone, ramp, tolerances.
        model: the hand's SDF.
        free: the object is released under gravity after the closing.
        digits: the active digits (default all); the others stay open without contacts.
    """

    def __init__(self, cylinder: GraspCylinder, parameters: HandQuasistaticParameters | None = None, *,
                 model: str = HAND_MODEL, free: bool = False, digits: Sequence[str] | None = None) -> None:
        grasped_object(cylinder)
        self.parameters = parameters = parameters or HandQuasistaticParameters()
        self.free = bool(free)
        plant = MultibodyPlant(0.0)
        instances = add_hand(plant, model)
        self._object_body = None
        if self.free:
            objects = plant.AddModelInstance("grasped_object")
            # Kinematics only: the solver uses the object's own mass and inertia.
            self._object_body = plant.AddRigidBody("object", objects, SpatialInertia.SolidSphereWithMass(1.0, 0.01))
        # The plant's gravity acts on the links only when asked; the object's weight is m g in the program.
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
        mechanism, self._open_capsules = hand_mechanism(plant, self.hand, self.digits)
        self.mechanism = mechanism
        if np.any(mechanism.stiffness_Nm_per_rad <= 0):
            raise InputError("the quasi-static grasp needs a positive spring stiffness at every joint")
        self.joint_labels = mechanism.labels
        self._owner = np.array([label[0] for label in mechanism.labels])
        self._core_parameters = dataclasses.replace(parameters, gravity=parameters.link_gravity)
        self._core = None
        self._closing_core = None
        self._place(cylinder)

    @property
    def trust_rad(self) -> float:
        return self._core.trust_rad

    @property
    def contact_solver(self) -> ContactSolver:
        """The contact solver of the grasp (its object's closed-form distances, the links' segments at q)."""
        return self._core

    def _place(self, cylinder: GraspCylinder | shapes.GraspObject) -> None:
        obj = grasped_object(cylinder)
        check_object_size(self.hand, obj)
        solver_obj = solver_object(obj, self._object_body)
        self._check_placement(obj, solver_obj)
        self.cylinder, self.object = cylinder, obj
        # A released object is given up (dropped) once it moved more than its size, or the held bound if larger;
        # held is decided on the rest pose by the HeldRule (`_result`).
        give_up = max(self.parameters.held_rule.displacement_m, solver_obj.size_m)
        parameters = dataclasses.replace(self._core_parameters, held_displacement_m=give_up)
        if self._core is None:
            self._core = ContactSolver(self.mechanism, [solver_obj], parameters)
        else:
            self._core.set_objects([solver_obj])
            self._core.parameters = parameters
        if self._refines_closing:
            # The free object's closing, refined with the object held where it was placed (fixed).
            held = solver_object(obj, None)
            if self._closing_core is None:
                self._closing_core = ContactSolver(self.mechanism, [held], self._core_parameters)
            else:
                self._closing_core.set_objects([held])

    @property
    def _refines_closing(self) -> bool:
        """A free object's closing is refined on its own (held), its release run once (`grasp`)."""
        p = self.parameters
        return self.free and p.tolerance is not None and (p.mu > 0 or p.eta_m > 0)

    def move_cylinder(self, cylinder: GraspCylinder | shapes.GraspObject) -> None:
        """Grasps another object (any shape, size, pose or mass) without rebuilding the plant (placement sweeps).

        A rejected placement (`InputError`) leaves the previous object in place.
        """
        self._place(cylinder)

    move_object = move_cylinder

    def _check_placement(self, obj: shapes.GraspObject, solver_obj: SolverObject) -> None:
        (x0, x1), (y0, y1), _ = self.hand.palm_box_m
        name = f"the {obj.kind} at {tuple(round(float(v), 4) for v in obj.p_WO)}"
        over = x0 <= obj.p_WO[0] <= x1 and y0 <= obj.p_WO[1] <= y1
        try:
            face = solver_obj.face_distances(self.mechanism.palm, solver_obj.position_m, solver_obj.rotation)
        except InputError:
            face = None   # its centre below the face: an overlap where it is over the palm
        if (face is None and over) or any(d.distance_m < 0 for d in face or ()) or (over and obj.p_WO[2] <= 0):
            raise InputError(f"{name} overlaps the palm: move it out along the palm's normal (z above its size)")
        context = self.plant.CreateDefaultContext()
        self.plant.SetPositions(context, self.mechanism.open_positions)
        A, B, _ = capsule_frames(self.plant, context, self._open_capsules)
        try:
            gaps = solver_obj.capsule_distances(A, B, np.array([c.radius_m for c in self._open_capsules]),
                                                solver_obj.position_m, solver_obj.rotation).distance_m
        except InputError:
            gaps = np.array([-1.0])
        for capsule, gap in zip(self._open_capsules, gaps):
            if gap < 0:
                raise InputError(f"{name} overlaps the open hand ({capsule.chain} link {capsule.link}): "
                                 "place it clear of the open digits")
        if gaps.size and np.min(gaps) < 0:
            raise InputError(f"{name} overlaps the open hand: place it clear of the open digits")

    def reaches(self, tendon_N: float, samples: int = 40) -> bool:
        """Whether some active digit's link touches the cylinder on its free closing up to ``tendon_N``.

        The free closing (no contact) of the impedance is q(T) = q0 + T r / K per joint, sampled
        at ``samples`` tensions in (0, T].
        """
        tendon_N = check_tendon_N(tendon_N)
        mech = self.mechanism
        obj = self._core.objects[0]
        for T in np.linspace(tendon_N / samples, tendon_N, samples):
            q = np.clip(mech.reference_rad + T * mech.moment_arms_m / mech.stiffness_Nm_per_rad,
                        mech.lower_rad, mech.upper_rad)
            A, B = self._core.capsule_segments(q)
            radii = np.array([capsule.radius_m for capsule in mech.capsules])
            if np.any(obj.capsule_distances(A, B, radii, obj.position_m, obj.rotation).distance_m <= 0):
                return True
        return False

    def grasp(self, tendon_N: float | Mapping[str, float]) -> HandGraspResult:
        """Ramps every active digit's tendon from 0 to ``tendon_N`` (N; one value or by digit) and settles."""
        targets = digit_tensions(tendon_N, self.digits)
        drive = np.array([targets[name] for name in self.digits])
        closing = None
        if self._refines_closing:
            # (2): the solver's refinement of the closing alone, the object held (doubling the ramp until its
            # contact forces agree to the tolerance); then the free grasp at that ramp, released once.
            closing = self._closing_core.close(drive)
            core_parameters = self._core.parameters
            self._core.parameters = dataclasses.replace(core_parameters, tolerance=None, steps=closing.steps)
            try:
                rest = self._core.close(drive)
            finally:
                self._core.parameters = core_parameters
            rest = dataclasses.replace(rest, converged=closing.converged, error_estimate_N=closing.error_estimate_N,
                                       programs=closing.programs + rest.programs,
                                       solve_time_s=closing.solve_time_s + rest.solve_time_s)
        else:
            rest = self._core.close(drive)
        if not any(c.chain != PALM for c in rest.contacts) and not any(
                c.chain != PALM for program in rest.history for c in program.contacts if c.normal_force_N > 0):
            raise InputError(f"the {self.object.kind} is out of reach of every digit at the tendon "
                             f"{max(targets.values()):.4g} N: move it closer to the digits or pull harder")
        return self._result(rest, targets)

    def _result(self, rest: RestState, targets: dict[str, float]) -> HandGraspResult:
        nj = self.mechanism.num_joints
        order = {name: i for i, name in enumerate((*self.hand.digit_names, PALM))}
        ordered = sorted(rest.contacts, key=lambda c: (order[c.chain], c.link, c.pair))
        contacts = tuple(HandContact(digit=c.chain, link=c.link, normal_force_N=c.normal_force_N,
                                     friction_N=tuple(float(v) for v in c.friction_N),
                                     point_m=tuple(float(v) for v in c.point_m),
                                     normal=tuple(float(v) for v in c.normal), mode=c.mode,
                                     links=(0,) if c.chain == PALM else
                                     touched_links(self.hand.digit(c.chain).finger, c.link, c.along_m))
                         for c in ordered)
        # The hand Jacobian at rest: the contact points' velocities w.r.t. the joints.
        self._core._set_state(rest.q_rad)
        world = self.plant.world_frame()
        context = self._core._context
        rows = []
        for c in ordered:
            if c.chain == PALM:
                rows.append(np.zeros((3, nj)))
                continue
            capsule = next(k for k in self.mechanism.capsules if k.chain == c.chain and k.link == c.link)
            X_WB = self.plant.EvalBodyPoseInWorld(context, capsule.body)
            J = self.plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, capsule.body.body_frame(),
                                                             X_WB.inverse() @ c.point_m, world, world)
            rows.append(J[:, self.mechanism.v_index])
        hand_jacobian = np.vstack(rows) if rows else np.zeros((0, nj))
        contact_links: dict[str, tuple[int, ...]] = {}
        for name in (*self.digits, PALM):
            links = tuple(sorted({link for c in contacts if c.digit == name for link in c.links}))
            if name != PALM or links:
                contact_links[name] = links
        q_rad, servo_rad = {}, {}
        for name in self.digits:
            digit = self.hand.digit(name)
            values = rest.q_rad[self._owner == name]
            q_rad[name] = values[len(digit.servos):].copy()
            if digit.servos:
                servo_rad[name] = values[:len(digit.servos)].copy()
        p_C, R = rest.object_poses[0]
        at_rest = object_pose(self.object, p_C, R)
        R0 = self.object.R_WO
        axis_placed = R0[:, 2]
        axis = R[:, 2]
        p = at_rest.p_WO
        displacement = p - self.object.p_WO
        distance, rotation = pose_change(self.object.X_WO, at_rest.X_WO)
        held, reason = rest.held, None
        if self.free:
            rule = self.parameters.held_rule
            if not rest.held:
                reason = f"dropped: it moved more than {1e3 * self._core.parameters.held_displacement_m:.3g} mm"
            else:
                reason = rule.why_not(distance, rotation)
            held = bool(rest.held and reason is None)
        return HandGraspResult(
            q_rad=q_rad, servo_rad=servo_rad, tendon_N=dict(targets), contacts=contacts, contact_links=contact_links,
            object_center_m=p.copy(), object_axis=axis, object_displacement_m=displacement,
            displacement_m=distance, rotation_rad=rotation, held=held,
            residual_Nm=rest.residual_Nm,
            object_residual_N=rest.object_residual_N[0] if self.free else None,
            object_residual_Nm=rest.object_residual_Nm[0] if self.free else None,
            max_penetration_m=rest.max_penetration_m, joint_labels=self.joint_labels, hand_jacobian=hand_jacobian,
            joint_stiffness=np.diag(self.mechanism.stiffness_Nm_per_rad), programs=rest.programs,
            release_programs=rest.release_programs, solve_time_s=rest.solve_time_s, cylinder=self.cylinder,
            parameters=self.parameters, free=self.free,
            axis_tilt_rad=float(math.acos(max(-1.0, min(1.0, float(axis @ axis_placed))))),
            max_contact_gap_m=rest.max_contact_gap_m, steps=rest.steps, converged=rest.converged,
            object_at_rest=at_rest, object_placed=self.object, not_held_reason=reason,
            error_estimate_N=rest.error_estimate_N,
            limit_torque_Nm={f"{self.joint_labels[j][0]}/{self.joint_labels[j][1]}": torque
                             for j, torque in rest.at_limit})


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
            or diameter_m <= 0:
        raise InputError(f"the cylinder's diameter must be a finite number > 0 (m), got {diameter_m!r}")
    span = hand_span_m(hand)
    if diameter_m > span:
        raise InputError(f"the cylinder is larger than the hand can hold: {diameter_m:.4g} m > {span:.4g} m "
                         f"(the largest diameter its longest finger wraps a quarter of)")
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
