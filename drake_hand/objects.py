"""Objects the finger closes on: fixed cylinders normal to the finger plane.

A cylinder of diameter D has its axis along z of the finger base frame and its
centre at (x, y) in that frame (x along the straight finger, y toward the
palm). A small cylinder serves as a pin.

Links touch an object with their palmar face: the segment from (0, d_j) to
(l_j, d_j) in link frame j (d_j the contact-surface offset). The gap of link j
to cylinder c is the distance from the cylinder's centre C to that segment
minus the radius,

    phi = |C - P| - R,    P = A_j + clamp((C - A_j)^T x_j, 0, l_j) x_j,  A_j = O_j + d_j y_j,

continuously differentiable wherever phi > -R (distance to a convex set). P is
the contact point on the finger, n = (C - P)/|C - P| the direction in which the
finger pushes the object, and by the envelope theorem
dphi/dq = -n^T J_P with J_P the Jacobian of the material point P.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from drake_hand.errors import InputError
from drake_hand.model import Finger
from drake_hand.planar import E, ChainPose, chain_pose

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
class FaceGaps:
    """Gaps of every (link, object) pair, pairs ordered link-major.

    Args:
        pairs: (link, object index) per row, 1-based link.
        gap_m: phi per pair (m,).
        gradient: dphi/dq (m, n).
        points_m: contact point P on the finger face (m, 2).
        normals: unit n, finger toward cylinder centre (m, 2).
        tangents: unit t = -E n, along the link for a face contact (m, 2).
        along_m: position of P along its link, from the link's joint (m,).
    """

    pairs: list[tuple[int, int]]
    gap_m: np.ndarray
    gradient: np.ndarray
    points_m: np.ndarray
    normals: np.ndarray
    tangents: np.ndarray
    along_m: np.ndarray


def validate_cylinders(finger: Finger, cylinders: Sequence[Cylinder]) -> tuple[Cylinder, ...]:
    """Checks sizes and placement: not overlapping the palm nor the straight finger."""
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
        if finger.palm_box_m is not None:
            (x_min, x_max), (y_min, y_max) = finger.palm_box_m
            nearest = np.clip(center, [x_min, y_min], [x_max, y_max])
            if np.linalg.norm(center - nearest) < radius:
                raise InputError(f"{name} overlaps the finger base (palm): move it away from the palm")
        half = float(np.max(finger.contact_surface_offset_m))
        nearest = np.clip(center, [0.0, -half], [float(np.sum(finger.link_lengths_m)), half])
        if np.linalg.norm(center - nearest) < radius:
            raise InputError(
                f"{name} overlaps the straight (open) finger: place it on the palm side, "
                f"with y > {half:.4f} + D/2 where it is above the finger"
            )
        checked.append(Cylinder(float(cylinder.diameter_m), (float(center[0]), float(center[1]))))
    return tuple(checked)


def face_gaps(finger: Finger, q: np.ndarray, cylinders: Sequence[Cylinder],
              pose: ChainPose | None = None) -> FaceGaps:
    """Gap, gradient and contact geometry of every link face against every cylinder."""
    pose = pose or chain_pose(finger, q)
    n = finger.num_links
    rows = n * len(cylinders)
    gap, gradient = np.empty(rows), np.zeros((rows, n))
    points, normals, along = np.empty((rows, 2)), np.empty((rows, 2)), np.empty(rows)
    pairs = []
    row = 0
    for j in range(n):
        start = pose.point(j + 1, 0.0, finger.contact_surface_offset_m[j])
        for c, cylinder in enumerate(cylinders):
            center = np.asarray(cylinder.center_m)
            s = float(np.clip((center - start) @ pose.x_axes[j], 0.0, finger.link_lengths_m[j]))
            point = start + s * pose.x_axes[j]
            offset = center - point
            distance = float(np.hypot(*offset))
            normal = offset / distance if distance > 0 else pose.y_axes[j]
            gap[row] = distance - cylinder.radius_m
            gradient[row] = -normal @ pose.point_jacobian(j + 1, point)
            points[row], normals[row], along[row] = point, normal, s
            pairs.append((j + 1, c))
            row += 1
    return FaceGaps(pairs=pairs, gap_m=gap, gradient=gradient, points_m=points, normals=normals,
                    tangents=-(normals @ E.T), along_m=along)
