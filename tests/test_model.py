"""The finger model files: strict loading, companion data, documented numbers."""

import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from drake_hand.errors import ModelError
from drake_hand.physics.model import (
    DEFAULT_MODEL,
    load_finger,
    load_plant,
    models_directory,
    resolve_model_path,
)


def test_default_model_loads_with_the_documented_numbers(finger):
    # DESIGN.md Sec. 1 defaults, as adopted in models/README.md.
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


def test_renamed_model_simulates(model_copy):
    """Nothing depends on the SDF's model name."""
    from drake_hand.physics.objects import Cylinder
    from drake_hand.physics.simulation import simulate

    sdf = model_copy / "finger.sdf"
    sdf.write_text(sdf.read_text().replace('name="drake_hand_finger"', 'name="my_finger"'))
    result = simulate([Cylinder(0.06, (0.045, 0.045))], 5.0, model=str(sdf), max_time_s=1.0)
    assert result.contact_links == (7,)
