"""Quasi-static closing with Coulomb friction: frictionless limit, cones, locking, the exact check, SAP."""

import json
import math

import numpy as np
import pytest
from pydrake.solvers import MathematicalProgramResult

from drake_hand.cli import main
from drake_hand.errors import InputError, SolverError
from drake_hand.physics.geometry.objects import Cylinder, cylinder_on_face, face_gaps
from drake_hand.physics.model.kinematics import chain_pose
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver, check_rest_state
from drake_hand.physics.simulation.sap import simulate
from drake_hand.physics.statics.coulomb import check_coulomb
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.friction import SWEEP_STEPS
from drake_hand.studies.placement import PlacementGrid, placement_map

TENDON_N = 5.0


def touching_free_closing(finger, link: int, tendon_N: float, diameter_m: float) -> Cylinder:
    """A cylinder the freely closing finger touches at mid-link of ``link`` when the tendon reaches ``tendon_N``."""
    q = finger.free_closing_angles(tendon_N)
    return cylinder_on_face(finger, q, link, 0.5 * finger.link_lengths_m[link - 1], diameter_m)


def above_straight_finger(finger, diameter_m: float, x_m: float, clearance_m: float = 0.0005) -> Cylinder:
    """A cylinder just clear of the straight finger's palmar face: y = surface offset + D/2 + clearance."""
    return Cylinder(diameter_m, (x_m, float(finger.contact_surface_offset_m[0]) + 0.5 * diameter_m + clearance_m))


@pytest.fixture(scope="module")
def cases(finger):
    """Placements reaching 1, 2 and 3 contacts, built from the finger's own geometry.

    A 30 mm cylinder touched by the distal link's face at 3 N stops the distal link only; a
    50 mm one touched by link 3 at 3 N is then wrapped by the distal link too; a 60 mm one
    lying on the straight finger around the proximal phalanx is enveloped by all three phalanges.
    """
    return {
        1: [touching_free_closing(finger, 7, 3.0, 0.03)],
        2: [touching_free_closing(finger, 3, 3.0, 0.05)],
        3: [above_straight_finger(finger, 0.06, 0.5 * float(np.sum(finger.link_lengths_m[:4])) + 0.008)],
    }


def closing(cylinders, **parameters):
    solver = QuasistaticSolver(cylinders, QuasistaticParameters(**parameters))
    return solver, solver.close(TENDON_N)


@pytest.mark.parametrize("count", [1, 2, 3])
def test_frictionless_limit_is_the_equilibrium(finger, cases, count):
    """mu = 0: the closing comes to rest at the frictionless equilibrium of the NLP solver."""
    _, dut = closing(cases[count], mu=0.0)
    expected = solve_equilibrium(finger, cases[count], TENDON_N)
    assert len(expected.contact_links) == count  # the placement does what it was built for
    assert dut.contact_links == expected.contact_links
    # Rest means no spring torque changes by more than 1e-8 N m, i.e. ~1e-6 N at a contact a
    # centimetre from its joints (the NLP's Newton polish is exact to 1e-12): forces agree to
    # 1e-5 N and angles to 1e-5 rad (the soft elastic joints turn 1e-8/0.025 rad per 1e-8 N m).
    np.testing.assert_allclose([dut.forces_by_link()[link] for link in expected.contact_links],
                               [expected.forces_by_link()[link] for link in expected.contact_links], atol=1e-5)
    np.testing.assert_allclose(dut.q_rad, expected.q_rad, atol=1e-5)
    assert all(contact.tangential_force_N == 0.0 for contact in dut.contacts)


def test_forces_stay_inside_the_cones(cases):
    """Every program's forces satisfy |f_t| <= mu f_n, |tau| <= eta f_n; sliding ones sit on the edge opposing slip."""
    mu, eta = 0.5, 0.002
    _, dut = closing(cases[2], mu=mu, eta_m=eta)
    slid = 0
    for step in dut.history:
        for contact, slip in zip(step.contacts, step.slip_m):
            f_n, f_t, moment = contact.normal_force_N, contact.tangential_force_N, contact.rolling_moment_Nm
            # The duals are accurate to the interior-point tolerance (1e-12), far below 1e-9 N.
            assert abs(f_t) <= mu * f_n + 1e-9
            assert abs(moment) <= eta * f_n + 1e-12
            if f_n > 1e-6 and abs(slip) > 1e-7:  # slid by more than 0.1 um in this program
                slid += 1
                assert contact.mode == "sliding"
                assert f_t * slip < 0  # friction on the link opposes its slip
                assert abs(abs(f_t) - mu * f_n) <= 1e-5 * f_n  # on the cone's edge
    assert slid > 0  # the closing does slide somewhere, so the edge was tested


def slips_after_touch(finger, cylinders, history, link):
    """Tangential displacement, per program, of the link's material point at the contact, from first touch on.

    Computed with the closed-form gaps and chain kinematics, not the solver's SceneGraph geometry.
    """
    configurations = [np.zeros(finger.num_links)] + [step.q_rad for step in history]
    row = link - 1  # one cylinder: rows are links
    slips, touched = [], False
    for before, after in zip(configurations, configurations[1:]):
        gaps = face_gaps(finger, before, cylinders)
        touched = touched or gaps.gap_m[row] < 1e-9
        if not touched:
            continue
        pose = chain_pose(finger, before)
        offset = gaps.points_m[row] - pose.joints[row]
        material = (offset @ pose.x_axes[row], offset @ pose.y_axes[row])
        moved = chain_pose(finger, after).point(link, *material) - gaps.points_m[row]
        slips.append(float(moved @ gaps.tangents[row]))
    return np.array(slips)


def test_large_friction_locks_the_first_contact(finger, cases):
    """mu large: after first touch the link's material point at the contact does not slip on the cylinder."""
    _, dut = closing(cases[1], mu=10.0)
    _, free = closing(cases[1], mu=0.0)
    link = dut.contacts[0].link
    locked = slips_after_touch(finger, cases[1], dut.history, link)
    sliding = slips_after_touch(finger, cases[1], free.history, link)
    assert len(locked) > 3 and len(sliding) > 3
    # Sticking is linearised, so a step leaves a second-order slip (|dq|^2 times a lever, ~6e-6 m
    # for a 0.1 rad step), which the next step undoes: the accumulated slip stays below 1e-5 m and
    # ends less than a thousandth of what the frictionless closing slides (millimetres).
    assert np.max(np.abs(np.cumsum(locked))) <= 1e-5
    assert abs(locked.sum()) <= 1e-3 * abs(sliding.sum())
    assert abs(sliding.sum()) > 1e-4
    assert all(c.mode == "sticking" for c in dut.contacts)


@pytest.mark.parametrize("count", [1, 2, 3])
@pytest.mark.parametrize("mu", [0.5, 0.8])
def test_exact_check_passes_on_rest_states(finger, cases, count, mu):
    """Mode enumeration on the closed-form geometry finds the closing's forces and modes as exact Coulomb."""
    solver, dut = closing(cases[count], mu=mu)
    check = check_rest_state(dut, solver.cylinders, finger)
    assert not check.indeterminate and check.solutions >= 1
    # At rest an exact step barely moves (the closing stops at 1e-8 N m of unbalanced torque).
    assert check.step_rad <= 1e-6
    largest = check.largest_violation
    # Forces equal the exact ones to ~1e-6 N (the rest tolerance over a centimetre lever);
    # equilibrium to the rest tolerance; the lift-off of loaded contacts below 1 nm.
    assert largest["N"] <= 1e-5
    assert largest["N m"] <= 1e-7
    assert largest["m"] <= 1e-9
    exact = {pair: mode for pair, mode in zip(check.pairs, check.modes)}
    for contact in dut.contacts:
        # The closing's "sticking" is strictly inside the cone: the exact step sticks too.
        if contact.mode == "sticking":
            assert exact[(contact.link, contact.object)] == "sticking"


def test_exact_check_with_rolling_resistance(finger, cases):
    """With eta > 0 (two contacts, statically determinate) the check still finds the same forces."""
    solver, dut = closing(cases[2], mu=0.5, eta_m=0.002)
    check = check_rest_state(dut, solver.cylinders, finger)
    assert not check.indeterminate
    # Contacts near both cone edges (friction and rolling) approach rest by a slow creep along
    # the edge, which the rest tolerance (1e-8 N m) cuts off: the forces then agree to 0.1 %.
    largest_force = max(contact.normal_force_N for contact in dut.contacts)
    assert check.largest_violation["N"] <= 1e-3 * largest_force and check.step_rad <= 1e-6
    assert check.largest_violation["N m"] <= 1e-3 * 0.002 * largest_force  # 0.1 % of the largest eta f
    assert check.largest_violation["m"] <= 1e-9


def test_exact_check_rejects_a_wrong_state(finger, cases):
    """The check is not a rubber stamp: forces outside the cone or off equilibrium are measured."""
    solver, dut = closing(cases[1], mu=0.5)
    forces = {pair: (f_n, f_t + 0.5 * f_n, tau) for pair, (f_n, f_t, tau) in dut.contact_forces().items()}
    check = check_coulomb(finger, solver.cylinders, dut.q_rad, TENDON_N, forces, mu=0.5)
    assert check.equilibrium_Nm > 1e-4 and check.force_difference_N > 0.1


def test_motor_drive(finger, cases):
    """Excursion drive: with a stall force the tension saturates there; below it the tension is the multiplier."""
    cylinders = cases[2]
    _, by_tension = closing(cylinders, mu=0.0)
    # Without friction the rest state does not depend on the history: driving the excursion to
    # the tension closing's final excursion reaches the same state, with T as the multiplier.
    motor = QuasistaticSolver(cylinders, QuasistaticParameters(mu=0.0, drive="excursion"))
    dut = motor.close(by_tension.excursion_m)
    assert dut.tendon_N == pytest.approx(TENDON_N, abs=1e-5)
    np.testing.assert_allclose(dut.q_rad, by_tension.q_rad, atol=1e-5)
    # A 3 N stall: the tension saturates at 3 N, the excursion falls short, and the state is the
    # tension closing at 3 N.
    stalled = QuasistaticSolver(cylinders, QuasistaticParameters(mu=0.0, drive="excursion", stall_N=3.0))
    dut = stalled.close(by_tension.excursion_m)
    assert dut.tendon_N == pytest.approx(3.0, abs=1e-6)
    assert dut.excursion_m < by_tension.excursion_m - 1e-4
    at_stall = QuasistaticSolver(cylinders, QuasistaticParameters(mu=0.0)).close(3.0)
    np.testing.assert_allclose(dut.q_rad, at_stall.q_rad, atol=1e-5)
    # With friction the history matters: the equilibrium still holds with the multiplier as T.
    friction = QuasistaticSolver(cylinders, QuasistaticParameters(mu=0.5, drive="excursion"))
    dut = friction.close(by_tension.excursion_m)
    check = check_rest_state(dut, friction.cylinders, finger)
    assert check.equilibrium_Nm <= 1e-7 and check.largest_violation["N"] <= 1e-5


@pytest.mark.parametrize("count", [1, 2])
def test_agrees_with_the_sap_simulation(cases, count):
    """A slow SAP ramp with friction comes to the same contact set and forces, where it settles.

    SAP regularises friction (stiction below ~1e-4 m/s) and its contact is compliant (~1e-6 m
    per newton): a settled SAP state differs from the rigid quasi-static one by a few percent,
    hence 5 % + 0.01 N.
    """
    mu = 0.5
    _, dut = closing(cases[count], mu=mu)
    # The 1 ms step this test was written against (the simulation's friction default is now 0.1 ms).
    simulated = simulate(cases[count], TENDON_N, mu=mu, ramp_time_s=2.0, max_time_s=6.0, time_step_s=1e-3)
    if not simulated.settled:
        pytest.xfail("the SAP simulation with friction does not settle (regularised friction creeps)")
    assert simulated.contact_links == dut.contact_links
    forces = {c.link: c.normal_force_N for c in simulated.contacts}
    for link, force in dut.forces_by_link().items():
        assert forces[link] == pytest.approx(force, rel=0.05, abs=0.01)


def test_gravity(finger, cases):
    """With gravity (palm up, along -y) the rest state balances it too, by the independent check."""
    solver, dut = closing(cases[2], mu=0.5, gravity=True)
    _, weightless = closing(cases[2], mu=0.5)
    check = check_rest_state(dut, solver.cylinders, finger)
    assert check.equilibrium_Nm <= 1e-7 and check.largest_violation["N"] <= 1e-5
    # Gravity opposes flexion: it must change the answer (by more than the solver's tolerances).
    assert np.max(np.abs(dut.q_rad - weightless.q_rad)) > 1e-4


def test_moved_objects_close_like_new_ones(cases):
    """`move_objects` (placement maps) gives the closing of a solver built for the new placement."""
    dut = QuasistaticSolver(cases[1], QuasistaticParameters(mu=0.5))
    dut.move_objects(cases[2])
    moved = dut.close(TENDON_N)
    _, fresh = closing(cases[2], mu=0.5)
    assert moved.contact_links == fresh.contact_links
    np.testing.assert_allclose(moved.q_rad, fresh.q_rad, atol=1e-12)  # the same programs, to round-off
    with pytest.raises(InputError, match="needs 1 objects"):
        dut.move_objects(cases[1] + cases[2])


def test_placement_map_with_friction(finger, tmp_path):
    """`placement_map(..., mu=)` closes every point with Coulomb friction, as one closing would."""
    grid = PlacementGrid(0.06, np.array([0.02, 0.045]), np.array([0.0005, 0.011]))
    points = placement_map(finger, grid, TENDON_N, tmp_path, workers=1, progress=False, mu=0.8)
    assert (tmp_path / "placement_D60mm_mu0.8.json").exists()
    for point in points:
        # The map's closings: SWEEP_STEPS corrected steps, not refined.
        expected = QuasistaticSolver([Cylinder(0.06, point.center_m)],
                                     QuasistaticParameters(mu=0.8, steps=SWEEP_STEPS, tolerance=None)).close(TENDON_N)
        assert point.contacts == expected.contact_links
        np.testing.assert_allclose(point.forces_N, list(expected.forces_by_link().values()), atol=1e-9)


@pytest.mark.parametrize(
    "parameters, message",
    [
        (dict(mu=-0.1), "mu"),
        (dict(mu=math.nan), "mu"),
        (dict(eta_m=-0.001), "eta"),
        (dict(eta_m=math.nan), "eta"),
        (dict(steps=0), "steps must be an integer >= 1"),
        (dict(drive="position"), "unknown drive"),
        (dict(stall_N=0.0), "stall"),
    ],
)
def test_bad_parameters(parameters, message):
    with pytest.raises(InputError, match=message):
        QuasistaticParameters(**parameters)


def test_bad_closings(cases):
    solver = QuasistaticSolver(cases[2], QuasistaticParameters(mu=0.5, max_rest_programs=1))
    with pytest.raises(SolverError, match="never comes to rest"):
        solver.close(TENDON_N)
    with pytest.raises(InputError, match="tendon"):
        solver.close(-1.0)

    class FailingSolver:
        """Stands in for a solver that fails every program."""

        def Solve(self, *args):
            return MathematicalProgramResult()

        def solver_id(self):
            return QuasistaticSolver(cases[1])._core._solver.solver_id()

    # Frictionless, so that every step is a program (a frictional closing solves programs only where
    # the exact steps between events do not decide the modes).
    solver = QuasistaticSolver(cases[2], QuasistaticParameters(mu=0.0))
    solver._core._solver = FailingSolver()
    with pytest.raises(SolverError, match=r"step 1/40 \(tendon 0.125 N\)"):
        solver.close(TENDON_N)


def test_equilibrium_command(capsys, cases):
    """`equilibrium --friction cone --mu` returns the Coulomb closing with per-contact modes and the check."""
    cylinder = cases[2][0]
    argv = ["equilibrium", "--diameter", str(cylinder.diameter_m), "--center",
            f"{cylinder.center_m[0]},{cylinder.center_m[1]}", "--friction", "cone", "--mu", "0.5"]
    assert main([*argv, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["friction"] == "coulomb"
    assert {"normal_force_N", "tangential_force_N", "rolling_moment_Nm", "mode"} <= set(data["contacts"][0])
    assert set(data["largest_violation"]) == {"N", "N m", "m"}
    for bad in (["--mu", "-1"], ["--mu", "nan"], ["--eta", "-0.001"], ["--tendon-steps", "0"]):
        assert main([*argv, *bad]) == 2
        assert capsys.readouterr().err.count("\n") == 1
