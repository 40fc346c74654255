"""Equilibrium on fixed cylinders: contact sets derived from the free-closing finger or found by the
simulation, exact conditions checked with the test's own geometry, and the closed form / Drake statics
at the answer."""

import numpy as np
import pytest
from conftest import (
    capsule_gaps,
    closing_gaps,
    cylinder_in_closing_path,
    cylinder_pressed_by,
    first_touch,
    free_closing_q,
    reference_applied_torques,
)

from drake_hand.errors import InputError
from drake_hand.physics.geometry.contact import forces_by_link, locate_contacts
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.simulation.sap import simulate
from drake_hand.physics.statics.closed_form import contact_forces
from drake_hand.physics.statics.drake_statics import DrakeStatics
from drake_hand.physics.statics.equilibrium import EquilibriumSolver, solve_equilibrium

TENDON_N = 5.0
# Pins in the path of one link: the freely closing finger presses into them by this much at its
# free-closing pose, so it touches them shortly before the end of its closing.
PIN_PENETRATION_m = 5e-4
# A pin isolates its link when every other link keeps this far from it along the whole free closing:
# the contact stalls the finger by less than the pin's penetration, so the others stay clear.
ISOLATION_m = 1e-3


def isolated_pin(finger, link):
    """A pin the freely closing finger reaches with ``link`` alone (the first of a few sizes that does)."""
    for diameter in (0.01, 0.006, 0.004):
        center = cylinder_in_closing_path(finger, link, TENDON_N, diameter, penetration_m=PIN_PENETRATION_m)
        first, _ = first_touch(finger, center, diameter / 2, TENDON_N)
        others = np.delete(closing_gaps(finger, center, diameter / 2, TENDON_N), link - 1, axis=1)
        if first == link and np.min(others) >= ISOLATION_m:
            return Cylinder(diameter, center)
    raise AssertionError(f"no pin of 4-10 mm reaches link {link} alone on this model: revise the placement")


def resting_on_the_palm_side(finger, diameter_m, x_m, clearance_m):
    """A cylinder above the straight finger at x, ``clearance_m`` from its palmar face."""
    return Cylinder(diameter_m, (x_m, float(finger.contact_surface_offset_m[0]) + diameter_m / 2 + clearance_m))


PIN_LINKS = (2, 3, 5, 6, 7)  # every phalanx, rigid and PRB links
# Cylinders the finger wraps (D, x, clearance from the palmar face); their contact sets are the
# simulation's (another method: SAP dynamics with compliant point contact).
WRAPS = [(0.04, 0.02, 0.008), (0.06, 0.03, 0.0005), (0.084, 0.02, 0.004)]


def test_free_closing(finger):
    """No object (or one out of reach): q_i = T r_i / k_i."""
    for cylinders in ([], [Cylinder(0.04, (0.2, 0.2))]):
        result = solve_equilibrium(finger, cylinders, 4.0)
        # rtol 1e-10: Newton's residual (<= 1e-10 N m) over stiffnesses >= 0.02 N m/rad.
        np.testing.assert_allclose(result.q_rad, free_closing_q(finger, 4.0), rtol=1e-10)
        assert result.contacts == () and result.residual_Nm <= 1e-10


@pytest.fixture(scope="module")
def pins(finger):
    return {link: isolated_pin(finger, link) for link in PIN_LINKS}


@pytest.fixture(scope="module")
def wraps(finger):
    return {key: resting_on_the_palm_side(finger, *key) for key in WRAPS}


@pytest.fixture(scope="module")
def solved(finger, pins, wraps):
    cylinders = {**{("pin", link): c for link, c in pins.items()}, **{("wrap", key): c for key, c in wraps.items()}}
    return {key: (cylinder, solve_equilibrium(finger, [cylinder], TENDON_N)) for key, cylinder in cylinders.items()}


CASES = [("pin", link) for link in PIN_LINKS] + [("wrap", key) for key in WRAPS]


@pytest.mark.parametrize("link", PIN_LINKS)
def test_a_pin_in_the_path_of_one_link_is_touched_by_it_alone(finger, solved, link):
    """Derived: the pin touches ``link`` alone. Then nothing acts distal to it, so the joints beyond
    ``link`` close freely, and the pin balances joint ``link`` with the lever s along the link."""
    _, result = solved[("pin", link)]
    assert result.contact_links == (link,)
    # atol 1e-6 rad: Newton's residual (1e-8 N m) over the stiffest joint (~0.5 N m/rad), with margin;
    # a contact force leaking onto a distal joint moves it by >= 1e-3 rad.
    np.testing.assert_allclose(result.q_rad[link:], free_closing_q(finger, TENDON_N)[link:], atol=1e-6)
    (contact,) = result.contacts
    tau = reference_applied_torques(finger, result.q_rad, TENDON_N)[link - 1]
    # rel 1e-6: the same residual over torques ~1e-3 N m; a wrong lever (e.g. l_j/2) is >= 10 % off.
    assert contact.normal_force_N == pytest.approx(tau / contact.along_link_m, rel=1e-6)


@pytest.mark.parametrize("key", WRAPS)
def test_the_simulation_reaches_the_same_contacts(finger, solved, key):
    """Another method: the SAP simulation of the closing settles on the same links and objects (its
    contacts placed on their links from its own contact points, so that both count a contact near a
    joint on both links)."""
    cylinder, result = solved[("wrap", key)]
    simulated = simulate([cylinder], TENDON_N)
    assert simulated.settled
    assert tuple(forces_by_link(locate_contacts(finger, simulated.q_rad, simulated.contacts))) == \
        result.contact_links
    assert len(result.contact_links) >= 1


@pytest.mark.parametrize("case", CASES)
def test_equilibrium_conditions_hold(finger, solved, case):
    cylinder, result = solved[case]
    assert result.residual_Nm <= 1e-8  # the bar; Newton reaches ~1e-15
    assert result.max_penetration_m <= 1e-12  # the solver's own gaps: exact at a converged answer
    assert result.complementarity <= 1e-12  # f * gap: zero at a touching contact, f = 0 otherwise
    assert all(contact.normal_force_N > 0 for contact in result.contacts)
    # The test's own capsule geometry: the contact links touch (1e-9 m: the solver's gaps are exact to
    # ~1e-12; a contact on the wrong link is >= 1e-4 m off), every other link is clear.
    gaps = capsule_gaps(finger, result.q_rad, cylinder.center_m, cylinder.radius_m)
    # The links whose capsules carry force (a contact at a joint lists the neighbour too, which need not touch).
    touching = sorted({contact.link - 1 for contact in result.contacts})
    np.testing.assert_allclose(gaps[touching], 0.0, atol=1e-9)
    assert np.all(np.delete(gaps, touching) > 0)


@pytest.mark.parametrize("case", CASES)
def test_closed_form_and_drake_statics_reproduce_the_forces(finger, statics, solved, case):
    """With every joint in equilibrium, any square reduction of the closed form gives the solved forces."""
    _, result = solved[case]
    assert all(contact.on_face for contact in result.contacts)
    links = [contact.link for contact in result.contacts]
    fraction = [contact.along_link_m / finger.link_lengths_m[contact.link - 1] for contact in result.contacts]
    solved_forces = [contact.normal_force_N for contact in result.contacts]
    for reduction in ("elastic", "contact"):
        # rtol 1e-8: the solver's residual (1e-8 N m) over forces ~0.1-1 N and levers ~1e-2 m.
        closed = contact_forces(finger, result.q_rad, links, TENDON_N, contact_at=fraction, reduction=reduction,
                                on_surface=True)
        np.testing.assert_allclose(closed.normal_N, solved_forces, rtol=1e-8)
        drake = statics.solve(result.q_rad, links, TENDON_N, contact_at=fraction, reduction=reduction,
                              on_surface=True)
        np.testing.assert_allclose(drake.normal_N, solved_forces, rtol=1e-8)
        # The locked joints carry no torque: the configuration is a true equilibrium (1e-9 N m, the
        # residual's order; a joint out of balance carries >= 1e-4 N m).
        assert max(abs(t) for t in drake.locked_torques_Nm.values()) < 1e-9


def test_fixed_ratio_friction_matches_closed_form(finger):
    """The article's f_t = mu f at the equilibrium equals the closed form with the same mu."""
    wrapped = resting_on_the_palm_side(finger, 0.06, 0.03, 0.0005)
    result = solve_equilibrium(finger, [wrapped], 5.0, mu=0.1)
    assert result.residual_Nm <= 1e-8 and result.friction == "fixed"
    links = [c.link for c in result.contacts]
    fraction = [c.along_link_m / finger.link_lengths_m[c.link - 1] for c in result.contacts]
    closed = contact_forces(finger, result.q_rad, links, 5.0, contact_at=fraction, mu=0.1, on_surface=True,
                            reduction="contact")
    # rtol 1e-8: the solver's residual, as above; f_t of the wrong sign or ratio is O(1) off.
    np.testing.assert_allclose(closed.normal_N, [c.normal_force_N for c in result.contacts], rtol=1e-8)
    np.testing.assert_allclose(closed.tangential_N, [c.tangential_force_N for c in result.contacts], rtol=1e-8)
    cone = solve_equilibrium(finger, [wrapped], 5.0, mu=0.1, friction="cone")
    assert cone.friction.startswith("cone") and all(c.tangential_force_N == 0 for c in cone.contacts)


def test_gravity_matches_the_plant(finger):
    """Planar gravity torques of the solver equal the Drake plant's; the equilibrium still holds."""
    solver = EquilibriumSolver(finger, [], gravity=True)
    plant_statics = DrakeStatics(finger, gravity=True)
    for q in np.random.default_rng(1).uniform(-0.3, 1.2, (5, 7)):
        # atol 1e-12 N m: rounding; gravity torques are ~1e-4 N m, so a wrong sign or lever shows.
        np.testing.assert_allclose(solver.applied_torques(q, 2.0), plant_statics.applied_torques(q, 2.0),
                                   atol=1e-12)
    result = solve_equilibrium(finger, [resting_on_the_palm_side(finger, 0.06, 0.03, 0.0005)], 5.0, gravity=True)
    assert result.residual_Nm <= 1e-8 and result.gravity


def test_two_cylinders(finger):
    """Two objects: the simulation (another method) touches the same (link, object) pairs, and each
    contact point lies on the surface of the object it names (the test's own geometry)."""
    first = resting_on_the_palm_side(finger, 0.03, 0.03, 0.0015)
    # The second where the distal link would press into it by 1 mm with the finger resting on the first.
    resting = solve_equilibrium(finger, [first], 5.0).q_rad
    cylinders = [first, Cylinder(0.02, cylinder_pressed_by(finger, resting, 7, 0.02, penetration_m=1e-3))]
    result = solve_equilibrium(finger, cylinders, 5.0)
    assert result.residual_Nm <= 1e-8 and result.max_penetration_m <= 1e-12
    simulated = simulate(cylinders, 5.0)
    assert simulated.settled
    pairs = sorted((c.link, c.object) for c in result.contacts)
    assert sorted((c.link, c.object) for c in simulated.contacts) == pairs
    for contact in result.contacts:
        cylinder = cylinders[contact.object]
        distance = np.linalg.norm(np.subtract(contact.point_m, cylinder.center_m))
        assert distance == pytest.approx(cylinder.radius_m, abs=1e-9)  # on that object, not the other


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

    # A placement where Newton's continuation fails at mu = 0.8, found by a search on the default model.
    diameter = 0.034084
    cylinder = Cylinder(diameter, (0.069175, float(finger.contact_surface_offset_m[0]) + 0.015287 + diameter / 2))
    with pytest.raises(SolverError, match="did not converge"):
        solve_equilibrium(finger, [cylinder], 5.0, mu=0.8)
    assert solve_equilibrium(finger, [cylinder], 5.0, mu=0.4).residual_Nm <= 1e-8
