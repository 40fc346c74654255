"""The one Meshcat path of drake-hand: a model and its objects replayed from results, as a standalone HTML file.

A recording is a model (the finger, or the hand: any SDF the project loads), the objects it
touches (`drake_hand.physics.geometry.shapes.GraspObject`: cylinder, sphere, box, capsule or convex
mesh, each drawn as its Drake shape at its pose) and a list of `SceneFrame`s (time, each
digit's joint angles, each object's pose, force arrows, a caption). The model and the
objects are Drake geometry in a continuous `MultibodyPlant` of their own (nothing is
simulated: a frame only sets positions), drawn by a `MeshcatVisualizer` that records the
link and object poses frame by frame. Joints that a frame does not set (a thumb's abduction
servo) sit at their spring's rest angle, as in the simulation's relaxed model.

Force arrows are Meshcat objects of our own (a shaft and a cone head per arrow slot); plain
``SetObject`` calls are not part of a recording, so their pose, length (the shaft's
``scale``) and visibility are written as animation tracks at each frame. An arrow starts at
the contact point on the model's surface and points the way the model pushes the object; its
length is the force times `FORCE_SCALE_m_per_N` (red: pressing; blue, reversed: a negative
force, the contact would separate).

The camera looks at the centre of the box that bounds every geometry at every frame (each
link geometry's bounding sphere, the objects' surface points of `drake_hand.viz.outlines`, the
arrows' ends), from ``view_from``, far enough that the box's bounding sphere fills Meshcat's
field of view:

    distance = margin r / tan(fov / 2)                                                  (1)

`Meshcat.StaticHtml()` then gives one self-contained page; a title, a legend and a caption
line that follows the animation's time are overlaid on it (`with_overlay`), and
`write_recording` writes it atomically. The Meshcat server binds to localhost only, on an
ephemeral port the OS picks, so runs at the same time never collide.

Nothing here solves: the frames come from results (the solvers' histories, the simulation's
samples), built by `drake_hand.studies.frames` or by the caller.
"""

from __future__ import annotations

import dataclasses
import html
import json
import logging
import os
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.geometry import (
    Meshcat,
    MeshcatCone,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import ForceElementIndex, RevoluteSpring, SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import InputError
from drake_hand.output import write_text_atomic
from drake_hand.physics.geometry import shapes
from drake_hand.physics.simulation.sap import shape_radius_m
from drake_hand.viz.frames import Arrow
from drake_hand.viz.outlines import grasp_object, surface_points_O

FORCE_SCALE_m_per_N = 0.02  # 1 N is drawn 20 mm long
ARROW_RADIUS_m = 0.0009
HEAD_LENGTH_m = 0.003
PRESS_COLOR = Rgba(0.85, 0.1, 0.1, 1.0)
PULL_COLOR = Rgba(0.1, 0.3, 0.9, 1.0)
FORCES_PATH = "/forces"
PIN_RADIUS_m = 0.003
PIN_COLOR = Rgba(0.55, 0.55, 0.6, 0.55)
OBJECT_COLOR = np.array([0.9, 0.75, 0.3, 0.6])  # RGBA, see-through: the contacts behind stay visible
CAMERA_FOV_deg = 75.0  # Meshcat's default perspective camera
LEGEND_OPEN_LINES = 3
ARROW_NOTE = (f"Arrows: contact force the model presses on the object, {1e3 * FORCE_SCALE_m_per_N:g} mm per N "
              "(red: pressing; blue: negative, the contact would separate). Open the Animation panel to replay.")
MODEL_KINDS = ("finger", "hand")


@dataclasses.dataclass(frozen=True)
class SceneFrame:
    """One instant of a recording.

    Args:
        time_s: its time (s); frames' times start at >= 0 and increase.
        joints_rad: per digit name (``finger`` for the finger) its tendon joints' angles, article order.
        object_poses: per object its pose X_WO now; () keeps every object where it was placed.
        arrows: the force arrows (`Arrow`: point and direction (x, y) in the finger plane or (x, y, z)).
        caption: shown at the top while the frame is displayed ("" none).
    """

    time_s: float
    joints_rad: dict
    object_poses: tuple = ()
    arrows: tuple[Arrow, ...] = ()
    caption: str = ""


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


def check_frame_times(times: Sequence[float]) -> None:
    """Refuses an empty recording and times that do not start at >= 0 s and increase."""
    if not len(times):
        raise InputError("a recording needs at least one frame")
    if any(b <= a for a, b in zip(times, times[1:])) or times[0] < 0:
        raise InputError("frame times must start at >= 0 s and increase")


def _add_model(plant, kind: str, model: str) -> list[tuple[str, object, object]]:
    """Adds ``model`` (the finger's or the hand's SDF) to ``plant``: (digit name, instance, `Finger`) per digit."""
    if kind == "finger":
        from drake_hand.physics.model.finger import add_finger, load_finger

        instances = add_finger(plant, model)
        return [("finger", instances[0], load_finger(model))]
    if kind == "hand":
        from drake_hand.physics.model.hand import add_hand, load_hand

        add_hand(plant, model)
        return [(digit.name, plant.GetModelInstanceByName(digit.instance), digit.finger)
                for digit in load_hand(model).digits]
    raise InputError(f"a recording's model kind is one of {MODEL_KINDS}, got {kind!r}")


def draw_shape(meshcat: Meshcat, path: str, obj: shapes.GraspObject, color=OBJECT_COLOR) -> None:
    """An object drawn now at ``path`` (its Drake shape at its pose), outside a plant (the FEM recording)."""
    meshcat.SetObject(path, obj.shape.drake_shape(), Rgba(*[float(c) for c in color]))
    meshcat.SetTransform(path, obj.X_WO)


def record_scene(kind: str, model: str, objects: Sequence, frames: Sequence[SceneFrame], *, title: str,
                 legend: Sequence[str] = (), view_from=(0.0, 0.0, 1.0), pins: bool = False,
                 meshcat: Meshcat | None = None, note: str = ARROW_NOTE) -> str:
    """The standalone HTML page of ``frames`` of ``model`` (``kind`` finger or hand) with ``objects``.

    ``objects``: `shapes.GraspObject`s (or the finger's `Cylinder`, the hand's `GraspCylinder`) in the
    model's world frame (the finger base frame, the palm frame). ``pins``: a small sphere on the object's
    side of each arrow (a configuration without one object). See the module docstring.
    """
    check_frame_times([frame.time_s for frame in frames])
    objects = [grasp_object(item) for item in objects]
    meshcat = meshcat or start_meshcat()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    digits = _add_model(plant, kind, model)
    bodies = []
    for index, obj in enumerate(objects):
        name = f"{obj.kind}_{index}"
        # Any valid inertia: nothing moves by dynamics, the frames set the poses.
        body = plant.AddRigidBody(name, plant.AddModelInstance(f"object_{index}"),
                                  SpatialInertia.SolidSphereWithMass(1.0, 0.01))
        plant.RegisterVisualGeometry(body, RigidTransform(), obj.shape.drake_shape(), name, OBJECT_COLOR)
        bodies.append(body)
    plant.Finalize()
    parameters = MeshcatVisualizerParams()
    parameters.role = Role.kIllustration
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, parameters)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    _relax(plant, plant_context)
    joints = {name: [plant.GetJointByName(joint, instance) for joint in finger.joint_names]
              for name, instance, finger in digits}
    inspector = scene_graph.model_inspector()
    geometries = [(plant.get_body(index), inspector.GetPoseInFrame(g), shape_radius_m(inspector.GetShape(g)))
                  for name, instance, _ in digits for index in plant.GetBodyIndices(instance)
                  for g in plant.GetVisualGeometriesForBody(plant.get_body(index))]
    geometries += [(plant.world_body(), inspector.GetPoseInFrame(g), shape_radius_m(inspector.GetShape(g)))
                   for g in plant.GetVisualGeometriesForBody(plant.world_body())]

    points = []  # what the camera frames, (1)
    surfaces = [surface_points_O(obj.shape) for obj in objects]
    visualizer.StartRecording(set_transforms_while_recording=False)
    for frame in frames:
        context.SetTime(frame.time_s)
        for name, angles in frame.joints_rad.items():
            if name not in joints:
                raise InputError(f"a frame names digit {name!r}; the model has {list(joints)}")
            angles = np.asarray(angles, dtype=float)
            if angles.shape != (len(joints[name]),) or not np.all(np.isfinite(angles)):
                raise InputError(f"digit {name} needs {len(joints[name])} finite joint angles, got {angles!r}")
            for joint, angle in zip(joints[name], angles):
                joint.set_angle(plant_context, float(angle))
        poses = frame.object_poses or tuple(obj.X_WO for obj in objects)
        if len(poses) != len(objects):
            raise InputError(f"a frame gives {len(poses)} object poses for {len(objects)} objects")
        for body, surface, X_WO in zip(bodies, surfaces, poses):
            plant.SetFreeBodyPose(plant_context, body, X_WO)
            points += list(surface @ X_WO.rotation().matrix().T + X_WO.translation())
        diagram.ForcedPublish(context)
        for body, X_BG, radius in geometries:
            center = (body.EvalPoseInWorld(plant_context) @ X_BG).translation()
            points += [center + sign * radius * axis for axis in np.eye(3) for sign in (-1.0, 1.0)]
        for arrow in frame.arrows:
            start = np.array([*arrow.point_m, 0.0][:3])
            points += [start, start + FORCE_SCALE_m_per_N * abs(arrow.force_N) * np.array([*arrow.direction, 0.0][:3])]
    visualizer.StopRecording()
    animate_arrows(meshcat, visualizer.get_mutable_recording(), [(frame.time_s, frame.arrows) for frame in frames],
                   pins=pins)
    visualizer.PublishRecording()
    frame_camera(meshcat, np.asarray(points), view_from)
    return with_overlay(meshcat.StaticHtml(), title, legend, captions=captions(frames), note=note)


def _relax(plant, plant_context) -> None:
    """Every sprung joint at its spring's rest angle, within its limits (the simulation's relaxed model)."""
    for index in range(plant.num_force_elements()):
        spring = plant.get_force_element(ForceElementIndex(index))
        if isinstance(spring, RevoluteSpring):
            joint = spring.joint()
            joint.set_angle(plant_context, float(np.clip(spring.default_nominal_angle(),
                                                         joint.position_lower_limits()[0],
                                                         joint.position_upper_limits()[0])))


def frame_camera(meshcat: Meshcat, points_m: np.ndarray, view_from=(0.0, 0.0, 1.0), *, margin: float = 1.15) -> None:
    """Points Meshcat's camera at the centre of the points' bounding box, from ``view_from`` (a
    direction), at the distance (1) with Meshcat's default vertical field of view `CAMERA_FOV_deg`."""
    points = np.asarray(points_m, dtype=float).reshape(-1, 3)
    low, high = points.min(axis=0), points.max(axis=0)
    center, radius = 0.5 * (low + high), max(0.5 * float(np.linalg.norm(high - low)), 0.01)
    direction = np.asarray(view_from, dtype=float) / np.linalg.norm(view_from)
    distance = margin * radius / np.tan(np.radians(CAMERA_FOV_deg) / 2)  # (1)
    meshcat.SetCameraPose(camera_in_world=center + distance * direction, target_in_world=center)


def captions(frames) -> list[tuple[float, str]]:
    """(start time, caption) where the frames' caption changes; [] when no frame has one."""
    found: list[tuple[float, str]] = []
    for frame in frames:
        if not found or found[-1][1] != frame.caption:
            found.append((float(frame.time_s), frame.caption))
    return found if any(text for _, text in found) else []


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


def _arrow_geometry(arrow: Arrow) -> tuple[RigidTransform, float, float, bool]:
    """X_WA (z along the drawn direction, at the contact point), total length, head length, pressing."""
    pressing = arrow.force_N >= 0
    direction = np.array([*arrow.direction, 0.0][:3]) * (1.0 if pressing else -1.0)
    length = max(abs(arrow.force_N) * FORCE_SCALE_m_per_N, 1e-6)
    # The whole arrow, shaft plus head, is `length` long; a short arrow gets a shrunken head.
    head = min(HEAD_LENGTH_m, 0.5 * length)
    return (RigidTransform(RotationMatrix.MakeFromOneVector(direction, 2), [*arrow.point_m, 0.0][:3]), length, head,
            pressing)


# The cone's apex sits at its origin and it opens along +z: turned over, its apex is the arrow's tip.
def _head_pose(length: float) -> RigidTransform:
    return RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, length])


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
        X_WA, length, head, pressing = _arrow_geometry(arrow)
        kind = "press" if pressing else "pull"
        for other in ("press", "pull"):
            meshcat.SetProperty(f"{path}/{slot}/{other}", "visible", other == kind)
        color = PRESS_COLOR if pressing else PULL_COLOR
        meshcat.SetObject(f"{path}/{slot}/{kind}/shaft", CylinderShape(ARROW_RADIUS_m, length - head), color)
        meshcat.SetObject(f"{path}/{slot}/{kind}/head", MeshcatCone(head, 2.5 * ARROW_RADIUS_m, 2.5 * ARROW_RADIUS_m),
                          color)
        meshcat.SetTransform(f"{path}/{slot}", X_WA)
        meshcat.SetTransform(f"{path}/{slot}/{kind}/shaft", RigidTransform([0.0, 0.0, 0.5 * (length - head)]))
        meshcat.SetTransform(f"{path}/{slot}/{kind}/head", _head_pose(length))


def _animate_arrow(animation, index: int, path: str, arrow: Arrow | None) -> None:
    shown = arrow is not None and arrow.force_N != 0.0
    pressing = shown and arrow.force_N > 0
    animation.SetProperty(index, path, "visible", bool(shown))
    animation.SetProperty(index, f"{path}/press", "visible", bool(pressing))
    animation.SetProperty(index, f"{path}/pull", "visible", bool(shown and not pressing))
    X_WA, length, head, _ = _arrow_geometry(arrow if arrow is not None else Arrow((0.0, 0.0), (0.0, 1.0), 0.0))
    animation.SetTransform(index, path, X_WA)
    for kind in ("press", "pull"):
        animation.SetTransform(index, f"{path}/{kind}/shaft", RigidTransform([0.0, 0.0, 0.5 * (length - head)]))
        animation.SetProperty(index, f"{path}/{kind}/shaft", "scale", [1.0, 1.0, length - head])
        animation.SetTransform(index, f"{path}/{kind}/head", _head_pose(length))
        animation.SetProperty(index, f"{path}/{kind}/head", "scale", [1.0, 1.0, head / HEAD_LENGTH_m])


def with_overlay(page: str, title: str, legend: Sequence[str], captions: Sequence[tuple[float, str]] = (), *,
                 note: str = ARROW_NOTE) -> str:
    """The page with its title, legend and ``note`` in a folding box at the bottom left (the scene stays
    in view; Meshcat's controls are at the top right) and, with ``captions`` ((start time, text) in s),
    a line at the top centre that follows the animation's time (what the scene shows now). A legend
    of more than `LEGEND_OPEN_LINES` lines starts folded (its title shows; a click opens it)."""
    items = "".join(f"<li>{html.escape(line)}</li>" for line in legend)
    overlay = (
        f'<details id="drake-hand-legend"{" open" if len(legend) <= LEGEND_OPEN_LINES else ""} '
        'style="position:absolute;bottom:8px;left:8px;z-index:10;'
        "max-width:min(34em,45vw);max-height:40vh;overflow:auto;background:rgba(255,255,255,0.85);"
        'padding:4px 10px;font:12px system-ui,sans-serif;border-radius:4px">'
        f"<summary style='cursor:pointer'><b>{html.escape(title)}</b></summary>"
        f"<ul style='margin:4px 0;padding-left:18px'>{items}</ul>{html.escape(note)}</details>"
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
    """Writes the page atomically (no half-written file); returns the path."""
    write_text_atomic(path, page)
    return str(path)
