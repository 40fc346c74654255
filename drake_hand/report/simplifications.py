"""Part 6 of the study: the error of the article's simplifications on the model."""

from __future__ import annotations

from drake_hand.output import write_json_atomic
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.common import EQUAL_REL, StudyRun, pct
from drake_hand.report.document import Report
from drake_hand.studies.simplifications import simplification_errors

SIMPLIFICATION_NAMES = {"mu_eta_zero": "no friction (μ = η = 0)", "zero_thickness": "zero link thickness",
                        "zero_thickness_frictionless": "zero link thickness without friction",
                        "locked_prb": "locked PRB joints"}


def _simplification_section(report: Report, facts: Facts) -> None:
    report.heading("6. Error of the article's simplifications on our model")
    data = facts.data["simplifications.json"]
    report.table(["simplification", "samples", "median force error (rel.)", "max force error (rel.)", "compared"],
                 [[SIMPLIFICATION_NAMES[key], value["samples"], pct(value["median_rel"]), pct(value["max_rel"]),
                   value["note"]] for key, value in data.items()])
    keys = [key for key in data if key != "zero_thickness_frictionless"]
    largest = op("pick", op("argmax", *[op("nz", ref("simplifications.json", key, "median_rel")) for key in keys]),
                 *[const(SIMPLIFICATION_NAMES[key]) for key in keys])
    parts = {"largest": facts.quote(largest, "")}
    text = ("The first three are evaluated by the closed form at stable points of the 'elastic' pip-dip regions; "
            "the last is the reduction check of section 2")
    if data["locked_prb"]["verdict_agreement"] is not None:
        parts["agreement"] = facts.quote(ref("simplifications.json", "locked_prb", "verdict_agreement"), ".0%")
        text += " (it also changes verdicts: agreement {agreement})"
    text += ". The largest, by median force error, is {largest}."
    if data["zero_thickness_frictionless"]["max_rel"] is not None:
        frictionless = ref("simplifications.json", "zero_thickness_frictionless", "max_rel")
        parts |= {"frictionless": facts.quote(frictionless, "pct"),
                  "drops": facts.verdict(frictionless, "<=", const(EQUAL_REL), "changes no force",
                                         "changes forces")}
        drops = parts["drops"]
        text += (" Without friction the link thickness {drops} of the closed form (largest relative change "
                 "{frictionless})" + (": there it enters only through μ J2." if drops else ".")
                 + " In the full equilibrium the thickness also sets where the capsule links touch the object.")
    report.paragraph(text, **parts)


def simplifications_part(run: StudyRun, regions, verdict_summary: dict) -> None:
    """Part 6: what each of the article's simplifications changes on the model."""
    write_json_atomic(run.out / "simplifications.json", simplification_errors(run.finger, regions, verdict_summary))
    run.facts.load("simplifications.json")
    _simplification_section(run.report, run.facts)
