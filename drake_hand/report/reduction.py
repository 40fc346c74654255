"""Part 2 of the study: the reduction check (pins and the full equilibrium against the closed form's reductions)."""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_hand.output import write_json_atomic
from drake_hand.report.claims import Facts, op, ref
from drake_hand.report.common import (
    REDUCTION_NAMES,
    SETTINGS,
    StudyRun,
    pct,
    quote_setting,
    tension_extreme,
)
from drake_hand.report.document import Report
from drake_hand.studies.reduction_check import reduction_check, summarize
from drake_hand.studies.regions import all_regions


def _reduction_section(report: Report, facts: Facts) -> None:
    report.heading("2. Which reduction is right: pins and the full equilibrium")
    report.paragraph(
        "At sample points of every plane (half uniform, half inside a stable region), {pin} mm pins touch the "
        "planned contact points on the palmar surface; the full equilibrium (every joint free) starts at the "
        "sampled configuration with the tendon at T. The true verdict is stable when the equilibrium it "
        "reaches stays within {near} rad of the sample and keeps all three pins pressed. Each reduction "
        "predicts a verdict and forces (contacts on the palmar surface, where the pins are).",
        pin=quote_setting(facts, "pin_diameter_m", "g", 1e3), near=quote_setting(facts, "near_rad", "g"))
    summary = facts.data["reduction_check.json"]["summary"]
    stiff = facts.data["reduction_check.json"]["stiff_prb_summary"]
    rows = [[reduction, summary[reduction]["samples"], pct(summary[reduction]["agreement_rate"]),
             summary[reduction]["false_stable"], summary[reduction]["false_unstable"],
             pct(summary[reduction]["median_force_error_rel"]), pct(summary[reduction]["max_force_error_rel"])]
            for reduction in REDUCTION_NAMES]
    report.table(["reduction", "samples", "agreement with the full model", "predicted stable, truly not",
                  "predicted unstable, truly stable", "median force error (truly stable)", "max force error"],
                 rows)

    def at(*path):
        return ref("reduction_check.json", *path)

    report.paragraph(
        "Truly stable samples: {stable} of {samples}; samples that could not be set up (the solver refused the "
        "scene, e.g. a pin overlapping another link at the sampled posture): {failed}. Force errors are "
        "relative to the largest true force.",
        stable=facts.quote(at("summary", "truth", "stable"), "d"),
        samples=facts.quote(at("summary", "truth", "samples"), "d"),
        failed=facts.quote(at("summary", "setup_failures", "count"), "d"))
    rates = [summary[r]["agreement_rate"] for r in REDUCTION_NAMES] + [stiff[r]["agreement_rate"]
                                                                       for r in REDUCTION_NAMES]
    rows = [[reduction, stiff[reduction]["samples"], pct(stiff[reduction]["agreement_rate"]),
             pct(stiff[reduction]["median_force_error_rel"])] for reduction in REDUCTION_NAMES]
    factor = quote_setting(facts, "prb_stiffening", "g")
    if any(rate is None for rate in rates):
        report.paragraph("Too few samples could be set up to compare the reductions; the same check was run in "
                         "the pip-dip plane on a finger whose PRB joints are {factor}× stiffer:", factor=factor)
        report.table([f"reduction (PRB ×{factor.text})", "samples", "agreement", "median force error"], rows)
        return
    elastic, contact = at("summary", "elastic", "agreement_rate"), at("summary", "contact", "agreement_rate")
    report.paragraph(
        "`elastic` agrees {better} `contact` with the full model ({e} against {c}). The same check was run "
        "in the pip-dip plane on a finger whose PRB joints are {factor}× stiffer:",
        better=facts.verdict(elastic, ">", contact, "more often than", "no more often than"),
        e=facts.quote(elastic, ".0%"), c=facts.quote(contact, ".0%"), factor=factor)
    report.table([f"reduction (PRB ×{factor.text})", "samples", "agreement", "median force error"], rows)
    stiff_elastic = at("stiff_prb_summary", "elastic", "agreement_rate")
    stiff_contact = at("stiff_prb_summary", "contact", "agreement_rate")
    parts = {
        "factor": factor, "se": facts.quote(stiff_elastic, ".0%"), "e": facts.quote(elastic, ".0%"),
        "sc": facts.quote(stiff_contact, ".0%"), "c": facts.quote(contact, ".0%"),
        "closer": facts.verdict(stiff_elastic, ">", elastic, "closer to", "not closer to"),
        "versus": facts.verdict(stiff_contact, "<", stiff_elastic, "less often than", "at least as often as"),
    }
    text = ("With PRB joints {factor}× stiffer, `elastic` agrees with the full model at {se} of the samples "
            "(against {e} at the model's stiffness) and `contact` at {sc} (against {c}): the `elastic` "
            "reduction, which locks the PRB joints, is {closer} the full model when they are stiffer, and "
            "`contact` agrees there {versus} `elastic`.")
    if None not in (stiff["elastic"]["median_force_error_rel"], summary["elastic"]["median_force_error_rel"]):
        parts |= {"me": facts.quote(at("stiff_prb_summary", "elastic", "median_force_error_rel"), "pct"),
                  "me0": facts.quote(at("summary", "elastic", "median_force_error_rel"), "pct")}
        text += " The median force error of `elastic` is {me} there (against {me0})."
    prb = [i for i, elastic_joint in enumerate(facts.value(ref(SETTINGS, "finger", "elastic"))) if not elastic_joint]
    if prb:
        low = tension_extreme(facts, "min")
        stiffness = [ref(SETTINGS, "finger", "stiffness_Nm_per_rad", i) for i in prb]
        deflection = [op("div", op("mul", low, ref(SETTINGS, "finger", "pulley_radii_m", i)),
                         ref(SETTINGS, "finger", "stiffness_Nm_per_rad", i)) for i in prb]
        parts |= {"kmin": facts.quote(op("min", *stiffness), ".3g"),
                  "kmax": facts.quote(op("max", *stiffness), ".3g"),
                  "dmin": facts.quote(op("min", *deflection), ".2g"),
                  "dmax": facts.quote(op("max", *deflection), ".2g"), "low": facts.quote(low, "g"),
                  "near": quote_setting(facts, "near_rad", "g"),
                  "size": facts.verdict(op("max", *deflection), "<", ref(SETTINGS, "settings", "near_rad"),
                                        "smaller than", "not smaller than")}
        text += (" At the model's PRB stiffness ({kmin} to {kmax} N·m/rad) the tendon alone would turn a PRB "
                 "joint by T r_k / k_k = {dmin} to {dmax} rad at T = {low} N, {size} the {near} rad within which "
                 "a pinned sample counts as held: the change of geometry the `elastic` reduction neglects.")
    report.paragraph(text, **parts)


def reduction_part(run: StudyRun, regions) -> dict:
    """Part 2: pins and the full equilibrium at sample points of every plane, also on a finger with stiffer
    PRB joints; writes ``reduction_check.json`` and the section; returns the verdicts' summary."""
    finger, settings = run.finger, run.settings
    with run.timed("reduction_check_s"):
        verdicts = reduction_check(finger, regions, per_region=settings.samples_per_region, executor=run.executor,
                                   progress=run.progress)
        verdict_summary = summarize(verdicts)
        stiff = dataclasses.replace(finger, stiffness_Nm_per_rad=np.where(
            finger.elastic, finger.stiffness_Nm_per_rad, settings.prb_stiffening * finger.stiffness_Nm_per_rad))
        stiff_regions = all_regions(stiff, tensions=settings.tensions_N, resolution=settings.resolution,
                                    planes=("pip-dip",))
        stiff_summary = summarize(reduction_check(stiff, stiff_regions, per_region=settings.samples_per_region,
                                                  executor=run.executor, progress=run.progress,
                                                  label=f"reduction check, PRB joints x{settings.prb_stiffening:g}"))
    write_json_atomic(run.out / "reduction_check.json", {
        "summary": verdict_summary, "stiff_prb_summary": stiff_summary,
        "samples": [dataclasses.asdict(v) for v in verdicts]})
    run.facts.load("reduction_check.json")
    _reduction_section(run.report, run.facts)
    return verdict_summary
