"""Frame sources of the finger's recordings: the solves whose results a recording replays.

`drake_hand.viz.recording` draws `Frame` records and solves nothing; the frames
are computed here from the solvers' results:

* `closing_frames`: the finger closing on its objects (any shape) as the tendon ramps from 0 -
  the quasi-static equilibrium closing (one equilibrium per frame, continued from
  the previous), the quasi-static Coulomb closing, or the SAP simulation sampled;
* `tour_frames`: the 8 three-contact sets, each at the pip-dip configuration of
  the region study where its 'elastic' margin is largest, with its closed-form forces;
* `configuration_frames`: one configuration and contact set (closed form).

Each arrow starts at the contact point on the finger's surface and points the way
the finger pushes the object (its force in N; negative: the contact would separate).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from drake_hand.errors import InputError
from drake_hand.output import contact_label
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.contact import contact_tangent
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import Finger, check_tendon_N
from drake_hand.physics.model.kinematics import chain_pose
from drake_hand.physics.simulation.sap import simulate
from drake_hand.physics.statics.closed_form import contact_forces, one_contact_per_phalanx, sort_contacts
from drake_hand.physics.statics.equilibrium import EquilibriumSolver
from drake_hand.studies.friction import coulomb_parameters, coulomb_ramp
from drake_hand.studies.regions import pip_dip_plane, region
from drake_hand.viz.frames import Arrow, Frame
from drake_hand.viz.outlines import contact_direction


def rest_arrows(cylinders: Sequence, contacts, with_friction: bool = False, *, finger: Finger | None = None,
                q_rad=None) -> tuple[Arrow, ...]:
    """One arrow per contact: its normal force, or (``with_friction``) the whole force the finger presses
    the object with, f_n n - f_t t (the friction force on the link is f_t t); n from
    `drake_hand.viz.outlines.contact_direction` (a box's or mesh's: the link's normal, given ``finger``
    and ``q_rad``)."""
    arrows = []
    for contact in contacts:
        direction = contact_direction(cylinders[contact.object], contact.point_m, finger, q_rad, contact.link)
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
    """The finger closing on ``cylinders`` (planar `Cylinder`s, or `shapes.GraspObject`s of any shape in the
    finger base frame) while T ramps from 0 to ``tendon_N``.

    ``equilibrium``: the quasi-static closing (one equilibrium per frame, continued from the previous;
    with ``friction="cone"`` one Coulomb closing, `drake_hand.physics.quasistatic.finger`, read at every frame,
    whose arrows then include the friction force; ``fixed`` with mu > 0: the article's fixed ratio).
    ``simulation``: the dynamic simulation, sampled at ``frames`` instants (``mu`` its friction).
    """
    if frames < 2:
        raise InputError(f"a closing animation needs at least 2 frames, got {frames}")
    times = np.linspace(0.0, duration_s, frames)
    coulomb = coulomb_parameters(friction, mu, eta_m)
    if source == "equilibrium" and coulomb is None and any(isinstance(c, shapes.GraspObject) for c in cylinders):
        if mu:
            raise InputError("an object of another shape than the cylinder takes friction 'cone' (the fixed ratio's "
                             "equilibrium solver takes cylinders)")
        coulomb = coulomb_parameters("cone", 0.0)  # frictionless: the contact solver's rest is the equilibrium
    if source == "equilibrium" and coulomb is not None:
        if finger.model is None:
            raise InputError("the Coulomb closing needs a finger loaded from its SDF (finger.model)")
        tensions = np.linspace(0.0, check_tendon_N(tendon_N), frames)
        states, _ = coulomb_ramp(cylinders, tensions, coulomb, model=finger.model)
        return [Frame(float(time_s), q, rest_arrows(cylinders, contacts, with_friction=coulomb.mu > 0, finger=finger,
                                                    q_rad=q),
                      caption=f"T = {tension:.2f} N")
                for time_s, tension, (q, contacts) in zip(times, tensions, states)]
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
            result.append(Frame(float(times[k]), q.copy(), rest_arrows(solver.cylinders, contacts),
                                caption=f"T = {tension:.2f} N"))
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
                      rest_arrows(cylinders, samples[i][3], finger=finger, q_rad=samples[i][1])) for i in chosen]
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
        caption = f"{contact_label(contacts)}" + ("" if np.any(item.stable) else " (no stable configuration)")
        frame = dataclasses.replace(frame, caption=caption)
        frames.append(frame)
        frames.append(dataclasses.replace(frame, time_s=(k + 1) * hold_s - 1e-3))
        forces = ", ".join(f"f{a.label.split()[-1]} = {a.force_N:.2f} N" for a in frame.arrows)
        verdict = "" if np.any(item.stable) else " (no stable configuration in the plane: largest margin shown)"
        legend.append(f"{k * hold_s:.1f}–{(k + 1) * hold_s:.1f} s: {contact_label(contacts)} at "
                      f"q5 = {q[i, j][4]:.2f}, q7 = {q[i, j][6]:.2f} rad: {forces}{verdict}")
    return frames, legend
