"""Shared fixtures (the default finger and its Drake statics, loaded once) and an independent
reference of the article's kinetostatics for the tests to compare against.

The reference is written here from the definitions, with plain loops and a dense solve: the
chain's geometry (joint origins, link axes), the contact Jacobian from the virtual power of each
contact wrench (Eq. (2), (5)), the applied torques T r - K (q - q0) (Eq. (10)-(11)), the kept
joint equations from the phalanx grouping, and the capsule gaps of the links to a cylinder.
It imports nothing from drake_hand.physics, so a test that compares the library with it checks
the library instead of restating it.
"""

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from drake_hand.physics.model.finger import load_finger  # noqa: E402
from drake_hand.physics.statics.drake_statics import DrakeStatics  # noqa: E402

# The 8 three-contact sets of the article's Sec. 4.2: {a, b, 7}, a in 1..4, b in 5..6.
THREE_CONTACT_SETS = [(a, b, 7) for a in (1, 2, 3, 4) for b in (5, 6)]

ROTATE_90 = np.array([[0.0, -1.0], [1.0, 0.0]])  # y_j = ROTATE_90 x_j: the palmar normal


@pytest.fixture(scope="session")
def finger():
    return load_finger()


@pytest.fixture(scope="session")
def statics(finger):
    return DrakeStatics(finger)


@pytest.fixture
def rng():
    return np.random.default_rng(20240331)


# -- the independent reference ----------------------------------------------------------------------


def reference_pose(q, lengths):
    """Joint origins O_k (n, 2) and link axes x_j (n, 2): link j turns by q_1 + ... + q_j."""
    origins, axes = [], []
    point, angle = np.zeros(2), 0.0
    for q_j, l_j in zip(q, lengths):
        angle += q_j
        axis = np.array([np.cos(angle), np.sin(angle)])
        origins.append(point.copy())
        axes.append(axis)
        point = point + l_j * axis
    return np.array(origins), np.array(axes)


def assert_contacts_inside_links(finger, rest, inset_m):
    """Every contact of ``rest`` (a rest state: ``q_rad``, ``contacts``) lies at least ``inset_m`` inside its
    link along the link (this module's kinematics; the fingertip end is no joint) and on that link alone.
    1e-9 m below ``inset_m`` is allowed: the planner's constraint tolerance on its inner bound."""
    origins, axes = reference_pose(rest.q_rad, finger.link_lengths_m)
    for contact in rest.contacts:
        j = contact.link - 1
        along = float((np.asarray(contact.point_m) - origins[j]) @ axes[j])
        distal = np.inf if contact.link == finger.num_links else finger.link_lengths_m[j] - along
        assert min(along, distal) >= inset_m - 1e-9, contact
        assert contact.links == (contact.link,)


def kept_joints(phalanges, contacts, reduction, num_links):
    """The kept joint equations (1-based): every joint for a contact on every link; else 'contact'
    keeps the contact links' joints, 'elastic' the first joint of each phalanx with a contact, and
    a sequence is an explicit choice."""
    contacts = sorted(contacts)
    if len(contacts) == num_links:
        return tuple(range(1, num_links + 1))
    if not isinstance(reduction, str):  # an explicit choice
        return tuple(sorted(reduction))
    if reduction == "contact":
        return tuple(contacts)
    assert reduction == "elastic"
    return tuple(members[0] for members in phalanges.values() if set(members) & set(contacts))


def reference_applied_torques(finger, q, tendon_N):
    """T r_i - k_i (q_i - q0_i): the tendon on its pulleys and the joint springs (no gravity)."""
    return tendon_N * np.asarray(finger.pulley_radii_m) - np.asarray(finger.stiffness_Nm_per_rad) * (
        np.asarray(q) - np.asarray(finger.spring_reference_rad))


def reference_jacobian(q, lengths, contacts, along_m, palmar_m, mu=0.0, eta=0.0):
    """Rows: contacts (1-based links); columns: joints. Entry (j, k) is the power of the unit contact
    wrench of link j (force mu x_j + y_j at C_j, moment eta) when only joint k turns at unit rate:
    C_j then moves with ROTATE_90 (C_j - O_k) and link j turns at 1 rad/s, for k <= j."""
    origins, axes = reference_pose(q, lengths)
    J = np.zeros((len(contacts), len(q)))
    for row, link in enumerate(contacts):
        j = link - 1
        x_j = axes[j]
        y_j = ROTATE_90 @ x_j
        point = origins[j] + along_m[row] * x_j + palmar_m[row] * y_j
        for k in range(j + 1):
            velocity = ROTATE_90 @ (point - origins[k])
            J[row, k] = mu * (velocity @ x_j) + velocity @ y_j + eta
    return J


def reference_forces(finger, q, contacts, tendon_N, contact_at=0.5, mu=0.0, eta=0.0, reduction="elastic",
                     on_surface=False):
    """Normal contact forces (sorted links) from J[S, A]^T f = tau_A by a dense solve."""
    contacts = sorted(contacts)
    rows = np.asarray(contacts) - 1
    lengths = np.asarray(finger.link_lengths_m)
    along = np.broadcast_to(np.asarray(contact_at, float), (len(contacts),)) * lengths[rows]
    palmar = np.asarray(finger.contact_surface_offset_m)[rows] if on_surface else np.zeros(len(contacts))
    J = reference_jacobian(q, lengths, contacts, along, palmar, mu, eta)
    kept = np.asarray(kept_joints(finger.phalanges, contacts, reduction, len(q))) - 1
    tau = reference_applied_torques(finger, q, tendon_N)
    return np.linalg.solve(J[:, kept].T, tau[kept])


def capsule_gaps(finger, q, center_m, radius_m):
    """Gap of every link (a capsule of radius d_j around its axis segment) to a cylinder, m."""
    origins, axes = reference_pose(q, finger.link_lengths_m)
    center = np.asarray(center_m, float)
    gaps = []
    for j, (origin, axis) in enumerate(zip(origins, axes)):
        along = np.clip((center - origin) @ axis, 0.0, finger.link_lengths_m[j])
        gaps.append(np.linalg.norm(center - (origin + along * axis)) - finger.contact_surface_offset_m[j] - radius_m)
    return np.array(gaps)


def free_closing_q(finger, tendon_N):
    """The angles where the tendon and the springs balance at every joint: q0 + T r / k."""
    return np.asarray(finger.spring_reference_rad) + tendon_N * np.asarray(finger.pulley_radii_m) / np.asarray(
        finger.stiffness_Nm_per_rad)


# -- placements derived from the free-closing finger ------------------------------------------------


def cylinder_pressed_by(finger, q, link, diameter_m, fraction=0.5, penetration_m=1e-3):
    """Centre of a cylinder that the palmar face of ``link`` presses into by ``penetration_m`` at
    ``fraction`` of its length, with the finger at ``q``."""
    origins, axes = reference_pose(q, finger.link_lengths_m)
    j = link - 1
    normal = ROTATE_90 @ axes[j]
    along = fraction * finger.link_lengths_m[j]
    standoff = finger.contact_surface_offset_m[j] + 0.5 * diameter_m - penetration_m
    return tuple(float(v) for v in origins[j] + along * axes[j] + standoff * normal)


def cylinder_in_closing_path(finger, link, tendon_N, diameter_m, fraction=0.5, penetration_m=1e-3):
    """Centre of a cylinder that the finger closing freely (tension ramped to T, no object) would
    press into with the palmar face of ``link``, at ``fraction`` of its length, by ``penetration_m``
    at the free-closing pose: placed from the free-closing angles and the link geometry alone."""
    return cylinder_pressed_by(finger, free_closing_q(finger, tendon_N), link, diameter_m, fraction, penetration_m)


def closing_gaps(finger, center_m, radius_m, tendon_N, steps=200):
    """Capsule gaps (steps, n) of every link to the cylinder along the free-closing path
    q(s) = q0 + s T r / k, s from 0 to 1 (the finger before it touches anything)."""
    q0 = np.asarray(finger.spring_reference_rad)
    q_free = free_closing_q(finger, tendon_N)
    return np.array([capsule_gaps(finger, q0 + s * (q_free - q0), center_m, radius_m)
                     for s in np.linspace(0.0, 1.0, steps)])


def first_touch(finger, center_m, radius_m, tendon_N):
    """(link touched first, smallest gap of every other link up to that moment) on the free-closing path."""
    gaps = closing_gaps(finger, center_m, radius_m, tendon_N)
    touching = np.argwhere(gaps <= 0)
    if len(touching) == 0:
        return None, float(np.min(gaps))
    step, j = touching[0]
    others = np.delete(gaps[: step + 1], j, axis=1)
    return int(j) + 1, float(np.min(others))
