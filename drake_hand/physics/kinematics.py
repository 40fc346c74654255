"""Planar kinematics of the finger chain in its base frame (x along the finger, y palmar).

For one configuration q: the joint origins p_k = sum_{m<k} l_m x_m, the link
axes x_j = (cos theta_j, sin theta_j) and palmar normals y_j = E x_j, and the
Jacobian of a point P fixed on link j, whose velocity is
sum_{k<=j} qdot_k E (P - p_k). Gravity (along -y, see `model.load_plant`) is
the potential V_g = sum_j m_j g y_(cm,j).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_hand.errors import ModelError
from drake_hand.physics.model import Finger

E = np.array([[0.0, -1.0], [1.0, 0.0]])
STANDARD_GRAVITY_m_per_s2 = 9.81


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
        J = np.zeros((2, n))
        J[:, :link] = E @ (point[:, None] - self.joints[:link].T)
        return J


def chain_pose(finger: Finger, q: np.ndarray) -> ChainPose:
    theta = np.cumsum(q)
    x_axes = np.column_stack([np.cos(theta), np.sin(theta)])
    steps = finger.link_lengths_m[:, None] * x_axes
    joints = np.cumsum(steps, axis=0) - steps
    return ChainPose(joints=joints, x_axes=x_axes, y_axes=x_axes @ E.T)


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
