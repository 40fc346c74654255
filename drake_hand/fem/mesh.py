"""Structured tetrahedral meshes of box segments, written as VTK files Drake reads.

A segment is the box [0, L] x [-h/2, h/2] x [-b/2, b/2] in its own frame S: x along
the segment (distal), y the thickness in the flexion plane (palmar normal), z the
width. The box is cut into nx x ny x nz hexahedra and every hexahedron into the six
tetrahedra of Kuhn's (Freudenthal's) subdivision, the six monotone paths from the
cell's corner (0,0,0) to its corner (1,1,1):

    T_pi = (c_0, c_0 + e_pi1, c_0 + e_pi1 + e_pi2, c_1),   pi a permutation of (x, y, z)   (1)

Neighbouring cells share the same diagonal faces, so the mesh is conforming. Drake wants
every tetrahedron positively oriented,

    (v1 - v0) x (v2 - v0) . (v3 - v0) > 0,                                                  (2)

which is enforced by swapping v1 and v2 where (2) is negative.

Resolution: ``elements_through_thickness`` = ny; the element size along x is h/ny
(cubes in the flexion plane, where linear tetrahedra lock in bending), and along the
width (where the segment does not bend) it is up to ``WIDTH_COARSENING`` times larger.
A segment is "unmeshable" when a dimension is not positive and finite, when the mesh
would have fewer than one element along a side, or more than ``MAX_NODES`` nodes.

The VTK file is the legacy ASCII unstructured grid (``DATASET UNSTRUCTURED_GRID``, cell
type 10 = VTK_TETRA), the format Drake's ``Mesh`` reads for deformable bodies.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
from pathlib import Path

import numpy as np

from drake_hand.errors import InputError
from drake_hand.output import write_text_atomic

# Elements along the width may be this many times longer than through the thickness.
WIDTH_COARSENING = 4.0
# Beyond this a run takes hours on a laptop core: the mesher refuses.
MAX_NODES = 60_000
VTK_TETRA = 10


@dataclasses.dataclass(frozen=True)
class TetMesh:
    """A tetrahedral mesh: ``nodes_m`` (N x 3) and ``tetrahedra`` (M x 4, node indices, each
    positively oriented, Eq. (2)); ``divisions`` = (nx, ny, nz) of the structured box."""

    nodes_m: np.ndarray
    tetrahedra: np.ndarray
    divisions: tuple[int, int, int]

    @property
    def num_nodes(self) -> int:
        return len(self.nodes_m)

    @property
    def num_elements(self) -> int:
        return len(self.tetrahedra)

    def volumes_m3(self) -> np.ndarray:
        v = self.nodes_m[self.tetrahedra]
        return np.einsum("ij,ij->i", np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), v[:, 3] - v[:, 0]) / 6.0


def _check_size(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f"the segment's {name} must be a positive length in m, got {value:g}")
    return value


def box_divisions(length_m: float, thickness_m: float, width_m: float,
                  elements_through_thickness: int) -> tuple[int, int, int]:
    """(nx, ny, nz) for a box segment at the given resolution; raises InputError if unmeshable."""
    length_m = _check_size("length", length_m)
    thickness_m = _check_size("thickness", thickness_m)
    width_m = _check_size("width", width_m)
    if int(elements_through_thickness) != elements_through_thickness or elements_through_thickness < 1:
        raise InputError(f"the resolution must be a whole number of elements through the thickness >= 1, "
                         f"got {elements_through_thickness!r}")
    ny = int(elements_through_thickness)
    size_m = thickness_m / ny
    nx = max(1, round(length_m / size_m))
    nz = max(1, math.ceil(width_m / (WIDTH_COARSENING * size_m) - 1e-9))
    nodes = (nx + 1) * (ny + 1) * (nz + 1)
    if nodes > MAX_NODES:
        raise InputError(f"cannot mesh a {1e3 * length_m:g} x {1e3 * thickness_m:g} x {1e3 * width_m:g} mm "
                         f"segment at {ny} elements through the thickness: {nodes} nodes exceed the mesher's "
                         f"limit of {MAX_NODES}; use a coarser resolution or a thicker, shorter segment")
    return nx, ny, nz


def box_mesh(length_m: float, thickness_m: float, width_m: float, elements_through_thickness: int) -> TetMesh:
    """The structured Kuhn mesh, Eq. (1)-(2), of the segment box in its frame S."""
    nx, ny, nz = box_divisions(length_m, thickness_m, width_m, elements_through_thickness)
    xs = np.linspace(0.0, length_m, nx + 1)
    ys = np.linspace(-thickness_m / 2, thickness_m / 2, ny + 1)
    zs = np.linspace(-width_m / 2, width_m / 2, nz + 1)
    nodes = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)

    def index(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"))
    tetrahedra = []
    for permutation in itertools.permutations(range(3)):  # Eq. (1)
        corner = [np.zeros_like(i), np.zeros_like(i), np.zeros_like(i)]
        path = [index(i, j, k)]
        for axis in permutation:
            corner[axis] = corner[axis] + 1
            path.append(index(i + corner[0], j + corner[1], k + corner[2]))
        tetrahedra.append(np.stack(path, axis=1))
    tetrahedra = np.concatenate(tetrahedra)
    mesh = TetMesh(nodes, tetrahedra, (nx, ny, nz))
    negative = mesh.volumes_m3() < 0.0  # Eq. (2)
    tetrahedra[negative, 1], tetrahedra[negative, 2] = tetrahedra[negative, 2].copy(), tetrahedra[negative, 1].copy()
    return TetMesh(nodes, tetrahedra, (nx, ny, nz))


def write_vtk(mesh: TetMesh, path: str | os.PathLike) -> Path:
    """The mesh as a legacy ASCII VTK unstructured grid of tetrahedra (cell type 10)."""
    lines = ["# vtk DataFile Version 3.0", "drake-hand segment", "ASCII", "DATASET UNSTRUCTURED_GRID",
             f"POINTS {mesh.num_nodes} double"]
    lines += [f"{x:.17g} {y:.17g} {z:.17g}" for x, y, z in mesh.nodes_m]
    lines.append(f"CELLS {mesh.num_elements} {5 * mesh.num_elements}")
    lines += [f"4 {a} {b} {c} {d}" for a, b, c, d in mesh.tetrahedra]
    lines.append(f"CELL_TYPES {mesh.num_elements}")
    lines += [str(VTK_TETRA)] * mesh.num_elements
    return write_text_atomic(path, "\n".join(lines) + "\n")
