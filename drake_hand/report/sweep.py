"""Part 4 of the study: the tendon sweep (article Fig. 3)."""

from __future__ import annotations

from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.common import EQUAL_REL, FOLLOWS_REL, SETTINGS, StudyRun
from drake_hand.report.document import Report
from drake_hand.studies.sweep import summary_rows, tendon_sweep, write_sweep
from drake_hand.viz.plots import plot_sweep


def _sweep_section(report: Report, facts: Facts, sweeps, files) -> None:
    report.heading("4. Tendon sweep (article Fig. 3)")
    report.paragraph(
        "For each link, a cylinder the freely closing finger first touches at mid-link when T = {onset} N; then "
        "T rises to {final} N. The solid line is the full equilibrium; the dashed and dotted lines are the "
        "closed form at the locked onset configuration (the article's reading) under the two reductions.",
        onset=facts.quote(ref("sweep.json", 0, "tendon_onset_N"), "g"),
        final=facts.quote(ref("sweep.json", 0, "tendon_final_N"), "g"))
    report.figure(files["plot"], "Contact force against tendon force, one panel per link")
    rows = [[r["link"], r["force_N"], r["closed_form_contact_rule_N"], r["closed_form_elastic_rule_N"],
             r["article_N"], ", ".join(f"{k}: {v:.3f}" for k, v in r["other_contacts"].items()) or "none"]
            for r in summary_rows(sweeps)]
    report.table(["link", "equilibrium [N]", "closed form `contact` [N]", "closed form `elastic` [N]",
                  "article §4.1 [N]", "other links touched [N]"], rows)

    row_of = {row["link"]: i for i, row in enumerate(facts.data["sweep.json"])}
    article = facts.value(ref(SETTINGS, "article", "sec41_forces_N"))
    pairs = [tuple(pair) for pair in facts.value(ref(SETTINGS, "article", "sec41_pairs"))
             if all(article.get(str(link)) is not None and link in row_of for link in pair)]
    parts: dict = {}
    text = "The article's §4.1 forces read as the `contact` rule f_j = (T − T_onset) r_j / l_j^x"
    if pairs:
        def article_force(link):
            return ref(SETTINGS, "article", "sec41_forces_N", str(link))

        def ours(link):
            return ref("sweep.json", row_of[link], "closed_form_contact_rule_N")

        def spread(force):
            return op("max", *[op("div", op("abs", op("sub", force(a), force(b))),
                                  op("max", op("abs", force(a)), op("abs", force(b)))) for a, b in pairs])

        listing = []
        for k, (a, b) in enumerate(pairs):
            index = [tuple(pair) for pair in facts.value(ref(SETTINGS, "article", "sec41_pairs"))].index((a, b))
            parts |= {f"a{k}": facts.quote(ref(SETTINGS, "article", "sec41_pairs", index, 0), "d"),
                      f"b{k}": facts.quote(ref(SETTINGS, "article", "sec41_pairs", index, 1), "d"),
                      f"fa{k}": facts.quote(article_force(a), "g"), f"fb{k}": facts.quote(article_force(b), "g"),
                      f"oa{k}": facts.quote(ours(a), ".3g"), f"ob{k}": facts.quote(ours(b), ".3g")}
            listing.append(f"f{{a{k}}}, f{{b{k}}}: article {{fa{k}}} and {{fb{k}}} N, ours {{oa{k}}} and {{ob{k}}} N")
        parts["article_equal"] = facts.verdict(spread(article_force), "<=", const(EQUAL_REL), "equal",
                                               "not equal")
        parts["ours_equal"] = facts.verdict(spread(ours), "<=", const(EQUAL_REL), "equal", "not equal")
        text += (", which gives equal forces to links of equal r_j / l_j^x. The article's forces of the link pairs "
                 "it names are {article_equal} in pairs, ours {ours_equal} (" + "; ".join(listing) + "): our r "
                 "and l are not the article's, which are lost")
    compared = [link for link in row_of if article.get(str(link)) is not None]
    if compared:
        listing = []
        for link in compared:
            parts |= {f"l{link}": facts.quote(ref("sweep.json", row_of[link], "link"), "d"),
                      f"o{link}": facts.quote(ref("sweep.json", row_of[link], "closed_form_contact_rule_N"), ".2f"),
                      f"r{link}": facts.quote(ref(SETTINGS, "article", "sec41_forces_N", str(link)), ".2f")}
            listing.append(f"f{{l{link}}} = {{o{link}}} against {{r{link}}} N")
        text += ". At T_final our `contact` rule gives " + ", ".join(listing)
    text += "."
    phalanges = facts.value(ref(SETTINGS, "finger", "phalanges"))
    rows = facts.data["sweep.json"]
    alone = [link for link in row_of if not rows[row_of[link]]["other_contacts"]]
    readings = []
    for name, links in phalanges.items():
        links = [link for link in links if link in alone]
        if not links:
            continue

        def at(link, key):
            return ref("sweep.json", row_of[link], key)

        elastic_gap = op("max", *[op("div", op("abs", op("sub", at(link, "force_N"),
                                                          at(link, "closed_form_elastic_rule_N"))),
                                     at(link, "closed_form_elastic_rule_N")) for link in links])
        smaller = op("max", *[op("div", at(link, "force_N"), op("min", at(link, "closed_form_contact_rule_N"),
                                                                at(link, "closed_form_elastic_rule_N")))
                              for link in links])
        parts |= {f"gap_{name}": facts.quote(elastic_gap, ".2g"), f"ratio_{name}": facts.quote(smaller, ".2f"),
                  f"follows_{name}": facts.verdict(elastic_gap, "<=", const(FOLLOWS_REL), "follows",
                                                   "departs from"),
                  f"below_{name}": facts.verdict(smaller, "<", const(1.0), "below both readings",
                                                 "not below both readings")}
        readings.append(f"on the {name} phalanx it {{follows_{name}}} the `elastic` reading (largest relative "
                        f"difference {{gap_{name}}}) and is {{below_{name}}} (at most {{ratio_{name}}} of the "
                        "smaller)")
    moved = [link for link in row_of if link not in alone]
    if readings:
        parts["within"] = facts.quote(const(FOLLOWS_REL), ".0%")
        text += (" In the full equilibrium, where the configuration keeps adjusting after contact, the force on "
                 "a link the cylinder alone touches (\"follows\": within {within}): " + "; ".join(readings))
        if moved:
            for link in moved:
                parts[f"m{link}"] = facts.quote(ref("sweep.json", row_of[link], "link"), "d")
            text += (" (left out: link" + ("s " if len(moved) > 1 else " ")
                     + ", ".join(f"{{m{link}}}" for link in moved)
                     + ", where the closing finger also touches another link)")
        text += "."
    report.paragraph(text, **parts)


def sweep_part(run: StudyRun) -> None:
    """Part 4: the tendon sweep, its files, figure and section."""
    with run.timed("sweep_s"):
        sweeps = tendon_sweep(run.finger, points=run.settings.sweep_points, progress=run.progress)
        sweep_files = write_sweep(sweeps, run.out)
        sweep_files["plot"] = plot_sweep(sweeps, run.out / "sweep.png")
        run.facts.load("sweep.json")
    _sweep_section(run.report, run.facts, sweeps, sweep_files)
