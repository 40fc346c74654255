"""Joint limits in every solver and contacts at joints, against the SAP simulation and the plant.

The limit model: the default finger with a softer DIP hinge (0.010 N m/rad) and a 26 mm tip. Against
a 60 mm cylinder at (70, 44.5) mm and T = 5 N its frictionless closing runs the DIP joint to 2.22 rad
when limits are ignored, 0.82 rad past the model's own 1.40 rad limit; SAP (which enforces the
limit) stops at 1.40 rad.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import assert_contacts_inside_links, reference_pose

from drake_hand.physics.geometry.contact import (
    Contact,
    JOINT_ZONE_m,
    forces_by_link,
    joint_contacts,
    locate_contacts,
    touched_links,
)
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import ARTICLE_MODEL, companion_path, load_finger, load_plant, models_directory
from drake_hand.physics.model.finger_spec import write_model
from drake_hand.physics.simulation.sap import simulate
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.regions import RegionPlane, pip_dip_plane, region
from drake_hand.studies.sweep import sweep_link

TENDON_N = 5.0
DIP_LIMIT_rad = 1.4  # models/finger.sdf, joint_7 <upper>
LIMIT_CYLINDER = Cylinder(0.06, (0.070, 0.0445))


def soft_dip_model(folder: Path) -> Path:
    """models/finger.sdf with k7 = 0.010 N m/rad and link 7 (capsule, tip frame) 26 mm long."""
    text = (models_directory() / "finger.sdf").read_text()
    head, link7 = text.split('<link name="link_7">')
    link7 = link7.replace("<pose>0.0100 0 0 0 1.5707963267948966 0</pose>",
                          "<pose>0.013 0 0 0 1.5707963267948966 0</pose>")
    link7 = link7.replace("<length>0.020</length>", "<length>0.026</length>")
    link7 = link7.replace("<spring_stiffness>0.025</spring_stiffness>", "<spring_stiffness>0.010</spring_stiffness>")
    link7 = link7.replace('<pose relative_to="link_7">0.020 0 0 0 0 0</pose>',
                          '<pose relative_to="link_7">0.026 0 0 0 0 0</pose>')
    companion = companion_path(models_directory() / "finger.sdf").read_text()
    sdf, _ = write_model(folder / "soft_dip.sdf", head + '<link name="link_7">' + link7, lambda name: companion)
    return sdf


@pytest.fixture(scope="module")
def soft_dip(tmp_path_factory):
    sdf = soft_dip_model(tmp_path_factory.mktemp("soft_dip"))
    finger = load_finger(str(sdf))
    assert finger.stiffness_Nm_per_rad[6] == 0.010 and finger.link_lengths_m[6] == pytest.approx(0.026)
    assert finger.upper_limits_rad[6] == DIP_LIMIT_rad
    return str(sdf), finger


@pytest.fixture(scope="module")
def limited(soft_dip):
    _, finger = soft_dip
    return solve_equilibrium(finger, [LIMIT_CYLINDER], TENDON_N)


@pytest.fixture(scope="module")
def simulated(soft_dip):
    model, _ = soft_dip
    return simulate([LIMIT_CYLINDER], TENDON_N, model=model, mu=0.0)


def plant_joint_torques(model: str, q: np.ndarray, tendon_N: float, contacts) -> np.ndarray:
    """Spring, tendon and contact torques at every joint from the plant itself: its force elements
    (gravity off), T r_i with r from the companion file, J_P^T (-f n) with the plant's Jacobian at each
    contact point (the object pushes the finger back along -n)."""
    from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

    plant, _ = load_plant(model)
    context = plant.CreateDefaultContext()
    companion = yaml.safe_load(companion_path(model).read_text())
    joints = [plant.GetJointByName(entry["name"]) for entry in companion["joints"]]
    for joint, angle in zip(joints, q):
        joint.set_angle(context, angle)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    tau = forces.generalized_forces().copy()
    tau += tendon_N * np.array([entry["pulley_radius_m"] for entry in companion["joints"]])
    for contact in contacts:
        body = plant.GetBodyByName(companion["links"][contact.link - 1]["name"])
        p_WP = np.array([*contact.point_m, 0.0])
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, body.body_frame(),
                                                    X_WB.inverse() @ p_WP, plant.world_frame(),
                                                    plant.world_frame())
        center = np.array([*LIMIT_CYLINDER.center_m, 0.0])
        normal = (center - p_WP) / np.linalg.norm(center - p_WP)
        tau += J.T @ (-contact.normal_force_N * normal)
    order = [joint.velocity_start() for joint in joints]
    return tau[order]


# -- joint limits ------------------------------------------------------------------------------------


def test_the_equilibrium_stays_inside_the_limits(soft_dip, limited):
    _, finger = soft_dip
    assert np.all(limited.q_rad <= finger.upper_limits_rad + 1e-12)
    assert np.all(limited.q_rad >= finger.lower_limits_rad - 1e-12)
    assert limited.at_limit == (7,)
    assert limited.q_rad[6] == DIP_LIMIT_rad
    # An upper limit pushes back (toward extension).
    assert limited.limit_torque_Nm[7] < 0
    assert limited.residual_Nm <= 1e-8


def test_the_limit_torque_balances_the_joint_equation(soft_dip, limited):
    """From the plant's own springs, tendon and contact Jacobians: every free joint balances, and the
    DIP joint is held by exactly the reported limit torque."""
    model, _ = soft_dip
    tau = plant_joint_torques(model, limited.q_rad, TENDON_N, limited.contacts)
    rho = limited.limit_torques_Nm
    # 1e-9 N m: Newton's residual (1e-12) and the plant's round-off; the limit torque is ~1e-2 N m and a
    # contact force 1 % off moves a joint's balance by >= 1e-5 N m.
    np.testing.assert_allclose(tau + rho, 0.0, atol=1e-9)
    assert abs(rho[6]) > 1e-3  # the limit holds a real torque
    assert np.all(rho[:6] == 0.0)


def test_sap_stops_at_the_same_limit_on_the_same_links(soft_dip, limited, simulated):
    """SAP enforces the limit on its own: same DIP angle, same contact links, about the same force."""
    _, finger = soft_dip
    # Not `settled` by 5 s: the frictionless tip cap slides slowly along the cylinder toward the rest state
    # (joint speeds 0.05 rad/s at 5 s, 0.024 at 10 s, the configuration 5e-3 and 2.4e-3 rad from the
    # equilibrium's, measured), so the comparison below is of the state SAP is converging to.
    # 1e-4 rad: SAP's limit constraint is compliant (measured 2.5e-6 rad past it).
    assert simulated.q_rad[6] == pytest.approx(DIP_LIMIT_rad, abs=1e-4)
    located = locate_contacts(finger, simulated.q_rad, simulated.contacts)
    assert tuple(forces_by_link(located)) == limited.contact_links == (7,)
    # 2 %: SAP's compliant point contact and limit against the rigid equilibrium (measured 0.1 %).
    assert forces_by_link(located)[7] == pytest.approx(limited.forces_by_link()[7], rel=0.02)
    # The whole configuration agrees (measured within 2e-3 rad): the rest of the finger stopped alike.
    np.testing.assert_allclose(simulated.q_rad, limited.q_rad, atol=1e-2)


def test_the_tendon_sweep_respects_the_limits(soft_dip):
    _, finger = soft_dip
    sweep = sweep_link(finger, 6, points=4)
    assert np.all(sweep.q_rad <= finger.upper_limits_rad + 1e-12)
    assert np.all(sweep.q_rad >= finger.lower_limits_rad - 1e-12)
    # The DIP joint closes freely onto its limit (3.5 N x 4 mm / 0.010 N m/rad = 1.4 rad) and stays there.
    np.testing.assert_allclose(sweep.q_rad[:, 6], DIP_LIMIT_rad, atol=1e-12)
    assert sweep.at_limit == (7,)


def test_region_planes_follow_the_limits(soft_dip):
    """The PIP-DIP plane ends at the DIP limit; a point beyond it is never stable, whatever the forces."""
    _, finger = soft_dip
    plane = pip_dip_plane(finger, 21)
    assert plane.y[-1] == DIP_LIMIT_rad and plane.x[-1] == 1.6  # PIP limit 1.92 > 1.6
    beyond = RegionPlane(plane.name, plane.x_label, plane.y_label, plane.units, plane.x,
                         np.linspace(0.0, 2.0, 21), plane.posture_rad, plane.contact_at)
    result = region(finger, (2, 6, 7), TENDON_N, "elastic", beyond)
    outside = beyond.y > DIP_LIMIT_rad
    positive = np.all(result.forces_N > 0, axis=-1) & ~result.singular
    assert np.any(positive[outside])  # the closed form alone would call some of them stable
    assert not np.any(result.stable[outside])
    np.testing.assert_array_equal(result.stable[~outside], positive[~outside])


# -- contacts at joints ------------------------------------------------------------------------------


def test_touched_links_at_and_between_joints(finger):
    lengths = finger.link_lengths_m
    assert touched_links(finger, 3, 0.5 * lengths[2]) == (3,)
    assert touched_links(finger, 3, 0.4 * JOINT_ZONE_m) == (2, 3)
    assert touched_links(finger, 3, lengths[2] - 0.4 * JOINT_ZONE_m) == (3, 4)
    assert touched_links(finger, 1, 0.0) == (1,)  # the base joint: the palm is no link
    assert touched_links(finger, 7, lengths[6]) == (7,)  # the fingertip
    assert touched_links(finger, 3, None) == (3,)
    with pytest.raises(ValueError):
        Contact(link=3, object=0, normal_force_N=1.0, tangential_force_N=0.0, point_m=(0, 0), links=(4, 5))


@pytest.fixture(scope="module")
def article_finger():
    return load_finger(ARTICLE_MODEL)


@pytest.fixture(scope="module")
def joint_placement(article_finger):
    """A 60 mm cylinder centre whose frictionless equilibrium presses the joint between links 1 and 2 of the
    calibrated finger: along y = 38.6 mm the contact moves from link 1 (x = 10 mm) to link 2 (x = 35 mm) and
    passes the joint in a window of ~50 um of x; bisection on x finds it (whatever the calibration's springs)."""
    y = 0.0386

    def contacts_at(x):
        return solve_equilibrium(article_finger, [Cylinder(0.06, (x, y))], TENDON_N).contacts

    low, high = 0.010, 0.035
    assert 1 in {c.link for c in contacts_at(low)} and 1 not in {c.link for c in contacts_at(high)}
    for _ in range(40):
        middle = 0.5 * (low + high)
        contacts = contacts_at(middle)
        if any(c.links == (1, 2) for c in contacts):
            return (middle, y)
        if 1 in {c.link for c in contacts}:
            low = middle
        else:
            high = middle
    raise AssertionError("no placement along y = 38.6 mm presses the joint between links 1 and 2")


def test_a_contact_at_a_joint_is_reported_there_with_both_links(article_finger, joint_placement):
    """The calibrated finger (link 2 is 3 mm) on a 60 mm cylinder pressing the joint between links 1 and 2:
    the contact's point lies within the joint zone of O_2 (the test's own kinematics), so it is reported
    at joint 2 with links 1 and 2, and the contact set counts both."""
    finger = article_finger
    cylinder = Cylinder(0.06, joint_placement)
    result = solve_equilibrium(finger, [cylinder], TENDON_N)
    origins, axes = reference_pose(result.q_rad, finger.link_lengths_m)
    near = []
    for contact in result.contacts:
        # The axis point under the contact (the surface point minus d along the contact normal).
        center = np.asarray(cylinder.center_m)
        normal = (center - np.asarray(contact.point_m)) / np.linalg.norm(center - np.asarray(contact.point_m))
        axis_point = np.asarray(contact.point_m) - finger.contact_surface_offset_m[contact.link - 1] * normal
        distances = np.linalg.norm(origins - axis_point, axis=1)
        if distances[1] < JOINT_ZONE_m:
            near.append(contact)
    (at_joint,) = near
    assert at_joint.link in (1, 2) and at_joint.links == (1, 2) and at_joint.joint == 2
    assert {1, 2} <= set(result.contact_links)
    (entry,) = joint_contacts(result.contacts)
    assert entry["joint"] == 2 and entry["links"] == [1, 2]
    assert entry["normal_force_N"] == pytest.approx(sum(entry["split_N"].values()), rel=1e-12)
    assert entry["normal_force_N"] == pytest.approx(
        sum(c.normal_force_N for c in result.contacts if c.links == (1, 2)), rel=1e-12)
    # The same placement in SAP also touches both links there.
    simulated = simulate([cylinder], TENDON_N, model=ARTICLE_MODEL, mu=0.0, max_time_s=3.0)
    located = locate_contacts(finger, simulated.q_rad, simulated.contacts)
    assert {1, 2} <= set(forces_by_link(located))


def test_a_planned_267_keeps_its_contacts_inside_their_links(article_finger):
    """`plan --target 2,6,7` on the calibrated finger (60 mm cylinder): the verified closing at the planned
    placement touches links 2, 6 and 7 each at least the joint zone away from both of the link's joints
    (distances from the test's own kinematics), the fingertip end excepted."""
    from drake_hand.optimization.planning import plan_placement

    finger = article_finger
    plan = plan_placement(finger, 0.06, (2, 6, 7), TENDON_N, box=((0.0, 0.012), (0.042, 0.048)), seed_grid=(3, 3),
                          programs_per_target=1, find_min_tendon=False, progress=False)
    assert plan.achievable and plan.placement.contacts == (2, 6, 7) and plan.placement.margin_N > 0
    cylinder = Cylinder(0.06, plan.placement.center_m)
    result = solve_equilibrium(finger, [cylinder], TENDON_N)
    assert sorted(c.link for c in result.contacts) == [2, 6, 7]
    assert_contacts_inside_links(finger, result, JOINT_ZONE_m)


def test_equilibrium_json_lists_the_joints_at_a_limit_and_the_joint_contacts(capsys, soft_dip, joint_placement):
    import json

    from drake_hand.cli import main

    model, _ = soft_dip
    code = main(["equilibrium", "--model", model, "--diameter", "0.06", "--center", "0.070,0.0445", "--tendon", "5",
                 "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(out)
    assert data["at_limit"] == [7] and data["limit_torque_Nm"]["7"] < 0
    assert data["q_rad"][6] == DIP_LIMIT_rad and data["joint_contacts"] == []
    assert [contact["links"] for contact in data["contacts"]] == [[7]]
    center = f"{joint_placement[0]!r},{joint_placement[1]!r}"
    code = main(["equilibrium", "--model", ARTICLE_MODEL, "--diameter", "0.06", "--center", center, "--json"])
    data = json.loads(capsys.readouterr()[0])
    assert code == 0 and data["at_limit"] == []
    assert [entry["links"] for entry in data["joint_contacts"]] == [[1, 2]]
    assert data["contact_links"][:2] == [1, 2]
