"""Finger design: pulley radii and hinge stiffnesses that enlarge the stable region.

The design variables are the pulley radii and the elastic-joint stiffnesses of
the joints the reduction keeps for the chosen sets (MCP, PIP, DIP under
``elastic``; the other joints are locked and cannot change the region), each
within bounds. Only the sign of tau_e = T r_e - k_e q_e decides stability, so
scaling r_e and k_e together changes nothing: one direction per hinge is inert,
and the optimum is a ridge, not a point. The objective is the
stable area (`drake_hand.studies.regions`, the pip-dip plane at tension T) of a
chosen contact set, or a weighted sum over sets.

The area counts grid nodes, so it is piecewise constant in the parameters and
has no useful gradient; the search maximises a smooth surrogate instead, the
"soft" area sum sigmoid(margin / 10 mN) over the nodes, with
`scipy.optimize.minimize` (Powell, bounded) — derivative-free, which a
MathematicalProgram solver is not, so scipy is the better tool here. The
landscape has several local optima, so the search starts from the current
design and from random designs (multi-start) and reports every start's
result, not only the best. The reported areas are the true (counted) ones on
a fine grid, before and after; the sensitivity is the change of the area per
+-5 % change of each parameter at the optimum.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit

from drake_hand.errors import InputError
from drake_hand.physics.closed_form import active_joints, one_contact_per_phalanx, validate_contacts
from drake_hand.physics.model import Finger
from drake_hand.studies.parallel import track
from drake_hand.studies.regions import pip_dip_plane, region

SOFT_MARGIN_N = 0.01


@dataclasses.dataclass(frozen=True)
class Bounds:
    """Design bounds: pulley radii (m) and elastic-joint stiffnesses (N m/rad)."""

    radius_m: tuple[float, float] = (0.002, 0.009)
    stiffness_Nm_per_rad: tuple[float, float] = (0.01, 0.1)

    def check(self) -> None:
        for name, (low, high) in (("radius", self.radius_m), ("stiffness", self.stiffness_Nm_per_rad)):
            if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
                raise InputError(f"infeasible {name} bounds [{low}, {high}]: need 0 < lower < upper")


@dataclasses.dataclass(frozen=True)
class DesignResult:
    names: list[str]
    initial: np.ndarray
    best: np.ndarray
    area_before: float
    area_after: float
    starts: list[dict]
    sensitivity: dict[str, float]
    finger_before: Finger
    finger_after: Finger
    sets: list[tuple[int, ...]]
    weights: list[float]
    tendon_N: float
    reduction: str
    units: str

    def as_dict(self) -> dict:
        return {
            "sets": [list(s) for s in self.sets],
            "weights": self.weights,
            "tendon_N": self.tendon_N,
            "reduction": self.reduction,
            "area_units": self.units,
            "area_before": self.area_before,
            "area_after": self.area_after,
            "parameters": [{"name": n, "before": float(a), "after": float(b)}
                           for n, a, b in zip(self.names, self.initial, self.best)],
            "starts": self.starts,
            "sensitivity_area_per_5_percent": self.sensitivity,
        }


class _Design:
    """The design variables: radii and elastic stiffnesses of the joints the reduction keeps.

    The other joints are locked in the closed form, so their radius and stiffness cannot change
    the stable region: they stay at the model's values instead of drifting to a bound.
    """

    def __init__(self, finger: Finger, bounds: Bounds, sets, reduction: str):
        self.finger = finger
        kept = sorted({a - 1 for contacts in sets for a in active_joints(finger, contacts, reduction)})
        # 0-based joint indices of the designed radii and (elastic) hinge stiffnesses.
        self.radius_joints = kept
        self.hinge_joints = [i for i in kept if finger.elastic[i]]
        self.names = ([f"r{i + 1} [m]" for i in self.radius_joints]
                      + [f"k{i + 1} [N m/rad]" for i in self.hinge_joints])
        self.lower = np.array([bounds.radius_m[0]] * len(self.radius_joints)
                              + [bounds.stiffness_Nm_per_rad[0]] * len(self.hinge_joints))
        self.upper = np.array([bounds.radius_m[1]] * len(self.radius_joints)
                              + [bounds.stiffness_Nm_per_rad[1]] * len(self.hinge_joints))
        self.initial = np.concatenate([finger.pulley_radii_m[self.radius_joints],
                                       finger.stiffness_Nm_per_rad[self.hinge_joints]])

    def finger_of(self, theta: np.ndarray) -> Finger:
        radii, stiffness = self.finger.pulley_radii_m.copy(), self.finger.stiffness_Nm_per_rad.copy()
        radii[self.radius_joints] = theta[:len(self.radius_joints)]
        stiffness[self.hinge_joints] = theta[len(self.radius_joints):]
        return dataclasses.replace(self.finger, pulley_radii_m=radii, stiffness_Nm_per_rad=stiffness)


def stable_area(finger: Finger, sets, weights, tendon_N: float, reduction: str, resolution: int,
                soft: bool = False) -> float:
    """Weighted stable area over the pip-dip plane (soft: the sigmoid surrogate)."""
    plane = pip_dip_plane(finger, resolution)
    total = 0.0
    for contacts, weight in zip(sets, weights):
        item = region(finger, contacts, tendon_N, reduction, plane)
        if soft:
            margin = np.nan_to_num(item.margin_N, nan=-1.0)
            value = float(np.sum(plane.node_weights * expit(margin / SOFT_MARGIN_N))) * plane.cell_area
        else:
            value = item.stable_area
        total += weight * value
    return total


def design_finger(finger: Finger, *, sets=((2, 6, 7),), weights=None, tendon_N: float = 5.0,
                  reduction: str = "elastic", bounds: Bounds = Bounds(), starts: int = 4, resolution: int = 41,
                  final_resolution: int = 201, max_evaluations: int = 400, seed: int = 0,
                  progress: bool = True) -> DesignResult:
    """Multi-start search of the design maximising the (weighted) stable area (``progress``: a line per start)."""
    bounds.check()
    valid = one_contact_per_phalanx(finger)
    sets = [validate_contacts(finger, s) for s in sets]
    unknown = [s for s in sets if s not in valid]
    if unknown or not sets:
        raise InputError(f"unknown contact set(s) {unknown or sets}: use one link of each phalanx, e.g. 2,6,7")
    weights = [1.0] * len(sets) if weights is None else [float(w) for w in weights]
    if len(weights) != len(sets) or any(not np.isfinite(w) or w < 0 for w in weights) or sum(weights) == 0:
        raise InputError("give one finite, non-negative weight per set, not all zero")
    if starts < 1:
        raise InputError(f"starts must be >= 1, got {starts}")
    space = _Design(finger, bounds, sets, reduction)
    rng = np.random.default_rng(seed)
    # The current design (clipped into the bounds) first, then random designs (log-uniform).
    seeds = [np.clip(space.initial, space.lower, space.upper)]
    seeds += [np.exp(rng.uniform(np.log(space.lower), np.log(space.upper))) for _ in range(starts - 1)]

    def objective(theta):
        theta = np.clip(theta, space.lower, space.upper)
        return -stable_area(space.finger_of(theta), sets, weights, tendon_N, reduction, resolution, soft=True)

    results = []
    for index, start in enumerate(track(seeds, total=len(seeds), description="design", unit="start",
                                        enabled=progress)):
        solution = minimize(objective, start, method="Powell",
                            bounds=list(zip(space.lower, space.upper)),
                            options={"maxfev": max_evaluations, "xtol": 1e-4, "ftol": 1e-6})
        theta = np.clip(solution.x, space.lower, space.upper)
        area = stable_area(space.finger_of(theta), sets, weights, tendon_N, reduction, final_resolution)
        results.append({"start": index, "from": "current design" if index == 0 else "random",
                        "area": area, "evaluations": int(solution.nfev), "theta": theta})
    best = max(results, key=lambda r: r["area"])
    theta = best["theta"]
    before = stable_area(finger, sets, weights, tendon_N, reduction, final_resolution)
    sensitivity = {}
    for i, name in enumerate(space.names):
        up, down = theta.copy(), theta.copy()
        up[i] = min(theta[i] * 1.05, space.upper[i])
        down[i] = max(theta[i] * 0.95, space.lower[i])
        area_up = stable_area(space.finger_of(up), sets, weights, tendon_N, reduction, final_resolution)
        area_down = stable_area(space.finger_of(down), sets, weights, tendon_N, reduction, final_resolution)
        span = (up[i] - down[i]) / theta[i]
        sensitivity[name] = float((area_up - area_down) / span * 0.05) if span > 0 else 0.0
    return DesignResult(
        names=space.names, initial=space.initial, best=theta, area_before=before, area_after=best["area"],
        starts=[{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()} for r in results],
        sensitivity=sensitivity, finger_before=finger, finger_after=space.finger_of(theta), sets=sets,
        weights=weights, tendon_N=float(tendon_N), reduction=reduction, units="rad^2",
    )
