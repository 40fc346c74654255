"""The article's experiments (Sec. 5) on one finger model, as a report folder with its claims table.

`run_experiments` computes, in order (one line per finished part when not on a terminal):

1. Fig. 5, the stiff sensor pin under links 1 and 5, 2 and 3, 4 and 6, and 7
   (`drake_hand.studies.experiments.sensor_pin_curves`);
2. the Sec. 4.2 stable regions the claims need, at two grid resolutions
   (`drake_hand.studies.experiments.claim_regions`);
3. Fig. 7, the article's set-up for the sensor layouts {1, 6, 7} and {2, 6, 7} and, for
   {2, 6, 7}, a placement planned with the closing's friction, and the closings on them
   (`grasp_histories`, with `plan_placement` of drake_hand.optimization as the planner: the
   report layer may import the optimization package, the studies below it may not);
4. Fig. 8, random against planned placements (`random_vs_planned`);
5. the claims (`drake_hand.studies.article_claims.evaluate_claims`), one verdict per sentence of
   the article with its variants, computed from the data files just written, read back;

and writes into one folder: ``claims.json`` (and ``claims.csv``), ``fig5_pins.json/.csv/.png``,
``regions.json``, ``fig7_grasps.json`` with ``fig7_quasistatic.png``, ``fig7_motor.png`` and
``fig7_simulation.png``, ``fig8_random.json/.csv/.png``, and ``experiments.md`` /
``experiments.html``. `experiments_section` adds the same section to another report.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import time
from pathlib import Path

from drake_hand.article import (
    RECOMMENDED_SET,
    SEC41_MODEL_FORCES_N,
    SEC41_ONSET_N,
    SEC52_SENSOR_RANGE_N,
    SEC52_DIAMETER_m,
)
from drake_hand.output import contact_label, write_csv_atomic, write_json_atomic, write_text_atomic
from drake_hand.physics.model.finger import Finger
from drake_hand.report.claims import Facts, Text, const, op, ref
from drake_hand.report.document import Badge, Folded, Report
from drake_hand.studies.article_claims import SENTENCE_RULE, VERDICTS
from drake_hand.studies.executor import Executor, open_executor
from drake_hand.studies.experiments import (
    FIG7_SETS,
    GRASP_TENDON_N,
    PRESSED_N,
    RUBBER_PAD_MU,
    SENSOR_MU,
    FIG7_DIAMETERS_m,
    GraspHistories,
    PIN_DIAMETER_m,
    PlannedPlacement,
    Planner,
    check_diameters,
    claim_regions,
    evaluate_claims,
    finger_facts,
    grasp_histories,
    planned_for_fig8,
    random_vs_planned,
    sensor_pin_curves,
)
from drake_hand.studies.progress import PartTimes
from drake_hand.viz.plots import plot_grasp_histories, plot_random_vs_planned, plot_sensor_pins


@dataclasses.dataclass(frozen=True)
class ExperimentSettings:
    """Sizes of the experiments.

    Args:
        diameters_m: cylinder diameters of Fig. 7 and 8.
        sets: the target contact sets of Fig. 7.
        random_count: random placements per diameter (Fig. 8).
        seed: the random placements' seed.
        mu: friction of the rubber pads (Fig. 7, 8).
        steps: ramp steps of every quasi-static closing.
        regions_resolution: grid points per axis of the Sec. 4.2 planes (the claims' convergence check
            adds the grid of every other node).
        plan_seed_grid, plan_programs: the planner's start grid and programs per target.
        workers: processes for Fig. 8 (default: every core).
        scheduler: a Dask scheduler address, or ``local:N``, to run Fig. 8 on instead
            (`drake_hand.studies.executor`).
        sim_time_step_s: the simulation's time step (None: its default, 0.1 ms with friction).
        sim_hold_s: simulated time after the tendon ramp (0.5 s).
    """

    diameters_m: tuple[float, ...] = FIG7_DIAMETERS_m
    sets: tuple[tuple[int, ...], ...] = FIG7_SETS
    random_count: int = 20
    seed: int = 0
    mu: float = RUBBER_PAD_MU
    steps: int = 40
    regions_resolution: int = 201
    plan_seed_grid: tuple[int, int] = (9, 6)
    plan_programs: int = 2
    workers: int | None = None
    scheduler: str | None = None
    sim_time_step_s: float | None = None
    sim_hold_s: float = 1.0

    @classmethod
    def quick(cls, **overrides) -> ExperimentSettings:
        """Small sizes for CI: two diameters, coarse grids and plans, 6 random placements, a 0.25 ms
        simulation step (link 1's impact, the force held 1 ms after its first touch, is 1.50, 1.55, 1.54
        and 1.44 N at 0.5, 0.25, 0.1 and 0.05 ms on the article finger's 60 mm set-up, 5.0 N at 1 ms)."""
        values = {"diameters_m": (0.06, 0.084), "random_count": 6, "steps": 25, "regions_resolution": 81,
                  "plan_seed_grid": (3, 2), "plan_programs": 1,
                  "sim_time_step_s": 2.5e-4, "sim_hold_s": 0.5}
        return cls(**{**values, **overrides})


def study_settings(quick: bool, workers: int | None = None,
                   regions_resolution: int | None = None) -> ExperimentSettings:
    """The experiments' sizes inside `drake-hand study`: the full set, or (quick) the article's
    84 mm cylinder alone with 4 random placements, so that the quick study stays short; the region grid
    is the study's own (``regions_resolution``) when given, so that the claims read the areas the
    study's other sections quote."""
    grid = {} if regions_resolution is None else {"regions_resolution": int(regions_resolution)}
    if quick:
        return ExperimentSettings.quick(diameters_m=(SEC52_DIAMETER_m,), random_count=4, workers=workers, **grid)
    return ExperimentSettings(workers=workers, **grid)


def article_planner(seed_grid: tuple[int, int] = (9, 6), programs: int = 2, mu: float = RUBBER_PAD_MU) -> Planner:
    """`plan_placement` (drake_hand.optimization.planning) as the experiments' planner, its closings with
    Coulomb friction ``mu`` (the closings it plans for have it too); its own progress lines off (the
    experiments report one line per planned grasp)."""
    from drake_hand.optimization.planning import plan_placement

    def planner(finger: Finger, diameter_m: float, target: tuple, tendon_N: float) -> PlannedPlacement:
        result = plan_placement(finger, diameter_m, target, tendon_N, seed_grid=seed_grid,
                                programs_per_target=programs, find_min_tendon=False, progress=False,
                                friction="cone" if mu > 0 else "fixed", mu=mu)
        shown = result.placement if result.achievable else result.best_found
        return PlannedPlacement(
            diameter_m=float(diameter_m), target=tuple(target), achievable=bool(result.achievable),
            center_m=None if shown is None else tuple(float(v) for v in shown.center_m),
            contacts=() if shown is None else tuple(shown.contacts),
            forces_N=() if shown is None else tuple(float(f) for f in shown.forces_N),
            message=result.message)
    return planner


def run_experiments(finger: Finger, out_dir: str | os.PathLike, settings: ExperimentSettings | None = None, *,
                    planner: Planner | None = None, progress: bool = True, prefix: str = "",
                    standalone_report: bool = True, executor: Executor | None = None) -> dict:
    """Runs the experiments, writes the folder (see module docstring) and returns its summary.

    ``prefix`` starts every file name (``experiments_`` inside the study's folder, whose own
    ``claims.json`` is another file); ``standalone_report=False`` skips ``experiments.md/.html``.
    """
    settings = settings or ExperimentSettings()
    check_diameters(finger, settings.diameters_m)  # refused before any long work
    planner = planner or article_planner(settings.plan_seed_grid, settings.plan_programs, settings.mu)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # The run's own name in its lines: a second run (the study's calibrated finger, prefix
    # experiments_article_) does not print the same lines as the first.
    variant = prefix.strip("_").removeprefix("experiments").strip("_").replace("_", " ")
    timings = PartTimes(f"experiments ({variant} finger)" if variant else "experiments", enabled=progress)
    files: dict[str, Path] = {}
    files["settings_json"] = write_json_atomic(out / f"{prefix}settings.json", {
        "model": finger.model or "synthetic", "settings": _settings_dict(settings), "pin_diameter_m": PIN_DIAMETER_m,
        "sensor_mu": SENSOR_MU, "tendon_onset_N": SEC41_ONSET_N, "tendon_N": GRASP_TENDON_N, "pressed_N": PRESSED_N,
        "finger": finger_facts(finger), "rule": SENTENCE_RULE, "sensor_range_N": list(SEC52_SENSOR_RANGE_N),
        "planned_sets": [list(RECOMMENDED_SET)]})

    started = time.perf_counter()
    pins = sensor_pin_curves(finger, steps=max(settings.steps, 30), progress=False)
    files["fig5_json"] = write_json_atomic(out / f"{prefix}fig5_pins.json", pins.as_dict())
    files["fig5_csv"] = write_csv_atomic(out / f"{prefix}fig5_pins.csv", [
        {"link": curve.link, "tendon_N": t, "force_N": f, "other_links_N": o, "closed_form_contact_N": c,
         "closed_form_elastic_N": e, "sliding": slid}
        for curve in pins.curves
        for t, f, o, c, e, slid in zip(curve.tendon_N, curve.force_N, curve.other_links_N, curve.closed_form_contact_N,
                                       curve.closed_form_elastic_N, curve.sliding)])
    files["fig5_png"] = plot_sensor_pins(dataclasses.replace(pins, curves=tuple(c.for_plot() for c in pins.curves)),
                                         out / f"{prefix}fig5_pins.png")
    timings["fig5_s"] = time.perf_counter() - started

    started = time.perf_counter()
    regions = claim_regions(finger, settings.regions_resolution)
    files["regions_json"] = write_json_atomic(out / f"{prefix}regions.json", regions)
    timings["regions_s"] = time.perf_counter() - started

    started = time.perf_counter()
    grasps = grasp_histories(finger, planner, diameters_m=settings.diameters_m, sets=settings.sets, mu=settings.mu,
                             steps=settings.steps, time_step_s=settings.sim_time_step_s,
                             hold_s=settings.sim_hold_s, progress=progress)
    files["fig7_json"] = write_json_atomic(out / f"{prefix}fig7_grasps.json", grasps.as_dict())
    # The figures show the article's set-up (one panel per diameter and layout).
    shown = GraspHistories(tuple(run for run in grasps.runs if run.placement == "geometric"), grasps.mu,
                           grasps.tendon_N)
    for source, stem in (("quasistatic-tension", "fig7_quasistatic"), ("quasistatic-motor", "fig7_motor"),
                         ("simulation", "fig7_simulation")):
        files[f"{stem}_png"] = plot_grasp_histories(shown, out / f"{prefix}{stem}.png", source)
    timings["fig7_s"] = time.perf_counter() - started

    started = time.perf_counter()
    # Fig. 8 on the caller's executor (the study's), else on the settings' engine.
    with contextlib.nullcontext(executor) if executor else open_executor(workers=settings.workers,
                                                                          scheduler=settings.scheduler) as engine:
        comparison = random_vs_planned(finger, planned_for_fig8(grasps.runs), count=settings.random_count,
                                       seed=settings.seed, mu=settings.mu, steps=settings.steps,
                                       executor=engine, progress=progress)
    files["fig8_json"] = write_json_atomic(out / f"{prefix}fig8_random.json",
                                           [entry.as_dict() for entry in comparison])
    files["fig8_csv"] = write_csv_atomic(out / f"{prefix}fig8_random.csv", [
        {"diameter_m": entry.diameter_m, "seed": entry.seed, "kind": kind, "center_x_m": o.center_m[0],
         "center_y_m": o.center_m[1], "contacts": contact_label(o.contacts), "count": len(o.contacts),
         "margin_N": o.margin_N, "error": o.error}
        for entry in comparison
        for kind, o in ([("planned", entry.planned_outcome)] if entry.planned_outcome else [])
        + [("random", o) for o in entry.random]])
    files["fig8_png"] = plot_random_vs_planned(comparison, out / f"{prefix}fig8_random.png")
    timings["fig8_s"] = time.perf_counter() - started

    # The verdicts come from the files as written, read back: what the table says is what the data say.
    data = {"fig5": _read(files["fig5_json"]), "regions": _read(files["regions_json"]),
            "fig7": _read(files["fig7_json"]), "fig8": _read(files["fig8_json"]),
            "finger": _read(files["settings_json"])["finger"]}
    claims = [claim.as_dict() for claim in evaluate_claims(data, finger.model or "synthetic")]
    files["claims_json"] = write_json_atomic(out / f"{prefix}claims.json", claims)
    files["claims_csv"] = write_csv_atomic(out / f"{prefix}claims.csv", claims)
    results = {"model": finger.model, "settings": _settings_dict(settings), "claims": claims,
               "plans": [run.planned.as_dict() for run in grasps.runs], "pins": pins, "grasps": grasps,
               "comparison": comparison, "files": {key: str(path) for key, path in files.items()},
               "timings_s": dict(timings), "folder": str(out),
               "names": {"settings": f"{prefix}settings.json", "claims": f"{prefix}claims.json"}}
    if standalone_report:
        report = Report(f"The article's experiments in simulation: {finger.model}")
        experiments_section(report, results, level=2)
        files["markdown"] = write_text_atomic(out / f"{prefix}experiments.md", report.markdown())
        files["html"] = write_text_atomic(out / f"{prefix}experiments.html", report.html())
        results["files"] = {key: str(path) for key, path in files.items()}
    return results


def _read(path: Path):
    return json.loads(Path(path).read_text())


def _settings_dict(settings: ExperimentSettings) -> dict:
    return {key: (list(value) if isinstance(value, tuple) else value)
            for key, value in dataclasses.asdict(settings).items()}


def summary(results: dict) -> dict:
    """The JSON-able part of `run_experiments`' answer (what ``--json`` prints)."""
    counts = {verdict: sum(c["verdict"] == verdict for c in results["claims"]) for verdict in VERDICTS}
    return {"model": results["model"], "settings": results["settings"], "verdicts": counts,
            "claims": results["claims"], "plans": results["plans"], "files": results["files"],
            "timings_s": results["timings_s"]}


def experiments_section(report: Report, results: dict, *, level: int = 2, title: str | None = None,
                        facts: Facts | None = None) -> None:
    """The experiments as report blocks: setup, the claims table, Fig. 5, 7, 8 and what they show.

    The prose quotes its numbers from the folder's files (``settings.json`` and ``claims.json``,
    with the run's prefix) through ``facts`` (`drake_hand.report.claims.Facts`; one over the
    run's folder by default), so each sentence records where its numbers come from.
    """
    settings = results["settings"]
    report.heading(title or "The article's experiments (§5) and its claims", level)
    _method_paragraph(report, results, facts)
    for kind, heading in (("model", "Claims of the article's analysis (§4): the model"),
                          ("experiment", "Claims of the article's experiments (§5)")):
        chosen = [claim for claim in results["claims"] if claim.get("kind") == kind]
        if chosen:
            report.heading(heading, level + 1)
            report.table(["§", "claim (our words)", "verdict", "variants", "evidence (click for all of it)", "id"],
                         claims_rows(chosen))
    files = {key: Path(value) for key, value in results["files"].items()}
    report.heading("Fig. 5: a stiff sensor under one link", level + 1)
    pins = results["pins"]
    report.table(["link", "pin force at 5 N, every joint free [N]", "article's model [N]",
                  "closed form, proximal joints locked [N]", "pin slid", "MCP balance (T r1 - k1 q1)/lever [N]"],
                 [[c.link, f"failed: {c.error}" if c.error else float(c.force_N[-1]), SEC41_MODEL_FORCES_N.get(c.link),
                   float(c.closed_form_contact_N[-1]), "—" if c.error else ("yes" if bool(c.sliding.any()) else "no"),
                   c.mcp_balance_N] for c in pins.curves])
    if "fig5_png" in files:
        report.figure(files["fig5_png"], "Pin force against tendon force, per pair of links, with the article's "
                      "single-contact model (closed form at the locked onset configuration) and its Sec. 4.1 values.")
    report.heading("Fig. 7: contact forces during the grasp", level + 1)
    rows = []
    for run in results["grasps"].runs:
        finals = {h.source: h for h in run.histories}

        def pressed(source, finals=finals, sensors=run.sensors):
            history = finals.get(source)
            if history is None or history.error or not len(history.forces_N):
                return "failed" if history is not None else "—"
            return contact_label([j for j in sensors if history.final_N[j - 1] > PRESSED_N])
        center = run.center_m
        rows.append([f"{1e3 * run.diameter_m:.0f}", contact_label(run.sensors), run.placement,
                     "—" if center is None else f"({1e3 * center[0]:.1f}, {1e3 * center[1]:.1f})",
                     pressed("quasistatic-tension"), pressed("quasistatic-motor"), pressed("simulation"),
                     run.setup_message or ""])
    report.table(["D [mm]", "sensors", "placement", "centre [mm]", "sensors pressed at the end: quasi-static, tension",
                  "quasi-static, motor", "simulation", "note"], rows)
    for stem, caption in (("fig7_quasistatic", "force-driven quasi-static closing"),
                          ("fig7_motor", "motor-driven quasi-static closing"),
                          ("fig7_simulation", "SAP simulation, tendon ramped over 0.5 s, time step "
                           + ("the simulation's default" if settings["sim_time_step_s"] is None
                              else f"{1e3 * settings['sim_time_step_s']:g} ms"))):
        if f"{stem}_png" in files:
            report.figure(files[f"{stem}_png"], f"Contact force on every link along the {caption}, per diameter "
                          "and sensor layout, the cylinder placed where the finger's geometry touches the three "
                          "sensor links (the article's set-up).")
    report.heading("Fig. 8: random against planned placements", level + 1)
    rows = []
    for entry in results["comparison"]:
        numbers = [len(o.contacts) for o in entry.random if not o.error]
        planned = entry.planned_outcome
        rows.append([f"{1e3 * entry.diameter_m:.0f}", contact_label(entry.planned.target),
                     "yes" if entry.planned.achievable else "no",
                     None if planned is None else len(planned.contacts),
                     None if planned is None else planned.margin_N,
                     sum(numbers) / len(numbers) if numbers else None,
                     max((o.margin_N for o in entry.random), default=None),
                     sum(1 for o in entry.random if o.error)])
    report.table(["D [mm]", "plan for", "achievable", "planned: contacts", "planned: margin [N]",
                  "random: mean contacts", "random: best margin [N]", "random: failed closings"], rows)
    if "fig8_json" in files:
        _fig8_paragraph(report, facts or Facts(results["folder"]), Path(files["fig8_json"]).name)
    if "fig8_png" in files:
        report.figure(files["fig8_png"], "Number of contacts and force margin of random placements against the "
                      "planned one.")
    report.table(["part", "wall time [s]"], [[key.removesuffix("_s"), value]
                                              for key, value in results["timings_s"].items()])


def _fig8_paragraph(report: Report, facts: Facts, name: str) -> None:
    """Per diameter: how the planned placement's force margin compares with the random ones' (the
    plan maximises the contact set it targets, not the margin, so it may well hold less hard)."""
    data = facts.load(name)
    for index, entry in enumerate(data):
        planned = entry["planned_outcome"]
        valid = [k for k, outcome in enumerate(entry["random"]) if not outcome["error"]]
        if planned is None or planned["error"] or not valid:
            continue
        margin = ref(name, index, "planned_outcome", "margin_N")
        below = op("count", op("list", *[op("lt", ref(name, index, "random", k, "margin_N"), margin) for k in valid]))
        report.paragraph(
            "At D = {d} mm the planned placement holds with a force margin (smallest contact force) of {margin} N, "
            "more than {below} of the {valid} random placements that came to rest: it {verdict}. The plan "
            "maximises reaching its contact set, not the margin.",
            d=facts.quote(op("mul", ref(name, index, "diameter_m"), const(1e3)), ".0f"),
            margin=facts.quote(margin, ".3f"), below=facts.quote(below, "d"), valid=facts.quote(const(len(valid)), "d"),
            verdict=facts.verdict(op("mul", below, const(2)), ">=", const(len(valid)),
                                  "holds harder than most random placements",
                                  "holds less hard than most random placements"))


def _section_key(section: str) -> tuple:
    """"4.2" -> (4, 2): the article's sections in reading order (text after the numbers sorts last)."""
    numbers = [int(part) for part in section.split(".") if part.isdigit()]
    return (*numbers, section)


def claims_rows(claims: list[dict]) -> list[list]:
    """The claims table grouped by the article's section (its number shown once per group), the
    verdict as a coloured badge, each variant's verdict, and the evidence folded after its first sentence."""
    rows, previous = [], None
    for claim in sorted(claims, key=lambda c: _section_key(str(c["section"]))):
        section = str(claim["section"])
        variants = "; ".join(f"{v['variant']}: {v['verdict']}" for v in claim.get("variants", [])) or "—"
        rows.append([section if section != previous else "", claim["claim"], Badge(claim["verdict"]), variants,
                     Folded(claim["evidence"]), f"`{claim['id']}`"])
        previous = section
    return rows


def _method_paragraph(report: Report, results: dict, facts: Facts | None) -> None:
    """The method and its settings, every number quoted from the written settings and claims."""
    names = results["names"]
    facts = facts or Facts(results["folder"])
    settings = facts.load(names["settings"])
    facts.load(names["claims"])

    def setting(*at, fmt=".3g"):
        return facts.quote(ref(names["settings"], *at), fmt)

    def verdicts(verdict):
        return facts.quote(op("count_eq", op("field", ref(names["claims"]), const("verdict")), const(verdict)), "d")

    sets = {f"set{index}": setting("settings", "sets", index, fmt="label")
            for index in range(len(settings["settings"]["sets"]))}
    report.paragraph(
        "Model `{model}`. Fig. 5: a stiff pin of {pin} m under one link at a time, where the freely closing finger "
        "reaches mid-link at {onset} N, its probe seated in a notch (friction {sensor_mu}, so that it does not slide); "
        "the tendon ramps from zero to {final} N, read twice: in the frictional quasi-static closing with every joint "
        "free, and in the article's model, the closed form with the proximal joints locked at the onset posture. "
        "Fig. 7: sensors on "
        + ", ".join("{" + name + "}" for name in sets)
        + "; cylinders of {diameters} m placed where the finger's geometry (proximal joints straight) is tangent to "
        "the three sensor links, as the article placed its sensors, and for {planned} also where `plan` finds the "
        "closing reaches it with the same friction; the finger closes with rubber-pad friction μ = {mu} (an "
        "assumption: the article gives none), force-driven, motor-driven (stall at {final} N) and in the SAP "
        "simulation, and the sensors read the forces on their own links. Fig. 8: {random} random placements per "
        "diameter (seed {seed}) against the planned one, all closed alike. A sensor reads force above {pressed} N, "
        "the resolution we assume of the article's film sensors ({range_low}-{range_high} N). Each sentence of the "
        "article has one "
        "verdict, from its variants by one rule ({rule}): of the {total} sentences, {supported} are supported, "
        "{contradicted} contradicted and {untestable} untestable, each computed from the data files beside this "
        "report ({claims_file}).",
        model=setting("model", fmt="s"), pin=setting("pin_diameter_m"), sensor_mu=setting("sensor_mu"),
        onset=setting("tendon_onset_N"), final=setting("tendon_N"),
        diameters=facts.quote(op("join", ref(names["settings"], "settings", "diameters_m"), const(", ")), "s"),
        mu=setting("settings", "mu"), random=setting("settings", "random_count", fmt="d"),
        seed=setting("settings", "seed", fmt="d"), pressed=setting("pressed_N"), rule=setting("rule", fmt="s"),
        planned=setting("planned_sets", 0, fmt="label"), range_low=setting("sensor_range_N", 0, fmt="g"),
        range_high=setting("sensor_range_N", 1, fmt="g"),
        total=facts.quote(op("len", ref(names["claims"])), "d"), supported=verdicts("supported"),
        contradicted=verdicts("contradicted"), untestable=verdicts("untestable"),
        claims_file=Text(f"`{names['claims']}`"), **sets)
