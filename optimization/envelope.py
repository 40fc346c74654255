r"""Envelope (power) grasps of the hand: where to place an object, and how hard the thumb pulls.

The problem. An arm places a free object O (a cylinder, sphere, box, capsule or convex mesh,
mass m) in front of the open hand and holds it while every tendon closes; then it lets go.
Choose the placement X_PO (the object's pose in the palm frame P) and the thumb's tension so
that, released, the object is held, every finger keeps a stable contact set (each contact
pressed by at least `STABLE_FORCE_N` and sticking), as many phalanges as possible press, the
article's advice for a finger is followed (no contact on link 1; links {2, n-1, n}, i.e.
{2, 6, 7} of a 7-link finger, preferred) and the Ferrari-Canny epsilon is largest.

Decision variables (`PoseVariables`, the search box `SearchBox`):

    z = (x, y, g, psi, rho)                                                              (1)
    R_PO = R_z(psi) R_0,   p_PO = (x, y, h(R_PO) + g),   T_thumb = rho T,  T_finger = T     (2)

R_0 turns O's z onto P's y (the object's axis across the palm, the fingers wrap it; O's y
along -z of P), psi yaws it about the palm's normal (psi > 0 brings the little finger's end
toward the wrist: the oblique power grasp), h(R) = max over the shape's points of -(R p)_z is
the depth of the shape below its origin (`depth_below_m`), so g is the gap between the object
and the palmar plane (the open fingers' palmar surfaces lie in it too), and rho scales the
thumb's tension against the fingers' common T. A sphere has no psi.

The evaluation of one z (`_grasp_task`, a task of `drake_hand.studies.executor`): the hand's
quasi-static frictional grasp of the free object (`drake_hand.physics.quasistatic.hand`,
closed with the object held, then released under gravity until at rest or given up) and its
quality (`drake_hand.studies.hand.grasp_answer`), on one of two closings: the hand's default,
converged (exact Coulomb steps between events, refined to 1 % of the largest force), or the
search's surrogate (one ramp of 20 programs each followed by the exact step in its modes, not
refined, `HandQuasistaticParameters.surrogate`; about 5 times cheaper, and its verdicts can
differ: at the default 60 mm placement it says held, 7.3 mm and 9.9 deg, where the converged
closing and SAP find 22 and 28 mm). Its score, maximised:

    S(z) = W_h held + W_e E + W_p P + W_a A + W_eps eps - W_d max(d / d_h, theta / theta_h)   (3)

with E the fingers (not the thumb) whose contact state is stable and presses two or more
phalanges, P the pressed phalanges over every digit, A = sum over the fingers of
|pressed links in {2, n-1, n}| - 2 [link 1 pressed], eps the Ferrari-Canny epsilon (L1,
torques over the object's size), d and theta the object's displacement and rotation at rest and
d_h, theta_h the held rule's bounds (`drake_hand.physics.geometry.objects.HeldRule`: 10 mm, 10 deg by
default). The weights `WEIGHTS` (1000, 100, 20, 5, 2, 1) put "held" above everything else; below it
the terms trade: P spans 0..15 phalanges (x 20 = 300 > the weight of one more enveloping finger,
100) and A spans -8..12 (x 5), so more pressed phalanges can outrank one more finger on two of them.
eps and the settling distance are the continuous terms that guide the local search. A placement
that overlaps the palm or the open hand, that no digit reaches or whose grasp never comes to
rest scores `INVALID_SCORE`.

The search (`plan_envelope`): a scrambled Sobol design of ``design`` points of the box (and the
default placement: the object's far side 5 mm beyond the palm's edge, 2 mm above the palm, no
yaw, rho = 1), evaluated in parallel on the executor; then a compass (pattern) search from the
best point (Kolda, Lewis and Torczon 2003): poll z +- s e_i for every variable i (clipped to
the box, each poll in parallel), move to the best poll that improves S, else halve s; from
s = 1/4 of the box down to 1/16, within ``budget`` evaluations in all, each on the surrogate
closing (``search_closing``). Then the verification: the ``verify`` best distinct valid placements
of the search are solved again on the converged closing, and the plan is the best of them there
(a held grasp whose closing converged first, then by S); every reported plan is the converged
closing's answer. Every evaluation is a plain-data task, so the result does not depend on the engine
(local pool or Dask; the local pool's processes persist across the stages, keeping their built hand).

Robustness to the arm (`perturb_plan`): the planned pose perturbed by a placement error
(delta p uniform in the ball of radius e_p, a rotation about a uniformly random axis by an angle
e_theta u^(1/3), u uniform on [0, 1]: uniform in the ball of rotation vectors), the arm
stopped by the palm (a pose whose object would cross the palmar plane is lifted along z to
`LIFT_CLEARANCE_m` above it), at the planned tensions; and random placements uniform in the
search box at the same tensions (the hand-level Fig. 8 of the article). Samples are drawn on
the client from ``seed`` before any task runs: the same seed gives the same batch on any engine.

Why the default placement touches with link 7 only (`free_closing_contacts`): before any
contact a finger closes along q_i(T) = q0_i + T r_i / k_i (its joint springs and pulleys), all
joints at once; which link meets the object first is decided by that path, and the contact
that follows stops the chain there.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from collections import Counter
from collections.abc import Sequence

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from scipy.stats import qmc

from drake_hand.errors import DrakeHandError, InputError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.contact import STABLE_FORCE_N
from drake_hand.physics.model.finger import check_tendon_N
from drake_hand.physics.model.hand import Hand
from drake_hand.physics.quasistatic.hand import DEFAULT_GRASP_TENDON_N, HandGraspSolver, HandQuasistaticParameters
from drake_hand.physics.quasistatic.solver import PALM, grasp_size_m
from drake_hand.studies.executor import Executor, LocalPool, run_all, worker_cache

# Eq. (3)'s weights.
WEIGHTS = {"held": 1000.0, "enveloping": 100.0, "phalanges": 20.0, "article": 5.0, "epsilon": 2.0, "settle": 1.0}
INVALID_SCORE = -1.0e4
# The article's per-finger advice: no contact on link 1; links 2, n-1, n preferred (2, 6, 7 of 7).
AVOID_LINK = 1
# The search box of Eq. (1), beyond the object's own extent: its far (distal) side from
# X_BEHIND_m behind to X_BEYOND_m beyond the palm's distal edge; y within Y_SPAN_m of the palm's
# centre line; the gap in GAP_m; the yaw in YAW_rad; the thumb's tension ratio in THUMB_RATIO.
X_BEHIND_m = 0.015
X_BEYOND_m = 0.025
Y_SPAN_m = 0.015
GAP_m = (0.001, 0.015)
YAW_rad = (-0.3, 0.5)
THUMB_RATIO = (1.0, 4.0)
# The default placement (the first design point): far side 5 mm beyond the palm's edge, 2 mm above it.
DEFAULT_BEYOND_m = 0.005
DEFAULT_GAP_m = 0.002
# The compass search's steps, as fractions of the box.
FIRST_STEP = 0.25
LAST_STEP = 1.0 / 16.0
# A perturbed pose that would cross the palmar plane is lifted to this clearance (m): the palm stops the arm.
LIFT_CLEARANCE_m = 0.0005
DEFAULT_DESIGN = 16
DEFAULT_BUDGET = 48
VARIABLES = ("x_m", "y_m", "gap_m", "yaw_rad", "thumb_ratio")
# The closings of an evaluation: the hand's default (exact steps between events, refined to 1 %: every
# reported grasp) and the search's cheaper surrogate (`HandQuasistaticParameters.surrogate`).
CONVERGED = "converged"
SURROGATE = "surrogate"
CLOSINGS = (CONVERGED, SURROGATE)
# The search's best distinct placements re-solved with the converged closing; the plan is the best of them.
DEFAULT_VERIFY = 4
# The design's reach point (`reach_point`): an (x, y) grid of the box, and the free closing's samples per digit.
REACH_GRID = (7, 11)
REACH_SAMPLES = 40


# -- objects --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class EnvelopeObject:
    """An object to plan for: its ``--object`` text (plain data, parsed again by the workers), its shape
    and mass.

    Args:
        text: ``cylinder,D[,L]``, ``sphere,D``, ``box,X,Y,Z``, ``capsule,D,L``, ``mesh,PATH[,SCALE]``, or a
            shipped object's name (``bottle``, ``mug``; its stated mass).
        mass_kg: its mass (a shipped object's: from ``models/objects/objects.yaml`` unless given).
    """

    text: str
    mass_kg: float
    shape: shapes.Shape = dataclasses.field(compare=False, repr=False)

    @classmethod
    def parse(cls, text: str, mass_kg: float | None = None) -> EnvelopeObject:
        text = str(text).strip()
        table = shapes.shipped_objects()
        if text in table:
            shape = shapes.ConvexMesh(table[text]["mesh"])
            mass = table[text]["mass_kg"] if mass_kg is None else mass_kg
        else:
            shape = shapes.parse_object(text)
            mass = shapes.DEFAULT_MASS_kg if mass_kg is None else mass_kg
        obj = shapes.GraspObject(shape, RigidTransform(), mass)   # checks the mass
        return cls(text, obj.mass_kg, shape)

    @property
    def kind(self) -> str:
        return self.shape.kind

    @property
    def label(self) -> str:
        return self.text

    @property
    def size_m(self) -> float:
        """The object's size: torques of epsilon over it, the default held displacement."""
        return grasp_size_m(self.shape)

    @property
    def has_yaw(self) -> bool:
        return not isinstance(self.shape, shapes.Sphere)

    def at(self, X_PO: RigidTransform) -> shapes.GraspObject:
        return shapes.GraspObject(self.shape, X_PO, self.mass_kg)

    def as_dict(self) -> dict:
        return {"text": self.text, "kind": self.kind, "mass_kg": self.mass_kg, "size_m": self.size_m,
                "shape": self.shape.as_dict()}


# O's z along P's y, O's x along P's x, O's y along -z of P (Eq. 2's R_0).
R_ACROSS = RotationMatrix(RollPitchYaw(-0.5 * math.pi, 0.0, 0.0))


def _shape_points(shape: shapes.Shape) -> np.ndarray | None:
    if isinstance(shape, shapes.ConvexMesh):
        return shape.vertices_m
    if isinstance(shape, shapes.Box):
        h = np.asarray(shape.half_size_m)
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    return None


def depth_m(shape: shapes.Shape, R_PO: np.ndarray, direction) -> float:
    """max over the shape's points p (in O) of (R_PO p) . direction: its extent from O's origin along a unit
    ``direction`` of P (Eq. 2's h with direction -z)."""
    d = np.asarray(R_PO).T @ np.asarray(direction, dtype=float)   # the direction in O
    points = _shape_points(shape)
    if points is not None:
        return float(np.max(points @ d))
    if isinstance(shape, shapes.Sphere):
        return float(shape.radius_m)
    half = 0.5 * shape.length_m
    if isinstance(shape, shapes.Cylinder):    # the rim: R |d_xy| + L/2 |d_z|
        return float(shape.radius_m * math.hypot(d[0], d[1]) + half * abs(d[2]))
    if isinstance(shape, shapes.Capsule):     # the end sphere: R + L/2 |d_z|
        return float(shape.radius_m + half * abs(d[2]))
    raise InputError(f"no extent for the shape {shape.kind!r}")


def depth_below_m(shape: shapes.Shape, R_PO: np.ndarray) -> float:
    """Eq. (2)'s h(R): how far the shape reaches below its origin along -z of P."""
    return depth_m(shape, R_PO, (0.0, 0.0, -1.0))


# -- the decision variables -----------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PoseVariables:
    """Eq. (1)'s z: the object's centre x, y over the palm (m), its gap above the palmar plane (m), its yaw
    about the palm's normal (rad) and the thumb's tension over the fingers' (ratio)."""

    x_m: float
    y_m: float
    gap_m: float
    yaw_rad: float
    thumb_ratio: float

    def vector(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in VARIABLES])

    def as_dict(self) -> dict:
        return {name: float(getattr(self, name)) for name in VARIABLES}


def placement(obj: EnvelopeObject, z: PoseVariables) -> RigidTransform:
    """Eq. (2): the pose X_PO of the object for the variables ``z``."""
    R = RotationMatrix.MakeZRotation(z.yaw_rad) @ R_ACROSS
    height = depth_below_m(obj.shape, R.matrix()) + z.gap_m
    return RigidTransform(R, [z.x_m, z.y_m, height])


def tensions(hand: Hand, tendon_N: float, thumb_ratio: float) -> dict[str, float]:
    """Eq. (2): T for every finger, rho T for the thumb."""
    return {digit.name: float(tendon_N * (thumb_ratio if digit.is_thumb else 1.0)) for digit in hand.digits}


@dataclasses.dataclass(frozen=True)
class SearchBox:
    """The box of Eq. (1) for one object: per variable its (low, high); a fixed variable has low == high."""

    low: np.ndarray
    high: np.ndarray

    @classmethod
    def around(cls, hand: Hand, obj: EnvelopeObject) -> SearchBox:
        (_, x1), (y0, y1), _ = hand.palm_box_m
        # The object's extent toward the fingers, axis across the palm (no yaw).
        reach_x = depth_m(obj.shape, R_ACROSS.matrix(), (1.0, 0.0, 0.0))
        yaw = YAW_rad if obj.has_yaw else (0.0, 0.0)
        centre_y = 0.5 * (y0 + y1)
        low = np.array([x1 - reach_x - X_BEHIND_m, centre_y - Y_SPAN_m, GAP_m[0], yaw[0], THUMB_RATIO[0]])
        high = np.array([x1 - reach_x + X_BEYOND_m, centre_y + Y_SPAN_m, GAP_m[1], yaw[1], THUMB_RATIO[1]])
        return cls(low, high)

    def default(self, hand: Hand, obj: EnvelopeObject) -> PoseVariables:
        (_, x1), (y0, y1), _ = hand.palm_box_m
        reach_x = depth_m(obj.shape, R_ACROSS.matrix(), (1.0, 0.0, 0.0))
        return self.variables(self.unit(np.array([x1 - reach_x + DEFAULT_BEYOND_m, 0.5 * (y0 + y1), DEFAULT_GAP_m,
                                                  0.0, 1.0])))

    @property
    def free(self) -> np.ndarray:
        return self.high > self.low

    def unit(self, vector: np.ndarray) -> np.ndarray:
        """The variables scaled into [0, 1] (a fixed one: 0)."""
        span = np.where(self.free, self.high - self.low, 1.0)
        return np.clip((np.asarray(vector, dtype=float) - self.low) / span, 0.0, 1.0) * self.free

    def variables(self, unit: np.ndarray) -> PoseVariables:
        values = self.low + np.clip(unit, 0.0, 1.0) * (self.high - self.low)
        return PoseVariables(*(float(v) for v in values))

    def as_dict(self) -> dict:
        return {name: [float(lo), float(hi)] for name, lo, hi in zip(VARIABLES, self.low, self.high)}


# -- one evaluation (a task on the executor) ------------------------------------------------------


def score_of(summary: dict) -> float:
    """Eq. (3) of an evaluation's summary (`INVALID_SCORE` for no grasp)."""
    if summary.get("error"):
        return INVALID_SCORE
    w = WEIGHTS
    return float(w["held"] * bool(summary["held"]) + w["enveloping"] * summary["enveloping"]
                 + w["phalanges"] * summary["phalanges"] + w["article"] * summary["article"]
                 + w["epsilon"] * summary["epsilon"] - w["settle"] * summary["settle"])


def grasp_summary(hand: Hand, answer: dict, rule) -> dict:
    """Per digit its pressed links and phalanges, stable and enveloping flags; the terms of Eq. (3)."""
    digits, enveloping, phalanges, article = {}, 0, 0, 0
    for finger in answer["fingers"]:
        digit = hand.digit(finger["name"])
        pressed = sorted({c["link"] for c in finger["contacts"] if c["normal_force_N"] >= STABLE_FORCE_N})
        pressed_phalanges = sorted({digit.finger.phalanx_of(link) for link in pressed},
                                   key=lambda name: min(digit.finger.phalanges[name]))
        n = digit.finger.num_links
        is_enveloping = bool(finger["stable"]) and len(pressed_phalanges) >= 2
        preferred = {2, n - 1, n}
        links_article = len(preferred.intersection(pressed)) - 2 * (AVOID_LINK in pressed)
        if not digit.is_thumb:
            enveloping += is_enveloping
            article += links_article
        phalanges += len(pressed_phalanges)
        digits[finger["name"]] = {"links": finger["links"], "pressed_links": pressed,
                                  "phalanges": pressed_phalanges, "stable": bool(finger["stable"]),
                                  "enveloping": is_enveloping, "thumb": digit.is_thumb,
                                  "forces_N": {str(c["link"]): c["normal_force_N"] for c in finger["contacts"]}}
    summary = {"error": None, "held": bool(answer["held"]), "digits": digits, "enveloping": enveloping,
               "phalanges": phalanges, "article": article, "epsilon": float(answer["epsilon"]),
               "force_closure": bool(answer["force_closure"]),
               "displacement_m": float(answer["object_displacement_m"]),
               "rotation_rad": float(answer["object_rotation_rad"]),
               "settle": max(float(answer["object_displacement_m"]) / rule.displacement_m,
                             float(answer["object_rotation_rad"]) / rule.rotation_rad),
               "palm_contacts": len(answer["palm_contacts"]),
               "links_per_digit": float(np.mean([len(d["links"]) for d in digits.values()])),
               "solve_time_s": float(answer["solve_time_s"]), "converged": bool(answer["converged"]),
               "error_estimate_N": answer["error_estimate_N"], "steps": int(answer["steps"])}
    summary["score"] = score_of(summary)
    return summary


def _grasp_task(hand: Hand, payload: dict) -> dict:
    """One free grasp at one placement: plain data in (object text, pose, tensions, friction), plain data out."""
    from drake_hand.studies.hand import grasp_answer

    obj = worker_cache(("envelope object", payload["object"], payload["mass_kg"]),
                       lambda: EnvelopeObject.parse(payload["object"], payload["mass_kg"]))
    pose = payload["pose"]
    X_PO = RigidTransform(RotationMatrix(np.asarray(pose["rotation_matrix"], dtype=float)), pose["position_m"])
    out = {"key": payload.get("key"), "variables": payload.get("variables"), "pose": pose,
           "tendon_N": payload["tendon_N"]}
    parameters = HandQuasistaticParameters(mu=payload["mu"], held_displacement_m=payload["held_displacement_m"],
                                           held_rotation_rad=payload["held_rotation_rad"])
    closing = payload.get("closing", CONVERGED)
    if closing == SURROGATE:
        parameters = parameters.surrogate()
    out["closing"] = closing
    started, cpu = time.perf_counter(), time.process_time()
    try:
        solver = worker_cache(("envelope solver", hand.model, parameters, obj.text, obj.mass_kg),
                              lambda: HandGraspSolver(obj.at(X_PO), parameters, model=hand.model, free=True))
        solver.move_object(obj.at(X_PO))
        result = solver.grasp(payload["tendon_N"])
        answer = grasp_answer(result)
    except InputError as error:   # overlaps the palm or the open hand, or out of reach: no placement
        return out | {"error": f"invalid: {error}", "score": INVALID_SCORE,
                      "wall_time_s": time.perf_counter() - started, "cpu_time_s": time.process_time() - cpu}
    except DrakeHandError as error:   # a grasp that never comes to rest
        return out | {"error": f"failed: {error}", "score": INVALID_SCORE,
                      "wall_time_s": time.perf_counter() - started, "cpu_time_s": time.process_time() - cpu}
    summary = out | grasp_summary(hand, answer, parameters.held_rule) | {
        "wall_time_s": time.perf_counter() - started, "cpu_time_s": time.process_time() - cpu}
    if payload.get("full"):
        summary["grasp"] = answer
    return summary


def _pose_dict(X_PO: RigidTransform) -> dict:
    return {"position_m": [float(v) for v in X_PO.translation()],
            "quaternion_wxyz": [float(v) for v in X_PO.rotation().ToQuaternion().wxyz()],
            "rotation_matrix": X_PO.rotation().matrix().tolist()}


# -- the plan -------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class EnvelopeSettings:
    """What a plan solves.

    Args:
        tendon_N: the fingers' tension T (the thumb's is rho T, Eq. 2).
        mu: hand-object friction.
        held_displacement_m, held_rotation_rad: the held rule's bounds on the released object's final
            displacement and rotation (None: the rule's defaults, `drake_hand.physics.geometry.objects.HeldRule`).
        design: Sobol points of the first stage (a power of 2 is balanced).
        budget: evaluations of the whole search, design included (>= design + 1).
        seed: the Sobol scrambling's seed.
        search_closing: the closing the search ranks placements with: ``surrogate`` (default, one ramp of 20
            corrected programs) or ``converged`` (the hand's default).
        verify: the search's best distinct valid placements re-solved with the converged closing (>= 1); the plan
            is the best of them by Eq. (3) on the converged closing.
        reach_points: the design's reach points (`reach_points`, 0-3; default 1: the reach region's centre), in
            place of as many Sobol points.
    """

    tendon_N: float = DEFAULT_GRASP_TENDON_N
    mu: float = 0.5
    held_displacement_m: float | None = None
    held_rotation_rad: float | None = None
    design: int = DEFAULT_DESIGN
    budget: int = DEFAULT_BUDGET
    seed: int = 0
    search_closing: str = SURROGATE
    verify: int = DEFAULT_VERIFY
    reach_points: int = 1

    def __post_init__(self) -> None:
        check_tendon_N(self.tendon_N)
        self.parameters()
        for name, lowest in (("design", 1), ("budget", 2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < lowest:
                raise InputError(f"the plan's {name} must be an integer >= {lowest}, got {value!r}")
        if self.budget <= self.design:
            raise InputError(f"the plan's budget ({self.budget} evaluations) must exceed its design "
                             f"({self.design} points): the local search needs some")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"the seed must be an integer >= 0, got {self.seed!r}")
        if self.search_closing not in CLOSINGS:
            raise InputError(f"the search's closing must be one of {list(CLOSINGS)}, got {self.search_closing!r}")
        if isinstance(self.reach_points, bool) or self.reach_points not in (0, 1, 2, 3):
            raise InputError(f"the design's reach points must be 0, 1, 2 or 3, got {self.reach_points!r}")
        if isinstance(self.verify, bool) or not isinstance(self.verify, int) or self.verify < 1:
            raise InputError(f"the plan verifies its best placements with the converged closing: verify must be an "
                             f"integer >= 1, got {self.verify!r}")

    def parameters(self) -> HandQuasistaticParameters:
        """The grasps' parameters (friction and the held rule; the hand's defaults otherwise)."""
        return HandQuasistaticParameters(mu=self.mu, held_displacement_m=self.held_displacement_m,
                                         held_rotation_rad=self.held_rotation_rad)


@dataclasses.dataclass(frozen=True)
class EnvelopePlan:
    """The searched placements of one object and the best (the plan).

    Args:
        obj: the object.
        settings: what was solved.
        box: the search box.
        held_rule: the held rule of the grasps (`HeldRule.as_dict`).
        evaluations: every evaluation of the search in order (the design first, on ``settings.search_closing``),
            each a summary with its ``score``.
        best: index in ``evaluations`` of the placement planned (None: no valid placement).
        planned: the planned grasp's summary on the converged closing, with its full answer (``grasp``).
        stages: evaluations per stage (``design``, each poll, ``verify``).
        wall_time_s: the plan's wall time.
        verified: the search's best placements on the converged closing (``evaluation``: their index in
            ``evaluations``, ``search_score``: their score there); the planned one is the best of them.
    """

    obj: EnvelopeObject
    settings: EnvelopeSettings
    box: SearchBox
    held_rule: dict
    evaluations: tuple[dict, ...]
    best: int | None
    planned: dict | None
    stages: tuple[dict, ...]
    wall_time_s: float
    verified: tuple[dict, ...] = ()

    @property
    def variables(self) -> PoseVariables | None:
        return None if self.best is None else PoseVariables(**self.evaluations[self.best]["variables"])

    def as_dict(self) -> dict:
        return {"object": self.obj.as_dict(), "settings": dataclasses.asdict(self.settings),
                "held_rule": self.held_rule, "box": self.box.as_dict(), "weights": WEIGHTS,
                "evaluations": list(self.evaluations), "best": self.best, "planned": self.planned,
                "verified": list(self.verified), "search_closing": self.settings.search_closing,
                "stages": list(self.stages), "wall_time_s": self.wall_time_s,
                "cpu_time_s": float(sum(e.get("cpu_time_s", 0.0) for e in (*self.evaluations, *self.verified))),
                "valid": sum(1 for e in self.evaluations if not e.get("error")),
                "invalid": sum(1 for e in self.evaluations if (e.get("error") or "").startswith("invalid")),
                "failed": sum(1 for e in self.evaluations if (e.get("error") or "").startswith("failed"))}


def _payload(hand: Hand, obj: EnvelopeObject, z: PoseVariables, settings: EnvelopeSettings, key, *,
             full: bool = False, X_PO: RigidTransform | None = None, closing: str = CONVERGED) -> dict:
    X_PO = placement(obj, z) if X_PO is None else X_PO
    return {"key": key, "object": obj.text, "mass_kg": obj.mass_kg, "variables": z.as_dict(),
            "pose": _pose_dict(X_PO), "tendon_N": tensions(hand, settings.tendon_N, z.thumb_ratio),
            "mu": settings.mu, "held_displacement_m": settings.held_displacement_m,
            "held_rotation_rad": settings.held_rotation_rad, "full": full, "closing": closing}


def plan_envelope(hand: Hand, obj: EnvelopeObject | str, settings: EnvelopeSettings | None = None, *,
                  executor: Executor | None = None, progress: bool = True) -> EnvelopePlan:
    """The search of the module docstring: a Sobol design, then a compass search on Eq. (3)."""
    started = time.perf_counter()
    obj = EnvelopeObject.parse(obj) if isinstance(obj, str) else obj
    settings = settings or EnvelopeSettings()
    rule = settings.parameters().held_rule
    box = SearchBox.around(hand, obj)
    free = np.flatnonzero(box.free)
    executor = executor or LocalPool(1)
    evaluations: list[dict] = []
    seen: dict[tuple, int] = {}
    stages: list[dict] = []

    def evaluate(units: Sequence[np.ndarray], stage: str) -> list[int]:
        """Grasps the units not seen before (within the budget), in parallel; the indices of all that were."""
        fresh: dict[tuple, np.ndarray] = {}
        for unit in units:
            key = tuple(np.round(unit, 6))
            if key not in seen and key not in fresh:
                fresh[key] = unit
        chosen = list(fresh.items())[:max(0, settings.budget - len(evaluations))]
        payloads = [_payload(hand, obj, box.variables(unit), settings, len(evaluations) + i,
                             closing=settings.search_closing) for i, (_, unit) in enumerate(chosen)]
        results = run_all(executor, _grasp_task, hand, payloads, description=f"envelope plan {obj.label}: {stage}",
                          unit="grasp", progress=progress)
        for (key, unit), result in zip(chosen, results):
            seen[key] = len(evaluations)
            evaluations.append(result | {"unit": [float(v) for v in unit], "stage": stage})
        stages.append({"stage": stage, "evaluations": len(results)})
        keys = (tuple(np.round(unit, 6)) for unit in units)
        return [seen[key] for key in keys if key in seen]

    # Stage 1: the default placement and a scrambled Sobol design of the free variables.
    # The first design - 1 points of a 2^k Sobol sequence (k the smallest that has them).
    count = settings.design - 1
    sobol = (qmc.Sobol(d=len(free), scramble=True, seed=settings.seed).random(2 ** math.ceil(math.log2(count)))[:count]
             if count else np.zeros((0, len(free))))
    design = [box.unit(box.default(hand, obj).vector())]
    reach = reach_points(hand, obj, box, settings)[:count] if count else []
    design += [box.unit(z.vector()) for z in reach]
    sobol = sobol[:count - len(reach)]
    for row in sobol:
        unit = np.zeros(len(VARIABLES))
        unit[free] = row
        design.append(unit)
    evaluate(design, "design")
    best = max(range(len(evaluations)), key=lambda i: evaluations[i]["score"])
    # Stage 2: the compass search from the best design point.
    step = FIRST_STEP
    poll = 0
    while step >= LAST_STEP and len(evaluations) < settings.budget and evaluations[best]["score"] > INVALID_SCORE:
        centre = np.asarray(evaluations[best]["unit"])
        candidates = []
        for i in free:
            for sign in (1.0, -1.0):
                unit = centre.copy()
                unit[i] = np.clip(unit[i] + sign * step, 0.0, 1.0)
                if not np.allclose(unit, centre):
                    candidates.append(unit)
        poll += 1
        indices = evaluate(candidates, f"poll {poll} (step {step:g})")
        improved = [i for i in indices if evaluations[i]["score"] > evaluations[best]["score"]]
        if improved:
            best = max(improved, key=lambda i: evaluations[i]["score"])
        else:
            step *= 0.5
    if evaluations[best]["score"] <= INVALID_SCORE:
        return EnvelopePlan(obj, settings, box, rule.as_dict(), tuple(evaluations), None, None, tuple(stages),
                            time.perf_counter() - started)
    # Stage 3: the best distinct valid placements re-solved with the converged closing (the surrogate's are
    # ranked on a closing that is not converged); the plan is the best of them there.
    ranked = sorted((i for i, e in enumerate(evaluations) if e["score"] > INVALID_SCORE),
                    key=lambda i: evaluations[i]["score"], reverse=True)
    candidates = ranked[:settings.verify] if settings.search_closing == SURROGATE else [best]
    checked = run_all(executor, _grasp_task, hand,
                      [_payload(hand, obj, PoseVariables(**evaluations[i]["variables"]), settings, f"verify {i}",
                                full=True, closing=CONVERGED) for i in candidates],
                      description=f"envelope plan {obj.label}: verify", unit="grasp", progress=progress)
    stages.append({"stage": "verify", "evaluations": len(checked)})
    verified = [result | {"evaluation": i, "search_score": evaluations[i]["score"]}
                for i, result in zip(candidates, checked)]
    # A held grasp whose closing converged ranks first; then by score (a closing that did not converge within the
    # solver's steps is reported with converged false).
    chosen = max(range(len(verified)), key=lambda k: (bool(verified[k].get("held") and verified[k].get("converged")),
                                                      verified[k]["score"]))
    planned = verified[chosen]
    if planned["score"] <= INVALID_SCORE:
        planned = None
    verified = [{k: v for k, v in result.items() if k != "grasp"} for result in verified]
    best = candidates[chosen] if planned is not None else None
    return EnvelopePlan(obj, settings, box, rule.as_dict(), tuple(evaluations), best, planned, tuple(stages),
                        time.perf_counter() - started, tuple(verified))


def reach_counts(hand: Hand, obj: EnvelopeObject, box: SearchBox, settings: EnvelopeSettings, *,
                 grid: tuple[int, int] = REACH_GRID, samples: int = REACH_SAMPLES) -> list[tuple[PoseVariables, int]]:
    """Per point of a ``grid`` over the box's (x, y) (the default gap, no yaw, the thumb's largest ratio): the
    digits whose free closing q(T) = q0 + T r / k reaches the object (`free_closing_contacts`, no solve); a
    placement that overlaps the palm or the open hand is left out."""
    default = box.default(hand, obj)
    solver, counts = None, []
    tendon = tensions(hand, settings.tendon_N, float(box.high[VARIABLES.index("thumb_ratio")]))
    for x in np.linspace(box.low[0], box.high[0], grid[0]):
        for y in np.linspace(box.low[1], box.high[1], grid[1]):
            z = dataclasses.replace(default, x_m=float(x), y_m=float(y), thumb_ratio=tendon_ratio(box))
            try:
                if solver is None:
                    solver = HandGraspSolver(obj.at(placement(obj, z)), settings.parameters(), model=hand.model,
                                             free=True)
                else:
                    solver.move_object(obj.at(placement(obj, z)))
                reached = free_closing_contacts(solver, tendon, samples=samples)
            except InputError:   # overlaps; or a link's axis passes into the object between two samples
                continue
            counts.append((z, sum(1 for first in reached.values() if first is not None)))
    return counts


def tendon_ratio(box: SearchBox) -> float:
    """The thumb's largest tension ratio in the box (its free closing reaches furthest)."""
    return float(box.high[VARIABLES.index("thumb_ratio")])


def reach_points(hand: Hand, obj: EnvelopeObject, box: SearchBox, settings: EnvelopeSettings) -> list[PoseVariables]:
    """The design's reach points (``settings.reach_points`` of them): `reach_point`, then, of the placements where the
    most digits reach the object, the one with the least y (the thumb's side) and the one with the largest, each
    at the x nearest their centroid's (the reach region runs past where the thumb keeps a released object)."""
    counts = reach_counts(hand, obj, box, settings)
    if not counts:
        return []
    most = max(count for _, count in counts)
    region = [z for z, count in counts if count == most]
    centre_x = float(np.mean([z.x_m for z in region]))
    points = [_nearest_centroid(region)]
    for side in (min, max):
        edge = side(z.y_m for z in region)
        row = [z for z in region if z.y_m == edge]
        points.append(min(row, key=lambda z: abs(z.x_m - centre_x)))
    chosen: list[PoseVariables] = []
    for z in points:
        if z not in chosen:
            chosen.append(z)
    return chosen[:settings.reach_points]


def _nearest_centroid(region: Sequence[PoseVariables]) -> PoseVariables:
    best = np.array([[z.x_m, z.y_m] for z in region])
    return region[int(np.argmin(np.linalg.norm(best - best.mean(axis=0), axis=1)))]


def reach_point(hand: Hand, obj: EnvelopeObject, box: SearchBox, settings: EnvelopeSettings) -> PoseVariables | None:
    """The design's second point: of the (x, y) grid of `reach_counts`, the placements where the most digits reach
    the object, the one nearest their centroid (for a sphere in the hand's glass pose the thumb and the little
    finger both reach it only in a band of y a few mm wide, which a Sobol design of 16 points over the box's
    30 mm of y misses). None when no placement is valid."""
    counts = reach_counts(hand, obj, box, settings)
    if not counts:
        return None
    most = max(count for _, count in counts)
    best = np.array([[z.x_m, z.y_m] for z, count in counts if count == most])
    centre = best.mean(axis=0)
    x, y = best[int(np.argmin(np.linalg.norm(best - centre, axis=1)))]
    return next(z for z, count in counts if count == most and z.x_m == x and z.y_m == y)


# -- the arm's placement error --------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PoseError:
    """An arm's placement error: position up to ``position_m`` (m), rotation up to ``rotation_rad`` (rad)."""

    position_m: float = 0.005
    rotation_rad: float = math.radians(5.0)

    def __post_init__(self) -> None:
        for name in ("position_m", "rotation_rad"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InputError(f"the pose error's {name} must be a finite number >= 0, got {value!r}")
        if self.position_m > 0.05 or self.rotation_rad > math.radians(45):
            raise InputError(f"a pose error of {self.position_m} m, {math.degrees(self.rotation_rad):.3g} deg is not "
                             "an arm's placement error (at most 0.05 m, 45 deg): write 5mm,5deg")

    @classmethod
    def parse(cls, text: str) -> PoseError:
        """``5mm,5deg`` (units mm, cm or m and deg or rad; bare numbers are m and rad)."""
        scales = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "": 1.0, "deg": math.pi / 180.0, "rad": 1.0}
        match = re.fullmatch(r"\s*([0-9.eE+-]+)\s*(mm|cm|m|)\s*,\s*([0-9.eE+-]+)\s*(deg|rad|)\s*", str(text))
        try:
            if match is None:
                raise ValueError
            position, angle = float(match[1]) * scales[match[2]], float(match[3]) * scales[match[4]]
        except ValueError:
            raise InputError(f"--pose-error must be POSITION,ANGLE such as 5mm,5deg, got {text!r}") from None
        return cls(position, angle)  # its own range check names the limit

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(delta p (3,), rotation vector (3,)): each uniform in its ball."""
        def ball(radius: float) -> np.ndarray:
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            return radius * rng.uniform() ** (1.0 / 3.0) * direction
        return ball(self.position_m), ball(self.rotation_rad)

    def as_dict(self) -> dict:
        return {"position_m": self.position_m, "rotation_rad": self.rotation_rad,
                "rotation_deg": math.degrees(self.rotation_rad)}


def perturbed_pose(obj: EnvelopeObject, X_PO: RigidTransform, delta_p: np.ndarray,
                   rotation_vector: np.ndarray) -> tuple[RigidTransform, float]:
    """The pose X_PO moved by delta_p and turned by the rotation vector (about the object's centre, in P),
    lifted along z when it would cross the palmar plane; and that lift (m)."""
    angle = float(np.linalg.norm(rotation_vector))
    R_delta = RotationMatrix() if angle == 0 else RotationMatrix(AngleAxis(angle, rotation_vector / angle))
    R = R_delta @ X_PO.rotation()
    p = X_PO.translation() + delta_p
    lowest = depth_below_m(obj.shape, R.matrix()) + LIFT_CLEARANCE_m
    lift = max(0.0, lowest - p[2])
    return RigidTransform(R, p + [0.0, 0.0, lift]), lift


def perturb_plan(hand: Hand, plan: EnvelopePlan, *, error: PoseError | None = None, samples: int = 20,
                 random_count: int = 12, seed: int = 0, executor: Executor | None = None,
                 progress: bool = True, closing: str = CONVERGED) -> dict:
    """The planned grasp placed with ``error`` (``samples`` draws) and ``random_count`` placements uniform in the
    plan's box, all at the planned tensions (module docstring), on ``closing`` (default the converged one); the
    draws come from ``seed`` alone."""
    if closing not in CLOSINGS:
        raise InputError(f"the closing must be one of {list(CLOSINGS)}, got {closing!r}")
    if plan.best is None:
        raise InputError(f"no valid placement of the {plan.obj.label} was found: nothing to perturb")
    for name, value in (("samples", samples), ("random placements", random_count)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InputError(f"the number of {name} must be an integer >= 0, got {value!r}")
    error = error or PoseError()
    obj, settings, z = plan.obj, plan.settings, plan.variables
    X_planned = placement(obj, z)
    rng = np.random.default_rng(seed)
    payloads, draws = [], []
    for index in range(samples):
        delta_p, rotation_vector = error.sample(rng)
        X, lift = perturbed_pose(obj, X_planned, delta_p, rotation_vector)
        payloads.append(_payload(hand, obj, z, settings, f"perturbed {index}", X_PO=X, closing=closing))
        draws.append({"group": "perturbed", "delta_p_m": delta_p.tolist(),
                      "rotation_vector_rad": rotation_vector.tolist(), "lift_m": lift})
    for index in range(random_count):
        unit = rng.uniform(size=len(VARIABLES)) * plan.box.free
        random_z = dataclasses.replace(plan.box.variables(unit), thumb_ratio=z.thumb_ratio)
        payloads.append(_payload(hand, obj, random_z, settings, f"random {index}", closing=closing))
        draws.append({"group": "random", "variables": random_z.as_dict()})
    started = time.perf_counter()
    results = run_all(executor or LocalPool(1), _grasp_task, hand, payloads,
                      description=f"placement error {obj.label}", unit="grasp", progress=progress)
    outcomes = [draw | result for draw, result in zip(draws, results)]
    planned = {"group": "planned"} | {k: v for k, v in plan.planned.items() if k != "grasp"}
    return {"object": obj.as_dict(), "error": error.as_dict(), "samples": samples, "random_count": random_count,
            "seed": seed, "closing": closing, "tendon_N": plan.planned["tendon_N"], "held_rule": plan.held_rule,
            "planned": planned, "outcomes": outcomes, "wall_time_s": time.perf_counter() - started,
            "cpu_time_s": float(sum(o.get("cpu_time_s", 0.0) for o in outcomes)),
            "summary": {"planned": summarize([planned], hand),
                        "perturbed": summarize([o for o in outcomes if o["group"] == "perturbed"], hand),
                        "random": summarize([o for o in outcomes if o["group"] == "random"], hand)}}


def contact_set(outcome: dict) -> str:
    """A grasp's contact sets, one per digit: ``index 2+7 | middle 7 | ...`` (``-`` no contact)."""
    return " | ".join(f"{name} {'+'.join(str(link) for link in d['pressed_links']) or '-'}"
                      for name, d in outcome["digits"].items())


def summarize(outcomes: Sequence[dict], hand: Hand) -> dict:
    """Held fraction (of the valid placements), invalid and failed counts, contact sets, epsilon and displacement."""
    valid = [o for o in outcomes if not o.get("error")]

    def stats(values) -> dict | None:
        values = np.asarray(list(values), dtype=float)
        if values.size == 0:
            return None
        return {"median": float(np.median(values)), "p10": float(np.quantile(values, 0.1)),
                "p90": float(np.quantile(values, 0.9)), "mean": float(np.mean(values))}

    fingers = [d.name for d in hand.digits if not d.is_thumb]
    return {
        "count": len(outcomes), "valid": len(valid),
        "invalid": sum(1 for o in outcomes if (o.get("error") or "").startswith("invalid")),
        "failed": sum(1 for o in outcomes if (o.get("error") or "").startswith("failed")),
        "held": sum(1 for o in valid if o["held"]),
        "held_fraction": (sum(1 for o in valid if o["held"]) / len(valid)) if valid else None,
        "links_per_digit": stats(o["links_per_digit"] for o in valid),
        "finger_phalanges": stats(np.mean([len(o["digits"][name]["phalanges"]) for name in fingers]) for o in valid),
        "enveloping_fingers": stats(o["enveloping"] for o in valid),
        "enveloping_histogram": {str(k): v for k, v in sorted(Counter(o["enveloping"] for o in valid).items())},
        "epsilon": stats(o["epsilon"] for o in valid),
        "displacement_m": stats(o["displacement_m"] for o in valid),
        "rotation_rad": stats(o["rotation_rad"] for o in valid),
        "contact_sets": dict(Counter(contact_set(o) for o in valid).most_common()),
    }


CSV_COLUMNS = ("group", "key", "error", "held", "displacement_m", "rotation_rad", "epsilon", "force_closure",
               "enveloping", "phalanges", "links_per_digit", "contact_set", "dx_m", "dy_m", "dz_m",
               "rotation_error_rad", "lift_m", "score")


def outcome_rows(perturbation: dict) -> list[dict]:
    """The CSV rows (`CSV_COLUMNS`) of the planned, perturbed and random grasps."""
    rows = []
    for outcome in [perturbation["planned"], *perturbation["outcomes"]]:
        error = outcome.get("error")
        delta = outcome.get("delta_p_m") or [0.0, 0.0, 0.0]
        turn = float(np.linalg.norm(outcome.get("rotation_vector_rad") or [0.0, 0.0, 0.0]))
        values = {"group": outcome["group"], "key": outcome.get("key"), "error": error or "",
                  "dx_m": delta[0], "dy_m": delta[1], "dz_m": delta[2], "rotation_error_rad": turn,
                  "lift_m": outcome.get("lift_m", 0.0), "score": outcome.get("score")}
        if not error:
            values |= {key: outcome[key] for key in ("held", "displacement_m", "rotation_rad", "epsilon",
                                                     "force_closure", "enveloping", "phalanges", "links_per_digit")}
            values["contact_set"] = contact_set(outcome)
        rows.append({column: values.get(column, "") for column in CSV_COLUMNS})
    return rows


def evaluation_rows(plan: dict) -> list[dict]:
    """The CSV rows of a plan's evaluations (`EnvelopePlan.as_dict`): stage, variables, outcome, score."""
    rows = []
    for index, evaluation in enumerate(plan["evaluations"]):
        error = evaluation.get("error")
        row = {"index": index, "stage": evaluation["stage"], **evaluation["variables"], "error": error or "",
               "score": evaluation["score"]}
        for key in ("held", "displacement_m", "rotation_rad", "epsilon", "enveloping", "phalanges", "article"):
            row[key] = "" if error else evaluation[key]
        row["contact_set"] = "" if error else contact_set(evaluation)
        rows.append(row)
    return rows


# -- why one link: the free closing ---------------------------------------------------------------


def free_closing_contacts(solver: HandGraspSolver, tendon_N: float | dict[str, float],
                          samples: int = 200) -> dict[str, dict | None]:
    """Per active digit, the first link that meets the object on its free closing q(T) = q0 + T r / k (clipped
    to the limits) up to its tension ``tendon_N`` (one value, or by digit), the tension then and the joint
    angles; None where none touches.

    Reads the solver's mechanism and its object's closed-form distances (the same as
    `HandGraspSolver.reaches`)."""
    targets = {name: check_tendon_N(tendon_N[name] if isinstance(tendon_N, dict) else tendon_N)
               for name in solver.digits}
    mech = solver.mechanism
    core = solver.contact_solver
    obj = core.objects[0]
    radii = np.array([capsule.radius_m for capsule in mech.capsules])
    owners = np.array([capsule.chain for capsule in mech.capsules])
    joint_tension = np.array([targets[label[0]] for label in mech.labels])
    answer: dict[str, dict] = {}
    for fraction in np.linspace(1.0 / samples, 1.0, samples):
        q = np.clip(mech.reference_rad + fraction * joint_tension * mech.moment_arms_m / mech.stiffness_Nm_per_rad,
                    mech.lower_rad, mech.upper_rad)
        A, B = core.capsule_segments(q)
        for name in solver.digits:
            if name in answer:
                continue
            mine = np.flatnonzero(owners == name)   # a digit already inside the object is left out
            gaps = obj.capsule_distances(A[mine], B[mine], radii[mine], obj.position_m, obj.rotation).distance_m
            if np.any(gaps <= 0):
                first = mine[int(np.argmin(gaps))]
                joints = np.array([label[0] == name for label in mech.labels])
                answer[name] = {"link": int(mech.capsules[first].link), "tendon_N": float(fraction * targets[name]),
                                "q_rad": q[joints].tolist()}
    return {name: answer.get(name) for name in solver.digits if name != PALM}
