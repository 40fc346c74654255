"""The error of the article's simplifications on our model.

The article's closed form drops three things our model has; each is measured by
the force it changes, relative to the largest force of the reference:

* ``mu_eta_zero``: no friction and no rolling resistance (mu = eta = 0) against
  mu = `MU`, eta = `ETA_m`, contacts on the palmar surface;
* ``zero_thickness``: contacts on the link axis against on the palmar surface
  (the contact-surface offset of each link), with friction;
* ``zero_thickness_frictionless``: the same without friction (the offset enters
  the closed form only through mu J2, so this error is zero up to rounding:
  a check of the statement, not an assumption);
* ``locked_prb``: the closed form with locked PRB joints (``elastic``) against
  the full equilibrium with pins, i.e. the reduction check
  (`drake_hand.studies.reduction_check.summarize`).

The first three are evaluated by the closed form at up to ``per_region`` random
stable points of every ``elastic`` region of the pip-dip plane.
"""

from __future__ import annotations

import numpy as np

from drake_hand.physics.model.finger import Finger
from drake_hand.physics.statics.closed_form import contact_forces

# The friction of the comparison: a moderate coefficient and a 1 mm rolling-resistance arm.
MU = 0.1
ETA_m = 0.001
SIMPLIFICATIONS = ("mu_eta_zero", "zero_thickness", "zero_thickness_frictionless", "locked_prb")


def stable_samples(finger: Finger, regions, per_region: int = 50, seed: int = 0) -> list[tuple]:
    """(contacts, tendon, q, contact_at) at random stable points of the 'elastic' pip-dip regions."""
    rng = np.random.default_rng(seed)
    samples = []
    for r in regions:
        if r.plane.name != "pip-dip" or r.reduction != "elastic":
            continue
        q, at = r.plane.grid(finger, r.contacts)
        stable = np.argwhere(r.stable)
        if not len(stable):
            continue
        for i, j in stable[rng.choice(len(stable), size=min(len(stable), per_region), replace=False)]:
            samples.append((r.contacts, r.tendon_N, q[i, j], at[i, j]))
    return samples


def force_change(finger: Finger, samples, reference: dict, variant: dict) -> dict:
    """Median and largest of max|f_variant - f_reference| / max|f_reference| over the samples."""
    values = []
    for contacts, tendon, q, at in samples:
        a = contact_forces(finger, q, contacts, tendon, contact_at=at, **reference).normal_N
        b = contact_forces(finger, q, contacts, tendon, contact_at=at, **variant).normal_N
        values.append(float(np.max(np.abs(b - a)) / np.max(np.abs(a))))
    return {"samples": len(values), "median_rel": float(np.median(values)) if values else None,
            "max_rel": float(np.max(values)) if values else None}


def simplification_errors(finger: Finger, regions, locked_prb_summary: dict, *, per_region: int = 50,
                          seed: int = 0) -> dict[str, dict]:
    """Every simplification of the module docstring: samples, median and max relative force error,
    and a note of what was compared (``locked_prb`` also gives the verdict agreement rate)."""
    samples = stable_samples(finger, regions, per_region, seed)
    friction = {"mu": MU, "eta": ETA_m}
    offset_mm = sorted({round(1e3 * float(v), 3) for v in finger.contact_surface_offset_m})
    offset_text = "/".join(f"{v:g}" for v in offset_mm) + " mm"
    rows = {
        "mu_eta_zero": force_change(finger, samples, {**friction, "on_surface": True}, {"on_surface": True}),
        "zero_thickness": force_change(finger, samples, {**friction, "on_surface": True},
                                       {**friction, "on_surface": False}),
        "zero_thickness_frictionless": force_change(finger, samples, {"on_surface": True}, {"on_surface": False}),
    }
    rows["mu_eta_zero"]["note"] = (f"mu = {MU:g}, eta = {1e3 * ETA_m:g} mm against mu = eta = 0, contacts on the "
                                   "palmar surface")
    rows["zero_thickness"]["note"] = (f"contacts on the palmar surface ({offset_text} off the axis) against on the "
                                      f"axis, mu = {MU:g}, eta = {1e3 * ETA_m:g} mm")
    rows["zero_thickness_frictionless"]["note"] = (f"contacts on the palmar surface ({offset_text} off the axis) "
                                                   "against on the axis, mu = eta = 0")
    elastic = locked_prb_summary["elastic"]
    rows["locked_prb"] = {
        "samples": elastic["samples"],
        "median_rel": elastic["median_force_error_rel"],
        "max_rel": elastic["max_force_error_rel"],
        "verdict_agreement": elastic["agreement_rate"],
        "note": "closed form with locked PRB joints ('elastic') against the full equilibrium with pins",
    }
    return rows
