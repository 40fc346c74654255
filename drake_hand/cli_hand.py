"""``drake-hand hand ...``: the whole hand (four fingers and the thumb) grasping a cylinder.

Registered by `drake_hand.cli` as the command group ``hand``; the commands share its
`Command` table, its error handling and its ``--json`` output.
"""

from __future__ import annotations

import argparse

from drake_hand.cli_base import Command, describe_finger
from drake_hand.physics.hand_model import HAND_MODEL, load_hand


def hand_describe(args: argparse.Namespace) -> dict:
    """The hand's palm, digits (joints, tendon routing, springs, phalanges), servos and mass."""
    hand = load_hand(args.model)
    digits = []
    for digit in hand.digits:
        entry = {"name": digit.name, "instance": digit.instance, "tendon": digit.tendon,
                 **describe_finger(digit.finger),
                 "servos": [{"joint": s.joint, "stiffness_Nm_per_rad": s.stiffness_Nm_per_rad,
                             "command_rad": s.command_rad} for s in digit.servos]}
        entry.pop("model")
        digits.append(entry)
    return {"model": hand.model, "mass_kg": hand.mass_kg, "total_mass_kg": hand.total_mass_kg,
            "degrees_of_freedom": hand.num_joints,
            "palm_box_m": {axis: list(bounds) for axis, bounds in zip("xyz", hand.palm_box_m)},
            "digits": digits}


def _show_hand_describe(payload: dict) -> None:
    box = payload["palm_box_m"]
    size = " x ".join(f"{1e3 * (hi - lo):g}" for lo, hi in box.values())
    print(f"model: {payload['model']}: {payload['degrees_of_freedom']} joints, {1e3 * payload['mass_kg']:.0f} g, "
          f"palm {size} mm")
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


HAND_COMMANDS = (
    Command("describe", "palm, digits, tendons, springs and mass of the hand model", hand_describe,
            show=_show_hand_describe, model_default=HAND_MODEL),
)
