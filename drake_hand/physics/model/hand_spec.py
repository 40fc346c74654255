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
palm box, the servo), read by `drake_hand.physics.model.hand.load_hand`.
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

import copy
import dataclasses
import hashlib
import math
import os
import tempfile
import typing
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pydrake.multibody.tree import SpatialInertia

from drake_hand.errors import InputError, ModelError
from drake_hand.physics.model.finger import Finger, load_finger, models_directory, read_yaml, resolve_model_path
from drake_hand.physics.model.finger_spec import (
    ContactProperties,
    ContactSchema,
    FingerSpec,
    FingerSpecSchema,
    _g,
    _inertial,
    _pairs,
    _proximity,
    finger_model_xml,
    load_typed,
    spec_from_dict,
    write_model,
    yaml_schema,
)

HAND_SPEC_FILE = "hand.yaml"
FINGER_NAMES = ("index", "middle", "ring", "little")
THUMB = "thumb"
DRAKE_NS = "http://drake.mit.edu"


def hand_spec_path() -> Path:
    """``models/hand.yaml``, the shipped hand description."""
    return models_directory() / HAND_SPEC_FILE


@dataclasses.dataclass(frozen=True, eq=False)
class ModelFinger:
    """A finger of the hand built from its own finger model (an SDF with its companion file, e.g. the
    default ``package://drake_hand/finger.sdf``, the calibrated ``package://drake_hand/finger_article.sdf``
    or a user's): its links, joints, springs, limits, damping, inertias and contact properties are the
    model's, copied into the hand's SDF; its base link (the finger's palm) becomes the hand's knuckle
    (no collision, `KNUCKLE_MASS_kg`), welded to the palm as the template's fingers are.

    Args:
        model: the finger's SDF (URL or path).
        finger: its `Finger` record (`drake_hand.physics.model.finger.load_finger`).
        element: its ``<model>`` element, the base link renamed ``knuckle``.
    """

    model: str
    finger: Finger
    element: ET.Element

    @property
    def num_links(self) -> int:
        return self.finger.num_links

    @property
    def link_lengths_m(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.finger.link_lengths_m)

    @property
    def pulley_radii_m(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.finger.pulley_radii_m)

    @property
    def elastic(self) -> tuple[bool, ...]:
        return tuple(bool(v) for v in self.finger.elastic)

    @property
    def phalanges(self) -> dict[str, tuple[int, ...]]:
        return dict(self.finger.phalanges)

    @property
    def contact_surface_offsets_m(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.finger.contact_surface_offset_m)

    @property
    def surface_offset_m(self) -> float:
        """The finger's largest half-thickness (its spacing on the palm)."""
        return max(self.contact_surface_offsets_m)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self.finger.joint_names)

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(self.finger.link_names)

    @property
    def tip_frame(self) -> str:
        return self.finger.tip_frame or "tip"

    @property
    def palm_mass_kg(self) -> float:
        """Its base link's mass: the knuckle's."""
        return KNUCKLE_MASS_kg

    def link_masses_kg(self) -> np.ndarray:
        if self.finger.link_masses_kg is None:
            raise ModelError(f"{self.model}: its links have no masses")
        return np.asarray(self.finger.link_masses_kg, dtype=float)

    def model_xml(self, name: str, pose: str, indent: str) -> str:
        """The finger's ``<model>`` as digit ``name`` at ``pose`` (a ``<pose>`` text), indented by ``indent``."""
        element = copy.deepcopy(self.element)
        element.attrib = {"name": name}
        element.insert(0, ET.fromstring(pose))
        ET.indent(element, space="  ")
        text = ET.tostring(element, encoding="unicode")
        return "".join(indent + line + "\n" for line in text.splitlines())


def model_finger(model: str) -> ModelFinger:
    """The `ModelFinger` of a finger SDF (URL or path) with its companion file; `InputError` if unreadable."""
    finger = load_finger(model)
    path = resolve_model_path(model)
    ET.register_namespace("drake", DRAKE_NS)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise InputError(f"the finger model {model} is not readable SDF: {error}") from None
    models = root.findall("model")
    if len(models) != 1:
        raise InputError(f"the finger model {model} must hold one <model> (a finger), it has {len(models)}")
    element = models[0]
    first = next((joint for joint in element.findall("joint")
                  if (joint.findtext("child") or "").strip() == finger.link_names[0]), None)
    if first is None or not (first.findtext("parent") or "").strip():
        raise InputError(f"the finger model {model}: no joint from a base link to {finger.link_names[0]}")
    base = first.findtext("parent").strip()
    member = f"{{{DRAKE_NS}}}member"
    for node in element.iter():
        if node.tag in ("parent", "child", member) and (node.text or "").strip() == base:
            node.text = "knuckle"
        for attribute in ("attached_to", "relative_to"):
            if node.get(attribute) == base:
                node.set(attribute, "knuckle")
    link = next(node for node in element.findall("link") if node.get("name") == base)
    link.set("name", "knuckle")
    for child in list(link):
        if child.tag in ("collision", "visual", "inertial"):
            link.remove(child)
    link.append(ET.fromstring(_inertial(KNUCKLE_MASS_kg, (0.0, 0.0), (0.01, 0.01, 0.01), "")))
    for pose in element.findall("pose"):
        element.remove(pose)
    return ModelFinger(model=model, finger=finger, element=element)


@dataclasses.dataclass(frozen=True)
class FingerPlacement:
    """One finger of the hand: its design (a `FingerSpec` from the template, or a `ModelFinger` of its own
    model) and where its base sits on the palm."""

    name: str
    spec: FingerSpec | ModelFinger
    y_m: float

    @property
    def model(self) -> str | None:
        """The finger model it was built from (None: the template)."""
        return self.spec.model if isinstance(self.spec, ModelFinger) else None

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
        return (self.palm_size_m[0] / 2, finger.y_m, -finger.spec.contact_surface_offsets_m[0])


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

@yaml_schema
class PalmSchema:
    """``palm`` of the hand description."""

    size_m: typing.Optional[list[float]] = None
    contact: typing.Optional[ContactSchema] = None


@yaml_schema
class FingerEntrySchema:
    """One entry of ``fingers``: its name and base position; its phalanx lengths (with the template) or
    its own finger ``model`` (an SDF URL or path; its lengths are the model's)."""

    name: typing.Optional[str] = None
    y_m: typing.Optional[float] = None
    phalanx_lengths_m: typing.Optional[list[float]] = None
    model: typing.Optional[str] = None
    sources: dict[str, str] = dataclasses.field(default_factory=dict)


@yaml_schema
class ThumbSchema:
    """``thumb``: `ThumbSpec`'s fields (its placement ``base_m``/``base_rpy_rad``, its rest angles
    ``spring_reference_rad`` and ``abduction_rad``)."""

    base_m: typing.Optional[list[float]] = None
    base_rpy_rad: typing.Optional[list[float]] = None
    link_lengths_m: typing.Optional[list[float]] = None
    pulley_radii_m: typing.Optional[list[float]] = None
    stiffness_Nm_per_rad: typing.Optional[list[float]] = None
    spring_reference_rad: typing.Optional[list[float]] = None
    limits_rad: typing.Optional[list[list[float]]] = None
    abduction_rad: typing.Optional[float] = None
    abduction_limits_rad: typing.Optional[list[float]] = None
    servo_stiffness_Nm_per_rad: typing.Optional[float] = None
    surface_offset_m: typing.Optional[float] = None
    link_width_m: typing.Optional[float] = None
    damping_Nms_per_rad: typing.Optional[float] = None


@yaml_schema
class HandSchema:
    """The hand description (``models/hand.yaml``)."""

    model_name: typing.Optional[str] = None
    title: typing.Optional[str] = None
    palm: typing.Optional[PalmSchema] = None
    total_mass_kg: typing.Optional[float] = None
    finger_template: typing.Optional[FingerSpecSchema] = None
    fingers: typing.Optional[list[FingerEntrySchema]] = None
    thumb: typing.Optional[ThumbSchema] = None
    sources: dict[str, str] = dataclasses.field(default_factory=dict)


def _given(typed) -> dict:
    """The fields of a loaded schema that the YAML gave (not None), nested schemas as plain mappings."""
    values = {}
    for field in dataclasses.fields(typed):
        value = getattr(typed, field.name)
        if value is not None:
            values[field.name] = dataclasses.asdict(value) if dataclasses.is_dataclass(value) else value
    return values


def _split_lengths(lengths: tuple[float, ...], sizes: tuple[int, ...], name: str) -> tuple[float, ...]:
    """Link lengths of a finger: each phalanx split equally into the template's number of links."""
    if len(lengths) != len(sizes):
        raise InputError(f"finger {name}: phalanx_lengths_m needs {len(sizes)} values (one per phalanx), "
                         f"got {len(lengths)}")
    return tuple(length / size for length, size in zip(lengths, sizes) for _ in range(size))


def _missing(values: dict, keys, where: str) -> None:
    for key in keys:
        if key not in values:
            raise InputError(f"{where}: missing '{key}'")


def hand_spec_from_dict(data: dict, *, source: str = "hand description") -> HandSpec:
    """A `HandSpec` from the mapping of ``models/hand.yaml`` (see that file for the keys), read against
    `HandSchema` by pydrake's ``yaml_load_typed``; one-line `InputError`s naming the bad or missing key."""
    typed = load_typed(HandSchema, data, source)
    top = _given(typed)
    _missing(top, ("model_name", "title", "palm", "total_mass_kg", "fingers", "thumb"), source)
    palm = _given(typed.palm)
    _missing(palm, ("size_m",), f"{source}: palm")
    if not typed.fingers:
        raise InputError(f"{source}: 'fingers' must be a list of finger entries")
    model_name = typed.model_name
    template = _given(typed.finger_template) if typed.finger_template is not None else None
    if template is not None:
        extra = sorted(set(template) & {"model_name", "title", "link_lengths_m"})
        if extra:
            raise InputError(f"{source}: finger_template.{extra[0]} comes from each finger entry: drop it")
        if "phalanx_sizes" not in template:
            raise InputError(f"{source}: finger_template: missing 'phalanx_sizes'")
    fingers = []
    for index, entry_typed in enumerate(typed.fingers):
        where = f"{source}: fingers[{index}]"
        entry = _given(entry_typed)
        _missing(entry, ("name", "y_m"), where)
        name = entry["name"]
        if entry.get("model"):
            if "phalanx_lengths_m" in entry:
                raise InputError(f"{where} ({name}): a finger with its own model takes its lengths from it: "
                                 "drop phalanx_lengths_m")
            design = model_finger(entry["model"])
        else:
            _missing(entry, ("phalanx_lengths_m",), f"{where} ({name})")
            if template is None:
                raise InputError(f"{where} ({name}): no 'model' and no finger_template to build it from")
            sizes = tuple(template["phalanx_sizes"])
            lengths = _split_lengths(tuple(entry["phalanx_lengths_m"]), sizes, name)
            values = {"palm_mass_kg": KNUCKLE_MASS_kg, **template, "model_name": f"{model_name}_{name}",
                      "link_lengths_m": list(lengths), "title": f"{name} finger of the drake_hand hand",
                      "sources": entry.get("sources") or {}}
            try:
                design = spec_from_dict(values, source=f"{where} ({name}) with the finger template")
            except ModelError as error:
                raise ModelError(f"{where} ({name}): {error}") from None
        fingers.append(FingerPlacement(name=name, spec=design, y_m=float(entry["y_m"])))
    where = f"{source}: thumb"
    thumb_values = _given(typed.thumb)
    required = [field.name for field in dataclasses.fields(ThumbSpec) if field.default is dataclasses.MISSING]
    _missing(thumb_values, required, where)
    for key in ("base_m", "base_rpy_rad", "link_lengths_m", "pulley_radii_m", "stiffness_Nm_per_rad",
                "spring_reference_rad"):
        thumb_values[key] = tuple(thumb_values[key])
    thumb_values["limits_rad"] = _pairs(thumb_values["limits_rad"], f"{where}.limits_rad")
    thumb_values["abduction_limits_rad"] = _pairs([thumb_values["abduction_limits_rad"]],
                                                  f"{where}.abduction_limits_rad")[0]
    thumb = ThumbSpec(**thumb_values)
    # The palm and the thumb take the palm's contact properties if given, else the fingers' (one
    # material: the rubber pads); the fingers take the template's.
    if palm.get("contact"):
        contact = ContactProperties(**palm["contact"])
    elif template is not None and template.get("contact"):
        contact = ContactProperties(**template["contact"])
    else:
        contact = ContactProperties()
    return HandSpec(
        model_name=model_name, title=typed.title, palm_size_m=tuple(palm["size_m"]),
        total_mass_kg=float(typed.total_mass_kg), fingers=tuple(fingers), thumb=thumb,
        density_kg_per_m3=float((template or {}).get("density_kg_per_m3", 1150.0)), contact=contact,
        sources=dict(typed.sources))


def load_hand_spec(path: str | os.PathLike | None = None) -> HandSpec:
    """The `HandSpec` of a YAML file (default: ``models/hand.yaml``)."""
    path = Path(path) if path is not None else hand_spec_path()
    return hand_spec_from_dict(read_yaml(path, f"hand description not found: {path}"), source=str(path))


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
  (drake_hand.physics.model.hand_spec); do not edit by hand: edit the description and regenerate.

  Units: SI (metres, kilograms, seconds, radians, newton-metres).

  Palm frame (the palm body's frame): origin at the centre of the palmar face, x toward
    the fingers, z out of the palm, y = z cross x toward the little finger (a right
    hand: the thumb is at -y). The palm box is {L:g} x {W:g} x {H:g} mm, z in [-{H:g}, 0] mm.
  Every digit is a nested model (its own model instance hand::NAME) welded to the palm
    by the fixed joint NAME_mount; the model does not weld itself to the world.
  Fingers (proximal/middle/distal): {fingers}. Each is the
    finger model of drake_hand.physics.model.finger_spec (frames, joints, springs and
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
    # The palm: a solid box (motors included) about its centre, Drake's formula.
    palm_I = SpatialInertia.SolidBoxWithMass(spec.palm_mass_kg, L, W, H).CalcRotationalInertia().get_moments()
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
        f"        <inertia><ixx>{palm_I[0]:.5e}</ixx><iyy>{palm_I[1]:.5e}</iyy>"
        f"<izz>{palm_I[2]:.5e}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>\n"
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
        if isinstance(finger.spec, ModelFinger):
            parts.append(finger.spec.model_xml(finger.name, pose, "    "))
        else:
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
        parts += [f'      <drake:member>{finger.name}::{link}</drake:member>\n' for link in finger.spec.link_names]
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
        "# Read by drake_hand.physics.model.hand.load_hand. Generated with the SDF by",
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
        lines += [f"  - name: {finger.name}", f"    tendon: {finger.name}_flexor"]
        if finger.model:
            lines += [f"    finger_model: '{finger.model}'"]
        lines += ["    joints:"]
        lines += [f"      - {{name: {j}, pulley_radius_m: {_g(r)}, elastic: {str(e).lower()}}}"
                  for j, r, e in zip(s.joint_names, s.pulley_radii_m, s.elastic)]
        lines += ["    links:"]
        lines += [f"      - {{name: {link}, contact_surface_offset_m: {_g(d)}}}"
                  for link, d in zip(s.link_names, s.contact_surface_offsets_m)]
        lines += [f"    tip_frame: {s.tip_frame}", "    phalanges:"]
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


def with_finger_model(spec: HandSpec, model: str) -> HandSpec:
    """``spec`` with every finger (not the thumb) built from the finger model ``model`` (`ModelFinger`), each
    at its own base position."""
    design = model_finger(model)
    return dataclasses.replace(spec, fingers=tuple(dataclasses.replace(finger, spec=design)
                                                   for finger in spec.fingers))


def built_hand_model(spec: HandSpec) -> str:
    """The path of the hand SDF generated from ``spec``, written once into a folder named by its content under
    the system's temporary folder (so that worker processes load the same file)."""
    text = hand_sdf(spec)
    digest = hashlib.sha256((text + hand_companion(spec, "hand.sdf")).encode()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / "drake_hand_hands" / digest
    path = folder / "hand.sdf"
    if not path.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        write_hand_model(spec, path)
    return str(path)
