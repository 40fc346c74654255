"""Finger models generated from a typed spec: the SDF and its companion YAML.

A `FingerSpec` holds the numbers that define a planar tendon-driven finger of the
kind `models/finger.sdf` describes: link lengths grouped into
phalanges, pulley radii, the stiffness of the elastic hinges, the
pseudo-rigid-body (PRB) beam of the flexible segments, damping, link section,
density, palm box, joint limits and contact properties. `write_finger_model`
turns it into ``<stem>.sdf`` and ``<stem>.tendons.yaml`` with the structure of
``models/finger.sdf`` (opening comment of frames and units, capsule links,
``drake:proximity_properties``, one collision filter group, joint limits, no
weld to the world, a ``tip`` frame), so `drake_hand.physics.model.finger.load_finger`
reads it like the default finger.

Derived numbers:

* PRB stiffness (Howell): K = gamma K_Theta E I / L with I = b h^3 / 12 of the
  flexible segment (width b, thickness h, Young's modulus E) and L the mean
  length of the two links the PRB joint connects;
* link i is a capsule of radius d (the palmar surface offset: link thickness
  2 d) around x_i in [0, l_i];
* masses and inertias are those of a solid box l_i x 2d x width of the given
  density, about the box centre (mid-link, on the axis).

Specs live in YAML (`load_spec`, keys = the field names); ``tools/make_finger_model.py``
regenerates a model from its spec. The YAML is read by pydrake's ``yaml_load_typed`` against a
dataclass schema (`FingerSpecSchema`; `load_typed` turns its errors into one line that names
the bad key), then checked by `FingerSpec`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import typing
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.tree import SpatialInertia

from drake_hand.errors import InputError, ModelError
from drake_hand.output import write_text_atomic
from drake_hand.physics.model.finger import companion_path, read_yaml

PHALANX_ORDER = ("proximal", "middle", "distal")


@dataclasses.dataclass(frozen=True)
class PrbBeam:
    """The flexible segment behind the PRB joints (Howell's pseudo-rigid-body model).

    Args:
        gamma: characteristic radius factor (0.85 for an end-loaded cantilever).
        K_theta: stiffness coefficient (2.65).
        youngs_modulus_Pa: E of the segment's material.
        width_m: b, the segment's width (along z).
        thickness_m: h, its thickness in the bending plane (along y).
    """

    gamma: float = 0.85
    K_theta: float = 2.65
    youngs_modulus_Pa: float = 4.3e6
    width_m: float = 0.016
    thickness_m: float = 0.008

    @property
    def second_moment_m4(self) -> float:
        return self.width_m * self.thickness_m**3 / 12

    def stiffness_Nm_per_rad(self, span_m: float) -> float:
        """K = gamma K_Theta E I / L of a segment of length ``span_m``."""
        return self.gamma * self.K_theta * self.youngs_modulus_Pa * self.second_moment_m4 / span_m


@dataclasses.dataclass(frozen=True)
class ContactProperties:
    """The ``drake:proximity_properties`` of every collision geometry (SI)."""

    point_stiffness_N_per_m: float = 2e6
    hunt_crossley_dissipation_s_per_m: float = 50.0
    relaxation_time_s: float = 0.1
    mu: float = 0.0


@dataclasses.dataclass(frozen=True)
class FingerSpec:
    """Everything that defines a generated finger model.

    Args:
        model_name: the SDF model name.
        title: one line opening the SDF comment (what this finger is).
        link_lengths_m: l_1..l_n (m).
        phalanx_sizes: links per phalanx, proximal first (sum n); each phalanx starts at an
            elastic hinge, the other joints are PRB joints.
        pulley_radii_m: r_1..r_n, the tendon moment arms (m); each < surface_offset_m.
        hinge_stiffness_Nm_per_rad: k of each elastic hinge, proximal first.
        hinge_limits_rad: (lower, upper) of each elastic hinge, proximal first.
        prb_beam: the flexible segment that gives the PRB stiffnesses.
        prb_limit_rad: the symmetric guard on the PRB joints.
        hinge_damping_Nms_per_rad, prb_damping_Nms_per_rad: joint damping.
        surface_offset_m: d, link axis to palmar face; the capsule radius (thickness 2 d).
        link_width_m: the section width along z (mass and inertia only).
        density_kg_per_m3: of the links' solid boxes.
        palm_size_m: (x, y, z) of the palm box; it spans x in [-size_x, 0] and ends flush
            with the palmar faces at y = surface_offset_m.
        palm_mass_kg: the palm's mass.
        contact: proximity properties of every collision.
        sources: quantity -> where its number comes from (written into the companion file).
    """

    model_name: str
    title: str
    link_lengths_m: tuple[float, ...]
    phalanx_sizes: tuple[int, ...]
    pulley_radii_m: tuple[float, ...]
    hinge_stiffness_Nm_per_rad: tuple[float, ...]
    hinge_limits_rad: tuple[tuple[float, float], ...]
    prb_beam: PrbBeam = PrbBeam()
    prb_limit_rad: float = 2.2
    hinge_damping_Nms_per_rad: float = 2e-4
    prb_damping_Nms_per_rad: float = 1e-3
    surface_offset_m: float = 0.004
    link_width_m: float = 0.016
    density_kg_per_m3: float = 1150.0
    palm_size_m: tuple[float, float, float] = (0.024, 0.012, 0.016)
    palm_mass_kg: float = 0.01
    contact: ContactProperties = ContactProperties()
    sources: dict[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.link_lengths_m)
        phalanges = len(self.phalanx_sizes)
        if n < 1 or sum(self.phalanx_sizes) != n or any(size < 1 for size in self.phalanx_sizes):
            raise ModelError(f"phalanx_sizes {self.phalanx_sizes} must be >= 1 each and add up to {n} links")
        if len(self.pulley_radii_m) != n:
            raise ModelError(f"need {n} pulley radii, got {len(self.pulley_radii_m)}")
        if len(self.hinge_stiffness_Nm_per_rad) != phalanges or len(self.hinge_limits_rad) != phalanges:
            raise ModelError(f"need one hinge stiffness and one limit pair per phalanx ({phalanges})")
        positive = {"link length": self.link_lengths_m, "pulley radius": self.pulley_radii_m,
                    "hinge stiffness": self.hinge_stiffness_Nm_per_rad,
                    "surface offset": (self.surface_offset_m,), "link width": (self.link_width_m,),
                    "density": (self.density_kg_per_m3,), "palm size": self.palm_size_m,
                    "palm mass": (self.palm_mass_kg,), "PRB guard": (self.prb_limit_rad,),
                    "PRB beam": (self.prb_beam.gamma, self.prb_beam.K_theta, self.prb_beam.youngs_modulus_Pa,
                                 self.prb_beam.width_m, self.prb_beam.thickness_m)}
        for what, values in positive.items():
            if not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in values):
                raise ModelError(f"every {what} must be a finite number > 0, got {values}")
        for what, value in (("hinge damping", self.hinge_damping_Nms_per_rad),
                            ("PRB damping", self.prb_damping_Nms_per_rad)):
            if not math.isfinite(value) or value < 0:
                raise ModelError(f"{what} must be finite and >= 0, got {value}")
        for lower, upper in self.hinge_limits_rad:
            if not lower < 0 < upper:
                raise ModelError(f"hinge limits ({lower}, {upper}) must enclose the straight finger (0 rad)")
        wide = [i + 1 for i, r in enumerate(self.pulley_radii_m) if r >= self.surface_offset_m]
        if wide:
            raise ModelError(f"pulley radii of joints {wide} reach the palmar face ({self.surface_offset_m} m): "
                             "a moment arm must lie inside the finger's thickness")

    # -- derived numbers ----------------------------------------------------------------------

    @property
    def num_links(self) -> int:
        return len(self.link_lengths_m)

    @property
    def phalanges(self) -> dict[str, tuple[int, ...]]:
        names = PHALANX_ORDER if len(self.phalanx_sizes) <= 3 else \
            tuple(f"phalanx_{p + 1}" for p in range(len(self.phalanx_sizes)))
        groups, first = {}, 1
        for name, size in zip(names, self.phalanx_sizes):
            groups[name] = tuple(range(first, first + size))
            first += size
        return groups

    @property
    def elastic(self) -> tuple[bool, ...]:
        firsts = {members[0] for members in self.phalanges.values()}
        return tuple(i + 1 in firsts for i in range(self.num_links))

    @property
    def stiffness_Nm_per_rad(self) -> tuple[float, ...]:
        """k_i of every joint: the hinge's, or the PRB beam over the two links it connects."""
        hinges = iter(self.hinge_stiffness_Nm_per_rad)
        values = []
        for i, elastic in enumerate(self.elastic):
            if elastic:
                values.append(float(next(hinges)))
            else:
                span = 0.5 * (self.link_lengths_m[i - 1] + self.link_lengths_m[i])
                values.append(self.prb_beam.stiffness_Nm_per_rad(span))
        return tuple(values)

    @property
    def limits_rad(self) -> tuple[tuple[float, float], ...]:
        hinges = iter(self.hinge_limits_rad)
        return tuple(tuple(next(hinges)) if elastic else (-self.prb_limit_rad, self.prb_limit_rad)
                     for elastic in self.elastic)

    @property
    def thickness_m(self) -> float:
        return 2.0 * self.surface_offset_m

    def link_masses_kg(self) -> np.ndarray:
        return self.density_kg_per_m3 * np.asarray(self.link_lengths_m) * self.thickness_m * self.link_width_m

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(f"joint_{i + 1}" for i in range(self.num_links))

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(f"link_{i + 1}" for i in range(self.num_links))

    @property
    def contact_surface_offsets_m(self) -> tuple[float, ...]:
        return (float(self.surface_offset_m),) * self.num_links

    tip_frame = "tip"

    def replace(self, **changes) -> FingerSpec:
        return dataclasses.replace(self, **changes)


# -- YAML ------------------------------------------------------------------------------------------

def yaml_schema(cls):
    """A dataclass schema for pydrake's ``yaml_load_typed``: ``cls`` as a (mutable) dataclass whose fields
    carry their types as objects (this module's annotations are strings, which the loader cannot read)."""
    cls = dataclasses.dataclass(cls)
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        field.type = hints[field.name]
    return cls


def _type_text(kind) -> str:
    """A schema type in words, for error messages."""
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin is typing.Union:
        return " or ".join(_type_text(a) for a in args if a is not type(None))
    if origin is list:
        if not args:
            return "a list"
        inner = _type_text(args[0])
        if inner.startswith("a list of "):
            return "a list of lists of " + inner.removeprefix("a list of ")
        return f"a list of {inner.removeprefix('a ')}s"
    if origin is dict:
        return "a mapping of names to texts"
    if dataclasses.is_dataclass(kind):
        return f"a mapping with keys {sorted(f.name for f in dataclasses.fields(kind))}"
    return {float: "a number", int: "a whole number", str: "a text", bool: "true or false"}.get(kind, str(kind))


def _dataclass_of(kind):
    """The dataclass inside ``kind`` (itself, or Optional[it]), else None."""
    if dataclasses.is_dataclass(kind):
        return kind
    for arg in typing.get_args(kind):
        if dataclasses.is_dataclass(arg):
            return arg
    return None


def _try_load(schema, data) -> Exception | None:
    try:
        yaml_load_typed(schema=schema, data=yaml.safe_dump(data))
    except (RuntimeError, TypeError, ValueError, AssertionError) as error:
        return error
    return None


def _locate(schema, data, path: str) -> str:
    """The one-line message of the first bad key of ``data`` under ``schema`` (``path`` names ``data``)."""
    if not isinstance(data, dict):
        return f"{path} must be {_type_text(schema)}, got {data!r}"
    fields = {field.name: field.type for field in dataclasses.fields(schema)}
    unknown = sorted(str(key) for key in set(data) - set(fields))
    if unknown:
        return f"{path}: unknown keys {unknown}; it takes {sorted(fields)}"
    for key, value in data.items():
        if _try_load(schema, {key: value}) is None:
            continue
        kind, where = fields[key], f"{path}.{key}"
        if typing.get_origin(kind) is typing.Union:  # Optional[X]: X
            kind = next(arg for arg in typing.get_args(kind) if arg is not type(None))
        inner = _dataclass_of(kind)
        if inner is not None and isinstance(value, dict):
            return _locate(inner, value, where)
        item = typing.get_args(kind)[0] if typing.get_origin(kind) is list else None
        if item is not None and dataclasses.is_dataclass(item) and isinstance(value, list):
            for index, entry in enumerate(value):
                if _try_load(item, entry if isinstance(entry, dict) else {"": entry}) is not None:
                    return _locate(item, entry, f"{where}[{index}]")
        return f"{where} must be {_type_text(kind)}, got {value!r}"
    return f"{path} could not be read"


def load_typed(schema, data, where: str):
    """``data`` (a mapping, as ``yaml.safe_load`` gives it) read into the dataclass ``schema`` by pydrake's
    ``yaml_load_typed``; an `InputError` with one line naming the bad key when it does not fit."""
    if not isinstance(data, dict):
        raise InputError(f"{where} must hold a mapping with keys {sorted(f.name for f in dataclasses.fields(schema))}")
    try:
        return yaml_load_typed(schema=schema, data=yaml.safe_dump(data))
    except (RuntimeError, TypeError, ValueError, AssertionError, yaml.YAMLError):
        raise InputError(_locate(schema, data, where)) from None


@yaml_schema
class ContactSchema:
    """``contact`` of a spec: `ContactProperties`' fields."""

    point_stiffness_N_per_m: float = ContactProperties.point_stiffness_N_per_m
    hunt_crossley_dissipation_s_per_m: float = ContactProperties.hunt_crossley_dissipation_s_per_m
    relaxation_time_s: float = ContactProperties.relaxation_time_s
    mu: float = ContactProperties.mu


@yaml_schema
class PrbBeamSchema:
    """``prb_beam`` of a spec: `PrbBeam`'s fields."""

    gamma: float = PrbBeam.gamma
    K_theta: float = PrbBeam.K_theta
    youngs_modulus_Pa: float = PrbBeam.youngs_modulus_Pa
    width_m: float = PrbBeam.width_m
    thickness_m: float = PrbBeam.thickness_m


@yaml_schema
class FingerSpecSchema:
    """The YAML of a `FingerSpec` (its field names); None: not given (the spec's default, or missing)."""

    model_name: typing.Optional[str] = None
    title: typing.Optional[str] = None
    link_lengths_m: typing.Optional[list[float]] = None
    phalanx_sizes: typing.Optional[list[int]] = None
    pulley_radii_m: typing.Optional[list[float]] = None
    hinge_stiffness_Nm_per_rad: typing.Optional[list[float]] = None
    hinge_limits_rad: typing.Optional[list[list[float]]] = None
    prb_beam: typing.Optional[PrbBeamSchema] = None
    prb_limit_rad: typing.Optional[float] = None
    hinge_damping_Nms_per_rad: typing.Optional[float] = None
    prb_damping_Nms_per_rad: typing.Optional[float] = None
    surface_offset_m: typing.Optional[float] = None
    link_width_m: typing.Optional[float] = None
    density_kg_per_m3: typing.Optional[float] = None
    palm_size_m: typing.Optional[list[float]] = None
    palm_mass_kg: typing.Optional[float] = None
    contact: typing.Optional[ContactSchema] = None
    sources: dict[str, str] = dataclasses.field(default_factory=dict)


def _pairs(values, what: str) -> tuple[tuple[float, float], ...]:
    if any(len(pair) != 2 for pair in values):
        raise InputError(f"{what} must be a list of [lower, upper] pairs, got {values!r}")
    return tuple((float(lower), float(upper)) for lower, upper in values)


def spec_from_dict(data: dict, *, source: str = "spec") -> FingerSpec:
    """A `FingerSpec` from a mapping with the field names as keys (nested beam and contact), read against
    `FingerSpecSchema`; one-line `InputError`s that name the bad or missing key."""
    typed = load_typed(FingerSpecSchema, data, source)
    values = {field.name: getattr(typed, field.name) for field in dataclasses.fields(FingerSpecSchema)
              if getattr(typed, field.name) is not None}
    required = [field.name for field in dataclasses.fields(FingerSpec) if field.default is dataclasses.MISSING
                and field.default_factory is dataclasses.MISSING]
    missing = [key for key in required if key not in values]
    if missing:
        raise InputError(f"{source}: missing '{missing[0]}' (a finger spec needs {required})")
    if "prb_beam" in values:
        values["prb_beam"] = PrbBeam(**dataclasses.asdict(values["prb_beam"]))
    if "contact" in values:
        values["contact"] = ContactProperties(**dataclasses.asdict(values["contact"]))
    for key in ("link_lengths_m", "pulley_radii_m", "hinge_stiffness_Nm_per_rad", "palm_size_m", "phalanx_sizes"):
        if key in values:
            values[key] = tuple(values[key])
    if "hinge_limits_rad" in values:
        values["hinge_limits_rad"] = _pairs(values["hinge_limits_rad"], f"{source}.hinge_limits_rad")
    return FingerSpec(**values)


def load_spec(path: str | os.PathLike) -> FingerSpec:
    """The `FingerSpec` of a YAML file."""
    path = Path(path)
    return spec_from_dict(read_yaml(path, f"spec file not found: {path}"), source=str(path))


# -- writing the model ------------------------------------------------------------------------------

def _g(value: float) -> str:
    """A number as the SDF writes it: up to 6 significant digits, no exponent noise."""
    return f"{value:.6g}"


def _proximity(contact: ContactProperties, indent: str) -> str:
    rows = [("point_contact_stiffness", contact.point_stiffness_N_per_m),
            ("hunt_crossley_dissipation", contact.hunt_crossley_dissipation_s_per_m),
            ("relaxation_time", contact.relaxation_time_s),
            ("mu_dynamic", contact.mu), ("mu_static", contact.mu)]
    inner = "".join(f"{indent}  <drake:{tag}>{_g(value)}</drake:{tag}>\n" for tag, value in rows)
    return f"{indent}<drake:proximity_properties>\n{inner}{indent}</drake:proximity_properties>\n"


def _inertial(mass: float, center: tuple[float, float], size, indent: str) -> str:
    """The SDF inertial of a solid box of ``size`` and ``mass`` centred at ``center`` (x, y)."""
    ixx, iyy, izz = SpatialInertia.SolidBoxWithMass(mass, *size).CalcRotationalInertia().get_moments()
    return (f"{indent}<inertial>\n"
            f"{indent}  <pose>{_g(center[0])} {_g(center[1])} 0 0 0 0</pose>\n"
            f"{indent}  <mass>{mass:.5e}</mass>\n"
            f"{indent}  <inertia><ixx>{ixx:.5e}</ixx><iyy>{iyy:.5e}</iyy><izz>{izz:.5e}</izz>"
            f"<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>\n"
            f"{indent}</inertial>\n")


_PHALANX_COLORS = ("0.85 0.55 0.35 1", "0.45 0.65 0.85 1", "0.55 0.8 0.5 1")


def _opening_comment(spec: FingerSpec) -> str:
    d_mm = 1e3 * spec.surface_offset_m
    names = ", ".join(f"O{i + 1}" for i, e in enumerate(spec.elastic) if e)
    prb = ", ".join(f"O{i + 1}" for i, e in enumerate(spec.elastic) if not e)
    c = spec.contact
    return f"""<!--
  {spec.title}
  Generated by tools/make_finger_model.py from its spec (drake_hand.physics.model.finger_spec);
  do not edit by hand: edit the spec and regenerate.

  Units: SI (metres, kilograms, seconds, radians, newton-metres).

  Frames:
    finger_base (the model frame): origin at joint O1 (MCP), x along the straight
      (fully extended) finger toward the tip, y toward the palm side, z = x cross y.
      The finger moves in the x-y plane of this frame.
    link_i (i = 1..{spec.num_links}): origin at joint O_i, the proximal end of link i; x_i along
      the link (distal), y_i the palmar normal, z_i parallel to z.
    tip (attached to link_{spec.num_links}): the fingertip point, on the link axis.
  Joints: joint_i is revolute about +z between link_(i-1) (palm for i = 1) and
    link_i; its angle q_i is the relative angle of link i to link i-1, flexion
    (toward +y, the palm) positive, zero for the straight finger. Limits are the
    adult range of motion for the hinges and a loose +-{spec.prb_limit_rad:g} rad guard on the PRB
    joints; no <effort>, so Drake gives each joint an actuator: the tendon acts
    through them (drake_hand.physics.simulation.sap.TendonActuation).
  Each joint carries a torsion spring (spring_stiffness, spring_reference) that
    Drake turns into a RevoluteSpring. Elastic joints {names} are soft hinges;
    {prb} are pseudo-rigid-body joints of the flexible segments.
  The model does not weld itself to the world: whoever loads it welds the
    finger_base frame (drake_hand.physics.model.finger.add_finger), so fingers compose
    into a hand.
  Geometry: each link is a capsule of radius {d_mm:g} mm around its axis segment
    x_i in [0, l_i] (collision = visual): its palmar contact surface is the
    side y_i = +{d_mm:g} mm, with rounded ends at the joints and at the fingertip.
  Contact (drake:proximity_properties, the same on every collision): point
    stiffness {_g(c.point_stiffness_N_per_m)} N/m per side, Hunt-Crossley dissipation
    {_g(c.hunt_crossley_dissipation_s_per_m)} s/m, relaxation time {_g(c.relaxation_time_s)} s and friction {_g(c.mu)}.
    The collision filter group finger_links removes self-contact between the
    palm and links (the solvers model none).
  Tendon routing, phalanx grouping and contact-surface data that SDF cannot hold
    live in the .tendons.yaml file beside this one; models/README.md says where
    every number comes from.
-->
"""


def finger_sdf(spec: FingerSpec) -> str:
    """The SDF text of ``spec``."""
    return "".join(['<?xml version="1.0"?>\n', _opening_comment(spec),
                    '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n',
                    finger_model_xml(spec), '</sdf>\n'])


def finger_model_xml(spec: FingerSpec, *, name: str | None = None, base_link: str = "palm",
                     base_collision: bool = True, pose: str | None = None, indent: str = "  ") -> str:
    """The ``<model>`` element of ``spec``: ``name`` (default ``spec.model_name``), its base link
    ``base_link`` (the palm box, without collision when ``base_collision`` is False: a hand's
    finger sits on the hand's palm), an optional ``<pose>`` text, indented by ``indent``."""
    d = spec.surface_offset_m
    px, py, pz = spec.palm_size_m
    palm_center = (-px / 2, d - py / 2)
    proximity = _proximity(spec.contact, "        ")
    palm_box = f"<geometry><box><size>{_g(px)} {_g(py)} {_g(pz)}</size></box></geometry>"
    parts = [
        f'  <model name="{name or spec.model_name}">\n',
        f'    {pose}\n' if pose else '',
        '    <frame name="finger_base"/>\n',
        f'    <link name="{base_link}">\n',
        '      <pose>0 0 0 0 0 0</pose>\n',
        _inertial(spec.palm_mass_kg, palm_center, spec.palm_size_m, "      "),
    ]
    if base_collision:
        parts += [
            f'      <collision name="{base_link}_collision">\n',
            f'        <pose>{_g(palm_center[0])} {_g(palm_center[1])} 0 0 0 0</pose>\n',
            f'        {palm_box}\n',
            proximity,
            '      </collision>\n',
            f'      <visual name="{base_link}_visual">\n',
            f'        <pose>{_g(palm_center[0])} {_g(palm_center[1])} 0 0 0 0</pose>\n',
            f'        {palm_box}\n',
            '        <material><diffuse>0.35 0.35 0.4 1</diffuse></material>\n',
            '      </visual>\n',
        ]
    parts.append('    </link>\n')
    masses = spec.link_masses_kg()
    stiffness, limits = spec.stiffness_Nm_per_rad, spec.limits_rad
    phalanx_of = {link: p for p, members in enumerate(spec.phalanges.values()) for link in members}
    x = 0.0
    for i, length in enumerate(spec.link_lengths_m):
        link = i + 1
        half = length / 2
        capsule = f"<geometry><capsule><radius>{_g(d)}</radius><length>{_g(length)}</length></capsule></geometry>"
        pose = f"<pose>{_g(half)} 0 0 0 1.5707963267948966 0</pose>"
        color = _PHALANX_COLORS[phalanx_of[link] % len(_PHALANX_COLORS)]
        parent = base_link if i == 0 else f"link_{i}"
        damping = spec.hinge_damping_Nms_per_rad if spec.elastic[i] else spec.prb_damping_Nms_per_rad
        parts += [
            f'    <link name="link_{link}">\n',
            f'      <pose>{_g(x)} 0 0 0 0 0</pose>\n',
            _inertial(float(masses[i]), (half, 0.0), (length, spec.thickness_m, spec.link_width_m), "      "),
            f'      <collision name="link_{link}_collision">\n',
            f'        {pose}\n',
            f'        {capsule}\n',
            proximity,
            '      </collision>\n',
            f'      <visual name="link_{link}_visual">\n',
            f'        {pose}\n',
            f'        {capsule}\n',
            f'        <material><diffuse>{color}</diffuse></material>\n',
            '      </visual>\n',
            '    </link>\n',
            f'    <joint name="joint_{link}" type="revolute">\n',
            f'      <parent>{parent}</parent>\n',
            f'      <child>link_{link}</child>\n',
            '      <axis>\n',
            '        <xyz>0 0 1</xyz>\n',
            f'        <limit><lower>{_g(limits[i][0])}</lower><upper>{_g(limits[i][1])}</upper></limit>\n',
            '        <dynamics>\n',
            f'          <damping>{_g(damping)}</damping>\n',
            '          <spring_reference>0</spring_reference>\n',
            f'          <spring_stiffness>{_g(stiffness[i])}</spring_stiffness>\n',
            '        </dynamics>\n',
            '      </axis>\n',
            '    </joint>\n',
        ]
        x += length
    n = spec.num_links
    members = "".join(f"      <drake:member>{member}</drake:member>\n"
                      for member in [base_link] + [f"link_{i}" for i in range(1, n + 1)])
    parts += [
        f'    <frame name="tip" attached_to="link_{n}">\n',
        f'      <pose relative_to="link_{n}">{_g(spec.link_lengths_m[-1])} 0 0 0 0 0</pose>\n',
        '    </frame>\n',
        '    <drake:collision_filter_group name="finger_links">\n',
        members,
        '      <drake:ignored_collision_filter_group>finger_links</drake:ignored_collision_filter_group>\n',
        '    </drake:collision_filter_group>\n',
        '  </model>\n',
    ]
    text = "".join(parts)
    if indent != "  ":
        text = "".join(indent + line[2:] if line.strip() else line for line in text.splitlines(keepends=True))
    return text


def finger_companion(spec: FingerSpec, sdf_name: str) -> str:
    """The companion YAML text (pulley radii, phalanges, surface, palm, PRB beam) of ``spec``."""
    d = spec.surface_offset_m
    px, py, _ = spec.palm_size_m
    lines = [
        f"# Companion data of {sdf_name} that SDF cannot hold: tendon routing, phalanx",
        "# grouping and the palmar contact surface. Read by drake_hand.physics.model.finger.load_finger.",
        "# Generated with the SDF by tools/make_finger_model.py from its spec: do not edit by hand.",
        "# Units SI. Joints and links are numbered 1..n as in the article: joint i (O_i)",
        "# sits at the proximal end of link i. models/README.md gives the sources.",
        "joints:",
        "  # pulley_radius_m: tendon moment arm r_i at O_i (tendon torque T * r_i).",
        "  # elastic: true for the soft hinges, false for the pseudo-rigid-body joints.",
    ]
    for i, (radius, elastic) in enumerate(zip(spec.pulley_radii_m, spec.elastic)):
        lines.append(f"  - {{name: joint_{i + 1}, pulley_radius_m: {_g(radius)}, elastic: {str(elastic).lower()}}}")
    lines += ["links:", "  # contact_surface_offset_m: distance from the link axis to its palmar face."]
    lines += [f"  - {{name: link_{i + 1}, contact_surface_offset_m: {_g(d)}}}" for i in range(spec.num_links)]
    lines += [
        "# The fingertip frame of the SDF that ends the distal link.",
        "tip_frame: tip",
        "# The palm's collision box in the finger base frame; its palmar face is flush with the links'.",
        f"palm_box_m: {{x: [{_g(-px)}, 0.0], y: [{_g(d - py)}, {_g(d)}]}}",
        "phalanges:",
    ]
    lines += [f"  {name}: [{', '.join(str(m) for m in members)}]" for name, members in spec.phalanges.items()]
    beam = spec.prb_beam
    lines += [
        "# Pseudo-rigid-body beam behind the stiffness of the PRB joints (Howell):",
        "# K = gamma * K_theta * E * I / L, I = b h^3 / 12, L = mean length of the two",
        "# links a PRB joint connects. Documentation and a consistency test, not an input.",
        "prb_beam:",
        f"  gamma: {_g(beam.gamma)}",
        f"  K_theta: {_g(beam.K_theta)}",
        f"  youngs_modulus_Pa: {beam.youngs_modulus_Pa:.6g}",
        f"  width_m: {_g(beam.width_m)}",
        f"  thickness_m: {_g(beam.thickness_m)}",
    ]
    return "\n".join(lines) + "\n"


def write_model(sdf_path: str | os.PathLike, sdf_text: str, companion_text: Callable[[str], str]) -> tuple[Path, Path]:
    """Writes a generated model: ``<stem>.tendons.yaml`` (``companion_text`` of the SDF's file name), then
    ``<stem>.sdf`` (``sdf_text``), each atomically; returns both paths."""
    sdf_path = Path(sdf_path)
    if sdf_path.suffix != ".sdf":
        raise InputError(f"the model file must end in .sdf, got {sdf_path}")
    if not sdf_path.parent.is_dir():
        raise InputError(f"no folder {sdf_path.parent} to write {sdf_path.name} into")
    companion = companion_path(sdf_path)
    write_text_atomic(companion, companion_text(sdf_path.name))
    write_text_atomic(sdf_path, sdf_text)
    return sdf_path, companion


def stale_model_files(write: Callable[[Path], tuple[Path, Path]], sdf_path: str | os.PathLike) -> list[str]:
    """The files of a generated model (``sdf_path`` and its companion) that are missing or differ from what
    ``write`` (a path -> the written SDF and companion) generates now; [] when up to date."""
    sdf_path = Path(sdf_path)
    with tempfile.TemporaryDirectory() as folder:
        fresh = write(Path(folder) / sdf_path.name)
        return [str(old) for new, old in zip(fresh, (sdf_path, companion_path(sdf_path)))
                if not old.is_file() or old.read_text() != new.read_text()]


def write_finger_model(spec: FingerSpec, sdf_path: str | os.PathLike) -> tuple[Path, Path]:
    """Writes ``<stem>.sdf`` and ``<stem>.tendons.yaml`` (atomically); returns both paths."""
    return write_model(sdf_path, finger_sdf(spec), lambda name: finger_companion(spec, name))


def spec_to_dict(spec: FingerSpec) -> dict:
    """The plain mapping of ``spec`` (`spec_from_dict` reads it back)."""
    data = dataclasses.asdict(spec)
    for key, value in data.items():
        if isinstance(value, tuple):
            data[key] = [list(v) if isinstance(v, tuple) else v for v in value]
    return data


def spec_yaml(spec: FingerSpec, header: str = "") -> str:
    """``spec`` as YAML, with ``header`` as an opening comment."""
    comment = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines()) if header else ""
    data = spec_to_dict(spec)
    sources = {"sources": data.pop("sources")}
    options = {"sort_keys": False, "width": 96, "allow_unicode": True}
    return (comment + yaml.safe_dump(data, default_flow_style=None, **options)
            + yaml.safe_dump(sources, default_flow_style=False, **options))
