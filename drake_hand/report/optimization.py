"""Part 7 of the study: planning, design and identification."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from drake_hand.article import (
    RECOMMENDED_SET,
)
from drake_hand.output import contact_label, write_json_atomic
from drake_hand.physics.model.finger import Finger
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.common import StudyRun, StudySettings
from drake_hand.report.document import Report
from drake_hand.studies.executor import Executor
from drake_hand.studies.figure_data import design_regions, plan_rest_state
from drake_hand.viz.plots import (
    plot_design,
    plot_fit,
    plot_plan,
)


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
        # Listed only when it moved (by more than 0.5 %: the ratio is shown to two decimals).
        if sensitivity.get(parameter["name"], 0.0) != 0.0 and parameter["before"] > 0 and \
                abs(parameter["after"] / parameter["before"] - 1.0) > 0.005:
            parts |= {f"pn{k}": facts.quote(at("parameters", k, "name"), ""),
                      f"pr{k}": facts.quote(op("div", at("parameters", k, "after"), at("parameters", k, "before")),
                                            ".2f")}
            moved.append(f"{{pn{k}}} ×{{pr{k}}}")
    text = ("**Finger design** (`drake-hand design`): pulley radii and hinge stiffnesses within bounds that "
            "maximise the stable area of {set} in the pip-dip plane at T = {tendon} N: {before} → {after} {units} "
            "(multi-start: " + ", ".join(starts) + ").")
    if sensitive:
        text += " Most sensitive at the design found (area change per +{step} of the parameter): " + ", ".join(
            sensitive) + "."
    text += (" Moved, of the parameters the area responds to: " + ", ".join(moved) + "." if moved else
             " None of the parameters the area responds to moved.")
    report.paragraph(text + " The design found is where the multi-start local search stopped within the bounds "
                     "it ran with: where the area still changes with a parameter, it is no optimum.", **parts)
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


def optimization_part(run: StudyRun) -> None:
    """Part 7: planning, design and identification (`drake_hand.optimization`), files, figures and section."""
    with run.timed("optimization_s"):
        optimization = _optimization(run.finger, run.out, run.settings, run.executor)
        for name in optimization["files"]:
            run.facts.load(name)
    _optimization_section(run.report, run.facts, optimization, figures_of=run.out)
