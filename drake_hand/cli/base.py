"""The command table of ``drake-hand``: one `Command` per subcommand, shared by the command groups
(`drake_hand.cli.finger`, `planning`, `studies`, `hand`, `fem`) and the parser and ``main`` (`drake_hand.cli`)."""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path

from drake_hand.errors import InputError
from drake_hand.output import write_json_atomic
from drake_hand.physics.model.finger import DEFAULT_MODEL, Finger
from drake_hand.studies.executor import Executor, open_executor


def _show_items(payload: dict) -> None:
    """The default human output: ``key: value`` for every non-empty item, on one line."""
    print(", ".join(f"{key}: {value}" for key, value in payload.items() if value))


@dataclasses.dataclass(frozen=True)
class Command:
    """One subcommand of ``drake-hand``.

    Args:
        name: what the user types (``drake-hand NAME``).
        help: one line for ``drake-hand --help``.
        run: computes the command's result, the JSON object printed with ``--json``
            (its docstring is the command's description in ``drake-hand NAME --help``).
        arguments: adds the command's own options to its parser (``--model`` and ``--json``
            are added to every command).
        show: prints the result for people (without ``--json``).
        outputs: ``(option, kind)`` of every destination the command writes, kind
            "folder" or "file" (``("out", "folder")`` is ``--out``); each is checked before
            ``run`` starts, so a destination that cannot be written fails at once.
        model_default: the default of ``--model``.
        subcommands: a group's commands (``drake-hand hand grasp``); a group itself has no ``run``.
    """

    name: str
    help: str
    run: Callable[[argparse.Namespace], dict]
    arguments: Callable[[argparse.ArgumentParser], None] = lambda parser: None
    show: Callable[[dict], None] = _show_items
    outputs: tuple[tuple[str, str], ...] = ()
    model_default: str = DEFAULT_MODEL
    subcommands: tuple[Command, ...] = ()


COMMANDS: dict[str, Command] = {}


def register(command: Command) -> Command:
    """Adds a command to ``drake-hand`` (in the order of ``--help``)."""
    if command.name in COMMANDS:
        raise ValueError(f"command {command.name!r} is registered twice")
    COMMANDS[command.name] = command
    return command


# A value that starts with a minus sign and a number ("-0.02,0.03", "-1e-3", "-inf"): argparse
# would take it for an option, since it only knows plain negative numbers such as "-2" or "-0.5".
_NEGATIVE_NUMBER = re.compile(r"-(\d|\.\d|inf|nan)", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr, status 2, and whose options
    take values that start with a minus sign (``--center -0.02,0.03`` as ``--center=-0.02,0.03``)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        sys.exit(2)

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        args = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(self._attach_negative_values(args), namespace)

    def _attach_negative_values(self, args: list[str]) -> list[str]:
        """``OPTION -NUMBER...`` -> ``OPTION=-NUMBER...`` for this parser's options that take one value."""
        takes_value = {option for action in self._actions if action.nargs is None
                       for option in action.option_strings}
        attached: list[str] = []
        index = 0
        while index < len(args):
            token = args[index]
            if token == "--":
                attached.extend(args[index:])
                break
            following = args[index + 1] if index + 1 < len(args) else ""
            if token in takes_value and _NEGATIVE_NUMBER.match(following):
                attached.append(f"{token}={following}")
                index += 2
            else:
                attached.append(token)
                index += 1
        return attached


def describe_finger(finger: Finger) -> dict:
    joints = [
        {
            "index": i + 1,
            "name": finger.joint_names[i],
            "link": finger.link_names[i],
            "link_length_m": float(finger.link_lengths_m[i]),
            "pulley_radius_m": float(finger.pulley_radii_m[i]),
            "stiffness_Nm_per_rad": float(finger.stiffness_Nm_per_rad[i]),
            "spring_reference_rad": float(finger.spring_reference_rad[i]),
            "elastic": bool(finger.elastic[i]),
            "contact_surface_offset_m": float(finger.contact_surface_offset_m[i]),
        }
        for i in range(finger.num_links)
    ]
    return {
        "model": finger.model,
        "joints": joints,
        "phalanges": {name: list(links) for name, links in finger.phalanges.items()},
    }


# -- the checks every command's arguments pass before it runs -----------------------------------

# Options that hold lengths in m, and the largest value that is not a unit mistake: a diameter of
# more than 2 m, or a position, pulley radius or threshold of more than 1 m, for a finger 0.12 m long
# and a hand 0.2 m wide, is a length given in mm (or cm).
LENGTH_OPTIONS_m = {"diameter": 2.0, "diameters": 2.0, "cylinder": 2.0, "center": 1.0, "box": 1.0, "axis": math.inf,
                    "length": 2.0, "held_displacement": 1.0, "eta": 1.0, "radius_bounds": 1.0}
# Sizes, masses and times that must be > 0 (a zero-size object or a zero time step is no problem to solve).
POSITIVE_OPTIONS = ("diameter", "diameters", "length", "mass", "held_displacement", "time_step", "max_time")
# Objects smaller than this are no grasp problem (and make the closings creep in steps of their size).
MIN_DIAMETER_m = 1e-3
# Counts and their smallest meaningful value.
COUNT_OPTIONS = {"grid": 1, "frames": 2, "samples": 1, "points": 2, "starts": 1, "random": 0, "tendon_steps": 1,
                 "workers": 1, "seed": 0}


def _option(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _numbers(value) -> list:
    """The numbers an argument holds: a number, a list of them (``--center``), a list of lists
    (``--cylinder`` repeated) or a per-name table (``--tendon index=10``)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return []
    if isinstance(value, (int, float)):
        return [value]
    if isinstance(value, dict):
        return [number for item in value.values() for number in _numbers(item)]
    if isinstance(value, (list, tuple)):
        return [number for item in value for number in _numbers(item)]
    return []


def check_arguments(args: argparse.Namespace) -> None:
    """Refuses, in one line and before any work, the mistakes a number can carry: NaN or infinity
    anywhere, a length given in mm where m is expected (the hint converts it), a size, mass or time
    <= 0, a count below its smallest meaningful value."""
    for dest, value in vars(args).items():
        if dest == "q":  # the joint angles: checked joint by joint, against the model's limits
            continue
        numbers = _numbers(value)
        for number in numbers:
            if isinstance(number, float) and not math.isfinite(number):
                raise InputError(f"{_option(dest)}: {number} is not a finite number (NaN or infinity); give a number"
                                 + (" in SI units" if dest in LENGTH_OPTIONS_m else ""))
        if dest in LENGTH_OPTIONS_m:
            for number in numbers:
                if abs(number) > LENGTH_OPTIONS_m[dest]:
                    raise InputError(f"{_option(dest)} {number:g}: lengths are in m (SI units) and "
                                     f"{abs(number):g} m is not a plausible one here; "
                                     f"{abs(number):g} mm is {abs(number) / 1000:g}")
        if dest in POSITIVE_OPTIONS:
            for number in numbers:
                if number <= 0:
                    unit = {"mass": "kg", "time_step": "s", "max_time": "s"}.get(dest, "m")
                    raise InputError(f"{_option(dest)} must be > 0 {unit}, got {number:g}")
                if dest in ("diameter", "diameters") and number < MIN_DIAMETER_m:
                    raise InputError(f"{_option(dest)} {number:g} m is below {1e3 * MIN_DIAMETER_m:g} mm, too small "
                                     f"an object (lengths are in m: 6 mm is 0.006)")
        if dest in COUNT_OPTIONS and isinstance(value, int) and not isinstance(value, bool):
            if value < COUNT_OPTIONS[dest]:
                raise InputError(f"{_option(dest)} must be >= {COUNT_OPTIONS[dest]}, got {value}")


# -- argument types and shared option groups ------------------------------------------------------


def _floats(text: str) -> list[float]:
    try:
        return [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _add_engine(parser: argparse.ArgumentParser) -> None:
    """--workers N (the local process pool, the default) or --scheduler ADDRESS (Dask)."""
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=int, default=None, metavar="N",
                        help="processes of the local pool (default: every core)")
    engine.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on a Dask cluster: a scheduler address (tcp://host:8786), or local:N for N "
                             "worker processes started for this run (needs pip install 'drake-hand[dask]')")


def _executor(args: argparse.Namespace) -> Executor:
    return open_executor(workers=args.workers, scheduler=args.scheduler)


def _write_folder(out: str, stem: str, payload: dict, draw: Callable[[Path], object]) -> dict:
    """The tail of the folder commands: ``OUT/STEM.png`` drawn by ``draw``, then ``OUT/STEM.json``
    holding ``payload`` with the figure's path (the JSON is the last file written)."""
    folder = Path(out)
    payload["plot"] = str(draw(folder / f"{stem}.png"))
    write_json_atomic(folder / f"{stem}.json", payload)
    return payload
