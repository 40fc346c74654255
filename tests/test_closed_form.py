"""The closed form (Eq. (1)-(11)) against independent computations: the literal sums of Eq. (8),
vector geometry, virtual power, and the dense reference solve of conftest.py."""

import numpy as np
import pytest
from conftest import (
    ROTATE_90,
    THREE_CONTACT_SETS,
    free_closing_q,
    reference_applied_torques,
    reference_forces,
    reference_jacobian,
    reference_pose,
)

from drake_hand.errors import ContactSetError, InputError, SingularConfigurationError
from drake_hand.physics.statics.closed_form import (
    active_joints,
    applied_torques,
    contact_forces,
    contact_jacobian,
    input_torques,
    jacobian_terms,
    transmission_matrix,
)

E = ROTATE_90


def forward_kinematics(q, lengths, contact_x, contact_y):
    """Joint origins O_k, link axes x_j, y_j and contact points C_j (conftest's plain loop)."""
    origins, x_axes = reference_pose(q, lengths)
    y_axes = x_axes @ E.T
    contacts = origins + np.asarray(contact_x)[:, None] * x_axes + np.asarray(contact_y)[:, None] * y_axes
    return origins, x_axes, y_axes, contacts


def random_case(rng, finger):
    q = rng.uniform(-0.3, 1.6, finger.num_links)
    fraction = rng.uniform(0.05, 0.95, finger.num_links)
    return q, fraction * finger.link_lengths_m


def eq8_literal(q, lengths, contact_x, j, k):
    """r_kj^T x_j and r_kj^T y_j (axis contact) as Eq. (8) writes them, 0-based j, k <= j."""
    cos_sum = sum(lengths[m] * np.cos(np.sum(q[m + 1 : j + 1])) for m in range(k, j))
    sin_sum = sum(lengths[m] * np.sin(np.sum(q[m + 1 : j + 1])) for m in range(k, j))
    return contact_x[j] + cos_sum, -sin_sum


def test_eq8_equals_literal_sums_and_vector_geometry(finger, rng):
    """J1, J2 equal Eq. (8)'s sums and r_kj^T x_j, r_kj^T y_j from positions, rtol 1e-12."""
    for _ in range(20):
        q, contact_x = random_case(rng, finger)
        contact_y = rng.uniform(0, 0.005, finger.num_links)
        J1, J2, J3 = jacobian_terms(q, finger.link_lengths_m, contact_x, contact_y)
        origins, x_axes, y_axes, points = forward_kinematics(q, finger.link_lengths_m, contact_x, contact_y)
        for j in range(finger.num_links):
            for k in range(finger.num_links):
                r_kj = points[j] - origins[k]
                expected = (r_kj @ x_axes[j], r_kj @ y_axes[j], 1.0) if k <= j else (0.0, 0.0, 0.0)
                # rtol 1e-12: both are a few products of O(1e-2) m lengths; only rounding separates them.
                np.testing.assert_allclose([J1[j, k], J2[j, k], J3[j, k]], expected, rtol=1e-12, atol=1e-15)
                if k <= j:
                    x_literal, y_literal = eq8_literal(q, finger.link_lengths_m, contact_x, j, k)
                    np.testing.assert_allclose([J1[j, k], J2[j, k] - contact_y[j]], [x_literal, y_literal],
                                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("reduction", ["elastic", "contact"])
def test_back_substitution_equals_dense_solve(finger, rng, reduction):
    """The closed form's O(|S|) back substitution equals a dense solve of J[S, A]^T f = tau_A (Eq. (6))
    with J, tau and A built independently (conftest's reference)."""
    q = rng.uniform(-0.2, 1.5, (50, 7))
    for contacts in THREE_CONTACT_SETS + [tuple(range(1, 8)), (3,), (6, 7)]:
        fraction = rng.uniform(0.1, 0.9, (50, len(contacts)))
        result = contact_forces(finger, q, contacts, 4.0, contact_at=fraction, mu=0.2, eta=2e-3,
                                reduction=reduction, on_surface=True)
        expected = np.array([reference_forces(finger, q[i], contacts, 4.0, contact_at=fraction[i], mu=0.2,
                                              eta=2e-3, reduction=reduction, on_surface=True) for i in range(50)])
        # rtol 1e-9: rounding amplified by cond(J[S, A]) at random configurations (up to ~1e4 here); a
        # wrong kept joint, row, sign or tendon term changes the forces at O(1).
        np.testing.assert_allclose(result.normal_N, expected, rtol=1e-9, atol=1e-12)


def test_virtual_power_identity_from_eq2_and_eq5(finger, rng):
    """sum_j zeta_j o xi_j (Eq. (2), (5)) = f^T J qdot, and = M^T omega_a at the Eq. (9) solution."""
    mu, eta = 0.15, 0.002
    for _ in range(10):
        q, contact_x = random_case(rng, finger)
        fraction = contact_x / finger.link_lengths_m
        qdot = rng.normal(size=finger.num_links)
        f = rng.normal(size=finger.num_links)
        origins, x_axes, y_axes, points = forward_kinematics(q, finger.link_lengths_m, contact_x, np.zeros(7))
        power = 0.0
        for j in range(finger.num_links):
            # Eq. (2): twist of contact j, point velocity sum_k qdot_k E r_kj, in frame j.
            w = np.sum(qdot[: j + 1])
            v = sum(qdot[k] * (E @ (points[j] - origins[k])) for k in range(j + 1))
            xi = np.array([w, v @ x_axes[j], v @ y_axes[j]])
            # Eq. (5): zeta = f (mu x* + y* + eta z*) = [f_t, f, tau]; reciprocal product.
            f_t, f_n, tau = mu * f[j], f[j], eta * f[j]
            power += f_t * xi[1] + f_n * xi[2] + tau * xi[0]
        J = contact_jacobian(q, finger.link_lengths_m, contact_x, mu=mu, eta=eta)
        assert power == pytest.approx(f @ J @ qdot, rel=1e-12)  # same sums in another order: rounding only

        # At the Eq. (9) solution the input power M^T omega_a equals the contact power.
        result = contact_forces(finger, q, range(1, 8), 4.0, contact_at=fraction, mu=mu, eta=eta)
        M = input_torques(finger, q, 4.0)
        omega_a = transmission_matrix(finger.pulley_radii_m) @ qdot
        # rel 1e-10: the forces come from a 7x7 solve (cond ~1e3); a wrong T* breaks this at O(1).
        assert M @ omega_a == pytest.approx(result.normal_N @ J @ qdot, rel=1e-10)


def test_transmission_reproduces_actuator_rate(finger, rng):
    """omega_a = T* qdot: the actuator turns by the tendon excursion over r_1; T T* = I."""
    T_star = transmission_matrix(finger.pulley_radii_m)
    qdot = rng.normal(size=7)
    # The tendon is wound on every pulley: its length rate is sum_i r_i qdot_i.
    tendon_rate = np.dot(finger.pulley_radii_m, qdot)
    np.testing.assert_allclose(T_star @ qdot, np.concatenate([[tendon_rate / finger.pulley_radii_m[0]], qdot]),
                               rtol=1e-14)  # one division and one dot product: rounding only
    T = np.hstack([np.zeros((7, 1)), np.eye(7)])  # qdot = T omega_a
    np.testing.assert_allclose(T @ T_star, np.eye(7), atol=0)  # entries 0 and 1 only: exact


def test_joint_torques_are_tendon_plus_springs(finger, rng):
    """T*^T M = T r + M_spring exactly (Eq. (10)-(11))."""
    q = rng.uniform(0, 1, 7)
    expected = 3.0 * finger.pulley_radii_m - finger.stiffness_Nm_per_rad * (q - finger.spring_reference_rad)
    # rtol 1e-13: T*^T M sums two terms per joint where the formula has one; a wrong pulley, sign or
    # spring reference is O(1).
    np.testing.assert_allclose(applied_torques(finger, q, 3.0), expected, rtol=1e-13, atol=1e-16)


def test_free_closing_balances_every_joint(finger, statics):
    """q_i = q0_i + T r_i / k_i makes the Drake plant's springs cancel the tendon at every joint."""
    for tendon in (0.5, 3.5, 5.0):
        q_free = finger.free_closing_angles(tendon)
        # rtol 1e-7 (numpy's default): one division; a missing q0 or r/k inverted is O(1) off.
        np.testing.assert_allclose(q_free, free_closing_q(finger, tendon))
        # atol 1e-15 N m: T r ~ 1e-2 N m cancels against k q to rounding; any wrong term is >= 1e-4.
        np.testing.assert_allclose(statics.applied_torques(q_free, tendon), 0.0, atol=1e-15)
        np.testing.assert_allclose(applied_torques(finger, q_free, tendon), 0.0, atol=1e-15)


def test_reduction_rules(finger):
    for a, b, c in THREE_CONTACT_SETS:
        assert active_joints(finger, (a, b, c), "elastic") == (1, 5, 7)
        assert active_joints(finger, (c, a, b), "contact") == (a, b, 7)
    assert active_joints(finger, (3,), "elastic") == (1,)
    assert active_joints(finger, (6, 7), "elastic") == (5, 7)
    assert active_joints(finger, range(1, 8), "elastic") == tuple(range(1, 8))
    assert active_joints(finger, (2, 6), (1, 5)) == (1, 5)
    with pytest.raises(ContactSetError, match="proximal phalanx has contacts on links \\[2, 3\\]"):
        active_joints(finger, (2, 3, 7), "elastic")
    with pytest.raises(ContactSetError, match="exactly 2 active joints"):
        active_joints(finger, (2, 6), (1, 5, 7))
    with pytest.raises(ContactSetError, match="unknown link"):
        active_joints(finger, (0, 6), "contact")
    with pytest.raises(InputError, match="unknown reduction"):
        active_joints(finger, (2, 6), "least-squares")


def test_single_contact_contact_rule_is_tau_over_lx(finger, rng):
    """Under 'contact', a single contact on link j gives f_j = tau_j / l_j^x (the Sec. 4.1 structure)."""
    q = rng.uniform(0, 0.5, 7)
    tau = reference_applied_torques(finger, q, 5.0)
    for j in range(1, 8):
        f = contact_forces(finger, q, (j,), 5.0, reduction="contact").normal_N[0]
        # rel 1e-12: one division; a lever other than l_j^x or another joint's torque is O(1) off.
        assert f == pytest.approx(tau[j - 1] / (0.5 * finger.link_lengths_m[j - 1]), rel=1e-12)


def test_elastic_sign_does_not_depend_on_proximal_link(finger, rng):
    """Under 'elastic' the stability of {a, b, 7} cannot depend on a (J[a, 1] > 0 only scales f_a)."""
    q = rng.uniform(0, 1.5, (500, 7))
    q[:, [1, 2, 3, 5]] = rng.uniform(0, 0.1, (500, 4))
    for b in (5, 6):
        stable = [contact_forces(finger, q, (a, b, 7), 4.0).stable for a in (1, 2, 3, 4)]
        for other in stable[1:]:
            np.testing.assert_array_equal(stable[0], other)
    # Why: A = {1, 5, 7} makes J[S, A] lower triangular and f_a = (tau_1 - ...)/J[a, 1], where the
    # numerator does not involve a and the lever J[a, 1] is positive in this range (reference geometry).
    for a in (1, 2, 3, 4):
        levers = [reference_jacobian(q_i, finger.link_lengths_m, (a,), [0.5 * finger.link_lengths_m[a - 1]],
                                     [0.0])[0, 0] for q_i in q[:50]]
        assert min(levers) > 0


def test_batch_equals_reference_at_every_index(finger, rng):
    """Batched inputs (configurations, positions, tensions) give the reference forces index by index."""
    q = rng.uniform(-0.2, 1.4, (6, 5, 7))
    fraction = rng.uniform(0.1, 0.9, (6, 5, 3))
    tendon = rng.uniform(0, 5, (6, 5))
    for reduction in ("elastic", "contact", (1, 2, 7)):
        batch = contact_forces(finger, q, (2, 6, 7), tendon, contact_at=fraction, mu=0.1, eta=1e-3,
                               reduction=reduction, singular="nan")
        for index in np.ndindex(6, 5):
            expected = reference_forces(finger, q[index], (2, 6, 7), tendon[index], contact_at=fraction[index],
                                        mu=0.1, eta=1e-3, reduction=reduction)
            # rtol 1e-9 as in the dense-solve test: rounding times cond(J[S, A]); a batch axis mixed up
            # with another (a tension or position of the wrong index) is O(1) off.
            np.testing.assert_allclose(batch.normal_N[index], expected, rtol=1e-9, atol=1e-12)


def test_large_batch_blocks_equal_reference(finger, rng):
    """Batches beyond one cache block (closed_form.BLOCK): the forces at and around every block
    boundary equal the reference, so no block is shifted or left stale."""
    from drake_hand.physics.statics.closed_form import BLOCK

    q = rng.uniform(-0.2, 1.4, (2 * BLOCK + 100, 7))
    tendon = rng.uniform(1, 5, len(q))
    whole = contact_forces(finger, q, (2, 6, 7), tendon, contact_at=[0.3, 0.5, 0.7], singular="nan")
    boundaries = [0, 1, BLOCK - 1, BLOCK, BLOCK + 1, 2 * BLOCK - 1, 2 * BLOCK, len(q) - 1]
    for i in [*boundaries, *rng.integers(0, len(q), 12)]:
        if whole.singular[i]:
            continue
        expected = reference_forces(finger, q[i], (2, 6, 7), tendon[i], contact_at=[0.3, 0.5, 0.7])
        np.testing.assert_allclose(whole.normal_N[i], expected, rtol=1e-9, atol=1e-12)  # as above


def test_general_solve_matches_reference(finger, rng):
    """A non-triangular explicit reduction (S = {3, 4}, A = {1, 2}) against the dense reference."""
    q = rng.uniform(0, 1, 7)
    result = contact_forces(finger, q, (3, 4), 2.0, reduction=(1, 2))
    expected = reference_forces(finger, q, (3, 4), 2.0, reduction=(1, 2))
    np.testing.assert_allclose(result.normal_N, expected, rtol=1e-12)  # a 2x2 solve: rounding only


def test_error_paths(finger):
    q = np.full(7, 0.2)
    with pytest.raises(ContactSetError, match="at its own joint"):
        contact_forces(finger, q, (2,), 5.0, contact_at=0.0)
    with pytest.raises(ContactSetError, match="the next joint"):
        contact_forces(finger, q, (2,), 5.0, contact_at=1.0)
    contact_forces(finger, q, (7,), 5.0, contact_at=1.0)  # the fingertip is fine
    with pytest.raises(InputError, match="NaN"):
        contact_forces(finger, np.full(7, np.nan), (2,), 5.0)
    with pytest.raises(InputError, match="tendon cannot push"):
        contact_forces(finger, q, (2,), -1.0)
    with pytest.raises(InputError, match="mu must be"):
        contact_forces(finger, q, (2,), 1.0, mu=np.nan)
    with pytest.raises(InputError, match="2 contact positions given for 3"):
        contact_forces(finger, q, (2, 6, 7), 1.0, contact_at=[0.5, 0.5])
    with pytest.raises(SingularConfigurationError, match="distal to every remaining contact"):
        contact_forces(finger, q, (2, 3), 1.0, reduction=(1, 5))
    # J[2, 1] = l_2/2 + l_1 cos(q_2) = 0: the normal at mid-link 2 passes through O_1.
    q_singular = np.zeros(7)
    q_singular[1] = np.arccos(-0.5 * finger.link_lengths_m[1] / finger.link_lengths_m[0])
    with pytest.raises(SingularConfigurationError, match="singular at q"):
        contact_forces(finger, q_singular, (2,), 1.0)
    marked = contact_forces(finger, np.stack([q, q_singular]), (2,), 1.0, singular="nan")
    np.testing.assert_array_equal(marked.singular, [False, True])
    assert np.isnan(marked.normal_N[1, 0]) and not marked.stable[1]
