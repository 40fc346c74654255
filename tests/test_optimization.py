"""optimization/: planning against a dense grid, design improvement, identification of known truth."""

import dataclasses
import json

import numpy as np
import pytest
from drake_hand.optimization.design import Bounds, design_finger
from drake_hand.optimization.identification import (
    ARTICLE_DATA,
    Measurement,
    identify,
    read_measurements,
    synthetic_data,
)
from drake_hand.optimization.planning import _closing, plan_placement

from drake_hand.cli import main
from drake_hand.errors import InputError

BOX = ((0.02, 0.04), (0.0345, 0.0455))  # around the band where a 60 mm cylinder gets {3, 5, 7}


def test_plan_beats_a_dense_grid_at_a_fraction_of_its_cost(finger):
    plan = plan_placement(finger, 0.06, (3, 5, 7), 5.0, box=BOX, seed_grid=(5, 4), find_min_tendon=False)
    assert plan.achievable and plan.placement.contacts == (3, 5, 7)
    dense, best = 0, None
    for y in np.arange(BOX[1][0], BOX[1][1] + 1e-9, 0.001):
        for x in np.arange(BOX[0][0], BOX[0][1] + 1e-9, 0.0025):
            dense += 1
            point = _closing(finger, 0.06, (x, y), 5.0)
            if point and point.contacts == (3, 5, 7) and (best is None or point.margin_N > best.margin_N):
                best = point
    assert best is not None
    # The plan's margin is verified by the closing equilibrium, like every grid point's.
    assert plan.placement.margin_N >= best.margin_N - 1e-9
    assert plan.equilibrium_solves <= dense / 2


def test_min_tendon_keeps_the_set(finger):
    plan = plan_placement(finger, 0.06, (3, 5, 7), 5.0, box=BOX, seed_grid=(5, 4))
    assert 0 < plan.min_tendon_N <= 5.0
    at_minimum = _closing(finger, 0.06, plan.placement.center_m, plan.min_tendon_N)
    assert at_minimum.contacts == (3, 5, 7) and at_minimum.margin_N > 0
    below = _closing(finger, 0.06, plan.placement.center_m, plan.min_tendon_N - 0.1)
    assert below is None or below.contacts != (3, 5, 7) or below.margin_N <= 0


def test_unreachable_target_is_not_achievable_with_best_found(finger):
    plan = plan_placement(finger, 0.084, (2, 6, 7), 5.0, box=((0.0, 0.02), (0.047, 0.055)), seed_grid=(3, 3),
                          programs_per_target=1)
    assert not plan.achievable and plan.placement is None
    assert plan.best_found is not None and "not achievable" in plan.message


def test_a_sphere_plans_as_the_cylinder_of_its_section(finger):
    """A sphere centred in the finger plane touches the links as the cylinder of its diameter does: the
    program is the same, and the plan's verification is the contact solver's closing on the 3D sphere
    (closed-form capsule-sphere distances) instead of the planar equilibrium solver's. Both converge to
    ~1e-8 N at rest, so their verified forces agree to 1e-6 N."""
    cylinder = plan_placement(finger, 0.06, (3, 5, 7), 5.0, box=BOX, seed_grid=(5, 4), find_min_tendon=False,
                              progress=False)
    sphere = plan_placement(finger, None, (3, 5, 7), 5.0, box=BOX, seed_grid=(5, 4), find_min_tendon=False,
                            progress=False, object_text="sphere,0.06")
    assert sphere.achievable and sphere.placement.contacts == cylinder.placement.contacts == (3, 5, 7)
    np.testing.assert_allclose(sphere.placement.center_m, cylinder.placement.center_m, atol=1e-9)
    np.testing.assert_allclose(sphere.placement.forces_N, cylinder.placement.forces_N, atol=1e-6)
    record = sphere.as_dict()
    assert record["object"]["text"] == "sphere,0.06" and record["object"]["shape"]["kind"] == "sphere"


def test_a_box_is_planned_by_search_on_its_closings(finger):
    """A box has no circular section: the plan refines the seed grid's best placement by Nelder-Mead on
    the verified closing. Around the one seed of a 3 x 3 grid that reaches {6, 7} (margin 0.19 N), no
    placement of a 5 x 5 grid of +-1 mm about the plan presses both links harder than the plan (to 1 %:
    the search stops within 0.1 mm)."""
    box, text = ((0.045, 0.057), (0.029, 0.035)), "box,0.02,0.02,0.08"
    seeds = [_closing(finger, 0.02, (x, y), 5.0, object_text=text)
             for y in np.linspace(*box[1], 3) for x in np.linspace(*box[0], 3)]
    seed_margin = max(p.margin_N for p in seeds if p is not None and p.presses((6, 7)))
    plan = plan_placement(finger, None, (6, 7), 5.0, box=box, seed_grid=(3, 3), object_text=text, progress=False,
                          find_min_tendon=False)
    assert plan.achievable and plan.programs == 0 and plan.placement.margin_N > seed_margin + 0.05
    center = np.asarray(plan.placement.center_m)
    around = [_closing(finger, 0.02, center + (dx, dy), 5.0, object_text=text)
              for dx in np.linspace(-1e-3, 1e-3, 5) for dy in np.linspace(-1e-3, 1e-3, 5)]
    best = max(p.margin_N for p in around if p is not None and p.presses((6, 7)))
    assert best <= 1.01 * plan.placement.margin_N


def test_plan_errors(finger):
    with pytest.raises(InputError, match="infeasible search box"):
        plan_placement(finger, 0.06, (3, 5, 7), 5.0, box=((0.04, 0.02), (0.03, 0.04)))
    with pytest.raises(InputError, match="unknown link"):
        plan_placement(finger, 0.06, (3, 5, 9), 5.0)
    with pytest.raises(InputError, match="diameter"):
        plan_placement(finger, -0.06, (3, 5, 7), 5.0)
    with pytest.raises(InputError, match="not a diameter as well"):
        plan_placement(finger, 0.06, (3, 5, 7), 5.0, object_text="sphere,0.06")
    with pytest.raises(InputError, match="fixed ratio"):
        plan_placement(finger, None, (3, 5, 7), 5.0, object_text="box,0.04,0.04,0.04", mu=0.3)


def test_design_improves_the_area_and_reports_every_start(finger):
    result = design_finger(finger, sets=[(2, 6, 7)], starts=2, resolution=21, final_resolution=41,
                           max_evaluations=60)
    assert result.area_after > result.area_before
    assert len(result.starts) == 2 and result.starts[0]["from"] == "current design"
    assert result.area_after == max(start["area"] for start in result.starts)
    lower, upper = 0.002, 0.009
    radii = result.finger_after.pulley_radii_m
    assert np.all(radii >= lower - 1e-12) and np.all(radii <= upper + 1e-12)
    assert set(result.sensitivity) == set(result.names)
    # Under 'elastic' only the kept joints (MCP, PIP, DIP) are design variables; the others stay put.
    assert result.names == ["r1 [m]", "r5 [m]", "r7 [m]", "k1 [N m/rad]", "k5 [N m/rad]", "k7 [N m/rad]"]
    np.testing.assert_array_equal(radii[[1, 2, 3, 5]], finger.pulley_radii_m[[1, 2, 3, 5]])
    # Only r_e / k_e matters: scaling both together leaves the area unchanged.
    from drake_hand.optimization.design import stable_area

    factor = np.where(finger.elastic, 1.5, 1.0)
    same = dataclasses.replace(finger, pulley_radii_m=finger.pulley_radii_m * factor,
                               stiffness_Nm_per_rad=finger.stiffness_Nm_per_rad * factor)
    assert stable_area(same, [(2, 6, 7)], [1.0], 5.0, "elastic", 41) == pytest.approx(
        stable_area(finger, [(2, 6, 7)], [1.0], 5.0, "elastic", 41))
    # The order of the links in a set does not matter.
    assert design_finger(finger, sets=[(7, 6, 2)], starts=1, resolution=11, final_resolution=11,
                         max_evaluations=5).sets == [(2, 6, 7)]


def test_design_errors(finger):
    with pytest.raises(InputError, match="infeasible radius bounds"):
        design_finger(finger, bounds=Bounds(radius_m=(0.01, 0.002)))
    with pytest.raises(InputError, match="unknown contact set"):
        design_finger(finger, sets=[(5, 6, 7)])
    with pytest.raises(InputError, match="weight"):
        design_finger(finger, sets=[(2, 6, 7)], weights=[0.0])


def test_identification_recovers_known_radii(finger):
    truth = dataclasses.replace(finger, pulley_radii_m=finger.pulley_radii_m * [1, 1.2, 0.9, 1.1, 0.8, 1.3, 1.0])
    data = synthetic_data(truth, range(1, 8), np.linspace(4.0, 5.0, 6), 3.5, noise_N=0.01, seed=3)
    fit = identify(finger, data)
    assert all(fit.identifiable)
    errors = np.array(fit.standard_errors)
    assert np.all(np.abs(fit.values - truth.pulley_radii_m) <= 4 * errors)  # within 4 sigma (SI: m)
    assert fit.rms_N == pytest.approx(0.01, rel=0.5)  # the noise level
    # Radii and contact positions together are confounded under the 'contact' rule (only r / l^x is seen).
    assert not any(identify(finger, data, fit=("radii", "positions")).identifiable)


def test_identification_of_the_article_numbers(finger):
    fit = identify(finger, [Measurement(*row) for row in ARTICLE_DATA])
    assert fit.rms_N < 1e-9  # five numbers, five radii they see: an exact fit
    by_name = dict(zip(fit.names, fit.values))
    # f_j = (T - T_onset) r_j / (l_j / 2) with our lengths.
    for link, _, force, _ in ARTICLE_DATA:
        expected_m = force * 0.5 * finger.link_lengths_m[link - 1] / 1.5
        assert by_name[f"r{link} [m]"] == pytest.approx(expected_m, rel=1e-6)
    assert not dict(zip(fit.names, fit.identifiable))["r2 [m]"]  # no data on link 2


def test_identification_errors(finger, tmp_path):
    with pytest.raises(InputError, match="no measurements"):
        identify(finger, [])
    bad = tmp_path / "bad.csv"
    bad.write_text("link,force_N\n1,0.5\n")
    with pytest.raises(InputError, match="needs columns"):
        read_measurements(bad)
    bad.write_text("link,tendon_N,force_N\n1,five,0.5\n")
    with pytest.raises(InputError, match="must be numbers"):
        read_measurements(bad, 3.5)
    with pytest.raises(InputError, match="unknown link"):
        identify(finger, [Measurement(9, 5.0, 1.0, 3.5)])


def test_optimization_cli(capsys, tmp_path):
    data = tmp_path / "forces.csv"
    data.write_text("link,tendon_N,force_N,tendon_onset_N\n" + "\n".join(
        f"{link},{t},{f},{onset}" for link, t, f, onset in ARTICLE_DATA) + "\n")
    assert main(["identify", "--data", str(data), "--out", str(tmp_path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["rms_N"] < 1e-9 and (tmp_path / "identify.png").exists()
    assert main(["design", "--radius-bounds", "0.01,0.002", "--out", str(tmp_path)]) == 2
    assert "infeasible radius bounds" in capsys.readouterr().err
    assert main(["plan", "--diameter", "0.06", "--box", "0.1,0.2", "--out", str(tmp_path)]) == 2
    assert "--box takes" in capsys.readouterr().err
    assert main(["plan", "--out", str(tmp_path)]) == 2
    assert "needs one object" in capsys.readouterr().err
    assert main(["plan", "--object", "sphere,0.05", "--mu", "0.3", "--out", str(tmp_path)]) == 2
    assert "--friction cone" in capsys.readouterr().err
    assert main(["identify", "--out", str(tmp_path)]) == 2
    assert "--data" in capsys.readouterr().err
