"""The hand study (answers, quality, envelope plans, placement error) and the ``drake-hand hand`` commands.

Quality numbers are checked against independent facts (finite differences of the plant's
kinematics for the hand Jacobian, symmetry and definiteness of the stiffness, the planned
grasp's wrench balance and friction cones recomputed from its JSON, the plan's own
ordering), not against the code's own output copied in.
"""

import json
import math

import numpy as np
import pytest
from drake_hand.optimization.envelope import (
    EnvelopeObject,
    EnvelopeSettings,
    PoseError,
    SearchBox,
    depth_below_m,
    perturb_plan,
    plan_envelope,
    reach_point,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_hand.cli import main
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.contact import HandContact
from drake_hand.physics.model.hand import GLASS_GRAVITY_P_m_per_s2, load_hand, load_hand_plant, set_digit_positions
from drake_hand.physics.model.hand_spec import load_hand_spec
from drake_hand.physics.quasistatic.hand import HandGraspSolver, default_cylinder
from drake_hand.studies.executor import LocalPool
from drake_hand.studies.hand import (
    STABLE_FORCE_N,
    digit_answers,
    grasp_answer,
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


@pytest.mark.slow
def test_planned_envelope_grasp_of_a_60mm_cylinder_presses_three_fingers_on_two_phalanges(hand):
    """The plan (seed 0, the docs' settings) on the converged closing: held, three fingers pressing on two
    phalanges (two of them stable: on the exact closing the third's contacts rest at impending slip), and kept
    in the hand in the SAP simulation too. The check reads only the plan's JSON."""
    from drake_hand.physics.simulation.hand import simulate_hand_grasp

    with LocalPool(2) as pool:
        plan = json.loads(json.dumps(plan_envelope(hand, "cylinder,0.06", EnvelopeSettings(), executor=pool,
                                                   progress=False).as_dict()))
    verified = {v["evaluation"]: v for v in plan["verified"]}
    assert plan["best"] in verified   # the plan is one of the search's best, re-solved on the converged closing
    planned = plan["planned"]
    assert planned["closing"] == "converged" and planned["grasp"]["tolerance"] == 0.01
    assert planned["held"]
    fingers = [d for d in planned["digits"].values() if not d["thumb"]]
    # Phalanges from the finger's grouping (links 1-4, 5-6, 7), not from the plan's own count.
    groups = [{1 if link <= 4 else 2 if link <= 6 else 3 for link in d["pressed_links"]} for d in fingers]
    assert sum(1 for g in groups if len(g) >= 2) >= 3
    assert sum(1 for d, g in zip(fingers, groups) if d["stable"] and len(g) >= 2) >= 2
    # The same placement and tensions in SAP: it stays in the hand within the rule's displacement (measured 4.6 mm
    # against 3.8 mm quasi-static) on the same contact sets but one link (the index's 1 for 2), though it turns
    # 13.5 deg there (rolling about its axis), past the rule's 10 deg: SAP's verdict is not held, by the rotation.
    pose = planned["pose"]
    X_PO = RigidTransform(RotationMatrix(np.asarray(pose["rotation_matrix"])), pose["position_m"])
    obj = shapes.GraspObject(shapes.parse_object("cylinder,0.06"), X_PO, planned["grasp"]["object"]["mass_kg"])
    simulated = simulate_hand_grasp(obj, planned["tendon_N"], free=True, mu=0.5).as_dict()
    assert simulated["object_displacement_norm_m"] < plan["held_rule"]["displacement_m"]
    grasp = planned["grasp"]
    # Wrench balance of the released object at rest, from the JSON: sum F + m g = 0, sum (p - c) x F = 0.
    mass, centre = grasp["object"]["mass_kg"], np.asarray(grasp["object"]["position_m"])
    contacts = [c for f in grasp["fingers"] for c in f["contacts"]]
    forces = [c["normal_force_N"] * np.asarray(c["normal"]) + np.asarray(c["friction_vector_N"]) for c in contacts]
    points = [np.asarray(c["point_m"]) for c in contacts]
    for c in grasp["palm_contacts"]:
        friction = c.get("friction_vector_N", c["friction_N"])
        forces.append(c["normal_force_N"] * np.asarray(c["normal"]) + np.asarray(friction))
        points.append(np.asarray(c["point_m"]))
    weight = mass * np.asarray(GLASS_GRAVITY_P_m_per_s2)
    total = np.sum(forces, axis=0) + weight
    # The rest tolerance of the solver is 1e-6 N on the object; contact points sit on the hand's surface, up to the
    # contact gap (max_contact_gap_m) off the object's: torques to that lever times the largest force.
    assert np.linalg.norm(total) < 1e-4 * max(1.0, max(np.linalg.norm(f) for f in forces))
    torque = np.sum([np.cross(p - centre, f) for p, f in zip(points, forces)], axis=0)
    lever = max(grasp["max_contact_gap_m"], 1e-6)
    assert np.linalg.norm(torque) < 1e-4 + 2 * lever * sum(np.linalg.norm(f) for f in forces)
    # Each contact's friction inside the Coulomb cone (the inscribed 8-gon is inside it) and tangent to n.
    for c in contacts + grasp["palm_contacts"]:
        friction = np.asarray(c.get("friction_vector_N", c["friction_N"]))
        assert np.linalg.norm(friction) <= grasp["mu"] * c["normal_force_N"] * (1 + 1e-6) + 1e-9
        assert abs(friction @ np.asarray(c["normal"])) <= 1e-6 * max(1.0, c["normal_force_N"])


def test_the_designs_reach_point_of_a_sphere_lies_where_the_thumb_and_the_little_finger_both_reach(hand):
    """At zero abduction the thumb closes in the plane y = y_T of its CMC, its links' pads R_T thick, the little
    finger in y = y_L with pads R_L; both can touch a sphere of radius R centred at y only when
    y - R <= y_T + R_T and y + R >= y_L - R_L: for 70 mm, y in [-10.6, -6] mm, a band 4.6 mm wide. The design's
    reach point (the most digits reaching on the free closing) must lie in it, from the description's numbers."""
    spec = load_hand_spec()
    assert spec.thumb.abduction_rad == 0.0
    radius = 0.035
    little = spec.finger("little")
    low = little.y_m - max(little.spec.contact_surface_offsets_m) - radius
    high = spec.thumb.base_m[1] + spec.thumb.surface_offset_m + radius
    obj = EnvelopeObject.parse("sphere,0.07")
    point = reach_point(hand, obj, SearchBox.around(hand, obj), EnvelopeSettings())
    # The grid's y spacing is 3 mm; the band's edges are reached only with the link's pad exactly in line.
    assert low - 1e-9 <= point.y_m <= high + 1e-9, (low, point.y_m, high)


def test_perturbed_placements_are_reproducible_from_the_seed(hand):
    # The draws and their grasps, not the closing, are checked: the surrogate's cheap grasps serve.
    plan = plan_envelope(hand, "cylinder,0.06", EnvelopeSettings(design=2, budget=3, verify=1), executor=LocalPool(1),
                         progress=False)
    runs = [perturb_plan(hand, plan, samples=samples, random_count=1, seed=seed, executor=LocalPool(workers),
                         progress=False, closing="surrogate")
            for seed, workers, samples in ((7, 1, 2), (7, 2, 2), (8, 1, 1))]
    keys = ("group", "delta_p_m", "rotation_vector_rad", "variables", "error", "held", "displacement_m", "epsilon")
    first, again, other = ([{k: o.get(k) for k in keys} for o in run["outcomes"]] for run in runs)
    assert first == again   # same seed, another engine: the same draws and the same grasps
    assert first[0]["delta_p_m"] != other[0]["delta_p_m"]   # another seed, other draws
    error = PoseError()
    for outcome in runs[0]["outcomes"]:
        if outcome["group"] == "perturbed":
            assert np.linalg.norm(outcome["delta_p_m"]) <= error.position_m
            assert np.linalg.norm(outcome["rotation_vector_rad"]) <= error.rotation_rad


def test_depth_below_matches_sampled_surfaces():
    # h(R) against the lowest of many surface points, computed here from the shape's definition.
    R = RotationMatrix(RollPitchYaw(0.3, -0.7, 0.4)).matrix()
    t = np.linspace(0, 2 * math.pi, 2000)
    rim = np.column_stack([0.03 * np.cos(t), 0.03 * np.sin(t)])
    cylinder = np.vstack([np.column_stack([rim, np.full(len(t), z)]) for z in (-0.075, 0.075)])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * [0.025, 0.025, 0.075]
    for shape, points in ((shapes.Cylinder(0.03, 0.15), cylinder), (shapes.Box((0.05, 0.05, 0.15)), corners)):
        expected = float(np.max(-(points @ R.T)[:, 2]))
        assert depth_below_m(shape, R) == pytest.approx(expected, abs=1e-6)   # the rim sampled at 2000 points
    assert depth_below_m(shapes.Sphere(0.035), R) == pytest.approx(0.035)


@pytest.mark.parametrize("text, expected", [("5mm,5deg", (0.005, math.radians(5))), ("0.01,0.1", (0.01, 0.1)),
                                            ("1cm, 2deg", (0.01, math.radians(2)))])
def test_pose_error_parses_units(text, expected):
    error = PoseError.parse(text)
    assert (error.position_m, error.rotation_rad) == pytest.approx(expected)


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
    (["--pose-error", "5mm"], "--pose-error"),
    (["--budget", "4", "--design", "4"], "budget"),
    (["--object", "pyramid,0.05"], "pyramid"),
    (["--samples", "0"], "--samples"),
    (["--verify", "0"], "verify"),
    (["--reach-points", "4"], "reach points"),
])
def test_cli_hand_plan_bad_settings_fail_before_the_sweep(capsys, tmp_path, arguments, named):
    # Not "no valid placement": the setting itself is named, in one line, before any grasp runs.
    assert main(["hand", "plan", "--out", str(tmp_path / "plan"), *arguments]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0], err
    assert not (tmp_path / "plan" / "hand_plan.json").exists()


def test_cli_hand_perturb_writes_json_csv_and_figure(capsys, tmp_path):
    out = tmp_path / "perturb"
    assert main(["hand", "perturb", "--object", "cylinder,0.06", "--design", "2", "--budget", "3", "--verify", "1",
                 "--samples", "1", "--random", "1", "--workers", "1", "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert {"plan", "perturbation", "csv", "perturbation_csv", "plot"} <= set(payload)
    rows = (out / "hand_perturb.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 3   # header, planned, one perturbed, one random
    assert (out / "hand_plan.png").stat().st_size > 0


def test_frictionless_contacts_are_stable_when_pressed():
    pressed = HandContact("index", 7, 1.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "sliding")
    (answer,) = digit_answers([pressed], ["index"], frictionless=True)
    assert answer["stable"]  # without friction nothing sticks: pressed is all a contact can be


@pytest.mark.slow
def test_the_study_hand_part_builds_the_hand_from_the_study_finger(tmp_path):
    """A study on another finger model grasps with a hand whose four fingers are that model (their link
    lengths read here from the finger's own SDF), and its hand.json says which."""
    from drake_hand.physics.model.finger import ARTICLE_MODEL, load_finger
    from drake_hand.report.claims import Facts
    from drake_hand.report.document import Report
    from drake_hand.report.hand import hand_part

    report, timings = Report("probe"), {}
    hand_part(tmp_path, True, report, Facts(tmp_path), timings, executor=LocalPool(workers=1), progress=False,
              finger_model=ARTICLE_MODEL)
    data = json.loads((tmp_path / "hand.json").read_text())
    assert data["finger_model"] == ARTICLE_MODEL and data["model"] != "package://drake_hand/hand.sdf"
    built = load_hand(data["model"])
    lengths = load_finger(ARTICLE_MODEL).link_lengths_m
    for name in ("index", "middle", "ring", "little"):
        assert np.allclose(built.digit(name).finger.link_lengths_m, lengths)
