r"""Friction study: how Coulomb friction changes the placement maps, and the error of the article's fixed ratio.

For cylinders of D = 60 mm and the article's 84 mm on a grid of placements
(the ranges of `drake_hand.studies.placement`), the finger closes from open to
T (5 N) under three friction models at each friction coefficient mu of the study
(0, 0.3, 0.8):

* Coulomb friction, |f_t| <= mu f_n, |tau_roll| <= eta f_n: the quasi-static
  closing of `drake_hand.physics.quasistatic.finger` (one solver per worker process and
  (D, mu), moved from placement to placement), the reference here;
* the article's fixed ratio, f_t = mu f_n along +x_j (its direction assumed), in
  the equilibrium solver (`drake_hand.physics.statics.equilibrium`, ``friction="fixed"``);
  at mu = 0 it is the frictionless equilibrium, which the Coulomb closing at mu = 0
  must reproduce (a check of the two solvers on the same placements).

eta: the article gives no value (it neglects mu and eta, J = J1), so the study
uses eta = 0 (`ETA_m`); the fixed-ratio equilibrium has no rolling term either.
The dynamic simulation is not a reference here: with friction SAP creeps and
does not come to rest (`drake_hand.physics.simulation.sap`).

Per placement and model the data keep the links touched with their normal and
tangential forces (and, for Coulomb, each contact's mode). `summarize_friction`
turns them into the study's numbers, from the data alone:

* per mu, for Coulomb friction against mu = 0: at how many placements the contact
  set changes, and the relative force change
  max_j |f_j(mu) - f_j(0)| / max_j f_j(0) over the union of the touched links
  (a link that is not touched has f = 0), median and max over the placements
  where mu = 0 touches;
* per mu, the fixed ratio against Coulomb friction at the same mu: how often the
  contact set differs, and the relative force error
  max_j |f_j,fixed - f_j,Coulomb| / max_j f_j,Coulomb likewise;
* per mu, the modes of the Coulomb contacts at rest (sticking / sliding), how many
  are at their cone's edge (|f_t| >= (1 - `EDGE_REL`) mu f_n) and the largest
  |f_t| / (mu f_n) (<= 1: inside the cones).

A closing that fails (a program the solver refuses, or one that never comes to
rest) is recorded with its error and left out of every comparison it belongs to.
The study writes ``friction.json`` (settings, every placement, the summary).
Cost: about 0.4 s of CPU per placement for its six closings (two models, three mu)
(306 placements on the default 17 x 9 grids: ~2 min of CPU, ~1 min on 2 cores).

The other studies' friction option goes through two helpers here:
`coulomb_parameters` (``friction="cone"`` with mu and eta: the Coulomb closing's
parameters; ``"fixed"``: the equilibrium solver, mu its ratio) and `coulomb_ramp`
(one Coulomb closing read at equally spaced tensions: the tendon sweep, the
closing recordings).
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np

from drake_hand.article import RECOMMENDED_SET, SEC41_FINAL_N, SEC52_DIAMETER_m
from drake_hand.errors import DrakeHandError, InputError, SolverError
from drake_hand.output import contact_label, write_json_atomic
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import Finger, check_tendon_N
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.executor import Executor, LocalPool, run_all, worker_cache
from drake_hand.studies.placement import PLACEMENT_HEIGHT_m, PLACEMENT_X_m, PlacementGrid

# The study's friction coefficients: frictionless, and two of the range of rubber pads.
MUS = (0.0, 0.3, 0.8)
# Rolling resistance: the article gives no value (it neglects mu and eta), so none (m).
ETA_m = 0.0
FRICTION_FILE = "friction.json"
# A Coulomb contact is at its cone's edge (at impending slip) when |f_t| >= (1 - EDGE_REL) mu f_n.
EDGE_REL = 1e-3


@dataclasses.dataclass(frozen=True)
class FrictionSettings:
    """What the friction study computes.

    Args:
        mus: friction coefficients (the first must be 0: the reference of the changes).
        eta_m: rolling resistance of the Coulomb closing (m).
        diameters_m: the cylinders.
        tendon_N: the final tendon force of every closing.
        x_points, height_points: the placement grid over the map ranges (x along the
            finger, height of the cylinder's lowest point above the palmar surface).
        steps: ramp steps of the Coulomb closing (the answer moves by ~1 % between 40 and 320).
    """

    mus: tuple[float, ...] = MUS
    eta_m: float = ETA_m
    diameters_m: tuple[float, ...] = (0.06, SEC52_DIAMETER_m)
    tendon_N: float = SEC41_FINAL_N
    x_points: int = 17
    height_points: int = 9
    steps: int = 40

    @classmethod
    def quick(cls) -> FrictionSettings:
        return cls(x_points=5, height_points=3)

    def __post_init__(self) -> None:
        mus = [float(mu) for mu in self.mus]
        if not mus or mus[0] != 0.0 or any(not np.isfinite(mu) or mu < 0 for mu in mus):
            raise InputError(f"the friction study needs mu = 0 first and finite mu >= 0, got {list(self.mus)}")
        if not np.isfinite(self.eta_m) or self.eta_m < 0:
            raise InputError(f"eta must be a finite number >= 0 (m), got {self.eta_m}")
        if self.x_points < 1 or self.height_points < 1:
            raise InputError("the friction study's grid needs at least one point per axis")
        check_tendon_N(self.tendon_N)


# The sweeps' Coulomb closings (maps, studies, plans): 40 ramp steps, each the exact Coulomb step in
# its modes, not refined per point; against an independent converged closing 0-1.5 % of the largest
# force on four finger closings (7 % on one at mu 0.8), where the refined default is within 1 %.
SWEEP_STEPS = 40


def coulomb_parameters(friction: str, mu: float = 0.0, eta_m: float = 0.0, *, steps: int = SWEEP_STEPS):
    """The studies' friction option: `QuasistaticParameters` of the Coulomb closing for ``cone`` (``steps``
    corrected ramp steps, not refined); None for ``fixed`` (the equilibrium solver, ``mu`` its fixed
    ratio; mu = 0 is the frictionless closing)."""
    from drake_hand.physics.geometry.contact import FRICTION_MODES
    from drake_hand.physics.quasistatic.finger import QuasistaticParameters

    if friction not in FRICTION_MODES:
        raise InputError(f"unknown friction {friction!r}: use one of {', '.join(FRICTION_MODES)}")
    parameters = QuasistaticParameters(mu=mu, eta_m=eta_m, steps=steps, tolerance=None)  # checks mu and eta
    if friction == "fixed":
        if eta_m:
            raise InputError("rolling resistance (eta) needs friction 'cone', the quasi-static Coulomb closing")
        return None
    return parameters


def coulomb_ramp(cylinders, tensions: np.ndarray, parameters, *, model: str, q_start: np.ndarray | None = None):
    """One quasi-static Coulomb closing through equally spaced ``tensions`` (N, increasing), read at each.

    The ramp runs from tensions[0] (at ``q_start``, the open finger by default, touching nothing) to
    tensions[-1] with a whole number of steps per interval (at least ``parameters.steps`` in all); the last
    program of a ramp step is the state at its tension, the last of all the rest state. Returns the
    (q, loaded contacts) at every tension and the closing's result.
    """
    from drake_hand.physics.quasistatic.finger import QuasistaticSolver

    tensions = np.asarray(tensions, dtype=float)
    if len(tensions) < 2 or np.any(np.diff(tensions) <= 0):
        raise InputError("the Coulomb ramp needs at least two increasing tensions")
    per_interval = max(1, math.ceil(parameters.steps / (len(tensions) - 1)))
    parameters = dataclasses.replace(parameters, steps=per_interval * (len(tensions) - 1))
    solver = QuasistaticSolver(cylinders, parameters, model=model)
    q0 = np.zeros(solver.finger.num_links) if q_start is None else np.asarray(q_start, dtype=float)
    result = solver.close(float(tensions[-1]), start=float(tensions[0]), q_start=q0)
    # The last step at a ramp step's tension ends it (the solver's steps between events stop at
    # tensions between the ramp's too; its ramp tensions are computed as here, to the last bit).
    history = result.history
    start, end = float(tensions[0]), float(tensions[-1])
    last = {step.tendon_N: k for k, step in enumerate(history)}
    ends = [last.get(start + (end - start) * k / parameters.steps) for k in range(1, parameters.steps + 1)]
    if None in ends:
        raise SolverError(f"the Coulomb closing reached {parameters.steps - ends.count(None)} of its "
                          f"{parameters.steps} ramp tensions")
    states = [(q0.copy(), ())]
    for k in range(1, len(tensions)):
        step = history[ends[k * per_interval - 1]]
        states.append((step.q_rad.copy(), tuple(c for c in step.contacts if c.mode != "separated")))
    return states, result


def friction_grid(diameter_m: float, settings: FrictionSettings) -> PlacementGrid:
    """``x_points`` x ``height_points`` placements over the placement map's ranges."""
    return PlacementGrid(diameter_m, np.linspace(*PLACEMENT_X_m, settings.x_points),
                         np.linspace(*PLACEMENT_HEIGHT_m, settings.height_points))


def _coulomb(finger: Finger, cylinder: Cylinder, tendon_N: float, mu: float, eta_m: float, steps: int) -> dict:
    from drake_hand.physics.quasistatic.finger import QuasistaticSolver

    # One solver per worker process and (model, D, mu, eta, steps), moved from point to point.
    solver = worker_cache(("friction closing", finger.model, cylinder.diameter_m, mu, eta_m, steps),
                          lambda: QuasistaticSolver([cylinder], coulomb_parameters("cone", mu, eta_m, steps=steps),
                                                    model=finger.model))
    solver.move_objects([cylinder])
    loaded = [c for c in solver.close(tendon_N).contacts if c.mode != "separated"]
    record = _record(loaded)
    record["modes"] = [c.mode for c in sorted(loaded, key=lambda c: c.link)]
    # |f_t| / (mu f_n) of every contact: <= 1 inside the cone (0 without friction).
    record["cone_ratio"] = [abs(c.tangential_force_N) / (mu * c.normal_force_N) if mu > 0 else 0.0
                            for c in sorted(loaded, key=lambda c: c.link)]
    return record


def _fixed(finger: Finger, cylinder: Cylinder, tendon_N: float, mu: float) -> dict:
    return _record(solve_equilibrium(finger, [cylinder], tendon_N, mu=mu, friction="fixed").contacts)


def _record(contacts) -> dict:
    """Links touched (sorted) with their normal and tangential forces (summed per link)."""
    links = sorted({c.link for c in contacts})
    return {
        "contacts": links,
        "normal_N": [float(sum(c.normal_force_N for c in contacts if c.link == link)) for link in links],
        "tangential_N": [float(sum(c.tangential_force_N for c in contacts if c.link == link)) for link in links],
        "error": "",
    }


def _failed(error: DrakeHandError) -> dict:
    return {"contacts": [], "normal_N": [], "tangential_N": [], "error": str(error).splitlines()[0]}


def friction_point(finger: Finger, task: dict) -> dict:
    """One placement: the Coulomb closing and the fixed-ratio equilibrium at every mu of the task."""
    cylinder = Cylinder(task["diameter_m"], tuple(task["center_m"]))
    coulomb, fixed = [], []
    for mu in task["mus"]:
        for records, solve in ((coulomb, lambda mu=mu: _coulomb(finger, cylinder, task["tendon_N"], mu,
                                                                task["eta_m"], task["steps"])),
                               (fixed, lambda mu=mu: _fixed(finger, cylinder, task["tendon_N"], mu))):
            try:
                records.append(solve())
            except DrakeHandError as error:
                records.append(_failed(error))
    return {"x_m": task["x_m"], "height_m": task["height_m"], "center_m": list(task["center_m"]),
            "coulomb": coulomb, "fixed": fixed}


def friction_study(finger: Finger, out_dir: str | os.PathLike, settings: FrictionSettings | None = None, *,
                   executor: Executor | None = None, workers: int | None = None, progress: bool = True) -> dict:
    """Every placement of every cylinder under every friction model, on ``executor``
    (`drake_hand.studies.executor`; default: the local pool of ``workers`` processes); writes ``friction.json``."""
    settings = settings or FrictionSettings()
    if finger.model is None:
        raise InputError("the friction study's Coulomb closing needs a finger loaded from its SDF (finger.model)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    grids = [friction_grid(diameter, settings) for diameter in settings.diameters_m]
    tasks = [{"x_m": float(x), "height_m": float(h), "center_m": grid.center(finger, x, h),
              "diameter_m": float(grid.diameter_m), "tendon_N": float(settings.tendon_N),
              "mus": [float(mu) for mu in settings.mus], "eta_m": float(settings.eta_m), "steps": settings.steps}
             for grid in grids for h in grid.height_m for x in grid.x_m]
    # One run for every cylinder (results in task order).
    points = iter(run_all(executor or LocalPool(workers), friction_point, finger, tasks, description="friction study",
                          unit="point", progress=progress))
    diameters = [{"diameter_m": float(grid.diameter_m), "x_m": [float(v) for v in grid.x_m],
                  "height_m": [float(v) for v in grid.height_m],
                  "points": [next(points) for _ in range(len(grid.x_m) * len(grid.height_m))]} for grid in grids]
    data = {
        "settings": {**dataclasses.asdict(settings), "model": finger.model,
                     "eta_source": "the article gives no value; it neglects μ and η",
                     "reference": "coulomb (quasi-static closing)",
                     "recommended_set": list(RECOMMENDED_SET)},
        "diameters": diameters,
    }
    data["summary"] = summarize_friction(data)
    write_json_atomic(out / FRICTION_FILE, data)
    return data


# -- the numbers of the study, from its data ----------------------------------------------------------


def relative_force_difference(record: dict, reference: dict) -> float | None:
    """max_j |f_j - f_j,ref| / max_j f_j,ref over the union of touched links (None: the reference touches nothing)."""
    ref = dict(zip(reference["contacts"], reference["normal_N"]))
    other = dict(zip(record["contacts"], record["normal_N"]))
    largest = max(ref.values(), default=0.0)
    if largest <= 0:
        return None
    links = set(ref) | set(other)
    return max(abs(other.get(link, 0.0) - ref.get(link, 0.0)) for link in links) / largest


def _compare(pairs: list[tuple[dict, dict]]) -> dict:
    """Contact-set differences and relative force differences of (record, reference) pairs, both valid."""
    valid = [(a, b) for a, b in pairs if not a["error"] and not b["error"]]
    differs = [a["contacts"] != b["contacts"] for a, b in valid]
    errors = [e for e in (relative_force_difference(a, b) for a, b in valid) if e is not None]
    return {
        "compared": len(valid),
        "set_differs": int(sum(differs)),
        "set_differs_rate": float(np.mean(differs)) if differs else None,
        "force_compared": len(errors),
        "median_force_rel": float(np.median(errors)) if errors else None,
        "max_force_rel": float(np.max(errors)) if errors else None,
    }


def _summary_of(points: list[dict], mus: list[float], recommended: list[int]) -> list[dict]:
    rows = []
    for k, mu in enumerate(mus):
        coulomb = [p["coulomb"][k] for p in points]
        valid = [r for r in coulomb if not r["error"]]
        labels: dict[str, int] = {}
        for record in valid:
            label = contact_label(tuple(record["contacts"])) if record["contacts"] else "none"
            labels[label] = labels.get(label, 0) + 1
        modes = [mode for r in valid for mode in r.get("modes", [])]
        ratios = [ratio for r in valid for ratio in r.get("cone_ratio", [])]
        rows.append({
            "mu": float(mu),
            "positions": len(points),
            "coulomb_failed": len(points) - len(valid),
            "fixed_failed": sum(1 for p in points if p["fixed"][k]["error"]),
            "contact_sets": dict(sorted(labels.items(), key=lambda item: -item[1])),
            "recommended_reached": sum(1 for r in valid if r["contacts"] == recommended),
            "sticking": modes.count("sticking"),
            "sliding": modes.count("sliding"),
            "at_cone_edge": sum(1 for ratio in ratios if ratio >= 1.0 - EDGE_REL),
            "max_cone_ratio": max(ratios, default=0.0),
            "coulomb_vs_mu0": _compare([(p["coulomb"][k], p["coulomb"][0]) for p in points]),
            "fixed_vs_coulomb": _compare([(p["fixed"][k], p["coulomb"][k]) for p in points]),
        })
    return rows


def summarize_friction(data: dict) -> dict:
    """Per mu, over every cylinder and per cylinder: the numbers of the module docstring."""
    mus = [float(mu) for mu in data["settings"]["mus"]]
    recommended = list(data["settings"]["recommended_set"])
    every = [p for d in data["diameters"] for p in d["points"]]
    return {"by_mu": _summary_of(every, mus, recommended),
            "by_diameter": [{"diameter_m": d["diameter_m"], "by_mu": _summary_of(d["points"], mus, recommended)}
                            for d in data["diameters"]]}
