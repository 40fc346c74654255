r"""Calibration of a finger to what the article measured, in the full closing (every joint free).

The fit targets are the article's *measurements* (§5), each reproduced by the frictional
quasi-static closing (`drake_hand.physics.quasistatic.finger`: every joint free, the joint limits
kept), never a locked-joint reading:

1. §5.1 / Fig. 5, the pair agreement. A stiff sensor pin sits under one link at a time at
   mid-link, where the freely closing finger first reaches it at T_on = 3.5 N
   (`drake_hand.studies.sweep.onset_cylinder`); the tendon then rises to T = 5 N with the
   probe's friction `FIT_SENSOR_MU` (a probe that slides; a sticking one leaves link 1's
   force undetermined, see the constant). The sensor
   reads the whole force on its pin, whichever link presses it (a six-axis sensor does not
   know which link touches it),

       s_j(T) = sum over the contacts c on the pin of lambda_c(T).                   (1)

   The article pairs the links (1, 5), (2, 3), (4, 6) (its Fig. 3 pairing) and reports the
   mean absolute difference of each pair's curves, d = 0.09, 0.03, 0.12 N, the curves
   shifted to a common onset. Our model's discrepancy over the ramp's tensions T_k >= T_on,

       d_ab = mean_k |s_a(T_k) - s_b(T_k)|,      residual e_ab = d_ab - d_ab^article.  (2)

2. §5.2 / Fig. 7, the observations: sensors on links {1, 6, 7} or {2, 6, 7} and cylinders of
   D = 50, 60, 70, 84 mm placed against them; which instrumented links read force. A
   placement (x, h) of the search box (centre x, lowest point h above the palmar face) is a
   set-up of the sensors {a, 6, 7} when, closed from open with rubber-pad friction
   `RUBBER_MU`, at the closing's rest pose the link of each phalanx nearest the cylinder is
   a, 6 and 7 (the cylinder faces the sensors). Its margin
   (N; >= 0: the observation holds), with F the rest forces, P the largest force of the
   closing's history and p the sensor threshold `SENSOR_PRESSED_N`:

       {2, 6, 7}:            m = min(F_2, F_6, F_7) - p                               (3)
       {1, 6, 7}, D < 84 mm: m = min(F_1 - p, F_7 - p, p - F_6)                       (4)
       {1, 6, 7}, D = 84 mm: m = min(P_1 - p, p - F_1, F_7 - p, p - F_6)              (5)

   (5) is "link 1 became ineffective as the grasp advanced, enveloping solely through
   link 7": link 1 read force once and none at rest. Per (sensors, D) the margin is the best
   over the set-ups of the grid, and the share is the fraction of the box's placements that
   show the observation.

The parameters are the pulley radii (r_2 = r_3 = r_4, one pulley size along the proximal
flexible segment) and the three hinge stiffnesses, inside `BOUNDS` (moment arms inside the
finger, r_i < d; hinges from a tenth to three times the default finger's); lengths, section
and PRB beam stay the spec's (chosen by the tangent geometry of models/README.md). The cost

    J = sum_pairs (e_ab / s)^2 + sum_(sensors, D) (max(min(0, m), -c) / s)^2,          (6)

with s = 10 mN and a cap c = `MISS_CAP_N` = 0.5 N (an observation missed by more counts as much
as one missed by 0.5 N: otherwise one far-off observation, a link pressed by several newtons,
outweighs every other target), is minimised by Nelder-Mead in log-parameters (the margins are piecewise smooth: a grid
placement changes set-up where the contact set changes, so no gradient is used). A
candidate on which some link has no Fig. 5 pin at the onset (`pins_reachable`) scores
`INFEASIBLE_COST`.

The article's §4.1 values (f1 = f5 = 0.94, f4 = f6 = 1.78, f7 = 0.68 N) are outputs of its
model with the proximal joints locked at the onset posture, f_j = (T - T_on) r_j / (l_j / 2)
(the ``contact`` reading); `sec41_model_reading` evaluates them as a check of that reading,
not a target. In the full closing a single contact on link j rests where every joint i <= j
balances (the tendon moment T r_i against the spring and the contact's normal force f_n and
friction f_t, along the link's tangent t),

    T r_i - k_i (q_i - q0_i) = f_n ell_ji - f_t m_ji,   ell_ji = (p - O_i) x n,  m_ji = (p - O_i) x t,   (7)

so the soft MCP bounds every contact beyond it, f_n <= (T r_1 - k_1 q_1) / (ell_j1 - mu |m_j1|)
(friction at its cone's edge; f_n = (T r_1 - k_1 q_1) / ell_j1 without friction): with q_1 held
near its onset value T_on r_1 / k_1 by the pin, f_n ~ (T - T_on) r_1 / ell_j1 whatever the
link's own pulley. `joint_bounds` evaluates (7) at the §5.1 pins' rest states.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from drake_hand.article import (
    SEC41_FINAL_N,
    SEC41_MODEL_FORCES_N,
    SEC41_ONSET_N,
    SEC41_PAIRS,
    SEC51_PAIR_DISCREPANCY_N,
    SEC52_DIAMETER_m,
)
from drake_hand.errors import DrakeHandError, InputError
from drake_hand.physics.geometry.contact import contact_tangent, forces_by_link
from drake_hand.physics.geometry.objects import Cylinder, face_gaps
from drake_hand.physics.model.finger import Finger, load_finger
from drake_hand.physics.model.finger_spec import FingerSpec, write_finger_model
from drake_hand.physics.model.kinematics import chain_pose
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver
from drake_hand.physics.statics.equilibrium import free_closing_within_limits
from drake_hand.studies.experiments import PRESSED_N, RUBBER_PAD_MU, PIN_DIAMETER_m
from drake_hand.studies.placement import PlacementGrid
from drake_hand.studies.sweep import onset_cylinder

# The article's cylinder sizes (§5.2: several diameters, 84 mm named).
ARTICLE_DIAMETERS_m = (0.05, 0.06, 0.07, SEC52_DIAMETER_m)
# The two sensor layouts of §5.2.
SENSOR_SETS = ((1, 6, 7), (2, 6, 7))
# §5.2's sensors (IMS-C10A thin films, 0-10 N) "read force" above the experiments' threshold,
# 0.05 N (0.5 % of their range); far above the closing's 1e-6 N.
SENSOR_PRESSED_N = PRESSED_N
# Rubber pads on the §5.2 sensors (the experiments' value).
RUBBER_MU = RUBBER_PAD_MU
# The §5.1 probe's friction in the fit: a probe that can slide (dry plastic on metal, ~0.3). With
# a probe that sticks (the experiments' notch, `drake_hand.studies.experiments.SENSOR_MU` = 2) the
# force on link 1's pin is not determined by rigid statics: link 1 hangs on one joint, so one
# equation (the MCP's) holds two unknown force components, and the closing's answer follows its
# regularisation (2.7 N, then 0.13 N, then 2.4 N at consecutive steps on this finger). A sliding
# contact is determined: f_n (ell -+ mu m) = T r_1 - k_1 q_1. The record keeps the value used.
FIT_SENSOR_MU = 0.3
# The closings of the fit take exact Coulomb steps between events over a fixed ramp (the solver's
# default for a frictional tension ramp, without the doubling: 12 and 20 increments agree with the
# converged closing); the record keeps the setting, and its check recomputes with it.
RAMP_METHOD = {"events": True}
# Ramp steps: the §5.1 pins from the onset to the final tension, and each §5.2 closing from open.
SENSOR_STEPS = 12
CLOSING_STEPS = 20
# The search box: cylinder centre x over the proximal phalanx, its lowest point 0.5-8.5 mm above
# the palmar surface, where the closing can touch all three phalanges.
SEARCH_BOX = ((0.0, 0.045), (0.0005, 0.0085))
# The reported grid (2.5 mm x 2 mm) and the fit's coarser one (3.75 mm x 2.67 mm).
SEARCH_GRID = (19, 5)
FIT_GRID = (13, 4)
# Cost (6): residuals in units of 10 mN; a candidate without Fig. 5 pins scores this.
COST_SCALE_N = 0.01
MISS_CAP_N = 0.5
INFEASIBLE_COST = 1e6
# A set-up's margin when the grid holds no set-up of the sensors: twice the threshold below zero.
NO_SETUP_MARGIN_N = -2 * SENSOR_PRESSED_N


@dataclasses.dataclass(frozen=True)
class Bounds:
    """State bounds of the fit (SI).

    Args:
        radius_m: every pulley radius; the upper bound keeps a 0.5 mm wall inside the palmar
            offset d = 8.5 mm of the article finger (a moment arm inside the finger).
        hinge_Nm_per_rad: each hinge stiffness: a tenth to three times the default finger's
            0.025 N m/rad (soft cast hinges; stiffer ones would not close at 5 N).
    """

    radius_m: tuple[float, float] = (0.002, 0.008)
    hinge_Nm_per_rad: tuple[float, float] = (0.0025, 0.075)


BOUNDS = Bounds()
# Where the fitted numbers come from (the spec's ``sources``, rewritten by every fit).
SOURCES = {
    "pulley_radii_m": "fitted with the hinges (tools/calibrate_article_finger.py, optimization/calibration.py) to "
                      "the article's Sec. 5.1 pair agreement and its Sec. 5.2 sensor observations in the full "
                      "closing (every joint free); r2 = r3 = r4 (one pulley size along the flexible segment), each "
                      "2-8 mm, inside the 8.5 mm palmar offset; residuals in models/finger_article.calibration.json",
    "hinge_stiffness_Nm_per_rad": "MCP, PIP, DIP fitted with the pulley radii (the same fit), each 0.0025-0.075 "
                                  "N m/rad (a tenth to three times the default finger's 0.025)",
}
PARAMETER_NAMES = ("r1_m", "r2=r3=r4_m", "r5_m", "r6_m", "r7_m", "k1_Nm_per_rad", "k5_Nm_per_rad", "k7_Nm_per_rad")


def parameters_of(spec: FingerSpec) -> np.ndarray:
    """The fit's parameter vector of ``spec`` (`PARAMETER_NAMES`)."""
    r = spec.pulley_radii_m
    return np.array([r[0], r[3], r[4], r[5], r[6], *spec.hinge_stiffness_Nm_per_rad], float)


def spec_of(spec: FingerSpec, theta) -> FingerSpec:
    """``spec`` with the parameter vector ``theta`` (links 2-4 share one pulley radius)."""
    r1, r_segment, r5, r6, r7, k1, k5, k7 = (float(v) for v in theta)
    return spec.replace(pulley_radii_m=(r1, r_segment, r_segment, r_segment, r5, r6, r7),
                        hinge_stiffness_Nm_per_rad=(k1, k5, k7))


def _bounds_arrays() -> tuple[np.ndarray, np.ndarray]:
    lower = np.array([BOUNDS.radius_m[0]] * 5 + [BOUNDS.hinge_Nm_per_rad[0]] * 3)
    upper = np.array([BOUNDS.radius_m[1]] * 5 + [BOUNDS.hinge_Nm_per_rad[1]] * 3)
    return lower, upper


def _written(spec: FingerSpec, folder: Path, name: str = "candidate") -> str:
    sdf, _ = write_finger_model(spec, folder / f"{name}.sdf")
    return str(sdf)


# -- §4.1: the article's model reading, a check ------------------------------------------------------


def sec41_forces(spec: FingerSpec, tendon_N: float = SEC41_FINAL_N, onset_N: float = SEC41_ONSET_N) -> dict:
    """f_j = (T - T_onset) r_j / (l_j / 2) of every link: the ``contact`` reading at mid-link."""
    return {i + 1: (tendon_N - onset_N) * radius / (0.5 * length)
            for i, (radius, length) in enumerate(zip(spec.pulley_radii_m, spec.link_lengths_m))}


def sec41_model_reading(spec: FingerSpec) -> dict:
    """The §4.1 values as a check of the article's model reading (proximal joints locked at the onset)."""
    model = sec41_forces(spec)
    return {"what": "the article's Sec. 4.1 values are outputs of its model with the proximal joints locked at "
                    "the onset posture (contact reading, f_j = (T - T_on) r_j / (l_j / 2)); a check of that "
                    "reading on this finger, not a fit target",
            "reading": "contact", "tendon_N": SEC41_FINAL_N, "tendon_onset_N": SEC41_ONSET_N,
            "model_N": {str(j): f for j, f in model.items()},
            "article_N": {str(j): f for j, f in SEC41_MODEL_FORCES_N.items() if f is not None},
            "residual_N": {str(j): model[j] - f for j, f in SEC41_MODEL_FORCES_N.items() if f is not None}}


# -- §5.1: the sensor pins ---------------------------------------------------------------------------


def pins_reachable(finger: Finger, pin_diameter_m: float = PIN_DIAMETER_m) -> bool:
    """Fig. 5 is possible: for every link, a pin that link alone touches at mid-link when T = T_onset."""
    try:
        for link in range(1, finger.num_links + 1):
            onset_cylinder(finger, link, SEC41_ONSET_N, pin_diameter_m)
    except InputError:
        return False
    return True


def sensor_reading(finger: Finger, link: int, *, steps: int = SENSOR_STEPS, mu: float = FIT_SENSOR_MU) -> dict:
    """Eq. (1): the pin under ``link`` (Fig. 5), the tendon from T_on to T; the closing's rest states.

    The ramp starts at the onset posture (the free closing up to T_on touches nothing, by the
    pin's placement). Returns the tensions, the pin's force, the links that press it, and the
    rest pose and contacts at the final tension (for Eq. (7)).
    """
    if finger.model is None:
        raise InputError("the sensor pins need a finger loaded from its SDF (finger.model)")
    pin = onset_cylinder(finger, link, SEC41_ONSET_N, PIN_DIAMETER_m)
    parameters = QuasistaticParameters(mu=mu, steps=steps, tolerance=None, **RAMP_METHOD)
    result = QuasistaticSolver([pin], parameters, model=finger.model).close(
        SEC41_FINAL_N, start=SEC41_ONSET_N, q_start=free_closing_within_limits(finger, SEC41_ONSET_N))
    # The state at each ramp tension is the last program at it (steps between events stop in between too).
    tensions = np.linspace(SEC41_ONSET_N, SEC41_FINAL_N, steps + 1)[1:]
    history = [[step for step in result.history if abs(step.tendon_N - tension) <= 1e-9][-1] for tension in tensions]
    touching = sorted({c.link for step in history for c in step.contacts if c.normal_force_N > 0})
    return {"link": link, "pin": pin.as_dict(),
            "tendon_N": [SEC41_ONSET_N] + [float(step.tendon_N) for step in history],
            "force_N": [0.0] + [float(sum(c.normal_force_N for c in step.contacts)) for step in history],  # Eq. (1)
            "pressed_by": touching, "q_rad": [float(v) for v in result.q_rad],
            "contacts": [{"link": c.link, "normal_force_N": c.normal_force_N,
                          "tangential_force_N": c.tangential_force_N, "point_m": list(c.point_m)}
                         for c in result.contacts if c.normal_force_N > 0]}


def sec51_pairs(readings: dict[int, dict]) -> dict:
    """Eq. (2) of every pair: the model's discrepancy, the article's, the residual (N)."""
    pairs = {}
    for a, b in SEC41_PAIRS:
        tension_a, tension_b = np.array(readings[a]["tendon_N"]), np.array(readings[b]["tendon_N"])
        if tension_a.shape != tension_b.shape or not np.allclose(tension_a, tension_b, atol=1e-12):
            raise DrakeHandError(f"the pins of links {a} and {b} were read at different tensions")
        d = float(np.mean(np.abs(np.array(readings[a]["force_N"]) - np.array(readings[b]["force_N"]))))  # Eq. (2)
        article = SEC51_PAIR_DISCREPANCY_N[(a, b)]
        pairs[f"{a},{b}"] = {"model_N": d, "article_N": article, "residual_N": d - article}
    return pairs


def sec51(finger: Finger, *, mu: float = FIT_SENSOR_MU) -> dict:
    """The §5.1 block of the record: every pin's reading (probe friction ``mu``) and the pairs' residuals."""
    readings = {link: sensor_reading(finger, link, mu=mu) for pair in SEC41_PAIRS for link in pair}
    return {"what": "Fig. 5 sensor pins in the full closing (every joint free, limits kept): the pin's force "
                    "whichever link presses it; per pair the mean |difference| of the two curves over the ramp",
            "mu": mu, "pin_diameter_m": PIN_DIAMETER_m, "steps": SENSOR_STEPS, **RAMP_METHOD,
            "readings": {str(link): reading for link, reading in readings.items()}, "pairs": sec51_pairs(readings)}


# -- §5.2: the sensor layouts ------------------------------------------------------------------------


@functools.lru_cache(maxsize=4)
def _finger(model: str) -> Finger:
    return load_finger(model)


def close_placement(task: tuple[str, float, float, float]) -> dict:
    """The frictional closing from open on one placement (model, D, x, h): rest and peak forces, facing links."""
    model, diameter, x, height = task
    finger = _finger(model)
    cylinder = Cylinder(diameter, PlacementGrid(diameter, np.array([x]), np.array([height])).center(finger, x, height))
    row = {"diameter_m": diameter, "x_m": x, "height_m": height, "center_m": list(cylinder.center_m)}
    try:
        parameters = QuasistaticParameters(mu=RUBBER_MU, steps=CLOSING_STEPS, tolerance=None, **RAMP_METHOD)
        result = QuasistaticSolver([cylinder], parameters, model=model).close(SEC41_FINAL_N)
    except DrakeHandError as error:
        return row | {"failed": str(error)}
    peak = {}
    for step in result.history:
        for link, force in forces_by_link([c for c in step.contacts if c.normal_force_N > 0]).items():
            peak[link] = max(peak.get(link, 0.0), force)
    gaps = face_gaps(finger, result.q_rad, [cylinder]).gap_m
    facing = [int(min(members, key=lambda j: gaps[j - 1])) for members in finger.phalanges.values()]
    return row | {"forces_N": {str(k): v for k, v in result.forces_by_link().items()},
                  "peak_N": {str(k): v for k, v in peak.items()}, "facing": facing}


def observation_margin_N(sensors: tuple[int, ...], row: dict) -> float | None:
    """Eqs. (3)-(5) of one closing for the sensor layout ``sensors``; None: not a set-up of it."""
    if "failed" in row or tuple(row["facing"]) != tuple(sensors):
        return None
    final = {link: row["forces_N"].get(str(link), 0.0) for link in sensors}
    p = SENSOR_PRESSED_N
    if sensors[0] == 2:
        return min(final.values()) - p  # Eq. (3)
    if row["diameter_m"] < SEC52_DIAMETER_m - 1e-9:
        return min(final[1] - p, final[7] - p, p - final[6])  # Eq. (4)
    peak_1 = row["peak_N"].get("1", 0.0)
    return min(peak_1 - p, p - final[1], final[7] - p, p - final[6])  # Eq. (5)


def _grid_tasks(model: str, grid: tuple[int, int]) -> list[tuple[str, float, float, float]]:
    xs, hs = np.linspace(*SEARCH_BOX[0], grid[0]), np.linspace(*SEARCH_BOX[1], grid[1])
    return [(model, d, float(x), float(h)) for d in ARTICLE_DIAMETERS_m for h in hs for x in xs]


def sec52_observations(rows: list[dict]) -> dict:
    """Per sensor layout and diameter: the share showing the observation, the best margin and its placement."""
    observations = {}
    for sensors in SENSOR_SETS:
        key = ",".join(map(str, sensors))
        observations[key] = {}
        for diameter in ARTICLE_DIAMETERS_m:
            at = [row for row in rows if row["diameter_m"] == diameter]
            scored = [(observation_margin_N(sensors, row), row) for row in at]
            setups = [(m, row) for m, row in scored if m is not None]
            best = max(setups, key=lambda pair: pair[0]) if setups else None
            observations[key][f"{1e3 * diameter:g} mm"] = {
                "diameter_m": diameter, "placements": len(at), "setups": len(setups),
                "share": sum(m >= 0 for m, _ in setups) / max(len(at), 1),
                "margin_N": best[0] if best else None, "best": best[1] if best else None}
    return observations


def observation_margins(observations: dict) -> dict[str, float]:
    """(sensors, D) -> the margin used by the cost: the best set-up's, `NO_SETUP_MARGIN_N` without one."""
    return {f"{key} at {label}": (entry["margin_N"] if entry["margin_N"] is not None else NO_SETUP_MARGIN_N)
            for key, by_diameter in observations.items() for label, entry in by_diameter.items()}


def sec52(model: str, grid: tuple[int, int] = SEARCH_GRID, *, pool: ProcessPoolExecutor | None = None) -> dict:
    """The §5.2 block of the record on ``grid`` over `SEARCH_BOX` (rows closed in ``pool`` if given)."""
    tasks = _grid_tasks(model, grid)
    rows = list(pool.map(close_placement, tasks, chunksize=4)) if pool else [close_placement(t) for t in tasks]
    return {"what": "Sec. 5.2 sensor layouts: cylinders on the search box closed from open (frictional closing, "
                    "every joint free, limits kept); a placement is a set-up of sensors {a,6,7} when the "
                    "links nearest the cylinder at rest are a, 6, 7; margins of Eqs. (3)-(5)",
            "mu": RUBBER_MU, "tendon_N": SEC41_FINAL_N, "steps": CLOSING_STEPS, **RAMP_METHOD,
            "pressed_N": SENSOR_PRESSED_N,
            "grid": list(grid), "box": [list(v) for v in SEARCH_BOX],
            "observations": sec52_observations(rows)}


# -- the cost and the fit ----------------------------------------------------------------------------


def cost_of(sec51_block: dict, sec52_block: dict) -> tuple[float, dict[str, float]]:
    """Eq. (6) and its residuals (N, before the cap): e of every pair, min(0, m) of every observation."""
    residuals = {f"sec51 {key}": entry["residual_N"] for key, entry in sec51_block["pairs"].items()}
    residuals |= {f"sec52 {key}": min(0.0, m) for key, m in observation_margins(sec52_block["observations"]).items()}
    capped = [max(r, -MISS_CAP_N) if key.startswith("sec52") else r for key, r in residuals.items()]
    return float(sum((r / COST_SCALE_N) ** 2 for r in capped)), residuals  # Eq. (6)


def evaluate(spec: FingerSpec, folder: Path, *, grid: tuple[int, int], pool: ProcessPoolExecutor | None,
             name: str = "candidate") -> dict:
    """One candidate: its model written into ``folder``, the §5.1 and §5.2 blocks, the cost."""
    model = _written(spec, folder, name)
    finger = load_finger(model)
    if not pins_reachable(finger):
        return {"feasible": False, "cost": INFEASIBLE_COST}
    try:
        block51 = sec51(finger)
    except DrakeHandError as error:
        return {"feasible": False, "cost": INFEASIBLE_COST, "failed": str(error)}
    block52 = sec52(model, grid, pool=pool)
    cost, residuals = cost_of(block51, block52)
    return {"feasible": True, "cost": cost, "residuals_N": residuals, "sec51": block51, "sec52": block52}


class _OutOfTime(Exception):
    pass


def fit(spec: FingerSpec, *, evaluations: int = 40, grid: tuple[int, int] = FIT_GRID, workers: int = 2,
        max_seconds: float = math.inf, log=print) -> tuple[FingerSpec, dict]:
    """Minimise Eq. (6) from ``spec`` by Nelder-Mead in log-parameters: at most ``evaluations``
    candidates, and no new one after ``max_seconds`` (the best so far is the answer then).

    Returns the best spec and the fit's record (every candidate's parameters and cost).
    """
    lower, upper = _bounds_arrays()
    theta0 = np.clip(parameters_of(spec), lower, upper)
    history, started = [], time.perf_counter()
    with tempfile.TemporaryDirectory() as folder, ProcessPoolExecutor(max_workers=max(1, workers)) as pool:

        def cost(u: np.ndarray) -> float:
            theta = theta0 * np.exp(u)
            if np.any(theta < lower * (1 - 1e-12)) or np.any(theta > upper * (1 + 1e-12)):
                return INFEASIBLE_COST * (1 + float(np.sum(np.abs(u))))
            key = tuple(np.round(theta, 12))
            if time.perf_counter() - started > max_seconds:
                raise _OutOfTime
            cached = next((h for h in history if h["key"] == key), None)
            if cached is not None:
                return cached["cost"]
            result = evaluate(spec_of(spec, theta), Path(folder), grid=grid, pool=pool, name=f"c{len(history)}")
            history.append({"key": key, "parameters": [float(v) for v in theta], "cost": result["cost"],
                            "residuals_N": result.get("residuals_N")})
            best = min(h["cost"] for h in history)
            log(f"[fit {len(history)}/{evaluations}, {time.perf_counter() - started:.0f} s] cost {result['cost']:.4g}"
                f" (best {best:.4g}); " + ", ".join(f"{name} {1e3 * v:.4g}e-3" for name, v in
                                                     zip(PARAMETER_NAMES, theta)))
            return result["cost"]

        # Initial simplex: 15 % on each parameter in turn (a step the grid's margins can see), inward
        # from a bound.
        steps = np.where(theta0 * math.exp(0.14) > upper, -0.14, 0.14)
        simplex = np.vstack([np.zeros(8)] + [steps[i] * np.eye(8)[i] for i in range(8)])
        try:
            solution = minimize(cost, np.zeros(8), method="Nelder-Mead",
                                options={"maxfev": evaluations, "initial_simplex": simplex, "xatol": 1e-3,
                                         "fatol": 1e-3})
            message = str(solution.message)
        except _OutOfTime:
            message = f"stopped after {max_seconds:.0f} s (the time limit), the best candidate so far"
    best = min((h for h in history if h["cost"] < INFEASIBLE_COST), key=lambda h: h["cost"], default=None)
    if best is None:
        raise DrakeHandError("no feasible candidate: every one lost a Fig. 5 pin at the onset; widen the bounds")
    record = {"method": "Nelder-Mead in log-parameters (scipy), cost of Eq. (6)", "grid": list(grid),
              "evaluations": len(history), "seconds": time.perf_counter() - started,
              "message": message, "parameter_names": list(PARAMETER_NAMES),
              "bounds": {"radius_m": list(BOUNDS.radius_m), "hinge_Nm_per_rad": list(BOUNDS.hinge_Nm_per_rad)},
              "candidates": [{k: v for k, v in h.items() if k != "key"} for h in history]}
    fitted = spec_of(spec, best["parameters"])
    return fitted.replace(sources={**fitted.sources, **SOURCES}), record


# -- what no plausible finger satisfies --------------------------------------------------------------


def joint_bounds(finger: Finger, block51: dict) -> dict:
    """Eq. (7) at every single-contact pin's rest state, joint by joint (i <= j).

    With the pin's friction f_t (along t, the link's distal direction) the balance of joint i is
    T r_i - k_i (q_i - q0_i) = f_n ell_ji - f_t m_ji, ell_ji = (p - O_i) x n, m_ji = (p - O_i) x t;
    the record gives both sides (their difference is the closing's residual) and the normal force
    the joint allows, f_n <= (T r_i - k_i (q_i - q0_i)) / (ell_ji - mu |m_ji|), friction at its cone's
    edge. The MCP row (i = 1) is the one the §4.1 reading drops; ``plausible_max_N`` puts the
    largest moment arm inside the finger there, r_1 = d, with q_1 at its onset angle:
    (T - T_on) d / (ell_j1 - mu |m_j1|).
    """
    T, mu, out = SEC41_FINAL_N, block51["mu"], {}
    d = float(np.max(finger.contact_surface_offset_m))
    for key, reading in block51["readings"].items():
        if len(reading["contacts"]) != 1:
            continue
        (contact,) = reading["contacts"]
        q = np.array(reading["q_rad"])
        p = np.array(contact["point_m"])
        n = np.array(reading["pin"]["center_m"]) - p
        n /= np.linalg.norm(n)
        t = contact_tangent(n)
        origins = chain_pose(finger, q).joints
        rows = {}
        for i in range(contact["link"]):
            arm = p - origins[i]
            lever, tangent_lever = float(arm[0] * n[1] - arm[1] * n[0]), float(arm[0] * t[1] - arm[1] * t[0])
            spring_Nm = finger.stiffness_Nm_per_rad[i] * (q[i] - finger.spring_reference_rad[i])
            moment = T * finger.pulley_radii_m[i] - spring_Nm
            effective = lever - mu * abs(tangent_lever)  # Eq. (7), friction at its cone's edge
            rows[str(i + 1)] = {"tendon_minus_spring_Nm": float(moment), "lever_m": lever,
                                "tangent_lever_m": tangent_lever,
                                "contact_moment_Nm": contact["normal_force_N"] * lever
                                - contact["tangential_force_N"] * tangent_lever,
                                "bound_N": float(moment / effective) if effective > 0 else None}
        mcp = rows["1"]
        effective_1 = mcp["lever_m"] - mu * abs(mcp["tangent_lever_m"])
        out[key] = {"link": contact["link"], "force_N": contact["normal_force_N"],
                    "tangential_force_N": contact["tangential_force_N"], "joints": rows,
                    "effective_lever_m": effective_1,
                    "q1_change_from_onset_rad": float(q[0] - free_closing_within_limits(finger, SEC41_ONSET_N)[0]),
                    "plausible_max_N": (T - SEC41_ONSET_N) * d / effective_1 if effective_1 > 0 else None}
    return out


def unsatisfiable(finger: Finger, block51: dict, block52: dict, bounds: dict) -> list[dict]:
    """The article statements the fitted finger does not satisfy, each with why and its kind: ``no
    plausible finger`` (Eq. (7) rules it out for every moment arm inside the finger) or ``not reached
    by the fit`` (the best candidate within the bounds misses it)."""
    findings = []
    for key in ("4", "6"):
        entry = bounds.get(key)
        if entry is None:
            continue
        mcp = entry["joints"]["1"]
        article = SEC41_MODEL_FORCES_N[int(key)]
        findings.append({
            "statement": f"Sec. 4.1: f{key} = {article} N at T = 5 N after contact at 3.5 N",
            "kind": "no plausible finger",
            "why": (f"in the full closing the MCP row of Eq. (7) allows f{key} <= (T r1 - k1 q1) / (lever - mu |m|) = "
                    f"{mcp['tendon_minus_spring_Nm']:.4g} N m / {1e3 * entry['effective_lever_m']:.3g} mm = "
                    f"{mcp['bound_N']:.3g} N "
                    f"(the closing's pin force {entry['force_N']:.3g} N, pressed by link {entry['link']}); even the "
                    f"largest moment arm inside the "
                    f"finger, r1 = d = {1e3 * float(np.max(finger.contact_surface_offset_m)):g} mm, with q1 at its "
                    f"onset angle gives at most {entry['plausible_max_N']:.3g} N: {article} N needs "
                    f"r1 >= {1e3 * article * entry['effective_lever_m'] / (SEC41_FINAL_N - SEC41_ONSET_N):.3g} mm"),
            "model_N": entry["force_N"], "bound_N": mcp["bound_N"], "plausible_max_N": entry["plausible_max_N"]})
    for key, entry in block51["pairs"].items():
        if abs(entry["residual_N"]) > 0.5 * entry["article_N"]:
            findings.append({"statement": f"Sec. 5.1: the pins of links {key} differ by {entry['article_N']} N "
                                          "on average", "kind": "not reached by the fit",
                             "why": f"the fitted finger's differ by {entry['model_N']:.3g} N (residual "
                                    f"{entry['residual_N']:+.3g} N, more than half the article's value)",
                             "model_N": entry["model_N"]})
    for sensors, by_diameter in block52["observations"].items():
        for label, entry in by_diameter.items():
            if entry["margin_N"] is None or entry["margin_N"] < 0:
                findings.append({"statement": f"Sec. 5.2: sensors {{{sensors}}} at {label} read as observed",
                                 "kind": "not reached by the fit",
                                 "why": ("no placement of the search box faces those sensors" if entry["margin_N"]
                                         is None else f"the best set-up misses by {-entry['margin_N']:.3g} N"),
                                 "margin_N": entry["margin_N"]})
    return findings


# -- plans -------------------------------------------------------------------------------------------


def search_box_centers(finger, diameter_m: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """`SEARCH_BOX` as a box of cylinder centres (``drake-hand plan --box``): y = d + h + D/2."""
    lift = float(np.max(finger.contact_surface_offset_m)) + 0.5 * diameter_m
    (x_lo, x_hi), (h_lo, h_hi) = SEARCH_BOX
    return (x_lo, x_hi), (h_lo + lift, h_hi + lift)


def plan_targets(model: str, targets=((2, 6, 7),), diameters_m=ARTICLE_DIAMETERS_m, *, tendon_N: float = 5.0,
                 log=print) -> dict[str, list[dict]]:
    """`plan_placement` of every target at every diameter (frictionless, as ``drake-hand plan``).

    The search box is `SEARCH_BOX` (``--box`` of the command): the default placement range is
    sampled too coarsely (9 x 6 seeds over 80 x 20 mm) to seed the narrow bands of three contacts.

    Each achievable plan is checked by closing from open at its placement (equilibrium) and by the
    simulation (frictionless, the SDF's contact); the record says whether each reached the set.
    """
    from drake_hand.optimization.planning import plan_placement

    from drake_hand.physics.simulation.sap import simulate
    from drake_hand.physics.statics.equilibrium import solve_equilibrium

    finger = load_finger(model)
    offset = float(np.max(finger.contact_surface_offset_m))
    plans: dict[str, list[dict]] = {}
    for target in targets:
        key = ",".join(map(str, target))
        plans[key] = []
        for diameter in diameters_m:
            box = search_box_centers(finger, diameter)
            result = plan_placement(finger, diameter, target, tendon_N, box=box, find_min_tendon=False)
            row = {"diameter_m": diameter, "box_m": [list(v) for v in box], "achievable": result.achievable,
                   "message": result.message, "seconds": result.wall_time_s,
                   "verified_open": False, "simulation": None}
            placement = result.placement or result.best_found
            if placement is not None:
                center = placement.center_m
                row |= {"center_m": list(center), "x_m": center[0], "height_m": center[1] - offset - diameter / 2,
                        "contacts": list(placement.contacts), "forces_N": list(placement.forces_N),
                        "margin_N": placement.margin_N}
            if result.achievable:
                cylinder = Cylinder(diameter, tuple(center))
                closing = solve_equilibrium(finger, [cylinder], tendon_N)
                forces = closing.forces_by_link()
                row["verified_open"] = (tuple(forces) == tuple(target) and min(forces.values()) > 0
                                        and all(c.joint is None for c in closing.contacts))
                simulated = simulate([cylinder], tendon_N, model=model, mu=0.0, max_time_s=3.0)
                row["simulation"] = {"settled": simulated.settled, "contacts": list(simulated.contact_links),
                                     "forces_N": list(forces_by_link(simulated.contacts).values())}
            plans[key].append(row)
            log(f"plan {{{key}}} at D = {1e3 * diameter:g} mm: "
                + (f"{row['contacts']} at ({1e3 * center[0]:.2f}, {1e3 * center[1]:.2f}) mm, margin "
                   f"{row['margin_N']:.3f} N, simulation {row['simulation']}" if result.achievable
                   else result.message))
    return plans



# -- the record, its summary and its check -----------------------------------------------------------


def calibrate(spec: FingerSpec, *, evaluations: int, fit_grid: tuple[int, int] = FIT_GRID,
              report_grid: tuple[int, int] = SEARCH_GRID, workers: int = 2, max_seconds: float = math.inf,
              log=print) -> tuple[FingerSpec, dict]:
    """The fit of Eq. (6), then the fitted finger scored on ``report_grid``: the new spec and its record."""
    before = parameters_of(spec)
    fitted, fit_record = fit(spec, evaluations=evaluations, grid=fit_grid, workers=workers, max_seconds=max_seconds,
                             log=log)
    record = {
        "what": "calibration of the article finger to the article's measurements (Sec. 5.1 pair agreement, "
                "Sec. 5.2 sensor observations) in the full closing; Sec. 4.1 kept as a check of its model reading",
        "parameters": {"names": list(PARAMETER_NAMES), "before": [float(v) for v in before],
                       "after": [float(v) for v in parameters_of(fitted)]},
        "fit": fit_record,
    }
    return fitted, record | score(fitted, report_grid=report_grid, workers=workers, log=log)


def score(spec: FingerSpec, *, report_grid: tuple[int, int] = SEARCH_GRID, workers: int = 2, log=print) -> dict:
    """The record's scoring of ``spec`` on ``report_grid``: cost, residuals, the Sec. 5.1 and 5.2 blocks, the
    Sec. 4.1 check, the joint bounds and the unsatisfied statements (the fit's candidates and plans apart)."""
    log(f"scoring the fitted finger on the {report_grid[0]} x {report_grid[1]} grid")
    with tempfile.TemporaryDirectory() as folder, ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
        final = evaluate(spec, Path(folder), grid=report_grid, pool=pool, name="fitted")
        finger = load_finger(_written(spec, Path(folder), "fitted"))
    if not final["feasible"]:
        raise DrakeHandError("the fitted finger lost a Fig. 5 pin on the reported grid")
    bounds = joint_bounds(finger, final["sec51"])
    return {"cost": final["cost"], "residuals_N": final["residuals_N"], "sec51": final["sec51"],
            "sec52": final["sec52"], "sec41_model_reading_check": sec41_model_reading(spec),
            "joint_bounds": bounds, "unsatisfiable": unsatisfiable(finger, final["sec51"], final["sec52"], bounds)}


def best_plans(plans: dict[str, list[dict]]) -> dict[str, dict]:
    """Per target, the verified plan of largest margin, preferring one the simulation settles on too."""
    best = {}
    for key, rows in plans.items():
        reached = [row for row in rows if row["achievable"] and row["verified_open"]]
        target = [int(v) for v in key.split(",")]
        settled = [row for row in reached if row["simulation"] and row["simulation"]["settled"]
                   and row["simulation"]["contacts"] == target]
        if settled or reached:
            best[key] = max(settled or reached, key=lambda row: row["margin_N"])
    return best


def summary_lines(record: dict) -> list[str]:
    """What the tool prints: parameters before and after, every residual, the §4.1 check, the findings."""
    lines = ["parameters (before -> after):"]
    for name, old, new in zip(record["parameters"]["names"], record["parameters"]["before"],
                              record["parameters"]["after"]):
        unit, scale = ("mm", 1e3) if name.endswith("_m") else ("N m/rad", 1.0)
        short = name.removesuffix("_m").removesuffix("_Nm_per_rad")
        lines.append(f"  {short}: {scale * old:.4g} -> {scale * new:.4g} {unit}")
    lines.append(f"fit targets (full closing; cost of Eq. (6) {record['cost']:.4g}):")
    for key, entry in record["sec51"]["pairs"].items():
        lines.append(f"  Sec. 5.1 pair {key}: model {entry['model_N']:.4f} N, article {entry['article_N']:.2f} N, "
                     f"residual {entry['residual_N']:+.4f} N")
    for sensors, by_diameter in record["sec52"]["observations"].items():
        for label, entry in by_diameter.items():
            margin = "no set-up" if entry["margin_N"] is None else f"margin {entry['margin_N']:+.4f} N"
            lines.append(f"  Sec. 5.2 sensors {{{sensors}}} at {label}: {margin}, share {entry['share']:.3f} of "
                         f"{entry['placements']} placements ({entry['setups']} set-ups)")
    check = record["sec41_model_reading_check"]
    lines.append("check of the article's model reading (Sec. 4.1, proximal joints locked at the onset; not fitted):")
    lines.append("  " + ", ".join(f"f{j} {check['model_N'][j]:.3f} N (article {f:.2f}, residual "
                                   f"{check['residual_N'][j]:+.3f})" for j, f in check["article_N"].items()))
    lines.append("article statements this finger does not satisfy:")
    findings = record["unsatisfiable"]
    lines += [f"  [{item['kind']}] {item['statement']}: {item['why']}" for item in findings] or ["  none"]
    return lines


def check(spec: FingerSpec, record: dict, model: str, *, tolerance_N: float = 1e-6) -> list[str]:
    """What differs between the shipped record and a recomputation on ``model`` (empty: all agree).

    Cheap: the parameters, the §4.1 check, the six §5.1 pins and one closing per §5.2 observation
    (at its recorded best placement), not the grid.
    """
    problems = []
    if not np.allclose(parameters_of(spec), record["parameters"]["after"], rtol=1e-12, atol=0):
        problems.append("the spec's parameters are not the record's: rerun tools/calibrate_article_finger.py")
    finger = load_finger(model)
    if not np.allclose(finger.pulley_radii_m, spec.pulley_radii_m, rtol=1e-5):
        problems.append("the model's pulley radii are not the spec's: run tools/make_finger_model.py")
    for j, value in sec41_model_reading(spec)["residual_N"].items():
        if abs(value - record["sec41_model_reading_check"]["residual_N"][j]) > 1e-9:
            problems.append(f"Sec. 4.1 check f{j}: residual {value:+.6f} N, recorded "
                            f"{record['sec41_model_reading_check']['residual_N'][j]:+.6f} N")
    for key, entry in sec51(finger, mu=record["sec51"]["mu"])["pairs"].items():
        recorded = record["sec51"]["pairs"][key]["model_N"]
        if abs(entry["model_N"] - recorded) > tolerance_N:
            problems.append(f"Sec. 5.1 pair {key}: {entry['model_N']:.6f} N now, {recorded:.6f} N recorded")
    for sensors, by_diameter in record["sec52"]["observations"].items():
        for label, entry in by_diameter.items():
            if entry["best"] is None:
                continue
            best = entry["best"]
            row = close_placement((model, best["diameter_m"], best["x_m"], best["height_m"]))
            margin = observation_margin_N(tuple(int(v) for v in sensors.split(",")), row)
            if margin is None or abs(margin - entry["margin_N"]) > tolerance_N:
                problems.append(f"Sec. 5.2 sensors {{{sensors}}} at {label}: margin {margin} now, "
                                f"{entry['margin_N']} recorded")
    return problems
