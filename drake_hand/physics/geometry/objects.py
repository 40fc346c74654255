"""Objects the finger closes on: fixed cylinders normal to the finger plane.

A cylinder of diameter D has its axis along z of the finger base frame and its
centre at (x, y) in that frame (x along the straight finger, y toward the
palm). A small cylinder serves as a pin.

Links touch an object with their surface: a capsule of radius d_j (the
contact-surface offset) around the axis segment from O_j to O_j + l_j x_j, so
the palmar side lies d_j from the axis and the ends are rounded (models/finger.sdf
uses the same capsules). The gap of link j to cylinder c is

    phi = |C - A| - d_j - R,    A = O_j + clamp((C - O_j)^T x_j, 0, l_j) x_j,

continuously differentiable wherever |C - A| > 0 (distance to a convex set).
n = (C - A)/|C - A| is the direction in which the finger pushes the object,
P = A + d_j n the contact point on the finger's surface, and by the envelope
theorem dphi/dq = -n^T J_A with J_A the Jacobian of the material point A (a
rotation moves P and A alike along n). A contact with 0 < s = (A - O_j)^T x_j
< l_j lies on the flat palmar side (n = y_j), where the article's model applies.

Held (`HeldRule`, the one rule of the hand's quasi-static grasp and of its simulation). A
released object placed at X_PO0 = (R0, p0) and at rest at X_PO1 = (R1, p1), relative to the
hand's palm frame P, has moved and turned by

    d = |p1 - p0|,    theta = angle of R1 R0^T = arccos((tr(R1 R0^T) - 1) / 2)          (1)

(`pose_change`; pydrake's AngleAxis of the projected rotation). It is held when d <= 10 mm and
theta <= 10 deg; where the simulation pushes it, it must also resist its own weight along each
of the palm's six axis directions. 10 mm is about one link of the fingers (8-13 mm): an object
that moved further no longer sits on the links that closed on it; 10 deg moves the surface of
a 60 mm object by 5 mm and of the largest the hand holds (112 mm) by 10 mm.

The wrench on a grasped object (`object_wrench`) about its centre of mass c, from contacts that
press it with F_i at p_i and its weight m g:

    F = sum_i F_i + m g,    M = sum_i (p_i - c) x F_i,                                      (2)

zero at a quasi-static rest of a free object (to the solver's tolerance).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pydrake.math import RotationMatrix

from drake_hand.errors import InputError
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.model.kinematics import ChainPose, E, chain_pose, numeric

# A cylinder larger than this is surely a unit mistake (mm given as m).
MAX_DIAMETER_m = 2.0


@dataclasses.dataclass(frozen=True)
class Cylinder:
    """A fixed cylinder, axis normal to the finger plane.

    Args:
        diameter_m: D > 0.
        center_m: (x, y) of its axis in the finger base frame.
    """

    diameter_m: float
    center_m: tuple[float, float]

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    def as_dict(self) -> dict:
        return {"diameter_m": self.diameter_m, "center_m": list(self.center_m)}


@dataclasses.dataclass(frozen=True)
class GraspCylinder:
    """A cylinder the hand grasps, in the palm frame (`drake_hand.physics.model.hand_spec`).

    Args:
        diameter_m: D > 0.
        center_m: (x, y, z) of its centre in the palm frame.
        axis: its axis direction in the palm frame (normalised here); default along y,
            across the palm (the fingers wrap around it).
        length_m: L > 0 (its flat ends are not contact surfaces of the solvers: the
            hand must touch its side).
        mass_kg: its mass when it is free (> 0).
    """

    diameter_m: float
    center_m: tuple[float, float, float]
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    length_m: float = 0.15
    mass_kg: float = 0.2

    def __post_init__(self) -> None:
        for what, values in (("diameter", (self.diameter_m,)), ("length", (self.length_m,)),
                             ("mass", (self.mass_kg,))):
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
                       for v in values):
                raise InputError(f"the cylinder's {what} must be a finite number > 0, got {values[0]!r}")
        center = np.asarray(self.center_m, dtype=float)
        axis = np.asarray(self.axis, dtype=float)
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise InputError(f"the cylinder's centre must be 3 finite numbers (m, palm frame), got {self.center_m!r}")
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-9:
            raise InputError(f"the cylinder's axis must be a non-zero finite 3-vector, got {self.axis!r}")
        object.__setattr__(self, "center_m", tuple(float(v) for v in center))
        object.__setattr__(self, "axis", tuple(float(v) for v in axis / np.linalg.norm(axis)))

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    def as_dict(self) -> dict:
        return {"diameter_m": self.diameter_m, "center_m": list(self.center_m), "axis": list(self.axis),
                "length_m": self.length_m, "mass_kg": self.mass_kg}


# The "held" rule (`HeldRule`): a released object is held when, at rest, its centre moved at most
# HELD_DISPLACEMENT_m and its frame turned at most HELD_ROTATION_rad from where it was placed,
# relative to the hand (the palm frame), and, where the simulation checks it, it resists a push of
# its own weight along each of the palm's six axis directions.
# 10 mm: about one link of the hand's fingers (the proximal and middle links are 8-13 mm long):
#   an object that moved further no longer sits on the links that closed on it.
# 10 deg: the turn that moves the surface of a 60 mm object by 5 mm and of the largest the hand
#   holds (112 mm) by 10 mm, the same order as the displacement bound.
HELD_DISPLACEMENT_m = 0.010
HELD_ROTATION_rad = math.radians(10.0)
# The push (in units of the object's weight m g) a held object resists in the simulation: the hand
# can be turned any way (gravity along any palm axis) without losing it.
HELD_PUSH_WEIGHTS = 1.0


@dataclasses.dataclass(frozen=True)
class HeldRule:
    """When a released object counts as held (the quasi-static grasp's and the simulation's one rule).

    Args:
        displacement_m: the largest final displacement of its centre from its placement (m, > 0).
        rotation_rad: the largest final rotation angle of its frame from its placement (rad, in (0, pi]).
        push_weights: the push, in units of the object's weight, it must resist along each of the
            palm's +-x, +-y, +-z where the simulation pushes it (``--resist``; > 0).
    """

    displacement_m: float = HELD_DISPLACEMENT_m
    rotation_rad: float = HELD_ROTATION_rad
    push_weights: float = HELD_PUSH_WEIGHTS

    def __post_init__(self) -> None:
        object.__setattr__(self, "displacement_m", check_held_displacement_m(self.displacement_m))
        value = self.rotation_rad
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= math.pi:
            raise InputError(f"the held rotation must be an angle in (0, pi] rad (10 deg is 0.1745), got {value!r}")
        object.__setattr__(self, "rotation_rad", float(value))
        value = self.push_weights
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise InputError(f"the held push must be a finite number > 0 of object weights, got {value!r}")
        object.__setattr__(self, "push_weights", float(value))

    def holds(self, displacement_m: float, rotation_rad: float) -> bool:
        """Whether a final displacement (m) and rotation angle (rad) from the placement are within the rule."""
        return bool(abs(displacement_m) <= self.displacement_m and abs(rotation_rad) <= self.rotation_rad)

    def holds_pose(self, X_PO_placed, X_PO_final) -> bool:
        """Whether an object placed at ``X_PO_placed`` and at rest at ``X_PO_final`` (RigidTransforms, palm
        frame) is held (`pose_change`)."""
        return self.holds(*pose_change(X_PO_placed, X_PO_final))

    def push_N(self, mass_kg: float, gravity_m_per_s2: float = 9.81) -> float:
        """The push (N) a held object of ``mass_kg`` resists in every palm axis direction."""
        return self.push_weights * float(mass_kg) * float(gravity_m_per_s2)

    def why_not(self, displacement_m: float, rotation_rad: float) -> str | None:
        """None when `holds`, else what broke the rule, in one phrase."""
        broken = []
        if abs(displacement_m) > self.displacement_m:
            broken.append(f"it moved {1e3 * displacement_m:.1f} mm > {1e3 * self.displacement_m:g} mm")
        if abs(rotation_rad) > self.rotation_rad:
            broken.append(f"it turned {math.degrees(rotation_rad):.1f} deg > {math.degrees(self.rotation_rad):g} deg")
        return " and ".join(broken) or None

    def as_dict(self) -> dict:
        return {"displacement_m": self.displacement_m, "rotation_rad": self.rotation_rad,
                "rotation_deg": math.degrees(self.rotation_rad), "push_weights": self.push_weights}


def pose_change(X_PO_placed, X_PO_final) -> tuple[float, float]:
    """The displacement |p_final - p_placed| (m) and the rotation angle of R_final R_placed^T (rad, in
    [0, pi]) between two poses of an object relative to the hand (pydrake RigidTransforms)."""
    displacement = float(np.linalg.norm(X_PO_final.translation() - X_PO_placed.translation()))
    turn = RotationMatrix.ProjectToRotationMatrix(
        X_PO_final.rotation().matrix() @ X_PO_placed.rotation().matrix().T)
    return displacement, float(turn.ToAngleAxis().angle())


def object_wrench(obj, contacts, gravity_m_per_s2) -> dict:
    """The wrench balance on a grasped object about its centre of mass c: F = sum_i F_i + m g and
    M = sum_i (p_i - c) x F_i over ``contacts`` (each with ``force_N``, the force on the object, and
    ``point_m``), ``obj`` a `shapes.GraspObject` at its final pose; zero ``gravity_m_per_s2``
    for a fixed object (its F, M is then what its support carries)."""
    c = obj.p_WO + obj.R_WO @ np.asarray(obj.spatial_inertia().get_com(), dtype=float)
    force, torque = np.zeros(3), np.zeros(3)
    for contact in contacts:
        F = np.asarray(contact.force_N, dtype=float)
        force += F
        torque += np.cross(np.asarray(contact.point_m, dtype=float) - c, F)
    weight = obj.mass_kg * np.asarray(gravity_m_per_s2, dtype=float)
    return {"about": "center_of_mass", "center_of_mass_m": c.tolist(), "contact_force_N": force.tolist(),
            "contact_torque_Nm": torque.tolist(), "weight_N": weight.tolist(),
            "residual_force_N": (force + weight).tolist(), "residual_torque_Nm": torque.tolist(),
            "residual_force_norm_N": float(np.linalg.norm(force + weight)),
            "residual_torque_norm_Nm": float(np.linalg.norm(torque))}


def object_record(placed, final, contacts, gravity_m_per_s2, *, free: bool, held: bool | None,
                  not_held_reason: str | None, rule: HeldRule) -> dict:
    """The JSON record of a grasped object (the quasi-static grasp's and the simulation's): shape, size, mass,
    the final pose (position, quaternion w x y z, rotation matrix; palm frame) and the placed one, the
    displacement and rotation between them (`pose_change`), held and the rule, the wrench (`object_wrench`).
    ``placed`` and ``final`` are `drake_hand.physics.geometry.shapes.GraspObject`s."""
    from drake_hand.physics.quasistatic.solver import grasp_size_m

    record, before = final.as_dict(), placed.as_dict()
    displacement, rotation = pose_change(placed.X_WO, final.X_WO)
    axis = float(np.clip(final.R_WO[:, 2] @ placed.R_WO[:, 2], -1.0, 1.0))
    return {**record, "size_m": 2 * grasp_size_m(final.shape), "bounding_radius_m": final.shape.bounding_radius_m,
            "placed": {key: before[key] for key in ("position_m", "quaternion_wxyz", "rotation_matrix")},
            "displacement_m": displacement, "displacement_vector_m": (final.p_WO - placed.p_WO).tolist(),
            "rotation_rad": rotation, "axis_tilt_rad": math.acos(axis), "free": free, "held": held,
            "not_held_reason": not_held_reason, "held_rule": rule.as_dict(),
            "wrench": object_wrench(final, contacts, gravity_m_per_s2 if free else np.zeros(3))}


def held_rule(displacement_m: float | None = None, rotation_rad: float | None = None) -> HeldRule:
    """The default `HeldRule` with the bounds a user gave (None: the default's)."""
    rule = HeldRule()
    return HeldRule(displacement_m=rule.displacement_m if displacement_m is None else displacement_m,
                    rotation_rad=rule.rotation_rad if rotation_rad is None else rotation_rad)


def held_limit_m(given_m: float | None = None) -> float:
    """The "held" bound on a released object's displacement (m): ``given_m``, by default the
    `HeldRule`'s (10 mm, whatever the object's size). Released, a cylinder first settles into the
    hand: the four fingers push it toward the thumb, which yields, by 4-7 mm in the quasi-static
    grasp (40-60 mm cylinders at the default placement, measured); a dropped one keeps sliding
    (quasi-static) or falls (SAP)."""
    return HeldRule().displacement_m if given_m is None else check_held_displacement_m(given_m)


def check_held_displacement_m(value) -> float:
    """A "held" threshold given by the user: a finite number > 0 (m)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise InputError(f"the held displacement must be a finite number > 0 (m), got {value!r}")
    return float(value)


@dataclasses.dataclass(frozen=True)
class FaceGaps:
    """Gaps of every (link, object) pair, pairs ordered link-major.

    Args:
        pairs: (link, object index) per row, 1-based link.
        gap_m: phi per pair (m,).
        gradient: dphi/dq (m, n).
        points_m: contact point P on the finger's surface (m, 2).
        normals: unit n, finger toward cylinder centre (m, 2).
        tangents: unit t = -E n, along the link for a face contact (m, 2).
        along_m: s, the position of the contact along its link from the link's joint (m,).
    """

    pairs: list[tuple[int, int]]
    gap_m: np.ndarray
    gradient: np.ndarray
    points_m: np.ndarray
    normals: np.ndarray
    tangents: np.ndarray
    along_m: np.ndarray


def cylinder_on_face(finger: Finger, q: np.ndarray, link: int, along_m: float, diameter_m: float) -> Cylinder:
    """The cylinder of diameter D touching the palmar face of ``link`` at ``along_m`` from its joint, at q."""
    pose = chain_pose(finger, q)
    j = link - 1
    surface = pose.point(link, along_m, finger.contact_surface_offset_m[j])
    center = surface + 0.5 * diameter_m * pose.y_axes[j]
    return Cylinder(float(diameter_m), (float(center[0]), float(center[1])))


def palm_clearance_m(finger: Finger, center_m, radius_m: float) -> float:
    """Distance from a cylinder's surface to the palm box (negative: they overlap; inf: no palm)."""
    if finger.palm_box_m is None:
        return math.inf
    (x_min, x_max), (y_min, y_max) = finger.palm_box_m
    center = numeric(np.asarray(center_m))
    nearest = [min(max(value, low), high) for value, low, high in zip(center, (x_min, y_min), (x_max, y_max))]
    offset = center - np.array(nearest, dtype=center.dtype)
    distance_sq = offset @ offset
    # AutoDiffXd centres (planning) keep their derivatives; inside the box the distance is 0 (no gradient).
    return (np.sqrt(distance_sq) if distance_sq > 0 else 0.0 * distance_sq) - radius_m


def validate_cylinders(finger: Finger, cylinders: Sequence[Cylinder], *,
                       open_finger: bool = True) -> tuple[Cylinder, ...]:
    """Checks sizes and placement: not overlapping the palm nor (``open_finger``) the straight finger."""
    checked = []
    for index, cylinder in enumerate(cylinders):
        name = f"cylinder {index + 1} (D = {cylinder.diameter_m} m at {tuple(cylinder.center_m)})"
        values = [cylinder.diameter_m, *cylinder.center_m]
        if len(cylinder.center_m) != 2 or not np.all(np.isfinite(values)):
            raise InputError(f"{name}: diameter and centre (x, y) must be finite numbers")
        if not 0 < cylinder.diameter_m <= MAX_DIAMETER_m:
            raise InputError(
                f"{name}: diameter must be in (0, {MAX_DIAMETER_m}] m (SI units: 60 mm is 0.06)"
            )
        center = np.asarray(cylinder.center_m, dtype=float)
        radius = cylinder.radius_m
        if palm_clearance_m(finger, center, radius) < 0:
            raise InputError(f"{name} overlaps the finger base (palm): move it away from the palm")
        half = float(np.max(finger.contact_surface_offset_m))
        nearest = np.array([np.clip(center[0], 0.0, float(np.sum(finger.link_lengths_m))), 0.0])
        if open_finger and np.linalg.norm(center - nearest) < radius + half:
            raise InputError(
                f"{name} overlaps the straight (open) finger: place it on the palm side, "
                f"with y > {half:.4f} + D/2 where it is above the finger"
            )
        checked.append(Cylinder(float(cylinder.diameter_m), (float(center[0]), float(center[1]))))
    return tuple(checked)


def face_gaps(finger: Finger, q: np.ndarray, cylinders: Sequence[Cylinder],
              pose: ChainPose | None = None) -> FaceGaps:
    """Gap, gradient and contact geometry of every link against every cylinder.

    ``q`` and the cylinders' centres may hold pydrake AutoDiffXd scalars (object arrays): every result
    then carries their derivatives (the planning programs' constraint gradients); s is clamped to
    [0, l_j] with zero derivative at the clamp."""
    pose = pose or chain_pose(finger, q)
    n = finger.num_links
    rows = n * len(cylinders)
    centers = [numeric(np.asarray(cylinder.center_m)) for cylinder in cylinders]
    dtype = np.result_type(pose.joints, *centers)
    gap, gradient = np.empty(rows, dtype), np.zeros((rows, n), dtype)
    points, normals, along = np.empty((rows, 2), dtype), np.empty((rows, 2), dtype), np.empty(rows, dtype)
    pairs = []
    row = 0
    for j in range(n):
        origin, radius_j, length_j = pose.joints[j], finger.contact_surface_offset_m[j], finger.link_lengths_m[j]
        for c, (cylinder, center) in enumerate(zip(cylinders, centers)):
            s = (center - origin) @ pose.x_axes[j]
            s = 0.0 * s if s < 0.0 else length_j + 0.0 * s if s > length_j else s  # (0 * s: keeps the scalar type)
            axis_point = origin + s * pose.x_axes[j]
            offset = center - axis_point
            distance = np.sqrt(offset @ offset)
            normal = offset / distance if distance > 0 else pose.y_axes[j]
            gap[row] = distance - radius_j - cylinder.radius_m
            gradient[row] = -normal @ pose.point_jacobian(j + 1, axis_point)
            points[row], normals[row], along[row] = axis_point + radius_j * normal, normal, s
            pairs.append((j + 1, c))
            row += 1
    return FaceGaps(pairs=pairs, gap_m=gap, gradient=gradient, points_m=points, normals=normals,
                    tangents=-(normals @ E.T), along_m=along)
