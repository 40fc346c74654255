"""The hand grasping an object: per-digit answers, grasp quality, envelope plans, the arm's placement error.

Built on the hand's quasi-static frictional grasp (`drake_hand.physics.quasistatic.hand`,
the reference here: it comes to rest exactly, on a linearised cone) and, as a check, its
SAP simulation (`drake_hand.physics.simulation.hand`); the quality measures are
`drake_hand.physics.statics.grasp_quality`'s.

* `grasp_answer`: what ``drake-hand hand grasp`` prints: per digit its contacts (link,
  normal force, mode) and whether its contact state is stable; the object's displacement
  and whether it is held; force closure, the Ferrari-Canny epsilon and the grasp stiffness.
  A digit's contact state is *stable* when it touches and every one of its contacts
  carries at least `STABLE_FORCE_N` and sticks (none at the cone's edge, sliding); it is
  *multi-contact* when two or more of its links touch.
* `envelope_study`: the envelope (power) grasp plans of `drake_hand.optimization.envelope`
  (the object's pose relative to the palm and the thumb's tension, so that released it is
  held with the most fingers pressing on two or more phalanges), and for one object its
  planned pose under an arm's placement error against random placements (the article's
  Fig. 8 at hand level).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_hand.optimization.envelope import (
    EnvelopeSettings,
    PoseError,
    free_closing_contacts,
    perturb_plan,
    plan_envelope,
)
from drake_hand.physics.geometry.contact import STABLE_FORCE_N, HandContact, digit_answers  # noqa: F401 (the studies' API)
from drake_hand.physics.geometry.objects import GraspCylinder, held_limit_m
from drake_hand.physics.model.hand import Hand
from drake_hand.physics.quasistatic.hand import (
    DEFAULT_GRASP_TENDON_N,
    HandGraspResult,
    HandGraspSolver,
    HandQuasistaticParameters,
)
from drake_hand.physics.quasistatic.solver import grasp_size_m
from drake_hand.physics.statics.grasp_quality import (
    contact_stiffness_matrix,
    grasp_matrix,
    grasp_quality,
    grasp_stiffness,
    stiffness_summary,
)
from drake_hand.studies.executor import Executor

# The hand-object contact stiffness of the grasp stiffness (N/m): the hand SDF's point
# stiffness, 2e6 N/m on each side, in series.
CONTACT_STIFFNESS_N_per_m = 1.0e6
# The friction coefficient of the hand studies: the hand model's rubber pads.
HAND_MU = 0.5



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
    # Torques over the object's size (a cylinder's radius; `solver.grasp_size_m` for other shapes).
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


# -- envelope plans ------------------------------------------------------------------------------


def envelope_study(hand: Hand, objects: Sequence[str], settings: EnvelopeSettings, *, perturb_object: str | None,
                   error: PoseError, samples: int, random_count: int, seed: int, executor: Executor | None = None,
                   progress: bool = True, log=None) -> dict:
    """The envelope plan of every object (`drake_hand.optimization.envelope.plan_envelope`) and, for
    ``perturb_object``, its planned pose under the arm's placement ``error`` against random placements
    (`perturb_plan`), as plain data."""
    say = log or (lambda text: None)
    plans, perturbation = {}, None
    first_contacts = {}
    for text in objects:
        plan = plan_envelope(hand, text, settings, executor=executor, progress=progress)
        plans[text] = plan.as_dict()
        planned = plan.planned
        # Which link meets the object first on the free closing, at the default placement and at the plan's.
        first_contacts[text] = {}
        for name, evaluation in (("default", plan.evaluations[0]), ("planned", planned)):
            if evaluation is None or evaluation.get("error"):
                continue
            X_PO = RigidTransform(RotationMatrix(np.asarray(evaluation["pose"]["rotation_matrix"])),
                                  evaluation["pose"]["position_m"])
            first_contacts[text][name] = free_closing_contacts(
                HandGraspSolver(plan.obj.at(X_PO), model=hand.model), evaluation["tendon_N"])
        say(f"envelope plan {text}: {len(plan.evaluations)} grasps in {plan.wall_time_s:.1f} s; "
            + ("no valid placement" if planned is None else
               f"{'held' if planned['held'] else 'dropped'}, {planned['enveloping']} fingers enveloping, "
               f"epsilon {planned['epsilon']:.3g}"))
        if text == perturb_object and plan.best is not None:
            perturbation = perturb_plan(hand, plan, error=error, samples=samples, random_count=random_count,
                                        seed=seed, executor=executor, progress=progress)
            summary = perturbation["summary"]
            say(f"placement error {text}: {summary['perturbed']['held']} of {summary['perturbed']['valid']} held, "
                f"random {summary['random']['held']} of {summary['random']['valid']}, "
                f"{perturbation['wall_time_s']:.1f} s")
    return {"plans": plans, "perturbation": perturbation, "first_contacts": first_contacts}


# -- the study's hand part ------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class HandStudySettings:
    """What the study's hand part runs.

    Args:
        diameter_m: the cylinder of the default grasp (60 mm: the single finger's maps).
        tendon_N: every digit's tension of the default grasp, the fingers' of the plans.
        mu: hand-object friction.
        mass_kg: the free cylinder's mass.
        held_displacement_m: the held rule's bound on a released object's displacement (None: the rule's
            10 mm, `held_limit_m`).
        envelope_objects: the objects planned (``--object`` texts or shipped names).
        plan_design, plan_budget: the plan's Sobol design and its evaluations in all, per object (on the
            surrogate closing).
        plan_verify: the search's best placements re-solved on the converged closing, per object.
        perturb_object: the object whose plan is placed with ``pose_error`` (one of ``envelope_objects``).
        pose_error: the arm's placement error (position m, rotation rad).
        perturb_samples: perturbed placements.
        random_count: random placements against the planned one.
        seed: the seed of the plans' designs and of the perturbed and random placements.
        push_directions: palm-frame axes of the simulated push test (empty: none).
    """

    diameter_m: float = 0.06
    tendon_N: float = DEFAULT_GRASP_TENDON_N
    mu: float = HAND_MU
    mass_kg: float = 0.2
    held_displacement_m: float | None = None
    envelope_objects: tuple[str, ...] = ("cylinder,0.06", "sphere,0.07", "box,0.05,0.05,0.15", "bottle")
    plan_design: int = 8
    plan_budget: int = 16
    plan_verify: int = 2
    perturb_object: str = "cylinder,0.06"
    pose_error: tuple[float, float] = (0.005, 0.08726646259971647)
    perturb_samples: int = 16
    random_count: int = 8
    seed: int = 0
    push_directions: tuple[str, ...] = ("+x", "-x", "+y", "-y", "+z", "-z")

    @classmethod
    def quick(cls) -> HandStudySettings:
        return cls(envelope_objects=("cylinder,0.06",), plan_design=4, plan_budget=6, plan_verify=1,
                   perturb_samples=2, random_count=2, push_directions=("+y",))


def _same_links(quasistatic: list[dict], simulated: list[dict]) -> dict:
    links = {f["name"]: f["links"] for f in simulated}
    same = [f["name"] for f in quasistatic if f["links"] == links.get(f["name"])]
    return {"same": same, "count": len(same), "of": len(quasistatic)}


def _total_normal_N(fingers: list[dict]) -> float:
    return float(sum(c["normal_force_N"] for f in fingers for c in f["contacts"]))


def hand_study(hand: Hand, settings: HandStudySettings | None = None, *, executor: Executor | None = None,
               progress: bool = True, log=None) -> tuple[dict, tuple]:
    """The hand part of the study: the default grasp (fixed and free) quasi-static and simulated, the push
    test, the envelope plans and the placement error against random placements (`envelope_study`), as
    plain data; and the simulated free grasp's samples (`HandSample`s, for its recording)."""
    from drake_hand.physics.quasistatic.hand import default_cylinder
    from drake_hand.physics.simulation.hand import resisted_force, simulate_hand_grasp

    settings = settings or HandStudySettings()
    cylinder = default_cylinder(hand, settings.diameter_m, mass_kg=settings.mass_kg)
    settings = dataclasses.replace(settings, held_displacement_m=held_limit_m(settings.held_displacement_m))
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
    envelope = envelope_study(
        hand, settings.envelope_objects,
        EnvelopeSettings(tendon_N=settings.tendon_N, mu=settings.mu, design=settings.plan_design,
                         budget=settings.plan_budget, seed=settings.seed, verify=settings.plan_verify),
        perturb_object=settings.perturb_object, error=PoseError(*settings.pose_error),
        samples=settings.perturb_samples, random_count=settings.random_count, seed=settings.seed,
        executor=executor, progress=progress, log=say)
    data["envelope"] = envelope
    return data, trajectory
