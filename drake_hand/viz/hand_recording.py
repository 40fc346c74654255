"""Meshcat recording of the hand grasping its object: a standalone HTML file.

The frames (time, each digit's joint angles, the object's pose, force arrows) come from a
grasp's history (the quasi-static steps or the simulation's samples). They are drawn by the
project's one Meshcat path, `drake_hand.viz.meshcat_scene` (the hand and the object as Drake
geometry, the arrows at the recordings' scale and colours, the camera, the overlay); vectors
are in the palm frame, which is the world frame of the recording. The object is the hand's
`GraspCylinder` or any `drake_hand.physics.geometry.shapes.GraspObject` (sphere, box, capsule, convex
mesh), drawn as its shape.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_hand.physics.geometry.contact import HandContact
from drake_hand.physics.model.hand import HAND_MODEL
from drake_hand.viz.frames import Arrow
from drake_hand.viz.meshcat_scene import OBJECT_COLOR, FORCE_SCALE_m_per_N, SceneFrame, grasp_object, record_scene  # noqa: F401

HAND_NOTE = (f"Arrows: contact force the hand presses on the object, {1e3 * FORCE_SCALE_m_per_N:g} mm per N. "
             "Open the Animation panel to replay.")
# From the side of the thumb and above the palm: the digits wrap the object in view.
HAND_VIEW = (0.2, -1.0, 0.5)


@dataclasses.dataclass(frozen=True)
class HandFrame:
    """One frame: time (s), joint angles by digit, the object's centre (m) and force arrows; the
    object's rotation from its placed pose (R_now = object_rotation @ R_placed; None: as placed)."""

    time_s: float
    q_by_digit: dict
    object_center_m: tuple[float, float, float]
    arrows: tuple[Arrow, ...]
    object_rotation: np.ndarray | None = None


def contact_arrows(contacts: Sequence[HandContact]) -> tuple[Arrow, ...]:
    """One arrow per contact: the normal force the hand presses on the object, along n."""
    return tuple(Arrow(tuple(c.point_m), tuple(c.normal), c.normal_force_N, f"{c.digit} {c.link}")
                 for c in contacts)


def record_hand(frames: Sequence[HandFrame], cylinder, *, title: str, legend: Sequence[str] = (),
                model: str = HAND_MODEL, meshcat=None, caption: str = "") -> str:
    """The standalone HTML of ``frames``; ``cylinder`` is the object as placed (a `GraspCylinder` or a
    `shapes.GraspObject`, palm frame); ``caption`` is shown at the top of every frame."""
    obj = grasp_object(cylinder)
    placed = obj.X_WO.rotation()
    scene_frames = []
    for frame in frames:
        rotation = placed if frame.object_rotation is None else \
            RotationMatrix(np.asarray(frame.object_rotation, dtype=float)) @ placed
        X_WO = RigidTransform(rotation, np.asarray(frame.object_center_m, dtype=float))
        scene_frames.append(SceneFrame(frame.time_s, dict(frame.q_by_digit), (X_WO,), tuple(frame.arrows), caption))
    return record_scene("hand", model, [obj], scene_frames, title=title, legend=legend, view_from=HAND_VIEW,
                        meshcat=meshcat, note=HAND_NOTE)
