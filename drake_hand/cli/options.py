"""Argument types and option groups shared by the finger's commands."""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform

from drake_hand.cli.base import (
    _floats,
)
from drake_hand.errors import InputError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import Finger, load_plant
from drake_hand.physics.statics.closed_form import REDUCTIONS
from drake_hand.physics.statics.equilibrium import FRICTION_MODES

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


# The --object text's kinds (`drake_hand.physics.geometry.shapes.parse_object`), for the options' help.
OBJECT_KINDS = "sphere,D | box,X,Y,Z | capsule,D,L | cylinder,D[,L] (axis along z) | mesh,PATH[,SCALE] (a convex OBJ"


def _add_diameter_or_object(parser: argparse.ArgumentParser, centred: str) -> None:
    """--diameter D (the planar cylinder) or --object KIND,SIZES (another shape, its centre ``centred``)."""
    parser.add_argument("--diameter", type=float, default=None, metavar="D", help="cylinder diameter in m")
    parser.add_argument("--object", default=None, metavar="KIND,SIZES",
                        help=f"an object of another shape instead of the cylinder, {centred}: {OBJECT_KINDS}); "
                             "sizes in m")


def _one_object(args: argparse.Namespace, command: str) -> None:
    """Refuses none or both of --diameter and --object."""
    if (args.diameter is None) == (args.object is None):
        raise InputError(f"{command} needs one object: --diameter D (a cylinder) or --object KIND,SIZES (m)")


def _add_objects(parser: argparse.ArgumentParser, physics: bool = True) -> None:
    """--diameter/--center or --cylinder (repeatable), --tendon; with ``physics`` also --mu and --gravity."""
    parser.add_argument("--diameter", type=float, default=None, metavar="D", help="cylinder diameter in m")
    parser.add_argument("--center", type=_floats, default=None, metavar="X,Y",
                        help="cylinder centre in m, finger base frame (x along the finger, y toward the palm)")
    parser.add_argument("--cylinder", type=_floats, action="append", metavar="D,X,Y",
                        help="another cylinder (repeatable)")
    parser.add_argument("--object", default=None, metavar="KIND,SIZES",
                        help=f"an object of another shape, centred at --center X,Y[,Z]: {OBJECT_KINDS}, e.g. "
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
        raise InputError("--object is taken by equilibrium, simulate, diagram, record closing, placement, plan and "
                         "hand grasp; this command takes cylinders: --diameter D --center x,y or --cylinder D,x,y (m)")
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
