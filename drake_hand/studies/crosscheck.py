"""Closed form against Drake statics over sampled configurations: the agreement table.

For each contact set with one contact per phalanx (the article's 8 sets) and
for contacts on every link, under each reduction, random configurations and
contact positions are drawn; the closed form (`kinetostatics.contact_forces`)
and the Drake statics (`statics.DrakeStatics.solve`, fixed ratios) compute the
forces, and the table reports their largest difference and whether both gave
the same stability verdict. Joint angles: elastic joints uniform in
[0, max_elastic_angle_rad], PRB joints uniform in [-0.05, 0.15] rad.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from tqdm import tqdm

from drake_hand.errors import InputError
from drake_hand.physics.closed_form import REDUCTIONS, contact_forces, one_contact_per_phalanx
from drake_hand.physics.model import Finger
from drake_hand.physics.statics import DrakeStatics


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
    for contacts, reduction in tqdm(cases, desc="cross-check", disable=None if progress else True, unit="set"):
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
