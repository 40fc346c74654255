"""Part 5 of the study: closed form vs Drake statics vs equilibrium vs simulation."""

from __future__ import annotations

import dataclasses

from drake_hand.output import contact_label, write_csv_atomic, write_json_atomic
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.common import StudyRun, pct, quote_setting
from drake_hand.report.document import Report
from drake_hand.studies.crosscheck import cross_check, placement_crosscheck, placements_to_check
from drake_hand.studies.simplifications import MU, ETA_m


def _crosscheck_section(report: Report, facts: Facts) -> None:
    report.heading("5. Cross-checks: closed form vs Drake statics vs simulation")
    rows = facts.data["crosscheck.json"]
    compared = op("sum", *[ref("crosscheck.json", i, "samples") for i in range(len(rows))])
    agreeing = op("sum", *[ref("crosscheck.json", i, "verdicts_agree") for i in range(len(rows))])
    report.paragraph(
        "Closed form against the Drake MultibodyPlant statics at up to {samples} random configurations for each "
        "one-contact-per-phalanx set and the all-links set, both reductions, μ = {mu}, η = {eta} mm, "
        "T = {tendon} N: largest relative force difference {worst}; the stability verdicts agree in {agree} "
        "of {compared} comparisons ({all}).",
        samples=facts.quote(op("max", *[ref("crosscheck.json", i, "samples") for i in range(len(rows))]), "d"),
        mu=quote_setting(facts, "mu", "g"), eta=quote_setting(facts, "eta_m", "g", 1e3),
        tendon=quote_setting(facts, "tendon_N"),
        worst=facts.quote(op("max", *[ref("crosscheck.json", i, "max_rel_difference") for i in range(len(rows))]),
                          ".1e"),
        agree=facts.quote(agreeing, "d"), compared=facts.quote(compared, "d"),
        all=facts.verdict(agreeing, "==", compared, "all agree", "some differ"))
    report.table(["contacts", "reduction", "samples", "max relative difference", "verdicts agree",
                  "Drake solve [ms]"],
                 [[contact_label(r["contacts"]), r["reduction"], r["samples"], r["max_rel_difference"],
                   r["verdicts_agree"], r["drake_ms_per_solve"]] for r in rows])
    checks = facts.data["crosscheck_placements.json"]
    table = [["{:.0f} mm at ({:.1f}, {:.1f}) mm".format(1e3 * r["diameter_m"], 1e3 * r["center_m"][0],
                                                        1e3 * r["center_m"][1]),
              contact_label(r["contacts"]), " / ".join(f"{v:.4f}" for v in r["equilibrium_N"]),
              r["closed_vs_equilibrium_rel"], r["drake_vs_equilibrium_rel"],
              contact_label(r["simulation_contacts"]) if "simulation_N" in r else "—",
              pct(r.get("simulation_vs_equilibrium_rel")), r.get("simulation_q_error_rad")] for r in checks]
    if not checks:
        report.paragraph("No placement of the maps reaches a contact pressed enough to compare the methods at.")
        return
    parts = {
        "closed": facts.quote(op("max", *[ref("crosscheck_placements.json", i, "closed_vs_equilibrium_rel")
                                          for i in range(len(checks))]), ".1e"),
        "drake": facts.quote(op("max", *[ref("crosscheck_placements.json", i, "drake_vs_equilibrium_rel")
                                         for i in range(len(checks))]), ".1e"),
    }
    text = ("At placements of the maps (one per number of contacts reached, the most pressed): the equilibrium's "
            "forces, and the closed form and Drake statics evaluated at the solved configuration (largest "
            "relative differences {closed} and {drake})")
    simulated = [i for i, r in enumerate(checks) if "simulation_N" in r]
    if simulated:
        same = op("count", op("list", *[op("eq", ref("crosscheck_placements.json", i, "simulation_contacts"),
                                               ref("crosscheck_placements.json", i, "contacts")) for i in simulated]))
        parts |= {"simulated": facts.quote(const(len(simulated)), "d"), "same": facts.quote(same, "d"),
                  "force": facts.quote(op("max", *[ref("crosscheck_placements.json", i, "simulation_vs_equilibrium_rel")
                                                   for i in simulated]), "pct")}
        text += (", and the simulation: at {same} of the {simulated} simulated placements it reaches the same "
                 "contacts, its forces within {force} of the largest equilibrium force")
    report.paragraph(text + ":", **parts)
    report.table(["cylinder", "contacts", "equilibrium forces [N]", "closed form rel. diff.",
                  "Drake statics rel. diff.", "simulation contacts", "simulation force diff. (of max)",
                  "simulation q error [rad]"], table)


def crosscheck_part(run: StudyRun, placements: dict) -> None:
    """Part 5: closed form vs Drake statics on random configurations, and the solvers at placements of the maps."""
    finger, settings, out = run.finger, run.settings, run.out
    with run.timed("crosscheck_s"):
        agreement = cross_check(finger, samples=settings.crosscheck_samples, tendon_N=settings.tendon_N, mu=MU,
                                eta=ETA_m, progress=run.progress)
        agreement_rows = [{**dataclasses.asdict(r), "contacts": list(r.contacts)} for r in agreement]
        write_json_atomic(out / "crosscheck.json", agreement_rows)
        write_csv_atomic(out / "crosscheck.csv", [{**row, "contacts": " ".join(map(str, row["contacts"]))}
                                                  for row in agreement_rows])
        placement_checks = placement_crosscheck(finger, placements_to_check(placements), settings.tendon_N,
                                                simulations=settings.simulations)
        write_json_atomic(out / "crosscheck_placements.json", placement_checks)
        run.facts.load("crosscheck.json")
        run.facts.load("crosscheck_placements.json")
    _crosscheck_section(run.report, run.facts)
