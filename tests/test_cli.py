"""The drake-hand command: JSON contracts, agreement of both methods, one-line errors."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import (
    THREE_CONTACT_SETS,
    closing_gaps,
    cylinder_in_closing_path,
    first_touch,
    kept_joints,
    reference_forces,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drake_hand.cli import build_parser, main

Q = "0.9,0.03,0.02,0.04,0.7,0.02,0.3"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def test_describe_json(capsys):
    data = run_json(capsys, "describe")
    assert data["model"] == "package://drake_hand/finger.sdf"
    assert [joint["index"] for joint in data["joints"]] == list(range(1, 8))
    keys = {"index", "name", "link_length_m", "pulley_radius_m", "stiffness_Nm_per_rad",
            "spring_reference_rad", "elastic", "contact_surface_offset_m"}
    assert all(keys <= set(joint) for joint in data["joints"])
    assert [j["elastic"] for j in data["joints"]] == [True, False, False, False, True, False, True]
    assert data["phalanges"] == {"proximal": [1, 2, 3, 4], "middle": [5, 6], "distal": [7]}


@pytest.mark.parametrize("reduction", ["elastic", "contact"])
@pytest.mark.parametrize("contacts", THREE_CONTACT_SETS)
def test_both_methods_give_the_same_numbers(capsys, finger, contacts, reduction):
    args = ["forces", "--q", Q, "--contacts", ",".join(map(str, contacts)), "--tendon", "5",
            "--contact-at", "0.3,0.6,0.8", "--mu", "0.1", "--eta", "0.001", "--reduction", reduction]
    closed = run_json(capsys, *args, "--method", "closed-form")
    drake = run_json(capsys, *args, "--method", "drake")
    kept = list(kept_joints(finger.phalanges, contacts, reduction, finger.num_links))  # from the grouping
    assert closed["active_joints"] == kept and drake["active_joints"] == kept
    assert closed["stable"] == drake["stable"]
    # rel 1e-9: two independent solves of a 3x3 system (cond up to ~1e3 here) printed as JSON floats;
    # a wrong kept joint or tendon force is O(1) off.
    assert closed["margin_N"] == pytest.approx(drake["margin_N"], rel=1e-9, abs=1e-12)
    for a, b in zip(closed["contacts"], drake["contacts"]):
        assert a["link"] == b["link"]
        for key in ("normal_force_N", "tangential_force_N", "rolling_moment_Nm"):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12)
    assert set(closed) >= {"method", "active_joints", "contacts", "stable", "margin_N"}


def test_forces_values_and_cone(capsys, finger):
    data = run_json(capsys, "forces", "--q", Q, "--contacts", "7", "--tendon", "5")
    # Single distal contact under 'elastic': f_7 = (T r_7 - k_7 (q_7 - q0_7)) / (l_7 / 2).
    q_7 = float(Q.split(",")[6])
    expected = (5 * finger.pulley_radii_m[6] - finger.stiffness_Nm_per_rad[6] * (q_7 - finger.spring_reference_rad[6])
                ) / (0.5 * finger.link_lengths_m[6])
    assert expected > 0  # the case is meant to be stable
    # rel 1e-12: one division, printed with repr precision; a wrong lever or torque is O(1) off.
    assert data["contacts"][0]["normal_force_N"] == pytest.approx(expected, rel=1e-12)
    assert data["stable"] is True and data["margin_N"] == pytest.approx(expected, rel=1e-12)
    cone = run_json(capsys, "forces", "--q", Q, "--contacts", "7", "--tendon", "5", "--method", "drake",
                    "--friction", "cone", "--mu", "0.2")
    assert cone["stable"] is True
    assert abs(cone["contacts"][0]["tangential_force_N"]) <= 0.2 * cone["contacts"][0]["normal_force_N"] + 1e-9


def test_negative_force_is_an_answer_not_an_error(capsys, finger):
    q = [0.5, 0.03, 0.03, 0.03, 0.6, 0.03, 0.4]
    expected = reference_forces(finger, q, (2, 6, 7), 5.0)
    assert np.any(expected < 0)  # a configuration where a contact would separate (the reference says)
    data = run_json(capsys, "forces", "--q", ",".join(map(str, q)), "--contacts", "2,6,7", "--tendon", "5")
    assert data["stable"] is False and data["margin_N"] < 0
    assert [c["normal_force_N"] < 0 for c in data["contacts"]] == list(expected < 0)


# J[2, 1] = l_2/2 + l_1 cos(q_2) = 0: the normal at mid-link 2 passes through O_1 (filled in per model).
SINGULAR_Q = "SINGULAR_Q"


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--contacts", "9"], "unknown link"),
        (["--contacts", "2", "--contact-at", "0"], "at its own joint"),
        (["--contacts", "2", "--contact-at", "1"], "the next joint"),
        (["--contacts", "2", "--q", SINGULAR_Q], "singular"),
        (["--contacts", "2", "--q", SINGULAR_Q, "--method", "drake"], "singular"),
        (["--contacts", "2,3,7"], "keeps one joint per phalanx"),
        (["--contacts", "2,6", "--active-joints", "1"], "exactly 2 active joints"),
        (["--contacts", "2", "--q", "nan,0,0,0,0,0,0"], "NaN"),
        (["--contacts", "2", "--q", "nan,0,0,0,0,0,0", "--method", "drake"], "NaN"),
        (["--contacts", "2", "--tendon", "-1"], "tendon cannot push"),
        (["--contacts", "2", "--tendon", "nan"], "tendon"),
        (["--contacts", "2", "--q", "0,0"], "needs 7 joint angles"),
        (["--contacts", "2", "--friction", "cone"], "use --method drake"),
        (["--contacts", "2", "--model", "/nonexistent/finger.sdf"], "not found"),
        (["--contacts", "2", "--reduction", "best"], "choose one of"),
        (["--contacts", "two"], "comma-separated integers"),
    ],
)
def test_bad_input_is_one_line_and_status_2(capsys, finger, extra, message):
    q_2 = float(np.arccos(-0.5 * finger.link_lengths_m[1] / finger.link_lengths_m[0]))
    extra = [f"0,{q_2!r},0,0,0,0,0" if item == SINGULAR_Q else item for item in extra]
    argv = ["forces", "--q", Q, "--tendon", "5", *extra, "--json"]
    # Later options win in argparse, so extra can override --q and --tendon.
    try:
        code = main(argv)
    except SystemExit as usage_error:  # argparse's own checks
        code = usage_error.code
    assert code == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], err
    assert "Traceback" not in err and "nan" not in out


def test_console_script_json_is_pure(tmp_path):
    """The installed entry point: stdout is one JSON object; exit codes hold."""
    command = [sys.executable, "-m", "drake_hand.cli", "forces", "--q", Q, "--contacts", "2,6,7",
               "--tendon", "4", "--method", "drake", "--json"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert np.isfinite(data["margin_N"])
    bad = subprocess.run(command[:-5] + ["--contacts", "0", "--tendon", "4", "--json"],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stdout == "" and len(bad.stderr.strip().splitlines()) == 1
    help_text = subprocess.run([sys.executable, "-m", "drake_hand.cli", "forces", "--help"],
                               capture_output=True, text=True, check=True).stdout
    assert "--contact-at" in help_text and "--friction" in help_text


def test_crosscheck_table(capsys, tmp_path):
    data = run_json(capsys, "crosscheck", "--samples", "4", "--csv", str(tmp_path / "table.csv"))
    assert len(data["rows"]) == 18  # 8 three-contact sets + all links, two reductions
    # 1e-9: the two methods agree to rounding times cond(J[S, A]); a wrong reduction is O(1).
    assert data["max_rel_difference"] < 1e-9 and data["all_verdicts_agree"]
    lines = (tmp_path / "table.csv").read_text().splitlines()
    assert len(lines) == 19 and lines[0].startswith("contacts,reduction,samples")
    code, _, err = run(capsys, "crosscheck", "--samples", "0")
    assert code == 2 and "samples must be >= 1" in err


def test_equilibrium_json(capsys, finger):
    # A 10 mm pin that the freely closing distal link presses into by 0.5 mm (placed from the
    # free-closing angles and the link geometry; the other links keep > 1 mm from it on the way):
    # the closing finger rests on it with link 7 alone.
    center = cylinder_in_closing_path(finger, 7, 5.0, 0.01, penetration_m=5e-4)
    assert first_touch(finger, center, 0.005, 5.0)[0] == 7
    assert np.min(closing_gaps(finger, center, 0.005, 5.0)[:, :6]) > 1e-3
    data = run_json(capsys, "equilibrium", "--diameter", "0.01", "--center", f"{center[0]!r},{center[1]!r}",
                    "--tendon", "5")
    assert {"q_rad", "contacts", "residual_Nm", "solver"} <= set(data)
    assert [c["link"] for c in data["contacts"]] == [7]
    assert all({"link", "normal_force_N", "tangential_force_N", "point_m"} <= set(c) for c in data["contacts"])
    assert data["residual_Nm"] <= 1e-8 and "snopt" in data["solver"]  # the solver's acceptance bar
    # Two objects: each contact names the cylinder whose surface its point lies on.
    first = (0.03, 0.03, float(finger.contact_surface_offset_m[0]) + 0.015 + 0.0015)
    second = (0.01, *cylinder_in_closing_path(finger, 7, 5.0, 0.01, penetration_m=5e-4))
    cylinders = [first, second]
    two = run_json(capsys, "equilibrium", *[arg for c in cylinders for arg in ("--cylinder", ",".join(map(repr, c)))])
    assert two["contacts"]
    for contact in two["contacts"]:
        diameter, *center = cylinders[contact["object"]]
        # 1e-9 m: the solver's gaps are exact to ~1e-12 m; the other cylinder is centimetres away.
        assert np.hypot(*np.subtract(contact["point_m"], center)) == pytest.approx(diameter / 2, abs=1e-9)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--diameter", "0.06"], "give both --diameter"),
        (["--diameter", "0.06", "--center", "0,0"], "overlaps the finger base"),
        (["--diameter", "-0.06", "--center", "0.05,0.05"], "diameter must be"),
        (["--cylinder", "0.06,0.05"], "D,x,y"),
        (["--diameter", "0.06", "--center", "0.05,0.05", "--tendon", "-2"], "tendon cannot push"),
    ],
)
@pytest.mark.parametrize("command", ["equilibrium", "simulate"])
def test_object_errors_are_one_line(capsys, command, argv, message):
    code, out, err = run(capsys, command, *argv, "--json")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err, err


def test_sweep_tendon_cli(capsys, tmp_path):
    code = main(["sweep-tendon", "--out", str(tmp_path), "--links", "2,7", "--points", "3", "--json"])
    out, err = capsys.readouterr()
    data = json.loads(out)  # stdout holds only the JSON
    assert code == 0 and [row["link"] for row in data["rows"]] == [2, 7]
    # Without a terminal (capsys, CI, a pipe) progress is a line per finished part on stderr, no bar.
    lines = [line for line in err.splitlines() if line.startswith("tendon sweep:")]
    assert len(lines) == 2 and lines[-1].startswith("tendon sweep: link 2/2 done in") and "\r" not in err
    assert (tmp_path / "sweep.png").exists() and (tmp_path / "sweep.csv").exists()
    code, _, err = run(capsys, "sweep-tendon", "--out", str(tmp_path), "--onset", "6")
    assert code == 2 and "T_onset < T_final" in err


# -- output destinations, negative numbers, joint-angle bounds, progress lines ------------------


def _one_error_line(capsys, argv):
    """Runs main(argv), expecting exit status 2, nothing on stdout and one line on stderr; returns it."""
    try:
        code = main(argv)
    except SystemExit as usage_error:  # argparse's own checks
        code = usage_error.code
    out, err = capsys.readouterr()
    assert code == 2 and out == "", (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# Each command that writes, with a destination under a regular file (so it cannot be created,
# whatever the user's permissions: the tests may run as root, for whom chmod 000 is no obstacle).
DESTINATIONS = [
    (["plan", "--diameter", "0.06", "--out"], "{file}/plan"),
    (["study", "--quick", "--out"], "{file}/report"),
    (["study", "--quick", "--out"], "{file}"),
    (["sweep-tendon", "--links", "7", "--out"], "{file}/sweep"),
    (["design", "--starts", "1", "--out"], "{file}/design"),
    (["identify", "--article", "--out"], "{file}/a/b"),
    (["record", "tour", "--out"], "{file}/tour.html"),
    (["diagram", "--out"], "{file}/diagram.svg"),
    (["crosscheck", "--samples", "1", "--csv"], "{file}/table.csv"),
    (["experiments", "--quick", "--out"], "{file}/experiments"),
]


@pytest.mark.parametrize("argv, destination", DESTINATIONS)
def test_unwritable_destination_is_one_line_before_any_work(capsys, tmp_path, argv, destination):
    blocker = tmp_path / "file"
    blocker.write_text("a file where a folder would have to be\n")
    line = _one_error_line(capsys, [*argv, destination.format(file=blocker), "--json"])
    assert str(blocker) in line and ("is a file" in line or "not a folder" in line), line
    assert [p.name for p in tmp_path.iterdir()] == ["file"]  # nothing written beside it
    assert blocker.read_text().startswith("a file")


def test_destination_that_is_a_folder_where_a_file_is_needed(capsys, tmp_path):
    line = _one_error_line(capsys, ["record", "tour", "--out", str(tmp_path), "--json"])
    assert "is a folder" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv, attribute, expected",
    [
        (["equilibrium", "--center", "-0.02,0.03", "--diameter", "0.02"], "center", [-0.02, 0.03]),
        (["equilibrium", "--cylinder", "0.02,-0.01,-0.03"], "cylinder", [[0.02, -0.01, -0.03]]),
        (["equilibrium", "--cylinder", "-0.02,0.01,0.03", "--cylinder", "0.02,-1e-3,0.03"], "cylinder",
         [[-0.02, 0.01, 0.03], [0.02, -1e-3, 0.03]]),
        (["forces", "--q", "-0.1,0,0,0,0,0,0", "--contacts", "7", "--tendon", "5"], "q", [-0.1, 0, 0, 0, 0, 0, 0]),
        (["forces", "--q", Q, "--contacts", "7", "--tendon", "-1e-3"], "tendon", -1e-3),
        (["forces", "--q", Q, "--contacts", "6,7", "--mu", "-.1,0.2", "--tendon", "5"], "mu", [-0.1, 0.2]),
        (["plan", "--diameter", "0.06", "--box", "-0.01,0.05,-0.02,0.04"], "box", [-0.01, 0.05, -0.02, 0.04]),
        (["record", "configuration", "--out", "a.html", "--q", "-0.2,0,0,0,0,0,0", "--contacts", "7"], "q",
         [-0.2, 0, 0, 0, 0, 0, 0]),
        (["design", "--weights", "-1,2"], "weights", [-1.0, 2.0]),
    ],
)
def test_number_lists_may_start_with_a_minus_sign(argv, attribute, expected):
    """`--center -0.02,0.03` means what `--center=-0.02,0.03` means (argparse alone refuses the first)."""
    option = f"--{attribute}"
    with_equals = []
    for index, token in enumerate(argv):
        if index > 0 and argv[index - 1] == option:
            with_equals[-1] = f"{option}={token}"
        else:
            with_equals.append(token)
    assert getattr(build_parser().parse_args(argv), attribute) == expected
    assert getattr(build_parser().parse_args(with_equals), attribute) == expected


def test_negative_angles_reach_the_physics(capsys):
    data = run_json(capsys, "forces", "--q", "-0.1,0.03,0.02,0.04,0.7,0.02,0.3", "--contacts", "7", "--tendon", "5")
    assert data["q_rad"][0] == -0.1


@pytest.mark.parametrize(
    "q, joint, bound",
    [
        ("1e308,0,0,0,0,0,0", 1, "3.14159"),
        ("0,0,0,0,-4,0,0", 5, "-3.14159"),
        ("0,0,0,0,0,0,inf", 7, "not a finite number"),
    ],
)
def test_joint_angles_beyond_half_a_turn_are_refused(capsys, tmp_path, q, joint, bound):
    # The default model may gain joint limits; then the message names those instead of half a turn.
    line = _one_error_line(capsys, ["forces", "--q", q, "--contacts", "7", "--tendon", "5", "--json"])
    assert f"joint {joint}" in line and ("limit" in line or "half a turn" in line or bound in line), line
    out = tmp_path / "c.html"
    _one_error_line(capsys, ["record", "configuration", "--q", q, "--contacts", "7", "--out", str(out)])
    assert not out.exists()


def _model_with_limits(tmp_path, joint_name: str, lower: float | None, upper: float | None) -> str:
    """A copy of the default model whose ``joint_name`` has the limits [lower, upper] rad (None: none)."""
    from drake_hand.physics.model.finger import models_directory

    source = models_directory()
    for path in source.iterdir():
        if path.is_file():
            (tmp_path / path.name).write_bytes(path.read_bytes())
    sdf = tmp_path / "finger.sdf"
    text = sdf.read_text()
    start = text.index(f'<joint name="{joint_name}"')
    end = text.index("</joint>", start)
    block = re.sub(r"\s*<limit>.*?</limit>", "", text[start:end], flags=re.DOTALL)
    if lower is not None:
        block = block.replace("</xyz>", f"</xyz>\n        <limit><lower>{lower}</lower><upper>{upper}</upper></limit>",
                              1)
    sdf.write_text(text[:start] + block + text[end:])
    return str(sdf)


def test_joint_angles_are_checked_against_the_models_limits(capsys, tmp_path, finger):
    model = _model_with_limits(tmp_path, finger.joint_names[0], -0.25, 1.5)
    args = ["forces", "--model", model, "--contacts", "7", "--tendon", "5", "--json"]
    inside = "1.4,0.03,0.02,0.04,0.7,0.02,0.3"
    assert run_json(capsys, *args[:-1], "--q", inside)["q_rad"][0] == 1.4
    line = _one_error_line(capsys, [*args, "--q", "1.6,0.03,0.02,0.04,0.7,0.02,0.3"])
    assert "joint 1" in line and "1.5 rad" in line and "joint limit" in line, line
    line = _one_error_line(capsys, [*args, "--q", "-0.3,0.03,0.02,0.04,0.7,0.02,0.3"])
    assert "joint 1" in line and "-0.25 rad" in line and "joint limit" in line, line


def test_a_joint_without_limits_is_bounded_by_half_a_turn(capsys, tmp_path, finger):
    model = _model_with_limits(tmp_path, finger.joint_names[1], None, None)
    args = ["forces", "--model", model, "--contacts", "7", "--tendon", "5", "--json"]
    assert run_json(capsys, *args[:-1], "--q", "0,3.1,0,0,0,0,0")["q_rad"][1] == 3.1
    line = _one_error_line(capsys, [*args, "--q", "0,-3.2,0,0,0,0,0"])
    assert "joint 2" in line and "half a turn" in line and "-3.14159 rad" in line, line


def test_every_destination_option_is_checked_before_the_work():
    """A command with an --out or --csv option declares it in `Command.outputs`, so the destination
    check runs before its computation (a new command cannot forget it)."""
    from drake_hand.cli import COMMANDS

    parser = build_parser()
    subparsers = next(action for action in parser._actions if action.dest == "command")
    for name, command in COMMANDS.items():
        parsers = {name: (subparsers.choices[name], command)}
        if command.subcommands:  # a group (drake-hand hand ...): check each of its commands
            group = next(action for action in subparsers.choices[name]._actions if action.dest == "subcommand")
            parsers = {f"{name} {leaf.name}": (group.choices[leaf.name], leaf) for leaf in command.subcommands}
        for label, (sub, leaf) in parsers.items():
            destinations = {action.dest for action in sub._actions if action.dest in ("out", "csv")}
            assert destinations == {option for option, _ in leaf.outputs}, label


# -- the mistake table: every command refuses bad input in one line, status 2 ---------------------

MISTAKES = [
    # missing objects
    (["equilibrium", "--friction", "cone", "--mu", "0.5"], "needs an object"),
    (["equilibrium"], "needs an object"),
    (["simulate"], "needs an object"),
    (["record", "closing", "--out", "{tmp}/c.html"], "needs an object"),
    (["diagram", "--out", "{tmp}/d.svg", "--diameter", "0.06"], "give both --diameter"),
    # lengths given in mm where m are expected
    (["placement", "--diameter", "60", "--grid", "5", "--out", "{tmp}/p"], "60 mm is 0.06"),
    (["hand", "grasp", "--diameter", "60"], "60 mm is 0.06"),
    (["hand", "plan", "--diameter", "60", "--out", "{tmp}/hp"], "60 mm is 0.06"),
    (["hand", "record", "--diameter", "60", "--out", "{tmp}/h.html"], "60 mm is 0.06"),
    (["equilibrium", "--diameter", "0.06", "--center", "50,40"], "50 mm is 0.05"),
    (["equilibrium", "--cylinder", "60,50,40"], "60 mm is 0.06"),
    (["simulate", "--diameter", "60", "--center", "0.05,0.05"], "60 mm is 0.06"),
    (["plan", "--diameter", "60", "--out", "{tmp}/pl"], "60 mm is 0.06"),
    (["sweep-tendon", "--diameter", "20", "--out", "{tmp}/s"], "20 mm is 0.02"),
    (["experiments", "--quick", "--diameters", "60,84", "--out", "{tmp}/e"], "60 mm is 0.06"),
    (["design", "--radius-bounds", "2,9", "--out", "{tmp}/d"], "2 mm is 0.002"),
    (["hand", "grasp", "--length", "150"], "150 mm is 0.15"),
    (["hand", "grasp", "--center", "70,0,40"], "70 mm is 0.07"),
    # degenerate sizes and counts
    (["hand", "grasp", "--diameter", "0"], "must be > 0"),
    (["hand", "grasp", "--diameter", "0.0001"], "below 1 mm"),
    (["hand", "grasp", "--mass", "0", "--free"], "must be > 0 kg"),
    (["hand", "grasp", "--axis", "0,0,0"], "non-zero"),
    (["equilibrium", "--diameter", "-0.06", "--center", "0.05,0.05"], "must be > 0"),
    (["sweep-tendon", "--diameter", "0", "--out", "{tmp}/s"], "must be > 0"),
    (["placement", "--diameter", "0.06", "--grid", "0", "--out", "{tmp}/p"], "--grid must be >= 1"),
    (["record", "tour", "--frames", "0", "--out", "{tmp}/t.html"], "--frames must be >= 2"),
    (["hand", "plan", "--budget", "4", "--design", "4", "--out", "{tmp}/hp"], "must exceed its design"),
    (["simulate", "--diameter", "0.06", "--center", "0.05,0.05", "--time-step", "0"], "must be > 0 s"),
    # out-of-reach and overlapping placements
    (["equilibrium", "--diameter", "0.02", "--center", "0.3,0.1"], "out of reach"),
    (["simulate", "--diameter", "0.02", "--center", "0.3,0.1"], "out of reach"),
    (["placement", "--diameter", "0.06", "--box", "-0.2,-0.15,0.04,0.05", "--grid", "2", "--out", "{tmp}/p"],
     "out of reach"),
    (["hand", "grasp", "--center", "0.5,0,0.5"], "out of reach"),
    (["hand", "grasp", "--center", "0,0,0"], "overlaps the palm"),
    (["equilibrium", "--diameter", "0.06", "--center", "0,0"], "overlaps"),
    # NaN and infinity
    (["equilibrium", "--diameter", "nan", "--center", "0.05,0.05"], "NaN"),
    (["equilibrium", "--diameter", "0.06", "--center", "0.05,inf"], "NaN or infinity"),
    (["equilibrium", "--diameter", "0.06", "--center", "0.05,0.05", "--mu", "nan"], "--mu"),
    (["hand", "grasp", "--tendon", "index=nan"], "--tendon"),
    (["hand", "grasp", "--mu", "nan"], "--mu"),
    (["forces", "--q", Q, "--contacts", "2", "--tendon", "5", "--contact-at", "nan"], "--contact-at"),
    (["identify", "--article", "--onset", "nan", "--out", "{tmp}/i"], "--onset"),
    (["crosscheck", "--tendon", "inf"], "--tendon"),
]


@pytest.mark.parametrize("argv, message", MISTAKES, ids=[" ".join(argv[:3]) for argv, _ in MISTAKES])
def test_the_mistake_table(capsys, tmp_path, argv, message):
    """Each mistake: status 2, nothing on stdout, one line on stderr naming the mistake, no file written."""
    argv = [item.replace("{tmp}", str(tmp_path)) for item in argv]
    try:
        code = main([*argv, "--json"])
    except SystemExit as usage_error:  # argparse's own checks
        code = usage_error.code
    out, err = capsys.readouterr()
    assert code == 2 and out == "", err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], err
    assert "Traceback" not in err
    assert not any(path.is_file() for path in tmp_path.rglob("*")), list(tmp_path.rglob("*"))


_BAD_NUMBERS = st.sampled_from(["nan", "inf", "-inf", "1e300", "60", "-1e9"])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from([["equilibrium"], ["simulate"], ["hand", "grasp"], ["hand", "record"]]),
       slot=st.sampled_from(["diameter", "center x", "center y"]), bad=_BAD_NUMBERS)
def test_any_bad_length_is_refused_in_one_line(capsys, tmp_path, command, slot, bad):
    """A NaN, an infinity or a length in mm in any slot of an object's size or place: one line, status 2."""
    hand = command[0] == "hand"
    values = {"diameter": "0.06", "center x": "0.05", "center y": "0.05"}
    values[slot] = bad
    center = [values["center x"], values["center y"]] + (["0.05"] if hand else [])
    argv = [*command, "--diameter", values["diameter"], "--center", ",".join(center), "--json"]
    if command[-1] == "record":
        argv += ["--out", str(tmp_path / "h.html")]
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
