"""Dynamic verification: the finger closing on cylinders in a discrete Drake simulation.

The same SDF as everywhere, as a discrete `MultibodyPlant` (time step 1 ms by
default, SAP solver, point contact), with each cylinder a collision body
welded to the world. The simulation is the independent check of the
equilibrium solver, so it takes nothing from it:

* the tendon is its own system, `TendonActuation`: tension T(t) (a ramp from 0
  to T over ``ramp_time_s``, then held) -> generalized force T dL/dq, the
  gradient of the tendon length L(q) = sum_i r_i q_i over the plant's joint
  positions, r_i from the companion file's routing; it drives the finger's
  joint actuators (the SDF declares one per joint);
* the joint springs are the plant's `RevoluteSpring`s (``<spring_stiffness>``);
* contact forces, normals and points come from the plant's `ContactResults`;
* the final ``residual_Nm`` is the plant's own generalized-force balance
  |B u + tau_springs,gravity + sum_c J_c^T F_c| of the rest state.

The run stops once the finger is at rest (every joint speed below
``rest_speed_rad_per_s`` over 0.1 s) or at ``max_time_s``.

Contact parameters are the SDF's ``drake:proximity_properties`` (one place):
each cylinder copies the finger's, so a pair is two equal springs in series
(half the SDF's point stiffness) with the SDF's friction. ``mu`` and
``contact_stiffness_N_per_m`` (the pair's stiffness) override them.

Stability by construction. The pseudo-rigid-body joints are stiff: with the
link inertias, the highest joint mode has omega ~ 8e3 rad/s, so omega dt ~ 8 at
dt = 1 ms, far beyond the limit omega dt < 2 of the explicit (symplectic
Euler) force-element update, for any physical joint damping. The default
``spring_integration="implicit"`` therefore moves each joint spring into the
solver: its actuator gets a PD law with Kp = k_i, Kd = 0 around the spring's
rest angle (the `RevoluteSpring` itself is zeroed in the context), which SAP
integrates implicitly, stable for any stiffness; the tendon torque is the
actuator's feed-forward term, so u = T r_i - k_i (q_i - q0_i) exactly as the
spring and the tendon give it. Modes with omega dt >> 1 are then damped by the
implicit step, which leaves the rest state, the object of this check,
unchanged. ``spring_integration="explicit"`` keeps Drake's `RevoluteSpring`s
as force elements; then `stable_time_step` estimates the highest joint-mode
frequency from the plant's mass matrix and the spring stiffnesses and lowers
the time step to omega_max dt <= ``EXPLICIT_OMEGA_DT`` (or refuses, with the
numbers, when that step would be below ``MIN_TIME_STEP_s``).

Friction (issue 10, item 4): what was set, and why the finger still creeps.
Any regularised friction holds a tangential force only while slipping, so a
"sticking" contact creeps, and its only true rest states are frictionless
ones. Drake's default ``kSap`` approximation regularises friction with a fixed
sigma = 1e-3 of the Delassus estimate w (Castro et al. 2022; not exposed, and
the stiction tolerance is not used for it): a sticking contact slips at
v ~ sigma w f_t dt, ~1e-4 m/s on these gram-scale links at dt = 1 ms, and the
joints move at ~5e-3 rad/s. We use the ``kLagged`` approximation (SAP solver,
Hunt-Crossley point contact, Castro et al. 2023), which honours the plant's
stiction tolerance (``STICTION_TOLERANCE_m_per_s`` = 1e-5 m/s), but its
regularisation is max(v_s, mu sigma w n0) with n0 = f_n dt the last step's
normal impulse, and the second term dominates: only the time step reduces
the creep. With friction the default step is therefore
``FRICTION_TIME_STEP_s`` = 1e-4 s: the slip falls to 1.6-3e-5 m/s, the forces
come within a few percent of a noslip MuJoCo run of the same finger (issue
10), and the joints still move at 1.6-2.1e-3 rad/s on the issue's three
cases, where |f_t| is 0.76-0.84 of mu f_n (creep grows as |f_t| nears mu f_n).
So those runs end ``settled: false`` with ``unsettled_reason`` saying so; a
step of 2.5e-5 s settles the D 60 mm case (9e-4 rad/s at 1.1 s) but not the
other two, at ~30 s of wall time each. The relaxation time only damps the
normal direction and does not change the creep. With Hunt-Crossley contact
the normal dissipation is the SDF's ``drake:hunt_crossley_dissipation``;
``drake:relaxation_time`` is what ``kSap`` would use instead.

With mu = 0 the simulated rest state is the frictionless equilibrium of
`drake_hand.physics.equilibrium` (the tests check it). With Coulomb friction
the rest state depends on the history: a contact that sticks early holds the
finger short of the frictionless equilibrium.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np
import scipy.linalg
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.geometry import (
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    ProximityProperties,
    Role,
    RoleAssign,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    CoulombFriction,
    DiscreteContactApproximation,
    MultibodyPlant,
)
from pydrake.multibody.tree import (
    ForceElementIndex,
    JacobianWrtVariable,
    MultibodyForces,
    PdControllerGains,
    RevoluteSpring,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_hand.errors import InputError, ModelError
from drake_hand.physics.contact import Contact, ContactsAtRest, contact_tangent, locate_contacts
from drake_hand.physics.model import (
    DEFAULT_MODEL,
    Finger,
    GRAVITY_IN_PLANE_m_per_s2,
    add_finger,
    check_tendon_N,
    load_finger,
)
from drake_hand.physics.objects import Cylinder, validate_cylinders

CYLINDER_LENGTH_m = 0.05  # along z; longer than the finger is wide
DEFAULT_TIME_STEP_s = 1e-3
# With friction: SAP's friction regularisation lets a sticking contact creep at
# v ~ sigma w f_t dt (module docstring); 1e-4 s cuts that ~6x at ~7x the cost.
FRICTION_TIME_STEP_s = 1e-4
# Friction regularisation of the Hunt-Crossley approximation (see the module docstring).
STICTION_TOLERANCE_m_per_s = 1e-5
CONTACT_APPROXIMATION = DiscreteContactApproximation.kLagged
SPRING_INTEGRATIONS = ("implicit", "explicit")
# Explicit springs: symplectic Euler is stable for omega dt < 2 on an undamped mode;
# 1 leaves a factor 2 for the configuration dependence of the mass matrix.
EXPLICIT_OMEGA_DT = 1.0
# Below this step a 5 s closing takes more than 2.5e5 steps (minutes): refuse instead.
MIN_TIME_STEP_s = 2e-5
REST_WINDOW_s = 0.1


@dataclasses.dataclass(frozen=True)
class SimulationResult(ContactsAtRest):
    """Rest state of the simulation.

    Args:
        q_rad: joint angles at the end.
        contacts: per (link, cylinder) contact, by link.
        settled: True when every joint speed stayed below the rest speed.
        sim_time_s: simulated time.
        wall_time_s: wall-clock time of the simulation.
        max_speed_rad_per_s: largest joint speed at the end.
        residual_Nm: max |B u + tau_elements + sum_c J_c^T F_c| of the rest state,
            from the plant (how static it is).
        trajectory: (time_s, q_rad, tendon_N, contacts) samples, for recordings.
        time_step_s: the time step used.
        highest_mode_rad_per_s: omega_max of the joint springs (see `highest_joint_mode_rad_per_s`).
        spring_integration: "implicit" or "explicit" (module docstring).
        max_slip_speed_m_per_s: largest contact slip speed at the end (`ContactResults`).
        unsettled_reason: why the run did not come to rest (None when settled).
    """

    q_rad: np.ndarray
    tendon_N: float
    contacts: tuple[Contact, ...]
    settled: bool
    sim_time_s: float
    wall_time_s: float
    max_speed_rad_per_s: float
    residual_Nm: float
    trajectory: tuple[tuple[float, np.ndarray, float, tuple[Contact, ...]], ...]
    time_step_s: float = DEFAULT_TIME_STEP_s
    highest_mode_rad_per_s: float = math.nan
    spring_integration: str = "implicit"
    max_slip_speed_m_per_s: float = 0.0
    unsettled_reason: str | None = None



class TendonActuation(LeafSystem):
    """The tendon as a system: tension T -> actuation u = T dL/dq of the finger's joint actuators.

    L(q) = sum_i r_i q_i is the tendon length taken up over the pulleys
    (r_i from the companion file); its gradient over the plant's joint
    positions, mapped onto the actuators of ``instance``, is the generalized
    force per newton of tension. Input ``tendon_tension_N`` (1), output
    ``actuation`` (one entry per actuator, in JointActuatorIndex order).
    """

    def __init__(self, plant: MultibodyPlant, instance, finger: Finger):
        super().__init__()
        self.gradient_m = tendon_length_gradient(plant, instance, finger)
        self.DeclareVectorInputPort("tendon_tension_N", 1)
        self.DeclareVectorOutputPort("actuation", len(self.gradient_m), self._actuation)

    def _actuation(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.get_input_port(0).Eval(context)[0] * self.gradient_m)


def tendon_length_gradient(plant: MultibodyPlant, instance, finger: Finger) -> np.ndarray:
    """dL/dq of L = sum_i r_i q_i per actuator of ``instance`` (m per rad).

    Each finger joint must carry an actuator (the SDF's ``<effort>`` not 0),
    since the tendon acts through them.
    """
    radius_by_joint = dict(zip(finger.joint_names, finger.pulley_radii_m, strict=True))
    gradient_q = np.zeros(plant.num_positions())
    for name in finger.joint_names:
        gradient_q[plant.GetJointByName(name, instance).position_start()] = radius_by_joint[name]
    actuated = {}
    for index in plant.GetJointActuatorIndices(instance):
        joint = plant.get_joint_actuator(index).joint()
        # A revolute joint's velocity is its angle's rate: dL/dv = dL/dq at its index.
        actuated[joint.name()] = gradient_q[joint.position_start()]
    missing = [name for name in finger.joint_names if name not in actuated]
    if missing:
        raise ModelError(f"{finger.model}: joints {missing} have no actuator (<effort>0</effort> in the SDF?): "
                         "the simulation applies the tendon through one actuator per joint")
    return np.array([actuated[plant.get_joint_actuator(index).joint().name()]
                     for index in plant.GetJointActuatorIndices(instance)])


def joint_springs(plant: MultibodyPlant, finger: Finger, instance) -> list[RevoluteSpring]:
    """The plant's `RevoluteSpring` of each finger joint, in article order."""
    by_joint = {}
    for index in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(index))
        if isinstance(element, RevoluteSpring) and element.model_instance() == instance:
            by_joint[element.joint().name()] = element
    return [by_joint[name] for name in finger.joint_names]


def highest_joint_mode_rad_per_s(plant: MultibodyPlant, plant_context, springs: Sequence[RevoluteSpring]) -> float:
    """omega_max = sqrt(lambda_max(K, M)): the fastest joint mode of the springs about the context's q.

    K is diagonal (each spring's default stiffness on its joint's velocity),
    M the plant's mass matrix at the context's configuration.
    """
    mass = plant.CalcMassMatrix(plant_context)
    stiffness = np.zeros(plant.num_velocities())
    for spring in springs:
        stiffness[spring.joint().velocity_start()] += spring.default_stiffness()
    if not np.any(stiffness > 0):
        return 0.0
    eigenvalues = scipy.linalg.eigh(np.diag(stiffness), mass, eigvals_only=True)
    return float(np.sqrt(max(float(np.max(eigenvalues)), 0.0)))


def stable_time_step(requested_s: float, highest_mode_rad_per_s: float) -> float:
    """The explicit-spring time step: ``requested_s`` or less, omega_max dt <= EXPLICIT_OMEGA_DT.

    Raises a `ModelError` naming the numbers when that step is below MIN_TIME_STEP_s.
    """
    if highest_mode_rad_per_s * requested_s <= EXPLICIT_OMEGA_DT:
        return requested_s
    step = EXPLICIT_OMEGA_DT / highest_mode_rad_per_s
    if step < MIN_TIME_STEP_s:
        raise ModelError(
            f"the stiffest joint mode has omega = {highest_mode_rad_per_s:.3g} rad/s: explicit springs need a time "
            f"step <= {step:.2g} s, below the {MIN_TIME_STEP_s:g} s floor; use spring_integration='implicit'"
        )
    return step


@dataclasses.dataclass
class Scene:
    """The simulation diagram and what is needed to read it (see `build_scene`)."""

    diagram: object
    plant: MultibodyPlant
    scene_graph: SceneGraph
    finger: Finger
    cylinders: tuple[Cylinder, ...]
    cylinder_geometries: dict
    q_index: np.ndarray
    tendon: PiecewisePolynomial
    tendon_N: float
    instance: object = None
    springs: tuple = ()
    spring_integration: str = "implicit"
    time_step_s: float = DEFAULT_TIME_STEP_s
    highest_mode_rad_per_s: float = math.nan
    friction: float = 0.0
    visualizer: MeshcatVisualizer | None = None

    def positions(self, plant_context) -> np.ndarray:
        """Joint angles in article order."""
        return self.plant.GetPositions(plant_context)[self.q_index].copy()

    def tendon_at(self, t: float) -> float:
        return float(self.tendon.value(t)[0, 0])

    def prepare(self, plant_context) -> None:
        """Zeroes the force-element springs where the actuators' implicit PD law replaces them."""
        if self.spring_integration == "implicit":
            for spring in self.springs:
                spring.SetStiffness(plant_context, 0.0)

    def _pairs(self, plant_context):
        """(link, cylinder, force on the cylinder, normal finger -> cylinder, point, finger body) per point pair."""
        results = self.plant.get_contact_results_output_port().Eval(plant_context)
        link_of_body = {self.plant.GetBodyByName(name, self.instance).index(): i + 1
                        for i, name in enumerate(self.finger.link_names)}
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            # contact_force() acts on body B; nhat_BA_W points from B into A.
            if pair.id_A in self.cylinder_geometries:
                index, body, force, normal = (self.cylinder_geometries[pair.id_A], info.bodyB_index(),
                                              -info.contact_force(), pair.nhat_BA_W)
            elif pair.id_B in self.cylinder_geometries:
                index, body, force, normal = (self.cylinder_geometries[pair.id_B], info.bodyA_index(),
                                              info.contact_force(), -pair.nhat_BA_W)
            else:
                continue
            if body in link_of_body:  # not the palm
                yield link_of_body[body], index, np.asarray(force), np.asarray(normal), info.contact_point(), body

    def max_slip_speed_m_per_s(self, plant_context) -> float:
        """The largest tangential (slip) speed of a finger-cylinder point pair, from `ContactResults`."""
        results = self.plant.get_contact_results_output_port().Eval(plant_context)
        return max((results.point_pair_contact_info(i).slip_speed() for i in range(results.num_point_pair_contacts())),
                   default=0.0)

    def contacts(self, plant_context) -> list[Contact]:
        """Contact forces of every (link, cylinder) pair from `ContactResults`, summed over its point pairs."""
        totals: dict[tuple[int, int], list] = {}
        for link, index, force, normal, point, _ in self._pairs(plant_context):
            entry = totals.setdefault((link, index), [np.zeros(3), np.zeros(3), np.zeros(3), 0])
            entry[0] += force
            # Pair normals weighted by their normal force (a unit weight keeps a force-free pair's normal).
            entry[1] += normal * (1.0 + max(float(force @ normal), 0.0) * 1e6)
            entry[2] += point
            entry[3] += 1
        contacts = []
        for (link, index), (force, normal_sum, point_sum, count) in sorted(totals.items()):
            normal = normal_sum[:2] / np.linalg.norm(normal_sum[:2])
            tangent = contact_tangent(normal)  # t = -E n: along the link for a face contact
            point = point_sum / count
            contacts.append(Contact(
                link=link,
                object=index,
                normal_force_N=float(force[:2] @ normal),
                # Contact's convention: the friction force of the object on the link, along t.
                tangential_force_N=float(-force[:2] @ tangent),
                point_m=(float(point[0]), float(point[1])),
            ))
        return contacts

    def residual_Nm(self, plant_context) -> float:
        """max |B u + tau_elements + sum_c J_c^T F_c| over the finger's joints, all from the plant.

        u is the net actuation (tendon and, when implicit, the springs' PD law),
        tau_elements the force elements (springs, gravity) by inverse dynamics
        at zero acceleration, F_c the `ContactResults` forces on the links.
        Joint damping (d v, below 1e-6 N m at rest) is left out.
        """
        plant = self.plant
        zero = np.zeros(plant.num_velocities())
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(plant_context, forces)
        tau_elements = (plant.CalcInverseDynamics(plant_context, zero, MultibodyForces(plant))
                        - plant.CalcInverseDynamics(plant_context, zero, forces))
        actuation = plant.get_net_actuation_output_port().Eval(plant_context)
        tau = tau_elements + plant.MakeActuationMatrix() @ actuation
        world = plant.world_frame()
        for _, _, force_on_cylinder, _, point, body_index in self._pairs(plant_context):
            frame = plant.get_body(body_index).body_frame()
            p_BoC_B = frame.CalcPoseInWorld(plant_context).inverse() @ point
            J_WC = plant.CalcJacobianTranslationalVelocity(plant_context, JacobianWrtVariable.kV, frame, p_BoC_B,
                                                           world, world)
            tau = tau + J_WC.T @ -force_on_cylinder
        v_index = [plant.GetJointByName(name, self.instance).velocity_start() for name in self.finger.joint_names]
        return float(np.max(np.abs(tau[v_index])))


def sdf_friction(model: str = DEFAULT_MODEL) -> float:
    """The dynamic friction coefficient of the finger's first link in the SDF (``drake:mu_dynamic``)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, DEFAULT_TIME_STEP_s)
    (instance,) = add_finger(plant, model)
    finger = load_finger(model)
    geometries = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(finger.link_names[0], instance))
    properties = scene_graph.model_inspector().GetProximityProperties(geometries[0]) if geometries else None
    if properties is None or not properties.HasProperty("material", "coulomb_friction"):
        raise ModelError(f"{model}: {finger.link_names[0]} has no collision geometry with drake:mu_dynamic")
    return float(properties.GetProperty("material", "coulomb_friction").dynamic_friction())


def _check_positive(name: str, value) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be a finite positive number, got {value}")
    return value


def build_scene(
    cylinders: Sequence[Cylinder],
    tendon_N: float,
    *,
    model: str = DEFAULT_MODEL,
    mu: float | None = None,
    gravity: bool = False,
    time_step_s: float | None = None,
    ramp_time_s: float = 0.5,
    max_time_s: float = 5.0,
    contact_stiffness_N_per_m: float | None = None,
    spring_integration: str = "implicit",
    meshcat=None,
) -> Scene:
    """The diagram: discrete plant (finger + cylinders), scene graph, the tendon ramp
    (``tendon_source``) into `TendonActuation` (``tendon``) into the finger's actuation
    input and, when ``meshcat`` is given, a MeshcatVisualizer.

    ``mu`` and ``contact_stiffness_N_per_m`` (the finger-object pair's stiffness)
    override the SDF's contact properties when given. ``time_step_s=None``
    picks DEFAULT_TIME_STEP_s without friction and FRICTION_TIME_STEP_s with it.
    """
    finger = load_finger(model)
    cylinders = validate_cylinders(finger, cylinders)
    tendon_N = check_tendon_N(tendon_N)
    if mu is not None and (not math.isfinite(mu) or mu < 0):
        raise InputError(f"mu must be finite and >= 0, got {mu}")
    if contact_stiffness_N_per_m is not None:
        _check_positive("contact_stiffness_N_per_m", contact_stiffness_N_per_m)
    if spring_integration not in SPRING_INTEGRATIONS:
        raise InputError(f"spring_integration must be one of {SPRING_INTEGRATIONS}, got {spring_integration!r}")
    friction = mu if mu is not None else sdf_friction(model)
    if time_step_s is None:
        time_step_s = FRICTION_TIME_STEP_s if friction > 0 else DEFAULT_TIME_STEP_s
    if not (math.isfinite(time_step_s) and 0 < time_step_s <= 0.01 and 0 <= ramp_time_s < max_time_s < math.inf):
        raise InputError("need 0 < time step <= 0.01 s, ramp time >= 0 and a finite max time > ramp time")

    if spring_integration == "explicit":
        # The step depends on the plant's modes: measure them on a plant of our own first.
        probe = MultibodyPlant(time_step_s)
        (probe_instance,) = add_finger(probe, model)
        probe.Finalize()
        highest = highest_joint_mode_rad_per_s(probe, probe.CreateDefaultContext(),
                                               joint_springs(probe, finger, probe_instance))
        time_step_s = stable_time_step(time_step_s, highest)

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step_s)
    instances = add_finger(plant, model)
    if len(instances) != 1:
        raise ModelError(f"{model} must hold one finger model, has {len(instances)}")
    instance = instances[0]
    plant.mutable_gravity_field().set_gravity_vector(GRAVITY_IN_PLANE_m_per_s2 if gravity else [0.0, 0.0, 0.0])
    plant.set_contact_model(ContactModel.kPoint)
    plant.set_discrete_contact_approximation(CONTACT_APPROXIMATION)
    plant.set_stiction_tolerance(STICTION_TOLERANCE_m_per_s)

    # Contact properties: the SDF's, copied onto every cylinder; overrides on both sides.
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    finger_geometries = [geometry for index in plant.GetBodyIndices(instance)
                         for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(index))]
    link_geometries = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(finger.link_names[0], instance))
    if not link_geometries or inspector.GetProximityProperties(link_geometries[0]) is None:
        raise ModelError(f"{model}: {finger.link_names[0]} has no collision geometry with proximity properties")
    template = inspector.GetProximityProperties(link_geometries[0])

    def with_overrides(properties) -> ProximityProperties:
        properties = ProximityProperties(properties)
        if mu is not None:
            properties.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
        if contact_stiffness_N_per_m is not None:
            # Two equal sides in series make the pair's stiffness.
            properties.UpdateProperty("material", "point_contact_stiffness", 2.0 * contact_stiffness_N_per_m)
        return properties

    if mu is not None or contact_stiffness_N_per_m is not None:
        for geometry in finger_geometries:
            scene_graph.AssignRole(source, geometry, with_overrides(inspector.GetProximityProperties(geometry)),
                                   RoleAssign.kReplace)
    cylinder_geometries = {}
    for index, cylinder in enumerate(cylinders):
        X_WC = RigidTransform([cylinder.center_m[0], cylinder.center_m[1], 0.0])
        shape = CylinderShape(cylinder.radius_m, CYLINDER_LENGTH_m)
        geometry = plant.RegisterCollisionGeometry(plant.world_body(), X_WC, shape, f"cylinder_{index}",
                                                   with_overrides(template))
        plant.RegisterVisualGeometry(plant.world_body(), X_WC, shape, f"cylinder_{index}_visual",
                                     np.array([0.8, 0.75, 0.6, 0.6]))
        cylinder_geometries[geometry] = index
    # The finger's self-contact is excluded by the SDF's collision filter group.
    plant.Finalize()

    springs = joint_springs(plant, finger, instance)
    highest = highest_joint_mode_rad_per_s(plant, plant.CreateDefaultContext(), springs)
    actuator_of_joint = {plant.get_joint_actuator(index).joint().name(): plant.get_joint_actuator(index)
                         for index in plant.GetJointActuatorIndices(instance)}
    tendon = builder.AddSystem(TendonActuation(plant, instance, finger))
    tendon.set_name("tendon")
    if spring_integration == "implicit":
        desired = np.zeros(2 * plant.num_actuators(instance))
        for a, index in enumerate(plant.GetJointActuatorIndices(instance)):
            joint_name = plant.get_joint_actuator(index).joint().name()
            spring = springs[finger.joint_names.index(joint_name)]
            actuator_of_joint[joint_name].set_controller_gains(PdControllerGains(p=spring.default_stiffness(), d=0.0))
            desired[a] = spring.default_nominal_angle()
        rest = builder.AddSystem(ConstantVectorSource(desired))
        rest.set_name("spring_rest_angles")
        builder.Connect(rest.get_output_port(), plant.get_desired_state_input_port(instance))

    breaks = [0.0, max(ramp_time_s, 1e-9), max_time_s + 1.0]
    tension = PiecewisePolynomial.FirstOrderHold(breaks, np.array([[0.0, tendon_N, tendon_N]]))
    source_system = builder.AddSystem(TrajectorySource(tension))
    source_system.set_name("tendon_source")
    builder.Connect(source_system.get_output_port(), tendon.get_input_port(0))
    builder.Connect(tendon.get_output_port(0), plant.get_actuation_input_port(instance))
    visualizer = None
    if meshcat is not None:
        parameters = MeshcatVisualizerParams()
        parameters.role = Role.kIllustration
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, parameters)
    diagram = builder.Build()
    diagram.set_name("drake_hand_finger_closing")
    joints = [plant.GetJointByName(name, instance) for name in finger.joint_names]
    return Scene(diagram, plant, scene_graph, finger, cylinders, cylinder_geometries,
                 np.array([joint.position_start() for joint in joints]), tension, float(tendon_N),
                 instance=instance, springs=tuple(springs), spring_integration=spring_integration,
                 time_step_s=float(time_step_s), highest_mode_rad_per_s=highest, friction=float(friction),
                 visualizer=visualizer)


def simulate(
    cylinders: Sequence[Cylinder],
    tendon_N: float,
    *,
    model: str = DEFAULT_MODEL,
    mu: float | None = None,
    gravity: bool = False,
    time_step_s: float | None = None,
    ramp_time_s: float = 0.5,
    max_time_s: float = 5.0,
    rest_speed_rad_per_s: float = 1e-3,
    contact_stiffness_N_per_m: float | None = None,
    spring_integration: str = "implicit",
    sample_period_s: float = 0.02,
    meshcat=None,
) -> SimulationResult:
    """Simulates the finger closing on ``cylinders`` until at rest (see module docstring).

    ``mu=None`` and ``contact_stiffness_N_per_m=None`` use the SDF's contact
    properties. With ``meshcat``, a MeshcatVisualizer publishes the run there
    (`drake_hand.viz.recording`).
    """
    for name, value in (("max_time_s", max_time_s), ("rest_speed_rad_per_s", rest_speed_rad_per_s),
                        ("sample_period_s", sample_period_s)):
        _check_positive(name, value)
    scene = build_scene(cylinders, tendon_N, model=model, mu=mu, gravity=gravity, time_step_s=time_step_s,
                        ramp_time_s=ramp_time_s, max_time_s=max_time_s,
                        contact_stiffness_N_per_m=contact_stiffness_N_per_m,
                        spring_integration=spring_integration, meshcat=meshcat)
    plant = scene.plant
    simulator = Simulator(scene.diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    scene.prepare(plant_context)
    started = time.perf_counter()
    trajectory = []
    settled = False
    quiet_since = None
    t = 0.0
    while t < max_time_s - 1e-12:
        t = min(max_time_s, t + sample_period_s)
        simulator.AdvanceTo(t)
        velocities = plant.GetVelocities(plant_context)
        if not np.all(np.isfinite(velocities)):
            raise ModelError(f"the simulation diverged at t = {t:.3f} s (time step {scene.time_step_s:g} s, "
                             f"stiffest joint mode {scene.highest_mode_rad_per_s:.3g} rad/s)")
        speed = float(np.max(np.abs(velocities)))
        trajectory.append((t, scene.positions(plant_context), scene.tendon_at(t),
                           tuple(scene.contacts(plant_context))))
        if t >= ramp_time_s and speed < rest_speed_rad_per_s:
            quiet_since = t if quiet_since is None else quiet_since
            if t - quiet_since >= REST_WINDOW_s - 1e-12:
                settled = True
                break
        else:
            quiet_since = None
    wall = time.perf_counter() - started
    contacts = scene.contacts(plant_context)
    slip = scene.max_slip_speed_m_per_s(plant_context)
    speed = float(np.max(np.abs(plant.GetVelocities(plant_context))))
    reason = None
    if not settled:
        reason = f"joint speed {speed:.1e} rad/s is above the rest speed {rest_speed_rad_per_s:g} at {t:.2f} s"
        if scene.friction > 0 and contacts:
            usage = max(abs(c.tangential_force_N) / (scene.friction * c.normal_force_N) for c in contacts
                        if c.normal_force_N > 0)
            reason += (f": contacts slip at up to {slip:.1e} m/s with |f_t| up to {usage:.2f} mu f_n, the creep of "
                       "SAP's regularised friction (grows as |f_t| nears mu f_n; see drake_hand.physics.simulation)")
    return SimulationResult(
        q_rad=scene.positions(plant_context),
        tendon_N=float(tendon_N),
        contacts=locate_contacts(scene.finger, scene.positions(plant_context), contacts),
        settled=settled,
        sim_time_s=float(context.get_time()),
        wall_time_s=wall,
        max_speed_rad_per_s=speed,
        residual_Nm=scene.residual_Nm(plant_context),
        trajectory=tuple(trajectory),
        time_step_s=scene.time_step_s,
        highest_mode_rad_per_s=scene.highest_mode_rad_per_s,
        spring_integration=scene.spring_integration,
        max_slip_speed_m_per_s=slip,
        unsettled_reason=reason,
    )
