"""The hand study (answers, quality, planning) and the ``drake-hand hand`` commands.

Quality numbers are checked against independent facts (finite differences of the plant's
kinematics for the hand Jacobian, symmetry and definiteness of the stiffness, the plan's
own ordering), not against the code's own output copied in.
"""

import json

import numpy as np
import pytest

from drake_hand.cli import main
from drake_hand.physics.contact import HandContact
from drake_hand.physics.hand_model import load_hand, load_hand_plant, set_digit_positions
from drake_hand.physics.hand_quasistatic import HandGraspSolver, default_cylinder
from drake_hand.studies.hand import (
    STABLE_FORCE_N,
    digit_answers,
    grasp_answer,
    plan_placement,
    random_vs_planned,
)


@pytest.fixture(scope="module")
def hand():
    return load_hand()


@pytest.fixture(scope="module")
def fixed_grasp(hand):
    return HandGraspSolver(default_cylinder(hand, 0.06)).grasp(10.0)


def test_digit_answers_flags_stable_and_multi_contact_states():
    def contact(digit, link, force, mode="sticking"):
        return HandContact(digit, link, force, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), mode)

    answers = {a["name"]: a for a in digit_answers(
        [contact("index", 7, 1.0), contact("index", 3, 0.5), contact("middle", 7, 1.0, "sliding"),
         contact("ring", 7, 0.5 * STABLE_FORCE_N)], ["index", "middle", "ring", "little"])}
    assert answers["index"]["stable"] and answers["index"]["multi_contact"] and answers["index"]["links"] == [3, 7]
    assert not answers["middle"]["stable"]  # a sliding contact is not a stable state
    assert not answers["ring"]["stable"]  # a grazing touch below STABLE_FORCE_N
    assert answers["little"]["links"] == [] and not answers["little"]["stable"]


def test_hand_jacobian_matches_finite_differences_of_the_contact_points(hand, fixed_grasp):
    # Each contact's hand point moves with the link it sits on: J dq = d(point) for small joint steps,
    # computed here from the plant's forward kinematics alone.
    plant, _ = load_hand_plant()
    context = plant.CreateDefaultContext()
    set_digit_positions(plant, context, hand, fixed_grasp.q_rad)
    step = 1e-6
    for row, contact in enumerate(fixed_grasp.contacts):
        if contact.digit == "palm":
            continue
        digit = hand.digit(contact.digit)
        instance = plant.GetModelInstanceByName(digit.instance)
        body = plant.GetBodyByName(digit.finger.link_names[contact.link - 1], instance)
        p_B = body.EvalPoseInWorld(context).inverse() @ np.asarray(contact.point_m)
        for column, (name, joint_name) in enumerate(fixed_grasp.joint_labels):
            joint = plant.GetJointByName(joint_name, plant.GetModelInstanceByName(hand.digit(name).instance))
            angle = joint.get_angle(context)
            joint.set_angle(context, angle + step)
            moved = body.EvalPoseInWorld(context) @ p_B
            joint.set_angle(context, angle)
            expected = (moved - np.asarray(contact.point_m)) / step
            # Finite differences of a 1e-6 rad step: error ~ step x lever (1e-7 m per rad).
            np.testing.assert_allclose(fixed_grasp.hand_jacobian[3 * row:3 * row + 3, column], expected, atol=1e-6)


def test_grasp_answer_has_the_issue_keys_and_consistent_quality(fixed_grasp):
    answer = grasp_answer(fixed_grasp)
    for key in ("fingers", "object_displacement_m", "held", "force_closure", "epsilon", "grasp_stiffness"):
        assert key in answer
    assert [f["name"] for f in answer["fingers"]] == ["index", "middle", "ring", "little", "thumb"]
    assert answer["held"] is None and answer["object_displacement_m"] == 0.0  # a fixed object
    K = np.array(answer["grasp_stiffness"])
    assert K.shape == (6, 6)
    np.testing.assert_allclose(K, K.T, atol=1e-6 * np.abs(K).max())  # symmetric to rounding
    assert np.linalg.eigvalsh(0.5 * (K + K.T)).min() >= -1e-6 * np.abs(K).max()  # positive semidefinite


def test_plan_picks_the_best_valid_cell_by_its_stated_order(hand):
    plan = plan_placement(hand, 0.06, offsets=2, gaps=2, progress=False)
    valid = [c for c in plan.cells if c["error"] is None]
    assert valid and plan.best is not None
    best = plan.cells[plan.best]
    key = lambda c: (bool(c["held"]), c["stable_multi"], c["touching"], c["epsilon"])  # noqa: E731
    assert all(key(best) >= key(c) for c in valid)
    comparison = random_vs_planned(hand, plan, count=2, seed=1, progress=False)
    summary = comparison["summary"]
    assert summary["random_held"] + summary["random_dropped"] == summary["random_valid"]
    assert summary["random_valid"] + summary["random_invalid"] + summary["random_failed"] == 2
    assert comparison["planned"]["center_m"] == best["center_m"]


def test_cli_hand_describe_and_grasp(capsys):
    assert main(["hand", "describe", "--json"]) == 0
    described = json.loads(capsys.readouterr().out)
    assert described["degrees_of_freedom"] == 32 and len(described["digits"]) == 5
    assert main(["hand", "grasp", "--free", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert isinstance(payload["held"], bool) and payload["free"]
    assert all({"name", "contacts"} <= set(finger) for finger in payload["fingers"])
    assert all({"link", "normal_force_N"} <= set(c) for f in payload["fingers"] for c in f["contacts"])


@pytest.mark.parametrize("arguments, named", [
    (["--diameter", "-0.06"], "diameter"),
    (["--center", "0.0,0.0,0.0"], "overlaps"),
    (["--resist"], "--free"),
    (["--tendon", "index=abc"], "tension"),
])
def test_cli_hand_grasp_bad_input_is_one_line(capsys, arguments, named):
    try:
        status = main(["hand", "grasp", *arguments])
    except SystemExit as exit_:  # a usage error: argparse exits
        status = exit_.code
    assert status == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0], err


@pytest.mark.parametrize("arguments, named", [
    (["--tendon", "-1"], "tension"),
    (["--mass", "-1"], "mass"),
    (["--grid", "5by4"], "--grid"),
])
def test_cli_hand_plan_bad_settings_fail_before_the_sweep(capsys, tmp_path, arguments, named):
    # Not "no valid placement": the setting itself is named, in one line, before any grasp runs.
    assert main(["hand", "plan", "--out", str(tmp_path / "plan"), *arguments]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0], err
    assert not (tmp_path / "plan" / "hand_plan.json").exists()


def test_frictionless_contacts_are_stable_when_pressed():
    pressed = HandContact("index", 7, 1.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "sliding")
    (answer,) = digit_answers([pressed], ["index"], frictionless=True)
    assert answer["stable"]  # without friction nothing sticks: pressed is all a contact can be
