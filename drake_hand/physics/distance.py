r"""Closed-form signed distances between the hand's surfaces and a grasped cylinder (3D).

Why not SceneGraph: Drake's capsule-cylinder distance is iterative (FCL's GJK/EPA) and
was measured up to 0.37 mm off near contact (`drake_hand.physics.quasistatic`), too
coarse for the complementarity of the frictional closing at micrometres; the planar
finger's trick (a sphere for the cylinder) does not hold in 3D. Both shapes here are
swept spheres or their limits, so the distances are closed form.

Capsule (segment A + s u, s in [0, l], |u| = 1, radius d) and the cylinder's side
(axis C + t a, |a| = 1, radius R, t in [-L/2, L/2]). With P = I - a a^T the projector
normal to the axis, the distance of a segment point to the axis line is |P (A + s u - C)|,
a convex quadratic in s, smallest at

    s* = clamp(-(P (A - C)) . (P u) / |P u|^2, 0, l)                                   (1)

(any s when u is parallel to a: the midpoint). With S = A + s* u, t* = a . (S - C),
r = |P (S - C)| and n = -P (S - C) / r (from the hand toward the axis):

    phi = r - R - d,   hand witness S + d n,   object witness S + (r - R) n             (2)

This is the distance to the finite cylinder when -L/2 <= t* <= L/2 (its side holds the
witness; a subset is never closer); otherwise the capsule is nearest the cylinder's end
and `capsule_cylinder` flags it (``on_side`` False). By the envelope theorem
dphi = n . (dp_object - dp_hand) at the witness points (material points).

Palmar face (the rectangle z = 0, x in [x0, x1], y in [y0, y1] of the palm frame, the
palm below, z < 0) and the cylinder above it: the lowest point of the cross-section at t
is c(t) = C + t a + R w with w = -P z / |P z| (the direction in the section plane most
along -z), a line of the side surface. The face supports the cylinder along the part of
that line above the rectangle, t in [t0, t1] (an interval: c(t) is linear in t); its
ends are two point contacts of normal +z and distance c_z (with a horizontal axis the
contact is a line, and any pressure along it is a positive combination of the ends'
forces; with a tilted axis the lower end is the closest point). An axis normal to the
face (P z = 0) would put the cylinder's end on the palm, which the solvers do not model.
Where a tilted cylinder reaches past the rectangle's edge, its closest point over the face
may lie slightly off the lowest line (second order in the tilt: ~5e-7 m at 0.05 rad);
the face model keeps the lowest line there.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_hand.errors import InputError

# Below this |P u| (sin of the angle between a capsule and the cylinder's axis) the capsule
# is parallel to the axis: every s is closest, the midpoint is taken.
PARALLEL_TOLERANCE = 1e-12


@dataclasses.dataclass(frozen=True)
class SurfaceDistance:
    """The signed distance between a hand surface and the cylinder, with witness points.

    Args:
        distance_m: phi (negative: penetration).
        p_hand_m: witness point on the hand's surface (3,).
        p_object_m: witness point on the cylinder's side (3,).
        normal: unit n from the hand toward the object (3,).
        axial_m: t*, the witness's position along the cylinder's axis from its centre.
        on_side: the witness lies on the side surface, |t*| <= L/2 (the distance is exact).
        along_m: s*, the witness's position along the capsule's segment (0 for the palm).
    """

    distance_m: float
    p_hand_m: np.ndarray
    p_object_m: np.ndarray
    normal: np.ndarray
    axial_m: float
    on_side: bool
    along_m: float = 0.0


def _unit(vector, what: str) -> np.ndarray:
    vector = np.asarray(vector, dtype=float)
    norm = float(np.linalg.norm(vector))
    if vector.shape != (3,) or not math.isfinite(norm) or norm < 1e-12:
        raise InputError(f"{what} must be a finite non-zero 3-vector, got {vector!r}")
    return vector / norm


def capsule_cylinder(p_A, p_B, capsule_radius_m: float, center_m, axis, radius_m: float,
                     length_m: float) -> SurfaceDistance:
    """Signed distance of the capsule (segment A-B, radius d) to the cylinder's side, Eq. (1)-(2)."""
    A = np.asarray(p_A, dtype=float)
    segment = np.asarray(p_B, dtype=float) - A
    length = float(np.linalg.norm(segment))
    u = segment / length if length > 0 else np.array([1.0, 0.0, 0.0])
    C = np.asarray(center_m, dtype=float)
    a = _unit(axis, "the cylinder's axis")
    w0 = (A - C) - ((A - C) @ a) * a                      # P (A - C)
    wu = u - (u @ a) * a                                  # P u
    if float(wu @ wu) > PARALLEL_TOLERANCE ** 2 and length > 0:
        s = float(np.clip(-(w0 @ wu) / (wu @ wu), 0.0, length))   # Eq. (1)
    else:
        s = 0.5 * length
    S = A + s * u
    radial = (S - C) - ((S - C) @ a) * a
    r = float(np.linalg.norm(radial))
    if r < 1e-12:
        raise InputError("a hand link crosses the cylinder's axis (deep penetration): place the cylinder "
                         "clear of the open hand")
    n = -radial / r
    t = float((S - C) @ a)
    return SurfaceDistance(distance_m=r - radius_m - capsule_radius_m, p_hand_m=S + capsule_radius_m * n,
                           p_object_m=S + (r - radius_m) * n, normal=n, axial_m=t,
                           on_side=abs(t) <= 0.5 * length_m + 1e-12, along_m=s)


def palm_face_cylinder(face_x_m: tuple[float, float], face_y_m: tuple[float, float], center_m, axis,
                       radius_m: float, length_m: float) -> tuple[SurfaceDistance, ...]:
    """The (up to two) point contacts of the palmar face z = 0 with the cylinder (see module docstring).

    Empty when no lowest line point of the side lies above the rectangle.
    """
    C = np.asarray(center_m, dtype=float)
    a = _unit(axis, "the cylinder's axis")
    z = np.array([0.0, 0.0, 1.0])
    section = z - a[2] * a                                  # P z
    norm = float(np.linalg.norm(section))
    if norm < 1e-9:
        raise InputError("the cylinder stands on its end over the palm (axis normal to the palm): "
                         "the solvers model its side only; tilt its axis along the palm")
    low = C - radius_m * section / norm                     # c(0)
    # c(t) = low + t a; keep t where its projection lies on the rectangle.
    t0, t1 = -0.5 * length_m, 0.5 * length_m
    for k, (lower, upper) in enumerate((face_x_m, face_y_m)):
        if abs(a[k]) < 1e-15:
            if not lower <= low[k] <= upper:
                return ()
            continue
        ends = sorted(((lower - low[k]) / a[k], (upper - low[k]) / a[k]))
        t0, t1 = max(t0, ends[0]), min(t1, ends[1])
    if t0 > t1:
        return ()
    contacts = []
    for t in (t0, t1) if t1 - t0 > 1e-12 else (t0,):
        point = low + t * a
        contacts.append(SurfaceDistance(distance_m=float(point[2]), p_hand_m=np.array([point[0], point[1], 0.0]),
                                        p_object_m=point, normal=z.copy(), axial_m=float(t), on_side=True))
    return tuple(contacts)



@dataclasses.dataclass(frozen=True)
class SurfaceDistances:
    """`SurfaceDistance` of k capsules against one object, as arrays (rows = capsules)."""

    distance_m: np.ndarray     # (k,)
    p_hand_m: np.ndarray       # (k, 3)
    p_object_m: np.ndarray     # (k, 3)
    normal: np.ndarray         # (k, 3)
    on_side: np.ndarray        # (k,) bool
    along_m: np.ndarray        # (k,)

    def row(self, i: int) -> SurfaceDistance:
        return SurfaceDistance(distance_m=float(self.distance_m[i]), p_hand_m=self.p_hand_m[i],
                               p_object_m=self.p_object_m[i], normal=self.normal[i], axial_m=0.0,
                               on_side=bool(self.on_side[i]), along_m=float(self.along_m[i]))


def capsules_cylinder(p_A, p_B, capsule_radii_m, center_m, axis, radius_m: float, length_m: float) -> SurfaceDistances:
    """`capsule_cylinder` of k capsules at once (segments A_i-B_i, (k, 3) arrays), Eq. (1)-(2)."""
    A = np.asarray(p_A, dtype=float)
    segment = np.asarray(p_B, dtype=float) - A
    length = np.linalg.norm(segment, axis=1)
    u = segment / np.where(length > 0, length, 1.0)[:, None]
    C = np.asarray(center_m, dtype=float)
    a = _unit(axis, "the cylinder's axis")
    w0 = (A - C) - ((A - C) @ a)[:, None] * a              # P (A - C)
    wu = u - (u @ a)[:, None] * a                          # P u
    wu2 = np.einsum("ij,ij->i", wu, wu)
    along = np.where((wu2 > PARALLEL_TOLERANCE ** 2) & (length > 0),
                     np.clip(-np.einsum("ij,ij->i", w0, wu) / np.where(wu2 > 0, wu2, 1.0), 0.0, length),
                     0.5 * length)                           # Eq. (1)
    S = A + along[:, None] * u
    radial = (S - C) - ((S - C) @ a)[:, None] * a
    r = np.linalg.norm(radial, axis=1)
    if np.any(r < 1e-12):
        raise InputError("a hand link crosses the cylinder's axis (deep penetration): place the cylinder "
                         "clear of the open hand")
    n = -radial / r[:, None]
    d = np.asarray(capsule_radii_m, dtype=float)
    t = (S - C) @ a
    return SurfaceDistances(distance_m=r - radius_m - d, p_hand_m=S + d[:, None] * n,
                            p_object_m=S + (r - radius_m)[:, None] * n, normal=n,
                            on_side=np.abs(t) <= 0.5 * length_m + 1e-12, along_m=along)
