"""Stable-contact regions: batched planes against the reference solve point by point, tension, errors."""

import dataclasses

import numpy as np
import pytest
from conftest import reference_forces

from drake_hand.errors import InputError
from drake_hand.physics.statics.closed_form import one_contact_per_phalanx
from drake_hand.studies.regions import all_regions, enveloping_posture, pip_dip_plane, positions_plane, ranking, region


@pytest.mark.parametrize("reduction", ["elastic", "contact"])
@pytest.mark.parametrize("plane_name", ["pip-dip", "positions"])
def test_region_equals_point_by_point(finger, statics, reduction, plane_name):
    plane = pip_dip_plane(finger, 9) if plane_name == "pip-dip" else positions_plane(
        finger, enveloping_posture(finger, 5.0, 21), 9)
    for contacts in [(2, 6, 7), (1, 5, 7), (4, 6, 7)]:
        result = region(finger, contacts, 5.0, reduction, plane)
        q, at = plane.grid(finger, contacts)
        stable = np.zeros(q.shape[:2], dtype=bool)
        decided = np.ones(q.shape[:2], dtype=bool)
        for i, j in np.ndindex(*stable.shape):
            forces = reference_forces(finger, q[i, j], contacts, 5.0, contact_at=at[i, j], reduction=reduction)
            # A force within 1e-9 N of zero (rounding, against forces of 0.1-10 N) can fall either way:
            # such a node is decided only if another force is clearly negative.
            stable[i, j] = bool(np.all(forces > 1e-9))
            decided[i, j] = stable[i, j] or bool(np.any(forces < -1e-9))
        assert decided.mean() > 0.9  # the grid may pass through a boundary (f_7 = 0 at q_7's free angle)
        np.testing.assert_array_equal(result.stable[decided], stable[decided])
        # Trapezoid rule: edge nodes count half, corners a quarter.
        weights = np.ones(stable.shape)
        weights[[0, -1], :] *= 0.5
        weights[:, [0, -1]] *= 0.5
        expected = float(np.sum(weights * result.stable)) * plane.cell_area  # the region's own nodes, weighted
        # rel 1e-12: the same weighted sum in another order; a wrong weight or cell area is >= 1e-2 off.
        assert result.stable_area == pytest.approx(expected, rel=1e-12)
        assert result.stable_fraction == pytest.approx(expected / ((plane.x[-1] - plane.x[0]) *
                                                                   (plane.y[-1] - plane.y[0])), rel=1e-12)
    # And one point against the Drake statics, independent of the closed form.
    i, j = np.argwhere(result.stable)[0] if np.any(result.stable) else (0, 0)
    drake = statics.solve(q[i, j], contacts, 5.0, contact_at=at[i, j], reduction=reduction)
    assert drake.stable == bool(result.stable[i, j])


def test_larger_tension_grows_areas_but_regions_are_not_nested(finger):
    """Areas grow from 4 to 5 N in the pip-dip plane. Pointwise, f = T u - v: points stable at 4 N and
    not at 5 N must have a contact that the tendon alone pulls off (u_i < 0)."""
    plane = pip_dip_plane(finger, 101)
    tendon_only = dataclasses.replace(finger, stiffness_Nm_per_rad=np.zeros(7))
    lost_total = 0
    for contacts in one_contact_per_phalanx(finger):
        for reduction in ("elastic", "contact"):
            low, high = (region(finger, contacts, t, reduction, plane) for t in (4.0, 5.0))
            assert high.stable_area >= low.stable_area
            lost = low.stable & ~high.stable
            lost_total += int(lost.sum())
            if lost.any():
                q, at = plane.grid(finger, contacts)
                for q_lost, at_lost in zip(q[lost], at[lost]):
                    u = reference_forces(tendon_only, q_lost, contacts, 1.0, contact_at=at_lost, reduction=reduction)
                    assert np.any(u < 0)
    assert lost_total > 0  # the non-nesting is real on this model, so the check above ran


def test_all_regions_and_ranking(finger):
    regions = all_regions(finger, resolution=21)
    assert len(regions) == 2 * 2 * 2 * 8
    ranked = ranking(regions, "pip-dip", 5.0, "elastic")
    areas = [area for _, area, _ in ranked]
    assert areas == sorted(areas, reverse=True)
    # Under 'elastic' the sets with the same b tie (the stability of f_a does not depend on a).
    by_set = {c: area for c, area, _ in ranked}
    for b in (5, 6):
        assert len({round(by_set[(a, b, 7)], 12) for a in (1, 2, 3, 4)}) == 1
    row = regions[0].as_dict()
    assert {"contacts", "tendon_N", "reduction", "plane", "stable_fraction", "stable_area"} <= set(row)


def test_full_plane_area_is_exact(finger):
    """A plane where every node is stable reports exactly the plane's area (no grid bias)."""
    plane = pip_dip_plane(finger, 11)
    full = dataclasses.replace(region(finger, (2, 6, 7), 5.0, "elastic", plane),
                               forces_N=np.ones((11, 11, 3)), singular=np.zeros((11, 11), bool))
    # rel 1e-12: a weighted sum of ones; any edge weight other than 1/2 (1/4 at corners) is >= 1 % off.
    assert full.stable_area == pytest.approx((plane.x[-1] - plane.x[0]) * (plane.y[-1] - plane.y[0]), rel=1e-12)
    assert full.stable_fraction == pytest.approx(1.0, rel=1e-12)


def test_region_errors(finger):
    plane = pip_dip_plane(finger, 5)
    with pytest.raises(InputError, match="at least 2 points"):
        pip_dip_plane(finger, 1)
    with pytest.raises(InputError, match="unknown contact set"):
        region(finger, (5, 6, 7), 5.0, "elastic", plane)
    with pytest.raises(InputError, match="three-contact set"):
        region(finger, (2, 7), 5.0, "elastic", plane)
    for bad in (-1.0, float("nan")):  # T = 0 is a tension (no contact force: no stable point)
        with pytest.raises(InputError, match="tendon tension"):
            region(finger, (2, 6, 7), bad, "elastic", plane)
    # With no tendon every spring pushes the finger open: no contact force is positive anywhere.
    assert region(finger, (2, 6, 7), 0.0, "elastic", plane).stable_area == 0.0
    with pytest.raises(InputError, match="unknown plane"):
        all_regions(finger, planes=("mcp-pip",), resolution=5)
    with pytest.raises(InputError, match="at least one tendon"):
        all_regions(finger, tensions=(), resolution=5)
