"""Part 10 of the study: the Coulomb closing against the article's fixed-ratio friction."""

from __future__ import annotations

from pathlib import Path

from drake_hand.report.claims import Facts, const, op, percent, ref
from drake_hand.report.common import CONE_SLACK, StudyRun
from drake_hand.report.document import Report

# -- 10. friction study ---------------------------------------------------------------------------------


def friction_part(run: StudyRun) -> None:
    """Runs the friction study (quick grids with ``quick_placement``), draws it and writes its section."""
    from drake_hand.studies.friction import FRICTION_FILE, FrictionSettings, friction_study
    from drake_hand.viz.plots import plot_friction

    with run.timed("friction_s"):
        friction = FrictionSettings.quick() if run.settings.quick_placement else FrictionSettings()
        data = friction_study(run.finger, run.out, friction, executor=run.executor, progress=run.progress)
        figure = plot_friction(data, run.out / "friction.png")
        run.facts.load(FRICTION_FILE)
    _friction_section(run.report, run.facts, FRICTION_FILE, figure)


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


def _pair(comparison: dict) -> str:
    values = (comparison["median_force_rel"], comparison["max_force_rel"])
    return "—" if values[0] is None else f"{percent(values[0])} / {percent(values[1])}"
