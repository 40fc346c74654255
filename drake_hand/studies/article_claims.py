r"""The article's sentences as predicates over the experiments' data files: one verdict per sentence.

Every claim quotes one sentence of the article (its Sec. 4 *model* claims and its Sec. 5
*experiment* claims apart) and tests it in one or more *variants* (a reading of the model,
a reduction and plane, a placement and an engine). Each variant has its own verdict
computed from the data, and the sentence's verdict follows from its variants by one rule
(`SENTENCE_RULE`, docs/claims.md):

    (R1) supported    when every testable variant supports the sentence,
         contradicted when every testable variant contradicts it,
         untestable   when no variant is testable, or the testable variants disagree
                      (the verdict then depends on a reading the article does not fix,
                      and the evidence names which variant said what).

Inside a variant, a sentence about every item (every set, every diameter, every pair)
follows `ITEM_RULE`:

    (R2) contradicted when a testable item contradicts it, supported when at least one
         item is testable and all testable items support it, untestable otherwise; the
         untestable items are named with their reason.

Comparisons are strict where the article is strict, beyond a stated tolerance:

* forces: `SENSOR_RESOLUTION_N` (0.05 N), the resolution we assume of the article's
  0-10 N thin-film sensors (0.5 % of their range); a force at or below it reads as no
  force, and two forces closer than it are a tie (`untestable`);
* the Sec. 4.1 values (the article's *model outputs*): within `FORCE_VALUE_REL_TOL` (10 %);
* stable areas (Sec. 4.2): each area is computed on two grids (the fine one and every
  other node of it); with e_s = |A_fine(s) - A_coarse(s)| the grid error of set s,

      A(s) > A(t)  iff  A(s) - A(t) > e_s + e_t + c + AREA_REL_TOL * max(A(s), A(t))   (3)

  (c one coarse cell), ties are `untestable`, and a variant whose verdict differs between
  the two grids is `untestable` (grid convergence). In the ``elastic`` reduction links 1-4
  give the same stable region for the same middle link, so those comparisons are ties by
  construction and come out `untestable`;
* a set whose region is empty at both tensions says nothing about the tensions:
  `untestable`.

The data formats are those written by `drake_hand.studies.experiments` (``fig5``,
``regions``, ``fig7``, ``fig8``) and the finger's parameters (``finger``). This module
imports no physics: a claim is a function of the files, so anyone can recompute it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from drake_hand.article import (
    RECOMMENDED_SET,
    SEC41_FINAL_N,
    SEC41_MODEL_FORCES_N,
    SEC41_ONSET_N,
    SEC41_ORDER,
    SEC42_AVOID_SETS,
    SEC42_RANKING,
    SEC42_TENSIONS_N,
    SEC51_PAIR_DISCREPANCY_N,
    SEC52_SENSOR_RANGE_N,
    SEC52_DIAMETER_m,
)
from drake_hand.output import contact_label

SUPPORTED, CONTRADICTED, UNTESTABLE = VERDICTS = ("supported", "contradicted", "untestable")

# The article's film sensors read 0-10 N (IMS-C10A). We assume they resolve 0.5 % of that range,
# 0.05 N: force-sensing films under a rubber pad have an activation threshold of a few tens of
# grams-force and a repeatability of a few per cent, so 0.05 N is the fine end of what such a
# sensor tells from no force. A contact is *pressed* above it; forces closer than it are a tie.
SENSOR_RESOLUTION_N = 0.005 * (SEC52_SENSOR_RANGE_N[1] - SEC52_SENSOR_RANGE_N[0])
# Sec. 4.1 values (two significant digits of a model on a finger whose parameters were lost with
# the figures): reproduced when within 10 % of the article's number.
FORCE_VALUE_REL_TOL = 0.10
# Sec. 4.1 pairs "change alike" in the article's model: its numbers are equal (f1 = f5, f4 = f6);
# alike when the mean difference along the ramp is within 10 % of the pair's mean force.
PAIR_ALIKE_REL_TOL = 0.10
# Tendon forces compared to 0.05 N: the article sets them in steps of 0.5 N (3.5, 4, 4.5, 5 N), and a
# tendon load cell of a 0-50 N range resolves about 0.1 % of it.
TENDON_TOL_N = 0.05
# Sec. 5.1 discrepancies are quoted to 0.01 N: one discrepancy "surpasses" another beyond that.
DISCREPANCY_TOL_N = 0.01
# Stable areas: Eq. (3)'s relative part.
AREA_REL_TOL = 0.01
# Sec. 4.2 ranking: supported when at least 3/4 of the testable pairs the article orders strictly are
# ordered alike (the ranking is read off figures by eye), with at least half of its 20 pairs testable.
RANKING_CONCORDANCE = 0.75
RANKING_MIN_TESTABLE = 0.5
# Sec. 4.2 "significantly lower" stiffness: at least an order of magnitude.
STIFFNESS_RATIO = 10.0
# Sec. 5.2 "often ... significant impact": a first touch of link 1 is an impact when the sensor's
# peak within IMPACT_PEAK_s of the touch is at least IMPACT_RATIO times its mean over the
# following IMPACT_BASELINE_s window and exceeds it by 2 sensor resolutions; "often" is at least
# half of the {1, 6, 7} closings in which link 1 is touched.
# The peak is the largest force held for IMPACT_HOLD_s (every sample of a window that long reads
# it): the simulation's first contact step carries the impact's impulse over one time step h, a
# reading that grows as h shrinks (2.0 N at h = 0.1 ms, 6.3 N at 25 us on the article finger's
# 60 mm {1,6,7} set-up), while the pulse after it (about 1.6 N for 2-3 ms, decaying over 8 ms)
# is the same at both steps: that is what a sensor of ~1 kHz reads.
IMPACT_PEAK_s = 0.02
IMPACT_HOLD_s = 0.001
IMPACT_BASELINE_s = (0.02, 0.1)
IMPACT_RATIO = 2.0
OFTEN_SHARE = 0.5
# The largest tendon moment arm an adult finger holds: half of an 18 mm thick finger (adult
# fingers are 15-18 mm thick), the pulley inside the finger.
PLAUSIBLE_PULLEY_RADIUS_m = 0.009
# Readings of the Fig. 5 pin data: the article's model (closed form at the locked onset posture,
# each contact balanced by the joint at the base of its link, the proximal joints locked) and the
# frictional closing on a pin that sticks with every joint free.
READINGS = {"locked": "closed_form_contact_N", "free": "force_N"}
SOURCES = ("quasistatic-tension", "quasistatic-motor", "simulation")

SENTENCE_RULE = ("R1: supported when every testable variant supports the sentence, contradicted when every "
                 "testable variant contradicts it, untestable when no variant is testable or the testable "
                 "variants disagree")
ITEM_RULE = ("R2: contradicted when a testable item contradicts it, supported when at least one item is testable "
             "and every testable item supports it, untestable otherwise")
OFTEN_RULE = (f"supported when at least {OFTEN_SHARE:.0%} of the testable items support it, contradicted otherwise, "
              "untestable with no testable item")
RANKING_RULE = (f"supported when at least {RANKING_CONCORDANCE:.0%} of the testable pairs are ordered as the article "
                f"orders them, with at least {RANKING_MIN_TESTABLE:.0%} of its pairs testable; untestable below that")


@dataclasses.dataclass(frozen=True)
class Item:
    """One item of a variant (a set, a diameter, a pair): its verdict and the numbers that decided it."""

    name: str
    verdict: str
    evidence: str

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class Variant:
    """One reading of a sentence, with its own verdict."""

    name: str
    verdict: str
    evidence: str
    items: tuple[Item, ...] = ()
    rule: str = ITEM_RULE

    def as_dict(self) -> dict:
        return {"variant": self.name, "verdict": self.verdict, "evidence": self.evidence, "rule": self.rule,
                "items": [item.as_dict() for item in self.items]}


@dataclasses.dataclass(frozen=True)
class Claim:
    """One sentence of the article, its verdict (rule R1 over its variants) and its variants.

    Args:
        id: stable id (no variant suffix).
        section: the article's section (``4.1`` ...).
        kind: ``model`` (Sec. 4: the article's analysis) or ``experiment`` (Sec. 5).
        quote: the article's words.
        claim: what we test, in our words.
        tolerance: the tolerance and threshold of the test.
        model: the finger model.
        verdict, evidence: the sentence's verdict and why.
        variants: each reading with its verdict.
    """

    id: str
    section: str
    kind: str
    quote: str
    claim: str
    tolerance: str
    model: str
    verdict: str
    evidence: str
    variants: tuple[Variant, ...] = ()
    rule: str = SENTENCE_RULE

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    def as_dict(self) -> dict:
        return {"id": self.id, "section": self.section, "kind": self.kind, "quote": self.quote, "claim": self.claim,
                "tolerance": self.tolerance, "model": self.model, "verdict": self.verdict, "evidence": self.evidence,
                "rule": self.rule, "variants": [variant.as_dict() for variant in self.variants]}


# -- the rules -------------------------------------------------------------------------------------


def every_item(name: str, items: Sequence[Item], *, empty: str = "no testable item") -> Variant:
    """Rule R2 over ``items``."""
    verdicts = [item.verdict for item in items]
    if CONTRADICTED in verdicts:
        verdict = CONTRADICTED
    elif SUPPORTED in verdicts:
        verdict = SUPPORTED
    else:
        verdict = UNTESTABLE
    evidence = "; ".join(f"{item.name}: {item.evidence}" for item in items) or empty
    return Variant(name, verdict, evidence, tuple(items), ITEM_RULE)


def often(name: str, items: Sequence[Item], share: float = OFTEN_SHARE) -> Variant:
    """At least ``share`` of the testable items support it."""
    testable = [item for item in items if item.verdict != UNTESTABLE]
    evidence = "; ".join(f"{item.name}: {item.evidence}" for item in items) or "no item"
    if not testable:
        return Variant(name, UNTESTABLE, evidence, tuple(items), OFTEN_RULE)
    hits = sum(item.verdict == SUPPORTED for item in testable)
    verdict = SUPPORTED if hits >= share * len(testable) else CONTRADICTED
    return Variant(name, verdict, f"{hits}/{len(testable)} testable: {evidence}", tuple(items), OFTEN_RULE)


def sentence_verdict(variants: Sequence[Variant]) -> tuple[str, str]:
    """Rule R1: the sentence's verdict from its variants, and the reason."""
    testable = [v for v in variants if v.verdict != UNTESTABLE]
    names = {verdict: [v.name for v in testable if v.verdict == verdict] for verdict in (SUPPORTED, CONTRADICTED)}
    if not testable:
        reasons = "; ".join(f"{v.name}: {v.evidence}" for v in variants)
        return UNTESTABLE, f"no variant is testable ({reasons})" if variants else "no variant"
    if names[SUPPORTED] and names[CONTRADICTED]:
        return UNTESTABLE, (f"the variants disagree: supported in {', '.join(names[SUPPORTED])}, contradicted in "
                            f"{', '.join(names[CONTRADICTED])}")
    verdict = testable[0].verdict
    untested = [v.name for v in variants if v.verdict == UNTESTABLE]
    return verdict, (f"{verdict} in every testable variant ({', '.join(v.name for v in testable)})"
                     + (f"; untestable: {', '.join(untested)}" if untested else ""))


def _claim(claim_id: str, section: str, kind: str, quote: str, text: str, tolerance: str, model: str,
           variants: Sequence[Variant]) -> Claim:
    verdict, reason = sentence_verdict(variants)
    details = " | ".join(f"[{v.name}] {v.verdict}: {v.evidence}" for v in variants)
    return Claim(claim_id, section, kind, quote, text, tolerance, model, verdict,
                 f"{reason}. {details}" if details else reason, tuple(variants))


def _missing(claim_id: str, section: str, kind: str, quote: str, text: str, tolerance: str, model: str,
             why: str) -> Claim:
    return Claim(claim_id, section, kind, quote, text, tolerance, model, UNTESTABLE, why, ())


def compare(a: float, b: float, tolerance: float) -> str:
    """``>`` when a exceeds b by more than ``tolerance``, ``<`` when b exceeds a by more, else ``=`` (a tie)."""
    if a - b > tolerance:
        return ">"
    if b - a > tolerance:
        return "<"
    return "="


# -- Sec. 4.1 and 5.1: the Fig. 5 pins ----------------------------------------------------------------


def _curves(fig5: dict) -> dict[int, dict]:
    return {int(curve["link"]): curve for curve in fig5["curves"]}


def pin_trouble(curve: dict) -> str:
    """Why a free-reading pin curve cannot be read ("" when it can): the closing failed, the pin slid or was
    lost, or another link touched."""
    if curve.get("error"):
        return f"the closing failed: {curve['error']}"
    forces = curve["force_N"]
    if forces and max(forces) > SENSOR_RESOLUTION_N and forces[-1] <= SENSOR_RESOLUTION_N:
        return f"the pin lost contact before the final tension (largest force {max(forces):.3f} N)"
    if any(curve.get("sliding", [])):
        return "the pin slid along the link"
    if int(curve["link"]) == 1:
        # Link 1 hangs on one joint: its torque balance is one equation for the sticking pin's two force
        # components, so rigid statics leaves the force undetermined (the closing reports whatever its
        # regularisation picks: 2.7, 0.13 and 2.4 N at consecutive steps on the article finger).
        return ("a pin that sticks on link 1 is statically indeterminate: the MCP's balance is one equation for "
                "the contact's two force components")
    if curve["other_links_N"] and max(curve["other_links_N"]) > SENSOR_RESOLUTION_N:
        return f"another link touched the pin ({max(curve['other_links_N']):.3f} N)"
    return ""


def _final_forces(fig5: dict, reading: str) -> tuple[dict[int, float], dict[int, str]]:
    """The force at the final tension per link in ``reading``, and the links that cannot be read (why)."""
    forces, trouble = {}, {}
    for link, curve in _curves(fig5).items():
        why = pin_trouble(curve) if reading == "free" else ""
        if why:
            trouble[link] = why
        else:
            forces[link] = float(curve[READINGS[reading]][-1])
    return forces, trouble


def _ramp(curve: dict, reading: str, fig5: dict, points: int = 21) -> np.ndarray:
    """The reading's force on ``points`` tensions from the onset to the final tension."""
    grid = np.linspace(fig5["tendon_onset_N"], fig5["tendon_final_N"], points)
    return np.interp(grid, np.asarray(curve["tendon_N"]), np.asarray(curve[READINGS[reading]]))


def _mcp_note(curve: dict, article_N: float, fig5: dict, *, at_onset: bool = False) -> str:
    """Why the every-joint-free reading cannot reach ``article_N``: the soft MCP hinge balances the pin
    (at the closing's final state, or ``at_onset``: the finger held at the onset posture)."""
    prefix = "mcp_onset_" if at_onset else "mcp_"
    lever, torque = curve.get(prefix + "lever_m"), curve.get(prefix + "torque_Nm")
    if not lever or torque is None or lever <= 0:
        return ""
    bound = torque / lever
    rise = fig5["tendon_final_N"] - fig5["tendon_onset_N"]
    needed = article_N * lever / rise
    where = " at the onset posture" if at_onset else ""
    text = (f" (with every joint free the MCP hinge balances the pin{where}: (T r1 - k1 q1)/lever = "
            f"{torque * 1e3:.2f} N·mm / "
            f"{lever * 1e3:.1f} mm = {bound:.2f} N; {article_N:.2f} N would need r1 >= {needed * 1e3:.1f} mm, the "
            f"tension rise {rise:g} N over the lever")
    if needed > PLAUSIBLE_PULLEY_RADIUS_m:
        text += (f": no plausible finger of this geometry satisfies it, a pulley inside an adult finger is at most "
                 f"{PLAUSIBLE_PULLEY_RADIUS_m * 1e3:.0f} mm from the joint")
    return text + ")"


def _tendon_to_reach(curve: dict, reading: str, force_N: float) -> float:
    """The tendon force at which the reading's force first reaches ``force_N`` (linear between samples)."""
    tendon, values = np.asarray(curve["tendon_N"]), np.asarray(curve[READINGS[reading]])
    index = int(np.argmax(values >= force_N))
    if index == 0:
        return float(tendon[0])
    t0, t1, f0, f1 = tendon[index - 1], tendon[index], values[index - 1], values[index]
    return float(t0 + (force_N - f0) / (f1 - f0) * (t1 - t0))


def _least_tendon_variant(reading: str, curves: dict, forces: dict[int, float], trouble: dict[int, str]) -> Variant:
    """Link 2 against every other readable link: the tendon force each needs to press the common force."""
    if 2 not in forces:
        return every_item(reading, [Item("link 2", UNTESTABLE, trouble.get(2, "link 2 not pinned"))])
    target = min(forces.values())
    if target <= 2 * SENSOR_RESOLUTION_N:
        return every_item(reading, [Item("force", UNTESTABLE, f"the smallest final force {target:.3f} N is within "
                                         f"two sensor resolutions of zero")])
    needed = {link: _tendon_to_reach(curves[link], reading, target) for link in forces}
    items = []
    for link in sorted(set(curves) - {2}):
        name = f"link 2 vs link {link}"
        if link not in needed:
            items.append(Item(name, UNTESTABLE, trouble.get(link, "not pinned")))
            continue
        margin = needed[link] - needed[2]
        evidence = f"T {needed[2]:.3f} N vs {needed[link]:.3f} N to press {target:.3f} N"
        if link == 3:   # the pair of link 2 (Sec. 4.1): "peaks" asks only that link 3 needs no less
            verdict = CONTRADICTED if margin < -TENDON_TOL_N else SUPPORTED
        else:
            verdict = SUPPORTED if margin > TENDON_TOL_N else CONTRADICTED if margin < -TENDON_TOL_N else UNTESTABLE
            evidence += " (a tie within the tolerance)" if verdict == UNTESTABLE else ""
        items.append(Item(name, verdict, evidence))
    return every_item(reading, items)


def sec41_claims(fig5: dict, model: str) -> list[Claim]:
    curves = _curves(fig5)
    claims = []
    onset, final = fig5["tendon_onset_N"], fig5["tendon_final_N"]
    res = SENSOR_RESOLUTION_N

    # 1. Forces rise with the tendon.
    variants = []
    for reading in READINGS:
        items = []
        for link, curve in sorted(curves.items()):
            why = pin_trouble(curve) if reading == "free" else ""
            if why:
                items.append(Item(f"link {link}", UNTESTABLE, why))
                continue
            tendon, values = np.asarray(curve["tendon_N"]), np.asarray(curve[READINGS[reading]])
            ramp = values[tendon >= onset - 1e-9]   # the recorded samples from the onset on
            rise, drop = float(ramp[-1] - ramp[0]), float(np.max(-np.diff(ramp), initial=0.0))
            holds = rise > res and drop <= res
            items.append(Item(f"link {link}", SUPPORTED if holds else CONTRADICTED,
                              f"f{link} {ramp[0]:.3f} -> {ramp[-1]:.3f} N, largest drop {drop:.3f} N"))
        variants.append(every_item(reading, items))
    claims.append(_claim(
        "sec41-force-rises", "4.1", "model",
        "as the finger makes contact with the object, the contact force increases in tandem with the tendon force",
        f"after the onset at {onset:g} N, each single-contact force rises with the tendon up to {final:g} N",
        f"rises by more than {res:g} N (sensor resolution) and never drops by more than it", model, variants))

    # 2. The article's model values (model outputs, not measurements).
    variants = []
    given = {link: f for link, f in SEC41_MODEL_FORCES_N.items() if f is not None}
    for reading in READINGS:
        forces, trouble = _final_forces(fig5, reading)
        items = []
        for link, article in given.items():
            if link in trouble or link not in forces:
                note = _mcp_note(curves[link], article, fig5, at_onset=True) if link in curves else ""
                items.append(Item(f"f{link}", UNTESTABLE, trouble.get(link, "link not pinned") + note))
                continue
            ours = forces[link]
            holds = abs(ours - article) <= FORCE_VALUE_REL_TOL * article
            note = "" if holds or reading != "free" or ours >= article else _mcp_note(curves[link], article, fig5)
            items.append(Item(f"f{link}", SUPPORTED if holds else CONTRADICTED,
                              f"{ours:.3f} N vs the article's model {article:.2f} N{note}"))
        variants.append(every_item(reading, items))
    claims.append(_claim(
        "sec41-force-values", "4.1", "model",
        f"when T increases to {SEC41_FINAL_N:g} N (contact at {SEC41_ONSET_N:g} N), f1 = f5 = 0.94 N, "
        "f4 = f6 = 1.78 N, "
        "f7 = 0.68 N",
        "the single-contact forces at 5 N equal the article's model outputs (its closed form, not measurements)",
        f"within {FORCE_VALUE_REL_TOL:.0%} of each value", model, variants))

    # 3. Pairs alike (the model's pairing).
    variants = []
    for reading in READINGS:
        items = []
        for a, b in (tuple(pair) for pair in fig5["pairs"]):
            why = "; ".join(pin_trouble(curves[link]) for link in (a, b)
                            if reading == "free" and pin_trouble(curves[link]))
            if why:
                items.append(Item(f"{a},{b}", UNTESTABLE, why))
                continue
            fa, fb = _ramp(curves[a], reading, fig5), _ramp(curves[b], reading, fig5)
            gap = float(np.mean(np.abs(fa - fb)))
            scale = PAIR_ALIKE_REL_TOL * float(np.mean(0.5 * (fa + fb)))
            items.append(Item(f"{a},{b}", SUPPORTED if gap <= scale else CONTRADICTED,
                              f"mean |f{a} - f{b}| {gap:.3f} N (tolerance {scale:.3f} N)"))
        variants.append(every_item(reading, items))
    claims.append(_claim(
        "sec41-pairs-alike", "4.1", "model",
        "following the initiation of contact, the alterations in contact forces on links 1 and 5 exhibit consistency, "
        "the changes on links 2 and 3 display correspondence, and the variations in links 4 and 6 maintain uniformity",
        "in the model, the force on links 1 and 5, on 2 and 3, and on 4 and 6 changes alike along the ramp",
        f"mean difference over the ramp within {PAIR_ALIKE_REL_TOL:.0%} of the pair's mean force", model, variants))

    # 4. Links 2-3 best, and the order {2,3} > {4,6} > {1,5} > 7.
    for claim_id, quote, text, groups in (
            ("sec41-links23-best", "when the contact point lies on links 2 and 3, the force transmission efficiency "
             "is the highest", "a single contact on link 2 or 3 receives more force than one on any other link",
             (SEC41_ORDER[0], tuple(link for group in SEC41_ORDER[1:] for link in group))),
            ("sec41-order", "the force transmission efficiency is the highest [on links 2 and 3], followed by links 4 "
             "and 6 (and, by its values, 1 and 5 at 0.94 N, then 7 at 0.68 N)",
             "single-contact forces order as {2,3} > {4,6} > {1,5} > {7}", SEC41_ORDER)):
        variants = []
        for reading in READINGS:
            forces, trouble = _final_forces(fig5, reading)
            items = []
            for upper, lower in zip(groups[:-1], groups[1:]):
                name = f"{contact_label(upper)} > {contact_label(lower)}"
                missing = [link for link in upper + lower if link not in forces]
                if missing:
                    items.append(Item(name, UNTESTABLE, "; ".join(f"link {link}: {trouble.get(link, 'not pinned')}"
                                                                  for link in missing)))
                    continue
                low, high = min(forces[link] for link in upper), max(forces[link] for link in lower)
                relation = compare(low, high, res)
                verdict = {">": SUPPORTED, "<": CONTRADICTED, "=": UNTESTABLE}[relation]
                items.append(Item(name, verdict, f"min {low:.3f} N vs max {high:.3f} N"
                                  + (" (a tie within the resolution)" if relation == "=" else "")))
            variants.append(every_item(reading, items))
        claims.append(_claim(claim_id, "4.1", "model", quote, text,
                             f"strict, beyond the sensor resolution {res:g} N, at {final:g} N", model, variants))

    # 5. Sec. 4.2's reading of Fig. 3: a contact on link 2 presses with the least tendon force.
    variants = []
    for reading in READINGS:
        forces, trouble = _final_forces(fig5, reading)
        variants.append(_least_tendon_variant(reading, curves, forces, trouble))
    claims.append(_claim(
        "sec42-link2-least-tendon", "4.2", "model",
        "when the contact point resides on link 2, the force transmission efficiency peaks, leading to minimized "
        "energy dissipation",
        "a single contact on link 2 reaches a given force at a lower tendon force than one on any other link "
        "(link 3, its pair, at most as low)",
        f"the force: the smallest of the links' final forces (every pin reaches it); strict beyond "
        f"{TENDON_TOL_N:g} N of tendon force against links 1, 4-7, and link 3 not lower by more than that",
        model, variants))

    # Sec. 5.1: the experiment's pairs alike within the measured discrepancy, and the discrepancies' order.
    variants = []
    differences: dict[str, dict[tuple, float]] = {}
    for reading in READINGS:
        items, differences[reading] = [], {}
        for a, b in (tuple(pair) for pair in fig5["pairs"]):
            why = "; ".join(pin_trouble(curves[link]) for link in (a, b)
                            if reading == "free" and pin_trouble(curves[link]))
            if why:
                items.append(Item(f"{a},{b}", UNTESTABLE, why))
                continue
            gap = float(np.mean(np.abs(_ramp(curves[a], reading, fig5) - _ramp(curves[b], reading, fig5))))
            differences[reading][(a, b)] = gap
            allowed = SEC51_PAIR_DISCREPANCY_N[(a, b)]
            items.append(Item(f"{a},{b}", SUPPORTED if gap <= allowed else CONTRADICTED,
                              f"mean |f{a} - f{b}| {gap:.3f} N (article measured {allowed:.2f} N)"))
        variants.append(every_item(reading, items))
    claims.append(_claim(
        "sec51-pairs-alike", "5.1", "experiment",
        "the measured contact forces on links 1 and 5 exhibit a notable alignment, as do those on links 2 and 3, and "
        "similarly on links 4 and 6 (mean absolute differences 0.09, 0.03 and 0.12 N)",
        "pressed on a stiff sensor, the two links of each pair give forces that differ no more than the article's "
        "measured pair discrepancy",
        "mean difference over the ramp at most the article's 0.09 / 0.03 / 0.12 N", model, variants))
    variants = []
    for reading in READINGS:
        gaps = differences[reading]
        items = []
        for outer in ((1, 5), (4, 6)):
            name = f"{contact_label(outer)} > {{2,3}}"
            if outer not in gaps or (2, 3) not in gaps:
                items.append(Item(name, UNTESTABLE, "a pair could not be read"))
                continue
            relation = compare(gaps[outer], gaps[(2, 3)], DISCREPANCY_TOL_N)
            items.append(Item(name, {">": SUPPORTED, "<": CONTRADICTED, "=": UNTESTABLE}[relation],
                              f"{gaps[outer]:.3f} N vs {gaps[(2, 3)]:.3f} N"))
        variants.append(every_item(reading, items))
    claims.append(_claim(
        "sec51-discrepancy-order", "5.1", "experiment",
        "the observed contact force discrepancies between links 1 and 5/links 4 and 6 surpass those observed between "
        "links 2 and 3",
        "the pair discrepancy of {1,5} and of {4,6} exceeds that of {2,3}",
        f"strict, beyond {DISCREPANCY_TOL_N:g} N (the article's precision)", model, variants))
    return claims


# -- Sec. 4.2: the stable regions ----------------------------------------------------------------------


def _region_table(regions: list[dict]) -> dict:
    """{(plane, reduction): {resolution: {(set, tension): (area, cell area)}}}."""
    table: dict = {}
    for r in regions:
        key = (r["plane"], r["reduction"])
        table.setdefault(key, {}).setdefault(int(r["resolution"]), {})[(tuple(r["contacts"]), float(r["tendon_N"]))] = (
            float(r["stable_area"]), float(r["cell_area"]))
    return table


class _Areas:
    """The areas of one (plane, reduction) at two resolutions, and Eq. (3)'s comparisons."""

    def __init__(self, by_resolution: dict):
        self.fine, self.coarse = max(by_resolution), min(by_resolution)
        self.data = by_resolution
        self.cell = max(cell for _, cell in by_resolution[self.coarse].values())

    def area(self, s, tendon_N, grid):
        return self.data[grid][(tuple(s), tendon_N)][0]

    def error(self, s, tendon_N):
        return abs(self.area(s, tendon_N, self.fine) - self.area(s, tendon_N, self.coarse))

    def has(self, s, tendon_N) -> bool:
        return all((tuple(s), tendon_N) in self.data[g] for g in (self.fine, self.coarse))

    def tolerance(self, s, t, tendon_s, tendon_t) -> float:
        larger = max(self.area(s, tendon_s, self.fine), self.area(t, tendon_t, self.fine))
        return self.error(s, tendon_s) + self.error(t, tendon_t) + self.cell + AREA_REL_TOL * larger

    def compare(self, s, t, grid, tendon_s, tendon_t=None) -> str:
        tendon_t = tendon_s if tendon_t is None else tendon_t
        return compare(self.area(s, tendon_s, grid), self.area(t, tendon_t, grid),
                       self.tolerance(s, t, tendon_s, tendon_t))


def _two_grids(name: str, areas: _Areas, at_grid: Callable[[int], Variant]) -> Variant:
    """The variant at each grid; untestable when its verdict flips between them (grid convergence)."""
    fine, coarse = at_grid(areas.fine), at_grid(areas.coarse)
    if fine.verdict == coarse.verdict:
        return dataclasses.replace(fine, name=name, evidence=f"{fine.evidence} (same verdict on the "
                                                               f"{areas.coarse}² grid)")
    return Variant(name, UNTESTABLE, f"the verdict flips between grids: {fine.verdict} on {areas.fine}², "
                                     f"{coarse.verdict} on {areas.coarse}² ({fine.evidence})", fine.items, fine.rule)


def _relation_verdict(relation: str, wanted: str) -> str:
    if relation == "=":
        return UNTESTABLE
    return SUPPORTED if relation == wanted else CONTRADICTED


def sec42_claims(regions: list[dict], finger: dict | None, model: str) -> list[Claim]:
    claims = []
    low, high = SEC42_TENSIONS_N
    table = _region_table(regions)
    combos = sorted(table)
    units = {r["plane"]: r["area_units"] for r in regions}
    tol_text = ("Eq. (3): a difference beyond both grids' error, one coarse cell and "
                f"{AREA_REL_TOL:.0%}; ties and grid flips untestable")

    def by_variant(make: Callable[[_Areas, int, str], Variant]) -> list[Variant]:
        out = []
        for plane, reduction in combos:
            if len(table[(plane, reduction)]) < 2:
                out.append(Variant(f"{reduction}/{plane}", UNTESTABLE,
                                   "computed on one grid only: no convergence check"))
                continue
            areas = _Areas(table[(plane, reduction)])
            name = f"{reduction}/{plane}"
            out.append(_two_grids(name, areas, lambda grid, a=areas, p=plane: make(a, grid, units[p])))
        return out

    def sets_of(areas: _Areas, tendon_N):
        return sorted({s for (s, t) in areas.data[areas.fine] if t == tendon_N})

    # Larger tension, larger region.
    def larger(areas: _Areas, grid: int, unit: str) -> Variant:
        items = []
        for s in sets_of(areas, high):
            if not areas.has(s, low):
                items.append(Item(contact_label(s), UNTESTABLE, f"no region at {low:g} N"))
                continue
            a_low, a_high = areas.area(s, low, grid), areas.area(s, high, grid)
            empty = all(areas.area(s, t, g) == 0 for t in (low, high) for g in (areas.fine, areas.coarse))
            if empty:
                items.append(Item(contact_label(s), UNTESTABLE, "empty at both tensions"))
                continue
            relation = areas.compare(s, s, grid, high, low)
            items.append(Item(contact_label(s), _relation_verdict(relation, ">"),
                              f"{a_high:.3g} vs {a_low:.3g} {unit}" + (" (a tie)" if relation == "=" else "")))
        return every_item("", items)

    claims.append(_claim(
        "sec42-larger-tension", "4.2", "model",
        "within the same grasping configuration, the stable contact region at T = 5 N surpasses that at T = 4 N",
        f"every three-contact set's stable region is larger at {high:g} N than at {low:g} N (one posture for both)",
        tol_text, model, by_variant(larger)))

    article_rank = {tuple(s): rank for s, rank in SEC42_RANKING}

    def ordered_pairs(areas, grid, pairs):
        items = []
        for s, t in pairs:
            if not (areas.has(s, high) and areas.has(t, high)):
                items.append(Item(f"{contact_label(s)} > {contact_label(t)}", UNTESTABLE, "not computed"))
                continue
            relation = areas.compare(s, t, grid, high)
            items.append(Item(f"{contact_label(s)} > {contact_label(t)}", _relation_verdict(relation, ">"),
                              f"{areas.area(s, high, grid):.3g} vs {areas.area(t, high, grid):.3g}"
                              + (" (a tie)" if relation == "=" else "")))
        return items

    # The ranking.
    def ranking(areas: _Areas, grid: int, unit: str) -> Variant:
        pairs = [(s, t) for s in article_rank for t in article_rank if article_rank[s] < article_rank[t]]
        items = ordered_pairs(areas, grid, pairs)
        testable = [item for item in items if item.verdict != UNTESTABLE]
        alike = sum(item.verdict == SUPPORTED for item in testable)
        order = " > ".join(f"{contact_label(s)} {areas.area(s, high, grid):.3g}"
                           for s in sorted(sets_of(areas, high), key=lambda s: -areas.area(s, high, grid)))
        summary = (f"{alike}/{len(testable)} testable pairs alike, {len(items) - len(testable)} ties; "
                   f"ours ({unit}): {order}")
        if len(testable) < RANKING_MIN_TESTABLE * len(items) or not testable:
            return Variant("", UNTESTABLE, f"too few testable pairs: {summary}", tuple(items), RANKING_RULE)
        verdict = SUPPORTED if alike >= RANKING_CONCORDANCE * len(testable) else CONTRADICTED
        return Variant("", verdict, summary, tuple(items), RANKING_RULE)

    claims.append(_claim(
        "sec42-ranking", "4.2", "model",
        "the configurations featuring larger stable contact regions include links 1, 5, 7 and links 2, 6, 7; the "
        "subsequent favorable ones 2, 5, 7; 3, 5, 7; 4, 5, 7; 4, 6, 7; 1, 6, 7 and 3, 6, 7 exhibit smaller regions",
        f"the 8 sets rank by stable area at {high:g} N as the article orders them", tol_text + "; " + RANKING_RULE,
        model, by_variant(ranking)))

    # The two small sets, to avoid.
    def avoid(areas: _Areas, grid: int, unit: str) -> Variant:
        others = [s for s in article_rank if s not in SEC42_AVOID_SETS]
        return every_item("", ordered_pairs(areas, grid, [(t, s) for s in SEC42_AVOID_SETS for t in others]))

    claims.append(_claim(
        "sec42-avoid-small-sets", "4.2", "model",
        "the grasping configurations with contact points on links 1, 6, and 7, as well as links 3, 6, and 7, exhibit "
        "smaller stable contact regions and are recommended to be avoided",
        f"{{1,6,7}} and {{3,6,7}} each have a smaller stable region than each of the other six sets at {high:g} N",
        tol_text, model, by_variant(avoid)))

    # Avoid link 1.
    def link1(areas: _Areas, grid: int, unit: str) -> Variant:
        sets = sets_of(areas, high)
        with_one, without = [s for s in sets if 1 in s], [s for s in sets if 1 not in s]
        if not with_one or not without:
            return Variant("", UNTESTABLE, "sets with and without link 1 needed")
        mean = {key: float(np.mean([areas.area(s, high, grid) for s in group]))
                for key, group in (("with", with_one), ("without", without))}
        errors = float(np.mean([areas.error(s, high) for s in with_one])
                       + np.mean([areas.error(s, high) for s in without]))
        tolerance = errors + areas.cell + AREA_REL_TOL * max(mean.values())
        relation = compare(mean["without"], mean["with"], tolerance)
        return Variant("", _relation_verdict(relation, ">"),
                       f"mean area with link 1 {mean['with']:.3g} {unit}, without {mean['without']:.3g} {unit}"
                       + (" (a tie: in this reading the proximal link does not change the region)" if relation == "="
                          else ""))

    claims.append(_claim(
        "sec42-avoid-link1", "4.2", "model",
        "it is advisable to refrain from initiating contact with link 1 when the finger comes into contact with an "
        "object",
        f"sets with a contact on link 1 have smaller stable regions, on average, than the others at {high:g} N",
        tol_text, model, by_variant(link1)))

    # {2,6,7} best.
    def best(areas: _Areas, grid: int, unit: str) -> Variant:
        if not areas.has(RECOMMENDED_SET, high):
            return Variant("", UNTESTABLE, "{2,6,7} not computed")
        others = [s for s in sets_of(areas, high) if s != RECOMMENDED_SET]
        relations = {s: areas.compare(RECOMMENDED_SET, s, grid, high) for s in others}
        mine = areas.area(RECOMMENDED_SET, high, grid)
        larger_sets = [s for s, r in relations.items() if r == "<"]
        tied = [s for s, r in relations.items() if r == "="]
        if larger_sets:
            leader = max(larger_sets, key=lambda s: areas.area(s, high, grid))
            return Variant("", CONTRADICTED, f"{{2,6,7}} {mine:.3g} {unit}, larger: {contact_label(leader)} "
                                             f"{areas.area(leader, high, grid):.3g} {unit}")
        if tied:
            return Variant("", UNTESTABLE, f"{{2,6,7}} {mine:.3g} {unit} ties with "
                                           + ", ".join(contact_label(s) for s in tied))
        return Variant("", SUPPORTED, f"{{2,6,7}} {mine:.3g} {unit}, next "
                                      f"{max(areas.area(s, high, grid) for s in others):.3g} {unit}")

    claims.append(_claim(
        "sec42-best-set", "4.2", "model",
        "the optimal grasping configuration involves contact points on links 2, 6, and 7",
        f"{{2,6,7}} has the largest stable region of the 8 sets at {high:g} N", tol_text, model, by_variant(best)))

    # Hinges softer than the flexible segments (a property of the model).
    tolerance = f"at least {STIFFNESS_RATIO:g} times softer (an order of magnitude)"
    quote = ("the torsion spring stiffness at elastic joints is significantly lower than the equivalent elastic "
             "stiffness of flexible finger segments")
    text = "every hinge (MCP, PIP, DIP) is softer than every pseudo-rigid-body joint of the flexible segments"
    if not finger:
        claims.append(_missing("sec42-hinges-softer", "4.2", "model", quote, text, tolerance, model,
                               "the finger's parameters were not written"))
    else:
        k = np.asarray(finger["stiffness_Nm_per_rad"], float)
        elastic = np.asarray(finger["elastic"], bool)
        stiffest_hinge, softest_prb = float(np.max(k[elastic])), float(np.min(k[~elastic]))
        holds = softest_prb >= STIFFNESS_RATIO * stiffest_hinge
        variant = Variant("model", SUPPORTED if holds else CONTRADICTED,
                          f"stiffest hinge {stiffest_hinge:.3g} N·m/rad, softest PRB joint {softest_prb:.3g} N·m/rad "
                          f"(ratio {softest_prb / stiffest_hinge:.1f})")
        claims.append(_claim("sec42-hinges-softer", "4.2", "model", quote, text, tolerance, model, [variant]))
    return claims


# -- Sec. 5.2: the sensor layouts ----------------------------------------------------------------------


def history_forces(run: dict, source: str) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """(forces (K, n), axis (K,), "") of a run's closing by ``source``, or (None, None, why)."""
    if not run.get("histories"):
        return None, None, run.get("setup_message") or "no placement"
    found = [h for h in run["histories"] if h["source"] == source]
    if not found:
        return None, None, f"no {source} closing"
    if found[0]["error"] or not found[0]["forces_N"]:
        return None, None, f"the closing failed: {found[0]['error'] or 'no samples'}"
    return np.asarray(found[0]["forces_N"], float), np.asarray(found[0]["axis"], float), ""


def link1_spike(forces: np.ndarray, times_s: np.ndarray) -> dict | None:
    """Link 1's first touch in a simulated closing: time, peak within `IMPACT_PEAK_s` (held for
    `IMPACT_HOLD_s`), and the mean force over `IMPACT_BASELINE_s` after the touch (None when link 1 is
    never touched, or the closing ends before the baseline window)."""
    column = forces[:, 0]
    touched = np.flatnonzero(column > SENSOR_RESOLUTION_N)
    if not len(touched):
        return None
    t0 = float(times_s[touched[0]])
    base = (times_s > t0 + IMPACT_BASELINE_s[0]) & (times_s <= t0 + IMPACT_BASELINE_s[1])
    if not np.any(base):
        return None
    held = []   # per sample in the peak window: the smallest force over the IMPACT_HOLD_s from it
    for k in np.flatnonzero((times_s >= t0) & (times_s <= t0 + IMPACT_PEAK_s)):
        end = np.flatnonzero(times_s >= times_s[k] + IMPACT_HOLD_s - 1e-9)
        if len(end):
            held.append(float(np.min(column[k:end[0] + 1])))
    return {"touch_s": t0, "peak_N": max(held, default=0.0), "baseline_N": float(np.mean(column[base]))}


def _runs(fig7: dict, sensors, placement: str) -> list[dict]:
    return [run for run in fig7["runs"] if tuple(run["sensors"]) == tuple(sensors) and run["placement"] == placement]


def _diameter(run: dict) -> str:
    return f"{1e3 * run['diameter_m']:.0f} mm"


def sec52_claims(fig7: dict, model: str) -> list[Claim]:
    res = SENSOR_RESOLUTION_N
    placements = sorted({run["placement"] for run in fig7["runs"]}, key=lambda p: (p != "geometric", p))
    sensor_words = "read on the instrumented links only, pressed above the sensor resolution"
    claims = []

    def by_run(sensors, runs_placements, check: Callable[[dict, np.ndarray, np.ndarray], Item | None],
               rule=every_item, sources=SOURCES, only=None) -> list[Variant]:
        variants = []
        for placement in runs_placements:
            for source in sources:
                items = []
                for run in _runs(fig7, sensors, placement):
                    if only is not None and not only(run):
                        continue
                    forces, axis, why = history_forces(run, source)
                    if forces is None:
                        items.append(Item(_diameter(run), UNTESTABLE, why))
                        continue
                    item = check(run, forces, axis)
                    if item is not None:
                        items.append(item)
                variants.append(rule(f"{placement}/{source}", items))
        return variants

    def enveloped(run, forces, sensors) -> str:
        """"" when some sensor read force, else why the run says nothing."""
        columns = forces[:, [link - 1 for link in sensors]]
        return "" if np.any(columns > res) else "no sensor read force: the finger did not press the cylinder"

    s167 = (1, 6, 7)

    def link6(run, forces, axis):
        why = enveloped(run, forces, s167)
        if why:
            return Item(_diameter(run), UNTESTABLE, why)
        peak = float(np.max(forces[:, 5]))
        return Item(_diameter(run), SUPPORTED if peak <= res else CONTRADICTED, f"max f6 {peak:.3f} N")

    claims.append(_claim(
        "sec52-167-link6-unloaded", "5.2", "experiment",
        "in cases where the contact points were positioned on links 1, 6, and 7, effective contact primarily occurred "
        "on links 1 and 7 (f1 > 0, f7 > 0, f6 = 0)",
        "with the cylinder placed where the finger's geometry touches links 1, 6 and 7, link 6's sensor reads no force "
        "throughout the closing", sensor_words, model, by_run(s167, ["geometric"], link6)))

    def link17(run, forces, axis):
        why = enveloped(run, forces, s167)
        if why:
            return Item(_diameter(run), UNTESTABLE, why)
        f1, f7 = float(np.max(forces[:, 0])), float(np.max(forces[:, 6]))
        return Item(_diameter(run), SUPPORTED if f1 > res and f7 > res else CONTRADICTED,
                    f"max f1 {f1:.3f} N, max f7 {f7:.3f} N")

    claims.append(_claim(
        "sec52-167-links1-7-pressed", "5.2", "experiment",
        "effective contact primarily occurred on links 1 and 7 (f1 > 0, f7 > 0)",
        "with the {1,6,7} layout, the sensors on links 1 and 7 both read force during the closing",
        sensor_words, model, by_run(s167, ["geometric"], link17)))

    def at84(run):
        return math.isclose(run["diameter_m"], SEC52_DIAMETER_m)

    def lost(run, forces, axis):
        f1, final = float(np.max(forces[:, 0])), float(forces[-1, 0])
        if f1 <= res:
            return Item(_diameter(run), CONTRADICTED, f"link 1 never pressed (max f1 {f1:.3f} N)")
        return Item(_diameter(run), SUPPORTED if final <= res else CONTRADICTED,
                    f"max f1 {f1:.3f} N, final f1 {final:.3f} N")

    def only7(run, forces, axis):
        final = forces[-1]
        f1, f6, f7 = float(final[0]), float(final[5]), float(final[6])
        holds = f7 > res and f1 <= res and f6 <= res
        return Item(_diameter(run), SUPPORTED if holds else CONTRADICTED,
                    f"final f1 {f1:.3f}, f6 {f6:.3f}, f7 {f7:.3f} N")

    has84 = any(at84(run) for run in fig7["runs"])
    for claim_id, quote, text, check in (
            ("sec52-167-84mm-link1-lost", "for the 84 mm diameter cylindrical object, the contact point on link 1 "
             "became ineffective as the grasping motion advanced",
             "on the 84 mm cylinder with the {1,6,7} layout, link 1's sensor reads force and then none at the end",
             lost),
            ("sec52-167-84mm-link7-only", "with enveloping grasp achieved solely through effective contact with link 7",
             "on the 84 mm cylinder with the {1,6,7} layout, at the end only link 7's sensor reads force", only7)):
        if not has84:
            claims.append(_missing(claim_id, "5.2", "experiment", quote, text, sensor_words, model,
                                   "84 mm not among the diameters"))
        else:
            claims.append(_claim(claim_id, "5.2", "experiment", quote, text, sensor_words, model,
                                 by_run(s167, ["geometric"], check, only=at84)))

    def all_pressed(run, forces, axis):
        columns = forces[:, [link - 1 for link in RECOMMENDED_SET]]
        together = np.flatnonzero(np.all(columns > res, axis=1))
        if not len(together):
            return Item(_diameter(run), CONTRADICTED, f"the three sensors never read force together (largest "
                                                      f"smallest {float(np.max(np.min(columns, axis=1))):.3f} N)")
        after = columns[together[0]:]
        held = bool(np.all(after > res))
        return Item(_diameter(run), SUPPORTED if held else CONTRADICTED,
                    f"{'held' if held else 'not held'} from the moment all three read force, smallest "
                    f"{float(np.min(after)):.3f} N")

    claims.append(_claim(
        "sec52-267-all-pressed", "5.2", "experiment",
        "in cases where contact points were located on links 2, 6, and 7, effective contact points were distributed "
        "across all three links throughout the process of enveloping various cylindrical objects "
        "(f2 > 0, f6 > 0, f7 > 0)",
        "with the {2,6,7} layout (the cylinder where the geometry touches links 2, 6, 7, or planned with friction), "
        "the three sensors all read force from the moment all three do to the end", sensor_words, model,
        by_run(RECOMMENDED_SET, placements, all_pressed)))

    def spike(run, forces, axis):
        found = link1_spike(forces, axis)
        if found is None:
            return Item(_diameter(run), UNTESTABLE, "link 1 never touched, or the closing ends within the baseline "
                                                    "window")
        excess = found["peak_N"] - found["baseline_N"]
        holds = found["peak_N"] >= IMPACT_RATIO * found["baseline_N"] and excess > 2 * res
        return Item(_diameter(run), SUPPORTED if holds else CONTRADICTED,
                    f"peak {found['peak_N']:.3f} N within {1e3 * IMPACT_PEAK_s:g} ms of the touch, then "
                    f"{found['baseline_N']:.3f} N on average over {1e3 * IMPACT_BASELINE_s[0]:g}-"
                    f"{1e3 * IMPACT_BASELINE_s[1]:g} ms")

    claims.append(_claim(
        "sec52-link1-impact", "5.2", "experiment",
        "initial contact between the finger and link 1 often resulted in significant impact",
        "in the {1,6,7} closings of the simulation, link 1's first touch is a force spike in at least half of them",
        f"spike: peak (held {1e3 * IMPACT_HOLD_s:g} ms) >= {IMPACT_RATIO:g} x the mean force "
        f"{1e3 * IMPACT_BASELINE_s[0]:g}-"
        f"{1e3 * IMPACT_BASELINE_s[1]:g} ms later, and above it by {2 * res:g} N; often: {OFTEN_SHARE:.0%} of the runs",
        model, by_run(s167, ["geometric"], spike, rule=often, sources=("simulation",))))

    # The model's prediction at the set-up posture against the sensors at the end of the closing.
    variants = []
    reductions = sorted({r for run in fig7["runs"] for r in (run.get("model_prediction") or {})})
    for reduction in reductions:
        for source in SOURCES:
            items = []
            for run in fig7["runs"]:
                if run["placement"] != "geometric":
                    continue
                name = f"{contact_label(run['sensors'])} {_diameter(run)}"
                prediction = (run.get("model_prediction") or {}).get(reduction)
                forces, _, why = history_forces(run, source)
                if prediction is None or forces is None:
                    items.append(Item(name, UNTESTABLE, why or "no prediction"))
                    continue
                predicted = [link for link, f in zip(run["sensors"], prediction) if f is not None and f > 0]
                observed = [link for link in run["sensors"] if forces[-1, link - 1] > res]
                items.append(Item(name, SUPPORTED if predicted == observed else CONTRADICTED,
                                  f"predicted {contact_label(predicted)}, observed {contact_label(observed)}"))
            variants.append(every_item(f"{reduction}/{source}", items))
    claims.append(_claim(
        "sec52-model-validated", "5.2", "experiment",
        "the aforementioned experiments convincingly validate the accuracy of the stable contact state analysis",
        "at the set-up posture, the closed form predicts which of the three sensor links carry positive force, and the "
        "sensors at the end of the closing read force on exactly those",
        sensor_words + "; the model's sign as computed",
        model, variants))
    return claims


# -- Sec. 5.3: random against planned ---------------------------------------------------------------------


def sec53_claims(fig8: list[dict], model: str) -> list[Claim]:
    claims = []
    items = []
    for entry in fig8:
        name = f"{1e3 * entry['diameter_m']:.0f} mm"
        planned = entry["planned_outcome"]
        if not entry["planned"]["achievable"]:
            items.append(Item(name, UNTESTABLE, "no achievable plan (the best placement found is no plan)"))
        elif planned is None or planned["error"]:
            items.append(Item(name, UNTESTABLE, "the planned closing failed"))
        else:
            count = len(planned["contacts"])
            items.append(Item(name, SUPPORTED if count >= 2 else CONTRADICTED,
                              f"planned closing ends with {count} pressed contacts "
                              f"{contact_label(planned['contacts'])}"))
    claims.append(_claim(
        "sec53-planned-more-contacts", "5.3", "experiment",
        "for the proposed method, the finger has multiple contact points with the object",
        "a planned placement's closing ends with two or more pressed contacts", "pressed above the sensor resolution",
        model, [every_item("quasistatic-tension", items)]))
    counts = [len(o["contacts"]) for entry in fig8 for o in entry["random"] if not o["error"]]
    if counts:
        median = float(np.median(counts))
        variant = Variant("quasistatic-tension", SUPPORTED if median == 1.0 else CONTRADICTED,
                          f"median {median:g} of {len(counts)} random closings; "
                          + ", ".join(f"{k} contacts: {counts.count(k)}" for k in sorted(set(counts))))
    else:
        variant = Variant("quasistatic-tension", UNTESTABLE, "no random closing finished")
    claims.append(_claim(
        "sec53-random-one-contact", "5.3", "experiment",
        "for the random planning method, the finger has only one contact point with the object",
        "random placements give a single pressed contact (the median number of contacts is 1)",
        "pressed above the sensor resolution", model, [variant]))
    outcomes = [o for entry in fig8 for o in ([entry["planned_outcome"]] if entry["planned_outcome"] else [])
                + list(entry["random"]) if not o["error"]]
    many = [o["margin_N"] for o in outcomes if len(o["contacts"]) >= 2]
    one = [o["margin_N"] for o in outcomes if len(o["contacts"]) == 1]
    if many and one:
        relation = compare(float(np.mean(many)), float(np.mean(one)), SENSOR_RESOLUTION_N)
        variant = Variant("quasistatic-tension", _relation_verdict(relation, ">"),
                          f"mean margin {np.mean(many):.3f} N over {len(many)} closings with several contacts, "
                          f"{np.mean(one):.3f} N over {len(one)} with one" + (" (a tie)" if relation == "=" else ""))
    else:
        variant = Variant("quasistatic-tension", UNTESTABLE, "closings with one and with several contacts needed")
    claims.append(_claim(
        "sec53-multiple-contacts-margin", "5.3", "experiment",
        "because multiple points of contact contribute to stable grasping",
        "closings that end with several pressed contacts hold with a larger force margin (smallest contact force) "
        "than those with one", f"strict, beyond the sensor resolution {SENSOR_RESOLUTION_N:g} N", model, [variant]))
    return claims


def evaluate_claims(data: dict, model: str) -> list[Claim]:
    """The claims from the experiments' data (the JSON of each part, as written).

    ``data`` may hold ``fig5``, ``regions``, ``fig7``, ``fig8`` and ``finger`` (the finger's parameters:
    ``stiffness_Nm_per_rad``, ``elastic``); a part that is missing makes its claims ``untestable``.
    """
    claims: list[Claim] = []
    parts = (("fig5", lambda d: sec41_claims(d, model), ("sec41", "4.1", "model")),
             ("regions", lambda d: sec42_claims(d, data.get("finger"), model), ("sec42", "4.2", "model")),
             ("fig7", lambda d: sec52_claims(d, model), ("sec52", "5.2", "experiment")),
             ("fig8", lambda d: sec53_claims(d, model), ("sec53", "5.3", "experiment")))
    for key, evaluate, (stem, section, kind) in parts:
        if data.get(key):
            claims += evaluate(data[key])
        else:
            claims.append(_missing(f"{stem}-missing", section, kind, f"the claims of Sec. {section}",
                                   f"the claims of Sec. {section}", "", model, f"the {key} data was not computed"))
    return claims
