"""The hand model: generated from models/hand.yaml, loadable by plain pydrake, as described.

Expectations come from the description file read as plain YAML and from the finger
generator's own standalone fingers, not from the hand loader under test.
"""

import math

import numpy as np
import pytest
import yaml
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import DrakeHandError
from drake_hand.physics.model.finger import companion_path, load_finger, models_directory
from drake_hand.physics.model.finger_spec import write_finger_model
from drake_hand.physics.model.hand import HAND_MODEL, load_hand, load_hand_plant
from drake_hand.physics.model.hand_spec import hand_spec_from_dict, hand_spec_path, load_hand_spec, write_hand_model


@pytest.fixture(scope="module")
def description():
    return yaml.safe_load(hand_spec_path().read_text())


@pytest.fixture(scope="module")
def hand_plant():
    return load_hand_plant()


def test_shipped_model_is_up_to_date(tmp_path):
    fresh_sdf, fresh_companion = write_hand_model(load_hand_spec(), tmp_path / "hand.sdf")
    shipped = models_directory() / "hand.sdf"
    assert fresh_sdf.read_text() == shipped.read_text(), "models/hand.sdf is stale: run tools/make_hand_model.py"
    assert fresh_companion.read_text() == companion_path(shipped).read_text()


def test_plain_pydrake_parser_loads_it_strictly():
    # No drake_hand helper: the package by its package.xml, strict parsing (warnings are errors).
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.SetStrictParsing()
    parser.package_map().AddPackageXml(str(models_directory() / "package.xml"))
    instances = parser.AddModels(url=HAND_MODEL)
    names = sorted(plant.GetModelInstanceName(i) for i in instances)
    assert names == sorted(["hand", "hand::index", "hand::middle", "hand::ring", "hand::little", "hand::thumb"])
    plant.WeldFrames(plant.world_frame(), plant.GetBodyByName("palm").body_frame())
    plant.Finalize()
    # Four 7-link fingers (3 flexion DOF as soft hinges + 4 PRB joints each) and a 4-DOF thumb.
    assert plant.num_positions() == 4 * 7 + 4


def test_degrees_of_freedom_and_mass_as_described(hand_plant, description):
    plant, hand = hand_plant
    assert hand.digit_names == ("index", "middle", "ring", "little", "thumb")
    for digit in hand.digits[:4]:
        assert digit.finger.num_links == 7 and sum(digit.finger.elastic) == 3 and not digit.servos
    thumb = hand.digit("thumb")
    assert thumb.finger.num_links == 3 and len(thumb.servos) == 1  # CMC flexion, MCP, IP + abduction
    # The whole plant weighs what the description says (the palm takes the rest); 1e-9 kg is rounding.
    total = plant.CalcTotalMass(plant.CreateDefaultContext())
    assert total == pytest.approx(description["total_mass_kg"], abs=1e-9)
    # A finger's links are solid boxes: density x length x thickness x width, summed independently.
    template = description["finger_template"]
    for entry in description["fingers"]:
        instance = plant.GetModelInstanceByName(f"hand::{entry['name']}")
        links = sum(plant.GetBodyByName(f"link_{i}", instance).default_mass() for i in range(1, 8))
        box = template["density_kg_per_m3"] * sum(entry["phalanx_lengths_m"]) * 2 * template["surface_offset_m"] \
            * template["link_width_m"]
        assert links == pytest.approx(box, rel=1e-4)  # the SDF writes masses to 6 digits


def test_fingers_have_the_described_phalanges_and_bases(hand_plant, description):
    plant, hand = hand_plant
    context = plant.CreateDefaultContext()
    L, W, _ = description["palm"]["size_m"]
    d = description["finger_template"]["surface_offset_m"]
    palm = plant.GetBodyByName("palm").body_frame()
    for entry in description["fingers"]:
        finger = hand.digit(entry["name"]).finger
        lengths = [sum(finger.link_lengths_m[m - 1] for m in members) for members in finger.phalanges.values()]
        np.testing.assert_allclose(lengths, entry["phalanx_lengths_m"], atol=1e-12)
        instance = plant.GetModelInstanceByName(f"hand::{entry['name']}")
        X_PF = plant.GetFrameByName("finger_base", instance).CalcPose(context, palm)
        # The base at the palm's distal edge, palmar face flush with the palm's (z = -d).
        np.testing.assert_allclose(X_PF.translation(), [L / 2, entry["y_m"], -d], atol=1e-12)
        # Finger x = palm x (distal), finger y = palm z (flexion toward the palm).
        np.testing.assert_allclose(X_PF.rotation().matrix()[:, 0], [1, 0, 0], atol=1e-12)
        np.testing.assert_allclose(X_PF.rotation().matrix()[:, 1], [0, 0, 1], atol=1e-12)
        assert abs(entry["y_m"]) <= W / 2


def test_each_finger_is_the_generated_standalone_finger(hand_plant, tmp_path):
    _, hand = hand_plant
    spec = load_hand_spec()
    for placement in spec.fingers:
        sdf, _ = write_finger_model(placement.spec, tmp_path / f"{placement.name}.sdf")
        alone = load_finger(str(sdf))
        digit = hand.digit(placement.name).finger
        for field in ("link_lengths_m", "pulley_radii_m", "stiffness_Nm_per_rad", "spring_reference_rad",
                      "contact_surface_offset_m", "link_masses_kg"):
            np.testing.assert_allclose(getattr(digit, field), getattr(alone, field), rtol=1e-12, err_msg=field)
        assert digit.phalanges == alone.phalanges


@pytest.fixture(scope="module")
def plain_inspector():
    """The SceneGraph inspector of the hand loaded by plain pydrake (no drake_hand loader), palm welded."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_directory() / "package.xml"))
    parser.AddModels(url=HAND_MODEL)
    plant.WeldFrames(plant.world_frame(), plant.GetBodyByName("palm").body_frame())
    plant.Finalize()
    yield scene_graph.model_inspector()
    del builder  # the builder owns the scene graph the inspector reads: kept alive until the module's tests end


def test_collision_filters_leave_only_contacts_between_digits(plain_inspector):
    inspector = plain_inspector
    pairs = [(inspector.GetName(a), inspector.GetName(b)) for a, b in inspector.GetCollisionCandidates()]

    def digit(name):
        return name.split("::")[1] if name.count("::") == 2 else "palm"

    assert pairs, "digits should still be able to touch each other"
    for a, b in pairs:
        assert "palm" not in (digit(a), digit(b)), (a, b)
        assert digit(a) != digit(b), (a, b)
    # Every pair of links from two different digits remains: 31 links, minus the pairs inside a digit.
    assert len(pairs) == math.comb(4 * 7 + 3, 2) - 4 * math.comb(7, 2) - math.comb(3, 2)


def test_relaxed_thumb_stands_up_beside_the_palm(hand_plant):
    plant, hand = hand_plant
    context = plant.CreateDefaultContext()
    instance = plant.GetModelInstanceByName("hand::thumb")
    thumb = hand.digit("thumb").finger
    for name, q in zip(thumb.joint_names, thumb.spring_reference_rad):
        plant.GetJointByName(name, instance).set_angle(context, q)
    tip = plant.GetFrameByName("tip", instance).CalcPoseInWorld(context).translation()
    L, W = hand.palm_box_m[0][1] * 2, hand.palm_box_m[1][1] * 2
    assert tip[2] > 0.03  # well above the palmar face: it can oppose the fingers over an object
    assert tip[1] < -W / 2 + 0.01  # on the radial side, beside the index
    assert abs(tip[0]) < L / 2


@pytest.mark.parametrize("change, named", [
    (lambda d: d.pop("thumb"), "missing 'thumb'"),
    (lambda d: d["fingers"][0].pop("phalanx_lengths_m"), "missing 'phalanx_lengths_m'"),
    (lambda d: d["fingers"][1].update(phalanx_lengths_m=[0.04, 0.02]), "needs 3 values"),
    (lambda d: d["fingers"][2].update(y_m=0.2), "off the palm"),
    (lambda d: d["fingers"][3].update(colour="red"), "unknown keys ['colour']"),
    (lambda d: d.update(total_mass_kg=0.05), "more than total_mass_kg"),
    (lambda d: d["thumb"].update(pulley_radii_m=[0.02, 0.006, 0.005]), "reach the thumb's surface"),
    (lambda d: d["thumb"].update(abduction_rad=1.0), "outside its limits"),
    (lambda d: d["finger_template"].update(pulley_radii_m=[0.006] * 6), "index"),
    (lambda d: d["palm"].update(contakt={}), "palm: unknown keys ['contakt']"),
    # Wrong types, read by yaml_load_typed against the schema: the message names the key's path.
    (lambda d: d["fingers"][2].update(y_m="left"), "fingers[2].y_m must be a number, got 'left'"),
    (lambda d: d["thumb"].update(base_m="origin"), "thumb.base_m must be a list of numbers"),
    (lambda d: d["finger_template"]["contact"].update(mu=[0.5]), "finger_template.contact.mu must be a number"),
    (lambda d: d["finger_template"]["prb_beam"].update(modulus=1.0), "finger_template.prb_beam: unknown keys"),
    (lambda d: d.update(total_mass_kg="heavy"), "total_mass_kg must be a number"),
    (lambda d: d["finger_template"].update(phalanx_sizes=[4, 2.5, 1]), "phalanx_sizes must be a list of whole"),
    (lambda d: d["fingers"][0].update(model="package://drake_hand/finger.sdf"), "drop phalanx_lengths_m"),
])
def test_bad_descriptions_name_the_field(description, change, named):
    data = yaml.safe_load(yaml.safe_dump(description))
    change(data)
    with pytest.raises(DrakeHandError, match=None) as error:
        hand_spec_from_dict(data)
    assert named in str(error.value)


def test_loader_names_a_missing_companion_field(tmp_path):
    sdf, companion = write_hand_model(load_hand_spec(), tmp_path / "hand.sdf")
    data = yaml.safe_load(companion.read_text())
    del data["digits"][4]["tendon"]
    companion.write_text(yaml.safe_dump(data))
    with pytest.raises(DrakeHandError, match="digit thumb has no 'tendon'"):
        load_hand(str(sdf))


def test_every_collision_has_the_described_friction(description, plain_inspector):
    # One pad material on the whole hand: the finger template's mu on the palm and the thumb too.
    inspector = plain_inspector
    mu = description["finger_template"]["contact"]["mu"]
    geometries = inspector.GetAllGeometryIds()
    frictions = [inspector.GetProximityProperties(g).GetProperty("material", "coulomb_friction")
                 for g in geometries if inspector.GetProximityProperties(g) is not None]
    assert len(frictions) == 1 + 4 * 7 + 3  # the palm and every link
    assert all(f.static_friction() == mu and f.dynamic_friction() == mu for f in frictions)


# -- the hand from any finger ----------------------------------------------------------------------------

ARTICLE_FINGER = "package://drake_hand/finger_article.sdf"


@pytest.fixture(scope="module")
def article_hand(tmp_path_factory):
    """The hand's four fingers built from the calibrated finger, written and loaded like any hand model."""
    from drake_hand.physics.model.hand_spec import with_finger_model

    sdf, _ = write_hand_model(with_finger_model(load_hand_spec(), ARTICLE_FINGER),
                              tmp_path_factory.mktemp("article_hand") / "hand.sdf")
    return str(sdf), load_hand_plant(str(sdf))


def test_hand_from_the_calibrated_finger_is_that_finger(article_hand, description):
    """Each finger of the built hand has the calibrated finger's own links, springs, moment arms, surfaces and
    link masses (its standalone SDF in a plain pydrake plant), its base at the description's position; the
    thumb and the palm are the description's; the whole hand weighs the description's total."""
    model, (plant, hand) = article_hand
    standalone = MultibodyPlant(0.0)
    parser = Parser(standalone)
    parser.package_map().AddPackageXml(str(models_directory() / "package.xml"))
    parser.AddModels(url=ARTICLE_FINGER)
    standalone.Finalize()
    masses = [standalone.GetBodyByName(f"link_{i}").default_mass() for i in range(1, 8)]
    companion = yaml.safe_load(companion_path(models_directory() / "finger_article.sdf").read_text())
    radii = [joint["pulley_radius_m"] for joint in companion["joints"]]
    offsets = [link["contact_surface_offset_m"] for link in companion["links"]]
    import xml.etree.ElementTree as ET

    sdf = ET.parse(models_directory() / "finger_article.sdf").getroot()
    stiffness = [float(j.find("axis/dynamics/spring_stiffness").text) for j in sdf.iter("joint")
                 if j.get("type") == "revolute"]
    assert len(stiffness) == 7
    context = plant.CreateDefaultContext()
    for name, entry in zip(("index", "middle", "ring", "little"), description["fingers"]):
        digit = hand.digit(name)
        assert digit.finger_model == ARTICLE_FINGER
        instance = plant.GetModelInstanceByName(digit.instance)
        for joint_name in digit.finger.joint_names:
            mine = plant.GetJointByName(joint_name, instance)
            theirs = standalone.GetJointByName(joint_name)
            np.testing.assert_array_equal(mine.position_lower_limits(), theirs.position_lower_limits())
            assert mine.default_damping() == theirs.default_damping()
        np.testing.assert_allclose(digit.finger.pulley_radii_m, radii, rtol=1e-5)
        np.testing.assert_allclose(digit.finger.contact_surface_offset_m, offsets, rtol=1e-5)
        np.testing.assert_allclose([plant.GetBodyByName(f"link_{i}", instance).default_mass() for i in range(1, 8)],
                                   masses, rtol=1e-12)
        base = plant.GetJointByName("joint_1", instance).frame_on_parent().CalcPoseInWorld(context).translation()
        np.testing.assert_allclose(base, [0.095 / 2, entry["y_m"], -offsets[0]], atol=1e-9)
        # The calibrated finger's springs, as its SDF text states them.
        np.testing.assert_allclose(digit.finger.stiffness_Nm_per_rad, stiffness, rtol=1e-12)
    thumb = hand.digit("thumb")
    assert thumb.finger.link_lengths_m.tolist() == pytest.approx(description["thumb"]["link_lengths_m"])
    assert hand.mass_kg == pytest.approx(description["total_mass_kg"], rel=1e-5)  # masses written to 5 digits


def test_hand_from_the_calibrated_finger_grasps(article_hand):
    """It loads into the grasp solver and closes on a 60 mm cylinder with every digit; released, the object
    comes to rest in balance, and its verdict is the held rule's (10 mm, 10 deg) on the pose change it reports
    (whether this finger holds the default placement depends on its calibration: not asserted here)."""
    from drake_hand.physics.quasistatic.hand import HandGraspSolver, HandQuasistaticParameters, default_cylinder

    model, (_, hand) = article_hand
    cylinder = default_cylinder(hand, 0.06)
    fixed = HandGraspSolver(cylinder, HandQuasistaticParameters(), model=model).grasp(8.0)
    assert all(fixed.contact_links[name] for name in hand.digit_names)
    free = HandGraspSolver(cylinder, HandQuasistaticParameters(), model=model, free=True).grasp(8.0)
    assert free.object_residual_N < 1e-5
    assert free.held == (free.displacement_m <= 0.010 and free.rotation_rad <= np.radians(10.0))


def test_a_users_finger_sdf_by_path_and_the_cli(tmp_path, capsys, description):
    """A digit of hand.yaml may name a finger SDF by path (a copy of the default finger); `hand describe --hand`
    shows it and the thumb's placement and rest angles; `--finger` builds every finger from a model."""
    import json
    import shutil

    from drake_hand.cli import main

    shutil.copy(models_directory() / "finger.sdf", tmp_path / "my_finger.sdf")
    shutil.copy(companion_path(models_directory() / "finger.sdf"), companion_path(tmp_path / "my_finger.sdf"))
    data = yaml.safe_load(yaml.safe_dump(description))
    data["fingers"][1] = {"name": "middle", "y_m": data["fingers"][1]["y_m"], "model": str(tmp_path / "my_finger.sdf")}
    (tmp_path / "hand.yaml").write_text(yaml.safe_dump(data))
    assert main(["hand", "describe", "--hand", str(tmp_path / "hand.yaml"), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    digits = {d["name"]: d for d in payload["digits"]}
    assert digits["middle"]["finger_model"] == str(tmp_path / "my_finger.sdf")
    assert digits["index"]["finger_model"] is None
    default = load_finger()
    assert [j["link_length_m"] for j in digits["middle"]["joints"]] == pytest.approx(default.link_lengths_m.tolist())
    assert payload["thumb"]["base_m"] == pytest.approx(description["thumb"]["base_m"], abs=1e-9)
    assert payload["thumb"]["base_rpy_rad"] == pytest.approx(description["thumb"]["base_rpy_rad"], abs=1e-9)
    assert payload["thumb"]["rest_rad"] == pytest.approx(description["thumb"]["spring_reference_rad"])
    assert payload["thumb"]["abduction_rad"] == [description["thumb"]["abduction_rad"]]
    assert main(["hand", "describe", "--finger", ARTICLE_FINGER, "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert {d["finger_model"] for d in payload["digits"][:4]} == {ARTICLE_FINGER}
    # Both a model and a description: one line, status 2.
    assert main(["hand", "describe", "--model", "x.sdf", "--finger", ARTICLE_FINGER, "--json"]) == 2
    assert "not both" in capsys.readouterr().err


@pytest.mark.parametrize("change, named", [
    (lambda d: d["prb_beam"].update(gamma="high"), "prb_beam.gamma must be a number, got 'high'"),
    (lambda d: d.update(hinge_limits_rad=[[-0.3, 1.5], [0.1], [-0.1, 1.4]]), "hinge_limits_rad must be a list of"),
    (lambda d: d.update(link_lengths_m="long"), "link_lengths_m must be a list of numbers"),
    (lambda d: d.pop("pulley_radii_m"), "missing 'pulley_radii_m'"),
    (lambda d: d.update(colour="red"), "unknown keys ['colour']"),
    (lambda d: d["contact"].update(mu=True), "contact.mu must be a number, got True"),
])
def test_bad_finger_specs_name_the_key(change, named):
    """A finger spec (the calibrated finger's, as plain YAML) with one bad key: one line that names it."""
    from drake_hand.physics.model.finger_spec import spec_from_dict

    data = yaml.safe_load((models_directory() / "finger_article.spec.yaml").read_text())
    spec_from_dict(data)  # as shipped it reads
    change(data)
    with pytest.raises(DrakeHandError) as error:
        spec_from_dict(data, source="finger_article.spec.yaml")
    message = str(error.value)
    assert named in message and "\n" not in message and message.startswith("finger_article.spec.yaml"), message
