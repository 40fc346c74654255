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
result, not only the best. The starts are independent tasks of
`drake_hand.studies.executor` (the local pool, or a Dask cluster). The reported areas are the true (counted) ones on
a fine grid, before and after; the sensitivity is the change of the area per
+-5 % change of each parameter at the optimum.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit

from drake_hand.errors import InputError
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.statics.closed_form import active_joints, one_contact_per_phalanx, validate_contacts
from drake_hand.studies.executor import Executor, run_all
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


def _run_start(finger: Finger, task: dict) -> dict:
    """One start of the multi-start search (a task of the executor): Powell from ``task["theta"]``."""
    sets, weights = [tuple(s) for s in task["sets"]], task["weights"]
    tendon_N, reduction, resolution = task["tendon_N"], task["reduction"], task["resolution"]
    space = _Design(finger, Bounds(*(tuple(b) for b in task["bounds"])), sets, reduction)

    def objective(theta):
        theta = np.clip(theta, space.lower, space.upper)
        return -stable_area(space.finger_of(theta), sets, weights, tendon_N, reduction, resolution, soft=True)

    solution = minimize(objective, np.asarray(task["theta"]), method="Powell",
                        bounds=list(zip(space.lower, space.upper)),
                        options={"maxfev": task["max_evaluations"], "xtol": 1e-4, "ftol": 1e-6})
    theta = np.clip(solution.x, space.lower, space.upper)
    area = stable_area(space.finger_of(theta), sets, weights, tendon_N, reduction, task["final_resolution"])
    return {"area": area, "evaluations": int(solution.nfev), "theta": theta}


def design_finger(finger: Finger, *, sets=((2, 6, 7),), weights=None, tendon_N: float = 5.0,
                  reduction: str = "elastic", bounds: Bounds = Bounds(), starts: int = 4, resolution: int = 41,
                  final_resolution: int = 201, max_evaluations: int = 400, seed: int = 0,
                  executor: Executor | None = None, progress: bool = True) -> DesignResult:
    """Multi-start search of the design maximising the (weighted) stable area; the starts run on
    ``executor`` (default: the local pool on every core)."""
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

    common = {"sets": [list(s) for s in sets], "weights": weights, "tendon_N": float(tendon_N),
              "reduction": reduction, "bounds": [list(bounds.radius_m), list(bounds.stiffness_Nm_per_rad)],
              "resolution": resolution, "final_resolution": final_resolution, "max_evaluations": max_evaluations}
    outcomes = run_all(executor, _run_start, finger, [{**common, "theta": start.tolist()} for start in seeds],
                       description="design", unit="start", progress=progress)
    results = [{"start": index, "from": "current design" if index == 0 else "random", **outcome}
               for index, outcome in enumerate(outcomes)]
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


# -- reachability: how often does the closing end in a target set? ----------------------------------

# A contact counts as pressed at this normal force or more (N): a link the closing leaves touching
# with less is not "holding" (the solvers' own thresholds, ~1e-6 N, only tell touching from not).
PRESSED_N = 1e-3


@dataclasses.dataclass(frozen=True)
class Reachability:
    """How often the closing from open ends in each target set, per cylinder diameter.

    Args:
        model: the finger model the closings ran on.
        targets: the contact sets scored.
        diameters_m: the cylinder diameters.
        placements: (x, height) of the grid, the same for every diameter (`PlacementGrid`).
        reached: per diameter, per placement, the contact set the closing ended in with every
            contact pressed (>= PRESSED_N), () for none, None where the closing failed.
        mu: the Coulomb friction of the closing (0: the frictionless equilibrium).
        tendon_N: the final tension.
    """

    model: str
    targets: tuple[tuple[int, ...], ...]
    diameters_m: tuple[float, ...]
    placements: tuple[tuple[float, float], ...]
    reached: tuple[tuple[tuple[int, ...] | None, ...], ...]
    mu: float
    tendon_N: float

    def fraction(self, target, diameter_index: int | None = None) -> float:
        """Share of the placements (of one diameter, or of all) that end in ``target``."""
        target = tuple(target)
        rows = self.reached if diameter_index is None else (self.reached[diameter_index],)
        total = sum(len(row) for row in rows)
        return sum(1 for row in rows for sets in row if sets == target) / total if total else 0.0

    def score(self) -> float:
        """The objective: the mean over targets of the reachable fraction over all diameters."""
        return float(np.mean([self.fraction(target) for target in self.targets]))

    def as_dict(self) -> dict:
        return {
            "model": self.model, "mu": self.mu, "tendon_N": self.tendon_N, "pressed_N": PRESSED_N,
            "placements_per_diameter": len(self.placements),
            "fraction": {"{" + ",".join(map(str, t)) + "}": {
                f"{1e3 * d:g} mm": self.fraction(t, k) for k, d in enumerate(self.diameters_m)}
                for t in self.targets},
            "score": self.score(),
        }


def _pressed_set(forces_by_link: dict[int, float]) -> tuple[int, ...]:
    """The contact set of a closing when every contact is pressed, else () (a touching, unpressed link)."""
    if any(force < PRESSED_N for force in forces_by_link.values()):
        return ()
    return tuple(sorted(forces_by_link))


def reachability(model: str, targets=((1, 6, 7), (2, 6, 7)), diameters_m=(0.05, 0.06, 0.07, 0.084), *,
                 tendon_N: float = 5.0, mu: float = 0.8, grid_size: tuple[int, int] = (9, 5),
                 box: tuple[tuple[float, float], tuple[float, float]] | None = None,
                 steps: int = 20) -> Reachability:
    """The reachability objective: closings from open on a placement grid, for every diameter.

    Each diameter's placements are the `placement_box` (centre x, height of the cylinder's lowest
    point above the palmar surface) on a ``grid_size`` = (nx, nh) grid. With ``mu > 0`` each
    ``box`` = ((x_min, x_max), (h_min, h_max)) narrows the grid (default: `placement_box`'s
    ranges, `drake_hand.studies.placement.PLACEMENT_X_m` and ``PLACEMENT_HEIGHT_m``). With ``mu > 0`` each
    closing is the quasi-static Coulomb closing (`quasistatic_closing`, tension ramped in
    ``steps``), with ``mu = 0`` the frictionless equilibrium (`solve_equilibrium`). ``model``
    is a ``package://`` URL or a path (candidate fingers are written by
    `drake_hand.physics.model.finger_spec.write_finger_model`).
    """
    from drake_hand.errors import DrakeHandError
    from drake_hand.physics.geometry.objects import Cylinder
    from drake_hand.physics.model.finger import check_tendon_N, load_finger
    from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver
    from drake_hand.physics.statics.equilibrium import solve_equilibrium
    from drake_hand.studies.placement import PLACEMENT_HEIGHT_m, PLACEMENT_X_m, PlacementGrid

    tendon_N = check_tendon_N(tendon_N)
    if not math.isfinite(mu) or mu < 0:
        raise InputError(f"mu must be finite and >= 0, got {mu}")
    if len(grid_size) != 2 or min(grid_size) < 1:
        raise InputError(f"grid_size must be two counts >= 1, got {grid_size}")
    finger = load_finger(model)
    targets = tuple(validate_contacts(finger, t) for t in targets)
    diameters = tuple(float(d) for d in diameters_m)
    if not diameters or not all(math.isfinite(d) and d > 0 for d in diameters):
        raise InputError(f"diameters must be positive numbers of m, got {diameters_m}")
    x_range, height_range = box or (PLACEMENT_X_m, PLACEMENT_HEIGHT_m)
    if not (len(x_range) == 2 and len(height_range) == 2 and x_range[0] <= x_range[1]
            and 0 < height_range[0] <= height_range[1]):
        raise InputError(f"box must be ((x_min, x_max), (h_min, h_max)) with 0 < h_min, got {box}")
    xs, heights = np.linspace(*x_range, grid_size[0]), np.linspace(*height_range, grid_size[1])
    placements = tuple((float(x), float(h)) for h in heights for x in xs)
    reached = []
    for diameter in diameters:
        grid = PlacementGrid(diameter, xs, heights)
        cylinders = [Cylinder(diameter, grid.center(finger, x, h)) for x, h in placements]
        row: list[tuple[int, ...] | None] = []
        solver = None
        for cylinder in cylinders:
            try:
                if mu > 0:
                    if solver is None:
                        solver = QuasistaticSolver([cylinder],
                                                   QuasistaticParameters(mu=mu, steps=steps, tolerance=None),
                                                   model=model)
                    else:
                        solver.move_objects([cylinder])
                    forces = solver.close(tendon_N).forces_by_link()
                else:
                    forces = solve_equilibrium(finger, [cylinder], tendon_N).forces_by_link()
            except DrakeHandError:
                row.append(None)
                continue
            row.append(_pressed_set(forces))
        reached.append(tuple(row))
    return Reachability(model=str(model), targets=targets, diameters_m=diameters, placements=placements,
                        reached=tuple(reached), mu=float(mu), tendon_N=tendon_N)
