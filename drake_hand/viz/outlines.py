"""What a picture draws of an object: its section in the finger's plane, its outline seen along an axis.

Numpy and scipy only (no matplotlib, no solver), so that the plots (`drake_hand.viz.plots`) and the
frame sources (`drake_hand.studies.frames`) share them. Every object is a
`drake_hand.physics.geometry.shapes.GraspObject` (the planar finger's `Cylinder` and the hand's `GraspCylinder`
are converted): a convex shape S in its frame O at the pose X_WO.

Section. The finger's plane is z = 0 of its base frame W. A sphere's section is exact: the circle
of radius sqrt(R^2 - z_c^2) about the centre's projection (z_c the centre's height). Every other
shape is a convex polyhedron P: exact for a box and a mesh (its corners, its vertices), and for a
cylinder and a capsule the polyhedron of `RING_POINTS` points per ring (vertices on the surface, so
P lies inside S and its section is within R (1 - cos(pi / RING_POINTS)) = 5.4e-4 R of S's; the
capsule's hemispheres in `RING_POINTS / 4` latitude rings). The section of P by the plane is the
convex polygon of the points where P's edges cross it,

    p = a + (b - a) z_a / (z_a - z_b)   for each hull edge a-b with z_a z_b < 0          (1)

(and the vertices on the plane), ordered by their 2D hull. None when the plane misses the object.

Outline. Seen along a coordinate axis, a convex object's outline is the 2D hull of its points
projected on the other two axes (a sphere's: the circle of radius R, sampled).

Push direction. Where the finger touches an object at a point p of the plane, it presses along
minus the object's outward surface normal there (`push_direction`): with p_O = R_WO^T (p - p_WO),
a sphere's p_O, a cylinder's or capsule's p_O minus its nearest axis point, a box's nearest face
(largest |p_O,i| - h_i), a mesh's nearest plane (largest n_i . p_O + c_i); rotated into W and
projected on the plane. At a box's or a mesh's edge or corner that normal is not defined; there
the finger presses along its own surface normal, which for the finger's capsule links (a segment
A-B and a radius) is the direction from the segment's nearest point to p (`link_push_direction`):

    n = (p - c) / |p - c|,   c = A + clip((p - A).(B - A) / |B - A|^2, 0, 1) (B - A)          (2)

exact for a point on the capsule's surface whatever the object.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from drake_hand.errors import InputError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.objects import Cylinder, GraspCylinder
from drake_hand.physics.model.kinematics import chain_pose

RING_POINTS = 96
CIRCLE_POINTS = 192


def grasp_object(item) -> shapes.GraspObject:
    """``item`` as a `shapes.GraspObject`: itself, or the planar finger's `Cylinder` (axis along the base's z)
    or the hand's `GraspCylinder` converted."""
    if isinstance(item, shapes.GraspObject):
        return item
    if isinstance(item, Cylinder):
        return shapes.from_planar_cylinder(item)
    if isinstance(item, GraspCylinder):
        return shapes.from_grasp_cylinder(item)
    raise InputError(f"a picture draws Cylinder, GraspCylinder or GraspObject objects, got {type(item).__name__}")


def _ring(radius_m: float, z_m: float, count: int = RING_POINTS) -> np.ndarray:
    angles = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    return np.column_stack([radius_m * np.cos(angles), radius_m * np.sin(angles), np.full(count, z_m)])


def surface_points_O(shape: shapes.Shape) -> np.ndarray:
    """Points of the shape's surface in O whose hull is the shape (box, mesh) or inscribed in it (the rest)."""
    if isinstance(shape, shapes.Box):
        h = shape.half_size_m
        return np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    if isinstance(shape, shapes.ConvexMesh):
        return np.asarray(shape.vertices_m, dtype=float)
    if isinstance(shape, shapes.Cylinder):
        return np.vstack([_ring(shape.radius_m, -0.5 * shape.length_m), _ring(shape.radius_m, 0.5 * shape.length_m)])
    if isinstance(shape, (shapes.Sphere, shapes.Capsule)):
        half = 0.5 * shape.length_m if isinstance(shape, shapes.Capsule) else 0.0
        rings = []
        for latitude in np.linspace(0.0, 0.5 * np.pi, RING_POINTS // 4 + 1):
            for side in (-1.0, 1.0):
                radius, height = shape.radius_m * np.cos(latitude), shape.radius_m * np.sin(latitude)
                rings.append(_ring(radius, side * (half + height)) if radius > 1e-12 * shape.radius_m
                             else np.array([[0.0, 0.0, side * (half + height)]]))
        return np.vstack(rings)
    raise InputError(f"no outline for a {type(shape).__name__}")


def _ordered(points_2d: np.ndarray) -> np.ndarray:
    """The 2D hull of the points, counter-clockwise (a polygon's vertices)."""
    unique = np.unique(np.round(points_2d, 15), axis=0)
    if len(unique) < 3:
        return unique
    return unique[ConvexHull(unique).vertices]


def section(item, z_m: float = 0.0) -> np.ndarray | None:
    """The object's section by the plane z = ``z_m`` of W: a closed convex polygon (n, 2) of (x, y), or
    None when the plane misses it (module docstring, (1))."""
    obj = grasp_object(item)
    if isinstance(obj.shape, shapes.Sphere):
        height = float(obj.p_WO[2]) - z_m
        if abs(height) >= obj.shape.radius_m:
            return None
        radius = float(np.sqrt(obj.shape.radius_m ** 2 - height ** 2))
        return _ring(radius, 0.0, CIRCLE_POINTS)[:, :2] + obj.p_WO[:2]
    points = surface_points_O(obj.shape) @ obj.R_WO.T + obj.p_WO
    z = points[:, 2] - z_m
    if z.min() >= 0.0 or z.max() <= 0.0:
        return None
    crossings = [points[z == 0.0, :2]]
    for simplex in ConvexHull(points).simplices:
        for a, b in ((simplex[0], simplex[1]), (simplex[1], simplex[2]), (simplex[2], simplex[0])):
            if z[a] * z[b] < 0.0:
                crossings.append((points[a] + (points[b] - points[a]) * z[a] / (z[a] - z[b]))[None, :2])  # (1)
    polygon = _ordered(np.vstack(crossings))
    return polygon if len(polygon) >= 3 else None


def outline(item, axes=(0, 1)) -> np.ndarray:
    """The object's outline seen along the third axis: the polygon (n, 2) of W's ``axes`` coordinates."""
    obj = grasp_object(item)
    first, second = axes
    if isinstance(obj.shape, shapes.Sphere):
        return _ring(obj.shape.radius_m, 0.0, CIRCLE_POINTS)[:, :2] + obj.p_WO[[first, second]]
    points = surface_points_O(obj.shape) @ obj.R_WO.T + obj.p_WO
    return _ordered(points[:, [first, second]])


def push_direction(item, point_m) -> np.ndarray:
    """The unit normal (x, y) in the finger plane along which the finger at ``point_m`` presses the object
    (module docstring): toward a planar cylinder's axis, minus the outward normal of any other shape."""
    obj = grasp_object(item)
    p_O = obj.R_WO.T @ (np.array([point_m[0], point_m[1], 0.0]) - obj.p_WO)
    shape = obj.shape
    if isinstance(shape, shapes.Sphere):
        outward = p_O
    elif isinstance(shape, (shapes.Cylinder, shapes.Capsule)):
        axial = float(np.clip(p_O[2], -0.5 * shape.length_m, 0.5 * shape.length_m))
        outward = p_O - np.array([0.0, 0.0, axial])
    elif isinstance(shape, shapes.Box):
        face = int(np.argmax(np.abs(p_O) - shape.half_size_m))
        outward = np.zeros(3)
        outward[face] = np.sign(p_O[face]) or 1.0
    elif isinstance(shape, shapes.ConvexMesh):
        hull = shape.hull
        outward = hull.plane_normals[int(np.argmax(hull.plane_normals @ p_O + hull.plane_offsets))]
    else:
        raise InputError(f"no contact normal for a {type(shape).__name__}")
    n = -(obj.R_WO @ outward)[:2]
    norm = float(np.linalg.norm(n))
    if norm < 1e-12:
        raise InputError(f"the {obj.kind}'s surface at the contact is parallel to the finger plane: no in-plane normal")
    return n / norm


def link_push_direction(finger, q_rad, link: int, point_m) -> np.ndarray:
    """(2): the unit normal (x, y) of link ``link``'s capsule at ``point_m`` (finger base frame), its segment
    from the link frame's origin along its x, the link's length long, at the joint angles ``q_rad``."""
    pose = chain_pose(finger, np.asarray(q_rad, dtype=float))
    A = np.asarray(pose.point(link, 0.0, 0.0), dtype=float)[:2]
    B = np.asarray(pose.point(link, finger.link_lengths_m[link - 1], 0.0), dtype=float)[:2]
    p = np.asarray(point_m, dtype=float)[:2]
    t = float(np.clip((p - A) @ (B - A) / max(float((B - A) @ (B - A)), 1e-30), 0.0, 1.0))
    n = p - (A + t * (B - A))
    norm = float(np.linalg.norm(n))
    if norm < 1e-12:
        raise InputError(f"the contact point of link {link} lies on the link's axis: no surface normal")
    return n / norm


def contact_direction(item, point_m, finger=None, q_rad=None, link: int | None = None) -> np.ndarray:
    """The direction the finger presses the object at a contact: the object's inward normal
    (`push_direction`) on a smooth shape (cylinder, sphere, capsule); on a box or a mesh, whose edges
    and corners have none, the link's surface normal (2) when ``finger``, ``q_rad`` and ``link`` are given."""
    obj = grasp_object(item)
    if isinstance(obj.shape, (shapes.Box, shapes.ConvexMesh)) and finger is not None and q_rad is not None \
            and link is not None:
        return link_push_direction(finger, q_rad, link, point_m)
    return push_direction(item, point_m)
