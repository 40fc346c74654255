"""The default frictional closing against an independent, converged Coulomb closing.

The reference (`coulomb_reference`, in this folder) imports nothing from drake_hand: it reads the
finger from its model files and closes it with penalty contact and an elasto-plastic tangential
spring (return mapping), Newton per tendon step, events located by step halving. Here it is first
checked on its own (its model reading, its torques against the gradient of its contact potential,
Coulomb's law and no creep at rest, convergence in step and stiffness), then the library's
default closing is compared with it on placements of the default finger where one, two and three
links touch and contacts slide on their cone's edge at rest.

Tolerance: every force (normal and tangential, every contact) within 2 % of the case's largest
force, the same loaded links. The reference's own error is below 1e-4 of the largest force
(`test_reference_is_converged`), so the 2 % is the closing's.

`python tests/test_friction_convergence.py` prints the per-case table (reference forces, errors of
the default closing and of fixed 40- and 400-step ramps).
"""

from __future__ import annotations

import functools
import math
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from coulomb_reference import MODELS_DIR, ReferenceClosing, read_finger

# name: (diameter_m, centre (x, y) m in the finger base frame, mu, tendon_N). What the reference
# finds at rest on the default finger (contact: f_n, f_t in N; "slides" = on the cone's edge with
# slip in the last step):
CASES = {
    # {7}: 0.446, 0.134 slides (13.1 mm along the 20 mm distal link).
    "one_distal_sliding": (0.050, (0.030, 0.055), 0.3, 5.0),
    # {6, 7}: 0.331, -0.066 slides and 0.275, 0.055 slides.
    "two_middle_distal_sliding": (0.065, (0.035, 0.040), 0.2, 5.0),
    # {6, 7}: 0.239, -0.072 slides and 0.245, +0.073 slides: a small cylinder wedged between the
    # middle and distal phalanges, the two contacts sliding apart (mid-link: 5.9 and 7.1 mm).
    "two_wedged_sliding_apart": (0.030, (0.030, 0.045), 0.3, 5.0),
    # {3, 7}: 0.710, 0.172 sticks (at 0.81 of its cone) and 0.163, 0.049 slides.
    "two_proximal_sticks_distal_slides": (0.065, (0.010, 0.0425), 0.3, 5.0),
    # {4, 5}: 0.411, -0.206 slides (2.0 mm along link 4) and 0.331, -0.001 sticks (0.01 of its cone).
    "two_proximal_slides_middle_sticks": (0.030, (0.030, 0.025), 0.5, 5.0),
    # {3, 5, 7}: 0.148, -0.035 sticks (0.48 of its cone), 0.174, -0.087 slides, 0.351, 0.175 slides.
    "three_contacts": (0.080, (0.020, 0.050), 0.5, 5.0),
    # {6, 7}: 0.044, -0.022 slides (a light middle contact, 1.9 mm past the joint) and 0.400,
    # 0.200 slides. Slow: its reference takes ~4,000 Newton iterations (5-13 s).
    "two_light_middle_sliding": (0.065, (0.000, 0.0525), 0.5, 5.0),
}
SLOW_CASES = {"two_light_middle_sliding"}
# Reference steps: 250 equal tendon steps plus the halvings at events (measured: 125 steps, or
# 500 steps with doubled stiffness, change no force by more than 1e-4 of the largest).
REFERENCE_STEPS = 250
CLOSING_TOLERANCE = 0.02  # of the largest force
CONVERGED = 1e-4  # of the largest force: the reference's own error bound


def cases(quick: set[str] | None = None) -> list:
    """The case names for parametrize: those in SLOW_CASES (or, given ``quick``, all others) slow."""
    slow = SLOW_CASES if quick is None else set(CASES) - quick
    return [pytest.param(name, marks=pytest.mark.slow) if name in slow else name for name in CASES]


@functools.cache
def finger():
    return read_finger()


@functools.cache
def reference(name: str, steps: int = REFERENCE_STEPS, stiffness_N_per_m: float = 1e8, hold_steps: int = 50):
    diameter, center, mu, tendon = CASES[name]
    dut = ReferenceClosing(finger(), [(diameter, center)], mu, normal_stiffness_N_per_m=stiffness_N_per_m,
                           tangential_stiffness_N_per_m=stiffness_N_per_m)
    return dut.close(tendon, steps=steps, hold_steps=hold_steps)


@functools.cache
def closing(name: str, steps: int | None = None):
    """The library's closing: default parameters but mu, or a fixed ramp of ``steps`` (no refinement)."""
    from drake_hand.physics.geometry.objects import Cylinder
    from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver

    diameter, center, mu, tendon = CASES[name]
    parameters = (QuasistaticParameters(mu=mu) if steps is None else
                  QuasistaticParameters(mu=mu, steps=steps, tolerance=None))
    return QuasistaticSolver([Cylinder(diameter, center)], parameters).close(tendon)


def largest_force_N(result) -> float:
    return max(max(abs(c.normal_force_N), abs(c.tangential_force_N)) for c in result.contacts)


def force_errors_N(result, expected) -> dict[int, tuple[float, float]]:
    """|f_n - f_n,ref|, |f_t - f_t,ref| per link of the reference (inf where the closing has none)."""
    by_link = {c.link: c for c in result.contacts if getattr(c, "mode", None) != "separated"}
    errors = {}
    for c in expected.contacts:
        other = by_link.get(c.link)
        errors[c.link] = ((math.inf, math.inf) if other is None else
                          (abs(other.normal_force_N - c.normal_force_N),
                           abs(other.tangential_force_N - c.tangential_force_N)))
    return errors


# -- the reference on its own ------------------------------------------------------------------------

def test_reference_reads_the_model_files():
    """Link lengths (joint poses, tip frame) and capsule radii (tendon YAML) against the SDF's own
    collision capsules, a second place in the files that holds the same numbers."""
    dut = finger()
    model = ET.parse(MODELS_DIR / "finger.sdf").getroot().find("model")
    for j in range(dut.num_links):
        capsule = model.find(f"link[@name='link_{j + 1}']/collision/geometry/capsule")
        assert float(capsule.find("length").text) == pytest.approx(dut.link_lengths_m[j], abs=1e-12)
        assert float(capsule.find("radius").text) == pytest.approx(dut.surface_offset_m[j], abs=1e-12)
    assert np.all(dut.stiffness_Nm_per_rad > 0) and np.all(dut.lower_rad < dut.upper_rad)
    assert np.all(dut.pulley_radii_m > 0)


def test_reference_torques_are_the_gradient_of_its_contact_potential():
    """On the stick branch (mu large), at q = q_old, the contact torques of (6) are -dV/dq of
    V = k_n/2 min(0, phi)^2 + k_t/2 (u_old + u)^2, u the tangential displacement (4) from q_old
    (exact there: d u / d q is t . J of the material point). Central differences of the scalar V
    check the moment arms, signs and tangents of the torque assembly."""
    rng = np.random.default_rng(7)
    dut_finger = finger()
    n = dut_finger.num_links
    for _ in range(3):
        q_old = np.array([0.3, 0.02, 0.02, 0.02, 0.5, 0.03, 0.6]) + 0.1 * rng.standard_normal(n)
        # Cylinders pressing links 7 and 3 by a few micrometres at random points of their faces.
        axes, origins = ReferenceClosing(dut_finger, [], 10.0)._chain(q_old[None])
        cylinders = []
        for link, depth in ((7, 2e-6), (3, 1e-6)):
            j = link - 1
            point = origins[0, j] + rng.uniform(0.2, 0.8) * dut_finger.link_lengths_m[j] * axes[0, j]
            radius = 0.02
            center = point + 1j * axes[0, j] * (dut_finger.surface_offset_m[j] + radius - depth)
            cylinders.append((2 * radius, (center.real, center.imag)))
        dut = ReferenceClosing(dut_finger, cylinders, 10.0, normal_stiffness_N_per_m=1e5,
                               tangential_stiffness_N_per_m=3e4)
        u_old = np.zeros((n, 2))
        u_old[6, 0], u_old[2, 1] = rng.choice([-1.0, 1.0], size=2) * rng.uniform(1e-6, 3e-6, size=2)

        def potential(q, dut=dut, q_old=q_old, u_old=u_old):
            gap, normal, point, _, p_local, _ = dut._geometry(q[None])
            du = (np.conj(-1j * normal) * (point - dut._material_point(q_old, p_local))).real
            return 0.5 * dut.k_n * np.sum(np.minimum(0.0, gap) ** 2) + 0.5 * dut.k_t * np.sum(
                np.where(gap < 0, (u_old + du) ** 2, 0.0))

        tau, state = dut._torques(q_old[None], 0.0, q_old, u_old)
        assert state["active"][0, 6, 0] and state["active"][0, 2, 1] and not state["slipping"].any()
        assert np.all(np.abs(state["f_t"][0, [6, 2], [0, 1]]) > 0.01)
        contact = tau[0] + dut_finger.stiffness_Nm_per_rad * (q_old - dut_finger.spring_reference_rad)
        h = 1e-8
        gradient = np.array([(potential(q_old + h * e) - potential(q_old - h * e)) / (2 * h) for e in np.eye(n)])
        # O(h^2) truncation of the central differences is ~1e-10 relative; round-off of V (~1e-7 J)
        # over 2h is ~1e-15 N m.
        np.testing.assert_allclose(contact, -gradient, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("name", cases())
def test_reference_rest_state_is_coulomb_and_does_not_creep(name):
    """At rest: the torques balance, |f_t| <= mu f_n, a contact that slid is on its cone's edge,
    no joint at a limit; 50 more steps at the final tension move no force (an elasto-plastic
    spring holds: nothing creeps)."""
    result = reference(name)
    mu = CASES[name][2]
    assert result.residual_Nm < 1e-8
    assert not result.at_limit
    assert result.contacts
    for contact in result.contacts:
        assert contact.normal_force_N > 0
        assert abs(contact.tangential_force_N) <= mu * contact.normal_force_N * (1 + 1e-9)
        if contact.slipping:
            assert abs(contact.tangential_force_N) == pytest.approx(mu * contact.normal_force_N, rel=1e-6)
    held = {c.link: (c.normal_force_N, c.tangential_force_N) for c in result.contacts}
    ramp_end = {c.link: (c.normal_force_N, c.tangential_force_N) for c in result.ramp_end_contacts}
    assert held.keys() == ramp_end.keys()
    for link in held:
        np.testing.assert_allclose(held[link], ramp_end[link], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", cases(quick={"two_middle_distal_sliding"}))
def test_reference_is_converged(name):
    """Halving the tendon step and doubling k_n, k_t together change every force by less than
    1e-4 of the largest force, with the same contacts (measured: 1e-7 to 8e-5)."""
    coarse = reference(name)
    fine = reference(name, steps=2 * REFERENCE_STEPS, stiffness_N_per_m=2e8)
    assert [c.link for c in fine.contacts] == [c.link for c in coarse.contacts]
    largest = largest_force_N(fine)
    for link, (normal, tangential) in force_errors_N(coarse, fine).items():
        assert normal < CONVERGED * largest and tangential < CONVERGED * largest, (link, normal, tangential)


# -- the library's default closing against it -------------------------------------------------------------

@pytest.mark.parametrize("name", cases())
def test_default_closing_matches_the_reference(name):
    """Same loaded links; every normal and tangential force within 2 % of the largest force."""
    expected = reference(name)
    result = closing(name)
    assert sorted(c.link for c in result.contacts if c.mode != "separated") == [c.link for c in expected.contacts]
    largest = largest_force_N(expected)
    for link, (normal, tangential) in force_errors_N(result, expected).items():
        assert normal <= CLOSING_TOLERANCE * largest, f"link {link}: f_n off by {normal:.4f} N of {largest:.4f} N"
        assert tangential <= CLOSING_TOLERANCE * largest, \
            f"link {link}: f_t off by {tangential:.4f} N of {largest:.4f} N"


# Every force of the exact steps between events within this fraction of the largest force of the
# reference at 1 to 40 increments (measured: at most 1.7e-4; a program per step is first order,
# 2-14 % at 40 steps on the benchmark closing).
EVENT_CLOSING_TOLERANCE = 1e-3


@pytest.mark.parametrize("steps", [1, 4, 16, 40])
@pytest.mark.parametrize("name", cases())
def test_exact_steps_do_not_depend_on_the_increments(name, steps):
    """Fixed ramps of 1 to 40 increments (events located, the sticking slip undone, a program deciding
    the modes after an event over a small part of its increment) give the reference's forces and links."""
    expected = reference(name)
    result = closing(name, steps)
    assert sorted(c.link for c in result.contacts) == [c.link for c in expected.contacts]
    largest = largest_force_N(expected)
    for link, (normal, tangential) in force_errors_N(result, expected).items():
        assert max(normal, tangential) <= EVENT_CLOSING_TOLERANCE * largest, (link, normal, tangential)


@pytest.mark.parametrize("name", ["two_proximal_slides_middle_sticks", "three_contacts"])
def test_refined_runs_start_at_the_first_program(name):
    """The default refinement repeats a closing only from the increment of its first program (the exact
    steps before it do not depend on the increments): its rest forces are those of a whole fixed ramp of
    as many increments, within EVENT_CLOSING_TOLERANCE of the largest force, the same links."""
    result = closing(name)
    assert result.programs > 0 and result.converged and result.error_estimate_N > 0
    whole = closing(name, result.steps)
    assert sorted(c.link for c in result.contacts) == sorted(c.link for c in whole.contacts)
    largest = largest_force_N(whole)
    for link, (normal, tangential) in force_errors_N(result, whole).items():
        assert max(normal, tangential) <= EVENT_CLOSING_TOLERANCE * largest, (link, normal, tangential)


# A closing whose ramp steps overshoot: the distal link alone, sliding at mu 0.8 (the reference: 0.6368,
# +0.5095 slides). Link 6 comes within a few micrometres of the cylinder while the distal contact slides,
# and the correction of an overshooting step drives it into the cylinder, where it pulls. Measured: fixed
# ramps of 1, 2, 8, 16, 32, 40 and 128 increments give the reference's forces; 4, 64 and 256 increments end
# sticking, 8-30 % off (their steps grow until a program at rest decides), so the default refines.
GRAZING = (0.07319456301052157, (0.04848984515501918, 0.050786426681357286), 0.8, 5.0)


def test_a_pair_the_correction_drives_in_is_taken_up_to_its_contact():
    """The default closing and a fixed ramp of 16 increments (which took a program at rest and stuck, 29 % off,
    before such a correction was taken up to the grazing pair's contact) against the reference."""
    from drake_hand.physics.geometry.objects import Cylinder
    from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver

    diameter, center, mu, tendon = GRAZING
    expected = ReferenceClosing(finger(), [(diameter, center)], mu, normal_stiffness_N_per_m=1e8,
                                tangential_stiffness_N_per_m=1e8).close(tendon, steps=REFERENCE_STEPS, hold_steps=50)
    assert [c.link for c in expected.contacts] == [7] and expected.contacts[0].slipping
    largest = largest_force_N(expected)
    for parameters, tolerance in ((QuasistaticParameters(mu=mu), CLOSING_TOLERANCE),
                                  (QuasistaticParameters(mu=mu, steps=16, tolerance=None), EVENT_CLOSING_TOLERANCE)):
        result = QuasistaticSolver([Cylinder(diameter, center)], parameters).close(tendon)
        assert [c.link for c in result.contacts] == [7] and result.contacts[0].mode == "sliding"
        for link, (normal, tangential) in force_errors_N(result, expected).items():
            assert max(normal, tangential) <= tolerance * largest, (link, normal, tangential)


@pytest.mark.parametrize("name", cases())
def test_default_closing_reports_sliding_contacts(name):
    """A contact the reference has sliding at rest (on its cone's edge, slip in the last step) is
    ``sliding``; one inside its cone (|f_t| < 0.9 mu f_n there) is ``sticking``."""
    expected = reference(name)
    mu = CASES[name][2]
    modes = {c.link: c.mode for c in closing(name).contacts}
    for contact in expected.contacts:
        if contact.slipping:
            assert modes.get(contact.link) == "sliding", (contact.link, modes)
        elif abs(contact.tangential_force_N) < 0.9 * mu * contact.normal_force_N:
            assert modes.get(contact.link) == "sticking", (contact.link, modes)


def main() -> None:
    """Prints, per case, the reference's forces and the errors of the default closing and fixed ramps."""
    for name, (diameter, center, mu, tendon) in CASES.items():
        started = time.perf_counter()
        expected = reference(name)
        seconds = time.perf_counter() - started
        largest = largest_force_N(expected)
        print(f"{name}: D {diameter * 1e3:g} mm at ({center[0] * 1e3:g}, {center[1] * 1e3:g}) mm, mu {mu}, "
              f"T {tendon} N; reference {expected.steps} steps, {expected.events} events, "
              f"{expected.loose_steps} loose, {seconds:.1f} s")
        for c in expected.contacts:
            cone = abs(c.tangential_force_N) / (mu * c.normal_force_N)
            state = "slides on its cone's edge" if c.slipping else f"sticks at {cone:.2f} of its cone"
            print(f"  link {c.link}: f_n {c.normal_force_N:.4f} N, f_t {c.tangential_force_N:+.4f} N ({state}), "
                  f"{c.along_link_m * 1e3:.2f} mm along the link")
        for label, steps in (("default", None), ("40 steps", 40), ("400 steps", 400)):
            started = time.perf_counter()
            result = closing(name, steps)
            seconds = time.perf_counter() - started
            errors = force_errors_N(result, expected)
            worst = max(max(pair) for pair in errors.values())
            found = ", ".join(f"{c.link}: {c.normal_force_N:.4f}/{c.tangential_force_N:+.4f} {c.mode}"
                              for c in result.contacts)
            print(f"  {label}: error {100 * worst / largest:.2f} % of {largest:.4f} N ({seconds:.2f} s); {found}")


if __name__ == "__main__":
    main()
