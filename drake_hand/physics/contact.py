"""One contact record for every solver, and the contact geometry they share.

A contact is link j of the finger pressing object c. Its normal n points from the
contact point on the finger toward the object's centre (the direction in which the
finger pushes the object); its tangent is t = -E n, which on the palmar face of a
link is the link axis x_j (toward the link's distal end). The equilibrium solver,
the quasi-static frictional closing and the simulation all report `Contact`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from drake_hand.physics.kinematics import E

# The friction models of the statics and the closing: the article's fixed ratio
# f_t = mu f (its direction assumed along +x_j), or Coulomb cones |f_t| <= mu f.
FRICTION_MODES = ("fixed", "cone")
# A pair is in contact when its gap is below this (m) and it carries force.
CONTACT_GAP_m = 1e-7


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

    def as_dict(self) -> dict:
        return {key: (list(value) if isinstance(value, tuple) else value)
                for key, value in dataclasses.asdict(self).items() if value is not None}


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
    """

    digit: str
    link: int
    normal_force_N: float
    friction_N: tuple[float, float, float]
    point_m: tuple[float, float, float]
    normal: tuple[float, float, float]
    mode: str | None = None

    @property
    def force_N(self) -> np.ndarray:
        """The whole force the hand applies on the object at this contact (3,)."""
        return self.normal_force_N * np.asarray(self.normal) + np.asarray(self.friction_N)

    def as_dict(self) -> dict:
        return {key: (list(value) if isinstance(value, tuple) else value)
                for key, value in dataclasses.asdict(self).items() if value is not None}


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
        """The touching links, sorted."""
        return tuple(sorted({contact.link for contact in self.contacts}))

    def forces_by_link(self) -> dict[int, float]:
        """Normal force on each touching link (summed over objects), by link."""
        return forces_by_link(self.contacts)


def contact_normal(point_m, center_m) -> np.ndarray:
    """Unit normal n at a contact: from the contact point toward the object's centre."""
    offset = np.asarray(center_m, dtype=float) - np.asarray(point_m, dtype=float)
    return offset / np.linalg.norm(offset)


def contact_tangent(normal: np.ndarray) -> np.ndarray:
    """t = -E n: the link axis direction at a palmar-face contact."""
    return -(E @ np.asarray(normal, dtype=float))


def forces_by_link(contacts: Iterable[Contact]) -> dict[int, float]:
    """Normal force on each touching link (summed over objects), by link."""
    forces: dict[int, float] = {}
    for contact in contacts:
        forces[contact.link] = forces.get(contact.link, 0.0) + contact.normal_force_N
    return dict(sorted(forces.items()))
