"""The hand's quasi-static frictional grasp: each finger as the planar finger, equilibrium from the
plant, held and dropped free objects, bad input."""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from drake_hand.errors import InputError, SolverError
from drake_hand.physics.finger_spec import write_finger_model
from drake_hand.physics.hand_model import GLASS_GRAVITY_P_m_per_s2, load_hand, load_hand_plant
from drake_hand.physics.hand_quasistatic import (
    DEFAULT_GRASP_TENDON_N,
    HandGraspSolver,
    HandQuasistaticParameters,
    default_cylinder,
)
from drake_hand.physics.hand_spec import FINGER_NAMES, load_hand_spec
from drake_hand.physics.objects import Cylinder, GraspCylinder, held_limit_m
from drake_hand.physics.quasistatic import QuasistaticParameters, QuasistaticSolver

TENDON_N = 5.0
DIAMETER_m = 0.05


@pytest.fixture(scope="module")
def hand_spec():
    return load_hand_spec()


@pytest.fixture(scope="module")
def hand():
    return load_hand()


@pytest.fixture(scope="module")
def fixed_grasp(hand):
    cylinder = default_cylinder(hand, DIAMETER_m)
    return HandGraspSolver(cylinder, HandQuasistaticParameters(mu=0.5)).grasp(DEFAULT_GRASP_TENDON_N)


@pytest.fixture(scope="module")
def free_grasp(hand):
    cylinder = default_cylinder(hand, DIAMETER_m)
    return HandGraspSolver(cylinder, HandQuasistaticParameters(mu=0.5), free=True).grasp(DEFAULT_GRASP_TENDON_N)


# -- each finger of the hand as the planar finger ---------------------------------------------------------

@pytest.mark.parametrize("mu", [0.0, 0.5])
@pytest.mark.parametrize("name", FINGER_NAMES)
def test_each_finger_closes_as_the_planar_finger(hand_spec, tmp_path, name, mu):
    """A finger of the hand alone closes on a cylinder normal to its plane as the planar solver on its own SDF.

    The planar finger's cylinder (finger base frame: x along the straight finger, y palmar) sits
    over its straight proximal phalanx; in the palm frame the finger's base is (L/2, y_finger, -d),
    finger x = palm x, finger y = palm z.
    """
    placement = hand_spec.finger(name)
    spec = placement.spec
    sdf, _ = write_finger_model(spec, tmp_path / "f.sdf")
    d = spec.surface_offset_m
    x_f = 0.5 * sum(spec.link_lengths_m[:4]) + 0.01
    y_f = d + 0.5 * 0.04 + 0.0005  # surface offset + D/2 + clearance
    # The same fixed ramp for both (20 steps at this trust box take the two solvers along different
    # paths at mu 0.5 that a finer ramp joins: measured 0.015 N apart at 20 steps, 1e-4 at 40).
    settings = dict(mu=mu, steps=40, trust_region_rad=0.04, tolerance=None)
    expected = QuasistaticSolver([Cylinder(0.04, (x_f, y_f))], QuasistaticParameters(**settings),
                                 model=str(sdf)).close(TENDON_N)
    cylinder = GraspCylinder(0.04, (0.5 * hand_spec.palm_size_m[0] + x_f, placement.y_m, y_f - d), length_m=0.05)
    dut = HandGraspSolver(cylinder, HandQuasistaticParameters(**settings), digits=(name,)).grasp(TENDON_N)
    assert dut.contact_links == {name: expected.contact_links}
    forces = dut.forces_by_link(name)
    links = expected.contact_links
    if mu == 0:
        # The frictionless rest state is unique: both stop when no step changes a spring torque by
        # more than 1e-8 N m, i.e. within 4e-7 rad on the softest (0.025 N m/rad) hinge and ~1e-6 N
        # at a contact a centimetre from a joint (measured 2e-9 rad, 1e-11 N).
        np.testing.assert_allclose([forces[k] for k in links], [expected.forces_by_link()[k] for k in links],
                                   atol=1e-6)
        np.testing.assert_allclose(dut.q_rad[name], expected.q_rad, atol=1e-6)
    else:
        # With the edge of the 8-edge cone along the link, the feasible steps are the planar
        # program's exactly, but a sticking rest state is one point of a set of admissible
        # equilibria and the creep iteration at rest (round-off at the degenerate in-between
        # edges) lands on another point of it: measured 1.1e-3 N and 7e-6 rad apart.
        np.testing.assert_allclose([forces[k] for k in links], [expected.forces_by_link()[k] for k in links],
                                   atol=5e-3)
        np.testing.assert_allclose(dut.q_rad[name], expected.q_rad, atol=5e-5)
        # The friction in the finger plane: the planar f_t on the link along t = -E n (finger
        # frame), t mapped to the palm frame (finger x -> palm x, finger y -> palm z); the hand
        # reports the force on the object, opposite.
        planar = {c.link: c for c in expected.contacts}
        for contact in dut.contacts:
            n = np.asarray(contact.normal)
            t = np.array([n[2], 0.0, -n[0]])  # -E n in the plane, E = [[0, -1], [1, 0]]
            assert -np.asarray(contact.friction_N) @ t == pytest.approx(planar[contact.link].tangential_force_N,
                                                                     abs=5e-3)


# -- equilibrium at rest from the plant ---------------------------------------------------------------------

def hand_state(plant, hand, result):
    """A plant context at the result's joint angles."""
    context = plant.CreateDefaultContext()
    for digit in hand.digits:
        instance = plant.GetModelInstanceByName(digit.instance)
        chain = result.q_rad.get(digit.name, digit.finger.spring_reference_rad)
        for joint_name, angle in zip(digit.finger.joint_names, chain):
            plant.GetJointByName(joint_name, instance).set_angle(context, float(angle))
        servos = result.servo_rad.get(digit.name, [servo.command_rad for servo in digit.servos])
        for servo, angle in zip(digit.servos, servos):
            plant.GetJointByName(servo.joint, instance).set_angle(context, float(angle))
    return context


def plant_residual(hand, result, gravity_m_per_s2=(0.0, 0.0, 0.0)):
    """max |T r - K (q - q0) + tau_g - sum J^T F| over the active joints, recomputed from a fresh plant."""
    plant, _ = load_hand_plant(gravity_m_per_s2=gravity_m_per_s2)
    context = hand_state(plant, hand, result)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    world = plant.world_frame()
    worst, rows = 0.0, []
    for name in result.q_rad:
        digit = hand.digit(name)
        instance = plant.GetModelInstanceByName(digit.instance)
        finger = digit.finger
        joints = [plant.GetJointByName(s.joint, instance) for s in digit.servos] + \
            [plant.GetJointByName(j, instance) for j in finger.joint_names]
        q = np.array([joint.get_angle(context) for joint in joints])
        k = np.array([s.stiffness_Nm_per_rad for s in digit.servos] + list(finger.stiffness_Nm_per_rad))
        q0 = np.array([s.command_rad for s in digit.servos] + list(finger.spring_reference_rad))
        r = np.array([0.0] * len(digit.servos) + list(finger.pulley_radii_m))
        columns = [joint.velocity_start() for joint in joints]
        tau = result.tendon_N[name] * r - k * (q - q0) + tau_g[columns]
        for contact in result.contacts:
            if contact.digit != name:
                continue
            body = plant.GetBodyByName(finger.link_names[contact.link - 1], instance)
            X_WB = plant.EvalBodyPoseInWorld(context, body)
            J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, body.body_frame(),
                                                        X_WB.inverse() @ np.asarray(contact.point_m), world, world)
            tau = tau - J[:, columns].T @ contact.force_N
        worst = max(worst, float(np.max(np.abs(tau))))
    for contact in result.contacts:
        if contact.digit == "palm":
            rows.append(np.zeros((3, plant.num_velocities())))
            continue
        digit = hand.digit(contact.digit)
        instance = plant.GetModelInstanceByName(digit.instance)
        body = plant.GetBodyByName(digit.finger.link_names[contact.link - 1], instance)
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        rows.append(plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, body.body_frame(),
                                                            X_WB.inverse() @ np.asarray(contact.point_m), world, world))
    return worst, plant, rows


def check_contacts(result):
    mu = result.parameters.mu
    for contact in result.contacts:
        friction, n = np.asarray(contact.friction_N), np.asarray(contact.normal)
        # The duals are >= 0 to the interior point's 1e-12: friction inside the (inscribed) cone,
        # tangent to the surface, to round-off.
        assert np.linalg.norm(friction) <= mu * contact.normal_force_N * (1 + 1e-9) + 1e-12
        assert abs(friction @ n) < 1e-12 * (1 + contact.normal_force_N)
        assert contact.normal_force_N > 0


def test_fixed_grasp_equilibrium_from_the_plant(hand, fixed_grasp):
    """Every active joint balances at rest with the plant's own Jacobians at the reported contact points."""
    result = fixed_grasp
    residual, plant, rows = plant_residual(hand, result)
    # The forces are those of the last program, whose step changed no spring torque by more than
    # the 1e-8 N m rest tolerance; the witness points moved by that step (~1e-9 m) too.
    assert residual < 1e-7
    assert result.residual_Nm < 1e-7
    check_contacts(result)
    # Every digit touches the cylinder; at least 5 contacts (one per digit).
    assert all(result.contact_links[name] for name in hand.digit_names)
    # The reported hand Jacobian is the plant's at the contact points (columns: the joints).
    columns = []
    for name, joint in result.joint_labels:
        instance = plant.GetModelInstanceByName(hand.digit(name).instance)
        columns.append(plant.GetJointByName(joint, instance).velocity_start())
    np.testing.assert_allclose(result.hand_jacobian, np.vstack(rows)[:, columns], atol=1e-12)
    assert result.joint_stiffness.shape == (len(columns), len(columns))
    assert result.held is None and result.displacement_m == 0.0
    assert result.max_penetration_m < 1e-6  # the relaxation's lift-off and the rest step, micrometres at most


def test_free_object_is_held_at_the_default_pose(hand, free_grasp):
    """Released under gravity along its axis, the cylinder comes to rest in the default grasp; its wrench balances."""
    result = free_grasp
    assert result.held is True
    assert result.displacement_m < held_limit_m(result.cylinder, result.parameters.held_displacement_m)
    residual, _, _ = plant_residual(hand, result)
    assert residual < 1e-7  # as for the fixed grasp
    check_contacts(result)
    # The object's wrench from the contacts against its weight, recomputed from the records.
    weight = result.cylinder.mass_kg * np.asarray(GLASS_GRAVITY_P_m_per_s2)
    force = sum(contact.force_N for contact in result.contacts) + weight
    torque = sum(np.cross(np.asarray(contact.point_m) - result.object_center_m, contact.force_N)
                 for contact in result.contacts)
    # At rest the object's regularisation force m |dp| / h^2 is below 1e-6 N; the torque uses the
    # hand's witness points, phi (< 1e-6 m) from the object's, times forces of a few N.
    assert np.linalg.norm(force) < 1e-5
    assert np.linalg.norm(torque) < 1e-6
    # Every loaded contact touches the cylinder where it came to rest: its hand point lies R from
    # the final axis, to the relaxation's lift-off and the last step (micrometres at most), and
    # the normal points at the axis.
    for contact in result.contacts:
        if contact.digit == "palm":
            assert contact.point_m[2] == pytest.approx(0.0, abs=1e-15)
            continue
        offset = np.asarray(contact.point_m) - result.object_center_m
        radial = offset - (offset @ result.object_axis) * result.object_axis
        assert np.linalg.norm(radial) == pytest.approx(result.cylinder.radius_m, abs=1e-6)
        np.testing.assert_allclose(contact.normal, -radial / np.linalg.norm(radial), atol=1e-6)
    assert result.max_contact_gap_m < 1e-6
    # The weight along the axis is carried by friction alone (normals are across the axis).
    axial = sum(np.asarray(contact.friction_N) for contact in result.contacts) @ result.object_axis
    assert axial == pytest.approx(-weight @ result.object_axis, rel=1e-3)


@pytest.mark.parametrize("case", ["one finger", "frictionless"])
def test_free_object_is_dropped(hand, case):
    """One index finger cannot hold it; nor can the whole hand without friction (its weight is along the axis)."""
    cylinder = default_cylinder(hand, DIAMETER_m)
    digits = ("index",) if case == "one finger" else None
    mu = 0.5 if case == "one finger" else 0.0
    dut = HandGraspSolver(cylinder, HandQuasistaticParameters(mu=mu), free=True, digits=digits)
    result = dut.grasp(DEFAULT_GRASP_TENDON_N)
    assert result.held is False
    assert result.displacement_m > held_limit_m(result.cylinder, result.parameters.held_displacement_m)


# -- bad input -------------------------------------------------------------------------------------------

def test_bad_placements(hand):
    (x0, x1), _, _ = hand.palm_box_m
    with pytest.raises(InputError, match="palm"):
        HandGraspSolver(GraspCylinder(0.05, (0.0, 0.0, 0.02)))          # z < R: into the palm
    with pytest.raises(InputError, match="open hand"):
        HandGraspSolver(GraspCylinder(0.03, (x1 + 0.02, 0.0, 0.0)))      # across the straight fingers
    with pytest.raises(InputError, match="out of reach"):
        HandGraspSolver(GraspCylinder(0.03, (0.0, 0.0, 0.3))).grasp(5.0)  # 30 cm above the palm
    with pytest.raises(InputError, match="end"):
        # 20 mm long at the middle of the palm: the index and little fingers meet its ends.
        HandGraspSolver(GraspCylinder(0.05, default_cylinder(hand, 0.05).center_m, length_m=0.02)).grasp(5.0)
    with pytest.raises(InputError, match="digits"):
        HandGraspSolver(default_cylinder(hand, 0.05), digits=("pinky",))
    with pytest.raises(InputError, match="not among"):
        HandGraspSolver(default_cylinder(hand, 0.05), digits=("index",)).grasp({"thumb": 3.0})
    with pytest.raises(InputError, match="out of reach"):
        default_cylinder(hand, 0.05, reach_tendon_N=0.01)


def test_link_gravity_and_per_digit_tensions(hand):
    """The links' weight (palm vertical, gravity along +y) and a tension per digit: the plant's statics hold."""
    gravity = (0.0, 9.81, 0.0)
    tensions = {"index": 6.0, "middle": 7.0, "thumb": 9.0}
    dut = HandGraspSolver(default_cylinder(hand, DIAMETER_m),
                          HandQuasistaticParameters(link_gravity=True, gravity_m_per_s2=gravity),
                          digits=tuple(tensions))
    result = dut.grasp(tensions)
    assert result.tendon_N == tensions
    assert set(result.contact_links) == set(tensions)
    residual, _, _ = plant_residual(hand, result, gravity)
    assert residual < 1e-7  # the rest tolerance, as without gravity
    check_contacts(result)


def test_moving_the_cylinder_reuses_the_solver(hand, fixed_grasp):
    """move_cylinder then grasp gives what a fresh solver gives; a rejected placement keeps the old one."""
    dut = HandGraspSolver(default_cylinder(hand, 0.04), HandQuasistaticParameters(mu=0.5))
    dut.move_cylinder(fixed_grasp.cylinder)
    result = dut.grasp(DEFAULT_GRASP_TENDON_N)
    # The same programs from the same start: identical to round-off.
    for name in hand.digit_names:
        np.testing.assert_allclose(result.q_rad[name], fixed_grasp.q_rad[name], atol=1e-12)
    with pytest.raises(InputError, match="palm"):
        dut.move_cylinder(GraspCylinder(0.05, (0.0, 0.0, 0.0)))
    assert dut.cylinder == fixed_grasp.cylinder
    # After a grasp the placement is checked against the open hand again, not the closed one.
    small = default_cylinder(hand, 0.04)
    dut.move_cylinder(small)
    fresh = HandGraspSolver(small, HandQuasistaticParameters(mu=0.5)).grasp(DEFAULT_GRASP_TENDON_N)
    again = dut.grasp(DEFAULT_GRASP_TENDON_N)
    for name in hand.digit_names:
        np.testing.assert_allclose(again.q_rad[name], fresh.q_rad[name], atol=1e-12)


def test_a_grasp_that_never_settles_raises(hand):
    solver = HandGraspSolver(default_cylinder(hand, 0.05), HandQuasistaticParameters(max_rest_programs=1, steps=2))
    with pytest.raises(SolverError, match="never comes to rest"):
        solver.grasp(DEFAULT_GRASP_TENDON_N)


def test_result_records(hand, fixed_grasp):
    """Per-digit tensions by name, contacts in palm-frame arrays, and a JSON-ready summary."""
    result = fixed_grasp
    assert set(result.q_rad) == set(hand.digit_names)
    assert result.contact_points_m.shape == (len(result.contacts), 3)
    assert result.hand_jacobian.shape == (3 * len(result.contacts), len(result.joint_labels))
    summary = result.as_dict()
    assert [f["name"] for f in summary["fingers"]] == list(hand.digit_names)
    assert math.isfinite(summary["solve_time_s"])
