"""Meshcat recordings: standalone HTML files that animate the finger and its contact forces.

A recording is a list of frames (time, joint angles, force arrows). The finger
and the cylinders are Drake geometry in a `build_scene` diagram drawn by a
`MeshcatVisualizer`, which records the link poses frame by frame. Force arrows
are Meshcat objects of our own (a shaft and a cone head per arrow slot); since
plain `SetObject` calls are not part of a recording, their pose, length (the
shaft's ``scale``) and visibility are written as animation tracks at each
frame. An arrow starts at the contact point on the finger's surface and points
the way the finger pushes the object; its length is the force times
``FORCE_SCALE_m_per_N`` (red: pressing; blue, reversed: a negative force, the
contact would separate).

`Meshcat.StaticHtml()` then gives one self-contained file; a title and legend
are overlaid on it. The Meshcat server binds to localhost only, on an
ephemeral port the OS picks, so runs at the same time never collide.

Nothing here solves: the frames (`drake_hand.viz.frames`) come from the
results of the solvers, built by `drake_hand.studies.frames` (the closing, the
tour of the 8 three-contact sets, one configuration) or by the caller.
"""

from __future__ import annotations

import html
import os
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.geometry import Meshcat, MeshcatCone, MeshcatParams, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from drake_hand.errors import InputError
from drake_hand.output import write_text_atomic
from drake_hand.physics.model import DEFAULT_MODEL
from drake_hand.physics.objects import Cylinder
from drake_hand.physics.simulation import build_scene
from drake_hand.viz.frames import Arrow, Frame

FORCE_SCALE_m_per_N = 0.02  # 1 N is drawn 20 mm long
ARROW_RADIUS_m = 0.0009
HEAD_LENGTH_m = 0.003
PRESS_COLOR = Rgba(0.85, 0.1, 0.1, 1.0)
PULL_COLOR = Rgba(0.1, 0.3, 0.9, 1.0)
FORCES_PATH = "/forces"


def start_meshcat() -> Meshcat:
    """A Meshcat server on localhost only, on an ephemeral port chosen by the OS."""
    parameters = MeshcatParams()
    parameters.host = "localhost"
    parameters.port = 0
    return Meshcat(parameters)


def record(frames: Sequence[Frame], cylinders: Sequence[Cylinder], *, title: str, legend: Sequence[str] = (),
           model: str = DEFAULT_MODEL, meshcat: Meshcat | None = None) -> str:
    """The standalone HTML of ``frames`` (see module docstring)."""
    if not frames:
        raise InputError("a recording needs at least one frame")
    times = [frame.time_s for frame in frames]
    if any(b <= a for a, b in zip(times, times[1:])) or times[0] < 0:
        raise InputError("frame times must start at >= 0 s and increase")
    meshcat = meshcat or start_meshcat()
    scene = build_scene(cylinders, 0.0, model=model, meshcat=meshcat)
    visualizer = scene.visualizer
    context = scene.diagram.CreateDefaultContext()
    plant_context = scene.plant.GetMyContextFromRoot(context)
    positions = np.zeros(scene.plant.num_positions())

    visualizer.StartRecording(set_transforms_while_recording=False)
    for frame in frames:
        context.SetTime(frame.time_s)
        positions[scene.q_index] = frame.q_rad
        scene.plant.SetPositions(plant_context, positions)
        scene.diagram.ForcedPublish(context)
    visualizer.StopRecording()
    animation = visualizer.get_mutable_recording()

    animate_arrows(meshcat, animation, [(frame.time_s, frame.arrows) for frame in frames])
    visualizer.PublishRecording()
    meshcat.SetCameraPose(camera_in_world=[0.04, 0.035, 0.16], target_in_world=[0.04, 0.035, 0.0])
    return with_overlay(meshcat.StaticHtml(), title, legend)


def animate_arrows(meshcat: Meshcat, animation, frames: Sequence[tuple[float, Sequence[Arrow]]]) -> None:
    """Adds the force arrows of ``(time, arrows)`` frames to a visualizer's recording ``animation``."""
    slots = max((len(arrows) for _, arrows in frames), default=0)
    for slot in range(slots):
        for kind, color in (("press", PRESS_COLOR), ("pull", PULL_COLOR)):
            meshcat.SetObject(f"{FORCES_PATH}/{slot}/{kind}/shaft", CylinderShape(ARROW_RADIUS_m, 1.0), color)
            meshcat.SetObject(f"{FORCES_PATH}/{slot}/{kind}/head",
                              MeshcatCone(HEAD_LENGTH_m, 2.5 * ARROW_RADIUS_m, 2.5 * ARROW_RADIUS_m), color)
    for time_s, arrows in frames:
        index = animation.frame(time_s)  # the frame the visualizer used for the links
        for slot in range(slots):
            _animate_arrow(animation, index, f"{FORCES_PATH}/{slot}", arrows[slot] if slot < len(arrows) else None)


def _animate_arrow(animation, index: int, path: str, arrow: Arrow | None) -> None:
    shown = arrow is not None and arrow.force_N != 0.0
    pressing = shown and arrow.force_N > 0
    animation.SetProperty(index, path, "visible", bool(shown))
    animation.SetProperty(index, f"{path}/press", "visible", bool(pressing))
    animation.SetProperty(index, f"{path}/pull", "visible", bool(shown and not pressing))
    if arrow is None:
        arrow = Arrow((0.0, 0.0), (0.0, 1.0), 0.0)
    direction = np.array([*arrow.direction, 0.0][:3]) * (1.0 if arrow.force_N >= 0 else -1.0)
    length = max(abs(arrow.force_N) * FORCE_SCALE_m_per_N, 1e-6)
    # The whole arrow, shaft plus head, is `length` long; a short arrow gets a shrunken head.
    head = min(HEAD_LENGTH_m, 0.5 * length)
    shaft = length - head
    X_WA = RigidTransform(RotationMatrix.MakeFromOneVector(direction, 2), [*arrow.point_m, 0.0][:3])
    animation.SetTransform(index, path, X_WA)
    for kind in ("press", "pull"):
        animation.SetTransform(index, f"{path}/{kind}/shaft", RigidTransform([0.0, 0.0, 0.5 * shaft]))
        animation.SetProperty(index, f"{path}/{kind}/shaft", "scale", [1.0, 1.0, shaft])
        # The cone's apex sits at its origin and it opens along +z: turn it over, apex at the tip.
        animation.SetTransform(index, f"{path}/{kind}/head",
                               RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, length]))
        animation.SetProperty(index, f"{path}/{kind}/head", "scale", [1.0, 1.0, head / HEAD_LENGTH_m])


def with_overlay(page: str, title: str, legend: Sequence[str]) -> str:
    items = "".join(f"<li>{html.escape(line)}</li>" for line in legend)
    overlay = (
        '<div id="drake-hand-legend" style="position:absolute;top:8px;left:8px;z-index:10;max-width:40em;'
        'background:rgba(255,255,255,0.85);padding:6px 10px;font:13px system-ui,sans-serif;border-radius:4px">'
        f"<b>{html.escape(title)}</b><ul style='margin:4px 0;padding-left:18px'>{items}</ul>"
        f"Arrows: contact force the finger presses on the object, {1e3 * FORCE_SCALE_m_per_N:g} mm per N "
        "(red: pressing; blue: negative, the contact would separate). Open the Animation panel to replay."
        "</div>"
    )
    position = page.find("<body>")
    if position < 0:
        return page + overlay
    position += len("<body>")
    return page[:position] + overlay + page[position:]


def write_recording(path: str | os.PathLike, page: str) -> str:
    write_text_atomic(path, page)
    return str(path)
