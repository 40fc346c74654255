"""One clamped soft segment bent in Drake's FEM, and the PRB parameters fitted to its tip path.

The segment is the box of `drake_hand.fem.mesh` (frame S: x along the segment, y the
thickness in the flexion plane, z the width), a Drake deformable body (linear
tetrahedra, corotated elasticity, SAP). Its proximal face x = 0 is clamped by a wall
boundary condition (every node with x <= 0 held). Its distal face is bonded by a fixed
constraint to a light rigid cap (a free body: a welded one has no velocities for SAP to
constrain), which carries the tip load: a force along +y of fixed direction (Howell's
n = 0) or a moment about +z, as the hinges and pulleys load the real segments. Gravity
is off.

Statics from dynamics. Each load level is held until the tip stops moving,

    |mean_W(p_tip)_k - mean_W(p_tip)_{k-1}| <= 2e-6 L + 2e-4 |p_tip - (L, 0)|,                  (1)

the means over successive windows of W = 10 steps (at a large deflection the linearised
implicit step leaves the tip jittering by ~0.05 % of its deflection about its rest; the
window mean is the rest state, the largest distance from it in the last window its
``jitter_m``),

with mass-proportional damping near critical for the first bending mode,
alpha = 2 omega_1, omega_1 = 1.875^2 sqrt(E I / (rho A L^4)) (Euler-Bernoulli),          (2)
and stiffness-proportional damping beta K v with beta = 0.3 dt (the quasi-static creep time
constant, below one step), which damps the stiff modes the time stepping leaves ringing;  (2b)
levels ramp upward from the previous rest state (continuation).

Measured at rest: the tip point p_tip = mean of the distal-face nodes (a, b in S), the tip
angle theta_0 = atan2(-dx, dy) of the face's thickness direction d (the mean of its top
row of nodes minus the mean of its bottom row).

Small-load reference (the check of the mesh): the Timoshenko cantilever,

    delta = F L^3 / (3 E I) + F L / (k G A),   k = 10 (1 + nu) / (12 + 11 nu),  G = E / (2 (1 + nu)),   (3)

(Cowper's shear coefficient of a rectangle); displacement-based FEM is too stiff, so
delta_FEM < delta and the gap closes as the mesh is refined (linear tetrahedra lock in
bending: at 4 elements through the thickness a slender beam bends ~25 % too little).
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, GeometryInstance, IllustrationProperties, Mesh, ProximityProperties
from pydrake.math import RigidTransform
from pydrake.multibody.fem import DeformableBodyConfig, MaterialModel
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import AddMultibodyPlant, ExternallyAppliedSpatialForce, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import InputError, SolverError
from drake_hand.fem.materials import (
    FEM_POISSON_RATIO,
    ELASTOMER_DENSITY_kg_per_m3,
    check_poisson_ratio,
    check_youngs_modulus_Pa,
)
from drake_hand.fem.mesh import TetMesh, box_mesh, write_vtk
from drake_hand.fem.prb import LOADS

# Large enough for few steps, small enough that the linearised implicit step of a large deflection
# settles (at 10 ms a 20 deg tip rotation keeps jumping between states 2 % apart; at 2.5 ms it rests).
TIME_STEP_s = 0.0025
STEADY_WINDOW = 10
STEADY_TOLERANCE = 2e-6
STEADY_RELATIVE_TOLERANCE = 2e-4
# Stiffness-proportional damping beta (Eq. (2b)): Drake's FEM time stepping does not damp the
# stiff modes numerically, and without it the tip rings at the step frequency.
STIFFNESS_DAMPING_s = 0.3 * TIME_STEP_s
MAX_WINDOWS_PER_LEVEL = 150
DEFAULT_RESOLUTION = 4
# The cap: a fifth of the segment's mass, a thin plate on the distal face (its mass moves the rest
# state by ~0.1 % through SAP's regularised fixed constraint: 0.05 -> 1 changes the tip by 0.14 %).
CAP_MASS_FRACTION = 0.2


@dataclasses.dataclass(frozen=True)
class Segment:
    """A box segment of one material.

    Args:
        length_m: L along x; thickness_m: h along y (the flexion plane); width_m: b along z.
        youngs_modulus_Pa, poisson_ratio, density_kg_per_m3: the material (SI).
    """

    length_m: float
    thickness_m: float
    width_m: float
    youngs_modulus_Pa: float
    poisson_ratio: float = FEM_POISSON_RATIO
    density_kg_per_m3: float = ELASTOMER_DENSITY_kg_per_m3

    def __post_init__(self) -> None:
        check_youngs_modulus_Pa(self.youngs_modulus_Pa)
        check_poisson_ratio(self.poisson_ratio)
        for name in ("length_m", "thickness_m", "width_m", "density_kg_per_m3"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise InputError(f"the segment's {name.rsplit('_', 1)[0].replace('_', ' ')} must be positive, "
                                 f"got {value:g}")

    @property
    def second_moment_m4(self) -> float:
        return self.width_m * self.thickness_m**3 / 12

    @property
    def bending_stiffness_Nm2(self) -> float:
        return self.youngs_modulus_Pa * self.second_moment_m4

    @property
    def mass_kg(self) -> float:
        return self.density_kg_per_m3 * self.length_m * self.thickness_m * self.width_m

    def first_mode_rad_per_s(self) -> float:
        """Eq. (2): omega_1 of the Euler-Bernoulli cantilever."""
        rho_A = self.density_kg_per_m3 * self.thickness_m * self.width_m
        return 1.875**2 * math.sqrt(self.bending_stiffness_Nm2 / (rho_A * self.length_m**4))

    def timoshenko_tip_deflection_m(self, force_N: float) -> float:
        """Eq. (3)."""
        nu = self.poisson_ratio
        shear_modulus = self.youngs_modulus_Pa / (2 * (1 + nu))
        k = 10 * (1 + nu) / (12 + 11 * nu)
        return (force_N * self.length_m**3 / (3 * self.bending_stiffness_Nm2)
                + force_N * self.length_m / (k * shear_modulus * self.thickness_m * self.width_m))

    def as_dict(self) -> dict:
        return {"length_m": self.length_m, "thickness_m": self.thickness_m, "width_m": self.width_m,
                "youngs_modulus_Pa": self.youngs_modulus_Pa, "poisson_ratio": self.poisson_ratio,
                "density_kg_per_m3": self.density_kg_per_m3,
                "bending_stiffness_Nm2": self.bending_stiffness_Nm2}


def deformable_config(segment: Segment, damping_per_s: float) -> DeformableBodyConfig:
    config = DeformableBodyConfig()
    config.set_youngs_modulus(segment.youngs_modulus_Pa)
    config.set_poissons_ratio(segment.poisson_ratio)
    config.set_mass_density(segment.density_kg_per_m3)
    config.set_material_model(MaterialModel.kCorotated)
    config.set_mass_damping_coefficient(damping_per_s)
    config.set_stiffness_damping_coefficient(STIFFNESS_DAMPING_s)
    return config


@dataclasses.dataclass(frozen=True)
class TipState:
    """The segment at rest under one load: ``load`` (N or N m), tip point ``tip_m`` = (a, b) in S,
    ``tip_angle_rad`` theta_0, the simulated time it took to settle and the tip's jitter about its rest."""

    load: float
    tip_m: tuple[float, float]
    tip_angle_rad: float
    settle_time_s: float
    jitter_m: float = 0.0

    def as_dict(self, load: str) -> dict:
        return {"force_N" if load == "force" else "moment_Nm": self.load, "tip_x_m": self.tip_m[0],
                "tip_y_m": self.tip_m[1], "tip_deflection_m": self.tip_m[1], "tip_angle_rad": self.tip_angle_rad,
                "settle_time_s": self.settle_time_s, "jitter_m": self.jitter_m}


@dataclasses.dataclass(frozen=True)
class BendingRun:
    """The tip path of one clamped segment at one mesh resolution."""

    segment: Segment
    load: str
    resolution: int
    num_nodes: int
    num_elements: int
    states: tuple[TipState, ...]
    wall_time_s: float

    @property
    def tip_m(self) -> np.ndarray:
        return np.array([s.tip_m for s in self.states])

    @property
    def loads(self) -> np.ndarray:
        return np.array([s.load for s in self.states])


def bend_segment(segment: Segment, loads: Sequence[float], *, load: str = "force",
                 resolution: int = DEFAULT_RESOLUTION) -> BendingRun:
    """The clamped segment at rest under each tip load of ``loads`` (ramped in this order)."""
    if load not in LOADS:
        raise InputError(f"load must be one of {', '.join(LOADS)}, got {load!r}")
    loads = [float(v) for v in loads]
    if not loads or not all(math.isfinite(v) for v in loads):
        raise InputError("the tip loads must be one or more finite numbers")
    mesh = box_mesh(segment.length_m, segment.thickness_m, segment.width_m, resolution)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="drake-hand-fem-") as folder:
        scene = _Scene(segment, mesh, Path(folder))
    states = []
    for value in loads:
        states.append(scene.settle(value, load))
    return BendingRun(segment, load, int(resolution), mesh.num_nodes, mesh.num_elements, tuple(states),
                      time.perf_counter() - start)


class _Scene:
    """The plant (segment, cap), its simulator and the node sets measured at the tip."""

    def __init__(self, segment: Segment, mesh: TetMesh, folder: Path) -> None:
        self.segment, self.mesh = segment, mesh
        L, h, b = segment.length_m, segment.thickness_m, segment.width_m
        builder = DiagramBuilder()
        plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=TIME_STEP_s, discrete_contact_approximation="sap"),
                                     builder)
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        path = write_vtk(mesh, folder / "segment.vtk")
        geometry = GeometryInstance(RigidTransform(), Mesh(str(path)), "segment")
        geometry.set_proximity_properties(ProximityProperties())
        geometry.set_illustration_properties(IllustrationProperties())
        model = plant.mutable_deformable_model()
        config = deformable_config(segment, 2 * segment.first_mode_rad_per_s())
        self.body_id = model.RegisterDeformableBody(geometry, config, 1.0)
        size = h / mesh.divisions[1]
        model.SetWallBoundaryCondition(self.body_id, [1e-3 * size, 0.0, 0.0], [1.0, 0.0, 0.0])
        cap_mass = CAP_MASS_FRACTION * segment.mass_kg
        self.cap = plant.AddRigidBody("cap", SpatialInertia(cap_mass, np.zeros(3),
                                                            UnitInertia.SolidBox(1e-3 * size + 1e-4, h, b)))
        plant.SetDefaultFloatingBaseBodyPose(self.cap, RigidTransform([L, 0.0, 0.0]))
        # Every node of the distal face (x = L) lies inside this thin box about the cap's origin.
        model.AddFixedConstraint(self.body_id, self.cap, RigidTransform([-L, 0.0, 0.0]),
                                 Box(1e-2 * size, 1.5 * h, 1.5 * b), RigidTransform())
        plant.Finalize()
        self.plant, self.model = plant, model
        diagram = builder.Build()
        self.simulator = Simulator(diagram)
        self.context = self.plant.GetMyMutableContextFromRoot(self.simulator.get_mutable_context())
        nodes = mesh.nodes_m
        face = np.abs(nodes[:, 0] - L) < 1e-9 * L
        self.face = np.flatnonzero(face)
        self.face_top = np.flatnonzero(face & (np.abs(nodes[:, 1] - h / 2) < 1e-9 * h))
        self.face_bottom = np.flatnonzero(face & (np.abs(nodes[:, 1] + h / 2) < 1e-9 * h))

    def _apply(self, value: float, load: str) -> None:
        force = ExternallyAppliedSpatialForce()
        force.body_index = self.cap.index()
        force.p_BoBq_B = np.zeros(3)
        force.F_Bq_W = (SpatialForce(np.zeros(3), np.array([0.0, value, 0.0])) if load == "force"
                        else SpatialForce(np.array([0.0, 0.0, value]), np.zeros(3)))
        self.plant.get_applied_spatial_force_input_port().FixValue(self.context, [force])

    def tip(self) -> tuple[np.ndarray, float]:
        q = self.model.GetPositions(self.context, self.body_id)  # 3 x N
        p_tip = q[:2, self.face].mean(axis=1)
        d = q[:2, self.face_top].mean(axis=1) - q[:2, self.face_bottom].mean(axis=1)
        return p_tip, math.atan2(-d[0], d[1])

    def settle(self, value: float, load: str) -> TipState:
        """Eq. (1): hold the load until the window means of the tip agree."""
        self._apply(value, load)
        start = self.simulator.get_context().get_time()
        previous = None
        L = self.segment.length_m
        for _ in range(MAX_WINDOWS_PER_LEVEL):
            window = []
            for _ in range(STEADY_WINDOW):
                self.simulator.AdvanceTo(self.simulator.get_context().get_time() + TIME_STEP_s)
                p_tip, angle = self.tip()
                if not np.all(np.isfinite(p_tip)):
                    raise SolverError(f"the FEM segment diverged under a tip {load} of {value:g}; use a smaller "
                                      "load or a finer mesh")
                window.append((*p_tip, angle))
            window = np.array(window)
            mean = window.mean(axis=0)
            deflection = math.hypot(mean[0] - L, mean[1])
            if previous is not None and np.linalg.norm(mean[:2] - previous[:2]) <= (
                    STEADY_TOLERANCE * L + STEADY_RELATIVE_TOLERANCE * deflection):
                jitter = float(np.max(np.linalg.norm(window[:, :2] - mean[:2], axis=1)))
                return TipState(value, (float(mean[0]), float(mean[1])), float(mean[2]),
                                self.simulator.get_context().get_time() - start, jitter)
            previous = mean
        raise SolverError(f"the FEM segment did not come to rest within "
                          f"{MAX_WINDOWS_PER_LEVEL * STEADY_WINDOW * TIME_STEP_s:g} s under a tip {load} of {value:g}; "
                          "use a smaller load")
