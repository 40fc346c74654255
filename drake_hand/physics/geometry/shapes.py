r"""Grasped objects: one record of a shape, a pose and a mass.

A `GraspObject` is a rigid body O with pose X_WO, a mass and one `Shape` given in O:

* `Cylinder` (radius R, length L) and `Capsule` (radius R, segment length L): axis along
  z of O, centred at O's origin (as Drake's ``Cylinder`` and ``Capsule``);
* `Sphere` (radius R) centred at the origin;
* `Box` (edge lengths X, Y, Z along O's axes), centred at the origin;
* `ConvexMesh`: a closed convex triangle or polygon mesh read from an OBJ file (vertices
  in O, times ``scale``), e.g. the shipped ``package://drake_hand/objects/bottle.obj``.

Each shape gives Drake's shape (``drake_shape``, for SceneGraph and the simulation), its
bounding radius (the largest distance of one of its points from O's origin) and its spatial
inertia about O's origin for a uniform density of the given mass (Drake's
``CalcSpatialInertia(shape, density)`` with density = mass / ``CalcVolume(shape)``; for a
mesh Drake integrates over the mesh, so its centre of mass is where the mesh puts it).

A mesh must be what Drake's ``Convex`` assumes and what the closed-form distances need: a
closed surface (every edge shared by exactly two faces), convex (every vertex on or below
the plane of every face, faces wound counter-clockwise seen from outside) and not flat; a
mesh that is not is refused with an `InputError` instead of being silently replaced by its
hull. The distance code works on the hull's planes, edges and facets (coplanar triangles
merged into polygons), computed once here (`ConvexMesh.hull`).

`parse_object` reads the CLI's ``--object`` text: ``cylinder,D[,L]``, ``sphere,D``,
``box,X,Y,Z``, ``capsule,D,L``, ``mesh,PATH[,SCALE]`` (D diameters, every size in m).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import ClassVar

import numpy as np
import yaml
from pydrake.geometry import Box as DrakeBox
from pydrake.geometry import CalcVolume
from pydrake.geometry import Capsule as DrakeCapsule
from pydrake.geometry import Convex as DrakeConvex
from pydrake.geometry import Cylinder as DrakeCylinder
from pydrake.geometry import Sphere as DrakeSphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import CalcSpatialInertia, SpatialInertia
from scipy.spatial import ConvexHull, QhullError

from drake_hand.errors import DrakeHandError, InputError
from drake_hand.physics.geometry.objects import Cylinder as PlanarCylinder
from drake_hand.physics.geometry.objects import GraspCylinder
from drake_hand.physics.model.finger import PACKAGE_NAME, models_directory, resolve_model_path

# A size above this is surely millimetres given as metres.
MAX_SIZE_m = 1.0
SIZE_HINT = "sizes are in m: 60 mm is 0.06"
# The cylinder length of ``cylinder,D`` without L: GraspCylinder's default length.
DEFAULT_CYLINDER_LENGTH_m = 0.15
# The planar finger's cylinder (axis along the finger base's z) in 3D: the planar simulation's
# length (`drake_hand.physics.simulation.sap.CYLINDER_LENGTH_m`); the mass of a fixed object plays no
# role, GraspCylinder's default is taken.
PLANAR_CYLINDER_LENGTH_m = 0.05
DEFAULT_MASS_kg = 0.2
# Mesh checks, relative to the mesh's size (its largest vertex distance from the centroid; 1 um on a
# 0.1 m object, the rounding of coordinates written in m with 6 decimals):
# vertices above a face plane by more than this are not convex; coplanar triangles are merged
# into one facet within it.
MESH_PLANE_TOLERANCE = 1e-5
SHIPPED_OBJECTS = f"package://{PACKAGE_NAME}/objects/"


def _size(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise InputError(f"the {what} must be a finite number > 0 (m), got {value!r}")
    if value > MAX_SIZE_m:
        raise InputError(f"the {what} is {value} m, more than {MAX_SIZE_m} m ({SIZE_HINT})")
    return float(value)


class Shape:
    """Base of the object shapes (frozen dataclasses); O is the object's frame."""

    kind: ClassVar[str] = ""

    def drake_shape(self):
        """The pydrake.geometry shape, in O."""
        raise NotImplementedError

    @property
    def bounding_radius_m(self) -> float:
        """The largest distance of a point of the shape from O's origin."""
        raise NotImplementedError

    def sizes(self) -> dict:
        raise NotImplementedError

    @property
    def volume_m3(self) -> float:
        return float(CalcVolume(self.drake_shape()))

    def spatial_inertia(self, mass_kg: float) -> SpatialInertia:
        """The spatial inertia about O's origin, expressed in O, of the shape filled uniformly with ``mass_kg``."""
        mass_kg = _mass(mass_kg)
        shape = self.drake_shape()
        return CalcSpatialInertia(shape, mass_kg / CalcVolume(shape))

    def as_dict(self) -> dict:
        return {"kind": self.kind, **self.sizes()}


def _mass(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise InputError(f"the object's mass must be a finite number > 0 (kg), got {value!r}")
    return float(value)


@dataclasses.dataclass(frozen=True)
class Cylinder(Shape):
    """A solid cylinder, axis along O's z, centred. Args: radius_m: R; length_m: L."""

    radius_m: float
    length_m: float
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius_m", _size(self.radius_m, "cylinder's radius"))
        object.__setattr__(self, "length_m", _size(self.length_m, "cylinder's length"))

    def drake_shape(self) -> DrakeCylinder:
        return DrakeCylinder(self.radius_m, self.length_m)

    @property
    def bounding_radius_m(self) -> float:
        return math.hypot(self.radius_m, 0.5 * self.length_m)

    def sizes(self) -> dict:
        return {"radius_m": self.radius_m, "diameter_m": 2 * self.radius_m, "length_m": self.length_m}


@dataclasses.dataclass(frozen=True)
class Sphere(Shape):
    """A solid sphere centred at O's origin. Args: radius_m: R."""

    radius_m: float
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius_m", _size(self.radius_m, "sphere's radius"))

    def drake_shape(self) -> DrakeSphere:
        return DrakeSphere(self.radius_m)

    @property
    def bounding_radius_m(self) -> float:
        return self.radius_m

    def sizes(self) -> dict:
        return {"radius_m": self.radius_m, "diameter_m": 2 * self.radius_m}


@dataclasses.dataclass(frozen=True)
class Box(Shape):
    """A solid box centred at O's origin. Args: size_m: its edge lengths along O's x, y, z."""

    size_m: tuple[float, float, float]
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        size = tuple(self.size_m) if isinstance(self.size_m, (tuple, list, np.ndarray)) else ()
        if len(size) != 3:
            raise InputError(f"a box takes 3 edge lengths (m), got {self.size_m!r}")
        object.__setattr__(self, "size_m", tuple(_size(v, "box's edge length") for v in size))

    @property
    def half_size_m(self) -> np.ndarray:
        return 0.5 * np.asarray(self.size_m)

    @property
    def half_size(self) -> tuple[float, float, float]:
        """The half edge lengths (m) as floats."""
        x, y, z = self.size_m
        return 0.5 * x, 0.5 * y, 0.5 * z

    def drake_shape(self) -> DrakeBox:
        return DrakeBox(*self.size_m)

    @property
    def bounding_radius_m(self) -> float:
        return float(np.linalg.norm(self.half_size_m))

    def sizes(self) -> dict:
        return {"size_m": list(self.size_m)}


@dataclasses.dataclass(frozen=True)
class Capsule(Shape):
    """A solid capsule: the points within R of the segment z in [-L/2, L/2] of O's axis.

    Args: radius_m: R; length_m: L, the length of the segment (the capsule is L + 2R long).
    """

    radius_m: float
    length_m: float
    kind: ClassVar[str] = "capsule"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius_m", _size(self.radius_m, "capsule's radius"))
        object.__setattr__(self, "length_m", _size(self.length_m, "capsule's length"))

    def drake_shape(self) -> DrakeCapsule:
        return DrakeCapsule(self.radius_m, self.length_m)

    @property
    def bounding_radius_m(self) -> float:
        return self.radius_m + 0.5 * self.length_m

    def sizes(self) -> dict:
        return {"radius_m": self.radius_m, "diameter_m": 2 * self.radius_m, "length_m": self.length_m}


@dataclasses.dataclass(frozen=True)
class MeshHull:
    """The features of a convex mesh, in O (computed once per mesh).

    Args:
        vertices_m: (n, 3).
        plane_normals, plane_offsets: (m, 3), (m,) the hull's planes n . p + c <= 0 (inside),
            n the outward unit normal; plane i holds triangle i.
        triangles: (m, 3) vertex indices of the hull's triangles, counter-clockwise from outside.
        triangle_edge_normals, triangle_edge_offsets: (m, 3, 3), (m, 3) per triangle edge the
            inward in-plane unit normal e and offset: a point projects into the triangle when
            e . p + c >= 0 for its 3 edges.
        edge_starts_m, edge_vectors_m: (k, 3) the hull's edges (not the diagonals inside a facet).
        edge_triangles: (k, 2) the two triangles on either side of each edge.
        triangle_facets: (m,) the facet of each triangle; facet_triangles: per facet its triangles.
        facet_normals: (f, 3) the facets' outward unit normals (coplanar triangles merged).
        facet_vertices: per facet its vertex indices, counter-clockwise from outside.
    """

    vertices_m: np.ndarray
    plane_normals: np.ndarray
    plane_offsets: np.ndarray
    triangles: np.ndarray
    triangle_edge_normals: np.ndarray
    triangle_edge_offsets: np.ndarray
    edge_starts_m: np.ndarray
    edge_vectors_m: np.ndarray
    edge_triangles: np.ndarray
    triangle_facets: np.ndarray
    facet_triangles: tuple
    facet_normals: np.ndarray
    facet_vertices: tuple


def read_obj(path: Path) -> tuple[np.ndarray, list[list[int]]]:
    """The vertices (n, 3) and faces (0-based vertex indices) of an OBJ file; InputError if unreadable."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read the mesh {path}: {error.strerror or error}") from None
    vertices, faces = [], []
    for number, line in enumerate(text.splitlines(), 1):
        fields = line.split()
        if not fields or fields[0] not in ("v", "f"):
            continue
        try:
            if fields[0] == "v":
                vertices.append([float(v) for v in fields[1:4]])
                if len(vertices[-1]) != 3:
                    raise ValueError
            else:
                face = []
                for item in fields[1:]:
                    index = int(item.split("/")[0])
                    face.append(index - 1 if index > 0 else len(vertices) + index)
                if len(face) < 3 or min(face) < 0 or max(face) >= len(vertices):
                    raise ValueError
                faces.append(face)
        except ValueError:
            raise InputError(f"the mesh {path} is not a readable OBJ file (line {number}: {line.strip()!r})") from None
    if not faces:
        raise InputError(f"the mesh {path} has no faces: give a closed convex OBJ mesh")
    vertices = np.asarray(vertices, dtype=float)
    if not np.all(np.isfinite(vertices)):
        raise InputError(f"the mesh {path} has non-finite vertex coordinates")
    return vertices, faces


def check_closed_convex(vertices: np.ndarray, faces: list[list[int]], name: str) -> None:
    """InputError unless the faces form a closed convex surface around a volume (see the module docstring)."""
    edges: dict[tuple[int, int], int] = {}
    for face in faces:
        for a, b in zip(face, face[1:] + face[:1]):
            if a == b:
                raise InputError(f"the mesh {name} has a degenerate face (a repeated vertex)")
            key = (min(a, b), max(a, b))
            edges[key] = edges.get(key, 0) + 1
    open_edges = sum(1 for count in edges.values() if count != 2)
    if open_edges:
        raise InputError(f"the mesh {name} is not closed ({open_edges} edges not shared by exactly two faces): "
                         "give a closed convex OBJ mesh")
    size = float(np.max(np.linalg.norm(vertices - vertices.mean(axis=0), axis=1)))
    if size <= 0:
        raise InputError(f"the mesh {name} is degenerate (all its vertices coincide)")
    for face in faces:
        points = vertices[face]
        # Newell's normal of the (possibly polygonal) face, outward for counter-clockwise winding.
        normal = np.cross(points, np.roll(points, -1, axis=0)).sum(axis=0)
        norm = float(np.linalg.norm(normal))
        if norm <= 1e-12 * size * size:
            raise InputError(f"the mesh {name} is degenerate (a face of zero area)")
        normal /= norm
        height = (vertices - points[0]) @ normal
        if np.max(height) > MESH_PLANE_TOLERANCE * size:
            raise InputError(f"the mesh {name} is not convex (a vertex lies {np.max(height):.3g} m above a face's "
                             "plane, or its faces are not wound counter-clockwise from outside): "
                             "give a convex mesh, e.g. its convex hull")


def mesh_hull(vertices: np.ndarray, name: str) -> MeshHull:
    """The hull features of a convex mesh's vertices (Qhull); InputError if the mesh is flat."""
    try:
        hull = ConvexHull(vertices)
    except QhullError:
        raise InputError(f"the mesh {name} is degenerate (flat: its vertices span no volume)") from None
    size = float(np.max(np.linalg.norm(vertices - vertices.mean(axis=0), axis=1)))
    planes = hull.equations.copy()
    triangles = hull.simplices.copy()
    # Orient each triangle counter-clockwise about its outward normal.
    for i, (a, b, c) in enumerate(triangles):
        if np.cross(vertices[b] - vertices[a], vertices[c] - vertices[a]) @ planes[i, :3] < 0:
            triangles[i] = (a, c, b)
    corners = vertices[triangles]                                 # (m, 3, 3)
    sides = np.roll(corners, -1, axis=1) - corners                # edge k: corner k -> k+1
    inward = np.cross(planes[:, None, :3], sides)                 # n x e points into the triangle
    inward /= np.linalg.norm(inward, axis=2, keepdims=True)
    edge_offsets = -np.einsum("mkj,mkj->mk", inward, corners)
    # Facets: triangles of one plane (within the tolerance) merged.
    groups: list[list[int]] = []
    for i in range(len(planes)):
        for group in groups:
            if np.all(np.abs(planes[group[0]] - planes[i]) <= MESH_PLANE_TOLERANCE * max(size, 1.0)):
                group.append(i)
                break
        else:
            groups.append([i])
    facets, facet_of = [], np.empty(len(planes), dtype=int)
    for index, group in enumerate(groups):
        facet_of[group] = index
        normal = planes[group[0], :3]
        ids = np.unique(triangles[group])
        points = vertices[ids]
        centre = points.mean(axis=0)
        e1 = points[np.argmax(np.linalg.norm(points - centre, axis=1))] - centre
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(normal, e1)
        angle = np.arctan2((points - centre) @ e2, (points - centre) @ e1)
        facets.append((normal.copy(), tuple(int(v) for v in ids[np.argsort(angle)])))
    # Hull edges: a triangle side whose neighbour across it lies in another facet.
    edges, sides = [], []
    for i, neighbours in enumerate(hull.neighbors):
        for k, j in enumerate(neighbours):   # neighbour j is opposite vertex k of simplex i
            if i < j and facet_of[i] != facet_of[j]:
                a, b = (v for m, v in enumerate(hull.simplices[i]) if m != k)
                edges.append((a, b))
                sides.append((i, j))
    edges = np.asarray(edges, dtype=int)
    return MeshHull(vertices_m=vertices, plane_normals=planes[:, :3].copy(), plane_offsets=planes[:, 3].copy(),
                    triangles=triangles, triangle_edge_normals=inward, triangle_edge_offsets=edge_offsets,
                    edge_starts_m=vertices[edges[:, 0]], edge_vectors_m=vertices[edges[:, 1]] - vertices[edges[:, 0]],
                    edge_triangles=np.asarray(sides, dtype=int), triangle_facets=facet_of,
                    facet_triangles=tuple(np.array(group) for group in groups),
                    facet_normals=np.array([normal for normal, _ in facets]),
                    facet_vertices=tuple(np.array(ids) for _, ids in facets))


def resolve_mesh_path(path: str) -> Path:
    """The file of a mesh given as ``package://drake_hand/...``, ``file://`` or a plain path; InputError if none."""
    try:
        return resolve_model_path(str(path))
    except DrakeHandError as error:
        raise InputError(f"cannot read the mesh: {error}") from None


@dataclasses.dataclass(frozen=True)
class ConvexMesh(Shape):
    """A closed convex mesh from an OBJ file, its vertices in O times ``scale``.

    Args:
        path: the OBJ file: ``package://drake_hand/objects/<name>.obj``, ``file://`` URL or path.
        scale: a factor > 0 on the file's coordinates (0.001 for a mesh in mm).
    """

    path: str
    scale: float = 1.0
    hull: MeshHull = dataclasses.field(init=False, repr=False, compare=False)
    file: Path = dataclasses.field(init=False, repr=False, compare=False)
    kind: ClassVar[str] = "mesh"

    def __post_init__(self) -> None:
        scale = self.scale
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(scale) or scale <= 0:
            raise InputError(f"the mesh scale must be a finite number > 0, got {scale!r}")
        file = resolve_mesh_path(self.path)
        vertices, faces = read_obj(file)
        vertices = vertices * float(scale)
        check_closed_convex(vertices, faces, str(self.path))
        hull = mesh_hull(vertices, str(self.path))
        radius = float(np.max(np.linalg.norm(vertices, axis=1)))
        if radius > MAX_SIZE_m:
            raise InputError(f"the mesh {self.path} reaches {radius:.3g} m from its origin, more than {MAX_SIZE_m} m "
                             f"({SIZE_HINT}; a mesh in mm takes SCALE 0.001)")
        object.__setattr__(self, "path", str(self.path))
        object.__setattr__(self, "scale", float(scale))
        object.__setattr__(self, "file", file)
        object.__setattr__(self, "hull", hull)

    @property
    def vertices_m(self) -> np.ndarray:
        """The mesh's vertices in O (n, 3)."""
        return self.hull.vertices_m

    def drake_shape(self) -> DrakeConvex:
        return DrakeConvex(str(self.file), self.scale)

    @property
    def bounding_radius_m(self) -> float:
        return float(np.max(np.linalg.norm(self.hull.vertices_m, axis=1)))

    def sizes(self) -> dict:
        low, high = self.hull.vertices_m.min(axis=0), self.hull.vertices_m.max(axis=0)
        return {"path": self.path, "scale": self.scale, "vertices": len(self.hull.vertices_m),
                "extent_m": [float(v) for v in high - low]}


def _rigid_transform(X_WO) -> RigidTransform:
    if isinstance(X_WO, RigidTransform):
        X = X_WO
    else:
        try:
            X = np.asarray(X_WO, dtype=float) if X_WO is not None else np.zeros(0)
        except (TypeError, ValueError):
            X = np.zeros(0)
        if X.shape == (3,):
            X = RigidTransform(X)
        elif X.shape == (4, 4):
            X = RigidTransform(X)
        else:
            raise InputError(f"an object's pose must be a RigidTransform or a position (3,), got {X_WO!r}")
    matrix = X.GetAsMatrix4()
    if not np.all(np.isfinite(matrix)):
        raise InputError("an object's pose must be finite")
    return X


@dataclasses.dataclass(frozen=True, eq=False)
class GraspObject:
    """A rigid object: a shape in its frame O, the pose X_WO of O in the world W, a mass.

    Args:
        shape: one of `Cylinder`, `Sphere`, `Box`, `Capsule`, `ConvexMesh`.
        X_WO: RigidTransform (or a position (3,): no rotation).
        mass_kg: its mass when free (> 0).
    """

    shape: Shape
    X_WO: RigidTransform
    mass_kg: float
    R_WO: np.ndarray = dataclasses.field(init=False, repr=False)
    p_WO: np.ndarray = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.shape, Shape):
            raise InputError(f"an object's shape must be a drake_hand shape, got {self.shape!r}")
        X = _rigid_transform(self.X_WO)
        object.__setattr__(self, "X_WO", X)
        object.__setattr__(self, "mass_kg", _mass(self.mass_kg))
        R, p = X.rotation().matrix().copy(), X.translation().copy()
        R.setflags(write=False)
        p.setflags(write=False)
        object.__setattr__(self, "R_WO", R)
        object.__setattr__(self, "p_WO", p)

    @property
    def kind(self) -> str:
        return self.shape.kind

    def moved(self, X_WO) -> GraspObject:
        """The same object at pose ``X_WO``."""
        return GraspObject(self.shape, X_WO, self.mass_kg)

    def spatial_inertia(self) -> SpatialInertia:
        return self.shape.spatial_inertia(self.mass_kg)

    def as_dict(self) -> dict:
        return {"shape": self.shape.as_dict(), "mass_kg": self.mass_kg,
                "position_m": [float(v) for v in self.p_WO],
                "quaternion_wxyz": [float(v) for v in self.X_WO.rotation().ToQuaternion().wxyz()],
                "rotation_matrix": [[float(v) for v in row] for row in self.R_WO]}


def axis_rotation(axis) -> RotationMatrix:
    """A rotation whose z column is the unit ``axis`` (Drake's MakeFromOneVector)."""
    axis = np.asarray(axis, dtype=float)
    norm = float(np.linalg.norm(axis)) if axis.shape == (3,) else 0.0
    if not math.isfinite(norm) or norm < 1e-12:
        raise InputError(f"an axis must be a finite non-zero 3-vector, got {axis!r}")
    return RotationMatrix.MakeFromOneVector(axis / norm, 2)


def from_grasp_cylinder(cylinder: GraspCylinder) -> GraspObject:
    """The hand's `GraspCylinder` (palm frame = W) as a `GraspObject` (its axis becomes O's z)."""
    return GraspObject(Cylinder(cylinder.radius_m, cylinder.length_m),
                       RigidTransform(axis_rotation(cylinder.axis), np.asarray(cylinder.center_m, dtype=float)),
                       cylinder.mass_kg)


def from_planar_cylinder(cylinder: PlanarCylinder, *, length_m: float = PLANAR_CYLINDER_LENGTH_m,
                         mass_kg: float = DEFAULT_MASS_kg) -> GraspObject:
    """The planar finger's `objects.Cylinder` (axis along the finger base's z, W = the base frame)."""
    x, y = cylinder.center_m
    return GraspObject(Cylinder(cylinder.radius_m, length_m), RigidTransform([float(x), float(y), 0.0]), mass_kg)


def shipped_objects() -> dict[str, dict]:
    """The shipped objects (``models/objects/objects.yaml``): name -> {"mesh": package URL, "mass_kg", ...}."""
    return yaml.safe_load((models_directory() / "objects" / "objects.yaml").read_text())


def shipped_object(name: str, X_WO) -> GraspObject:
    """The shipped object ``name`` (e.g. "bottle", "mug") at ``X_WO`` with its stated mass."""
    table = shipped_objects()
    if name not in table:
        raise InputError(f"no shipped object {name!r}: choose one of {', '.join(sorted(table))}")
    return GraspObject(ConvexMesh(table[name]["mesh"]), X_WO, table[name]["mass_kg"])


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"--object: the {what} must be a number (m), got {text!r}") from None
    return value


def parse_object(text: str) -> Shape:
    """The shape of a CLI ``--object`` text (see the module docstring); InputError, one line, if wrong."""
    usage = "use cylinder,D[,L] | sphere,D | box,X,Y,Z | capsule,D,L | mesh,PATH[,SCALE] (sizes in m)"
    fields = [field.strip() for field in str(text).split(",")]
    kind, values = fields[0].lower(), fields[1:]
    counts = {"cylinder": (1, 2), "sphere": (1, 1), "box": (3, 3), "capsule": (2, 2), "mesh": (1, 2)}
    if kind not in counts:
        raise InputError(f"--object: unknown shape {fields[0]!r}: {usage}")
    low, high = counts[kind]
    if not low <= len(values) <= high or any(not v for v in values):
        raise InputError(f"--object {text!r}: {kind} takes {low if low == high else f'{low} or {high}'} "
                         f"value{'s' if high > 1 else ''}: {usage}")
    if kind == "mesh":
        scale = _number(values[1], "mesh scale") if len(values) == 2 else 1.0
        return ConvexMesh(values[0], scale)
    names = {"cylinder": ("diameter", "length"), "sphere": ("diameter",), "box": ("x size", "y size", "z size"),
             "capsule": ("diameter", "length")}[kind]
    sizes = []
    for value, name in zip(values, names):
        number = _number(value, f"{kind}'s {name}")
        _size(number, f"{kind}'s {name}")
        sizes.append(number)
    if kind == "cylinder":
        return Cylinder(0.5 * sizes[0], sizes[1] if len(sizes) == 2 else DEFAULT_CYLINDER_LENGTH_m)
    if kind == "sphere":
        return Sphere(0.5 * sizes[0])
    if kind == "box":
        return Box(tuple(sizes))
    return Capsule(0.5 * sizes[0], sizes[1])


def shape_from_dict(record: dict) -> Shape:
    """The shape of its JSON record (`Shape.as_dict`: ``kind`` and its sizes)."""
    kind = record.get("kind")
    if kind == "cylinder":
        return Cylinder(record["radius_m"], record["length_m"])
    if kind == "sphere":
        return Sphere(record["radius_m"])
    if kind == "box":
        return Box(tuple(record["size_m"]))
    if kind == "capsule":
        return Capsule(record["radius_m"], record["length_m"])
    if kind == "mesh":
        return ConvexMesh(record["path"], record["scale"])
    raise InputError(f"unknown shape kind {kind!r} in an object record: use cylinder, sphere, box, capsule or mesh")


def revolved_obj_text(profile_m, segments: int, header: str = "") -> str:
    """OBJ text of a convex solid of revolution about z: ``profile_m`` is its outline as (radius, z) points
    from the bottom rim to the top rim (radius > 0, z increasing), revolved as a ``segments``-gon; the flat
    bottom and top are one polygon each, the sides quads (planar: two rings at the same angles).
    Coordinates in m with 9 decimals; InputError if the outline is not convex (radius concave in z)."""
    profile = np.asarray(profile_m, dtype=float)
    if profile.ndim != 2 or profile.shape[1] != 2 or len(profile) < 2 or segments < 3:
        raise InputError("a revolved outline takes >= 2 (radius, z) points and >= 3 segments")
    if np.any(profile[:, 0] <= 0) or np.any(np.diff(profile[:, 1]) < 0):
        raise InputError("a revolved outline needs radii > 0 and z not decreasing")
    # Convex solid <=> the outline turns one way: every vertex left of (or on) the chord of its neighbours.
    for (r0, z0), (r1, z1), (r2, z2) in zip(profile, profile[1:], profile[2:]):
        if (r2 - r0) * (z1 - z0) - (z2 - z0) * (r1 - r0) > 1e-12:
            raise InputError(f"the revolved outline is not convex at (r, z) = ({r1}, {z1}) m")
    angles = 2 * math.pi * np.arange(segments) / segments
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    for r, z in profile:
        lines += [f"v {r * math.cos(t):.9f} {r * math.sin(t):.9f} {z:.9f}" for t in angles]
    ring = lambda k, j: k * segments + j % segments + 1   # noqa: E731 (1-based OBJ index)
    lines.append("f " + " ".join(str(ring(0, j)) for j in range(segments - 1, -1, -1)))   # bottom, seen from below
    for k in range(len(profile) - 1):
        for j in range(segments):
            lines.append(f"f {ring(k, j)} {ring(k, j + 1)} {ring(k + 1, j + 1)} {ring(k + 1, j)}")
    top = len(profile) - 1
    lines.append("f " + " ".join(str(ring(top, j)) for j in range(segments)))
    return "\n".join(lines) + "\n"
