"""The finger closing on a fixed cylinder with its flexible segments as finite elements.

Built from the finger model (`drake_hand.physics.model.finger.Finger` and the companion file's
``prb_beam``), in the finger base frame F (x along the open finger, y palmar, z the width;
the finger moves in the x-y plane):

* each phalanx that has PRB joints (proximal, middle) becomes one FEM segment (a box of
  the beam's thickness h and width b, `drake_hand.fem.mesh`) between two short rigid hinge
  parts of length g = ``HINGE_PART_m``, bonded to the segment's end faces by fixed
  constraints: the proximal part of a phalanx carries its elastic hinge (MCP or PIP, a
  revolute joint with the model's torsion spring), the distal part the next hinge;
* the distal phalanx (no PRB joint) stays one rigid box link behind the DIP hinge;
* the rigid parts between segments are free bodies (a revolute joint needs a rigid parent;
  the segment in between is held by the constraints, not by the tree).

Loads. The tendon T gives the hinge torques T r_i at MCP, PIP, DIP (joint actuators), as in
the PRB model. Over a flexible segment the PRB model puts T r_j at each of its PRB joints;
a tendon running along the segment at a fixed offset r from its axis makes the same uniform
internal bending moment T r, which is a pair of end moments on the segment's rigid parts,

    M_distal part = + T r_seg e_z,   M_proximal part = - T r_seg e_z,                          (1)

with r_seg the mean pulley radius of the segment's PRB joints (all equal in the models). The
tendon's axial compression of the segment (T along it) is left out, as the PRB model does.

Contact. The cylinder is rigid (axis along z, hydroelastic-rigid for deformable contact);
the segments touch it with Drake's deformable contact (patches), the distal link with point
contact. Per phalanx the normal force is the contact force's component along the normal

    f_n = F . n,   n = (c - p_C) / |c - p_C|,                                                  (2)

from the contact centroid p_C toward the cylinder's axis c (the finger pushes the object), and
the patch is the contact polygon mesh's extent along the phalanx, measured from its hinge:
the centre and the length of the vertices' projections on the phalanx axis (its proximal
hinge to its distal hinge).

Quasi-static closing. T ramps up in levels of ``TENSION_STEP_N``; each level is held until
the window means of the hinge angles agree (as in `drake_hand.fem.segment` Eq. (1)), and the
state is recorded at the tensions asked for and at the first level with a contact (the
onset). A segment's deformation is its bend, the rotation of its distal rigid part relative
to its proximal one, and its largest node distance from the chord between its end faces.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml
from pydrake.geometry import (
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    GeometryInstance,
    GeometrySet,
    IllustrationProperties,
    Mesh,
    ProximityProperties,
    Rgba,
)
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    ExternallyAppliedSpatialForce,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import RevoluteJoint, RevoluteSpring, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_hand.errors import InputError, SolverError
from drake_hand.fem.materials import FEM_POISSON_RATIO, ELASTOMER_DENSITY_kg_per_m3
from drake_hand.fem.mesh import box_mesh, write_vtk
from drake_hand.fem.segment import Segment, TIME_STEP_s, deformable_config
from drake_hand.physics.geometry.objects import Cylinder, validate_cylinders
from drake_hand.physics.model.finger import (
    DEFAULT_MODEL,
    Finger,
    check_tendon_N,
    companion_path,
    load_finger,
    resolve_model_path,
)

HINGE_PART_m = 0.002
# Hinge damping (N m s/rad): above critical for the lightest phalanx on its spring, so that
# the closing creeps (quasi-static) instead of ringing; it does not enter the rest states.
HINGE_DAMPING_Nm_s_per_rad = 2e-3
TENSION_STEP_N = 0.5
WINDOW = 10
MAX_WINDOWS = 120
ANGLE_TOLERANCE_rad = 2e-5
# Rigid contact: the finger model's point stiffness; the cylinder's rigid hydroelastic mesh resolution.
POINT_STIFFNESS_N_per_m = 2e6
DISSIPATION_s_per_m = 50.0
CONTACT_THRESHOLD_N = 1e-3
DEFAULT_RESOLUTION = 2


@dataclasses.dataclass(frozen=True)
class _Part:
    """A rigid part of the FEM finger: its body and the x of its frame's origin in F (open finger)."""

    body: object
    x_m: float


class FemFinger:
    """The FEM finger on one cylinder: `build`, then `settle` at each tendon level and measure."""

    def __init__(self, finger: Finger, beam: dict, cylinder: Cylinder, *, mu: float = 0.0,
                 resolution: int = DEFAULT_RESOLUTION, poisson_ratio: float = FEM_POISSON_RATIO,
                 youngs_modulus_Pa: float | None = None) -> None:
        if not math.isfinite(mu) or mu < 0:
            raise InputError(f"mu must be finite and >= 0, got {mu}")
        if not (cylinder.diameter_m > 0 and all(math.isfinite(v) for v in cylinder.center_m)):
            raise InputError(f"the cylinder needs a positive diameter and a finite centre, got {cylinder.as_dict()}")
        self.finger, self.cylinder, self.mu = finger, cylinder, mu
        h, b = float(beam["thickness_m"]), float(beam["width_m"])
        E = float(beam["youngs_modulus_Pa"]) if youngs_modulus_Pa is None else youngs_modulus_Pa
        self.thickness_m, self.width_m = h, b
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=TIME_STEP_s,
                                                                    discrete_contact_approximation="sap",
                                                                    contact_model="point"), builder)
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        self.plant, self.scene_graph = plant, scene_graph
        model = plant.mutable_deformable_model()
        friction = CoulombFriction(mu, mu)
        density = ELASTOMER_DENSITY_kg_per_m3

        def rigid_part(name: str, x_frame: float, x_box: tuple[float, float]):
            length = x_box[1] - x_box[0]
            M_BBcm = SpatialInertia.SolidBoxWithDensity(density, length, h, b)
            p_BoBcm = np.array([0.5 * (x_box[0] + x_box[1]), 0.0, 0.0])
            body = plant.AddRigidBody(name, M_BBcm.Shift(-p_BoBcm))
            self.rigid_bodies.append(body)
            self.rigid_boxes[name] = (RigidTransform(p_BoBcm), (length, h, b))
            plant.RegisterVisualGeometry(body, RigidTransform(p_BoBcm), Box(length, h, b), f"{name}_visual",
                                         np.array([0.35, 0.35, 0.4, 1.0]))
            return _Part(body, x_frame)

        self.rigid_bodies, self.rigid_boxes = [], {}
        lengths = finger.link_lengths_m
        starts = np.concatenate([[0.0], np.cumsum(lengths)])
        phalanges = list(finger.phalanges.items())
        parent = plant.world_body()
        self.segments: dict[str, dict] = {}
        self.hinges: list[RevoluteJoint] = []
        self.hinge_radii_m: list[float] = []
        self.end_moments: list[tuple[object, float]] = []  # (body, N m per N of tendon), Eq. (1)
        self.distal_body = None
        g = HINGE_PART_m
        for phalanx, links in phalanges:
            x0, x1 = float(starts[links[0] - 1]), float(starts[links[-1]])
            hinge_index = links[0] - 1
            if len(links) > 1:  # a flexible phalanx: part, FEM segment, part
                if x1 - x0 <= 2 * g + 1e-4:
                    raise InputError(f"the {phalanx} phalanx ({1e3 * (x1 - x0):g} mm) is too short for its hinge parts")
                proximal = rigid_part(f"{phalanx}_proximal_part", x0, (0.0, g))
                distal = rigid_part(f"{phalanx}_distal_part", x1, (-g, 0.0))
                plant.SetDefaultFloatingBaseBodyPose(distal.body, RigidTransform([x1, 0.0, 0.0]))
                segment = Segment(x1 - x0 - 2 * g, h, b, E, poisson_ratio, density)
                mesh = box_mesh(segment.length_m, h, b, resolution)
                with tempfile.TemporaryDirectory(prefix="drake-hand-fem-") as folder:
                    path = write_vtk(mesh, Path(folder) / f"{phalanx}.vtk")
                    X_FS = RigidTransform([x0 + g, 0.0, 0.0])
                    geometry = GeometryInstance(X_FS, Mesh(str(path)), f"{phalanx}_segment")
                    properties = ProximityProperties()
                    AddContactMaterial(DISSIPATION_s_per_m, POINT_STIFFNESS_N_per_m, friction, properties)
                    geometry.set_proximity_properties(properties)
                    illustration = IllustrationProperties()
                    illustration.AddProperty("phong", "diffuse", Rgba(0.85, 0.55, 0.3, 1.0))
                    geometry.set_illustration_properties(illustration)
                    body_id = model.RegisterDeformableBody(
                        geometry, deformable_config(segment, 2 * segment.first_mode_rad_per_s()), 1.0)
                face = Box(1e-2 * h / resolution, 1.5 * h, 1.5 * b)
                model.AddFixedConstraint(body_id, proximal.body, RigidTransform([g, 0.0, 0.0]), face,
                                         RigidTransform([g, 0.0, 0.0]))
                model.AddFixedConstraint(body_id, distal.body, RigidTransform([x0 + g - x1, 0.0, 0.0]), face,
                                         RigidTransform([-g, 0.0, 0.0]))
                radii = [float(finger.pulley_radii_m[i - 1]) for i in links[1:]]
                r_seg = float(np.mean(radii))
                self.end_moments += [(proximal.body, -r_seg), (distal.body, r_seg)]
                self.segments[phalanx] = {"body_id": body_id, "mesh": mesh, "segment": segment,
                                          "proximal": proximal, "distal": distal, "x_m": (x0, x1),
                                          "links": tuple(links), "pulley_radius_m": r_seg}
                child, next_parent = proximal, distal.body
            else:  # a rigid phalanx: one box link
                child = rigid_part(f"{phalanx}_link", x0, (0.0, x1 - x0))
                properties = ProximityProperties()
                AddContactMaterial(DISSIPATION_s_per_m, POINT_STIFFNESS_N_per_m, friction, properties)
                self.distal_geometry = plant.RegisterCollisionGeometry(
                    child.body, RigidTransform([0.5 * (x1 - x0), 0.0, 0.0]), Box(x1 - x0, h, b),
                    f"{phalanx}_collision", properties)
                self.distal_body, self.distal_phalanx = child.body, phalanx
                self.distal_x_m = (x0, x1)
                next_parent = None
            # The hinge sits at the phalanx's proximal end: the parent's frame origin (the world's, or the
            # previous phalanx's distal part, whose frame is at its distal end) and the child's.
            joint = plant.AddJoint(RevoluteJoint(f"{phalanx}_hinge", parent.body_frame(), child.body.body_frame(),
                                                 [0.0, 0.0, 1.0], HINGE_DAMPING_Nm_s_per_rad))
            plant.AddForceElement(RevoluteSpring(joint, float(finger.spring_reference_rad[hinge_index]),
                                                 float(finger.stiffness_Nm_per_rad[hinge_index])))
            plant.AddJointActuator(f"{phalanx}_tendon", joint)
            self.hinges.append(joint)
            self.hinge_radii_m.append(float(finger.pulley_radii_m[hinge_index]))
            parent = next_parent
        # The cylinder, fixed in F.
        properties = ProximityProperties()
        AddContactMaterial(DISSIPATION_s_per_m, POINT_STIFFNESS_N_per_m, friction, properties)
        AddRigidHydroelasticProperties(min(0.002, 0.25 * cylinder.radius_m), properties)
        X_FO = RigidTransform([cylinder.center_m[0], cylinder.center_m[1], 0.0])
        self.cylinder_geometry = plant.RegisterCollisionGeometry(
            plant.world_body(), X_FO, CylinderShape(cylinder.radius_m, 3 * b), "cylinder", properties)
        plant.RegisterVisualGeometry(plant.world_body(), X_FO, CylinderShape(cylinder.radius_m, 3 * b),
                                     "cylinder_visual", np.array([0.5, 0.7, 0.9, 0.6]))
        plant.Finalize()
        # The finger never touches itself: only the cylinder is in contact with its parts.
        finger_geometries = [model.GetGeometryId(d["body_id"]) for d in self.segments.values()]
        if self.distal_body is not None:
            finger_geometries.append(self.distal_geometry)
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(finger_geometries)))
        self.builder = builder

    def build(self, visualize=None) -> None:
        """Builds the diagram (``visualize(builder, plant, scene_graph)`` may add a visualizer first)."""
        if visualize is not None:
            visualize(self.builder, self.plant, self.scene_graph)
        self.diagram = self.builder.Build()
        self.simulator = Simulator(self.diagram)
        self.root_context = self.simulator.get_mutable_context()
        self.context = self.plant.GetMyMutableContextFromRoot(self.root_context)
        self.on_window = None  # called as on_window(self, tendon_N) after every window of a settle

    def set_tendon(self, tendon_N: float) -> None:
        self.plant.get_actuation_input_port().FixValue(self.context, tendon_N * np.array(self.hinge_radii_m))
        forces = []
        for body, arm in self.end_moments:  # Eq. (1)
            force = ExternallyAppliedSpatialForce()
            force.body_index = body.index()
            force.p_BoBq_B = np.zeros(3)
            force.F_Bq_W = SpatialForce(np.array([0.0, 0.0, tendon_N * arm]), np.zeros(3))
            forces.append(force)
        self.plant.get_applied_spatial_force_input_port().FixValue(self.context, forces)

    def angles(self) -> np.ndarray:
        """Hinge angles and the bodies' rotations about z (the floating parts included)."""
        values = [joint.get_angle(self.context) for joint in self.hinges]
        for data in self.segments.values():
            for part in (data["proximal"], data["distal"]):
                R = self.plant.EvalBodyPoseInWorld(self.context, part.body).rotation().matrix()
                values.append(math.atan2(R[1, 0], R[0, 0]))
        return np.array(values)

    def settle(self, tendon_N: float) -> float:
        """Holds the tendon until the window means of the angles agree; returns the simulated time."""
        self.set_tendon(tendon_N)
        start = self.root_context.get_time()
        previous = None
        for _ in range(MAX_WINDOWS):
            window = []
            for _ in range(WINDOW):
                self.simulator.AdvanceTo(self.root_context.get_time() + TIME_STEP_s)
                window.append(self.angles())
            if self.on_window is not None:
                self.on_window(self, tendon_N)
            mean = np.mean(window, axis=0)
            if not np.all(np.isfinite(mean)):
                raise SolverError(f"the FEM finger diverged at a tendon tension of {tendon_N:g} N")
            if previous is not None and np.max(np.abs(mean - previous)) <= ANGLE_TOLERANCE_rad:
                return self.root_context.get_time() - start
            previous = mean
        raise SolverError(f"the FEM finger did not come to rest within {MAX_WINDOWS * WINDOW * TIME_STEP_s:g} s "
                          f"at a tendon tension of {tendon_N:g} N")

    # -- measurements -----------------------------------------------------------------------------

    def _axis(self, phalanx: str) -> tuple[np.ndarray, np.ndarray, float]:
        """Origin (its proximal hinge), unit axis and length of a phalanx, now, in F."""
        if phalanx in self.segments:
            data = self.segments[phalanx]
            p0 = self.plant.EvalBodyPoseInWorld(self.context, data["proximal"].body).translation()[:2]
            p1 = self.plant.EvalBodyPoseInWorld(self.context, data["distal"].body).translation()[:2]
        else:
            X = self.plant.EvalBodyPoseInWorld(self.context, self.distal_body)
            p0 = X.translation()[:2]
            p1 = (X @ np.array([self.distal_x_m[1] - self.distal_x_m[0], 0.0, 0.0]))[:2]
        length = float(np.linalg.norm(p1 - p0))
        return p0, (p1 - p0) / length, length

    def snapshot(self) -> dict:
        """The finger now: every segment's node positions (3 x N) and every rigid part's pose X_FB."""
        model = self.plant.deformable_model()
        parts = {body.name(): self.plant.EvalBodyPoseInWorld(self.context, body)
                 for body in self.rigid_bodies}
        return {"time_s": self.root_context.get_time(),
                "nodes_m": {name: model.GetPositions(self.context, d["body_id"]).copy()
                            for name, d in self.segments.items()},
                "parts": parts}

    def contacts(self) -> dict[str, dict]:
        """Per phalanx: normal force, Eq. (2), and the patch (centre, extent along the phalanx)."""
        results = self.plant.get_contact_results_output_port().Eval(self.context)
        center = np.asarray(self.cylinder.center_m, float)
        by_geometry = {}
        model = self.plant.deformable_model()
        for name, data in self.segments.items():
            by_geometry[model.GetGeometryId(data["body_id"])] = name
        out = {name: {"normal_force_N": 0.0, "points": []} for name in self.finger.phalanges}
        for i in range(results.num_deformable_contacts()):
            info = results.deformable_contact_info(i)
            name = by_geometry.get(info.id_A()) or by_geometry.get(info.id_B())
            if name is None or self.cylinder_geometry not in (info.id_A(), info.id_B()):
                raise SolverError("internal error: a deformable contact that is not between a segment and the "
                                  "cylinder")
            mesh = info.contact_mesh()
            force = info.F_Ac_W().translational()[:2]
            # F_Ac_W acts on A; the finger pushes the object: the force on the cylinder.
            on_object = force if info.id_A() not in by_geometry else -force
            vertices = np.array([mesh.vertex(k)[:2] for k in range(mesh.num_vertices())])
            centroid = np.asarray(mesh.centroid())[:2]
            normal = (center - centroid) / np.linalg.norm(center - centroid)
            out[name]["normal_force_N"] += float(on_object @ normal)
            out[name]["points"].extend(vertices)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            if self.distal_body is None or self.distal_body.index() not in (info.bodyA_index(), info.bodyB_index()):
                continue
            force = info.contact_force()[:2]  # on body B
            on_object = force if info.bodyB_index() != self.distal_body.index() else -force
            point = np.asarray(info.contact_point())[:2]
            normal = (center - point) / np.linalg.norm(center - point)
            out[self.distal_phalanx]["normal_force_N"] += float(on_object @ normal)
            out[self.distal_phalanx]["points"].append(point)
        phalanges = {}
        for name, entry in out.items():
            p0, axis, length = self._axis(name)
            touching = entry["normal_force_N"] > CONTACT_THRESHOLD_N and entry["points"]
            along = np.array([(p - p0) @ axis for p in entry["points"]]) if touching else None
            phalanges[name] = {
                "phalanx": name, "touching": bool(touching), "normal_force_N": entry["normal_force_N"],
                "patch_center_along_m": float(0.5 * (along.min() + along.max())) if touching else None,
                "patch_extent_m": float(along.max() - along.min()) if touching else None,
                "phalanx_length_m": length}
        return phalanges

    def deformation(self) -> dict[str, dict]:
        """Per flexible segment: its bend (distal part's rotation relative to the proximal one) and the
        largest node distance from the chord between its end faces."""
        out = {}
        model = self.plant.deformable_model()
        for name, data in self.segments.items():
            R0 = self.plant.EvalBodyPoseInWorld(self.context, data["proximal"].body).rotation().matrix()
            R1 = self.plant.EvalBodyPoseInWorld(self.context, data["distal"].body).rotation().matrix()
            bend = math.atan2(R1[1, 0], R1[0, 0]) - math.atan2(R0[1, 0], R0[0, 0])
            q = model.GetPositions(self.context, data["body_id"])[:2].T
            reference = data["mesh"].nodes_m
            axis_nodes = np.abs(reference[:, 1]) < 1e-9 + 0.5 * data["segment"].thickness_m / data["mesh"].divisions[1]
            first = q[np.abs(reference[:, 0]) < 1e-12].mean(axis=0)
            last = q[np.abs(reference[:, 0] - data["segment"].length_m) < 1e-12].mean(axis=0)
            chord = (last - first) / np.linalg.norm(last - first)
            offsets = (q[axis_nodes] - first) @ np.array([-chord[1], chord[0]])
            out[name] = {"bend_rad": float(math.remainder(bend, 2 * math.pi)),
                         "max_chord_deviation_m": float(np.max(np.abs(offsets)))}
        return out


def model_beam(model: str) -> dict:
    with open(companion_path(resolve_model_path(model))) as stream:
        beam = (yaml.safe_load(stream) or {}).get("prb_beam")
    if beam is None:
        raise InputError(f"{model} has no prb_beam in its companion file (the segments' section and material)")
    return beam


def fem_closing(cylinder: Cylinder, tendon_N: float, *, model: str = DEFAULT_MODEL, mu: float = 0.0,
                resolution: int = DEFAULT_RESOLUTION, tensions: Sequence[float] = (),
                poisson_ratio: float = FEM_POISSON_RATIO, visualize=None, on_level=None, on_window=None) -> dict:
    """The FEM finger closing on ``cylinder`` as the tendon ramps to ``tendon_N``: per phalanx at
    the onset of contact and at each of ``tensions`` (and ``tendon_N``) the contact force, patch and
    the segments' deformation. ``on_level(fem_finger, tendon_N)`` is called after every level."""
    tendon_N = check_tendon_N(tendon_N)
    finger = load_finger(model)
    (cylinder,) = validate_cylinders(finger, [cylinder])  # the PRB finger's checks: same placements
    dut = FemFinger(finger, model_beam(model), cylinder, mu=mu, resolution=resolution, poisson_ratio=poisson_ratio)
    dut.build(visualize)
    dut.on_window = on_window
    wanted = sorted({round(float(t), 9) for t in tensions if 0 < t < tendon_N} | {tendon_N})
    levels = sorted(set(np.round(np.arange(TENSION_STEP_N, tendon_N, TENSION_STEP_N), 9)) | set(wanted))
    start = time.perf_counter()
    onset, states, simulated = None, [], 0.0
    for level in levels:
        simulated += dut.settle(level)
        if on_level is not None:
            on_level(dut, level)
        touching = any(p["touching"] for p in dut.contacts().values())
        if (touching and onset is None) or level in wanted:
            state = {"tendon_N": float(level), "phalanges": list(dut.contacts().values()),
                     "deformation": dut.deformation(), "hinge_angles_rad": [float(j.get_angle(dut.context))
                                                                           for j in dut.hinges]}
            if touching and onset is None:
                onset = state
            if level in wanted:
                states.append(state)
    counts = {name: {"nodes": d["mesh"].num_nodes, "elements": d["mesh"].num_elements}
              for name, d in dut.segments.items()}
    return {"model": model, "cylinder": cylinder.as_dict(), "tendon_N": tendon_N, "mu": mu,
            "resolution": resolution, "poisson_ratio": poisson_ratio, "time_step_s": TIME_STEP_s,
            "meshes": counts, "nodes": sum(c["nodes"] for c in counts.values()),
            "elements": sum(c["elements"] for c in counts.values()),
            "onset": onset, "states": states, "simulated_time_s": simulated,
            "wall_time_s": time.perf_counter() - start}
