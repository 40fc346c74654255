"""Placements of the maps where equilibrium, closed form, Drake statics and simulation are compared."""

import pytest

from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.studies.crosscheck import placement_crosscheck, placements_to_check
from drake_hand.studies.placement import PlacementGrid, PlacementPoint


def _point(center, contacts, forces):
    return PlacementPoint(center[0], 0.0, center, contacts, forces, False)


def test_one_placement_per_contact_count_with_the_largest_smallest_force():
    points = {0.06: [_point((0.0, 0.1), (7,), (0.9,)), _point((0.01, 0.1), (6, 7), (0.2, 0.3)),
                     _point((0.02, 0.1), (6, 7), (0.4, 0.5)), _point((0.03, 0.1), (2, 6, 7), (0.01, 2.0)),
                     _point((0.04, 0.1), (), ())],
              0.084: [_point((0.05, 0.1), (7,), (3.0,))]}
    chosen = placements_to_check(points, min_force_N=0.05)
    # Two contacts: the pair whose smaller force is larger; one contact: the first map that has one;
    # the three-contact point is too weakly pressed (0.01 N < 0.05 N) and nothing is left out otherwise.
    assert chosen == [Cylinder(0.06, (0.02, 0.1)), Cylinder(0.06, (0.0, 0.1))]


def test_methods_agree_at_a_placement(finger):
    grid = PlacementGrid(0.06, [0.03], [0.0005])
    cylinder = Cylinder(0.06, grid.center(finger, 0.03, 0.0005))
    rows = placement_crosscheck(finger, [cylinder], 5.0, simulations=1)
    assert len(rows) == 1
    row = rows[0]
    assert row["contacts"] and len(row["equilibrium_N"]) == len(row["contacts"])
    # Closed form and Drake statics at the solved configuration: the same statics, so rounding only (1e-8).
    assert row["closed_vs_equilibrium_rel"] < 1e-8
    assert row["drake_vs_equilibrium_rel"] < 1e-8
    # The dynamic simulation settles to the same contacts; its penetration-based forces within 5 % of the largest.
    assert row["simulation_contacts"] == row["contacts"]
    assert row["simulation_vs_equilibrium_rel"] == pytest.approx(0.0, abs=0.05)
