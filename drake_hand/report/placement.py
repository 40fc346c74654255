"""Part 3 of the study: the object-placement maps."""

from __future__ import annotations

from drake_hand.output import contact_label
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.common import SETTINGS, StudyRun, quote_setting
from drake_hand.report.document import Report
from drake_hand.studies.placement import default_grid, placement_map, placement_stem
from drake_hand.viz.plots import plot_placement


def _placement_files(facts: Facts) -> list[str]:
    return [name for name in facts.data if name.startswith("placement_D")]


def _placement_section(report: Report, facts: Facts, placements, figures) -> None:
    report.heading("3. Where to place the object (placement maps)")
    report.paragraph(
        "A cylinder of diameter D on a grid of centre positions; at each, the finger closes from open to "
        "T = {tendon} N and the full equilibrium decides which links touch. Circles: a pressed contact on every "
        "phalanx; stars: the article's recommended set {rec} reached.",
        tendon=quote_setting(facts, "tendon_N", "g"), rec=facts.quote(ref(SETTINGS, "article", "recommended_set"),
                                                                 "label"))
    recommended = tuple(facts.value(ref(SETTINGS, "article", "recommended_set")))
    rows = []
    for diameter, points in placements.items():
        labels: dict[str, int] = {}
        for point in points:
            labels[point.label] = labels.get(point.label, 0) + 1
        every = [p for p in points if p.every_phalanx]
        best = max(every, key=lambda p: min(p.forces_N), default=None)
        rows.append([f"{1e3 * diameter:.0f} mm", len(points), len(every),
                     sum(1 for p in points if p.contacts == recommended),
                     ", ".join(f"{k}: {v}" for k, v in sorted(labels.items(), key=lambda kv: -kv[1])[:6]),
                     "—" if best is None else f"({1e3 * best.center_m[0]:.1f}, {1e3 * best.center_m[1]:.1f}) mm, "
                     f"{best.label}, min f {min(best.forces_N):.3f} N"])
        report.figure(figures[("placement", diameter)], f"Placement map, D = {1e3 * diameter:.0f} mm")
    report.table(["D", "positions", "every phalanx pressed", f"{contact_label(recommended)} reached",
                  "most frequent sets", "best position for a grip on every phalanx"], rows)

    files = _placement_files(facts)
    contacts = [op("field", ref(name, "cells"), const("contacts")) for name in files]
    sizes = sorted({len(p.contacts) for points in placements.values() for p in points if p.contacts})
    touched = op("sum", *[op("sub", op("len", c), op("count_eq", op("lengths", c), const(0))) for c in contacts])
    parts = {"touched": facts.quote(touched, "d"), "tip": facts.quote(ref(SETTINGS, "finger", "num_links"), "d"),
             "with_tip": facts.quote(op("sum", *[op("count_contains", c, ref(SETTINGS, "finger", "num_links"))
                                                 for c in contacts]), "d")}
    counts = []
    for k in sizes:
        parts[f"n{k}"] = facts.quote(op("sum", *[op("count_eq", op("lengths", c), const(k)) for c in contacts]), "d")
        parts[f"k{k}"] = facts.quote(const(k), "d")
        counts.append(f"{{n{k}}} reach {{k{k}}} contact" + ("s" if k > 1 else ""))
    text = ("Of the {touched} positions where the finger touches the cylinder, " + ", ".join(counts)
            + "; the fingertip (link {tip}) is among them at {with_tip}.") if sizes else \
        "At no position of the maps does the finger touch the cylinder."
    every = [op("field", ref(name, "cells"), const("every_phalanx")) for name in files]
    n_every = op("sum", *[op("count", e) for e in every])
    parts["every"] = facts.quote(n_every, "d")
    parts["positions"] = facts.quote(op("sum", *[op("len", ref(name, "cells")) for name in files]), "d")
    text += " A pressed contact on every phalanx: {every} of {positions} positions"
    if facts.value(n_every) > 0:
        x = op("max", op("concat", *[op("select", op("field", ref(name, "cells"), const("x_m")), e)
                                     for name, e in zip(files, every)]))
        parts["x"] = facts.quote(op("mul", x, const(1e3)), ".1f")
        text += ", all with the cylinder centre at x ≤ {x} mm along the straight finger"
    reached = op("sum", *[op("count_eq", c, ref(SETTINGS, "article", "recommended_set")) for c in contacts])
    parts |= {"rec": facts.quote(ref(SETTINGS, "article", "recommended_set"), "label"),
              "reached": facts.quote(reached, "d"),
              "reachable": facts.verdict(reached, ">", const(0), "is reached", "is never reached")}
    text += (". The article's recommended set {rec} {reachable} on these maps ({reached} positions); the planning "
             "programs (section 7) search the placement that holds it best, and the design program the finger "
             "parameters.")
    report.paragraph(text, **parts)


def placement_part(run: StudyRun) -> dict:
    """Part 3: one placement map per diameter of the settings (files, figures, section); returns the
    maps' points by diameter (the cross-checks and the recordings use them)."""
    settings, figures, placements = run.settings, {}, {}
    with run.timed("placement_s"):
        for diameter in settings.placement_diameters_m:
            grid = default_grid(diameter, quick=settings.quick_placement)
            points = placement_map(run.finger, grid, settings.tendon_N, run.out, executor=run.executor,
                                   progress=run.progress)
            placements[diameter] = points
            run.facts.load(f"{placement_stem(diameter)}.json")
            figures[("placement", diameter)] = plot_placement(grid, points, settings.tendon_N,
                                                              run.out / f"{placement_stem(diameter)}.png")
    _placement_section(run.report, run.facts, placements, figures)
    return placements
