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

Sources of frames: `closing_frames` (the equilibrium closing quasi-statically
as the tendon ramps, or the dynamic simulation), `tour_frames` (the 8
three-contact sets at their most robust stable configuration of the region
study) and `configuration_frames` (one configuration and contact set).
"""

from __future__ import annotations

import dataclasses
import html
import os
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.geometry import Meshcat, MeshcatCone, MeshcatParams, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from drake_hand.errors import InputError
from drake_hand.output import contact_label, write_text_atomic
from drake_hand.physics.closed_form import contact_forces, one_contact_per_phalanx, sort_contacts
from drake_hand.physics.contact import contact_normal, contact_tangent
from drake_hand.physics.equilibrium import EquilibriumSolver
from drake_hand.physics.kinematics import chain_pose
from drake_hand.physics.model import DEFAULT_MODEL, Finger, check_tendon_N
from drake_hand.physics.objects import Cylinder
from drake_hand.physics.simulation import build_scene, simulate
from drake_hand.studies.friction import coulomb_parameters, coulomb_ramp
from drake_hand.studies.regions import pip_dip_plane, region

FORCE_SCALE_m_per_N = 0.02  # 1 N is drawn 20 mm long
ARROW_RADIUS_m = 0.0009
HEAD_LENGTH_m = 0.003
PRESS_COLOR = Rgba(0.85, 0.1, 0.1, 1.0)
PULL_COLOR = Rgba(0.1, 0.3, 0.9, 1.0)
FORCES_PATH = "/forces"


@dataclasses.dataclass(frozen=True)
class Arrow:
    """A contact force: point on the finger (m), unit direction of the push, force (N), label.

    Point and direction are (x, y) in the finger plane, or (x, y, z) for the hand."""

    point_m: tuple[float, ...]
    direction: tuple[float, ...]
    force_N: float
    label: str = ""


@dataclasses.dataclass(frozen=True)
class Frame:
    time_s: float
    q_rad: np.ndarray
    arrows: tuple[Arrow, ...]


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


# -- frame sources ------------------------------------------------------------------------------------


def _equilibrium_arrows(cylinders: Sequence[Cylinder], contacts, with_friction: bool = False) -> tuple[Arrow, ...]:
    """One arrow per contact: its normal force, or (``with_friction``) the whole force the finger presses
    the object with, f_n n - f_t t (the friction force on the link is f_t t)."""
    arrows = []
    for contact in contacts:
        direction = contact_normal(contact.point_m, cylinders[contact.object].center_m)
        force = float(contact.normal_force_N)
        if with_friction and contact.tangential_force_N:
            push = contact.normal_force_N * direction - contact.tangential_force_N * contact_tangent(direction)
            force = float(np.hypot(*push))
            direction = push / force
        arrows.append(Arrow(tuple(contact.point_m), (float(direction[0]), float(direction[1])), force,
                            f"link {contact.link}"))
    return tuple(arrows)


def closing_frames(finger: Finger, cylinders: Sequence[Cylinder], tendon_N: float, *, frames: int = 40,
                   duration_s: float = 4.0, source: str = "equilibrium", friction: str = "fixed", mu: float = 0.0,
                   eta_m: float = 0.0) -> list[Frame]:
    """The finger closing on ``cylinders`` while T ramps from 0 to ``tendon_N``.

    ``equilibrium``: the quasi-static closing (one equilibrium per frame, continued from the previous;
    with ``friction="cone"`` one Coulomb closing, `drake_hand.physics.quasistatic`, read at every frame,
    whose arrows then include the friction force; ``fixed`` with mu > 0: the article's fixed ratio).
    ``simulation``: the dynamic simulation, sampled at ``frames`` instants (``mu`` its friction).
    """
    if frames < 2:
        raise InputError(f"a closing animation needs at least 2 frames, got {frames}")
    times = np.linspace(0.0, duration_s, frames)
    coulomb = coulomb_parameters(friction, mu, eta_m)
    if source == "equilibrium" and coulomb is not None:
        if finger.model is None:
            raise InputError("the Coulomb closing needs a finger loaded from its SDF (finger.model)")
        states, _ = coulomb_ramp(cylinders, np.linspace(0.0, check_tendon_N(tendon_N), frames), coulomb,
                                 model=finger.model)
        return [Frame(float(time_s), q, _equilibrium_arrows(cylinders, contacts, with_friction=True))
                for time_s, (q, contacts) in zip(times, states)]
    if source == "equilibrium":
        solver = EquilibriumSolver(finger, cylinders, mu=mu)
        tensions = np.linspace(0.0, tendon_N, frames)
        q = np.zeros(finger.num_links)
        result = []
        for k, tension in enumerate(tensions):
            contacts = ()
            if k > 0:
                solved = solver.solve(float(tension), q_start=q, tendon_start_N=float(tensions[k - 1]),
                                      tendon_steps=1)
                q, contacts = solved.q_rad, solved.contacts
            result.append(Frame(float(times[k]), q.copy(), _equilibrium_arrows(solver.cylinders, contacts)))
        return result
    if source == "simulation":
        if finger.model is None:
            raise InputError("the simulation source needs a finger loaded from an SDF")
        if eta_m or (friction == "fixed" and mu):
            raise InputError("the simulation's friction is Coulomb's without rolling resistance: use friction cone "
                             "with eta 0 for source simulation")
        simulated = simulate(cylinders, tendon_N, model=finger.model, mu=mu if friction == "cone" else None,
                             sample_period_s=0.01)
        samples = simulated.trajectory
        chosen = np.unique(np.linspace(0, len(samples) - 1, min(frames, len(samples))).round().astype(int))
        end = samples[-1][0]
        return [Frame(duration_s * samples[i][0] / end, samples[i][1],
                      _equilibrium_arrows(cylinders, samples[i][3])) for i in chosen]
    raise InputError(f"unknown source {source!r}: use equilibrium or simulation")


def configuration_frames(finger: Finger, q: np.ndarray, contacts: Sequence[int], tendon_N: float, *,
                         contact_at=0.5, reduction="elastic", time_s: float = 0.0) -> list[Frame]:
    """One frame: the closed-form forces of ``contacts`` at configuration ``q``, drawn on the palmar surface."""
    contacts, contact_at = sort_contacts(finger, contacts, contact_at)
    result = contact_forces(finger, q, contacts, tendon_N, contact_at=contact_at, reduction=reduction,
                            on_surface=True)
    return [Frame(time_s, np.asarray(q, float), _surface_arrows(finger, q, result.contacts, contact_at,
                                                                result.normal_N))]


def _surface_arrows(finger: Finger, q, contacts, contact_at, forces) -> tuple[Arrow, ...]:
    pose = chain_pose(finger, np.asarray(q, float))
    fractions = np.broadcast_to(np.asarray(contact_at, float), (len(contacts),))
    arrows = []
    for link, fraction, force in zip(contacts, fractions, forces):
        j = link - 1
        point = pose.point(link, fraction * finger.link_lengths_m[j], finger.contact_surface_offset_m[j])
        arrows.append(Arrow((float(point[0]), float(point[1])), tuple(float(v) for v in pose.y_axes[j]),
                            float(force), f"link {link}"))
    return tuple(arrows)


def tour_frames(finger: Finger, tendon_N: float = 5.0, *, hold_s: float = 1.5,
                resolution: int = 81) -> tuple[list[Frame], list[str]]:
    """The 8 three-contact sets, each held ``hold_s`` at the pip-dip configuration where its
    'elastic' margin is largest, with its forces; and one legend line per set (which says so when a
    set has no stable configuration in the plane at this tension)."""
    plane = pip_dip_plane(finger, resolution)
    frames, legend = [], []
    for k, contacts in enumerate(one_contact_per_phalanx(finger)):
        item = region(finger, contacts, tendon_N, "elastic", plane)
        margin = np.nan_to_num(item.margin_N, nan=-np.inf)
        i, j = np.unravel_index(np.argmax(margin), margin.shape)
        q, at = plane.grid(finger, contacts)
        frame = configuration_frames(finger, q[i, j], contacts, tendon_N, contact_at=at[i, j],
                                     time_s=k * hold_s)[0]
        frames.append(frame)
        frames.append(dataclasses.replace(frame, time_s=(k + 1) * hold_s - 1e-3))
        forces = ", ".join(f"f{a.label.split()[-1]} = {a.force_N:.2f} N" for a in frame.arrows)
        verdict = "" if np.any(item.stable) else " (no stable configuration in the plane: largest margin shown)"
        legend.append(f"{k * hold_s:.1f}–{(k + 1) * hold_s:.1f} s: {contact_label(contacts)} at "
                      f"q5 = {q[i, j][4]:.2f}, q7 = {q[i, j][6]:.2f} rad: {forces}{verdict}")
    return frames, legend
