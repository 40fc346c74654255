"""Dynamic verification: the finger closing on cylinders in a discrete Drake simulation.

The same SDF as everywhere, as a discrete `MultibodyPlant` (time step ~1 ms,
SAP contact solver, point contact), with each cylinder a collision body welded
to the world and the tendon an applied generalized force T(t) r, ramped
linearly from 0 to T over ``ramp_time_s`` and then held. The simulation runs
until the finger is at rest (every joint speed below ``rest_speed_rad_per_s``
over a window) and reads the contact forces from `ContactResults`.

The contact is compliant (stiffness ``contact_stiffness_N_per_m``, a penetration
of ~1e-6 m per newton at the default) where the equilibrium solver's is rigid;
finger self-contact is filtered out (the equilibrium does not model it either).

Friction. With mu = 0 the simulated rest state is the frictionless equilibrium
of `drake_hand.physics.equilibrium` (same contact set, forces within a few percent,
joint angles within ~1e-2 rad: the tests check it). With Coulomb friction
(mu > 0) the rest state depends on the history: a contact that sticks early
holds the finger short of the frictionless equilibrium, and another ramp time
can give another answer. The tools report that rest state as it is; compare
it with the equilibrium's `friction="cone"` answer (the frictionless one, which
the cones always admit) to see how much friction changes.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    CollisionFilterDeclaration,
    GeometrySet,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    ProximityProperties,
    Role,
    RoleAssign,
    SceneGraph,
)
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    CoulombFriction,
    DiscreteContactApproximation,
    MultibodyPlant,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_hand.errors import InputError
from drake_hand.physics.contact import Contact, contact_normal, contact_tangent
from drake_hand.physics.kinematics import applied_torques, chain_pose
from drake_hand.physics.model import DEFAULT_MODEL, Finger, GRAVITY_IN_PLANE_m_per_s2, add_finger, load_finger
from drake_hand.physics.objects import Cylinder, validate_cylinders

CYLINDER_LENGTH_m = 0.05  # along z; longer than the finger is wide
# SAP softens "near-rigid" contacts to keep its problem well conditioned; with
# gram-scale links its default (1.0) lets a 1 N contact sink ~0.1 mm, enough
# to close micrometre gaps the rigid equilibrium keeps open. 0.01 keeps the
# contact as stiff as asked and still converges on this model.
NEAR_RIGID_THRESHOLD = 0.01
# SAP's contact dissipation (relaxation time). Light contacts on gram-scale links
# otherwise keep a slow bouncing limit cycle; 0.1 s damps it within a second
# and does not change the rest state (damping vanishes at rest).
RELAXATION_TIME_s = 0.1


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Rest state of the simulation.

    Args:
        q_rad: joint angles at the end.
        contacts: per (link, cylinder) contact, by link.
        settled: True when every joint speed stayed below the rest speed.
        sim_time_s: simulated time.
        wall_time_s: wall-clock time of the simulation.
        max_speed_rad_per_s: largest joint speed at the end.
        residual_Nm: max |tau(q) - sum_c J_P^T F_c| of the rest state, how static it is.
        trajectory: (time_s, q_rad, tendon_N, contacts) samples, for recordings.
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

    @property
    def contact_links(self) -> tuple[int, ...]:
        return tuple(sorted({contact.link for contact in self.contacts}))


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
    visualizer: MeshcatVisualizer | None = None

    def positions(self, plant_context) -> np.ndarray:
        """Joint angles in article order."""
        return self.plant.GetPositions(plant_context)[self.q_index].copy()

    def tendon_at(self, t: float) -> float:
        return float(self.tendon.value(t)[0, 0])

    def contacts(self, plant_context) -> list[Contact]:
        """Contact forces of every (link, cylinder) pair, summed over its point pairs."""
        results = self.plant.get_contact_results_output_port().Eval(plant_context)
        link_of_body = {self.plant.GetBodyByName(name).index(): i + 1
                        for i, name in enumerate(self.finger.link_names)}
        totals: dict[tuple[int, int], list] = {}
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            if pair.id_A in self.cylinder_geometries:
                index, finger_body, sign = self.cylinder_geometries[pair.id_A], info.bodyB_index(), -1.0
            elif pair.id_B in self.cylinder_geometries:
                index, finger_body, sign = self.cylinder_geometries[pair.id_B], info.bodyA_index(), 1.0
            else:
                continue
            if finger_body not in link_of_body:
                continue  # the palm
            # contact_force() acts on body B; the force on the cylinder is +F when B is the cylinder.
            entry = totals.setdefault((link_of_body[finger_body], index), [np.zeros(2), np.zeros(2), 0])
            entry[0] += sign * info.contact_force()[:2]
            entry[1] += info.contact_point()[:2]
            entry[2] += 1
        contacts = []
        for (link, index), (force, point_sum, count) in sorted(totals.items()):
            point = point_sum / count
            normal = contact_normal(point, self.cylinders[index].center_m)
            contacts.append(Contact(
                link=link,
                object=index,
                normal_force_N=float(force @ normal),
                tangential_force_N=float(force @ contact_tangent(normal)),
                point_m=(float(point[0]), float(point[1])),
            ))
        return contacts


def build_scene(
    cylinders: Sequence[Cylinder],
    tendon_N: float,
    *,
    model: str = DEFAULT_MODEL,
    mu: float = 0.0,
    gravity: bool = False,
    time_step_s: float = 1e-3,
    ramp_time_s: float = 0.5,
    max_time_s: float = 5.0,
    contact_stiffness_N_per_m: float = 1e6,
    meshcat=None,
) -> Scene:
    """The diagram: discrete plant (finger + cylinders), scene graph, the tendon source
    (``tendon_source``, a ramp of T r) and, when ``meshcat`` is given, a MeshcatVisualizer."""
    finger = load_finger(model)
    cylinders = validate_cylinders(finger, cylinders)
    if not math.isfinite(tendon_N) or tendon_N < 0:
        raise InputError(f"tendon tension must be finite and >= 0 N (a tendon cannot push), got {tendon_N}")
    if not math.isfinite(mu) or mu < 0:
        raise InputError(f"mu must be finite and >= 0, got {mu}")
    if not (0 < time_step_s <= 0.01 and 0 <= ramp_time_s < max_time_s < math.inf):
        raise InputError("need 0 < time step <= 0.01 s, ramp time >= 0 and a finite max time > ramp time")

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step_s)
    instances = add_finger(plant, model)
    plant.mutable_gravity_field().set_gravity_vector(GRAVITY_IN_PLANE_m_per_s2 if gravity else [0.0, 0.0, 0.0])
    plant.set_contact_model(ContactModel.kPoint)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
    plant.set_sap_near_rigid_threshold(NEAR_RIGID_THRESHOLD)

    def contact_properties() -> ProximityProperties:
        properties = ProximityProperties()
        # Both sides get twice the stiffness: point contact combines them in series.
        AddContactMaterial(dissipation=None, point_stiffness=2 * contact_stiffness_N_per_m,
                           friction=CoulombFriction(mu, mu), properties=properties)
        properties.AddProperty("material", "relaxation_time", RELAXATION_TIME_s)
        return properties

    source = plant.get_source_id()
    finger_geometries = []
    for body_index in [index for instance in instances for index in plant.GetBodyIndices(instance)]:
        for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(body_index)):
            scene_graph.AssignRole(source, geometry, contact_properties(), RoleAssign.kReplace)
            finger_geometries.append(geometry)
    cylinder_geometries = {}
    for index, cylinder in enumerate(cylinders):
        X_WC = RigidTransform([cylinder.center_m[0], cylinder.center_m[1], 0.0])
        shape = CylinderShape(cylinder.radius_m, CYLINDER_LENGTH_m)
        geometry = plant.RegisterCollisionGeometry(plant.world_body(), X_WC, shape, f"cylinder_{index}",
                                                   contact_properties())
        plant.RegisterVisualGeometry(plant.world_body(), X_WC, shape, f"cylinder_{index}_visual",
                                     np.array([0.8, 0.75, 0.6, 0.6]))
        cylinder_geometries[geometry] = index
    plant.Finalize()
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(finger_geometries))
    )

    joints = [plant.GetJointByName(name) for name in finger.joint_names]
    v_index = np.array([joint.velocity_start() for joint in joints])
    tau = np.zeros(plant.num_velocities())
    tau[v_index] = tendon_N * finger.pulley_radii_m
    breaks = [0.0, max(ramp_time_s, 1e-9), max_time_s + 1.0]
    ramp = PiecewisePolynomial.FirstOrderHold(breaks, np.column_stack([0 * tau, tau, tau]))
    source_system = builder.AddSystem(TrajectorySource(ramp))
    source_system.set_name("tendon_source")
    builder.Connect(source_system.get_output_port(), plant.get_applied_generalized_force_input_port())
    visualizer = None
    if meshcat is not None:
        parameters = MeshcatVisualizerParams()
        parameters.role = Role.kIllustration
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, parameters)
    diagram = builder.Build()
    diagram.set_name("drake_hand_finger_closing")
    tension = PiecewisePolynomial.FirstOrderHold(breaks, np.array([[0.0, tendon_N, tendon_N]]))
    return Scene(diagram, plant, scene_graph, finger, cylinders, cylinder_geometries,
                 np.array([joint.position_start() for joint in joints]), tension, float(tendon_N), visualizer)


def simulate(
    cylinders: Sequence[Cylinder],
    tendon_N: float,
    *,
    model: str = DEFAULT_MODEL,
    mu: float = 0.0,
    gravity: bool = False,
    time_step_s: float = 1e-3,
    ramp_time_s: float = 0.5,
    max_time_s: float = 5.0,
    rest_speed_rad_per_s: float = 1e-3,
    contact_stiffness_N_per_m: float = 1e6,
    sample_period_s: float = 0.02,
    meshcat=None,
) -> SimulationResult:
    """Simulates the finger closing on ``cylinders`` until at rest (see module docstring).

    With ``meshcat``, a MeshcatVisualizer publishes the run there (`drake_hand.viz.recording`).
    """
    for name, value in (("max_time_s", max_time_s), ("rest_speed_rad_per_s", rest_speed_rad_per_s),
                        ("sample_period_s", sample_period_s), ("contact_stiffness_N_per_m", contact_stiffness_N_per_m)):
        if not math.isfinite(value) or value <= 0:
            raise InputError(f"{name} must be a finite positive number, got {value}")
    scene = build_scene(cylinders, tendon_N, model=model, mu=mu, gravity=gravity, time_step_s=time_step_s,
                        ramp_time_s=ramp_time_s, max_time_s=max_time_s,
                        contact_stiffness_N_per_m=contact_stiffness_N_per_m, meshcat=meshcat)
    finger, plant, cylinders = scene.finger, scene.plant, scene.cylinders
    simulator = Simulator(scene.diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    started = time.perf_counter()
    trajectory = []
    settled = False
    quiet_since = None
    t = 0.0
    while t < max_time_s - 1e-12:
        t = min(max_time_s, t + sample_period_s)
        simulator.AdvanceTo(t)
        speed = float(np.max(np.abs(plant.GetVelocities(plant_context))))
        trajectory.append((t, scene.positions(plant_context), scene.tendon_at(t),
                           tuple(scene.contacts(plant_context))))
        if t >= ramp_time_s and speed < rest_speed_rad_per_s:
            quiet_since = t if quiet_since is None else quiet_since
            if t - quiet_since >= 0.1 - 1e-12:
                settled = True
                break
        else:
            quiet_since = None
    wall = time.perf_counter() - started

    contacts = scene.contacts(plant_context)
    q_final = scene.positions(plant_context)
    pose = chain_pose(finger, q_final)
    residual = applied_torques(finger, q_final, tendon_N, gravity)
    for contact in contacts:
        normal = contact_normal(contact.point_m, cylinders[contact.object].center_m)
        force_on_finger = -(contact.normal_force_N * normal + contact.tangential_force_N * contact_tangent(normal))
        residual = residual + pose.point_jacobian(contact.link, np.asarray(contact.point_m)).T @ force_on_finger
    return SimulationResult(
        q_rad=q_final,
        tendon_N=float(tendon_N),
        contacts=tuple(contacts),
        settled=settled,
        sim_time_s=float(context.get_time()),
        wall_time_s=wall,
        max_speed_rad_per_s=float(np.max(np.abs(plant.GetVelocities(plant_context)))),
        residual_Nm=float(np.max(np.abs(residual))),
        trajectory=tuple(trajectory),
    )
