"""The hand description (``models/hand.yaml``) and the hand model generated from it.

A `HandSpec` describes the anthropomorphic hand (docs/hand.md): a palm box, four
rigid-soft fingers built from one finger template (`FingerSpec` fields shared by all
fingers) with each finger's own phalanx lengths and base position on the palm, and a
thumb with four degrees of freedom: CMC abduction/adduction (held by the abduction
actuator, a position servo of stiffness ``servo_stiffness_Nm_per_rad`` about the
commanded angle), CMC flexion, MCP and IP, the last three flexed by the thumb's tendon.

`write_hand_model` writes ``hand.sdf`` (one ``<model name="hand">`` holding the palm
and one nested model per digit, each welded to the palm by a fixed joint: the Drake way
to compose, every digit is its own model instance ``hand::<name>``) and its companion
``hand.tendons.yaml`` (tendon routing, phalanges and contact surfaces per digit, the
palm box, the servo), read by `drake_hand.physics.hand_model.load_hand`.
``tools/make_hand_model.py`` regenerates ``models/hand.sdf`` from ``models/hand.yaml``.

Palm frame P (the hand model's frame, the ``palm`` body's frame): origin at the centre
of the palmar face, x toward the fingers (distal), z out of the palm (palmar normal),
y = z x x, toward the little finger of this right hand (the thumb sits at -y). The palm
box spans x in [-L/2, L/2], y in [-W/2, W/2], z in [-thickness, 0].

A finger's base frame (its ``finger_base``, joint O1) sits at the palm's distal edge,
x = L/2, at the finger's ``y_m``, at z = -d (d its surface offset) so that its palmar
face is flush with the palm's; its frame is the palm's rolled by +90 deg about x (finger
x = palm x, finger y = palm z: flexion toward the palm; finger z = -palm y).

The thumb's base frame B sits at ``thumb.base_m``; the abduction joint turns the thumb
about B's x axis, the flexion joints are about B's z axis after it, as in a finger.
``thumb.base_rpy_rad`` orients B; the default points the extended thumb toward the wrist
(B x = -palm x) and flexes it toward the palm's normal and over toward the fingers
(B y = palm z, B z = palm y), so that a thumb standing up at its CMC spring reference
opposes the fingers across an object lying on the palm.

Masses: the links are the boxes of `FingerSpec` (density x length x thickness x width);
the palm (motors included) takes the rest of ``total_mass_kg``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import yaml

from drake_hand.errors import InputError, ModelError
from drake_hand.physics.finger_spec import (
    ContactProperties,
    FingerSpec,
    _g,
    _inertial,
    _proximity,
    finger_model_xml,
    spec_from_dict,
    write_model,
)
from drake_hand.physics.model import models_directory

HAND_SPEC_FILE = "hand.yaml"
FINGER_NAMES = ("index", "middle", "ring", "little")
THUMB = "thumb"
# Fields of a finger entry besides the template's.
_FINGER_KEYS = {"name", "y_m", "phalanx_lengths_m", "sources"}


def hand_spec_path() -> Path:
    """``models/hand.yaml``, the shipped hand description."""
    return models_directory() / HAND_SPEC_FILE


@dataclasses.dataclass(frozen=True)
class FingerPlacement:
    """One finger of the hand: its `FingerSpec` and where its base sits on the palm."""

    name: str
    spec: FingerSpec
    y_m: float

    @property
    def phalanx_lengths_m(self) -> tuple[float, ...]:
        return tuple(sum(self.spec.link_lengths_m[m - 1] for m in members)
                     for members in self.spec.phalanges.values())


@dataclasses.dataclass(frozen=True)
class ThumbSpec:
    """The thumb: CMC abduction (servo), then CMC flexion, MCP and IP (the tendon's joints).

    Args:
        base_m: the thumb base frame's origin (the CMC) in the palm frame (m).
        base_rpy_rad: roll-pitch-yaw of the thumb base frame in the palm frame.
        link_lengths_m: metacarpal, proximal, distal (m).
        pulley_radii_m: the tendon's moment arms at CMC flexion, MCP, IP (m).
        stiffness_Nm_per_rad: torsion springs of CMC flexion, MCP, IP.
        spring_reference_rad: their rest angles (the relaxed thumb stands up at the CMC).
        limits_rad: (lower, upper) of CMC flexion, MCP, IP; each encloses its rest angle.
        abduction_rad: the abduction servo's commanded angle.
        abduction_limits_rad: (lower, upper) of the abduction joint.
        servo_stiffness_Nm_per_rad: the abduction servo's stiffness about its command.
        surface_offset_m: capsule radius of the thumb's links (thickness 2 d).
        link_width_m: section width (mass and inertia only).
        damping_Nms_per_rad: joint damping.
    """

    base_m: tuple[float, float, float]
    base_rpy_rad: tuple[float, float, float]
    link_lengths_m: tuple[float, float, float]
    pulley_radii_m: tuple[float, float, float]
    stiffness_Nm_per_rad: tuple[float, float, float]
    spring_reference_rad: tuple[float, float, float]
    limits_rad: tuple[tuple[float, float], ...]
    abduction_rad: float
    abduction_limits_rad: tuple[float, float]
    servo_stiffness_Nm_per_rad: float
    surface_offset_m: float
    link_width_m: float
    damping_Nms_per_rad: float = 2e-4

    def __post_init__(self) -> None:
        for field in ("base_m", "base_rpy_rad"):
            _check_vector(f"thumb.{field}", getattr(self, field), 3, positive=False)
        for field in ("link_lengths_m", "pulley_radii_m", "stiffness_Nm_per_rad"):
            _check_vector(f"thumb.{field}", getattr(self, field), 3, positive=True)
        _check_vector("thumb.spring_reference_rad", self.spring_reference_rad, 3, positive=False)
        for field in ("servo_stiffness_Nm_per_rad", "surface_offset_m", "link_width_m"):
            _check_vector(f"thumb.{field}", (getattr(self, field),), 1, positive=True)
        if len(self.limits_rad) != 3:
            raise ModelError(f"thumb.limits_rad needs 3 (lower, upper) pairs, got {len(self.limits_rad)}")
        for name, (lower, upper), rest in zip(("CMC flexion", "MCP", "IP"), self.limits_rad,
                                              self.spring_reference_rad):
            if not lower < rest < upper:
                raise ModelError(f"thumb {name} limits ({lower}, {upper}) must enclose its rest angle {rest}")
        lower, upper = self.abduction_limits_rad
        if not lower <= self.abduction_rad <= upper:
            raise ModelError(f"thumb.abduction_rad {self.abduction_rad} lies outside its limits ({lower}, {upper})")
        wide = [name for name, r in zip(("CMC", "MCP", "IP"), self.pulley_radii_m) if r >= self.surface_offset_m]
        if wide:
            raise ModelError(f"thumb pulley radii at {wide} reach the thumb's surface ({self.surface_offset_m} m): "
                             "a moment arm must lie inside the thumb's thickness")

    def link_masses_kg(self, density_kg_per_m3: float) -> np.ndarray:
        return density_kg_per_m3 * np.asarray(self.link_lengths_m) * 2 * self.surface_offset_m * self.link_width_m


@dataclasses.dataclass(frozen=True)
class HandSpec:
    """The hand description: palm, four fingers from one template, the thumb.

    Args:
        model_name: the SDF model name.
        title: one line opening the SDF comment.
        palm_size_m: (length along x, width along y, thickness along z) of the palm box.
        total_mass_kg: the whole hand's mass; the palm (with the motors) takes what the
            digits do not.
        fingers: the four fingers, radial (index) first.
        thumb: the thumb.
        density_kg_per_m3: of the thumb's links (the fingers' is in their spec).
        contact: proximity properties of the palm and thumb (``palm.contact`` in the YAML, by default
            the finger template's: one pad material on the whole hand).
        sources: quantity -> where its number comes from.
    """

    model_name: str
    title: str
    palm_size_m: tuple[float, float, float]
    total_mass_kg: float
    fingers: tuple[FingerPlacement, ...]
    thumb: ThumbSpec
    density_kg_per_m3: float
    contact: ContactProperties = ContactProperties()
    sources: dict[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_vector("palm.size_m", self.palm_size_m, 3, positive=True)
        _check_vector("total_mass_kg", (self.total_mass_kg,), 1, positive=True)
        names = [finger.name for finger in self.fingers] + [THUMB]
        if len(set(names)) != len(names):
            raise ModelError(f"digit names must be distinct, got {names}")
        if not self.fingers:
            raise ModelError("the hand needs at least one finger")
        half_width = self.palm_size_m[1] / 2
        for finger in self.fingers:
            if abs(finger.y_m) > half_width:
                raise ModelError(f"finger {finger.name}: y_m {finger.y_m} m lies off the palm (|y| <= {half_width} m)")
        across = sorted(self.fingers, key=lambda finger: finger.y_m)
        for left, right in zip(across, across[1:]):
            a, b = left.y_m, right.y_m
            if b - a < left.spec.surface_offset_m + right.spec.surface_offset_m:
                raise ModelError(f"fingers {left.name} and {right.name} ({b - a:.4g} m apart) overlap: "
                                 "their centres must be at least their half-thicknesses apart")
        if self.palm_mass_kg <= 0:
            raise ModelError(f"the digits weigh {self.digits_mass_kg:.4g} kg, more than total_mass_kg "
                             f"{self.total_mass_kg} kg: raise the total or lighten the links")

    @property
    def digits_mass_kg(self) -> float:
        fingers = sum(float(np.sum(f.spec.link_masses_kg())) + f.spec.palm_mass_kg for f in self.fingers)
        return fingers + float(np.sum(self.thumb.link_masses_kg(self.density_kg_per_m3))) + THUMB_CMC_MASS_kg

    @property
    def palm_mass_kg(self) -> float:
        return self.total_mass_kg - self.digits_mass_kg

    def finger(self, name: str) -> FingerPlacement:
        for finger in self.fingers:
            if finger.name == name:
                return finger
        raise InputError(f"no finger {name!r} in the hand: it has {[f.name for f in self.fingers]}")

    def finger_base_m(self, finger: FingerPlacement) -> tuple[float, float, float]:
        """The finger's base (joint O1) in the palm frame."""
        return (self.palm_size_m[0] / 2, finger.y_m, -finger.spec.surface_offset_m)


# The abduction body between the CMC's two joints (a small block inside the thenar).
THUMB_CMC_MASS_kg = 0.002
# A finger's base block (its `FingerSpec` palm: the "knuckle" link, no collision) unless the
# template gives palm_mass_kg.
KNUCKLE_MASS_kg = 0.001


def _check_vector(what: str, values, size: int, *, positive: bool) -> None:
    values = tuple(values)
    if len(values) != size:
        raise ModelError(f"{what} needs {size} numbers, got {len(values)}")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (positive and v <= 0):
            raise ModelError(f"{what} must hold finite numbers{' > 0' if positive else ''}, got {values}")


# -- YAML ------------------------------------------------------------------------------------------

def _require(data: dict, key: str, where: str):
    if not isinstance(data, dict):
        raise InputError(f"{where} must be a mapping")
    if key not in data:
        raise InputError(f"{where}: missing '{key}'")
    return data[key]


def _floats(value, what: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a list of numbers, got {value!r}") from None


def _pairs(value, what: str) -> tuple[tuple[float, float], ...]:
    try:
        return tuple((float(lo), float(hi)) for lo, hi in value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a list of [lower, upper] pairs, got {value!r}") from None


def _split_lengths(lengths: tuple[float, ...], sizes: tuple[int, ...], name: str) -> tuple[float, ...]:
    """Link lengths of a finger: each phalanx split equally into the template's number of links."""
    if len(lengths) != len(sizes):
        raise InputError(f"finger {name}: phalanx_lengths_m needs {len(sizes)} values (one per phalanx), "
                         f"got {len(lengths)}")
    return tuple(length / size for length, size in zip(lengths, sizes) for _ in range(size))


def hand_spec_from_dict(data: dict, *, source: str = "hand description") -> HandSpec:
    """A `HandSpec` from the mapping of ``models/hand.yaml`` (see that file for the keys)."""
    known = {"model_name", "title", "palm", "total_mass_kg", "finger_template", "fingers", "thumb", "sources"}
    if not isinstance(data, dict):
        raise InputError(f"{source} must hold a mapping with keys {sorted(known)}")
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"{source}: unknown keys {unknown}; a hand description takes {sorted(known)}")
    palm = _require(data, "palm", source)
    if not isinstance(palm, dict) or sorted(set(palm) - {"size_m", "contact"}):
        extra = sorted(set(palm) - {"size_m", "contact"}) if isinstance(palm, dict) else palm
        raise InputError(f"{source}: palm takes size_m and contact, got {extra!r}")
    template = dict(_require(data, "finger_template", source))
    fingers_data = _require(data, "fingers", source)
    thumb_data = _require(data, "thumb", source)
    if not isinstance(fingers_data, list) or not fingers_data:
        raise InputError(f"{source}: 'fingers' must be a list of finger entries")
    if "phalanx_sizes" not in template:
        raise InputError(f"{source}: finger_template: missing 'phalanx_sizes'")
    try:
        sizes = tuple(int(v) for v in template["phalanx_sizes"])
    except (TypeError, ValueError):
        raise InputError(f"{source}: finger_template.phalanx_sizes must be whole numbers, "
                         f"got {template['phalanx_sizes']!r}") from None
    model_name = str(_require(data, "model_name", source))
    fingers = []
    for index, entry in enumerate(fingers_data):
        where = f"{source}: fingers[{index}]"
        name = str(_require(entry, "name", where))
        unknown = sorted(set(entry) - _FINGER_KEYS)
        if unknown:
            raise InputError(f"{where} ({name}): unknown keys {unknown}; a finger takes {sorted(_FINGER_KEYS)}")
        lengths = _split_lengths(_floats(_require(entry, "phalanx_lengths_m", where), f"{where}.phalanx_lengths_m"),
                                 sizes, name)
        values = {"palm_mass_kg": KNUCKLE_MASS_kg, **template, "model_name": f"{model_name}_{name}",
                  "link_lengths_m": list(lengths),
                  "title": f"{name} finger of the drake_hand hand", "sources": entry.get("sources") or {}}
        try:
            spec = spec_from_dict(values, source=f"{where} ({name}) with the finger template")
        except ModelError as error:
            raise ModelError(f"{where} ({name}): {error}") from None
        y = _require(entry, "y_m", where)
        if isinstance(y, bool) or not isinstance(y, (int, float)):
            raise InputError(f"{where} ({name}).y_m must be a number (m), got {y!r}")
        fingers.append(FingerPlacement(name=name, spec=spec, y_m=float(y)))
    where = f"{source}: thumb"
    fields = {field.name for field in dataclasses.fields(ThumbSpec)}
    unknown = sorted(set(thumb_data) - fields) if isinstance(thumb_data, dict) else []
    if unknown:
        raise InputError(f"{where}: unknown keys {unknown}; the thumb takes {sorted(fields)}")
    required = {field.name for field in dataclasses.fields(ThumbSpec)
                if field.default is dataclasses.MISSING}
    for key in sorted(required):
        _require(thumb_data, key, where)
    thumb_values = dict(thumb_data)
    for key in ("base_m", "base_rpy_rad", "link_lengths_m", "pulley_radii_m", "stiffness_Nm_per_rad",
                "spring_reference_rad"):
        thumb_values[key] = _floats(thumb_values[key], f"{where}.{key}")
    thumb_values["limits_rad"] = _pairs(thumb_values["limits_rad"], f"{where}.limits_rad")
    thumb_values["abduction_limits_rad"] = _pairs([thumb_values["abduction_limits_rad"]],
                                                  f"{where}.abduction_limits_rad")[0]
    try:
        thumb = ThumbSpec(**thumb_values)
        # The palm and the thumb take the palm's contact properties if given, else the fingers' (one
        # material: the rubber pads); the fingers take the template's.
        if isinstance(palm, dict) and palm.get("contact"):
            contact = ContactProperties(**palm["contact"])
        else:
            contact = ContactProperties(**template["contact"]) if template.get("contact") else None
        return HandSpec(
            model_name=model_name,
            title=str(_require(data, "title", source)),
            palm_size_m=_floats(_require(palm, "size_m", f"{source}: palm"), "palm.size_m"),
            total_mass_kg=float(_require(data, "total_mass_kg", source)),
            fingers=tuple(fingers),
            thumb=thumb,
            density_kg_per_m3=float(template.get("density_kg_per_m3", 1150.0)),
            contact=contact or ContactProperties(),
            sources={str(k): str(v) for k, v in (data.get("sources") or {}).items()},
        )
    except (TypeError, ValueError) as error:
        raise InputError(f"{source}: {error}") from None


def load_hand_spec(path: str | os.PathLike | None = None) -> HandSpec:
    """The `HandSpec` of a YAML file (default: ``models/hand.yaml``)."""
    path = Path(path) if path is not None else hand_spec_path()
    if not path.is_file():
        raise InputError(f"hand description not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise InputError(f"{path} is not valid YAML: {error}") from None
    return hand_spec_from_dict(data, source=str(path))


# -- writing the model ------------------------------------------------------------------------------

def _rpy_pose(xyz, rpy) -> str:
    """A pose: positions to 6 digits, angles exact (pi/2 to 6 digits tilts a frame by 4e-6 rad)."""
    return " ".join([*(_g(v) for v in xyz), *(repr(float(v)) for v in rpy)])


def _capsule_link(name: str, length: float, radius: float, width: float, mass: float, pose_x: float,
                  proximity: str, color: str) -> str:
    capsule = f"<geometry><capsule><radius>{_g(radius)}</radius><length>{_g(length)}</length></capsule></geometry>"
    pose = f"<pose>{_g(length / 2)} 0 0 0 1.5707963267948966 0</pose>"
    return "".join([
        f'      <link name="{name}">\n',
        f'        <pose>{_g(pose_x)} 0 0 0 0 0</pose>\n',
        _inertial(mass, (length / 2, 0.0), (length, 2 * radius, width), "        "),
        f'        <collision name="{name}_collision">\n',
        f'          {pose}\n',
        f'          {capsule}\n',
        proximity,
        '        </collision>\n',
        f'        <visual name="{name}_visual">\n',
        f'          {pose}\n',
        f'          {capsule}\n',
        f'          <material><diffuse>{color}</diffuse></material>\n',
        '        </visual>\n',
        '      </link>\n',
    ])


def _revolute(name: str, parent: str, child: str, axis: str, limits, damping: float, reference: float,
              stiffness: float) -> str:
    return "".join([
        f'      <joint name="{name}" type="revolute">\n',
        f'        <parent>{parent}</parent>\n',
        f'        <child>{child}</child>\n',
        '        <axis>\n',
        f'          <xyz>{axis}</xyz>\n',
        f'          <limit><lower>{_g(limits[0])}</lower><upper>{_g(limits[1])}</upper></limit>\n',
        '          <dynamics>\n',
        f'            <damping>{_g(damping)}</damping>\n',
        f'            <spring_reference>{_g(reference)}</spring_reference>\n',
        f'            <spring_stiffness>{_g(stiffness)}</spring_stiffness>\n',
        '          </dynamics>\n',
        '        </axis>\n',
        '      </joint>\n',
    ])


def _thumb_xml(spec: HandSpec) -> str:
    thumb = spec.thumb
    proximity = _proximity(spec.contact, "          ")
    masses = thumb.link_masses_kg(spec.density_kg_per_m3)
    tiny = THUMB_CMC_MASS_kg
    parts = [
        f'    <model name="{THUMB}">\n',
        f'      <pose relative_to="palm">{_rpy_pose(thumb.base_m, thumb.base_rpy_rad)}</pose>\n',
        '      <frame name="thumb_base"/>\n',
        '      <link name="base">\n',
        _inertial(tiny / 2, (0.0, 0.0), (0.01, 0.01, 0.01), "        "),
        '      </link>\n',
        '      <link name="cmc">\n',
        _inertial(tiny / 2, (0.0, 0.0), (0.01, 0.01, 0.01), "        "),
        '      </link>\n',
        _revolute("abduction", "base", "cmc", "1 0 0", thumb.abduction_limits_rad, thumb.damping_Nms_per_rad,
                  thumb.abduction_rad, thumb.servo_stiffness_Nm_per_rad),
    ]
    x = 0.0
    colors = ("0.85 0.55 0.35 1", "0.45 0.65 0.85 1", "0.55 0.8 0.5 1")
    for i, length in enumerate(thumb.link_lengths_m):
        parts.append(_capsule_link(f"link_{i + 1}", length, thumb.surface_offset_m, thumb.link_width_m,
                                   float(masses[i]), x, proximity, colors[i]))
        parts.append(_revolute(f"joint_{i + 1}", "cmc" if i == 0 else f"link_{i}", f"link_{i + 1}", "0 0 1",
                               thumb.limits_rad[i], thumb.damping_Nms_per_rad, thumb.spring_reference_rad[i],
                               thumb.stiffness_Nm_per_rad[i]))
        x += length
    members = "".join(f"        <drake:member>{m}</drake:member>\n"
                      for m in ("base", "cmc", "link_1", "link_2", "link_3"))
    parts += [
        '      <frame name="tip" attached_to="link_3">\n',
        f'        <pose relative_to="link_3">{_g(thumb.link_lengths_m[-1])} 0 0 0 0 0</pose>\n',
        '      </frame>\n',
        '      <drake:collision_filter_group name="thumb_links">\n',
        members,
        '        <drake:ignored_collision_filter_group>thumb_links</drake:ignored_collision_filter_group>\n',
        '      </drake:collision_filter_group>\n',
        '    </model>\n',
    ]
    return "".join(parts)


def _opening_comment(spec: HandSpec) -> str:
    L, W, H = (1e3 * v for v in spec.palm_size_m)
    fingers = "; ".join(f"{f.name} {'/'.join(f'{1e3 * v:g}' for v in f.phalanx_lengths_m)} mm at y = "
                        f"{1e3 * f.y_m:g} mm" for f in spec.fingers)
    t = spec.thumb
    return f"""<!--
  {spec.title}
  Generated by tools/make_hand_model.py from models/hand.yaml
  (drake_hand.physics.hand_spec); do not edit by hand: edit the description and regenerate.

  Units: SI (metres, kilograms, seconds, radians, newton-metres).

  Palm frame (the palm body's frame): origin at the centre of the palmar face, x toward
    the fingers, z out of the palm, y = z cross x toward the little finger (a right
    hand: the thumb is at -y). The palm box is {L:g} x {W:g} x {H:g} mm, z in [-{H:g}, 0] mm.
  Every digit is a nested model (its own model instance hand::NAME) welded to the palm
    by the fixed joint NAME_mount; the model does not weld itself to the world.
  Fingers (proximal/middle/distal): {fingers}. Each is the
    finger model of drake_hand.physics.finger_spec (frames, joints, springs and
    capsules as in models/finger.sdf), its finger_base at the palm's distal edge with
    finger x = palm x, finger y = palm z (flexion toward the palm), its palmar face
    flush with the palm's; its base link "knuckle" has no collision.
  Thumb: base frame thumb_base at {_rpy_pose(t.base_m, t.base_rpy_rad)} (xyz m, rpy rad) in the palm
    frame; joint "abduction" (CMC abduction/adduction) about thumb_base x, held by the
    abduction actuator (a servo: its spring_stiffness is the servo stiffness, its
    spring_reference the commanded angle); joint_1 (CMC flexion), joint_2 (MCP),
    joint_3 (IP) about +z of their links, flexion positive, springs at their rest
    angles; links metacarpal/proximal/distal = link_1..3, capsules of radius
    {1e3 * t.surface_offset_m:g} mm.
  Collision filter groups remove contact inside each digit and between a digit and the
    palm (the solvers model only hand-object contact); digits may touch each other.
  Tendon routing, phalanges and contact surfaces live in hand.tendons.yaml beside
    this file; models/README.md gives the sources of every number.
  Mass: {spec.total_mass_kg:g} kg in all; the palm (motors included) {spec.palm_mass_kg:.4g} kg.
-->
"""


def hand_sdf(spec: HandSpec) -> str:
    """The SDF text of the hand."""
    L, W, H = spec.palm_size_m
    proximity = _proximity(spec.contact, "        ")
    box = f"<geometry><box><size>{_g(L)} {_g(W)} {_g(H)}</size></box></geometry>"
    parts = [
        '<?xml version="1.0"?>\n',
        _opening_comment(spec),
        '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n',
        f'  <model name="{spec.model_name}">\n',
        '    <link name="palm">\n',
        f"      <inertial>\n        <pose>0 0 {_g(-H / 2)} 0 0 0</pose>\n"
        f"        <mass>{spec.palm_mass_kg:.5e}</mass>\n"
        f"        <inertia><ixx>{spec.palm_mass_kg * (W**2 + H**2) / 12:.5e}</ixx>"
        f"<iyy>{spec.palm_mass_kg * (L**2 + H**2) / 12:.5e}</iyy>"
        f"<izz>{spec.palm_mass_kg * (L**2 + W**2) / 12:.5e}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>\n"
        "      </inertial>\n",
        '      <collision name="palm_collision">\n',
        f'        <pose>0 0 {_g(-H / 2)} 0 0 0</pose>\n',
        f'        {box}\n',
        proximity,
        '      </collision>\n',
        '      <visual name="palm_visual">\n',
        f'        <pose>0 0 {_g(-H / 2)} 0 0 0</pose>\n',
        f'        {box}\n',
        '        <material><diffuse>0.35 0.35 0.4 1</diffuse></material>\n',
        '      </visual>\n',
        '    </link>\n',
    ]
    for finger in spec.fingers:
        pose = f'<pose relative_to="palm">{_rpy_pose(spec.finger_base_m(finger), (math.pi / 2, 0, 0))}</pose>'
        parts.append(finger_model_xml(finger.spec, name=finger.name, base_link="knuckle", base_collision=False,
                                      pose=pose, indent="    "))
        parts += [f'    <joint name="{finger.name}_mount" type="fixed">\n',
                  '      <parent>palm</parent>\n',
                  f'      <child>{finger.name}::knuckle</child>\n',
                  '    </joint>\n']
    parts.append(_thumb_xml(spec))
    parts += [f'    <joint name="{THUMB}_mount" type="fixed">\n',
              '      <parent>palm</parent>\n',
              f'      <child>{THUMB}::base</child>\n',
              '    </joint>\n']
    # Each digit's links against the palm: the palm joins every digit's filter group.
    parts.append('    <drake:collision_filter_group name="palm_and_digits">\n')
    parts.append('      <drake:member>palm</drake:member>\n')
    for finger in spec.fingers:
        parts += [f'      <drake:member>{finger.name}::link_{i}</drake:member>\n'
                  for i in range(1, finger.spec.num_links + 1)]
    parts += [f'      <drake:member>{THUMB}::link_{i}</drake:member>\n' for i in (1, 2, 3)]
    parts += ['      <drake:ignored_collision_filter_group>palm_only</drake:ignored_collision_filter_group>\n',
              '    </drake:collision_filter_group>\n',
              '    <drake:collision_filter_group name="palm_only">\n',
              '      <drake:member>palm</drake:member>\n',
              '    </drake:collision_filter_group>\n',
              '  </model>\n', '</sdf>\n']
    return "".join(parts)


def hand_companion(spec: HandSpec, sdf_name: str) -> str:
    """The companion YAML (per digit: tendon, pulley radii, phalanges, surfaces; palm box; servo)."""
    L, W, H = spec.palm_size_m
    lines = [
        f"# Companion data of {sdf_name} that SDF cannot hold: per digit its tendon routing,",
        "# phalanges and contact surfaces; the palm box; the thumb's abduction servo.",
        "# Read by drake_hand.physics.hand_model.load_hand. Generated with the SDF by",
        "# tools/make_hand_model.py from models/hand.yaml: do not edit by hand. Units SI.",
        "palm:",
        "  body: palm",
        "  # The palm's collision box in the palm frame.",
        f"  box_m: {{x: [{_g(-L / 2)}, {_g(L / 2)}], y: [{_g(-W / 2)}, {_g(W / 2)}], z: [{_g(-H)}, 0.0]}}",
        f"total_mass_kg: {_g(spec.total_mass_kg)}",
        "digits:",
    ]
    for finger in spec.fingers:
        s = finger.spec
        lines += [f"  - name: {finger.name}", f"    tendon: {finger.name}_flexor", "    joints:"]
        lines += [f"      - {{name: joint_{i + 1}, pulley_radius_m: {_g(r)}, elastic: {str(e).lower()}}}"
                  for i, (r, e) in enumerate(zip(s.pulley_radii_m, s.elastic))]
        lines += ["    links:"]
        lines += [f"      - {{name: link_{i + 1}, contact_surface_offset_m: {_g(s.surface_offset_m)}}}"
                  for i in range(s.num_links)]
        lines += ["    tip_frame: tip", "    phalanges:"]
        lines += [f"      {name}: [{', '.join(str(m) for m in members)}]" for name, members in s.phalanges.items()]
    t = spec.thumb
    lines += [f"  - name: {THUMB}", f"    tendon: {THUMB}_flexor", "    joints:"]
    lines += [f"      - {{name: joint_{i + 1}, pulley_radius_m: {_g(r)}, elastic: true}}"
              for i, r in enumerate(t.pulley_radii_m)]
    lines += ["    links:"]
    lines += [f"      - {{name: link_{i + 1}, contact_surface_offset_m: {_g(t.surface_offset_m)}}}" for i in range(3)]
    lines += ["    tip_frame: tip", "    phalanges:", "      metacarpal: [1]", "      proximal: [2]",
              "      distal: [3]",
              "    # The abduction actuator: a position servo (the SDF spring of this joint).",
              "    servos:", "      - {joint: abduction}"]
    return "\n".join(lines) + "\n"


def write_hand_model(spec: HandSpec, sdf_path: str | os.PathLike) -> tuple[Path, Path]:
    """Writes ``<stem>.sdf`` and ``<stem>.tendons.yaml`` of the hand (atomically); returns both."""
    return write_model(sdf_path, hand_sdf(spec), lambda name: hand_companion(spec, name))
