"""The ``drake-hand`` command: contact forces, equilibria, stable-contact studies, plans and
animations of a tendon-driven rigid-soft finger (run ``drake-hand COMMAND --help``).

Links and joints are numbered 1..n as in the article; all quantities are SI.
With ``--json`` stdout holds one JSON object and nothing else; logs and progress
go to stderr (a bar on a terminal, otherwise a line per finished part). Bad input,
including an output folder that cannot be written, exits with status 2 and one
line on stderr before any long computation starts.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform

from drake_hand.cli_base import (
    COMMANDS,
    Command,
    _add_engine,
    _executor,
    _floats,
    _Parser,
    _write_folder,
    check_arguments,
    describe_finger,
    register,
)
from drake_hand.cli_fem import FEM_COMMANDS
from drake_hand.cli_hand import HAND_COMMANDS
from drake_hand.errors import DrakeHandError, InputError
from drake_hand.output import contact_label, human_parameter, write_csv_atomic
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.contact import joint_contacts
from drake_hand.physics.geometry.objects import Cylinder, validate_cylinders
from drake_hand.physics.model.finger import Finger, load_finger, load_plant
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver, check_rest_state
from drake_hand.physics.simulation.sap import SimulationSettings, simulate
from drake_hand.physics.statics.closed_form import REDUCTIONS, contact_forces, sort_contacts
from drake_hand.physics.statics.drake_statics import DrakeStatics
from drake_hand.physics.statics.equilibrium import FRICTION_MODES, solve_equilibrium
from drake_hand.studies.crosscheck import cross_check
from drake_hand.studies.progress import timed_part
from drake_hand.studies.sweep import summary_rows, summary_table, tendon_sweep, write_sweep

PROGRAM = "drake-hand"
METHODS = ("closed-form", "drake")
# Joint angles are checked against the model's joint limits; where the model gives none, against
# |q| <= pi: every pose of a revolute hinge has an angle in [-pi, pi], and beyond half a turn a
# link would fold back through its neighbour, so a larger angle is a typing or unit error.
UNLIMITED_JOINT_BOUND_rad = math.pi


# -- the command table --------------------------------------------------------------------------


# -- argument types and shared option groups ------------------------------------------------------


def _ints(text: str) -> list[int]:
    try:
        return [int(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None


def _target(text: str):
    return "best" if text.strip().lower() == "best" else _ints(text)


def _reduction(text: str) -> str:
    if text not in REDUCTIONS:
        raise argparse.ArgumentTypeError(f"choose one of {', '.join(REDUCTIONS)}")
    return text


def _one_or_many(values: list[float]):
    """A per-contact option: one value for all contacts, or the list."""
    return values if len(values) != 1 else values[0]


def _add_objects(parser: argparse.ArgumentParser, physics: bool = True) -> None:
    """--diameter/--center or --cylinder (repeatable), --tendon; with ``physics`` also --mu and --gravity."""
    parser.add_argument("--diameter", type=float, default=None, metavar="D", help="cylinder diameter in m")
    parser.add_argument("--center", type=_floats, default=None, metavar="X,Y",
                        help="cylinder centre in m, finger base frame (x along the finger, y toward the palm)")
    parser.add_argument("--cylinder", type=_floats, action="append", metavar="D,X,Y",
                        help="another cylinder (repeatable)")
    parser.add_argument("--object", default=None, metavar="KIND,SIZES",
                        help="an object of another shape, centred at --center X,Y[,Z]: sphere,D | box,X,Y,Z | "
                             "capsule,D,L | cylinder,D[,L] (axis along z) | mesh,PATH[,SCALE] (a convex OBJ, e.g. "
                             "package://drake_hand/objects/mug.obj); sizes in m")
    parser.add_argument("--tendon", type=float, default=5.0, metavar="T", help="tendon tension in N (default 5)")
    if physics:
        parser.add_argument("--mu", type=float, default=0.0, help="friction coefficient (default 0)")
        parser.add_argument("--gravity", action="store_true",
                            help="gravity along -y (palm up), in the finger plane")


def _cylinders(args: argparse.Namespace, required: str | None = None, *, shapes_for: str | None = None) -> list:
    """The cylinders of --diameter/--center and --cylinder, or the --object of another shape where the
    command (``shapes_for`` names it) takes one; ``required`` names the command that needs at least one
    object (it refuses none, instead of closing on nothing)."""
    cylinders = []
    if getattr(args, "object", None) is not None and shapes_for is None:
        raise InputError("--object is taken by equilibrium, simulate, diagram, record closing, placement and hand "
                         "grasp; this command takes cylinders: --diameter D --center x,y or --cylinder D,x,y (m)")
    if getattr(args, "object", None) is not None:
        if args.diameter is not None:
            raise InputError("--object gives the object's size: drop --diameter")
        if args.center is None or len(args.center) not in (2, 3):
            raise InputError("--object needs --center x,y[,z] (m, finger base frame)")
        center = [*args.center, 0.0][:3]
        # A fixed object: its mass does not enter (the simulation's and the closing's objects are held).
        cylinders.append(shapes.GraspObject(shapes.parse_object(args.object), RigidTransform(center), 0.2))
    elif args.diameter is not None or args.center is not None:
        if args.diameter is None or args.center is None or len(args.center) != 2:
            raise InputError("give both --diameter D and --center x,y (m), or use --cylinder D,x,y")
        cylinders.append(Cylinder(args.diameter, (args.center[0], args.center[1])))
    for values in args.cylinder or []:
        if len(values) != 3:
            raise InputError(f"--cylinder takes D,x,y in m, got {values}")
        cylinders.append(Cylinder(values[0], (values[1], values[2])))
    if required and not cylinders:
        raise InputError(f"{required} needs an object: --diameter D --center x,y or --cylinder D,x,y (m)")
    return cylinders


def _check_reach(finger: Finger, cylinders: Sequence[Cylinder]) -> None:
    """Refuses objects no pose of the finger can touch: every point of the finger lies within
    its reach sum(l_j) + max(d_j) of joint 1 (the base frame's origin)."""
    reach_m = float(np.sum(finger.link_lengths_m) + np.max(finger.contact_surface_offset_m))
    for index, cylinder in enumerate(cylinders):
        if isinstance(cylinder, shapes.GraspObject):
            distance_m = float(np.hypot(*cylinder.p_WO[:2])) - cylinder.shape.bounding_radius_m
        else:
            distance_m = float(np.hypot(*cylinder.center_m)) - cylinder.radius_m
        if distance_m > reach_m:
            raise InputError(f"cylinder {index + 1} is out of reach: its surface is {1e3 * distance_m:.0f} mm from "
                             f"the finger's base, the finger reaches {1e3 * reach_m:.0f} mm (positions are in m)")


def _add_friction(parser: argparse.ArgumentParser) -> None:
    """--friction fixed|cone, --mu, --eta of the closings (cone: the quasi-static Coulomb closing)."""
    parser.add_argument("--friction", choices=FRICTION_MODES, default="fixed",
                        help="fixed: the article's f_t = mu f (mu 0: frictionless, the default); cone: Coulomb "
                             "friction |f_t| <= mu f, the quasi-static closing")
    parser.add_argument("--mu", type=float, default=0.0, help="friction coefficient (default 0)")
    parser.add_argument("--eta", type=float, default=0.0,
                        help="rolling resistance |tau| <= eta f, in m (--friction cone; default 0)")


def _add_reduction(parser: argparse.ArgumentParser, default: str = "elastic", help_text: str | None = None) -> None:
    parser.add_argument("--reduction", type=_reduction, default=default,
                        help=help_text or f"{default} (default) or {'contact' if default == 'elastic' else 'elastic'}")


def _check_destination(option: str, path: str, kind: str) -> None:
    """Refuses, before any work, a destination ``path`` (kind "folder" or "file") that cannot be written."""
    target = Path(path)
    if kind == "file" and target.is_dir():
        raise InputError(f"{option} {path} is a folder: name the file to write")
    folder = target if kind == "folder" else target.parent
    existing = folder
    while not existing.exists():  # the nearest existing folder, where the missing ones are created
        existing = existing.parent
    if not existing.is_dir():
        if existing == target:
            raise InputError(f"{option} {path} exists and is not a folder; choose another {option}")
        missing = "" if existing == folder else f", so the folder {folder} cannot be created"
        raise InputError(f"{option} {path}: {existing} is a file, not a folder{missing}; choose another {option}")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{option} {path}: no permission to write in {existing}; choose another {option}")
    try:  # the permission bits do not tell everything (root, read-only or special file systems): try it
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as error:
        raise InputError(f"{option} {path}: cannot write in {existing} ({error.strerror or error}); "
                         f"choose another {option}") from None


def _joint_angles(args: argparse.Namespace) -> tuple[Finger, np.ndarray]:
    """The model's finger and ``--q``, checked: one finite angle per joint within the joint's limits
    (the model's, or |q| <= `UNLIMITED_JOINT_BOUND_rad` where the model gives none)."""
    plant, finger = load_plant(args.model)
    q = np.asarray(args.q, dtype=float)
    if q.shape != (finger.num_links,):
        raise InputError(f"--q needs {finger.num_links} joint angles (rad), got {len(q)}")
    for index, name in enumerate(finger.joint_names):
        if not math.isfinite(q[index]):
            raise InputError(f"--q: joint {index + 1} angle is not a finite number (NaN or infinity); "
                             "give angles in rad")
        joint = plant.GetJointByName(name)
        limits = []
        for limit, default in ((joint.position_lower_limits()[0], -UNLIMITED_JOINT_BOUND_rad),
                               (joint.position_upper_limits()[0], UNLIMITED_JOINT_BOUND_rad)):
            limits.append((float(limit), "the model's joint limit") if math.isfinite(limit)
                          else (default, "half a turn, the bound of a joint without limits"))
        (lower, lower_source), (upper, upper_source) = limits
        if not lower <= q[index] <= upper:
            bound, source = ((lower, lower_source) if q[index] < lower else (upper, upper_source))
            raise InputError(f"--q: joint {index + 1} ({name}) angle {q[index]:.6g} rad is beyond "
                             f"{bound:.6g} rad ({source}); give angles in rad within [{lower:.4g}, {upper:.4g}]")
    return finger, q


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
        "joint_contacts": joint_contacts(result.contacts),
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


# -- plan, design, identify: a result, its figure and its JSON in one folder ---------------------


def plan(args: argparse.Namespace) -> dict:
    """Where to place a cylinder so that the target contact set holds with the largest margin."""
    from drake_hand.optimization.planning import plan_placement
    from drake_hand.studies.figure_data import plan_rest_state
    from drake_hand.viz.plots import plot_plan

    finger = load_finger(args.model)
    box = None
    if args.box is not None:
        if len(args.box) != 4:
            raise InputError("--box takes x_min,x_max,y_min,y_max (m) of the cylinder centre")
        box = ((args.box[0], args.box[1]), (args.box[2], args.box[3]))
    result = plan_placement(finger, args.diameter, args.target, args.tendon, box=box, friction=args.friction,
                            mu=args.mu, eta_m=args.eta)  # progress lines per part
    return _write_folder(args.out, "plan", result.as_dict(),
                         lambda path: plot_plan(finger, result, plan_rest_state(finger, result), path))


def _plan_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--diameter", type=float, required=True, metavar="D", help="cylinder diameter in m")
    parser.add_argument("--target", type=_target, default=[2, 6, 7],
                        help="contact set, e.g. 2,6,7, or 'best' (default 2,6,7)")
    parser.add_argument("--tendon", type=float, default=5.0, help="tendon tension in N (default 5)")
    parser.add_argument("--box", type=_floats, default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                        help="search box of the cylinder centre in m (default: the placement-map range)")
    parser.add_argument("--out", default="out/plan", help="output folder (default out/plan)")
    _add_friction(parser)


def _show_plan(payload: dict) -> None:
    best = payload["placement"] or payload["best_found"]
    if payload["achievable"]:
        print(f"place the D = {1e3 * payload['diameter_m']:.0f} mm cylinder at "
              f"({1e3 * best['center_m'][0]:.2f}, {1e3 * best['center_m'][1]:.2f}) mm: contacts "
              f"{best['contacts']}, forces " + ", ".join(f"{f:.3f}" for f in best["forces_N"])
              + f" N; stays pressed down to T = {payload['min_tendon_N']:.2f} N")
    else:
        print(payload["message"])
    print(f"{payload['equilibrium_solves']} equilibrium solves, {payload['programs']} programs, "
          f"{payload['wall_time_s']:.1f} s; plot {payload['plot']}")


register(Command("plan", "where to place a cylinder so that a contact set holds best", plan,
                 arguments=_plan_arguments, show=_show_plan, outputs=(("out", "folder"),)))


def design(args: argparse.Namespace) -> dict:
    """Pulley radii and hinge stiffnesses that maximise the stable area of the chosen sets."""
    from drake_hand.optimization.design import Bounds, design_finger
    from drake_hand.studies.figure_data import design_regions
    from drake_hand.viz.plots import plot_design

    finger = load_finger(args.model)
    for name in ("radius_bounds", "stiffness_bounds"):
        if len(getattr(args, name)) != 2:
            raise InputError(f"--{name.replace('_', '-')} takes lower,upper")
    bounds = Bounds(tuple(args.radius_bounds), tuple(args.stiffness_bounds))
    sets = [tuple(s) for s in args.sets] if args.sets else [(2, 6, 7)]
    with _executor(args) as executor:  # a progress line per start
        result = design_finger(finger, sets=sets, weights=args.weights, tendon_N=args.tendon, bounds=bounds,
                               starts=args.starts, reduction=args.reduction, executor=executor)
    return _write_folder(args.out, "design", result.as_dict(),
                         lambda path: plot_design(result, design_regions(result), path))


def _design_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sets", type=_ints, action="append", metavar="A,B,7",
                        help="contact set to enlarge (repeatable; default 2,6,7)")
    parser.add_argument("--weights", type=_floats, default=None, help="one weight per --sets (default equal)")
    parser.add_argument("--tendon", type=float, default=5.0, help="tendon tension in N (default 5)")
    _add_reduction(parser)
    parser.add_argument("--radius-bounds", type=_floats, default=[0.002, 0.009], help="pulley radius bounds in m")
    parser.add_argument("--stiffness-bounds", type=_floats, default=[0.01, 0.1],
                        help="elastic-joint stiffness bounds in N m/rad")
    parser.add_argument("--starts", type=int, default=4, help="multi-start count (default 4)")
    parser.add_argument("--out", default="out/design", help="output folder (default out/design)")
    _add_engine(parser)


def _show_design(payload: dict) -> None:
    print(f"stable area {payload['area_before']:.4g} -> {payload['area_after']:.4g} {payload['area_units']}")
    for parameter in payload["parameters"]:
        print(f"  {parameter['name']:<16} {parameter['before']:.4g} -> {parameter['after']:.4g}")
    print("starts: " + ", ".join(f"{s['from']} {s['area']:.4g}" for s in payload["starts"]))
    print(f"plot {payload['plot']}")


register(Command("design", "pulley radii and hinge stiffnesses that enlarge the stable region", design,
                 arguments=_design_arguments, show=_show_design, outputs=(("out", "folder"),)))


def identify_command(args: argparse.Namespace) -> dict:
    """Least-squares fit of pulley radii, stiffnesses or contact positions to measured forces."""
    from drake_hand.optimization.identification import ARTICLE_DATA, Measurement, identify, read_measurements
    from drake_hand.viz.plots import plot_fit

    finger = load_finger(args.model)
    if (args.data is None) == (not args.article):
        raise InputError("give --data FILE.csv (columns link, tendon_N, force_N[, tendon_onset_N]) or --article")
    data = [Measurement(*row) for row in ARTICLE_DATA] if args.article else read_measurements(args.data, args.onset)
    fit = identify(finger, data, fit=tuple(args.fit.split(",")), reduction=args.reduction)
    return _write_folder(args.out, "identify", fit.as_dict(), lambda path: plot_fit(
        fit, data, path, data_label="the article's Sec. 4.1 force [N]" if args.article else "measured force [N]"))


def _identify_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", default=None, metavar="FILE.csv",
                        help="measurements: columns link, tendon_N, force_N[, tendon_onset_N]")
    parser.add_argument("--article", action="store_true", help="use the article's Sec. 4.1 numbers as data")
    parser.add_argument("--onset", type=float, default=None, help="onset tension in N for rows without one")
    parser.add_argument("--fit", default="radii", help="parameter groups: radii,stiffness,positions (default radii)")
    _add_reduction(parser, default="contact",
                   help_text="the model's reduction: contact (the article's, default) or elastic")
    parser.add_argument("--out", default="out/identify", help="output folder (default out/identify)")


def _show_identify(payload: dict) -> None:
    for parameter in payload["parameters"]:
        error = "not identifiable from these data (model value kept)" if not parameter["identifiable"] \
            else "(exact fit: no data left for an uncertainty)" if payload["exact_fit"] \
            else "± " + human_parameter(parameter["name"], parameter["standard_error"]).split(" = ")[1]
        print(f"  {human_parameter(parameter['name'], parameter['value']):<28} {error}")
    print(f"RMS residual {payload['rms_N']:.3g} N; plot {payload['plot']}")


register(Command("identify", "fit finger parameters to measured contact forces", identify_command,
                 arguments=_identify_arguments, show=_show_identify, outputs=(("out", "folder"),)))


# -- placement: one object-placement map ---------------------------------------------------------

# Centres per axis of a map over --box without --grid.
PLACEMENT_GRID_POINTS = 21


def placement_command(args: argparse.Namespace) -> dict:
    """The object-placement map of one cylinder: at each centre of a grid, the contact set the finger
    closing from open reaches, its forces, and whether every phalanx holds a pressed contact (stable).
    Without --grid and --box: the study's grid (2.5 mm in x, 1 mm in y). An interrupted run resumes."""
    from drake_hand.studies.placement import box_grid, default_grid, placement_map, placement_stem, placement_summary
    from drake_hand.viz.plots import plot_placement

    finger = load_finger(args.model)
    if (args.diameter is None) == (args.object is None):
        raise InputError("placement needs one object: --diameter D (a cylinder) or --object KIND,SIZES (m)")
    if args.object is not None and args.mu is not None and args.friction != "cone":
        raise InputError("--object with --mu needs --friction cone (the fixed ratio's equilibrium solver takes "
                         "cylinders)")
    if args.box is not None and len(args.box) != 4:
        raise InputError("--box takes x_min,x_max,y_min,y_max (m) of the object's centre")
    if args.grid is None and args.box is None:
        grid = default_grid(args.diameter, object_text=args.object)
    else:
        box = None if args.box is None else ((args.box[0], args.box[1]), (args.box[2], args.box[3]))
        grid = box_grid(finger, args.diameter, box, PLACEMENT_GRID_POINTS if args.grid is None else args.grid,
                        object_text=args.object)
    _check_some_placement_valid(finger, grid)
    with _executor(args) as executor:
        points = placement_map(finger, grid, args.tendon, args.out, mu=args.mu, friction=args.friction,
                               executor=executor)
        engine = executor.name
    stem = placement_stem(grid.diameter_m, args.mu, args.friction, grid.object_text)
    payload = {"model": finger.model, "engine": engine,
               **placement_summary(grid, points, args.tendon, args.mu, args.friction),
               "csv": str(Path(args.out) / f"{stem}.csv")}
    return _write_folder(args.out, stem, payload,
                         lambda path: plot_placement(grid, points, args.tendon, path))


def _check_some_placement_valid(finger: Finger, grid) -> None:
    """Refuses a map none of whose cells is a valid placement within reach (each would only repeat
    why), before any work."""
    first_error = None
    for height in grid.height_m:
        for x in grid.x_m:
            try:
                placed = grid.placed(grid.center(finger, x, height))
                # Another shape is checked against the open finger by the closing itself, cell by cell.
                cylinders = validate_cylinders(finger, [placed]) if isinstance(placed, Cylinder) else [placed]
                _check_reach(finger, cylinders)
                return
            except InputError as error:
                first_error = first_error or error
    raise InputError(f"no cell of the map is a valid placement; the first: {first_error}")


def _placement_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--diameter", type=float, default=None, metavar="D", help="cylinder diameter in m")
    parser.add_argument("--object", default=None, metavar="KIND,SIZES",
                        help="an object of another shape instead of the cylinder, its centre moved over the grid: "
                             "sphere,D | box,X,Y,Z | capsule,D,L | cylinder,D[,L] (axis along z) | "
                             "mesh,PATH[,SCALE] (a convex OBJ); sizes in m")
    parser.add_argument("--grid", type=int, default=None, metavar="N",
                        help=f"N x N centres over the box (default {PLACEMENT_GRID_POINTS} with --box)")
    parser.add_argument("--box", type=_floats, default=None, metavar="X0,X1,Y0,Y1",
                        help="range of the object's centre in m, finger base frame (default: the placement range)")
    parser.add_argument("--tendon", type=float, default=5.0, metavar="T", help="tendon tension in N (default 5)")
    parser.add_argument("--mu", type=float, default=None,
                        help="friction coefficient (default: none, the frictionless equilibrium)")
    parser.add_argument("--friction", choices=FRICTION_MODES, default="cone",
                        help="with --mu: cone (default), Coulomb friction |f_t| <= mu f, the quasi-static "
                             "closing; fixed, the article's f_t = mu f in the equilibrium solver")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (JSON, CSV, PNG)")
    _add_engine(parser)


def _show_placement(payload: dict) -> None:
    cells = payload["cells"]
    counts: dict[str, int] = {}
    for cell in cells:
        counts[cell["label"]] = counts.get(cell["label"], 0) + 1
    friction = payload.get("friction")
    friction = f"{friction['model']} friction, mu = {friction['mu']:g}" if friction else "no friction"
    placed = payload["object"]["text"] if payload.get("object") else f"D = {1e3 * payload['diameter_m']:g} mm"
    print(f"{placed}, T = {payload['tendon_N']:g} N, {friction}, {len(cells)} cells on {payload['engine']}")
    print("contact sets: " + ", ".join(f"{label} {count}" for label, count in
                                      sorted(counts.items(), key=lambda item: -item[1])))
    print(f"stable (a pressed contact on every phalanx): {sum(c['stable'] for c in cells)} cells")
    print(f"files: {payload['csv']}, {payload['plot']}")


register(Command("placement", "object-placement map of one cylinder or object (JSON, CSV, PNG)", placement_command,
                 arguments=_placement_arguments, show=_show_placement, outputs=(("out", "folder"),)))


# -- study and sweep-tendon ---------------------------------------------------------------------


def study(args: argparse.Namespace) -> dict:
    """The article's Sec. 4 study on the model, the placement maps and the cross-checks, as a report folder."""
    from drake_hand.report.study import StudySettings, run_study

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    settings = StudySettings.quick() if args.quick else StudySettings()
    settings = dataclasses.replace(settings, workers=args.workers, scheduler=args.scheduler)
    return run_study(load_finger(args.model), args.out, settings)


def _study_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="report", help="report folder (default report/)")
    parser.add_argument("--quick", action="store_true", help="small grids and samples: under a minute (CI)")
    _add_engine(parser)


def _show_study(payload: dict) -> None:
    print(f"report: {payload['report']} (and {payload['html']})")
    for name, rows in payload["ranking"].items():
        print(f"  {name}: " + " ".join(contact_label(c) for c, _, _ in rows))
    check = payload["reduction_check"]
    rates = {r: check[r]["agreement_rate"] for r in ("elastic", "contact")}
    print("  reduction check, agreement with the full equilibrium: "
          + ", ".join(f"{r} {'—' if v is None else f'{v:.0%}'}" for r, v in rates.items()))
    print("  timings: " + ", ".join(f"{k} {v:.1f}" for k, v in payload["timings_s"].items()))


register(Command("study", "the full study as a report folder (report.md, report.html, figures, data)", study,
                 arguments=_study_arguments, show=_show_study, outputs=(("out", "folder"),)))


def experiments(args: argparse.Namespace) -> dict:
    """The article's experiments (Sec. 5: Fig. 5, 7, 8) in simulation on a finger model, and the table of
    its claims (supported, contradicted or untestable, each with the number that decided it)."""
    from drake_hand.report.experiments import ExperimentSettings, run_experiments, summary
    from drake_hand.studies.experiments import check_diameters

    finger = load_finger(args.model)
    overrides = {"seed": args.seed}
    if args.random is not None:
        overrides["random_count"] = args.random
    if args.mu is not None:
        overrides["mu"] = args.mu
    if args.diameters is not None:
        overrides["diameters_m"] = check_diameters(finger, args.diameters)
    if args.workers is not None:
        overrides["workers"] = args.workers
    if args.scheduler is not None:
        overrides["scheduler"] = args.scheduler
    for name in ("random_count", "seed", "workers"):
        value = overrides.get(name)
        if value is not None and value < (0 if name == "seed" else 1):
            raise InputError(f"--{name.replace('_count', '').replace('_', '-')} must be >= "
                             f"{0 if name == 'seed' else 1}, got {value}")
    if "mu" in overrides and not (math.isfinite(overrides["mu"]) and overrides["mu"] >= 0):
        raise InputError(f"--mu must be a finite number >= 0, got {overrides['mu']}")
    settings = ExperimentSettings.quick(**overrides) if args.quick else ExperimentSettings(**overrides)
    return summary(run_experiments(finger, args.out, settings, progress=True))


def _experiments_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="out/experiments", help="output folder (default out/experiments)")
    parser.add_argument("--quick", action="store_true", help="small grids and two diameters (under a minute)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random placements (default 0)")
    parser.add_argument("--random", type=int, default=None, metavar="N",
                        help="random placements per diameter (default 20, quick 6)")
    parser.add_argument("--diameters", type=_floats, default=None, metavar="D1,D2,..",
                        help="cylinder diameters in m (default 0.05,0.06,0.07,0.084; quick 0.06,0.084)")
    parser.add_argument("--mu", type=float, default=None, help="rubber-pad friction (default 0.8)")
    _add_engine(parser)  # for Fig. 8


def _show_experiments(payload: dict) -> None:
    for claim in payload["claims"]:
        print(f"  §{claim['section']:<4} {claim['verdict']:<13} {claim['id']}: {claim['evidence']}")
    counts = payload["verdicts"]
    print(", ".join(f"{verdict}: {count}" for verdict, count in counts.items())
          + f"; report {payload['files']['markdown']} (and {payload['files']['html']})")


register(Command("experiments", "the article's experiments (Fig. 5, 7, 8) and the table of its claims", experiments,
                 arguments=_experiments_arguments, show=_show_experiments, outputs=(("out", "folder"),)))


def sweep_tendon(args: argparse.Namespace) -> dict:
    """The article's Fig. 3 study: contact force on each link against the tendon force."""
    from drake_hand.viz.plots import plot_sweep

    finger = load_finger(args.model)
    sweeps = tendon_sweep(finger, links=args.links, tendon_onset_N=args.onset, tendon_final_N=args.final,
                          points=args.points, diameter_m=args.diameter, friction=args.friction, mu=args.mu,
                          eta_m=args.eta)
    files = {**write_sweep(sweeps, args.out), "plot": plot_sweep(sweeps, Path(args.out) / "sweep.png")}
    rows = summary_rows(sweeps)
    return {"rows": rows, "files": {key: str(path) for key, path in files.items()}, "table": summary_table(rows)}


def _sweep_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="out/sweep_tendon", help="output folder (default out/sweep_tendon)")
    parser.add_argument("--links", type=_ints, default=None, help="links to sweep (default all)")
    parser.add_argument("--onset", type=float, default=3.5, help="tendon force at first contact in N (default 3.5)")
    parser.add_argument("--final", type=float, default=5.0, help="final tendon force in N (default 5)")
    parser.add_argument("--points", type=int, default=16, help="tendon steps (default 16)")
    parser.add_argument("--diameter", type=float, default=0.02,
                        help="cylinder diameter in m (default 0.02; reduced where it would touch early)")
    _add_friction(parser)


def _show_sweep(payload: dict) -> None:
    print(payload["table"], end="")
    print("files: " + ", ".join(payload["files"].values()))


register(Command("sweep-tendon", "contact force on each link against the tendon force (Fig. 3)", sweep_tendon,
                 arguments=_sweep_arguments, show=_show_sweep, outputs=(("out", "folder"),)))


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

register(Command("hand", "the whole hand: describe, grasp a cylinder, plan its placement, record",
                 run=None, subcommands=HAND_COMMANDS))
register(Command("fem", "soft segments in FEM: the PRB fit of one segment, the finger closing", run=None,
                 subcommands=FEM_COMMANDS))


# -- main ---------------------------------------------------------------------------------------


def _check_finite(value, path: str = "output") -> None:
    """No NaN or infinity ever reaches the output."""
    if isinstance(value, float) and not math.isfinite(value):
        raise DrakeHandError(f"internal error: {path} is {value}; please report this input")
    if isinstance(value, dict):
        for key, item in value.items():
            _check_finite(item, f"{path}.{key}")
    elif isinstance(value, list):
        for index, item in enumerate(value):
            _check_finite(item, f"{path}[{index}]")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROGRAM, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in COMMANDS.values():
        if command.subcommands:
            group = subparsers.add_parser(command.name, help=command.help, description=command.help)
            leaves = group.add_subparsers(dest="subcommand", required=True, parser_class=_Parser)
            for leaf in command.subcommands:
                _add_command(leaves, leaf)
        else:
            _add_command(subparsers, command)
    return parser


def _add_command(subparsers, command: Command) -> None:
    sub = subparsers.add_parser(command.name, help=command.help, description=command.run.__doc__)
    sub.set_defaults(command_spec=command)
    sub.add_argument("--model", default=command.model_default,
                     help=f"SDF URL or path (default {command.model_default})")
    sub.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    command.arguments(sub)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    command: Command = args.command_spec
    try:
        check_arguments(args)
        for option, kind in command.outputs:
            if getattr(args, option) is not None:
                _check_destination(f"--{option}", getattr(args, option), kind)
        payload = command.run(args)
        _check_finite(payload)
    except DrakeHandError as error:
        sys.stderr.write(f"{PROGRAM}: error: {error}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROGRAM}: interrupted; the finished cells of a placement map stay in its "
                         "partial file, and the same command resumes from them\n")
        return 130
    except OSError as error:  # a destination that failed after the checks (disk full, removed folder, ...)
        where = f" {error.filename}" if error.filename else ""
        sys.stderr.write(f"{PROGRAM}: error: cannot write{where}: {error.strerror or error}\n")
        return 2
    try:
        if args.json:
            json.dump(payload, sys.stdout, indent=2)
            sys.stdout.write("\n")
        else:
            command.show(payload)
        sys.stdout.flush()
    except BrokenPipeError:  # the reader (head, say) stopped early: not an error of ours
        sys.stderr.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
