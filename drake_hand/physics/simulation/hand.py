"""The hand grasping an object in the SAP simulation: thin entry points over `drake_hand.physics.simulation.sap`.

The hand SDF (`drake_hand.physics.model.hand`, palm welded with the palm frame P at the
world origin, so palm-frame and world vectors are the same numbers) goes through the
project's one simulation builder and run loop (`build_simulation`, `SimulationRun`,
`SettleRule`; their module docstring derives the tendon (1), the implicit springs (2), the
friction creep (3), the creep rate (4), the settle rule (5) and the residual (6)): five
digits, each its tendon (the thumb's abduction off it, held by its servo: the SDF spring
of that joint), a palm, and the object (`GraspCylinder`, or any object `scene_object`
takes: a pydrake shape, a pose and a mass) fixed (welded to the world) or free (a
floating body). Gravity is off for a fixed object by default (the kinetostatics'
setting); a free one falls along `GLASS_GRAVITY_P_m_per_s2` (its default axis, the thumb
on top).

Free-object protocol. The object must stay where it was placed while the hand closes (a
robot arm holds it there), then be let go. Its floating joint is *locked* during the
closing (`Joint.Lock`: SAP keeps the joint's velocities zero as a constraint) and
unlocked at the release time: once the closing meets the settle rule (5) after the ramp,
or at ``ramp_time_s + max_closing_s``. From then on the object moves under gravity and the
contact forces for ``hold_time_s``; it is *held* by the quasi-static grasp's rule
(`drake_hand.physics.geometry.objects.HeldRule`): at the end its centre is within ``held_displacement_m``
(10 mm) and its frame turned by at most ``held_rotation_rad`` (10 deg) from the placed pose;
*settled* when, in addition, rule (5) holds at the end. An object that moved more than its
radius (or the held displacement, if larger) is dropped and stops the run. With a push
(`resisted_force`) a held grasp must also resist the rule's push (the object's weight) along
each palm axis: ``held_under_push``. A run that blows up (non-finite state,
or joint speeds above `drake_hand.physics.simulation.sap.UNSTABLE_SPEED_rad_per_s`) raises `SolverError`.

Grasp quality in simulation: `resisted_force` holds the free object as above, then, for
each of +-x, +-y, +-z of the palm frame, restores the held state and ramps an external
force on the object's centre (an `ExternallyAppliedSpatialForce` from `ObjectPush`) at
``rate_N_per_s`` up to ``max_force_N``: the resisted force is the largest applied force
at which the object was still within ``slip_displacement_m`` of where the push began.
One ramp per direction (six runs from one closing); the answer is within
rate x `sample_period_s` of the sampled onset, and a dynamic overshoot of about
rate (6 m x / rate)^(1/3) can add to it (the object needs time to travel x once it slips).
It is not the friction capacity alone: under a push the grasp also tilts and the digits
yield (~200 N/m across the axis): the answer is "the force that moves it 5 mm".

The hand starts relaxed (every joint at its spring's rest angle); an object overlapping
the relaxed hand by more than `drake_hand.physics.simulation.sap.OVERLAP_m` is refused with an `InputError`.

Contact model and step (the tests' grasps: fixed 60 mm, free 50 mm of 50 g, fingers 5 N,
thumb 20 N, mu 0.5; measured numbers in docs/simulation.md). Point contact (the SDF
declares no hydroelastic properties, and point contact is what the quasi-static solvers
model), ``contact_approximation="lagged"`` with the SDF's stiffness, dt = 1 ms. ``"sap"``
rests sooner only because its near-rigid regularisation softens the gram-scale links'
contacts 100-1000x (penetrations 0.3-2.7 mm at 0.1-2.4 N): not the SDF's contact. A 2 ms
step loses the free grasp (the object drops).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_hand.errors import InputError
from drake_hand.physics.geometry.contact import HandContact, digit_answers
from drake_hand.physics.geometry.objects import Cylinder, GraspCylinder, held_limit_m, held_rule, object_record
from drake_hand.physics.model.hand import (
    HAND_MODEL,
    PALM_BODY,
    GLASS_GRAVITY_P_m_per_s2,
    add_hand,
    digit_tensions,
    load_hand,
)
from drake_hand.physics.quasistatic.solver import grasp_size_m
from drake_hand.physics.simulation.sap import (
    DEFAULT_CONTACT_APPROXIMATION,
    REST_WINDOW_s,
    Scene,
    SettleRule,
    SimulatedDigit,
    SimulatedModel,
    SimulationRun,
    SimulationSettings,
    build_simulation,
    check_positive,
    resolve_settings,
    scene_object,
    unsettled_reason,
)

HAND_TIME_STEP_s = 1e-3
# The hand's defaults (docs/simulation.md): 1 ms, the tendons ramped over 0.3 s, sampled every 10 ms.
HAND_SETTINGS = SimulationSettings(time_step_s=HAND_TIME_STEP_s, ramp_time_s=0.3, sample_period_s=0.01)
# The push test samples every 5 ms (its resolution is rate x sample period).
PUSH_SETTINGS = dataclasses.replace(HAND_SETTINGS, sample_period_s=0.005)
# Palm-frame axes of the push test, in this order.
PUSH_DIRECTIONS = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0),
                   "-y": (0.0, -1.0, 0.0), "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0)}


def hand_model(model: str = HAND_MODEL) -> SimulatedModel:
    """The hand for `build_simulation`: its five digits (the hand's order) and its palm."""
    hand = load_hand(model)

    def add(plant) -> list[SimulatedDigit]:
        add_hand(plant, model)
        return [SimulatedDigit(digit.name, plant.GetModelInstanceByName(digit.instance), digit.finger)
                for digit in hand.digits]

    return SimulatedModel(add, "drake_hand_hand_grasp", palm_body=PALM_BODY)


class ObjectPush(LeafSystem):
    """An external force on the object's body origin, ramped along a direction.

    Numeric parameter (one place, so a restored context restarts it): unit direction (3),
    start time t0 (s), rate (N/s), cap (N); the force is
    direction x min(rate max(t - t0, 0), cap). Output ``object_push``: a list of one
    `ExternallyAppliedSpatialForce` for the plant's applied spatial force input.
    """

    def __init__(self, body_index):
        super().__init__()
        self._body_index = body_index
        self._parameter = self.DeclareNumericParameter(BasicVector(np.zeros(6)))
        self.DeclareAbstractOutputPort("object_push", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._push)

    def set_push(self, context, direction, start_s: float, rate_N_per_s: float, max_force_N: float) -> None:
        parameter = context.get_mutable_numeric_parameter(self._parameter)
        parameter.SetFromVector(np.array([*direction, start_s, rate_N_per_s, max_force_N], dtype=float))

    def force_N(self, context) -> np.ndarray:
        p = context.get_numeric_parameter(self._parameter).get_value()
        return p[:3] * min(p[4] * max(context.get_time() - p[3], 0.0), p[5])

    def _push(self, context, output) -> None:
        push = ExternallyAppliedSpatialForce()
        push.body_index = self._body_index
        push.p_BoBq_B = np.zeros(3)
        push.F_Bq_W = SpatialForce(np.zeros(3), self.force_N(context))
        output.set_value([push])


def _add_push(builder, plant, bodies) -> ObjectPush:
    pusher = builder.AddSystem(ObjectPush(bodies[0].index()))
    pusher.set_name("object_push")
    builder.Connect(pusher.get_output_port(0), plant.get_applied_spatial_force_input_port())
    return pusher


def build_hand_scene(cylinder: GraspCylinder, tendon_N, settings: SimulationSettings | None = None, *,
                     model: str = HAND_MODEL, free: bool = False, push: bool = False, meshcat=None,
                     **overrides) -> Scene:
    """The hand's diagram (`build_simulation` of `drake_hand.physics.model.hand`) with one object, one tendon per digit.

    Args:
        cylinder: the object in the palm frame (a `GraspCylinder`, or what `scene_object` takes).
        tendon_N: one tension for every digit, or a dict digit name -> tension (others 0).
        settings: the run's `SimulationSettings` (None: `HAND_SETTINGS`), ``overrides`` change its
            fields. Its ``mu`` overrides the friction of every hand geometry, the palm's too, and
            the object's (None: the SDF's; the object copies a finger link's); its gravity
            (``gravity`` None) is `GLASS_GRAVITY_P_m_per_s2` for a free object, none for a fixed one.
        free: a floating object of its mass, else welded to the world.
        push: add an `ObjectPush` on the free object (for `resisted_force`).
        meshcat: add a MeshcatVisualizer and a ContactVisualizer (force arrows) there.
    """
    settings = resolve_settings(settings, HAND_SETTINGS, overrides)
    if isinstance(cylinder, Cylinder):
        raise InputError("the hand's object is a GraspCylinder or a GraspObject (palm frame), not the finger's "
                         "Cylinder")
    if push and not free:
        raise InputError("an external push needs a free object (free=True)")
    item = dataclasses.replace(scene_object(cylinder, free=free), name="grasp_cylinder")
    hand = load_hand(model)
    tensions = digit_tensions(tendon_N, hand.digit_names)
    return build_simulation(hand_model(model), [item], tensions,
                            settings.replace(gravity_m_per_s2=settings.gravity_vector(free, GLASS_GRAVITY_P_m_per_s2)),
                            push=_add_push if push else None, meshcat=meshcat, contact_arrows=True)


def hand_contacts(scene: Scene, plant_context) -> list[HandContact]:
    """One `HandContact` per touching (digit, link), digits in the hand's order (palm frame = world)."""
    return [HandContact(digit=c.digit, link=c.link, normal_force_N=c.normal_force_N,
                        friction_N=tuple(float(v) for v in c.friction_N), point_m=tuple(float(v) for v in c.point_m),
                        normal=tuple(float(v) for v in c.normal), mode=c.mode)
            for c in scene.contacts(plant_context)]


def _hand_sampler(X_WO0: RigidTransform):
    def sample(scene: Scene, plant_context, t: float) -> HandSample:
        X = scene.object_pose(plant_context)
        rotation = X.rotation() @ X_WO0.rotation().inverse()
        return HandSample(time_s=t, q_by_digit=scene.digit_positions(plant_context),
                          object_center_m=tuple(float(v) for v in X.translation()),
                          object_rotation=rotation.matrix(), contacts=tuple(hand_contacts(scene, plant_context)))
    return sample


def _grasp(scene: Scene, run: SimulationRun, *, max_closing_s: float, hold_time_s: float,
           held_displacement_m: float, rule: SettleRule, held_rotation_rad: float | None = None,
           give_up_m: float | None = None) -> dict:
    """Closes the hand (object locked when free), releases a free object, holds; see the module docstring."""
    closing_end = scene.ramp_time_s + max_closing_s
    info = {"release_time_s": None, "held": None}
    joint = scene.object_joints[0]
    if joint is None:
        info["settled"] = run.run_until_rest(closing_end, scene.ramp_time_s, rule)
        return info
    joint.Lock(run.plant_context)
    run.run_until_rest(closing_end, scene.ramp_time_s, rule)
    joint.Unlock(run.plant_context)
    info["release_time_s"] = run.time_s

    give_up = max(held_displacement_m, give_up_m or 0.0)

    def dropped() -> bool:
        return float(np.linalg.norm(run.displacement()[0])) > give_up

    # Hold for the whole hold time (a slow slip shows only over time); stop once dropped.
    end = run.time_s + hold_time_s
    settled = False
    run.quiet_since = None
    while run.time_s < end - 1e-9:
        run.step()
        if dropped():
            break
        settled = run.quiet(rule, info["release_time_s"])
    displacement, angle = run.displacement()
    info["dropped"] = dropped()
    info["held"] = not info["dropped"] and held_rule(held_displacement_m, held_rotation_rad).holds(
        float(np.linalg.norm(displacement)), float(angle))
    info["settled"] = settled and not info["dropped"]
    return info


def simulate_hand_grasp(cylinder: GraspCylinder, tendon_N, settings: SimulationSettings | None = None, *,
                        model: str = HAND_MODEL, free: bool = False, record: bool = False, meshcat=None,
                        **overrides) -> HandSimulationResult:
    """Simulates the hand closing on ``cylinder`` (fixed, or free under gravity); see the module docstring.

    Args:
        tendon_N: one tension (N) for every digit, or a dict digit name -> tension.
        settings: the run's `SimulationSettings` (None: `HAND_SETTINGS`); ``overrides`` change its
            fields (`SimulationSettings.replace`: ``mu``, ``max_closing_s``, ``hold_time_s``, the
            `HeldRule`'s ``held_displacement_m`` and ``held_rotation_rad`` (None: 10 mm, 10 deg),
            ``rest_speed_rad_per_s``, ``rest_object_speed_m_per_s``, ...).
        free: a free object of its mass, locked while the hand closes, then released and
            held for ``hold_time_s``.
        record: keep a `HandSample` every sample period in ``trajectory`` (for
            `drake_hand.viz.hand_recording`).
        meshcat: publish there (MeshcatVisualizer and contact-force arrows); with
            ``record`` the run is also recorded in Meshcat (``meshcat.StaticHtml()`` after).
    """
    settings = resolve_settings(settings, HAND_SETTINGS, overrides)
    return _simulate(cylinder, tendon_N, settings, model=model, free=free, record=record, meshcat=meshcat)[2]


def _simulate(cylinder, tendon_N, settings: SimulationSettings, *, model: str, free: bool, push: bool = False,
              record: bool = False, meshcat=None) -> tuple[Scene, SimulationRun, HandSimulationResult, float]:
    """Builds the scene (`build_hand_scene`) and runs one grasp (`_grasp`); returns the scene, the run,
    its result and the held threshold in effect."""
    held_displacement_m = held_limit_m(settings.held_displacement_m)
    rule = settings.settle_rule
    started = time.perf_counter()
    scene = build_hand_scene(cylinder, tendon_N, settings, model=model, free=free, push=push, meshcat=meshcat)
    built = time.perf_counter()
    if meshcat is not None and record:
        meshcat.StartRecording()
    X_WO0 = scene.objects[0].X_WO
    run = SimulationRun(scene, settings.sample_period_s, _hand_sampler(X_WO0) if record else None,
                        check_overlap=True)
    # Given up as dropped beyond its size (a cylinder's radius, another shape's smallest half-size), as the
    # quasi-static grasp does.
    obj = _grasp_object(cylinder)
    radius = getattr(cylinder, "radius_m", None) or (grasp_size_m(obj.shape) if obj is not None else None)
    info = _grasp(scene, run, max_closing_s=settings.max_closing_s, hold_time_s=settings.hold_time_s,
                  held_displacement_m=held_displacement_m, rule=rule, held_rotation_rad=settings.held_rotation_rad,
                  give_up_m=radius)
    wall = time.perf_counter() - built
    if meshcat is not None and record:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    result = _result(cylinder, scene, run, info, held_displacement_m, rule, wall, built - started,
                     settings.held_rotation_rad)
    return scene, run, result, held_displacement_m


def _grasp_object(item):
    """The simulated object as a `shapes.GraspObject` (a `GraspCylinder` converted), None for other inputs."""
    from drake_hand.physics.geometry import shapes

    if isinstance(item, GraspCylinder):
        return shapes.from_grasp_cylinder(item)
    return item if isinstance(item, shapes.GraspObject) else None


def _result(cylinder, scene: Scene, run: SimulationRun, info: dict, held_displacement_m: float, rule: SettleRule,
            wall_s: float, build_s: float, held_rotation_rad: float | None = None) -> HandSimulationResult:
    plant_context = run.plant_context
    displacement, angle = run.displacement()
    status = run.status(rule)
    settled = bool(info["settled"])
    reason = None
    held_by = held_rule(held_displacement_m, held_rotation_rad)
    placed = _grasp_object(cylinder)
    at_end = None
    if placed is not None:
        # The scene's motion of the object applied to the object's own frame (whatever frame the scene uses).
        motion = scene.object_pose(plant_context) @ scene.objects[0].X_WO.inverse()
        at_end = placed.moved(motion @ placed.X_WO)
    if info.get("dropped"):
        reason = (f"the object dropped: it moved {np.linalg.norm(displacement) * 1e3:.1f} mm, "
                  f"{run.time_s - info['release_time_s']:.2f} s after release")
    elif info["held"] is False:
        reason = f"not held: {held_by.why_not(float(np.linalg.norm(displacement)), float(angle))}"
    elif not settled:
        reason = unsettled_reason(status, rule, run.time_s, scene.friction)
    return HandSimulationResult(
        cylinder=cylinder, free=scene.object_bodies[0] is not None, tendon_N=dict(scene.tendon_N),
        contacts=tuple(hand_contacts(scene, plant_context)), q_rad=scene.digit_positions(plant_context),
        joints_rad=scene.joint_angles(plant_context), joints_at_limit=scene.joints_at_limit(plant_context),
        settled=settled, unsettled_reason=reason, max_joint_speed_rad_per_s=status["max_joint_speed_rad_per_s"],
        object_speed_m_per_s=status["object_speed_m_per_s"], max_slip_speed_m_per_s=status["max_slip_speed_m_per_s"],
        residual_Nm=scene.residual_Nm(plant_context), object_displacement_m=displacement,
        object_rotation_rad=angle, held=info["held"], held_displacement_m=held_displacement_m,
        held_rotation_rad=held_by.rotation_rad, dropped=info.get("dropped"),
        object_placed=placed, object_at_end=at_end,
        gravity_m_per_s2=tuple(float(v) for v in scene.plant.gravity_field().gravity_vector()),
        release_time_s=info["release_time_s"], sim_time_s=run.time_s, wall_time_s=wall_s, build_time_s=build_s,
        time_step_s=scene.time_step_s, trajectory=tuple(run.trajectory),
        creep_rate_m_per_s=status["creep_rate_m_per_s"], settle_rule=status["settle_rule"],
        contact_approximation=scene.approximation)


@dataclasses.dataclass(frozen=True)
class HandSample:
    """One recorded instant of a simulated grasp (what a recording frame needs).

    Args:
        time_s: simulated time.
        q_by_digit: per digit its tendon joints' angles (article order), as
            `drake_hand.physics.model.hand.set_digit_positions` takes them.
        object_center_m: the object's centre (palm frame).
        object_rotation: its rotation from the placed pose, 3 x 3, palm frame
            (R_now = object_rotation @ R_placed; the identity for a fixed object).
        contacts: the hand-object contacts then.
    """

    time_s: float
    q_by_digit: dict[str, np.ndarray]
    object_center_m: tuple[float, float, float]
    object_rotation: np.ndarray
    contacts: tuple[HandContact, ...]


@dataclasses.dataclass(frozen=True)
class HandSimulationResult:
    """The end of a simulated grasp.

    Args:
        cylinder: the object as placed (palm frame), as given.
        free: whether it was a free object.
        tendon_N: tension per digit.
        contacts: every touching (digit, link) with the object, palm frame, digits in the
            hand's order (the palm as digit ``palm``, link 0); ``mode`` is ``sliding`` when
            the friction is on the cone (>= `drake_hand.physics.simulation.sap.SLIDING_CONE_FRACTION` mu f_n), else
            ``sticking`` (None when frictionless).
        q_rad: per digit its tendon joints' angles (article order; the thumb's CMC
            flexion, MCP, IP).
        joints_rad: per digit every joint's angle by joint name (with the abduction).
        joints_at_limit: (digit, joint) resting on a position limit at the end.
        settled: the settle rule (5) held at the end (``settle_rule``), and a free object was held.
        unsettled_reason: why not (the creep's speeds, or the drop), None when settled.
        max_joint_speed_rad_per_s: the fastest hand joint at the end.
        object_speed_m_per_s: the free object's fastest surface point at the end (0 fixed).
        max_slip_speed_m_per_s: the fastest slip of a hand-object contact at the end.
        residual_Nm: the plant's own generalized-force balance of the hand's joints at
            the end (actuation + springs + gravity + contact), how static it is.
        object_displacement_m: the free object's centre, end minus placed (3,), palm frame.
        object_rotation_rad: the angle of its rotation from the placed pose.
        held: free object: its final displacement and rotation are within the `HeldRule` (None fixed).
        object_placed, object_at_end: the object (`shapes.GraspObject`) as placed and at the end (None when the
            input was not a GraspCylinder or a GraspObject).
        gravity_m_per_s2: the world's gravity in the run.
        dropped: free object: it left the hand (moved more than its radius, or the held displacement if larger)
            and the run stopped (None fixed).
        held_displacement_m: the rule's displacement bound.
        release_time_s: when the free object was let go (None fixed).
        sim_time_s: simulated time at the end.
        wall_time_s: wall-clock time of the simulation (building the diagram excluded).
        build_time_s: wall-clock time of building the diagram.
        time_step_s: the plant's step.
        trajectory: `HandSample`s every sample period when asked (``record``), for recordings.
        creep_rate_m_per_s: c of (4) at the end (every moving body's fastest point).
        settle_rule: the rule (`SettleRule.as_dict`).
        contact_approximation: Drake's discrete approximation used.
    """

    cylinder: GraspCylinder
    free: bool
    tendon_N: dict[str, float]
    contacts: tuple[HandContact, ...]
    q_rad: dict[str, np.ndarray]
    joints_rad: dict[str, dict[str, float]]
    joints_at_limit: tuple[tuple[str, str], ...]
    settled: bool
    unsettled_reason: str | None
    max_joint_speed_rad_per_s: float
    object_speed_m_per_s: float
    max_slip_speed_m_per_s: float
    residual_Nm: float
    object_displacement_m: np.ndarray
    object_rotation_rad: float
    held: bool | None
    held_displacement_m: float
    release_time_s: float | None
    sim_time_s: float
    wall_time_s: float
    build_time_s: float
    time_step_s: float
    trajectory: tuple[HandSample, ...] = ()
    creep_rate_m_per_s: float = math.nan
    settle_rule: dict = dataclasses.field(default_factory=dict)
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION
    held_rotation_rad: float = math.radians(10.0)
    dropped: bool | None = None
    object_placed: object = None
    object_at_end: object = None
    gravity_m_per_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def object_record(self) -> dict | None:
        """The object's record as the quasi-static grasp's (`drake_hand.physics.geometry.objects.object_record`), at the
        end of the run; its wrench uses the simulation's contact forces (not balanced while it still moves)."""
        if self.object_at_end is None:
            return None
        reason = None if not self.free or self.held else self.unsettled_reason
        return object_record(self.object_placed, self.object_at_end, self.contacts, self.gravity_m_per_s2,
                             free=self.free, held=self.held, not_held_reason=reason,
                             rule=held_rule(self.held_displacement_m, self.held_rotation_rad))

    @property
    def object_displacement_norm_m(self) -> float:
        return float(np.linalg.norm(self.object_displacement_m))

    def digit_contacts(self, digit: str) -> tuple[HandContact, ...]:
        return tuple(contact for contact in self.contacts if contact.digit == digit)

    def contact_links(self, digit: str) -> tuple[int, ...]:
        """The touching links of ``digit``, sorted."""
        return tuple(sorted({contact.link for contact in self.digit_contacts(digit)}))

    def fingers(self) -> list[dict]:
        """Per digit (the hand's order) its contacts and whether its state is stable, as the quasi-static
        grasp's JSON (`contact.digit_answers`; frictionless when no contact carries friction)."""
        frictionless = all(np.linalg.norm(c.friction_N) < 1e-12 for c in self.contacts)
        return digit_answers(self.contacts, list(self.tendon_N), frictionless=frictionless)

    def as_dict(self) -> dict:
        return {
            "cylinder": self.cylinder.as_dict(), "free": self.free, "tendon_N": dict(self.tendon_N),
            "fingers": self.fingers(), "contacts": [c.as_dict() for c in self.contacts],
            "q_rad": {name: [float(v) for v in q] for name, q in self.q_rad.items()},
            "joints_rad": {name: dict(angles) for name, angles in self.joints_rad.items()},
            "joints_at_limit": [list(pair) for pair in self.joints_at_limit],
            "at_limit": [list(pair) for pair in self.joints_at_limit],
            "settled": self.settled, "unsettled_reason": self.unsettled_reason,
            "creep_rate_m_per_s": self.creep_rate_m_per_s, "settle_rule": dict(self.settle_rule),
            "contact_approximation": self.contact_approximation,
            "max_joint_speed_rad_per_s": self.max_joint_speed_rad_per_s,
            "object_speed_m_per_s": self.object_speed_m_per_s,
            "max_slip_speed_m_per_s": self.max_slip_speed_m_per_s, "residual_Nm": self.residual_Nm,
            "object_displacement_m": [float(v) for v in self.object_displacement_m],
            "object_displacement_norm_m": self.object_displacement_norm_m,
            "object_rotation_rad": self.object_rotation_rad, "held": self.held,
            "held_displacement_m": self.held_displacement_m, "held_rotation_rad": self.held_rotation_rad,
            "dropped": self.dropped, "object": self.object_record(),
            "release_time_s": self.release_time_s,
            "sim_time_s": self.sim_time_s, "wall_time_s": self.wall_time_s, "build_time_s": self.build_time_s,
            "time_step_s": self.time_step_s,
        }


@dataclasses.dataclass(frozen=True)
class ResistedForces:
    """The simulated grasp-quality check: the largest push per palm-frame direction the grasp resists.

    Args:
        grasp: the free grasp the pushes start from (after release and hold).
        resisted_N: per direction (``+x`` ... ``-z``) the largest applied force at which
            the object was still within ``slip_displacement_m`` of where the push began;
            0 for every direction when the object dropped.
        capped: per direction, True when the object never slipped up to ``max_force_N``
            (the grasp resists at least that much, e.g. pushing into the palm).
        slip_displacement_m, rate_N_per_s, max_force_N: the test's settings.
        resolution_N: rate x sample period, the sampling's resolution.
        wall_time_s: wall-clock time of all pushes (the grasp's own is in ``grasp``).
        push_N: the `HeldRule`'s push (the object's weight times the rule's ``push_weights``).
    """

    grasp: HandSimulationResult
    resisted_N: dict[str, float]
    capped: dict[str, bool]
    slip_displacement_m: float
    rate_N_per_s: float
    max_force_N: float
    resolution_N: float
    wall_time_s: float
    push_N: float | None = None

    @property
    def held_under_push(self) -> bool | None:
        """Held, and every pushed direction resisted at least the rule's push (None: no push asked)."""
        if self.push_N is None:
            return None
        return bool(self.grasp.held) and all(value >= self.push_N for value in self.resisted_N.values())

    def as_dict(self) -> dict:
        return {"resisted_N": dict(self.resisted_N), "capped": dict(self.capped),
                "push_N": self.push_N, "held_under_push": self.held_under_push,
                "slip_displacement_m": self.slip_displacement_m, "rate_N_per_s": self.rate_N_per_s,
                "max_force_N": self.max_force_N, "resolution_N": self.resolution_N,
                "wall_time_s": self.wall_time_s, "held": self.grasp.held}


def resisted_force(cylinder: GraspCylinder, tendon_N, settings: SimulationSettings | None = None, *,
                   directions: Sequence[str] = tuple(PUSH_DIRECTIONS), max_force_N: float = 10.0,
                   rate_N_per_s: float = 5.0, slip_displacement_m: float = 0.005, model: str = HAND_MODEL,
                   **overrides) -> ResistedForces:
    """The largest external force along each palm axis the free grasp resists (module docstring).

    One closing, release and hold as `simulate_hand_grasp` (free; ``settings`` None: `PUSH_SETTINGS`,
    ``overrides`` change its fields); then per direction the held state is restored and a force on
    the object's centre ramps from 0 at ``rate_N_per_s`` up to ``max_force_N`` (then held for
    `REST_WINDOW_s`); the object has slipped out once it is more than ``slip_displacement_m`` from
    where the push began.
    """
    settings = resolve_settings(settings, PUSH_SETTINGS, overrides)
    unknown = [d for d in directions if d not in PUSH_DIRECTIONS]
    if unknown or not directions:
        raise InputError(f"push directions must be among {list(PUSH_DIRECTIONS)}, got {list(directions)!r}")
    limits = {name: check_positive(name, value) for name, value in
              (("max_force_N", max_force_N), ("rate_N_per_s", rate_N_per_s),
               ("slip_displacement_m", slip_displacement_m))}
    scene, run, grasp, held_displacement_m = _simulate(cylinder, tendon_N, settings, model=model, free=True,
                                                       push=True)
    pushes_started = time.perf_counter()
    resisted, capped = {}, {}
    if grasp.dropped is False:  # still in the hand (held, or beyond the rule's bounds): push it
        held_state = run.context.Clone()
        X_WO0 = scene.object_pose(run.plant_context)
        for name in directions:
            run.context.SetTimeStateAndParametersFrom(held_state)
            run.simulator.Initialize()
            push_context = scene.push.GetMyMutableContextFromRoot(run.context)
            t0 = run.time_s
            scene.push.set_push(push_context, PUSH_DIRECTIONS[name], t0, limits["rate_N_per_s"],
                                limits["max_force_N"])
            end = t0 + limits["max_force_N"] / limits["rate_N_per_s"] + REST_WINDOW_s
            last_held_N, slipped = 0.0, False
            while run.time_s < end - 1e-9:
                force = float(np.linalg.norm(scene.push.force_N(push_context)))
                run.step()
                if float(np.linalg.norm(run.displacement(X_WO0)[0])) > limits["slip_displacement_m"]:
                    slipped = True
                    break
                # The force over the step just taken began at `force`; it held through it.
                last_held_N = max(last_held_N, force)
            resisted[name] = last_held_N if slipped else limits["max_force_N"]
            capped[name] = not slipped
    else:
        resisted = {name: 0.0 for name in directions}
        capped = {name: False for name in directions}
    return ResistedForces(grasp=grasp, resisted_N=resisted, capped=capped,
                          slip_displacement_m=limits["slip_displacement_m"], rate_N_per_s=limits["rate_N_per_s"],
                          max_force_N=limits["max_force_N"],
                          resolution_N=limits["rate_N_per_s"] * settings.sample_period_s,
                          wall_time_s=time.perf_counter() - pushes_started,
                          push_N=held_rule(held_displacement_m, settings.held_rotation_rad).push_N(
                              getattr(cylinder, "mass_kg", 0.0),
                              float(np.linalg.norm(settings.gravity_vector(True, GLASS_GRAVITY_P_m_per_s2)))))
