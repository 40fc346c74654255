"""Closed form against Drake statics over sampled configurations: the agreement table.

For each contact set with one contact per phalanx (the article's 8 sets) and
for contacts on every link, under each reduction, random configurations and
contact positions are drawn; the closed form (`closed_form.contact_forces`)
and the Drake statics (`drake_statics.DrakeStatics.solve`, fixed ratios) compute the
forces, and the table reports their largest difference and whether both gave
the same stability verdict. Joint angles: elastic joints uniform in
[0, max_elastic_angle_rad], PRB joints uniform in [-0.05, 0.15] rad.

`placement_crosscheck` compares the methods where the finger really holds an
object: at placements of the maps reaching 1, 2 and 3 contacts, the full
equilibrium's forces against the closed form and the Drake statics evaluated at
the solved configuration, and against the dynamic simulation of the same scene.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from drake_hand.errors import InputError
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.simulation.sap import simulate
from drake_hand.physics.statics.closed_form import REDUCTIONS, contact_forces, one_contact_per_phalanx
from drake_hand.physics.statics.drake_statics import DrakeStatics
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.progress import track

# A placement is compared only where its smallest force is at least this (N): a contact barely
# pressed makes relative differences meaningless.
PLACEMENT_MIN_FORCE_N = 0.05


@dataclasses.dataclass(frozen=True)
class CrossCheckRow:
    """Agreement of the two models for one contact set and reduction.

    Args:
        contacts: contact links.
        reduction: the reduction both models used.
        samples: configurations compared.
        max_abs_difference_N: largest |f_closed - f_drake| over samples and contacts.
        max_rel_difference: the same relative to max(|f|, 1e-3 N).
        verdicts_agree: samples where both give the same stable/unstable verdict.
        stable_samples: samples the Drake statics finds stable.
        closed_form_us_per_config: closed-form time per configuration (batched).
        drake_ms_per_solve: Drake statics time per solve.
    """

    contacts: tuple[int, ...]
    reduction: str
    samples: int
    max_abs_difference_N: float
    max_rel_difference: float
    verdicts_agree: int
    stable_samples: int
    closed_form_us_per_config: float
    drake_ms_per_solve: float


def sample_configurations(finger: Finger, count: int, rng: np.random.Generator,
                          max_elastic_angle_rad: float = 1.4) -> np.ndarray:
    """Random joint angles: elastic joints in [0, max], PRB joints in [-0.05, 0.15] rad."""
    q = rng.uniform(-0.05, 0.15, (count, finger.num_links))
    q[:, finger.elastic] = rng.uniform(0.0, max_elastic_angle_rad, (count, int(np.sum(finger.elastic))))
    return q


def cross_check(
    finger: Finger,
    *,
    samples: int = 50,
    tendon_N: float = 5.0,
    mu: float = 0.1,
    eta: float = 0.001,
    seed: int = 0,
    progress: bool = True,
) -> list[CrossCheckRow]:
    """The agreement table (see module docstring)."""
    if samples < 1:
        raise InputError(f"samples must be >= 1, got {samples}")
    rng = np.random.default_rng(seed)
    statics = DrakeStatics(finger)
    sets = one_contact_per_phalanx(finger) + [tuple(range(1, finger.num_links + 1))]
    cases = [(contacts, reduction) for contacts in sets for reduction in REDUCTIONS]
    rows = []
    for contacts, reduction in track(cases, total=len(cases), description="cross-check", unit="set",
                                     enabled=progress):
        q = sample_configurations(finger, samples, rng)
        fraction = rng.uniform(0.1, 0.9, (samples, len(contacts)))
        start = time.perf_counter()
        closed = contact_forces(finger, q, contacts, tendon_N, contact_at=fraction, mu=mu, eta=eta,
                                reduction=reduction, singular="nan")
        closed_time = time.perf_counter() - start
        max_abs = max_rel = 0.0
        agree = stable = 0
        start = time.perf_counter()
        for i in range(samples):
            if closed.singular[i]:
                continue
            drake = statics.solve(q[i], contacts, tendon_N, contact_at=fraction[i], mu=mu, eta=eta,
                                  reduction=reduction)
            difference = np.abs(drake.normal_N - closed.normal_N[i])
            max_abs = max(max_abs, float(np.max(difference)))
            max_rel = max(max_rel, float(np.max(difference / np.maximum(np.abs(drake.normal_N), 1e-3))))
            agree += int(drake.stable == bool(closed.stable[i]))
            stable += int(drake.stable)
        drake_time = time.perf_counter() - start
        compared = int(np.sum(~closed.singular))
        rows.append(CrossCheckRow(
            contacts=contacts,
            reduction=reduction,
            samples=compared,
            max_abs_difference_N=max_abs,
            max_rel_difference=max_rel,
            verdicts_agree=agree,
            stable_samples=stable,
            closed_form_us_per_config=1e6 * closed_time / samples,
            drake_ms_per_solve=1e3 * drake_time / max(compared, 1),
        ))
    return rows


def placements_to_check(placements: dict, min_force_N: float = PLACEMENT_MIN_FORCE_N) -> list[Cylinder]:
    """One cylinder per number of contacts reached (most contacts first), each the placement of
    the maps whose smallest force is largest; ``placements`` maps a diameter to its map's points."""
    chosen, seen = [], set()
    for diameter, points in placements.items():
        for point in sorted(points, key=lambda p: (-len(p.contacts), -min(p.forces_N, default=0))):
            if point.contacts and len(point.contacts) not in seen and min(point.forces_N) >= min_force_N:
                seen.add(len(point.contacts))
                chosen.append(Cylinder(diameter, point.center_m))
    return chosen


def placement_crosscheck(finger: Finger, cylinders: list[Cylinder], tendon_N: float, *,
                         simulations: int) -> list[dict]:
    """Equilibrium vs closed form vs Drake statics (and, for the first ``simulations`` rows, the
    simulation) at each cylinder; placements touching a rounded link end are left out (the closed
    form has contacts on the faces only). The simulation loads ``finger.model`` (none: not run)."""
    statics = DrakeStatics(finger)
    rows = []
    for cylinder in cylinders:
        equilibrium = solve_equilibrium(finger, [cylinder], tendon_N)
        if not equilibrium.contacts or not all(c.on_face for c in equilibrium.contacts):
            continue
        links = [c.link for c in equilibrium.contacts]
        fractions = [c.along_link_m / finger.link_lengths_m[c.link - 1] for c in equilibrium.contacts]
        solved = np.array([c.normal_force_N for c in equilibrium.contacts])
        closed = contact_forces(finger, equilibrium.q_rad, links, tendon_N, contact_at=fractions,
                                reduction="contact", on_surface=True).normal_N
        drake = statics.solve(equilibrium.q_rad, links, tendon_N, contact_at=fractions,
                              reduction="contact", on_surface=True).normal_N
        row = {"diameter_m": cylinder.diameter_m, "center_m": list(cylinder.center_m), "contacts": links,
               "equilibrium_N": solved.tolist(), "closed_form_N": closed.tolist(), "drake_statics_N": drake.tolist(),
               "closed_vs_equilibrium_rel": float(np.max(np.abs(closed - solved) / solved)),
               "drake_vs_equilibrium_rel": float(np.max(np.abs(drake - solved) / solved))}
        if len(rows) < simulations and finger.model is not None:
            sim = simulate([cylinder], tendon_N, model=finger.model)
            simulated = np.array([sum(c.normal_force_N for c in sim.contacts if c.link == link) for link in links])
            row.update({
                "simulation_contacts": list(sim.contact_links),
                "simulation_N": simulated.tolist(),
                "simulation_vs_equilibrium_rel": float(np.max(np.abs(simulated - solved)) / np.max(solved)),
                "simulation_q_error_rad": float(np.max(np.abs(sim.q_rad - equilibrium.q_rad))),
                "simulation_settled": sim.settled,
            })
        rows.append(row)
    return rows
