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
from drake_hand.physics.geometry.distance import capsule_cylinder, palm_face_cylinder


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
    does not resolve (see `drake_hand.physics.geometry.distance`).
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


# -- any object: capsule_object_distance and face_object_distances ---------------------------------------
#
# References written here: the distance of each sampled segment point to the solid (closed form per point:
# sphere, capsule, box, cylinder; a convex mesh by the nearest point of each hull triangle, Ericson's
# region tests), minimised over 20001 samples (4001 for meshes).

from pydrake.common.eigen_geometry import AngleAxis, Quaternion  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from drake_hand.physics.geometry import shapes  # noqa: E402
from drake_hand.physics.geometry.distance import (  # noqa: E402
    capsule_object_distance,
    capsules_object_distances,
    face_object_distances,
)

MUG = "package://drake_hand/objects/mug.obj"
BOTTLE = "package://drake_hand/objects/bottle.obj"


def random_rotation(rng) -> RotationMatrix:
    q = rng.normal(size=4)
    return RotationMatrix(Quaternion(q / np.linalg.norm(q)))


def point_segment_distance(P, c0, c1):
    d = c1 - c0
    t = np.clip((P - c0) @ d / (d @ d), 0, 1)
    return np.linalg.norm(P - (c0 + t[:, None] * d), axis=1)


def closest_point_on_triangle(P, a, b, c):
    """Ericson, Real-Time Collision Detection 5.1.5, vectorised over the points P (n, 3)."""
    ab, ac = b - a, c - a
    d1, d2 = (P - a) @ ab, (P - a) @ ac
    d3, d4 = (P - b) @ ab, (P - b) @ ac
    d5, d6 = (P - c) @ ab, (P - c) @ ac
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(all="ignore"):
        out = a + (vb / (va + vb + vc))[:, None] * ab + (vc / (va + vb + vc))[:, None] * ac
        for mask, start, direction, t in (
                ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a, ab, d1 / (d1 - d3)),
                ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a, ac, d2 / (d2 - d6)),
                ((va <= 0) & (d4 >= d3) & (d5 >= d6), b, c - b, (d4 - d3) / ((d4 - d3) + (d5 - d6)))):
            out[mask] = start + t[mask, None] * direction
    out[(d1 <= 0) & (d2 <= 0)] = a
    out[(d3 >= 0) & (d4 <= d3)] = b
    out[(d6 >= 0) & (d5 <= d6)] = c
    return out


def solid_distance_O(dut_shape, P_O):
    """Distance of points P_O (n, 3) in O to the solid shape (0 inside)."""
    if isinstance(dut_shape, shapes.Sphere):
        return np.maximum(0, np.linalg.norm(P_O, axis=1) - dut_shape.radius_m)
    if isinstance(dut_shape, shapes.Capsule):
        h = 0.5 * dut_shape.length_m
        axis_distance = point_segment_distance(P_O, np.array([0, 0, -h]), np.array([0, 0, h]))
        return np.maximum(0, axis_distance - dut_shape.radius_m)
    if isinstance(dut_shape, shapes.Box):
        h = 0.5 * np.array(dut_shape.size_m)
        return np.linalg.norm(P_O - np.clip(P_O, -h, h), axis=1)
    if isinstance(dut_shape, shapes.Cylinder):
        r = np.hypot(P_O[:, 0], P_O[:, 1])
        beyond_end = np.maximum(0, np.abs(P_O[:, 2]) - 0.5 * dut_shape.length_m)
        return np.hypot(np.maximum(0, r - dut_shape.radius_m), beyond_end)
    vertices = dut_shape.vertices_m
    hull = ConvexHull(vertices)
    best = np.full(len(P_O), np.inf)
    heights = P_O @ hull.equations[:, :3].T + hull.equations[:, 3]
    for index, (i, j, k) in enumerate(hull.simplices):
        facing = heights[:, index] > 0   # an outside point's nearest hull point lies on a face it sees
        if np.any(facing):
            nearest = closest_point_on_triangle(P_O[facing], *vertices[[i, j, k]])
            best[facing] = np.minimum(best[facing], np.linalg.norm(P_O[facing] - nearest, axis=1))
    inside = np.all(heights <= 0, axis=1)
    return np.where(inside, 0.0, best)


def on_surface_gap(dut_shape, Q_O):
    """How far the point Q_O (3,) in O lies off the shape's surface (0 on it)."""
    if isinstance(dut_shape, shapes.Sphere):
        return abs(np.linalg.norm(Q_O) - dut_shape.radius_m)
    if isinstance(dut_shape, shapes.Capsule):
        h = 0.5 * dut_shape.length_m
        return abs(point_segment_distance(Q_O[None], np.array([0, 0, -h]), np.array([0, 0, h]))[0] - dut_shape.radius_m)
    if isinstance(dut_shape, shapes.Box):
        h = 0.5 * np.array(dut_shape.size_m)
        # Outside: its distance to the box; inside: its depth below the nearest face.
        return float(np.linalg.norm(Q_O - np.clip(Q_O, -h, h))) + max(0.0, float(np.min(h - np.abs(Q_O))))
    if isinstance(dut_shape, shapes.Cylinder):
        radial, axial = math.hypot(Q_O[0], Q_O[1]) - dut_shape.radius_m, abs(Q_O[2]) - 0.5 * dut_shape.length_m
        return math.hypot(max(0.0, radial), max(0.0, axial)) + max(0.0, min(-radial, -axial))
    hull = ConvexHull(dut_shape.vertices_m)
    return abs(float(np.max(hull.equations[:, :3] @ Q_O + hull.equations[:, 3])))


SHAPES = {
    "sphere": lambda: shapes.Sphere(0.03),
    "capsule": lambda: shapes.Capsule(0.02, 0.06),
    "box": lambda: shapes.Box((0.04, 0.06, 0.1)),
    "cylinder": lambda: shapes.Cylinder(0.03, 0.2),      # long: the capsules are placed along its side
    "short cylinder": lambda: shapes.Cylinder(0.03, 0.04),  # placed all around: ends and rims too
    "mug": lambda: shapes.ConvexMesh(MUG),
}


def random_capsule_near(rng, obj, capsule_radius):
    """A 5-40 mm segment starting 0.8-1.3 bounding radii from the object's origin, random direction;
    for the long cylinder, near the middle of its side."""
    direction = random_unit(rng)
    if obj.kind == "cylinder" and obj.shape.length_m > 0.1:
        z = obj.R_WO[:, 2]
        direction = direction - (direction @ z) * z
        direction /= np.linalg.norm(direction)
        A = obj.p_WO + rng.uniform(0.031, 0.05) * direction + rng.uniform(-0.05, 0.05) * z
    else:
        A = obj.p_WO + direction * (obj.shape.bounding_radius_m * rng.uniform(0.8, 1.3) + capsule_radius * 0.5)
    return A, A + rng.uniform(0.005, 0.04) * random_unit(rng)


@pytest.mark.parametrize("name", list(SHAPES))
def test_capsule_object_distance_against_sampling(rng, name):
    """phi (also negative, down to -d) is the sampled segment-to-solid distance less d; the witnesses lie on
    both surfaces, phi apart along the unit n."""
    shape = SHAPES[name]()
    samples = 4001 if name == "mug" else 20001
    checked = negative = off_side = 0
    for _ in range(40 if name != "mug" else 15):
        obj = shapes.GraspObject(shape, RigidTransform(random_rotation(rng), rng.normal(scale=0.01, size=3)), 0.1)
        d = rng.uniform(0.005, 0.01)
        A, B = random_capsule_near(rng, obj, d)
        P = A + np.linspace(0, 1, samples)[:, None] * (B - A)
        reference = solid_distance_O(shape, (P - obj.p_WO) @ obj.R_WO)
        if np.min(reference) == 0:   # a sampled point inside: the segment enters the solid
            with pytest.raises(InputError, match="enters"):
                capsule_object_distance(A, B, d, obj)
            continue
        if np.min(reference) < 1e-4:
            continue   # too close for the sampling bound below
        dut = capsule_object_distance(A, B, d, obj)
        assert dut.on_side or name == "short cylinder"   # off the side: an end's disc or rim
        off_side += not dut.on_side
        checked += 1
        negative += dut.distance_m < 0
        # Sampling: the sampled minimum of g(s) (convex, C1, curvature <= 1/g, g >= 0.1 mm here) is above
        # the true one by at most spacing^2 / (2 g): 2e-9 m (20001 samples of <= 40 mm), 4e-8 m (4001).
        spacing = np.linalg.norm(B - A) / (samples - 1)
        tolerance = spacing**2 / (2 * np.min(reference)) + 1e-12
        assert dut.distance_m == pytest.approx(np.min(reference) - d, abs=tolerance)
        assert dut.distance_m <= np.min(reference) - d + 1e-12
        Q_O = (dut.p_object_m - obj.p_WO) @ obj.R_WO
        np.testing.assert_allclose(dut.p_object_O_m, Q_O, atol=1e-15)
        assert on_surface_gap(shape, Q_O) < 1e-12
        assert point_segment_distance(dut.p_hand_m[None], A, B)[0] == pytest.approx(d, abs=1e-12)
        np.testing.assert_allclose(dut.p_object_m - dut.p_hand_m, dut.distance_m * dut.normal, atol=1e-12)
        assert np.linalg.norm(dut.normal) == pytest.approx(1.0, abs=1e-14)
        assert dut.along_m == pytest.approx(np.linalg.norm(dut.p_hand_m - d * dut.normal - A), abs=1e-12)
    assert checked >= (8 if name == "mug" else 20)
    assert negative >= 1   # some penetrating cases (the capsule's ball overlaps the solid) were checked
    assert off_side >= 5 or name != "short cylinder"   # and ends of the short cylinder


def test_bottle_against_sampling(rng):
    """The 290-facet bottle (4 cases; its reference costs up to 636 triangles x 4001 samples each)."""
    shape = shapes.ConvexMesh(BOTTLE)
    checked = 0
    while checked < 4:
        obj = shapes.GraspObject(shape, RigidTransform(random_rotation(rng), np.zeros(3)), 0.5)
        A, B = random_capsule_near(rng, obj, 0.008)
        P = A + np.linspace(0, 1, 4001)[:, None] * (B - A)
        reference = solid_distance_O(shape, (P - obj.p_WO) @ obj.R_WO)
        if np.min(reference) < 1e-3:
            continue
        checked += 1
        dut = capsule_object_distance(A, B, 0.008, obj)
        spacing = np.linalg.norm(B - A) / 4000
        assert dut.distance_m == pytest.approx(np.min(reference) - 0.008, abs=spacing**2 / 2e-3 + 1e-12)


def scene_graph_pair(shape, capsule_radius, capsule_length):
    """A plant with a free capsule body (its segment along the body's x over [0, l]) and a free object body."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    X_BG = RigidTransform(RollPitchYaw(0, math.pi / 2, 0), [capsule_length / 2, 0, 0])
    capsule = plant.AddRigidBody("capsule", SpatialInertia.SolidSphereWithMass(1.0, 0.01))
    g_capsule = plant.RegisterCollisionGeometry(capsule, X_BG, Capsule(capsule_radius, capsule_length), "capsule",
                                                ProximityProperties())
    body = plant.AddRigidBody("object", SpatialInertia.SolidSphereWithMass(1.0, 0.01))
    g_object = plant.RegisterCollisionGeometry(body, RigidTransform(), shape.drake_shape(), "object",
                                               ProximityProperties())
    plant.Finalize()
    diagram = builder.Build()
    context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())

    def query(X_WC, X_WO):
        plant.SetFreeBodyPose(context, capsule, X_WC)
        plant.SetFreeBodyPose(context, body, X_WO)
        result = plant.get_geometry_query_input_port().Eval(context).ComputeSignedDistancePairClosestPoints(
            g_capsule, g_object)
        return result.distance, X_WC @ X_BG @ result.p_ACa

    return query


# FCL's GJK (capsule-capsule, -box, -cylinder, -convex in Drake 1.51) was measured up to 3.2e-4 m off the
# closed form (which agrees with sampling to 1e-10 m) when apart (1.2e-3 m for the 320-vertex bottle, not
# tested here), 1e-6 m when overlapping, with a median below 1e-6 m; its sphere-capsule is closed form
# (2e-17 m).
SCENE_GRAPH_TOLERANCE_m = {"sphere": 1e-12, "capsule": 1e-3, "box": 1e-3, "cylinder": 1e-3, "short cylinder": 1e-3,
                           "mug": 1e-3}


@pytest.mark.parametrize("name", list(SHAPES))
def test_capsule_object_distance_against_scene_graph(rng, name):
    """Drake's shape of each kind at the same pose: exact for the sphere, within FCL's GJK error otherwise,
    with a median error of a micrometre (a mismatch of frames or sizes would be millimetres everywhere)."""
    shape = SHAPES[name]()
    d, length = 0.008, 0.03
    query = scene_graph_pair(shape, d, length)
    errors = []
    for _ in range(30):
        X_WO = RigidTransform(random_rotation(rng), rng.normal(scale=0.01, size=3))
        obj = shapes.GraspObject(shape, X_WO, 0.1)
        A, _ = random_capsule_near(rng, obj, d)
        R_WC = random_rotation(rng)
        B = A + length * R_WC.matrix()[:, 0]
        try:
            dut = capsule_object_distance(A, B, d, obj)
        except InputError:
            continue
        distance, p_hand = query(RigidTransform(R_WC, A), X_WO)
        errors.append(abs(dut.distance_m - distance))
        if name == "sphere":
            np.testing.assert_allclose(dut.p_hand_m, p_hand, atol=1e-12)
    assert len(errors) >= 15
    assert max(errors) <= SCENE_GRAPH_TOLERANCE_m[name]
    assert np.median(errors) <= min(SCENE_GRAPH_TOLERANCE_m[name], 2e-6)


def rotate(rotation_vector, epsilon):
    """The rotation by epsilon |w| about w."""
    norm = np.linalg.norm(rotation_vector)
    return RotationMatrix(AngleAxis(epsilon * norm, rotation_vector / norm)).matrix()


@pytest.mark.parametrize("name", list(SHAPES) + ["bottle"])
def test_distance_gradient_is_n_dot_relative_velocity(rng, name):
    """Envelope theorem: d phi / d epsilon = n . (v_object(Q) - v_hand(P)) for random rigid motions of the
    object (about its origin) and of the capsule (about A), against central differences."""
    shape = shapes.ConvexMesh(BOTTLE) if name == "bottle" else SHAPES[name]()
    checked = 0
    while checked < 10:
        X_WO = RigidTransform(random_rotation(rng), rng.normal(scale=0.01, size=3))
        obj = shapes.GraspObject(shape, X_WO, 0.1)
        d = 0.008
        A, B = random_capsule_near(rng, obj, d)
        try:
            dut = capsule_object_distance(A, B, d, obj)
        except InputError:
            continue
        if dut.distance_m < -0.9 * d:
            continue
        checked += 1
        w_o, v_o, w_h, v_h = (rng.normal(size=3) for _ in range(4))   # rad/s and m/s, unit scale

        def phi(epsilon, obj=obj, A=A, B=B, d=d, w_o=w_o, v_o=v_o, w_h=w_h, v_h=v_h):
            moved = obj.moved(RigidTransform(RotationMatrix(rotate(w_o, epsilon) @ obj.R_WO), obj.p_WO + epsilon * v_o))
            A_e = A + epsilon * v_h
            return capsule_object_distance(A_e, A_e + rotate(w_h, epsilon) @ (B - A), d, moved).distance_m

        epsilon = 1e-6
        numeric = (phi(epsilon) - phi(-epsilon)) / (2 * epsilon)
        v_object = v_o + np.cross(w_o, dut.p_object_m - obj.p_WO)
        v_hand = v_h + np.cross(w_h, dut.p_hand_m - A)
        # Central differences: O(epsilon^2 |phi'''|) ~ 1e-12 (m, curvature ~1/g, g >= 1 mm), round-off 1e-10.
        assert numeric == pytest.approx(dut.normal @ (v_object - v_hand), abs=1e-7)


def test_penetration_is_continuous_and_deep_is_refused():
    """A capsule lowered onto a box's top face: phi = height - d through 0 and below, n = -z throughout;
    once its axis reaches the face, InputError."""
    obj = shapes.GraspObject(shapes.Box((0.04, 0.06, 0.1)), RigidTransform(), 0.2)
    d = 0.008
    for height in np.linspace(0.012, 0.0005, 24):
        A, B = np.array([-0.01, 0.0, 0.05 + height]), np.array([0.01, 0.01, 0.05 + height])
        dut = capsule_object_distance(A, B, d, obj)
        assert dut.distance_m == pytest.approx(height - d, abs=1e-15)
        np.testing.assert_allclose(dut.normal, [0, 0, -1], atol=1e-15)
    with pytest.raises(InputError, match="enters the box"):
        capsule_object_distance([-0.01, 0, 0.05], [0.01, 0, 0.05], d, obj)
    sphere = shapes.GraspObject(shapes.Sphere(0.02), RigidTransform(), 0.1)
    with pytest.raises(InputError, match="enters the sphere"):
        capsule_object_distance([-0.05, 0.0, 0.019], [0.05, 0.0, 0.019], d, sphere)


def test_parallel_capsules():
    """Parallel segments: distance = axis gap - R - d, witnesses at the middle of the overlap; a tilt of
    1e-9 rad changes neither (continuity across the parallel branch)."""
    obj = shapes.GraspObject(shapes.Capsule(0.01, 0.06), RigidTransform([0.0, 0.0, 0.0]), 0.1)
    A, B = np.array([0.03, 0.0, 0.01]), np.array([0.03, 0.0, 0.05])  # overlap z in [0.01, 0.03]
    dut = capsule_object_distance(A, B, 0.005, obj)
    assert dut.distance_m == pytest.approx(0.03 - 0.01 - 0.005, abs=1e-15)
    np.testing.assert_allclose(dut.p_object_m, [0.01, 0.0, 0.02], atol=1e-15)
    np.testing.assert_allclose(dut.normal, [-1, 0, 0], atol=1e-15)
    tilted = capsule_object_distance(A, B + np.array([1e-9 * 0.04, 0.0, 0.0]), 0.005, obj)
    assert tilted.distance_m == pytest.approx(dut.distance_m, abs=1e-10)


def test_cylinder_object_matches_capsule_cylinder(rng):
    """The cylinder through GraspObject (axis = O's z) and the side formula on its centre and axis agree."""
    for _ in range(10):
        A, B, d, center, axis, radius, length = random_case(rng)
        obj = shapes.GraspObject(shapes.Cylinder(radius, length),
                                 RigidTransform(RotationMatrix.MakeFromOneVector(axis, 2), center), 0.1)
        dut = capsule_object_distance(A, B, d, obj)
        expected = capsule_cylinder(A, B, d, center, axis, radius, length)
        assert dut.distance_m == pytest.approx(expected.distance_m, abs=1e-14)
        np.testing.assert_allclose(dut.p_hand_m, expected.p_hand_m, atol=1e-14)
        assert dut.axial_m == pytest.approx(expected.axial_m, abs=1e-14)
        assert dut.on_side == expected.on_side


# -- the palm's face: hand-worked cases -----------------------------------------------------------------

FACE_X, FACE_Y = (-0.05, 0.05), (-0.04, 0.04)


def face_points(X_WF, obj):
    return sorted((tuple(np.round(c.p_object_m, 12)), round(c.distance_m, 12)) for c in
                  face_object_distances(X_WF, FACE_X, FACE_Y, obj))


def test_face_sphere_capsule_and_box():
    identity = RigidTransform()
    # Sphere: its lowest point, or nothing beyond the rectangle.
    sphere = shapes.GraspObject(shapes.Sphere(0.03), RigidTransform([0.01, 0.02, 0.05]), 0.1)
    assert face_points(identity, sphere) == [((0.01, 0.02, 0.02), 0.02)]
    assert face_object_distances(identity, FACE_X, FACE_Y, sphere.moved(RigidTransform([0.06, 0, 0.05]))) == ()
    # A capsule along y over the edge y = 0.04: its lowest line from y = -0.03 to the edge.
    capsule = shapes.GraspObject(shapes.Capsule(0.01, 0.1), RigidTransform(RollPitchYaw(math.pi / 2, 0, 0),
                                                                             [0.0, 0.02, 0.03]), 0.1)
    assert face_points(identity, capsule) == [((0.0, -0.03, 0.02), 0.02), ((0.0, 0.04, 0.02), 0.02)]
    # A flat box 40 x 60 x 20 mm at height 15 mm: its bottom's 4 corners at 5 mm.
    box = shapes.GraspObject(shapes.Box((0.04, 0.06, 0.02)), RigidTransform([0.0, 0.0, 0.015]), 0.1)
    assert face_points(identity, box) == sorted(((x, y, 0.005), 0.005) for x in (-0.02, 0.02) for y in (-0.03, 0.03))
    # Moved to x = 0.04, it overhangs the edge x = 0.05: the bottom clipped there (2 corners + 2 on the edge).
    shifted = box.moved(RigidTransform([0.04, 0.0, 0.015]))
    assert face_points(identity, shifted) == sorted(((x, y, 0.005), 0.005) for x in (0.02, 0.05) for y in (-0.03, 0.03))
    # Tilted by 0.1 rad about x: the bottom's corners at 15 mm - (+-30 mm sin 0.1) - 10 mm cos 0.1.
    tilted = box.moved(RigidTransform(RollPitchYaw(0.1, 0, 0), [0.0, 0.0, 0.015]))
    heights = sorted(c.distance_m for c in face_object_distances(identity, FACE_X, FACE_Y, tilted))
    expected = sorted([0.015 - 0.03 * math.sin(0.1) - 0.01 * math.cos(0.1)] * 2
                      + [0.015 + 0.03 * math.sin(0.1) - 0.01 * math.cos(0.1)] * 2)
    np.testing.assert_allclose(heights, expected, atol=1e-15)
    # A box upside down (rotated by pi about x) shows the same bottom.
    flipped = box.moved(RigidTransform(RollPitchYaw(math.pi, 0, 0), [0.0, 0.0, 0.015]))
    assert face_points(identity, flipped) == face_points(identity, box)


def test_face_cylinder_and_mesh_and_a_moved_face():
    identity = RigidTransform()
    # A cylinder along y (as palm_face_cylinder's case): the ends of its lowest line at the rectangle's edges.
    cylinder = shapes.GraspObject(shapes.Cylinder(0.025, 0.15), RigidTransform(RollPitchYaw(math.pi / 2, 0, 0),
                                                                                [0.0, 0.0, 0.03]), 0.1)
    assert face_points(identity, cylinder) == [((0.0, -0.04, 0.005), 0.005), ((0.0, 0.04, 0.005), 0.005)]
    # The mug standing on its foot at 50 mm: its 36 mm foot's 32 corners, 2.5 mm above the face.
    mug = shapes.GraspObject(shapes.ConvexMesh(MUG), RigidTransform([0.0, 0.0, 0.05]), 0.3)
    contacts = face_object_distances(identity, FACE_X, FACE_Y, mug)
    assert len(contacts) == 32
    for contact in contacts:
        assert contact.distance_m == pytest.approx(0.05 - 0.0475, abs=1e-9)
        assert math.hypot(*contact.p_object_m[:2]) == pytest.approx(0.036, abs=1e-9)
    # The mug on its side (axis along x): a side quad of the 32-gon, lowest; 4 corners at the rim and foot.
    lying = mug.moved(RigidTransform(RollPitchYaw(0, math.pi / 2, math.pi / 32), [0.0, 0.0, 0.05]))
    contacts = face_object_distances(identity, FACE_X, FACE_Y, lying)
    assert len(contacts) == 4
    # The palm frame moved and turned: the same contacts, mapped; the normal is F's z.
    X_WF = RigidTransform(RollPitchYaw(0.3, -0.2, 1.0), [0.1, -0.05, 0.2])
    moved = face_object_distances(X_WF, FACE_X, FACE_Y, sphere_above(X_WF))
    assert len(moved) == 1
    np.testing.assert_allclose(moved[0].normal, X_WF.rotation().matrix()[:, 2], atol=1e-15)
    np.testing.assert_allclose(moved[0].p_object_m, X_WF @ np.array([0.01, 0.02, 0.02]), atol=1e-15)
    np.testing.assert_allclose(moved[0].p_hand_m, X_WF @ np.array([0.01, 0.02, 0.0]), atol=1e-15)
    assert moved[0].distance_m == pytest.approx(0.02, abs=1e-15)
    with pytest.raises(InputError, match="place it above the palm"):
        face_object_distances(identity, FACE_X, FACE_Y, mug.moved(RigidTransform([0.0, 0.0, -0.01])))


def sphere_above(X_WF):
    return shapes.GraspObject(shapes.Sphere(0.03), X_WF @ RigidTransform([0.01, 0.02, 0.05]), 0.1)


def test_face_gradient_at_object_corners(rng):
    """Unclipped face contacts are object vertices: d phi = n . (v_object - v_palm) at them, against central
    differences of the matching contact, for rigid motions of the object and of the palm frame."""
    box = shapes.GraspObject(shapes.Box((0.04, 0.06, 0.02)),
                             RigidTransform(RollPitchYaw(0.05, -0.03, 0.4), [0.005, -0.002, 0.02]), 0.1)
    X_WF = RigidTransform(RollPitchYaw(0.2, 0.1, -0.3), [0.01, 0.02, -0.01])
    box = box.moved(X_WF @ box.X_WO)
    contacts = face_object_distances(X_WF, FACE_X, FACE_Y, box)
    assert len(contacts) == 4
    for _ in range(3):
        w_o, v_o, w_f, v_f = (rng.normal(size=3) for _ in range(4))

        def heights(epsilon, w_o=w_o, v_o=v_o, w_f=w_f, v_f=v_f):
            moved = box.moved(RigidTransform(RotationMatrix(rotate(w_o, epsilon) @ box.R_WO), box.p_WO + epsilon * v_o))
            X = RigidTransform(RotationMatrix(rotate(w_f, epsilon) @ X_WF.rotation().matrix()),
                               X_WF.translation() + epsilon * v_f)
            # The contacts in the order of the box corners they are (their O coordinates).
            return {tuple(np.round(c.p_object_O_m, 9)): c.distance_m
                    for c in face_object_distances(X, FACE_X, FACE_Y, moved)}

        plus, minus = heights(1e-6), heights(-1e-6)
        for contact in contacts:
            key = tuple(np.round(contact.p_object_O_m, 9))
            numeric = (plus[key] - minus[key]) / 2e-6
            v_object = v_o + np.cross(w_o, contact.p_object_m - box.p_WO)
            v_palm = v_f + np.cross(w_f, contact.p_hand_m - X_WF.translation())
            # phi is smooth in the motion: central differences to O(epsilon^2) ~ 1e-12, round-off 1e-10.
            assert numeric == pytest.approx(contact.normal @ (v_object - v_palm), abs=1e-8)


@pytest.mark.parametrize("name", list(SHAPES) + ["bottle"])
def test_capsules_batched_equal_one_at_a_time(rng, name):
    """k capsules in one call (vectorised) equal k calls of capsule_object_distance (tested above against
    the references), row by row, to round-off; parallel and zero-length capsules included."""
    shape = shapes.ConvexMesh(BOTTLE) if name == "bottle" else SHAPES[name]()
    obj = shapes.GraspObject(shape, RigidTransform(random_rotation(rng), rng.normal(scale=0.01, size=3)), 0.1)
    starts, ends, radii, expected = [], [], [], []
    z = obj.R_WO[:, 2]
    while len(expected) < 12:
        d = rng.uniform(0.005, 0.01)
        A, B = random_capsule_near(rng, obj, d)
        if len(expected) == 0:
            B = A + 0.02 * z      # parallel to the object's axis
        elif len(expected) == 1:
            B = A.copy()          # a sphere
        try:
            expected.append(capsule_object_distance(A, B, d, obj))
        except InputError:
            continue
        starts.append(A)
        ends.append(B)
        radii.append(d)
    dut = capsules_object_distances(np.array(starts), np.array(ends), np.array(radii), obj)
    for i, single in enumerate(expected):
        row = dut.row(i)
        # Same formulas in another arrangement: round-off (1e-15 m on 0.1 m coordinates), a little more
        # where a parallel segment's branch is taken.
        assert row.distance_m == pytest.approx(single.distance_m, abs=1e-13)
        np.testing.assert_allclose(row.p_hand_m, single.p_hand_m, atol=1e-12)
        np.testing.assert_allclose(row.p_object_m, single.p_object_m, atol=1e-12)
        np.testing.assert_allclose(row.p_object_O_m, single.p_object_O_m, atol=1e-12)
        np.testing.assert_allclose(row.normal, single.normal, atol=1e-9)
        assert row.on_side == single.on_side
        assert row.along_m == pytest.approx(single.along_m, abs=1e-12)
    with pytest.raises(InputError, match="capsule 2 of 2"):
        capsules_object_distances(np.array([starts[2], obj.p_WO]), np.array([ends[2], obj.p_WO + 1e-3]),
                                  np.array([0.008, 0.008]), obj)
