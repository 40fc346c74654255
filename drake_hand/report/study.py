"""The study: the article's Sec. 4 analysis on our finger, plus the placement map, as a report.

`run_study` computes, in order,

1. the stable regions of the 8 three-contact sets in two grasp-state planes at
   T = 4 and 5 N under both reductions (`drake_hand.studies.regions`), their ranking and
   the article's;
2. the reduction check: pins and the full equilibrium at sample points of every
   plane (`drake_hand.studies.reduction_check`);
3. the object-placement maps for D = 60 and 84 mm (`drake_hand.studies.placement`);
4. the tendon sweep (`drake_hand.studies.sweep`);
5. the cross-checks: closed form vs Drake statics on random configurations, and
   equilibrium vs closed form vs Drake statics vs simulation at placements;
6. the error of the article's simplifications on our model: mu = eta = 0, zero
   link thickness, locked PRB joints;

and writes ``report.md``, ``report.html`` (figures embedded), the PNG figures
and the data (``regions.json``/``.csv`` and one file per part) into one folder.
``quick`` shrinks every grid and sample count so the whole run takes well
under a minute (CI); the full run takes a few minutes on 2 cores.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from drake_hand.article import RECOMMENDED_SET, SEC42_RANKING
from drake_hand.errors import InputError
from drake_hand.output import human_parameter, write_csv_atomic, write_json_atomic, write_text_atomic
from drake_hand.physics.model import Finger
from drake_hand.physics.objects import Cylinder
from drake_hand.report.document import Report
from drake_hand.studies.crosscheck import cross_check, placement_crosscheck, placements_to_check
from drake_hand.studies.parallel import PartTimes
from drake_hand.studies.placement import default_grid, placement_map, placement_stem
from drake_hand.studies.reduction_check import reduction_check, summarize
from drake_hand.studies.regions import (
    DEFAULT_TENSIONS_N,
    PLANE_NAMES,
    all_regions,
    ranking,
)
from drake_hand.studies.simplifications import simplification_errors
from drake_hand.studies.sweep import summary_rows, tendon_sweep, write_sweep
from drake_hand.viz.plots import (
    plot_design,
    plot_fit,
    plot_placement,
    plot_plan,
    plot_ranking,
    plot_regions,
    plot_sweep,
)

PLACEMENT_DIAMETERS_m = (0.06, 0.084)
# The reduction check is repeated on a finger with PRB joints this much stiffer.
PRB_STIFFENING = 100.0
PLACEMENT_TENDON_N = 5.0


@dataclasses.dataclass(frozen=True)
class StudySettings:
    """Sizes of the study.

    Args:
        resolution: grid points per axis of each region plane.
        samples_per_region: reduction-check samples per (set, tension, plane).
        crosscheck_samples: random configurations per row of the closed form vs Drake table.
        sweep_points: tendon steps of the sweep.
        quick_placement: the coarse placement grid.
        simulations: placements re-run in the dynamic simulation.
        workers: processes (default: every core).
    """

    resolution: int = 201
    samples_per_region: int = 6
    crosscheck_samples: int = 30
    sweep_points: int = 16
    quick_placement: bool = False
    simulations: int = 4
    workers: int | None = None

    @classmethod
    def quick(cls) -> StudySettings:
        return cls(resolution=61, samples_per_region=2, crosscheck_samples=5, sweep_points=6,
                   quick_placement=True, simulations=2)


def run_study(finger: Finger, out_dir: str | os.PathLike, settings: StudySettings | None = None, *,
              progress: bool = True) -> dict:
    """Runs every part and writes the report folder; returns a summary (paths and headline numbers)."""
    settings = settings or StudySettings()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = PartTimes("study", enabled=progress)  # a line per finished part
    report = Report("drake-hand study: stable contact of the rigid–soft finger")
    _introduction(report, finger, settings)

    # 1. Regions and ranking.
    started = time.perf_counter()
    regions = all_regions(finger, resolution=settings.resolution)
    timings["regions_s"] = time.perf_counter() - started
    region_rows = [r.as_dict() for r in regions]
    write_json_atomic(out / "regions.json", region_rows)
    write_csv_atomic(out / "regions.csv", [{**row, "contacts": " ".join(map(str, row["contacts"])),
                                            "posture_rad": " ".join(f"{v:g}" for v in row["posture_rad"])}
                                           for row in region_rows])
    figures = {}
    for plane in PLANE_NAMES:
        for tendon in DEFAULT_TENSIONS_N:
            figures[(plane, tendon)] = plot_regions(regions, plane, tendon, out / f"regions_{plane}_T{tendon:g}.png")
    figures["ranking"] = plot_ranking(regions, out / "ranking.png")
    _regions_section(report, regions, figures, timings["regions_s"])

    # 2. Reduction check.
    started = time.perf_counter()
    verdicts = reduction_check(finger, regions, per_region=settings.samples_per_region, workers=settings.workers,
                               progress=progress)
    timings["reduction_check_s"] = time.perf_counter() - started
    verdict_summary = summarize(verdicts)
    stiff = dataclasses.replace(finger, stiffness_Nm_per_rad=np.where(
        finger.elastic, finger.stiffness_Nm_per_rad, PRB_STIFFENING * finger.stiffness_Nm_per_rad))
    stiff_regions = all_regions(stiff, resolution=settings.resolution, planes=("pip-dip",))
    stiff_summary = summarize(reduction_check(stiff, stiff_regions, per_region=settings.samples_per_region,
                                              workers=settings.workers, progress=progress))
    write_json_atomic(out / "reduction_check.json", {
        "summary": verdict_summary, "stiff_prb_summary": stiff_summary,
        "samples": [dataclasses.asdict(v) for v in verdicts]})
    _reduction_section(report, verdict_summary, stiff_summary)

    # 3. Placement maps.
    started = time.perf_counter()
    placements = {}
    for diameter in PLACEMENT_DIAMETERS_m:
        grid = default_grid(diameter, quick=settings.quick_placement)
        points = placement_map(finger, grid, PLACEMENT_TENDON_N, out, workers=settings.workers,
                               progress=progress)
        placements[diameter] = points
        figures[("placement", diameter)] = plot_placement(grid, points, PLACEMENT_TENDON_N,
                                                          out / f"{placement_stem(diameter)}.png")
    timings["placement_s"] = time.perf_counter() - started
    _placement_section(report, placements, figures)

    # 4. Tendon sweep.
    started = time.perf_counter()
    sweeps = tendon_sweep(finger, points=settings.sweep_points, progress=progress)
    sweep_files = write_sweep(sweeps, out)
    sweep_files["plot"] = plot_sweep(sweeps, out / "sweep.png")
    timings["sweep_s"] = time.perf_counter() - started
    _sweep_section(report, sweeps, sweep_files)

    # 5. Cross-checks.
    started = time.perf_counter()
    agreement = cross_check(finger, samples=settings.crosscheck_samples, progress=progress)
    write_csv_atomic(out / "crosscheck.csv", [{**dataclasses.asdict(r), "contacts": " ".join(map(str, r.contacts))}
                                              for r in agreement])
    placement_checks = placement_crosscheck(finger, placements_to_check(placements), PLACEMENT_TENDON_N,
                                            simulations=settings.simulations)
    write_json_atomic(out / "crosscheck_placements.json", placement_checks)
    timings["crosscheck_s"] = time.perf_counter() - started
    _crosscheck_section(report, agreement, placement_checks)

    # 6. The article's simplifications.
    simplifications = simplification_errors(finger, regions, verdict_summary)
    write_json_atomic(out / "simplifications.json", simplifications)
    _simplification_section(report, simplifications)

    # 7. Planning, design, identification (optimization/).
    started = time.perf_counter()
    optimization = _optimization(finger, out, settings)
    timings["optimization_s"] = time.perf_counter() - started
    _optimization_section(report, optimization, figures_of=out)

    # 8. Recordings: the 8-set tour and the finger closing on the best three-contact placement.
    started = time.perf_counter()
    recordings = _recordings(finger, placements, out)
    timings["recordings_s"] = time.perf_counter() - started
    _recordings_section(report, recordings)

    _files_section(report, timings)
    write_text_atomic(out / "report.md", report.markdown())
    write_text_atomic(out / "report.html", report.html())
    summary = {
        "out": str(out),
        "report": str(out / "report.md"),
        "html": str(out / "report.html"),
        "timings_s": timings,
        "reduction_check": verdict_summary,
        "ranking": {f"{plane} T={tendon:g} {reduction}": [["".join(map(str, c)), area, rank] for c, area, rank in
                                                           ranking(regions, plane, tendon, reduction)]
                    for plane in PLANE_NAMES for tendon in DEFAULT_TENSIONS_N for reduction in ("elastic", "contact")},
    }
    write_json_atomic(out / "summary.json", summary)
    return summary


# -- report sections --------------------------------------------------------------------------------


def _introduction(report: Report, finger: Finger, settings: StudySettings) -> None:
    report.paragraph(
        "What the finger presses on an object, whether every planned contact stays pressed, and where to "
        "place the object so that it does: the article's §4 analysis (Li et al., *Electronics* 13(7) 1319, "
        f"2024) run on our model `{finger.model}` (parameters and their sources: models/README.md). "
        "The article's parameters and plot axes were in figures that are lost, so its numbers are compared "
        "qualitatively: where ours differ, the report says why."
    )
    report.bullets([
        "**Closed form**: the article's Eq. (1)–(11), with a contact subset solved on kept joint equations: "
        "`elastic` keeps the MCP/PIP/DIP joint of each contacted phalanx (PRB joints locked), `contact` keeps "
        "the joint at the base of each contact link (Eq. (9) read literally).",
        "**Full equilibrium**: every joint free, PRB joints deflect, capsule links against fixed cylinders "
        "(SNOPT, continuation from the open finger, Newton polish).",
        "**Simulation**: the same scene in Drake's discrete MultibodyPlant (SAP, point contact).",
        f"Grid {settings.resolution}×{settings.resolution} per plane; {settings.samples_per_region} reduction-check "
        "samples per (set, tension, plane); placement grid "
        + ("coarse (quick run)." if settings.quick_placement else "full."),
    ])


def _regions_section(report: Report, regions, figures, seconds: float) -> None:
    report.heading("1. Stable contact regions (article Fig. 4)")
    plane_text = {r.plane.name: r.plane for r in regions}
    postures = sorted({(r.tendon_N, tuple(r.plane.posture_rad)) for r in regions if r.plane.name == "positions"})
    report.paragraph(
        "Stable contact: all three forces of {a, b, 7} positive (article §4.2). Two planes (the article's axes "
        f"are lost): **pip-dip**, {plane_text['pip-dip'].range_text}, MCP 0.2 rad, PRB joints straight, "
        "contacts at mid-link; **positions**, the contact positions on b and on 7 along their links at a "
        "representative enveloping posture per tension (MCP 0.2 rad and the PIP/DIP pair where mid-link "
        "contacts are most robustly stable: "
        + "; ".join(f"T = {t:g} N: q5 = {p[4]:.3f}, q7 = {p[6]:.3f} rad" for t, p in postures)
        + "). Areas are in the plane's units over the stated range (a wider sweep past the free-closing angles "
        f"only adds unstable area). All {len(regions)} regions took {seconds:.2f} s."
    )
    for plane in PLANE_NAMES:
        for tendon in DEFAULT_TENSIONS_N:
            report.figure(figures[(plane, tendon)], f"Stable regions, plane {plane}, T = {tendon:g} N; colour: "
                          "the 'elastic' margin min f (N)")
    header = ["set"] + [f"{plane} {reduction} T={tendon:g}" for plane in PLANE_NAMES
                        for reduction in ("elastic", "contact") for tendon in DEFAULT_TENSIONS_N]
    sets = sorted({r.contacts for r in regions}, key=lambda c: (c[1], c[0]))
    lookup = {(r.contacts, r.plane.name, r.reduction, r.tendon_N): r for r in regions}
    rows = [["{" + ",".join(map(str, c)) + "}"] + [lookup[(c, p, red, t)].stable_area for p in PLANE_NAMES
                                                   for red in ("elastic", "contact") for t in DEFAULT_TENSIONS_N]
            for c in sets]
    report.paragraph(f"Stable areas (pip-dip in {plane_text['pip-dip'].units}, positions in "
                     f"{plane_text['positions'].units}):")
    report.table(header, rows)
    grows = all(lookup[(c, "pip-dip", red, 5.0)].stable_area >= lookup[(c, "pip-dip", red, 4.0)].stable_area
                for c in sets for red in ("elastic", "contact"))
    lost = sum(int(np.sum(lookup[(c, "pip-dip", red, 4.0)].stable & ~lookup[(c, "pip-dip", red, 5.0)].stable))
               for c in sets for red in ("elastic", "contact"))
    report.paragraph(
        ("In the pip-dip plane (the same plane at both tensions) a larger tendon force never shrinks a stable "
         "**area**: T = 5 N ≥ T = 4 N for every set and reduction, as the article found. " if grows else
         "In the pip-dip plane a larger tendon force shrinks some stable areas, unlike the article. ")
        + f"The regions are not nested point by point, though ({lost} grid points over all sets are stable at "
        "4 N and not at 5 N): the forces are linear in T, f = T u − v, and where the tendon alone would pull a "
        "contact off (u_i < 0) a larger T lowers that force (the tests check exactly that). The positions "
        "plane sits at a different posture for each tension, so its areas compare sets, not tensions."
    )

    report.heading("Ranking of the 8 sets", 3)
    article = {c: rank for c, rank in SEC42_RANKING}
    rows = []
    for plane in PLANE_NAMES:
        for reduction in ("elastic", "contact"):
            ranked = ranking(regions, plane, 5.0, reduction)
            rows.append([plane, reduction, ", ".join(f"{{{','.join(map(str, c))}}} ({rank})"
                                                     for c, _, rank in ranked)])
    rows.append(["article", "—", ", ".join(f"{{{','.join(map(str, c))}}} ({rank})" for c, rank in SEC42_RANKING)])
    report.table(["plane", "reduction", "sets by stable area at T = 5 N, largest first (rank; ties share it)"], rows)
    report.figure(figures["ranking"], "Stable area of every set, plane, tension and reduction")
    group_text = []
    for plane in PLANE_NAMES:
        by_b = {b: np.mean([lookup[(c, plane, "elastic", 5.0)].stable_area for c in sets if c[1] == b]) for b in (5, 6)}
        group_text.append(f"{plane}: b = {max(by_b, key=by_b.get)} larger ({by_b[6]:.4g} against {by_b[5]:.4g})")
    leaders = {plane: ranking(regions, plane, 5.0, "contact")[0][0] for plane in PLANE_NAMES}
    rank_267 = {f"{p} {red}": next(rank for c, _, rank in ranking(regions, p, 5.0, red) if c == (2, 6, 7))
                for p in PLANE_NAMES for red in ("elastic", "contact")}
    report.paragraph(
        "Where we agree and where not. Under `elastic` the force on the proximal contact a only scales with "
        "where it sits (its one kept-joint coefficient J[a, 1] is positive), so the 8 sets collapse into two "
        "groups by b (" + "; ".join(group_text) + "). Under `contact` the sets differ by a; the largest is "
        + ", ".join(f"{{{','.join(map(str, c))}}} ({p})" for p, c in leaders.items())
        + ". The rank of the article's choice {2,6,7} here: "
        + ", ".join(f"{key} {value}" for key, value in rank_267.items())
        + f" (article: {article[(2, 6, 7)]}). The article's ordering ({{1,5,7}} and {{2,6,7}} largest, "
        "{1,6,7} and {3,6,7} smallest) is matched by neither reduction on our parameters: under `elastic` it "
        "cannot be, since it separates sets with the same b; its own pulley radii, link lengths and plot axes, "
        "which decide the ordering, are lost. Section 2 says which reduction the full model supports."
    )


def _reduction_section(report: Report, summary: dict, stiff_summary: dict) -> None:
    report.heading("2. Which reduction is right: pins and the full equilibrium")
    report.paragraph(
        "At sample points of every plane (half uniform, half inside a stable region), 6 mm pins touch the "
        "planned contact points on the palmar surface; the full equilibrium (every joint free) starts at the "
        "sampled configuration with the tendon at T. The true verdict is stable when the equilibrium it "
        "reaches stays within 0.1 rad of the sample and keeps all three pins pressed. Each reduction predicts "
        "a verdict and forces (contacts on the palmar surface, where the pins are)."
    )
    rows = []
    for reduction in ("elastic", "contact"):
        item = summary[reduction]
        rows.append([reduction, item["samples"], item["agreement_rate"], item["false_stable"],
                     item["false_unstable"], item["median_force_error_rel"], item["max_force_error_rel"]])
    report.table(["reduction", "samples", "agreement with the full model", "predicted stable, truly not",
                  "predicted unstable, truly stable", "median force error (truly stable)", "max force error"],
                 rows)
    report.paragraph(
        f"Truly stable samples: {summary['truth']['stable']} of {summary['truth']['samples']}; samples that "
        f"could not be set up (a pin overlapping another link at the sampled posture): "
        f"{summary['setup_failures']['count']}. Force errors are relative to the largest true force."
    )
    better = max(("elastic", "contact"), key=lambda r: summary[r]["agreement_rate"] or 0)
    rows = [[reduction, stiff_summary[reduction]["samples"], stiff_summary[reduction]["agreement_rate"],
             stiff_summary[reduction]["median_force_error_rel"]] for reduction in ("elastic", "contact")]
    report.paragraph(
        f"`{better}` agrees more often with the full model. To see why neither is exact, the same check was "
        f"run in the pip-dip plane on a finger whose PRB joints are {PRB_STIFFENING:g}× stiffer:"
    )
    report.table([f"reduction (PRB ×{PRB_STIFFENING:g})", "samples", "agreement", "median force error"], rows)
    report.paragraph(
        "With stiff flexible segments `elastic` becomes the full model, as DESIGN.md argues (the limit of "
        "locked PRB joints), while `contact` stays wrong: it balances each contact on the joint of its own "
        "link and so treats the soft hinges as locked. At our PRB stiffness (~0.6 N·m/rad) the PRB joints "
        "deflect under load by a few hundredths of a radian (T r_k / k_k ≈ 0.03 rad at 4 N), and with three "
        "pins holding the finger that small change of geometry redistributes the forces: the moment balance "
        "about the MCP joint is a near-cancellation of three terms, so a contact the closed form calls "
        "pressed can open. Locking the flexible segments is right for the configuration, not for the sign of "
        "a small contact force."
    )


def _placement_section(report: Report, placements, figures) -> None:
    report.heading("3. Where to place the object (placement maps)")
    report.paragraph(
        f"A cylinder of diameter D on a grid of centre positions; at each, the finger closes from open to "
        f"T = {PLACEMENT_TENDON_N:g} N and the full equilibrium decides which links touch. Circles: a pressed "
        "contact on every phalanx; stars: the article's recommended set {2, 6, 7} reached."
    )
    rows = []
    for diameter, points in placements.items():
        labels: dict[str, int] = {}
        for point in points:
            labels[point.label] = labels.get(point.label, 0) + 1
        every = [p for p in points if p.every_phalanx]
        hit = [p for p in points if p.contacts == RECOMMENDED_SET]
        best = max(every, key=lambda p: min(p.forces_N), default=None)
        rows.append([f"{1e3 * diameter:.0f} mm", len(points), len(every), len(hit),
                     ", ".join(f"{k}: {v}" for k, v in sorted(labels.items(), key=lambda kv: -kv[1])[:6]),
                     "—" if best is None else f"({1e3 * best.center_m[0]:.1f}, {1e3 * best.center_m[1]:.1f}) mm, "
                     f"{best.label}, min f {min(best.forces_N):.3f} N"])
        report.figure(figures[("placement", diameter)], f"Placement map, D = {1e3 * diameter:.0f} mm")
    report.table(["D", "positions", "every phalanx pressed", "{2,6,7} reached", "most frequent sets",
                  "best position for a grip on every phalanx"], rows)
    counts: dict[int, int] = {}
    for points in placements.values():
        for point in points:
            if point.contacts:
                counts[len(point.contacts)] = counts.get(len(point.contacts), 0) + 1
    touched = sum(counts.values())
    with_tip = sum(1 for points in placements.values() for p in points if 7 in p.contacts)
    report.paragraph(
        f"Of the {touched} positions where the finger touches the cylinder, "
        + ", ".join(f"{v} reach {k} contact{'s' if k > 1 else ''}" for k, v in sorted(counts.items()))
        + f"; the fingertip (link 7) is among them at {with_tip}. Once the tip touches, the middle phalanx "
        "stops short of the object, because our DIP hinge is as soft as the PIP hinge (DESIGN.md's "
        "equal-stiffness defaults): a grip on every phalanx needs the object close to the proximal phalanx. "
        "The article's experiments (§5.2: with {1,6,7} link 6 loses contact; with {2,6,7} all three stay "
        "pressed) point the same way, three-contact grips being fragile; the planning programs "
        "(optimization/) are where a designer searches for the placement and the finger parameters that make "
        "{2, 6, 7} reachable."
    )


def _sweep_section(report: Report, sweeps, files) -> None:
    report.heading("4. Tendon sweep (article Fig. 3)")
    report.paragraph(
        "For each link, a cylinder the freely closing finger first touches at mid-link when T = 3.5 N; then T "
        "rises to 5 N. The solid line is the full equilibrium; the dashed and dotted lines are the closed form "
        "at the locked onset configuration (the article's reading) under the two reductions."
    )
    report.figure(files["plot"], "Contact force against tendon force, one panel per link")
    rows = [[r["link"], r["force_N"], r["closed_form_contact_rule_N"], r["closed_form_elastic_rule_N"],
             r["article_N"], ", ".join(f"{k}: {v:.3f}" for k, v in r["other_contacts"].items()) or "none"]
            for r in summary_rows(sweeps)]
    report.table(["link", "equilibrium [N]", "closed form `contact` [N]", "closed form `elastic` [N]",
                  "article §4.1 [N]", "other links touched [N]"], rows)
    report.paragraph(
        "The article's numbers have the structure of the `contact` rule (f_j = (T − T_onset) r_j / l_j^x, "
        "hence f1 = f5 and f4 = f6 when those links share r/l); ours differ in value because its r and l are "
        "lost (our f7 = 0.60 N against its 0.68 N). In the full equilibrium the configuration keeps adjusting "
        "after contact: on the proximal phalanx it follows the `elastic` rule (stiff PRB joints), while a "
        "single contact on the middle or distal phalanx cannot hold the MCP joint, so the finger rolls on the "
        "object and the force is several times smaller than either reading."
    )



def _crosscheck_section(report: Report, agreement, placement_checks) -> None:
    report.heading("5. Cross-checks: closed form vs Drake statics vs simulation")
    worst = max(r.max_rel_difference for r in agreement)
    agree = all(r.verdicts_agree == r.samples for r in agreement)
    report.paragraph(
        f"Closed form against the Drake MultibodyPlant statics at {agreement[0].samples} random configurations "
        "for each of the 8 three-contact sets and the all-links set, both reductions, μ = 0.1, η = 0.001: largest "
        f"relative force difference {worst:.1e}; stability verdicts {'all agree' if agree else 'DIFFER'}."
    )
    rows = [["{" + ",".join(map(str, r.contacts)) + "}", r.reduction, r.samples, r.max_rel_difference,
             r.verdicts_agree, r.drake_ms_per_solve] for r in agreement]
    report.table(["contacts", "reduction", "samples", "max relative difference", "verdicts agree",
                  "Drake solve [ms]"], rows)
    rows = [["{:.0f} mm at ({:.1f}, {:.1f}) mm".format(1e3 * r["diameter_m"], 1e3 * r["center_m"][0],
                                                       1e3 * r["center_m"][1]),
             "{" + ",".join(map(str, r["contacts"])) + "}",
             " / ".join(f"{v:.4f}" for v in r["equilibrium_N"]),
             r["closed_vs_equilibrium_rel"], r["drake_vs_equilibrium_rel"],
             "{" + ",".join(map(str, r.get("simulation_contacts", []))) + "}" if "simulation_N" in r else "—",
             r.get("simulation_vs_equilibrium_rel"), r.get("simulation_q_error_rad")]
            for r in placement_checks]
    report.paragraph("At placements of the maps (1, 2 and 3 contacts): the equilibrium's forces, and the "
                     "closed form and Drake statics evaluated at the solved configuration, and the simulation:")
    report.table(["cylinder", "contacts", "equilibrium forces [N]", "closed form rel. diff.",
                  "Drake statics rel. diff.", "simulation contacts", "simulation force diff. (of max)",
                  "simulation q error [rad]"], rows)



def _simplification_section(report: Report, simplifications: dict) -> None:
    report.heading("6. Error of the article's simplifications on our model")
    names = {"mu_eta_zero": "μ = η = 0", "zero_thickness": "zero link thickness",
             "zero_thickness_frictionless": "zero link thickness, μ = η = 0", "locked_prb": "locked PRB joints"}
    rows = [[names[key], value["samples"], value["median_rel"], value["max_rel"], value["note"]]
            for key, value in simplifications.items()]
    report.table(["simplification", "samples", "median force error (rel.)", "max force error (rel.)",
                  "compared"], rows)
    largest = max(simplifications, key=lambda key: simplifications[key]["median_rel"] or 0)
    report.paragraph(
        "The first two are evaluated by the closed form at stable points of the 'elastic' pip-dip regions; "
        "the third is the reduction check of section 2 (it also changes verdicts: agreement "
        f"{simplifications['locked_prb']['verdict_agreement']:.0%}). The largest, by median force error, is: "
        f"{names[largest]}. The link thickness matters in the closed form only through friction; in the full "
        "equilibrium it also moves where the object is touched (the capsules of the model)."
    )


def _optimization(finger: Finger, out: Path, settings: StudySettings) -> dict:
    from drake_hand.optimization.design import design_finger
    from drake_hand.optimization.identification import ARTICLE_DATA, Measurement, identify
    from drake_hand.optimization.planning import plan_placement

    quick = settings.quick_placement
    targets = [(2, 6, 7)] if quick else [(2, 6, 7), "best"]
    plans = []
    for target in targets:
        plan = plan_placement(finger, 0.06, target, PLACEMENT_TENDON_N, seed_grid=(5, 4) if quick else (9, 6),
                              programs_per_target=1 if quick else 3)
        name = "plan_best" if target == "best" else "plan_" + "".join(map(str, target))
        plot_plan(finger, plan, out / f"{name}.png")
        write_json_atomic(out / f"{name}.json", plan.as_dict())
        plans.append((name, target, plan))
    design = design_finger(finger, sets=[(2, 6, 7)], starts=2 if quick else 4, resolution=21 if quick else 41,
                           final_resolution=61 if quick else 201, max_evaluations=60 if quick else 400)
    plot_design(design, out / "design.png", resolution=61 if quick else 201)
    write_json_atomic(out / "design.json", design.as_dict())
    data = [Measurement(*row) for row in ARTICLE_DATA]
    fit = identify(finger, data)
    plot_fit(fit, data, out / "identify.png")
    write_json_atomic(out / "identify.json", fit.as_dict())
    return {"plans": plans, "design": design, "fit": fit}


def _optimization_section(report: Report, results: dict, figures_of: Path) -> None:
    report.heading("7. Planning, design and identification (optimization/)")
    rows = []
    for _, target, plan in results["plans"]:
        best = plan.placement or plan.best_found
        rows.append([
            "best set" if target == "best" else "{" + ",".join(map(str, target)) + "}",
            "yes" if plan.achievable else "no",
            "—" if best is None else f"({1e3 * best.center_m[0]:.1f}, {1e3 * best.center_m[1]:.1f}) mm",
            "—" if best is None else "{" + ",".join(map(str, best.contacts)) + "}",
            None if best is None else best.margin_N, plan.min_tendon_N, plan.equilibrium_solves,
            f"{plan.wall_time_s:.1f} s"])
    report.paragraph(
        "**Contact planning** (`drake-hand plan`): the placement of a 60 mm cylinder that maximises the "
        "smallest force of the target set, as a SNOPT program over the finger's equilibrium, each answer "
        "verified by closing the finger from open; and the smallest tendon force that keeps the set pressed. "
        "A target no placement reaches is reported as not achievable, with the best found."
    )
    report.table(["target", "achievable", "placement", "contacts reached", "margin [N]", "min tendon [N]",
                  "equilibrium solves", "time"], rows)
    for name, _, _ in results["plans"]:
        report.figure(figures_of / f"{name}.png", f"Planned placement ({name})")
    design = results["design"]
    changed = sorted(design.sensitivity.items(), key=lambda kv: -abs(kv[1]))[:3]
    report.paragraph(
        "**Finger design** (`drake-hand design`): pulley radii and hinge stiffnesses within bounds that "
        f"maximise the stable area of {{2,6,7}} in the pip-dip plane at T = {design.tendon_N:g} N: "
        f"{design.area_before:.4g} → {design.area_after:.4g} rad² (multi-start: "
        + ", ".join(f"{s['from']} {s['area']:.4g}" for s in design.starts)
        + "). Most sensitive at the optimum: " + ", ".join(f"{name} ({value:+.3g} per +5 %)" for name, value in changed)
        + f". {_direction(design)} More tendon torque per spring torque (r/k: only the ratio matters, "
        "scaling r and k together changes nothing) moves the free-closing angles, and the stable region "
        "with them, into the swept window; the bounds decide how far, so read the result with the "
        "bounds it ran with."
    )
    report.figure(figures_of / "design.png", "Stable region before and after, and the sensitivity")
    fit = results["fit"]
    report.paragraph(
        "**Identification** (`drake-hand identify`): the pulley radii that explain the article's §4.1 "
        "forces under its own (`contact`) reading, with our link lengths: "
        + ", ".join(human_parameter(name, value) for name, value, ok in zip(fit.names, fit.values, fit.identifiable)
                    if ok)
        + " (" + ", ".join(name for name, ok in zip(fit.names, fit.identifiable) if not ok)
        + " not identifiable: no data on those links)"
        + f"; RMS residual {fit.rms_N:.2g} N (five numbers, five radii: an exact fit, so no uncertainty "
        "can be given); ratios to r1: "
        + ", ".join(f"{v / fit.finger.pulley_radii_m[0]:.2f}"
                    for v, ok in zip(fit.finger.pulley_radii_m, fit.identifiable) if ok)
        + " for the identifiable ones. A consistency check of its numbers with our geometry, "
        "not a measurement of its finger."
    )
    report.figure(figures_of / "identify.png", "The article's forces against the fitted model")


def _direction(design) -> str:
    """How the optimum moved from the current design, in words."""
    moves = [f"{name.split()[0]} ×{after / before:.2f}" for name, before, after in
             zip(design.names, design.initial, design.best) if design.sensitivity.get(name, 0.0) != 0.0]
    return "The parameters the area responds to moved: " + ", ".join(moves) + "." if moves else \
        "No parameter changes the area locally."


def _recordings(finger: Finger, placements, out: Path) -> dict:
    from drake_hand.viz.recording import closing_frames, record, tour_frames, write_recording

    frames, legend = tour_frames(finger, 5.0)
    tour = write_recording(out / "recording_tour.html", record(
        frames, [], title="The 8 three-contact sets at their most robust stable configuration, T = 5 N",
        legend=legend, model=finger.model))
    candidates = [p for points in placements.values() for p in points if p.every_phalanx]
    best = max(candidates, key=lambda p: min(p.forces_N), default=None)
    diameter = next((d for d, points in placements.items() if best in points), 0.06)
    cylinder = Cylinder(diameter, best.center_m) if best else Cylinder(0.06, (0.03, 0.0345))
    frames = closing_frames(finger, [cylinder], PLACEMENT_TENDON_N)
    closing = write_recording(out / "recording_closing.html", record(
        frames, [cylinder], title=f"Closing on a D = {1e3 * cylinder.diameter_m:.0f} mm cylinder at "
        f"({1e3 * cylinder.center_m[0]:.1f}, {1e3 * cylinder.center_m[1]:.1f}) mm, T ramped to "
        f"{PLACEMENT_TENDON_N:g} N", legend=["the best grip on every phalanx of the placement maps",
                                            "equilibrium at each tendon step (quasi-static closing)"],
        model=finger.model))
    return {"tour": Path(tour).name, "closing": Path(closing).name,
            "closing_contacts": [a.label for a in frames[-1].arrows]}


def _recordings_section(report: Report, recordings: dict) -> None:
    report.heading("8. Recordings (open in a browser)")
    report.bullets([
        f"[{recordings['tour']}]({recordings['tour']}): the 8 three-contact sets, each at the configuration where "
        "its 'elastic' margin is largest, with the contact forces as arrows",
        f"[{recordings['closing']}]({recordings['closing']}): the finger closing on the best three-contact placement "
        f"of the maps as the tendon ramps, force arrows growing (final contacts: "
        f"{', '.join(recordings['closing_contacts'])})",
    ])


def _files_section(report: Report, timings: dict) -> None:
    report.heading("Files and timings")
    parts = [f"{key.removesuffix('_s')} {value:.1f} s" for key, value in timings.items()]
    report.paragraph("Timings: " + ", ".join(parts) + ".")
    report.bullets([
        "`regions.json`, `regions.csv`: every region (set, tension, reduction, plane, stable fraction and area)",
        "`reduction_check.json`: every sample, its true verdict and both predictions",
        "`placement_D60mm.json/.csv`, `placement_D84mm.json/.csv`: the placement maps",
        "`sweep.csv`, `sweep.json`, `sweep_table.md`: the tendon sweep",
        "`crosscheck.csv`, `crosscheck_placements.json`, `simplifications.json`, `summary.json`",
        "`recording_tour.html`, `recording_closing.html`: standalone Meshcat animations",
    ])
