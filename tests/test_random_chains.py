"""Property tests over random chains of 2-10 links: closed form vs a Drake plant built in code."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drake_hand.physics.model.finger import Finger
from drake_hand.physics.statics.closed_form import applied_torques, contact_forces, contact_jacobian
from drake_hand.physics.statics.drake_statics import DrakeStatics

# Derandomized: CI sees the same 40 chains every run (a failure is reproducible, never a flake).
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

# Force comparisons left out because the configuration is (nearly) singular, where both methods are
# ill-conditioned. They are counted; if more than this fraction is left out the test checks too little.
MAX_SKIPPED_FRACTION = 0.1  # 2 of 80 today
COMPARISONS = {"run": 0, "skipped": 0}


def kept_joints(sizes, contacts, reduction):
    """The kept joints from the phalanx sizes alone: 'elastic' keeps the first joint of each phalanx
    that holds a contact, 'contact' the contact links' joints, and a contact on every link keeps all."""
    n = sum(sizes)
    if len(contacts) == n:
        return tuple(range(1, n + 1))
    if reduction == "contact":
        return tuple(sorted(contacts))
    firsts = np.cumsum([0, *sizes[:-1]]) + 1  # the phalanges' first links
    return tuple(int(first) for first, size in zip(firsts, sizes)
                 if any(first <= link < first + size for link in contacts))


@st.composite
def chains(draw):
    n = draw(st.integers(2, 10))
    # Phalanges: a random composition of n into 1..3 consecutive groups.
    cuts = sorted(draw(st.sets(st.integers(1, n - 1), max_size=min(2, n - 1))))
    sizes = tuple(b - a for a, b in zip([0, *cuts], [*cuts, n]))
    floats = lambda lo, hi: st.floats(lo, hi, allow_nan=False)  # noqa: E731
    finger = Finger.chain(
        draw(st.lists(floats(0.005, 0.03), min_size=n, max_size=n)),
        draw(st.lists(floats(0.002, 0.008), min_size=n, max_size=n)),
        draw(st.lists(floats(0.01, 1.0), min_size=n, max_size=n)),
        spring_reference_rad=draw(st.lists(floats(-0.2, 0.2), min_size=n, max_size=n)),
        phalanx_sizes=sizes,
        contact_surface_offset_m=draw(floats(0.0, 0.005)),
    )
    q = np.array(draw(st.lists(floats(-0.5, 1.5), min_size=n, max_size=n)))
    return finger, q, sizes


@SETTINGS
@given(chains(), st.data())
def test_random_chain_rows_and_forces_agree(chain, data):
    finger, q, sizes = chain
    n = finger.num_links
    statics = DrakeStatics(finger)
    mu = data.draw(st.floats(0, 0.3))
    eta = data.draw(st.floats(0, 0.003))
    fraction = np.array(data.draw(st.lists(st.floats(0.05, 0.95), min_size=n, max_size=n)))
    on_surface = data.draw(st.booleans())

    # Jacobian rows: Drake vs Eq. (6)-(8).
    J_n, J_t, J_w = statics.contact_rows(q, range(1, n + 1), contact_at=fraction, on_surface=on_surface)
    offset = finger.contact_surface_offset_m if on_surface else 0.0
    J = contact_jacobian(q, finger.link_lengths_m, fraction * finger.link_lengths_m, mu=mu, eta=eta,
                         contact_y_m=offset)
    # atol 1e-10 (m, entries ~1e-2): Drake's frame algebra vs the closed form's sums, rounding only.
    np.testing.assert_allclose(J_n + mu * J_t + eta * J_w, J, atol=1e-10)

    # Joint torques: the plant's springs + tendon vs T*^T M.
    # atol 1e-12 N m against torques ~1e-2: rounding only; a wrong pulley or spring term is >= 1e-5.
    np.testing.assert_allclose(statics.applied_torques(q, 3.0), applied_torques(finger, q, 3.0), atol=1e-12)

    # Forces for one contact per phalanx ('elastic') and for a random subset ('contact').
    per_phalanx = tuple(data.draw(st.sampled_from(links)) for links in finger.phalanges.values())
    subset = tuple(sorted(data.draw(st.sets(st.integers(1, n), min_size=1, max_size=n))))
    for contacts, reduction in ((per_phalanx, "elastic"), (subset, "contact")):
        kept = kept_joints(sizes, contacts, reduction)
        at = fraction[np.asarray(contacts) - 1]
        closed = contact_forces(finger, q, contacts, 3.0, contact_at=at, mu=mu, eta=eta,
                                reduction=reduction, on_surface=on_surface, singular="nan")
        assert closed.active_joints == kept
        COMPARISONS["run"] += 1
        # 1e4 N from a 3 N tendon means cond(J[S, A]) ~ 1e6: both methods lose about 6 digits there.
        if closed.singular or np.max(np.abs(closed.normal_N)) > 1e4:
            COMPARISONS["skipped"] += 1
            continue
        drake = statics.solve(q, contacts, 3.0, contact_at=at, mu=mu, eta=eta, reduction=reduction,
                              on_surface=on_surface)
        assert drake.active_joints == kept
        scale = max(1.0, np.max(np.abs(closed.normal_N)))
        # rtol 1e-8: two independent solves of the same square system, cond(J[S, A]) up to ~1e4 in the
        # compared cases; a wrong kept joint or tendon force is O(1) off.
        np.testing.assert_allclose(drake.normal_N, closed.normal_N, rtol=1e-8, atol=1e-10 * scale)


def test_few_force_comparisons_are_skipped():
    """The property test above compares forces in most of its cases (it skips near-singular ones)."""
    if COMPARISONS["run"] == 0:  # run on its own (pytest -k): run the property test first
        test_random_chain_rows_and_forces_agree()
    assert COMPARISONS["run"] >= 40
    assert COMPARISONS["skipped"] <= MAX_SKIPPED_FRACTION * COMPARISONS["run"], COMPARISONS


@SETTINGS
@given(chains(), st.floats(0.0, 10.0))
def test_random_chain_free_closing(chain, tendon):
    """q_i = q0_i + T r_i / k_i zeroes the plant's generalized forces at every joint."""
    finger, _, _ = chain
    statics = DrakeStatics(finger)
    q_free = finger.spring_reference_rad + tendon * finger.pulley_radii_m / finger.stiffness_Nm_per_rad
    # atol 1e-12 N m: tendon and spring torques (up to ~0.1 N m) cancel to rounding.
    np.testing.assert_allclose(statics.applied_torques(q_free, tendon), 0.0, atol=1e-12)
