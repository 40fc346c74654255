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

Each part is one module of `drake_hand.report` that runs its computation, draws its figures and
writes its section: `regions`, `reduction`, `placement`, `sweep`, `crosscheck`, `simplifications`,
`optimization`, `recordings`, `experiments`, `friction`, `hand`, `fem` (`common` holds the settings,
the `StudyRun` handed to every part and the quoting helpers they share).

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
import math
import os
import time
from pathlib import Path

from drake_hand.article import (
    RECOMMENDED_SET,
    SEC41_FORCES_N,
    SEC41_PAIRS,
    SEC42_RANKING,
)
from drake_hand.errors import InputError
from drake_hand.output import write_json_atomic, write_text_atomic
from drake_hand.physics.model.finger import ARTICLE_MODEL, DEFAULT_MODEL, Finger, load_finger
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.common import (
    REDUCTION_NAMES,
    SETTINGS,
    TIMINGS_FILE,
    StudyRun,
    StudySettings,
    quote_setting,
    section_title,
)
from drake_hand.report.crosscheck import crosscheck_part
from drake_hand.report.document import Report
from drake_hand.report.friction import friction_part
from drake_hand.report.optimization import optimization_part
from drake_hand.report.placement import placement_part
from drake_hand.report.recordings import recordings_part
from drake_hand.report.reduction import reduction_part
from drake_hand.report.regions import regions_part
from drake_hand.report.simplifications import simplifications_part
from drake_hand.report.sweep import sweep_part
from drake_hand.studies.executor import Executor, open_executor
from drake_hand.studies.placement import placement_stem
from drake_hand.studies.progress import PartTimes
from drake_hand.studies.reduction_check import NEAR_rad, PIN_DIAMETER_m
from drake_hand.studies.regions import PLANE_NAMES, ranking
from drake_hand.studies.simplifications import MU, ETA_m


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
    run = StudyRun(finger, out, settings, report, facts, timings, executor, progress)

    regions = regions_part(run)  # 1. drake_hand/report/regions.py
    verdict_summary = reduction_part(run, regions)  # 2. reduction.py
    placements = placement_part(run)  # 3. placement.py
    sweep_part(run)  # 4. sweep.py
    crosscheck_part(run, placements)  # 5. crosscheck.py
    simplifications_part(run, regions, verdict_summary)  # 6. simplifications.py
    optimization_part(run)  # 7. optimization.py
    recordings_part(run, placements)  # 8. recordings.py

    # 9. The article's experiments (§5) and its claims table: drake_hand/report/experiments.py, files experiments_*.
    from drake_hand.report.experiments import experiments_section, run_experiments, study_settings

    started = time.perf_counter()
    # The claims read the regions on the study's own grid (section 1's areas), and that grid's every other node.
    grid = settings.resolution
    experiments = run_experiments(finger, out, study_settings(settings.quick_placement, settings.workers, grid),
                                  progress=progress, prefix="experiments_", standalone_report=False,
                                  executor=executor)
    timings["experiments_s"] = time.perf_counter() - started
    experiments_section(report, experiments, title="9. The article's experiments (§5) and its claims", facts=facts)
    if finger.model == DEFAULT_MODEL:
        # The same experiments on the finger calibrated to the article, so that each claim has a
        # verdict for both fingers (files experiments_article_*).
        started = time.perf_counter()
        article = run_experiments(load_finger(ARTICLE_MODEL), out,
                                  study_settings(settings.quick_placement, settings.workers, grid), progress=progress,
                                  prefix="experiments_article_", standalone_report=False, executor=executor)
        timings["experiments_article_s"] = time.perf_counter() - started
        experiments_section(report, article, facts=facts,
                            title="9b. The same experiments on the finger calibrated to the article")

    # 10. Friction: Coulomb closing against the article's fixed ratio (drake_hand.studies.friction).
    friction_part(run)

    # 11. The whole hand (drake_hand/report/hand.py, files hand*): the grasp, its quality, planning.
    from drake_hand.report.hand import hand_part

    hand_part(out, settings.quick_placement, report, facts, timings, executor=executor, progress=progress,
              finger_model=finger.model or DEFAULT_MODEL)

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
            "({reached} placements).", section_title(report, "3"),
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
            "{contact}: the {better} one is the better reading.", section_title(report, "2"),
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
                parts[f"{name}section_title"] = facts.quote(ref(claims_file, index, "section"), "s")
                text += f"; {name}, e.g. (§{{{name}section_title}}): {{{name}_claim}}"
        report.finding(text + ".", section_title(report, "9"), **parts)
    simplifications = data.get("simplifications.json", {})
    named = [key for key in ("mu_eta_zero", "zero_thickness", "locked_prb")
             if simplifications.get(key, {}).get("median_rel") is not None]
    if named:
        words = {"mu_eta_zero": "dropping friction and rolling resistance {mu_eta_zero}",
                 "zero_thickness": "links of zero thickness {zero_thickness}",
                 "locked_prb": "locked rigid-link joints {locked_prb}"}
        report.finding(
            "The article's simplifications change the contact forces by a median of: " + ", ".join(
                words[key] for key in named) + " (relative to the largest force).", section_title(report, "6"),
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
                "fixed ratio f_t = μ f misses the Coulomb forces by a median of {fixed}.", section_title(report, "10"),
                mu=facts.quote(ref(friction, *row, "mu"), "g"),
                differs=facts.quote(ref(friction, *row, "coulomb_vs_mu0", "set_differs"), "d"),
                compared=facts.quote(ref(friction, *row, "coulomb_vs_mu0", "compared"), "d"),
                median=facts.quote(ref(friction, *row, "coulomb_vs_mu0", "median_force_rel"), "pct"),
                fixed=facts.quote(op("nz", ref(friction, *row, "fixed_vs_coulomb", "median_force_rel")), "pct"))
    if "hand.json" in data:
        hand = "hand.json"
        report.finding(
            "The whole hand, released with a free {d} mm cylinder: {touching} digits touch it, {stable} in a stable "
            "contact state; the quasi-static grasp {held} it (it moved {moved} mm and turned {turned}°; held means "
            "≤ {bound_mm} mm and ≤ {bound_deg}°), the grasp {closure} force closure (ε = {eps}), and the SAP "
            "simulation {held_sim} it (moved {sim_moved} mm, turned {sim_turned}°).", section_title(report, "11"),
            d=facts.quote(op("mul", ref(hand, "settings", "diameter_m"), const(1e3)), "g"),
            touching=facts.quote(ref(hand, "free", "touching"), "d"),
            stable=facts.quote(ref(hand, "free", "stable_count"), "d"),
            held=facts.verdict(ref(hand, "free", "held"), "==", const(True), "holds", "does not hold"),
            moved=facts.quote(op("mul", ref(hand, "free", "object_displacement_m"), const(1e3)), ".1f"),
            turned=facts.quote(op("mul", ref(hand, "free", "object_rotation_rad"), const(180 / math.pi)), ".1f"),
            bound_mm=facts.quote(op("mul", ref(hand, "free_simulation", "held_displacement_m"), const(1e3)), "g"),
            bound_deg=facts.quote(op("mul", ref(hand, "free_simulation", "held_rotation_rad"), const(180 / math.pi)),
                                  ".3g"),
            closure=facts.verdict(ref(hand, "free", "force_closure"), "==", const(True), "is in", "is not in"),
            eps=facts.quote(ref(hand, "free", "epsilon"), ".3g"),
            held_sim=facts.verdict(ref(hand, "free_simulation", "held"), "==", const(True), "holds", "does not hold"),
            sim_moved=facts.quote(op("mul", ref(hand, "free_simulation", "object_displacement_norm_m"), const(1e3)),
                                  ".1f"),
            sim_turned=facts.quote(op("mul", ref(hand, "free_simulation", "object_rotation_rad"),
                                      const(180 / math.pi)), ".1f"))
    report.finding("This run took {minutes} min on {cores} cores; the table of timings gives each part.",
                   section_title(report, "Files and timings"),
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
         "{grid}.", {"n": quote_setting(facts, "resolution", "d"),
                     "samples": quote_setting(facts, "samples_per_region", "d"),
                     "grid": "coarse (quick run)" if quick else "full"}),
    ])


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
        ["`hand.json`, `hand_grasp_*.png`, `hand_envelope_*.png`, `hand_placement_error.png`, `hand_grasp.html`, "
         "`hand_envelope_*.html`", "the whole hand: its grasps (quasi-static and SAP), quality, push test, the "
                                   "envelope plans per object, placement error against random placements, and the "
                                   "recordings"],
        ["`summary.json`", "paths, timings, the reduction check and every ranking"],
        ["`timings.json`", "the wall time of every part, their total and the machine's cores"],
    ])
