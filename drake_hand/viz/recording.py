"""Meshcat recordings of the finger: standalone HTML files that animate it and its contact forces.

A recording is a list of `Frame`s (time, joint angles, force arrows, caption) of the finger
and the objects it touches (the planar `Cylinder`, or any `drake_hand.physics.geometry.shapes.GraspObject`
in the finger base frame: sphere, box, capsule, convex mesh), seen from +z of the finger
base. It is drawn by the project's one Meshcat path, `drake_hand.viz.meshcat_scene` (the
scene, the arrows, the camera, the overlay and the atomic write; its docstring says how);
the names it exports are re-exported here for the callers of this module.

Nothing here solves: the frames (`drake_hand.viz.frames`) come from the results of the
solvers, built by `drake_hand.studies.frames` (the closing, the tour of the 8 three-contact
sets, one configuration) or by the caller.
"""

from __future__ import annotations

from collections.abc import Sequence

from pydrake.geometry import Meshcat

from drake_hand.physics.model.finger import DEFAULT_MODEL
from drake_hand.viz.frames import Frame
from drake_hand.viz.meshcat_scene import (  # noqa: F401  (the recording API, re-exported)
    FORCES_PATH,
    LEGEND_OPEN_LINES,
    PIN_COLOR,
    PRESS_COLOR,
    PULL_COLOR,
    ARROW_RADIUS_m,
    CAMERA_FOV_deg,
    FORCE_SCALE_m_per_N,
    HEAD_LENGTH_m,
    PIN_RADIUS_m,
    SceneFrame,
    animate_arrows,
    frame_camera,
    record_scene,
    show_arrows,
    start_meshcat,
    with_overlay,
    write_recording,
)

FINGER_NOTE = (f"Arrows: contact force the finger presses on the object, {1e3 * FORCE_SCALE_m_per_N:g} mm per N "
               "(red: pressing; blue: negative, the contact would separate). Open the Animation panel to replay.")


def record(frames: Sequence[Frame], cylinders: Sequence = (), *, title: str, legend: Sequence[str] = (),
           model: str = DEFAULT_MODEL, meshcat: Meshcat | None = None, pins: bool = False) -> str:
    """The standalone HTML of ``frames`` of the finger with ``cylinders`` (any objects: `Cylinder`s or
    `shapes.GraspObject`s, finger base frame); ``pins``: a small sphere, the object, touches each
    contact (the tour's configurations have no one object)."""
    scene_frames = [SceneFrame(frame.time_s, {"finger": frame.q_rad}, (), frame.arrows, frame.caption)
                    for frame in frames]
    return record_scene("finger", model, cylinders, scene_frames, title=title, legend=legend, pins=pins,
                        meshcat=meshcat, note=FINGER_NOTE)
