"""Planar kinematics of the finger chain and its applied torques, in one place.

Frames: the finger base frame has x along the straight finger and y toward the palm;
link j has its axis x_j = (cos theta_j, sin theta_j), theta_j = q_1 + ... + q_j, and its
palmar normal y_j = E x_j. The joint origins are p_k = sum_{m<k} l_m x_m, and a point P
fixed on link j moves with velocity sum_{k<=j} qdot_k E (P - p_k).

Applied torques (what drives the finger, article Eq. (10)-(11) read directly):
tau(q) = T r - K (q - q0) - dV_g/dq, the tendon on its pulleys, the joint springs and
(optionally) gravity along -y, V_g = sum_j m_j g y_cm,j. Every solver takes them from
`applied_torques`; the closed form derives the same tau through its transmission matrix
T* and the Drake statics from the plant, which the tests compare.

`drake_hand.physics.model.finger.load_plant` builds the same chain as a `MultibodyPlant`; the
tests check `chain_pose` against the plant's body poses at random configurations.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_hand.errors import ModelError
from drake_hand.physics.model.finger import Finger

E = np.array([[0.0, -1.0], [1.0, 0.0]])
STANDARD_GRAVITY_m_per_s2 = 9.81


def numeric(values) -> np.ndarray:
    """``values`` as a float array, or unchanged when it holds pydrake AutoDiffXd scalars (dtype object):
    the chain's functions below then carry derivatives (the planning programs differentiate them)."""
    if isinstance(values, np.ndarray) and values.dtype == object:
        return values
    return np.asarray(values, dtype=float)


def chain_frames(q: np.ndarray, link_lengths_m: np.ndarray, axis: int = -1):
    """cos theta_j, sin theta_j and the joint origins p_k = (p_x, p_y), batched.

    ``q`` holds the joint angles along ``axis`` (any batch around it); the
    results have the shape of ``q``. The joint origins are exclusive prefix
    sums of l_m x_m: n sines and cosines per configuration, no loop.
    """
    q = numeric(q)
    theta = np.cumsum(q, axis=axis)
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    shape = [1] * theta.ndim
    shape[axis] = -1
    lengths = np.asarray(link_lengths_m, dtype=float).reshape(shape)
    step_x, step_y = lengths * cos_t, lengths * sin_t
    p_x = np.cumsum(step_x, axis=axis) - step_x
    p_y = np.cumsum(step_y, axis=axis) - step_y
    return cos_t, sin_t, p_x, p_y


@dataclasses.dataclass(frozen=True)
class ChainPose:
    """Joint origins (n, 2), link axes x_j (n, 2) and palmar normals y_j (n, 2)."""

    joints: np.ndarray
    x_axes: np.ndarray
    y_axes: np.ndarray

    def point(self, link: int, along_m: float, palmar_m: float) -> np.ndarray:
        """World point at (along_m, palmar_m) in the frame of the 1-based ``link``."""
        j = link - 1
        return self.joints[j] + along_m * self.x_axes[j] + palmar_m * self.y_axes[j]

    def point_jacobian(self, link: int, point: np.ndarray) -> np.ndarray:
        """J_P (2, n): velocity of the material point ``point`` of ``link`` per qdot."""
        n = len(self.joints)
        J = np.zeros((2, n), dtype=np.result_type(self.joints, point))
        J[:, :link] = E @ (point[:, None] - self.joints[:link].T)
        return J


def chain_pose(finger: Finger, q: np.ndarray) -> ChainPose:
    """The pose of every link of ``finger`` at one configuration ``q`` (n,)."""
    cos_t, sin_t, p_x, p_y = chain_frames(q, finger.link_lengths_m)
    x_axes = np.column_stack([cos_t, sin_t])
    return ChainPose(joints=np.column_stack([p_x, p_y]), x_axes=x_axes, y_axes=x_axes @ E.T)


def tendon_spring_torques(finger: Finger, q: np.ndarray, tendon_N) -> np.ndarray:
    """T r - K (q - q0): tendon and joint springs, batched over q (..., n) and T (...)."""
    tendon = np.asarray(tendon_N, dtype=float)[..., None]
    return tendon * finger.pulley_radii_m - finger.stiffness_Nm_per_rad * (numeric(q) - finger.spring_reference_rad)


def gravity_potential_and_gradient(finger: Finger, q: np.ndarray) -> tuple[float, np.ndarray]:
    """V_g = sum_j m_j g y_cm,j (gravity along -y) and dV_g/dq."""
    if finger.link_masses_kg is None:
        raise ModelError("gravity needs link masses: load the finger from its SDF")
    pose = chain_pose(finger, q)
    potential, gradient = 0.0, np.zeros(len(q))
    for j in range(len(q)):
        com = pose.point(j + 1, *finger.link_com_m[j])
        weight = finger.link_masses_kg[j] * STANDARD_GRAVITY_m_per_s2
        potential += weight * com[1]
        gradient += weight * pose.point_jacobian(j + 1, com)[1]
    return potential, gradient


def applied_torques(finger: Finger, q: np.ndarray, tendon_N: float, gravity: bool = False) -> np.ndarray:
    """tau(q) = T r - K (q - q0) - dV_g/dq: tendon, springs and (optionally) gravity."""
    tau = tendon_spring_torques(finger, q, tendon_N)
    if gravity:
        tau = tau - gravity_potential_and_gradient(finger, q)[1]
    return tau
