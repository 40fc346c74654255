"""The friction study: its numbers recomputed from its data file, its placements against direct solves."""

import json

import numpy as np
import pytest

from drake_hand.cli import main
from drake_hand.errors import InputError
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.quasistatic.finger import quasistatic_closing
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.executor import clear_worker_cache
from drake_hand.studies.friction import FrictionSettings, coulomb_parameters, friction_study
from drake_hand.studies.reduction_check import true_verdict
from drake_hand.studies.sweep import summary_rows, sweep_link


@pytest.fixture(scope="module")
def study(finger, tmp_path_factory):
    out = tmp_path_factory.mktemp("friction")
    settings = FrictionSettings(mus=(0.0, 0.8), diameters_m=(0.06,), x_points=3, height_points=2)
    friction_study(finger, out, settings, workers=1, progress=False)
    return json.loads((out / "friction.json").read_text())


def _forces(record):
    return dict(zip(record["contacts"], record["normal_N"]))


def _difference(record, reference):
    """The study's force measure, written out: largest change over the links either touches, per the
    largest reference force."""
    a, b = _forces(record), _forces(reference)
    if not b or max(b.values()) <= 0:
        return None
    return max(abs(a.get(link, 0.0) - b.get(link, 0.0)) for link in set(a) | set(b)) / max(b.values())


def _expected(points, k, other, reference):
    pairs = [(p[other][k], p["coulomb"][reference if reference is not None else k]) for p in points]
    pairs = [(a, b) for a, b in pairs if not a["error"] and not b["error"]]
    errors = [e for e in (_difference(a, b) for a, b in pairs) if e is not None]
    return {"compared": len(pairs), "set_differs": sum(a["contacts"] != b["contacts"] for a, b in pairs),
            "median": float(np.median(errors)) if errors else None, "max": max(errors) if errors else None}


def _same(value, expected):
    # Recomputed from the same JSON numbers: equal up to the order of float operations.
    return value == expected if expected is None or value is None else value == pytest.approx(expected, rel=1e-12)


def test_summary_recomputed_from_the_points(study):
    points = study["diameters"][0]["points"]
    assert len(points) == 3 * 2
    for k, row in enumerate(study["summary"]["by_mu"]):
        assert row["mu"] == study["settings"]["mus"][k]
        assert row["positions"] == len(points)
        assert row["coulomb_failed"] == sum(1 for p in points if p["coulomb"][k]["error"])
        for key, other, reference in (("coulomb_vs_mu0", "coulomb", 0), ("fixed_vs_coulomb", "fixed", None)):
            expected = _expected(points, k, other, reference)
            got = row[key]
            assert got["compared"] == expected["compared"] and got["set_differs"] == expected["set_differs"]
            assert _same(got["median_force_rel"], expected["median"]) and _same(got["max_force_rel"], expected["max"])
        loaded = [c for p in points if not p["coulomb"][k]["error"] for c in p["coulomb"][k]["modes"]]
        assert row["sticking"] + row["sliding"] == len(loaded)
    # The whole-study rows are the single cylinder's here.
    assert study["summary"]["by_mu"] == study["summary"]["by_diameter"][0]["by_mu"]


def test_coulomb_forces_inside_the_cones(study):
    mu = study["settings"]["mus"][1]
    records = [p["coulomb"][1] for p in study["diameters"][0]["points"] if not p["coulomb"][1]["error"]]
    assert any(record["contacts"] for record in records)  # the check is not vacuous
    for record in records:
        for f_n, f_t in zip(record["normal_N"], record["tangential_N"]):
            assert f_n > 0 and abs(f_t) <= mu * f_n * (1 + 1e-6)  # 1e-6: the program's dual tolerance


def test_placements_match_direct_solves(finger, study):
    """Every recorded closing is what a fresh solver gives at that placement (the study moves one
    solver per worker from point to point), and at mu = 0 the Coulomb closing is the frictionless
    equilibrium."""
    diameter = study["diameters"][0]["diameter_m"]
    for point in study["diameters"][0]["points"]:
        cylinder = Cylinder(diameter, tuple(point["center_m"]))
        for k, mu in enumerate(study["settings"]["mus"]):
            coulomb = point["coulomb"][k]
            if not coulomb["error"]:
                direct = quasistatic_closing([cylinder], 5.0, coulomb_parameters("cone", mu), model=finger.model)
                assert coulomb["contacts"] == list(direct.contact_links)
                # 1e-6 N: the closing's rest tolerance (1e-8 N m) over centimetre lever arms.
                np.testing.assert_allclose(coulomb["normal_N"], list(direct.forces_by_link().values()), atol=1e-6)
        frictionless = solve_equilibrium(finger, [cylinder], 5.0)
        assert point["fixed"][0]["contacts"] == list(frictionless.contact_links)
        if not point["coulomb"][0]["error"] and frictionless.contacts:
            assert point["coulomb"][0]["contacts"] == list(frictionless.contact_links)
            # 1e-4 N: two solvers (convex steps against an NLP + Newton), each converged to ~1e-6 N.
            np.testing.assert_allclose(point["coulomb"][0]["normal_N"], list(frictionless.forces_by_link().values()),
                                       atol=1e-4)


def test_friction_settings_refuse_bad_values():
    with pytest.raises(InputError, match="mu = 0 first"):
        FrictionSettings(mus=(0.3, 0.8))
    with pytest.raises(InputError, match="eta"):
        FrictionSettings(eta_m=-1e-3)


# -- the friction option of the sweep, the reduction check, planning and the recordings ---------------


def test_coulomb_sweep_at_mu_zero_is_todays_sweep(finger):
    today = sweep_link(finger, 6, points=4)
    dut = sweep_link(finger, 6, points=4, friction="cone", mu=0.0)
    np.testing.assert_allclose(dut.tendon_N, today.tendon_N)
    # Between the tensions the closing's steps are linearised (contact at the step's start): 1e-3 N;
    # at T_final both are at rest: 1e-6 N (the closing's rest tolerance over centimetre lever arms).
    np.testing.assert_allclose(dut.forces_N, today.forces_N, atol=1e-3)
    np.testing.assert_allclose(dut.forces_N[-1], today.forces_N[-1], atol=1e-6)
    assert np.all(dut.tangential_N == 0)


def test_coulomb_sweep_keeps_friction_inside_the_cones(finger):
    mu = 0.8
    frictionless = sweep_link(finger, 3, points=4)
    dut = sweep_link(finger, 3, points=4, friction="cone", mu=mu)
    assert np.all(dut.forces_N >= 0)
    assert np.all(np.abs(dut.tangential_N) <= mu * dut.forces_N * (1 + 1e-6) + 1e-12)  # 1e-6: dual tolerance
    assert np.any(np.abs(dut.tangential_N) > 1e-3)  # friction carries load
    # and it changes the force the link feels (by more than the solvers' 1e-6 N).
    assert abs(dut.forces_N[-1, 2] - frictionless.forces_N[-1, 2]) > 1e-3
    assert summary_rows([dut])[0]["friction"] == {"model": "coulomb", "mu": mu, "eta_m": 0.0}


def test_reduction_truth_with_coulomb_friction(finger):
    q = np.zeros(finger.num_links)
    q[0], q[4], q[6] = 0.2, 0.74, 0.74
    frictionless = true_verdict(finger, q, (2, 6, 7), (0.5, 0.5, 0.5), 5.0)
    dut = true_verdict(finger, q, (2, 6, 7), (0.5, 0.5, 0.5), 5.0, friction="cone", mu=0.0)
    assert dut.true_stable == frictionless.true_stable
    # 1e-5 N: the two solvers' tolerances (NLP + Newton, convex steps to 1e-8 N m at rest).
    np.testing.assert_allclose(dut.true_forces_N, frictionless.true_forces_N, atol=1e-5)
    with_friction = true_verdict(finger, q, (2, 6, 7), (0.5, 0.5, 0.5), 5.0, friction="cone", mu=0.8)
    assert with_friction.true_stable is not None
    assert np.max(np.abs(np.subtract(with_friction.true_forces_N, frictionless.true_forces_N))) > 1e-3
    with pytest.raises(InputError, match="eta"):
        true_verdict(finger, q, (2, 6, 7), (0.5, 0.5, 0.5), 5.0, friction="fixed", eta_m=1e-3)


def test_planning_closing_with_coulomb_friction(finger):
    from drake_hand.optimization.planning import _closing

    center = (0.045, 0.0045 + np.max(finger.contact_surface_offset_m) + 0.03)
    frictionless = _closing(finger, 0.06, center, 5.0)
    dut = _closing(finger, 0.06, center, 5.0, friction="cone", mu=0.0)
    assert dut.contacts == frictionless.contacts and dut.contacts
    np.testing.assert_allclose(dut.forces_N, frictionless.forces_N, atol=1e-4)  # two solvers, each ~1e-6 N
    mu = 0.8
    direct = quasistatic_closing([Cylinder(0.06, center)], 5.0, coulomb_parameters("cone", mu), model=finger.model)
    coulomb = _closing(finger, 0.06, center, 5.0, friction="cone", mu=mu)
    assert coulomb.contacts == direct.contact_links
    np.testing.assert_allclose(coulomb.forces_N, list(direct.forces_by_link().values()), atol=1e-6)


def test_recorded_closing_with_coulomb_friction(finger):
    from drake_hand.studies.frames import closing_frames

    mu = 0.8
    cylinder = Cylinder(0.06, (0.045, 0.0045 + np.max(finger.contact_surface_offset_m) + 0.03))
    frames = closing_frames(finger, [cylinder], 5.0, frames=5, friction="cone", mu=mu)
    assert len(frames) == 5 and not frames[0].arrows
    direct = quasistatic_closing([cylinder], 5.0, coulomb_parameters("cone", mu), model=finger.model)
    np.testing.assert_allclose(frames[-1].q_rad, direct.q_rad, atol=1e-6)  # the same rest state
    expected = sorted(float(np.hypot(c.normal_force_N, c.tangential_force_N)) for c in direct.contacts)
    # The arrow is the whole contact force (normal and friction): 1e-6 N as above.
    np.testing.assert_allclose(sorted(a.force_N for a in frames[-1].arrows), expected, atol=1e-6)


def test_cli_friction_options(capsys, tmp_path):
    code = main(["sweep-tendon", "--links", "7", "--points", "3", "--friction", "cone", "--mu", "0.5",
                 "--out", str(tmp_path), "--json"])
    assert code == 0
    row = json.loads(capsys.readouterr().out)["rows"][0]
    assert row["friction"]["model"] == "coulomb" and abs(row["tangential_force_N"]) <= 0.5 * row["force_N"] * 1.000001
    code = main(["plan", "--diameter", "0.06", "--friction", "cone", "--mu", "-1", "--out", str(tmp_path / "p")])
    assert code == 2 and "mu" in capsys.readouterr().err
    code = main(["sweep-tendon", "--eta", "0.001", "--out", str(tmp_path)])
    assert code == 2 and "friction 'cone'" in capsys.readouterr().err


def test_friction_figure(study, tmp_path):
    from drake_hand.viz.plots import plot_friction

    path = plot_friction(study, tmp_path / "friction.png")
    assert path.exists() and path.stat().st_size > 0


def test_reduction_truth_with_moved_pins_is_a_fresh_solve(finger):
    """The Coulomb truth reuses one solver per process, its pins moved from sample to sample: the second
    sample's answer is the one a fresh solver gives."""
    first, second = np.zeros(finger.num_links), np.zeros(finger.num_links)
    first[0], first[4], first[6] = 0.2, 0.74, 0.74
    second[0], second[4], second[6] = 0.25, 0.6, 0.8
    true_verdict(finger, first, (2, 6, 7), (0.5, 0.5, 0.5), 5.0, friction="cone", mu=0.3)
    moved = true_verdict(finger, second, (2, 6, 7), (0.4, 0.5, 0.6), 5.0, friction="cone", mu=0.3)
    clear_worker_cache()  # the per-process solver goes: the next sample builds a fresh one
    fresh = true_verdict(finger, second, (2, 6, 7), (0.4, 0.5, 0.6), 5.0, friction="cone", mu=0.3)
    assert moved.note == fresh.note and moved.true_stable == fresh.true_stable
    if fresh.true_forces_N is not None:
        np.testing.assert_allclose(moved.true_forces_N, fresh.true_forces_N, atol=1e-9)  # the same programs
