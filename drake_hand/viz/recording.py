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
import json
import logging
import os
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.geometry import Meshcat, MeshcatCone, MeshcatParams, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix

from drake_hand.errors import InputError
from drake_hand.output import write_text_atomic
from drake_hand.physics.kinematics import chain_pose
from drake_hand.physics.model import DEFAULT_MODEL, load_finger
from drake_hand.physics.objects import Cylinder
from drake_hand.physics.simulation import build_scene
from drake_hand.viz.frames import Arrow, Frame

FORCE_SCALE_m_per_N = 0.02  # 1 N is drawn 20 mm long
ARROW_RADIUS_m = 0.0009
HEAD_LENGTH_m = 0.003
PRESS_COLOR = Rgba(0.85, 0.1, 0.1, 1.0)
PULL_COLOR = Rgba(0.1, 0.3, 0.9, 1.0)
FORCES_PATH = "/forces"
PIN_RADIUS_m = 0.003
PIN_COLOR = Rgba(0.55, 0.55, 0.6, 0.55)
CAMERA_FOV_deg = 75.0  # Meshcat's default perspective camera
LEGEND_OPEN_LINES = 3


def start_meshcat(*, quiet: bool = True) -> Meshcat:
    """A Meshcat server on localhost only, on an ephemeral port chosen by the OS.

    ``quiet``: Drake's "Meshcat listening for connections at URL" log line is dropped: a
    recording's server lives only while the file is written, so its URL is dead once the run
    ends (a live viewer, `drake_hand.explore`, prints its own)."""
    parameters = MeshcatParams()
    parameters.host = "localhost"
    parameters.port = 0
    if not quiet:
        return Meshcat(parameters)
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        return Meshcat(parameters)
    finally:
        logger.setLevel(level)


def record(frames: Sequence[Frame], cylinders: Sequence[Cylinder], *, title: str, legend: Sequence[str] = (),
           model: str = DEFAULT_MODEL, meshcat: Meshcat | None = None, pins: bool = False) -> str:
    """The standalone HTML of ``frames`` (see module docstring); ``pins``: a small sphere, the
    object, touches each contact (the tour's configurations have no one cylinder)."""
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

    animate_arrows(meshcat, animation, [(frame.time_s, frame.arrows) for frame in frames], pins=pins)
    visualizer.PublishRecording()
    frame_camera(meshcat, _scene_points(load_finger(model), frames, cylinders))
    return with_overlay(meshcat.StaticHtml(), title, legend, captions=_captions(frames))


def _scene_points(finger, frames: Sequence[Frame], cylinders: Sequence[Cylinder]) -> np.ndarray:
    """Points (x, y, 0) that bound the scene: the finger's joints and tip at every frame, the
    cylinders' outlines and the arrows' ends."""
    points = []
    for frame in frames:
        pose = chain_pose(finger, np.asarray(frame.q_rad, dtype=float))
        points += list(pose.joints) + [pose.point(finger.num_links, finger.link_lengths_m[-1], 0.0)]
        for arrow in frame.arrows:
            start = np.asarray(arrow.point_m[:2])
            points += [start, start + FORCE_SCALE_m_per_N * abs(arrow.force_N) * np.asarray(arrow.direction[:2])]
    for cylinder in cylinders:
        center = np.asarray(cylinder.center_m)
        points += [center - cylinder.radius_m, center + cylinder.radius_m]
    return np.hstack([np.asarray(points, dtype=float), np.zeros((len(points), 1))])


def frame_camera(meshcat: Meshcat, points_m: np.ndarray, view_from=(0.0, 0.0, 1.0), *, margin: float = 1.15) -> None:
    """Points Meshcat's camera at the centre of the points' bounding box, from ``view_from`` (a
    direction), far enough that the box's bounding sphere fills the view: distance = margin * r /
    tan(fov / 2), with Meshcat's default vertical field of view `CAMERA_FOV_deg`."""
    points = np.asarray(points_m, dtype=float).reshape(-1, 3)
    low, high = points.min(axis=0), points.max(axis=0)
    center, radius = 0.5 * (low + high), max(0.5 * float(np.linalg.norm(high - low)), 0.01)
    direction = np.asarray(view_from, dtype=float) / np.linalg.norm(view_from)
    distance = margin * radius / np.tan(np.radians(CAMERA_FOV_deg) / 2)
    meshcat.SetCameraPose(camera_in_world=center + distance * direction, target_in_world=center)


def _captions(frames: Sequence[Frame]) -> list[tuple[float, str]]:
    """(start time, caption) where the caption changes."""
    captions: list[tuple[float, str]] = []
    for frame in frames:
        if not captions or captions[-1][1] != frame.caption:
            captions.append((float(frame.time_s), frame.caption))
    return captions if any(text for _, text in captions) else []


def animate_arrows(meshcat: Meshcat, animation, frames: Sequence[tuple[float, Sequence[Arrow]]], *,
                   pins: bool = False) -> None:
    """Adds the force arrows of ``(time, arrows)`` frames to a visualizer's recording ``animation``
    (``pins``: with a sphere of radius `PIN_RADIUS_m` on the object's side of each contact)."""
    slots = max((len(arrows) for _, arrows in frames), default=0)
    for slot in range(slots):
        if pins:
            meshcat.SetObject(f"{FORCES_PATH}/{slot}/pin", Sphere(PIN_RADIUS_m), PIN_COLOR)
            meshcat.SetTransform(f"{FORCES_PATH}/{slot}/pin", RigidTransform([0.0, 0.0, PIN_RADIUS_m]))
        for kind, color in (("press", PRESS_COLOR), ("pull", PULL_COLOR)):
            meshcat.SetObject(f"{FORCES_PATH}/{slot}/{kind}/shaft", CylinderShape(ARROW_RADIUS_m, 1.0), color)
            meshcat.SetObject(f"{FORCES_PATH}/{slot}/{kind}/head",
                              MeshcatCone(HEAD_LENGTH_m, 2.5 * ARROW_RADIUS_m, 2.5 * ARROW_RADIUS_m), color)
    for time_s, arrows in frames:
        index = animation.frame(time_s)  # the frame the visualizer used for the links
        for slot in range(slots):
            _animate_arrow(animation, index, f"{FORCES_PATH}/{slot}", arrows[slot] if slot < len(arrows) else None)


def show_arrows(meshcat: Meshcat, arrows: Sequence[Arrow], *, path: str = FORCES_PATH,
                slots: int | None = None) -> None:
    """Draws ``arrows`` now (a live viewer; a recording animates them with `animate_arrows`): slot k
    shows arrow k, the other of ``slots`` slots are hidden. Same scale and colours as the recordings."""
    slots = max(len(arrows), slots or 0)
    for slot in range(slots):
        arrow = arrows[slot] if slot < len(arrows) else None
        shown = arrow is not None and arrow.force_N != 0.0
        meshcat.SetProperty(f"{path}/{slot}", "visible", bool(shown))
        if not shown:
            continue
        pressing = arrow.force_N > 0
        kind = "press" if pressing else "pull"
        for other in ("press", "pull"):
            meshcat.SetProperty(f"{path}/{slot}/{other}", "visible", other == kind)
        color = PRESS_COLOR if pressing else PULL_COLOR
        direction = np.array([*arrow.direction, 0.0][:3]) * (1.0 if pressing else -1.0)
        length = max(abs(arrow.force_N) * FORCE_SCALE_m_per_N, 1e-6)
        head = min(HEAD_LENGTH_m, 0.5 * length)
        meshcat.SetObject(f"{path}/{slot}/{kind}/shaft", CylinderShape(ARROW_RADIUS_m, length - head), color)
        meshcat.SetObject(f"{path}/{slot}/{kind}/head", MeshcatCone(head, 2.5 * ARROW_RADIUS_m, 2.5 * ARROW_RADIUS_m),
                          color)
        meshcat.SetTransform(f"{path}/{slot}", RigidTransform(RotationMatrix.MakeFromOneVector(direction, 2),
                                                             [*arrow.point_m, 0.0][:3]))
        meshcat.SetTransform(f"{path}/{slot}/{kind}/shaft", RigidTransform([0.0, 0.0, 0.5 * (length - head)]))
        meshcat.SetTransform(f"{path}/{slot}/{kind}/head",
                             RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, length]))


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


def with_overlay(page: str, title: str, legend: Sequence[str], captions: Sequence[tuple[float, str]] = ()) -> str:
    """The page with its title and legend in a folding box at the bottom left (the scene stays in
    view; Meshcat's controls are at the top right) and, with ``captions`` ((start time, text) in s),
    a line at the top centre that follows the animation's time (what the scene shows now). A legend
    of more than `LEGEND_OPEN_LINES` lines starts folded (its title shows; a click opens it)."""
    items = "".join(f"<li>{html.escape(line)}</li>" for line in legend)
    overlay = (
        f'<details id="drake-hand-legend"{" open" if len(legend) <= LEGEND_OPEN_LINES else ""} '
        'style="position:absolute;bottom:8px;left:8px;z-index:10;'
        "max-width:min(34em,45vw);max-height:40vh;overflow:auto;background:rgba(255,255,255,0.85);"
        'padding:4px 10px;font:12px system-ui,sans-serif;border-radius:4px">'
        f"<summary style='cursor:pointer'><b>{html.escape(title)}</b></summary>"
        f"<ul style='margin:4px 0;padding-left:18px'>{items}</ul>"
        f"Arrows: contact force the finger presses on the object, {1e3 * FORCE_SCALE_m_per_N:g} mm per N "
        "(red: pressing; blue: negative, the contact would separate). Open the Animation panel to replay."
        "</details>"
    )
    if captions:
        overlay += (
            '<div id="drake-hand-caption" style="position:absolute;top:10px;left:50%;transform:translateX(-50%);'
            "z-index:10;background:rgba(20,20,20,0.75);color:#fff;padding:4px 14px;border-radius:4px;"
            'font:600 15px system-ui,sans-serif"></div>'
            "<script>(function(){var captions=" + json.dumps([[t, c] for t, c in captions]) + ";"
            "function show(){var a=window.viewer&&viewer.animator;var t=0;"
            "if(a&&a.actions.length){t=a.actions.reduce(function(m,x){return Math.max(m,x.time)},0)}"
            "var text='';for(var i=0;i<captions.length;i++){if(captions[i][0]<=t+1e-6){text=captions[i][1]}}"
            "document.getElementById('drake-hand-caption').textContent=text}"
            "setInterval(show,100)})();</script>"
        )
    position = page.find("<body>")
    if position < 0:
        return page + overlay
    position += len("<body>")
    return page[:position] + overlay + page[position:]


def write_recording(path: str | os.PathLike, page: str) -> str:
    write_text_atomic(path, page)
    return str(path)
