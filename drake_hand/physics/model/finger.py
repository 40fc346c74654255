"""The finger model: loading the SDF and its companion data into one `Finger`.

The finger is a planar serial chain of n links (n = 7 for the default model).
Joint O_i sits at the proximal end of link i and q_i is the angle of link i
relative to link i-1, flexion (toward the palm, +y) positive. Links and joints
are numbered 1..n as in the article; arrays are 0-based (index i-1).

Two sources describe a finger:

* the SDF (``models/finger.sdf``): bodies, inertias, geometry, revolute joints
  and their torsion springs (``<spring_stiffness>``, ``<spring_reference>``,
  which Drake turns into ``RevoluteSpring`` force elements);
* the companion YAML beside it (``<stem>.tendons.yaml``): what SDF cannot hold,
  i.e. the tendon pulley radii, which joints are elastic hinges, the phalanx
  grouping and the palmar contact-surface offset of each link.

`load_finger` reads both and returns a `Finger`; link lengths, stiffnesses and
rest angles are read from the plant Drake builds, so the closed-form model and
the multibody model always share one set of numbers. `Finger.chain` builds a
synthetic finger in code (property tests, design studies) and
`make_chain_plant` the matching `MultibodyPlant`.

Models load as ``package://drake_hand/...`` through `configure_parser`; parsing
is strict, so any parser warning is an error.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import yaml
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    ForceElementIndex,
    ModelInstanceIndex,
    RevoluteJoint,
    RevoluteSpring,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import InputError, ModelError

PACKAGE_NAME = "drake_hand"
DEFAULT_MODEL = "package://drake_hand/finger.sdf"
# The finger calibrated to the article's data (models/finger_article.spec.yaml, models/README.md).
ARTICLE_MODEL = "package://drake_hand/finger_article.sdf"
COMPANION_SUFFIX = ".tendons.yaml"
PHALANX_NAMES = ("proximal", "middle", "distal")
# Box links of make_chain_plant: 8 mm x 16 mm section, 1150 kg/m^3.
CHAIN_THICKNESS_m, CHAIN_WIDTH_m, CHAIN_DENSITY_kg_per_m3 = 0.008, 0.016, 1150.0
CHAIN_LINK_MASS_PER_LENGTH_kg_per_m = CHAIN_DENSITY_kg_per_m3 * CHAIN_THICKNESS_m * CHAIN_WIDTH_m
# Optional gravity: in the finger plane, along -y (palm up, opposing flexion).
GRAVITY_IN_PLANE_m_per_s2 = (0.0, -9.81, 0.0)


def check_tendon_N(tendon_N, what: str = "tendon tension") -> float:
    """``tendon_N`` as a float, or an `InputError`: a tension is finite and >= 0 (a tendon cannot push)."""
    try:
        value = float(tendon_N)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number of N, got {tendon_N!r}") from None
    if not np.isfinite(value) or value < 0:
        raise InputError(f"{what} must be finite and >= 0 N (a tendon cannot push), got {tendon_N}")
    return value


def models_directory() -> Path:
    """The folder holding ``package.xml`` of the ``drake_hand`` model package.

    ``$DRAKE_HAND_MODELS`` overrides the default, the ``models/`` folder of
    this checkout.
    """
    override = os.environ.get("DRAKE_HAND_MODELS")
    folder = Path(override) if override else Path(__file__).resolve().parents[3] / "models"
    if not (folder / "package.xml").is_file():
        raise ModelError(
            f"no package.xml in {folder}: set DRAKE_HAND_MODELS to the drake-hand "
            "models/ folder, or install drake-hand in editable mode from its checkout"
        )
    return folder


def configure_parser(parser: Parser) -> None:
    """Registers the ``drake_hand`` package and makes parser warnings errors."""
    parser.SetStrictParsing()
    package_map = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(models_directory() / "package.xml"))


def resolve_model_path(model: str) -> Path:
    """The file behind a ``package://`` URL, ``file://`` URL or plain path."""
    if model.startswith("package://"):
        package, _, relative = model[len("package://") :].partition("/")
        if package != PACKAGE_NAME:
            raise ModelError(f"unknown package {package!r} in {model!r}: use package://{PACKAGE_NAME}/...")
        path = models_directory() / relative
    elif model.startswith("file://"):
        path = Path(model[len("file://") :])
    else:
        path = Path(model)
    if not path.is_file():
        raise ModelError(f"model file not found: {model} (looked at {path})")
    return path


@dataclasses.dataclass(frozen=True, eq=False)
class Finger:
    """Kinetostatic parameters of a planar tendon-driven finger.

    Args:
        link_lengths_m: l_i, distance O_i -> O_(i+1) (O_n -> tip for the last link).
        pulley_radii_m: r_i, tendon moment arm at joint O_i; tendon torque T r_i.
        stiffness_Nm_per_rad: k_i of the torsion spring at O_i.
        spring_reference_rad: rest angle q0_i of that spring.
        elastic: True for the soft hinges (MCP, PIP, DIP), False for the stiff
            pseudo-rigid-body joints inside flexible segments.
        contact_surface_offset_m: distance from the link axis to the palmar face.
        phalanges: phalanx name -> 1-based link numbers, in order proximal..distal.
        joint_names: names of the revolute joints in the plant, joint 1 first.
        link_names: names of the link bodies in the plant, link 1 first.
        tip_frame: name of the fingertip frame on the last link, if any.
        model: the SDF this finger came from; None for a synthetic chain.
        link_masses_kg: mass of each link (for gravity), None if unknown.
        link_com_m: centre of mass of each link in its own frame, (n, 2)
            (x along the link, y palmar), None if unknown.
        palm_box_m: ((x_min, x_max), (y_min, y_max)) of the palm in the finger
            base frame, None if the model has no palm.
        joint_limits_rad: (lower, upper) position limit of each joint, (n, 2), +-inf where
            the joint has none; None: no joint has limits (a synthetic chain).
    """

    link_lengths_m: np.ndarray
    pulley_radii_m: np.ndarray
    stiffness_Nm_per_rad: np.ndarray
    spring_reference_rad: np.ndarray
    elastic: np.ndarray
    contact_surface_offset_m: np.ndarray
    phalanges: dict[str, tuple[int, ...]]
    joint_names: tuple[str, ...]
    link_names: tuple[str, ...]
    tip_frame: str | None = None
    model: str | None = None
    link_masses_kg: np.ndarray | None = None
    link_com_m: np.ndarray | None = None
    palm_box_m: tuple[tuple[float, float], tuple[float, float]] | None = None
    joint_limits_rad: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.link_lengths_m)
        if self.joint_limits_rad is not None:
            limits = np.array(self.joint_limits_rad, dtype=float)
            if limits.shape != (n, 2) or np.any(np.isnan(limits)) or np.any(limits[:, 0] > limits[:, 1]):
                raise ModelError(f"joint_limits_rad must be (n, 2) pairs lower <= upper, got {self.joint_limits_rad}")
            limits.setflags(write=False)
            object.__setattr__(self, "joint_limits_rad", limits)
        for field in ("link_lengths_m", "pulley_radii_m", "stiffness_Nm_per_rad",
                      "spring_reference_rad", "contact_surface_offset_m"):
            value = np.asarray(getattr(self, field), dtype=float)
            if value.shape != (n,):
                raise ModelError(f"{field} has shape {value.shape}, expected ({n},)")
            if not np.all(np.isfinite(value)):
                raise ModelError(f"{field} holds a non-finite value: {value}")
            value.setflags(write=False)
            object.__setattr__(self, field, value)
        if (self.link_masses_kg is None) != (self.link_com_m is None):
            raise ModelError("give both link_masses_kg and link_com_m, or neither")
        if self.link_masses_kg is not None:
            masses = np.asarray(self.link_masses_kg, dtype=float)
            com = np.asarray(self.link_com_m, dtype=float)
            if masses.shape != (n,) or com.shape != (n, 2) or np.any(masses < 0):
                raise ModelError(f"link masses must be (n,) >= 0 and centres of mass (n, 2), got "
                                 f"{masses.shape} and {com.shape}")
            object.__setattr__(self, "link_masses_kg", masses)
            object.__setattr__(self, "link_com_m", com)
        elastic = np.asarray(self.elastic, dtype=bool)
        if elastic.shape != (n,):
            raise ModelError(f"elastic has shape {elastic.shape}, expected ({n},)")
        elastic.setflags(write=False)
        object.__setattr__(self, "elastic", elastic)
        if np.any(self.link_lengths_m <= 0):
            raise ModelError(f"link lengths must be positive, got {self.link_lengths_m}")
        if np.any(self.pulley_radii_m <= 0):
            raise ModelError(f"pulley radii must be positive, got {self.pulley_radii_m}")
        if np.any(self.stiffness_Nm_per_rad < 0):
            raise ModelError(f"spring stiffnesses must be >= 0, got {self.stiffness_Nm_per_rad}")
        if len(self.joint_names) != n or len(self.link_names) != n:
            raise ModelError(f"need {n} joint and link names")
        if not self.phalanges or any(len(members) == 0 for members in self.phalanges.values()):
            raise ModelError(f"every phalanx needs at least one link, got {self.phalanges}")
        # Phalanges ordered proximal to distal by their first link.
        phalanges = {name: tuple(int(m) for m in members)
                     for name, members in sorted(self.phalanges.items(), key=lambda item: min(item[1]))}
        object.__setattr__(self, "phalanges", phalanges)
        links = [link for members in phalanges.values() for link in members]
        if links != list(range(1, n + 1)):
            raise ModelError(
                f"phalanges {phalanges} must list links 1..{n} once each, each phalanx consecutive"
            )
        for name, members in self.phalanges.items():
            if not self.elastic[members[0] - 1]:
                raise ModelError(
                    f"the {name} phalanx starts at joint {members[0]}, which is not elastic: "
                    "each phalanx must begin with an elastic joint"
                )
            if np.any(self.elastic[[m - 1 for m in members[1:]]]):
                raise ModelError(f"the {name} phalanx holds an elastic joint after its first one")

    @property
    def num_links(self) -> int:
        return len(self.link_lengths_m)

    @property
    def lower_limits_rad(self) -> np.ndarray:
        """Lower position limit of every joint (-inf where it has none)."""
        return np.full(self.num_links, -np.inf) if self.joint_limits_rad is None else self.joint_limits_rad[:, 0]

    @property
    def upper_limits_rad(self) -> np.ndarray:
        """Upper position limit of every joint (+inf where it has none)."""
        return np.full(self.num_links, np.inf) if self.joint_limits_rad is None else self.joint_limits_rad[:, 1]

    def phalanx_of(self, link: int) -> str:
        """Name of the phalanx that holds the 1-based ``link``."""
        for name, members in self.phalanges.items():
            if link in members:
                return name
        raise ModelError(f"link {link} is in no phalanx")

    def free_closing_angles(self, tendon_N: float) -> np.ndarray:
        """Joint angles with no contact: T r_i - k_i (q_i - q0_i) = 0 at every joint."""
        if np.any(self.stiffness_Nm_per_rad <= 0):
            raise ModelError("free closing needs a positive spring stiffness at every joint")
        return self.spring_reference_rad + tendon_N * self.pulley_radii_m / self.stiffness_Nm_per_rad

    @classmethod
    def chain(
        cls,
        link_lengths_m,
        pulley_radii_m,
        stiffness_Nm_per_rad,
        *,
        spring_reference_rad=None,
        phalanx_sizes: tuple[int, ...] | None = None,
        contact_surface_offset_m=0.004,
        link_masses_kg=None,
    ) -> Finger:
        """A synthetic chain; ``phalanx_sizes`` (default: one link each) groups links.

        Link masses default to the boxes `make_chain_plant` builds (centres of
        mass at mid-link on the axis).
        """
        n = len(link_lengths_m)
        sizes = phalanx_sizes or (1,) * n
        if sum(sizes) != n:
            raise ModelError(f"phalanx sizes {sizes} do not add up to {n} links")
        phalanges, elastic, first = {}, np.zeros(n, dtype=bool), 1
        for p, size in enumerate(sizes):
            name = PHALANX_NAMES[p] if len(sizes) <= 3 else f"phalanx_{p + 1}"
            phalanges[name] = tuple(range(first, first + size))
            elastic[first - 1] = True
            first += size
        return cls(
            link_lengths_m=np.asarray(link_lengths_m, float),
            pulley_radii_m=np.asarray(pulley_radii_m, float),
            stiffness_Nm_per_rad=np.asarray(stiffness_Nm_per_rad, float),
            spring_reference_rad=np.zeros(n) if spring_reference_rad is None
            else np.asarray(spring_reference_rad, float),
            elastic=elastic,
            contact_surface_offset_m=np.broadcast_to(np.asarray(contact_surface_offset_m, float), (n,)).copy(),
            phalanges=phalanges,
            joint_names=tuple(f"joint_{i}" for i in range(1, n + 1)),
            link_names=tuple(f"link_{i}" for i in range(1, n + 1)),
            link_masses_kg=CHAIN_LINK_MASS_PER_LENGTH_kg_per_m * np.asarray(link_lengths_m, float)
            if link_masses_kg is None else np.asarray(link_masses_kg, float),
            link_com_m=np.column_stack([np.asarray(link_lengths_m, float) / 2, np.zeros(n)]),
        )


def companion_path(sdf_path: str | os.PathLike) -> Path:
    """The companion file beside an SDF: ``finger.sdf`` -> ``finger.tendons.yaml``."""
    sdf_path = Path(sdf_path)
    return sdf_path.with_name(sdf_path.name.removesuffix(".sdf") + COMPANION_SUFFIX)


def read_yaml(path: Path, missing: str, error: type[Exception] = InputError):
    """The YAML document of the file ``path``; ``error`` with ``missing`` when there is no such file, or
    with the parser's message on one line when it is not YAML."""
    if not path.is_file():
        raise error(missing)
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as problem:
        raise error(f"{path} is not valid YAML: {' '.join(str(problem).split())}") from None


def _read_companion(sdf_path: Path) -> dict:
    companion = companion_path(sdf_path)
    data = read_yaml(companion, f"missing companion file {companion} (pulley radii, phalanges) for {sdf_path}",
                     ModelError)
    if not isinstance(data, dict):
        raise ModelError(f"{companion} must hold a mapping with keys joints, links, phalanges")
    data["_path"] = companion
    return data


def _entry(entries: list, index: int, key: str, companion: Path, what: str):
    try:
        value = entries[index][key]
    except (IndexError, KeyError, TypeError):
        raise ModelError(f"{companion}: {what} {index + 1} has no '{key}'") from None
    return value


FINGER_BASE_FRAME = "finger_base"


def _check_sdf_springs(path: Path, model: str) -> None:
    """Refuses a negative or non-finite ``<spring_stiffness>`` before Drake asserts on it."""
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError:
        return  # Drake's parser names the XML error itself
    for joint in root.iter("joint"):
        for tag in ("spring_stiffness", "spring_reference"):
            for element in joint.iterfind(f"axis/dynamics/{tag}"):
                try:
                    value = float(element.text)
                except (TypeError, ValueError):
                    raise ModelError(f"{model}: joint '{joint.get('name')}' has <{tag}> "
                                     f"{element.text!r}, not a number") from None
                if not np.isfinite(value) or (tag == "spring_stiffness" and value < 0):
                    raise ModelError(f"{model}: joint '{joint.get('name')}' has <{tag}> {element.text.strip()}: "
                                     "a torsion spring needs a finite stiffness >= 0 N*m/rad")


def parse_models(plant: MultibodyPlant, model: str, *, auto_renaming: bool = False) -> list:
    """Adds the models of an SDF (``package://`` URL, ``file://`` URL or path) to ``plant``, strictly, its
    springs checked first; a parse error is a one-line `ModelError`. Returns the model instances."""
    parser = Parser(plant)
    configure_parser(parser)
    parser.SetAutoRenaming(auto_renaming)
    path = resolve_model_path(model)
    _check_sdf_springs(path, model)
    try:
        if model.startswith("package://"):
            return parser.AddModels(url=model)
        return parser.AddModels(file_name=str(path))
    except RuntimeError as error:
        first_line = str(error).strip().splitlines()[0] if str(error).strip() else repr(error)
        raise ModelError(f"could not parse {model}: {first_line}") from None


def add_finger(
    plant: MultibodyPlant,
    model: str = DEFAULT_MODEL,
    *,
    X_PF: RigidTransform | None = None,
    parent_frame=None,
) -> list:
    """Adds the finger SDF to an unfinalized ``plant`` and welds its base; returns its model instances.

    The SDF has no weld of its own (so fingers compose into a hand): its
    ``finger_base`` frame is welded here to ``parent_frame`` (default: the
    world frame) at pose ``X_PF`` (default: identity). Parsing is strict.
    """
    # A second finger of the same SDF gets its own instance name.
    instances = parse_models(plant, model, auto_renaming=True)
    bases = [plant.GetFrameByName(FINGER_BASE_FRAME, instance) for instance in instances
             if plant.HasFrameNamed(FINGER_BASE_FRAME, instance)]
    if len(bases) != 1:
        raise ModelError(f"{model} must define one frame '{FINGER_BASE_FRAME}' (the finger base the loader welds)")
    try:
        plant.WeldFrames(parent_frame or plant.world_frame(), bases[0], X_PF or RigidTransform())
    except RuntimeError as error:
        raise ModelError(f"could not weld the base of {model}: {str(error).strip().splitlines()[0]} "
                         "(the model must not weld itself to the world)") from None
    return instances


def load_plant(
    model: str = DEFAULT_MODEL,
    *,
    time_step: float = 0.0,
    gravity: bool = False,
    builder: DiagramBuilder | None = None,
) -> tuple[MultibodyPlant, Finger]:
    """A finalized plant of the finger and its `Finger` parameters.

    Args:
        model: ``package://drake_hand/...`` URL, ``file://`` URL or path of the SDF.
        time_step: 0 for a continuous plant (statics), > 0 for a discrete one.
        gravity: True puts gravity (9.81 m/s^2) along -y of the finger base,
            in the finger plane: palm facing up, gravity opposing flexion.
            False (default) zeroes it, as the article's kinetostatics does.
        builder: when given, the plant is added to it with a SceneGraph and is
            left unfinalized so the caller can add more (objects, contact).
    """
    if builder is not None:
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph

        plant, _ = AddMultibodyPlantSceneGraph(builder, time_step)
    else:
        plant = MultibodyPlant(time_step)
    add_finger(plant, model)
    plant.mutable_gravity_field().set_gravity_vector(GRAVITY_IN_PLANE_m_per_s2 if gravity else [0.0, 0.0, 0.0])
    if builder is None:
        plant.Finalize()
        return plant, finger_from_plant(plant, model)
    # The caller finalizes later; read the parameters from a plant of our own.
    return plant, load_finger(model)


def load_finger(model: str = DEFAULT_MODEL) -> Finger:
    """The `Finger` parameters of an SDF and its companion file."""
    return load_plant(model)[1]


def finger_from_plant(plant: MultibodyPlant, model: str, *, data: dict | None = None,
                      instance: ModelInstanceIndex | None = None) -> Finger:
    """Reads a `Finger` from a plant holding ``model`` and from its companion file.

    ``data`` (with ``instance``, the finger's model instance) reads one digit of a hand:
    a companion entry of the same keys (joints, links, phalanges, tip_frame, ``_path``).
    """
    if data is None:
        data = _read_companion(resolve_model_path(model))
        for key in ("joints", "links", "phalanges"):
            if key not in data:
                raise ModelError(f"{data['_path']} has no '{key}' entry")
    scope = () if instance is None else (instance,)
    companion: Path = data["_path"]
    joints_yaml, links_yaml = data["joints"], data["links"]
    for key, entries in (("joints", joints_yaml), ("links", links_yaml)):
        if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
            raise ModelError(f"{companion}: '{key}' must be a list of mappings, one per {key[:-1]}")
    n = len(joints_yaml)
    if n < 1 or len(links_yaml) != n:
        raise ModelError(f"{companion}: needs one 'links' entry per joint ({n} joints, {len(links_yaml)} links)")

    joint_names = tuple(str(_entry(joints_yaml, i, "name", companion, "joint")) for i in range(n))
    link_names = tuple(str(_entry(links_yaml, i, "name", companion, "link")) for i in range(n))
    radii, elastic, offsets = [], [], []
    for i in range(n):
        radius = _entry(joints_yaml, i, "pulley_radius_m", companion, "joint")
        if isinstance(radius, bool) or not isinstance(radius, (int, float)) or not np.isfinite(radius) or radius <= 0:
            raise ModelError(f"{companion}: joint {i + 1} pulley_radius_m must be a positive number, got {radius!r}")
        radii.append(float(radius))
        flag = _entry(joints_yaml, i, "elastic", companion, "joint")
        if not isinstance(flag, bool):
            raise ModelError(f"{companion}: joint {i + 1} 'elastic' must be true or false, got {flag!r}")
        elastic.append(flag)
        offset = _entry(links_yaml, i, "contact_surface_offset_m", companion, "link")
        if isinstance(offset, bool) or not isinstance(offset, (int, float)) or not np.isfinite(offset) or offset < 0:
            raise ModelError(f"{companion}: link {i + 1} contact_surface_offset_m must be >= 0, got {offset!r}")
        offsets.append(float(offset))

    springs = {}
    for index in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(index))
        if isinstance(element, RevoluteSpring) and (instance is None or element.joint().model_instance() == instance):
            springs[element.joint().name()] = element

    context = plant.CreateDefaultContext()
    lengths, stiffness, reference, limits = [], [], [], []
    tip_frame = data.get("tip_frame")
    if tip_frame is not None and not isinstance(tip_frame, str):
        raise ModelError(f"{companion}: tip_frame must be the name of a frame, got {tip_frame!r}")
    for i, name in enumerate(joint_names):
        if not plant.HasJointNamed(name, *scope):
            raise ModelError(f"{companion}: joint {i + 1} '{name}' is not in {model}")
        joint = plant.GetJointByName(name, *scope)
        if not isinstance(joint, RevoluteJoint):
            raise ModelError(f"{model}: joint '{name}' must be revolute, is {joint.type_name()}")
        if not np.allclose(np.abs(joint.revolute_axis()), [0, 0, 1]):
            raise ModelError(f"{model}: joint '{name}' axis {joint.revolute_axis()} is not z (planar finger)")
        if joint.child_body().name() != link_names[i]:
            raise ModelError(
                f"{model}: joint '{name}' moves '{joint.child_body().name()}', the companion says '{link_names[i]}'"
            )
        if i > 0 and joint.parent_body().name() != link_names[i - 1]:
            raise ModelError(
                f"{model}: joint '{name}' hangs from '{joint.parent_body().name()}', not '{link_names[i - 1]}'"
            )
        if name not in springs:
            raise ModelError(f"{model}: joint '{name}' has no torsion spring (<spring_stiffness> in <dynamics>)")
        sign = float(np.sign(joint.revolute_axis()[2]))
        if sign < 0:
            raise ModelError(f"{model}: joint '{name}' axis must be +z (flexion toward +y positive)")
        stiffness.append(springs[name].default_stiffness())
        reference.append(springs[name].default_nominal_angle())
        limits.append((joint.position_lower_limits()[0], joint.position_upper_limits()[0]))
        # Length of link i: from O_i to O_(i+1), or to the tip frame for the last link.
        link_frame = plant.GetBodyByName(link_names[i], *scope).body_frame()
        if i + 1 < n:
            distal = plant.GetJointByName(joint_names[i + 1], *scope).frame_on_parent()
        elif tip_frame is not None:
            if not plant.HasFrameNamed(tip_frame, *scope):
                raise ModelError(f"{model}: tip frame '{tip_frame}' named in {companion} does not exist")
            distal = plant.GetFrameByName(tip_frame, *scope)
        else:
            raise ModelError(f"{companion}: needs 'tip_frame' to give the length of the last link")
        proximal = joint.frame_on_child()
        p_LoOi = proximal.CalcPose(context, link_frame).translation()
        p_LoD = distal.CalcPose(context, link_frame).translation()
        if np.linalg.norm(p_LoOi) > 1e-12:
            raise ModelError(f"{model}: joint '{name}' must sit at the origin of '{link_names[i]}'")
        if abs(p_LoD[1]) > 1e-12 or abs(p_LoD[2]) > 1e-12 or p_LoD[0] <= 0:
            raise ModelError(
                f"{model}: the distal end of '{link_names[i]}' must lie on its +x axis, is at {p_LoD}"
            )
        lengths.append(p_LoD[0])

    masses, coms = [], []
    for name in link_names:
        body = plant.GetBodyByName(name, *scope)
        masses.append(body.default_mass())
        coms.append(body.default_com()[:2])

    phalanges_yaml = data["phalanges"]
    if not isinstance(phalanges_yaml, dict):
        raise ModelError(f"{companion}: 'phalanges' must map names to link lists")
    try:
        phalanges = {str(key): tuple(int(v) for v in value) for key, value in phalanges_yaml.items()}
        if any(not members for members in phalanges.values()):
            raise ValueError
    except (TypeError, ValueError):
        raise ModelError(f"{companion}: every phalanx must list its links as whole numbers, "
                         f"got {phalanges_yaml!r}") from None
    palm_box = None
    if "palm_box_m" in data:
        try:
            palm_box = tuple((float(data["palm_box_m"][axis][0]), float(data["palm_box_m"][axis][1]))
                             for axis in ("x", "y"))
        except (KeyError, TypeError, IndexError, ValueError):
            raise ModelError(f"{companion}: palm_box_m must be {{x: [min, max], y: [min, max]}}") from None
    return Finger(
        link_lengths_m=np.array(lengths),
        pulley_radii_m=np.array(radii),
        stiffness_Nm_per_rad=np.array(stiffness),
        spring_reference_rad=np.array(reference),
        elastic=np.array(elastic),
        contact_surface_offset_m=np.array(offsets),
        phalanges=phalanges,
        joint_names=joint_names,
        link_names=link_names,
        tip_frame=tip_frame,
        model=model,
        link_masses_kg=np.array(masses),
        link_com_m=np.array(coms),
        palm_box_m=palm_box,
        joint_limits_rad=np.array(limits),
    )


def make_chain_plant(finger: Finger, *, gravity: bool = False) -> MultibodyPlant:
    """A finalized continuous plant of ``finger`` built in code (no SDF).

    Links of ``finger.link_masses_kg`` with the inertia of a box of the
    CHAIN_* section along +x, revolute joints about +z at each link's proximal
    end, one ``RevoluteSpring`` per joint; gravity as in `load_plant`.
    """
    if finger.link_masses_kg is None:
        raise ModelError("make_chain_plant needs link masses: build the finger with Finger.chain")
    plant = MultibodyPlant(0.0)
    parent = plant.world_body()
    for i in range(finger.num_links):
        length = finger.link_lengths_m[i]
        p_LoLcm = [*finger.link_com_m[i], 0.0]
        inertia = SpatialInertia(
            mass=finger.link_masses_kg[i],
            p_PScm_E=p_LoLcm,
            G_SP_E=UnitInertia.SolidBox(length, CHAIN_THICKNESS_m, CHAIN_WIDTH_m).ShiftFromCenterOfMass(
                -np.asarray(p_LoLcm)
            ),
        )
        body = plant.AddRigidBody(finger.link_names[i], inertia)
        X_PJ = RigidTransform([finger.link_lengths_m[i - 1] if i > 0 else 0.0, 0, 0])
        frame_on_parent = parent.body_frame() if i == 0 else plant.AddFrame(
            FixedOffsetFrame(f"{finger.joint_names[i]}_parent", parent.body_frame(), X_PJ)
        )
        joint = plant.AddJoint(
            RevoluteJoint(finger.joint_names[i], frame_on_parent, body.body_frame(), [0, 0, 1])
        )
        plant.AddForceElement(
            RevoluteSpring(joint, finger.spring_reference_rad[i], finger.stiffness_Nm_per_rad[i])
        )
        parent = body
    plant.mutable_gravity_field().set_gravity_vector(GRAVITY_IN_PLANE_m_per_s2 if gravity else [0.0, 0.0, 0.0])
    plant.Finalize()
    return plant
