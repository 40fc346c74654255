"""The solvers' planar kinematics and link-object gaps against the MultibodyPlant and SceneGraph.

`drake_hand.physics.model.kinematics` and `drake_hand.physics.geometry.objects` are what the equilibrium
solver, planning and the studies use; here the plant built from the same SDF and
SceneGraph's signed-distance query (capsule links against a cylinder) are the independent
computation, at random configurations.
"""

import numpy as np
from pydrake.geometry import Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from drake_hand.physics.geometry.objects import Cylinder, face_gaps
from drake_hand.physics.model.finger import DEFAULT_MODEL, load_plant
from drake_hand.physics.model.kinematics import applied_torques, chain_pose


def random_configurations(rng, count):
    q = rng.uniform(-0.2, 1.4, (count, 7))
    q[:, [1, 2, 3, 5]] = rng.uniform(-0.1, 0.2, (count, 4))
    return q


def positions(plant, finger, q):
    values = np.zeros(plant.num_positions())
    for name, angle in zip(finger.joint_names, q):
        values[plant.GetJointByName(name).position_start()] = angle
    return values


def test_chain_pose_and_point_jacobian_equal_the_plant(finger, statics, rng):
    """Joint origins, link axes and point Jacobians: round-off (1e-12 m) of the plant's own."""
    plant, context = statics.plant, statics.context
    world = plant.world_frame()
    for q in random_configurations(rng, 10):
        plant.SetPositions(context, positions(plant, finger, q))
        pose = chain_pose(finger, q)
        for j, name in enumerate(finger.link_names):
            body = plant.GetBodyByName(name)
            X_WB = plant.EvalBodyPoseInWorld(context, body)
            np.testing.assert_allclose(pose.joints[j], X_WB.translation()[:2], atol=1e-12)
            np.testing.assert_allclose(pose.x_axes[j], X_WB.rotation().matrix()[:2, 0], atol=1e-12)
            np.testing.assert_allclose(pose.y_axes[j], X_WB.rotation().matrix()[:2, 1], atol=1e-12)
            p_BP = np.array([rng.uniform(0, finger.link_lengths_m[j]), rng.uniform(-0.005, 0.005), 0.0])
            point = X_WB.multiply(p_BP)[:2]
            J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, body.body_frame(),
                                                        p_BP, world, world)
            columns = [plant.GetJointByName(n).velocity_start() for n in finger.joint_names]
            np.testing.assert_allclose(pose.point_jacobian(j + 1, point), J[:2, columns], atol=1e-12)


def test_applied_torques_with_gravity_equal_the_plant(finger, rng):
    """tau = T r - K (q - q0) - dV_g/dq against the plant's springs and gravity (1e-12 N m)."""
    from drake_hand.physics.statics.drake_statics import DrakeStatics

    plant_statics = DrakeStatics(finger, gravity=True)
    for q in random_configurations(rng, 5):
        np.testing.assert_allclose(applied_torques(finger, q, 2.5, gravity=True),
                                   plant_statics.applied_torques(q, 2.5), atol=1e-12)


def scene_distances(center, radius):
    """A function q -> SceneGraph signed distance of each link's capsule to a cylinder at ``center``."""
    builder = DiagramBuilder()
    plant, finger = load_plant(DEFAULT_MODEL, builder=builder)
    cylinder_id = plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform([center[0], center[1], 0.0]), Sphere(radius), "probe",
        CoulombFriction(0.5, 0.5))
    plant.Finalize()
    scene_graph = builder.GetSubsystemByName("scene_graph")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    scene_context = scene_graph.GetMyContextFromRoot(context)
    inspector = scene_graph.get_query_output_port().Eval(scene_context).inspector()
    link_geometry = {}
    for geometry in inspector.GetAllGeometryIds():
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
        if body is not None and body.name() in finger.link_names and inspector.GetProximityProperties(geometry):
            link_geometry[finger.link_names.index(body.name()) + 1] = geometry
    assert sorted(link_geometry) == list(range(1, finger.num_links + 1))

    def distances(q):
        plant.SetPositions(plant_context, positions(plant, finger, q))
        query = scene_graph.get_query_output_port().Eval(scene_context)
        return np.array([query.ComputeSignedDistancePairClosestPoints(link_geometry[link], cylinder_id).distance
                         for link in sorted(link_geometry)])

    return distances


def test_link_gaps_equal_scenegraph_signed_distance(finger, rng):
    """phi of every link against a cylinder = SceneGraph's signed distance (1e-12 m).

    The probe is a sphere of the cylinder's radius centred in the finger plane: its distance
    to an in-plane capsule equals the cylinder's, and SceneGraph computes capsule-sphere
    distances in closed form (capsule-cylinder goes through an iterative query whose error
    we measured at 0.37 mm for a 0.5 mm gap: not a reference). The gradient
    dphi/dq (the envelope theorem, -n^T J_A) is checked by central differences of the
    SceneGraph distance with a 1e-4 rad step: a wrong sign or a missing joint term is
    O(1e-2 m/rad), the differencing error O(step^2 * 0.1 m) ~ 1e-9 m/rad; we allow 1e-7.
    """
    radius = 0.02
    for _ in range(6):
        q = random_configurations(rng, 1)[0]
        pose = chain_pose(finger, q)
        link = int(rng.integers(1, finger.num_links + 1))
        along = rng.uniform(0.1, 0.9) * finger.link_lengths_m[link - 1]
        clearance = rng.uniform(0.0005, 0.01)
        center = pose.point(link, along, finger.contact_surface_offset_m[link - 1] + clearance + radius)
        distances = scene_distances(center, radius)
        gaps = face_gaps(finger, q, [Cylinder(2 * radius, (float(center[0]), float(center[1])))])
        np.testing.assert_allclose(gaps.gap_m, distances(q), atol=1e-12)
        step = 1e-4
        for k in range(finger.num_links):
            dq = np.zeros(finger.num_links)
            dq[k] = step
            slope = (distances(q + dq) - distances(q - dq)) / (2 * step)
            np.testing.assert_allclose(gaps.gradient[:, k], slope, atol=1e-7)


def test_face_gaps_carry_autodiff_derivatives_that_match_central_differences():
    """The planning programs differentiate the gaps, the contact positions s_j, the gaps' gradient and the
    palm clearance with AutoDiffXd; here against central differences of the float functions (steps 1e-6:
    truncation ~1e-12 relative, rounding ~1e-10; 1e-6 absolute covers both at these magnitudes)."""
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

    from drake_hand.physics.geometry.objects import palm_clearance_m
    from drake_hand.physics.model.finger import load_finger

    finger = load_finger(DEFAULT_MODEL)
    rng = np.random.default_rng(7)
    checked = 0
    for q in random_configurations(rng, 24):
        center = np.array([rng.uniform(0.0, 0.08), rng.uniform(0.02, 0.07)])
        z = np.concatenate([q, center])

        def outputs(values):
            gaps = face_gaps(finger, values[:7], [Cylinder(0.06, (values[7], values[8]))])
            palm = palm_clearance_m(finger, values[7:], 0.03) if finger.palm_box_m is not None else 0.0 * values[7]
            return np.concatenate([gaps.gap_m, gaps.along_m, gaps.gradient.ravel(), [palm]])

        ad = outputs(InitializeAutoDiff(z).ravel())
        assert ad.dtype == object and all(hasattr(v, "derivatives") for v in ad)
        assert np.allclose(ExtractValue(ad).ravel(), outputs(z), atol=1e-15)
        numeric = np.empty((len(ad), len(z)))
        for i in range(len(z)):
            dz = np.zeros_like(z)
            dz[i] = 1e-6
            numeric[:, i] = (outputs(z + dz) - outputs(z - dz)) / 2e-6
        # Central differences straddling a clamp of s_j (contact at a link's end) see a kink: skip those rows.
        along = ExtractValue(ad[7:14]).ravel()
        inner = np.ones(len(ad), bool)
        for j in np.flatnonzero((along < 1e-5) | (along > finger.link_lengths_m - 1e-5)):
            inner[[j, 7 + j]] = False
            inner[14 + 7 * j:14 + 7 * (j + 1)] = False
        assert np.allclose(ExtractGradient(ad)[inner], numeric[inner], atol=1e-6)
        checked += int(inner.sum())
    assert checked > 120  # many rows away from a clamp were compared, so the check is not vacuous
