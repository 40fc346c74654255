r"""Closed-form kinetostatics of the finger (the article's Sec. 3, Eq. (1)-(11)).

Problem. A planar chain of n links touches an object at one point per contacted
link j. Given the joint angles q, the tendon tension T and the contact points,
find the normal contact forces f_j the finger presses on the object.

Notation (link frame j: x_j along the link, y_j = E x_j the palmar normal,
E = [[0, -1], [1, 0]]; theta_j = q_1 + ... + q_j the absolute angle of link j):

* r_kj, the vector from joint O_k to the contact point C_j on link j, with
  C_j = O_j + l_j^x x_j (+ d_j y_j, the palmar surface offset; d_j = 0 in the
  article, which puts contacts on the link axis).
* Eq. (2): the twist of C_j is xi_j = sum_{k<=j} qdot_k [1; E r_kj], i.e. the
  angular velocity w_j = sum_k qdot_k and the point velocity sum_k qdot_k E r_kj.
* Eq. (3)-(5): the contact wrench is zeta_j = f_j (mu_j x* + y* + eta_j z*):
  normal force f_j along y_j, tangential force f_t,j = mu_j f_j along x_j,
  rolling moment tau_j = eta_j f_j.
* Eq. (1) and (6), virtual power: M^T omega_a = sum_j zeta_j o xi_j = f^T J qdot,
  where the reciprocal product gives, since (E r).y_j = r.x_j and
  (E r).x_j = -r.y_j,

      J = J1 - mu J2 + eta J3,                                         Eq. (6)
      J1[j, k] = r_kj^T x_j,   J2[j, k] = r_kj^T y_j,   J3[j, k] = 1,    Eq. (7)

  lower triangular (k <= j), and with the link geometry

      r_kj^T x_j = l_j^x + sum_{m=k}^{j-1} l_m cos(theta_j - theta_m),   Eq. (8)
      r_kj^T y_j = d_j   - sum_{m=k}^{j-1} l_m sin(theta_j - theta_m).

* Eq. (10)-(11), the transmission: the actuator (tendon on the pulley of r_1)
  turns by qdot_a = sum_i (r_i / r_1) qdot_i, so omega_a = [qdot_a; qdot] =
  T* qdot with T* = [X; E_n], X = [1/X_1, -X_2/X_1, ..., -X_n/X_1],
  X_1 = 1, X_i = -r_i / r_1. With M = [M_a; M_1..M_n], M_a = T r_1 the actuator
  torque and M_i = -k_i (q_i - q0_i) the springs, T*^T M = T r + M_spring:
  the "pseudo-inverse" is exact.
* Eq. (9): with a contact on every link, J^T f = T*^T M, so f = J^-T T*^T M.

Contact subsets. With contacts on a set S of links only, J^T f = tau has n
equations and |S| unknowns. The closed form keeps |S| joint equations A and
treats the other joints as locked (their torque taken by a constraint):
f_S = (J[S, A]^T)^-1 tau_A. `active_joints` names the rules:
``elastic`` keeps the elastic joint of each contacted phalanx, ``contact``
keeps A = S, or an explicit A. A contact on every link is Eq. (9) under all
rules. Nothing non-square is ever solved by least squares.

Everything is vectorised over leading batch dimensions: ``q`` has shape
(..., n) and results (..., |S|).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence

import numpy as np

from drake_hand.errors import ContactSetError, InputError, SingularConfigurationError
from drake_hand.physics.geometry.contact import ContactSetForces
from drake_hand.physics.model.finger import Finger, check_tendon_N
from drake_hand.physics.model.kinematics import chain_frames

REDUCTIONS = ("elastic", "contact")
# A kept-joint Jacobian whose smallest pivot (or 1/condition number) falls
# below this fraction of the finger length is singular: the forces it would
# give are numerical noise, not physics.
SINGULAR_TOLERANCE = 1e-9
# Configurations per block of the batched back substitution (fits in L2 cache).
BLOCK = 4096


def jacobian_terms(
    q: np.ndarray,
    link_lengths_m: np.ndarray,
    contact_x_m: np.ndarray,
    contact_y_m: np.ndarray | float = 0.0,
    rows: Sequence[int] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J1, J2, J3 of Eq. (7)-(8) for the contact rows ``rows`` (1-based links).

    Args:
        q: joint angles, (..., n).
        link_lengths_m: l_m, (n,).
        contact_x_m: l_j^x of each row's contact, (..., len(rows)).
        contact_y_m: d_j, palmar offset of each row's contact (0 = on the axis).
        rows: contact links, default all 1..n.

    Returns:
        Three arrays (..., len(rows), n), zero above the diagonal k > j.
    """
    J1, J2, lower = _eq8(q, link_lengths_m, contact_x_m, contact_y_m, rows, with_J2=True)
    J3 = np.broadcast_to(lower, J1.shape)  # Eq. (7)
    return J1, J2, J3


def _eq8(q, link_lengths_m, contact_x_m, contact_y_m, rows, with_J2: bool):
    """Eq. (8) for rows j and columns k <= j; J2 only when asked (it costs half).

    The sum over m = k..j-1 of l_m x_m is p_j - p_k, with p_k = sum_{m<k} l_m x_m
    the position of joint O_k (prefix sums), so Eq. (8) reads
    r_kj^T x_j = l_j^x + (p_j - p_k)^T x_j and r_kj^T y_j = d_j + (p_j - p_k)^T y_j:
    n sines and cosines per configuration instead of n^2.
    """
    q = np.asarray(q, dtype=float)
    n = q.shape[-1]
    rows = np.arange(1, n + 1) if rows is None else np.asarray(rows, dtype=int)
    j = rows - 1
    cos_t, sin_t, p_x, p_y = chain_frames(q, link_lengths_m)  # p: joint O_k
    cos_j, sin_j = cos_t[..., j], sin_t[..., j]
    lower = (np.arange(n)[None, :] <= j[:, None]).astype(float)  # k <= j

    # Rows j on axis -2, joints k on axis -1.
    cos_row, sin_row = cos_j[..., None], sin_j[..., None]
    p_x_col, p_y_col = p_x[..., None, :], p_y[..., None, :]
    contact_x = np.asarray(contact_x_m, dtype=float)
    p_j_dot_x = p_x[..., j] * cos_j + p_y[..., j] * sin_j
    J1 = (contact_x + p_j_dot_x)[..., None] - (cos_row * p_x_col + sin_row * p_y_col)
    J1 *= lower
    if not with_J2:
        return J1, None, lower
    contact_y = np.asarray(contact_y_m, dtype=float)
    p_j_dot_y = p_y[..., j] * cos_j - p_x[..., j] * sin_j
    J2 = (contact_y + p_j_dot_y)[..., None] - (cos_row * p_y_col - sin_row * p_x_col)
    J2 *= lower
    return J1, J2, lower


def contact_jacobian(
    q: np.ndarray,
    link_lengths_m: np.ndarray,
    contact_x_m: np.ndarray,
    *,
    mu: np.ndarray | float = 0.0,
    eta: np.ndarray | float = 0.0,
    contact_y_m: np.ndarray | float = 0.0,
    rows: Sequence[int] | None = None,
) -> np.ndarray:
    """J = J1 - mu J2 + eta J3 (Eq. (6)); mu, eta per row or scalar."""
    mu = np.asarray(mu, dtype=float)
    eta = np.asarray(eta, dtype=float)
    J, J2, lower = _eq8(q, link_lengths_m, contact_x_m, contact_y_m, rows, with_J2=bool(np.any(mu)))
    if J2 is not None:
        J -= (mu[..., :, None] if mu.ndim else mu) * J2
    if np.any(eta):
        J += (eta[..., :, None] if eta.ndim else eta) * lower  # eta J3
    return J


def transmission_coefficients(pulley_radii_m: np.ndarray) -> np.ndarray:
    """X of Eq. (11): X_1 = 1, X_i = -r_i / r_1."""
    radii = np.asarray(pulley_radii_m, dtype=float)
    X = -radii / radii[0]
    X[0] = 1.0
    return X


def transmission_matrix(pulley_radii_m: np.ndarray) -> np.ndarray:
    """T* of Eq. (10), (n+1, n): omega_a = T* qdot, first row the actuator."""
    X = transmission_coefficients(pulley_radii_m)
    n = len(X)
    first_row = np.concatenate([[1.0 / X[0]], -X[1:] / X[0]])
    return np.vstack([first_row, np.eye(n)])


def input_torques(finger: Finger, q: np.ndarray, tendon_N: np.ndarray | float) -> np.ndarray:
    """M = [M_a, M_1, ..., M_n] of Eq. (1): actuator torque T r_1 and springs."""
    q = np.asarray(q, dtype=float)
    tendon = np.asarray(tendon_N, dtype=float)[..., None]
    actuator = tendon * finger.pulley_radii_m[0]
    springs = -finger.stiffness_Nm_per_rad * (q - finger.spring_reference_rad)
    batch = np.broadcast_shapes(actuator.shape[:-1], springs.shape[:-1])
    return np.concatenate(
        [np.broadcast_to(actuator, batch + (1,)), np.broadcast_to(springs, batch + springs.shape[-1:])],
        axis=-1,
    )


def applied_torques(finger: Finger, q: np.ndarray, tendon_N: np.ndarray | float) -> np.ndarray:
    """tau = T*^T M (Eq. (9)-(11)): the applied torques derived through the transmission, (..., n).

    The same concept as `drake_hand.physics.model.kinematics.applied_torques` (T r - K (q - q0)),
    derived here from the article's Eq. (10)-(11) so that the two can be compared.
    """
    T_star = transmission_matrix(finger.pulley_radii_m)
    return input_torques(finger, q, tendon_N) @ T_star


def active_joints(
    finger: Finger,
    contacts: Sequence[int],
    reduction: str | Sequence[int] = "elastic",
) -> tuple[int, ...]:
    """The kept joint equations A (1-based) for the contact links ``contacts``.

    ``elastic``: the elastic joint of each contacted phalanx (at most one
    contact per phalanx). ``contact``: A = S. A sequence: that explicit A.
    A contact on every link keeps every joint whatever the rule (Eq. (9)).
    """
    contacts = validate_contacts(finger, contacts)
    n = finger.num_links
    if len(contacts) == n:
        return tuple(range(1, n + 1))
    if isinstance(reduction, str):
        if reduction == "contact":
            return contacts
        if reduction != "elastic":
            raise InputError(f"unknown reduction {reduction!r}: use one of {REDUCTIONS} or a list of joints")
        by_phalanx: dict[str, list[int]] = {}
        for link in contacts:
            by_phalanx.setdefault(finger.phalanx_of(link), []).append(link)
        crowded = {name: links for name, links in by_phalanx.items() if len(links) > 1}
        if crowded:
            name, links = next(iter(crowded.items()))
            raise ContactSetError(
                f"the 'elastic' reduction keeps one joint per phalanx, but the {name} phalanx "
                f"has contacts on links {links}: use --reduction contact, explicit "
                "--active-joints, or the full Drake statics/equilibrium"
            )
        return tuple(finger.phalanges[name][0] for name in finger.phalanges if name in by_phalanx)
    kept = tuple(sorted(int(a) for a in reduction))
    if len(set(kept)) != len(kept) or any(not 1 <= a <= n for a in kept):
        raise ContactSetError(f"active joints {list(reduction)} must be distinct joints in 1..{n}")
    if len(kept) != len(contacts):
        raise ContactSetError(
            f"{len(contacts)} contacts need exactly {len(contacts)} active joints to be square, "
            f"got {len(kept)} ({list(kept)}); for other cases use the full Drake statics"
        )
    return kept


def one_contact_per_phalanx(finger: Finger) -> list[tuple[int, ...]]:
    """Every contact set with one link on each phalanx: the article's 8 sets {a, b, 7}."""
    return [tuple(links) for links in itertools.product(*finger.phalanges.values())]


def validate_contacts(finger: Finger, contacts: Sequence[int]) -> tuple[int, ...]:
    """Sorted, distinct, in-range 1-based contact links."""
    return sort_contacts(finger, contacts)[0]


def sort_contacts(finger: Finger, contacts: Sequence[int], *per_contact) -> tuple:
    """The contact links sorted, and every per-contact argument in the same order.

    A per-contact argument holds one value per contact on its last axis (in the
    order the links were given) or one value for all; it is permuted with the
    links so that values never end up beside the wrong link.
    """
    n = finger.num_links
    try:
        given = [int(c) for c in contacts]
        if any(int(c) != c for c in contacts):
            raise ValueError
    except (TypeError, ValueError):
        raise ContactSetError(f"contact links must be whole numbers, got {contacts!r}") from None
    if not given:
        raise ContactSetError("the contact set is empty: name at least one link")
    unknown = [c for c in given if not 1 <= c <= n]
    if unknown:
        raise ContactSetError(f"unknown link(s) {unknown}: this finger has links 1..{n}")
    if len(set(given)) != len(given):
        raise ContactSetError(f"contact links {given} repeat a link: one contact per link")
    order = np.argsort(given, kind="stable")
    permuted = []
    for values in per_contact:
        array = np.asarray(values, dtype=float)
        if array.ndim and array.shape[-1] == len(given) and len(given) > 1:
            array = array[..., order]
        permuted.append(array)
    return (tuple(int(given[i]) for i in order), *permuted)


def contact_positions(
    finger: Finger, contacts: Sequence[int], contact_at: np.ndarray | float
) -> np.ndarray:
    """l_j^x from fractions of each contact link's length, (..., |S|).

    A fraction must lie in (0, 1): 0 is the link's own joint and 1 the next
    joint, where the contact would sit on a joint; the last link allows 1 (tip).
    """
    contacts = np.asarray(contacts, dtype=int)
    fraction = np.asarray(contact_at, dtype=float)
    if fraction.ndim == 0 or fraction.shape[-1] == 1:
        fraction = np.broadcast_to(fraction[..., None] if fraction.ndim == 0 else fraction,
                                   fraction.shape[:-1] + (len(contacts),))
    if fraction.shape[-1] != len(contacts):
        raise InputError(
            f"{fraction.shape[-1]} contact positions given for {len(contacts)} contacts: "
            "give one fraction per contact link, or one for all"
        )
    if not np.all(np.isfinite(fraction)):
        raise InputError("contact positions hold NaN or infinity")
    is_last = contacts == finger.num_links
    upper_ok = np.where(is_last, fraction <= 1.0, fraction < 1.0)
    if np.any(fraction <= 0.0) or not np.all(upper_ok):
        bad = np.argwhere((fraction <= 0.0) | ~upper_ok)[0]
        link = int(contacts[bad[-1]])
        value = float(fraction[tuple(bad)])
        where = ("at its own joint" if value == 0 else "at the next joint" if value == 1
                 else "outside the link")
        raise ContactSetError(
            f"contact on link {link} at fraction {value:g} of its length lies {where}: "
            "a contact must lie strictly inside the link (0 < fraction < 1; 1 allowed on the last link)"
        )
    return fraction * finger.link_lengths_m[contacts - 1]


@dataclasses.dataclass(frozen=True)
class ContactForces(ContactSetForces):
    """Closed-form contact forces for one contact set over a batch (f_t = mu f, tau = eta f).

    Args:
        singular: (...,) True where J[S, A] was singular (forces NaN there);
            only ever True when asked with ``singular="nan"``.
    """

    singular: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """Every contact force of the set > 0, at a regular configuration."""
        return super().stable & ~self.singular


def _is_triangular(contacts: tuple[int, ...], kept: tuple[int, ...]) -> bool:
    # J[S, A] is lower triangular when a_i <= s_i < a_(i+1): contact s_i lies
    # proximal to every later kept joint, whose column is then zero in row i.
    # This holds for the 'elastic' and 'contact' rules and for Eq. (9).
    return all(a <= s for a, s in zip(kept, contacts)) and all(
        s < a for s, a in zip(contacts[:-1], kept[1:])
    )


def _back_substitution(finger, q, contacts, kept, contact_x, contact_y, mu, eta, tau_A, scale):
    """J[S, A]^T f = tau_A for triangular J[S, A], O(|S|) per configuration.

    Eq. (6)-(8) give every row as J[s, k] = r_ks^T (x_s - mu y_s) + eta with
    r_ks = C_s - p_k (contact point minus joint O_k), i.e.

        J[s, k] = g_s - p_k^T w_s,   w_s = x_s - mu_s y_s,   g_s = C_s^T w_s + eta_s,

    the moment about O_k of a unit normal force at C_s with its friction and
    rolling. J^T is upper triangular, so from the last kept joint back:

        f_i = (tau_(a_i) - G + p_(a_i)^T F) / (g_i - p_(a_i)^T w_i),

    with the suffix sums G = sum_(k>i) f_k g_k and F = sum_(k>i) f_k w_k.
    """
    count = len(contacts)
    batch = np.broadcast_shapes(q.shape[:-1], tau_A.shape[:-1], np.shape(contact_x)[:-1])
    size = int(np.prod(batch))
    if size > BLOCK:
        # Blocks that fit in cache: the same arithmetic, several times faster.
        q = np.broadcast_to(q, batch + q.shape[-1:]).reshape(size, -1)
        tau_A = np.broadcast_to(tau_A, batch + (count,)).reshape(size, count)
        contact_x = np.broadcast_to(contact_x, batch + (count,)).reshape(size, count)
        f, singular = np.empty((size, count)), np.empty(size, dtype=bool)
        for start in range(0, size, BLOCK):
            block = slice(start, start + BLOCK)
            f[block], singular[block] = _back_substitution(
                finger, q[block], contacts, kept, contact_x[block], contact_y, mu, eta, tau_A[block], scale
            )
        return f.reshape(batch + (count,)), singular.reshape(batch)
    # Joint axis first, so that each link's batch is one contiguous array.
    cos_t, sin_t, p_x, p_y = chain_frames(np.moveaxis(np.broadcast_to(q, batch + q.shape[-1:]), -1, 0),
                                          finger.link_lengths_m, axis=0)  # p: joint O_k
    tau_A = np.moveaxis(np.broadcast_to(tau_A, batch + (count,)), -1, 0)
    contact_x = np.moveaxis(np.broadcast_to(contact_x, batch + (count,)), -1, 0)
    # Every contact's row at once: w_s, g_s and the pivots J[s_i, a_i].
    rows, columns = np.asarray(contacts) - 1, np.asarray(kept) - 1
    shape = (count,) + (1,) * len(batch)
    mu_s, eta_s, offset_s = (np.asarray(v, dtype=float).reshape(shape) for v in (mu, eta, contact_y))
    cos_s, sin_s = cos_t[rows], sin_t[rows]
    w_x, w_y = cos_s + mu_s * sin_s, sin_s - mu_s * cos_s  # x_s - mu y_s, with y_s = (-sin, cos)
    C_x = p_x[rows] + contact_x * cos_s - offset_s * sin_s
    C_y = p_y[rows] + contact_x * sin_s + offset_s * cos_s
    g = C_x * w_x + C_y * w_y + eta_s
    p_ax, p_ay = p_x[columns], p_y[columns]
    pivot = g - (p_ax * w_x + p_ay * w_y)
    bad = np.abs(pivot) <= SINGULAR_TOLERANCE * scale
    singular = np.any(bad, axis=0)
    inverse_pivot = 1.0 / np.where(bad, 1.0, pivot)
    # The suffix recursion, last kept joint first.
    f = np.empty((count,) + batch)
    G = np.zeros(batch)
    F_x, F_y = np.zeros(batch), np.zeros(batch)
    for i in range(count - 1, -1, -1):
        f[i] = (tau_A[i] - G + p_ax[i] * F_x + p_ay[i] * F_y) * inverse_pivot[i]
        G += f[i] * g[i]
        F_x += f[i] * w_x[i]
        F_y += f[i] * w_y[i]
    return np.moveaxis(f, 0, -1), singular


def _general_solve(J_SA: np.ndarray, tau_A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J[S, A]^T f = tau_A by LU for any square J[S, A]; singular by condition number."""
    size = J_SA.shape[-1]
    inverse_condition = 1.0 / np.linalg.cond(J_SA)
    singular = ~(inverse_condition > SINGULAR_TOLERANCE)
    safe = np.where(singular[..., None, None], np.eye(size), J_SA)
    return np.linalg.solve(np.swapaxes(safe, -1, -2), tau_A[..., None])[..., 0], singular


def contact_forces(
    finger: Finger,
    q: np.ndarray,
    contacts: Sequence[int],
    tendon_N: np.ndarray | float,
    *,
    contact_at: np.ndarray | float = 0.5,
    mu: np.ndarray | float = 0.0,
    eta: np.ndarray | float = 0.0,
    reduction: str | Sequence[int] = "elastic",
    on_surface: bool = False,
    singular: str = "raise",
) -> ContactForces:
    """Closed-form contact forces f_S = (J[S, A]^T)^-1 tau_A (Eq. (6)-(11)).

    Args:
        finger: the finger parameters.
        q: joint angles (..., n), radians.
        contacts: contact links S (1-based).
        tendon_N: tendon tension T >= 0, scalar or (...,).
        contact_at: contact position as a fraction of each contact link's
            length, scalar or (..., |S|); the article uses 0.5.
        mu, eta: friction and rolling ratios, scalar or per contact (|S|,).
        reduction: ``elastic``, ``contact`` or explicit kept joints.
        on_surface: put contacts on the palmar face (the model's offsets)
            instead of the link axis (the article's zero-thickness links).
        singular: ``raise`` (default) raises at a singular configuration;
            ``nan`` marks it in ``ContactForces.singular`` with NaN forces.
    """
    contacts, contact_at, mu, eta = sort_contacts(finger, contacts, contact_at, mu, eta)
    kept = active_joints(finger, contacts, reduction)
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (finger.num_links,):
        raise InputError(f"q must have {finger.num_links} joint angles, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InputError("joint angles hold NaN or infinity")
    tendon = np.asarray(tendon_N, dtype=float)
    bad = ~np.isfinite(tendon) | (tendon < 0)
    if np.any(bad):
        check_tendon_N(tendon[bad].flat[0])
    for name, ratio in (("mu", mu), ("eta", eta)):
        ratio = np.asarray(ratio, dtype=float)
        if not np.all(np.isfinite(ratio)) or np.any(ratio < 0):
            raise InputError(f"{name} must be finite and >= 0, got {ratio}")
    if singular not in ("raise", "nan"):
        raise InputError(f"singular must be 'raise' or 'nan', got {singular!r}")

    if any(a > s for a, s in zip(kept, contacts)):
        # Structurally singular: kept joint a_i lies distal to contacts s_1..s_i,
        # so i+1 kept equations see only i contact forces.
        raise SingularConfigurationError(
            f"kept joints {list(kept)} cannot be balanced by contacts {list(contacts)}: "
            "a kept joint distal to every remaining contact feels no contact force"
        )
    count = len(contacts)
    contact_x = contact_positions(finger, contacts, contact_at)
    contact_y = finger.contact_surface_offset_m[np.asarray(contacts) - 1] if on_surface else np.zeros(count)
    mu = np.broadcast_to(np.asarray(mu, dtype=float), (count,))
    eta = np.broadcast_to(np.asarray(eta, dtype=float), (count,))
    columns = np.asarray(kept) - 1
    # tau_A of Eq. (9)-(11): T*^T M on the kept joints only.
    tau_A = applied_torques(finger, q, tendon)[..., columns]
    scale = float(np.sum(finger.link_lengths_m))
    if _is_triangular(contacts, kept):
        f, is_singular = _back_substitution(finger, q, contacts, kept, contact_x, contact_y, mu, eta, tau_A, scale)
    else:
        J = contact_jacobian(q, finger.link_lengths_m, contact_x, mu=mu, eta=eta,
                             contact_y_m=contact_y, rows=contacts)
        f, is_singular = _general_solve(J[..., columns], tau_A)
    f = np.where(is_singular[..., None], np.nan, f)
    if singular == "raise" and np.any(is_singular):
        where = tuple(np.argwhere(is_singular)[0]) if is_singular.ndim else ()
        q_bad = np.broadcast_to(q, is_singular.shape + q.shape[-1:])[where]
        raise SingularConfigurationError(
            f"J[S, A] for contacts {list(contacts)} and kept joints {list(kept)} is singular at "
            f"q = {np.array2string(q_bad, precision=4, separator=', ')} rad: a contact normal passes "
            "through a kept joint, so no finite force balances its torque"
        )
    return ContactForces(
        contacts=contacts,
        active_joints=kept,
        normal_N=f,
        tangential_N=mu * f,
        rolling_Nm=eta * f,
        singular=np.asarray(is_singular),
    )
