"""The study's hand section: the whole hand grasping a cylinder, and its planned envelope grasps
(`drake_hand.studies.hand.hand_study`).

Runs the hand part, writes ``hand.json`` (every number the section quotes), the figures
``hand_grasp_fixed.png``, ``hand_grasp_free.png``, ``hand_envelope_<object>.png`` (each planned
envelope grasp from two views, a force arrow per phalanx), ``hand_placement_error.png`` and the
recordings ``hand_grasp.html`` and ``hand_envelope_<object>.html`` (the planned grasp of each
object: open, then at rest), and renders the section: every sentence that states a result is
a claim over ``hand.json``.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from drake_hand.errors import DrakeHandError
from drake_hand.output import write_json_atomic
from drake_hand.physics.geometry.objects import GraspCylinder
from drake_hand.physics.model.finger import DEFAULT_MODEL
from drake_hand.physics.model.hand import HAND_MODEL, digit_polylines, load_hand, load_hand_plant, set_digit_positions
from drake_hand.physics.model.hand_spec import built_hand_model, load_hand_spec, with_finger_model
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.document import Report
from drake_hand.studies.executor import Executor
from drake_hand.studies.hand import HandStudySettings, hand_study

HAND_FILE = "hand.json"


def _contacts_text(finger: dict) -> str:
    return ", ".join(f"{c['link']}: {c['normal_force_N']:.2f}" for c in finger["contacts"]) or "—"


def _grasp_figure(hand, data: dict, name: str, out: Path) -> Path:
    from drake_hand.physics.geometry.contact import HandContact
    from drake_hand.viz.plots import plot_hand_grasp

    answer = data[name]
    plant, _ = load_hand_plant(hand.model)
    context = plant.CreateDefaultContext()
    set_digit_positions(plant, context, hand, {k: np.array(v) for k, v in answer["q_rad"].items()},
                        answer["servo_rad"])
    placed = answer["cylinder"]
    moved = np.array(placed["center_m"]) + np.array(answer["object_displacement_vector_m"])
    cylinder = dataclasses.replace(GraspCylinder(**placed), center_m=tuple(moved))
    contacts = []
    for finger in answer["fingers"]:
        contacts += [HandContact(finger["name"], c["link"], c["normal_force_N"], tuple(c["friction_vector_N"]),
                                 tuple(c["point_m"]), tuple(c["normal"]), c["mode"]) for c in finger["contacts"]]
    contacts += [HandContact("palm", 0, c["normal_force_N"], tuple(c["friction_vector_N"]), tuple(c["point_m"]),
                             tuple(c["normal"]), c.get("mode")) for c in answer["palm_contacts"]]
    title = f"quasi-static, {'free' if answer['free'] else 'fixed'} D = {1e3 * cylinder.diameter_m:g} mm"
    return plot_hand_grasp(digit_polylines(plant, context, hand), cylinder, contacts, hand.palm_box_m,
                           out / f"hand_grasp_{name}.png", title)


def hand_part(out: Path, quick: bool, report: Report, facts: Facts, timings: dict, *, executor: Executor,
              progress: bool, log=None, finger_model: str = DEFAULT_MODEL) -> None:
    """Runs the hand part, writes its files and its section (module docstring). ``finger_model``: the study's
    finger; any other than the default builds the hand's four fingers from it (`with_finger_model`). Where that
    hand cannot be built or grasped (its error, one line, goes into ``hand_model``), the default hand is used."""
    from drake_hand.viz.hand_figures import plot_envelope_grasp, plot_envelope_plan

    started = time.perf_counter()
    settings = HandStudySettings.quick() if quick else HandStudySettings()
    data, built = None, "the default hand"
    if finger_model != DEFAULT_MODEL:
        try:
            hand = load_hand(built_hand_model(with_finger_model(load_hand_spec(), finger_model)))
            data, trajectory = hand_study(hand, settings, executor=executor, progress=progress, log=log)
            built = f"the hand description with its four fingers built from {finger_model}"
        except DrakeHandError as error:
            built = f"the default hand: the hand built from {finger_model} failed ({error})"
    if data is None:
        hand = load_hand(HAND_MODEL)
        data, trajectory = hand_study(hand, settings, executor=executor, progress=progress, log=log)
    data["finger_model"] = finger_model
    data["hand_model"] = built
    data["recording"] = _recording(hand, data, trajectory, out)
    data["envelope_recordings"] = {text: _envelope_recording(hand, plan, out)
                                   for text, plan in data["envelope"]["plans"].items() if plan["planned"] is not None}
    write_json_atomic(out / HAND_FILE, data)
    facts.load(HAND_FILE)
    figures = {name: _grasp_figure(hand, data, name, out) for name in ("fixed", "free")}
    for text, plan in data["envelope"]["plans"].items():
        if plan["planned"] is not None:
            figures[text] = plot_envelope_grasp(hand, plan, out / f"hand_envelope_{_stem(text)}.png")
    perturbation = data["envelope"]["perturbation"]
    if perturbation is not None:
        plan = data["envelope"]["plans"][perturbation["object"]["text"]]
        figures["placement_error"] = plot_envelope_plan(hand, plan, perturbation, out / "hand_placement_error.png")
    timings["hand_s"] = time.perf_counter() - started
    hand_section(report, facts, figures)


def _recording(hand, data: dict, trajectory, out: Path) -> str:
    """The simulated free grasp of the section (its samples) as a Meshcat recording (hand_grasp.html)."""
    from drake_hand.viz.hand_recording import HandFrame, contact_arrows, record_hand
    from drake_hand.viz.recording import write_recording

    settings, simulated = data["settings"], data["free_simulation"]
    cylinder = GraspCylinder(**data["cylinder"])
    frames = [HandFrame(s.time_s, s.q_by_digit, s.object_center_m, contact_arrows(s.contacts), s.object_rotation)
              for s in trajectory]
    title = (f"drake-hand: the hand closing on a free {1e3 * cylinder.diameter_m:g} mm cylinder, then releasing it "
             f"({'held' if simulated['held'] else 'dropped'}), SAP simulation")
    legend = [f"tendon {settings['tendon_N']:g} N per digit, mu = {settings['mu']:g}, "
              f"{cylinder.mass_kg:g} kg under gravity along the cylinder's axis",
              f"released at {simulated['release_time_s']:.2f} s; moved "
              f"{1e3 * simulated['object_displacement_norm_m']:.1f} mm"]
    path = out / "hand_grasp.html"
    write_recording(path, record_hand(frames, cylinder, title=title, legend=legend, model=hand.model))
    return path.name


def _stem(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text).strip("_")


def _envelope_recording(hand, plan: dict, out: Path) -> str:
    """The planned envelope grasp as a Meshcat recording: the open hand with the object placed, then the grasp
    at rest with its contact-force arrows (any shape)."""
    from drake_hand.physics.geometry import shapes
    from drake_hand.physics.geometry.contact import HandContact
    from drake_hand.viz import hand_recording
    from drake_hand.viz.recording import write_recording

    grasp = plan["planned"]["grasp"]
    shape = plan["object"]["shape"]
    placed, rest = plan["planned"]["pose"], grasp["object"]
    R_placed = np.asarray(placed["rotation_matrix"])
    if shape["kind"] == "cylinder":
        obj = GraspCylinder(shape["diameter_m"], tuple(placed["position_m"]), axis=tuple(R_placed[:, 2]),
                            length_m=shape["length_m"], mass_kg=plan["object"]["mass_kg"])
    else:
        from pydrake.math import RigidTransform, RotationMatrix

        from drake_hand.optimization.envelope import EnvelopeObject

        described = EnvelopeObject.parse(plan["object"]["text"], plan["object"]["mass_kg"])
        obj = shapes.GraspObject(described.shape, RigidTransform(RotationMatrix(R_placed), placed["position_m"]),
                                 described.mass_kg)
    # The rest pose as a rotation from the placed one (R_rest = R R_placed).
    R_rest = np.asarray(rest["rotation_matrix"]) @ R_placed.T
    contacts = [HandContact(f["name"], c["link"], c["normal_force_N"], tuple(c["friction_vector_N"]),
                            tuple(c["point_m"]), tuple(c["normal"]), c["mode"])
                for f in grasp["fingers"] for c in f["contacts"]]
    open_q = {digit.name: np.asarray(digit.finger.spring_reference_rad) for digit in hand.digits}
    frames = [hand_recording.HandFrame(0.0, open_q, tuple(placed["position_m"]), ()),
              hand_recording.HandFrame(1.0, {k: np.asarray(v) for k, v in grasp["q_rad"].items()},
                                       tuple(rest["position_m"]), hand_recording.contact_arrows(contacts), R_rest)]
    planned = plan["planned"]
    title = (f"drake-hand: planned envelope grasp of a {plan['object']['text']} (quasi-static: open, then at rest; "
             f"{'held' if planned['held'] else 'dropped'})")
    legend = ["tendons (N): " + ", ".join(f"{k} {v:.3g}" for k, v in planned["tendon_N"].items()),
              "pressed links: " + "; ".join(f"{k} {d['pressed_links']}" for k, d in planned["digits"].items())]
    path = out / f"hand_envelope_{_stem(plan['object']['text'])}.html"
    write_recording(path, hand_recording.record_hand(frames, obj, title=title, legend=legend, model=hand.model))
    return path.name


def hand_section(report: Report, facts: Facts, figures: dict) -> None:
    """The section's text, tables and figures over ``hand.json``."""
    data = facts.data[HAND_FILE]
    report.heading("11. The whole hand grasping a cylinder")

    def at(*path):
        return ref(HAND_FILE, *path)

    def q(expression, fmt=".3g"):
        return facts.quote(expression, fmt)

    def mm(*path):
        return q(op("mul", at(*path), const(1e3)), ".3g")

    digits = len(data["hand"]["digits"])
    report.paragraph(
        "The hand ({built}, model file {model}) has {joints} joints in {digits} digits and weighs {mass} g. "
        "Each grasp below closes every digit's tendon to T = {tendon} N on a cylinder of D = {d} mm (axis "
        "across the palm, the default placement in front of it), with Coulomb friction μ = {mu} on an "
        "{edges}-edge cone, first quasi-statically (the reference: one convex program per step; the fixed "
        "grasp's rest state balances in the plant to {residual} N·m) and then in the SAP simulation "
        "(a check).", residual=q(at("fixed", "residual_Nm"), ".1e"),
        built=q(at("hand_model"), ""), model=q(at("model"), ""), joints=q(at("hand", "joints"), "d"),
        digits=q(op("len", at("hand", "digits")), "d"),
        mass=q(op("mul", at("hand", "mass_kg"), const(1e3)), ".0f"), tendon=q(at("settings", "tendon_N"), "g"),
        d=mm("settings", "diameter_m"), mu=q(at("settings", "mu"), "g"), edges=q(at("fixed", "cone_edges"), "d"))
    for name, label in (("fixed", "Fixed"), ("free", "Placed, then released")):
        rows = []
        simulated = {f["name"]: f for f in data[f"{name}_simulation"]["fingers"]}
        for finger in data[name]["fingers"]:
            sim = simulated.get(finger["name"], {"contacts": [], "stable": False})
            rows.append([finger["name"], _contacts_text(finger), "yes" if finger["stable"] else "no",
                         _contacts_text(sim), "yes" if sim["stable"] else "no"])
        palm = ", ".join(f"{c['normal_force_N']:.2f}" for c in data[name]["palm_contacts"]) or "—"
        rows.append(["palm", palm, "", ", ".join(f"{c['normal_force_N']:.2f}" for c in
                                               data[f"{name}_simulation"]["contacts"] if c["digit"] == "palm")
                     or "—", ""])
        parts = {"touching": q(at(name, "touching"), "d"), "n": q(const(digits), "d"),
                 "stable": q(at(name, "stable_count"), "d"), "multi": q(at(name, "multi_count"), "d"),
                 "palm": facts.verdict(at(name, "palm_touches"), "==", const(True), "touches", "does not touch"),
                 "closure": facts.verdict(at(name, "force_closure"), "==", const(True), "is", "is not"),
                 "eps": q(at(name, "epsilon"), ".3g"), "rho": mm(name, "torque_scale_m"),
                 "same": q(at(f"{name}_agreement", "count"), "d"), "fmin": q(at("settings", "stable_force_N"), "g")}
        text = (label + ": {touching} of {n} digits touch the cylinder, {stable} in a stable contact state (every "
                "contact pressed by at least {fmin} N and sticking), {multi} with two or more links; the palm {palm} "
                "it. The grasp {closure} force closure, ε = {eps} (torques over ρ = {rho} mm).")
        if data[name]["stiffness"] is not None:
            parts |= {"kmin": q(op("min", at(name, "stiffness", "principal")), ".3g"),
                      "kmax": q(op("max", at(name, "stiffness", "principal")), ".3g")}
            text += " The grasp stiffness's principal values (rotations scaled by ρ) span {kmin} to {kmax} N/m."
        text += " The simulation reaches the same contact links on {same} of {n} digits"
        if data[f"{name}_agreement"]["force_ratio"] is not None:
            parts["ratio"] = q(at(f"{name}_agreement", "force_ratio"), ".2f")
            text += ", with {ratio} times the quasi-static total normal force"
        text += "."
        if name == "free":
            parts |= {"mass": q(at("settings", "mass_kg"), "g"), "dq": mm("free", "object_displacement_m"),
                      "heldq": facts.verdict(at("free", "held"), "==", const(True), "held", "dropped"),
                      "ds": mm("free_simulation", "object_displacement_norm_m"),
                      "helds": facts.verdict(at("free_simulation", "held"), "==", const(True), "held", "dropped"),
                      "limit": mm("settings", "held_displacement_m")}
            text += (" Released under gravity along the cylinder's axis, the {mass} kg cylinder moves {dq} mm in the "
                     "quasi-static grasp ({heldq}; held means at rest within {limit} mm of its placement; in the "
                     "simulation, still within it at the end) and {ds} mm in the simulation ({helds}")
            if not data["free_simulation"]["settled"]:
                parts |= {"speed": mm("free_simulation", "object_speed_m_per_s"),
                          "end": q(at("free_simulation", "sim_time_s"), ".2f")}
                text += ", but still moving at {speed} mm/s at {end} s: SAP's regularised friction creeps"
            text += ")."
        report.paragraph(text, **parts)
        report.table(["digit", "quasi-static: link: f_n [N]", "stable", "SAP: link: f_n [N]", "stable"], rows)
        report.figure(figures[name], f"{label}: the hand at rest on the cylinder, contact forces on the object "
                                     "(quasi-static)")
    if data["resisted"] is not None:
        resisted = data["resisted"]
        report.paragraph(
            "Pushed in the simulation after the release (a force on the cylinder's centre rising at {rate} N/s; the "
            "simulated grasp {held} the cylinder before the pushes; a dropped one resists nothing), the grasp "
            "takes, before the cylinder has moved {slip} mm (slipping, or the digits yielding), the forces of the "
            "table (+: it had not moved that far at {cap} N).", rate=q(at("resisted", "rate_N_per_s"), "g"),
            slip=mm("resisted", "slip_displacement_m"), cap=q(at("resisted", "max_force_N"), "g"),
            held=facts.verdict(at("resisted", "held"), "==", const(True), "held", "dropped"))
        report.table(["direction (palm frame)", "resisted force [N]"],
                     [[d, f"{v:.2f}{'+' if resisted['capped'][d] else ''}"] for d, v in resisted["resisted_N"].items()])
    _envelope_paragraphs(report, facts, data, figures, q, mm, at)
    report.paragraph("Recording: [{file}]({link}) (the simulated free grasp: closing with the object held, release, "
                     "hold; open it in a browser).", file=q(at("recording"), ""), link=q(at("recording"), ""))


def _envelope_paragraphs(report: Report, facts: Facts, data: dict, figures: dict, q, mm, at) -> None:
    envelope = data["envelope"]
    report.paragraph(
        "Envelope grasps. At the default placement the fingers touch with their fingertips: the object's centre "
        "lies behind the knuckles, and a finger closes all its joints at once (q = T r / k before any contact), so "
        "its distal link reaches the object first and the contact stops the chain. The plan instead searches the "
        "object's pose relative to the palm (its centre over the palm, its gap above it, its yaw about the palm's "
        "normal) and the thumb's tension as a multiple of the fingers' {tendon} N: a Sobol design of {design} "
        "placements, then a compass search, {budget} grasps in all per object, each a free object placed, grasped "
        "and released; its score ranks held first, then the fingers in a stable contact state pressing on two or "
        "more phalanges, then the pressed phalanges, the article's advice (no contact on the first link; the "
        "second, the last but one and the last preferred), and ε (docs/hand_planning.md). The search ranks on a "
        "cheaper closing (one ramp of corrected programs, not refined); its best {verify} placements are solved "
        "again on the converged closing and the plan is the best of them there: every plan below is the converged "
        "closing's answer.",
        tendon=q(at("settings", "tendon_N"), "g"), design=q(at("settings", "plan_design"), "d"),
        budget=q(at("settings", "plan_budget"), "d"), verify=q(at("settings", "plan_verify"), "d"))
    for text, contacts in envelope["first_contacts"].items():
        if not contacts.get("default"):
            continue
        parts, pieces = {}, []
        for where in ("default", "planned"):
            named = []
            for digit, first in (contacts.get(where) or {}).items():
                if first is None or digit == "thumb":
                    continue
                key = f"{where}_{digit}"
                parts[key] = q(at("envelope", "first_contacts", text, where, digit, "link"), "d")
                parts[key + "_T"] = q(at("envelope", "first_contacts", text, where, digit, "tendon_N"), ".2g")
                named.append(f"{digit} link {{{key}}} at {{{key}_T}} N")
            if named:
                pieces.append(f"at the {where} placement " + ", ".join(named))
        parts["object"] = q(at("envelope", "plans", text, "object", "text"), "")
        report.paragraph("The {object} on that free closing (the first link of each finger to meet it, and the "
                         "tension then): " + "; ".join(pieces) + ".", **parts)
    rows = []
    for text, plan in envelope["plans"].items():
        planned = plan["planned"]
        if planned is None:
            rows.append([text, "no valid placement", "", "", "", "", f"{plan['wall_time_s']:.0f}"])
            continue
        v = planned["variables"]
        rows.append([text, "held" if planned["held"] else "dropped", str(planned["enveloping"]),
                     "; ".join(f"{k} {'+'.join(map(str, d['pressed_links'])) or '-'}"
                               for k, d in planned["digits"].items()),
                     f"{planned['epsilon']:.3g}",
                     f"x {1e3 * v['x_m']:.0f}, gap {1e3 * v['gap_m']:.0f} mm, yaw {v['yaw_rad']:.2f}, "
                     f"thumb ×{v['thumb_ratio']:.2f}", f"{plan['wall_time_s']:.0f}"])
    report.table(["object", "released", "fingers on ≥ 2 phalanges", "pressed links", "ε", "planned pose",
                  "plan [s]"], rows)
    for text in envelope["plans"]:
        if text in figures:
            report.figure(figures[text], f"Planned envelope grasp of the {text} at rest (side and top views; "
                                         "arrows: the force each link or the palm applies on the object)")
    perturbation = envelope["perturbation"]
    if perturbation is not None:
        base = ("envelope", "perturbation", "summary")
        parts = {"obj": q(at("envelope", "perturbation", "object", "text"), ""),
                 "ep": mm("envelope", "perturbation", "error", "position_m"),
                 "et": q(at("envelope", "perturbation", "error", "rotation_deg"), ".3g"),
                 "n": q(at(*base, "perturbed", "count"), "d"), "nv": q(at(*base, "perturbed", "valid"), "d"),
                 "nh": q(at(*base, "perturbed", "held"), "d"), "r": q(at(*base, "random", "count"), "d"),
                 "rv": q(at(*base, "random", "valid"), "d"), "rh": q(at(*base, "random", "held"), "d")}
        report.paragraph(
            "An arm places the object: the planned pose of the {obj} moved by up to {ep} mm and turned by up to "
            "{et}° (uniform in those balls), at the planned tensions: {nh} of {nv} valid placements held (of {n}); "
            "random placements of the search box: {rh} of {rv} held (of {r}).", **parts)
        def median(summary: dict, key: str, fmt: str, scale: float = 1.0) -> str:
            return "—" if summary[key] is None else format(scale * summary[key]["median"], fmt)

        rows = []
        for group in ("planned", "perturbed", "random"):
            s = perturbation["summary"][group]
            rows.append([group, str(s["count"]), str(s["valid"]),
                         "—" if s["held_fraction"] is None else f"{100 * s['held_fraction']:.0f} %",
                         median(s, "links_per_digit", ".2f"), median(s, "enveloping_fingers", ".1f"),
                         median(s, "epsilon", ".3g"), median(s, "displacement_m", ".1f", 1e3)])
        report.table(["placement", "grasps", "valid", "held", "links per digit (median)",
                      "fingers on ≥ 2 phalanges (median)", "ε (median)", "moved [mm] (median)"], rows)
        if "placement_error" in figures:
            report.figure(figures["placement_error"], "The planned grasp, and the perturbed and random placements: "
                                                      "contacts per digit against ε (filled: held)")
    recordings = [text for text, name in data["envelope_recordings"].items() if name]
    if recordings:
        parts = {f"file{i}": q(at("envelope_recordings", text), "") for i, text in enumerate(recordings)}
        report.paragraph("Recordings of the planned envelope grasps (open, then at rest): " + ", ".join(
            f"[{{file{i}}}]({{file{i}}})" for i in range(len(recordings))) + ".", **parts)
