"""The finger model files: strict loading, companion data, documented numbers."""

import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from drake_hand.errors import ModelError
from drake_hand.physics.model.finger import (
    DEFAULT_MODEL,
    load_finger,
    load_plant,
    models_directory,
    resolve_model_path,
)


def test_default_model_loads_with_the_documented_numbers(finger):
    # The defaults of models/README.md.
    np.testing.assert_allclose(finger.link_lengths_m, [0.011] * 4 + [0.013] * 2 + [0.020], rtol=1e-12)
    np.testing.assert_allclose(finger.pulley_radii_m, [0.006, 0.005, 0.005, 0.005, 0.005, 0.004, 0.004])
    np.testing.assert_array_equal(finger.elastic, [True, False, False, False, True, False, True])
    np.testing.assert_allclose(finger.stiffness_Nm_per_rad[finger.elastic], 0.025)
    assert finger.phalanges == {"proximal": (1, 2, 3, 4), "middle": (5, 6), "distal": (7,)}
    np.testing.assert_allclose(finger.contact_surface_offset_m, 0.004)
    assert finger.model == DEFAULT_MODEL


def test_prb_stiffness_follows_howell_formula(finger):
    """K = gamma K_theta E I / L for every PRB joint (L = mean of the two links)."""
    beam = yaml.safe_load((models_directory() / "finger.tendons.yaml").read_text())["prb_beam"]
    inertia = beam["width_m"] * beam["thickness_m"] ** 3 / 12
    for i in np.flatnonzero(~finger.elastic):
        span = (finger.link_lengths_m[i - 1] + finger.link_lengths_m[i]) / 2
        expected = beam["gamma"] * beam["K_theta"] * beam["youngs_modulus_Pa"] * inertia / span
        # The SDF rounds to three significant digits.
        assert finger.stiffness_Nm_per_rad[i] == pytest.approx(expected, rel=2e-3)


def test_geometry_matches_kinematics():
    """Each link's capsule runs along [0, l_i] of x_i with the contact-surface offset as radius."""
    finger = load_finger()
    root = ET.parse(resolve_model_path(DEFAULT_MODEL)).getroot()
    for i, name in enumerate(finger.link_names):
        link = root.find(f".//link[@name='{name}']")
        for role in ("collision", "visual"):
            pose = [float(v) for v in link.find(f"{role}/pose").text.split()]
            capsule = link.find(f"{role}/geometry/capsule")
            length, radius = float(capsule.find("length").text), float(capsule.find("radius").text)
            assert length == pytest.approx(finger.link_lengths_m[i])
            assert pose[0] == pytest.approx(length / 2) and pose[1:3] == [0, 0]
            assert pose[4] == pytest.approx(np.pi / 2)  # capsule z axis turned onto the link's x axis
            assert radius == pytest.approx(finger.contact_surface_offset_m[i])


def test_palm_box_matches_sdf(finger):
    root = ET.parse(resolve_model_path(DEFAULT_MODEL)).getroot()
    palm = root.find(".//link[@name='palm']")
    pose = [float(v) for v in palm.find("collision/pose").text.split()]
    size = [float(v) for v in palm.find("collision/geometry/box/size").text.split()]
    (x_min, x_max), (y_min, y_max) = finger.palm_box_m
    assert (x_min, x_max) == pytest.approx((pose[0] - size[0] / 2, pose[0] + size[0] / 2))
    assert (y_min, y_max) == pytest.approx((pose[1] - size[1] / 2, pose[1] + size[1] / 2))


def test_masses_come_from_the_plant(finger):
    plant, _ = load_plant()
    for i, name in enumerate(finger.link_names):
        body = plant.GetBodyByName(name)
        assert finger.link_masses_kg[i] == pytest.approx(body.default_mass())
        np.testing.assert_allclose(finger.link_com_m[i], [finger.link_lengths_m[i] / 2, 0.0], atol=1e-12)


def test_plant_has_one_spring_per_joint_and_no_gravity_by_default():
    plant, finger = load_plant()
    assert plant.num_positions() == finger.num_links == 7
    np.testing.assert_array_equal(plant.gravity_field().gravity_vector(), [0, 0, 0])
    plant_g, _ = load_plant(gravity=True)
    assert plant_g.gravity_field().gravity_vector()[1] == pytest.approx(-9.81)


@pytest.fixture
def model_copy(tmp_path):
    """A writable copy of models/ to break on purpose."""
    target = tmp_path / "models"
    shutil.copytree(models_directory(), target)
    return target


def test_missing_pulley_radius_is_named(model_copy):
    companion = model_copy / "finger.tendons.yaml"
    data = yaml.safe_load(companion.read_text())
    del data["joints"][2]["pulley_radius_m"]
    companion.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ModelError, match="joint 3 has no 'pulley_radius_m'"):
        load_finger(str(model_copy / "finger.sdf"))


def test_malformed_sdf_is_a_model_error(model_copy):
    sdf = model_copy / "finger.sdf"
    sdf.write_text(sdf.read_text().replace("</model>", ""))
    with pytest.raises(ModelError, match="could not parse"):
        load_finger(str(sdf))


def test_parser_warning_is_an_error(model_copy):
    sdf = model_copy / "finger.sdf"
    # An element Drake does not know only warns; strict parsing turns it into an error.
    sdf.write_text(sdf.read_text().replace("<link name=\"link_3\">", "<link name=\"link_3\">\n<velocity_decay/>", 1))
    with pytest.raises(ModelError, match="could not parse"):
        load_finger(str(sdf))


def test_missing_spring_is_named(model_copy):
    sdf = model_copy / "finger.sdf"
    text = sdf.read_text()
    start = text.index("<joint name=\"joint_4\"")
    spring = text.index("<spring_stiffness>", start)
    end = text.index("</spring_stiffness>", spring) + len("</spring_stiffness>")
    sdf.write_text(text[:spring] + text[end:])
    with pytest.raises(ModelError, match="joint_4' has no torsion spring"):
        load_finger(str(sdf))


def test_missing_companion_and_model_files(model_copy, tmp_path):
    (model_copy / "finger.tendons.yaml").unlink()
    with pytest.raises(ModelError, match="missing companion file"):
        load_finger(str(model_copy / "finger.sdf"))
    with pytest.raises(ModelError, match="not found"):
        load_finger(str(tmp_path / "nothing.sdf"))
    with pytest.raises(ModelError, match="unknown package"):
        load_finger("package://other/finger.sdf")


def test_phalanx_must_start_at_an_elastic_joint(model_copy):
    companion = model_copy / "finger.tendons.yaml"
    data = yaml.safe_load(companion.read_text())
    data["joints"][4]["elastic"] = False
    companion.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ModelError, match="middle phalanx starts at joint 5, which is not elastic"):
        load_finger(str(model_copy / "finger.sdf"))


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["phalanges"].update(proximal=[1, 2, "x", 4]), "whole numbers"),
        (lambda d: d["phalanges"].update(proximal=[]), "whole numbers"),
        (lambda d: d.update(links=None), "list of mappings"),
        (lambda d: d.update(tip_frame=7), "tip_frame"),
        (lambda d: d["links"][0].update(contact_surface_offset_m=True), "contact_surface_offset_m"),
        (lambda d: d["joints"][0].update(pulley_radius_m=True), "pulley_radius_m"),
    ],
)
def test_malformed_companion_is_a_model_error(model_copy, edit, message):
    companion = model_copy / "finger.tendons.yaml"
    data = yaml.safe_load(companion.read_text())
    edit(data)
    companion.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ModelError, match=message):
        load_finger(str(model_copy / "finger.sdf"))


def test_renamed_model_simulates_alike(finger, model_copy):
    """Nothing depends on the SDF's model name: the renamed copy rests where the original does."""
    from drake_hand.physics.geometry.objects import Cylinder
    from drake_hand.physics.simulation.sap import simulate

    sdf = model_copy / "finger.sdf"
    sdf.write_text(sdf.read_text().replace('name="drake_hand_finger"', 'name="my_finger"'))
    D = 0.06
    cylinder = Cylinder(D, (0.045, finger.contact_surface_offset_m[0] + D / 2 + 0.011))
    original = simulate([cylinder], 5.0, max_time_s=1.0)
    renamed = simulate([cylinder], 5.0, model=str(sdf), max_time_s=1.0)
    assert renamed.contact_links == original.contact_links and original.contacts
    # Same model, same solver: the same numbers to round-off.
    np.testing.assert_allclose(renamed.q_rad, original.q_rad, atol=1e-12)


def _scene_graph_plant():
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from drake_hand.physics.model.finger import add_finger

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 1e-3)
    (instance,) = add_finger(plant)
    plant.Finalize()
    return plant, scene_graph, instance


def test_contact_properties_are_in_the_sdf(finger):
    """Every link's collision geometry carries the point-contact properties Drake reads from the SDF."""
    plant, scene_graph, instance = _scene_graph_plant()
    inspector = scene_graph.model_inspector()
    root = ET.parse(resolve_model_path(DEFAULT_MODEL)).getroot()
    ns = {"drake": "http://drake.mit.edu"}
    for name in ("palm", *finger.link_names):
        (geometry,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, instance))
        properties = inspector.GetProximityProperties(geometry)
        xml = root.find(f".//link[@name='{name}']/collision/drake:proximity_properties", ns)
        # What Drake stored equals what the SDF says (so the SDF is the one place to change it).
        for tag, key in (("point_contact_stiffness", "point_contact_stiffness"),
                         ("hunt_crossley_dissipation", "hunt_crossley_dissipation"),
                         ("relaxation_time", "relaxation_time")):
            assert properties.GetProperty("material", key) == float(xml.find(f"drake:{tag}", ns).text)
        friction = properties.GetProperty("material", "coulomb_friction")
        assert friction.dynamic_friction() == float(xml.find("drake:mu_dynamic", ns).text)
        assert friction.static_friction() == float(xml.find("drake:mu_static", ns).text)


def test_finger_links_do_not_collide_with_each_other(finger):
    """The SDF's collision filter group removes self-contact, also between links that share no joint."""
    plant, scene_graph, instance = _scene_graph_plant()
    inspector = scene_graph.model_inspector()
    geometries = [plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, instance))[0]
                  for name in ("palm", *finger.link_names)]
    for a in range(len(geometries)):
        for b in range(a + 1, len(geometries)):
            assert inspector.CollisionFiltered(geometries[a], geometries[b])


def test_joint_limits_and_actuators(finger):
    """Every joint has finite limits around the straight finger and one actuator (the tendon drives it)."""
    plant, _ = load_plant()
    for name in finger.joint_names:
        joint = plant.GetJointByName(name)
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        assert np.isfinite(lower) and np.isfinite(upper) and lower < 0 < upper
    actuated = sorted(plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices())
    assert actuated == sorted(finger.joint_names)
    # The elastic hinges reach the free-closing angles at the article's 5 N (no contact).
    closing = finger.free_closing_angles(5.0)
    for i in np.flatnonzero(finger.elastic):
        assert closing[i] < plant.GetJointByName(finger.joint_names[i]).position_upper_limits()[0]


def test_the_model_does_not_weld_itself_and_fingers_compose():
    """The SDF parsed alone leaves its base free (no weld inside); add_finger welds it, twice if asked."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from drake_hand.physics.model.finger import add_finger, configure_parser

    bare = MultibodyPlant(0.0)
    parser = Parser(bare)
    configure_parser(parser)
    parser.AddModels(url=DEFAULT_MODEL)
    bare.Finalize()
    assert bare.num_positions() == 7 + 7  # a free base (quaternion + position) and the 7 joints

    hand = MultibodyPlant(0.0)
    first = add_finger(hand)
    second = add_finger(hand, X_PF=RigidTransform([0.0, 0.0, 0.02]))
    hand.Finalize()
    assert hand.num_positions() == 14 and first != second
    context = hand.CreateDefaultContext()
    base = hand.GetFrameByName("finger_base", second[0]).CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(base, [0.0, 0.0, 0.02], atol=1e-15)


def test_negative_spring_stiffness_is_named(model_copy):
    sdf = model_copy / "finger.sdf"
    text = sdf.read_text()
    start = text.index("<joint name=\"joint_6\"")
    spring = text.index("<spring_stiffness>", start) + len("<spring_stiffness>")
    sdf.write_text(text[:spring] + "-" + text[spring:])
    with pytest.raises(ModelError, match="joint 'joint_6' has <spring_stiffness> -"):
        load_finger(str(sdf))


def test_negative_spring_stiffness_is_one_line_and_exit_2(model_copy, capsys):
    from drake_hand.cli import main

    sdf = model_copy / "finger.sdf"
    sdf.write_text(sdf.read_text().replace("<spring_stiffness>0.025<", "<spring_stiffness>-0.025<", 1))
    code = main(["equilibrium", "--model", str(sdf), "--diameter", "0.06", "--center", "0.045,0.05"])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "spring_stiffness" in err and "joint_1" in err


def test_modal_damping_ratios_are_as_documented(finger):
    """models/README.md's damping ratios: zeta_k = phi_k^T C phi_k / (2 omega_k), mass-normalised modes
    of K phi = omega^2 M phi at the straight finger (M from the plant, K and C from the SDF)."""
    import scipy.linalg

    plant, _ = load_plant()
    mass = plant.CalcMassMatrix(plant.CreateDefaultContext())
    damping = np.diag([plant.GetJointByName(name).default_damping() for name in finger.joint_names])
    omega_squared, modes = scipy.linalg.eigh(np.diag(finger.stiffness_Nm_per_rad), mass)
    omega = np.sqrt(omega_squared)
    zeta = np.array([modes[:, k] @ damping @ modes[:, k] / (2 * omega[k]) for k in range(7)])
    # The README quotes two significant digits.
    np.testing.assert_allclose(omega[[0, 1, 2, 6]], [24, 150, 510, 8.1e3], rtol=0.03)
    np.testing.assert_allclose(zeta[:3], [0.09, 0.57, 1.9], rtol=0.05)
    assert 1.6 <= zeta[3:].min() and zeta[3:].max() <= 7.0
