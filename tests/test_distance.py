"""Closed-form hand-cylinder distances against brute-force sampling and SceneGraph's exact capsule-sphere."""

import math

import numpy as np
import pytest
from pydrake.geometry import Capsule, ProximityProperties, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import InputError
from drake_hand.physics.distance import capsule_cylinder, palm_face_cylinder


def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def brute_segment_to_solid_cylinder(A, B, center, axis, radius, length, samples=50001):
    """min over points of the segment (sampled) of their distance to the solid finite cylinder."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    points = A + s * (B - A) - center
    t = points @ axis
    radial = np.linalg.norm(points - t[:, None] * axis, axis=1)
    return float(np.min(np.hypot(np.maximum(0.0, radial - radius), np.maximum(0.0, np.abs(t) - 0.5 * length))))


def random_case(rng):
    """A capsule 5-30 mm long, radius 5-10 mm, somewhere around a cylinder of radius 10-40 mm."""
    center, axis = rng.normal(scale=0.01, size=3), random_unit(rng)
    radius, length = rng.uniform(0.01, 0.04), 0.2
    capsule_radius = rng.uniform(0.005, 0.01)
    # A start point off the axis, near the middle of the cylinder's length.
    normal = random_unit(rng)
    normal -= (normal @ axis) * axis
    normal /= np.linalg.norm(normal)
    A = center + rng.uniform(-0.02, 0.02) * axis + (radius + capsule_radius + rng.uniform(0.0005, 0.02)) * normal
    B = A + rng.uniform(0.005, 0.03) * random_unit(rng)
    return A, B, capsule_radius, center, axis, radius, length


def test_capsule_cylinder_against_sampling(rng):
    """phi equals the sampled distance of the segment to the solid cylinder minus d; witnesses lie on both surfaces."""
    checked = 0
    for _ in range(50):
        A, B, d, center, axis, radius, length = random_case(rng)
        dut = capsule_cylinder(A, B, d, center, axis, radius, length)
        assert dut.on_side  # the cases stay near the middle of a 0.2 m cylinder
        brute = brute_segment_to_solid_cylinder(A, B, center, axis, radius, length)
        if brute <= 0:
            continue  # the sampled reference reads 0 inside; only separated cases are compared
        checked += 1
        # The sampled minimum of a smooth distance over a 5e4-point grid of a <= 30 mm segment
        # is off by at most the spacing (6e-7 m) at a kink, far less at a smooth minimum.
        assert dut.distance_m == pytest.approx(brute - d, abs=6e-7)
        # Witnesses: on the capsule's surface, on the cylinder's side, phi apart along n.
        u = (B - A) / np.linalg.norm(B - A)
        s = np.clip((dut.p_hand_m - A) @ u, 0, np.linalg.norm(B - A))
        # Closed form against closed form: round-off only (1e-12 m).
        assert np.linalg.norm(dut.p_hand_m - (A + s * u)) == pytest.approx(d, abs=1e-12)
        offset = dut.p_object_m - center
        assert np.linalg.norm(offset - (offset @ axis) * axis) == pytest.approx(radius, abs=1e-12)
        np.testing.assert_allclose(dut.p_object_m - dut.p_hand_m, dut.distance_m * dut.normal, atol=1e-12)
        assert np.linalg.norm(dut.normal) == pytest.approx(1.0, abs=1e-12)
    assert checked >= 30


def test_capsule_beyond_the_end_is_flagged():
    """A capsule past the cylinder's end: its witness is off the side (on_side False)."""
    dut = capsule_cylinder((0.03, 0.0, 0.12), (0.05, 0.0, 0.12), 0.005, (0, 0, 0), (0, 0, 1), 0.02, 0.2)
    assert not dut.on_side
    assert dut.axial_m == pytest.approx(0.12)


def test_capsule_cylinder_in_a_section_plane_matches_scene_graph(rng):
    """A capsule lying in a plane normal to the axis sees the cylinder as SceneGraph's sphere of radius R
    centred on the axis in that plane; Drake's capsule-sphere distance is closed form."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    radius, capsule_radius, capsule_length = 0.025, 0.0075, 0.02
    bodies = []
    for name, shape, X_BG in (("capsule", Capsule(capsule_radius, capsule_length),
                               # Capsule along the body's x over [0, l]: Drake's capsule is along z, centred.
                               RigidTransform(RollPitchYaw(0, math.pi / 2, 0), [capsule_length / 2, 0, 0])),
                              ("sphere", Sphere(radius), RigidTransform())):
        body = plant.AddRigidBody(name, SpatialInertia.SolidSphereWithMass(1.0, 0.01))
        geometry = plant.RegisterCollisionGeometry(body, X_BG, shape, name, ProximityProperties())
        bodies.append((body, geometry))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    for _ in range(20):
        axis = random_unit(rng)
        # The capsule's segment in the plane normal to the axis through C + t0 a.
        center, t0 = rng.normal(scale=0.01, size=3), rng.uniform(-0.03, 0.03)
        e1 = np.cross(axis, random_unit(rng))
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        angle, offset = rng.uniform(0, 2 * math.pi), rng.uniform(0.033, 0.05)
        A = center + t0 * axis + offset * (math.cos(angle) * e1 + math.sin(angle) * e2)
        heading = angle + rng.uniform(0.5, 2.5)  # pointing past the axis, not toward it
        x = math.cos(heading) * e1 + math.sin(heading) * e2
        z = axis
        y = np.cross(z, x)
        R_WA = RotationMatrix(np.column_stack([x, y, z]))
        plant.SetFreeBodyPose(plant_context, bodies[0][0], RigidTransform(R_WA, A))
        plant.SetFreeBodyPose(plant_context, bodies[1][0], RigidTransform(center + t0 * axis))
        query = plant.get_geometry_query_input_port().Eval(plant_context)
        expected = query.ComputeSignedDistancePairClosestPoints(bodies[0][1], bodies[1][1])
        dut = capsule_cylinder(A, A + capsule_length * x, capsule_radius, center, axis, radius, 0.2)
        # Both closed form: round-off (1e-12 m); FCL's sphere-capsule was measured to ~1e-15.
        assert dut.distance_m == pytest.approx(expected.distance, abs=1e-10)
        p_capsule = plant.EvalBodyPoseInWorld(plant_context, bodies[0][0]) @ (
            RigidTransform(RollPitchYaw(0, math.pi / 2, 0), [capsule_length / 2, 0, 0]) @ expected.p_ACa)
        np.testing.assert_allclose(dut.p_hand_m, p_capsule, atol=1e-10)


def brute_lowest_side_point(center, axis, radius, length, face_x, face_y, t_samples=2001, angle_samples=2001):
    """Lowest z of the sampled side surface over the points that project onto the rectangle."""
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    t = np.linspace(-0.5 * length, 0.5 * length, t_samples)[:, None, None]
    angle = np.linspace(0.0, 2 * math.pi, angle_samples)[None, :, None]
    points = center + t * axis + radius * (np.cos(angle) * e1 + np.sin(angle) * e2)
    inside = ((points[..., 0] >= face_x[0]) & (points[..., 0] <= face_x[1])
              & (points[..., 1] >= face_y[0]) & (points[..., 1] <= face_y[1]))
    return float(np.min(points[..., 2][inside])) if np.any(inside) else math.inf


@pytest.mark.parametrize("tilt, length", [(0.0, 0.15), (0.05, 0.06), (0.3, 0.06)])
def test_palm_face_against_sampling(rng, tilt, length):
    """The lowest of the face contacts is the lowest sampled side point above the rectangle.

    A horizontal axis longer than the palm (the contact line clipped by the rectangle) and
    tilted axes whose lower end lies over the palm (the closest point is the end's rim). A
    tilted cylinder reaching past the rectangle's edge has its true closest point there
    slightly off the lowest line (second order, ~5e-7 m at 0.05 rad), which the face model
    does not resolve (see `drake_hand.physics.distance`).
    """
    face_x, face_y = (-0.0475, 0.0475), (-0.0425, 0.0425)
    radius = 0.025
    for _ in range(3):
        axis = np.array([rng.uniform(-0.1, 0.1), 1.0, tilt])
        axis /= np.linalg.norm(axis)
        center = np.array([rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), radius + rng.uniform(0.0, 0.01)])
        dut = palm_face_cylinder(face_x, face_y, center, axis, radius, length)
        assert 1 <= len(dut) <= 2
        brute = brute_lowest_side_point(center, axis, radius, length, face_x, face_y)
        # Sampling error: |a_z| times the t spacing (<= 1e-5 m) where the minimum sits at an end,
        # plus R (1 - cos) of the angle spacing (~1e-7 m).
        tolerance = abs(axis[2]) * length / 2000 + radius * (1 - math.cos(2 * math.pi / 2000)) + 1e-12
        assert min(c.distance_m for c in dut) == pytest.approx(brute, abs=tolerance)
        assert min(c.distance_m for c in dut) <= brute + 1e-12  # the sampled points are never lower
        for contact in dut:
            assert face_x[0] - 1e-12 <= contact.p_hand_m[0] <= face_x[1] + 1e-12
            assert face_y[0] - 1e-12 <= contact.p_hand_m[1] <= face_y[1] + 1e-12
            np.testing.assert_allclose(contact.normal, [0, 0, 1])


def test_palm_face_empty_and_end_on():
    """No contact beyond the rectangle; an axis normal to the palm raises (its end would touch)."""
    assert palm_face_cylinder((-0.05, 0.05), (-0.04, 0.04), (0.2, 0.0, 0.03), (0, 1, 0), 0.02, 0.15) == ()
    with pytest.raises(InputError, match="end"):
        palm_face_cylinder((-0.05, 0.05), (-0.04, 0.04), (0.0, 0.0, 0.1), (0, 0, 1), 0.02, 0.15)
