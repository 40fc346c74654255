"""A Meshcat recording (standalone HTML) of the FEM finger closing on its cylinder.

Meshcat animations move objects (transforms) and switch properties, but do not change a
mesh's vertices. So the deformed segments are drawn as one triangle mesh per frame (the
boundary triangles of the tetrahedral mesh at the frame's node positions), each visible only
during its own frame; the rigid hinge parts and the distal link are boxes whose poses are
animated; the cylinder is static. Frames are snapshots (`drake_hand.fem.finger.FemFinger.snapshot`)
taken while the tendon ramps, at most ``MAX_FRAMES`` of them, evenly spaced.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Box, Meshcat, MeshcatAnimation, Rgba

from drake_hand.fem.mesh import TetMesh
from drake_hand.physics.geometry import shapes
from drake_hand.viz.meshcat_scene import check_frame_times, draw_shape, start_meshcat, with_overlay

MAX_FRAMES = 120
FRAMES_PER_SECOND = 8
SEGMENT_COLOR = Rgba(0.85, 0.55, 0.3, 1.0)
PART_COLOR = Rgba(0.35, 0.35, 0.4, 1.0)
CYLINDER_COLOR = (0.5, 0.7, 0.9, 0.6)
FEM_NOTE = ("Orange: the FEM segments (deformed surface); grey: rigid hinge parts and the distal link. "
            "Open the Animation panel to replay.")


def boundary_triangles(mesh: TetMesh) -> np.ndarray:
    """The triangles that belong to one tetrahedron only (the surface), 3 x M."""
    count: dict[tuple, list] = {}
    for tet in mesh.tetrahedra:
        for drop in range(4):
            face = tuple(int(v) for v in np.delete(tet, drop))
            count.setdefault(tuple(sorted(face)), []).append(face)
    return np.array([faces[0] for faces in count.values() if len(faces) == 1], dtype=np.int32).T


def record_fem_closing(snapshots: Sequence[dict], meshes: dict[str, TetMesh], boxes: dict, cylinder, *,
                       title: str, legend: Sequence[str] = (), meshcat: Meshcat | None = None) -> str:
    """The standalone HTML page of ``snapshots`` (see the module docstring)."""
    check_frame_times(range(len(snapshots)))
    if len(snapshots) > MAX_FRAMES:
        keep = np.unique(np.linspace(0, len(snapshots) - 1, MAX_FRAMES).round().astype(int))
        snapshots = [snapshots[i] for i in keep]
    meshcat = meshcat or start_meshcat()
    meshcat.Delete()
    meshcat.SetProperty("/Background", "visible", False)
    # As long as the finger is wide, so that the perspective view does not show the finger inside it.
    width_m = max(size[2] for _, size in boxes.values())
    draw_shape(meshcat, "/fem/cylinder", shapes.from_planar_cylinder(cylinder, length_m=width_m), CYLINDER_COLOR)
    for name, (X_BG, size) in boxes.items():
        meshcat.SetObject(f"/fem/parts/{name}/box", Box(*size), PART_COLOR)
        meshcat.SetTransform(f"/fem/parts/{name}/box", X_BG)
    triangles = {name: boundary_triangles(mesh) for name, mesh in meshes.items()}
    animation = MeshcatAnimation(FRAMES_PER_SECOND)
    for frame, snapshot in enumerate(snapshots):
        for name, nodes in snapshot["nodes_m"].items():
            path = f"/fem/segments/{name}/frame_{frame}"
            meshcat.SetTriangleMesh(path, np.asfortranarray(nodes), np.asfortranarray(triangles[name]), SEGMENT_COLOR)
            meshcat.SetProperty(path, "visible", frame == 0)
            if frame > 0:
                animation.SetProperty(frame - 1, path, "visible", False)
            animation.SetProperty(frame, path, "visible", True)
            if frame + 1 < len(snapshots):
                animation.SetProperty(frame + 1, path, "visible", False)
        for name, X_FB in snapshot["parts"].items():
            animation.SetTransform(frame, f"/fem/parts/{name}", X_FB)
            if frame == 0:
                meshcat.SetTransform(f"/fem/parts/{name}", X_FB)
    meshcat.SetAnimation(animation)
    meshcat.SetCameraPose(camera_in_world=[0.04, 0.035, 0.16], target_in_world=[0.04, 0.035, 0.0])
    return with_overlay(meshcat.StaticHtml(), title, legend, note=FEM_NOTE)
