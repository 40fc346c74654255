"""One contact record for every solver, and the contact geometry they share.

A contact is link j of the finger pressing object c. Its normal n points from the
contact point on the finger toward the object's centre (the direction in which the
finger pushes the object); its tangent is t = -E n, which on the palmar face of a
link is the link axis x_j (toward the link's distal end). The equilibrium solver,
the quasi-static frictional closing and the simulation all report `Contact`.

Contacts at joints. A link is a capsule around its axis segment [0, l_j], so at joint
O_(j+1) the rounded end of link j and the start of link j+1 overlap, and an object
pressing there touches both links. With the joint straight or extended (q <= 0) the two
capsules share the contact point and its gap gradient, so rigid statics cannot split the
force between them at all (each solver picks its own split); flexed (q > 0), an object
of radius R sits in the palmar corner and touches both faces (R + d) tan(q/2) from the
joint. A contact whose point lies within `JOINT_ZONE_m` of a joint, measured along the
link from O_j (or from O_(j+1) at the distal end), is therefore reported at that joint
with both links, ``links = (j - 1, j)`` or ``(j, j + 1)`` (`touched_links`); elsewhere
``links = (j,)``. The base joint O_1 (palm side) and the fingertip have one link.

Why 0.5 mm: a contact is a patch, not a point. The Hertz half-width of the contact strip
of a cylinder of radius R pressed with force F on a capsule of radius d made of the
finger's soft material (E ~ 4.3 MPa, nu ~ 0.5, a cast Shore-60A polyurethane; width
w = 16 mm) is

    a = sqrt(4 F R* / (pi w E*)),  R* = R d / (R + d),  E* = E / (1 - nu^2),       (1)

0.1-0.4 mm for the 0.2-2 N a single contact carries at T <= 5 N (R = 30 mm, d = 4-8.5 mm;
0.5 mm at 5 N on the 4 mm capsule of the default finger): a contact within 0.5 mm of a
joint has its patch across the joint, on both links. A planned contact must lie at least
`JOINT_ZONE_m` inside its link (2 mm of face remain on the 3 mm links of the calibrated
finger). Corner contacts of the stiff PRB joints (q ~ 0.03 rad: 0.55-0.75 mm from the
joint) stay contacts on one link; the simulation agrees there (measured).

The contact set of a rest state (`forces_by_link`, `ContactsAtRest.contact_links`) counts
a joint contact on both of its links: the link that carries it in the solver's answer
with its force, the other with the force the solver put on it (0 when it put none), so
that a contact at a joint never passes for a contact on one link.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence

import numpy as np

from drake_hand.physics.model.kinematics import E, chain_pose

# The friction models of the statics and the closing: the article's fixed ratio
# f_t = mu f (its direction assumed along +x_j), or Coulomb cones |f_t| <= mu f.
FRICTION_MODES = ("fixed", "cone")
# A pair is in contact when its gap is below this (m) and it carries force.
CONTACT_GAP_m = 1e-7
# A contact this close to a joint (m, along the link) touches both links there (module docstring, Eq. (1)).
JOINT_ZONE_m = 5e-4


@dataclasses.dataclass(frozen=True)
class Contact:
    """The force one link presses on one object with.

    Args:
        link: 1-based link.
        object: 0-based index of the object (cylinder).
        normal_force_N: f_n >= 0 along the normal n (finger toward the object's centre).
        tangential_force_N: the friction force the object exerts on the link, along the
            link's tangent t = -E n (toward the link's distal end on its palmar face).
        point_m: contact point on the finger's surface, finger base frame (x, y).
        along_link_m: its distance from the link's joint along the link, if known.
        on_face: False when the contact is at a rounded end of the link, None if unknown.
        rolling_moment_Nm: rolling-resistance moment on the link, about +z.
        mode: ``sticking``, ``sliding`` or ``separated`` for the frictional closing.
        links: the links the contact touches: ``(link,)``, or the two links of the joint it
            sits at (`touched_links`); default ``(link,)``.
    """

    link: int
    object: int
    normal_force_N: float
    tangential_force_N: float
    point_m: tuple[float, float]
    along_link_m: float | None = None
    on_face: bool | None = None
    rolling_moment_Nm: float = 0.0
    mode: str | None = None
    links: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        links = tuple(int(link) for link in self.links) or (int(self.link),)
        if self.link not in links or len(links) > 2 or (len(links) == 2 and links[1] != links[0] + 1):
            raise ValueError(f"a contact on link {self.link} touches ({self.link},) or the two links of one of "
                             f"its joints, got {links}")
        object.__setattr__(self, "links", links)

    @property
    def joint(self) -> int | None:
        """The joint O_k the contact sits at (k = the distal link of the two), None on a link's face."""
        return self.links[1] if len(self.links) == 2 else None

    def as_dict(self) -> dict:
        return {key: (list(value) if isinstance(value, tuple) else value)
                for key, value in dataclasses.asdict(self).items() if value is not None}


def touched_links(finger, link: int, along_link_m: float | None) -> tuple[int, ...]:
    """The links a contact on ``link`` at ``along_link_m`` from its joint O_link touches (module docstring):
    ``(link - 1, link)`` within `JOINT_ZONE_m` of O_link, bound included (not at the base joint O_1),
    ``(link, link + 1)`` within it of O_(link+1) (not at the fingertip), else ``(link,)``.
    ``along_link_m`` None (a solver that does not know it) gives ``(link,)``."""
    if along_link_m is None:
        return (link,)
    if link > 1 and along_link_m <= JOINT_ZONE_m:
        return (link - 1, link)
    if link < finger.num_links and along_link_m >= finger.link_lengths_m[link - 1] - JOINT_ZONE_m:
        return (link, link + 1)
    return (link,)


def locate_contacts(finger, q_rad, contacts: Iterable[Contact]) -> tuple[Contact, ...]:
    """``contacts`` with ``along_link_m``, ``on_face`` and ``links`` filled in where a solver gave only the
    point (the simulation): s = (P - O_j)^T x_j at configuration ``q_rad``, clamped to [0, l_j] (P on the
    palmar face lies d_j along y_j above the axis point at s; past an end it lies on the rounded cap)."""
    pose = chain_pose(finger, np.asarray(q_rad, dtype=float))
    located = []
    for contact in contacts:
        if contact.along_link_m is None:
            j = contact.link - 1
            along = float((np.asarray(contact.point_m) - pose.joints[j]) @ pose.x_axes[j])
            length = float(finger.link_lengths_m[j])
            clamped = min(max(along, 0.0), length)
            contact = dataclasses.replace(contact, along_link_m=clamped, on_face=bool(0.0 < along < length),
                                          links=touched_links(finger, contact.link, clamped))
        located.append(contact)
    return tuple(located)


@dataclasses.dataclass(frozen=True)
class HandContact:
    """The force one link of a hand's digit (or the palm) presses the grasped object with.

    Vectors are in the palm frame. The normal n points from the hand's surface into the
    object; the force the hand applies on the object is normal_force_N n + friction_N.

    Args:
        digit: the digit's name, or ``palm``.
        link: 1-based link of the digit (0 for the palm).
        normal_force_N: f_n >= 0.
        friction_N: the tangential force the hand applies on the object (3,), normal to n.
        point_m: the contact point on the hand's surface (3,).
        normal: unit n (3,).
        mode: ``sticking``, ``sliding`` or ``separated`` (None if the solver does not say).
        links: the digit's links the contact touches (`touched_links`; the palm: ``(0,)``); default ``(link,)``.
    """

    digit: str
    link: int
    normal_force_N: float
    friction_N: tuple[float, float, float]
    point_m: tuple[float, float, float]
    normal: tuple[float, float, float]
    mode: str | None = None
    links: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "links", tuple(int(link) for link in self.links) or (int(self.link),))

    @property
    def force_N(self) -> np.ndarray:
        """The whole force the hand applies on the object at this contact (3,)."""
        return self.normal_force_N * np.asarray(self.normal) + np.asarray(self.friction_N)

    def as_dict(self) -> dict:
        """The one JSON record of a hand contact (palm and digits alike): ``friction_N`` the friction's
        magnitude, ``friction_vector_N`` the vector (palm frame)."""
        return {"digit": self.digit, "link": self.link, "links": list(self.links),
                "normal_force_N": float(self.normal_force_N),
                "friction_N": float(np.linalg.norm(self.friction_N)),
                "friction_vector_N": [float(v) for v in self.friction_N],
                "point_m": [float(v) for v in self.point_m], "normal": [float(v) for v in self.normal],
                "mode": self.mode}


@dataclasses.dataclass(frozen=True)
class ContactSetForces:
    """Forces on a planned contact set S at a given configuration, with the kept joints A.

    The closed form (batched over configurations) and the Drake statics both return one.

    Args:
        contacts: contact links S (1-based, sorted).
        active_joints: kept joint equations A (1-based, sorted); the other joints are locked.
        normal_N: f_j, (..., |S|); positive presses the object, negative would separate.
        tangential_N: f_t,j along x_j; rolling_Nm: the rolling moment tau_j.
    """

    contacts: tuple[int, ...]
    active_joints: tuple[int, ...]
    normal_N: np.ndarray
    tangential_N: np.ndarray
    rolling_Nm: np.ndarray

    @property
    def margin_N(self):
        """min_j f_j: positive when every contact stays pressed."""
        return np.min(self.normal_N, axis=-1)

    @property
    def stable(self):
        """Stable contact (article Sec. 4.2): every contact force of the set > 0."""
        return np.all(self.normal_N > 0.0, axis=-1)


class ContactsAtRest:
    """What every rest state (equilibrium, closing, simulation) answers about its ``contacts``."""

    contacts: tuple[Contact, ...]

    @property
    def contact_links(self) -> tuple[int, ...]:
        """The touching links, sorted: both links of a contact at a joint."""
        return tuple(forces_by_link(self.contacts))

    def forces_by_link(self) -> dict[int, float]:
        """Normal force on each touching link (summed over objects), by link (see `forces_by_link`)."""
        return forces_by_link(self.contacts)

    def rest_state_dict(self) -> dict:
        """The JSON every rest state shares: where the finger rests (``q_rad``, ``tendon_N``) and what it
        touches (``contacts``, ``contact_links``, ``joint_contacts``), and how static it is (``residual_Nm``)."""
        return {
            "q_rad": [float(v) for v in self.q_rad],
            "tendon_N": float(self.tendon_N),
            "contacts": [contact.as_dict() for contact in self.contacts],
            "contact_links": list(self.contact_links),
            "joint_contacts": joint_contacts(self.contacts),
            "residual_Nm": float(self.residual_Nm),
        }


def contact_tangent(normal: np.ndarray) -> np.ndarray:
    """t = -E n: the link axis direction at a palmar-face contact."""
    return -(E @ np.asarray(normal, dtype=float))


def forces_by_link(contacts: Iterable[Contact], pressed_N: float | None = None) -> dict[int, float]:
    """Normal force on each touching link (summed over objects), by link.

    A contact at a joint touches both of its links: its force counts on the link that
    carries it, and the other link is listed too (with the force of its own contacts, 0 if
    none), so that the set of keys never calls a joint contact a contact on one link.
    ``pressed_N``: only contacts pressing harder than that count (with their joint partners).
    """
    forces: dict[int, float] = {}
    for contact in contacts:
        if pressed_N is not None and not contact.normal_force_N > pressed_N:
            continue
        forces[contact.link] = forces.get(contact.link, 0.0) + contact.normal_force_N
        for link in contact.links:
            forces.setdefault(link, 0.0)
    return dict(sorted(forces.items()))


def joint_contacts(contacts: Iterable[Contact]) -> list[dict]:
    """The contacts at joints, one entry per (joint, object): the two links, the total normal force and
    its split between the links (each link's share as the solver computed it)."""
    entries: dict[tuple[int, int], dict] = {}
    for contact in contacts:
        if contact.joint is None:
            continue
        entry = entries.setdefault((contact.joint, contact.object), {
            "joint": contact.joint, "links": list(contact.links), "object": contact.object,
            "normal_force_N": 0.0, "split_N": {str(link): 0.0 for link in contact.links}})
        entry["normal_force_N"] += contact.normal_force_N
        entry["split_N"][str(contact.link)] += contact.normal_force_N
    return [entries[key] for key in sorted(entries)]


# A digit's contact carries at least this normal force to count as pressed (N).
STABLE_FORCE_N = 0.01


def digit_answers(contacts: Sequence[HandContact], digits: Sequence[str], *, frictionless: bool = False) -> list[dict]:
    """Per digit (in ``digits``' order): its contacts (link, normal force, friction magnitude and vector, point,
    normal, mode; palm frame), links, stable, multi-contact."""
    answers = []
    for name in digits:
        own = sorted((c for c in contacts if c.digit == name), key=lambda c: c.link)
        loaded = [c for c in own if c.normal_force_N >= STABLE_FORCE_N]
        links = sorted({c.link for c in own})
        answers.append({
            "name": name,
            "contacts": [c.as_dict() for c in own],
            "links": links,
            "multi_contact": len(links) >= 2,
            # Without friction nothing sticks: every pressed contact is a stable one.
            "stable": bool(own) and len(loaded) == len(own) and (frictionless or all(c.mode != "sliding" for c in own)),
        })
    return answers
