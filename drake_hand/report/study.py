"""The study: the article's Sec. 4 analysis on our finger, plus the placement map, as a report.

`run_study` computes, in order,

1. the stable regions of the 8 three-contact sets in two grasp-state planes at
   the article's two tensions under both reductions (`drake_hand.studies.regions`),
   their ranking and the article's;
2. the reduction check: pins and the full equilibrium at sample points of every
   plane (`drake_hand.studies.reduction_check`), also on a finger with stiffer PRB joints;
3. the object-placement maps (`drake_hand.studies.placement`);
4. the tendon sweep (`drake_hand.studies.sweep`);
5. the cross-checks: closed form vs Drake statics on random configurations, and
   equilibrium vs closed form vs Drake statics vs simulation at placements
   (`drake_hand.studies.crosscheck`);
6. the error of the article's simplifications on our model
   (`drake_hand.studies.simplifications`);
7. planning, design and identification (`drake_hand.optimization`);
8. two recordings;
9. the article's experiments (`drake_hand.report.experiments`);
10. the friction study: Coulomb closing against the fixed ratio at mu 0, 0.3, 0.8
    on placement grids (`drake_hand.studies.friction`);
11. the whole hand grasping a cylinder: per-digit contacts, held or dropped, grasp
    quality, the push test, placement planning and random against planned placements
    (`drake_hand.report.hand`);

and writes ``report.md``, ``report.html`` (figures embedded), the PNG figures
and the data (``regions.json``/``.csv`` and one file per part) into one folder.

This module only assembles: the computations live in the modules above, and
every sentence that states a result is a claim (`drake_hand.report.claims`)
filled from the data files written beside it; ``claims.json`` records what
each sentence quotes and which comparison chose its words. Run on another
model, the report says what that model does.

``quick`` shrinks every grid and sample count so the whole run takes well
under a minute (CI); the full run takes a few minutes on 2 cores.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

from drake_hand.article import (
    RECOMMENDED_SET,
    SEC41_FINAL_N,
    SEC41_FORCES_N,
    SEC41_PAIRS,
    SEC42_RANKING,
    SEC42_TENSIONS_N,
    SEC52_DIAMETER_m,
)
from drake_hand.errors import InputError
from drake_hand.output import contact_label, write_csv_atomic, write_json_atomic, write_text_atomic
from drake_hand.physics.model import ARTICLE_MODEL, DEFAULT_MODEL, Finger, load_finger
from drake_hand.physics.objects import Cylinder
from drake_hand.report.claims import Facts, const, op, percent, ref
from drake_hand.report.document import Report
from drake_hand.studies.crosscheck import cross_check, placement_crosscheck, placements_to_check
from drake_hand.studies.executor import Executor, open_executor
from drake_hand.studies.figure_data import design_regions, plan_rest_state
from drake_hand.studies.placement import default_grid, placement_map, placement_stem
from drake_hand.studies.progress import PartTimes
from drake_hand.studies.reduction_check import NEAR_rad, PIN_DIAMETER_m, reduction_check, summarize
from drake_hand.studies.regions import PLANE_NAMES, all_regions, ranking
from drake_hand.studies.simplifications import MU, ETA_m, simplification_errors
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

REDUCTION_NAMES = ("elastic", "contact")
# A relative difference below this is "equal" when the report compares two computed areas or forces.
EQUAL_REL = 1e-9
# The sweep's equilibrium "follows" a closed-form reading when within this fraction of it.
FOLLOWS_REL = 0.05


@dataclasses.dataclass(frozen=True)
class StudySettings:
    """Sizes and loads of the study.

    Args:
        resolution: grid points per axis of each region plane.
        samples_per_region: reduction-check samples per (set, tension, plane).
        crosscheck_samples: random configurations per row of the closed form vs Drake table.
        sweep_points: tendon steps of the sweep.
        quick_placement: the coarse placement grid.
        simulations: placements re-run in the dynamic simulation.
        workers: processes of the local pool (default: every core).
        scheduler: a Dask scheduler address, or ``local:N``, to run the sweeps on instead
            (`drake_hand.studies.executor`).
        tensions_N: the tendon tensions of the regions (the article's Sec. 4.2 figures).
        tendon_N: the tendon tension of the placement maps, cross-checks, plans, design and tour.
        placement_diameters_m: the cylinders of the placement maps (60 mm, and the article's Sec. 5.2 one).
        plan_diameter_m: the cylinder of the planning programs.
        prb_stiffening: factor on the PRB joints' stiffness of the second reduction check.
    """

    resolution: int = 201
    samples_per_region: int = 6
    crosscheck_samples: int = 30
    sweep_points: int = 16
    quick_placement: bool = False
    simulations: int = 4
    workers: int | None = None
    scheduler: str | None = None
    tensions_N: tuple[float, ...] = SEC42_TENSIONS_N
    tendon_N: float = SEC41_FINAL_N
    placement_diameters_m: tuple[float, ...] = (0.06, SEC52_DIAMETER_m)
    plan_diameter_m: float = 0.06
    prb_stiffening: float = 100.0

    @classmethod
    def quick(cls) -> StudySettings:
        return cls(resolution=61, samples_per_region=2, crosscheck_samples=5, sweep_points=6,
                   quick_placement=True, simulations=2)


def run_study(finger: Finger, out_dir: str | os.PathLike, settings: StudySettings | None = None, *,
              progress: bool = True) -> dict:
    """Runs every part and writes the report folder; returns a summary (paths and headline numbers)."""
    settings = settings or StudySettings()
    with open_executor(workers=settings.workers, scheduler=settings.scheduler) as executor:
        return _run_study(finger, out_dir, settings, executor, progress)


def study_parts(finger: Finger) -> list[str]:
    """The timed parts of the study, in order (the keys of ``timings.json``)."""
    return ["regions_s", "reduction_check_s", "placement_s", "sweep_s", "crosscheck_s", "optimization_s",
            "recordings_s", "experiments_s"] + (["experiments_article_s"] if finger.model == DEFAULT_MODEL else []) \
        + ["friction_s", "hand_s"]


def _previous_timings(out: Path) -> dict:
    """The part times of an earlier run in the same folder (the weights of the time-left estimate)."""
    try:
        previous = json.loads((out / TIMINGS_FILE).read_text())
    except (OSError, ValueError):
        return {}
    return previous if isinstance(previous, dict) else {}


def _run_study(finger: Finger, out_dir: str | os.PathLike, settings: StudySettings, executor: Executor,
               progress: bool) -> dict:
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")
    if len(settings.tensions_N) < 2:
        raise InputError(f"the study compares two tendon tensions at least, got {list(settings.tensions_N)}")
    out.mkdir(parents=True, exist_ok=True)
    # A line per finished part (part k/N, elapsed, time left) and one at least every 10 s of work.
    timings = PartTimes("study", enabled=progress, parts=study_parts(finger), previous=_previous_timings(out))
    try:
        return _study_parts(finger, out, settings, executor, progress, timings)
    finally:
        timings.close()


def _study_parts(finger: Finger, out: Path, settings: StudySettings, executor: Executor, progress: bool,
                 timings: PartTimes) -> dict:
    facts = Facts(out)
    report = Report("drake-hand study: stable contact of the rigid–soft finger")
    write_json_atomic(out / "settings.json", _settings_record(finger, settings))
    facts.load("settings.json")
    _introduction(report, facts)

    # 1. Regions and ranking.
    started = time.perf_counter()
    regions = all_regions(finger, tensions=settings.tensions_N, resolution=settings.resolution)
    timings["regions_s"] = time.perf_counter() - started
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
    _regions_section(report, facts, regions, figures, settings)

    # 2. Reduction check.
    started = time.perf_counter()
    verdicts = reduction_check(finger, regions, per_region=settings.samples_per_region, executor=executor,
                               progress=progress)
    timings["reduction_check_s"] = time.perf_counter() - started
    verdict_summary = summarize(verdicts)
    stiff = dataclasses.replace(finger, stiffness_Nm_per_rad=np.where(
        finger.elastic, finger.stiffness_Nm_per_rad, settings.prb_stiffening * finger.stiffness_Nm_per_rad))
    stiff_regions = all_regions(stiff, tensions=settings.tensions_N, resolution=settings.resolution,
                                planes=("pip-dip",))
    stiff_summary = summarize(reduction_check(stiff, stiff_regions, per_region=settings.samples_per_region,
                                              executor=executor, progress=progress,
                                              label=f"reduction check, PRB joints x{settings.prb_stiffening:g}"))
    write_json_atomic(out / "reduction_check.json", {
        "summary": verdict_summary, "stiff_prb_summary": stiff_summary,
        "samples": [dataclasses.asdict(v) for v in verdicts]})
    facts.load("reduction_check.json")
    _reduction_section(report, facts)

    # 3. Placement maps.
    started = time.perf_counter()
    placements = {}
    for diameter in settings.placement_diameters_m:
        grid = default_grid(diameter, quick=settings.quick_placement)
        points = placement_map(finger, grid, settings.tendon_N, out, executor=executor, progress=progress)
        placements[diameter] = points
        facts.load(f"{placement_stem(diameter)}.json")
        figures[("placement", diameter)] = plot_placement(grid, points, settings.tendon_N,
                                                          out / f"{placement_stem(diameter)}.png")
    timings["placement_s"] = time.perf_counter() - started
    _placement_section(report, facts, placements, figures)

    # 4. Tendon sweep.
    started = time.perf_counter()
    sweeps = tendon_sweep(finger, points=settings.sweep_points, progress=progress)
    sweep_files = write_sweep(sweeps, out)
    sweep_files["plot"] = plot_sweep(sweeps, out / "sweep.png")
    facts.load("sweep.json")
    timings["sweep_s"] = time.perf_counter() - started
    _sweep_section(report, facts, sweeps, sweep_files)

    # 5. Cross-checks.
    started = time.perf_counter()
    agreement = cross_check(finger, samples=settings.crosscheck_samples, tendon_N=settings.tendon_N, mu=MU,
                            eta=ETA_m, progress=progress)
    agreement_rows = [{**dataclasses.asdict(r), "contacts": list(r.contacts)} for r in agreement]
    write_json_atomic(out / "crosscheck.json", agreement_rows)
    write_csv_atomic(out / "crosscheck.csv", [{**row, "contacts": " ".join(map(str, row["contacts"]))}
                                              for row in agreement_rows])
    placement_checks = placement_crosscheck(finger, placements_to_check(placements), settings.tendon_N,
                                            simulations=settings.simulations)
    write_json_atomic(out / "crosscheck_placements.json", placement_checks)
    facts.load("crosscheck.json")
    facts.load("crosscheck_placements.json")
    timings["crosscheck_s"] = time.perf_counter() - started
    _crosscheck_section(report, facts)

    # 6. The article's simplifications.
    simplifications = simplification_errors(finger, regions, verdict_summary)
    write_json_atomic(out / "simplifications.json", simplifications)
    facts.load("simplifications.json")
    _simplification_section(report, facts)

    # 7. Planning, design, identification (optimization/).
    started = time.perf_counter()
    optimization = _optimization(finger, out, settings, executor)
    for name in optimization["files"]:
        facts.load(name)
    timings["optimization_s"] = time.perf_counter() - started
    _optimization_section(report, facts, optimization, figures_of=out)

    # 8. Recordings: the 8-set tour and the finger closing on the best placement of the maps.
    started = time.perf_counter()
    write_json_atomic(out / "recordings.json", _recordings(finger, placements, out, settings))
    facts.load("recordings.json")
    timings["recordings_s"] = time.perf_counter() - started
    _recordings_section(report, facts)

    # 9. The article's experiments (§5) and its claims table: drake_hand/report/experiments.py, files experiments_*.
    from drake_hand.report.experiments import experiments_section, run_experiments, study_settings

    started = time.perf_counter()
    experiments = run_experiments(finger, out, study_settings(settings.quick_placement, settings.workers),
                                  progress=progress, prefix="experiments_", standalone_report=False,
                                  executor=executor)
    timings["experiments_s"] = time.perf_counter() - started
    experiments_section(report, experiments, title="9. The article's experiments (§5) and its claims", facts=facts)
    if finger.model == DEFAULT_MODEL:
        # The same experiments on the finger calibrated to the article, so that each claim has a
        # verdict for both fingers (files experiments_article_*).
        started = time.perf_counter()
        article = run_experiments(load_finger(ARTICLE_MODEL), out,
                                  study_settings(settings.quick_placement, settings.workers), progress=progress,
                                  prefix="experiments_article_", standalone_report=False, executor=executor)
        timings["experiments_article_s"] = time.perf_counter() - started
        experiments_section(report, article, facts=facts,
                            title="9b. The same experiments on the finger calibrated to the article")

    # 10. Friction: Coulomb closing against the article's fixed ratio (drake_hand.studies.friction).
    _friction_part(finger, out, settings, report, facts, timings, progress, executor)

    # 11. The whole hand (drake_hand/report/hand.py, files hand*): the grasp, its quality, planning.
    from drake_hand.report.hand import hand_part

    hand_part(out, settings.quick_placement, report, facts, timings, executor=executor, progress=progress)

    # 12. Soft segments in FEM (drake_hand/report/fem.py): read from the cached FEM results, never run here.
    from drake_hand.report.fem import fem_part

    fem_part(out, report, facts, timings, model=finger.model)

    _files_section(report, timings)
    write_json_atomic(out / TIMINGS_FILE, {**timings, "total_s": sum(timings.values()), "cores": os.cpu_count()})
    facts.load(TIMINGS_FILE)
    _findings(report, facts)
    write_text_atomic(out / "report.md", report.markdown())
    write_text_atomic(out / "report.html", report.html())
    write_json_atomic(out / "claims.json", report.claims)
    summary = {
        "out": str(out),
        "report": str(out / "report.md"),
        "html": str(out / "report.html"),
        "claims": str(out / "claims.json"),
        "timings_s": timings,
        "reduction_check": verdict_summary,
        "ranking": {f"{plane} T={tendon:g} {reduction}": [["".join(map(str, c)), area, rank] for c, area, rank in
                                                           ranking(regions, plane, tendon, reduction)]
                    for plane in PLANE_NAMES for tendon in settings.tensions_N for reduction in REDUCTION_NAMES},
    }
    write_json_atomic(out / "summary.json", summary)
    return summary


TIMINGS_FILE = "timings.json"


def _section(report: Report, number: str) -> str:
    """The heading of the report's section ``number`` ("3", "9b", or a title such as "Files and timings")."""
    for title in report.sections():
        if title == number or title.startswith(number + ". "):
            return title
    raise InputError(f"internal error: the report has no section {number!r}")


def _findings(report: Report, facts: Facts) -> None:
    """The summary at the top: each key result a sentence computed from the data files, with a link
    to its section (the sentences are claims like the rest; a part whose data is missing is left out)."""
    data = facts.data
    diameter_file = f"{placement_stem(0.06)}.json"
    if diameter_file in data:
        cells = ref(diameter_file, "cells")
        contacts = op("field", cells, const("contacts"))
        recommended = ref(SETTINGS, "article", "recommended_set")
        reached = op("count_eq", contacts, recommended)
        report.finding(
            "Closing from open on a {d} mm cylinder at {positions} placements, the finger touches it at {touched}; "
            "a pressed contact on every phalanx holds at {every}, and the article's recommended set {rec} {verdict} "
            "({reached} placements).", _section(report, "3"),
            d=facts.quote(op("mul", ref(diameter_file, "diameter_m"), const(1e3)), "g"),
            positions=facts.quote(op("len", cells), "d"),
            touched=facts.quote(op("sub", op("len", cells), op("count_eq", op("lengths", contacts), const(0))), "d"),
            every=facts.quote(op("count", op("field", cells, const("every_phalanx"))), "d"),
            rec=facts.quote(recommended, "label"), reached=facts.quote(reached, "d"),
            verdict=facts.verdict(reached, ">", const(0), "is reached", "is never reached"))
    if "reduction_check.json" in data and None not in (
            data["reduction_check.json"]["summary"][r]["agreement_rate"] for r in ("elastic", "contact")):
        at = ("reduction_check.json", "summary")
        report.finding(
            "Which joint equations to keep: against the full equilibrium with pins, the 'elastic' reduction "
            "predicts stability right at {elastic} of the samples and the article's 'contact' reduction at "
            "{contact}: the {better} one is the better reading.", _section(report, "2"),
            elastic=facts.quote(ref(*at, "elastic", "agreement_rate"), ".0%"),
            contact=facts.quote(ref(*at, "contact", "agreement_rate"), ".0%"),
            better=facts.verdict(ref(*at, "elastic", "agreement_rate"), ">=", ref(*at, "contact", "agreement_rate"),
                                 "'elastic'", "'contact'"))
    claims_file = "experiments_claims.json"
    if claims_file in data:
        claims = data[claims_file]
        verdicts = op("field", ref(claims_file), const("verdict"))
        parts = {"total": facts.quote(op("len", ref(claims_file)), "d")}
        parts |= {name: facts.quote(op("count_eq", verdicts, const(name)), "d")
                  for name in ("supported", "contradicted", "untestable")}
        text = ("Of the article's {total} claims tested on our finger, {supported} are supported, {contradicted} "
                "contradicted and {untestable} untestable")
        for name in ("supported", "contradicted"):
            index = next((k for k, c in enumerate(claims) if c["verdict"] == name), None)
            if index is not None:
                parts[f"{name}_claim"] = facts.quote(ref(claims_file, index, "claim"), "s")
                parts[f"{name}_section"] = facts.quote(ref(claims_file, index, "section"), "s")
                text += f"; {name}, e.g. (§{{{name}_section}}): {{{name}_claim}}"
        report.finding(text + ".", _section(report, "9"), **parts)
    simplifications = data.get("simplifications.json", {})
    named = [key for key in ("mu_eta_zero", "zero_thickness", "locked_prb")
             if simplifications.get(key, {}).get("median_rel") is not None]
    if named:
        words = {"mu_eta_zero": "dropping friction and rolling resistance {mu_eta_zero}",
                 "zero_thickness": "links of zero thickness {zero_thickness}",
                 "locked_prb": "locked rigid-link joints {locked_prb}"}
        report.finding(
            "The article's simplifications change the contact forces by a median of: " + ", ".join(
                words[key] for key in named) + " (relative to the largest force).", _section(report, "6"),
            **{key: facts.quote(ref("simplifications.json", key, "median_rel"), "pct") for key in named})
    friction = next((name for name in data if name.startswith("friction") and name.endswith(".json")), None)
    if friction is not None:
        rows = data[friction]["summary"]["by_mu"]
        last = len(rows) - 1
        change = rows[last]["coulomb_vs_mu0"]
        if change["compared"] and change["median_force_rel"] is not None:
            row = ("summary", "by_mu", last)
            report.finding(
                "Friction: at μ = {mu} the Coulomb closing reaches another contact set than without friction at "
                "{differs} of {compared} placements and changes the forces by a median of {median}; the article's "
                "fixed ratio f_t = μ f misses the Coulomb forces by a median of {fixed}.", _section(report, "10"),
                mu=facts.quote(ref(friction, *row, "mu"), "g"),
                differs=facts.quote(ref(friction, *row, "coulomb_vs_mu0", "set_differs"), "d"),
                compared=facts.quote(ref(friction, *row, "coulomb_vs_mu0", "compared"), "d"),
                median=facts.quote(ref(friction, *row, "coulomb_vs_mu0", "median_force_rel"), "pct"),
                fixed=facts.quote(op("nz", ref(friction, *row, "fixed_vs_coulomb", "median_force_rel")), "pct"))
    if "hand.json" in data:
        hand = "hand.json"
        report.finding(
            "The whole hand, released with a free {d} mm cylinder: {touching} digits touch it, {stable} in a stable "
            "contact state; the cylinder is {held} (moved {moved} mm), the grasp {closure} force closure "
            "(ε = {eps}), and the SAP simulation {held_sim} it.", _section(report, "11"),
            d=facts.quote(op("mul", ref(hand, "settings", "diameter_m"), const(1e3)), "g"),
            touching=facts.quote(ref(hand, "free", "touching"), "d"),
            stable=facts.quote(ref(hand, "free", "stable_count"), "d"),
            held=facts.verdict(ref(hand, "free", "held"), "==", const(True), "held", "dropped"),
            moved=facts.quote(op("mul", ref(hand, "free", "object_displacement_m"), const(1e3)), ".1f"),
            closure=facts.verdict(ref(hand, "free", "force_closure"), "==", const(True), "is in", "is not in"),
            eps=facts.quote(ref(hand, "free", "epsilon"), ".3g"),
            held_sim=facts.verdict(ref(hand, "free_simulation", "held"), "==", const(True), "holds", "drops"))
    report.finding("This run took {minutes} min on {cores} cores; the table of timings gives each part.",
                   _section(report, "Files and timings"),
                   minutes=facts.quote(op("div", ref(TIMINGS_FILE, "total_s"), const(60.0)), ".1f"),
                   cores=facts.quote(op("nz", ref(TIMINGS_FILE, "cores")), "d"))


def _settings_record(finger: Finger, settings: StudySettings) -> dict:
    """What the study ran with: its settings, the method's constants, the finger and the article's numbers."""
    return {
        "model": finger.model or "synthetic finger",
        "settings": {**dataclasses.asdict(settings), "pin_diameter_m": PIN_DIAMETER_m, "near_rad": NEAR_rad,
                     "mu": MU, "eta_m": ETA_m},
        "finger": {
            "num_links": finger.num_links,
            "phalanges": {name: list(links) for name, links in finger.phalanges.items()},
            "elastic": [bool(v) for v in finger.elastic],
            **{key: [float(v) for v in getattr(finger, key)] for key in
               ("link_lengths_m", "pulley_radii_m", "stiffness_Nm_per_rad", "spring_reference_rad",
                "contact_surface_offset_m")},
        },
        "article": {
            "sec41_forces_N": {str(link): force for link, force in SEC41_FORCES_N.items()},
            "sec41_pairs": [list(pair) for pair in SEC41_PAIRS],
            "sec42_ranking": [{"contacts": list(c), "rank": rank} for c, rank in SEC42_RANKING],
            "recommended_set": list(RECOMMENDED_SET),
        },
    }


def _mask_key(region) -> str:
    return f"{region.plane.name} {region.reduction} T={region.tendon_N:g} {contact_label(region.contacts)}"


# -- report sections --------------------------------------------------------------------------------

SETTINGS = "settings.json"


def _tension(facts: Facts, which: str):
    """The smallest or largest tension of the regions, as an expression."""
    count = len(facts.value(ref(SETTINGS, "settings", "tensions_N")))
    return op(which, *[ref(SETTINGS, "settings", "tensions_N", k) for k in range(count)])


def _setting(facts: Facts, key: str, fmt: str = "g", scale: float | None = None):
    expression = ref(SETTINGS, "settings", key)
    return facts.quote(op("mul", expression, const(scale)) if scale else expression, fmt)


def _introduction(report: Report, facts: Facts) -> None:
    report.paragraph(
        "What the finger presses on an object, whether every planned contact stays pressed, and where to "
        "place the object so that it does: the article's §4 analysis (Li et al., *Electronics* 13(7) 1319, "
        "2024) run on the model `{model}` (the numbers it ran with: `settings.json`). The article's "
        "parameters and plot axes were in figures that are lost, so its numbers are compared qualitatively, "
        "and each comparison below is computed from the data beside this report (`claims.json` records which "
        "data every sentence quotes).",
        model=facts.quote(ref(SETTINGS, "model"), ""))
    quick = facts.value(ref(SETTINGS, "settings", "quick_placement"))
    report.bullets([
        "**Closed form**: the article's Eq. (1)–(11), with a contact subset solved on kept joint equations: "
        "`elastic` keeps the MCP/PIP/DIP joint of each contacted phalanx (PRB joints locked), `contact` keeps "
        "the joint at the base of each contact link (Eq. (9) read literally).",
        "**Full equilibrium**: every joint free, PRB joints deflect, capsule links against fixed cylinders "
        "(SNOPT, continuation from the open finger, Newton polish).",
        "**Simulation**: the same scene in Drake's discrete MultibodyPlant (SAP, point contact).",
        ("Grid {n}×{n} per plane; {samples} reduction-check samples per (set, tension, plane); placement grid "
         "{grid}.", {"n": _setting(facts, "resolution", "d"), "samples": _setting(facts, "samples_per_region", "d"),
                     "grid": "coarse (quick run)" if quick else "full"}),
    ])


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
        low=facts.quote(_tension(facts, "min"), "g"), high=facts.quote(_tension(facts, "max"), "g"),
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
    parts: dict = {"tendon": facts.quote(_tension(facts, "max"), "g")}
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


def _reduction_section(report: Report, facts: Facts) -> None:
    report.heading("2. Which reduction is right: pins and the full equilibrium")
    report.paragraph(
        "At sample points of every plane (half uniform, half inside a stable region), {pin} mm pins touch the "
        "planned contact points on the palmar surface; the full equilibrium (every joint free) starts at the "
        "sampled configuration with the tendon at T. The true verdict is stable when the equilibrium it "
        "reaches stays within {near} rad of the sample and keeps all three pins pressed. Each reduction "
        "predicts a verdict and forces (contacts on the palmar surface, where the pins are).",
        pin=_setting(facts, "pin_diameter_m", "g", 1e3), near=_setting(facts, "near_rad", "g"))
    summary = facts.data["reduction_check.json"]["summary"]
    stiff = facts.data["reduction_check.json"]["stiff_prb_summary"]
    rows = [[reduction, summary[reduction]["samples"], _pct(summary[reduction]["agreement_rate"]),
             summary[reduction]["false_stable"], summary[reduction]["false_unstable"],
             _pct(summary[reduction]["median_force_error_rel"]), _pct(summary[reduction]["max_force_error_rel"])]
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
    rows = [[reduction, stiff[reduction]["samples"], _pct(stiff[reduction]["agreement_rate"]),
             _pct(stiff[reduction]["median_force_error_rel"])] for reduction in REDUCTION_NAMES]
    factor = _setting(facts, "prb_stiffening", "g")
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
        low = _tension(facts, "min")
        stiffness = [ref(SETTINGS, "finger", "stiffness_Nm_per_rad", i) for i in prb]
        deflection = [op("div", op("mul", low, ref(SETTINGS, "finger", "pulley_radii_m", i)),
                         ref(SETTINGS, "finger", "stiffness_Nm_per_rad", i)) for i in prb]
        parts |= {"kmin": facts.quote(op("min", *stiffness), ".3g"),
                  "kmax": facts.quote(op("max", *stiffness), ".3g"),
                  "dmin": facts.quote(op("min", *deflection), ".2g"),
                  "dmax": facts.quote(op("max", *deflection), ".2g"), "low": facts.quote(low, "g"),
                  "near": _setting(facts, "near_rad", "g"),
                  "size": facts.verdict(op("max", *deflection), "<", ref(SETTINGS, "settings", "near_rad"),
                                        "smaller than", "not smaller than")}
        text += (" At the model's PRB stiffness ({kmin} to {kmax} N·m/rad) the tendon alone would turn a PRB "
                 "joint by T r_k / k_k = {dmin} to {dmax} rad at T = {low} N, {size} the {near} rad within which "
                 "a pinned sample counts as held: the change of geometry the `elastic` reduction neglects.")
    report.paragraph(text, **parts)


def _placement_files(facts: Facts) -> list[str]:
    return [name for name in facts.data if name.startswith("placement_D")]


def _placement_section(report: Report, facts: Facts, placements, figures) -> None:
    report.heading("3. Where to place the object (placement maps)")
    report.paragraph(
        "A cylinder of diameter D on a grid of centre positions; at each, the finger closes from open to "
        "T = {tendon} N and the full equilibrium decides which links touch. Circles: a pressed contact on every "
        "phalanx; stars: the article's recommended set {rec} reached.",
        tendon=_setting(facts, "tendon_N", "g"), rec=facts.quote(ref(SETTINGS, "article", "recommended_set"),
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
        mu=_setting(facts, "mu", "g"), eta=_setting(facts, "eta_m", "g", 1e3), tendon=_setting(facts, "tendon_N"),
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
              _pct(r.get("simulation_vs_equilibrium_rel")), r.get("simulation_q_error_rad")] for r in checks]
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


SIMPLIFICATION_NAMES = {"mu_eta_zero": "no friction (μ = η = 0)", "zero_thickness": "zero link thickness",
                        "zero_thickness_frictionless": "zero link thickness without friction",
                        "locked_prb": "locked PRB joints"}


def _simplification_section(report: Report, facts: Facts) -> None:
    report.heading("6. Error of the article's simplifications on our model")
    data = facts.data["simplifications.json"]
    report.table(["simplification", "samples", "median force error (rel.)", "max force error (rel.)", "compared"],
                 [[SIMPLIFICATION_NAMES[key], value["samples"], _pct(value["median_rel"]), _pct(value["max_rel"]),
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


def _optimization(finger: Finger, out: Path, settings: StudySettings, executor: Executor) -> dict:
    from drake_hand.optimization.design import design_finger
    from drake_hand.optimization.identification import ARTICLE_DATA, Measurement, identify
    from drake_hand.optimization.planning import plan_placement

    quick = settings.quick_placement
    recommended = tuple(RECOMMENDED_SET)
    targets = [recommended] if quick else [recommended, "best"]
    plans, files = [], []
    for target in targets:
        plan = plan_placement(finger, settings.plan_diameter_m, target, settings.tendon_N,
                              seed_grid=(5, 4) if quick else (9, 6), programs_per_target=1 if quick else 3)
        name = "plan_best" if target == "best" else "plan_" + "".join(map(str, target))
        plot_plan(finger, plan, plan_rest_state(finger, plan), out / f"{name}.png")
        write_json_atomic(out / f"{name}.json", plan.as_dict())
        plans.append((name, target, plan))
        files.append(f"{name}.json")
    design = design_finger(finger, sets=[recommended], tendon_N=settings.tendon_N, starts=2 if quick else 4,
                           resolution=21 if quick else 41, final_resolution=61 if quick else 201,
                           max_evaluations=60 if quick else 400, executor=executor, progress=False)
    plot_design(design, design_regions(design, resolution=61 if quick else 201), out / "design.png")
    write_json_atomic(out / "design.json", design.as_dict())
    data = [Measurement(*row) for row in ARTICLE_DATA]
    fit = identify(finger, data)
    plot_fit(fit, data, out / "identify.png", data_label="the article's Sec. 4.1 force [N] (its data, not ours)")
    write_json_atomic(out / "identify.json", {**fit.as_dict(), "data": [dataclasses.asdict(m) for m in data]})
    return {"plans": plans, "design": design, "fit": fit, "files": files + ["design.json", "identify.json"]}


def _optimization_section(report: Report, facts: Facts, results: dict, figures_of: Path) -> None:
    report.heading("7. Planning, design and identification (optimization/)")
    rows = []
    for _, target, plan in results["plans"]:
        best = plan.placement or plan.best_found
        rows.append([
            "best set" if target == "best" else contact_label(target),
            "yes" if plan.achievable else "no",
            "—" if best is None else f"({1e3 * best.center_m[0]:.1f}, {1e3 * best.center_m[1]:.1f}) mm",
            "—" if best is None else contact_label(best.contacts),
            None if best is None else best.margin_N, plan.min_tendon_N, plan.equilibrium_solves,
            f"{plan.wall_time_s:.1f} s"])
    name = results["plans"][0][0] + ".json"
    report.paragraph(
        "**Contact planning** (`drake-hand plan`): the placement of a {diameter} mm cylinder that maximises the "
        "smallest force of the target set, as a SNOPT program over the finger's equilibrium, each answer "
        "verified by closing the finger from open; and the smallest tendon force that keeps the set pressed. "
        "A target no placement reaches is reported as not achievable, with the best found.",
        diameter=facts.quote(op("mul", ref(name, "diameter_m"), const(1e3)), ".0f"))
    report.table(["target", "achievable", "placement", "contacts reached", "margin [N]", "min tendon [N]",
                  "equilibrium solves", "time"], rows)
    parts, sentences = {}, []
    for k, (plan_name, target, plan) in enumerate(results["plans"]):
        def planned(*path, _name=plan_name):
            return ref(f"{_name}.json", *path)

        parts[f"target{k}"] = facts.quote(planned("target"), "label")
        parts[f"reached{k}"] = facts.verdict(planned("achievable"), "==", const(True), "is reached",
                                             "is reached nowhere in the search box")
        sentence = (("the best of the three-contact sets, " if target == "best" else "")
                    + f"{{target{k}}} {{reached{k}}}")
        if plan.best_found is not None:
            parts |= {f"found{k}": facts.quote(planned("best_found", "contacts"), "label"),
                      f"margin{k}": facts.quote(planned("best_found", "margin_N"), ".3f")}
            sentence += f" (best placement found: {{found{k}}}, smallest force {{margin{k}}} N"
            if plan.min_tendon_N is not None:
                parts[f"min{k}"] = facts.quote(planned("min_tendon_N"), ".2f")
                sentence += f", pressed down to T = {{min{k}}} N"
            sentence += ")"
        sentences.append(sentence)
    report.paragraph("Planned: " + "; ".join(sentences) + ".", **parts)
    for plan_name, _, _ in results["plans"]:
        report.figure(figures_of / f"{plan_name}.png", f"Planned placement ({plan_name})")

    design = facts.data["design.json"]

    def at(*path):
        return ref("design.json", *path)

    parts = {"set": facts.quote(at("sets", 0), "label"), "tendon": facts.quote(at("tendon_N"), "g"),
             "before": facts.quote(at("area_before"), ".4g"), "after": facts.quote(at("area_after"), ".4g"),
             "units": facts.quote(at("area_units"), ""), "step": facts.quote(const(0.05), ".0%")}
    starts = []
    for k in range(len(design["starts"])):
        parts |= {f"from{k}": facts.quote(at("starts", k, "from"), ""),
                  f"area{k}": facts.quote(at("starts", k, "area"), ".4g")}
        starts.append(f"{{from{k}}} {{area{k}}}")
    sensitivity = design["sensitivity_area_per_5_percent"]
    ordered = sorted(sensitivity, key=lambda key: -abs(sensitivity[key]))[:3]
    sensitive = []
    for k, key in enumerate(ordered):
        parts |= {f"sn{k}": facts.quote(const(key), ""),
                  f"sv{k}": facts.quote(at("sensitivity_area_per_5_percent", key), "+.3g")}
        sensitive.append(f"{{sn{k}}} ({{sv{k}}})")
    moved = []
    for k, parameter in enumerate(design["parameters"]):
        if sensitivity.get(parameter["name"], 0.0) != 0.0:
            parts |= {f"pn{k}": facts.quote(at("parameters", k, "name"), ""),
                      f"pr{k}": facts.quote(op("div", at("parameters", k, "after"), at("parameters", k, "before")),
                                            ".2f")}
            moved.append(f"{{pn{k}}} ×{{pr{k}}}")
    text = ("**Finger design** (`drake-hand design`): pulley radii and hinge stiffnesses within bounds that "
            "maximise the stable area of {set} in the pip-dip plane at T = {tendon} N: {before} → {after} {units} "
            "(multi-start: " + ", ".join(starts) + ").")
    if sensitive:
        text += " Most sensitive at the optimum (area change per +{step} of the parameter): " + ", ".join(
            sensitive) + "."
    text += (" The parameters the area responds to moved: " + ", ".join(moved) + "." if moved else
             " No parameter changes the area locally.")
    report.paragraph(text + " Only the ratio r/k of a hinge matters (scaling r and k together changes no sign of "
                     "T r − k q), and the free-closing angle T r/k moves with it; the optimum depends on the "
                     "bounds it ran with.", **parts)
    report.figure(figures_of / "design.png", "Stable region before and after, and the sensitivity")

    fit = facts.data["identify.json"]

    def fitted(*path):
        return ref("identify.json", *path)

    parts = {"rms": facts.quote(fitted("rms_N"), ".2g"), "reduction": facts.quote(fitted("reduction"), ""),
             "rows": facts.quote(op("len", fitted("data")), "d")}
    seen, unseen, ratios = [], [], []
    for k, parameter in enumerate(fit["parameters"]):
        # SI in the data, mm for people (as drake_hand.output.human_parameter shows it).
        metres = parameter["name"].endswith(" [m]")
        name = fitted("parameters", k, "name")
        parts[f"n{k}"] = facts.quote(op("removesuffix", name, const(" [m]")) if metres else name, "")
        if parameter["identifiable"]:
            value = fitted("parameters", k, "value")
            parts[f"v{k}"] = facts.quote(op("mul", value, const(1e3)) if metres else value, ".3g")
            seen.append(f"{{n{k}}} = {{v{k}}}" + (" mm" if metres else ""))
        else:
            unseen.append(f"{{n{k}}}")
    identifiable = [k for k, parameter in enumerate(fit["parameters"]) if parameter["identifiable"]]
    parts["seen"] = facts.quote(const(len(identifiable)), "d")
    radii = [k for k, name in enumerate(p["name"] for p in fit["parameters"]) if name.startswith("r")]
    for k in identifiable:
        if k in radii and k < len(fit["pulley_radius_ratios"]):
            parts[f"q{k}"] = facts.quote(fitted("pulley_radius_ratios", k), ".2f")
            ratios.append(f"{{q{k}}}")
    text = ("**Identification** (`drake-hand identify`): the parameters that explain the article's §4.1 forces "
            "under its own ({reduction}) reading, with our link lengths: " + ", ".join(seen))
    if unseen:
        text += " (" + ", ".join(unseen) + " not identifiable: no data on those links)"
    text += "; RMS residual {rms} N, from {rows} forces and {seen} identifiable parameters"
    parts["exact"] = facts.verdict(fitted("exact_fit"), "==", const(True),
                                   "an exact fit, so no uncertainty can be given",
                                   "standard errors in `identify.json`")
    text += " ({exact})"
    if ratios:
        parts["first"] = facts.quote(op("removesuffix", fitted("parameters", 0, "name"), const(" [m]")), "")
        text += "; ratios of the identifiable radii to {first}: " + ", ".join(ratios)
    report.paragraph(text + ". A consistency check of its numbers with our geometry, not a measurement of its "
                     "finger.", **parts)
    report.figure(figures_of / "identify.png", "The article's forces against the fitted model")


def _recordings(finger: Finger, placements, out: Path, settings: StudySettings) -> dict:
    """The tour and the closing on the placement of the maps with a pressed contact on every phalanx and
    the largest smallest force; without one, the placement with the most contacts (then the largest force)."""
    from drake_hand.studies.frames import closing_frames, tour_frames
    from drake_hand.viz.recording import record, write_recording

    frames, legend = tour_frames(finger, settings.tendon_N)
    tour = write_recording(out / "recording_tour.html", record(
        frames, [], title=f"The three-contact sets at their most robust stable configuration, "
        f"T = {settings.tendon_N:g} N", legend=legend, model=finger.model, pins=True))
    candidates = [(d, p) for d, points in placements.items() for p in points]
    every = [(d, p) for d, p in candidates if p.every_phalanx]
    touching = [(d, p) for d, p in candidates if p.contacts]
    if every:
        basis, (diameter, point) = "every_phalanx", max(every, key=lambda dp: min(dp[1].forces_N))
        description = "the placement of the maps with a pressed contact on every phalanx and the largest smallest force"
    elif touching:
        basis, (diameter, point) = "most_contacts", max(touching, key=lambda dp: (len(dp[1].contacts),
                                                                                  min(dp[1].forces_N)))
        description = ("no placement of the maps presses every phalanx: the one with the most contacts and the "
                       "largest smallest force")
    else:
        basis, (diameter, point) = "none", candidates[0]
        description = "no placement of the maps touches the finger: the first grid position"
    cylinder = Cylinder(diameter, point.center_m)
    frames = closing_frames(finger, [cylinder], settings.tendon_N)
    closing = write_recording(out / "recording_closing.html", record(
        frames, [cylinder], title=f"Closing on a D = {1e3 * cylinder.diameter_m:.0f} mm cylinder at "
        f"({1e3 * cylinder.center_m[0]:.1f}, {1e3 * cylinder.center_m[1]:.1f}) mm, T ramped to "
        f"{settings.tendon_N:g} N", legend=[description, "equilibrium at each tendon step (quasi-static closing)"],
        model=finger.model))
    return {"tour": Path(tour).name, "tour_sets": len(legend), "closing": Path(closing).name,
            "closing_basis": basis, "closing_description": description, "cylinder_diameter_m": diameter,
            "cylinder_center_m": list(cylinder.center_m), "map_contacts": list(point.contacts),
            "closing_contacts": [a.label for a in frames[-1].arrows]}


def _recordings_section(report: Report, facts: Facts) -> None:
    report.heading("8. Recordings (open in a browser)")

    def at(*path):
        return ref("recordings.json", *path)

    closing = facts.data["recordings.json"]["closing_contacts"]
    report.bullets([
        ("[{tour}]({tour}): the {sets} three-contact sets, each at the configuration where its 'elastic' margin "
         "is largest, with the contact forces as arrows", {"tour": facts.quote(at("tour"), ""),
                                                            "sets": facts.quote(at("tour_sets"), "d")}),
        ("[{closing}]({closing}): the finger closing as the tendon ramps, force arrows growing, on a {diameter} mm "
         "cylinder: {description} (final contacts: {contacts})",
         {"closing": facts.quote(at("closing"), ""),
          "diameter": facts.quote(op("mul", at("cylinder_diameter_m"), const(1e3)), ".0f"),
          "description": facts.quote(at("closing_description"), ""),
          "contacts": facts.quote(op("join", at("closing_contacts"), const(", ")), "") if closing else "none"}),
    ])


# -- 10. friction study ---------------------------------------------------------------------------------


def _friction_part(finger: Finger, out: Path, settings: StudySettings, report: Report, facts: Facts,
                   timings: dict, progress: bool, executor: Executor) -> None:
    """Runs the friction study (quick grids with ``quick_placement``), draws it and writes its section."""
    from drake_hand.studies.friction import FRICTION_FILE, FrictionSettings, friction_study
    from drake_hand.viz.plots import plot_friction

    started = time.perf_counter()
    friction = FrictionSettings.quick() if settings.quick_placement else FrictionSettings()
    data = friction_study(finger, out, friction, executor=executor, progress=progress)
    figure = plot_friction(data, out / "friction.png")
    facts.load(FRICTION_FILE)
    timings["friction_s"] = time.perf_counter() - started
    _friction_section(report, facts, FRICTION_FILE, figure)


def _friction_section(report: Report, facts: Facts, name: str, figure: Path) -> None:
    report.heading("10. Coulomb friction against the article's fixed ratio")

    def at(*path):
        return ref(name, *path)

    data = facts.data[name]
    diameters = data["settings"]["diameters_m"]
    parts = {f"d{k}": facts.quote(op("mul", at("settings", "diameters_m", k), const(1e3)), "g")
             for k in range(len(diameters))}
    parts |= {"nx": facts.quote(at("settings", "x_points"), "d"),
              "nh": facts.quote(at("settings", "height_points"), "d"),
              "tendon": facts.quote(at("settings", "tendon_N"), "g"),
              "mus": facts.quote(op("join", at("settings", "mus"), const(", ")), ""),
              "eta": facts.quote(op("mul", at("settings", "eta_m"), const(1e3)), "g"),
              "eta_source": facts.quote(at("settings", "eta_source"), ""),
              "steps": facts.quote(at("settings", "steps"), "d"), "zero": facts.quote(at("settings", "mus", 0), "g")}
    report.paragraph(
        "Cylinders of D = " + ", ".join(f"{{d{k}}}" for k in range(len(diameters))) + " mm on a grid of {nx} × {nh} "
        "placements over the ranges of the maps; at each, the finger closes from open to T = {tendon} N with Coulomb "
        "friction, |f_t| ≤ μ f, the quasi-static closing ({steps} ramp steps, one convex program per step, the "
        "reference here), and with the article's fixed ratio f_t = μ f along the link (the equilibrium solver), at "
        "μ = {mus}; rolling resistance η = {eta} mm ({eta_source}). At μ = {zero} the fixed ratio is the "
        "frictionless equilibrium. Force differences are max_j |f_j − f_j,ref| / max_j f_j,ref over the links "
        "either touches. The simulation is not the reference here: SAP's regularised friction creeps.", **parts)
    report.figure(figure, "Contact set of the Coulomb closing per placement and μ; x: the fixed ratio reaches "
                          "another set")
    rows = data["summary"]["by_mu"]
    report.table(["μ", "positions", "Coulomb failed", "set changed vs μ = 0", "force change vs μ = 0 (median / max)",
                  "contacts at the cone's edge", "fixed ratio failed", "fixed ratio: another set",
                  "fixed ratio force error (median / max)"],
                 [[r["mu"], r["positions"], r["coulomb_failed"],
                   f"{r['coulomb_vs_mu0']['set_differs']} of {r['coulomb_vs_mu0']['compared']}",
                   _pair(r["coulomb_vs_mu0"]), f"{r['at_cone_edge']} of {r['sticking'] + r['sliding']}",
                   r["fixed_failed"], f"{r['fixed_vs_coulomb']['set_differs']} of {r['fixed_vs_coulomb']['compared']}",
                   _pair(r["fixed_vs_coulomb"])] for r in rows])

    def row(k, *path):
        return at("summary", "by_mu", k, *path)

    sentences, parts = [], {}
    zero = rows[0]["fixed_vs_coulomb"]
    if zero["compared"]:
        parts |= {"mu0": facts.quote(row(0, "mu"), "g"),
                  "same0": facts.quote(op("sub", row(0, "fixed_vs_coulomb", "compared"),
                                          row(0, "fixed_vs_coulomb", "set_differs")), "d"),
                  "n0": facts.quote(row(0, "fixed_vs_coulomb", "compared"), "d")}
        text = ("At μ = {mu0} the Coulomb closing and the frictionless equilibrium, two solvers, reach the same "
                "contact set at {same0} of the {n0} placements where both come to rest")
        if zero["max_force_rel"] is not None:
            parts["err0"] = facts.quote(row(0, "fixed_vs_coulomb", "max_force_rel"), "pct")
            text += ", their forces within {err0} of the largest"
        sentences.append(text + ".")
    for k, r in enumerate(rows[1:], start=1):
        change, fixed = r["coulomb_vs_mu0"], r["fixed_vs_coulomb"]
        parts[f"mu{k}"] = facts.quote(row(k, "mu"), "g")
        text = f"At μ = {{mu{k}}}"
        if change["compared"]:
            parts |= {f"changed{k}": facts.quote(row(k, "coulomb_vs_mu0", "set_differs"), "d"),
                      f"cn{k}": facts.quote(row(k, "coulomb_vs_mu0", "compared"), "d")}
            text += f" Coulomb friction changes the contact set at {{changed{k}}} of {{cn{k}}} placements"
            if change["median_force_rel"] is not None:
                parts |= {f"cmed{k}": facts.quote(row(k, "coulomb_vs_mu0", "median_force_rel"), "pct"),
                          f"cmax{k}": facts.quote(row(k, "coulomb_vs_mu0", "max_force_rel"), "pct")}
                text += (f" and the forces by {{cmed{k}}} (median; at most {{cmax{k}}}) of the largest frictionless "
                         "force")
            parts |= {f"edge{k}": facts.quote(row(k, "at_cone_edge"), "d"),
                      f"loaded{k}": facts.quote(op("add", row(k, "sticking"), row(k, "sliding")), "d"),
                      f"cone{k}": facts.verdict(row(k, "max_cone_ratio"), "<=", const(1.0 + CONE_SLACK),
                                                "inside", "outside")}
            text += (f"; at rest {{edge{k}}} of its {{loaded{k}}} contacts are at the edge of their cone, every "
                     f"friction force {{cone{k}}} its cone")
        if fixed["compared"]:
            parts |= {f"differs{k}": facts.quote(row(k, "fixed_vs_coulomb", "set_differs"), "d"),
                      f"fn{k}": facts.quote(row(k, "fixed_vs_coulomb", "compared"), "d"),
                      f"rate{k}": facts.quote(row(k, "fixed_vs_coulomb", "set_differs_rate"), ".0%")}
            text += (". The article's fixed ratio at the same μ reaches another contact set than Coulomb friction "
                     f"at {{differs{k}}} of {{fn{k}}} placements ({{rate{k}}})")
            if fixed["median_force_rel"] is not None:
                parts |= {f"fmed{k}": facts.quote(row(k, "fixed_vs_coulomb", "median_force_rel"), "pct"),
                          f"fmax{k}": facts.quote(row(k, "fixed_vs_coulomb", "max_force_rel"), "pct")}
                text += (f", and its forces err by {{fmed{k}}} (median), up to {{fmax{k}}}, of the largest Coulomb "
                         "force")
        failed = r["coulomb_failed"] + r["fixed_failed"]
        if failed:
            parts |= {f"cf{k}": facts.quote(row(k, "coulomb_failed"), "d"),
                      f"ff{k}": facts.quote(row(k, "fixed_failed"), "d")}
            text += f" (left out: {{cf{k}}} Coulomb and {{ff{k}}} fixed-ratio closings that failed)"
        sentences.append(text + ".")
    errors = [k for k, r in enumerate(rows) if k > 0 and r["fixed_vs_coulomb"]["median_force_rel"] is not None]
    if len(errors) >= 2:
        low, high = errors[0], errors[-1]
        parts |= {"low": facts.quote(row(low, "mu"), "g"), "high": facts.quote(row(high, "mu"), "g"),
                  "grows": facts.verdict(row(high, "fixed_vs_coulomb", "median_force_rel"), ">",
                                         row(low, "fixed_vs_coulomb", "median_force_rel"), "grows", "does not grow")}
        sentences.append("The fixed ratio's median force error {grows} from μ = {low} to μ = {high}.")
    if sentences:
        report.paragraph(" ".join(sentences), **parts)


# A friction force counts as inside its cone up to this fraction above mu f_n (the solver's tolerance).
CONE_SLACK = 1e-6


def _pair(comparison: dict) -> str:
    values = (comparison["median_force_rel"], comparison["max_force_rel"])
    return "—" if values[0] is None else f"{percent(values[0])} / {percent(values[1])}"


def _pct(fraction) -> str:
    """A relative error for a table: a percentage, or — where there is none."""
    return "—" if fraction is None else percent(fraction)


def _files_section(report: Report, timings: dict) -> None:
    report.heading("Files and timings")
    report.table(["part", "time [s]"], [[key.removesuffix("_s"), value] for key, value in timings.items()])
    report.table(["file", "contents"], [
        ["`settings.json`", "the settings, the method's constants, the finger's parameters and the article's numbers"],
        ["`claims.json`", "every sentence of this report, what it quotes from which file, and the comparisons that "
                          "chose its words"],
        ["`regions.json`, `regions.csv`", "every region (set, tension, reduction, plane, stable fraction and area)"],
        ["`regions_stable.json`", "the stable grid points of every pip-dip region (rows of 0/1)"],
        ["`reduction_check.json`", "every sample, its true verdict and both predictions"],
        ["`placement_D*.json`, `.csv`", "the placement maps"],
        ["`sweep.csv`, `sweep.json`, `sweep_table.md`", "the tendon sweep"],
        ["`crosscheck.json`, `.csv`, `crosscheck_placements.json`", "the cross-checks"],
        ["`simplifications.json`", "the error of the article's simplifications"],
        ["`plan_*.json`, `design.json`, `identify.json`", "planning, design, identification"],
        ["`recordings.json`, `recording_tour.html`, `recording_closing.html`", "standalone Meshcat animations"],
        ["`friction.json`, `friction.png`", "the friction study: every placement under every friction model, "
                                             "and its summary"],
        ["`hand.json`, `hand_grasp_*.png`, `hand_plan.png`, `hand_grasp.html`", "the whole hand: its grasps "
                                                                             "(quasi-static and SAP), quality, push "
                                                                             "test, plan and random placements, and "
                                                                             "the recording"],
        ["`summary.json`", "paths, timings, the reduction check and every ranking"],
        ["`timings.json`", "the wall time of every part, their total and the machine's cores"],
    ])
