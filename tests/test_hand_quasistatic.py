"""The hand's quasi-static frictional grasp: each finger as the planar finger, equilibrium from the
plant, held and dropped free objects, bad input."""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from drake_hand.errors import InputError, SolverError
from drake_hand.physics.geometry.objects import Cylinder, GraspCylinder, held_limit_m
from drake_hand.physics.model.finger_spec import write_finger_model
from drake_hand.physics.model.hand import GLASS_GRAVITY_P_m_per_s2, load_hand, load_hand_plant
from drake_hand.physics.model.hand_spec import FINGER_NAMES, load_hand_spec
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver
from drake_hand.physics.quasistatic.hand import (
    DEFAULT_GRASP_TENDON_N,
    HandGraspSolver,
    HandQuasistaticParameters,
    default_cylinder,
)
from drake_hand.physics.simulation.hand import simulate_hand_grasp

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
    settings = dict(mu=mu, steps=40, trust_region_rad=0.04, tolerance=None, events=True)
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


def test_free_object_at_the_default_pose_rests_turned_as_in_sap(hand, free_grasp):
    """Released under gravity along its axis, the 50 mm cylinder comes to rest in the default grasp, its wrench
    balanced, but turned past the held rule's 10 deg: not held, as the SAP simulation finds (7.6 mm, 10.3 deg)."""
    result = free_grasp
    assert result.converged and result.held is False and result.not_held_reason.startswith("it turned")
    assert result.displacement_m < held_limit_m(result.parameters.held_displacement_m)
    simulated = simulate_hand_grasp(result.cylinder, DEFAULT_GRASP_TENDON_N, free=True, mu=0.5)
    assert simulated.held is False
    # The closing is converged; its release is not refined by the ramp (module docstring): released after a ramp of
    # twice the increments it comes to the same verdict, at a rest 2.2 mm away (measured: 5.1 mm and 10.2 deg
    # against 7.2 mm and 14.8 deg; the middle finger's link 3 0.72 against 0.08 N). The check allows 3 mm.
    finer = HandGraspSolver(result.cylinder, HandQuasistaticParameters(tolerance=None, steps=2 * result.steps),
                            free=True).grasp(DEFAULT_GRASP_TENDON_N)
    assert finer.held is False
    assert np.linalg.norm(finer.object_center_m - result.object_center_m) < 3e-3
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
    assert result.displacement_m > held_limit_m(result.parameters.held_displacement_m)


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


# -- held means held: the rule, the object record, the size limit ----------------------------------------

def _turned(axis, angle_rad: float) -> np.ndarray:
    """Rodrigues' rotation about a unit ``axis`` (written here, not the library's)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle_rad) * K + (1 - math.cos(angle_rad)) * K @ K


@pytest.mark.parametrize("drift_mm, turn_deg, held", [
    (9.0, 5.0, True), (0.0, 9.9, True), (9.9, 0.0, True),
    (12.0, 0.0, False), (12.0, 5.0, False), (0.0, 15.0, False), (9.0, 15.0, False), (12.0, 15.0, False)])
def test_held_rule_on_constructed_drifts_and_turns(drift_mm, turn_deg, held):
    """A placed pose moved by a drift along an oblique direction and turned about an oblique axis: held within
    10 mm and 10 deg, not beyond either (the rule's default, applied to the poses as the solver applies it)."""
    from pydrake.math import RigidTransform, RotationMatrix

    from drake_hand.physics.geometry.objects import HeldRule, pose_change

    R0 = _turned((0.3, -0.5, 0.8), 1.1)
    p0 = np.array([0.02, -0.01, 0.035])
    direction = np.array([1.0, 2.0, -2.0]) / 3.0
    R1 = _turned((-0.6, 0.2, 0.7), math.radians(turn_deg)) @ R0
    p1 = p0 + 1e-3 * drift_mm * direction
    placed, final = RigidTransform(RotationMatrix(R0), p0), RigidTransform(RotationMatrix(R1), p1)
    displacement, rotation = pose_change(placed, final)
    assert displacement == pytest.approx(1e-3 * drift_mm, abs=1e-15)
    assert rotation == pytest.approx(math.radians(turn_deg), abs=1e-9)
    rule = HeldRule()
    assert rule.holds_pose(placed, final) is held
    assert (rule.why_not(displacement, rotation) is None) is held
    with pytest.raises(InputError, match="held rotation"):
        HeldRule(rotation_rad=4.0)


def _quaternion_matrix(w, x, y, z) -> np.ndarray:
    """The rotation matrix of a unit quaternion (w, x, y, z), the textbook formula."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_object_record_rebuilds_the_pose_and_balances_from_the_json(free_grasp):
    """The JSON alone: the quaternion reproduces the rotation matrix, the displacement and rotation follow from
    the placed and final poses, and the contacts' forces (normal + friction vector, one record shape for palm and
    digits) balance the weight about the centre (a uniform cylinder's centre of mass is its centre)."""
    import json

    answer = json.loads(json.dumps(free_grasp.as_dict()))
    record = answer["object"]
    assert record["shape"]["kind"] == "cylinder" and record["mass_kg"] == pytest.approx(0.2)
    R = np.array(record["rotation_matrix"])
    q = np.array(record["quaternion_wxyz"])
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(_quaternion_matrix(*q), R, atol=1e-12)
    placed = record["placed"]
    R0 = np.array(placed["rotation_matrix"])
    np.testing.assert_allclose(_quaternion_matrix(*placed["quaternion_wxyz"]), R0, atol=1e-12)
    turn = math.acos(max(-1.0, min(1.0, (np.trace(R @ R0.T) - 1) / 2)))
    assert record["rotation_rad"] == pytest.approx(turn, abs=1e-6)
    drift = np.array(record["position_m"]) - np.array(placed["position_m"])
    assert record["displacement_m"] == pytest.approx(np.linalg.norm(drift), abs=1e-15)
    assert record["held"] == (record["displacement_m"] <= 0.010 and record["rotation_rad"] <= math.radians(10))
    # The wrench balance from the contacts.
    contacts = answer["contacts"]
    assert {c["digit"] for c in answer["palm_contacts"]} == {"palm"}
    keys = {"digit", "link", "links", "normal_force_N", "friction_N", "friction_vector_N", "point_m", "normal", "mode"}
    for c in contacts + answer["palm_contacts"] + [c for f in answer["fingers"] for c in f["contacts"]]:
        assert set(c) == keys
        assert isinstance(c["friction_N"], float)
        assert c["friction_N"] == pytest.approx(np.linalg.norm(c["friction_vector_N"]), abs=1e-15)
    gravity = np.array([0.0, 9.81, 0.0])      # the glass pose: along the palm's +y
    center = np.array(record["position_m"])
    forces = [c["normal_force_N"] * np.array(c["normal"]) + np.array(c["friction_vector_N"]) for c in contacts]
    force = sum(forces) + record["mass_kg"] * gravity
    torque = sum(np.cross(np.array(c["point_m"]) - center, F) for c, F in zip(contacts, forces))
    wrench = record["wrench"]
    np.testing.assert_allclose(wrench["center_of_mass_m"], center, atol=1e-12)
    np.testing.assert_allclose(wrench["residual_force_N"], force, atol=1e-12)
    np.testing.assert_allclose(wrench["residual_torque_Nm"], torque, atol=1e-12)
    # At rest (rest tolerance 1e-6 N; hand points phi < 1e-6 m from the object's, forces of a few N).
    assert np.linalg.norm(force) < 1e-5 and np.linalg.norm(torque) < 1e-5


def test_larger_than_the_hand_can_hold(hand):
    """The size limit comes from the longest finger (the middle: 45 + 26 + 17 mm): D_max = 4 L / pi."""
    from drake_hand.physics.geometry import shapes
    from drake_hand.physics.quasistatic.hand import hand_span_m

    span = 4 * (0.045 + 0.026 + 0.017) / math.pi
    assert hand_span_m(hand) == pytest.approx(span, rel=1e-5)
    with pytest.raises(InputError, match=rf"larger than the hand can hold: 0.2 m > {span:.3g} m"):
        default_cylinder(hand, 0.2)
    big_box = shapes.GraspObject(shapes.Box((0.12, 0.3, 0.12)), [0.0, 0.0, 0.1], 0.2)
    with pytest.raises(InputError, match="the box is larger than the hand can hold"):
        HandGraspSolver(big_box)


def _obj_text(vertices, faces) -> str:
    return "".join(f"v {x} {y} {z}\n" for x, y, z in vertices) + "".join(
        "f " + " ".join(str(i + 1) for i in face) + "\n" for face in faces)


@pytest.mark.parametrize("case, message", [("dented", "not convex"), ("open", "not closed")])
def test_cli_refuses_a_mesh_that_is_not_convex_or_not_closed(tmp_path, capsys, case, message):
    """`hand grasp --object mesh,PATH` on a dented or an open 40 mm cube: exit 2, one line, no traceback."""
    from drake_hand.cli import main

    h = 0.02
    vertices = [(x, y, z) for x in (-h, h) for y in (-h, h) for z in (-h, h)]
    # Faces wound counter-clockwise seen from outside (vertex index = 4 x + 2 y + z over {0, 1}).
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    if case == "open":
        faces = faces[1:]
    else:  # the +z face replaced by four triangles around its centre pushed 10 mm in
        vertices = vertices + [(0.0, 0.0, h - 0.01)]
        faces = [f for f in faces if f != (1, 5, 7, 3)] + [(1, 5, 8), (5, 7, 8), (7, 3, 8), (3, 1, 8)]
    path = tmp_path / f"{case}.obj"
    path.write_text(_obj_text(vertices, faces))
    code = main(["hand", "grasp", "--object", f"mesh,{path}", "--json"])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in err, err


def test_shipped_meshes_pass_the_checks():
    """Every mesh in models/objects/ is closed and convex (it loads) and is one of the shipped objects."""
    from drake_hand.physics.geometry import shapes
    from drake_hand.physics.model.finger import models_directory

    meshes = sorted((models_directory() / "objects").glob("*.obj"))
    assert meshes
    for path in meshes:
        assert shapes.ConvexMesh(str(path)).volume_m3 > 0
    assert {path.stem for path in meshes} <= set(shapes.shipped_objects())


@pytest.mark.parametrize("argv", [["--diameter", "0.2"], ["--object", "sphere,0.15"]])
def test_cli_says_larger_than_the_hand_can_hold(capsys, argv):
    """Too large for the hand: exit 2 and one line naming both sizes, not an overlap."""
    from drake_hand.cli import main

    assert main(["hand", "grasp", *argv, "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1
    assert "larger than the hand can hold" in err and "> 0.112 m" in err and "overlap" not in err, err


@pytest.mark.parametrize("text, words", [("box,0.05,0.05,0.15", "box 50 x 50 x 150 mm"),
                                         ("sphere,0.06", "sphere D = 60 mm")])
def test_hand_grasp_prints_an_object_of_any_shape(text, words, capsys):
    """The human output of `hand grasp --object` names the shape and its sizes (it read a cylinder's
    centre_m and failed with a KeyError for other shapes)."""
    from drake_hand.cli import main

    assert main(["hand", "grasp", "--object", text]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith(words) and "fixed" in first
