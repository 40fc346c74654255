"""``drake-hand hand ...``: the whole hand (four fingers and the thumb) grasping a cylinder.

Registered by `drake_hand.cli` as the command group ``hand``; the commands share its
`Command` table, its error handling and its ``--json`` output.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

from pydrake.math import RigidTransform

from drake_hand.cli.base import Command, _add_engine, _executor, _floats, _write_folder, describe_finger
from drake_hand.errors import InputError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.objects import GraspCylinder, held_limit_m, held_rule
from drake_hand.physics.model.hand import (
    HAND_MODEL,
    Hand,
    digit_polylines,
    load_hand,
    load_hand_plant,
    set_digit_positions,
)


def _hand_model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--hand", default=None, metavar="YAML",
                        help="build the hand from this description (the keys of models/hand.yaml) instead of --model")
    parser.add_argument("--finger", default=None, metavar="MODEL",
                        help="build the hand's four fingers from this finger SDF (e.g. "
                             "package://drake_hand/finger_article.sdf, the calibrated finger, or a path)")


def _hand_model(args: argparse.Namespace) -> str:
    """``--model``, or the hand generated from ``--hand`` and/or ``--finger`` (set into ``args.model``)."""
    from drake_hand.physics.model.hand_spec import built_hand_model, load_hand_spec, with_finger_model

    if getattr(args, "hand", None) is None and getattr(args, "finger", None) is None:
        return args.model
    if args.model != HAND_MODEL:
        raise InputError("give the hand as --model SDF or as --hand YAML / --finger MODEL, not both")
    spec = load_hand_spec(args.hand)
    if args.finger is not None:
        spec = with_finger_model(spec, args.finger)
    args.model = built_hand_model(spec)
    return args.model


def hand_describe(args: argparse.Namespace) -> dict:
    """The hand's palm, digits (joints, tendon routing, springs, phalanges, base pose, finger model), servos,
    the thumb's placement and rest angles, the largest object it holds, and its mass."""
    from pydrake.math import RollPitchYaw

    from drake_hand.physics.model.hand import digit_base_poses
    from drake_hand.physics.quasistatic.hand import hand_span_m

    model = _hand_model(args)
    plant, hand = load_hand_plant(model)
    bases = digit_base_poses(plant, hand)
    digits = []
    for digit in hand.digits:
        X = bases[digit.name]
        entry = {"name": digit.name, "instance": digit.instance, "tendon": digit.tendon,
                 "finger_model": digit.finger_model,
                 "base_m": X.translation().tolist(), "base_rpy_rad": RollPitchYaw(X.rotation()).vector().tolist(),
                 **describe_finger(digit.finger),
                 "rest_rad": [float(v) for v in digit.finger.spring_reference_rad],
                 "servos": [{"joint": s.joint, "stiffness_Nm_per_rad": s.stiffness_Nm_per_rad,
                             "command_rad": s.command_rad} for s in digit.servos]}
        entry.pop("model")
        digits.append(entry)
    thumb = next((d for d in digits if d["servos"]), None)
    return {"model": hand.model, "mass_kg": hand.mass_kg, "total_mass_kg": hand.total_mass_kg,
            "degrees_of_freedom": hand.num_joints,
            "palm_box_m": {axis: list(bounds) for axis, bounds in zip("xyz", hand.palm_box_m)},
            "largest_object_m": hand_span_m(hand),
            "thumb": None if thumb is None else {
                "base_m": thumb["base_m"], "base_rpy_rad": thumb["base_rpy_rad"], "rest_rad": thumb["rest_rad"],
                "abduction_rad": [s["command_rad"] for s in thumb["servos"]]},
            "digits": digits}


def _show_hand_describe(payload: dict) -> None:
    box = payload["palm_box_m"]
    size = " x ".join(f"{1e3 * (hi - lo):g}" for lo, hi in box.values())
    print(f"model: {payload['model']}: {payload['degrees_of_freedom']} joints, {1e3 * payload['mass_kg']:.0f} g, "
          f"palm {size} mm; holds objects up to {1e3 * payload['largest_object_m']:.0f} mm across")
    print(f"{'digit':<7} {'joints':>6} {'phalanges [mm]':<18} {'pulley radii [mm]':<34} tendon")
    for digit in payload["digits"]:
        lengths = {}
        for joint in digit["joints"]:
            for name, links in digit["phalanges"].items():
                if joint["index"] in links:
                    lengths[name] = lengths.get(name, 0.0) + joint["link_length_m"]
        phalanges = "/".join(f"{1e3 * v:g}" for v in lengths.values())
        radii = ",".join(f"{1e3 * j['pulley_radius_m']:g}" for j in digit["joints"])
        servos = "".join(f"; servo {s['joint']} {s['stiffness_Nm_per_rad']:g} N m/rad at {s['command_rad']:g} rad"
                         for s in digit["servos"])
        count = len(digit["joints"]) + len(digit["servos"])
        print(f"{digit['name']:<7} {count:>6} {phalanges:<18} {radii:<34} {digit['tendon']}{servos}")
    for digit in payload["digits"]:
        base = ", ".join(f"{1e3 * v:.2f}" for v in digit["base_m"])
        rpy = ", ".join(f"{v:.4g}" for v in digit["base_rpy_rad"])
        rest = ", ".join(f"{v:.3g}" for v in digit["rest_rad"])
        template = "the description's thumb" if digit["servos"] else "the description's finger template"
        source = digit["finger_model"] or template
        print(f"  {digit['name']:<7} base ({base}) mm, rpy ({rpy}) rad; rest angles ({rest}) rad; from {source}")


# -- grasp ----------------------------------------------------------------------------------------


def _tensions(text: str) -> float | dict[str, float]:
    """``10`` (every digit) or ``index=10,thumb=20`` (the digits named; the others 0 N)."""
    try:
        if "=" not in text:
            return float(text)
        tensions = {}
        for item in text.split(","):
            name, _, value = item.partition("=")
            if not name.strip():
                raise ValueError
            tensions[name.strip()] = float(value)
        return tensions
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a tension in N or name=N,... (index=10,thumb=20), got {text!r}") \
            from None


def _vector3(text: str) -> list[float]:
    values = _floats(text)
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers x,y,z, got {text!r}")
    return values


def _cylinder(args: argparse.Namespace, hand: Hand):
    """The cylinder of ``--diameter``, ``--center``, ``--axis``, ``--length``, ``--mass``; the
    default centre is `default_cylinder`'s (in front of the palm, the fingers and thumb wrap it)."""
    from drake_hand.physics.quasistatic.hand import check_object_size, default_cylinder
    from drake_hand.physics.quasistatic.solver import grasp_size_m

    if getattr(args, "object", None) is not None:
        # Another shape: its z along --axis, by default where a cylinder of its size would sit.
        shape = shapes.parse_object(args.object)
        check_object_size(hand, shapes.GraspObject(shape, RigidTransform(), args.mass))
        center = tuple(args.center) if args.center is not None else default_cylinder(
            hand, 2 * grasp_size_m(shape), length_m=args.length, mass_kg=args.mass).center_m
        return shapes.GraspObject(shape, RigidTransform(shapes.axis_rotation(args.axis), list(center)), args.mass)
    if args.center is None:
        placed = default_cylinder(hand, args.diameter, length_m=args.length, mass_kg=args.mass)
        center = placed.center_m
    else:
        center = tuple(args.center)
    return GraspCylinder(args.diameter, center, axis=tuple(args.axis), length_m=args.length, mass_kg=args.mass)


def _grasp_arguments(parser: argparse.ArgumentParser, checks: bool = True) -> None:
    from drake_hand.physics.quasistatic.hand import DEFAULT_GRASP_TENDON_N
    from drake_hand.studies.hand import HAND_MU

    _hand_model_arguments(parser)
    parser.add_argument("--diameter", type=float, default=0.06, help="cylinder diameter in m (default 0.06)")
    parser.add_argument("--center", type=_vector3, default=None, metavar="X,Y,Z",
                        help="the cylinder's centre in the palm frame, m (x toward the fingers, z out of the palm; "
                             "default: in front of the palm where the fingers and the thumb wrap it)")
    parser.add_argument("--axis", type=_vector3, default=[0.0, 1.0, 0.0], metavar="AX,AY,AZ",
                        help="its axis in the palm frame (default 0,1,0: across the palm)")
    parser.add_argument("--length", type=float, default=0.15, help="cylinder length in m (default 0.15)")
    parser.add_argument("--object", default=None, metavar="KIND,SIZES",
                        help="grasp another shape instead of the cylinder (its z along --axis): sphere,D | "
                             "box,X,Y,Z | capsule,D,L | cylinder,D[,L] | mesh,PATH[,SCALE] (e.g. "
                             "package://drake_hand/objects/bottle.obj); sizes in m")
    parser.add_argument("--free", action="store_true",
                        help="a free object under gravity (placed, the hand closes, released); default: held fixed")
    parser.add_argument("--mass", type=float, default=0.2, help="the free object's mass in kg (default 0.2)")
    parser.add_argument("--tendon", type=_tensions, default=DEFAULT_GRASP_TENDON_N, metavar="T|NAME=T,...",
                        help=f"tendon tension in N for every digit, or per digit (index=10,thumb=20; the others 0); "
                             f"default {DEFAULT_GRASP_TENDON_N:g}")
    parser.add_argument("--mu", type=float, default=HAND_MU, help=f"friction coefficient (default {HAND_MU:g})")
    parser.add_argument("--held-displacement", type=float, default=None,
                        help="held: the released object's final displacement is at most this (m; default 0.01)")
    parser.add_argument("--held-rotation", type=float, default=None, metavar="RAD",
                        help="held: and its final rotation at most this (rad; default 0.1745, 10 deg)")
    if checks:
        parser.add_argument("--simulate", action="store_true", help="also simulate the grasp in SAP (a check)")
        parser.add_argument("--resist", action="store_true",
                            help="with --free: the largest push along +-x, +-y, +-z the simulated grasp takes "
                                 "before the cylinder has moved 5 mm (slipping, or the digits yielding)")
    parser.add_argument("--out", default=None, help="folder for grasp.json and grasp.png (optional)")


def hand_grasp(args: argparse.Namespace) -> dict:
    """The hand closes on a cylinder, fixed or free (quasi-static with Coulomb friction; --simulate: SAP too).

    Answers per finger which links touch, their normal forces and whether the contact state is
    stable; for a free object its displacement and whether it is held; force closure, the
    Ferrari-Canny epsilon (torques over the cylinder's radius) and the grasp stiffness (6 x 6).
    """
    from drake_hand.physics.quasistatic.hand import HandGraspSolver, HandQuasistaticParameters
    from drake_hand.studies.hand import grasp_answer

    hand = load_hand(_hand_model(args))
    cylinder = _cylinder(args, hand)
    args.held_displacement = held_limit_m(args.held_displacement)
    rule = held_rule(args.held_displacement, args.held_rotation)
    parameters = HandQuasistaticParameters(mu=args.mu, held_displacement_m=rule.displacement_m,
                                           held_rotation_rad=rule.rotation_rad)
    if args.resist and not args.free:
        raise InputError("--resist pushes a free object: add --free")
    result = HandGraspSolver(cylinder, parameters, model=args.model, free=args.free).grasp(args.tendon)
    payload = {"model": args.model, **grasp_answer(result)}
    if args.simulate or args.resist:
        from drake_hand.physics.simulation.hand import resisted_force, simulate_hand_grasp

        if args.resist:
            resisted = resisted_force(cylinder, args.tendon, model=args.model, mu=args.mu,
                                      held_displacement_m=rule.displacement_m, held_rotation_rad=rule.rotation_rad)
            simulated, payload["resisted_force"] = resisted.grasp, resisted.as_dict()
        else:
            simulated = simulate_hand_grasp(cylinder, args.tendon, model=args.model, free=args.free, mu=args.mu,
                                            held_displacement_m=rule.displacement_m,
                                            held_rotation_rad=rule.rotation_rad)
        payload["simulation"] = simulated.as_dict()
    if args.out:
        plant, _ = load_hand_plant(args.model)
        context = plant.CreateDefaultContext()
        set_digit_positions(plant, context, hand, result.q_rad, result.servo_rad)
        from drake_hand.viz.plots import plot_hand_grasp

        what = f"D = {1e3 * cylinder.diameter_m:g} mm" if isinstance(cylinder, GraspCylinder) else \
            _shape_text(cylinder.shape.as_dict())
        title = f"{what}, {'free' if args.free else 'fixed'}, mu = {args.mu:g}"
        at_rest = dataclasses.replace(cylinder, center_m=tuple(result.object_center_m), axis=tuple(
            result.object_axis)) if isinstance(cylinder, GraspCylinder) else result.object_at_rest
        _write_folder(args.out, "grasp", payload, lambda path: plot_hand_grasp(
            digit_polylines(plant, context, hand), at_rest, result.contacts, hand.palm_box_m, path, title))
    return payload


def _shape_text(shape: dict) -> str:
    """An object's shape record (`shapes` ``as_dict``) in words, sizes in mm."""
    def mm(values) -> str:
        return " x ".join(f"{1e3 * v:g}" for v in values)

    kind = shape["kind"]
    if "diameter_m" in shape:
        return f"{kind} D = {1e3 * shape['diameter_m']:g} mm" + (
            f", L = {1e3 * shape['length_m']:g} mm" if "length_m" in shape else "")
    if "size_m" in shape:
        return f"{kind} {mm(shape['size_m'])} mm"
    if "extent_m" in shape:
        return f"{kind} {Path(shape['path']).name} ({mm(shape['extent_m'])} mm)"
    return kind


def _show_hand_grasp(payload: dict) -> None:
    placed = payload["cylinder"]
    if "center_m" in placed:
        what, center = f"cylinder D = {1e3 * placed['diameter_m']:g} mm", placed["center_m"]
    else:  # an object of another shape, at its placed position
        what, center = _shape_text(placed["shape"]), placed["position_m"]
    where = ", ".join(f"{1e3 * v:.1f}" for v in center)
    print(f"{what} at ({where}) mm, "
          f"{'free, ' + format(placed['mass_kg'], 'g') + ' kg' if payload['free'] else 'fixed'}, "
          f"mu = {payload['mu']:g}")
    _show_fingers("quasi-static", payload["fingers"], payload["palm_contacts"])
    if payload.get("tolerance") is not None:
        error = payload["error_estimate_N"]
        estimate = "" if error is None else f", error estimate {error:.2g} N"
        state = "converged" if payload["converged"] else "NOT converged"
        print(f"closing: {state} to {100 * payload['tolerance']:g} % of the largest force "
              f"({payload['steps']} increments{estimate}, {payload['programs']} programs)")
    if payload["free"]:
        rule = payload["held_rule"]
        outcome = "held" if payload["held"] else f"not held ({payload['not_held_reason']})"
        print(f"object moved {1e3 * payload['object_displacement_m']:.1f} mm and turned "
              f"{math.degrees(payload['object_rotation_rad']):.1f} deg: {outcome}; rule <= "
              f"{1e3 * rule['displacement_m']:g} mm and <= {rule['rotation_deg']:.3g} deg")
    print(f"force closure: {'yes' if payload['force_closure'] else 'no'}; epsilon = {payload['epsilon']:.4g} "
          f"(torques over {1e3 * payload['torque_scale_m']:g} mm)")
    if payload["stiffness"] is not None:
        principal = ", ".join(f"{v:.3g}" for v in payload["stiffness"]["principal"])
        print(f"grasp stiffness, principal values (N/m, torques over rho): {principal}")
    simulated = payload.get("simulation")
    if simulated:
        _show_fingers("simulation (SAP)", simulated["fingers"], [])
        if simulated["free"]:
            print(f"simulated object moved {1e3 * simulated['object_displacement_norm_m']:.1f} mm: "
                  f"{'held' if simulated['held'] else 'dropped'}")
        if not simulated["settled"]:
            print(f"simulation: {simulated['unsettled_reason']}")
    resisted = payload.get("resisted_force")
    if resisted:
        print("resisted push (N): " + ", ".join(f"{d} {v:.2f}{'+' if resisted['capped'][d] else ''}"
                                                  for d, v in resisted["resisted_N"].items())
              + f"; the rule's push {resisted['push_N']:.3g} N: "
              + ("resisted" if resisted["held_under_push"] else "not resisted"))
    if payload.get("plot"):
        print(f"files: {payload['plot']}")


def _show_fingers(title: str, fingers: list, palm: list) -> None:
    print(f"{title}:")
    for finger in fingers:
        contacts = ", ".join(f"link {c['link']} {c['normal_force_N']:.3f} N" for c in finger["contacts"]) or "none"
        state = "stable" if finger["stable"] else ("touching" if finger["contacts"] else "no contact")
        print(f"  {finger['name']:<7} {state:<10} {contacts}")
    if palm:
        print("  palm    " + ", ".join(f"{c['normal_force_N']:.3f} N" for c in palm))


# -- plan and perturb -----------------------------------------------------------------------------


def _plan_arguments(parser: argparse.ArgumentParser, perturb: bool = False) -> None:
    from drake_hand.optimization.envelope import DEFAULT_BUDGET, DEFAULT_DESIGN, DEFAULT_VERIFY
    from drake_hand.physics.quasistatic.hand import DEFAULT_GRASP_TENDON_N
    from drake_hand.studies.hand import HAND_MU

    parser.add_argument("--object", default=None, metavar="KIND,SIZES|NAME",
                        help="the object: cylinder,D[,L] | sphere,D | box,X,Y,Z | capsule,D,L | mesh,PATH[,SCALE] "
                             "| bottle | mug (the shipped meshes); sizes in m (default: cylinder of --diameter)")
    parser.add_argument("--diameter", type=float, default=0.06, help="the cylinder's diameter without --object "
                                                                     "(m, default 0.06)")
    parser.add_argument("--tendon", type=float, default=DEFAULT_GRASP_TENDON_N,
                        help=f"the fingers' tendon tension in N (the thumb's is searched as a multiple of it; "
                             f"default {DEFAULT_GRASP_TENDON_N:g})")
    parser.add_argument("--mass", type=float, default=None,
                        help="the object's mass in kg (default 0.2; a shipped object's own)")
    parser.add_argument("--mu", type=float, default=HAND_MU, help=f"friction coefficient (default {HAND_MU:g})")
    parser.add_argument("--held-displacement", type=float, default=None, metavar="M",
                        help="the held rule's bound on the released object's displacement (m; default the rule's)")
    parser.add_argument("--held-rotation", type=float, default=None, metavar="RAD",
                        help="the held rule's bound on its rotation (rad; default the rule's)")
    parser.add_argument("--design", type=int, default=DEFAULT_DESIGN,
                        help=f"Sobol points of the search's first stage (default {DEFAULT_DESIGN})")
    parser.add_argument("--budget", type=int, default=DEFAULT_BUDGET,
                        help=f"grasps of the whole search, design included (default {DEFAULT_BUDGET})")
    parser.add_argument("--search-closing", choices=("surrogate", "converged"), default="surrogate",
                        help="the closing the search ranks placements with: surrogate (default: one ramp of 20 "
                             "corrected programs, about 5 times cheaper, not converged) or converged (the hand's "
                             "default)")
    parser.add_argument("--verify", type=int, default=DEFAULT_VERIFY, metavar="N",
                        help=f"the search's best N placements re-solved on the converged closing; the plan is the "
                             f"best of them there (default {DEFAULT_VERIFY})")
    parser.add_argument("--reach-points", type=int, default=1, metavar="N",
                        help="the design's points where the most digits reach the object on their free closing: "
                             "1 (default) the region's centre, 2 adds its thumb side, 3 its other side (0-3)")
    parser.add_argument("--pose-error", default="5mm,5deg", metavar="POSITION,ANGLE",
                        help="the arm's placement error of the perturbed placements (default 5mm,5deg)")
    parser.add_argument("--samples", type=int, default=20 if perturb else None,
                        help="perturbed placements of the plan (default " + ("20)" if perturb else "none)"))
    parser.add_argument("--random", type=int, default=12 if perturb else None,
                        help="random placements of the search box to compare with (default "
                             + ("12)" if perturb else "none)"))
    parser.add_argument("--seed", type=int, default=0, help="seed of the design and of the placements (default 0)")
    parser.add_argument("--out", default="out/hand_perturb" if perturb else "out/hand_plan",
                        help=f"output folder (default out/hand_{'perturb' if perturb else 'plan'})")
    _add_engine(parser)


def hand_plan(args: argparse.Namespace) -> dict:
    """An envelope grasp: the object's pose relative to the palm (position over the palm, gap, yaw) and the
    thumb's tension, searched (a Sobol design, then a compass search) so that the released object is held
    with the most fingers pressing on two or more phalanges (no link 1, links 2, 6, 7 preferred) and the
    largest epsilon; with --samples, the plan placed with --pose-error against --random placements."""
    from drake_hand.optimization.envelope import (
        EnvelopeObject,
        EnvelopeSettings,
        PoseError,
        evaluation_rows,
        outcome_rows,
        perturb_plan,
        plan_envelope,
    )
    from drake_hand.output import write_csv_atomic
    from drake_hand.viz.hand_figures import plot_envelope_plan

    text = args.object if args.object is not None else f"cylinder,{args.diameter!r}"
    obj = EnvelopeObject.parse(text, args.mass)
    settings = EnvelopeSettings(tendon_N=args.tendon, mu=args.mu, held_displacement_m=args.held_displacement,
                                held_rotation_rad=args.held_rotation, design=args.design, budget=args.budget,
                                seed=args.seed, search_closing=args.search_closing, verify=args.verify,
                                reach_points=args.reach_points)
    error = PoseError.parse(args.pose_error)
    samples, random_count = args.samples or 0, args.random or 0
    hand = load_hand(args.model)
    with _executor(args) as executor:
        plan = plan_envelope(hand, obj, settings, executor=executor)
        perturbation = None
        if (samples or random_count) and plan.best is not None:
            perturbation = perturb_plan(hand, plan, error=error, samples=samples, random_count=random_count,
                                        seed=args.seed, executor=executor)
    payload = {"model": args.model, "plan": plan.as_dict(), "perturbation": perturbation}
    folder = Path(args.out)
    payload["csv"] = str(write_csv_atomic(folder / "hand_plan_evaluations.csv", evaluation_rows(payload["plan"])))
    if perturbation is not None:
        payload["perturbation_csv"] = str(write_csv_atomic(folder / "hand_perturb.csv", outcome_rows(perturbation)))
    return _write_folder(args.out, "hand_plan", payload,
                         lambda path: plot_envelope_plan(hand, payload["plan"], perturbation, path))


def _show_hand_plan(payload: dict) -> None:
    plan = payload["plan"]
    print(f"{plan['object']['text']}: {len(plan['evaluations'])} grasps ({plan['valid']} valid, {plan['invalid']} "
          f"overlapping or out of reach, {plan['failed']} failed) in {plan['wall_time_s']:.1f} s")
    planned = plan["planned"]
    closing = plan.get("search_closing", "converged")
    for result in plan.get("verified", []):
        outcome = result.get("error") or ("held" if result["held"] else "not held")
        print(f"  search's grasp {result['evaluation']} ({closing} closing, score {result['search_score']:.1f}) on the "
              f"converged closing: {outcome}, score {result['score']:.1f}")
    if planned is None:
        print("no valid placement found")
    else:
        v = planned["variables"]
        print(f"planned: centre x {1e3 * v['x_m']:.1f} mm, y {1e3 * v['y_m']:.1f} mm, gap {1e3 * v['gap_m']:.1f} mm, "
              f"yaw {v['yaw_rad']:.3f} rad, thumb {v['thumb_ratio']:.2f} x the fingers' tension")
        print(f"  converged closing: {'held' if planned['held'] else 'not held'} (moved "
              f"{1e3 * planned['displacement_m']:.1f} mm, turned "
              f"{planned['rotation_rad']:.3f} rad); {planned['enveloping']} fingers stable on >= 2 phalanges; "
              f"epsilon {planned['epsilon']:.3g}")
        print("  pressed links: " + "; ".join(f"{name} {d['pressed_links']}" for name, d in planned["digits"].items()))
    perturbation = payload.get("perturbation")
    if perturbation:
        for group in ("perturbed", "random"):
            s = perturbation["summary"][group]
            if s["count"]:
                fraction = "-" if s["held_fraction"] is None else f"{100 * s['held_fraction']:.0f} %"
                links = "-" if s["links_per_digit"] is None else f"{s['links_per_digit']['mean']:.2f}"
                print(f"{group}: {s['held']} of {s['valid']} valid held ({fraction}; {s['invalid']} invalid, "
                      f"{s['failed']} failed), links per digit {links}")
    print(f"files: {payload['plot']}, {payload['csv']}" + (f", {payload['perturbation_csv']}"
                                                           if payload.get("perturbation_csv") else ""))


# -- record ---------------------------------------------------------------------------------------


def _record_arguments(parser: argparse.ArgumentParser) -> None:
    _grasp_arguments(parser, checks=False)
    for action in parser._actions:
        if action.dest == "out":
            action.default, action.help = "out/hand_grasp.html", "the HTML file to write (default out/hand_grasp.html)"


def hand_record(args: argparse.Namespace) -> dict:
    """A Meshcat recording (standalone HTML) of the simulated grasp, with contact-force arrows."""
    from drake_hand.physics.simulation.hand import simulate_hand_grasp
    from drake_hand.viz.hand_recording import HandFrame, contact_arrows, record_hand
    from drake_hand.viz.recording import write_recording

    hand = load_hand(_hand_model(args))
    cylinder = _cylinder(args, hand)
    result = simulate_hand_grasp(cylinder, args.tendon, model=args.model, free=args.free, mu=args.mu,
                                 held_displacement_m=held_limit_m(args.held_displacement),
                                 held_rotation_rad=args.held_rotation, record=True)
    frames = [HandFrame(sample.time_s, sample.q_by_digit, sample.object_center_m, contact_arrows(sample.contacts),
                        sample.object_rotation) for sample in result.trajectory]
    outcome = "" if not args.free else (", held" if result.held else ", dropped")
    what = f"{1e3 * cylinder.diameter_m:g} mm cylinder" if isinstance(cylinder, GraspCylinder) else cylinder.kind
    title = (f"drake-hand: the hand closing on a {what} "
             f"({'free' if args.free else 'fixed'}{outcome}), SAP simulation")
    tensions = ", ".join(f"{name} {value:g}" for name, value in result.tendon_N.items())
    legend = [f"tendons (N): {tensions}; mu = {args.mu:g}; {len(frames)} frames over {result.sim_time_s:.2f} s",
              "links: " + "; ".join(f"{name} {list(result.contact_links(name))}" for name in hand.digit_names)]
    path = write_recording(args.out, record_hand(frames, cylinder, title=title, legend=legend, model=args.model))
    return {"recording": path, "frames": len(frames), "simulation": result.as_dict()}


HAND_COMMANDS = (
    Command("describe", "palm, digits, tendons, springs and mass of the hand model", hand_describe,
            arguments=_hand_model_arguments, show=_show_hand_describe, model_default=HAND_MODEL),
    Command("grasp", "the hand closing on a fixed or free cylinder: contacts, held, quality", hand_grasp,
            arguments=_grasp_arguments, show=_show_hand_grasp, outputs=(("out", "folder"),), model_default=HAND_MODEL),
    Command("plan", "an envelope grasp: the object's pose in the hand and the thumb's tension, searched", hand_plan,
            arguments=_plan_arguments, show=_show_hand_plan, outputs=(("out", "folder"),), model_default=HAND_MODEL),
    Command("perturb", "the planned envelope grasp placed with an arm's error, against random placements",
            hand_plan, arguments=lambda parser: _plan_arguments(parser, perturb=True), show=_show_hand_plan,
            outputs=(("out", "folder"),), model_default=HAND_MODEL),
    Command("record", "standalone HTML animation (Meshcat) of the simulated grasp with force arrows", hand_record,
            arguments=_record_arguments, outputs=(("out", "file"),), model_default=HAND_MODEL),
)
