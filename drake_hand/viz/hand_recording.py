"""Meshcat recording of the hand grasping its cylinder: a standalone HTML file.

The frames (time, each digit's joint angles, the cylinder's pose, force arrows) come from
a grasp's history (the quasi-static steps or the simulation's samples). The hand and the
cylinder are Drake geometry in a diagram of their own (a continuous plant: nothing is
simulated here, the frames only set positions), drawn by a `MeshcatVisualizer` that
records the link poses frame by frame; the force arrows are animated as in
`drake_hand.viz.recording` (same scale and colours). Vectors are in the palm frame,
which is the world frame of the recording.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import InputError
from drake_hand.physics.contact import HandContact
from drake_hand.physics.hand_model import HAND_MODEL, digit_polylines, load_hand_plant, set_digit_positions
from drake_hand.physics.objects import GraspCylinder
from drake_hand.viz.frames import Arrow
from drake_hand.viz.recording import animate_arrows, frame_camera, start_meshcat, with_overlay

OBJECT_COLOR = np.array([0.9, 0.75, 0.3, 0.6])  # RGBA


@dataclasses.dataclass(frozen=True)
class HandFrame:
    """One frame: time (s), joint angles by digit, the cylinder's centre (m) and force arrows."""

    time_s: float
    q_by_digit: dict
    object_center_m: tuple[float, float, float]
    arrows: tuple[Arrow, ...]
    object_rotation: np.ndarray | None = None


def contact_arrows(contacts: Sequence[HandContact]) -> tuple[Arrow, ...]:
    """One arrow per contact: the normal force the hand presses on the object, along n."""
    return tuple(Arrow(tuple(c.point_m), tuple(c.normal), c.normal_force_N, f"{c.digit} {c.link}")
                 for c in contacts)


def record_hand(frames: Sequence[HandFrame], cylinder: GraspCylinder, *, title: str, legend: Sequence[str] = (),
                model: str = HAND_MODEL) -> str:
    """The standalone HTML of ``frames``."""
    if not frames:
        raise InputError("a recording needs at least one frame")
    times = [frame.time_s for frame in frames]
    if any(b <= a for a, b in zip(times, times[1:])) or times[0] < 0:
        raise InputError("frame times must start at >= 0 s and increase")
    meshcat = start_meshcat()
    builder = DiagramBuilder()
    plant, hand = load_hand_plant(model, builder=builder)
    inertia = SpatialInertia.SolidCylinderWithMass(cylinder.mass_kg, cylinder.radius_m, cylinder.length_m,
                                                   [0.0, 0.0, 1.0])
    body = plant.AddRigidBody("grasped_cylinder", plant.AddModelInstance("object"), inertia)
    plant.RegisterVisualGeometry(body, RigidTransform(), CylinderShape(cylinder.radius_m, cylinder.length_m),
                                 "grasped_cylinder", OBJECT_COLOR)
    plant.Finalize()
    scene_graph = next(system for system in builder.GetSystems() if system.get_name() == "scene_graph")
    parameters = MeshcatVisualizerParams()
    parameters.role = Role.kIllustration
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, parameters)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    # The cylinder shape's axis is its frame's z: turn z onto the cylinder's axis.
    axis_rotation = RotationMatrix.MakeFromOneVector(np.asarray(cylinder.axis), 2)

    visualizer.StartRecording(set_transforms_while_recording=False)
    points = []  # what the camera frames: the digits, the cylinder's ends and the palm's corners
    for frame in frames:
        context.SetTime(frame.time_s)
        set_digit_positions(plant, plant_context, hand, frame.q_by_digit)
        rotation = axis_rotation if frame.object_rotation is None else \
            RotationMatrix(np.asarray(frame.object_rotation)) @ axis_rotation
        plant.SetFreeBodyPose(plant_context, body, RigidTransform(rotation, np.asarray(frame.object_center_m)))
        diagram.ForcedPublish(context)
        points += [p for polyline in digit_polylines(plant, plant_context, hand).values() for p in polyline]
        axis = rotation.col(2)
        points += [np.asarray(frame.object_center_m) + side * 0.5 * cylinder.length_m * axis for side in (-1, 1)]
    visualizer.StopRecording()
    animation = visualizer.get_mutable_recording()
    animate_arrows(meshcat, animation, [(frame.time_s, frame.arrows) for frame in frames])
    visualizer.PublishRecording()
    points += [np.array([x, y, z]) for x in hand.palm_box_m[0] for y in hand.palm_box_m[1] for z in hand.palm_box_m[2]]
    # From the side of the thumb and above the palm: the digits wrap the cylinder in view.
    frame_camera(meshcat, np.asarray(points), view_from=(0.2, -1.0, 0.5))
    return with_overlay(meshcat.StaticHtml(), title, legend)
