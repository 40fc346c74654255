"""The hand loaded in Drake: its plant and the `Hand` record of its digits.

``package://drake_hand/hand.sdf`` (generated from ``models/hand.yaml`` by
`drake_hand.physics.model.hand_spec`) holds the palm and one nested model per digit; its
companion ``hand.tendons.yaml`` gives per digit the tendon's moment arms, phalanges and
contact surfaces. Each digit is read into a `Finger` (the finger loader's own record,
`drake_hand.physics.model.finger.finger_from_plant`, on the digit's model instance), so every
solver of the single finger reads a hand's digit the same way. The thumb's flexion chain
(CMC flexion, MCP, IP) is its `Finger`; its CMC abduction is a `Servo` (the abduction
actuator: a position servo, the SDF spring of that joint, stiffness and commanded angle).

Frames: see `drake_hand.physics.model.hand_spec` (palm frame P: x toward the fingers, z out of
the palm, y toward the little finger). `add_hand` welds the palm to the world at
``X_WP``; the grasp's gravity is a world vector.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ForceElementIndex, RevoluteJoint, RevoluteSpring
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import InputError, ModelError
from drake_hand.physics.model.finger import (
    Finger,
    _read_companion,
    check_tendon_N,
    finger_from_plant,
    parse_models,
    resolve_model_path,
)

HAND_MODEL = "package://drake_hand/hand.sdf"
PALM_BODY = "palm"
STANDARD_GRAVITY_m_per_s2 = 9.81
# The "glass" pose: the palm vertical, the cylinder's axis along gravity, the thumb on top
# (gravity from the thumb's side toward the little finger, +y of the palm frame).
GLASS_GRAVITY_P_m_per_s2 = (0.0, STANDARD_GRAVITY_m_per_s2, 0.0)


@dataclasses.dataclass(frozen=True)
class Servo:
    """A joint held by a position servo: torque -k (q - q_command)."""

    joint: str
    stiffness_Nm_per_rad: float
    command_rad: float


@dataclasses.dataclass(frozen=True, eq=False)
class Digit:
    """One digit of the hand: its tendon-driven chain and its servos.

    Args:
        name: index, middle, ring, little or thumb.
        instance: its model instance name in the plant (``hand::index``).
        finger: the tendon's chain, read like a single finger (joint and link names are
            local to ``instance``).
        tendon: the tendon's name.
        servos: joints held by servos (the thumb's abduction), not on the tendon.
        finger_model: the finger model the digit was built from (None: the description's template).
    """

    name: str
    instance: str
    finger: Finger
    tendon: str
    servos: tuple[Servo, ...] = ()
    finger_model: str | None = None

    @property
    def is_thumb(self) -> bool:
        return bool(self.servos)


@dataclasses.dataclass(frozen=True, eq=False)
class Hand:
    """The hand's digits and palm, as the companion file and the plant give them.

    Args:
        model: the SDF URL or path.
        palm_box_m: ((x_min, x_max), (y_min, y_max), (z_min, z_max)) of the palm in its frame.
        digits: the digits, fingers radial first, the thumb last.
        mass_kg: the whole hand's mass (all bodies of the plant's hand instances).
        total_mass_kg: the mass the description asks for.
    """

    model: str
    palm_box_m: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    digits: tuple[Digit, ...]
    mass_kg: float
    total_mass_kg: float

    @property
    def digit_names(self) -> tuple[str, ...]:
        return tuple(digit.name for digit in self.digits)

    def digit(self, name: str) -> Digit:
        for digit in self.digits:
            if digit.name == name:
                return digit
        raise InputError(f"the hand has no digit {name!r}: it has {list(self.digit_names)}")

    @property
    def num_joints(self) -> int:
        return sum(digit.finger.num_links + len(digit.servos) for digit in self.digits)


def add_hand(plant: MultibodyPlant, model: str = HAND_MODEL, *, X_WP: RigidTransform | None = None) -> list:
    """Adds the hand SDF to an unfinalized ``plant``, welds its palm at ``X_WP``; returns its instances."""
    instances = parse_models(plant, model)
    palms = [instance for instance in instances if plant.HasBodyNamed(PALM_BODY, instance)]
    if len(palms) != 1:
        raise ModelError(f"{model} must hold one body '{PALM_BODY}' (the palm the loader welds)")
    plant.WeldFrames(plant.world_frame(), plant.GetBodyByName(PALM_BODY, palms[0]).body_frame(),
                     X_WP or RigidTransform())
    return instances


def hand_from_plant(plant: MultibodyPlant, model: str, instances) -> Hand:
    """The `Hand` of a finalized plant holding ``model`` (``instances`` from `add_hand`)."""
    data = _read_companion(resolve_model_path(model))
    companion: Path = data["_path"]
    for key in ("palm", "digits"):
        if key not in data:
            raise ModelError(f"{companion} has no '{key}' entry (a hand companion needs palm and digits)")
    root = next(i for i in instances if plant.HasBodyNamed(PALM_BODY, i))
    root_name = plant.GetModelInstanceName(root)
    try:
        box = tuple((float(data["palm"]["box_m"][axis][0]), float(data["palm"]["box_m"][axis][1]))
                    for axis in ("x", "y", "z"))
    except (KeyError, TypeError, IndexError, ValueError):
        raise ModelError(f"{companion}: palm.box_m must be {{x: [min, max], y: [min, max], z: [min, max]}}") from None
    entries = data["digits"]
    if not isinstance(entries, list) or not entries:
        raise ModelError(f"{companion}: 'digits' must be a list of digit entries")
    springs = {}
    for index in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(index))
        if isinstance(element, RevoluteSpring):
            springs[(element.joint().model_instance(), element.joint().name())] = element
    digits = []
    for number, entry in enumerate(entries):
        if not isinstance(entry, dict) or "name" not in entry:
            raise ModelError(f"{companion}: digits[{number}] needs a 'name'")
        name = str(entry["name"])
        for key in ("tendon", "joints", "links", "phalanges"):
            if key not in entry:
                raise ModelError(f"{companion}: digit {name} has no '{key}'")
        instance_name = f"{root_name}::{name}"
        if not plant.HasModelInstanceNamed(instance_name):
            raise ModelError(f"{companion}: digit {name} has no model {instance_name} in {model}")
        instance = plant.GetModelInstanceByName(instance_name)
        try:
            finger = finger_from_plant(plant, model, data={**entry, "_path": companion}, instance=instance)
        except ModelError as error:
            raise ModelError(f"digit {name}: {error}") from None
        servos = []
        for servo in entry.get("servos") or ():
            joint_name = servo.get("joint") if isinstance(servo, dict) else None
            if not joint_name or not plant.HasJointNamed(joint_name, instance):
                raise ModelError(f"{companion}: digit {name} servo {servo!r} names no joint of {instance_name}")
            joint = plant.GetJointByName(joint_name, instance)
            if not isinstance(joint, RevoluteJoint) or (instance, joint_name) not in springs:
                raise ModelError(f"{model}: servo joint {instance_name}/{joint_name} must be revolute with a spring "
                                 "(its stiffness and reference are the servo's)")
            spring = springs[(instance, joint_name)]
            servos.append(Servo(joint_name, spring.default_stiffness(), spring.default_nominal_angle()))
        digits.append(Digit(name=name, instance=instance_name, finger=finger, tendon=str(entry["tendon"]),
                            servos=tuple(servos), finger_model=entry.get("finger_model")))
    context = plant.CreateDefaultContext()
    mass = float(plant.CalcTotalMass(context, list(instances)))
    total = data.get("total_mass_kg")
    if isinstance(total, bool) or not isinstance(total, (int, float)) or not math.isfinite(total) or total <= 0:
        raise ModelError(f"{companion}: total_mass_kg must be a positive number, got {total!r}")
    return Hand(model=model, palm_box_m=box, digits=tuple(digits), mass_kg=mass, total_mass_kg=float(total))


def load_hand_plant(model: str = HAND_MODEL, *, time_step: float = 0.0, gravity_m_per_s2=(0.0, 0.0, 0.0),
                    builder: DiagramBuilder | None = None, X_WP: RigidTransform | None = None):
    """A plant of the hand (palm welded at ``X_WP``) and its `Hand`.

    Args:
        gravity_m_per_s2: the world's gravity vector (default none, as the kinetostatics).
        builder: when given, the plant joins it with a SceneGraph and is left unfinalized
            (the caller adds the object); the `Hand` is then read from a plant of its own.
    """
    gravity = np.asarray(gravity_m_per_s2, dtype=float)
    if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
        raise InputError(f"gravity must be a finite 3-vector (m/s^2), got {gravity_m_per_s2!r}")
    if builder is not None:
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph

        plant, _ = AddMultibodyPlantSceneGraph(builder, time_step)
    else:
        plant = MultibodyPlant(time_step)
    instances = add_hand(plant, model, X_WP=X_WP)
    plant.mutable_gravity_field().set_gravity_vector(gravity)
    if builder is None:
        plant.Finalize()
        return plant, hand_from_plant(plant, model, instances)
    return plant, load_hand(model)


def load_hand(model: str = HAND_MODEL) -> Hand:
    """The `Hand` record of a hand SDF and its companion file."""
    return load_hand_plant(model)[1]


def set_digit_positions(plant: MultibodyPlant, context, hand: Hand, q_by_digit: dict[str, np.ndarray],
                        servo_rad: dict[str, np.ndarray] | None = None) -> None:
    """Sets each named digit's tendon-chain angles and, given, its servos' angles (``servo_rad``, in
    `Digit.servos` order; else the servos stay where ``context`` has them)."""
    for name, angles in (servo_rad or {}).items():
        digit = hand.digit(name)
        instance = plant.GetModelInstanceByName(digit.instance)
        for servo, angle in zip(digit.servos, np.atleast_1d(np.asarray(angles, dtype=float))):
            plant.GetJointByName(servo.joint, instance).set_angle(context, float(angle))
    for name, q in q_by_digit.items():
        digit = hand.digit(name)
        q = np.asarray(q, dtype=float)
        if q.shape != (digit.finger.num_links,) or not np.all(np.isfinite(q)):
            raise InputError(f"digit {name} needs {digit.finger.num_links} finite joint angles, got {q!r}")
        instance = plant.GetModelInstanceByName(digit.instance)
        for joint_name, angle in zip(digit.finger.joint_names, q):
            plant.GetJointByName(joint_name, instance).set_angle(context, float(angle))


def digit_base_poses(plant: MultibodyPlant, hand: Hand) -> dict[str, RigidTransform]:
    """Each digit's base frame in the world (the palm frame when the palm is welded at the origin): the frame
    its first joint (the thumb's: its abduction) turns about, at every joint angle zero."""
    context = plant.CreateDefaultContext()
    poses = {}
    for digit in hand.digits:
        instance = plant.GetModelInstanceByName(digit.instance)
        first = digit.servos[0].joint if digit.servos else digit.finger.joint_names[0]
        poses[digit.name] = plant.GetJointByName(first, instance).frame_on_parent().CalcPoseInWorld(context)
    return poses


def digit_polylines(plant: MultibodyPlant, context, hand: Hand) -> dict[str, np.ndarray]:
    """Each digit's joints and tip in the world, (n + 1, 3) per digit, at ``context``'s positions."""
    lines = {}
    for digit in hand.digits:
        instance = plant.GetModelInstanceByName(digit.instance)
        points = [plant.GetBodyByName(name, instance).EvalPoseInWorld(context).translation()
                  for name in digit.finger.link_names]
        points.append(plant.GetFrameByName(digit.finger.tip_frame, instance).CalcPoseInWorld(context).translation())
        lines[digit.name] = np.array(points)
    return lines


def digit_tensions(tendon_N, digits: Sequence[str]) -> dict[str, float]:
    """Per-digit tendon tensions (N) of ``digits`` from one number (every digit) or a mapping by digit
    name (digits it leaves out: 0 N); each checked by `check_tendon_N`."""
    if isinstance(tendon_N, Mapping):
        unknown = sorted(set(tendon_N) - set(digits))
        if unknown:
            raise InputError(f"tendon tensions name digits {unknown} that are not among {list(digits)}")
        return {name: check_tendon_N(tendon_N.get(name, 0.0), f"the {name} tendon") for name in digits}
    tension = check_tendon_N(tendon_N)
    return {name: tension for name in digits}
