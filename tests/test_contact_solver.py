"""The contact solver keeps the model's joint limits, reports the stops' reactions, and agrees with SAP there.

The variant finger has a softer DIP hinge (0.010 N m/rad instead of 0.025): its free closing at 5 N
would reach T r7 / k7 = 2 rad, past the model's 1.40 rad limit. The limits and spring numbers the
checks use are read from the SDF text here (xml), not from the project's loaders.
"""

import json
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from pydrake.math import RigidTransform

from drake_hand.cli import main
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import resolve_model_path
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver
from drake_hand.physics.simulation.sap import simulate

TENDON_N = 5.0
SOFT_DIP_Nm_per_rad = 0.010
# The cylinder of the measured case: the tip presses it at its stop.
AT_LIMIT_CYLINDER = Cylinder(0.06, (0.07, 0.0445))


@pytest.fixture(scope="module")
def soft_dip(tmp_path_factory):
    """The default finger with a DIP spring of 0.010 N m/rad, and its joint_7 numbers from the SDF."""
    source = resolve_model_path("package://drake_hand/finger.sdf")
    text = source.read_text()
    start = text.index('<joint name="joint_7"')
    end = text.index("</joint>", start)
    block = text[start:end]
    assert block.count("<spring_stiffness>") == 1
    softened = block[:block.index("<spring_stiffness>")] + f"<spring_stiffness>{SOFT_DIP_Nm_per_rad}" \
        + block[block.index("</spring_stiffness>"):]
    folder = tmp_path_factory.mktemp("soft_dip")
    sdf = folder / "soft_dip.sdf"
    sdf.write_text(text[:start] + softened + text[end:])
    shutil.copy(source.with_name("finger.tendons.yaml"), folder / "soft_dip.tendons.yaml")
    joint = next(j for j in ET.parse(sdf).getroot().iter("joint") if j.get("name") == "joint_7")
    upper = float(joint.find("axis/limit/upper").text)
    k = float(joint.find("axis/dynamics/spring_stiffness").text)
    q0 = float(joint.find("axis/dynamics/spring_reference").text)
    companion = yaml.safe_load((folder / "soft_dip.tendons.yaml").read_text())
    r7 = next(entry["pulley_radius_m"] for entry in companion["joints"] if entry["name"] == "joint_7")
    return str(sdf), {"upper": upper, "k": k, "q0": q0, "r": r7}


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_free_closing_stops_at_the_dip_limit(soft_dip, mu):
    """No object: every joint closes to T r / k but the DIP, held at its stop by the stop's reaction."""
    model, dip = soft_dip
    assert TENDON_N * dip["r"] / dip["k"] > dip["upper"] + 0.5  # the spring alone would pass the stop
    dut = QuasistaticSolver([], QuasistaticParameters(mu=mu), model=model).close(TENDON_N)
    assert dut.q_rad[6] == pytest.approx(dip["upper"], abs=1e-12)
    assert dut.at_limit == (7,)
    # The stop balances tendon and spring: T r7 - k7 (q7 - q0) + reaction = 0.
    expected = -(TENDON_N * dip["r"] - dip["k"] * (dip["upper"] - dip["q0"]))
    assert dut.limit_torque_Nm[7] == pytest.approx(expected, rel=1e-9)
    assert dut.residual_Nm < 1e-9


def test_closing_at_the_limit_agrees_with_sap(soft_dip):
    """The tip presses the cylinder at its stop: the quasi-static closing and SAP (which enforces the
    SDF's limits itself) end on the same link at the same joint angles."""
    model, dip = soft_dip
    dut = QuasistaticSolver([AT_LIMIT_CYLINDER], QuasistaticParameters(mu=0.0), model=model).close(TENDON_N)
    assert dut.at_limit == (7,)
    assert np.all(dut.q_rad <= dip["upper"] + 1e-12)
    simulated = simulate([AT_LIMIT_CYLINDER], TENDON_N, model=model, mu=0.0)
    assert simulated.contact_links == dut.contact_links == (7,)
    # SAP's contact compliance and rest threshold (1e-3 rad/s) leave ~1e-4 rad and ~1 % of the force.
    np.testing.assert_allclose(simulated.q_rad, dut.q_rad, atol=2e-3)
    assert simulated.forces_by_link()[7] == pytest.approx(dut.forces_by_link()[7], rel=0.03)


def test_equilibrium_command_lists_the_joints_at_a_limit(soft_dip, capsys):
    model, _ = soft_dip
    x, y = AT_LIMIT_CYLINDER.center_m
    argv = ["equilibrium", "--model", model, "--diameter", str(AT_LIMIT_CYLINDER.diameter_m), "--center",
            f"{x},{y}", "--tendon", str(TENDON_N), "--friction", "cone", "--mu", "0.3", "--json"]
    assert main(argv) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["at_limit"] == [7]
    assert payload["limit_torque_Nm"]["7"] < 0  # the stop pushes the tip back (extension)
    assert payload["converged"] is True and payload["error_estimate_N"] is not None


# -- objects of any shape ----------------------------------------------------------------------------------


@pytest.mark.parametrize("shape, center", [
    (shapes.Sphere(0.03), (0.03, 0.0345)),            # three contacts, one per phalanx
    (shapes.Box((0.05, 0.05, 0.05)), (0.035, 0.0295)),  # the middle phalanx on the box's corner
    (shapes.Capsule(0.025, 0.05), (0.03, 0.03)),      # two contacts on the capsule's side
])
def test_closing_on_shapes_agrees_with_sap(shape, center):
    """Frictionless (unique rest state): the contact solver's closed-form distances against SAP's own
    geometry (its sphere-capsule distance is exact; box and capsule are GJK, ~1e-7 m near contact)."""
    obj = shapes.GraspObject(shape, RigidTransform([*center, 0.0]), 0.2)
    dut = QuasistaticSolver([obj], QuasistaticParameters(mu=0.0)).close(TENDON_N)
    simulated = simulate([obj], TENDON_N, mu=0.0)
    assert simulated.settled
    assert simulated.contact_links == dut.contact_links
    # SAP's compliance leaves ~1e-4 N and ~1e-5 rad (measured 4e-4 N, 2e-5 rad).
    np.testing.assert_allclose(list(simulated.forces_by_link().values()), list(dut.forces_by_link().values()),
                               atol=2e-3)
    np.testing.assert_allclose(simulated.q_rad, dut.q_rad, atol=1e-3)
    assert dut.residual_Nm < 1e-8


def test_hand_holds_a_free_mesh_object():
    """The shipped bottle's hull (convex OBJ, 0.51 kg) released in the hand at an envelope placement the
    planner found (`hand plan --object bottle`: x 25, y 15 mm, gap 4.2 mm, yaw 0.2 rad, the thumb at 4 x 10 N):
    held, its weight balanced by the contact forces recomputed here from the reported contacts."""
    from drake_hand.optimization.envelope import EnvelopeObject, PoseVariables, placement, tensions

    from drake_hand.physics.model.hand import GLASS_GRAVITY_P_m_per_s2, load_hand
    from drake_hand.physics.quasistatic.hand import HandGraspSolver

    hand = load_hand()
    shipped = EnvelopeObject.parse("bottle")
    # The plan's variables to all their digits (rounded to 6, the closing once failed to come to rest there).
    planned = PoseVariables(0.025003174878656866, 0.015, 0.004150795644149184, 0.20024772882461556, 4.0)
    bottle = shipped.at(placement(shipped, planned))
    dut = HandGraspSolver(bottle, free=True).grasp(tensions(hand, 10.0, 4.0))
    assert dut.held and dut.object_at_rest.shape == bottle.shape
    total = sum(c.force_N for c in dut.contacts) + bottle.mass_kg * np.asarray(GLASS_GRAVITY_P_m_per_s2)
    assert np.linalg.norm(total) < 1e-5
    assert len([d for d, links in dut.contact_links.items() if d != "palm" and links]) >= 3


@pytest.mark.parametrize("argv, message", [
    (["--object", "blob,1", "--center", "0.03,0.03"], "unknown shape"),
    (["--object", "sphere,60", "--center", "0.03,0.0345"], "60 mm is 0.06"),
    (["--object", "sphere,0.06"], "needs --center"),
    (["--object", "sphere,0.06", "--center", "0.03,0.01"], "overlaps the straight"),
    (["--object", "mesh,/nonexistent.obj", "--center", "0.03,0.05"], "mesh"),
])
def test_object_mistakes_exit_2(capsys, argv, message):
    assert main(["equilibrium", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_commands_that_take_cylinders_refuse_an_object(capsys, tmp_path):
    """record closing takes any shape (tests/test_recording.py); record tour draws no object: refused."""
    assert main(["record", "tour", "--object", "sphere,0.06", "--out", str(tmp_path / "tour.html")]) == 2
    err = capsys.readouterr().err
    assert "draws no object" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "tour.html").exists()


def test_a_finger_along_a_box_edge_fails_in_one_line(capsys):
    """A 50 mm box along the palm, exactly as wide as the index and little fingers' spacing: fingers
    run along its side edges and the program has no well-posed step; the command says which links
    touch and what to change, in one line (3 mm aside, the same grasp runs)."""
    assert main(["hand", "grasp", "--object", "box,0.05,0.15,0.05", "--free"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "link" in err and "touching the box" in err and "move the object" in err
