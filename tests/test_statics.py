"""Drake multibody statics against the closed form: Jacobian rows and contact forces."""

import dataclasses

import numpy as np
import pytest
from conftest import THREE_CONTACT_SETS

from drake_hand.errors import InputError, SingularConfigurationError
from drake_hand.physics.statics.closed_form import contact_forces, contact_jacobian
from drake_hand.physics.statics.drake_statics import DrakeStatics

MU, ETA = 0.12, 0.0015


def sample_configurations(rng, count):
    q = rng.uniform(0.0, 1.4, (count, 7))
    q[:, [1, 2, 3, 5]] = rng.uniform(-0.05, 0.15, (count, 4))  # PRB joints deflect little
    return q


@pytest.mark.parametrize("on_surface", [False, True])
def test_drake_rows_equal_eq7_eq8(finger, statics, rng, on_surface):
    """J_n + mu J_t + eta J_w from Drake = J1 - mu J2 + eta J3 (Eq. (6)-(8)) to 1e-10."""
    for q in sample_configurations(rng, 20):
        fraction = rng.uniform(0.05, 0.95, 7)
        J_n, J_t, J_w = statics.contact_rows(q, range(1, 8), contact_at=fraction, on_surface=on_surface)
        offset = finger.contact_surface_offset_m if on_surface else 0.0
        J = contact_jacobian(q, finger.link_lengths_m, fraction * finger.link_lengths_m,
                             mu=MU, eta=ETA, contact_y_m=offset)
        np.testing.assert_allclose(J_n + MU * J_t + ETA * J_w, J, rtol=0, atol=1e-10)


@pytest.mark.parametrize("reduction", ["elastic", "contact"])
@pytest.mark.parametrize("contacts", THREE_CONTACT_SETS + [tuple(range(1, 8))])
def test_closed_form_equals_drake_statics(finger, statics, rng, contacts, reduction):
    """Forces of both models agree for every three-contact set and the all-links set."""
    for q in sample_configurations(rng, 5):
        fraction = rng.uniform(0.1, 0.9, len(contacts))
        for on_surface in (False, True):
            closed = contact_forces(finger, q, contacts, 4.5, contact_at=fraction, mu=MU, eta=ETA,
                                    reduction=reduction, on_surface=on_surface)
            drake = statics.solve(q, contacts, 4.5, contact_at=fraction, mu=MU, eta=ETA,
                                  reduction=reduction, on_surface=on_surface)
            assert drake.active_joints == closed.active_joints
            # Both solve the same well-conditioned 3x3 (7x7) system: round-off level.
            np.testing.assert_allclose(drake.normal_N, closed.normal_N, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(drake.tangential_N, closed.tangential_N, rtol=1e-9, atol=1e-12)
            assert drake.stable == bool(closed.stable)


def test_locked_joint_torques_close_the_balance(finger, statics, rng):
    """The locked joints' constraint torques are what the kept equations leave over."""
    q = sample_configurations(rng, 1)[0]
    result = statics.solve(q, (2, 6, 7), 5.0)
    J_n, _, _ = statics.contact_rows(q, (2, 6, 7))
    residual = J_n.T @ result.normal_N - statics.applied_torques(q, 5.0)
    for joint, torque in result.locked_torques_Nm.items():
        assert residual[joint - 1] == pytest.approx(torque, abs=1e-12)
    for joint in result.active_joints:
        assert residual[joint - 1] == pytest.approx(0.0, abs=1e-12)


def test_cone_without_friction_is_the_fixed_solution(statics, rng):
    """With mu = eta = 0 the cone LP has one feasible force: the fixed-ratio one."""
    for q in sample_configurations(rng, 10):
        fixed = statics.solve(q, (2, 6, 7), 5.0)
        cone = statics.solve(q, (2, 6, 7), 5.0, friction="cone")
        # The LP solver's tolerance (CLP primal tolerance ~1e-7).
        assert cone.margin_N == pytest.approx(fixed.margin_N, abs=1e-7)
        assert cone.stable == fixed.stable


def test_cone_margin_is_at_least_the_fixed_margin_when_stable(finger, statics, rng):
    """A stable fixed-ratio solution lies inside the cones, so the LP can only do better."""
    candidates = sample_configurations(rng, 5000)
    # The closed form only picks the samples; Drake decides below.
    candidates = candidates[contact_forces(finger, candidates, (2, 6, 7), 5.0, mu=MU, eta=ETA).stable][:20]
    checked = 0
    for q in candidates:
        fixed = statics.solve(q, (2, 6, 7), 5.0, mu=MU, eta=ETA)
        assert fixed.stable
        cone = statics.solve(q, (2, 6, 7), 5.0, mu=MU, eta=ETA, friction="cone")
        assert cone.stable
        assert cone.margin_N >= fixed.margin_N - 1e-7
        assert np.all(np.abs(cone.tangential_N) <= MU * cone.normal_N + 1e-7)
        checked += 1
    assert checked == 20, "too few stable samples to test anything"


def test_edited_finger_is_honoured(finger, rng):
    """Stiffness edits reach the plant's spring parameters, so Drake and the closed form still agree."""
    stiffer = dataclasses.replace(finger, stiffness_Nm_per_rad=finger.stiffness_Nm_per_rad * 1.7)
    q = sample_configurations(rng, 1)[0]
    drake = DrakeStatics(stiffer).solve(q, (2, 6, 7), 5.0)
    closed = contact_forces(stiffer, q, (2, 6, 7), 5.0)
    np.testing.assert_allclose(drake.normal_N, closed.normal_N, rtol=1e-9)


def test_statics_errors(statics):
    q = np.zeros(7)
    q[1] = 2 * np.pi / 3
    with pytest.raises(SingularConfigurationError, match="singular"):
        statics.solve(q, (2,), 1.0)
    with pytest.raises(SingularConfigurationError, match="singular"):
        statics.solve(np.full(7, 0.2), (2, 3), 1.0, reduction=(1, 5))
    with pytest.raises(InputError, match="friction model"):
        statics.solve(np.full(7, 0.2), (2,), 1.0, friction="coulomb")
    with pytest.raises(InputError, match="NaN"):
        statics.solve(np.full(7, np.nan), (2,), 1.0)
    with pytest.raises(InputError, match="tendon cannot push"):
        statics.solve(np.full(7, 0.2), (2,), -2.0)


def test_contact_order_does_not_matter(finger, statics):
    """Per-contact positions follow their links whatever order the links are given in."""
    q = np.full(7, 0.3)
    a = statics.solve(q, (2, 6, 7), 5.0, contact_at=[0.2, 0.5, 0.9], mu=[0.1, 0.2, 0.3], reduction="contact")
    b = statics.solve(q, (7, 2, 6), 5.0, contact_at=[0.9, 0.2, 0.5], mu=[0.3, 0.1, 0.2], reduction="contact")
    np.testing.assert_allclose(a.normal_N, b.normal_N, rtol=1e-12)
    c = contact_forces(finger, q, (7, 2, 6), 5.0, contact_at=[0.9, 0.2, 0.5], mu=[0.3, 0.1, 0.2],
                       reduction="contact")
    np.testing.assert_allclose(c.normal_N, a.normal_N, rtol=1e-9)


def test_unbounded_cone_margin_is_infinite(statics):
    """With mu above l_x / d a single contact can squeeze without limit: stable, infinite margin."""
    result = statics.solve(np.full(7, 0.3), (7,), 1.0, mu=3.0, friction="cone", on_surface=True)
    assert result.stable and result.margin_N == np.inf
    bounded = statics.solve(np.full(7, 0.3), (7,), 1.0, mu=2.0, friction="cone", on_surface=True)
    assert np.isfinite(bounded.margin_N)


@pytest.mark.parametrize("contacts", THREE_CONTACT_SETS)
def test_kept_joints_follow_the_phalanx_rule(finger, statics, contacts):
    """The plant-derived reductions equal the rules written out here from the phalanx grouping."""
    first_joint_of_phalanx = {link: members[0] for members in finger.phalanges.values() for link in members}
    assert statics.kept_joints(contacts, "elastic") == tuple(first_joint_of_phalanx[c] for c in contacts)
    assert statics.kept_joints(contacts, "contact") == contacts
    assert statics.kept_joints(tuple(range(1, 8)), "elastic") == tuple(range(1, 8))  # Eq. (9)


def test_comparison_detects_a_wrong_transmission(finger, statics, rng):
    """A closed form whose tendon pulled joint 5 with r6 (a wrong T*) disagrees with the plant.

    The Drake side takes the tendon's generalized force from its own length function, so
    the agreement of the two above is a check of Eq. (10)-(11), not an identity.
    """
    radii = finger.pulley_radii_m.copy()
    radii[4], radii[5] = radii[5], radii[4]
    wrong = dataclasses.replace(finger, pulley_radii_m=radii)
    q = sample_configurations(rng, 1)[0]
    right = statics.solve(q, (2, 5, 7), 5.0).normal_N
    closed = contact_forces(wrong, q, (2, 5, 7), 5.0).normal_N
    assert np.max(np.abs(closed - right) / np.abs(right)) > 1e-2
