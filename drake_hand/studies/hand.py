"""The hand grasping a cylinder: per-digit answers, grasp quality, planning, random vs planned.

Built on the hand's quasi-static frictional grasp (`drake_hand.physics.hand_quasistatic`,
the reference here: it comes to rest exactly, on a linearised cone) and, as a check, its
SAP simulation (`drake_hand.physics.hand_simulation`); the quality measures are
`drake_hand.physics.grasp_quality`'s.

* `grasp_answer`: what ``drake-hand hand grasp`` prints: per digit its contacts (link,
  normal force, mode) and whether its contact state is stable; the object's displacement
  and whether it is held; force closure, the Ferrari-Canny epsilon and the grasp stiffness.
  A digit's contact state is *stable* when it touches and every one of its contacts
  carries at least `STABLE_FORCE_N` and sticks (none at the cone's edge, sliding); it is
  *multi-contact* when two or more of its links touch.
* `plan_placement`: the article's Sec. 5.3 question for the hand: where to put the object
  (the cylinder's centre over the palm's centre line, axis across the palm; its x and its
  height above the palm on a grid) so that, placed there by an arm and released, it is
  held, the most digits reach a stable multi-contact set, and among those the largest
  epsilon.
* `random_vs_planned`: free objects released at random placements of the same box and at
  the planned one: contacts per digit, held or dropped, epsilon.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from drake_hand.errors import DrakeHandError, InputError
from drake_hand.physics.contact import STABLE_FORCE_N, HandContact, digit_answers  # noqa: F401 (the studies' API)
from drake_hand.physics.contact_solver import grasp_size_m
from drake_hand.physics.grasp_quality import (
    contact_stiffness_matrix,
    grasp_matrix,
    grasp_quality,
    grasp_stiffness,
    stiffness_summary,
)
from drake_hand.physics.hand_model import Hand
from drake_hand.physics.hand_quasistatic import (
    DEFAULT_GRASP_TENDON_N,
    HandGraspResult,
    HandGraspSolver,
    HandQuasistaticParameters,
)
from drake_hand.physics.model import check_tendon_N
from drake_hand.physics.objects import GraspCylinder, held_limit_m
from drake_hand.studies.executor import Executor, LocalPool, run_all, worker_cache

# The hand-object contact stiffness of the grasp stiffness (N/m): the hand SDF's point
# stiffness, 2e6 N/m on each side, in series.
CONTACT_STIFFNESS_N_per_m = 1.0e6
# The friction coefficient of the hand studies: the hand model's rubber pads.
HAND_MU = 0.5

# The placement box, as offsets of the cylinder's distal side beyond the palm's distal edge
# (m) and as gaps between the cylinder and the palmar face (m).
PLAN_OFFSETS_m = (-0.015, 0.025)
PLAN_GAPS_m = (0.001, 0.02)


# -- one grasp ------------------------------------------------------------------------------------


def quality_of(contacts: Sequence[HandContact], center_m, radius_m: float, mu: float, *,
               hand_jacobian: np.ndarray | None = None, joint_stiffness: np.ndarray | None = None,
               edges: int = 8, contact_stiffness_N_per_m: float = CONTACT_STIFFNESS_N_per_m) -> dict:
    """Force closure, epsilon (torques over rho = the object's radius) and, given J and Kq, the grasp stiffness."""
    loaded = [c for c in contacts if c.normal_force_N > 0]
    if not loaded:
        return {"force_closure": False, "epsilon": 0.0, "torque_scale_m": radius_m, "wrench_rank": 0,
                "contacts": 0, "grasp_stiffness": None, "stiffness": None}
    points = np.array([c.point_m for c in loaded])
    normals = np.array([c.normal for c in loaded])
    quality = grasp_quality(points, normals, center_m, mu, torque_scale_m=radius_m, edges=edges)
    answer = {"force_closure": quality.force_closure, "epsilon": quality.epsilon, "torque_scale_m": radius_m,
              "wrench_rank": quality.wrench_rank, "contacts": len(loaded), "grasp_stiffness": None,
              "stiffness": None}
    if hand_jacobian is not None and joint_stiffness is not None:
        G = grasp_matrix(points, normals, center_m)
        Kc = contact_stiffness_matrix(normals, contact_stiffness_N_per_m)
        K = grasp_stiffness(G, hand_jacobian, joint_stiffness, Kc)
        answer["grasp_stiffness"] = K.tolist()
        answer["stiffness"] = stiffness_summary(K, torque_scale_m=radius_m).as_dict()
    return answer


def grasp_quality_of(result: HandGraspResult, *, contact_stiffness_N_per_m: float = CONTACT_STIFFNESS_N_per_m) -> dict:
    """`quality_of` the loaded contacts of a quasi-static grasp, with its hand Jacobian and joint stiffness."""
    loaded = [index for index, c in enumerate(result.contacts) if c.normal_force_N > 0]
    rows = np.concatenate([np.arange(3 * i, 3 * i + 3) for i in loaded]) if loaded else np.zeros(0, dtype=int)
    # Torques over the object's size (a cylinder's radius; `contact_solver.grasp_size_m` for other shapes).
    cylinder = result.cylinder
    size_m = cylinder.radius_m if isinstance(cylinder, GraspCylinder) else grasp_size_m(cylinder.shape)
    return quality_of(result.contacts, result.object_center_m, size_m, result.parameters.mu,
                      hand_jacobian=result.hand_jacobian[rows], joint_stiffness=result.joint_stiffness,
                      edges=result.parameters.cone_edges, contact_stiffness_N_per_m=contact_stiffness_N_per_m)


def grasp_answer(result: HandGraspResult, quality: dict | None = None) -> dict:
    """The JSON answer of one grasp: `HandGraspResult.as_dict` and the grasp's quality (force closure,
    the Ferrari-Canny epsilon over the object's size, the grasp stiffness)."""
    quality = quality if quality is not None else grasp_quality_of(result)
    return {**result.as_dict(), **{key: quality[key] for key in
                                   ("force_closure", "epsilon", "torque_scale_m", "grasp_stiffness", "stiffness")}}


# -- placements -----------------------------------------------------------------------------------


def placed_cylinder(hand: Hand, diameter_m: float, offset_m: float, gap_m: float, *, y_m: float = 0.0,
                    length_m: float = 0.15, mass_kg: float = 0.2) -> GraspCylinder:
    """A cylinder across the palm (axis along y): its distal side ``offset_m`` beyond the palm's
    distal edge, ``gap_m`` above the palmar face, its centre at ``y_m``."""
    (_, x1), _, _ = hand.palm_box_m
    radius = 0.5 * diameter_m
    return GraspCylinder(diameter_m, (x1 - radius + offset_m, y_m, radius + gap_m), length_m=length_m,
                         mass_kg=mass_kg)


def _summary(answer: dict) -> dict:
    fingers = answer["fingers"]
    return {"links": {f["name"]: f["links"] for f in fingers},
            "forces_N": {f["name"]: [c["normal_force_N"] for c in f["contacts"]] for f in fingers},
            "stable_multi": sum(1 for f in fingers if f["stable"] and f["multi_contact"]),
            "touching": sum(1 for f in fingers if f["links"]),
            "palm": bool(answer["palm_contacts"]), "epsilon": answer["epsilon"],
            "force_closure": answer["force_closure"], "held": answer["held"],
            "displacement_m": answer["object_displacement_m"]}


def _grasp_task(hand: Hand, payload: dict) -> dict:
    """One grasp of a placement: plain data in (placement, tension, friction, free), plain data out."""
    cylinder = placed_cylinder(hand, payload["diameter_m"], payload["offset_m"], payload["gap_m"],
                               y_m=payload.get("y_m", 0.0), mass_kg=payload.get("mass_kg", 0.2))
    cell = {key: payload[key] for key in ("offset_m", "gap_m")} | {"y_m": payload.get("y_m", 0.0),
                                                                     "center_m": list(cylinder.center_m)}
    parameters = HandQuasistaticParameters(mu=payload["mu"], held_displacement_m=payload["held_displacement_m"])
    try:
        # One solver per process and setting; each placement moves its cylinder (no new plant).
        solver = worker_cache(("hand grasp", hand.model, parameters, payload["free"]),
                              lambda: HandGraspSolver(cylinder, parameters, model=hand.model, free=payload["free"]))
        solver.move_cylinder(cylinder)
        result = solver.grasp(payload["tendon_N"])
        return cell | {"error": None} | _summary(grasp_answer(result))
    except InputError as error:  # overlaps the palm or the open hand: not a placement
        return cell | {"error": f"invalid: {error}"}
    except DrakeHandError as error:  # a grasp that never settles
        return cell | {"error": f"failed: {error}"}


@dataclasses.dataclass(frozen=True)
class HandPlan:
    """The placement grid and its best cell.

    Args:
        diameter_m, tendon_N, mu, mass_kg, held_displacement_m: what was solved.
        offsets_m, gaps_m: the grid's axes.
        cells: per (offset, gap) the grasp's summary (``error`` set when it is no placement).
        best: index of the planned cell in ``cells`` (None: no valid cell).
    """

    diameter_m: float
    tendon_N: float
    mu: float
    mass_kg: float
    held_displacement_m: float
    offsets_m: tuple[float, ...]
    gaps_m: tuple[float, ...]
    cells: tuple[dict, ...]
    best: int | None

    def cylinder(self, hand: Hand) -> GraspCylinder:
        if self.best is None:
            raise InputError(f"no placement of the D = {self.diameter_m} m cylinder is valid on the grid: "
                             "widen the grid or change the diameter")
        cell = self.cells[self.best]
        return placed_cylinder(hand, self.diameter_m, cell["offset_m"], cell["gap_m"], mass_kg=self.mass_kg)

    def as_dict(self) -> dict:
        return {"diameter_m": self.diameter_m, "tendon_N": self.tendon_N, "mu": self.mu, "mass_kg": self.mass_kg,
                "held_displacement_m": self.held_displacement_m,
                "offsets_m": list(self.offsets_m), "gaps_m": list(self.gaps_m), "cells": list(self.cells),
                "best": self.best}


def _score(cell: dict) -> tuple:
    return (bool(cell["held"]), cell["stable_multi"], cell["touching"], cell["epsilon"])


def plan_placement(hand: Hand, diameter_m: float, *, tendon_N: float = DEFAULT_GRASP_TENDON_N, mu: float = HAND_MU,
                   mass_kg: float = 0.2, offsets: int = 5, gaps: int = 4,
                   held_displacement_m: float | None = None, executor: Executor | None = None,
                   progress: bool = True) -> HandPlan:
    """The grid search of the placement (module docstring): at each placement the free object is placed,
    the hand closes, the object is released; the plan holds it, with the most stable multi-contact
    digits, then the most touching digits, then the largest epsilon."""
    if offsets < 1 or gaps < 1:
        raise InputError(f"the placement grid needs at least 1 x 1 cells, got {offsets} x {gaps}")
    # Bad settings fail here, once, not as "invalid" cells of the sweep.
    check_tendon_N(tendon_N)
    HandQuasistaticParameters(mu=mu)
    placed_cylinder(hand, diameter_m, 0.0, 0.0, mass_kg=mass_kg)
    held_displacement_m = held_limit_m(placed_cylinder(hand, diameter_m, 0.0, 0.0), held_displacement_m)
    offset_values = tuple(float(v) for v in np.linspace(*PLAN_OFFSETS_m, offsets))
    gap_values = tuple(float(v) for v in np.linspace(*PLAN_GAPS_m, gaps))
    payloads = [{"diameter_m": diameter_m, "offset_m": o, "gap_m": g, "tendon_N": tendon_N, "mu": mu, "free": True,
                 "mass_kg": mass_kg, "held_displacement_m": held_displacement_m}
                for o in offset_values for g in gap_values]
    cells = run_all(executor or LocalPool(1), _grasp_task, hand, payloads, description="hand placements",
                    unit="placement", progress=progress)
    valid = [index for index, cell in enumerate(cells) if cell["error"] is None]
    best = max(valid, key=lambda index: _score(cells[index])) if valid else None
    return HandPlan(diameter_m, tendon_N, mu, mass_kg, held_displacement_m, offset_values, gap_values, tuple(cells),
                    best)


def random_vs_planned(hand: Hand, plan: HandPlan, *, count: int = 12, seed: int = 0, y_spread_m: float = 0.01,
                      executor: Executor | None = None, progress: bool = True) -> dict:
    """Free cylinders released at ``count`` random placements of the plan's box (and up to ``y_spread_m``
    off the centre line) and at the planned one, at the plan's tension, friction and mass."""
    if count < 1:
        raise InputError(f"random_vs_planned needs at least one random placement, got {count}")
    rng = np.random.default_rng(seed)
    common = {"diameter_m": plan.diameter_m, "tendon_N": plan.tendon_N, "mu": plan.mu, "free": True,
              "mass_kg": plan.mass_kg, "held_displacement_m": plan.held_displacement_m}
    randoms = [common | {"offset_m": float(rng.uniform(*PLAN_OFFSETS_m)), "gap_m": float(rng.uniform(*PLAN_GAPS_m)),
                         "y_m": float(rng.uniform(-y_spread_m, y_spread_m))} for _ in range(count)]
    planned_cell = plan.cells[plan.best] if plan.best is not None else None
    payloads = randoms + ([common | {"offset_m": planned_cell["offset_m"], "gap_m": planned_cell["gap_m"]}]
                          if planned_cell else [])
    outcomes = run_all(executor or LocalPool(1), _grasp_task, hand, payloads, description="random vs planned",
                       unit="grasp", progress=progress)
    random_outcomes, planned = outcomes[:count], (outcomes[count] if planned_cell else None)
    return {"diameter_m": plan.diameter_m, "tendon_N": plan.tendon_N, "mu": plan.mu, "mass_kg": plan.mass_kg,
            "held_displacement_m": plan.held_displacement_m,
            "seed": seed, "random": random_outcomes, "planned": planned,
            "summary": summarize_outcomes(random_outcomes, planned, [d.name for d in hand.digits])}


def summarize_outcomes(random_outcomes: Sequence[dict], planned: dict | None, digits: Sequence[str]) -> dict:
    """Counts of random vs planned: valid, held, dropped, failed; mean contacts per digit; epsilon."""
    valid = [o for o in random_outcomes if o["error"] is None]

    def per_digit(outcome: dict) -> float:
        return float(np.mean([len(outcome["links"][name]) for name in digits]))

    def mean(values) -> float | None:
        values = list(values)
        return float(np.mean(values)) if values else None

    return {
        "random_count": len(random_outcomes),
        "random_invalid": sum(1 for o in random_outcomes if o["error"] and o["error"].startswith("invalid")),
        "random_failed": sum(1 for o in random_outcomes if o["error"] and o["error"].startswith("failed")),
        "random_valid": len(valid),
        "random_held": sum(1 for o in valid if o["held"]),
        "random_dropped": sum(1 for o in valid if not o["held"]),
        "random_contacts_per_digit": mean(per_digit(o) for o in valid),
        "random_single_contact_digits": mean(sum(1 for name in digits if len(o["links"][name]) == 1) for o in valid),
        "random_epsilon_median": float(np.median([o["epsilon"] for o in valid])) if valid else None,
        "random_closure": sum(1 for o in valid if o["force_closure"]),
        "planned_held": None if planned is None or planned["error"] else planned["held"],
        "planned_contacts_per_digit": None if planned is None or planned["error"] else per_digit(planned),
        "planned_epsilon": None if planned is None or planned["error"] else planned["epsilon"],
        "planned_closure": None if planned is None or planned["error"] else planned["force_closure"],
        "planned_error": None if planned is None else planned["error"],
    }



# -- the study's hand part ------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class HandStudySettings:
    """What the study's hand part runs.

    Args:
        diameter_m: the cylinder of every grasp (60 mm: the single finger's maps).
        tendon_N: every digit's tension.
        mu: hand-object friction.
        mass_kg: the free object's mass.
        held_displacement_m: "held" threshold of a released object (None: its radius, `held_limit_m`).
        plan_grid: placements along x and along the height of the plan.
        random_count: random placements against the planned one.
        seed: their seed.
        push_directions: palm-frame axes of the simulated push test (empty: none).
    """

    diameter_m: float = 0.06
    tendon_N: float = DEFAULT_GRASP_TENDON_N
    mu: float = HAND_MU
    mass_kg: float = 0.2
    held_displacement_m: float | None = None
    plan_grid: tuple[int, int] = (5, 4)
    random_count: int = 12
    seed: int = 0
    push_directions: tuple[str, ...] = ("+x", "-x", "+y", "-y", "+z", "-z")

    @classmethod
    def quick(cls) -> HandStudySettings:
        return cls(plan_grid=(2, 2), random_count=3, push_directions=("+y",))


def _same_links(quasistatic: list[dict], simulated: list[dict]) -> dict:
    links = {f["name"]: f["links"] for f in simulated}
    same = [f["name"] for f in quasistatic if f["links"] == links.get(f["name"])]
    return {"same": same, "count": len(same), "of": len(quasistatic)}


def _total_normal_N(fingers: list[dict]) -> float:
    return float(sum(c["normal_force_N"] for f in fingers for c in f["contacts"]))


def hand_study(hand: Hand, settings: HandStudySettings | None = None, *, executor: Executor | None = None,
               progress: bool = True, log=None) -> tuple[dict, tuple]:
    """The hand part of the study: the default grasp (fixed and free) quasi-static and simulated, the push
    test, the placement plan and random against planned placements, as plain data; and the simulated free
    grasp's samples (`HandSample`s, for its recording)."""
    from drake_hand.physics.hand_quasistatic import default_cylinder
    from drake_hand.physics.hand_simulation import resisted_force, simulate_hand_grasp

    settings = settings or HandStudySettings()
    cylinder = default_cylinder(hand, settings.diameter_m, mass_kg=settings.mass_kg)
    settings = dataclasses.replace(settings, held_displacement_m=held_limit_m(cylinder, settings.held_displacement_m))
    say = log or (lambda text: None)
    parameters = HandQuasistaticParameters(mu=settings.mu, held_displacement_m=settings.held_displacement_m)
    data: dict = {"settings": dataclasses.asdict(settings) | {"stable_force_N": STABLE_FORCE_N}, "model": hand.model,
                  "hand": {"digits": list(hand.digit_names), "joints": hand.num_joints, "mass_kg": hand.mass_kg},
                  "cylinder": cylinder.as_dict(), "gravity_m_per_s2": list(parameters.gravity_m_per_s2)}
    for name, free in (("fixed", False), ("free", True)):
        result = HandGraspSolver(cylinder, parameters, model=hand.model, free=free).grasp(settings.tendon_N)
        answer = grasp_answer(result)
        simulated = simulate_hand_grasp(cylinder, settings.tendon_N, model=hand.model, free=free, mu=settings.mu,
                                        held_displacement_m=settings.held_displacement_m, record=free)
        if free:
            trajectory = simulated.trajectory
        sim = simulated.as_dict()
        answer["touching"] = sum(1 for f in answer["fingers"] if f["links"])
        answer["stable_count"] = sum(1 for f in answer["fingers"] if f["stable"])
        answer["multi_count"] = sum(1 for f in answer["fingers"] if f["multi_contact"])
        answer["palm_touches"] = bool(answer["palm_contacts"])
        answer["total_normal_N"] = _total_normal_N(answer["fingers"])
        sim["total_normal_N"] = _total_normal_N(sim["fingers"])
        data[name] = answer
        data[f"{name}_simulation"] = sim
        data[f"{name}_agreement"] = _same_links(answer["fingers"], sim["fingers"]) | {
            "force_ratio": sim["total_normal_N"] / answer["total_normal_N"] if answer["total_normal_N"] else None}
        say(f"{name} grasp: quasi-static {result.solve_time_s:.2f} s, simulated {simulated.wall_time_s:.2f} s")
    if settings.push_directions:
        pushed = resisted_force(cylinder, settings.tendon_N, directions=settings.push_directions, model=hand.model,
                                mu=settings.mu, held_displacement_m=settings.held_displacement_m)
        data["resisted"] = pushed.as_dict()
        say(f"push test: {len(settings.push_directions)} directions in {pushed.wall_time_s:.1f} s")
    else:
        data["resisted"] = None
    offsets, gaps = settings.plan_grid
    plan = plan_placement(hand, settings.diameter_m, tendon_N=settings.tendon_N, mu=settings.mu,
                          mass_kg=settings.mass_kg, offsets=offsets, gaps=gaps,
                          held_displacement_m=settings.held_displacement_m, executor=executor, progress=progress)
    data["plan"] = plan.as_dict()
    data["plan_valid"] = sum(1 for cell in plan.cells if cell["error"] is None)
    data["plan_invalid"] = sum(1 for cell in plan.cells if (cell["error"] or "").startswith("invalid"))
    data["plan_failed"] = sum(1 for cell in plan.cells if (cell["error"] or "").startswith("failed"))
    data["planned"] = plan.cells[plan.best] if plan.best is not None else None
    data["comparison"] = random_vs_planned(hand, plan, count=settings.random_count, seed=settings.seed,
                                           executor=executor, progress=progress)
    return data, trajectory
