"""The hand grasping a cylinder in a discrete Drake simulation (SAP, point contact).

The hand SDF (`drake_hand.physics.hand_model`, palm welded with the palm frame P at the
world origin, so palm-frame and world vectors are the same numbers) and a cylinder
(`GraspCylinder`: a Drake ``Cylinder`` of its diameter, length and pose, proximity
properties copied from a finger link's, so a hand-object pair is two equal springs in
series with the SDF's friction; visual too) in a discrete `MultibodyPlant`, as the single
finger's simulation (`drake_hand.physics.simulation`) does it, with what it established:

* one tendon per digit, each its own `TendonActuation` (the finger's system: tension ->
  T dL/dq on the digit's joint actuators) fed by a ramp 0 -> T over ``ramp_time_s``, then
  held; the thumb's abduction is not on its tendon (its gradient entry is 0) and is held
  by its servo, the SDF spring of that joint;
* every joint spring (hinges, pseudo-rigid-body joints, the abduction servo) is moved
  into the solver as its actuator's PD law (Kp = k, Kd = 0 about the rest angle, the
  `RevoluteSpring` zeroed in the context), which SAP integrates implicitly: the PRB
  joints' modes (omega ~ 1e4 rad/s) are far beyond an explicit step's reach;
* ``kLagged`` contact approximation with the finger's stiction tolerance; contact
  forces, normals and points come from the plant's `ContactResults`.

Fixed object: the cylinder is a collision body welded to the world; gravity is off by
default (the kinetostatics' setting). Free object: a floating body of the cylinder's mass
and inertia on a `QuaternionFloatingJoint`; gravity is a world vector, by default
`GLASS_GRAVITY_P_m_per_s2` (along the cylinder's default axis, the thumb on top).

Free-object protocol. The object must stay where it was placed while the hand closes (a
robot arm holds it there), then be let go. Its floating joint is *locked* during the
closing (`Joint.Lock`: SAP keeps the joint's velocities zero as a constraint, so the
object is held exactly, with no arm spring to tune and no second plant to copy the hand's
state into) and unlocked at the release time: once the hand has come to rest after the
ramp (joint speeds below ``rest_speed_rad_per_s`` over `REST_WINDOW_s`) or at
``ramp_time_s + max_closing_s``. From then on the object moves under gravity and the
contact forces for ``hold_time_s``; it is *held* when its displacement from the placed
pose stays below ``held_displacement_m`` to the end. A dropped object stops the run.

Settling, and friction's creep. SAP regularises friction (`drake_hand.physics.simulation`
explains it): a sticking contact slips at ~sigma w f_t dt, so with friction the joints
and the object creep slowly and may never fall below the rest speeds. A run that ends
with them above the thresholds reports ``settled: False`` with the speeds in
``unsettled_reason`` (the creep, honestly) rather than failing; only a run that blows up
(non-finite state, or joint speeds above `UNSTABLE_SPEED_rad_per_s`) raises `SolverError`.

Grasp quality in simulation: `resisted_force` holds the free object as above, then, for
each of +-x, +-y, +-z of the palm frame, restores the held state and ramps an external
force on the object's centre (an `ExternallyAppliedSpatialForce` from `ObjectPush`) at
``rate_N_per_s`` up to ``max_force_N``: the resisted force is the largest applied force
at which the object was still within ``slip_displacement_m`` of where the push began.
One ramp per direction (six runs from one closing); the answer is within
rate x `sample_period_s` of the sampled onset, and a dynamic overshoot of about
rate (6 m x / rate)^(1/3) can add to it (the object needs time to travel x once it slips).
It is not the friction capacity alone: under a push the grasp also tilts and the digits
yield (measured on the tests' 50 mm grasp: +y 3.3 N, -y 2.1 N, against mu sum f_n = 4.0 N).

The hand starts relaxed (every joint at its spring's rest angle); an object overlapping
the relaxed hand by more than `OVERLAP_m` is refused with an `InputError`.

Performance and contact model (measured on the shared 2-core machine at load ~2, one
process; the tests' grasps: fixed 60 mm, free 50 mm of 50 g, fingers 5 N, thumb 20 N,
mu 0.5). Building the diagram takes 0.2-0.4 s. Point contact: the SDF declares no
hydroelastic properties, and point contact is what the quasi-static solvers model.

* ``contact_approximation="lagged"`` (default; Hunt-Crossley with the SDF's stiffness,
  as the finger's simulation), time step 1 ms: fixed 1.3 s simulated in 0.8-1.1 s of wall
  time, free (closing, release, 1 s of hold) 1.6 s in 1.0-1.2 s; penetrations are F/k
  (4 um at 2.6 N). Neither quite reaches the rest speed 1e-2 rad/s: the distal links and
  the thumb stick-slip (spikes to 0.2 rad/s, 1.0-1.1e-2 rad/s at the end), reported in
  ``unsettled_reason``. SAP's near-rigid threshold (0 or Drake's 1) changes nothing here.
* time step: 2 ms is 1.3x faster but loses the free grasp (the object drops); 0.5 ms
  settles the free grasp (4.7e-3 rad/s) at 2.4x the cost of 1 ms, the fixed one not.
* ``"sap"`` settles both (fixed 0.5 s wall, free 1.3 s) but only because its near-rigid
  regularisation softens the gram-scale links' contacts 100-1000x (penetrations 0.3-2.7 mm
  at 0.1-2.4 N; 0.01-0.13 mm with the threshold at 0): not the SDF's contact.
* ``"similar"``: joints at 0.2-0.5 rad/s at the end, no better.

The push test of the free 50 mm grasp (5 N/s, 5 mm, 10 N cap): +x 0.95, -x 0.85, +y 3.7,
-y 2.5, +z 1.4, -z 6.1 N (mu sum f_n = 4.0 N), 3.3 s of wall time for the six ramps.
Across the axis the 5 mm are reached by the digits yielding as much as by slipping (the
grasp is ~200 N/m stiff there): the answer is "the force that moves it 5 mm".
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, ProximityProperties, Role, RoleAssign
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    CoulombFriction,
    DiscreteContactApproximation,
    ExternallyAppliedSpatialForce,
    MultibodyPlant,
)
from pydrake.multibody.tree import (
    ForceElementIndex,
    JacobianWrtVariable,
    MultibodyForces,
    PdControllerGains,
    QuaternionFloatingJoint,
    RevoluteSpring,
    SpatialInertia,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_hand.errors import InputError, ModelError, SolverError
from drake_hand.physics.contact import HandContact
from drake_hand.physics.hand_model import (
    HAND_MODEL,
    PALM_BODY,
    GLASS_GRAVITY_P_m_per_s2,
    Hand,
    add_hand,
    digit_tensions,
    load_hand,
)
from drake_hand.physics.objects import GraspCylinder, held_limit_m
from drake_hand.physics.simulation import (
    REST_WINDOW_s,
    STICTION_TOLERANCE_m_per_s,
    TendonActuation,
)

HAND_TIME_STEP_s = 1e-3
# SAP's discrete contact approximations by name (module docstring: why "lagged").
CONTACT_APPROXIMATIONS = {"sap": DiscreteContactApproximation.kSap,
                          "lagged": DiscreteContactApproximation.kLagged,
                          "similar": DiscreteContactApproximation.kSimilar}
DEFAULT_CONTACT_APPROXIMATION = "lagged"
OBJECT_NAME = "grasp_cylinder"
OBJECT_JOINT = "grasp_cylinder_free"
# A joint faster than this is no creep or closing motion (a closing finger moves at
# ~10 rad/s): the step has blown up.
UNSTABLE_SPEED_rad_per_s = 1e4
# Palm-frame axes of the push test, in this order.
PUSH_DIRECTIONS = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0),
                   "-y": (0.0, -1.0, 0.0), "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0)}
# An object placed deeper than this into the relaxed hand is refused (an initial overlap
# would start the simulation with a large contact force).
OVERLAP_m = 1e-3
# A contact whose friction is at least this fraction of mu f_n is on the cone: "sliding"
# (SAP's sticking contacts creep well inside it, at 0.8 mu f_n and less; see simulation.py).
SLIDING_CONE_FRACTION = 0.99
# A joint this close to a position limit is taken to rest on it.
AT_LIMIT_rad = 1e-3
_OBJECT_COLOR = np.array([0.8, 0.75, 0.6, 0.6])


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def cylinder_pose(cylinder: GraspCylinder) -> RigidTransform:
    """X_PC: the cylinder's frame (z along its axis, origin at its centre) in the palm frame."""
    return RigidTransform(RotationMatrix.MakeFromOneVector(np.asarray(cylinder.axis), 2),
                          np.asarray(cylinder.center_m))


class ObjectPush(LeafSystem):
    """An external force on the object's body origin, ramped along a direction.

    Numeric parameter (one place, so a restored context restarts it): unit direction (3),
    start time t0 (s), rate (N/s), cap (N); the force is
    direction x min(rate max(t - t0, 0), cap). Output ``object_push``: a list of one
    `ExternallyAppliedSpatialForce` for the plant's applied spatial force input.
    """

    def __init__(self, body_index):
        super().__init__()
        self._body_index = body_index
        self._parameter = self.DeclareNumericParameter(BasicVector(np.zeros(6)))
        self.DeclareAbstractOutputPort("object_push", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._push)

    def set_push(self, context, direction, start_s: float, rate_N_per_s: float, max_force_N: float) -> None:
        parameter = context.get_mutable_numeric_parameter(self._parameter)
        parameter.SetFromVector(np.array([*direction, start_s, rate_N_per_s, max_force_N], dtype=float))

    def force_N(self, context) -> np.ndarray:
        p = context.get_numeric_parameter(self._parameter).get_value()
        return p[:3] * min(p[4] * max(context.get_time() - p[3], 0.0), p[5])

    def _push(self, context, output) -> None:
        push = ExternallyAppliedSpatialForce()
        push.body_index = self._body_index
        push.p_BoBq_B = np.zeros(3)
        push.F_Bq_W = SpatialForce(np.zeros(3), self.force_N(context))
        output.set_value([push])


@dataclasses.dataclass
class HandScene:
    """The grasp diagram and what is needed to read it (see `build_hand_scene`)."""

    diagram: object
    plant: MultibodyPlant
    scene_graph: object
    hand: Hand
    cylinder: GraspCylinder
    free: bool
    tendon_N: dict[str, float]
    time_step_s: float
    ramp_time_s: float
    object_geometry: object
    object_body: object = None
    object_joint: object = None
    push: ObjectPush | None = None
    visualizer: MeshcatVisualizer | None = None
    springs: tuple = ()
    body_labels: dict = dataclasses.field(default_factory=dict)
    joint_index: dict = dataclasses.field(default_factory=dict)
    hand_velocity_index: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=int))

    def prepare(self, plant_context) -> None:
        """The relaxed hand (every joint at its spring's rest angle, within its limits) and the
        `RevoluteSpring`s zeroed whose law the actuators' PD gains carry (module docstring)."""
        for spring in self.springs:
            joint = spring.joint()
            angle = float(np.clip(spring.default_nominal_angle(), joint.position_lower_limits()[0],
                                  joint.position_upper_limits()[0]))
            joint.set_angle(plant_context, angle)
            spring.SetStiffness(plant_context, 0.0)

    def check_no_overlap(self, plant_context) -> None:
        """Raises InputError when the placed object overlaps the relaxed hand by more than `OVERLAP_m`."""
        query = self.plant.get_geometry_query_input_port().Eval(plant_context)
        inspector = query.inspector()
        overlaps = []
        for pair in query.ComputePointPairPenetration():
            if self.object_geometry not in (pair.id_A, pair.id_B) or pair.depth <= OVERLAP_m:
                continue
            other = pair.id_B if pair.id_A == self.object_geometry else pair.id_A
            body = self.plant.GetBodyFromFrameId(inspector.GetFrameId(other))
            digit, link = self.body_labels.get(body.index(), ("palm", 0))
            overlaps.append((pair.depth, "the palm" if digit == "palm" else f"{digit} link {link}"))
        if self.object_body is None:
            # A welded object and the palm are both fixed to the world: their pair is filtered
            # out of contact, so measure the palm's overlap directly.
            palm = self.plant.GetBodyByName(PALM_BODY)
            for geometry in self.plant.GetCollisionGeometriesForBody(palm):
                depth = -query.ComputeSignedDistancePairClosestPoints(self.object_geometry, geometry).distance
                if depth > OVERLAP_m:
                    overlaps.append((depth, "the palm"))
        if overlaps:
            listed = ", ".join(f"{where} by {depth * 1e3:.1f} mm" for depth, where in sorted(overlaps, reverse=True))
            raise InputError(f"the cylinder overlaps the relaxed hand ({listed}): place it clear of the hand "
                             "(centre at least R above the palmar face)")

    def digit_positions(self, plant_context) -> dict[str, np.ndarray]:
        """Per digit its tendon joints' angles in article order (the thumb's without abduction)."""
        q = self.plant.GetPositions(plant_context)
        return {name: q[index].copy() for name, index in self.joint_index.items()}

    def joint_angles(self, plant_context) -> dict[str, dict[str, float]]:
        """Per digit every joint's angle by joint name (the thumb's abduction too)."""
        angles = {}
        for digit in self.hand.digits:
            instance = self.plant.GetModelInstanceByName(digit.instance)
            angles[digit.name] = {self.plant.get_joint(index).name():
                                  float(self.plant.get_joint(index).GetOnePosition(plant_context))
                                  for index in self.plant.GetJointIndices(instance)
                                  if self.plant.get_joint(index).num_positions() == 1}
        return angles

    def object_pose(self, plant_context) -> RigidTransform:
        if self.object_body is None:
            return cylinder_pose(self.cylinder)
        return self.object_body.EvalPoseInWorld(plant_context)

    def max_joint_speed(self, plant_context) -> float:
        v = self.plant.GetVelocities(plant_context)[self.hand_velocity_index]
        return float(np.max(np.abs(v))) if v.size else 0.0

    def object_speed_m_per_s(self, plant_context) -> float:
        """|v| of the object's centre plus |w| R (the fastest point of its side)."""
        if self.object_body is None:
            return 0.0
        V = self.object_body.EvalSpatialVelocityInWorld(plant_context)
        return float(np.linalg.norm(V.translational()) + np.linalg.norm(V.rotational()) * self.cylinder.radius_m)

    def pair_mu(self, hand_geometry) -> float:
        """The hand-object friction of a hand geometry's pair, combined as Drake does: 2 mu_a mu_b / (mu_a + mu_b)."""
        inspector = self.scene_graph.model_inspector()

        def mu_of(geometry) -> float:
            properties = inspector.GetProximityProperties(geometry)
            if properties is None or not properties.HasProperty("material", "coulomb_friction"):
                return 0.0
            return float(properties.GetProperty("material", "coulomb_friction").dynamic_friction())

        a, b = mu_of(hand_geometry), mu_of(self.object_geometry)
        return 0.0 if a + b == 0 else 2 * a * b / (a + b)

    def _pairs(self, plant_context):
        """(label, force on the object, normal hand -> object, point, hand body index, pair mu, slip speed)
        per hand-object point pair."""
        results = self.plant.get_contact_results_output_port().Eval(plant_context)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            # contact_force() acts on body B; nhat_BA_W points from B into A.
            if pair.id_A == self.object_geometry:
                body, force, normal, other = info.bodyB_index(), -info.contact_force(), pair.nhat_BA_W, pair.id_B
            elif pair.id_B == self.object_geometry:
                body, force, normal, other = info.bodyA_index(), info.contact_force(), -pair.nhat_BA_W, pair.id_A
            else:
                continue  # digit-digit contact
            yield (self.body_labels.get(body, ("palm", 0)), np.asarray(force), np.asarray(normal),
                   np.asarray(info.contact_point()), body, self.pair_mu(other), info.slip_speed())

    def contacts(self, plant_context) -> list[HandContact]:
        """One `HandContact` per touching (digit, link), its point pairs summed (palm frame = world)."""
        totals: dict[tuple[str, int], list] = {}
        mu_of: dict[tuple[str, int], float] = {}
        for label, force, normal, point, _, mu, _ in self._pairs(plant_context):
            mu_of[label] = mu
            entry = totals.setdefault(label, [np.zeros(3), np.zeros(3), np.zeros(3), 0])
            entry[0] += force
            # Normals weighted by their normal force (a unit weight keeps a force-free pair's normal).
            entry[1] += normal * (1.0 + max(float(force @ normal), 0.0) * 1e6)
            entry[2] += point
            entry[3] += 1
        order = {name: i for i, name in enumerate(self.hand.digit_names)}
        contacts = []
        for (digit, link), (force, normal_sum, point_sum, count) in sorted(
                totals.items(), key=lambda item: (order.get(item[0][0], len(order)), item[0][1])):
            normal = normal_sum / np.linalg.norm(normal_sum)
            normal_force = float(force @ normal)
            friction = force - normal_force * normal
            mu = mu_of[(digit, link)]
            mode = None  # frictionless: neither sticks nor slides in the Coulomb sense
            if mu > 0:
                saturated = np.linalg.norm(friction) >= SLIDING_CONE_FRACTION * mu * max(normal_force, 0.0)
                mode = "sliding" if saturated else "sticking"
            contacts.append(HandContact(digit=digit, link=link, normal_force_N=normal_force,
                                        friction_N=tuple(float(v) for v in friction),
                                        point_m=tuple(float(v) for v in point_sum / count),
                                        normal=tuple(float(v) for v in normal), mode=mode))
        return contacts

    def max_slip_speed_m_per_s(self, plant_context) -> float:
        return max((slip for *_, slip in self._pairs(plant_context)), default=0.0)

    def joints_at_limit(self, plant_context) -> tuple[tuple[str, str], ...]:
        """(digit, joint) of every hand joint within `AT_LIMIT_rad` of a position limit."""
        at_limit = []
        for digit in self.hand.digits:
            instance = self.plant.GetModelInstanceByName(digit.instance)
            for index in self.plant.GetJointIndices(instance):
                joint = self.plant.get_joint(index)
                if joint.num_positions() != 1:
                    continue
                q = joint.GetOnePosition(plant_context)
                if (q > joint.position_upper_limits()[0] - AT_LIMIT_rad
                        or q < joint.position_lower_limits()[0] + AT_LIMIT_rad):
                    at_limit.append((digit.name, joint.name()))
        return tuple(at_limit)

    def residual_Nm(self, plant_context) -> float:
        """max |B u + tau_elements + sum_c J_c^T F_c| over the hand's joints, all from the plant.

        Joints at a limit (whose reaction SAP does not report) are left out, as are
        contact between digits and joint damping (d v).
        """
        plant = self.plant
        zero = np.zeros(plant.num_velocities())
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(plant_context, forces)
        tau = (plant.CalcInverseDynamics(plant_context, zero, MultibodyForces(plant))
               - plant.CalcInverseDynamics(plant_context, zero, forces))
        tau = tau + plant.MakeActuationMatrix() @ plant.get_net_actuation_output_port().Eval(plant_context)
        world = plant.world_frame()
        for _, force, _, point, body_index, _, _ in self._pairs(plant_context):
            frame = plant.get_body(body_index).body_frame()
            p_BoC_B = frame.CalcPoseInWorld(plant_context).inverse() @ point
            J = plant.CalcJacobianTranslationalVelocity(plant_context, JacobianWrtVariable.kV, frame, p_BoC_B,
                                                        world, world)
            tau = tau - J.T @ force
        limited = set()
        for digit, name in self.joints_at_limit(plant_context):
            limited.add(plant.GetJointByName(name, plant.GetModelInstanceByName(
                self.hand.digit(digit).instance)).velocity_start())
        rows = [v for v in self.hand_velocity_index if v not in limited]
        return float(np.max(np.abs(tau[rows]))) if rows else 0.0


def build_hand_scene(
    cylinder: GraspCylinder,
    tendon_N,
    *,
    model: str = HAND_MODEL,
    free: bool = False,
    gravity_m_per_s2=None,
    mu: float | None = None,
    time_step_s: float = HAND_TIME_STEP_s,
    ramp_time_s: float = 0.3,
    push: bool = False,
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION,
    meshcat=None,
) -> HandScene:
    """The diagram: the hand (palm at the world origin) and the cylinder, one tendon per digit.

    Args:
        cylinder: the object, in the palm frame.
        tendon_N: one tension for every digit, or a dict digit name -> tension (others 0).
        free: a floating object of the cylinder's mass, else welded to the world.
        gravity_m_per_s2: the world's gravity; None: `GLASS_GRAVITY_P_m_per_s2` when free,
            none when fixed.
        mu: the hand-object friction (overrides the ``mu`` of every hand geometry, the
            palm's too, and the object's); None: the SDF's (the object copies a finger
            link's).
        push: add an `ObjectPush` on the free object (for `resisted_force`).
        contact_approximation: one of `CONTACT_APPROXIMATIONS` (module docstring).
        meshcat: add a MeshcatVisualizer and a ContactVisualizer (force arrows) there.
    """
    if not isinstance(cylinder, GraspCylinder):
        raise InputError(f"the object must be a GraspCylinder, got {type(cylinder).__name__}")
    if mu is not None and (isinstance(mu, bool) or not isinstance(mu, (int, float)) or not math.isfinite(mu)
                           or mu < 0):
        raise InputError(f"mu must be a finite number >= 0, got {mu!r}")
    time_step_s = _positive("time_step_s", time_step_s)
    if time_step_s > 0.01:
        raise InputError(f"time_step_s must be <= 0.01 s, got {time_step_s}")
    if isinstance(ramp_time_s, bool) or not isinstance(ramp_time_s, (int, float)) or not 0 <= ramp_time_s < 60:
        raise InputError(f"ramp_time_s must be in [0, 60) s, got {ramp_time_s!r}")
    if push and not free:
        raise InputError("an external push needs a free object (free=True)")
    if contact_approximation not in CONTACT_APPROXIMATIONS:
        raise InputError(f"contact_approximation must be one of {list(CONTACT_APPROXIMATIONS)}, "
                         f"got {contact_approximation!r}")
    hand = load_hand(model)
    tensions = digit_tensions(tendon_N, hand.digit_names)
    if gravity_m_per_s2 is None:
        gravity_m_per_s2 = GLASS_GRAVITY_P_m_per_s2 if free else (0.0, 0.0, 0.0)
    gravity = np.asarray(gravity_m_per_s2, dtype=float)
    if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
        raise InputError(f"gravity must be a finite 3-vector (m/s^2), got {gravity_m_per_s2!r}")

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step_s)
    hand_instances = add_hand(plant, model)
    plant.mutable_gravity_field().set_gravity_vector(gravity)
    plant.set_contact_model(ContactModel.kPoint)
    plant.set_discrete_contact_approximation(CONTACT_APPROXIMATIONS[contact_approximation])
    plant.set_stiction_tolerance(STICTION_TOLERANCE_m_per_s)

    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    first = hand.digits[0]
    link_geometries = plant.GetCollisionGeometriesForBody(
        plant.GetBodyByName(first.finger.link_names[0], plant.GetModelInstanceByName(first.instance)))
    if not link_geometries or inspector.GetProximityProperties(link_geometries[0]) is None:
        raise ModelError(f"{model}: {first.instance} {first.finger.link_names[0]} has no collision geometry "
                         "with proximity properties (the object copies them)")

    def with_mu(properties) -> ProximityProperties:
        properties = ProximityProperties(properties)
        if mu is not None:
            properties.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
        return properties

    if mu is not None:
        for instance in hand_instances:
            for index in plant.GetBodyIndices(instance):
                for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(index)):
                    scene_graph.AssignRole(source, geometry, with_mu(inspector.GetProximityProperties(geometry)),
                                           RoleAssign.kReplace)
    properties = with_mu(inspector.GetProximityProperties(link_geometries[0]))
    shape = CylinderShape(cylinder.radius_m, cylinder.length_m)
    X_PC = cylinder_pose(cylinder)
    body = joint = None
    if free:
        instance = plant.AddModelInstance(OBJECT_NAME)
        inertia = SpatialInertia.SolidCylinderWithMass(cylinder.mass_kg, cylinder.radius_m, cylinder.length_m,
                                                       np.array([0.0, 0.0, 1.0]))
        body = plant.AddRigidBody(OBJECT_NAME, instance, inertia)
        joint = plant.AddJoint(QuaternionFloatingJoint(OBJECT_JOINT, plant.world_frame(), body.body_frame()))
        geometry = plant.RegisterCollisionGeometry(body, RigidTransform(), shape, OBJECT_NAME, properties)
        plant.RegisterVisualGeometry(body, RigidTransform(), shape, f"{OBJECT_NAME}_visual", _OBJECT_COLOR)
    else:
        geometry = plant.RegisterCollisionGeometry(plant.world_body(), X_PC, shape, OBJECT_NAME, properties)
        plant.RegisterVisualGeometry(plant.world_body(), X_PC, shape, f"{OBJECT_NAME}_visual", _OBJECT_COLOR)
    plant.Finalize()
    if free:
        joint.SetDefaultPose(X_PC)

    springs_by_joint = {}
    for index in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(index))
        if isinstance(element, RevoluteSpring):
            springs_by_joint[(element.joint().model_instance(), element.joint().name())] = element
    springs, joint_index, body_labels, velocity_index = [], {}, {}, []
    palm = plant.GetBodyByName(PALM_BODY)
    body_labels[palm.index()] = ("palm", 0)
    for digit in hand.digits:
        instance = plant.GetModelInstanceByName(digit.instance)
        desired = []
        for index in plant.GetJointActuatorIndices(instance):
            actuator = plant.get_joint_actuator(index)
            spring = springs_by_joint.get((instance, actuator.joint().name()))
            if spring is None:
                raise ModelError(f"{model}: joint {digit.instance}/{actuator.joint().name()} has an actuator but no "
                                 "spring (the simulation carries each spring in its actuator's PD law)")
            actuator.set_controller_gains(PdControllerGains(p=spring.default_stiffness(), d=0.0))
            desired.append(spring.default_nominal_angle())
            springs.append(spring)
        rest = builder.AddSystem(ConstantVectorSource(np.concatenate([desired, np.zeros(len(desired))])))
        rest.set_name(f"{digit.name}_spring_rest_angles")
        builder.Connect(rest.get_output_port(), plant.get_desired_state_input_port(instance))
        tendon = builder.AddSystem(TendonActuation(plant, instance, digit.finger))
        tendon.set_name(f"{digit.name}_tendon")
        breaks = [0.0, max(float(ramp_time_s), 1e-9), max(float(ramp_time_s), 1e-9) + 1e6]
        tension = tensions[digit.name]
        source_system = builder.AddSystem(TrajectorySource(
            PiecewisePolynomial.FirstOrderHold(breaks, np.array([[0.0, tension, tension]]))))
        source_system.set_name(f"{digit.name}_tendon_source")
        builder.Connect(source_system.get_output_port(), tendon.get_input_port(0))
        builder.Connect(tendon.get_output_port(0), plant.get_actuation_input_port(instance))
        joint_index[digit.name] = np.array([plant.GetJointByName(name, instance).position_start()
                                            for name in digit.finger.joint_names])
        for link, name in enumerate(digit.finger.link_names, start=1):
            body_labels[plant.GetBodyByName(name, instance).index()] = (digit.name, link)
        for joint_i in plant.GetJointIndices(instance):
            hand_joint = plant.get_joint(joint_i)
            velocity_index.extend(range(hand_joint.velocity_start(),
                                        hand_joint.velocity_start() + hand_joint.num_velocities()))
    pusher = None
    if push:
        pusher = builder.AddSystem(ObjectPush(body.index()))
        pusher.set_name("object_push")
        builder.Connect(pusher.get_output_port(0), plant.get_applied_spatial_force_input_port())
    visualizer = None
    if meshcat is not None:
        from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

        parameters = MeshcatVisualizerParams()
        parameters.role = Role.kIllustration
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, parameters)
        contact_parameters = ContactVisualizerParams()
        contact_parameters.newtons_per_meter = 50.0  # 1 N drawn 20 mm long
        contact_parameters.radius = 0.001
        ContactVisualizer.AddToBuilder(builder, plant, meshcat, contact_parameters)
    diagram = builder.Build()
    diagram.set_name("drake_hand_hand_grasp")
    return HandScene(diagram=diagram, plant=plant, scene_graph=scene_graph, hand=hand, cylinder=cylinder,
                     free=bool(free), tendon_N=tensions, time_step_s=time_step_s, ramp_time_s=float(ramp_time_s),
                     object_geometry=geometry, object_body=body, object_joint=joint, push=pusher,
                     visualizer=visualizer, springs=tuple(springs), body_labels=body_labels,
                     joint_index=joint_index, hand_velocity_index=np.array(sorted(velocity_index), dtype=int))


@dataclasses.dataclass(frozen=True)
class HandSample:
    """One recorded instant of a simulated grasp (what a recording frame needs).

    Args:
        time_s: simulated time.
        q_by_digit: per digit its tendon joints' angles (article order), as
            `drake_hand.physics.hand_model.set_digit_positions` takes them.
        object_center_m: the object's centre (palm frame).
        object_rotation: its rotation from the placed pose, 3 x 3, palm frame
            (R_now = object_rotation @ R_placed; the identity for a fixed object).
        contacts: the hand-object contacts then.
    """

    time_s: float
    q_by_digit: dict[str, np.ndarray]
    object_center_m: tuple[float, float, float]
    object_rotation: np.ndarray
    contacts: tuple[HandContact, ...]


@dataclasses.dataclass(frozen=True)
class HandSimulationResult:
    """The end of a simulated grasp.

    Args:
        cylinder: the object as placed (palm frame).
        free: whether it was a free object.
        tendon_N: tension per digit.
        contacts: every touching (digit, link) with the object, palm frame, digits in the
            hand's order (the palm as digit ``palm``, link 0); ``mode`` is ``sliding`` when
            the friction is on the cone (>= `SLIDING_CONE_FRACTION` mu f_n), else
            ``sticking`` (None when frictionless).
        q_rad: per digit its tendon joints' angles (article order; the thumb's CMC
            flexion, MCP, IP).
        joints_rad: per digit every joint's angle by joint name (with the abduction).
        joints_at_limit: (digit, joint) resting on a position limit at the end.
        settled: the hand's joints (and a free object) stayed below the rest speeds over
            `REST_WINDOW_s` at the end.
        unsettled_reason: why not (the creep's speeds), None when settled.
        max_joint_speed_rad_per_s: the fastest hand joint at the end.
        object_speed_m_per_s: the free object's fastest surface point at the end (0 fixed).
        max_slip_speed_m_per_s: the fastest slip of a hand-object contact at the end.
        residual_Nm: the plant's own generalized-force balance of the hand's joints at
            the end (actuation + springs + gravity + contact), how static it is.
        object_displacement_m: the free object's centre, end minus placed (3,), palm frame.
        object_rotation_rad: the angle of its rotation from the placed pose.
        held: free object: displacement stayed within ``held_displacement_m`` (None fixed).
        held_displacement_m: that threshold.
        release_time_s: when the free object was let go (None fixed).
        sim_time_s: simulated time at the end.
        wall_time_s: wall-clock time of the simulation (building the diagram excluded).
        build_time_s: wall-clock time of building the diagram.
        time_step_s: the plant's step.
        trajectory: `HandSample`s every sample period when asked (``record``), for recordings.
    """

    cylinder: GraspCylinder
    free: bool
    tendon_N: dict[str, float]
    contacts: tuple[HandContact, ...]
    q_rad: dict[str, np.ndarray]
    joints_rad: dict[str, dict[str, float]]
    joints_at_limit: tuple[tuple[str, str], ...]
    settled: bool
    unsettled_reason: str | None
    max_joint_speed_rad_per_s: float
    object_speed_m_per_s: float
    max_slip_speed_m_per_s: float
    residual_Nm: float
    object_displacement_m: np.ndarray
    object_rotation_rad: float
    held: bool | None
    held_displacement_m: float
    release_time_s: float | None
    sim_time_s: float
    wall_time_s: float
    build_time_s: float
    time_step_s: float
    trajectory: tuple[HandSample, ...] = ()

    @property
    def object_displacement_norm_m(self) -> float:
        return float(np.linalg.norm(self.object_displacement_m))

    def digit_contacts(self, digit: str) -> tuple[HandContact, ...]:
        return tuple(contact for contact in self.contacts if contact.digit == digit)

    def contact_links(self, digit: str) -> tuple[int, ...]:
        """The touching links of ``digit``, sorted."""
        return tuple(sorted({contact.link for contact in self.digit_contacts(digit)}))

    def fingers(self) -> list[dict]:
        """Per digit (the hand's order): name and contacts (link, normal force), as the CLI's JSON."""
        return [{"name": name, "contacts": [{"link": c.link, "normal_force_N": c.normal_force_N}
                                            for c in self.digit_contacts(name)]}
                for name in self.tendon_N]

    def as_dict(self) -> dict:
        return {
            "cylinder": self.cylinder.as_dict(), "free": self.free, "tendon_N": dict(self.tendon_N),
            "fingers": self.fingers(), "contacts": [c.as_dict() for c in self.contacts],
            "q_rad": {name: [float(v) for v in q] for name, q in self.q_rad.items()},
            "joints_rad": {name: dict(angles) for name, angles in self.joints_rad.items()},
            "joints_at_limit": [list(pair) for pair in self.joints_at_limit],
            "settled": self.settled, "unsettled_reason": self.unsettled_reason,
            "max_joint_speed_rad_per_s": self.max_joint_speed_rad_per_s,
            "object_speed_m_per_s": self.object_speed_m_per_s,
            "max_slip_speed_m_per_s": self.max_slip_speed_m_per_s, "residual_Nm": self.residual_Nm,
            "object_displacement_m": [float(v) for v in self.object_displacement_m],
            "object_displacement_norm_m": self.object_displacement_norm_m,
            "object_rotation_rad": self.object_rotation_rad, "held": self.held,
            "held_displacement_m": self.held_displacement_m, "release_time_s": self.release_time_s,
            "sim_time_s": self.sim_time_s, "wall_time_s": self.wall_time_s, "build_time_s": self.build_time_s,
            "time_step_s": self.time_step_s,
        }


class _Run:
    """A simulator on a `HandScene`, advanced in samples with the checks every run shares."""

    def __init__(self, scene: HandScene, sample_period_s: float, record: bool):
        self.scene = scene
        self.simulator = Simulator(scene.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = scene.plant.GetMyContextFromRoot(self.context)
        scene.prepare(self.plant_context)
        scene.check_no_overlap(self.plant_context)
        self.sample_period_s = sample_period_s
        self.record = record
        self.trajectory = []
        self.X_WO0 = scene.object_pose(self.plant_context)
        self.sample()

    @property
    def time_s(self) -> float:
        return float(self.context.get_time())

    def displacement(self, X_WO0: RigidTransform | None = None) -> tuple[np.ndarray, float]:
        X0 = X_WO0 or self.X_WO0
        X = self.scene.object_pose(self.plant_context)
        angle = (X0.rotation().inverse() @ X.rotation()).ToAngleAxis().angle()
        return X.translation() - X0.translation(), float(angle)

    def step(self) -> None:
        """Advances one sample; raises SolverError when the state blows up."""
        scene, plant_context = self.scene, self.plant_context
        t = self.time_s + self.sample_period_s
        try:
            self.simulator.AdvanceTo(t)
        except RuntimeError as error:
            first = str(error).strip().splitlines()[0] if str(error).strip() else repr(error)
            raise SolverError(f"the hand simulation failed at t = {t:.3f} s (time step {scene.time_step_s:g} s): "
                              f"{first}") from None
        v = scene.plant.GetVelocities(plant_context)
        speed = scene.max_joint_speed(plant_context)
        if not np.all(np.isfinite(v)) or speed > UNSTABLE_SPEED_rad_per_s:
            raise SolverError(f"the hand simulation is unstable at t = {t:.3f} s (joint speed {speed:.3g} rad/s, "
                              f"time step {scene.time_step_s:g} s): lower time_step_s")
        self.sample()

    def sample(self) -> None:
        """Records a `HandSample` when recording."""
        scene, plant_context = self.scene, self.plant_context
        if self.record:
            X = scene.object_pose(plant_context)
            rotation = X.rotation() @ self.X_WO0.rotation().inverse()
            self.trajectory.append(HandSample(
                time_s=self.time_s, q_by_digit=scene.digit_positions(plant_context),
                object_center_m=tuple(float(v) for v in X.translation()), object_rotation=rotation.matrix(),
                contacts=tuple(scene.contacts(plant_context))))

    def at_rest(self, rest_speed_rad_per_s: float, rest_object_speed_m_per_s: float) -> bool:
        return (self.scene.max_joint_speed(self.plant_context) < rest_speed_rad_per_s
                and self.scene.object_speed_m_per_s(self.plant_context) < rest_object_speed_m_per_s)

    def run_until_rest(self, end_s: float, earliest_s: float, rest_speed_rad_per_s: float,
                       rest_object_speed_m_per_s: float, stop=None) -> bool:
        """Advances to rest (after ``earliest_s``, over REST_WINDOW_s) or ``end_s``; True at rest.

        ``stop()`` returning True ends the run early (not at rest).
        """
        quiet_since = None
        while self.time_s < end_s - 1e-9:
            self.step()
            if stop is not None and stop():
                return False
            if self.time_s >= earliest_s - 1e-9 and self.at_rest(rest_speed_rad_per_s, rest_object_speed_m_per_s):
                quiet_since = self.time_s if quiet_since is None else quiet_since
                if self.time_s - quiet_since >= REST_WINDOW_s - 1e-9:
                    return True
            else:
                quiet_since = None
        return False


def _check_run_parameters(**values) -> dict[str, float]:
    return {name: _positive(name, value) for name, value in values.items()}


def _grasp(scene: HandScene, *, max_closing_s: float, hold_time_s: float, held_displacement_m: float,
           rest_speed_rad_per_s: float, rest_object_speed_m_per_s: float, sample_period_s: float,
           record: bool) -> tuple[_Run, dict]:
    """Closes the hand (object locked when free), releases a free object, holds; see the module docstring."""
    run = _Run(scene, sample_period_s, record)
    closing_end = scene.ramp_time_s + max_closing_s
    info = {"release_time_s": None, "held": None}
    if not scene.free:
        settled = run.run_until_rest(closing_end, scene.ramp_time_s, rest_speed_rad_per_s, math.inf)
        info["settled"] = settled
        return run, info
    scene.object_joint.Lock(run.plant_context)
    run.run_until_rest(closing_end, scene.ramp_time_s, rest_speed_rad_per_s, math.inf)
    scene.object_joint.Unlock(run.plant_context)
    info["release_time_s"] = run.time_s

    def dropped() -> bool:
        return float(np.linalg.norm(run.displacement()[0])) > held_displacement_m

    # Hold for the whole hold time (a slow slip shows only over time); stop once dropped.
    end = run.time_s + hold_time_s
    settled = False
    quiet_since = None
    while run.time_s < end - 1e-9:
        run.step()
        if dropped():
            break
        if run.at_rest(rest_speed_rad_per_s, rest_object_speed_m_per_s):
            quiet_since = run.time_s if quiet_since is None else quiet_since
            settled = run.time_s - quiet_since >= REST_WINDOW_s - 1e-9
        else:
            quiet_since, settled = None, False
    info["held"] = not dropped()
    info["settled"] = settled and info["held"]
    return run, info


def simulate_hand_grasp(
    cylinder: GraspCylinder,
    tendon_N,
    *,
    model: str = HAND_MODEL,
    free: bool = False,
    gravity_m_per_s2=None,
    mu: float | None = None,
    time_step_s: float = HAND_TIME_STEP_s,
    ramp_time_s: float = 0.3,
    max_closing_s: float = 1.0,
    hold_time_s: float = 0.5,
    held_displacement_m: float | None = None,
    rest_speed_rad_per_s: float = 1e-2,
    rest_object_speed_m_per_s: float = 1e-3,
    sample_period_s: float = 0.01,
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION,
    record: bool = False,
    meshcat=None,
) -> HandSimulationResult:
    """Simulates the hand closing on ``cylinder`` (fixed, or free under gravity); see the module docstring.

    Args:
        tendon_N: one tension (N) for every digit, or a dict digit name -> tension.
        free: a free object of the cylinder's mass, locked while the hand closes, then
            released and held for ``hold_time_s``.
        gravity_m_per_s2: world gravity (None: `GLASS_GRAVITY_P_m_per_s2` free, none fixed).
        mu: hand-object friction (None: the SDF's).
        ramp_time_s: the tendons rise from 0 over this time, then stay.
        max_closing_s: after the ramp, the longest wait for the hand to come to rest (then a
            fixed grasp ends, a free object is released anyway).
        held_displacement_m: "held" threshold on the free object's displacement (None: its radius,
            `drake_hand.physics.objects.held_limit_m`).
        rest_speed_rad_per_s, rest_object_speed_m_per_s: the rest speeds.
        contact_approximation: SAP's contact model, one of `CONTACT_APPROXIMATIONS`.
        record: keep a `HandSample` every sample period in ``trajectory`` (for
            `drake_hand.viz.hand_recording`).
        meshcat: publish there (MeshcatVisualizer and contact-force arrows); with
            ``record`` the run is also recorded in Meshcat (``meshcat.StaticHtml()`` after).
    """
    _, _, result, _ = _simulate(
        cylinder, tendon_N, dict(max_closing_s=max_closing_s, hold_time_s=hold_time_s,
                                 held_displacement_m=held_limit_m(cylinder, held_displacement_m),
                                 rest_speed_rad_per_s=rest_speed_rad_per_s,
                                 rest_object_speed_m_per_s=rest_object_speed_m_per_s, sample_period_s=sample_period_s),
        record=record, meshcat=meshcat, model=model, free=free, gravity_m_per_s2=gravity_m_per_s2, mu=mu,
        time_step_s=time_step_s, ramp_time_s=ramp_time_s, contact_approximation=contact_approximation)
    return result


def _simulate(cylinder: GraspCylinder, tendon_N, run_settings: dict, *, record: bool = False, meshcat=None,
              **scene_options) -> tuple[HandScene, _Run, HandSimulationResult, dict]:
    """Builds the scene (``scene_options`` of `build_hand_scene`) and runs one grasp (`_grasp` with the checked
    ``run_settings``); returns the scene, the run, its result and the checked settings."""
    parameters = _check_run_parameters(**run_settings)
    started = time.perf_counter()
    scene = build_hand_scene(cylinder, tendon_N, meshcat=meshcat, **scene_options)
    built = time.perf_counter()
    if meshcat is not None and record:
        meshcat.StartRecording()
    run, info = _grasp(scene, record=record, **parameters)
    wall = time.perf_counter() - built
    if meshcat is not None and record:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    result = _result(scene, run, info, parameters["held_displacement_m"], parameters["rest_speed_rad_per_s"],
                     parameters["rest_object_speed_m_per_s"], wall, built - started)
    return scene, run, result, parameters


def _result(scene: HandScene, run: _Run, info: dict, held_displacement_m: float, rest_speed_rad_per_s: float,
            rest_object_speed_m_per_s: float, wall_s: float, build_s: float) -> HandSimulationResult:
    plant_context = run.plant_context
    displacement, angle = run.displacement()
    speed = scene.max_joint_speed(plant_context)
    object_speed = scene.object_speed_m_per_s(plant_context)
    slip = scene.max_slip_speed_m_per_s(plant_context)
    settled = bool(info["settled"])
    reason = None
    if info["held"] is False:
        reason = (f"the object dropped: it moved {np.linalg.norm(displacement) * 1e3:.1f} mm, beyond "
                  f"{held_displacement_m * 1e3:g} mm, {run.time_s - info['release_time_s']:.2f} s after release")
    elif not settled:
        reason = (f"at {run.time_s:.2f} s the joints move at up to {speed:.1e} rad/s (rest {rest_speed_rad_per_s:g})"
                  + (f", the object at {object_speed:.1e} m/s (rest {rest_object_speed_m_per_s:g})" if scene.free
                     else "")
                  + f", contacts slip at up to {slip:.1e} m/s: the creep and stick-slip of SAP's regularised friction"
                  " (drake_hand.physics.simulation)")
    return HandSimulationResult(
        cylinder=scene.cylinder, free=scene.free, tendon_N=dict(scene.tendon_N),
        contacts=tuple(scene.contacts(plant_context)), q_rad=scene.digit_positions(plant_context),
        joints_rad=scene.joint_angles(plant_context),
        joints_at_limit=scene.joints_at_limit(plant_context),
        settled=settled, unsettled_reason=reason, max_joint_speed_rad_per_s=speed,
        object_speed_m_per_s=object_speed, max_slip_speed_m_per_s=slip,
        residual_Nm=scene.residual_Nm(plant_context), object_displacement_m=displacement,
        object_rotation_rad=angle, held=info["held"], held_displacement_m=held_displacement_m,
        release_time_s=info["release_time_s"], sim_time_s=run.time_s, wall_time_s=wall_s, build_time_s=build_s,
        time_step_s=scene.time_step_s, trajectory=tuple(run.trajectory))


@dataclasses.dataclass(frozen=True)
class ResistedForces:
    """The simulated grasp-quality check: the largest push per palm-frame direction the grasp resists.

    Args:
        grasp: the free grasp the pushes start from (after release and hold).
        resisted_N: per direction (``+x`` ... ``-z``) the largest applied force at which
            the object was still within ``slip_displacement_m`` of where the push began;
            0 for every direction when the grasp did not hold the object.
        capped: per direction, True when the object never slipped up to ``max_force_N``
            (the grasp resists at least that much, e.g. pushing into the palm).
        slip_displacement_m, rate_N_per_s, max_force_N: the test's settings.
        resolution_N: rate x sample period, the sampling's resolution.
        wall_time_s: wall-clock time of all pushes (the grasp's own is in ``grasp``).
    """

    grasp: HandSimulationResult
    resisted_N: dict[str, float]
    capped: dict[str, bool]
    slip_displacement_m: float
    rate_N_per_s: float
    max_force_N: float
    resolution_N: float
    wall_time_s: float

    def as_dict(self) -> dict:
        return {"resisted_N": dict(self.resisted_N), "capped": dict(self.capped),
                "slip_displacement_m": self.slip_displacement_m, "rate_N_per_s": self.rate_N_per_s,
                "max_force_N": self.max_force_N, "resolution_N": self.resolution_N,
                "wall_time_s": self.wall_time_s, "held": self.grasp.held}


def resisted_force(
    cylinder: GraspCylinder,
    tendon_N,
    *,
    directions: Sequence[str] = tuple(PUSH_DIRECTIONS),
    max_force_N: float = 10.0,
    rate_N_per_s: float = 5.0,
    slip_displacement_m: float = 0.005,
    model: str = HAND_MODEL,
    gravity_m_per_s2=None,
    mu: float | None = None,
    time_step_s: float = HAND_TIME_STEP_s,
    ramp_time_s: float = 0.3,
    max_closing_s: float = 1.0,
    hold_time_s: float = 0.5,
    held_displacement_m: float | None = None,
    rest_speed_rad_per_s: float = 1e-2,
    rest_object_speed_m_per_s: float = 1e-3,
    sample_period_s: float = 0.005,
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION,
) -> ResistedForces:
    """The largest external force along each palm axis the free grasp resists (module docstring).

    One closing, release and hold as `simulate_hand_grasp` (free); then per direction the
    held state is restored and a force on the object's centre ramps from 0 at
    ``rate_N_per_s`` up to ``max_force_N`` (then held for `REST_WINDOW_s`); the object has
    slipped out once it is more than ``slip_displacement_m`` from where the push began.
    """
    unknown = [d for d in directions if d not in PUSH_DIRECTIONS]
    if unknown or not directions:
        raise InputError(f"push directions must be among {list(PUSH_DIRECTIONS)}, got {list(directions)!r}")
    limits = _check_run_parameters(max_force_N=max_force_N, rate_N_per_s=rate_N_per_s,
                                   slip_displacement_m=slip_displacement_m)
    scene, run, grasp, parameters = _simulate(
        cylinder, tendon_N, dict(max_closing_s=max_closing_s, hold_time_s=hold_time_s,
                                 held_displacement_m=held_limit_m(cylinder, held_displacement_m),
                                 rest_speed_rad_per_s=rest_speed_rad_per_s,
                                 rest_object_speed_m_per_s=rest_object_speed_m_per_s, sample_period_s=sample_period_s),
        model=model, free=True, gravity_m_per_s2=gravity_m_per_s2, mu=mu, time_step_s=time_step_s,
        ramp_time_s=ramp_time_s, push=True, contact_approximation=contact_approximation)
    pushes_started = time.perf_counter()
    resisted, capped = {}, {}
    if grasp.held:
        held_state = run.context.Clone()
        X_WO0 = scene.object_pose(run.plant_context)
        for name in directions:
            run.context.SetTimeStateAndParametersFrom(held_state)
            run.simulator.Initialize()
            push_context = scene.push.GetMyMutableContextFromRoot(run.context)
            t0 = run.time_s
            scene.push.set_push(push_context, PUSH_DIRECTIONS[name], t0, limits["rate_N_per_s"],
                                limits["max_force_N"])
            end = t0 + limits["max_force_N"] / limits["rate_N_per_s"] + REST_WINDOW_s
            last_held_N, slipped = 0.0, False
            while run.time_s < end - 1e-9:
                force = float(np.linalg.norm(scene.push.force_N(push_context)))
                run.step()
                if float(np.linalg.norm(run.displacement(X_WO0)[0])) > limits["slip_displacement_m"]:
                    slipped = True
                    break
                # The force over the step just taken began at `force`; it held through it.
                last_held_N = max(last_held_N, force)
            resisted[name] = last_held_N if slipped else limits["max_force_N"]
            capped[name] = not slipped
    else:
        resisted = {name: 0.0 for name in directions}
        capped = {name: False for name in directions}
    return ResistedForces(grasp=grasp, resisted_N=resisted, capped=capped,
                          slip_displacement_m=limits["slip_displacement_m"], rate_N_per_s=limits["rate_N_per_s"],
                          max_force_N=limits["max_force_N"],
                          resolution_N=limits["rate_N_per_s"] * parameters["sample_period_s"],
                          wall_time_s=time.perf_counter() - pushes_started)
