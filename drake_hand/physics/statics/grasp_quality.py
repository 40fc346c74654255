"""Grasp quality of k point contacts on one object: grasp matrix, force closure, the
Ferrari–Canny ε (L1) and the grasp stiffness.

Pure numpy/scipy: no hand model, no Drake. The caller gives contact points, normals and
the object's reference point; the hand side gives its Jacobian and joint stiffness.

Frames and conventions (one frame W for everything):
- ``points_m`` (k, 3): contact points p_WCi, expressed in W (m).
- ``normals`` (k, 3): n_i, expressed in W, pointing **from the hand into the object**
  (the direction in which the hand pushes; the finger model's convention in contact.py).
  They are normalised here.
- ``center_m`` (3,): the object's reference point c (p_WO), about which torques are taken.
- A contact force f_i is the force **the hand applies on the object** at p_i, expressed in W
  (hard finger: a point contact with friction transmits a force, no moment).
- A wrench is w = (force; torque about c) = (f; (p - c) × f), expressed in W.
- Torque scale ρ (``torque_scale_m``): quality measures compare forces (N) with torques
  (N m) after dividing the torques by ρ, w_ρ = (f; τ/ρ). ρ = the object's
  radius. It is a required argument everywhere it matters: ε changes with ρ.

Planar variants (the finger's plane x–y, wrench (f_x, f_y, τ_z)) sit next to the spatial ones.

The derivations are written next to the code they justify (numbered (Q1)…(Q9)).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RotationMatrix
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from drake_hand.errors import InputError, SolverError

# Relative tolerance of the rank tests: a wrench set whose smallest (centred) singular value
# is below this fraction of its largest spans a lower-dimensional affine subspace.
RANK_RTOL = 1e-9
# Force closure is declared when ε exceeds this (dimensionless: wrenches of unit normal force).
CLOSURE_EPSILON_TOL = 1e-9
# A normal shorter than this (before normalisation) is treated as missing.
_MIN_NORMAL_NORM = 1e-12


# --------------------------------------------------------------------------- input checks


def _finite_array(value, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a numeric array of shape {_shape_text(shape)}") from None
    if array.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, array.shape)):
        raise InputError(f"{name} has shape {array.shape}, expected {_shape_text(shape)}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} contains NaN or infinite entries; pass finite values")
    return array


def _shape_text(shape: tuple[int | None, ...]) -> str:
    return "(" + ", ".join("k" if s is None else str(s) for s in shape) + ")"


def _contacts(points_m, normals, center_m, dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked points (k, dim), unit normals (k, dim) and centre (dim,)."""
    points = _finite_array(points_m, "points_m", (None, dim))
    if points.shape[0] == 0:
        raise InputError("points_m is empty; pass at least one contact point")
    unit_normals = _unit_normals(normals, points.shape[0], dim)
    center = _finite_array(center_m, "center_m", (dim,))
    return points, unit_normals, center


def _unit_normals(normals, k: int | None, dim: int) -> np.ndarray:
    array = _finite_array(normals, "normals", (k, dim))
    norms = np.linalg.norm(array, axis=1)
    if np.any(norms < _MIN_NORMAL_NORM):
        raise InputError(f"normal {int(np.argmin(norms))} has zero length; pass a unit normal per contact")
    return array / norms[:, None]


def _check_mu(mu: float) -> float:
    mu = float(mu)
    if not np.isfinite(mu) or mu < 0.0:
        raise InputError(f"friction coefficient mu = {mu} must be finite and >= 0")
    return mu


def _check_torque_scale(torque_scale_m: float) -> float:
    rho = float(torque_scale_m)
    if not np.isfinite(rho) or rho <= 0.0:
        raise InputError(f"torque_scale_m = {rho} must be a positive length (m), e.g. the object's radius")
    return rho


def skew(vector) -> np.ndarray:
    """[v]×, the 3 × 3 matrix with [v]× u = v × u."""
    x, y, z = np.asarray(vector, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


# --------------------------------------------------------------------------- grasp matrix


def contact_frames(normals, tangents=None) -> np.ndarray:
    """Each contact's orthonormal right-handed frame, R_WCi = [n_i t1_i t2_i] (columns), in W.

    (Q1) n_i is the unit normal. Without ``tangents``, the frame is pydrake's
    `RotationMatrix.MakeFromOneVector(n_i, 0)` (t1_i has a zero component where n_i's is the
    smallest: deterministic and well conditioned, but not equivariant under a rotation of the
    whole grasp); with ``tangents`` (k, 3), t1_i is the given vector made orthogonal to n_i
    (Gram–Schmidt). t2_i = n_i × t1_i.

    Returns:
        (k, 3, 3) array; ``frames[i] @ (f_n, f_t1, f_t2)`` is the contact force in W.
    """
    unit_normals = _unit_normals(normals, None, 3)
    k = unit_normals.shape[0]
    if tangents is None:
        return np.stack([RotationMatrix.MakeFromOneVector(n, 0).matrix() for n in unit_normals])
    given = _finite_array(tangents, "tangents", (k, 3))
    t1 = given - np.sum(given * unit_normals, axis=1)[:, None] * unit_normals
    t1_norms = np.linalg.norm(t1, axis=1)
    if np.any(t1_norms < _MIN_NORMAL_NORM):
        raise InputError(f"tangent {int(np.argmin(t1_norms))} is parallel to its normal; pass one across it")
    t1 = t1 / t1_norms[:, None]
    t2 = np.cross(unit_normals, t1)
    return np.stack([unit_normals, t1, t2], axis=2)


def grasp_matrix(points_m, normals, center_m, *, in_contact_frames: bool = False, tangents=None) -> np.ndarray:
    """The grasp matrix G (6 × 3k) of k hard-finger contacts, wrench about c in W.

    (Q2) The force f_i the hand applies on the object at p_i gives the object the wrench
    w_i = (f_i; (p_i - c) × f_i) = [I; [r_i]×] f_i with r_i = p_i - c. Summing,
    w = Σ_i G_i f_i = G f with G = [G_1 … G_k], f = (f_1; …; f_k) stacked in W.
    Dually (virtual power), Gᵀ maps the object's twist (v_c; ω) to the velocities of the
    object's material points at the contacts, v_c + ω × r_i.

    Args:
        points_m: (k, 3) contact points in W (m).
        normals: (k, 3) normals in W, hand → object. Used only when ``in_contact_frames``.
        center_m: (3,) the object's reference point c in W (m).
        in_contact_frames: if True, f_i is given by its components (f_n, f_t1, f_t2) in
            the frame of :func:`contact_frames` and G_i = [R_i; [r_i]× R_i].
        tangents: optional (k, 3) first tangents for ``in_contact_frames``.

    Returns:
        G, shape (6, 3k): rows (force N; torque N m), columns three per contact.
    """
    points, unit_normals, center = _contacts(points_m, normals, center_m, 3)
    k = points.shape[0]
    frames = contact_frames(unit_normals, tangents) if in_contact_frames else np.broadcast_to(np.eye(3), (k, 3, 3))
    G = np.zeros((6, 3 * k))
    for i in range(k):
        G[:3, 3 * i:3 * i + 3] = frames[i]
        G[3:, 3 * i:3 * i + 3] = skew(points[i] - center) @ frames[i]
    return G


def contact_stiffness_matrix(normals, normal_N_per_m: float, tangential_N_per_m: float | None = None,
                             tangents=None) -> np.ndarray:
    """Kc (3k × 3k) in W from a normal and a tangential contact stiffness (N/m).

    (Q3) In contact i's frame the spring is diag(k_n, k_t, k_t); in W it is
    R_i diag(k_n, k_t, k_t) R_iᵀ, block-diagonal over the contacts. k_t defaults to k_n
    (an isotropic contact spring, Kc = k_n I).
    """
    k_n = float(normal_N_per_m)
    k_t = k_n if tangential_N_per_m is None else float(tangential_N_per_m)
    if not (np.isfinite(k_n) and np.isfinite(k_t) and k_n > 0.0 and k_t > 0.0):
        raise InputError(f"contact stiffnesses ({k_n}, {k_t}) N/m must be finite and > 0")
    frames = contact_frames(normals, tangents)
    k = frames.shape[0]
    Kc = np.zeros((3 * k, 3 * k))
    for i in range(k):
        Kc[3 * i:3 * i + 3, 3 * i:3 * i + 3] = frames[i] @ np.diag([k_n, k_t, k_t]) @ frames[i].T
    return Kc


# --------------------------------------------------------------------------- primitive wrenches


def cone_edges(normals, mu: float, edges: int = 8, tangents=None) -> np.ndarray:
    """Edges of the linearised (inscribed) friction cones, unit normal component, in W.

    (Q4) The Coulomb cone {f : |f - (f·n) n| <= mu f·n} is replaced by the pyramid spanned by
    d_ij = n_i + mu (cos θ_j t1_i + sin θ_j t2_i), θ_j = 2π j / m, j = 0…m-1: its edges lie
    on the cone's surface, so the pyramid is inscribed (conservative: any force it allows the
    true cone allows). Each d_ij has normal component 1 (a unit normal force). mu = 0: the
    normals alone (one edge per contact).

    Returns:
        (k, m, 3) array (m = 1 if mu == 0).
    """
    mu = _check_mu(mu)
    frames = contact_frames(normals, tangents)
    if mu == 0.0:
        return frames[:, None, :, 0].copy()
    if int(edges) != edges or edges < 3:
        raise InputError(f"edges = {edges} must be an integer >= 3 (sides of the linearised cone)")
    theta = 2.0 * np.pi * np.arange(int(edges)) / int(edges)
    n, t1, t2 = frames[:, :, 0], frames[:, :, 1], frames[:, :, 2]
    return (n[:, None, :] + mu * (np.cos(theta)[None, :, None] * t1[:, None, :]
                                  + np.sin(theta)[None, :, None] * t2[:, None, :]))


def primitive_wrenches(points_m, normals, center_m, mu: float, *, torque_scale_m: float, edges: int = 8,
                       tangents=None) -> np.ndarray:
    """The primitive wrenches (k·m × 6) of unit normal force along every cone edge, torques / ρ.

    (Q5) w_ij = (d_ij; (p_i - c) × d_ij / ρ) with d_ij from :func:`cone_edges`: the wrench on
    the object (about c, in W) of contact i pushing with unit normal force along edge j.
    Any grasp force within the linearised cones with total normal force Σ f_n ≤ 1 gives a
    wrench in conv({0} ∪ {w_ij}) — the L1 grasp wrench space of Ferrari & Canny.

    Args:
        torque_scale_m: ρ (m), required: torques are divided by it (the object
            radius). Changing ρ scales the torque rows by ρ_old/ρ_new.
        edges: sides m of each linearised cone (ignored when mu == 0).
        tangents: optional (k, 3) first tangents fixing the pyramids' orientation about n.

    Returns:
        (k·m, 6): rows (f_x, f_y, f_z, τ_x/ρ, τ_y/ρ, τ_z/ρ), contact-major order.
    """
    points, unit_normals, center = _contacts(points_m, normals, center_m, 3)
    rho = _check_torque_scale(torque_scale_m)
    directions = cone_edges(unit_normals, mu, edges, tangents)  # (k, m, 3)
    lever = (points - center)[:, None, :]
    torques = np.cross(np.broadcast_to(lever, directions.shape), directions) / rho
    return np.concatenate([directions, torques], axis=2).reshape(-1, 6)


def planar_primitive_wrenches(points_m, normals, center_m, mu: float, *, torque_scale_m: float) -> np.ndarray:
    """Planar primitive wrenches (f_x, f_y, τ_z/ρ) of contacts in the x–y plane (2 or 1 per contact).

    (Q6) In the plane the friction cone has two edges, d_i± = n_i ± mu t_i with t_i = (-n_y, n_x)
    (exact, no linearisation); τ_z = r_x d_y - r_y d_x with r = p - c. mu = 0: the normals.

    Returns:
        (k·m, 3) with m = 2 (mu > 0) or 1 (mu = 0).
    """
    points, unit_normals, center = _contacts(points_m, normals, center_m, 2)
    rho = _check_torque_scale(torque_scale_m)
    mu = _check_mu(mu)
    tangent = np.stack([-unit_normals[:, 1], unit_normals[:, 0]], axis=1)
    signs = np.array([1.0, -1.0]) if mu > 0.0 else np.array([0.0])
    directions = unit_normals[:, None, :] + mu * signs[None, :, None] * tangent[:, None, :]
    lever = (points - center)[:, None, :]
    torque = (lever[..., 0] * directions[..., 1] - lever[..., 1] * directions[..., 0]) / rho
    return np.concatenate([directions, torque[..., None]], axis=2).reshape(-1, 3)


# --------------------------------------------------------------------------- ε and closure


def wrench_rank(wrenches) -> int:
    """Rank of the span of the wrenches (as vectors from the origin), relative tolerance RANK_RTOL."""
    array = np.atleast_2d(np.asarray(wrenches, dtype=float))
    singular = np.linalg.svd(array, compute_uv=False)
    if singular.size == 0 or singular[0] == 0.0:
        return 0
    return int(np.sum(singular > RANK_RTOL * singular[0]))


def _affine_rank(points: np.ndarray) -> int:
    centred = points - points.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    scale = max(float(np.max(np.linalg.norm(points, axis=1))), 1e-300)
    return int(np.sum(singular > RANK_RTOL * scale))


def ferrari_canny_epsilon(wrenches) -> float:
    """ε (L1): distance from the origin to the nearest facet of conv(wrenches), 0 if not inside.

    (Q7) With the primitive wrenches of :func:`primitive_wrenches` (or the planar ones),
    conv(W) is the set of wrenches the grasp can apply with total normal force <= 1 (the
    origin joins it for free: the zero force). The largest ball about the origin inside it
    has radius ε = min over facets F of dist(0, F) when the origin is interior; the grasp
    then resists every disturbance wrench of norm <= ε per unit total normal force.

    Robustness:
    - If the wrenches span an affine subspace of dimension < d (fewer than d + 1 points,
      rank-deficient sets such as coplanar or collinear grasps), the hull has no interior:
      ε = 0. This is checked by an SVD before Qhull is called (Qhull would raise on it).
    - Qhull's ``equations`` rows are (n, b) with n·x + b = 0 on the facet and, by Qhull's
      convention, n·x + b <= 0 inside, |n| = 1. The sign is not trusted blindly: each row
      is normalised and oriented so that the centroid of the points (interior) is on its
      negative side. Then dist(0, F) = -b and the origin is inside iff every b < 0:
      ε = max(0, min_F(-b_F)). Duplicate points and coplanar facets (triangulated by 'Qt')
      give repeated hyperplanes and do not change the minimum. No joggle ('QJ') is used:
      it would move the points and so ε.

    Args:
        wrenches: (m, d) array, one wrench per row (d = 6 spatial, 3 planar).

    Returns:
        ε >= 0 (same units as the rows: N per N of total normal force, torques / ρ).
    """
    points = np.asarray(wrenches, dtype=float)
    if points.ndim != 2 or points.shape[0] == 0 or points.shape[1] < 2:
        raise InputError(f"wrenches has shape {points.shape}; expected (m, d) with m >= 1, d >= 2")
    if not np.all(np.isfinite(points)):
        raise InputError("wrenches contain NaN or infinite entries; check the contact data")
    dim = points.shape[1]
    if points.shape[0] < dim + 1 or wrench_rank(points) < dim or _affine_rank(points) < dim:
        return 0.0
    try:
        hull = ConvexHull(points)
    except QhullError:
        # Badly scaled sets (torques over a small rho: a 6 mm cylinder held 70 mm from its centre)
        # make Qhull stop on a "wide merge" of nearly duplicate ridges; 'Q12' lets it merge them
        # (the facets then move by at most Qhull's merge distance, printed in its error, ~1e-5 here).
        try:
            hull = ConvexHull(points, qhull_options="Q12")
        except QhullError as error:
            raise SolverError(f"Qhull failed on a full-rank wrench set ({str(error).splitlines()[0]})") from None
    normals = hull.equations[:, :-1]
    offsets = hull.equations[:, -1]
    norms = np.linalg.norm(normals, axis=1)
    normals, offsets = normals / norms[:, None], offsets / norms
    interior = points[hull.vertices].mean(axis=0)
    flip = normals @ interior + offsets > 0.0
    offsets = np.where(flip, -offsets, offsets)
    return float(max(0.0, np.min(-offsets)))


def force_closure(wrenches, *, tolerance: float = CLOSURE_EPSILON_TOL) -> tuple[bool, float]:
    """Force closure (origin strictly inside conv(wrenches)) and its margin ε (Q7).

    Returns:
        (closed, ε): closed is ε > tolerance (the origin on a facet, ε ≈ 0, is not closure).
    """
    epsilon = ferrari_canny_epsilon(wrenches)
    return bool(epsilon > tolerance), epsilon


@dataclasses.dataclass(frozen=True)
class GraspQuality:
    """Force closure and ε of a grasp.

    Args:
        force_closure: origin strictly inside the L1 grasp wrench space.
        epsilon: Ferrari–Canny ε (L1), torques / torque_scale_m.
        wrench_rank: rank of the primitive wrenches (6 needed spatially, 3 planar).
        num_wrenches: number of primitive wrenches.
        torque_scale_m: ρ used.
        mu: friction coefficient used.
        edges: sides of the linearised cones (2 for planar grasps).
    """

    force_closure: bool
    epsilon: float
    wrench_rank: int
    num_wrenches: int
    torque_scale_m: float
    mu: float
    edges: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def grasp_quality(points_m, normals, center_m, mu: float, *, torque_scale_m: float, edges: int = 8,
                  tangents=None) -> GraspQuality:
    """Force closure and ε of contacts given as (k, 3) spatial or (k, 2) planar arrays."""
    dim = np.asarray(points_m, dtype=float).shape[-1] if np.ndim(points_m) == 2 else 0
    if dim == 2:
        wrenches = planar_primitive_wrenches(points_m, normals, center_m, mu, torque_scale_m=torque_scale_m)
        used_edges = 2
    elif dim == 3:
        wrenches = primitive_wrenches(points_m, normals, center_m, mu, torque_scale_m=torque_scale_m,
                                      edges=edges, tangents=tangents)
        used_edges = int(edges)
    else:
        raise InputError(f"points_m has shape {np.shape(points_m)}; expected (k, 3) or planar (k, 2)")
    closed, epsilon = force_closure(wrenches)
    return GraspQuality(force_closure=closed, epsilon=epsilon, wrench_rank=wrench_rank(wrenches),
                        num_wrenches=int(wrenches.shape[0]), torque_scale_m=float(torque_scale_m),
                        mu=float(mu), edges=used_edges if float(mu) > 0.0 else 1)


# --------------------------------------------------------------------------- resisted wrench


def largest_resisted_wrench(points_m, normals, center_m, mu: float, direction, *,
                            total_normal_force_N: float = 1.0, edges: int = 8, tangents=None) -> float:
    """The largest s such that the external wrench s·d on the object is resisted (an LP).

    (Q8) The hand applies Σ_ij α_ij w_ij with α_ij >= 0 the normal force along cone edge j of
    contact i (unscaled wrenches, torque in N m about c). Balance with the external wrench:
    Σ α_ij w_ij + s d = 0, with the total normal force bounded, Σ α_ij <= F. Maximise s >= 0
    (scipy.optimize.linprog, HiGHS). For a force u (unit, N) applied at c pass
    d = (u, 0, 0, 0); s is then in N. s = 0 when nothing resists d. The torque scale ρ
    plays no part: the balance is an equality.

    Args:
        direction: (6,) external wrench direction d = (force; torque about c), in W.
        total_normal_force_N: F, the bound on the summed normal forces (N).

    Returns:
        s (N for a force direction of unit length).
    """
    points, unit_normals, center = _contacts(points_m, normals, center_m, 3)
    d = _finite_array(direction, "direction", (6,))
    if not np.any(d):
        raise InputError("direction is the zero wrench; pass a nonzero (force; torque) direction")
    bound = float(total_normal_force_N)
    if not np.isfinite(bound) or bound <= 0.0:
        raise InputError(f"total_normal_force_N = {bound} must be finite and > 0")
    wrenches = primitive_wrenches(points, unit_normals, center, mu, torque_scale_m=1.0, edges=edges,
                                  tangents=tangents)  # ρ = 1 m: torques in N m
    n = wrenches.shape[0]
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    A_eq = np.hstack([wrenches.T, d[:, None]])
    A_ub = np.hstack([np.ones((1, n)), np.zeros((1, 1))])
    result = linprog(cost, A_ub=A_ub, b_ub=[bound], A_eq=A_eq, b_eq=np.zeros(6), bounds=(0.0, None),
                     method="highs")
    if result.status != 0:
        raise SolverError(f"the resisted-wrench LP did not solve ({result.message})")
    return float(result.x[-1])


# --------------------------------------------------------------------------- grasp stiffness


def _square_matrix(value, name: str, size: int) -> np.ndarray:
    """A (size, size) matrix; a 1-D array of length size is read as its diagonal."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 1 and array.shape[0] == size:
        array = np.diag(array)
    return _finite_array(array, name, (size, size))


def _check_spd(matrix: np.ndarray, name: str) -> None:
    if not np.allclose(matrix, matrix.T, rtol=1e-9, atol=1e-12 * max(1.0, float(np.max(np.abs(matrix))))):
        raise InputError(f"{name} is not symmetric; pass a symmetric stiffness matrix")
    try:
        np.linalg.cholesky(matrix)
    except np.linalg.LinAlgError:
        raise InputError(f"{name} is not positive definite; every stiffness must be > 0") from None


def grasp_stiffness(G, J, Kq, Kc) -> np.ndarray:
    """Grasp stiffness K = G (Kc⁻¹ + J Kq⁻¹ Jᵀ)⁻¹ Gᵀ (SynGrasp), 6 × 6, about c in W.

    (Q9) Displace the object by a small twist u = (δp_c; δθ) with the hand's joint references
    held. The object's points at the contacts move by Gᵀ u (Q2), the hand's contact points by
    J δq. The contact springs carry f = -Kc (Gᵀ u - J δq) (force of the hand on the object,
    opposing the relative motion). The joints balance the contact reaction -f:
    Kq δq = Jᵀ(-f), so δq = -Kq⁻¹ Jᵀ f. Substituting,
    (Kc⁻¹ + J Kq⁻¹ Jᵀ) f = -Gᵀ u — contact and joint compliances in series — and the hand's
    wrench on the object is G f = -K u with K as above: the external wrench needed to hold
    the object displaced by u is K u. K is symmetric positive semidefinite, rank = rank(G).
    Units: rows/columns (translation m, rotation rad) → (N, N m); blocks N/m, N, N m/rad.

    Args:
        G: (6, 3k) grasp matrix (:func:`grasp_matrix`, forces in W).
        J: (3k, nq) hand Jacobian: velocities of the hand's contact points, in W, per q̇.
        Kq: (nq, nq) joint stiffness (N m/rad or N/m per joint), or its diagonal (nq,).
        Kc: (3k, 3k) contact stiffness in W (N/m) (:func:`contact_stiffness_matrix`), or (3k,).

    Raises:
        InputError: wrong shapes, NaN, a non-symmetric or non-positive-definite stiffness,
            or a numerically singular compliance sum.
    """
    G = np.asarray(G, dtype=float)
    if G.ndim != 2 or G.shape[1] == 0 or G.shape[1] % 3 != 0:
        raise InputError(f"G has shape {G.shape}; expected (6, 3k) with k >= 1 contacts")
    G = _finite_array(G, "G", (G.shape[0], G.shape[1]))
    m = G.shape[1]
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or J.shape[0] != m or J.shape[1] == 0:
        raise InputError(f"J has shape {J.shape}; expected ({m}, nq) to match G's {m} force columns")
    J = _finite_array(J, "J", (m, J.shape[1]))
    Kq = _square_matrix(Kq, "Kq", J.shape[1])
    Kc = _square_matrix(Kc, "Kc", m)
    _check_spd(Kq, "Kq")
    _check_spd(Kc, "Kc")
    compliance = np.linalg.inv(Kc) + J @ np.linalg.solve(Kq, J.T)
    compliance = 0.5 * (compliance + compliance.T)
    if np.linalg.cond(compliance) > 1e12:
        raise InputError("Kc⁻¹ + J Kq⁻¹ Jᵀ is numerically singular; check the stiffness magnitudes")
    K = G @ np.linalg.solve(compliance, G.T)
    return 0.5 * (K + K.T)


@dataclasses.dataclass(frozen=True)
class StiffnessSummary:
    """What a report prints about a 6 × 6 grasp stiffness K (Q9).

    Args:
        principal: eigenvalues of S K S, ascending, S = diag(1, 1, 1, 1/ρ, 1/ρ, 1/ρ), all in
            N/m (rotations measured as arc length ρ δθ); with ρ = 1 m the eigenvalues of K.
        principal_directions: (6, 6) eigenvectors (columns) of S K S.
        translational_N_per_m: eigenvalues of the 3 × 3 block K_tt (force per translation).
        translational_directions: its eigenvectors (columns), in W.
        rotational_Nm_per_rad: eigenvalues of the 3 × 3 block K_rr (torque per rotation).
        rotational_directions: its eigenvectors (columns), in W.
        torque_scale_m: ρ used for ``principal``.
    """

    principal: np.ndarray
    principal_directions: np.ndarray
    translational_N_per_m: np.ndarray
    translational_directions: np.ndarray
    rotational_Nm_per_rad: np.ndarray
    rotational_directions: np.ndarray
    torque_scale_m: float

    def as_dict(self) -> dict:
        return {key: (value.tolist() if isinstance(value, np.ndarray) else value)
                for key, value in dataclasses.asdict(self).items()}


def stiffness_summary(K, *, torque_scale_m: float = 1.0) -> StiffnessSummary:
    """Principal stiffnesses of K and of its translational and rotational blocks."""
    K = _finite_array(K, "K", (6, 6))
    rho = _check_torque_scale(torque_scale_m)
    K = 0.5 * (K + K.T)
    scale = np.diag([1.0, 1.0, 1.0, 1.0 / rho, 1.0 / rho, 1.0 / rho])
    principal, directions = np.linalg.eigh(scale @ K @ scale)
    translational, translational_directions = np.linalg.eigh(K[:3, :3])
    rotational, rotational_directions = np.linalg.eigh(K[3:, 3:])
    return StiffnessSummary(principal=principal, principal_directions=directions,
                            translational_N_per_m=translational,
                            translational_directions=translational_directions,
                            rotational_Nm_per_rad=rotational, rotational_directions=rotational_directions,
                            torque_scale_m=rho)
