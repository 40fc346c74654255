"""Dynamic verification: the SAP simulation comes to rest at the equilibrium solver's answer."""

import json

import numpy as np
import pytest

from drake_hand.cli import main
from drake_hand.physics.equilibrium import solve_equilibrium
from drake_hand.physics.objects import Cylinder
from drake_hand.physics.simulation import simulate

# Diameters 40-90 mm, reaching 1, 2 and 3 contacts on the default model.
CASES = [
    (0.04, (0.02, 0.032)),
    (0.06, (0.045, 0.045)),
    (0.084, (0.02, 0.05)),
    (0.09, (0.005, 0.0495)),
    (0.06, (0.03, 0.0345)),
]


@pytest.mark.parametrize("D, center", CASES)
def test_simulation_rests_at_the_equilibrium(finger, D, center):
    cylinder = Cylinder(D, center)
    equilibrium = solve_equilibrium(finger, [cylinder], 5.0)
    simulated = simulate([cylinder], 5.0)
    assert simulated.settled
    assert simulated.contact_links == equilibrium.contact_links
    # Compliant point contact (~1e-6 m per N) against a rigid solve: joint angles to 1e-2 rad
    # (measured ~3e-4), forces to 2 % of the largest force (measured <= 0.6 %).
    np.testing.assert_allclose(simulated.q_rad, equilibrium.q_rad, atol=1e-2)
    largest = max(c.normal_force_N for c in equilibrium.contacts)
    simulated_forces = {c.link: c.normal_force_N for c in simulated.contacts}
    for contact in equilibrium.contacts:
        assert simulated_forces[contact.link] == pytest.approx(contact.normal_force_N, abs=0.02 * largest)
    # Frictionless: no tangential force to speak of.
    assert max(abs(c.tangential_force_N) for c in simulated.contacts) < 1e-3 * largest


def test_friction_stays_in_the_cone():
    """With Coulomb friction the rest state is history dependent, but its forces lie in the cones."""
    simulated = simulate([Cylinder(0.06, (0.03, 0.0345))], 5.0, mu=0.5)
    assert simulated.settled
    for contact in simulated.contacts:
        assert abs(contact.tangential_force_N) <= 0.5 * contact.normal_force_N + 1e-6


def test_simulate_cli_json(capsys):
    code = main(["simulate", "--diameter", "0.06", "--center", "0.045,0.045", "--tendon", "5", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    assert {"q_rad", "contacts", "residual_Nm", "solver", "settled", "sim_time_s"} <= set(data)
    assert data["settled"] and data["contacts"][0]["link"] == 7
    assert data["residual_Nm"] < 1e-4  # a rest state of the compliant simulation is nearly static
    assert {"link", "normal_force_N", "tangential_force_N", "point_m"} <= set(data["contacts"][0])


@pytest.mark.parametrize("option", [{"sample_period_s": 0.0}, {"max_time_s": float("inf")},
                                    {"rest_speed_rad_per_s": -1.0}, {"contact_stiffness_N_per_m": 0.0}])
def test_bad_simulation_options(option):
    from drake_hand.errors import InputError

    with pytest.raises(InputError):
        simulate([Cylinder(0.06, (0.045, 0.045))], 5.0, **option)
