"""Equilibrium on fixed cylinders: exact conditions, and the closed form / Drake statics at the answer."""

import numpy as np
import pytest

from drake_hand.errors import InputError
from drake_hand.physics.closed_form import contact_forces
from drake_hand.physics.equilibrium import EquilibriumSolver, solve_equilibrium
from drake_hand.physics.objects import Cylinder
from drake_hand.physics.statics import DrakeStatics

# Placements (D, centre) and the contact set the closing finger reaches on the default model.
PLACEMENTS = [
    (0.04, (0.02, 0.032), (3,)),
    (0.06, (0.045, 0.045), (7,)),
    (0.084, (0.02, 0.05), (3, 7)),
    (0.06, (0.03, 0.0345), (3, 5, 7)),
    (0.06, (0.03, 0.035), (3, 5, 7)),
]


def test_free_closing(finger):
    """No object (or one out of reach): q_i = T r_i / k_i."""
    for cylinders in ([], [Cylinder(0.04, (0.2, 0.2))]):
        result = solve_equilibrium(finger, cylinders, 4.0)
        np.testing.assert_allclose(result.q_rad, finger.free_closing_angles(4.0), rtol=1e-10)
        assert result.contacts == () and result.residual_Nm <= 1e-10


@pytest.fixture(scope="module")
def solved(finger):
    return {(D, c): solve_equilibrium(finger, [Cylinder(D, c)], 5.0) for D, c, _ in PLACEMENTS}


@pytest.mark.parametrize("D, center, expected", PLACEMENTS)
def test_equilibrium_conditions_hold(solved, D, center, expected):
    result = solved[(D, center)]
    assert result.contact_links == expected
    assert result.residual_Nm <= 1e-8  # the bar; Newton reaches ~1e-15
    assert result.max_penetration_m <= 1e-12
    assert result.complementarity <= 1e-12
    assert all(contact.normal_force_N > 0 for contact in result.contacts)


@pytest.mark.parametrize("D, center, expected", PLACEMENTS)
def test_closed_form_and_drake_statics_reproduce_the_forces(finger, statics, solved, D, center, expected):
    """With every joint in equilibrium, any square reduction of the closed form gives the solved forces."""
    result = solved[(D, center)]
    assert all(contact.on_face for contact in result.contacts)
    links = [contact.link for contact in result.contacts]
    fraction = [contact.along_link_m / finger.link_lengths_m[contact.link - 1] for contact in result.contacts]
    solved_forces = [contact.normal_force_N for contact in result.contacts]
    for reduction in ("elastic", "contact"):
        closed = contact_forces(finger, result.q_rad, links, 5.0, contact_at=fraction, reduction=reduction,
                                on_surface=True)
        np.testing.assert_allclose(closed.normal_N, solved_forces, rtol=1e-8)
        drake = statics.solve(result.q_rad, links, 5.0, contact_at=fraction, reduction=reduction,
                              on_surface=True)
        np.testing.assert_allclose(drake.normal_N, solved_forces, rtol=1e-8)
        # The locked joints carry no torque: the configuration is a true equilibrium.
        assert max(abs(t) for t in drake.locked_torques_Nm.values()) < 1e-9


def test_fixed_ratio_friction_matches_closed_form(finger):
    """The article's f_t = mu f at the equilibrium equals the closed form with the same mu."""
    result = solve_equilibrium(finger, [Cylinder(0.06, (0.03, 0.0345))], 5.0, mu=0.1)
    assert result.residual_Nm <= 1e-8 and result.friction == "fixed"
    links = [c.link for c in result.contacts]
    fraction = [c.along_link_m / finger.link_lengths_m[c.link - 1] for c in result.contacts]
    closed = contact_forces(finger, result.q_rad, links, 5.0, contact_at=fraction, mu=0.1, on_surface=True,
                            reduction="contact")
    np.testing.assert_allclose(closed.normal_N, [c.normal_force_N for c in result.contacts], rtol=1e-8)
    np.testing.assert_allclose(closed.tangential_N, [c.tangential_force_N for c in result.contacts], rtol=1e-8)
    cone = solve_equilibrium(finger, [Cylinder(0.06, (0.03, 0.0345))], 5.0, mu=0.1, friction="cone")
    assert cone.friction.startswith("cone") and all(c.tangential_force_N == 0 for c in cone.contacts)


def test_gravity_matches_the_plant(finger):
    """Planar gravity torques of the solver equal the Drake plant's; the equilibrium still holds."""
    solver = EquilibriumSolver(finger, [], gravity=True)
    plant_statics = DrakeStatics(finger, gravity=True)
    for q in np.random.default_rng(1).uniform(-0.3, 1.2, (5, 7)):
        np.testing.assert_allclose(solver.applied_torques(q, 2.0), plant_statics.applied_torques(q, 2.0),
                                   atol=1e-12)
    result = solve_equilibrium(finger, [Cylinder(0.06, (0.03, 0.0345))], 5.0, gravity=True)
    assert result.residual_Nm <= 1e-8 and result.gravity


def test_two_cylinders(finger):
    cylinders = [Cylinder(0.03, (0.03, 0.0205)), Cylinder(0.03, (0.065, 0.045))]
    result = solve_equilibrium(finger, cylinders, 5.0)
    assert result.residual_Nm <= 1e-8 and result.max_penetration_m <= 1e-12
    assert {contact.object for contact in result.contacts} == {0, 1}


@pytest.mark.parametrize(
    "cylinder, message",
    [
        (Cylinder(0.06, (0.0, 0.0)), "overlaps the finger base"),
        (Cylinder(0.02, (0.05, 0.01)), "overlaps the straight"),
        (Cylinder(0.0, (0.05, 0.05)), "diameter must be"),
        (Cylinder(-0.01, (0.05, 0.05)), "diameter must be"),
        (Cylinder(60.0, (0.05, 0.05)), "60 mm is 0.06"),
        (Cylinder(float("nan"), (0.05, 0.05)), "finite"),
        (Cylinder(0.02, (0.05, float("inf"))), "finite"),
    ],
)
def test_bad_objects(finger, cylinder, message):
    with pytest.raises(InputError, match=message):
        solve_equilibrium(finger, [cylinder], 5.0)


def test_bad_options(finger):
    with pytest.raises(InputError, match="tendon cannot push"):
        solve_equilibrium(finger, [], -1.0)
    with pytest.raises(InputError, match="friction model"):
        solve_equilibrium(finger, [], 1.0, friction="coulomb")
    with pytest.raises(InputError, match="unknown solver"):
        solve_equilibrium(finger, [], 1.0, solver="gurobi")
    with pytest.raises(InputError, match="penetrates"):
        solve_equilibrium(finger, [Cylinder(0.06, (0.045, 0.045))], 1.0, q_start=np.full(7, 0.3))


def test_unconverged_newton_is_an_error(finger):
    """Fixed-ratio friction this large admits no equilibrium here: an error, not a wrong answer."""
    from drake_hand.errors import SolverError

    cylinder = Cylinder(0.034084, (0.069175, 0.004 + 0.015287 + 0.017042))
    with pytest.raises(SolverError, match="did not converge"):
        solve_equilibrium(finger, [cylinder], 5.0, mu=0.8)
    assert solve_equilibrium(finger, [cylinder], 5.0, mu=0.4).residual_Nm <= 1e-8
