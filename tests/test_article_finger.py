"""The finger calibrated to the article (models/finger_article.*): up to date with its spec, within
physical bounds, its record's residuals (§5.1 pairs, §5.2 observations, the §4.1 check) recomputed by
the closing itself with this file's own set-ups and arithmetic, the MCP bound against the solver, and
{2, 6, 7} where the plan says so, every contact inside its link."""

import json
from collections import Counter

import numpy as np
import pytest
import yaml
from conftest import assert_contacts_inside_links, capsule_gaps, free_closing_q, reference_pose
from drake_hand.optimization.design import PRESSED_N, reachability

from drake_hand.article import (
    SEC41_FINAL_N,
    SEC41_MODEL_FORCES_N,
    SEC41_ONSET_N,
    SEC41_PAIRS,
    SEC51_PAIR_DISCREPANCY_N,
    SEC52_DIAMETER_m,
)
from drake_hand.errors import DrakeHandError, ModelError
from drake_hand.physics.geometry.contact import JOINT_ZONE_m, forces_by_link
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import load_finger, models_directory
from drake_hand.physics.model.finger_spec import FingerSpec, load_spec, write_finger_model
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver, quasistatic_closing
from drake_hand.physics.simulation.sap import simulate
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.placement import PlacementGrid

MODEL = "package://drake_hand/finger_article.sdf"
MODELS = models_directory()


@pytest.fixture(scope="module")
def article_finger():
    return load_finger(MODEL)  # strict parsing: any SDF warning is an error


@pytest.fixture(scope="module")
def calibration():
    return json.loads((MODELS / "finger_article.calibration.json").read_text())


def test_shipped_model_is_up_to_date_with_its_spec(tmp_path):
    spec = load_spec(MODELS / "finger_article.spec.yaml")
    sdf, companion = write_finger_model(spec, tmp_path / "finger_article.sdf")
    assert sdf.read_text() == (MODELS / "finger_article.sdf").read_text(), "run tools/make_finger_model.py"
    assert companion.read_text() == (MODELS / "finger_article.tendons.yaml").read_text()
    # The regenerated copy loads warning-free too, beside the shipped one.
    assert np.allclose(load_finger(str(sdf)).link_lengths_m, spec.link_lengths_m, rtol=1e-12)


def test_loads_with_the_structure_of_the_default_finger(article_finger, finger):
    assert article_finger.phalanges == finger.phalanges
    np.testing.assert_array_equal(article_finger.elastic, finger.elastic)
    assert article_finger.tip_frame == "tip" and article_finger.palm_box_m is not None
    # The palm's palmar face is flush with the links' (the placement maps rely on it).
    assert article_finger.palm_box_m[1][1] == pytest.approx(np.max(article_finger.contact_surface_offset_m))


def test_within_physical_bounds(article_finger):
    f = article_finger
    offset = f.contact_surface_offset_m
    # Moment arms inside the finger's thickness; an adult finger is 15-18 mm thick.
    assert np.all(f.pulley_radii_m < offset)
    assert np.all((2 * offset >= 0.015) & (2 * offset <= 0.018))
    # Adult phalanx lengths (published adult anthropometry: proximal 33-45, middle 18-26, distal 16-17 mm; a
    # millimetre of slack on each side for the anthropometric spread).
    lengths = {name: float(np.sum(f.link_lengths_m[[m - 1 for m in members]]))
               for name, members in f.phalanges.items()}
    assert 0.032 <= lengths["proximal"] <= 0.046
    assert 0.017 <= lengths["middle"] <= 0.027
    assert 0.015 <= lengths["distal"] <= 0.023
    # PRB stiffness from Howell's beam of the companion file, of a rubber-to-TPU modulus.
    beam = yaml.safe_load((MODELS / "finger_article.tendons.yaml").read_text())["prb_beam"]
    assert 1e6 <= beam["youngs_modulus_Pa"] <= 5e7
    inertia = beam["width_m"] * beam["thickness_m"] ** 3 / 12
    assert beam["thickness_m"] <= 2 * offset[0]
    for i in np.flatnonzero(~f.elastic):
        span = 0.5 * (f.link_lengths_m[i - 1] + f.link_lengths_m[i])
        expected = beam["gamma"] * beam["K_theta"] * beam["youngs_modulus_Pa"] * inertia / span
        assert f.stiffness_Nm_per_rad[i] == pytest.approx(expected, rel=1e-5)  # 6 digits in the SDF


def test_sec41_is_kept_as_a_check_of_the_model_reading_not_fitted(calibration):
    """The contact reading at mid-link from its definition, f_j = (T - T_onset) r_j / (l_j / 2), on the spec's
    numbers: the record's check holds these forces and their residuals, and no §4.1 value is a fit residual."""
    spec = yaml.safe_load((MODELS / "finger_article.spec.yaml").read_text())
    r, lengths = spec["pulley_radii_m"], spec["link_lengths_m"]
    check = calibration["sec41_model_reading_check"]
    assert check["reading"] == "contact" and "not a fit target" in check["what"]
    for link, article in SEC41_MODEL_FORCES_N.items():
        force = (SEC41_FINAL_N - SEC41_ONSET_N) * r[link - 1] / (0.5 * lengths[link - 1])
        assert check["model_N"][str(link)] == pytest.approx(force, rel=1e-12)
        if article is not None:
            assert check["residual_N"][str(link)] == pytest.approx(force - article, abs=1e-12)
    fitted = set(calibration["residuals_N"]) | {key for c in calibration["fit"]["candidates"]
                                                for key in (c["residuals_N"] or {})}
    assert fitted and all(key.startswith(("sec51 ", "sec52 ")) for key in fitted)


def _ramp_states(result, start_N, end_N, steps):
    """The state at each of the ramp's ``steps`` equal tensions after ``start_N``: its last program there."""
    return [[step for step in result.history if abs(step.tendon_N - tension) <= 1e-9][-1]
            for tension in np.linspace(start_N, end_N, steps + 1)[1:]]


def test_sec51_pair_residuals_recomputed_by_the_closing(article_finger, calibration):
    """Each recorded pin touches its link alone at mid-link at the onset posture (this file's capsule gaps);
    the closing from the onset to 5 N, read as the sensor reads (the pin's whole force), gives the recorded
    curves, and the mean |difference| of each pair minus the article's value is the recorded residual."""
    f, block = article_finger, calibration["sec51"]
    q_onset = np.clip(free_closing_q(f, SEC41_ONSET_N), f.lower_limits_rad, f.upper_limits_rad)
    origins, axes = reference_pose(q_onset, f.link_lengths_m)
    curves = {}
    for pair in SEC41_PAIRS:
        for link in pair:
            pin_data = block["readings"][str(link)]["pin"]
            pin = Cylinder(pin_data["diameter_m"], tuple(pin_data["center_m"]))
            gaps = capsule_gaps(f, q_onset, pin.center_m, pin.radius_m)
            # 1e-9 m: the placement's own exactness (it puts the pin on the face by construction).
            assert abs(gaps[link - 1]) < 1e-9 and np.all(np.delete(gaps, link - 1) > 0), link
            along = (np.asarray(pin.center_m) - origins[link - 1]) @ axes[link - 1]
            assert along == pytest.approx(0.5 * f.link_lengths_m[link - 1], abs=1e-9)
            parameters = QuasistaticParameters(mu=block["mu"], steps=block["steps"], tolerance=None,
                                               events=block["events"])
            result = QuasistaticSolver([pin], parameters, model=MODEL).close(SEC41_FINAL_N, start=SEC41_ONSET_N,
                                                                               q_start=q_onset)
            states = _ramp_states(result, SEC41_ONSET_N, SEC41_FINAL_N, block["steps"])
            curves[link] = np.array([0.0] + [sum(c.normal_force_N for c in step.contacts) for step in states])
            np.testing.assert_allclose(curves[link], block["readings"][str(link)]["force_N"], atol=1e-9)
            # The force rises with the tendon (Fig. 5's curves): the sensor reads more at 5 N than midway.
            assert curves[link][-1] > curves[link][len(curves[link]) // 2] > 0
    for (a, b), article in SEC51_PAIR_DISCREPANCY_N.items():
        d = float(np.mean(np.abs(curves[a] - curves[b])))
        entry = block["pairs"][f"{a},{b}"]
        assert entry["model_N"] == pytest.approx(d, abs=1e-9) and entry["article_N"] == article
        assert entry["residual_N"] == pytest.approx(d - article, abs=1e-9)
        assert calibration["residuals_N"][f"sec51 {a},{b}"] == pytest.approx(d - article, abs=1e-9)


def test_sec52_observations_recomputed_by_the_closing(article_finger, calibration):
    """At each recorded best placement the closing from open (rubber friction) rests with the recorded
    forces; the links nearest the cylinder (this file's capsule gaps) make it a set-up of the sensors,
    and the margin of what the sensors read, by the article's observations, is the recorded one."""
    f, block = article_finger, calibration["sec52"]
    p = block["pressed_N"]
    assert 0.01 <= p <= 0.1  # a few per mille to 1 % of the 0-10 N film sensors' range
    seen = 0
    for sensors, by_diameter in block["observations"].items():
        sensors = tuple(int(v) for v in sensors.split(","))
        for label, entry in by_diameter.items():
            best = entry["best"]
            if best is None:
                assert entry["margin_N"] is None and entry["share"] == 0
                continue
            seen += 1
            diameter = entry["diameter_m"]
            center = (best["x_m"], np.max(f.contact_surface_offset_m) + best["height_m"] + 0.5 * diameter)
            np.testing.assert_allclose(best["center_m"], center, atol=1e-12)
            result = quasistatic_closing([Cylinder(diameter, center)], SEC41_FINAL_N,
                                         QuasistaticParameters(mu=block["mu"], steps=block["steps"], tolerance=None,
                                                               events=block["events"]),
                                         model=MODEL)
            final = result.forces_by_link()
            peak = {}
            for step in result.history:
                for link, force in forces_by_link([c for c in step.contacts if c.normal_force_N > 0]).items():
                    peak[link] = max(peak.get(link, 0.0), force)
            gaps = capsule_gaps(f, result.q_rad, center, 0.5 * diameter)
            facing = tuple(min(members, key=lambda j: gaps[j - 1]) for members in f.phalanges.values())
            assert facing == sensors, (sensors, label)
            F = {link: final.get(link, 0.0) for link in sensors}
            if sensors == (2, 6, 7):
                margin = min(F.values()) - p
            elif diameter < SEC52_DIAMETER_m - 1e-9:
                margin = min(F[1] - p, F[7] - p, p - F[6])
            else:
                margin = min(peak.get(1, 0.0) - p, p - F[1], F[7] - p, p - F[6])
            # 1e-6 N: the closing's own force tolerance.
            assert margin == pytest.approx(entry["margin_N"], abs=1e-6), (sensors, label)
    assert seen >= 4


def test_the_mcp_bounds_a_contact_beyond_it_in_the_full_closing(article_finger, calibration):
    """With every joint free (frictionless equilibrium from open, limits kept) a single contact beyond the
    MCP rests where the MCP balances it: f * lever = T r1 - k1 (q1 - q01), lever = |(p - O1) x n| from this
    file's kinematics. So the force the article's §4.1 gives on links 4 and 6 (1.78 N) is out of reach: the
    solver's force is a fraction of it, and even the largest moment arm inside the finger (r1 = d) with q1
    at its onset angle stays below it."""
    f = article_finger
    d = float(np.max(f.contact_surface_offset_m))
    for link in (4, 6):
        pin_data = calibration["sec51"]["readings"][str(link)]["pin"]
        pin = Cylinder(pin_data["diameter_m"], tuple(pin_data["center_m"]))
        result = solve_equilibrium(f, [pin], SEC41_FINAL_N)
        (contact,) = result.contacts
        assert 1 not in result.at_limit
        origins, _ = reference_pose(result.q_rad, f.link_lengths_m)
        point = np.asarray(contact.point_m)
        normal = (np.asarray(pin.center_m) - point) / np.linalg.norm(np.asarray(pin.center_m) - point)
        arm = point - origins[0]
        lever = float(arm[0] * normal[1] - arm[1] * normal[0])  # (p - O1) x n, about +z
        mcp = SEC41_FINAL_N * f.pulley_radii_m[0] - f.stiffness_Nm_per_rad[0] * (result.q_rad[0]
                                                                                  - f.spring_reference_rad[0])
        # 1e-9 N m: the solver's equilibrium residual (it reports it) over a lever of centimetres.
        assert contact.normal_force_N * lever == pytest.approx(mcp, abs=max(1e-9, 10 * result.residual_Nm))
        assert contact.normal_force_N < 0.5 * SEC41_MODEL_FORCES_N[link]
        assert (SEC41_FINAL_N - SEC41_ONSET_N) * d / lever < SEC41_MODEL_FORCES_N[link]
    # The record reports both as statements no plausible finger satisfies.
    statements = " ".join(item["statement"] for item in calibration["unsatisfiable"])
    assert "f4 = 1.78" in statements and "f6 = 1.78" in statements


def test_spec_refuses_a_moment_arm_outside_the_finger():
    spec = load_spec(MODELS / "finger_article.spec.yaml")
    with pytest.raises(ModelError, match="inside the finger's thickness"):
        FingerSpec(**{**spec.__dict__, "pulley_radii_m": (spec.surface_offset_m,) * 7})


def _pressed(forces: dict[int, float]) -> tuple[int, ...]:
    return tuple(sorted(forces)) if forces and min(forces.values()) >= PRESSED_N else ()


def test_reachability_counts_like_a_brute_force_loop(article_finger, calibration):
    """The objective's shares against closings run one by one on the same tiny grid."""
    plan = calibration["plan"]["2,6,7"]
    diameter = plan["diameter_m"]
    x0, h0 = plan["x_m"], plan["height_m"]
    box = ((x0 - 0.002, x0 + 0.002), (h0, h0 + 0.002))
    for mu in (0.0, 0.8):
        dut = reachability(MODEL, ((2, 6, 7), (1, 6, 7)), (diameter,), mu=mu, grid_size=(3, 2), box=box)
        grid = PlacementGrid(diameter, np.linspace(*box[0], 3), np.linspace(*box[1], 2))
        counted = Counter()
        for h in grid.height_m:
            for x in grid.x_m:
                cylinder = Cylinder(diameter, grid.center(article_finger, x, h))
                try:
                    if mu:
                        forces = quasistatic_closing([cylinder], 5.0, QuasistaticParameters(mu=mu, steps=20),
                                                     model=MODEL).forces_by_link()
                    else:
                        forces = solve_equilibrium(article_finger, [cylinder], 5.0).forces_by_link()
                except DrakeHandError:
                    continue
                counted[_pressed(forces)] += 1
        assert dut.fraction((2, 6, 7)) == counted[(2, 6, 7)] / 6
        assert dut.fraction((1, 6, 7)) == counted[(1, 6, 7)] / 6
    assert dut.score() == pytest.approx(0.5 * (dut.fraction((2, 6, 7)) + dut.fraction((1, 6, 7))))


def test_planned_267_placement_closes_to_267(article_finger, calibration):
    """Where `plan` put the cylinder, the closing from open reaches {2,6,7}, every contact at least the
    joint zone inside its link (this file's kinematics; no joint contact): equilibrium and simulation."""
    plan = calibration["plan"]["2,6,7"]
    cylinder = Cylinder(plan["diameter_m"], tuple(plan["center_m"]))
    # The cylinder starts clear of the open finger, above its palmar surface.
    assert cylinder.center_m[1] - cylinder.radius_m > np.max(article_finger.contact_surface_offset_m)
    equilibrium = solve_equilibrium(article_finger, [cylinder], 5.0)
    forces = equilibrium.forces_by_link()
    assert tuple(forces) == (2, 6, 7) and min(forces.values()) > 0
    assert_contacts_inside_links(article_finger, equilibrium, JOINT_ZONE_m)
    simulated = simulate([cylinder], 5.0, model=MODEL, mu=0.0, max_time_s=3.0)
    if simulated.settled:
        assert simulated.contact_links == (2, 6, 7)
        # SAP's point contact (1 um per N of overlap) against the exact gap: a few percent.
        for link, force in forces_by_link(simulated.contacts).items():
            assert force == pytest.approx(forces[link], rel=0.1, abs=0.01)


def test_make_finger_model_checks_and_regenerates(tmp_path):
    import subprocess
    import sys

    tool = MODELS.parent / "tools" / "make_finger_model.py"
    done = subprocess.run([sys.executable, str(tool), "--check"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    out = tmp_path / "copy.sdf"
    subprocess.run([sys.executable, str(tool), "--out", str(out)], check=True, capture_output=True, timeout=120)
    assert out.read_text() == (MODELS / "finger_article.sdf").read_text()
    # A stale model is reported (status 1) and a bad spec is one line (status 2).
    stale = tmp_path / "stale.spec.yaml"
    stale.write_text((MODELS / "finger_article.spec.yaml").read_text().replace("0.0235", "0.0236", 1))
    (tmp_path / "stale.sdf").write_text(out.read_text())
    done = subprocess.run([sys.executable, str(tool), "--spec", str(stale), "--check"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 1 and "out of date" in done.stdout
    (tmp_path / "bad.spec.yaml").write_text("model_name: x\nlink_lengths: [1]\n")
    done = subprocess.run([sys.executable, str(tool), "--spec", str(tmp_path / "bad.spec.yaml")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "unknown keys" in done.stderr and len(done.stderr.splitlines()) == 1


def test_calibration_tool_check_passes_on_the_shipped_model_and_fails_on_a_stale_record(tmp_path):
    import shutil
    import subprocess
    import sys

    tool = MODELS.parent / "tools" / "calibrate_article_finger.py"
    done = subprocess.run([sys.executable, str(tool), "--check"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Sec. 5.1 pair 1,5" in done.stdout and "does not satisfy" in done.stdout and "f4 = 1.78" in done.stdout
    for name in ("spec.yaml", "sdf", "tendons.yaml", "calibration.json"):
        shutil.copy(MODELS / f"finger_article.{name}", tmp_path / f"finger_article.{name}")
    record = json.loads((tmp_path / "finger_article.calibration.json").read_text())
    record["sec51"]["pairs"]["2,3"]["model_N"] += 0.01
    (tmp_path / "finger_article.calibration.json").write_text(json.dumps(record))
    done = subprocess.run([sys.executable, str(tool), "--check", "--spec", str(tmp_path / "finger_article.spec.yaml")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 1 and "Sec. 5.1 pair 2,3" in done.stdout.split("does not match")[-1]


@pytest.mark.slow
def test_calibration_tool_quick_run_writes_a_consistent_record(tmp_path):
    import subprocess
    import sys

    tool = MODELS.parent / "tools" / "calibrate_article_finger.py"
    subprocess.run([sys.executable, str(tool), "--quick", "--workers", "1", "--out", str(tmp_path)], check=True,
                   capture_output=True, text=True, timeout=600)
    record = json.loads((tmp_path / "finger_article.calibration.json").read_text())
    spec = load_spec(tmp_path / "finger_article.spec.yaml")
    # The written spec holds the record's fitted parameters (r2 = r3 = r4), inside the stated bounds.
    r, k = spec.pulley_radii_m, spec.hinge_stiffness_Nm_per_rad
    np.testing.assert_allclose(record["parameters"]["after"], [r[0], r[3], r[4], r[5], r[6], *k], rtol=1e-12)
    assert r[1] == r[2] == r[3]
    bounds = record["fit"]["bounds"]
    assert all(bounds["radius_m"][0] <= v <= bounds["radius_m"][1] for v in r)
    assert all(bounds["hinge_Nm_per_rad"][0] <= v <= bounds["hinge_Nm_per_rad"][1] for v in k)
    # The record's §4.1 check is the written spec's contact reading.
    for link, force in record["sec41_model_reading_check"]["model_N"].items():
        j = int(link) - 1
        assert force == pytest.approx(1.5 * r[j] / (0.5 * spec.link_lengths_m[j]), rel=1e-12)
    assert (tmp_path / "finger_article.sdf").is_file() and (tmp_path / "finger_article.tendons.yaml").is_file()


def test_every_link_has_a_mid_link_pin_at_the_sec41_onset(article_finger):
    """Fig. 5 needs a sensor pin that link j alone touches at mid-link when T reaches 3.5 N."""
    from drake_hand.physics.geometry.objects import face_gaps
    from drake_hand.studies.sweep import onset_cylinder

    for link in range(1, 8):
        pin = onset_cylinder(article_finger, link, SEC41_ONSET_N, 0.006)
        gaps = face_gaps(article_finger, article_finger.free_closing_angles(SEC41_ONSET_N), [pin]).gap_m
        # At the onset the pin touches link j (to the solver's micrometre) and no other link.
        assert abs(gaps[link - 1]) < 1e-9 and np.all(np.delete(gaps, link - 1) > 0), link
