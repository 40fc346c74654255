"""Grasp quality measures against hand-derived answers, direct numpy sums and an independent
support-function minimisation (no ConvexHull) of the Ferrari–Canny ε."""

import numpy as np
import pytest
from scipy.optimize import minimize

from drake_hand.errors import InputError
from drake_hand.physics.statics.grasp_quality import (
    contact_frames,
    contact_stiffness_matrix,
    ferrari_canny_epsilon,
    force_closure,
    grasp_matrix,
    grasp_quality,
    grasp_stiffness,
    largest_resisted_wrench,
    planar_primitive_wrenches,
    primitive_wrenches,
    stiffness_summary,
)

RADIUS_m = 0.025  # object radius; also the torque scale ρ unless a test says otherwise
# Exact-arithmetic comparisons (sums, cross products, closed forms evaluated in floating point).
EXACT_RTOL = 1e-12


def support_function_minimum(wrenches, rng, samples=20000, polished=12):
    """min over unit u of h(u) = max_j u·w_j, without any convex hull.

    For a polytope P containing the origin, the largest ball about 0 inside P has radius
    min_u h_P(u) (the support function), so this equals ε; it is negative when 0 ∉ P.
    Random directions give upper bounds; the best few are polished by SLSQP on the epigraph
    problem min s s.t. W u <= s, |u| = 1.
    """
    W = np.asarray(wrenches, dtype=float)
    d = W.shape[1]
    u = rng.normal(size=(samples, d))
    u = np.vstack([u / np.linalg.norm(u, axis=1)[:, None], np.eye(d), -np.eye(d)])
    h = np.max(u @ W.T, axis=1)
    best = np.inf
    for start in u[np.argsort(h)[:polished]]:
        x0 = np.append(start, np.max(W @ start))
        result = minimize(lambda x: x[-1], x0, method="SLSQP",
                          constraints=[{"type": "ineq", "fun": lambda x: x[-1] - W @ x[:-1]},
                                       {"type": "eq", "fun": lambda x: x[:-1] @ x[:-1] - 1.0}],
                          options={"ftol": 1e-14, "maxiter": 500})
        if result.success:
            best = min(best, float(np.max(W @ (result.x[:-1] / np.linalg.norm(result.x[:-1])))))
    return min(best, float(np.min(h)))


def rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


def sphere_contacts(rng, k, radius=RADIUS_m):
    """k random points on a sphere about the origin, normals pointing into it (hand → object)."""
    directions = rng.normal(size=(k, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return radius * directions, -directions


def equator_contacts(angles_deg, radius=RADIUS_m):
    angles = np.radians(angles_deg)
    points = radius * np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    return points, -points / radius


# --------------------------------------------------------------------------- grasp matrix


def test_grasp_matrix_sums_forces_and_moments_about_the_centre():
    rng = np.random.default_rng(1)
    points, normals = sphere_contacts(rng, 4)
    center = np.array([0.01, -0.02, 0.03])
    points = points + center
    forces = rng.normal(size=(4, 3))
    dut = grasp_matrix(points, normals, center)
    assert dut.shape == (6, 12)
    expected_force = forces.sum(axis=0)
    expected_torque = np.cross(points - center, forces).sum(axis=0)
    # G f is the same sum as the direct one, up to rounding.
    np.testing.assert_allclose(dut @ forces.ravel(), np.concatenate([expected_force, expected_torque]),
                               rtol=EXACT_RTOL, atol=1e-15)


def test_grasp_matrix_in_contact_frames_takes_normal_and_tangential_components():
    rng = np.random.default_rng(2)
    points, normals = sphere_contacts(rng, 3)
    frames = contact_frames(normals)
    local = rng.normal(size=(3, 3))  # (f_n, f_t1, f_t2) per contact
    world = np.einsum("kij,kj->ki", frames, local)
    dut = grasp_matrix(points, normals, np.zeros(3), in_contact_frames=True)
    expected = np.concatenate([world.sum(axis=0), np.cross(points, world).sum(axis=0)])
    # Same forces written in two frames: rounding only.
    np.testing.assert_allclose(dut @ local.ravel(), expected, rtol=EXACT_RTOL, atol=1e-15)


def test_contact_frames_are_right_handed_orthonormal_with_n_first():
    rng = np.random.default_rng(3)
    normals = rng.normal(size=(50, 3)) * rng.uniform(0.1, 10.0, size=(50, 1))
    normals[:3] = np.eye(3)  # axis-aligned normals, the usual special cases
    dut = contact_frames(normals)
    # Orthonormality and det = +1 to rounding.
    np.testing.assert_allclose(np.einsum("kji,kjl->kil", dut, dut), np.broadcast_to(np.eye(3), dut.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(dut), 1.0, atol=1e-14)
    np.testing.assert_allclose(dut[:, :, 0], normals / np.linalg.norm(normals, axis=1)[:, None], atol=1e-15)


# --------------------------------------------------------------------------- known no-closure cases


def test_two_opposed_frictionless_contacts_do_not_close():
    points = np.array([[RADIUS_m, 0.0, 0.0], [-RADIUS_m, 0.0, 0.0]])
    normals = -points / RADIUS_m
    dut = grasp_quality(points, normals, np.zeros(3), 0.0, torque_scale_m=RADIUS_m)
    # Wrenches ±e_x only: they span one dimension of six.
    assert dut.wrench_rank == 1
    assert not dut.force_closure
    assert dut.epsilon == 0.0


def test_two_opposed_contacts_with_friction_cannot_resist_torque_about_their_line():
    points = np.array([[RADIUS_m, 0.0, 0.0], [-RADIUS_m, 0.0, 0.0]])
    normals = -points / RADIUS_m
    wrenches = primitive_wrenches(points, normals, np.zeros(3), 0.8, torque_scale_m=RADIUS_m)
    # τ_x = (p × f)_x = p_y f_z - p_z f_y = 0 for contacts on the x axis: an exact zero.
    np.testing.assert_array_equal(wrenches[:, 3], 0.0)
    dut = grasp_quality(points, normals, np.zeros(3), 0.8, torque_scale_m=RADIUS_m)
    assert dut.wrench_rank == 5
    assert not dut.force_closure
    assert dut.epsilon == 0.0


def test_frictionless_contacts_at_the_face_centres_of_a_cube_resist_no_torque():
    half = 0.02
    points = np.vstack([half * np.eye(3), -half * np.eye(3)])
    normals = -points / half
    dut = grasp_quality(points, normals, np.zeros(3), 0.0, torque_scale_m=half)
    # Every normal passes through the centre: forces only, rank 3.
    assert dut.wrench_rank == 3
    assert not dut.force_closure and dut.epsilon == 0.0


def test_three_frictionless_coplanar_contacts_do_not_close():
    points, normals = equator_contacts([90.0, 210.0, 330.0])
    dut = grasp_quality(points, normals, np.zeros(3), 0.0, torque_scale_m=RADIUS_m)
    assert dut.wrench_rank == 2
    assert not dut.force_closure and dut.epsilon == 0.0


# --------------------------------------------------------------------------- closed-form ε


@pytest.mark.parametrize("beta_m, rho_m", [(0.005, 0.02), (0.005, 0.04), (0.012, 0.02)])
def test_planar_four_frictionless_contacts_on_a_square(beta_m, rho_m):
    """Square of half-side a, one frictionless contact per face, offset by β so that the left
    and right contacts turn the object clockwise and the bottom and top ones counter-clockwise:
    left (-a, β) n = +x: τ = -β; right (a, -β) n = -x: τ = -β; bottom (β, -a) n = +y: τ = +β;
    top (-β, a) n = -y: τ = +β. With b = β/ρ the wrenches (f_x, f_y, τ/ρ) are the tetrahedron
    (±1, 0, -b), (0, ±1, b). Its face through (1,0,-b), (-1,0,-b), (0,1,b) is z = -b + 2b y,
    at distance b / sqrt(1 + 4b²) from the origin, and the four faces are congruent:
    ε = b / sqrt(1 + 4b²). Changing ρ changes b = β/ρ, hence ε, as the formula says."""
    a = 0.02
    points = np.array([[-a, beta_m], [a, -beta_m], [beta_m, -a], [-beta_m, a]])
    normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    dut = grasp_quality(points, normals, np.zeros(2), 0.0, torque_scale_m=rho_m)
    b = beta_m / rho_m
    assert dut.force_closure
    # Closed form vs Qhull's facet offsets: rounding only.
    assert dut.epsilon == pytest.approx(b / np.sqrt(1.0 + 4.0 * b * b), rel=EXACT_RTOL)


@pytest.mark.parametrize("mu", [0.1, 0.3, 0.5, 1.0])
def test_symmetric_three_finger_planar_grasp_has_the_closed_form_epsilon(mu):
    """Three contacts 120° apart on a circle of radius ρ (= the torque scale), normals inward,
    exact planar cones n ± μ t. The torque is friction's only: τ/ρ = ±μ per unit normal force,
    so the wrenches are a top triangle T_i at τ/ρ = +μ, force directions at α_i + φ, and a
    bottom triangle B_i at τ/ρ = -μ, at α_i - φ (α_i = directions of -e_r, φ = atan μ,
    circumradius R = sqrt(1 + μ²)): an octahedron-like antiprism with 8 triangular faces.
    Top and bottom faces: distance μ. Side face (B_1, B_2, T_1): its normal is cos ψ m + sin ψ z
    with m the direction of the chord B_1B_2 (at R/2 from the axis, angle α + 60° - φ) and T_1
    at R cos(60° - 2φ) along m; equating n·B = n·T gives tan ψ = -A / (2μ) with
    A = R (cos(60° - 2φ) - 1/2) and the distance d = μ (R + A) / sqrt(A² + 4μ²) (the other
    vertices lie below it for φ <= 45°; the (T, T, B) faces are its mirror images).
    ε = min(μ, d): μ for μ <= 0.8, the side faces for μ = 1 (d ≈ 0.935)."""
    rho = RADIUS_m
    angles = np.radians([90.0, 210.0, 330.0])
    points = rho * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    normals = -points / rho
    phi = np.arctan(mu)
    R = np.sqrt(1.0 + mu * mu)
    A = R * (np.cos(np.pi / 3.0 - 2.0 * phi) - 0.5)
    side = mu * (R + A) / np.sqrt(A * A + 4.0 * mu * mu)
    dut = grasp_quality(points, normals, np.zeros(2), mu, torque_scale_m=rho)
    assert dut.force_closure
    # Closed form vs Qhull: rounding only.
    assert dut.epsilon == pytest.approx(min(mu, side), rel=1e-10)


def test_planar_three_finger_epsilon_matches_the_support_function():
    rng = np.random.default_rng(4)
    points = RADIUS_m * np.array([[0.0, 1.0], [-0.8, -0.6], [0.9, -0.43588989]])
    wrenches = planar_primitive_wrenches(points, -points / RADIUS_m, np.zeros(2), 0.4, torque_scale_m=RADIUS_m)
    # SLSQP's tolerance on a piecewise-linear minimum.
    assert ferrari_canny_epsilon(wrenches) == pytest.approx(support_function_minimum(wrenches, rng), abs=1e-7)


def test_cube_with_friction_at_the_face_centres():
    """Contacts at the six face centres ±a e_i of a cube, friction μ, 4-edge cones along the
    other two axes, ρ = a. A contact at s a e_i pushing along -s e_i + σ μ e_j gives the scaled
    torque sσ μ (e_i × e_j). Hand derivation of the support function for a pure torque u = (0; b):
    h(u) = μ max_k |b_k| (each torque axis e_k is reached by the friction of the contacts on the
    other two axes), smallest on the diagonal b = (1,1,1)/√3: ε <= μ/√3. Mixed directions
    cannot do better (h >= ||a||_∞ and h >= μ ||b||_∞ give the lower bound μ/√(3(1 + μ²)));
    that μ/√3 is attained is confirmed by the independent support-function minimisation."""
    mu, half = 0.3, 0.02
    points = np.vstack([half * np.eye(3), -half * np.eye(3)])
    normals = -points / half
    tangents = np.roll(np.vstack([np.eye(3), np.eye(3)]), 1, axis=1)  # e_y for ±x, e_z for ±y, e_x for ±z
    wrenches = primitive_wrenches(points, normals, np.zeros(3), mu, torque_scale_m=half, edges=4,
                                  tangents=tangents)
    closed, epsilon = force_closure(wrenches)
    assert closed
    assert mu / np.sqrt(3.0 * (1.0 + mu * mu)) <= epsilon <= mu / np.sqrt(3.0) * (1.0 + 1e-12)
    # Qhull vs closed form / SLSQP: rounding and the optimiser's tolerance.
    assert epsilon == pytest.approx(mu / np.sqrt(3.0), rel=1e-10)
    assert epsilon == pytest.approx(support_function_minimum(wrenches, np.random.default_rng(5)), abs=1e-7)


@pytest.mark.parametrize("seed", [6, 7, 8])
def test_spatial_epsilon_matches_the_support_function(seed):
    rng = np.random.default_rng(seed)
    points, normals = sphere_contacts(rng, 4)
    wrenches = primitive_wrenches(points, normals, np.zeros(3), 0.6, torque_scale_m=RADIUS_m, edges=6)
    expected = max(0.0, support_function_minimum(wrenches, rng))
    # SLSQP's tolerance on a piecewise-linear minimum in 6D.
    assert ferrari_canny_epsilon(wrenches) == pytest.approx(expected, abs=1e-7)


def test_three_finger_spatial_grasp_with_friction_closes():
    points, normals = equator_contacts([90.0, 210.0, 330.0])
    dut = grasp_quality(points, normals, np.zeros(3), 0.5, torque_scale_m=RADIUS_m)
    assert dut.wrench_rank == 6 and dut.force_closure
    # The pure torque about z is resisted by friction only: h(e_τz) = μ bounds ε from above.
    assert 0.0 < dut.epsilon <= 0.5
    wrenches = primitive_wrenches(points, normals, np.zeros(3), 0.5, torque_scale_m=RADIUS_m)
    # SLSQP's tolerance.
    assert dut.epsilon == pytest.approx(support_function_minimum(wrenches, np.random.default_rng(9)), abs=1e-7)


# --------------------------------------------------------------------------- ε on abstract wrench sets


def test_epsilon_of_the_cross_polytope_and_the_cube_with_duplicates_and_interior_points():
    d = 6
    cross = np.vstack([np.eye(d), -np.eye(d)])
    # The cross-polytope {|x|_1 <= 1}: facets x·s = 1, s ∈ {±1}^d, at distance 1/√d.
    assert ferrari_canny_epsilon(cross) == pytest.approx(1.0 / np.sqrt(d), rel=EXACT_RTOL)
    noisy = np.vstack([cross, cross, np.zeros((1, d)), 0.1 * cross])  # duplicates, the origin, interior
    assert ferrari_canny_epsilon(noisy) == pytest.approx(1.0 / np.sqrt(d), rel=EXACT_RTOL)
    cube = np.array(np.meshgrid(*[[-1.0, 1.0]] * 4)).reshape(4, -1).T
    assert ferrari_canny_epsilon(2.0 * cube) == pytest.approx(2.0, rel=EXACT_RTOL)  # facets x_i = ±2


def test_epsilon_is_zero_when_the_origin_is_outside_or_on_the_boundary():
    d = 3
    simplex = np.vstack([np.eye(d), np.zeros((1, d))])  # the origin is a vertex
    closed, epsilon = force_closure(simplex)
    assert not closed and epsilon == pytest.approx(0.0, abs=1e-15)  # on the boundary: rounding only
    shifted = simplex + 0.5
    assert ferrari_canny_epsilon(shifted) == 0.0
    assert ferrari_canny_epsilon(np.eye(d)) == 0.0  # d points: no interior in d dimensions
    flat = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    assert ferrari_canny_epsilon(flat) == 0.0  # rank 2: Qhull would raise, ε is 0


# --------------------------------------------------------------------------- invariance and ρ


def test_epsilon_is_invariant_under_a_rigid_motion_of_the_grasp():
    rng = np.random.default_rng(10)
    points, normals = sphere_contacts(rng, 4)
    center = np.zeros(3)
    tangents = np.cross(normals, rng.normal(size=(4, 3)))
    before = grasp_quality(points, normals, center, 0.5, torque_scale_m=RADIUS_m, tangents=tangents)
    R, shift = rotation(rng), np.array([0.3, -0.1, 0.2])
    after = grasp_quality(points @ R.T + shift, normals @ R.T, center + shift, 0.5, torque_scale_m=RADIUS_m,
                          tangents=tangents @ R.T)
    assert before.force_closure
    # The wrench set is rotated by diag(R, R), an isometry: rounding only.
    assert after.epsilon == pytest.approx(before.epsilon, rel=1e-10)


def test_torque_rows_are_the_moments_about_the_centre_divided_by_rho():
    rng = np.random.default_rng(11)
    points, normals = sphere_contacts(rng, 3)
    center = np.array([0.002, 0.001, -0.003])
    for rho in (0.01, 0.05):
        dut = primitive_wrenches(points, normals, center, 0.4, torque_scale_m=rho, edges=5).reshape(3, 5, 6)
        forces = dut[..., :3]
        # Every edge has unit normal component and lies on the cone |f_t| = μ f_n.
        np.testing.assert_allclose(np.einsum("kmi,ki->km", forces, normals), 1.0, rtol=EXACT_RTOL)
        tangential = forces - normals[:, None, :]
        np.testing.assert_allclose(np.linalg.norm(tangential, axis=2), 0.4, rtol=EXACT_RTOL)
        expected = np.cross((points - center)[:, None, :], forces) / rho
        np.testing.assert_allclose(dut[..., 3:], expected, rtol=EXACT_RTOL, atol=1e-15)


def test_scaling_the_object_and_rho_together_leaves_epsilon_unchanged():
    rng = np.random.default_rng(12)
    points, normals = sphere_contacts(rng, 4)
    small = grasp_quality(points, normals, np.zeros(3), 0.5, torque_scale_m=RADIUS_m)
    large = grasp_quality(3.0 * points, normals, np.zeros(3), 0.5, torque_scale_m=3.0 * RADIUS_m)
    # Torques scale by 3, ρ by 3: identical wrenches up to rounding.
    assert large.epsilon == pytest.approx(small.epsilon, rel=1e-10)


# --------------------------------------------------------------------------- resisted wrench


def test_largest_resisted_force_of_an_opposed_pair():
    """Opposed contacts at ±a e_x, friction μ, total normal force F. Along +x the hand pushes
    with the +x contact alone: s = F. Along y both contacts share the load (torque balance
    makes their normal forces equal) and friction gives μ F. Without friction: nothing along y."""
    points = np.array([[RADIUS_m, 0.0, 0.0], [-RADIUS_m, 0.0, 0.0]])
    normals = -points / RADIUS_m
    mu, total = 0.4, 2.0
    tangents = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])  # a cone edge along ±y
    along_x = largest_resisted_wrench(points, normals, np.zeros(3), mu, [1, 0, 0, 0, 0, 0],
                                      total_normal_force_N=total, tangents=tangents)
    along_y = largest_resisted_wrench(points, normals, np.zeros(3), mu, [0, 1, 0, 0, 0, 0],
                                      total_normal_force_N=total, tangents=tangents)
    frictionless = largest_resisted_wrench(points, normals, np.zeros(3), 0.0, [0, 1, 0, 0, 0, 0],
                                           total_normal_force_N=total)
    # HiGHS's feasibility tolerance (~1e-9).
    assert along_x == pytest.approx(total, abs=1e-8)
    assert along_y == pytest.approx(mu * total, abs=1e-8)
    assert frictionless == pytest.approx(0.0, abs=1e-8)


# --------------------------------------------------------------------------- grasp stiffness


def test_grasp_stiffness_of_one_joint_and_one_contact_is_two_springs_in_series():
    """One contact at the object's centre (G = [I; 0]), one prismatic joint along x (J = e_x),
    stiffness k_q, isotropic contact spring k_c: along x the springs are in series,
    k_q k_c / (k_q + k_c); along y and z the joint does not move, k_c; no rotation stiffness."""
    kq, kc = 300.0, 1200.0
    G = grasp_matrix(np.zeros((1, 3)), [[1.0, 0.0, 0.0]], np.zeros(3))
    J = np.array([[1.0], [0.0], [0.0]])
    dut = grasp_stiffness(G, J, [[kq]], kc * np.eye(3))
    expected = np.zeros((6, 6))
    expected[:3, :3] = np.diag([kq * kc / (kq + kc), kc, kc])
    # Closed form: rounding only.
    np.testing.assert_allclose(dut, expected, rtol=EXACT_RTOL, atol=1e-9)
    summary = stiffness_summary(dut, torque_scale_m=RADIUS_m)
    np.testing.assert_allclose(summary.translational_N_per_m, [kq * kc / (kq + kc), kc, kc], rtol=EXACT_RTOL)
    np.testing.assert_allclose(summary.rotational_Nm_per_rad, 0.0, atol=1e-9)


def test_rigid_joints_leave_the_contact_springs_and_their_moment_arms():
    """Kq → ∞: K → G Kc Gᵀ. For two contacts at ±a e_x with isotropic springs k_c, turning the
    object by δθ about z stretches each tangentially by a δθ: K_θzθz = 2 k_c a² (by hand)."""
    rng = np.random.default_rng(13)
    a, kc = 0.03, 5000.0
    points = np.array([[a, 0.0, 0.0], [-a, 0.0, 0.0]])
    normals = -points / a
    G = grasp_matrix(points, normals, np.zeros(3))
    J = rng.normal(size=(6, 4))
    Kc = contact_stiffness_matrix(normals, kc)
    dut = grasp_stiffness(G, J, 1e12 * np.ones(4), Kc)
    # J Kq⁻¹ Jᵀ ~ 1e-12 m/N against Kc⁻¹ = 2e-4 m/N: a relative effect ~ 1e-8 of the scale k_c.
    np.testing.assert_allclose(dut, G @ Kc @ G.T, rtol=1e-6, atol=1e-6 * kc)
    assert dut[5, 5] == pytest.approx(2.0 * kc * a * a, rel=1e-6)


def test_grasp_stiffness_equals_the_solved_spring_network_and_is_symmetric_psd():
    rng = np.random.default_rng(14)
    points, normals = sphere_contacts(rng, 3)
    G = grasp_matrix(points, normals, np.zeros(3))
    J = rng.normal(size=(9, 5)) * 0.05
    B = rng.normal(size=(5, 5))
    Kq = B @ B.T + 0.5 * np.eye(5)
    Kc = contact_stiffness_matrix(normals, 2000.0, 800.0)
    dut = grasp_stiffness(G, J, Kq, Kc)
    # Independent: for a twist u solve f = -Kc (Gᵀ u - J δq), Kq δq = -Jᵀ f as one linear
    # system; the hand's wrench on the object is G f = -K u.
    u = rng.normal(size=6)
    system = np.block([[np.eye(9), -Kc @ J], [J.T, Kq]])
    solution = np.linalg.solve(system, np.concatenate([-Kc @ G.T @ u, np.zeros(5)]))
    # Two well-conditioned solves of the same network: rounding.
    np.testing.assert_allclose(dut @ u, -G @ solution[:9], rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(dut, dut.T)
    assert np.min(np.linalg.eigvalsh(dut)) > -1e-9 * np.max(np.linalg.eigvalsh(dut))  # PSD up to rounding


@pytest.mark.parametrize("case", ["G shape", "J rows", "Kq NaN", "Kq negative", "Kc asymmetric", "Kc zero",
                                  "Kq shape"])
def test_grasp_stiffness_rejects_bad_input(case):
    G = grasp_matrix(np.array([[0.01, 0.0, 0.0], [-0.01, 0.0, 0.0]]), [[-1, 0, 0], [1, 0, 0]], np.zeros(3))
    J = np.ones((6, 2))
    Kq = np.eye(2)
    Kc = 100.0 * np.eye(6)
    if case == "G shape":
        G = G[:, :5]
    elif case == "J rows":
        J = np.ones((5, 2))
    elif case == "Kq NaN":
        Kq = np.array([[1.0, 0.0], [0.0, np.nan]])
    elif case == "Kq negative":
        Kq = np.diag([1.0, -1.0])
    elif case == "Kc asymmetric":
        Kc[0, 1] = 5.0
    elif case == "Kc zero":
        Kc = np.zeros((6, 6))
    elif case == "Kq shape":
        Kq = np.eye(3)
    with pytest.raises(InputError):
        grasp_stiffness(G, J, Kq, Kc)


@pytest.mark.parametrize("kwargs", [dict(mu=-0.1), dict(mu=np.nan), dict(torque_scale_m=0.0), dict(edges=2),
                                    dict(points_m=[[np.nan, 0, 0]]), dict(normals=[[0, 0, 0]]),
                                    dict(center_m=[0.0, 0.0])])
def test_primitive_wrenches_reject_bad_input(kwargs):
    arguments = dict(points_m=[[0.01, 0.0, 0.0]], normals=[[-1.0, 0.0, 0.0]], center_m=[0.0, 0.0, 0.0], mu=0.5,
                     torque_scale_m=0.01, edges=8)
    arguments.update(kwargs)
    with pytest.raises(InputError):
        primitive_wrenches(**arguments)
