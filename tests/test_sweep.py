"""The tendon sweep (article Fig. 3 study)."""

import json

import numpy as np
import pytest

from drake_hand.errors import InputError
from drake_hand.physics.geometry.objects import face_gaps
from drake_hand.studies.sweep import onset_cylinder, sweep_link, tendon_sweep, write_sweep
from drake_hand.viz.plots import plot_sweep


@pytest.mark.parametrize("link", [1, 4, 7])
def test_onset_cylinder_is_touched_first_at_onset(finger, link):
    cylinder = onset_cylinder(finger, link, 3.5, 0.02)
    at_onset = face_gaps(finger, finger.free_closing_angles(3.5), [cylinder])
    assert at_onset.gap_m[link - 1] == pytest.approx(0.0, abs=1e-12)
    assert at_onset.along_m[link - 1] == pytest.approx(0.5 * finger.link_lengths_m[link - 1])
    for tension in np.linspace(0, 3.5, 50)[:-1]:
        assert np.min(face_gaps(finger, finger.free_closing_angles(tension), [cylinder]).gap_m) > 0


def test_sweep_of_one_link(finger):
    sweep = sweep_link(finger, 2, points=6)
    own = sweep.forces_N[:, 1]
    assert own[0] == 0.0 and np.all(np.diff(own) > 0)  # the force grows with the tendon
    assert sweep.closed_form_check_rel < 1e-8  # closed form at the solved configuration
    # The article's literal reading: f_j = (T - T_onset) r_j / (l_j / 2) at the locked onset configuration.
    expected = (sweep.tendon_N - 3.5) * finger.pulley_radii_m[1] / (0.5 * finger.link_lengths_m[1])
    np.testing.assert_allclose(sweep.closed_form_contact_N, expected, rtol=1e-12, atol=1e-15)
    # With stiff PRB joints the free equilibrium sits near the 'elastic' reading (within 5 %).
    assert own[-1] == pytest.approx(sweep.closed_form_elastic_N[-1], rel=0.05)


def test_full_sweep_files(finger, tmp_path):
    sweeps = tendon_sweep(finger, points=4, progress=False)
    files = write_sweep(sweeps, tmp_path)
    assert all(path.exists() for path in files.values())
    assert len(files["csv"].read_text().splitlines()) == 1 + 7 * 4
    rows = json.loads(files["json"].read_text())
    assert [row["link"] for row in rows] == list(range(1, 8))
    for row, sweep in zip(rows, sweeps):
        assert row["force_N"] == pytest.approx(sweep.forces_N[-1, sweep.link - 1])
        assert row["closed_form_check_rel"] < 1e-8
    assert plot_sweep(sweeps, tmp_path / "sweep.png").stat().st_size > 10_000  # a drawn figure, not an empty one
    assert "| 7 |" in files["table"].read_text()


def test_sweep_errors(finger):
    with pytest.raises(InputError, match="T_onset < T_final"):
        tendon_sweep(finger, tendon_onset_N=6.0, progress=False)
    with pytest.raises(InputError, match="unknown link"):
        tendon_sweep(finger, links=[8], progress=False)
    for bad in (0.0, -1.0, float("nan"), 5.0):
        with pytest.raises(InputError, match="diameter must be"):
            tendon_sweep(finger, diameter_m=bad, progress=False)
