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
import json
import math
import sys
from collections.abc import Sequence

from drake_hand.cli import finger, planning, studies  # noqa: F401  (each registers its commands)
from drake_hand.cli.base import (
    COMMANDS,
    Command,
    _Parser,
    check_arguments,
    register,
)
from drake_hand.cli.fem import FEM_COMMANDS
from drake_hand.cli.hand import HAND_COMMANDS
from drake_hand.cli.options import PROGRAM, _check_destination
from drake_hand.errors import DrakeHandError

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
