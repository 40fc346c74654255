"""The finger's commands: describe, forces, crosscheck, equilibrium, simulate, record, diagram, explore."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys

import numpy as np

from drake_hand.cli.base import (
    Command,
    _floats,
    describe_finger,
    register,
)
from drake_hand.cli.options import (
    METHODS,
    PROGRAM,
    _add_friction,
    _add_objects,
    _add_reduction,
    _check_reach,
    _cylinders,
    _ints,
    _joint_angles,
    _one_or_many,
)
from drake_hand.errors import InputError
from drake_hand.output import write_csv_atomic
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import load_finger
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver, check_rest_state
from drake_hand.physics.simulation.sap import SimulationSettings, simulate
from drake_hand.physics.statics.closed_form import contact_forces, sort_contacts
from drake_hand.physics.statics.drake_statics import DrakeStatics
from drake_hand.physics.statics.equilibrium import FRICTION_MODES, solve_equilibrium
from drake_hand.studies.crosscheck import cross_check
from drake_hand.studies.progress import timed_part

# -- describe -----------------------------------------------------------------------------------


def describe(args: argparse.Namespace) -> dict:
    """The model's joints, tendon routing, springs and phalanges."""
    return describe_finger(load_finger(args.model))


def _show_describe(payload: dict) -> None:
    print(f"model: {payload['model']}")
    print(f"{'joint':>5} {'name':<10} {'l [mm]':>7} {'r [mm]':>7} {'k [Nm/rad]':>11} {'elastic':>8}")
    for joint in payload["joints"]:
        print(
            f"{joint['index']:>5} {joint['name']:<10} {joint['link_length_m'] * 1e3:>7.2f} "
            f"{joint['pulley_radius_m'] * 1e3:>7.2f} {joint['stiffness_Nm_per_rad']:>11.4f} "
            f"{'yes' if joint['elastic'] else 'no':>8}"
        )
    for name, links in payload["phalanges"].items():
        print(f"{name} phalanx: links {', '.join(map(str, links))}")


register(Command("describe", "joints, pulleys, springs and phalanges of a finger model", describe,
                 show=_show_describe))


# -- forces -------------------------------------------------------------------------------------


def forces(args: argparse.Namespace) -> dict:
    """Contact forces at a given configuration, closed form or Drake statics."""
    finger, q = _joint_angles(args)
    contact_at = _one_or_many(args.contact_at)
    reduction: str | list[int] = args.active_joints if args.active_joints is not None else args.reduction
    for name, value in (("--mu", args.mu), ("--eta", args.eta)):
        if len(value) not in (1, len(args.contacts)):
            raise InputError(f"{name} takes one value or one per contact ({len(args.contacts)})")
    common = dict(contact_at=contact_at, mu=_one_or_many(args.mu), eta=_one_or_many(args.eta),
                  reduction=reduction, on_surface=args.on_surface)
    if args.method == "closed-form":
        if args.friction != "fixed":
            raise InputError(
                "the closed form uses the article's fixed ratios f_t = mu f, tau = eta f (Eq. 3-4): "
                "use --method drake for --friction cone"
            )
        result = contact_forces(finger, q, args.contacts, args.tendon, **common)
        margin, locked = float(result.margin_N), None
    else:
        result = DrakeStatics(finger).solve(q, args.contacts, args.tendon, friction=args.friction, **common)
        margin, locked = result.margin_N, result.locked_torques_Nm
    at_sorted = sort_contacts(finger, args.contacts, contact_at)[1]
    payload = {
        "method": args.method,
        "model": finger.model,
        "q_rad": [float(v) for v in q],
        "tendon_N": float(args.tendon),
        "friction": args.friction,
        "reduction": args.reduction if args.active_joints is None else "explicit",
        "active_joints": list(result.active_joints),
        "contacts": [
            {
                "link": link,
                "contact_at": float(np.broadcast_to(at_sorted, (len(result.contacts),))[j]),
                "normal_force_N": float(result.normal_N[j]),
                "tangential_force_N": float(result.tangential_N[j]),
                "rolling_moment_Nm": float(result.rolling_Nm[j]),
            }
            for j, link in enumerate(result.contacts)
        ],
        "stable": bool(result.stable),
        "margin_N": margin if math.isfinite(margin) else None,
        "margin_unbounded": not math.isfinite(margin),
    }
    if locked is not None:
        payload["locked_joint_torques_Nm"] = {str(k): v for k, v in locked.items()}
    return payload


def _forces_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--q", type=_floats, required=True, metavar="Q1,..,Qn",
                        help="joint angles in rad, joint 1 (MCP) first")
    parser.add_argument("--contacts", type=_ints, required=True, metavar="LINKS",
                        help="contact links, 1-based, e.g. 2,6,7")
    parser.add_argument("--tendon", type=float, required=True, metavar="T", help="tendon tension in N (>= 0)")
    parser.add_argument("--contact-at", type=_floats, default=[0.5], metavar="FRACTIONS",
                        help="contact position on each contact link as a fraction of its length "
                             "(one for all, or one per contact; default 0.5 = mid-link)")
    parser.add_argument("--mu", type=_floats, default=[0.0], help="friction ratio f_t = mu f (default 0)")
    parser.add_argument("--eta", type=_floats, default=[0.0], help="rolling ratio tau = eta f, in m (default 0)")
    _add_reduction(parser, help_text="which joint equations to keep for a contact subset: elastic (default: the "
                                     "elastic joint of each contacted phalanx) or contact (the joint of each "
                                     "contact link)")
    parser.add_argument("--active-joints", type=_ints, default=None, metavar="JOINTS",
                        help="explicit kept joint equations (overrides --reduction), e.g. 1,5,7")
    parser.add_argument("--method", choices=METHODS, default="closed-form",
                        help="closed-form (the article's Eq. 6-11) or drake (MultibodyPlant statics)")
    parser.add_argument("--friction", choices=FRICTION_MODES, default="fixed",
                        help="fixed ratios (the article) or friction cones |f_t| <= mu f (drake only)")
    parser.add_argument("--on-surface", action="store_true",
                        help="contacts on the palmar face (the model's surface offsets) instead of the link axis")


def _show_forces(payload: dict) -> None:
    print(
        f"method {payload['method']}, friction {payload['friction']}, T = {payload['tendon_N']} N, "
        f"kept joints {payload['active_joints']}"
    )
    print(f"{'link':>4} {'f [N]':>10} {'f_t [N]':>10} {'tau [Nm]':>11}")
    for contact in payload["contacts"]:
        print(
            f"{contact['link']:>4} {contact['normal_force_N']:>10.4f} "
            f"{contact['tangential_force_N']:>10.4f} {contact['rolling_moment_Nm']:>11.2e}"
        )
    verdict = "stable (every contact pressed)" if payload["stable"] else "NOT stable (a contact would separate)"
    margin = "unbounded (the cones admit any squeeze)" if payload["margin_unbounded"] \
        else f"{payload['margin_N']:.4f} N"
    print(f"{verdict}; margin {margin}")


register(Command("forces", "contact forces at a configuration (closed form or Drake statics)", forces,
                 arguments=_forces_arguments, show=_show_forces))


# -- crosscheck ---------------------------------------------------------------------------------


def crosscheck(args: argparse.Namespace) -> dict:
    """Closed form vs Drake statics for every one-contact-per-phalanx set and all links, both reductions."""
    finger = load_finger(args.model)
    for name in ("tendon", "mu", "eta"):
        value = getattr(args, name)
        if not math.isfinite(value) or value < 0:
            raise InputError(f"--{name} must be finite and >= 0, got {value}")
    rows = cross_check(finger, samples=args.samples, tendon_N=args.tendon, mu=args.mu, eta=args.eta,
                       seed=args.seed)
    table = [{**dataclasses.asdict(row), "contacts": list(row.contacts)} for row in rows]
    if args.csv:
        write_csv_atomic(args.csv, [{**row, "contacts": " ".join(map(str, row["contacts"]))} for row in table])
    return {
        "model": finger.model,
        "tendon_N": args.tendon,
        "mu": args.mu,
        "eta": args.eta,
        "samples_per_set": args.samples,
        "rows": table,
        "max_rel_difference": max(row.max_rel_difference for row in rows),
        "all_verdicts_agree": all(row.verdicts_agree == row.samples for row in rows),
    }


def _crosscheck_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--samples", type=int, default=50, help="random configurations per contact set (default 50)")
    parser.add_argument("--tendon", type=float, default=5.0, help="tendon tension in N (default 5)")
    parser.add_argument("--mu", type=float, default=0.1, help="friction ratio (default 0.1)")
    parser.add_argument("--eta", type=float, default=0.001, help="rolling ratio in m (default 0.001)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--csv", default=None, metavar="FILE", help="also write the table as CSV")


def _show_crosscheck(payload: dict) -> None:
    print(f"closed form vs Drake statics, T = {payload['tendon_N']} N, mu = {payload['mu']}, "
          f"eta = {payload['eta']}, {payload['samples_per_set']} random configurations per row")
    print(f"{'contacts':<16} {'reduction':<9} {'max |df| [N]':>13} {'max rel':>9} {'verdicts':>9} "
          f"{'stable':>7} {'closed [us]':>12} {'drake [ms]':>11}")
    for row in payload["rows"]:
        print(f"{','.join(map(str, row['contacts'])):<16} {row['reduction']:<9} "
              f"{row['max_abs_difference_N']:>13.2e} {row['max_rel_difference']:>9.1e} "
              f"{row['verdicts_agree']:>4}/{row['samples']:<4} {row['stable_samples']:>7} "
              f"{row['closed_form_us_per_config']:>12.2f} {row['drake_ms_per_solve']:>11.3f}")
    agree = "all verdicts agree" if payload["all_verdicts_agree"] else "SOME VERDICTS DIFFER"
    print(f"largest relative difference {payload['max_rel_difference']:.2e}; {agree}")


register(Command("crosscheck", "agreement table: closed form vs Drake statics on random configurations",
                 crosscheck, arguments=_crosscheck_arguments, show=_show_crosscheck, outputs=(("csv", "file"),)))


# -- equilibrium and simulate -------------------------------------------------------------------


def _objects_dict(objects) -> dict:
    """The objects of a closing command's JSON: the finger plane's cylinders, and objects of other shapes."""
    return {"cylinders": [c.as_dict() for c in objects if isinstance(c, Cylinder)],
            "objects": [c.as_dict() for c in objects if not isinstance(c, Cylinder)]}


def equilibrium(args: argparse.Namespace) -> dict:
    """The equilibrium a finger closing on fixed cylinders reaches (tendon ramped from 0)."""
    if args.friction == "cone":
        return _coulomb_closing(args)
    if args.object is not None:
        if args.mu:
            raise InputError("--object with friction needs --friction cone (the fixed ratio's equilibrium solver "
                             "takes cylinders)")
        return _coulomb_closing(args)   # frictionless: the contact solver's rest state is the equilibrium
    finger = load_finger(args.model)
    cylinders = _cylinders(args, required="equilibrium", shapes_for="equilibrium")
    _check_reach(finger, cylinders)
    if args.eta:
        raise InputError("--eta (rolling resistance) needs --friction cone, the quasi-static Coulomb closing")
    result = solve_equilibrium(finger, cylinders, args.tendon, mu=args.mu, friction=args.friction,
                               gravity=args.gravity, solver=args.solver, tendon_steps=args.tendon_steps or 10)
    return {**result.as_dict(), **_objects_dict(cylinders)}


def _coulomb_closing(args: argparse.Namespace) -> dict:
    """--friction cone: the quasi-static closing with Coulomb friction (drake_hand.physics.quasistatic.finger)."""
    if args.tendon_steps is not None and args.tendon_steps < 1:
        raise InputError(f"--tendon-steps must be >= 1, got {args.tendon_steps}")
    # Given steps: that ramp once (unless --tolerance asks for refinement); default: refined until converged.
    tolerance = args.tolerance if args.tolerance is not None else (None if args.tendon_steps else 0.01)
    parameters = QuasistaticParameters(mu=args.mu, eta_m=args.eta, gravity=args.gravity, tolerance=tolerance,
                                       **({"steps": args.tendon_steps} if args.tendon_steps else {}))
    cylinders = _cylinders(args, required="equilibrium", shapes_for="equilibrium")
    _check_reach(load_finger(args.model), cylinders)
    solver = QuasistaticSolver(cylinders, parameters, model=args.model)
    result = solver.close(args.tendon)
    # The exact check's geometry is the finger plane's cylinders.
    check = check_rest_state(result, solver.cylinders, solver.finger) \
        if all(isinstance(c, Cylinder) for c in solver.cylinders) else None
    return {**result.as_dict(), **_objects_dict(solver.cylinders), "coulomb_check": check.as_dict() if check else None,
            "largest_violation": check.largest_violation if check else None}


def _equilibrium_arguments(parser: argparse.ArgumentParser) -> None:
    _add_objects(parser)
    parser.add_argument("--friction", choices=FRICTION_MODES, default="fixed",
                        help="fixed: the article's f_t = mu f along +x_j; cone: Coulomb friction |f_t| <= mu f, "
                             "the quasi-static closing (history-dependent)")
    parser.add_argument("--eta", type=float, default=0.0,
                        help="rolling resistance |tau| <= eta f, in m (--friction cone; default 0)")
    parser.add_argument("--solver", choices=("snopt", "ipopt"), default="snopt",
                        help="NLP solver of --friction fixed (default snopt)")
    parser.add_argument("--tendon-steps", type=int, default=None,
                        help="steps of the tendon ramp (default 10 fixed; cone: 20, doubled until converged)")
    parser.add_argument("--tolerance", type=float, default=None,
                        help="--friction cone: refine the ramp until doubling its steps moves no contact force by "
                             "more than this fraction of the largest (default 0.01 = 1 %%; with --tendon-steps "
                             "the ramp runs once unless this is given)")


def _show_rest(payload: dict, extra: str = "") -> None:
    """Where the finger came to rest on its objects (equilibrium or simulation)."""
    print("q [rad]: " + ", ".join(f"{v:.4f}" for v in payload["q_rad"]))
    if not payload["contacts"]:
        print("no contact: the finger closes freely (the object is out of reach)")
    print(f"{'link':>4} {'object':>6} {'f [N]':>9} {'f_t [N]':>9}  point [mm]")
    for contact in payload["contacts"]:
        x, y = (1e3 * v for v in contact["point_m"])
        mode = f"  {contact['mode']}" if contact.get("mode") else ""
        joint = f"  at the joint of links {contact['links'][0]}-{contact['links'][1]}" \
            if len(contact.get("links", ())) == 2 else ""
        print(f"{contact['link']:>4} {contact['object']:>6} {contact['normal_force_N']:>9.4f} "
              f"{contact['tangential_force_N']:>9.4f}  ({x:.2f}, {y:.2f}){mode}{joint}")
    for joint, torque in payload.get("limit_torque_Nm", {}).items():
        print(f"joint {joint} at a limit, limit torque {torque:.4g} N m")
    print(f"residual {payload['residual_Nm']:.2e} N m, solver {payload['solver']}{extra}")
    if payload.get("converged") is not None and payload.get("error_estimate_N") is not None:
        print(f"{'converged' if payload['converged'] else 'NOT converged'}: {payload['steps']} ramp steps, "
              f"the forces within {payload['error_estimate_N']:.1e} N of the run with half as many")
    if payload.get("largest_violation"):
        print("exact Coulomb check, largest violation: "
              + ", ".join(f"{value:.1e} {unit}" for unit, value in payload["largest_violation"].items()))


register(Command("equilibrium", "equilibrium of the finger closing on fixed cylinders", equilibrium,
                 arguments=_equilibrium_arguments, show=_show_rest))


def simulation(args: argparse.Namespace) -> dict:
    """Simulates the finger closing on fixed cylinders (Drake, SAP point contact) until at rest."""
    cylinders = _cylinders(args, required="simulate", shapes_for="simulate")
    _check_reach(load_finger(args.model), cylinders)
    settings = SimulationSettings(mu=args.mu, gravity=args.gravity, time_step_s=args.time_step,
                                  ramp_time_s=args.ramp_time, max_time_s=args.max_time)
    result = simulate(cylinders, args.tendon, settings, model=args.model)
    return {
        **result.as_dict(),
        **_objects_dict(cylinders),
        "settings": settings.as_dict(),
        "solver": f"drake discrete MultibodyPlant, SAP ({result.contact_approximation}), point contact, "
                  f"dt = {result.time_step_s:g} s",
    }


def _simulate_arguments(parser: argparse.ArgumentParser) -> None:
    _add_objects(parser)
    parser.add_argument("--time-step", type=float, default=None,
                        help="discrete time step in s (default 1e-3, 1e-4 with friction)")
    parser.add_argument("--ramp-time", type=float, default=0.5, help="tendon ramp duration in s (default 0.5)")
    parser.add_argument("--max-time", type=float, default=5.0, help="simulated time limit in s (default 5)")


register(Command("simulate", "simulate the finger closing on fixed cylinders until at rest", simulation,
                 arguments=_simulate_arguments,
                 show=lambda payload: _show_rest(
                     payload, f", settled: {payload['settled']} after {payload['sim_time_s']:.2f} s")))


# -- record and diagram -------------------------------------------------------------------------


def record_command(args: argparse.Namespace) -> dict:
    """A standalone HTML animation: the finger closing, the 8-set tour, or one configuration."""
    from drake_hand.studies import frames as sources
    from drake_hand.viz import recording

    finger = load_finger(args.model)
    if not str(args.out).endswith(".html"):
        raise InputError(f"--out must name an .html file, got {args.out}")
    cylinders: list = []
    if args.kind != "closing" and args.object is not None:
        raise InputError(f"record {args.kind} draws no object (its contacts come from the closed form on the "
                         "finger's links): --object is for record closing")
    if args.kind == "closing":
        cylinders = _cylinders(args, required="record closing", shapes_for="record closing")
        _check_reach(finger, cylinders)
        with timed_part(f"record closing: {args.frames} frames from the {args.source}"):
            frames = sources.closing_frames(finger, cylinders, args.tendon, frames=args.frames,
                                              source=args.source, friction=args.friction, mu=args.mu,
                                              eta_m=args.eta)
        friction = f", Coulomb friction mu = {args.mu:g}" if args.friction == "cone" else (
            f", fixed friction ratio {args.mu:g}" if args.mu else "")
        kinds = sorted({"cylinder" if isinstance(c, Cylinder) else c.kind for c in cylinders})
        title = (f"Finger closing on {len(cylinders)} {'/'.join(kinds)}(s) as the tendon ramps to {args.tendon:g} N "
                 f"({args.source}{friction})")
        legend = [_object_line(c) for c in cylinders]
    elif args.kind == "tour":
        with timed_part("record tour: the 8 three-contact sets"):
            frames, legend = sources.tour_frames(finger, args.tendon)
        title = f"The 8 three-contact sets at their most robust stable configuration, T = {args.tendon:g} N"
    else:
        if args.q is None or args.contacts is None:
            raise InputError("record configuration needs --q and --contacts")
        finger, q = _joint_angles(args)
        frames = sources.configuration_frames(finger, q, args.contacts, args.tendon,
                                                contact_at=_one_or_many(args.contact_at),
                                                reduction=args.reduction)
        legend = [f"{a.label}: {a.force_N:.3f} N" for a in frames[0].arrows]
        title = f"Configuration with contacts {args.contacts}, T = {args.tendon:g} N ({args.reduction})"
    page = recording.record(frames, cylinders, title=title, legend=legend, model=args.model,
                            pins=args.kind == "tour")
    return {"kind": args.kind, "out": recording.write_recording(args.out, page), "frames": len(frames),
            "title": title, **_objects_dict(cylinders)}


def _object_line(item) -> str:
    """One legend line of a placed object: its shape, sizes and centre (mm)."""
    if isinstance(item, Cylinder):
        return (f"cylinder D = {1e3 * item.diameter_m:.0f} mm at ({1e3 * item.center_m[0]:.1f}, "
                f"{1e3 * item.center_m[1]:.1f}) mm")
    sizes = ", ".join(f"{key[:-2]} {1e3 * value:.1f} mm" for key, value in item.shape.sizes().items()
                      if key.endswith("_m") and isinstance(value, float))
    where = ", ".join(f"{1e3 * v:.1f}" for v in item.p_WO)
    return f"{item.kind} ({sizes or item.shape.sizes().get('path', '')}) centred at ({where}) mm"


def _record_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("kind", choices=("closing", "tour", "configuration"),
                        help="closing: on a cylinder as the tendon ramps; tour: the 8 three-contact sets; "
                             "configuration: --q with --contacts")
    parser.add_argument("--out", required=True, metavar="FILE.html", help="the HTML file to write")
    _add_objects(parser, physics=False)
    parser.add_argument("--source", choices=("equilibrium", "simulation"), default="equilibrium",
                        help="closing from the quasi-static equilibrium (default) or the simulation")
    parser.add_argument("--frames", type=int, default=40, help="frames of the closing animation (default 40)")
    _add_friction(parser)
    parser.add_argument("--q", type=_floats, default=None, metavar="Q1,..,Qn", help="configuration (rad)")
    parser.add_argument("--contacts", type=_ints, default=None, metavar="LINKS", help="contact links")
    parser.add_argument("--contact-at", type=_floats, default=[0.5], metavar="FRACTIONS",
                        help="contact positions along the contact links (default 0.5)")
    _add_reduction(parser)


register(Command("record", "standalone HTML animation (Meshcat) of the finger and its forces", record_command,
                 arguments=_record_arguments, outputs=(("out", "file"),)))


def diagram_command(args: argparse.Namespace) -> dict:
    """The Drake system diagram (plant, scene graph, tendon source, visualizer) as SVG."""
    from drake_hand.viz.diagram import write_diagram

    result = write_diagram(args.out, _cylinders(args, shapes_for="diagram"), args.tendon, model=args.model)
    if result["message"]:
        sys.stderr.write(f"{PROGRAM}: {result['message']}\n")
    return result


def _diagram_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, metavar="FILE.svg", help="the SVG file to write")
    _add_objects(parser, physics=False)


register(Command("diagram", "the Drake system diagram as SVG (graphviz)", diagram_command,
                 arguments=_diagram_arguments, outputs=(("out", "file"),)))


# -- explore ------------------------------------------------------------------------------------


def explore_command(args: argparse.Namespace) -> dict:
    """A live Meshcat viewer on localhost with sliders for the tendon force, μ and the cylinder's size
    and placement; each change re-solves the quasi-static closing and shows the finger, the object
    and the contact forces. Runs until Ctrl-C (or --duration)."""
    from drake_hand.explore import explore

    return explore(args.model, port=args.port, duration_s=args.duration)


def _explore_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", type=int, default=None,
                        help="the viewer's port on localhost (default: Drake's, 7000 or the next free one)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds (default: run until Ctrl-C)")


register(Command("explore", "a live Meshcat viewer with sliders (tendon, mu, object size and place)",
                 explore_command, arguments=_explore_arguments,
                 show=lambda payload: print(f"explore: {payload['solves']} solves at {payload['url']}")))


# -- the hand -----------------------------------------------------------------------------------

