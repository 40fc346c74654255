r"""Full multibody statics of the finger from its Drake `MultibodyPlant`.

This is the independent check of the closed form (`drake_hand.physics.statics.closed_form`):
nothing here uses Eq. (7)-(8). The plant gives, at the configuration q,

* the contact Jacobians at each contact point C_j (on link j at l_j^x along
  the link axis, or on its palmar face): translational J_v,Cj (3 x n) and
  angular J_w,j (3 x n) in the world frame, from which the rows
  J_n = n_j^T J_v (normal y_j), J_t = t_j^T J_v (tangent x_j), J_w = z^T J_w;
* the applied generalized forces: the torsion springs (and, optionally,
  gravity) from the plant's own force elements, plus the tendon as the
  generalized force T dl/dq of its length l(q) = sum_i r_i q_i over the plant's
  joint positions (mapped to generalized velocities by the plant), not the
  closed form's transmission T* of Eq. (10)-(11).

The reduction rules are derived here from the plant's kinematic tree, not taken
from the closed form: under ``contact`` the kept joint of a contact is the one
whose child body is the contact link; under ``elastic`` it is the first elastic
hinge met walking from the contact link toward the base. The contact point is
placed at the fraction of the link's length measured between the plant's joint
frames. So a wrong rule, a wrong T* or a wrong Eq. (8) in either model fails the
comparison of the two.

The finger presses the object with f_j n_j + f_t,j t_j and the moment tau_j; the
object pushes back, so the static balance of the finger is

    sum_j (J_n,j^T f_j + J_t,j^T f_t,j + J_w,j^T tau_j) - E_L lambda = tau_applied,

with lambda the constraint torques of the locked joints L (the complement of
the kept joints A, exactly as the closed form's reductions). It is solved as a
`MathematicalProgram`:

* ``friction="fixed"`` (the article's Eq. (3)-(4)): f_t = mu f, tau = eta f, so
  each contact contributes the row J_n + mu J_t + eta J_w; a square linear
  system. A negative f_j is a valid answer: that contact would separate.
* ``friction="cone"``: |f_t| <= mu f, |tau| <= eta f. Whether a stable
  solution exists is a feasibility question; the LP maximises the margin s
  with f_j >= s. When no solution with every f_j >= 0 fits the cones, a second
  LP gives the (negative) margin as the adhesion s each contact would need:
  f_j >= s, |f_t| <= mu (f_j - s), |tau| <= eta (f_j - s). When friction is
  large enough for the contacts to squeeze the object without limit, the margin
  is infinite (the LP is capped at CONE_MARGIN_CAP_N to tell).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ForceElementIndex, JacobianWrtVariable, MultibodyForces, RevoluteSpring
from pydrake.solvers import MathematicalProgram, SolutionResult, Solve

from drake_hand.errors import ContactSetError, InputError, SingularConfigurationError, SolverError
from drake_hand.physics.geometry.contact import FRICTION_MODES, ContactSetForces
from drake_hand.physics.model.finger import Finger, check_tendon_N, load_plant, make_chain_plant

# Cone margins this large (N) mean the contacts can squeeze the object without limit.
CONE_MARGIN_CAP_N = 1e4
# A kept-joint block whose rank falls below full at this fraction of the finger
# length is singular: no finite force balances it.
RANK_TOLERANCE = 1e-9


@dataclasses.dataclass(frozen=True)
class StaticsResult(ContactSetForces):
    """Contact forces from the Drake statics, at one configuration ((|S|,) arrays).

    Args:
        locked_torques_Nm: constraint torque of each locked joint (1-based).
        friction: ``fixed`` or ``cone``.
        solver: name of the solver `Solve` chose.
        cone_margin_N: with cones, the LP's largest min f_j (negative: the adhesion
            each contact would need; infinite: the cones admit an unlimited squeeze,
            the forces shown are one solution at the cap); None for fixed ratios.
    """

    locked_torques_Nm: dict[int, float]
    friction: str
    solver: str
    cone_margin_N: float | None = None

    @property
    def margin_N(self) -> float:
        """Fixed ratios: min f_j; cones: the largest min f_j the cones allow."""
        return float(np.min(self.normal_N)) if self.cone_margin_N is None else self.cone_margin_N

    @property
    def stable(self) -> bool:
        """Every contact stays pressed (all f_j > 0)."""
        return bool(self.margin_N > 0.0)


class DrakeStatics:
    """Statics of a finger built as a Drake `MultibodyPlant`.

    Args:
        finger: the finger parameters; its SDF (``finger.model``) is loaded, or
            for a synthetic chain a plant is built in code. Spring stiffnesses
            and rest angles of ``finger`` are written into the plant's context
            parameters, so a finger edited with `dataclasses.replace` is honoured.
        gravity: include gravity (in the finger plane, see `load_plant`).
    """

    def __init__(self, finger: Finger, *, gravity: bool = False) -> None:
        self.finger = finger
        if finger.model is not None:
            self.plant: MultibodyPlant = load_plant(finger.model, gravity=gravity)[0]
        else:
            self.plant = make_chain_plant(finger, gravity=gravity)
        self.context = self.plant.CreateDefaultContext()
        joints = [self.plant.GetJointByName(name) for name in finger.joint_names]
        if any(joint.num_velocities() != 1 for joint in joints):
            raise InputError("every finger joint must be a one-degree-of-freedom revolute joint")
        if self.plant.num_velocities() != finger.num_links:
            raise InputError(
                f"the plant has {self.plant.num_velocities()} velocities, the finger {finger.num_links} joints"
            )
        # Article joint i <-> plant position/velocity index.
        self._q_index = np.array([joint.position_start() for joint in joints])
        self._v_index = np.array([joint.velocity_start() for joint in joints])
        self._bodies = [self.plant.GetBodyByName(name) for name in finger.link_names]
        self._joints = joints
        self._link_of_body = {body.index(): i + 1 for i, body in enumerate(self._bodies)}
        self._lengths_m = self._link_lengths_from_plant()
        for index in range(self.plant.num_force_elements()):
            element = self.plant.get_force_element(ForceElementIndex(index))
            if isinstance(element, RevoluteSpring):
                i = finger.joint_names.index(element.joint().name())
                element.SetStiffness(self.context, finger.stiffness_Nm_per_rad[i])
                element.SetNominalAngle(self.context, finger.spring_reference_rad[i])

    def _link_lengths_from_plant(self) -> np.ndarray:
        """Length of each link: its joint frame to the next joint's frame (or the tip frame)."""
        context = self.plant.CreateDefaultContext()
        lengths = []
        for i, joint in enumerate(self._joints):
            body_frame = self._bodies[i].body_frame()
            if i + 1 < len(self._joints):
                distal = self._joints[i + 1].frame_on_parent()
            elif self.finger.tip_frame is not None:
                distal = self.plant.GetFrameByName(self.finger.tip_frame)
            else:  # a chain built in code ends at its last link's length
                return np.append(np.array(lengths), self.finger.link_lengths_m[-1])
            p_BoOi = joint.frame_on_child().CalcPose(context, body_frame).translation()
            p_BoD = distal.CalcPose(context, body_frame).translation()
            lengths.append(float(np.linalg.norm(p_BoD - p_BoOi)))
        return np.array(lengths)

    def _sorted(self, contacts: Sequence[int], *per_contact) -> tuple:
        """Contact links checked and sorted, per-contact values permuted alike."""
        n = self.finger.num_links
        try:
            links = [int(c) for c in contacts]
        except (TypeError, ValueError):
            raise ContactSetError(f"contact links must be whole numbers, got {contacts!r}") from None
        if not links or len(set(links)) != len(links) or any(not 1 <= c <= n for c in links):
            raise ContactSetError(f"contact links {links} must be distinct links in 1..{n}, at least one")
        order = np.argsort(links, kind="stable")
        values = []
        for value in per_contact:
            array = np.asarray(value, dtype=float)
            values.append(array[order] if array.ndim and array.shape[-1] == len(links) else array)
        return (tuple(links[i] for i in order), *values)

    def kept_joints(self, contacts: tuple[int, ...], reduction: str | Sequence[int]) -> tuple[int, ...]:
        """The kept joint equations (1-based) of a reduction, from the plant's kinematic tree."""
        n = self.finger.num_links
        number_of_joint = {joint.index(): i + 1 for i, joint in enumerate(self._joints)}
        joint_moving = {joint.child_body().index(): joint for joint in self._joints}
        if len(contacts) == n:
            return tuple(range(1, n + 1))  # Eq. (9): every joint balanced
        if not isinstance(reduction, str):
            kept = tuple(sorted(int(a) for a in reduction))
            if len(set(kept)) != len(kept) or len(kept) != len(contacts) or any(not 1 <= a <= n for a in kept):
                raise ContactSetError(f"active joints {list(reduction)} must be {len(contacts)} distinct joints "
                                      f"in 1..{n}, one per contact")
            return kept
        kept = []
        for link in contacts:
            joint = joint_moving[self._bodies[link - 1].index()]
            if reduction == "elastic":
                # Walk toward the base until an elastic hinge: the one that bends this phalanx.
                while not self.finger.elastic[number_of_joint[joint.index()] - 1]:
                    joint = joint_moving[joint.parent_body().index()]
            elif reduction != "contact":
                raise InputError(f"unknown reduction {reduction!r}: use elastic, contact or a list of joints")
            kept.append(number_of_joint[joint.index()])
        if len(set(kept)) != len(kept):
            raise ContactSetError(f"the {reduction!r} reduction gives contacts {list(contacts)} the same joint "
                                  f"twice ({kept}): one contact per phalanx, or use the full equilibrium")
        return tuple(kept)

    def tendon_generalized_forces(self, tendon_N: float) -> np.ndarray:
        """T dl/dq, l = sum_i r_i q_i over the plant's positions, as generalized forces (article order)."""
        gradient_q = np.zeros(self.plant.num_positions())
        for joint, radius in zip(self._joints, self.finger.pulley_radii_m):
            gradient_q[joint.position_start()] += radius
        # Generalized force tau_v with tau_v^T v = T dl/dt = T dl/dq qdot, qdot = N(q) v.
        tau_v = np.array([gradient_q @ self.plant.MapVelocityToQDot(self.context, unit)
                          for unit in np.eye(self.plant.num_velocities())])
        return tendon_N * tau_v[self._v_index]

    def set_configuration(self, q: np.ndarray) -> None:
        """Writes the article-ordered joint angles q into the plant context."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.finger.num_links,):
            raise InputError(f"q must have {self.finger.num_links} joint angles, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InputError("joint angles hold NaN or infinity")
        positions = np.zeros(self.plant.num_positions())
        positions[self._q_index] = q
        self.plant.SetPositions(self.context, positions)

    def contact_rows(
        self,
        q: np.ndarray,
        contacts: Sequence[int],
        *,
        contact_at: np.ndarray | float = 0.5,
        on_surface: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """J_n, J_t, J_w (each |S| x n, article joint order) from Drake's Jacobians."""
        contacts, contact_at = self._sorted(contacts, contact_at)
        fraction = np.broadcast_to(contact_at, (len(contacts),))
        if not np.all(np.isfinite(fraction)) or np.any(fraction <= 0) or np.any(fraction > 1):
            raise InputError(f"contact positions must be fractions in (0, 1] of each link, got {fraction}")
        self.set_configuration(q)
        contact_x = fraction * self._lengths_m[np.asarray(contacts) - 1]
        world = self.plant.world_frame()
        rows_n, rows_t, rows_w = [], [], []
        for link, x in zip(contacts, contact_x):
            body = self._bodies[link - 1]
            offset = self.finger.contact_surface_offset_m[link - 1] if on_surface else 0.0
            p_LC = np.array([x, offset, 0.0])
            J_v_WC = self.plant.CalcJacobianTranslationalVelocity(
                self.context, JacobianWrtVariable.kV, body.body_frame(), p_LC, world, world
            )
            J_w_WL = self.plant.CalcJacobianAngularVelocity(
                self.context, JacobianWrtVariable.kV, body.body_frame(), world, world
            )
            R_WL = self.plant.EvalBodyPoseInWorld(self.context, body).rotation().matrix()
            normal_W, tangent_W = R_WL[:, 1], R_WL[:, 0]
            rows_n.append(normal_W @ J_v_WC[:, self._v_index])
            rows_t.append(tangent_W @ J_v_WC[:, self._v_index])
            rows_w.append(J_w_WL[2, self._v_index])
        return np.array(rows_n), np.array(rows_t), np.array(rows_w)

    def applied_torques(self, q: np.ndarray, tendon_N: float) -> np.ndarray:
        """tau_applied (article order): plant force elements (springs, gravity) + the tendon."""
        self.set_configuration(q)
        forces = MultibodyForces(self.plant)
        self.plant.CalcForceElementsContribution(self.context, forces)
        # Gravity arrives as body forces, springs as generalized forces: map both.
        tau_elements = self.plant.CalcGeneralizedForces(self.context, forces)[self._v_index]
        return tau_elements + self.tendon_generalized_forces(tendon_N)

    def solve(
        self,
        q: np.ndarray,
        contacts: Sequence[int],
        tendon_N: float,
        *,
        contact_at: np.ndarray | float = 0.5,
        mu: float | Sequence[float] = 0.0,
        eta: float | Sequence[float] = 0.0,
        reduction: str | Sequence[int] = "elastic",
        friction: str = "fixed",
        on_surface: bool = False,
    ) -> StaticsResult:
        """Contact forces at configuration q for contacts S (see module docstring)."""
        contacts, contact_at, mu, eta = self._sorted(contacts, contact_at, mu, eta)
        kept = self.kept_joints(contacts, reduction)
        if friction not in FRICTION_MODES:
            raise InputError(f"unknown friction model {friction!r}: use one of {FRICTION_MODES}")
        tendon_N = check_tendon_N(tendon_N)
        count = len(contacts)
        mu_S = np.broadcast_to(np.asarray(mu, dtype=float), (count,))
        eta_S = np.broadcast_to(np.asarray(eta, dtype=float), (count,))
        if not (np.all(np.isfinite(mu_S)) and np.all(np.isfinite(eta_S))) or np.any(mu_S < 0) or np.any(eta_S < 0):
            raise InputError(f"mu and eta must be finite and >= 0, got mu={mu}, eta={eta}")

        J_n, J_t, J_w = self.contact_rows(q, contacts, contact_at=contact_at, on_surface=on_surface)
        tau = self.applied_torques(q, tendon_N)
        n = self.finger.num_links
        columns = np.asarray(kept) - 1
        locked = [i for i in range(n) if i + 1 not in kept]
        E_locked = np.eye(n)[:, locked]

        # The kept-joint block of the fixed-ratio rows decides solvability.
        J_fixed = J_n + mu_S[:, None] * J_t + eta_S[:, None] * J_w
        J_SA = J_fixed[:, columns]
        scale = float(np.sum(self.finger.link_lengths_m))
        if np.linalg.matrix_rank(J_SA, tol=RANK_TOLERANCE * scale) < count:
            raise SingularConfigurationError(
                f"the Drake contact Jacobian for contacts {list(contacts)} on kept joints {list(kept)} "
                f"is singular at q = {np.array2string(np.asarray(q, float), precision=4, separator=', ')} rad"
            )

        prog = MathematicalProgram()
        if friction == "fixed":
            # Rows divided by the finger length so that every coefficient and
            # unknown (f in N, lambda / length in N) is O(1) for the solver.
            f = prog.NewContinuousVariables(count, "f")
            lam_scaled = prog.NewContinuousVariables(len(locked), "lambda_over_length")
            A_eq, b_eq = np.hstack([J_fixed.T / scale, -E_locked]), tau / scale
            prog.AddLinearEqualityConstraint(A_eq, b_eq, np.concatenate([f, lam_scaled]))
            result = Solve(prog)
            _check(result, "fixed-ratio statics", A_eq, b_eq)
            normal = result.GetSolution(f)
            tangential, rolling = mu_S * normal, eta_S * normal
            margin = None  # min f_j of the solution itself
            lam_value = scale * result.GetSolution(lam_scaled)
        else:
            normal, tangential, rolling, lam_value, margin, result = self._solve_cone(
                J_n / scale, J_t / scale, J_w, E_locked, tau / scale, mu_S, eta_S / scale
            )
            rolling, lam_value = rolling * scale, lam_value * scale
        return StaticsResult(
            contacts=contacts,
            active_joints=kept,
            normal_N=np.asarray(normal),
            tangential_N=np.asarray(tangential),
            rolling_Nm=np.asarray(rolling),
            locked_torques_Nm={i + 1: float(value) for i, value in zip(locked, lam_value)},
            cone_margin_N=margin,
            friction=friction,
            solver=result.get_solver_id().name(),
        )

    @staticmethod
    def _solve_cone(J_n, J_t, J_w, E_locked, tau, mu_S, eta_S):
        count = len(mu_S)
        for adhesion in (False, True):
            prog = MathematicalProgram()
            f = prog.NewContinuousVariables(count, "f")
            f_t = prog.NewContinuousVariables(count, "f_t")
            rolling = prog.NewContinuousVariables(count, "tau")
            lam = prog.NewContinuousVariables(E_locked.shape[1], "lambda")
            s = prog.NewContinuousVariables(1, "margin")[0]
            prog.AddLinearEqualityConstraint(
                np.hstack([J_n.T, J_t.T, J_w.T, -E_locked]), tau, np.concatenate([f, f_t, rolling, lam])
            )
            # With adhesion s <= 0 each cone is shifted to its apex at f = s.
            apex = s if adhesion else 0.0
            for j in range(count):
                prog.AddLinearConstraint(f[j] - s >= 0)
                prog.AddLinearConstraint(f_t[j] <= mu_S[j] * (f[j] - apex))
                prog.AddLinearConstraint(-f_t[j] <= mu_S[j] * (f[j] - apex))
                prog.AddLinearConstraint(rolling[j] <= eta_S[j] * (f[j] - apex))
                prog.AddLinearConstraint(-rolling[j] <= eta_S[j] * (f[j] - apex))
            # Capped so that the LP is bounded: a margin at the cap means the cones
            # admit an unlimited squeeze (reported as an infinite margin).
            prog.AddLinearConstraint(s <= (0.0 if adhesion else CONE_MARGIN_CAP_N))
            prog.AddLinearCost(-s)
            result = Solve(prog)
            status = result.get_solution_result()
            if not adhesion and status in (
                SolutionResult.kInfeasibleConstraints,
                SolutionResult.kInfeasibleOrUnbounded,
            ):
                continue  # no stable solution fits the cones: measure the adhesion needed
            _check(result, "friction-cone statics LP" + (" (adhesion)" if adhesion else ""))
            margin = float(result.GetSolution(s))
            return (
                result.GetSolution(f),
                result.GetSolution(f_t),
                result.GetSolution(rolling),
                result.GetSolution(lam),
                np.inf if margin >= 0.999 * CONE_MARGIN_CAP_N else margin,
                result,
            )
        raise AssertionError("unreachable")


def _check(result, what: str, A_eq: np.ndarray | None = None, b_eq: np.ndarray | None = None) -> None:
    """Raises unless the solver succeeded.

    For the square, full-rank (checked before) fixed-ratio system, Drake's
    LinearSystemSolver reports kInfeasibleConstraints when its SVD solution
    fails Eigen's forward-relative ``isApprox`` test, which a well-solved but
    ill-conditioned system (cond ~1e4 and up) can fail. There the backward
    error decides: a residual at round-off relative to |A| |x| + |b| is the
    exact solution of a system within round-off of ours.
    """
    if result.is_success():
        return
    if (
        A_eq is not None
        and result.get_solver_id().name() == "Linear system"
        and result.get_solution_result() == SolutionResult.kInfeasibleConstraints
    ):
        x = result.get_x_val()
        backward_error = np.linalg.norm(A_eq @ x - b_eq) / (
            np.linalg.norm(A_eq, 2) * np.linalg.norm(x) + np.linalg.norm(b_eq)
        )
        if backward_error <= 1e-13:
            return
    raise SolverError(f"{what}: {result.get_solver_id().name()} returned {result.get_solution_result().name}")
