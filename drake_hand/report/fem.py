"""The study's FEM section: the soft segments as finite elements, from the cached FEM results.

FEM runs take minutes per segment on two cores, so the study does not run them: it reads the
results `tools/make_fem_results.py` wrote to ``models/fem/`` (``segment_force.json``,
``segment_slender.json``, ``segment_moment.json``, ``closing.json``, ``prb_stiffness.json``), copies them
into one ``fem.json`` beside the report, draws ``fem_segment_force.png``, ``fem_segment_moment.png`` and
``fem_closing.png``
and writes the section; every sentence that states a result is a claim over ``fem.json``.
Missing cache files are said so in the section (nothing is computed in their place).
"""

from __future__ import annotations

import json
from pathlib import Path

from drake_hand.fem.finger import CONTACT_THRESHOLD_N, TENSION_STEP_N
from drake_hand.fem.materials import POLYMERS
from drake_hand.output import write_json_atomic
from drake_hand.physics.model.finger import DEFAULT_MODEL, models_directory
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.document import Report

FEM_FILE = "fem.json"
CACHED = ("segment_force", "segment_slender", "segment_moment", "closing", "prb_stiffness")
OPTIONAL = ("closing_convergence",)  # the section says what it has


def fem_part(out: Path, report: Report, facts: Facts, timings: dict, *, model: str = DEFAULT_MODEL,
             title: str = "12. Soft segments in FEM") -> None:
    """Copies the cached FEM results into ``fem.json``, draws the figures and writes the section; for a model
    other than the one the results were made for, or without them, the section says it is skipped."""
    import time

    started = time.perf_counter()
    report.heading(title)
    folder = models_directory() / "fem"
    missing = [name for name in CACHED if not (folder / f"{name}.json").is_file()]
    if missing:
        report.paragraph("The FEM results are not cached in this checkout ({files} missing): run "
                         "`python tools/make_fem_results.py` (minutes) to make them; this section is skipped.",
                         files=", ".join(f"models/fem/{name}.json" for name in missing))
        return
    data = {name: json.loads((folder / f"{name}.json").read_text()) for name in CACHED + OPTIONAL
            if (folder / f"{name}.json").is_file()}
    if any(data[name]["model"] != model for name in CACHED):
        report.paragraph("The cached FEM results (models/fem/, `tools/make_fem_results.py`) are of the model "
                         "{cached}, not of this study's finger: this section is skipped (FEM runs take minutes; run "
                         "`drake-hand fem segment` and `drake-hand fem closing --model ...` for this finger).",
                         cached=data["segment_force"]["model"])
        return
    data["polymers"] = {key: {"name": p.name, "product": p.product, "shore_a": p.shore_a,
                              "youngs_modulus_Pa": p.youngs_modulus_Pa} for key, p in POLYMERS.items()}
    write_json_atomic(out / FEM_FILE, data)
    facts.load(FEM_FILE)
    from drake_hand.viz.fem_plots import plot_closing, plot_segment_study

    figures = {load: plot_segment_study(data[f"segment_{load}"], out / f"fem_segment_{load}.png")
               for load in ("force", "moment")}
    figures["closing"] = plot_closing(data["closing"]["closings"], out / "fem_closing.png")
    fem_section(report, facts, figures)
    timings["fem_s"] = time.perf_counter() - started


def fem_section(report: Report, facts: Facts, figures: dict) -> None:
    data = facts.data[FEM_FILE]

    def at(*path):
        return ref(FEM_FILE, *path)

    def q(expression, fmt=".3g"):
        return facts.quote(expression, fmt)

    force, moment = data["segment_force"], data["segment_moment"]
    last = len(force["resolutions"]) - 1
    report.paragraph(
        "The article's flexible bodies are Polymer I ({p1}, Shore {s1}A) and Polymer II ({p2}, Shore "
        "{s2}A); Gent's relation estimates E = {e1} MPa and {e2} MPa from that hardness (an estimate, ±{gent} % for "
        "rubbers). The model's PRB joints assume E = {em} MPa (the {s2}A class). Each flexible phalanx is meshed as a "
        "box of its length and the model's section ({h} × {b} mm), linear tetrahedra with corotated elasticity in "
        "Drake's SAP, Poisson's ratio {nu} (nearly incompressible rubber locks linear tetrahedra; the bending "
        "stiffness does not depend on it). These numbers come from the cached runs of `tools/make_fem_results.py` "
        "(models/fem/), not from this run.",
        p1=q(at("polymers", "polymer-1", "product"), ""), p2=q(at("polymers", "polymer-2", "product"), ""),
        gent=q(const(30), "d"),
        s1=q(at("polymers", "polymer-1", "shore_a"), "g"), s2=q(at("polymers", "polymer-2", "shore_a"), "g"),
        e1=q(op("mul", at("polymers", "polymer-1", "youngs_modulus_Pa"), const(1e-6)), ".3g"),
        e2=q(op("mul", at("polymers", "polymer-2", "youngs_modulus_Pa"), const(1e-6)), ".3g"),
        em=q(op("mul", at("segment_force", "segment", "youngs_modulus_Pa"), const(1e-6)), ".3g"),
        h=q(op("mul", at("segment_force", "segment", "thickness_m"), const(1e3)), "g"),
        b=q(op("mul", at("segment_force", "segment", "width_m"), const(1e3)), "g"),
        nu=q(at("segment_force", "segment", "poisson_ratio"), "g"))
    report.paragraph(
        "The PRB simplification, measured: the proximal segment ({L} mm) clamped at its hinge and bent by a tip "
        "force up to F L²/(E I) = {alpha} and, separately, a tip moment. Under a small load the FEM tip deflects {r0} "
        "(coarsest mesh) to {r1} (finest) of the Timoshenko beam's: linear tetrahedra lock, so the identified "
        "stiffness is only as good as the mesh. Fitted to the tip path, the PRB characteristic radius is γ = {g} "
        "at the finest mesh (the exact elastica: {ge}; Howell: {gh}); K_Θ as fitted is {k} and {kc} once the "
        "small-load locking ratio is divided out (elastica {ke}, Howell {kh}); the corrected value {same} "
        "({kc0} at the coarsest mesh).",
        same=facts.verdict(op("abs", op("sub", op("div", at("segment_force", "resolutions", 0,
                                                              "K_theta_locking_corrected"),
                                                  at("segment_force", "K_theta_locking_corrected")), const(1.0))),
                           "<", const(0.03), "is the same at every mesh to 3 %", "still changes with the mesh"),
        L=q(op("mul", at("segment_force", "segment", "length_m"), const(1e3)), "g"),
        alpha=q(op("div", op("mul", at("segment_force", "max_load"),
                             op("mul", at("segment_force", "segment", "length_m"),
                                at("segment_force", "segment", "length_m"))),
                   at("segment_force", "segment", "bending_stiffness_Nm2")), ".3g"),
        r0=q(at("segment_force", "resolutions", 0, "deflection_ratio"), ".0%"),
        r1=q(at("segment_force", "resolutions", last, "deflection_ratio"), ".0%"),
        g=q(at("segment_force", "gamma"), ".3f"), ge=q(at("segment_force", "elastica", "fit", "gamma"), ".3f"),
        gh=q(at("segment_force", "howell", "gamma"), "g"), k=q(at("segment_force", "K_theta"), ".3g"),
        kc=q(at("segment_force", "K_theta_locking_corrected"), ".3g"),
        ke=q(at("segment_force", "elastica", "fit", "K_theta"), ".3g"),
        kh=q(at("segment_force", "howell", "K_theta"), "g"),
        kc0=q(at("segment_force", "resolutions", 0, "K_theta_locking_corrected"), ".3g"))
    slender = data["segment_slender"]
    report.paragraph(
        "Howell's values are those of a slender beam: a segment of the same material {L} × {h} × {b} mm (L/h = "
        "{ratio}) fits γ = {g} and K_Θ = {kc} (locking-corrected; {k} as fitted) at {n} elements through the "
        "thickness, against Howell's {gh} and {kh}. The finger's segment is short and thick (L/h = {rf}), and its "
        "γ = {gf} {verdict} Howell's: its PRB pin sits {where}.",
        L=q(op("mul", at("segment_slender", "segment", "length_m"), const(1e3)), "g"),
        h=q(op("mul", at("segment_slender", "segment", "thickness_m"), const(1e3)), "g"),
        b=q(op("mul", at("segment_slender", "segment", "width_m"), const(1e3)), "g"),
        ratio=q(op("div", at("segment_slender", "segment", "length_m"), at("segment_slender", "segment",
                                                                            "thickness_m")), ".3g"),
        g=q(at("segment_slender", "gamma"), ".3f"), kc=q(at("segment_slender", "K_theta_locking_corrected"), ".3g"),
        k=q(at("segment_slender", "K_theta"), ".3g"), n=q(at("segment_slender", "resolutions", -1, "resolution"), "d"),
        gh=q(at("segment_slender", "howell", "gamma"), "g"), kh=q(at("segment_slender", "howell", "K_theta"), "g"),
        rf=q(op("div", at("segment_force", "segment", "length_m"), at("segment_force", "segment", "thickness_m")),
             ".2g"),
        gf=q(at("segment_force", "gamma"), ".3f"),
        verdict=facts.verdict(op("abs", op("sub", at("segment_force", "gamma"), at("segment_force", "howell",
                                                                                    "gamma"))),
                              ">", const(0.02), "departs from", "agrees with"),
        where=facts.verdict(at("segment_force", "gamma"), ">", at("segment_force", "howell", "gamma"),
                            "closer to the clamp than Howell's", "no closer to the clamp than Howell's"))
    rows = []
    for load, study in (("force", force), ("force, slender", slender), ("moment", moment)):
        for run in study["resolutions"]:
            rows.append([load, run["resolution"], run["nodes"], run["elements"], f"{run['deflection_ratio']:.3f}",
                         f"{run['fit']['gamma']:.3f}", f"{run['fit']['K_theta']:.3f}",
                         f"{run['K_theta_locking_corrected']:.3f}", f"{run['wall_time_s']:.0f}"])
        rows.append([load, "elastica", "", "", "1", f"{study['elastica']['fit']['gamma']:.3f}",
                     f"{study['elastica']['fit']['K_theta']:.3f}", "", ""])
    report.table(["tip load", "elements through h", "nodes", "tetrahedra", "small-load / beam", "γ", "K_Θ",
                  "K_Θ corrected", "wall [s]"], rows)
    report.figure(figures["force"], "Tip force: tip paths (FEM per mesh, exact elastica, fitted PRB circle) and the "
                                    "mesh convergence")
    report.figure(figures["moment"], "Tip moment: the same")
    report.paragraph(
        "The model's own PRB: its proximal phalanx carries {n} PRB joints of {k} N·m/rad, which under a tip force "
        "deflect like one Howell pin of {keq} N·m/rad; the FEM segment of the model's stated section and modulus "
        "fits {kfem} N·m/rad ({kcorr} N·m/rad locking-corrected), Howell's formula over the segment's length "
        "{kh} N·m/rad. The model's PRB joints are {ratio} times as stiff as the beam they stand for (the model "
        "applies Howell's formula with each link's length, not the segment's).",
        n=q(op("len", at("segment_force", "model_prb", "stiffness_Nm_per_rad")), "d"),
        k=q(op("mean", at("segment_force", "model_prb", "stiffness_Nm_per_rad")), ".3g"),
        keq=q(at("segment_force", "model_prb", "equivalent_stiffness_Nm_per_rad"), ".3g"),
        kfem=q(at("segment_force", "prb_stiffness_Nm_per_rad"), ".3g"),
        kcorr=q(op("mul", at("segment_force", "prb_stiffness_Nm_per_rad"),
                   op("div", at("segment_force", "K_theta_locking_corrected"), at("segment_force", "K_theta"))),
                ".3g"),
        kh=q(at("segment_force", "howell_stiffness_Nm_per_rad"), ".3g"),
        ratio=q(op("div", at("segment_force", "model_prb", "equivalent_stiffness_Nm_per_rad"),
                   op("mul", at("segment_force", "prb_stiffness_Nm_per_rad"),
                      op("div", at("segment_force", "K_theta_locking_corrected"), at("segment_force", "K_theta")))),
                ".2g"))
    _closing_paragraphs(report, facts, data, at, q, figures)


def _closing_paragraphs(report: Report, facts: Facts, data: dict, at, q, figures: dict) -> None:
    closings = data["closing"]["closings"]
    report.paragraph(
        "The finger closing with FEM segments: proximal and middle phalanges as FEM segments between rigid hinge "
        "parts (the torsion-spring hinges and pulleys as in the PRB model; the tendon's moment over a segment as "
        "end moments on its parts), the distal link rigid, on {n} fixed cylinders, the tendon ramped to {t} N in "
        "{step} N steps each held to rest; {nodes} FEM nodes ({res} elements through the thickness: coarse, a segment "
        "bends {ratio} as much as the continuum under a small load, so the FEM finger is stiffer than the real "
        "one). Beside each, the PRB finger's equilibrium at the same placement and tension. A phalanx touches "
        "when it presses by more than {threshold} N.",
        ratio=q(at("segment_force", "resolutions", 0, "deflection_ratio"), ".0%"),
        step=q(const(TENSION_STEP_N), "g"),
        threshold=q(const(CONTACT_THRESHOLD_N), "g"),
        n=q(op("len", at("closing", "closings")), "d"), t=q(at("closing", "tendon_N"), "g"),
        nodes=q(at("closing", "closings", 0, "nodes"), "d"), res=q(at("closing", "closings", 0, "resolution"), "d"))
    rows = []
    for index, closing in enumerate(closings):
        name = f"D {1e3 * closing['cylinder']['diameter_m']:g} mm at ({1e3 * closing['cylinder']['center_m'][0]:g}, " \
               f"{1e3 * closing['cylinder']['center_m'][1]:g})"
        for state in closing["states"]:
            for entry in state["phalanges"]:
                if not entry["touching"] and entry["prb_normal_force_N"] <= 0.0:
                    continue
                patch = "—" if not entry["touching"] else ("point (rigid link)" if entry["phalanx"] == "distal"
                                                           else f"{1e3 * entry['patch_extent_m']:.1f}")
                rows.append([name, f"{state['tendon_N']:g}", entry["phalanx"], f"{entry['normal_force_N']:.3f}",
                             f"{entry['prb_normal_force_N']:.3f}", f"{entry['difference_N']:+.3f}", patch])
        onset = closing["onset"]
        if onset is None:
            report.paragraph("Cylinder {i}: the FEM finger never touches it up to {t} N.", i=q(const(index + 1), "d"),
                             t=q(at("closing", "tendon_N"), "g"))
            continue
        where = ("closing", "closings", index, "onset", "deformation")
        bend = op("max", *(op("abs", at(*where, name, "bend_rad")) for name in onset["deformation"]))
        deviation = op("max", *(at(*where, name, "max_chord_deviation_m") for name in onset["deformation"]))
        final = ("closing", "closings", index, "phalanges")
        touching = [k for k, e in enumerate(closing["phalanges"]) if e["touching"]]
        segments = [k for k in touching if closing["phalanges"][k]["phalanx"] != "distal"]
        patch = op("max", *(op("div", at(*final, k, "patch_extent_m"), at(*final, k, "phalanx_length_m"))
                            for k in segments)) if segments else const(0.0)
        report.paragraph(
            "Cylinder {i} ({d} mm): first contact at T = {t0} N, when the segments have bent by at most {bend} rad "
            "({dev} mm off their chords): {little} At {t} N the same phalanges touch as in the PRB finger: {same}; "
            "the largest contact patch on a segment covers {patch} of its phalanx's length ({point}).",
            little=facts.verdict(bend, "<", const(0.05), "they deform little before contact, as the article assumes "
                                 "(below 0.05 rad).", "they bend noticeably before contact (0.05 rad or more), "
                                 "against the article's assumption."),
            bend=q(bend, ".3f"), dev=q(op("mul", deviation, const(1e3)), ".2f"), patch=q(patch, ".0%"),
            point=facts.verdict(patch, "<", const(0.2), "close to the article's single contact point",
                                "a patch, not the article's single point"),
            i=q(const(index + 1), "d"), d=q(op("mul", at("closing", "closings", index, "cylinder", "diameter_m"),
                                              const(1e3)), "g"),
            t0=q(at("closing", "closings", index, "onset", "tendon_N"), "g"),
            t=q(at("closing", "tendon_N"), "g"),
            same=facts.verdict(at("closing", "closings", index, "same_phalanges"), "==", const(True), "yes", "no"))
    report.table(["cylinder (mm)", "T [N]", "phalanx", "FEM f_n [N]", "PRB f_n [N]", "FEM − PRB [N]",
                  "patch [mm]"], rows)
    report.paragraph("(Rows where neither finger touches are left out; the distal link is rigid, its contact a "
                     "point.)")
    report.figure(figures["closing"], "Contact force per phalanx against the tendon: FEM finger (solid) and PRB "
                                      "finger (dashed), per cylinder")
    if "closing_convergence" in data:
        runs = data["closing_convergence"]["resolutions"]
        parts = {}
        for k, run in enumerate(runs):
            for j in range(len(run["phalanges"])):
                parts[f"f{k}{j}"] = q(at("closing_convergence", "resolutions", k, "phalanges", j, "normal_force_N"),
                                      ".3f")
            parts[f"n{k}"] = q(at("closing_convergence", "resolutions", k, "nodes"), "d")
            parts[f"r{k}"] = q(at("closing_convergence", "resolutions", k, "resolution"), "d")
            parts[f"w{k}"] = q(at("closing_convergence", "resolutions", k, "wall_time_s"), ".0f")
        names = [entry["phalanx"] for entry in runs[0]["phalanges"]]
        text = ("Mesh convergence of the closing on the first cylinder at {t} N, forces on the " + ", ".join(names)
                + " phalanges: " + "; ".join(f"{{r{k}}} elements ({{n{k}}} nodes, {{w{k}}} s): "
                                             + " / ".join(f"{{f{k}{j}}}" for j in range(len(names)))
                                             for k in range(len(runs)))
                + " N (PRB: " + " / ".join(f"{{p{j}}}" for j in range(len(names))) + " N). Refining moves the FEM "
                "forces by up to {moved} N, {verdict} they differ from the PRB finger's at the finest mesh "
                "(up to {gap} N).")

        def force(k, j, key="normal_force_N"):
            return at("closing_convergence", "resolutions", k, "phalanges", j, key)

        last = len(runs) - 1
        moved = op("max", *(op("abs", op("sub", force(last, j), force(0, j))) for j in range(len(names))))
        gap = op("max", *(op("abs", op("sub", force(last, j), force(last, j, "prb_normal_force_N")))
                          for j in range(len(names))))
        parts |= {"moved": q(moved, ".3f"), "gap": q(gap, ".3f"),
                  "verdict": facts.verdict(moved, "<", gap, "less than", "not less than")}
        for j in range(len(names)):
            parts[f"p{j}"] = q(at("closing_convergence", "resolutions", 0, "phalanges", j, "prb_normal_force_N"), ".3f")
        parts["t"] = q(at("closing_convergence", "tendon_N"), "g")
        report.paragraph(text, **parts)
    if data["prb_stiffness"]["best"] is not None:
        report.paragraph(
            "Scaling every PRB joint's stiffness by one factor s, the PRB finger's phalanx forces at {t} N miss the "
            "FEM finger's by {e1} N RMS with the model's stiffness (s = {one}) and by {eb} N at the best s = {s} "
            "({k} N·m/rad per proximal PRB joint), over the {n} cylinders. The FEM finger is the coarse one above "
            "(at {res} elements a segment bends {r} as much as the continuum under a small load), so this s bounds "
            "the continuum's from above.", res=q(at("segment_force", "resolutions", 0, "resolution"), "d"),
            r=q(at("segment_force", "resolutions", 0, "deflection_ratio"), ".0%"),
            one=q(const(1), "d"),
            t=q(at("closing", "tendon_N"), "g"), e1=q(at("prb_stiffness", "model_rms_error_N"), ".3f"),
            eb=q(at("prb_stiffness", "best", "rms_error_N"), ".3f"), s=q(at("prb_stiffness", "best", "scale"), ".2f"),
            k=q(at("prb_stiffness", "best", "prb_stiffness_Nm_per_rad", 0), ".3g"),
            n=q(op("len", at("closing", "closings")), "d"))
    report.paragraph("A Meshcat recording of a closing: `drake-hand fem closing --diameter {d} --center {x},{y} "
                     "--record fem_closing.html` (minutes).",
                     d=q(at("closing", "closings", 0, "cylinder", "diameter_m"), "g"),
                     x=q(at("closing", "closings", 0, "cylinder", "center_m", 0), "g"),
                     y=q(at("closing", "closings", 0, "cylinder", "center_m", 1), "g"))
