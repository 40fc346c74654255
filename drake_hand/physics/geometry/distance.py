r"""Closed-form signed distances between the hand's surfaces and a grasped object (3D).

Why not SceneGraph: Drake's capsule-cylinder, capsule-box and capsule-convex distances are
iterative (FCL's GJK/EPA) and were measured up to 0.37 mm off near contact (capsule-cylinder,
`drake_hand.physics.quasistatic.finger`), too coarse for the complementarity of the frictional
closing at micrometres; the planar finger's trick (a sphere for the cylinder) does not hold
in 3D. The hand's links are capsules (a segment A-B swept by a ball of radius d), so every
distance here is the distance of a *segment* to the object's solid, less d, in closed form.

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

Any object (`drake_hand.physics.geometry.shapes.GraspObject`, shape in its frame O at pose X_WO).
`capsule_object_distance` maps the segment into O (a = R_WO^T (A - p_WO), b likewise,
u = b - a, x(s) = a + s u, s in [0, 1]) and finds the closest points S = x(s*) of the
segment and Q of the solid K, g = |Q - S| > 0; then, for every shape,

    n = (Q - S) / g,   phi = g - d,   hand witness S + d n,   object witness Q         (3)

(n, S, Q mapped back to W). phi is the signed distance of the capsule's surface to the
object's for -d < phi (the capsule's ball overlaps the object but its segment does not), and
n is continuous there (the gradient of the distance to a convex set); a segment that
touches or enters K (g <= `SEGMENT_CONTACT_TOLERANCE_m`) is refused with an `InputError`.
dphi = n . (dp_object - dp_hand) at the witness points (envelope theorem, as for (2)).

* Sphere (centre O, radius R): S = x(s*), s* = clamp(-a . u / |u|^2, 0, 1), Q = R S / |S|.  (4)
* Capsule (segment z in [-h, h], h = L/2, radius R): the closest points S, C of two segments
  (Ericson, *Real-Time Collision Detection* 5.1.9: the 2 x 2 normal equations of
  |x(s) - c(t)|^2, clamped, t re-solved after clamping s); for parallel segments
  (|u x e_z|^2 <= `PARALLEL_TOLERANCE` |u|^2) the midpoint of the overlap of their
  projections. Q = C + R (S - C) / |S - C|.                                             (5)
* Box (half sizes h): g(s)^2 = sum_k max(0, |x_k(s)| - h_k)^2 is convex and piecewise
  quadratic in s, with pieces bounded by the s where some x_k(s) = +-h_k (at most six). On
  each piece every coordinate is either above h_k, below -h_k or inside, so
  g^2 = alpha s^2 + 2 beta s + gamma with alpha = sum' u_k^2, beta = sum' u_k (a_k - c_k)
  (sum' over the outside coordinates, c_k = +-h_k the face they are beyond); its minimum on
  the piece is at clamp(-beta / alpha) (6). s* is the best over the pieces, Q = clamp(x(s*), -h, h).
* Cylinder: (1)-(2) in O (axis e_z, C = 0) while t* lies on the side. Beyond an end (``on_side``
  False) the nearest point is on that end's disc or rim, where the distance along the segment
  has no closed form (the rim gives a quartic): g(s) = |x(s) - N(x(s))|, N the nearest point of
  the solid (the radius clamped to R, z to [-h, h]), is convex in s; a golden-section search
  over [0, 1] brackets its minimum to 3e-13 and Newton steps on the rim's
  (rho(s) - R)^2 + (z(s) - z_c)^2 polish it (6b); Q = N(S).
* Convex mesh (hull planes n_i . p + c_i <= 0): the segment misses K when the interval of s
  inside every plane is empty (Cyrus-Beck clipping) (7); then the distance of two disjoint
  convex polytopes is attained at a pair of features, and every pair reduces to one of
  (i) an endpoint p of the segment and a hull triangle holding its projection (distance
  n_i . p + c_i, then the largest plane value at p, which picks the triangle), (ii) the
  segment and a hull edge ((5) vectorised over the edges that have a side plane positive
  at an end of the segment: only those can be nearest); a segment interior point facing a
  face interior is parallel to it and is matched by an endpoint or an edge crossing. phi is
  the minimum over the candidates (8), exact up to round-off (no iteration).

`face_object_distances` (the palm's rectangle z = 0 of a frame F, the palm below, the
object above): the supporting points of the object's lowest feature over the rectangle,
each a point contact of normal +z_F and distance z_F (9): a sphere's lowest point
c - R z (if above the rectangle); a cylinder's lowest line as above; a capsule's lowest line
(its segment lowered by R), clipped to the rectangle; a box's or a mesh's facet whose outward
normal points most down, its polygon clipped to the rectangle (Sutherland-Hodgman; a clipped
corner is the facet's point above the rectangle's edge). The lowest of them is the closest
point of the object to the face's plane over the rectangle; the others (higher ends of a
tilted face) carry a tilted object's pressure once it lies flat. Points that are vertices of
the object are material points (dphi = n . (dp_object - dp_hand)); points on the clipped
boundary slide along the facet as the object moves.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_hand.errors import InputError
from drake_hand.physics.geometry import shapes

# Below this |P u| (sin of the angle between a capsule and the cylinder's axis) the capsule
# is parallel to the axis: every s is closest, the midpoint is taken.
PARALLEL_TOLERANCE = 1e-12


@dataclasses.dataclass(frozen=True)
class SurfaceDistance:
    """The signed distance between a hand surface and an object, with witness points.

    Args:
        distance_m: phi (negative: penetration).
        p_hand_m: witness point on the hand's surface (3,), in W.
        p_object_m: witness point on the object's surface (3,), in W.
        normal: unit n from the hand toward the object (3,), in W.
        axial_m: t*, the object witness's z in the object frame O (for a cylinder or a capsule
            its position along the axis from the centre).
        on_side: False for a cylinder whose witness lies beyond its side (|t*| > L/2, on an end):
            `capsule_cylinder` then gives the side formula (2), which is not the distance, and
            `capsule_object_distance` the exact distance to the end (6b). True otherwise.
        along_m: s*, the witness's position along the capsule's segment from A (0 for the palm).
        p_object_O_m: the object witness in O (3,) (None from the cylinder-only functions).
    """

    distance_m: float
    p_hand_m: np.ndarray
    p_object_m: np.ndarray
    normal: np.ndarray
    axial_m: float
    on_side: bool
    along_m: float = 0.0
    p_object_O_m: np.ndarray | None = None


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
    axial_m: np.ndarray | None = None        # (k,) the object witness's z in O
    p_object_O_m: np.ndarray | None = None   # (k, 3) the object witness in O

    def row(self, i: int) -> SurfaceDistance:
        return SurfaceDistance(distance_m=float(self.distance_m[i]), p_hand_m=self.p_hand_m[i],
                               p_object_m=self.p_object_m[i], normal=self.normal[i],
                               axial_m=0.0 if self.axial_m is None else float(self.axial_m[i]),
                               on_side=bool(self.on_side[i]), along_m=float(self.along_m[i]),
                               p_object_O_m=None if self.p_object_O_m is None else self.p_object_O_m[i])


# -- any object ------------------------------------------------------------------------------------------

# A segment closer than this to an object's solid touches or enters it (no normal is defined).
SEGMENT_CONTACT_TOLERANCE_m = 1e-9
# A mesh triangle holds a point's projection within this (m) of its edges.
_INSIDE_TOLERANCE_m = 1e-12
# The shapes' closest-point functions below work in O on plain floats (3-tuples): a call costs a few
# microseconds instead of the tens that numpy's per-operation overhead takes on 3-vectors.


def _clamp(value: float, low: float = 0.0, high: float = 1.0) -> float:
    return low if value < low else high if value > high else value


def _dot(x, y) -> float:
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


def _segments_closest(p, u, q, v) -> tuple[float, float]:
    """s, t in [0, 1] of the closest points p + s u, q + t v of two segments, v != 0 (Eq. (5))."""
    r = (p[0] - q[0], p[1] - q[1], p[2] - q[2])
    a, e, b, c, f = _dot(u, u), _dot(v, v), _dot(u, v), _dot(u, r), _dot(v, r)
    if a <= 0.0:
        return 0.0, _clamp(f / e)
    denominator = a * e - b * b
    s = _clamp((b * f - c * e) / denominator) if denominator > PARALLEL_TOLERANCE * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return _clamp(-c / a), 0.0
    if t > 1.0:
        return _clamp((b - c) / a), 1.0
    return s, t


def _segment_parameters(aa, bb, c, e, f):
    """The clamped closest parameters s, t in [0, 1] of segment pairs a + s u and q + t v (arrays), from
    aa = u . u, bb = u . v, c = u . (a - q), e = v . v > 0, f = v . (a - q): the unclamped s, then t
    for it, each clamped with the other re-solved (a point-like first segment, aa = 0: s = 0)."""
    aa_safe = np.where(aa > 0, aa, 1.0)
    denominator = aa * e - bb * bb
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denominator > PARALLEL_TOLERANCE * aa * e, np.clip((bb * f - c * e) / denominator, 0, 1), 0.0)
        t = (bb * s + f) / e
        s = np.where(t < 0, np.clip(-c / aa_safe, 0, 1), np.where(t > 1, np.clip((bb - c) / aa_safe, 0, 1), s))
        s = np.where(aa > 0, s, 0.0)
        t = np.where(aa > 0, np.clip(t, 0, 1), np.clip(f / e, 0, 1))
    return s, t


def _segments_closest_many(p, u, q, v) -> tuple[np.ndarray, np.ndarray]:
    """`_segments_closest` of one segment (p, u: (3,)) against k segments (q, v: (k, 3)), vectorised."""
    r = p - q
    a = float(u @ u)
    e = np.einsum("ij,ij->i", v, v)
    b, f, c = v @ u, np.einsum("ij,ij->i", v, r), r @ u
    if a <= 0.0:
        return np.zeros(len(q)), np.clip(f / e, 0.0, 1.0)
    denominator = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denominator > PARALLEL_TOLERANCE * a * e, np.clip((b * f - c * e) / denominator, 0.0, 1.0), 0.0)
    t = (b * s + f) / e
    s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
    return s, np.clip(t, 0.0, 1.0)


def _point(a, u, s):
    return (a[0] + s * u[0], a[1] + s * u[1], a[2] + s * u[2])


def _sphere(shape, a, u):
    uu = _dot(u, u)
    s = _clamp(-_dot(a, u) / uu) if uu > 0.0 else 0.0
    S = _point(a, u, s)
    r = math.sqrt(_dot(S, S))
    if r - shape.radius_m <= SEGMENT_CONTACT_TOLERANCE_m:
        return s, S, None
    k = shape.radius_m / r
    return s, S, (k * S[0], k * S[1], k * S[2])                                # Eq. (4)


def _capsule(shape, a, u):
    h = 0.5 * shape.length_m
    uu = _dot(u, u)
    if uu > 0.0 and u[0] * u[0] + u[1] * u[1] <= PARALLEL_TOLERANCE * uu:
        # Parallel (|u x e_z|^2 small): the midpoint of the overlap of the z ranges, or the nearer ends.
        z0, z1 = sorted((a[2], a[2] + u[2]))
        low, high = max(z0, -h), min(z1, h)
        z = 0.5 * (low + high) if low <= high else (z0 if z0 > h else z1)
        s = _clamp((z - a[2]) / u[2])
        t = _clamp((a[2] + s * u[2] + h) / (2 * h))
    else:
        s, t = _segments_closest(a, u, (0.0, 0.0, -h), (0.0, 0.0, 2 * h))
    S = _point(a, u, s)
    C = (0.0, 0.0, -h + 2 * h * t)
    offset = (S[0], S[1], S[2] - C[2])
    r = math.sqrt(_dot(offset, offset))
    if r - shape.radius_m <= SEGMENT_CONTACT_TOLERANCE_m:
        return s, S, None
    k = shape.radius_m / r
    return s, S, (k * offset[0], k * offset[1], C[2] + k * offset[2])            # Eq. (5)


def _box(shape, a, u):
    h = shape.half_size
    knots = [0.0, 1.0]
    for k in range(3):
        if u[k] != 0.0:
            for face in (h[k], -h[k]):
                crossing = (face - a[k]) / u[k]
                if 0.0 < crossing < 1.0:
                    knots.append(crossing)
    knots.sort()
    best, s_best = math.inf, 0.0
    for low, high in zip(knots, knots[1:]):
        middle = 0.5 * (low + high)
        alpha = beta = gamma = 0.0
        for k in range(3):
            x = a[k] + middle * u[k]
            if x > h[k]:
                w = a[k] - h[k]
            elif x < -h[k]:
                w = a[k] + h[k]
            else:
                continue
            alpha += u[k] * u[k]
            beta += u[k] * w
            gamma += w * w
        s = _clamp(-beta / alpha, low, high) if alpha > 0.0 else low             # Eq. (6)
        value = (alpha * s + 2 * beta) * s + gamma
        if value < best:
            best, s_best = value, s
    S = _point(a, u, s_best)
    Q = tuple(_clamp(S[k], -h[k], h[k]) for k in range(3))
    if math.sqrt(max(best, 0.0)) <= SEGMENT_CONTACT_TOLERANCE_m:
        return s_best, S, None
    return s_best, S, Q


def _cylinder_side(shape, a, u):
    """Eq. (1)-(2) in O (axis e_z through the origin); beyond an end, Eq. (6b). Returns s, S, Q, on_side."""
    wu = u[0] * u[0] + u[1] * u[1]
    uu = _dot(u, u)
    s = _clamp(-(a[0] * u[0] + a[1] * u[1]) / wu) if wu > PARALLEL_TOLERANCE ** 2 * uu and uu > 0.0 else 0.5
    S = _point(a, u, s)                                                         # Eq. (1)
    r = math.hypot(S[0], S[1])
    if abs(S[2]) > 0.5 * shape.length_m + 1e-12:
        return _cylinder_end(shape, a, u)
    if r - shape.radius_m <= SEGMENT_CONTACT_TOLERANCE_m:
        return s, S, None, True
    k = shape.radius_m / r
    return s, S, (k * S[0], k * S[1], S[2]), True                                # Eq. (2)


def _nearest_on_cylinder(shape, x: float, y: float, z: float) -> tuple[float, float, float]:
    """The point of the solid cylinder nearest (x, y, z), a point outside it."""
    h, R = 0.5 * shape.length_m, shape.radius_m
    r = math.hypot(x, y)
    k = R / r if r > R else 1.0
    return k * x, k * y, _clamp(z, -h, h)


def _cylinder_end(shape, a, u):
    """Eq. (6b): the segment nearest an end (a disc or its rim); g(s) = |x(s) - nearest(x(s))| is convex in s,
    so a golden-section search brackets its minimum, then Newton on the rim's (rho - R)^2 + (z - z_c)^2
    polishes it to round-off. Returns s, S, Q, on_side (False)."""
    h, R = 0.5 * shape.length_m, shape.radius_m

    def gap(s: float) -> float:
        x, y, z = a[0] + s * u[0], a[1] + s * u[1], a[2] + s * u[2]
        qx, qy, qz = _nearest_on_cylinder(shape, x, y, z)
        return math.sqrt((x - qx) ** 2 + (y - qy) ** 2 + (z - qz) ** 2)

    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    low, high = 0.0, 1.0
    left, right = high - ratio * (high - low), low + ratio * (high - low)
    g_left, g_right = gap(left), gap(right)
    for _ in range(60):                      # 0.618^60 = 3e-13 of the segment
        if g_left <= g_right:
            high, right, g_right = right, left, g_left
            left = high - ratio * (high - low)
            g_left = gap(left)
        else:
            low, left, g_left = left, right, g_right
            right = low + ratio * (high - low)
            g_right = gap(right)
    s = min((gap(v), v) for v in (0.0, 0.5 * (low + high), 1.0))[1]
    S = _point(a, u, s)
    rho = math.hypot(S[0], S[1])
    if 0.0 < s < 1.0 and rho > R:
        # The rim: f(s) = (rho - R)^2 + (z - z_c)^2, f' = 2 (rho - R) rho' + 2 (z - z_c) u_z = 0.
        z_c = h if S[2] > 0 else -h
        uxy = u[0] * u[0] + u[1] * u[1]
        for _ in range(3):
            x, y, z = _point(a, u, s)
            rho = math.hypot(x, y)
            if rho <= R:
                break
            d_rho = (x * u[0] + y * u[1]) / rho
            dd_rho = (uxy - d_rho * d_rho) / rho
            slope = (rho - R) * d_rho + (z - z_c) * u[2]
            curvature = d_rho * d_rho + (rho - R) * dd_rho + u[2] * u[2]
            if curvature <= 0.0:
                break
            s = _clamp(s - slope / curvature)
        S = _point(a, u, s)
    Q = _nearest_on_cylinder(shape, *S)
    if math.sqrt((S[0] - Q[0]) ** 2 + (S[1] - Q[1]) ** 2 + (S[2] - Q[2]) ** 2) <= SEGMENT_CONTACT_TOLERANCE_m:
        return s, S, None, False
    return s, S, Q, False


def _mesh(shape, a, u):
    hull = shape.hull
    a, u = np.array(a), np.array(u)
    b = a + u
    normals, offsets = hull.plane_normals, hull.plane_offsets
    value_a, value_b = normals @ a + offsets, normals @ b + offsets
    # Eq. (7): the segment's interval inside every plane.
    if not np.any((value_a > 0) & (value_b > 0)):
        entering, leaving = value_a > 0, value_b > 0
        low = float(np.max(value_a[entering] / (value_a[entering] - value_b[entering]), initial=0.0))
        high = float(np.min(value_a[leaving] / (value_a[leaving] - value_b[leaving]), initial=1.0))
        if low <= high:
            return 0.5 * (low + high), tuple(a + 0.5 * (low + high) * u), None
    best, s_best, S, Q = math.inf, 0.0, a, a
    # Eq. (8) (i): an end p whose nearest hull point lies inside a face of plane i is value_i(p) away, and
    # then value_i(p) is the largest plane value at p (value_j(p) = value_j(Q) + g n_j . n_i <= g); so only
    # the plane of the largest value (or the other triangles of its facet) can hold p's projection.
    for s, point, value in ((0.0, a, value_a), (1.0, b, value_b)):
        i = int(np.argmax(value))
        if value[i] <= 0 or value[i] >= best:
            continue
        for j in hull.facet_triangles[hull.triangle_facets[i]]:
            if np.all(hull.triangle_edge_normals[j] @ point + hull.triangle_edge_offsets[j] >= -_INSIDE_TOLERANCE_m):
                best, s_best, S, Q = float(value[i]), s, point, point - value[i] * normals[i]
                break
    # Eq. (8) (ii): the segment against the edges with a side plane positive at an end (the nearest point of
    # an edge, x - y in the cone of its two side normals, makes one of them positive at x, so at a or b).
    facing = (value_a > 0) | (value_b > 0)
    edges = np.flatnonzero(facing[hull.edge_triangles].any(axis=1))
    starts, vectors = hull.edge_starts_m[edges], hull.edge_vectors_m[edges]
    s_edges, t_edges = _segments_closest_many(a, u, starts, vectors)
    gaps = (a + s_edges[:, None] * u) - (starts + t_edges[:, None] * vectors)
    lengths = np.einsum("ij,ij->i", gaps, gaps)
    k = int(np.argmin(lengths))
    if math.sqrt(float(lengths[k])) < best:
        s_best = float(s_edges[k])
        best, S, Q = math.sqrt(float(lengths[k])), a + s_best * u, starts[k] + float(t_edges[k]) * vectors[k]
    if best <= SEGMENT_CONTACT_TOLERANCE_m:
        return s_best, tuple(S), None
    return s_best, tuple(S), tuple(Q)


def capsule_object_distance(p_A_W, p_B_W, capsule_radius_m: float, obj: shapes.GraspObject) -> SurfaceDistance:
    """Signed distance of the capsule (segment A-B in W, radius d) to the object, Eq. (3)-(8).

    InputError when the segment touches or enters the object (deeper than d).
    """
    R, p = obj.R_WO, obj.p_WO
    ends = ((np.array((p_A_W, p_B_W), dtype=float) - p) @ R).tolist()     # R^T (A - p), R^T (B - p)
    a, b = ends
    u = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    shape = obj.shape
    on_side = True
    kind = shape.kind
    if kind == "sphere":
        s, S, Q = _sphere(shape, a, u)
    elif kind == "capsule":
        s, S, Q = _capsule(shape, a, u)
    elif kind == "box":
        s, S, Q = _box(shape, a, u)
    elif kind == "cylinder":
        s, S, Q, on_side = _cylinder_side(shape, a, u)
    elif kind == "mesh":
        s, S, Q = _mesh(shape, a, u)
    else:
        raise InputError(f"no distance to a {type(shape).__name__}: use a drake_hand.physics.geometry.shapes shape")
    if Q is None:
        raise InputError(f"a hand link's axis touches or enters the {kind} (deeper than its capsule radius "
                         f"{capsule_radius_m} m): place the object clear of the open hand")
    offset = (Q[0] - S[0], Q[1] - S[1], Q[2] - S[2])
    g = math.sqrt(_dot(offset, offset))
    # One product maps S, Q (points) and n (a direction) back to W, Eq. (3).
    W = np.array((S, Q, (offset[0] / g, offset[1] / g, offset[2] / g))) @ R.T
    n = W[2]
    return SurfaceDistance(distance_m=g - capsule_radius_m, p_hand_m=W[0] + p + capsule_radius_m * n,
                           p_object_m=W[1] + p, normal=n, axial_m=float(Q[2]), on_side=on_side,
                           along_m=s * math.sqrt(_dot(u, u)), p_object_O_m=np.array(Q))


# -- the palm's face -----------------------------------------------------------------------------------


def _clip_polygon(points, face_x_m, face_y_m) -> list[tuple[float, float, float]]:
    """The polygon ``points`` ((k, 3) in F) clipped to the rectangle by its x, y (Sutherland-Hodgman);
    points on a clipped edge are interpolated in 3D (the polygon is planar)."""
    points = np.asarray(points)
    x, y = points[:, 0], points[:, 1]
    if x.min() >= face_x_m[0] and x.max() <= face_x_m[1] and y.min() >= face_y_m[0] and y.max() <= face_y_m[1]:
        return [tuple(point) for point in points.tolist()]          # all above the rectangle: nothing to clip
    polygon = [tuple(point) for point in points.tolist()]
    for k, bound, sign in ((0, face_x_m[0], 1.0), (0, face_x_m[1], -1.0), (1, face_y_m[0], 1.0),
                           (1, face_y_m[1], -1.0)):
        if not polygon:
            return []
        kept = []
        previous = polygon[-1]
        inside_p = sign * (previous[k] - bound) >= 0
        for current in polygon:
            inside_c = sign * (current[k] - bound) >= 0
            if inside_c != inside_p:
                w = (bound - previous[k]) / (current[k] - previous[k])
                kept.append(tuple(p0 + w * (p1 - p0) for p0, p1 in zip(previous, current)))
            if inside_c:
                kept.append(current)
            previous, inside_p = current, inside_c
        polygon = kept
    # A clipped corner can repeat a vertex (a polygon edge on the rectangle's edge): keep one.
    unique = [point for i, point in enumerate(polygon)
              if max(abs(x - y) for x, y in zip(point, polygon[i - 1])) > 1e-12 or len(polygon) == 1]
    return unique


def _clip_segment(start: np.ndarray, end: np.ndarray, face_x_m, face_y_m) -> list[np.ndarray]:
    """The part of the segment (in F) whose x, y lie on the rectangle: its ends (Liang-Barsky)."""
    direction = end - start
    low, high = 0.0, 1.0
    for k, (lower, upper) in enumerate((face_x_m, face_y_m)):
        if abs(direction[k]) < 1e-15:
            if not lower <= start[k] <= upper:
                return []
            continue
        ends = sorted(((lower - start[k]) / direction[k], (upper - start[k]) / direction[k]))
        low, high = max(low, ends[0]), min(high, ends[1])
    if low > high:
        return []
    if high - low <= 1e-12 or float(np.linalg.norm((high - low) * direction)) <= 1e-12:
        return [start + low * direction]
    return [start + low * direction, start + high * direction]



def face_object_distances(X_WF, face_x_m: tuple[float, float], face_y_m: tuple[float, float],
                          obj: shapes.GraspObject) -> tuple[SurfaceDistance, ...]:
    """The point contacts of the rectangle z = 0 of frame F (x in face_x_m, y in face_y_m, the palm below)
    with the object above it, Eq. (9); empty when none of its lowest feature lies above the rectangle.

    InputError when the object's origin is not above the face.
    """
    return face_shape_distances(obj.shape, X_WF, face_x_m, face_y_m, obj.p_WO, obj.R_WO)


def face_shape_distances(shape, X_WF, face_x_m: tuple[float, float], face_y_m: tuple[float, float], p_WO,
                         R_WO) -> tuple[SurfaceDistance, ...]:
    """`face_object_distances` of ``shape`` at the pose (p_WO, R_WO) (the solver's moving object)."""
    p_WO, R_WO = np.asarray(p_WO, dtype=float), np.asarray(R_WO, dtype=float)
    R_WF, p_WF = X_WF.rotation().matrix(), X_WF.translation()
    R_FO = R_WF.T @ R_WO
    p_FO = (p_WO - p_WF) @ R_WF
    if p_FO[2] <= 0:
        raise InputError(f"the {shape.kind}'s centre is {p_FO[2]:.4g} m from the palm's face, on the palm's side: "
                         "place it above the palm")
    z_F = np.array([0.0, 0.0, 1.0])
    if isinstance(shape, shapes.Sphere):
        lowest = p_FO - shape.radius_m * z_F
        inside = face_x_m[0] <= lowest[0] <= face_x_m[1] and face_y_m[0] <= lowest[1] <= face_y_m[1]
        points = [lowest] if inside else []
    elif isinstance(shape, shapes.Cylinder):
        points = [c.p_object_m for c in palm_face_cylinder(face_x_m, face_y_m, p_FO, R_FO[:, 2], shape.radius_m,
                                                           shape.length_m)]
    elif isinstance(shape, shapes.Capsule):
        half = 0.5 * shape.length_m * R_FO[:, 2]
        points = _clip_segment(p_FO - half - shape.radius_m * z_F, p_FO + half - shape.radius_m * z_F,
                               face_x_m, face_y_m)
    elif isinstance(shape, shapes.Box):
        h = shape.half_size_m
        k = int(np.argmax(np.abs(R_FO[2])))
        sign = -1.0 if R_FO[2, k] > 0 else 1.0               # the face whose outward normal points most down
        i, j = (k + 1) % 3, (k + 2) % 3
        corners_O = []
        for ci, cj in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            corner = np.zeros(3)
            corner[k], corner[i], corner[j] = sign * h[k], ci * h[i], cj * h[j]
            corners_O.append(corner)
        points = _clip_polygon(p_FO + np.asarray(corners_O) @ R_FO.T, face_x_m, face_y_m)
    elif isinstance(shape, shapes.ConvexMesh):
        hull = shape.hull
        lowest = int(np.argmin(hull.facet_normals @ R_FO[2]))      # z_F of each facet's normal
        points = _clip_polygon(p_FO + hull.vertices_m[hull.facet_vertices[lowest]] @ R_FO.T, face_x_m, face_y_m)
    else:
        raise InputError(f"no face contact with a {type(shape).__name__}: "
                         "use a shape of drake_hand.physics.geometry.shapes")
    if not points:
        return ()
    normal_W = R_WF[:, 2].copy()
    points_F = np.array(points, dtype=float).reshape(-1, 3)
    on_face_F = points_F * (1.0, 1.0, 0.0)
    points_W = p_WF + points_F @ R_WF.T
    hand_W = p_WF + on_face_F @ R_WF.T
    points_O = (points_W - p_WO) @ R_WO
    return tuple(SurfaceDistance(distance_m=float(points_F[i, 2]), p_hand_m=hand_W[i], p_object_m=points_W[i],
                                 normal=normal_W, axial_m=float(points_O[i, 2]), on_side=True,
                                 p_object_O_m=points_O[i]) for i in range(len(points_F)))


# -- k capsules at once ----------------------------------------------------------------------------------


def _rows_dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", x, y)


def _mesh_many(shape, a: np.ndarray, u: np.ndarray):
    """`_mesh` for k segments at once (a, u: (k, 3) in O): Eq. (7)-(8) on (k, planes) and (k, edges) arrays.
    Returns s (k,), S (k, 3), Q (k, 3), touching (k,)."""
    hull = shape.hull
    k = len(a)
    b = a + u
    normals, offsets = hull.plane_normals, hull.plane_offsets
    value_a, value_b = a @ normals.T + offsets, b @ normals.T + offsets                 # (k, m)
    # Eq. (7): rows whose interval inside every plane is not empty touch or cross the mesh.
    with np.errstate(divide="ignore", invalid="ignore"):
        crossing = value_a / (value_a - value_b)
    separated = np.any((value_a > 0) & (value_b > 0), axis=1)
    low = np.max(np.where(value_a > 0, crossing, 0.0), axis=1, initial=0.0)
    high = np.min(np.where(value_b > 0, crossing, 1.0), axis=1, initial=1.0)
    touching = ~separated & (low <= high)
    # Eq. (8) (i): an end whose projection a facing triangle holds is that plane's value away (any such
    # triangle gives the distance: its foot is a point of the mesh, no nearer than the largest plane value).
    m = len(offsets)
    flat_normals = hull.triangle_edge_normals.reshape(3 * m, 3)
    best = np.full(k, np.inf)
    s_best, S, Q = np.zeros(k), a.copy(), a.copy()
    for s_end, point, value in ((0.0, a, value_a), (1.0, b, value_b)):
        holds = np.all((point @ flat_normals.T).reshape(k, m, 3) + hull.triangle_edge_offsets >= -_INSIDE_TOLERANCE_m,
                       axis=2)
        candidates = np.where(holds & (value > 0), value, -np.inf)
        i = np.argmax(candidates, axis=1)
        found = candidates[np.arange(k), i]
        better = (found > 0) & (found < best)
        best = np.where(better, found, best)
        s_best = np.where(better, s_end, s_best)
        S = np.where(better[:, None], point, S)
        Q = np.where(better[:, None], point - found[:, None] * normals[i], Q)
    # Eq. (8) (ii): every segment against every hull edge, Eq. (5) on (k, edges) arrays.
    q, v = hull.edge_starts_m, hull.edge_vectors_m
    aa, e = _rows_dot(u, u)[:, None], _rows_dot(v, v)[None, :]
    bb = u @ v.T
    c = _rows_dot(u, a)[:, None] - u @ q.T                                             # u . (a - q)
    f = a @ v.T - _rows_dot(q, v)[None, :]                                             # v . (a - q)
    s, t = _segment_parameters(aa, bb, c, e, f)
    r2 = _rows_dot(a, a)[:, None] - 2 * a @ q.T + _rows_dot(q, q)[None, :]            # |a - q|^2
    squared = r2 + s * s * aa + t * t * e + 2 * s * c - 2 * t * f - 2 * s * t * bb
    j = np.argmin(squared, axis=1)
    rows = np.arange(k)
    s_edge, t_edge = s[rows, j], t[rows, j]
    S_edge = a + s_edge[:, None] * u
    Q_edge = q[j] + t_edge[:, None] * v[j]
    g_edge = np.linalg.norm(Q_edge - S_edge, axis=1)
    better = g_edge < best
    best = np.where(better, g_edge, best)
    s_best = np.where(better, s_edge, s_best)
    S = np.where(better[:, None], S_edge, S)
    Q = np.where(better[:, None], Q_edge, Q)
    return s_best, S, Q, touching | (best <= SEGMENT_CONTACT_TOLERANCE_m)


def capsules_shape_distances(shape, p_A_W, p_B_W, capsule_radii_m, p_WO, R_WO) -> SurfaceDistances:
    """`capsule_object_distance` of k capsules (segments A_i-B_i, (k, 3) arrays, radii (k,)) against ``shape``
    at the pose (p_WO, R_WO), Eq. (3)-(8), vectorised over the capsules (a cylinder's ends (6b) row by row).
    ``functools.partial(capsules_shape_distances, shape)`` is the solver's (p_A, p_B, radii, p_WO, R_WO) call.

    InputError when some segment touches or enters the object.
    """
    R, p = np.asarray(R_WO, dtype=float), np.asarray(p_WO, dtype=float)
    a = (np.asarray(p_A_W, dtype=float).reshape(-1, 3) - p) @ R
    u = (np.asarray(p_B_W, dtype=float).reshape(-1, 3) - p) @ R - a
    k = len(a)
    d = np.broadcast_to(np.asarray(capsule_radii_m, dtype=float), (k,))
    uu = _rows_dot(u, u)
    uu_safe = np.where(uu > 0, uu, 1.0)
    on_side = np.ones(k, dtype=bool)
    kind = shape.kind
    if kind == "sphere":                                                         # Eq. (4)
        s = np.where(uu > 0, np.clip(-_rows_dot(a, u) / uu_safe, 0.0, 1.0), 0.0)
        S = a + s[:, None] * u
        r = np.linalg.norm(S, axis=1)
        touching = r - shape.radius_m <= SEGMENT_CONTACT_TOLERANCE_m
        Q = S * (shape.radius_m / np.where(r > 0, r, 1.0))[:, None]
    elif kind == "capsule":                                                      # Eq. (5)
        h = 0.5 * shape.length_m
        r0 = a + np.array([0.0, 0.0, h])                   # a - (0, 0, -h)
        e, b = 4 * h * h, 2 * h * u[:, 2]
        c, f = _rows_dot(u, r0), 2 * h * r0[:, 2]
        s, t = _segment_parameters(uu, b, c, e, f)
        with np.errstate(divide="ignore", invalid="ignore"):
            parallel = (uu > 0) & (u[:, 0] ** 2 + u[:, 1] ** 2 <= PARALLEL_TOLERANCE * uu)
            if np.any(parallel):   # the midpoint of the overlap of the z ranges, or the nearer ends
                z0, z1 = np.minimum(a[:, 2], a[:, 2] + u[:, 2]), np.maximum(a[:, 2], a[:, 2] + u[:, 2])
                low, high = np.maximum(z0, -h), np.minimum(z1, h)
                z = np.where(low <= high, 0.5 * (low + high), np.where(z0 > h, z0, z1))
                s_parallel = np.clip((z - a[:, 2]) / np.where(parallel, u[:, 2], 1.0), 0, 1)
                s = np.where(parallel, s_parallel, s)
                t = np.where(parallel, np.clip((a[:, 2] + s * u[:, 2] + h) / (2 * h), 0, 1), t)
        S = a + s[:, None] * u
        offset = S - np.column_stack([np.zeros(k), np.zeros(k), -h + 2 * h * t])
        r = np.linalg.norm(offset, axis=1)
        touching = r - shape.radius_m <= SEGMENT_CONTACT_TOLERANCE_m
        Q = S - offset + offset * (shape.radius_m / np.where(r > 0, r, 1.0))[:, None]
    elif kind == "box":                                                          # Eq. (6)
        h = shape.half_size_m
        with np.errstate(divide="ignore", invalid="ignore"):
            crossings = np.concatenate([(h - a) / u, (-h - a) / u], axis=1)
        crossings = np.where(np.isfinite(crossings) & (crossings > 0) & (crossings < 1), crossings, 1.0)
        knots = np.sort(np.concatenate([np.zeros((k, 1)), crossings, np.ones((k, 1))], axis=1), axis=1)
        low, high = knots[:, :-1], knots[:, 1:]
        middle = a[:, None, :] + (0.5 * (low + high))[..., None] * u[:, None, :]     # (k, 7, 3)
        face = np.where(middle > h, h, np.where(middle < -h, -h, np.nan))
        outside = ~np.isnan(face)
        w = np.where(outside, a[:, None, :] - np.nan_to_num(face), 0.0)
        uo = np.where(outside, u[:, None, :], 0.0)
        alpha, beta = np.sum(uo * uo, axis=2), np.sum(uo * w, axis=2)
        with np.errstate(divide="ignore", invalid="ignore"):
            s_pieces = np.where(alpha > 0, np.clip(-beta / np.where(alpha > 0, alpha, 1.0), low, high), low)
        values = np.sum((w + s_pieces[..., None] * uo) ** 2, axis=2)
        s = s_pieces[np.arange(k), np.argmin(values, axis=1)]
        S = a + s[:, None] * u
        Q = np.clip(S, -h, h)
        touching = np.linalg.norm(Q - S, axis=1) <= SEGMENT_CONTACT_TOLERANCE_m
    elif kind == "mesh":
        s, S, Q, touching = _mesh_many(shape, a, u)
    elif kind == "cylinder":                                                     # Eq. (1)-(2)
        wu = u[:, 0] ** 2 + u[:, 1] ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where((wu > PARALLEL_TOLERANCE ** 2 * uu) & (uu > 0),
                         np.clip(-(a[:, 0] * u[:, 0] + a[:, 1] * u[:, 1]) / np.where(wu > 0, wu, 1.0), 0, 1), 0.5)
        S = a + s[:, None] * u
        r = np.hypot(S[:, 0], S[:, 1])
        on_side = np.abs(S[:, 2]) <= 0.5 * shape.length_m + 1e-12
        touching = on_side & (r - shape.radius_m <= SEGMENT_CONTACT_TOLERANCE_m)
        Q = S.copy()
        Q[:, :2] *= (shape.radius_m / np.where(r > 0, r, 1.0))[:, None]
        for i in np.flatnonzero(~on_side):                                       # Eq. (6b), row by row
            s[i], S[i], end, _ = _cylinder_end(shape, a[i], u[i])
            if end is None:
                touching[i] = True
            else:
                Q[i] = end
    else:
        raise InputError(f"no distance to a {type(shape).__name__}: use a drake_hand.physics.geometry.shapes shape")
    if np.any(touching):
        raise InputError(f"a hand link's axis touches or enters the {kind} (capsule {int(np.argmax(touching)) + 1} "
                         f"of {k}, deeper than its radius): place the object clear of the open hand")
    offset = Q - S
    g = np.linalg.norm(offset, axis=1)
    n = (offset / g[:, None]) @ R.T
    return SurfaceDistances(distance_m=g - d, p_hand_m=S @ R.T + p + d[:, None] * n, p_object_m=Q @ R.T + p,
                            normal=n, on_side=on_side, along_m=s * np.sqrt(uu), axial_m=Q[:, 2].copy(),
                            p_object_O_m=Q)


def capsules_object_distances(p_A_W, p_B_W, capsule_radii_m, obj: shapes.GraspObject) -> SurfaceDistances:
    """`capsules_shape_distances` at the object's own pose."""
    return capsules_shape_distances(obj.shape, p_A_W, p_B_W, capsule_radii_m, obj.p_WO, obj.R_WO)
