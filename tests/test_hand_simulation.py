"""The hand grasping a cylinder in the SAP simulation: independent checks of its answers.

Placements are computed from the hand's own numbers (palm box, finger bases at x = L/2,
the thumb's CMC frame), never from a link thickness:

* fixed: a 60 mm cylinder across the palm (axis along palm y), its centre 1 mm more than
  R above the palmar face and overhanging the palm's distal edge by R/3 (centre
  x = L/2 - 2R/3): the fingers, flexing up from the edge, meet its side and top;
* free: a 50 mm cylinder midway (in x) between the thumb's CMC and the finger bases, 1 mm
  above the palm, where the thumb wraps it from the wrist side (links 1 and 3) against
  the fingertips. Placements nearer the fingers were measured to be squeezed out toward
  the wrist (the four fingers push it there past the thumb), so they are no "good" one.

Friction: the tests set mu = 0.5 on the whole hand themselves (the SDF's pads' value), so
that a change of the model's friction does not change what they check. The thumb pulls
harder than the fingers (20 N vs 5 N): it opposes four of them.
"""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from drake_hand.errors import InputError
from drake_hand.physics.geometry.objects import GraspCylinder
from drake_hand.physics.model.hand import load_hand, load_hand_plant
from drake_hand.physics.simulation.hand import build_hand_scene, resisted_force, simulate_hand_grasp

D_m = 0.06
FREE_D_m = 0.05
MU = 0.5
FINGER_N = 5.0
THUMB_N = 20.0
LIGHT_kg = 0.05  # a light plastic cylinder: the 5 N fingers hold it against gravity
G_m_per_s2 = 9.81


@pytest.fixture(scope="module")
def hand():
    return load_hand()


def in_front_of_palm(hand, D, *, mass_kg=0.2, beyond_edge_m=None, clearance_m=0.001) -> GraspCylinder:
    """Axis along palm y; centre x = L/2 - R + beyond_edge (default R/3), z = R + clearance."""
    R = D / 2
    beyond = R / 3 if beyond_edge_m is None else beyond_edge_m
    return GraspCylinder(D, (hand.palm_box_m[0][1] - R + beyond, 0.0, hand.palm_box_m[2][1] + R + clearance_m),
                         mass_kg=mass_kg)


def between_thumb_and_fingers(hand, D, *, mass_kg=LIGHT_kg, clearance_m=0.001) -> GraspCylinder:
    """Axis along palm y; centre x midway between the thumb's CMC frame and the finger bases, z = R + clearance."""
    plant, _ = load_hand_plant()
    thumb = next(digit for digit in hand.digits if digit.is_thumb)
    cmc_x = plant.GetFrameByName("thumb_base", plant.GetModelInstanceByName(thumb.instance)).CalcPoseInWorld(
        plant.CreateDefaultContext()).translation()[0]
    x = 0.5 * (cmc_x + hand.palm_box_m[0][1])
    return GraspCylinder(D, (x, 0.0, hand.palm_box_m[2][1] + D / 2 + clearance_m), mass_kg=mass_kg)


def tensions(hand, fingers_N=FINGER_N, thumb_N=THUMB_N) -> dict:
    return {name: (thumb_N if hand.digit(name).is_thumb else fingers_N) for name in hand.digit_names}


@pytest.fixture(scope="module")
def fixed_grasp(hand):
    cylinder = in_front_of_palm(hand, D_m)
    return cylinder, simulate_hand_grasp(cylinder, tensions(hand), mu=MU)


@pytest.fixture(scope="module")
def free_grasp(hand):
    cylinder = between_thumb_and_fingers(hand, FREE_D_m)
    return cylinder, simulate_hand_grasp(cylinder, tensions(hand), free=True, mu=MU, hold_time_s=1.0)


def test_fixed_grasp_every_digit_touches(hand, fixed_grasp):
    _, result = fixed_grasp
    for name in hand.digit_names:
        assert result.contact_links(name), f"{name} does not touch the cylinder"
    assert [entry["name"] for entry in result.fingers()] == list(hand.digit_names)
    assert result.held is None and result.object_displacement_norm_m == 0.0  # fixed object
    # At rest up to SAP's friction creep (measured ~3e-3 rad/s); anything near a closing
    # finger's speed (~1 rad/s) would mean it never came to rest.
    assert result.max_joint_speed_rad_per_s < 0.1


def test_fixed_grasp_contacts_lie_on_the_cylinder(fixed_grasp):
    """Geometry: each contact point is on the side, its normal radial into the axis, friction in the cone."""
    cylinder, result = fixed_grasp
    center, axis = np.asarray(cylinder.center_m), np.asarray(cylinder.axis)
    for contact in result.contacts:
        offset = center - np.asarray(contact.point_m)
        radial = offset - (offset @ axis) * axis
        # The point is the middle of the penetration (~1e-6 m per N at 1e6 N/m): 0.1 mm.
        assert np.linalg.norm(radial) == pytest.approx(cylinder.radius_m, abs=1e-4)
        # The normal is the radial direction toward the axis, to the accuracy of Drake's
        # capsule-cylinder penetration (FCL's GJK/EPA on micrometre depths: measured up to
        # 0.11 rad off): 0.2 rad, and never along the axis.
        radial_unit = radial / np.linalg.norm(radial)
        assert math.acos(min(1.0, float(np.dot(contact.normal, radial_unit)))) < 0.2
        assert abs(float(np.dot(contact.normal, axis))) < 1e-3
        assert contact.normal_force_N > 0
        # Coulomb cone: |f_t| <= mu f_n. The lagged approximation bounds friction by the previous
        # step's normal force, and the thumb's contact stick-slips (its f_n changes from step to
        # step: measured up to 1.04 mu f_n at an end state): 10 %.
        assert np.linalg.norm(contact.friction_N) <= MU * contact.normal_force_N * 1.1
        # Its mode says whether it is on the cone (to 1 %, SAP's sticking contacts sit well inside).
        on_cone = np.linalg.norm(contact.friction_N) >= 0.99 * MU * contact.normal_force_N
        assert contact.mode == ("sliding" if on_cone else "sticking")


def test_fixed_grasp_contact_forces_balance_the_tendons(hand, fixed_grasp):
    """Per joint: T r_i - k_i (q_i - q0_i) + (J_i^T F_hand)_i = 0, with our own plant's Jacobians.

    T r from the tendon's moment arms, the springs from the finger record (the thumb's
    abduction: its servo), F_hand = -(force on the object) at each reported contact point;
    no gravity (fixed object). Nothing comes from the simulation but q and the contacts.
    """
    _, result = fixed_grasp
    plant, _ = load_hand_plant()
    context = plant.CreateDefaultContext()
    for digit in hand.digits:
        instance = plant.GetModelInstanceByName(digit.instance)
        for name, angle in result.joints_rad[digit.name].items():
            plant.GetJointByName(name, instance).set_angle(context, angle)
    tau_contact = np.zeros(plant.num_velocities())
    world = plant.world_frame()
    for contact in result.contacts:
        if contact.digit == "palm":
            continue  # welded: no joint to balance
        instance = plant.GetModelInstanceByName(hand.digit(contact.digit).instance)
        frame = plant.GetBodyByName(hand.digit(contact.digit).finger.link_names[contact.link - 1],
                                    instance).body_frame()
        p_BC = frame.CalcPoseInWorld(context).inverse() @ np.asarray(contact.point_m)
        J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, frame, p_BC, world, world)
        tau_contact -= J.T @ contact.force_N
    tendon = result.tendon_N
    for digit in hand.digits:
        finger = digit.finger
        instance = plant.GetModelInstanceByName(digit.instance)
        rows = []
        for i, name in enumerate(finger.joint_names):
            v = plant.GetJointByName(name, instance).velocity_start()
            spring = -finger.stiffness_Nm_per_rad[i] * (result.joints_rad[digit.name][name]
                                                        - finger.spring_reference_rad[i])
            rows.append((plant.GetJointByName(name, instance), tendon[digit.name] * finger.pulley_radii_m[i],
                         spring + tau_contact[v]))
        for servo in digit.servos:
            v = plant.GetJointByName(servo.joint, instance).velocity_start()
            rows.append((plant.GetJointByName(servo.joint, instance), 0.0,
                         -servo.stiffness_Nm_per_rad * (result.joints_rad[digit.name][servo.joint] - servo.command_rad)
                         + tau_contact[v]))
        for joint, tendon_Nm, rest_Nm in rows:
            q = result.joints_rad[digit.name][joint.name()]
            # Not quite static: the distal links and the thumb stick-slip (SAP's regularised
            # friction; joints at up to ~1e-2 rad/s), leaving inertial torques of up to 0.6 % of
            # the digit's largest tendon torque T r_max (measured, the thumb; fingers ~0.1 %): 2 %.
            tolerance = 0.02 * tendon[digit.name] * float(np.max(finger.pulley_radii_m))
            # On a limit (1e-3 rad: the limit constraint's compliance) the limit's reaction takes
            # the rest, and it can only push the joint off the limit.
            if q > joint.position_upper_limits()[0] - 1e-3:
                assert tendon_Nm + rest_Nm > -tolerance, (digit.name, joint.name())
                assert (digit.name, joint.name()) in result.joints_at_limit
            elif q < joint.position_lower_limits()[0] + 1e-3:
                assert tendon_Nm + rest_Nm < tolerance, (digit.name, joint.name())
            else:
                assert tendon_Nm + rest_Nm == pytest.approx(0.0, abs=tolerance), (digit.name, joint.name())


def test_free_cylinder_is_held_and_its_contacts_carry_its_weight(hand, free_grasp):
    cylinder, result = free_grasp
    assert result.held, result.unsettled_reason
    # Measured ~0.2 mm (it seats against the thumb): a tenth of the 10 mm threshold.
    assert result.object_displacement_norm_m < 0.1 * result.held_displacement_m
    assert result.release_time_s is not None and result.sim_time_s >= result.release_time_s + 1.0 - 1e-9
    # Newton on the object at rest: the contact forces cancel its weight m g (+y, the glass pose).
    # The creep leaves the object at ~3e-4 m/s, nearly unaccelerated: 5 % of m g.
    net = sum((contact.force_N for contact in result.contacts), np.zeros(3))
    np.testing.assert_allclose(net, [0.0, -LIGHT_kg * G_m_per_s2, 0.0], atol=0.05 * LIGHT_kg * G_m_per_s2)
    assert sum(len(result.contact_links(name)) for name in hand.digit_names) >= len(hand.digit_names)


def test_free_cylinder_beyond_the_fingertips_drops(hand):
    """Placed beyond the longest finger's reach, nothing touches it: it falls freely along gravity."""
    reach = max(float(np.sum(digit.finger.link_lengths_m)) for digit in hand.digits if not digit.is_thumb)
    cylinder = in_front_of_palm(hand, D_m, mass_kg=LIGHT_kg, beyond_edge_m=reach + D_m + 0.01)
    result = simulate_hand_grasp(cylinder, tensions(hand), free=True, mu=MU, max_closing_s=0.2)
    assert result.held is False and "dropped" in result.unsettled_reason
    assert result.object_displacement_norm_m > result.held_displacement_m
    # Free fall: the displacement is along +y (gravity), other components from the sampling only.
    d = result.object_displacement_m
    assert d[1] > 0.99 * np.linalg.norm(d)
    # It fell for about sqrt(2 x / g) after release: within one 10 ms sample.
    fall = math.sqrt(2 * d[1] / G_m_per_s2)
    assert result.sim_time_s - result.release_time_s == pytest.approx(fall, abs=0.011)


def test_one_finger_pulling_drops_the_cylinder(hand):
    cylinder = between_thumb_and_fingers(hand, FREE_D_m)
    result = simulate_hand_grasp(cylinder, {"little": FINGER_N}, free=True, mu=MU, max_closing_s=0.2)
    assert result.tendon_N["little"] == FINGER_N and result.tendon_N["index"] == 0.0
    assert result.held is False


def test_bad_input_is_refused_in_one_line(hand):
    cylinder = in_front_of_palm(hand, D_m)
    with pytest.raises(InputError, match="not among"):
        build_hand_scene(cylinder, {"pinky": 3.0})
    with pytest.raises(InputError):
        build_hand_scene(cylinder, -1.0)
    with pytest.raises(InputError, match="free object"):
        build_hand_scene(cylinder, 1.0, push=True)
    with pytest.raises(InputError, match="GraspCylinder"):
        build_hand_scene((0.06, (0.0, 0.0, 0.05)), 1.0)
    with pytest.raises(InputError, match="directions"):
        resisted_force(cylinder, 1.0, directions=("up",))
    with pytest.raises(InputError, match="contact_approximation"):
        build_hand_scene(cylinder, 1.0, contact_approximation="hydro")
    # Overlapping the palm (centre only R/2 above its face) is refused before simulating.
    sunk = GraspCylinder(D_m, (0.0, 0.0, hand.palm_box_m[2][1] + D_m / 4))
    with pytest.raises(InputError, match="overlaps the relaxed hand .*the palm by 15.0 mm"):
        simulate_hand_grasp(sunk, 1.0)


def test_pushes_are_bounded_by_friction_and_the_palm_holds(hand, free_grasp):
    """Pushing into the palm (-z) is resisted up to the cap (the palm's face is rigid); pushing along
    the axis with gravity (+y) slides the object once the axial friction is used up.

    Independent bound from the held grasp's contacts: the contacts' normals are radial (normal to
    the axis), so Coulomb friction carries at most mu sum f_n along it, of which the weight takes
    m g; +10 % for the normal forces shifting under the load and 0.2 N for the ramp's overshoot
    (~rate (6 m x / rate)^(1/3) at 2.5 N/s). Measured: +y 3.3 N against the bound's 3.5 N.
    """
    cylinder, held = free_grasp
    pushes = resisted_force(cylinder, tensions(hand), mu=MU, directions=("+y", "-z"), rate_N_per_s=2.5,
                            max_force_N=5.0, hold_time_s=1.0)
    assert pushes.grasp.held
    assert pushes.capped["-z"] and pushes.resisted_N["-z"] == pushes.max_force_N
    capacity = MU * sum(c.normal_force_N for c in held.contacts)  # the palm's too (mu on the whole hand)
    along_gravity = pushes.resisted_N["+y"]
    assert not pushes.capped["+y"]
    assert 0.0 < along_gravity <= 1.1 * (capacity - LIGHT_kg * G_m_per_s2) + 0.2
    # The held rule's push: the object's weight, resisted in both directions pushed.
    assert pushes.push_N == pytest.approx(LIGHT_kg * G_m_per_s2)
    assert pushes.held_under_push is (min(pushes.resisted_N.values()) >= pushes.push_N)


def test_meshcat_recording_animates_the_hand_and_its_contact_forces(hand):
    """With ``meshcat`` and ``record``, Meshcat's own recording holds the links and Drake's force arrows."""
    import base64
    import re

    import msgpack

    from drake_hand.viz.recording import start_meshcat

    meshcat = start_meshcat()
    result = simulate_hand_grasp(in_front_of_palm(hand, D_m), tensions(hand), mu=MU, max_closing_s=0.2,
                                 meshcat=meshcat, record=True)
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", meshcat.StaticHtml())
    commands = [msgpack.unpackb(base64.b64decode(blob), raw=False) for blob in blobs]
    (animation,) = [command for command in commands if command.get("type") == "set_animation"]
    paths = {item["path"] for item in animation["animations"]}
    for digit in hand.digits:
        assert any(path.endswith(f"/{digit.name}/link_1") for path in paths), digit.name
    touching = {(c.digit, c.link) for c in result.contacts if c.digit != "palm"}
    arrows = {path for path in paths if "/contact_forces/" in path}
    for digit, link in touching:
        assert any(f"{digit}.link_{link}" in path for path in arrows), (digit, link)
    # The samples a recording of our own would use: one per sample period from t = 0.
    assert result.trajectory[0].time_s == 0.0 and len(result.trajectory) == round(result.sim_time_s / 0.01) + 1


def test_results_state_the_settle_rule_and_the_creep(fixed_grasp, free_grasp):
    """Both grasps report the rule (5) they were judged by and the creep rate (4) at the end; a run that is
    not settled says why, with that rate; the free object's speed is one of the speeds the rate bounds."""
    for _, result in (fixed_grasp, free_grasp):
        data = result.as_dict()
        assert {"settled", "creep_rate_m_per_s", "settle_rule", "sim_time_s", "at_limit"} <= set(data)
        bound = data["settle_rule"]["creep_rate_m_per_s"]
        assert bound > 0 and data["settle_rule"]["window_s"] > 0
        assert data["creep_rate_m_per_s"] >= data["object_speed_m_per_s"]
        if not result.settled and result.held is not False:
            assert f"{data['creep_rate_m_per_s']:.1e} m/s" in result.unsettled_reason
        assert data["at_limit"] == [list(pair) for pair in result.joints_at_limit]
        assert all(contact["mode"] in ("sticking", "sliding") for contact in data["contacts"])


def test_any_shape_with_a_pose_and_a_mass_plugs_in(hand):
    """The object seam: anything with ``shape.drake_shape()``, ``shape.spatial_inertia(m)``, ``X_WO`` and
    ``mass_kg`` becomes the scene's object, its geometry that shape at that pose, free with that inertia."""
    import dataclasses

    from pydrake.geometry import Box
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.tree import SpatialInertia

    @dataclasses.dataclass(frozen=True)
    class BoxShape:
        size_m: tuple

        def drake_shape(self):
            return Box(*self.size_m)

        def spatial_inertia(self, mass_kg):
            return SpatialInertia.SolidBoxWithMass(mass_kg, *self.size_m)

    @dataclasses.dataclass(frozen=True)
    class Placed:
        shape: BoxShape
        X_WO: RigidTransform
        mass_kg: float

    X_WO = RigidTransform(RollPitchYaw(0.1, 0.2, 0.3), [0.02, 0.0, hand.palm_box_m[2][1] + 0.05])
    item = Placed(BoxShape((0.04, 0.06, 0.08)), X_WO, 0.12)
    for free in (False, True):
        scene = build_hand_scene(item, 1.0, free=free)
        (geometry,) = scene.object_geometries
        inspector = scene.scene_graph.model_inspector()
        assert isinstance(inspector.GetShape(geometry), Box)
        np.testing.assert_allclose(inspector.GetShape(geometry).size(), (0.04, 0.06, 0.08), rtol=1e-15)
        context = scene.plant.CreateDefaultContext()
        X = scene.object_pose(context)
        np.testing.assert_allclose(X.GetAsMatrix4(), X_WO.GetAsMatrix4(), atol=1e-12)
        body = scene.object_bodies[0]
        assert (body is not None) == free
        if free:
            assert body.default_mass() == pytest.approx(0.12, rel=1e-15)
            # The box's rotational inertia about its centre, m (b^2 + c^2) / 12 about x: computed here.
            inertia = body.default_rotational_inertia().CopyToFullMatrix3()
            assert inertia[0, 0] == pytest.approx(0.12 * (0.06**2 + 0.08**2) / 12, rel=1e-12)


def test_hand_grasp_simulates_and_draws_an_object_of_any_shape(tmp_path, capsys):
    """`hand grasp --object --simulate --out` runs the SAP grasp of a box and draws it at rest (both were
    refused for shapes); the simulated contacts touch the box's digits as the JSON lists them."""
    import json

    from drake_hand.cli import main

    out = tmp_path / "grasp"
    assert main(["hand", "grasp", "--object", "box,0.04,0.04,0.12", "--simulate", "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["simulation"]["fingers"] and (out / "grasp.png").stat().st_size > 10_000
    touching = [f["name"] for f in payload["simulation"]["fingers"] if f["contacts"]]
    assert touching, "the simulated hand touches the box"
