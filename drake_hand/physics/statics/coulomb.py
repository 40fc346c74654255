r"""Exact check of a frictional rest state: Coulomb's law by mode enumeration.

The quasi-static closing (`drake_hand.physics.quasistatic.finger`) solves a convex
relaxation of Coulomb friction: a sliding contact lifts off by mu |slip| and its
forces come from a program's duals. This module checks a final state without
that relaxation and without the closing's code: its geometry comes from the
closed-form gaps of `drake_hand.physics.geometry.objects` (not from SceneGraph), its
Jacobians from `drake_hand.physics.model.kinematics`, and its forces from an exact
complementarity problem solved by enumerating the contact modes.

The exact problem is one more quasi-static step from the state (q, T): unknowns
the joint step dq and, per candidate contact c (gap below CANDIDATE_GAP_m), the
normal force f_n, the friction force f_t on the link along t = -E n and the
rolling moment tau on the link about z:

    K dq - sum_c (J_n,c^T f_n,c + J_t,c^T f_t,c + J_w,c^T tau_c) = tau(q)        (equilibrium at q + dq)

with J_n = dphi/dq, J_t = t^T J_P, J_w the link's angular rate, and per contact
one of the modes

    separated:  f_n = f_t = tau = 0,                       phi + J_n dq >= 0
    touching:   phi + J_n dq = 0,                          f_n >= 0, and
        sticking:  J_t dq = 0,            |f_t| <= mu f_n
        sliding+:  f_t = -mu f_n,         J_t dq >= 0      (the force opposes the slip)
        sliding-:  f_t = +mu f_n,         J_t dq <= 0
      and for the rolling resistance (eta > 0) likewise with J_w dq, tau and eta.

Every assignment of modes is a square linear system; the consistent ones are the
exact Coulomb steps (all of them, since Coulomb friction need not give a unique
step). A rest state is exact when one of them has dq = 0: the check takes the
consistent solution with the smallest step, reports its step (rad) and modes, and
compares its forces with the ones given. It also measures the given state
directly: equilibrium residual (N m), cone and rolling violations (N, N m),
penetration and the gap of loaded contacts (m, the relaxation's lift-off), and,
for contacts that slid in the last step, how far their friction is from the cone
edge opposing the slip (N).

Where statics does not decide the forces the check says so (``indeterminate``):
three contacts with rolling resistance (9 force components, 7 joints), or a
contact on link 1 (its one joint balances only the moment of f_n and f_t). A
singular mode system is then solved in the least-squares sense, and of several
exact rest states the one nearest the given forces is compared.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence

import numpy as np

from drake_hand.errors import InputError
from drake_hand.physics.geometry.objects import Cylinder, face_gaps
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.model.kinematics import applied_torques, chain_pose

# Pairs closer than this (m) are candidate contacts of the enumeration.
CANDIDATE_GAP_m = 1e-6
# Enumeration limit: 10 modes per contact with rolling resistance, 4 without.
MAX_CANDIDATES = 4
# Tolerances of an exact solution's inequalities: far below the forces (~0.1 N), gaps
# and slips (~1e-6 m) the closing resolves, above the linear solves' round-off.
FORCE_TOL_N = 1e-9
MOMENT_TOL_Nm = 1e-12
DISPLACEMENT_TOL_m = 1e-12
ROTATION_TOL_rad = 1e-10
# Exact solutions whose steps differ by less than this (rad) are equally at rest.
REST_STEP_rad = 1e-8
# Two exact rest states with forces this close are one (N).
SAME_FORCES_N = 1e-7
# A given contact slid in its last step when it moved more than this along t (m).
SLIP_TOL_m = 1e-9


@dataclasses.dataclass(frozen=True)
class CoulombCheck:
    """The exact check of one rest state.

    Args:
        pairs: the candidate contacts (link, object) of the enumeration.
        modes: the exact solution's mode per candidate (``separated``, ``sticking``,
            ``sliding+``, ``sliding-``; with rolling resistance ``/rolling...`` appended).
        forces: the exact solution's (f_n, f_t, tau_roll) per candidate (N, N, N m).
        step_rad: max |dq| of the exact solution (0 for an exact rest state).
        solutions: number of distinct consistent mode solutions.
        indeterminate: the exact solution's system was singular (least squares).
        equilibrium_Nm: max |tau(q) + sum J^T f| of the given forces.
        cone_N: max(|f_t| - mu f_n, -f_n, 0) of the given forces.
        rolling_Nm: max(|tau_roll| - eta f_n, 0) of the given forces.
        penetration_m: max(-phi, 0) over all pairs.
        loaded_gap_m: max phi of a pair the given forces load (the relaxation's lift-off).
        edge_N: max |f_t + mu f_n sign(slip)| over contacts that slid (cone edge opposing slip).
        force_difference_N: max |given - exact| of f_n and f_t.
        moment_difference_Nm: max |given - exact| of tau_roll.
    """

    pairs: tuple[tuple[int, int], ...]
    modes: tuple[str, ...]
    forces: tuple[tuple[float, float, float], ...]
    step_rad: float
    solutions: int
    indeterminate: bool
    equilibrium_Nm: float
    cone_N: float
    rolling_Nm: float
    penetration_m: float
    loaded_gap_m: float
    edge_N: float
    force_difference_N: float
    moment_difference_Nm: float

    @property
    def largest_violation(self) -> dict[str, float]:
        """The largest violation per unit: forces (N), moments (N m), lengths (m)."""
        return {
            "N": max(self.cone_N, self.edge_N, self.force_difference_N),
            "N m": max(self.equilibrium_Nm, self.rolling_Nm, self.moment_difference_Nm),
            "m": max(self.penetration_m, self.loaded_gap_m),
        }

    def as_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["pairs"] = [list(pair) for pair in self.pairs]
        data["forces"] = [list(force) for force in self.forces]
        data["modes"] = list(self.modes)
        data["largest_violation"] = self.largest_violation
        return data


def _modes(mu: float, eta_m: float) -> list[tuple[str, str, str]]:
    tangential = ("stick", "slide+", "slide-") if mu > 0 else ("free",)
    rolling = ("stick", "roll+", "roll-") if eta_m > 0 else ("free",)
    return [("open", "", "")] + [("closed", t, w) for t in tangential for w in rolling]


def _mode_name(mode: tuple[str, str, str]) -> str:
    normal, tangential, rolling = mode
    if normal == "open":
        return "separated"
    name = {"stick": "sticking", "slide+": "sliding+", "slide-": "sliding-", "free": "sliding"}[tangential]
    if rolling in ("stick", "roll+", "roll-"):
        name += {"stick": "/rolling stuck", "roll+": "/rolling+", "roll-": "/rolling-"}[rolling]
    return name


def check_coulomb(
    finger: Finger,
    cylinders: Sequence[Cylinder],
    q_rad: np.ndarray,
    tendon_N: float,
    forces: Mapping[tuple[int, int], tuple[float, float, float]],
    *,
    mu: float,
    eta_m: float = 0.0,
    gravity: bool = False,
    slips_m: Mapping[tuple[int, int], float] | None = None,
) -> CoulombCheck:
    """Checks a rest state (q, T, forces per (link, object)) against Coulomb's law (module docstring)."""
    for name, value in (("mu", mu), ("eta_m", eta_m), ("tendon_N", tendon_N)):
        if not math.isfinite(value) or value < 0:
            raise InputError(f"{name} must be finite and >= 0, got {value}")
    q = np.asarray(q_rad, dtype=float)
    n = finger.num_links
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise InputError(f"q must hold {n} finite joint angles")
    gaps = face_gaps(finger, q, cylinders)
    pose = chain_pose(finger, q)
    rows = {pair: row for row, pair in enumerate(gaps.pairs)}
    for pair in forces:
        if pair not in rows:
            raise InputError(f"a force is given on {pair}, which is no (link, object) pair of this finger")
    m_all = len(gaps.pairs)
    J_n = gaps.gradient
    J_t = np.array([gaps.tangents[r] @ pose.point_jacobian(link, gaps.points_m[r])
                    for r, (link, _) in enumerate(gaps.pairs)]).reshape(m_all, n)
    J_w = np.array([(np.arange(n) < link).astype(float) for link, _ in gaps.pairs]).reshape(m_all, n)
    tau = applied_torques(finger, q, tendon_N, gravity)
    K = np.diag(finger.stiffness_Nm_per_rad)

    # -- the given state, measured directly ---------------------------------------------------------
    given = np.zeros((m_all, 3))
    for pair, value in forces.items():
        given[rows[pair]] = value
    equilibrium = tau + J_n.T @ given[:, 0] + J_t.T @ given[:, 1] + J_w.T @ given[:, 2]
    loaded = given[:, 0] > 0
    cone = max(0.0, float(np.max(np.abs(given[:, 1]) - mu * given[:, 0], initial=0.0)),
               float(np.max(-given[:, 0], initial=0.0)))
    rolling = max(0.0, float(np.max(np.abs(given[:, 2]) - eta_m * given[:, 0], initial=0.0)))
    edge = 0.0
    for pair, slip in (slips_m or {}).items():
        if abs(slip) > SLIP_TOL_m and pair in rows:
            f_n, f_t, _ = given[rows[pair]]
            edge = max(edge, abs(f_t + mu * f_n * math.copysign(1.0, slip)))

    # -- the exact step, by mode enumeration -------------------------------------------------------
    candidates = [r for r in range(m_all) if gaps.gap_m[r] < CANDIDATE_GAP_m]
    if len(candidates) > MAX_CANDIDATES:
        raise InputError(f"{len(candidates)} pairs touch: the mode enumeration handles at most {MAX_CANDIDATES}")
    m = len(candidates)
    size = n + 3 * m
    base = np.zeros((size, size))
    base[:n, :n] = K
    for c, r in enumerate(candidates):
        base[:n, n + 3 * c] = -J_n[r]
        base[:n, n + 3 * c + 1] = -J_t[r]
        base[:n, n + 3 * c + 2] = -J_w[r]
    rhs_base = np.zeros(size)
    rhs_base[:n] = tau
    others = [r for r in range(m_all) if r not in candidates]
    solutions = []
    for assignment in itertools.product(_modes(mu, eta_m), repeat=m):
        A, b = base.copy(), rhs_base.copy()
        for c, (r, (normal, tangential, roll)) in enumerate(zip(candidates, assignment)):
            i_n, i_t, i_w = n + 3 * c, n + 3 * c + 1, n + 3 * c + 2
            if normal == "open":
                A[i_n, i_n] = A[i_t, i_t] = A[i_w, i_w] = 1.0
                continue
            A[i_n, :n], b[i_n] = J_n[r], -gaps.gap_m[r]
            if tangential == "stick":
                A[i_t, :n] = J_t[r]
            else:
                A[i_t, i_t] = 1.0
                A[i_t, i_n] = {"slide+": mu, "slide-": -mu, "free": 0.0}[tangential]
            if roll == "stick":
                A[i_w, :n] = J_w[r]
            else:
                A[i_w, i_w] = 1.0
                A[i_w, i_n] = {"roll+": eta_m, "roll-": -eta_m, "free": 0.0}[roll]
        indeterminate = False
        try:
            if np.linalg.cond(A) > 1e12:
                raise np.linalg.LinAlgError
            z = np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            z = np.linalg.lstsq(A, b, rcond=1e-12)[0]
            if np.max(np.abs(A @ z - b)) > 1e-10:
                continue  # no solution in this mode
            indeterminate = True
        dq = z[:n]
        consistent = all(gaps.gap_m[r] + J_n[r] @ dq >= -DISPLACEMENT_TOL_m for r in others)
        for c, (r, (normal, tangential, roll)) in enumerate(zip(candidates, assignment)):
            if not consistent:
                break
            f_n, f_t, moment = z[n + 3 * c:n + 3 * c + 3]
            slip, turn = J_t[r] @ dq, J_w[r] @ dq
            if normal == "open":
                consistent = gaps.gap_m[r] + J_n[r] @ dq >= -DISPLACEMENT_TOL_m
                continue
            consistent = f_n >= -FORCE_TOL_N and {
                "stick": abs(f_t) <= mu * f_n + FORCE_TOL_N,
                "slide+": slip >= -DISPLACEMENT_TOL_m,
                "slide-": slip <= DISPLACEMENT_TOL_m,
                "free": True,
            }[tangential] and {
                "stick": abs(moment) <= eta_m * f_n + MOMENT_TOL_Nm,
                "roll+": turn >= -ROTATION_TOL_rad,
                "roll-": turn <= ROTATION_TOL_rad,
                "free": True,
            }[roll]
        if consistent:
            solutions.append((float(np.max(np.abs(dq), initial=0.0)), assignment, z, indeterminate))
    if not solutions:
        raise InputError("no exact Coulomb step exists from this state (every mode assignment is inconsistent): "
                         "the state is not a quasi-static rest state of this finger and objects")
    distinct = []
    for solution in sorted(solutions, key=lambda item: item[0]):
        if not any(np.max(np.abs(solution[2] - other[2]), initial=0.0) < 1e-9 for other in distinct):
            distinct.append(solution)
    # Several exact rest states (steps within REST_STEP_rad of the smallest) mean statics does not
    # decide the forces (e.g. a contact on link 1, whose one joint cannot balance f_n and f_t
    # separately): the one nearest the given forces is compared, and the check says so.
    smallest = distinct[0][0]
    resting = [solution for solution in distinct if solution[0] <= smallest + REST_STEP_rad]

    def exact_forces(z):
        exact = np.zeros((m_all, 3))
        for c, r in enumerate(candidates):
            exact[r] = z[n + 3 * c:n + 3 * c + 3]
        return exact

    step, assignment, z, indeterminate = min(resting, key=lambda item: np.max(np.abs(given - exact_forces(item[2]))))
    exact = exact_forces(z)
    # Rest states with other forces: statics does not decide. (A contact at impending slip is both
    # sticking on its cone's edge and sliding, with the same forces: one rest state.)
    indeterminate = indeterminate or any(np.max(np.abs(exact_forces(other[2]) - exact)) > SAME_FORCES_N
                                         for other in resting)
    difference = np.abs(given - exact)
    return CoulombCheck(
        pairs=tuple(gaps.pairs[r] for r in candidates),
        modes=tuple(_mode_name(mode) for mode in assignment),
        forces=tuple(tuple(float(v) for v in exact[r]) for r in candidates),
        step_rad=step,
        solutions=len(distinct),
        indeterminate=indeterminate,
        equilibrium_Nm=float(np.max(np.abs(equilibrium))),
        cone_N=cone,
        rolling_Nm=rolling,
        penetration_m=max(0.0, -float(np.min(gaps.gap_m, initial=0.0))),
        loaded_gap_m=max(0.0, float(np.max(gaps.gap_m[loaded], initial=0.0))),
        edge_N=edge,
        force_difference_N=float(np.max(difference[:, :2], initial=0.0)),
        moment_difference_Nm=float(np.max(difference[:, 2], initial=0.0)),
    )
