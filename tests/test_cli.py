"""The drake-hand command: JSON contracts, agreement of both methods, one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import THREE_CONTACT_SETS

from drake_hand.cli import main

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
def test_both_methods_give_the_same_numbers(capsys, contacts, reduction):
    args = ["forces", "--q", Q, "--contacts", ",".join(map(str, contacts)), "--tendon", "5",
            "--contact-at", "0.3,0.6,0.8", "--mu", "0.1", "--eta", "0.001", "--reduction", reduction]
    closed = run_json(capsys, *args, "--method", "closed-form")
    drake = run_json(capsys, *args, "--method", "drake")
    assert closed["active_joints"] == drake["active_joints"]
    assert closed["stable"] == drake["stable"]
    assert closed["margin_N"] == pytest.approx(drake["margin_N"], rel=1e-9, abs=1e-12)
    for a, b in zip(closed["contacts"], drake["contacts"]):
        assert a["link"] == b["link"]
        for key in ("normal_force_N", "tangential_force_N", "rolling_moment_Nm"):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12)
    assert set(closed) >= {"method", "active_joints", "contacts", "stable", "margin_N"}


def test_forces_values_and_cone(capsys):
    data = run_json(capsys, "forces", "--q", Q, "--contacts", "7", "--tendon", "5")
    # Single distal contact under 'elastic': f_7 = (T r_7 - k_7 q_7) / (l_7 / 2).
    expected = (5 * 0.004 - 0.025 * 0.3) / 0.010
    assert data["contacts"][0]["normal_force_N"] == pytest.approx(expected, rel=1e-12)
    assert data["stable"] is True and data["margin_N"] == pytest.approx(expected)
    cone = run_json(capsys, "forces", "--q", Q, "--contacts", "7", "--tendon", "5", "--method", "drake",
                    "--friction", "cone", "--mu", "0.2")
    assert cone["stable"] is True
    assert abs(cone["contacts"][0]["tangential_force_N"]) <= 0.2 * cone["contacts"][0]["normal_force_N"] + 1e-9


def test_negative_force_is_an_answer_not_an_error(capsys):
    data = run_json(capsys, "forces", "--q", "0.5,0.03,0.03,0.03,0.6,0.03,0.4", "--contacts", "2,6,7",
                    "--tendon", "5")
    assert data["stable"] is False and data["margin_N"] < 0
    assert data["contacts"][1]["normal_force_N"] < 0


SINGULAR_Q = "0,2.0943951023931953,0,0,0,0,0"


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
def test_bad_input_is_one_line_and_status_2(capsys, extra, message):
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
    assert data["max_rel_difference"] < 1e-9 and data["all_verdicts_agree"]
    lines = (tmp_path / "table.csv").read_text().splitlines()
    assert len(lines) == 19 and lines[0].startswith("contacts,reduction,samples")
    code, _, err = run(capsys, "crosscheck", "--samples", "0")
    assert code == 2 and "samples must be >= 1" in err


def test_equilibrium_json(capsys):
    data = run_json(capsys, "equilibrium", "--diameter", "0.06", "--center", "0.03,0.0345", "--tendon", "5")
    assert {"q_rad", "contacts", "residual_Nm", "solver"} <= set(data)
    assert [c["link"] for c in data["contacts"]] == [3, 5, 7]
    assert all({"link", "normal_force_N", "tangential_force_N", "point_m"} <= set(c) for c in data["contacts"])
    assert data["residual_Nm"] <= 1e-8 and "snopt" in data["solver"]
    two = run_json(capsys, "equilibrium", "--cylinder", "0.03,0.03,0.0205", "--cylinder", "0.03,0.065,0.045")
    assert {c["object"] for c in two["contacts"]} == {0, 1}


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
    data = run_json(capsys, "sweep-tendon", "--out", str(tmp_path), "--links", "2,7", "--points", "3")
    assert [row["link"] for row in data["rows"]] == [2, 7]
    assert (tmp_path / "sweep.png").exists() and (tmp_path / "sweep.csv").exists()
    code, _, err = run(capsys, "sweep-tendon", "--out", str(tmp_path), "--onset", "6")
    assert code == 2 and "T_onset < T_final" in err
