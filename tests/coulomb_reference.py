r"""An independent quasi-static Coulomb closing of the planar finger, for the tests to compare with.

It imports nothing from drake_hand: the finger's numbers are read here from the model files
(`read_finger`: the SDF with xml.etree, the companion tendon YAML with yaml), the kinematics and
the contact geometry are written here, and friction is modelled in a different way from the
library's (penalties and a return mapping instead of a convex program per step), so that
agreement means something.

Model. A serial chain of n links in the plane; joint O_j at the proximal end of link j, q_j the
angle of link j relative to link j-1 (flexion positive), absolute angle and axis

    theta_j = q_1 + ... + q_j,   x_j = (cos theta_j, sin theta_j),   O_{j+1} = O_j + l_j x_j      (1)

Link j is a capsule of radius d_j (its palmar contact-surface offset) around the segment
[O_j, O_{j+1}]. A fixed cylinder normal to the plane is a circle of centre c and radius R. The
closest point of the segment to c, the unit normal from the finger toward the object, the gap,
the contact point on the finger's surface and the tangent are

    s = clip((c - O_j) . x_j, 0, l_j),  p = O_j + s x_j,  n = (c - p)/|c - p|,
    phi = |c - p| - R - d_j,  P = p + d_j n,  t = -E n = (n_y, -n_x)                             (2)

(E = [[0, -1], [1, 0]]; on the palmar face n = E x_j and t = x_j, the link's distal axis).

Contact law (penalty, elasto-plastic friction). Normal force, trial tangential force and
its return mapping onto the Coulomb cone:

    f_n = k_n max(0, -phi)                                                                      (3)
    u_trial = u_e,old + t . (X_j(q) P_j - X_j(q_old) P_j),   f_trial = -k_t u_trial             (4)
    f_t = f_trial if |f_trial| <= mu f_n, else mu f_n sign(f_trial) (slip);  u_e = -f_t / k_t    (5)

P_j in (4) is the contact point expressed in link j's frame at the current q: X_j(q) P_j -
X_j(q_old) P_j is the displacement of that material point of the link over the step (the object
is fixed), so rolling adds nothing and sliding adds its slip; u_e is the elastic tangential
displacement carried from step to step (reset to 0 when the contact opens). A sticking contact
holds its material point to within mu f_n / k_t; it cannot creep at rest, because a step that
does not move the finger adds nothing to u_e. The force on the link is F = -f_n n + f_t t at P,
so f_t is the friction the object exerts on the link along t.

Statics. Joint torques of the tendon and the springs (gravity off), the contacts and a stiff
penalty at the joint limits:

    tau = T r - K (q - q0) + sum_contacts sum_{k <= j} (P - O_k) x F + tau_limit(q)              (6)
    tau_limit,k = k_lim (max(0, lower_k - q_k) - max(0, q_k - upper_k))                           (7)

Closing. T ramps from 0 (straight finger, q = 0) to its final value in equal steps; each step
solves tau(q) = 0 (6) by a semismooth Newton method from the previous step's motion, with the
Jacobian of the current branch (contact set and stick/slip frozen) by central differences (all 2n
perturbed configurations in one vectorised evaluation), full steps first and a backtracking line
search on |tau| if they fail; a step whose Newton iteration does not converge is split in halves.
A step in which a contact closes or opens or switches between stick and slip is split in halves
until it is shorter than 1e-7 T: the events are located, so no tangential displacement is
counted before a contact closes and a switch happens where it does (without this the error is
first order in the step: a micrometre of misplaced slip at a sticking contact moves its force by
millinewtons, the stiff PRB joints behind it). u_e is updated by (5) only when a step has
converged. The last step's solution is the rest state: at constant T another step adds nothing
to (4), so nothing creeps.

Convergence (the default k_n = k_t = 1e8 N/m, 250 steps, measured on the test placements):
halving the step changes no force by more than ~1e-7 of the largest; the penalty's compliance
(1/k, first order) leaves up to ~8e-5 (doubling k).
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"


@dataclasses.dataclass(frozen=True)
class PlanarFinger:
    """The finger's numbers, read from its model files (SI units).

    Args:
        link_lengths_m: l_j, joint O_j to O_{j+1} (the last: to the fingertip frame).
        pulley_radii_m: r_j, tendon moment arm at O_j.
        stiffness_Nm_per_rad: k_j of the joint springs.
        spring_reference_rad: q0_j.
        lower_rad, upper_rad: joint limits.
        surface_offset_m: d_j, the capsule radius (link axis to palmar face).
    """

    link_lengths_m: np.ndarray
    pulley_radii_m: np.ndarray
    stiffness_Nm_per_rad: np.ndarray
    spring_reference_rad: np.ndarray
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    surface_offset_m: np.ndarray

    @property
    def num_links(self) -> int:
        return len(self.link_lengths_m)


def _pose(element: ET.Element | None) -> np.ndarray:
    if element is None or element.text is None:
        return np.zeros(6)
    return np.array([float(value) for value in element.text.split()])


def read_finger(sdf_path: Path = MODELS_DIR / "finger.sdf",
                tendons_path: Path = MODELS_DIR / "finger.tendons.yaml") -> PlanarFinger:
    """Reads the planar finger from its SDF (links, joints, springs, limits, tip) and tendon YAML."""
    model = ET.parse(sdf_path).getroot().find("model")
    link_origin = {}
    for link in model.findall("link"):
        pose = _pose(link.find("pose"))
        # The planar reading assumes links placed along the straight finger, unrotated, in z = 0.
        assert np.allclose(pose[1:], 0.0), f"{link.get('name')}: pose {pose} is not on the straight finger's x axis"
        link_origin[link.get("name")] = pose[0]
    tendons = yaml.safe_load(Path(tendons_path).read_text())
    names = [joint["name"] for joint in tendons["joints"]]
    joints = {joint.get("name"): joint for joint in model.findall("joint")}
    children, stiffness, reference, lower, upper = [], [], [], [], []
    for name in names:
        joint = joints[name]
        assert joint.get("type") == "revolute" and joint.find("pose") is None, f"{name}: not a plain revolute joint"
        assert np.allclose([float(v) for v in joint.find("axis/xyz").text.split()], [0, 0, 1]), f"{name}: axis not z"
        children.append(joint.find("child").text.strip())
        stiffness.append(float(joint.find("axis/dynamics/spring_stiffness").text))
        reference.append(float(joint.find("axis/dynamics/spring_reference").text))
        lower.append(float(joint.find("axis/limit/lower").text))
        upper.append(float(joint.find("axis/limit/upper").text))
    origins = [link_origin[child] for child in children]
    tip_name = tendons["tip_frame"]
    tip = next(frame for frame in model.findall("frame") if frame.get("name") == tip_name)
    tip_pose = tip.find("pose")
    assert tip_pose.get("relative_to") == children[-1] and np.allclose(_pose(tip_pose)[1:], 0.0)
    lengths = np.diff(np.array([*origins, origins[-1] + _pose(tip_pose)[0]]))
    offsets = {link["name"]: link["contact_surface_offset_m"] for link in tendons["links"]}
    return PlanarFinger(
        link_lengths_m=lengths,
        pulley_radii_m=np.array([joint["pulley_radius_m"] for joint in tendons["joints"]], dtype=float),
        stiffness_Nm_per_rad=np.array(stiffness),
        spring_reference_rad=np.array(reference),
        lower_rad=np.array(lower),
        upper_rad=np.array(upper),
        surface_offset_m=np.array([offsets[child] for child in children], dtype=float),
    )


@dataclasses.dataclass(frozen=True)
class ReferenceContact:
    """One loaded contact at rest.

    Args:
        link: 1-based link; object: 0-based cylinder.
        normal_force_N: f_n of (3); tangential_force_N: f_t of (5), along t on the link.
        gap_m: phi (negative: the penalty's penetration).
        slipping: the contact slid in the last step that moved it (the return mapping projected it
            onto the cone: it is on the cone's edge).
        point_m: the contact point P of (2) in the base frame; along_link_m: s of (2).
    """

    link: int
    object: int
    normal_force_N: float
    tangential_force_N: float
    gap_m: float
    slipping: bool
    point_m: tuple[float, float]
    along_link_m: float

    @property
    def cone_ratio(self) -> float:
        """|f_t| / (mu f_n) is 1 on the cone's edge (needs mu > 0)."""
        return abs(self.tangential_force_N) / self.normal_force_N


@dataclasses.dataclass(frozen=True)
class ReferenceResult:
    """The rest state of the reference closing.

    Args:
        q_rad: joint angles at rest.
        contacts: the loaded contacts, by (link, object).
        residual_Nm: max |tau| of (6) at rest.
        steps: converged tendon steps (including split ones); newton_iterations: in all.
        events: steps in which a contact closed or opened or switched between stick and slip.
        loose_steps: event steps accepted at |tau| < 1e-6 N m instead of the tolerance (Newton cycled).
        at_limit: 1-based joints beyond a limit (the penalty (7) loaded).
        ramp_end_contacts: the contacts at the end of the ramp, before the held steps.
    """

    q_rad: np.ndarray
    contacts: tuple[ReferenceContact, ...]
    residual_Nm: float
    steps: int
    newton_iterations: int
    events: int
    loose_steps: int
    at_limit: tuple[int, ...]
    ramp_end_contacts: tuple[ReferenceContact, ...]

    def forces(self) -> dict[int, tuple[float, float]]:
        """(f_n, f_t) by link (one object)."""
        return {c.link: (c.normal_force_N, c.tangential_force_N) for c in self.contacts}


class ReferenceClosing:
    """The penalty/return-mapping closing of (1)-(7) on fixed cylinders.

    Args:
        finger: from `read_finger`.
        cylinders: (diameter_m, (x_m, y_m)) per fixed cylinder, centre in the finger base frame.
        mu: Coulomb friction coefficient.
        normal_stiffness_N_per_m, tangential_stiffness_N_per_m: k_n, k_t of (3)-(5).
        limit_stiffness_Nm_per_rad: k_lim of (7).
    """

    def __init__(self, finger: PlanarFinger, cylinders: Sequence[tuple[float, tuple[float, float]]], mu: float,
                 *, normal_stiffness_N_per_m: float = 1e8, tangential_stiffness_N_per_m: float = 1e8,
                 limit_stiffness_Nm_per_rad: float = 1e3) -> None:
        self.finger = finger
        self.mu = float(mu)
        self.k_n = float(normal_stiffness_N_per_m)
        self.k_t = float(tangential_stiffness_N_per_m)
        self.k_lim = float(limit_stiffness_Nm_per_rad)
        self.centers_m = np.array([center for _, center in cylinders], dtype=float).reshape(-1, 2)
        self.radii_m = np.array([diameter / 2.0 for diameter, _ in cylinders], dtype=float)
        # Broadcast shapes (1, n, m) of the pair arrays: link j, cylinder c.
        self._centers = (self.centers_m[:, 0] + 1j * self.centers_m[:, 1])[None, None, :]
        self._radii = self.radii_m[None, None, :]
        self._lengths = finger.link_lengths_m[None, :, None]
        self._offsets = finger.surface_offset_m[None, :, None]

    # -- (1)-(2) for a batch of configurations -------------------------------------------------------
    # Plane vectors are complex numbers v = v_x + i v_y: E v = i v, a . b = Re(conj(a) b),
    # a x b = Im(conj(a) b), and the link frame's rotation is exp(i theta).

    def _chain(self, q: np.ndarray):
        """Axes x_j = exp(i theta_j) and joint origins O_j of (1) for q of shape (B, n)."""
        axes = np.exp(1j * np.cumsum(q, axis=-1))
        ends = np.cumsum(self.finger.link_lengths_m * axes, axis=-1)
        origins = np.concatenate([np.zeros((q.shape[0], 1)), ends[:, :-1]], axis=-1)
        return axes, origins

    def _geometry(self, q: np.ndarray):
        """(2) for every (link, cylinder) pair, each (B, n, m): gap, normal n, point P, along s,
        P in the link frame (complex), and the joint origins (B, n)."""
        axes, origins = self._chain(q)
        x_j, o_j = axes[:, :, None], origins[:, :, None]
        along = np.clip((np.conj(x_j) * (self._centers - o_j)).real, 0.0, self._lengths)
        closest = o_j + along * x_j
        offset = self._centers - closest
        distance = np.abs(offset)
        normal = offset / distance
        gap = distance - self._radii - self._offsets
        point = closest + self._offsets * normal
        return gap, normal, point, along, (point - o_j) * np.conj(x_j), origins

    def _material_point(self, q_old: np.ndarray, p_local: np.ndarray) -> np.ndarray:
        """X_j(q_old) P_j: where the material points p_local (B, n, m) of each link were at q_old (n,)."""
        axes, origins = self._chain(q_old[None, :])
        return origins[:, :, None] + p_local * axes[:, :, None]

    # -- (3)-(7) ---------------------------------------------------------------------------------

    def _torques(self, q: np.ndarray, tendon_N: float, q_old: np.ndarray, u_old: np.ndarray,
                 branch: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        """tau of (6) for q (B, n), with the contact forces of (3)-(5) given the last step's state.

        ``branch`` (active, slipping, sign of f_trial), each (n, m), freezes the piecewise choices of
        (3) and (5) at those of another q: the smooth branch whose derivative Newton uses.
        """
        finger = self.finger
        gap, normal, point, along, p_local, origins = self._geometry(q)
        tangent = -1j * normal  # t = -E n
        du = (np.conj(tangent) * (point - self._material_point(q_old, p_local))).real
        f_trial = -self.k_t * (u_old + du)  # (4)
        if branch is None:
            active = gap < 0
            f_n = self.k_n * np.maximum(0.0, -gap)  # (3)
            slipping = np.abs(f_trial) > self.mu * f_n
            sign = np.sign(f_trial)
        else:
            active, slipping, sign = branch
            f_n = np.where(active, -self.k_n * gap, 0.0)
        f_t = np.where(active, np.where(slipping, self.mu * f_n * sign, f_trial), 0.0)  # (5)
        force = -f_n * normal + f_t * tangent  # on link j at P
        # sum_{j >= k} (P - O_k) x F = sum_{j >= k} P x F - O_k x sum_{j >= k} F.
        moment_P = (np.conj(point) * force).imag.sum(axis=-1)  # (B, n)
        force_j = force.sum(axis=-1)
        outboard_moment = np.cumsum(moment_P[:, ::-1], axis=-1)[:, ::-1]
        outboard_force = np.cumsum(force_j[:, ::-1], axis=-1)[:, ::-1]
        contact = outboard_moment - (np.conj(origins) * outboard_force).imag
        limit = self.k_lim * (np.maximum(0.0, finger.lower_rad - q) - np.maximum(0.0, q - finger.upper_rad))  # (7)
        tau = (tendon_N * finger.pulley_radii_m - finger.stiffness_Nm_per_rad * (q - finger.spring_reference_rad)
               + contact + limit)  # (6)
        state = dict(gap=gap, f_n=f_n, f_t=f_t, f_trial=f_trial, active=active, slipping=slipping & active,
                     sign=sign, point=point, along=along, u_e=np.where(active, -f_t / self.k_t, 0.0))
        return tau, state

    def _newton(self, q0: np.ndarray, tendon_N: float, q_old: np.ndarray, u_old: np.ndarray,
                tolerance_Nm: float, max_iterations: int = 30):
        """Solves tau(q) = 0 from the guess q0; returns (q, iterations) or (None, iterations).

        Semismooth Newton: full steps first (a step that crosses a stick/slip or contact switch is
        not a descent step of the old branch, so a line search there stalls), then, if that did not
        converge, the same iteration damped by a backtracking line search on |tau|.
        """
        used, self._best = 0, (math.inf, None)
        for damped, budget in ((False, 12), (True, max_iterations)):
            q, iterations = self._newton_pass(q0, tendon_N, q_old, u_old, tolerance_Nm, budget, damped)
            used += iterations
            if q is not None:
                return q, used
        # Active set: Newton cycles between branches where a contact carries a micronewton (closing
        # at a joint, where two links touch the object at one point). Solve on a fixed branch
        # (smooth), then switch the pairs whose branch the solution contradicts, until consistent.
        q = self._best[1] if self._best[1] is not None else q0
        state = self._torques(q[None], tendon_N, q_old, u_old)[1]
        branch = (state["active"][:1], state["slipping"][:1], state["sign"][:1])
        for _ in range(8):
            solution, iterations = self._newton_pass(q, tendon_N, q_old, u_old, tolerance_Nm, max_iterations,
                                                     False, branch)
            used += iterations
            if solution is None:
                return None, used
            q = solution
            branch, consistent = self._consistent_branch(q, tendon_N, q_old, u_old, branch)
            if consistent:
                return q, used
        return None, used

    def _consistent_branch(self, q, tendon_N, q_old, u_old, branch):
        """The branch the contact law (3), (5) gives at q, keeping ``branch`` where q is on a tie."""
        active, slipping, sign = (b[0] for b in branch)
        state = self._torques(q[None], tendon_N, q_old, u_old, branch)[1]
        gap, f_trial = state["gap"][0], state["f_trial"][0]
        bound = self.mu * self.k_n * np.maximum(-gap, 0.0)
        slack = 1e-15  # m of gap, and that times k of force: round-off
        new_active = np.where(gap < -slack, True, np.where(gap > slack, False, active))
        new_slipping = np.where(np.abs(f_trial) > bound * (1 + 1e-9) + self.k_t * slack, True,
                                np.where(np.abs(f_trial) < bound * (1 - 1e-9) - self.k_t * slack, False, slipping))
        new_sign = np.where(np.abs(f_trial) > self.k_t * slack, np.sign(f_trial), sign)
        consistent = (np.array_equal(new_active, active) and np.array_equal(new_slipping[active], slipping[active])
                      and np.array_equal(new_sign[active & slipping], sign[active & slipping]))
        return (new_active[None], new_slipping[None], new_sign[None]), consistent

    def _newton_pass(self, q0, tendon_N, q_old, u_old, tolerance_Nm, max_iterations, damped, fixed=None):
        """Newton on tau (on the branch ``fixed`` throughout if given)."""
        n = self.finger.num_links
        h = 1e-9  # rad: moves a point by < 1e-10 m
        shifts = np.concatenate([h * np.eye(n), -h * np.eye(n)])
        q = q0.copy()
        tau, state = self._torques(q[None], tendon_N, q_old, u_old, fixed)
        tau = tau[0]
        for iteration in range(max_iterations + 1):
            residual = np.max(np.abs(tau))
            if residual < tolerance_Nm:
                return q, iteration
            if residual < self._best[0]:
                self._best = (residual, q)
            if iteration == max_iterations:
                break
            # The Jacobian of the branch (contact set, stick/slip) at q: central differences on it are
            # exact to O(h^2) even where q sits next to a switch.
            branch = fixed or (state["active"][:1], state["slipping"][:1], state["sign"][:1])
            perturbed = self._torques(q[None] + shifts, tendon_N, q_old, u_old, branch)[0]
            jacobian = (perturbed[:n] - perturbed[n:]).T / (2 * h)  # d tau / d q
            try:
                dq = np.linalg.solve(jacobian, -tau)
            except np.linalg.LinAlgError:
                return None, iteration
            if not np.all(np.isfinite(dq)) or np.max(np.abs(dq)) > 0.5:
                return None, iteration
            norm, alpha = np.linalg.norm(tau), 1.0
            while True:
                trial = q + alpha * dq
                tau_trial, state_trial = self._torques(trial[None], tendon_N, q_old, u_old, fixed)
                if not damped or np.linalg.norm(tau_trial[0]) < (1 - 1e-4 * alpha) * norm:
                    break
                alpha *= 0.5
                if alpha < 1e-6:
                    # No decrease left: converged if that is round-off near the tolerance.
                    return (q, iteration) if np.max(np.abs(tau)) < 100 * tolerance_Nm else (None, iteration)
            q, tau, state = trial, tau_trial[0], state_trial
        return None, max_iterations

    def close(self, tendon_N: float, *, steps: int = 250, tolerance_Nm: float | None = None,
              event_resolution: float = 1e-7, hold_steps: int = 0) -> ReferenceResult:
        """Ramps T from 0 to ``tendon_N`` in ``steps`` equal steps from the straight finger, then holds
        it for ``hold_steps`` more steps; returns the rest state.

        A step in which a contact closes or opens, or changes between sticking and slipping, is split
        in halves until it is shorter than ``event_resolution * tendon_N``: the events are located to
        that resolution, so the part of a step before a contact closes adds no tangential
        displacement to (4), and stick/slip switches happen where they do, not at the step's end.
        """
        n, m = self.finger.num_links, len(self.radii_m)
        if tolerance_Nm is None:
            # Round-off of k (phi) is ~1e-17 m * k, times a lever of ~0.05 m; 20 times that.
            tolerance_Nm = 1e-18 * max(self.k_n, self.k_t, 1e7)
        q = np.zeros(n)
        u_e = np.zeros((n, m))
        active = slipping = np.zeros((n, m), dtype=bool)
        # A stack: the next target is popped from the end (the ramp, then the held steps).
        pending = [tendon_N] * hold_steps + [tendon_N * k / steps for k in range(steps, 0, -1)]
        tension = tension_previous = 0.0
        q_previous, smooth = q, False
        done = iterations = splits = events = loose = 0
        loose_tolerance_Nm = 1e-6
        ramp_end = None
        shortest_N = event_resolution * tendon_N
        while pending:
            target = pending.pop()
            # Guess: the last step's motion, scaled to this step (the state itself after an event).
            guess = q + (q - q_previous) * ((target - tension) / max(tension - tension_previous, 1e-300))
            solution, used = self._newton(guess if smooth else q, target, q, u_e, tolerance_Nm)
            if solution is None and smooth:
                solution, more = self._newton(q, target, q, u_e, tolerance_Nm)
                used += more
            iterations += used
            if solution is None and target - tension <= shortest_N and self._best[0] < loose_tolerance_Nm:
                # A step as short as the event resolution whose semismooth Newton cycles between
                # branches (a contact closing with a micronewton at a joint, where both links touch):
                # its best iterate, whose residual leaves < 1e-4 N at a 1 cm lever.
                solution = self._best[1]
                loose += 1
            if solution is None:
                splits += 1
                if splits > 100000 or abs(target - tension) < 1e-3 * shortest_N:
                    raise RuntimeError(f"reference closing stuck at T = {target:.6g} N (q = {q})")
                pending.extend([target, 0.5 * (tension + target)])  # two half steps
                continue
            _, state = self._torques(solution[None], target, q, u_e)
            new_active = state["active"][0]
            # Stick or slip, decided only off the cone's edge (on it both give the same force).
            ratio = np.abs(state["f_trial"][0]) / np.maximum(self.mu * state["f_n"][0], 1e-300)
            new_slipping = np.where(ratio > 1 + 1e-6, True, np.where(ratio < 1 - 1e-6, False, slipping))
            changed = new_active != active
            if self.mu > 0:
                changed |= active & new_active & (new_slipping != slipping)
            if changed.any() and target - tension > shortest_N:
                splits += 1
                pending.extend([target, 0.5 * (tension + target)])
                continue
            events += int(changed.any())
            u_e, active, slipping = state["u_e"][0], new_active, new_slipping & new_active
            smooth = not changed.any() and target > tension
            q_previous, tension_previous = q, tension
            q, tension = solution, target
            done += 1
            if hold_steps and len(pending) == hold_steps:
                ramp_end = self._contacts(q, tension, u_e, slipping)[0]
        return self._result(q, tension, u_e, slipping, done, iterations, events, loose, ramp_end)

    def _contacts(self, q: np.ndarray, tension: float, u_e: np.ndarray, slipping: np.ndarray):
        tau, state = self._torques(q[None], tension, q, u_e)
        contacts = []
        for j, c in zip(*np.nonzero(state["active"][0])):
            contacts.append(ReferenceContact(
                link=int(j) + 1, object=int(c), normal_force_N=float(state["f_n"][0, j, c]),
                tangential_force_N=float(state["f_t"][0, j, c]), gap_m=float(state["gap"][0, j, c]),
                slipping=bool(slipping[j, c]),
                point_m=(float(state["point"][0, j, c].real), float(state["point"][0, j, c].imag)),
                along_link_m=float(state["along"][0, j, c])))
        return tuple(contacts), float(np.max(np.abs(tau[0])))

    def _result(self, q, tension, u_e, slipping, done, iterations, events, loose, ramp_end) -> ReferenceResult:
        contacts, residual = self._contacts(q, tension, u_e, slipping)
        beyond = (q < self.finger.lower_rad) | (q > self.finger.upper_rad)
        return ReferenceResult(q_rad=q, contacts=contacts, residual_Nm=residual, steps=done,
                               newton_iterations=iterations, events=events, loose_steps=loose,
                               at_limit=tuple(int(k) + 1 for k in np.flatnonzero(beyond)),
                               ramp_end_contacts=ramp_end if ramp_end is not None else contacts)
