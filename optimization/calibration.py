r"""Calibration of a finger to the article: the §4.1 forces and the reachability of {1,6,7}, {2,6,7}.

Three steps, each with its own program (models/README.md, "How it was calibrated"):

1. Geometry first, analytically. Two straight phalanges touching one circle are tangent to
   it, so the proximal contact's distance a before the PIP equals the middle contact's
   distance b after it (a = b = (R + d) tan(q_PIP / 2) for a cylinder of radius R and a
   palmar offset d), and the distal contact lies c = L_mid - b after the DIP. A contact on
   link 1 needs b > l_2 + l_3 + l_4, one on link 6 needs b > l_5, and the set {a, 6, 7}
   then has c < L_mid - max(l_2 + l_3 + l_4, l_5). So both {1, 6, 7} and {2, 6, 7} are
   possible when l_2 + l_3 + l_4 < L_mid (the distal part of the proximal phalanx shorter
   than the middle phalanx) and (l_3 + l_4, l_2 + l_3 + l_4) overlaps (l_5, L_mid); and a pin
   at mid-link of every link must be reachable at the §4.1 onset (Fig. 5), so each half link
   must exceed the inner corner d tan(q / 2) of the joint after it. The split of the phalanges
   is chosen in the spec from these inequalities, within adult lengths.
2. The §4.1 forces by `drake_hand.optimization.identification.identify` under the
   ``contact`` reading (f_j = (T - T_onset) r_j / l_j^x, mid-link contacts): the radii of the
   links with data (1, 4, 5, 6, 7) follow exactly; r_2 = r_3 = r_4 (one pulley size in the
   flexible segment), so that links 2-3, shorter than link 4, transmit more (the article's
   "links 2-3 best") and change alike (Fig. 3's pairing). Every radius must stay below the
   palmar offset (a moment arm inside the finger).
3. The hinge stiffnesses k_PIP, k_DIP (which the §4.1 reading cannot see: the onset angle
   cancels) by a small grid search of `drake_hand.optimization.design.reachability`: the
   share of placements whose frictional closing ends in {1, 6, 7} and in {2, 6, 7}, over the
   article's cylinder sizes. Each candidate is written with the generator into a temporary
   folder, since the closing reads its model from a file.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from drake_hand.optimization.design import Reachability, reachability
from drake_hand.optimization.identification import ARTICLE_DATA, Measurement, identify

from drake_hand.article import SEC41_FINAL_N, SEC41_FORCES_N, SEC41_ONSET_N
from drake_hand.errors import ModelError
from drake_hand.physics.finger_spec import FingerSpec, write_finger_model
from drake_hand.physics.model import load_finger

# The article's cylinder sizes (§5.2: several diameters, 84 mm named; issue 11: 50-84 mm).
ARTICLE_DIAMETERS_m = (0.05, 0.06, 0.07, 0.084)
TARGETS = ((1, 6, 7), (2, 6, 7))
# Rubber pads (§5.2) on the sensors: Coulomb friction of rubber on a rigid cylinder.
RUBBER_MU = 0.8
# The search box of the reachability grid: cylinder centre x over the proximal phalanx and
# the height of its lowest point 0.5-8.5 mm above the palmar surface, where the closing can
# touch all three phalanges (higher or farther cylinders meet the fingertip first).
SEARCH_BOX = ((0.0, 0.045), (0.0005, 0.0085))
SEARCH_GRID = (19, 5)
# The planning model (`drake-hand plan`) is frictionless: the recommended set must be reachable there too.
FRICTIONLESS_TARGETS = ((2, 6, 7),)


def _written(spec: FingerSpec, folder: Path, name: str = "candidate") -> str:
    sdf, _ = write_finger_model(spec, folder / f"{name}.sdf")
    return str(sdf)


def sec41_radii(spec: FingerSpec, data: list[Measurement] | None = None) -> tuple[FingerSpec, dict]:
    """The spec with the pulley radii `identify` fits to the §4.1 data (``contact`` reading).

    Returns the new spec and the fit record (values, residuals, which radii the data sees).
    """
    data = data or [Measurement(*row) for row in ARTICLE_DATA]
    with tempfile.TemporaryDirectory() as folder:
        finger = load_finger(_written(spec, Path(folder)))
    fit = identify(finger, data, fit=("radii",), reduction="contact")
    radii = np.array(fit.finger.pulley_radii_m)
    proximal = spec.phalanges["proximal"]
    # Links 2..(last of the proximal phalanx) share the last one's pulley size (see module docstring).
    for link in proximal[1:-1]:
        radii[link - 1] = radii[proximal[-1] - 1]
    too_wide = [i + 1 for i, r in enumerate(radii) if r >= spec.surface_offset_m]
    if too_wide:
        raise ModelError(f"the §4.1 fit needs pulley radii {np.round(1e3 * radii, 2)} mm: joints {too_wide} "
                         f"reach beyond the palmar offset {1e3 * spec.surface_offset_m:g} mm; shorten those links")
    record = fit.as_dict() | {"data": [dataclasses.asdict(m) for m in data]}
    return spec.replace(pulley_radii_m=tuple(float(r) for r in radii)), record


def sec41_forces(spec: FingerSpec, tendon_N: float = SEC41_FINAL_N, onset_N: float = SEC41_ONSET_N) -> dict:
    """f_j = (T - T_onset) r_j / (l_j / 2) of every link: the ``contact`` reading at mid-link."""
    return {i + 1: (tendon_N - onset_N) * radius / (0.5 * length)
            for i, (radius, length) in enumerate(zip(spec.pulley_radii_m, spec.link_lengths_m))}


def _score_candidate(task) -> tuple[tuple[float, ...], dict, list[float]]:
    spec, mu = task
    shares, records = [], {}
    with tempfile.TemporaryDirectory() as folder:
        model = _written(spec, Path(folder))
        for friction, targets in ((mu, TARGETS), (0.0, FRICTIONLESS_TARGETS)):
            result = reachability(model, targets, ARTICLE_DIAMETERS_m, mu=friction, grid_size=SEARCH_GRID,
                                  box=SEARCH_BOX)
            shares += [result.fraction(t) for t in targets]
            records[f"mu={friction:g}"] = result.as_dict()
    return spec.hinge_stiffness_Nm_per_rad, records, shares


def pins_reachable(spec: FingerSpec, pin_diameter_m: float = 0.006) -> bool:
    """Fig. 5 is possible: for every link, a pin that link alone touches at mid-link when T = T_onset.

    A soft PIP flexes far by the onset, and its inner corner, d tan(q_PIP / 2) from the joint,
    then covers the middle of a short link 4 (`drake_hand.studies.sweep.onset_cylinder`).
    """
    from drake_hand.errors import InputError
    from drake_hand.studies.sweep import onset_cylinder

    with tempfile.TemporaryDirectory() as folder:
        finger = load_finger(_written(spec, Path(folder)))
    try:
        for link in range(1, finger.num_links + 1):
            onset_cylinder(finger, link, SEC41_ONSET_N, pin_diameter_m)
    except InputError:
        return False
    return True


def search_hinges(spec: FingerSpec, pip_Nm_per_rad, dip_Nm_per_rad, *, mu: float = RUBBER_MU,
                  workers: int = 2, log=print) -> tuple[FingerSpec, list[dict]]:
    """The grid search of (k_PIP, k_DIP) maximising the smallest reachable share.

    The shares: {1,6,7} and {2,6,7} with friction ``mu`` (the article's rubber pads) and
    {2,6,7} without (the planning model). The MCP keeps the spec's stiffness. Ties are broken
    by the mean of those shares.
    Returns the best spec and every candidate's record.
    """
    mcp = spec.hinge_stiffness_Nm_per_rad[0]
    candidates = [spec.replace(hinge_stiffness_Nm_per_rad=(mcp, float(k5), float(k7)))
                  for k5, k7 in itertools.product(pip_Nm_per_rad, dip_Nm_per_rad)]
    feasible = [c for c in candidates if pins_reachable(c)]
    for c in candidates:
        if c not in feasible:
            log(f"k = {c.hinge_stiffness_Nm_per_rad}: skipped, no Fig. 5 pin at mid-link of every link at the onset")
    if not feasible:
        raise ModelError("no hinge candidate leaves a mid-link pin on every link at the §4.1 onset")
    candidates = feasible
    records = []
    with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
        for hinges, data, shares in pool.map(_score_candidate, [(c, mu) for c in candidates]):
            both, score = min(shares), float(np.mean(shares))
            records.append({"hinge_stiffness_Nm_per_rad": list(hinges), "min_fraction": both, "score": score,
                            "fraction": {key: value["fraction"] for key, value in data.items()}})
            log(f"k = {hinges}: smallest share {both:.3f}, mean {score:.3f}")
    best = max(records, key=lambda r: (r["min_fraction"], r["score"]))
    return spec.replace(hinge_stiffness_Nm_per_rad=tuple(best["hinge_stiffness_Nm_per_rad"])), records


def final_reachability(spec: FingerSpec, folder: str | os.PathLike, *, mu: float) -> Reachability:
    """The reported reachability: the search box, at the article's diameters."""
    return reachability(_written(spec, Path(folder), f"final_mu{mu:g}"), TARGETS, ARTICLE_DIAMETERS_m, mu=mu,
                        grid_size=SEARCH_GRID, box=SEARCH_BOX)


def sec41_residuals(spec: FingerSpec) -> dict[int, float]:
    """Article minus model of every §4.1 force the article gives."""
    model = sec41_forces(spec)
    return {link: force - model[link] for link, force in SEC41_FORCES_N.items() if force is not None}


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

    from drake_hand.physics.contact import forces_by_link
    from drake_hand.physics.equilibrium import solve_equilibrium
    from drake_hand.physics.objects import Cylinder
    from drake_hand.physics.simulation import simulate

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
                closing = solve_equilibrium(finger, [cylinder], tendon_N).forces_by_link()
                row["verified_open"] = tuple(closing) == tuple(target) and min(closing.values()) > 0
                simulated = simulate([cylinder], tendon_N, model=model, mu=0.0, max_time_s=3.0)
                row["simulation"] = {"settled": simulated.settled, "contacts": list(simulated.contact_links),
                                     "forces_N": list(forces_by_link(simulated.contacts).values())}
            plans[key].append(row)
            log(f"plan {{{key}}} at D = {1e3 * diameter:g} mm: "
                + (f"{row['contacts']} at ({1e3 * center[0]:.2f}, {1e3 * center[1]:.2f}) mm, margin "
                   f"{row['margin_N']:.3f} N, simulation {row['simulation']}" if result.achievable
                   else result.message))
    return plans
