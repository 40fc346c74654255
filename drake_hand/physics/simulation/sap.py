"""One SAP simulation of the project's plants: the finger (a hand with one digit) and the hand.

The builder (`build_simulation`) takes any of the project's models through a small
adapter, `SimulatedModel` (it adds the SDF to a plant and names the digits: one for the
finger, five and a palm for the hand), and the objects as pydrake shapes with a pose and,
when free, a mass (`SceneObject`, or anything `scene_object` converts: the finger's
`Cylinder`, the hand's `GraspCylinder`, an object with ``shape.drake_shape()``,
``shape.spatial_inertia(mass_kg)``, ``X_WO`` and ``mass_kg``). It makes a discrete
`MultibodyPlant` (point contact), a SceneGraph and, per digit, the tendon as its own
system; one run loop (`SimulationRun`) advances it, samples it and decides rest by one
rule (`SettleRule`). `simulate` (finger) and `drake_hand.physics.simulation.hand`
(hand) are thin entry points over it. Every entry point takes one `SimulationSettings`
record (the step, the ramp, the run's limits, the contact options below, the settle rule,
the hand's grasp protocol), checked once where it is made; keyword arguments of its field
names change the entry point's default record.

Tendon and springs
------------------
The tendon of a digit is `TendonActuation`: tension T(t) (a ramp 0 -> T over
``ramp_time_s``, then held) to the generalized force

    tau_T = T dL/dq,   L(q) = sum_i r_i q_i                                       (1)

on the digit's joint actuators (one per joint; r_i from the companion file's routing, 0
for joints off the tendon such as the thumb's abduction). The joint springs are the
plant's `RevoluteSpring`s. Their stiffest modes (the pseudo-rigid-body joints, omega ~
8e3-1e4 rad/s) are far beyond an explicit step (omega dt < 2 at dt = 1 ms), so by default
(``spring_integration="implicit"``) each spring moves into its actuator's PD law

    u_i = T r_i - k_i (q_i - q0_i)        (Kp = k_i, Kd = 0, desired q0_i)         (2)

which SAP integrates implicitly, stable for any stiffness; the `RevoluteSpring` is zeroed
in the context. ``"explicit"`` keeps the springs as force elements and lowers the step to
omega_max dt <= `EXPLICIT_OMEGA_DT` (omega_max^2 = lambda_max(K, M), `stable_time_step`);
TAMSI needs it (PD actuators are SAP's).

Contact and friction
--------------------
Contact parameters are the SDF's ``drake:proximity_properties``: every object copies
those of the first digit's first link, so a pair is two equal springs in series (half the
SDF's point stiffness) with the SDF's friction; ``mu``, ``contact_stiffness_N_per_m`` (the
pair's) and ``dissipation_s_per_m`` (Hunt-Crossley) override both sides.

Every discrete approximation of Drake regularises friction, so a loaded "sticking" contact
slips slowly (it creeps); its rate, for a tangential force f_t well inside the cone, is

    kSap, kSimilar, kLagged:  v_creep ~ sigma w f_t dt   (sigma = 1e-3, w the Delassus
                              estimate ~ 1/m_eff; kLagged: max(v_s, mu sigma w f_n dt))   (3)
    kTamsi:                   v_creep = (|f_t| / mu f_n) v_s   (v_s the stiction tolerance)

It does not vanish at rest, and it moves a sticking contact toward its frictionless rest, so
the longer a frictional run goes on, the more friction it loses. Measured on the finger's
three frictional cases of docs/simulation.md (T = 5 N): at dt = 0.1 ms (``kLagged``,
`FRICTION_TIME_STEP_s`) the fastest point creeps at 5-7e-5 m/s after 5 s and the normal
forces fall by 3-10 % from 1 s to 5 s; at dt = 1 ms it creeps at 1.1-2.6e-4 m/s and at 5 s
they are up to 35 % below the Coulomb closing's. ``kSimilar`` gives ``kLagged``'s numbers to
3 digits; ``kSap`` at 0.1 ms creeps 1.5-4x slower but its near-rigid regularisation (beta =
1) softens the gram-scale links' contacts (at 1 ms it changes the contact set); the pair's
point stiffness (1e5-1e7 N/m) changes neither forces nor creep; ``kTamsi`` (explicit
springs) fails to converge at 0.1 ms and diverges at 20 us. Frictional finger runs therefore
take 0.1 ms steps and stop at the settle rule (5), about 0.3-0.5 s after the ramp, where
their normal forces are within 1 % of the converged quasi-static Coulomb closing's (their
friction forces are not: docs/simulation.md says why). The hand keeps 1 ms: its thumb, whose
contact carries 10x a fingertip's friction, creeps at ~1e-3 m/s, and at 0.1 ms (4-5x the
wall time) short slip events still lift c above the bound (docs/simulation.md).

Rest: the settle rule
---------------------
The creep rate of the scene is the speed bound of its fastest material point,

    c = max_B ( |v_WBo| + |w_WB| rho_B )                                            (4)

over every moving body B (the digits' links, free objects), rho_B the radius about Bo of
B's collision geometry (so c bounds the speed of every point of it). The run is *settled*
when

    c < `SettleRule.creep_rate_m_per_s` at every sample of the last `SettleRule.window_s`  (5)

(after the ramp). The default bound, `CREEP_RATE_BOUND_m_per_s` = 2e-4 m/s over
`SETTLE_WINDOW_s` = 0.2 s, lies above the finger's frictional creep at 0.1 ms (3) and far
below the motion of a closing (0.1-1 m/s) or of a contact settling in (1e-3-1e-2 m/s): at
that rate a point moves 0.04 mm over the window. ``settle_rule`` (the bound) and
``creep_rate_m_per_s`` (c at the end) are reported with every result; a run that never meets
the rule ends at its time limit with ``settled: false`` and the speeds in ``unsettled_reason``.

What is reported
----------------
Contact forces, normals and points come from the plant's `ContactResults`, summed per
(digit, link, object); a contact whose friction is at least `SLIDING_CONE_FRACTION` of
mu f_n is ``sliding``, otherwise ``sticking`` (frictionless: no mode). Joints within
`AT_LIMIT_rad` of a position limit (SAP enforces the SDF's limits as constraints) are
``at_limit``. The residual is the plant's own generalized-force balance of the digits'
joints at the end,

    r = max_i | (B u + tau_elements + sum_c J_c^T F_c)_i |                          (6)

(tau_elements the force elements by inverse dynamics at zero acceleration, F_c the
contact forces on the links; joints at a limit, whose reaction SAP does not report, left
out; joint damping d v left out).

With mu = 0 the simulated rest state is the frictionless equilibrium of
`drake_hand.physics.statics.equilibrium` (the tests check it). With friction the rest state
depends on the history, and the creep (3) keeps moving a sticking contact toward its
frictionless equilibrium; docs/simulation.md compares it with the quasi-static Coulomb
closing, which sticks exactly.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg
from pydrake.geometry import (
    Box,
    Capsule,
    Convex,
    Ellipsoid,
    Mesh,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    ProximityProperties,
    Role,
    RoleAssign,
    SceneGraph,
    Shape,
    Sphere,
)
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CalcContactFrictionFromSurfaceProperties,
    ContactModel,
    CoulombFriction,
    DiscreteContactApproximation,
    MultibodyPlant,
)
from pydrake.multibody.tree import (
    CalcSpatialInertia,
    ForceElementIndex,
    JacobianWrtVariable,
    MultibodyForces,
    PdControllerGains,
    QuaternionFloatingJoint,
    RevoluteSpring,
    SpatialInertia,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_hand.errors import InputError, ModelError, SolverError
from drake_hand.physics.geometry.contact import Contact, ContactsAtRest, contact_tangent, locate_contacts
from drake_hand.physics.geometry.objects import Cylinder, validate_cylinders
from drake_hand.physics.model.finger import (
    DEFAULT_MODEL,
    Finger,
    GRAVITY_IN_PLANE_m_per_s2,
    add_finger,
    check_tendon_N,
    load_finger,
)

CYLINDER_LENGTH_m = 0.05  # the finger's cylinders, along z; longer than the finger is wide
DEFAULT_TIME_STEP_s = 1e-3
# The finger's step with friction (module docstring, (3)): 1 ms creeps 2-4x faster and loses
# up to 35 % of a force by 5 s; 0.1 ms costs ~8x the wall time per simulated second.
FRICTION_TIME_STEP_s = 1e-4
# Friction regularisation of kLagged and kTamsi (module docstring, (3)).
STICTION_TOLERANCE_m_per_s = 1e-5
# Drake's discrete contact approximations by name.
CONTACT_APPROXIMATIONS = {"sap": DiscreteContactApproximation.kSap,
                          "lagged": DiscreteContactApproximation.kLagged,
                          "similar": DiscreteContactApproximation.kSimilar,
                          "tamsi": DiscreteContactApproximation.kTamsi}
DEFAULT_CONTACT_APPROXIMATION = "lagged"
SPRING_INTEGRATIONS = ("implicit", "explicit")
# Explicit springs: symplectic Euler is stable for omega dt < 2 on an undamped mode;
# 1 leaves a factor 2 for the configuration dependence of the mass matrix.
EXPLICIT_OMEGA_DT = 1.0
# Below this step a 5 s closing takes more than 2.5e5 steps (minutes): refuse instead.
MIN_TIME_STEP_s = 2e-5
# The settle rule (5): creep-rate bound and window.
CREEP_RATE_BOUND_m_per_s = 2e-4
SETTLE_WINDOW_s = 0.2
# Legacy name of the window (the hand's release waits for the same rule).
REST_WINDOW_s = SETTLE_WINDOW_s
# A joint faster than this is no creep or closing motion (a closing finger moves at
# ~10 rad/s): the step has blown up.
UNSTABLE_SPEED_rad_per_s = 1e4
# A contact whose friction is at least this fraction of mu f_n is on the cone: "sliding".
SLIDING_CONE_FRACTION = 0.99
# A joint this close to a position limit is taken to rest on it (the limit constraint's compliance).
AT_LIMIT_rad = 1e-3
# An object placed deeper than this into the relaxed hand is refused (`Scene.check_no_overlap`).
OVERLAP_m = 1e-3
OBJECT_COLOR = np.array([0.8, 0.75, 0.6, 0.6])


def check_positive(name: str, value) -> float:
    """``value`` as a float when it is a finite number > 0, else an `InputError` naming ``name``."""
    if isinstance(value, bool):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be a finite positive number, got {value}")
    return value


# -- the settle rule ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SettleRule:
    """Rest by a creep-rate bound, (5): c of (4) below ``creep_rate_m_per_s`` over ``window_s``.

    Args:
        creep_rate_m_per_s: the bound on the fastest material point's speed (m/s, > 0).
        window_s: how long it must hold, at every sample (s, > 0).
        joint_speed_rad_per_s: optionally also every joint speed below this (rad/s).
    """

    creep_rate_m_per_s: float = CREEP_RATE_BOUND_m_per_s
    window_s: float = SETTLE_WINDOW_s
    joint_speed_rad_per_s: float | None = None

    def __post_init__(self) -> None:
        check_positive("the settle rule's creep rate (m/s)", self.creep_rate_m_per_s)
        check_positive("the settle rule's window (s)", self.window_s)
        if self.joint_speed_rad_per_s is not None:
            check_positive("the rest joint speed (rad/s)", self.joint_speed_rad_per_s)

    def quiet(self, creep_rate_m_per_s: float, joint_speed_rad_per_s: float) -> bool:
        return creep_rate_m_per_s < self.creep_rate_m_per_s and (
            self.joint_speed_rad_per_s is None or joint_speed_rad_per_s < self.joint_speed_rad_per_s)

    def as_dict(self) -> dict:
        rule = {"creep_rate_m_per_s": self.creep_rate_m_per_s, "window_s": self.window_s,
                "rule": f"max over moving bodies B of |v_Bo| + |w_B| rho_B < {self.creep_rate_m_per_s:g} m/s "
                        f"at every sample of the last {self.window_s:g} s after the ramp"}
        if self.joint_speed_rad_per_s is not None:
            rule["joint_speed_rad_per_s"] = self.joint_speed_rad_per_s
        return rule


# -- the settings of a run -----------------------------------------------------------------------


def _finite_number(name: str, value, *, low: float | None = None, high: float | None = None,
                   low_open: bool = False, high_open: bool = False) -> float:
    """``value`` as a float when it is a finite number within the bounds, else an `InputError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{name} must be a number, got {value!r}")
    value = float(value)
    inside = math.isfinite(value) and (low is None or (value > low if low_open else value >= low)) and (
        high is None or (value < high if high_open else value <= high))
    if not inside:
        bounds = f"{'(' if low_open else '['}{low if low is not None else '-inf'}, " \
                 f"{high if high is not None else 'inf'}{')' if high_open or high is None else ']'}"
        raise InputError(f"{name} must be a finite number in {bounds}, got {value!r}")
    return value


@dataclasses.dataclass(frozen=True)
class SimulationSettings:
    """The settings of a simulation run, one record for every entry point (`build_simulation`,
    `build_scene`, `simulate`, and the hand's `build_hand_scene`, `simulate_hand_grasp`,
    `resisted_force`); the constructor checks every field (an `InputError` of one line names it).

    Args:
        time_step_s: the plant's step (s, <= 0.01); None: the finger's 1 ms frictionless and
            `FRICTION_TIME_STEP_s` with friction (module docstring, (3)).
        ramp_time_s: the tendons rise from 0 over this time, then stay (s, [0, 60)).
        max_time_s: the finger's run ends here at the latest (s, finite, > ramp_time_s).
        sample_period_s: the run loop's sample period (s): the settle rule's samples, the trajectory.
        mu: friction coefficient of every hand and object geometry (None: the SDF's).
        gravity: the model's gravity on (the finger: -y of its base, in its plane; the hand:
            `GLASS_GRAVITY_P_m_per_s2`); None: the entry point's default (the finger and a fixed
            object off, a free object on).
        gravity_m_per_s2: the world's gravity vector instead (wins over ``gravity``).
        contact_approximation: one of `CONTACT_APPROXIMATIONS` (module docstring, (3)).
        spring_integration: ``implicit`` (2) or ``explicit``; None: explicit for tamsi, else implicit.
        contact_stiffness_N_per_m: the pair's point stiffness (None: the SDF's).
        dissipation_s_per_m: Hunt-Crossley dissipation (None: the SDF's).
        stiction_tolerance_m_per_s: v_s of kLagged and kTamsi.
        near_rigid_threshold: SAP's near-rigid threshold beta in [0, 1] (None: Drake's default).
        spring_damping_s: Kd = spring_damping_s k_i in (2), [0, 1) s (0: none; rest states unchanged).
        settle_rule: the rule (5) (`SettleRule`).
        max_closing_s: the hand: after the ramp, the longest wait for rule (5) before a fixed grasp
            ends or a free object is released anyway (s).
        hold_time_s: the hand: how long a released object is held (s).
        held_displacement_m, held_rotation_rad: the hand: the `HeldRule`'s bounds on a released
            object's final displacement (m) and rotation (rad, (0, pi]) from its placement (None: the
            rule's, `drake_hand.physics.geometry.objects.held_limit_m`: 10 mm, 10 deg).
    """

    time_step_s: float | None = None
    ramp_time_s: float = 0.5
    max_time_s: float = 5.0
    sample_period_s: float = 0.02
    mu: float | None = None
    gravity: bool | None = None
    gravity_m_per_s2: tuple[float, float, float] | None = None
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION
    spring_integration: str | None = None
    contact_stiffness_N_per_m: float | None = None
    dissipation_s_per_m: float | None = None
    stiction_tolerance_m_per_s: float = STICTION_TOLERANCE_m_per_s
    near_rigid_threshold: float | None = None
    spring_damping_s: float = 0.0
    settle_rule: SettleRule = SettleRule()
    max_closing_s: float = 1.0
    hold_time_s: float = 0.5
    held_displacement_m: float | None = None
    held_rotation_rad: float | None = None

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        if self.time_step_s is not None:
            put("time_step_s", _finite_number("time_step_s", self.time_step_s, low=0.0, high=0.01, low_open=True))
        put("ramp_time_s", _finite_number("ramp_time_s", self.ramp_time_s, low=0.0, high=60.0, high_open=True))
        put("max_time_s", _finite_number("max_time_s", self.max_time_s, low=self.ramp_time_s, low_open=True))
        for name in ("sample_period_s", "max_closing_s", "hold_time_s"):
            put(name, _finite_number(name, getattr(self, name), low=0.0, low_open=True))
        for name in ("contact_stiffness_N_per_m", "dissipation_s_per_m", "held_displacement_m"):
            if getattr(self, name) is not None:
                put(name, _finite_number(name, getattr(self, name), low=0.0, low_open=True))
        put("stiction_tolerance_m_per_s", _finite_number("stiction_tolerance_m_per_s",
                                                         self.stiction_tolerance_m_per_s, low=0.0, low_open=True))
        if self.mu is not None:
            put("mu", _finite_number("mu", self.mu, low=0.0))
        if self.held_rotation_rad is not None:
            put("held_rotation_rad", _finite_number("held_rotation_rad", self.held_rotation_rad, low=0.0,
                                                    high=math.pi, low_open=True))
        if self.near_rigid_threshold is not None:
            put("near_rigid_threshold", _finite_number("near_rigid_threshold", self.near_rigid_threshold,
                                                       low=0.0, high=1.0))
        put("spring_damping_s", _finite_number("spring_damping_s", self.spring_damping_s, low=0.0, high=1.0,
                                               high_open=True))
        if self.gravity is not None and not isinstance(self.gravity, (bool, np.bool_)):
            raise InputError(f"gravity must be True, False or None (the entry point's default), got {self.gravity!r}")
        if self.gravity_m_per_s2 is not None:
            try:
                gravity = np.asarray(self.gravity_m_per_s2, dtype=float)
            except (TypeError, ValueError):
                gravity = np.zeros(0)
            if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
                raise InputError(f"gravity_m_per_s2 must be a finite 3-vector (m/s^2), got {self.gravity_m_per_s2!r}")
            put("gravity_m_per_s2", tuple(float(v) for v in gravity))
        if self.contact_approximation not in CONTACT_APPROXIMATIONS:
            raise InputError(f"contact_approximation must be one of {list(CONTACT_APPROXIMATIONS)}, "
                             f"got {self.contact_approximation!r}")
        if self.spring_integration is not None and self.spring_integration not in SPRING_INTEGRATIONS:
            raise InputError(f"spring_integration must be one of {SPRING_INTEGRATIONS}, "
                             f"got {self.spring_integration!r}")
        if self.contact_approximation == "tamsi" and self.spring_integration == "implicit":
            raise InputError("the tamsi approximation has no implicit PD actuators: use spring_integration='explicit'")
        if not isinstance(self.settle_rule, SettleRule):
            raise InputError(f"settle_rule must be a SettleRule, got {self.settle_rule!r}")

    @property
    def springs(self) -> str:
        """The spring integration in effect: explicit for tamsi unless given, else implicit."""
        return self.spring_integration or ("explicit" if self.contact_approximation == "tamsi" else "implicit")

    def gravity_vector(self, default_on: bool, on_m_per_s2) -> tuple[float, float, float]:
        """The world's gravity: ``gravity_m_per_s2`` when given, else ``on_m_per_s2`` when ``gravity`` (None:
        ``default_on``) holds, else none."""
        if self.gravity_m_per_s2 is not None:
            return self.gravity_m_per_s2
        on = default_on if self.gravity is None else bool(self.gravity)
        return tuple(float(v) for v in on_m_per_s2) if on else (0.0, 0.0, 0.0)

    def replace(self, **changes) -> SimulationSettings:
        """A copy with ``changes`` (field names), checked. Two names of the settle rule are taken too:
        ``rest_speed_rad_per_s`` (its joint-speed bound) and ``rest_object_speed_m_per_s`` (its creep-rate
        bound); None for either, or ``settle_rule=None``, leaves the rule as it is."""
        rule = changes.pop("settle_rule", None) or self.settle_rule
        joint_speed = changes.pop("rest_speed_rad_per_s", None)
        creep_rate = changes.pop("rest_object_speed_m_per_s", None)
        unknown = sorted(set(changes) - {field.name for field in dataclasses.fields(self)})
        if unknown:
            raise InputError(f"unknown simulation setting(s) {', '.join(unknown)}: the settings are "
                             f"{', '.join(f.name for f in dataclasses.fields(self))}")
        if joint_speed is not None:
            rule = dataclasses.replace(rule, joint_speed_rad_per_s=joint_speed)
        if creep_rate is not None:
            rule = dataclasses.replace(rule, creep_rate_m_per_s=creep_rate)
        return dataclasses.replace(self, settle_rule=rule, **changes)

    def as_dict(self) -> dict:
        return {**{f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "settle_rule"},
                "gravity_m_per_s2": None if self.gravity_m_per_s2 is None else list(self.gravity_m_per_s2),
                "settle_rule": self.settle_rule.as_dict()}


FINGER_SETTINGS = SimulationSettings()


def resolve_settings(settings: SimulationSettings | None, default: SimulationSettings,
                     overrides: dict) -> SimulationSettings:
    """``settings`` (None: ``default``) with an entry point's keyword ``overrides`` (field names, checked)."""
    if settings is not None and not isinstance(settings, SimulationSettings):
        raise InputError(f"settings must be a SimulationSettings, got {type(settings).__name__}")
    base = settings or default
    return base.replace(**overrides) if overrides else base


# -- objects -----------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SceneObject:
    """An object of the scene: a pydrake shape at a pose, welded to the world or free.

    Args:
        shape: its collision and visual geometry (``pydrake.geometry.Shape``), in its frame O.
        X_WO: its pose in the world (the finger base frame, or the palm frame).
        mass_kg: its mass when free (then a floating body); None: welded to the world.
        spatial_inertia: M_OOo_O of a free object; None: uniform density from the shape.
        radius_m: the radius of its curved side where it has one (reports), else None.
        name: its geometry's name (None: ``object_<index>``).
    """

    shape: Shape
    X_WO: RigidTransform
    mass_kg: float | None = None
    spatial_inertia: SpatialInertia | None = None
    radius_m: float | None = None
    name: str | None = None

    @property
    def free(self) -> bool:
        return self.mass_kg is not None

    def inertia(self) -> SpatialInertia:
        if self.spatial_inertia is not None:
            return self.spatial_inertia
        from pydrake.geometry import CalcVolume

        return CalcSpatialInertia(self.shape, self.mass_kg / CalcVolume(self.shape))


def scene_object(item, *, free: bool = False) -> SceneObject:
    """A `SceneObject` of ``item`` (fixed unless ``free``):

    * a `SceneObject` as it is (``free`` needs its mass);
    * the finger's `Cylinder` (axis along z of the finger base, `CYLINDER_LENGTH_m` long);
    * the hand's `GraspCylinder` (its length, axis and mass);
    * an object with ``shape.drake_shape()``, ``shape.spatial_inertia(mass_kg)``, ``X_WO``
      and ``mass_kg`` (`drake_hand.physics.geometry.shapes.GraspObject`).
    """
    from drake_hand.physics.geometry.objects import GraspCylinder

    if isinstance(item, SceneObject):
        if free and item.mass_kg is None:
            raise InputError("a free object needs a mass (mass_kg)")
        return item if free else dataclasses.replace(item, mass_kg=None)
    if isinstance(item, Cylinder):
        if free:
            raise InputError("the finger's cylinders are fixed: use a GraspCylinder or a GraspObject for a free one")
        return SceneObject(CylinderShape(item.radius_m, CYLINDER_LENGTH_m),
                           RigidTransform([item.center_m[0], item.center_m[1], 0.0]), radius_m=item.radius_m)
    if isinstance(item, GraspCylinder):
        inertia = SpatialInertia.SolidCylinderWithMass(item.mass_kg, item.radius_m, item.length_m,
                                                       np.array([0.0, 0.0, 1.0]))
        return SceneObject(CylinderShape(item.radius_m, item.length_m), cylinder_pose(item),
                           mass_kg=item.mass_kg if free else None, spatial_inertia=inertia, radius_m=item.radius_m)
    shape = getattr(item, "shape", None)
    if shape is not None and hasattr(shape, "drake_shape") and hasattr(item, "X_WO"):
        mass = getattr(item, "mass_kg", None)
        if free and mass is None:
            raise InputError("a free object needs a mass (mass_kg)")
        return SceneObject(shape.drake_shape(), item.X_WO, mass_kg=mass if free else None,
                           spatial_inertia=shape.spatial_inertia(mass) if free else None,
                           radius_m=getattr(shape, "radius_m", None))
    raise InputError(f"the object must be a Cylinder, GraspCylinder, GraspObject or SceneObject, "
                     f"got {type(item).__name__}")


def cylinder_pose(cylinder) -> RigidTransform:
    """X_PC of a `GraspCylinder`: its frame (z along its axis, origin at its centre) in the palm frame."""
    return RigidTransform(RotationMatrix.MakeFromOneVector(np.asarray(cylinder.axis), 2),
                          np.asarray(cylinder.center_m))


def shape_radius_m(shape: Shape) -> float:
    """The radius of the smallest sphere about the shape's frame origin that holds it (for (4))."""
    if isinstance(shape, Sphere):
        return shape.radius()
    if isinstance(shape, Box):
        return 0.5 * float(np.linalg.norm(shape.size()))
    if isinstance(shape, CylinderShape):
        return math.hypot(shape.radius(), 0.5 * shape.length())
    if isinstance(shape, Capsule):
        return shape.radius() + 0.5 * shape.length()
    if isinstance(shape, Ellipsoid):
        return max(shape.a(), shape.b(), shape.c())
    if isinstance(shape, (Convex, Mesh)):
        hull = shape.GetConvexHull()   # in the shape's frame, scaled
        return max(float(np.linalg.norm(hull.vertex(i))) for i in range(hull.num_vertices()))
    raise ModelError(f"no bounding radius for a {type(shape).__name__} on a moving body")


# -- the model adapter -------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SimulatedDigit:
    """One tendon-driven digit in the plant: its name, model instance and chain (`Finger`)."""

    name: str
    instance: object
    finger: Finger


@dataclasses.dataclass(frozen=True)
class SimulatedModel:
    """How a model enters the plant: ``add(plant)`` adds its SDF to an unfinalized plant (base or
    palm welded) and returns its digits; ``palm_body`` names its palm body, if any; ``name``
    names the diagram."""

    add: Callable[[MultibodyPlant], list[SimulatedDigit]]
    name: str
    palm_body: str | None = None


def finger_model(model: str = DEFAULT_MODEL) -> SimulatedModel:
    """The finger as a hand with one digit, ``finger``."""
    finger = load_finger(model)

    def add(plant: MultibodyPlant) -> list[SimulatedDigit]:
        instances = add_finger(plant, model)
        if len(instances) != 1:
            raise ModelError(f"{model} must hold one finger model, has {len(instances)}")
        return [SimulatedDigit("finger", instances[0], finger)]

    return SimulatedModel(add, "drake_hand_finger_closing")


# -- the tendon ----------------------------------------------------------------------------------


class TendonActuation(LeafSystem):
    """The tendon as a system: tension T -> actuation u = T dL/dq of a digit's joint actuators, (1).

    L(q) = sum_i r_i q_i is the tendon length taken up over the pulleys (r_i from the
    companion file); its gradient over the plant's joint positions, mapped onto the
    actuators of ``instance``, is the generalized force per newton of tension. Input
    ``tendon_tension_N`` (1), output ``actuation`` (one entry per actuator, in
    JointActuatorIndex order).
    """

    def __init__(self, plant: MultibodyPlant, instance, finger: Finger):
        super().__init__()
        self.gradient_m = tendon_length_gradient(plant, instance, finger)
        self.DeclareVectorInputPort("tendon_tension_N", 1)
        self.DeclareVectorOutputPort("actuation", len(self.gradient_m), self._actuation)

    def _actuation(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.get_input_port(0).Eval(context)[0] * self.gradient_m)


def tendon_length_gradient(plant: MultibodyPlant, instance, finger: Finger) -> np.ndarray:
    """dL/dq of L = sum_i r_i q_i per actuator of ``instance`` (m per rad), (1).

    Each tendon joint must carry an actuator (the SDF's ``<effort>`` not 0), since the
    tendon acts through them; actuated joints off the tendon get 0.
    """
    radius_by_joint = dict(zip(finger.joint_names, finger.pulley_radii_m, strict=True))
    actuated = {}
    for index in plant.GetJointActuatorIndices(instance):
        # A revolute joint's velocity is its angle's rate: dL/dv = dL/dq = r_i.
        name = plant.get_joint_actuator(index).joint().name()
        actuated[name] = radius_by_joint.get(name, 0.0)
    missing = [name for name in finger.joint_names if name not in actuated]
    if missing:
        raise ModelError(f"{finger.model}: joints {missing} have no actuator (<effort>0</effort> in the SDF?): "
                         "the simulation applies the tendon through one actuator per joint")
    return np.array([actuated[plant.get_joint_actuator(index).joint().name()]
                     for index in plant.GetJointActuatorIndices(instance)])


def joint_springs(plant: MultibodyPlant, instance) -> dict[str, RevoluteSpring]:
    """The plant's `RevoluteSpring`s of ``instance``, by joint name."""
    by_joint = {}
    for index in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(index))
        if isinstance(element, RevoluteSpring) and element.joint().model_instance() == instance:
            by_joint[element.joint().name()] = element
    return by_joint


def highest_joint_mode_rad_per_s(plant: MultibodyPlant, plant_context, springs: Sequence[RevoluteSpring]) -> float:
    """omega_max = sqrt(lambda_max(K, M)): the fastest joint mode of the springs about the context's q.

    K is diagonal (each spring's default stiffness on its joint's velocity), M the plant's
    mass matrix at the context's configuration (a free object's rows left out: no spring).
    """
    stiffness = np.zeros(plant.num_velocities())
    for spring in springs:
        stiffness[spring.joint().velocity_start()] += spring.default_stiffness()
    rows = np.flatnonzero(stiffness > 0)
    if not rows.size:
        return 0.0
    mass = plant.CalcMassMatrix(plant_context)
    # Eliminating the unsprung coordinates (Schur complement) would raise omega only for coupled
    # rows; the joints' own block is what the step must resolve.
    eigenvalues = scipy.linalg.eigh(np.diag(stiffness[rows]), mass[np.ix_(rows, rows)], eigvals_only=True)
    return float(np.sqrt(max(float(np.max(eigenvalues)), 0.0)))


def stable_time_step(requested_s: float, highest_mode_rad_per_s: float) -> float:
    """The explicit-spring time step: ``requested_s`` or less, omega_max dt <= EXPLICIT_OMEGA_DT.

    Raises a `ModelError` naming the numbers when that step is below MIN_TIME_STEP_s.
    """
    if highest_mode_rad_per_s * requested_s <= EXPLICIT_OMEGA_DT:
        return requested_s
    step = EXPLICIT_OMEGA_DT / highest_mode_rad_per_s
    if step < MIN_TIME_STEP_s:
        raise ModelError(
            f"the stiffest joint mode has omega = {highest_mode_rad_per_s:.3g} rad/s: explicit springs need a time "
            f"step <= {step:.2g} s, below the {MIN_TIME_STEP_s:g} s floor; use spring_integration='implicit'"
        )
    return step


# -- the scene ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SimulatedContact:
    """One touching (digit, link, object), its point pairs summed; world-frame vectors.

    ``force_N`` is the force the digit (or the palm: digit ``palm``, link 0) applies on the
    object, ``normal`` the unit normal from the hand into the object.
    """

    digit: str
    link: int
    object: int
    force_N: np.ndarray
    normal: np.ndarray
    point_m: np.ndarray
    mu: float

    @property
    def normal_force_N(self) -> float:
        return float(self.force_N @ self.normal)

    @property
    def friction_N(self) -> np.ndarray:
        return self.force_N - self.normal_force_N * self.normal

    @property
    def mode(self) -> str | None:
        """``sliding`` on the cone (>= SLIDING_CONE_FRACTION mu f_n), else ``sticking``; None frictionless."""
        if self.mu <= 0:
            return None
        on_cone = np.linalg.norm(self.friction_N) >= SLIDING_CONE_FRACTION * self.mu * max(self.normal_force_N, 0.0)
        return "sliding" if on_cone else "sticking"


@dataclasses.dataclass
class Scene:
    """The simulation diagram and what is needed to read it (see `build_simulation`)."""

    diagram: object
    plant: MultibodyPlant
    scene_graph: SceneGraph
    digits: tuple[SimulatedDigit, ...]
    objects: tuple[SceneObject, ...]
    object_geometries: dict  # GeometryId -> object index
    object_bodies: tuple  # per object its body (None when welded)
    object_joints: tuple  # per object its floating joint (None when welded)
    tendon_N: dict[str, float]
    tendons: dict[str, PiecewisePolynomial]
    ramp_time_s: float
    time_step_s: float
    approximation: str
    spring_integration: str
    springs: tuple[RevoluteSpring, ...]
    highest_mode_rad_per_s: float
    body_labels: dict  # BodyIndex -> (digit, link); the palm ("palm", 0)
    moving_bodies: tuple  # (body, rho_B) per body of (4)
    joint_index: dict[str, np.ndarray]  # digit -> tendon joints' position indices, article order
    velocity_index: np.ndarray  # the digits' joint velocities
    friction: float = 0.0
    visualizer: MeshcatVisualizer | None = None
    push: object = None
    palm_body: str | None = None

    # -- the finger's names
    @property
    def finger(self) -> Finger:
        return self.digits[0].finger

    @property
    def instance(self):
        return self.digits[0].instance

    @property
    def q_index(self) -> np.ndarray:
        """The first digit's tendon joints' position indices (the finger's q, article order)."""
        return self.joint_index[self.digits[0].name]

    def positions(self, plant_context) -> np.ndarray:
        """The first digit's joint angles in article order (the finger's q)."""
        return self.plant.GetPositions(plant_context)[self.q_index].copy()

    def tendon_at(self, t: float, digit: str | None = None) -> float:
        return float(self.tendons[digit or self.digits[0].name].value(t)[0, 0])

    # -- state
    def prepare(self, plant_context) -> None:
        """The relaxed model (every sprung joint at its spring's rest angle, within its limits) and,
        when implicit, the `RevoluteSpring`s zeroed whose law the actuators' PD gains carry, (2)."""
        for spring in self.springs:
            joint = spring.joint()
            joint.set_angle(plant_context, float(np.clip(spring.default_nominal_angle(),
                                                         joint.position_lower_limits()[0],
                                                         joint.position_upper_limits()[0])))
            if self.spring_integration == "implicit":
                spring.SetStiffness(plant_context, 0.0)

    def digit_positions(self, plant_context) -> dict[str, np.ndarray]:
        """Per digit its tendon joints' angles in article order."""
        q = self.plant.GetPositions(plant_context)
        return {name: q[index].copy() for name, index in self.joint_index.items()}

    def joint_angles(self, plant_context) -> dict[str, dict[str, float]]:
        """Per digit every one-dof joint's angle by joint name."""
        return {digit.name: {self.plant.get_joint(index).name(): float(self.plant.get_joint(index).GetOnePosition(
            plant_context)) for index in self.plant.GetJointIndices(digit.instance)
            if self.plant.get_joint(index).num_positions() == 1} for digit in self.digits}

    def object_pose(self, plant_context, index: int = 0) -> RigidTransform:
        body = self.object_bodies[index]
        return self.objects[index].X_WO if body is None else body.EvalPoseInWorld(plant_context)

    def max_joint_speed(self, plant_context) -> float:
        v = self.plant.GetVelocities(plant_context)[self.velocity_index]
        return float(np.max(np.abs(v))) if v.size else 0.0

    def object_speed_m_per_s(self, plant_context) -> float:
        """The fastest point of the free objects, |v_Bo| + |w| rho_B (4); 0 when all are welded."""
        return max((_body_speed(body, rho, plant_context) for body, rho in self.moving_bodies
                    if body in self.object_bodies), default=0.0)

    def creep_rate_m_per_s(self, plant_context) -> float:
        """c of (4): the speed bound of the fastest material point of every moving body."""
        return max((_body_speed(body, rho, plant_context) for body, rho in self.moving_bodies), default=0.0)

    def joints_at_limit(self, plant_context) -> tuple[tuple[str, str], ...]:
        """(digit, joint) of every digit joint within `AT_LIMIT_rad` of a position limit."""
        at_limit = []
        for digit in self.digits:
            for index in self.plant.GetJointIndices(digit.instance):
                joint = self.plant.get_joint(index)
                if joint.num_positions() != 1:
                    continue
                q = joint.GetOnePosition(plant_context)
                if (q > joint.position_upper_limits()[0] - AT_LIMIT_rad
                        or q < joint.position_lower_limits()[0] + AT_LIMIT_rad):
                    at_limit.append((digit.name, joint.name()))
        return tuple(at_limit)

    # -- contact
    def pair_mu(self, hand_geometry, object_geometry) -> float:
        """A pair's dynamic friction as Drake combines it (``CalcContactFrictionFromSurfaceProperties``:
        2 mu_a mu_b / (mu_a + mu_b)); a geometry without friction counts as mu = 0."""
        inspector = self.scene_graph.model_inspector()
        a, b = (_dynamic_friction(inspector, g) or 0.0 for g in (hand_geometry, object_geometry))
        return float(CalcContactFrictionFromSurfaceProperties(CoulombFriction(a, a), CoulombFriction(b, b))
                     .dynamic_friction())

    def point_pairs(self, plant_context):
        """(label, object, force on the object, normal hand -> object, point, hand body, pair mu, slip speed)
        per hand-object point pair of `ContactResults` (digit-digit pairs left out)."""
        results = self.plant.get_contact_results_output_port().Eval(plant_context)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            # contact_force() acts on body B; nhat_BA_W points from B into A.
            if pair.id_A in self.object_geometries:
                mine, other, body = pair.id_A, pair.id_B, info.bodyB_index()
                force, normal = -info.contact_force(), pair.nhat_BA_W
            elif pair.id_B in self.object_geometries:
                mine, other, body = pair.id_B, pair.id_A, info.bodyA_index()
                force, normal = info.contact_force(), -pair.nhat_BA_W
            else:
                continue
            if body not in self.body_labels:
                continue  # object-object
            yield (self.body_labels[body], self.object_geometries[mine], np.asarray(force), np.asarray(normal),
                   np.asarray(info.contact_point()), body, self.pair_mu(other, mine), info.slip_speed())

    def contacts(self, plant_context) -> list[SimulatedContact]:
        """One `SimulatedContact` per touching (digit, link, object), digits in the model's order."""
        totals: dict[tuple[str, int, int], list] = {}
        for (digit, link), index, force, normal, point, _, mu, _ in self.point_pairs(plant_context):
            entry = totals.setdefault((digit, link, index), [np.zeros(3), np.zeros(3), np.zeros(3), 0, mu])
            entry[0] += force
            # Normals weighted by their normal force (a unit weight keeps a force-free pair's normal).
            entry[1] += normal * (1.0 + max(float(force @ normal), 0.0) * 1e6)
            entry[2] += point
            entry[3] += 1
        order = {digit.name: i for i, digit in enumerate(self.digits)}
        return [SimulatedContact(digit, link, index, force, normal_sum / np.linalg.norm(normal_sum),
                                 point_sum / count, mu)
                for (digit, link, index), (force, normal_sum, point_sum, count, mu)
                in sorted(totals.items(), key=lambda item: (order.get(item[0][0], len(order)), item[0][1:]))]

    def max_slip_speed_m_per_s(self, plant_context) -> float:
        return max((slip for *_, slip in self.point_pairs(plant_context)), default=0.0)

    def residual_Nm(self, plant_context) -> float:
        """r of (6): the digits' joints' generalized-force balance, all from the plant."""
        plant = self.plant
        zero = np.zeros(plant.num_velocities())
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(plant_context, forces)
        tau = (plant.CalcInverseDynamics(plant_context, zero, MultibodyForces(plant))
               - plant.CalcInverseDynamics(plant_context, zero, forces))
        tau = tau + plant.MakeActuationMatrix() @ plant.get_net_actuation_output_port().Eval(plant_context)
        world = plant.world_frame()
        for _, _, force, _, point, body_index, _, _ in self.point_pairs(plant_context):
            frame = plant.get_body(body_index).body_frame()
            p_BoC_B = frame.CalcPoseInWorld(plant_context).inverse() @ point
            J_WC = plant.CalcJacobianTranslationalVelocity(plant_context, JacobianWrtVariable.kV, frame, p_BoC_B,
                                                           world, world)
            tau = tau - J_WC.T @ force
        limited = {self.plant.GetJointByName(name, self._instance(digit)).velocity_start()
                   for digit, name in self.joints_at_limit(plant_context)}
        rows = [v for v in self.velocity_index if v not in limited]
        return float(np.max(np.abs(tau[rows]))) if rows else 0.0

    def _instance(self, digit_name: str):
        return next(digit.instance for digit in self.digits if digit.name == digit_name)

    def check_no_overlap(self, plant_context) -> None:
        """Raises InputError when a placed object overlaps the relaxed model by more than `OVERLAP_m`."""
        query = self.plant.get_geometry_query_input_port().Eval(plant_context)
        inspector = query.inspector()
        overlaps = []
        for pair in query.ComputePointPairPenetration():
            mine = [g for g in (pair.id_A, pair.id_B) if g in self.object_geometries]
            if len(mine) != 1 or pair.depth <= OVERLAP_m:
                continue
            other = pair.id_B if pair.id_A == mine[0] else pair.id_A
            body = self.plant.GetBodyFromFrameId(inspector.GetFrameId(other))
            digit, link = self.body_labels.get(body.index(), ("palm", 0))
            overlaps.append((pair.depth, "the palm" if digit == "palm" else f"{digit} link {link}"))
        if self.palm_body is not None:
            # A welded object and the palm are both fixed to the world: their pair is filtered out
            # of contact, so measure the palm's overlap directly.
            palm = self.plant.GetBodyByName(self.palm_body)
            for geometry, index in self.object_geometries.items():
                if self.object_bodies[index] is not None:
                    continue
                for palm_geometry in self.plant.GetCollisionGeometriesForBody(palm):
                    depth = -query.ComputeSignedDistancePairClosestPoints(geometry, palm_geometry).distance
                    if depth > OVERLAP_m:
                        overlaps.append((depth, "the palm"))
        if overlaps:
            listed = ", ".join(f"{where} by {depth * 1e3:.1f} mm" for depth, where in sorted(overlaps, reverse=True))
            raise InputError(f"the object overlaps the relaxed hand ({listed}): place it clear of the hand")


def _body_speed(body, rho_m: float, plant_context) -> float:
    V = body.EvalSpatialVelocityInWorld(plant_context)
    return float(np.linalg.norm(V.translational()) + np.linalg.norm(V.rotational()) * rho_m)


def _body_radius_m(plant: MultibodyPlant, inspector, body) -> float:
    """rho_B of (4): the largest |p_BoGo| + shape radius over the body's collision geometries."""
    radius = 0.0
    for geometry in plant.GetCollisionGeometriesForBody(body):
        X_BG = inspector.GetPoseInFrame(geometry)
        radius = max(radius, float(np.linalg.norm(X_BG.translation())) + shape_radius_m(inspector.GetShape(geometry)))
    return radius


def build_simulation(
    model: SimulatedModel,
    objects: Sequence[SceneObject],
    tendon_N: dict[str, float],
    settings: SimulationSettings | None = None,
    *,
    push: Callable | None = None,
    meshcat=None,
    contact_arrows: bool = False,
    **overrides,
) -> Scene:
    """The diagram of ``model`` with ``objects``: discrete plant (point contact), scene graph, per digit
    a tension ramp (``<digit>_tendon_source``) into `TendonActuation` (``<digit>_tendon``) into its
    actuation input (and, implicit springs, ``<digit>_spring_rest_angles`` into its desired state);
    with ``meshcat`` a MeshcatVisualizer (and, ``contact_arrows``, a ContactVisualizer).

    Args:
        tendon_N: tension per digit name (N).
        settings: the run's `SimulationSettings` (None: the defaults); ``overrides`` change its fields
            (`SimulationSettings.replace`). The gravity is ``gravity_m_per_s2`` (none when None: the
            entry points resolve ``gravity``); a ``time_step_s`` of None is `DEFAULT_TIME_STEP_s`.
        push: ``push(builder, plant, scene_objects_bodies) -> system`` adds a system on the plant's
            applied spatial force input (the hand's `ObjectPush`), or None.
    """
    settings = resolve_settings(settings, FINGER_SETTINGS, overrides)
    gravity_m_per_s2 = settings.gravity_m_per_s2 or (0.0, 0.0, 0.0)
    mu, contact_stiffness_N_per_m = settings.mu, settings.contact_stiffness_N_per_m
    dissipation_s_per_m, ramp_time_s = settings.dissipation_s_per_m, settings.ramp_time_s
    contact_approximation, spring_integration = settings.contact_approximation, settings.springs
    spring_damping_s = settings.spring_damping_s
    time_step_s = settings.time_step_s or DEFAULT_TIME_STEP_s
    gravity = np.asarray(gravity_m_per_s2, dtype=float)
    objects = tuple(objects)
    if spring_integration == "explicit":
        # The step depends on the plant's modes: measure them on a plant of our own first.
        probe = MultibodyPlant(time_step_s)
        probe_digits = model.add(probe)
        probe.Finalize()
        probe_springs = [s for d in probe_digits for s in joint_springs(probe, d.instance).values()]
        time_step_s = stable_time_step(time_step_s, highest_joint_mode_rad_per_s(
            probe, probe.CreateDefaultContext(), probe_springs))

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step_s)
    digits = tuple(model.add(plant))
    unknown = sorted(set(tendon_N) - {digit.name for digit in digits})
    if unknown:
        raise InputError(f"tendon tensions name digits {unknown} that are not among {[d.name for d in digits]}")
    tensions = {digit.name: check_tendon_N(tendon_N.get(digit.name, 0.0), f"the {digit.name} tendon")
                for digit in digits}
    plant.mutable_gravity_field().set_gravity_vector(gravity)
    plant.set_contact_model(ContactModel.kPoint)
    plant.set_discrete_contact_approximation(CONTACT_APPROXIMATIONS[contact_approximation])
    plant.set_stiction_tolerance(settings.stiction_tolerance_m_per_s)
    if settings.near_rigid_threshold is not None:
        plant.set_sap_near_rigid_threshold(settings.near_rigid_threshold)

    # Contact properties: the SDF's, copied onto every object; overrides on both sides.
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    first = digits[0]
    link_geometries = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(first.finger.link_names[0],
                                                                               first.instance))
    if not link_geometries or inspector.GetProximityProperties(link_geometries[0]) is None:
        raise ModelError(f"{first.finger.model}: {first.finger.link_names[0]} has no collision geometry with "
                         "proximity properties (the objects copy them)")

    def with_overrides(properties) -> ProximityProperties:
        properties = ProximityProperties(properties)
        if mu is not None:
            properties.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
        if contact_stiffness_N_per_m is not None:
            # Two equal sides in series make the pair's stiffness.
            properties.UpdateProperty("material", "point_contact_stiffness", 2.0 * float(contact_stiffness_N_per_m))
        if dissipation_s_per_m is not None:
            properties.UpdateProperty("material", "hunt_crossley_dissipation", float(dissipation_s_per_m))
        return properties

    model_bodies = [plant.get_body(index) for digit in digits for index in plant.GetBodyIndices(digit.instance)]
    if model.palm_body is not None:
        model_bodies.append(plant.GetBodyByName(model.palm_body))
    if mu is not None or contact_stiffness_N_per_m is not None or dissipation_s_per_m is not None:
        for body in {body.index(): body for body in model_bodies}.values():
            for geometry in plant.GetCollisionGeometriesForBody(body):
                scene_graph.AssignRole(source, geometry, with_overrides(inspector.GetProximityProperties(geometry)),
                                       RoleAssign.kReplace)
    template = with_overrides(inspector.GetProximityProperties(link_geometries[0]))
    object_geometries, object_bodies, object_joints = {}, [], []
    for index, item in enumerate(objects):
        name = item.name or f"object_{index}"
        if item.free:
            instance = plant.AddModelInstance(name)
            body = plant.AddRigidBody(name, instance, item.inertia())
            joint = plant.AddJoint(QuaternionFloatingJoint(f"{name}_free", plant.world_frame(), body.body_frame()))
            frame_body, X_BO = body, RigidTransform()
        else:
            body = joint = None
            frame_body, X_BO = plant.world_body(), item.X_WO
        geometry = plant.RegisterCollisionGeometry(frame_body, X_BO, item.shape, name, template)
        plant.RegisterVisualGeometry(frame_body, X_BO, item.shape, f"{name}_visual", OBJECT_COLOR)
        object_geometries[geometry] = index
        object_bodies.append(body)
        object_joints.append(joint)
    # Self-contact inside a digit is excluded by the SDF's collision filter groups.
    plant.Finalize()
    for item, joint in zip(objects, object_joints):
        if joint is not None:
            joint.SetDefaultPose(item.X_WO)

    springs, joint_index, tendons, velocity_index = [], {}, {}, []
    body_labels = {}
    if model.palm_body is not None:
        body_labels[plant.GetBodyByName(model.palm_body).index()] = ("palm", 0)
    moving = []
    for digit in digits:
        by_joint = joint_springs(plant, digit.instance)
        desired = []
        for index in plant.GetJointActuatorIndices(digit.instance):
            actuator = plant.get_joint_actuator(index)
            spring = by_joint.get(actuator.joint().name())
            if spring is None:
                raise ModelError(f"{digit.finger.model}: joint {actuator.joint().name()} has an actuator but no "
                                 "spring (the simulation carries each spring in its actuator's PD law)")
            if spring_integration == "implicit":
                actuator.set_controller_gains(PdControllerGains(
                    p=spring.default_stiffness(), d=spring_damping_s * spring.default_stiffness()))  # (2)
            desired.append(spring.default_nominal_angle())
            springs.append(spring)
        if spring_integration == "implicit":
            rest = builder.AddSystem(ConstantVectorSource(np.concatenate([desired, np.zeros(len(desired))])))
            rest.set_name(f"{digit.name}_spring_rest_angles")
            builder.Connect(rest.get_output_port(), plant.get_desired_state_input_port(digit.instance))
        tendon = builder.AddSystem(TendonActuation(plant, digit.instance, digit.finger))
        tendon.set_name(f"{digit.name}_tendon")
        end = max(float(ramp_time_s), 1e-9)
        tension = PiecewisePolynomial.FirstOrderHold([0.0, end, end + 1e6],
                                                     np.array([[0.0, tensions[digit.name], tensions[digit.name]]]))
        source_system = builder.AddSystem(TrajectorySource(tension))
        source_system.set_name(f"{digit.name}_tendon_source")
        builder.Connect(source_system.get_output_port(), tendon.get_input_port(0))
        builder.Connect(tendon.get_output_port(0), plant.get_actuation_input_port(digit.instance))
        tendons[digit.name] = tension
        joint_index[digit.name] = np.array([plant.GetJointByName(name, digit.instance).position_start()
                                            for name in digit.finger.joint_names])
        for link, name in enumerate(digit.finger.link_names, start=1):
            body_labels[plant.GetBodyByName(name, digit.instance).index()] = (digit.name, link)
        for index in plant.GetJointIndices(digit.instance):
            joint = plant.get_joint(index)
            velocity_index.extend(range(joint.velocity_start(), joint.velocity_start() + joint.num_velocities()))
        for index in plant.GetBodyIndices(digit.instance):
            body = plant.get_body(index)
            if not plant.IsAnchored(body):
                moving.append((body, _body_radius_m(plant, inspector, body)))
    for item, body in zip(objects, object_bodies):
        if body is not None:
            moving.append((body, shape_radius_m(item.shape)))
    pusher = push(builder, plant, object_bodies) if push is not None else None
    visualizer = None
    if meshcat is not None:
        parameters = MeshcatVisualizerParams()
        parameters.role = Role.kIllustration
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, parameters)
        if contact_arrows:
            from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

            contact_parameters = ContactVisualizerParams()
            contact_parameters.newtons_per_meter = 50.0  # 1 N drawn 20 mm long
            contact_parameters.radius = 0.001
            ContactVisualizer.AddToBuilder(builder, plant, meshcat, contact_parameters)
    diagram = builder.Build()
    diagram.set_name(model.name)
    highest = highest_joint_mode_rad_per_s(plant, plant.CreateDefaultContext(), springs)
    friction = mu if mu is not None else (_dynamic_friction(inspector, link_geometries[0]) or 0.0)
    return Scene(
        diagram=diagram, plant=plant, scene_graph=scene_graph, digits=digits, objects=objects,
        object_geometries=object_geometries, object_bodies=tuple(object_bodies), object_joints=tuple(object_joints),
        tendon_N=tensions, tendons=tendons,
        ramp_time_s=float(ramp_time_s), time_step_s=float(time_step_s), approximation=contact_approximation,
        spring_integration=spring_integration, springs=tuple(springs), highest_mode_rad_per_s=highest,
        body_labels=body_labels, moving_bodies=tuple(moving),
        joint_index=joint_index,
        velocity_index=np.array(sorted(velocity_index), dtype=int), friction=float(friction),
        visualizer=visualizer, push=pusher, palm_body=model.palm_body)


def _dynamic_friction(inspector, geometry) -> float | None:
    """A geometry's ``drake:mu_dynamic`` (None when it has none)."""
    properties = inspector.GetProximityProperties(geometry)
    if properties is None or not properties.HasProperty("material", "coulomb_friction"):
        return None
    return float(properties.GetProperty("material", "coulomb_friction").dynamic_friction())


# -- the run loop --------------------------------------------------------------------------------


class SimulationRun:
    """A simulator on a `Scene`, advanced one sample at a time with the checks every run shares.

    ``sampler(scene, plant_context, t)``, when given, returns what to record at each sample
    (in ``trajectory``, from t = 0). Every sample's creep rate (4) and joint speed are kept
    for the settle rule (5).
    """

    def __init__(self, scene: Scene, sample_period_s: float, sampler=None, *, check_overlap: bool = False):
        self.scene = scene
        self.simulator = Simulator(scene.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = scene.plant.GetMyContextFromRoot(self.context)
        scene.prepare(self.plant_context)
        if check_overlap:
            scene.check_no_overlap(self.plant_context)
        self.sample_period_s = check_positive("sample_period_s", sample_period_s)
        self.sampler = sampler
        self.trajectory: list = []
        self.X_WO0 = scene.object_pose(self.plant_context) if scene.objects else RigidTransform()
        self.quiet_since: float | None = None
        self.sample()

    @property
    def time_s(self) -> float:
        return float(self.context.get_time())

    def displacement(self, X_WO0: RigidTransform | None = None, index: int = 0) -> tuple[np.ndarray, float]:
        """The object's centre, now minus ``X_WO0`` (default: as placed), and its rotation angle."""
        X0 = X_WO0 or self.X_WO0
        X = self.scene.object_pose(self.plant_context, index)
        angle = (X0.rotation().inverse() @ X.rotation()).ToAngleAxis().angle()
        return X.translation() - X0.translation(), float(angle)

    def step(self) -> None:
        """Advances one sample; raises SolverError when the state blows up or the solver fails."""
        scene = self.scene
        t = self.time_s + self.sample_period_s
        try:
            self.simulator.AdvanceTo(t)
        except RuntimeError as error:
            first = str(error).strip().splitlines()[0] if str(error).strip() else repr(error)
            raise SolverError(f"the simulation failed at t = {t:.3f} s (time step {scene.time_step_s:g} s, "
                              f"{scene.approximation}): {first}") from None
        v = scene.plant.GetVelocities(self.plant_context)
        speed = scene.max_joint_speed(self.plant_context)
        if not np.all(np.isfinite(v)) or speed > UNSTABLE_SPEED_rad_per_s:
            raise SolverError(f"the simulation diverged at t = {t:.3f} s (joint speed {speed:.3g} rad/s, time step "
                              f"{scene.time_step_s:g} s, stiffest joint mode {scene.highest_mode_rad_per_s:.3g} "
                              "rad/s): lower time_step_s")
        self.sample()

    def sample(self) -> None:
        if self.sampler is not None:
            self.trajectory.append(self.sampler(self.scene, self.plant_context, self.time_s))

    def quiet(self, rule: SettleRule, earliest_s: float) -> bool:
        """Updates and returns whether rule (5) holds now: quiet since at least ``rule.window_s``."""
        scene, plant_context = self.scene, self.plant_context
        if self.time_s >= earliest_s - 1e-9 and rule.quiet(scene.creep_rate_m_per_s(plant_context),
                                                         scene.max_joint_speed(plant_context)):
            self.quiet_since = self.time_s if self.quiet_since is None else self.quiet_since
            return self.time_s - self.quiet_since >= rule.window_s - 1e-9
        self.quiet_since = None
        return False

    def run_until_rest(self, end_s: float, earliest_s: float, rule: SettleRule, stop=None) -> bool:
        """Advances until rule (5) holds (counted from ``earliest_s``) or to ``end_s``; True at rest.

        ``stop()`` returning True ends the run early (not at rest).
        """
        self.quiet_since = None
        while self.time_s < end_s - 1e-9:
            self.step()
            if stop is not None and stop():
                return False
            if self.quiet(rule, earliest_s):
                return True
        return False

    def status(self, rule: SettleRule) -> dict:
        """The end state's speeds and the rule, for results."""
        scene, plant_context = self.scene, self.plant_context
        return {"creep_rate_m_per_s": scene.creep_rate_m_per_s(plant_context),
                "max_joint_speed_rad_per_s": scene.max_joint_speed(plant_context),
                "object_speed_m_per_s": scene.object_speed_m_per_s(plant_context),
                "max_slip_speed_m_per_s": scene.max_slip_speed_m_per_s(plant_context),
                "settle_rule": rule.as_dict()}


def unsettled_reason(status: dict, rule: SettleRule, time_s: float, friction: float) -> str:
    """Why a run did not meet rule (5), with its speeds."""
    reason = (f"at {time_s:.2f} s the creep rate is {status['creep_rate_m_per_s']:.1e} m/s (bound "
              f"{rule.creep_rate_m_per_s:g} m/s over {rule.window_s:g} s), joints at up to "
              f"{status['max_joint_speed_rad_per_s']:.1e} rad/s")
    if status["object_speed_m_per_s"]:
        reason += f", the object at {status['object_speed_m_per_s']:.1e} m/s"
    if friction > 0:
        reason += (f", contacts slip at up to {status['max_slip_speed_m_per_s']:.1e} m/s: the creep of the "
                   "regularised friction (drake_hand.physics.simulation.sap)")
    return reason


# -- the finger ----------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SimulationResult(ContactsAtRest):
    """Rest state of the finger's simulation.

    Args:
        q_rad: joint angles at the end.
        tendon_N: the final tension.
        contacts: per (link, cylinder) contact, by link, with its mode.
        settled: rule (5) held at the end (``settle_rule``).
        sim_time_s: simulated time.
        wall_time_s: wall-clock time of the simulation.
        max_speed_rad_per_s: largest joint speed at the end.
        residual_Nm: r of (6) at the end (how static it is).
        trajectory: (time_s, q_rad, tendon_N, contacts) samples, for recordings.
        time_step_s: the time step used.
        highest_mode_rad_per_s: omega_max of the joint springs (see `highest_joint_mode_rad_per_s`).
        spring_integration: "implicit" or "explicit" (module docstring).
        max_slip_speed_m_per_s: largest contact slip speed at the end (`ContactResults`).
        unsettled_reason: why the run did not come to rest (None when settled).
        creep_rate_m_per_s: c of (4) at the end.
        settle_rule: the rule (`SettleRule.as_dict`).
        at_limit: links (1..n) whose joint ends within `AT_LIMIT_rad` of a position limit.
        contact_approximation: Drake's discrete approximation used.
    """

    q_rad: np.ndarray
    tendon_N: float
    contacts: tuple[Contact, ...]
    settled: bool
    sim_time_s: float
    wall_time_s: float
    max_speed_rad_per_s: float
    residual_Nm: float
    trajectory: tuple[tuple[float, np.ndarray, float, tuple[Contact, ...]], ...]
    time_step_s: float = DEFAULT_TIME_STEP_s
    highest_mode_rad_per_s: float = math.nan
    spring_integration: str = "implicit"
    max_slip_speed_m_per_s: float = 0.0
    unsettled_reason: str | None = None
    creep_rate_m_per_s: float = math.nan
    settle_rule: dict = dataclasses.field(default_factory=dict)
    at_limit: tuple[int, ...] = ()
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION

    def as_dict(self) -> dict:
        return {
            **self.rest_state_dict(), "settled": self.settled, "unsettled_reason": self.unsettled_reason,
            "creep_rate_m_per_s": self.creep_rate_m_per_s, "settle_rule": dict(self.settle_rule),
            "sim_time_s": self.sim_time_s, "wall_time_s": self.wall_time_s,
            "max_speed_rad_per_s": self.max_speed_rad_per_s, "max_slip_speed_m_per_s": self.max_slip_speed_m_per_s,
            "at_limit": list(self.at_limit), "time_step_s": self.time_step_s,
            "contact_approximation": self.contact_approximation, "spring_integration": self.spring_integration,
        }


def sdf_friction(model: str = DEFAULT_MODEL) -> float:
    """The dynamic friction coefficient of the finger's first link in the SDF (``drake:mu_dynamic``)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, DEFAULT_TIME_STEP_s)
    (instance,) = add_finger(plant, model)
    finger = load_finger(model)
    geometries = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(finger.link_names[0], instance))
    friction = _dynamic_friction(scene_graph.model_inspector(), geometries[0]) if geometries else None
    if friction is None:
        raise ModelError(f"{model}: {finger.link_names[0]} has no collision geometry with drake:mu_dynamic")
    return friction


def build_scene(cylinders: Sequence[Cylinder], tendon_N: float, settings: SimulationSettings | None = None, *,
                model: str = DEFAULT_MODEL, meshcat=None, **overrides) -> Scene:
    """The finger's diagram (`build_simulation` of `finger_model` with its fixed ``cylinders``: the planar
    `Cylinder`s or any `shapes.GraspObject`, finger base frame).

    ``settings`` (None: `FINGER_SETTINGS`) with ``overrides`` of its fields; its ``time_step_s`` None
    picks DEFAULT_TIME_STEP_s without friction and FRICTION_TIME_STEP_s with it, its ``gravity`` is
    the finger plane's (-y of the base, `GRAVITY_IN_PLANE_m_per_s2`), off by default.
    """
    settings = resolve_settings(settings, FINGER_SETTINGS, overrides)
    finger = load_finger(model)
    # Cylinders of the finger plane are checked against the palm and the open finger; other objects
    # (`shapes.GraspObject`) as they are (the quasi-static solver checks them against the open finger).
    planar = iter(validate_cylinders(finger, [c for c in cylinders if isinstance(c, Cylinder)]))
    cylinders = [next(planar) if isinstance(c, Cylinder) else c for c in cylinders]
    time_step_s = settings.time_step_s
    if time_step_s is None:
        friction = settings.mu if settings.mu is not None else sdf_friction(model)
        time_step_s = FRICTION_TIME_STEP_s if friction and friction > 0 else DEFAULT_TIME_STEP_s
    objects = [dataclasses.replace(scene_object(c), name=f"cylinder_{i}" if isinstance(c, Cylinder) else f"object_{i}")
               for i, c in enumerate(cylinders)]
    return build_simulation(
        finger_model(model), objects, {"finger": tendon_N},
        settings.replace(time_step_s=time_step_s,
                         gravity_m_per_s2=settings.gravity_vector(False, GRAVITY_IN_PLANE_m_per_s2)),
        meshcat=meshcat)


def finger_contacts(scene: Scene, plant_context) -> list[Contact]:
    """The finger's contacts in its plane (`Contact`: normal and tangential force, 2D point), by link."""
    contacts = []
    for contact in scene.contacts(plant_context):
        if contact.digit == "palm":
            continue
        normal = contact.normal[:2] / np.linalg.norm(contact.normal[:2])
        tangent = contact_tangent(normal)  # t = -E n: along the link for a face contact
        force = contact.force_N[:2]
        contacts.append(Contact(
            link=contact.link, object=contact.object, normal_force_N=float(force @ normal),
            # Contact's convention: the friction force of the object on the link, along t.
            tangential_force_N=float(-force @ tangent),
            point_m=(float(contact.point_m[0]), float(contact.point_m[1])), mode=contact.mode))
    return sorted(contacts, key=lambda c: (c.link, c.object))


def simulate(cylinders: Sequence[Cylinder], tendon_N: float, settings: SimulationSettings | None = None, *,
             model: str = DEFAULT_MODEL, meshcat=None, **overrides) -> SimulationResult:
    """Simulates the finger closing on ``cylinders`` until rule (5) holds or ``max_time_s`` (module docstring).

    ``settings`` (None: `FINGER_SETTINGS`) with ``overrides`` of its fields (`SimulationSettings.replace`,
    e.g. ``mu=0.5, time_step_s=1e-3``; ``rest_speed_rad_per_s`` adds a joint-speed bound to the settle
    rule); ``mu=None`` and ``contact_stiffness_N_per_m=None`` use the SDF's contact properties. With
    ``meshcat``, a MeshcatVisualizer publishes the run there.
    """
    settings = resolve_settings(settings, FINGER_SETTINGS, overrides)
    rule, max_time_s, ramp_time_s = settings.settle_rule, settings.max_time_s, settings.ramp_time_s
    scene = build_scene(cylinders, tendon_N, settings, model=model, meshcat=meshcat)

    def sampler(scene, plant_context, t):
        return (t, scene.positions(plant_context), scene.tendon_at(t), tuple(finger_contacts(scene, plant_context)))

    started = time.perf_counter()
    run = SimulationRun(scene, settings.sample_period_s, sampler)
    settled = run.run_until_rest(max_time_s, ramp_time_s, rule)
    wall = time.perf_counter() - started
    plant_context = run.plant_context
    status = run.status(rule)
    link_of_joint = {name: i + 1 for i, name in enumerate(scene.finger.joint_names)}
    return SimulationResult(
        q_rad=scene.positions(plant_context), tendon_N=scene.tendon_N["finger"],
        contacts=locate_contacts(scene.finger, scene.positions(plant_context), finger_contacts(scene, plant_context)),
        settled=settled, sim_time_s=run.time_s,
        wall_time_s=wall, max_speed_rad_per_s=status["max_joint_speed_rad_per_s"],
        residual_Nm=scene.residual_Nm(plant_context), trajectory=tuple(run.trajectory[1:]),
        time_step_s=scene.time_step_s, highest_mode_rad_per_s=scene.highest_mode_rad_per_s,
        spring_integration=scene.spring_integration, max_slip_speed_m_per_s=status["max_slip_speed_m_per_s"],
        unsettled_reason=None if settled else unsettled_reason(status, rule, run.time_s, scene.friction),
        creep_rate_m_per_s=status["creep_rate_m_per_s"], settle_rule=status["settle_rule"],
        at_limit=tuple(sorted(link_of_joint[name] for _, name in scene.joints_at_limit(plant_context)
                              if name in link_of_joint)),
        contact_approximation=scene.approximation)
