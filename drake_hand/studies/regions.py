"""Stable-contact regions in a grasp-state plane (the article's Fig. 4, Birglen's plot).

For a three-contact set {a, b, 7} (one contact per phalanx), two variables of
the grasp state are swept over a plane, the rest held fixed, and the closed
form (`drake_hand.physics.statics.closed_form`) decides at every point whether all three
contact forces are positive (stable contact, article Sec. 4.2). The article's
axes were lost with its figures; our two default planes:

* ``pip-dip``: the PIP and DIP angles q_5, q_7 over [0, 1.6] rad cut to the
  model's joint limits (q_i in [max(0, q_lo,i), min(1.6, q_hi,i)]), MCP fixed at
  0.2 rad, PRB joints straight, every contact at mid-link on the link axis;
* ``positions``: the contact positions on b and on 7 along their links (mm) at
  a representative enveloping posture of each tension (`enveloping_posture`:
  MCP 0.2 rad, the PIP/DIP pair where mid-link contacts are most robustly
  stable), contact a at mid-link. The positions keep `JOINT_ZONE_m` clear of
  the joints (a contact closer to a joint touches both links there,
  `drake_hand.physics.geometry.contact`): b in [delta, l_b - delta], 7 in [delta, l_7]
  (the fingertip is no joint).

A configuration beyond a joint limit is never stable (`Region.stable`), whatever
the closed form says: the finger cannot be there.

The stable area is reported in the plane's own units (rad^2 or mm^2) beside
its range: springs make tau_e = T r_e - k_e (q_e - q0_e) change sign past the
free-closing angle T r_e / k_e, so a wider sweep only adds unstable area and a
bare fraction would depend on the range chosen. The margin field is min_j f_j.

Everything is one batched closed-form evaluation per (set, tension,
reduction, plane): 8 sets x 2 tensions x 2 reductions on a 201 x 201 grid is
about a second.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_hand.errors import InputError
from drake_hand.physics.geometry.contact import JOINT_ZONE_m
from drake_hand.physics.model.finger import Finger, check_tendon_N
from drake_hand.physics.statics.closed_form import REDUCTIONS, contact_forces, one_contact_per_phalanx

DEFAULT_TENSIONS_N = (4.0, 5.0)
PLANE_NAMES = ("pip-dip", "positions")


@dataclasses.dataclass(frozen=True)
class RegionPlane:
    """A plane of two swept grasp-state variables.

    Args:
        name: ``pip-dip`` or ``positions``.
        x_label, y_label: axis names with units.
        units: unit of the area (``rad^2`` or ``mm^2``).
        x, y: the grid values along each axis (plane units).
        posture_rad: the fixed joint angles (the swept ones are overwritten).
        contact_at: fixed contact positions (fractions) of (a, b, 7) where not swept.
    """

    name: str
    x_label: str
    y_label: str
    units: str
    x: np.ndarray
    y: np.ndarray
    posture_rad: np.ndarray
    contact_at: tuple[float, float, float]

    def within_limits(self, finger: Finger, contacts: tuple[int, int, int]) -> np.ndarray:
        """(ny, nx): every joint of the grid point's configuration inside the model's limits."""
        q, _ = self.grid(finger, contacts)
        return np.all((q >= finger.lower_limits_rad) & (q <= finger.upper_limits_rad), axis=-1)

    @property
    def cell_area(self) -> float:
        return float((self.x[1] - self.x[0]) * (self.y[1] - self.y[0]))

    @property
    def node_weights(self) -> np.ndarray:
        """Trapezoid weights (ny, nx): 1 inside, 1/2 on an edge, 1/4 at a corner, so that the
        weighted sum over all nodes times the cell area is the plane's area exactly."""
        wx, wy = np.ones(len(self.x)), np.ones(len(self.y))
        wx[[0, -1]] = wy[[0, -1]] = 0.5
        return np.outer(wy, wx)

    @property
    def area(self) -> float:
        return float((self.x[-1] - self.x[0]) * (self.y[-1] - self.y[0]))

    @property
    def range_text(self) -> str:
        return f"{self.x_label} in [{self.x[0]:g}, {self.x[-1]:g}], {self.y_label} in [{self.y[0]:g}, {self.y[-1]:g}]"

    def grid(self, finger: Finger, contacts: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
        """q (ny, nx, n) and contact_at (ny, nx, 3) at every grid point."""
        X, Y = np.meshgrid(self.x, self.y)
        q = np.broadcast_to(self.posture_rad, X.shape + (finger.num_links,)).copy()
        at = np.broadcast_to(np.asarray(self.contact_at, float), X.shape + (3,)).copy()
        if self.name == "pip-dip":
            q[..., 4], q[..., 6] = X, Y
        else:
            b, last = contacts[1], contacts[2]
            at[..., 1] = X / (1e3 * finger.link_lengths_m[b - 1])
            at[..., 2] = Y / (1e3 * finger.link_lengths_m[last - 1])
        return q, at


MCP_ANGLE_rad = 0.2
PIP_DIP_RANGE_rad = (0.0, 1.6)


def _joint_range(finger: Finger, joint: int) -> tuple[float, float]:
    """`PIP_DIP_RANGE_rad` cut to the limits of the 1-based ``joint``."""
    low = max(PIP_DIP_RANGE_rad[0], float(finger.lower_limits_rad[joint - 1]))
    high = min(PIP_DIP_RANGE_rad[1], float(finger.upper_limits_rad[joint - 1]))
    if not low < high:
        raise InputError(f"joint {joint}'s limits leave nothing of the plane's range {PIP_DIP_RANGE_rad} rad")
    return low, high


def pip_dip_plane(finger: Finger, resolution: int = 201) -> RegionPlane:
    """PIP and DIP angles over [0, 1.6] rad within the joint limits, MCP at 0.2 rad, PRB joints straight,
    mid-link contacts."""
    _check_finger(finger, resolution)
    posture = np.zeros(7)
    posture[0] = np.clip(MCP_ANGLE_rad, finger.lower_limits_rad[0], finger.upper_limits_rad[0])
    return RegionPlane("pip-dip", "PIP angle q5 [rad]", "DIP angle q7 [rad]", "rad^2",
                       np.linspace(*_joint_range(finger, 5), resolution),
                       np.linspace(*_joint_range(finger, 7), resolution), posture, (0.5, 0.5, 0.5))


def positions_plane(finger: Finger, posture_rad: np.ndarray, resolution: int = 201) -> RegionPlane:
    """Contact positions on b and on 7 (mm from their joints) at a fixed posture, contact a at mid-link."""
    _check_finger(finger, resolution)
    # Clear of the joint zones (a contact there touches two links); the fingertip itself is allowed.
    length_b, length_7 = finger.link_lengths_m[4], finger.link_lengths_m[6]
    if min(length_b, length_7) <= 2 * JOINT_ZONE_m:
        raise InputError(f"links 5-7 must be longer than twice the joint zone ({2e3 * JOINT_ZONE_m:g} mm) "
                         "for the positions plane")
    along_b = np.linspace(1e3 * JOINT_ZONE_m, 1e3 * (length_b - JOINT_ZONE_m), resolution)
    along_7 = np.linspace(1e3 * JOINT_ZONE_m, 1e3 * length_7, resolution)
    return RegionPlane("positions", "contact on b [mm from its joint]", "contact on 7 [mm from O7]", "mm^2",
                       along_b, along_7, np.asarray(posture_rad, float), (0.5, 0.5, 0.5))


def enveloping_posture(finger: Finger, tendon_N: float, resolution: int = 81) -> np.ndarray:
    """The representative enveloping posture at T: MCP 0.2 rad and the (PIP, DIP) pair of the
    pip-dip plane where the smallest 'elastic' margin over the 8 sets is largest, i.e. where
    mid-link contacts on every set are most robustly pressed."""
    plane = pip_dip_plane(finger, resolution)
    margins = [region(finger, contacts, tendon_N, "elastic", plane).margin_N
               for contacts in one_contact_per_phalanx(finger)]
    worst = np.nan_to_num(np.min(margins, axis=0), nan=-np.inf)
    i, j = np.unravel_index(np.argmax(worst), worst.shape)
    posture = plane.posture_rad.copy()
    posture[4], posture[6] = plane.x[j], plane.y[i]
    return posture


def _check_finger(finger: Finger, resolution: int) -> None:
    if resolution < 2:
        raise InputError(f"a region grid needs at least 2 points per axis, got {resolution}")
    if finger.num_links != 7 or finger.phalanges != {"proximal": (1, 2, 3, 4), "middle": (5, 6), "distal": (7,)}:
        raise InputError("the default planes are defined for the 7-link finger (phalanges 1-4, 5-6, 7)")
    if not np.isclose(finger.link_lengths_m[4], finger.link_lengths_m[5]):
        raise InputError("the positions plane assumes links 5 and 6 of equal length")


@dataclasses.dataclass(frozen=True)
class Region:
    """The stable region of one contact set at one tension under one reduction in one plane."""

    contacts: tuple[int, int, int]
    tendon_N: float
    reduction: str
    plane: RegionPlane
    forces_N: np.ndarray  # (ny, nx, 3)
    singular: np.ndarray  # (ny, nx)
    within_limits: np.ndarray | None = None  # (ny, nx); None: every point

    @property
    def stable(self) -> np.ndarray:
        """Every contact force > 0 at a configuration inside the joint limits."""
        stable = np.all(self.forces_N > 0, axis=-1) & ~self.singular
        return stable if self.within_limits is None else stable & self.within_limits

    @property
    def margin_N(self) -> np.ndarray:
        return np.where(self.singular, np.nan, np.min(self.forces_N, axis=-1))

    @property
    def stable_area(self) -> float:
        """Area of the stable region in the plane's units (trapezoid rule over the grid nodes)."""
        return float(np.sum(self.plane.node_weights * self.stable)) * self.plane.cell_area

    @property
    def stable_fraction(self) -> float:
        """Stable area over the plane's area."""
        return self.stable_area / self.plane.area

    def as_dict(self) -> dict:
        stable_margin = self.margin_N[self.stable]
        return {
            "contacts": list(self.contacts),
            "tendon_N": self.tendon_N,
            "reduction": self.reduction,
            "plane": self.plane.name,
            "stable_fraction": self.stable_fraction,
            "stable_area": self.stable_area,
            "area_units": self.plane.units,
            "range": self.plane.range_text,
            "grid": [len(self.plane.x), len(self.plane.y)],
            "posture_rad": [float(v) for v in self.plane.posture_rad],
            "max_margin_N": float(np.max(stable_margin)) if stable_margin.size else None,
            "singular_points": int(np.sum(self.singular)),
            "points_beyond_joint_limits": 0 if self.within_limits is None else int(np.sum(~self.within_limits)),
        }


def region(finger: Finger, contacts, tendon_N: float, reduction: str, plane: RegionPlane) -> Region:
    """One region: a single batched closed-form evaluation over the plane."""
    contacts = tuple(int(c) for c in contacts)
    if len(contacts) != 3:
        raise InputError(f"a grasp-state region needs a three-contact set, got {list(contacts)}")
    if contacts not in one_contact_per_phalanx(finger):
        raise InputError(f"unknown contact set {list(contacts)}: use one link of each phalanx, such as 2,6,7")
    tendon_N = check_tendon_N(tendon_N)
    q, at = plane.grid(finger, contacts)
    result = contact_forces(finger, q, contacts, tendon_N, contact_at=at, reduction=reduction, singular="nan")
    return Region(contacts, float(tendon_N), reduction, plane, result.normal_N, result.singular,
                  plane.within_limits(finger, contacts))


def all_regions(finger: Finger, *, tensions=DEFAULT_TENSIONS_N, reductions=REDUCTIONS, planes=PLANE_NAMES,
                resolution: int = 201, sets=None) -> list[Region]:
    """Every (plane, tension, reduction, set) region; the positions plane sits at the
    `enveloping_posture` of each tension."""
    sets = one_contact_per_phalanx(finger) if sets is None else sets
    if not tensions:
        raise InputError("give at least one tendon tension")
    unknown = [name for name in planes if name not in PLANE_NAMES]
    if unknown:
        raise InputError(f"unknown plane(s) {unknown}: use {PLANE_NAMES}")
    regions = []
    for name in planes:
        for tendon in tensions:
            plane = pip_dip_plane(finger, resolution) if name == "pip-dip" else positions_plane(
                finger, enveloping_posture(finger, tendon), resolution)
            regions += [region(finger, contacts, tendon, reduction, plane)
                        for reduction in reductions for contacts in sets]
    return regions




def ranking(regions: list[Region], plane: str, tendon_N: float, reduction: str) -> list[tuple[tuple, float, int]]:
    """(set, stable area, rank) sorted by area; equal areas share a rank."""
    chosen = [r for r in regions if r.plane.name == plane and r.tendon_N == tendon_N and r.reduction == reduction]
    chosen.sort(key=lambda r: -r.stable_area)
    ranked, rank, previous = [], 0, None
    for index, item in enumerate(chosen):
        if previous is None or not np.isclose(item.stable_area, previous, rtol=1e-9, atol=1e-15):
            rank = index + 1
        previous = item.stable_area
        ranked.append((item.contacts, item.stable_area, rank))
    return ranked
