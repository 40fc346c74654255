"""Part 1 of the study: the stable regions of the three-contact sets and their ranking (article Fig. 4)."""

from __future__ import annotations

from drake_hand.article import (
    SEC42_RANKING,
)
from drake_hand.output import contact_label, write_csv_atomic, write_json_atomic
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.common import EQUAL_REL, REDUCTION_NAMES, SETTINGS, StudyRun, StudySettings, tension_extreme
from drake_hand.report.document import Report
from drake_hand.studies.regions import PLANE_NAMES, all_regions, ranking
from drake_hand.viz.plots import plot_ranking, plot_regions


def _mask_key(region) -> str:
    return f"{region.plane.name} {region.reduction} T={region.tendon_N:g} {contact_label(region.contacts)}"


class _Regions:
    """Expressions over regions.json by (contacts, plane, reduction, tendon)."""

    def __init__(self, regions):
        self.index = {(r.contacts, r.plane.name, r.reduction, r.tendon_N): i for i, r in enumerate(regions)}
        self.sets = sorted({r.contacts for r in regions}, key=lambda c: (c[1], c[0]))
        self.keys = {i: _mask_key(r) for i, r in enumerate(regions)}

    def area(self, contacts, plane, reduction, tendon):
        return ref("regions.json", self.index[(contacts, plane, reduction, tendon)], "stable_area")

    def field(self, contacts, plane, reduction, tendon, *at):
        return ref("regions.json", self.index[(contacts, plane, reduction, tendon)], *at)

    def mask(self, contacts, plane, reduction, tendon):
        return op("mask", ref("regions_stable.json", self.keys[self.index[(contacts, plane, reduction, tendon)]]))

    def ranks(self, order, plane, reduction, tendon):
        """The ranks of the sets ``order`` by stable area (largest first; equal areas share a rank)."""
        return op("ranks", op("list", *[self.area(c, plane, reduction, tendon) for c in order]), const(EQUAL_REL))


def _regions_section(report: Report, facts: Facts, regions, figures, settings: StudySettings) -> None:
    report.heading("1. Stable contact regions (article Fig. 4)")
    at = _Regions(regions)
    low, high = min(settings.tensions_N), max(settings.tensions_N)
    first = at.sets[0]
    tip = facts.quote(ref(SETTINGS, "finger", "num_links"), "d")
    postures = []
    parts = {"tip": tip, "range": facts.quote(at.field(first, "pip-dip", "elastic", low, "range"), ""),
             "mcp": facts.quote(at.field(first, "pip-dip", "elastic", low, "posture_rad", 0), "g")}
    for k, tendon in enumerate(settings.tensions_N):
        postures.append(f"T = {{t{k}}} N: q5 = {{p{k}}}, q7 = {{d{k}}} rad")
        parts |= {f"t{k}": facts.quote(at.field(first, "positions", "elastic", tendon, "tendon_N"), "g"),
                  f"p{k}": facts.quote(at.field(first, "positions", "elastic", tendon, "posture_rad", 4), ".3f"),
                  f"d{k}": facts.quote(at.field(first, "positions", "elastic", tendon, "posture_rad", 6), ".3f")}
    parts["count"] = facts.quote(op("len", ref("regions.json")), "d")
    report.paragraph(
        "Stable contact: all three forces of {{a, b, {tip}}} positive (article §4.2). Two planes (the article's "
        "axes are lost): **pip-dip**, {range}, MCP {mcp} rad, PRB joints straight, contacts at mid-link; "
        "**positions**, the contact positions on b and on the last link along their links at a representative "
        "enveloping posture per tension (the same MCP angle and the PIP/DIP pair of the pip-dip plane where "
        "mid-link contacts are most robustly stable: " + "; ".join(postures) + "). Areas are in the plane's "
        "units over the stated range; {count} regions in all.", **parts)
    for plane in PLANE_NAMES:
        for tendon in settings.tensions_N:
            report.figure(figures[(plane, tendon)], f"Stable regions, plane {plane}, T = {tendon:g} N; colour: "
                          "the 'elastic' margin min f (N)")
    header = ["set"] + [f"{plane} {reduction} T={tendon:g}" for plane in PLANE_NAMES
                        for reduction in REDUCTION_NAMES for tendon in settings.tensions_N]
    lookup = {(r.contacts, r.plane.name, r.reduction, r.tendon_N): r for r in regions}
    rows = [[contact_label(c)] + [lookup[(c, p, red, t)].stable_area for p in PLANE_NAMES
                                  for red in REDUCTION_NAMES for t in settings.tensions_N]
            for c in at.sets]
    report.paragraph("Stable areas (pip-dip in {pip}, positions in {pos}):",
                     pip=facts.quote(at.field(first, "pip-dip", "elastic", low, "area_units"), ""),
                     pos=facts.quote(at.field(first, "positions", "elastic", low, "area_units"), ""))
    report.table(header, rows)

    pairs = [(c, red) for c in at.sets for red in REDUCTION_NAMES]
    change = op("min", *[op("sub", at.area(c, "pip-dip", red, high), at.area(c, "pip-dip", red, low))
                         for c, red in pairs])
    lost = op("sum", *[op("count", op("and", at.mask(c, "pip-dip", red, low),
                                      op("not", at.mask(c, "pip-dip", red, high)))) for c, red in pairs])
    nested = facts.verdict(lost, "==", const(0), "nested", "not nested")
    text = ("In the pip-dip plane (the same plane at both tensions) a larger tendon force {grows} a stable "
            "**area** (smallest change from T = {low} N to {high} N over every set and reduction: {change} {units}), "
            "{article}. Point by point the regions are {nested}: {lost} grid points over all sets and reductions "
            "are stable at {low} N and not at {high} N.")
    if not nested:
        text += (" The forces are linear in T, f = T u − v, and where the tendon alone would pull a contact off "
                 "(u_i < 0) a larger T lowers that force.")
    report.paragraph(
        text + " The positions plane sits at the enveloping posture of each tension, so its areas compare sets, "
        "not tensions.",
        grows=facts.verdict(change, ">=", const(0.0), "never shrinks", "shrinks some of"),
        article=facts.verdict(change, ">=", const(0.0), "as the article found", "unlike the article, whose "
                              "regions grow with the tendon force"),
        low=facts.quote(tension_extreme(facts, "min"), "g"), high=facts.quote(tension_extreme(facts, "max"), "g"),
        change=facts.quote(change, ".4g"),
        units=facts.quote(at.field(first, "pip-dip", "elastic", low, "area_units"), ""), nested=nested,
        lost=facts.quote(lost, "d"))

    report.heading("Ranking of the 8 sets", 3)
    rows = []
    for plane in PLANE_NAMES:
        for reduction in REDUCTION_NAMES:
            rows.append([plane, reduction, ", ".join(f"{contact_label(c)} ({rank})"
                                                     for c, _, rank in ranking(regions, plane, high, reduction))])
    rows.append(["article", "—", ", ".join(f"{contact_label(c)} ({rank})" for c, rank in SEC42_RANKING)])
    report.table(["plane", "reduction", f"sets by stable area at T = {high:g} N, largest first (rank; ties share it)"],
                 rows)
    report.figure(figures["ranking"], "Stable area of every set, plane, tension and reduction")
    _ranking_paragraph(report, facts, at, high)


def _ranking_paragraph(report: Report, facts: Facts, at: _Regions, tendon: float) -> None:
    """Where our ranking agrees with the article's, computed."""
    middle = sorted({c[1] for c in at.sets})
    parts: dict = {"tendon": facts.quote(tension_extreme(facts, "max"), "g")}
    group_text, spreads = [], []
    for k, plane in enumerate(PLANE_NAMES):
        groups = {b: [at.area(c, plane, "elastic", tendon) for c in at.sets if c[1] == b] for b in middle}
        spread = op("max", *[op("sub", op("max", *g), op("min", *g)) for g in groups.values()])
        spreads.append(spread)
        means = {b: op("mean", *g) for b, g in groups.items()}
        b_of = {b: at.field(next(c for c in at.sets if c[1] == b), plane, "elastic", tendon, "contacts", 1)
                for b in middle}
        best = op("pick", op("argmax", *means.values()), *b_of.values())
        gap = op("sub", op("max", *means.values()), op("min", *means.values()))
        tied = facts.verdict(gap, "<=", op("mul", const(EQUAL_REL), op("max", *means.values())),
                             "equal mean areas for every b", "the largest mean area with b = ")
        parts[f"tied{k}"] = tied
        if not tied:
            parts[f"best{k}"] = facts.quote(best, "d")
        group_text.append(f"{plane}: {{tied{k}}}" + ("" if tied else f"{{best{k}}}") + " ("
                          + ", ".join(f"b = {{b{k}_{b}}}: {{m{k}_{b}}}" for b in middle)
                          + f"; largest spread within a group {{spread{k}}})")
        parts[f"spread{k}"] = facts.quote(spread, ".3g")
        for b in middle:
            parts |= {f"b{k}_{b}": facts.quote(b_of[b], "d"), f"m{k}_{b}": facts.quote(means[b], ".4g")}
    largest = op("max", *[at.area(c, p, "elastic", tendon) for c in at.sets for p in PLANE_NAMES])
    collapse = facts.verdict(op("max", *spreads), "<=", op("mul", const(EQUAL_REL), largest),
                             "collapse into groups by b", "do not collapse into groups by b")
    parts["collapse"] = collapse
    text = "Where we agree and where not. Under `elastic` the sets {collapse} (" + "; ".join(group_text) + ")"
    if collapse:
        text += (": the proximal contact a enters only the MCP joint's equation of that reduction, with a "
                 "positive lever arm, so where a sits scales its force but never changes its sign")
    leaders = []
    for k, plane in enumerate(PLANE_NAMES):
        areas = [at.area(c, plane, "contact", tendon) for c in at.sets]
        labels = [at.field(c, plane, "contact", tendon, "contacts") for c in at.sets]
        parts[f"lead{k}"] = facts.quote(op("pick", op("argmax", *areas), *labels), "label")
        leaders.append(f"{{lead{k}}} ({plane})")
    text += ". Under `contact` the sets differ by a; the first of the largest at T = {tendon} N is " + ", ".join(
        leaders) + "."
    recommended = tuple(facts.value(ref(SETTINGS, "article", "recommended_set")))
    article = facts.value(ref(SETTINGS, "article", "sec42_ranking"))
    parts["rec"] = facts.quote(ref(SETTINGS, "article", "recommended_set"), "label")
    ranks, matches = [], []
    article_order = [tuple(row["contacts"]) for row in article]
    for plane in PLANE_NAMES:
        for reduction in REDUCTION_NAMES:
            key = f"r_{plane}_{reduction}".replace("-", "_")
            ours = at.ranks(article_order, plane, reduction, tendon)
            if recommended in article_order:
                parts[key] = facts.quote(op("pick", const(article_order.index(recommended)), ours), "d")
                ranks.append(f"{plane} {reduction} {{{key}}}")
            matches.append(op("same_order", ours, op("field", ref(SETTINGS, "article", "sec42_ranking"),
                                                     const("rank"))))
    if ranks and recommended in at.sets:
        index = article_order.index(recommended)
        parts["rec_rank"] = facts.quote(ref(SETTINGS, "article", "sec42_ranking", index, "rank"), "d")
        text += " The rank of the article's choice {rec} here: " + ", ".join(ranks) + " (article: {rec_rank})."
    matched = op("count", op("list", *matches))
    parts["matched"] = facts.verdict(matched, "==", const(0), "is matched by no plane and reduction",
                                     "is matched in some planes and reductions")
    parts["matched_n"] = facts.quote(matched, "d")
    parts["pairs"] = facts.quote(const(len(matches)), "d")
    text += (" The article's ordering (the table's last row; every pair of sets compared) {matched} on our "
             "parameters ({matched_n} of {pairs})")
    same_b = [(c, d) for c in article_order for d in article_order if c < d and c[1] == d[1]]
    separates = op("count", op("list", *[op("not", op("eq", ref(SETTINGS, "article", "sec42_ranking",
                                                                article_order.index(c), "rank"),
                                                      ref(SETTINGS, "article", "sec42_ranking",
                                                          article_order.index(d), "rank")))
                                         for c, d in same_b]))
    if collapse and facts.value(separates) > 0:
        parts["separated"] = facts.quote(separates, "d")
        text += ("; under `elastic` it cannot be, since the article ranks sets with the same b differently "
                 "({separated} such pairs)")
    report.paragraph(text + ". The article's pulley radii, link lengths and plot axes, which decide the ordering, "
                     "are lost. Section 2 says which reduction the full model supports.", **parts)


def regions_part(run: StudyRun) -> list:
    """Part 1: the stable regions of every set in both planes at the study's tensions, their files,
    figures and section; returns the regions (the reduction check and the simplifications use them)."""
    out, settings, facts = run.out, run.settings, run.facts
    with run.timed("regions_s"):
        regions = all_regions(run.finger, tensions=settings.tensions_N, resolution=settings.resolution)
    region_rows = [r.as_dict() for r in regions]
    write_json_atomic(out / "regions.json", region_rows)
    write_csv_atomic(out / "regions.csv", [{**row, "contacts": " ".join(map(str, row["contacts"])),
                                            "posture_rad": " ".join(f"{v:g}" for v in row["posture_rad"])}
                                           for row in region_rows])
    write_json_atomic(out / "regions_stable.json", {_mask_key(r): ["".join("1" if v else "0" for v in row)
                                                                   for row in r.stable]
                                                    for r in regions if r.plane.name == "pip-dip"})
    facts.load("regions.json")
    facts.load("regions_stable.json")
    figures = {}
    for plane in PLANE_NAMES:
        for tendon in settings.tensions_N:
            figures[(plane, tendon)] = plot_regions(regions, plane, tendon, out / f"regions_{plane}_T{tendon:g}.png")
    figures["ranking"] = plot_ranking(regions, out / "ranking.png")
    _regions_section(run.report, facts, regions, figures, settings)
    return regions
