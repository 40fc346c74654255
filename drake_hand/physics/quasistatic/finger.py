r"""The planar finger's quasi-static closing with Coulomb friction and rolling resistance.

With Coulomb friction statics does not decide where a closing finger stops: the
history does (which contact stuck first, how it slid). The tendon and the joint
springs act as an impedance, tau(q) = T r - K (q - q0) (+ gravity in the finger
plane), and a slowly driven closing is a sequence of quasi-static steps, each one
convex program whose duals are the contact forces. The solver is the one of every
mechanism, `drake_hand.physics.quasistatic.solver` (its docstring holds the program, the
exact Coulomb correction of each ramp step and the refinement of the ramp until the
rest forces converge); this module is the finger's adapter: the finger as a mechanism
with one tendon, its fixed cylinders (axis normal to the finger plane, so the cone of
two edges along the link axis is exact), and the finger's records (`Contact`, in the
finger base frame, friction and rolling moment on the link).

Per contact the finger reports f_n, the friction the object exerts on the link along
t = -E n (the link axis on a palmar face) and the rolling moment on the link about +z;
by the program's KKT conditions |f_t| <= mu f_n and |tau_roll| <= eta f_n exactly, and
the final state satisfies Coulomb's law, which `drake_hand.physics.statics.coulomb` checks
independently. Joint limits are bounds of every step; a joint at its limit is reported
with the stop's reaction torque (`at_limit`, `limit_torque_Nm`).

Drive. ``drive="tension"`` ramps T from T0 to T. The motor drive ``drive="excursion"``
prescribes the tendon excursion s = r^T q (tendon reeled in, from the straight finger)
instead: a taut tendon follows the motor, a slack one (the finger flexed further by the
objects) carries nothing, and past the stall force the tension saturates.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from drake_hand.errors import InputError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.contact import Contact, ContactsAtRest, contact_tangent, touched_links
from drake_hand.physics.geometry.distance import capsules_object_distances
from drake_hand.physics.geometry.objects import Cylinder, validate_cylinders
from drake_hand.physics.model.finger import DEFAULT_MODEL, Finger, check_tendon_N, load_plant
from drake_hand.physics.quasistatic.solver import (
    ContactParameters,
    ContactSolver,
    LinkCapsule,
    Mechanism,
    PairContact,
    RestState,
    SolverObject,
    capsule_frames,
    joint_limits,
    solver_object,
)
from drake_hand.physics.statics.coulomb import CoulombCheck, check_coulomb

__all__ = ["QuasistaticParameters", "QuasistaticResult", "QuasistaticSolver", "QuasistaticStep", "check_rest_state",
           "quasistatic_closing"]

@dataclasses.dataclass(frozen=True)
class QuasistaticParameters(ContactParameters):
    """Parameters of the finger's quasi-static frictional closing: `ContactParameters` (the same
    fields and defaults; ``gravity`` is the finger plane's, along -y of its base)."""


@dataclasses.dataclass(frozen=True)
class QuasistaticStep:
    """One program of the closing.

    Args:
        tendon_N: the tension (prescribed, or the motor's multiplier).
        excursion_m: s = r^T q after the step.
        q_rad: joint angles after the step.
        step_rad: max |dq| of the step.
        contacts: every pair that carries force or touches, with its mode.
        slip_m: tangential displacement t^T J_P dq of each of those contacts in the step.
    """

    tendon_N: float
    excursion_m: float
    q_rad: np.ndarray
    step_rad: float
    contacts: tuple[Contact, ...]
    slip_m: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class QuasistaticResult(ContactsAtRest):
    """The rest state of the closing and its history.

    Args:
        q_rad: joint angles at rest.
        tendon_N: the final tension.
        excursion_m: the final tendon excursion r^T q.
        contacts: the loaded contacts at rest, by link, with modes.
        history: every program of the reported (finest) ramp, in order.
        programs: number of programs of every ramp run.
        rest_step_rad: max |dq| of the last program (below the rest tolerance).
        residual_Nm: max |tau(q) + sum J^T f + limit reactions| at rest (plant Jacobians).
        max_penetration_m: max(0, -phi) over all pairs at rest.
        max_contact_gap_m: largest gap of a loaded contact at rest (the relaxation's lift-off).
        parameters: what was solved.
        solve_time_s: wall time.
        steps: ramp steps of the reported run.
        converged: its rest forces agree with the run of half as many steps within the tolerance.
        error_estimate_N: the largest difference of a contact force between those runs (None: one run).
        limit_torque_Nm: the joints at a limit at rest (1-based joint = link number) -> the stop's
            reaction torque (N m, positive flexing).
        corrected_programs: ramp programs whose exact Coulomb step was taken.
    """

    q_rad: np.ndarray
    tendon_N: float
    excursion_m: float
    contacts: tuple[Contact, ...]
    history: tuple[QuasistaticStep, ...]
    programs: int
    rest_step_rad: float
    residual_Nm: float
    max_penetration_m: float
    max_contact_gap_m: float
    parameters: QuasistaticParameters
    solve_time_s: float
    steps: int = 0
    converged: bool = True
    error_estimate_N: float | None = None
    limit_torque_Nm: dict[int, float] = dataclasses.field(default_factory=dict)
    corrected_programs: int = 0

    @property
    def at_limit(self) -> tuple[int, ...]:
        """The joints (1-based, = their link) at a limit at rest."""
        return tuple(sorted(self.limit_torque_Nm))

    def contact_forces(self) -> dict[tuple[int, int], tuple[float, float, float]]:
        """(f_n, f_t, tau_roll) of every loaded contact, by (link, object)."""
        return {(c.link, c.object): (c.normal_force_N, c.tangential_force_N, c.rolling_moment_Nm)
                for c in self.contacts}

    def as_dict(self) -> dict:
        """The JSON of ``drake-hand equilibrium --friction cone`` (without the objects and the exact check,
        which the caller adds): the rest state, the ramp's convergence, the parameters and the history."""
        parameters = self.parameters
        return {
            **self.rest_state_dict(),
            "max_penetration_m": self.max_penetration_m,
            "max_contact_gap_m": self.max_contact_gap_m,
            "solver": f"quasi-static convex program per step ({parameters.solver}), {self.steps} ramp steps",
            **self.convergence_dict(),
            "friction": "coulomb" if parameters.mu > 0 else "none",
            "mu": parameters.mu,
            "eta_m": parameters.eta_m,
            "gravity": parameters.gravity,
            "history": [{"tendon_N": step.tendon_N, "step_rad": step.step_rad,
                         "contacts": [{key: c.as_dict()[key] for key in ("link", "object", "mode", "normal_force_N",
                                                                         "tangential_force_N")}
                                      for c in step.contacts]} for step in self.history],
            "solve_time_s": self.solve_time_s,
        }

    def convergence_dict(self) -> dict:
        """The JSON of the ramp's refinement and the joints at a limit."""
        return {"converged": self.converged, "error_estimate_N": self.error_estimate_N, "steps": self.steps,
                "programs": self.programs, "tolerance": self.parameters.tolerance,
                "at_limit": list(self.at_limit),
                "limit_torque_Nm": {str(joint): torque for joint, torque in sorted(self.limit_torque_Nm.items())}}


def finger_mechanism(model: str = DEFAULT_MODEL, *, gravity: bool = False) -> tuple[Mechanism, Finger]:
    """The planar finger as a `Mechanism`: one tendon, its joints' springs and limits, its capsules."""
    plant, finger = load_plant(model, gravity=gravity)
    joints = [plant.GetJointByName(name) for name in finger.joint_names]
    lower, upper = joint_limits(plant, joints)
    positions = plant.GetPositions(plant.CreateDefaultContext()).copy()
    q_index = np.array([joint.position_start() for joint in joints])
    positions[q_index] = 0.0
    capsules = tuple(LinkCapsule("finger", j + 1, plant.GetBodyByName(name), float(finger.link_lengths_m[j]),
                                 float(finger.contact_surface_offset_m[j]))
                     for j, name in enumerate(finger.link_names))
    mechanism = Mechanism(
        plant=plant, labels=tuple(("finger", name) for name in finger.joint_names), q_index=q_index,
        v_index=np.array([joint.velocity_start() for joint in joints]),
        stiffness_Nm_per_rad=np.asarray(finger.stiffness_Nm_per_rad, dtype=float),
        reference_rad=np.asarray(finger.spring_reference_rad, dtype=float),
        moment_arms_m=np.asarray(finger.pulley_radii_m, dtype=float), chain_index=np.zeros(len(joints), dtype=int),
        chains=("finger",), lower_rad=lower, upper_rad=upper, capsules=capsules, palm=None,
        open_positions=positions, reach_m=float(np.sum(np.cumsum(finger.link_lengths_m[::-1]))), planar=True)
    return mechanism, finger


def planar_cylinder(cylinder: Cylinder, index: int = 0) -> SolverObject:
    """A fixed cylinder of the finger plane for the solver (axis along z of the finger base)."""
    return solver_object(shapes.from_planar_cylinder(cylinder), name=f"cylinder {index + 1}")


class QuasistaticSolver:
    """The frictional closing of the finger on fixed ``cylinders`` (see the module docstring).

    Builds the finger's plant and the program once; `close` runs one closing.

    Args:
        cylinders: the fixed objects: cylinders of the finger plane (`objects.Cylinder`) or objects of
            any shape (`shapes.GraspObject`, finger base frame); validated against the open finger.
        parameters: friction, ramp, drive and tolerances.
        model: the finger's SDF.
        from_open_finger: the objects must clear the straight finger (the closing starts open);
            False when the closing starts from its own ``q_start`` (pins at a planned grasp).
    """

    def __init__(self, cylinders: Sequence[Cylinder], parameters: QuasistaticParameters | None = None,
                 *, model: str = DEFAULT_MODEL, from_open_finger: bool = True) -> None:
        self.parameters = parameters = parameters or QuasistaticParameters()
        mechanism, finger = finger_mechanism(model, gravity=parameters.gravity)
        self._mechanism = mechanism
        if np.any(finger.stiffness_Nm_per_rad <= 0):
            raise InputError("the quasi-static closing needs a positive spring stiffness at every joint")
        self.finger: Finger = finger
        self.plant = mechanism.plant
        self._open_finger = from_open_finger
        self.cylinders = self._validated(cylinders)
        self._core = ContactSolver(mechanism, self._solver_objects(self.cylinders), parameters)

    @property
    def trust_rad(self) -> float:
        return self._core.trust_rad

    def _validated(self, objects: Sequence[Cylinder | shapes.GraspObject]) -> tuple:
        """Cylinders of the finger plane checked against the palm and (from open) the straight finger;
        objects of any other shape (`shapes.GraspObject`, finger base frame) against the straight finger."""
        cylinders = [o for o in objects if not isinstance(o, shapes.GraspObject)]
        checked = iter(validate_cylinders(self.finger, cylinders, open_finger=self._open_finger))
        objects = tuple(o if isinstance(o, shapes.GraspObject) else next(checked) for o in objects)
        if self._open_finger:
            finger = self.finger
            context = self.plant.CreateDefaultContext()
            A, B, _ = capsule_frames(self.plant, context, self._mechanism.capsules)   # the straight finger
            for index, obj in enumerate(objects):
                if isinstance(obj, shapes.GraspObject):
                    try:
                        radii = finger.contact_surface_offset_m
                        gap = float(np.min(capsules_object_distances(A, B, radii, obj).distance_m))
                    except InputError:
                        gap = -1.0
                    if gap < 0:
                        raise InputError(f"object {index + 1} ({obj.kind} at {tuple(float(v) for v in obj.p_WO)}) "
                                         "overlaps the straight (open) finger: place it on the palm side (y > 0)")
        return objects

    @staticmethod
    def _solver_objects(objects) -> list[SolverObject]:
        return [solver_object(o, name=f"object {i + 1} ({o.kind})") if isinstance(o, shapes.GraspObject)
                else planar_cylinder(o, i) for i, o in enumerate(objects)]

    def move_objects(self, cylinders: Sequence[Cylinder | shapes.GraspObject]) -> None:
        """Replaces the objects (as many as before) without rebuilding the plant (placement maps)."""
        objects = self._validated(cylinders)
        if len(objects) != len(self.cylinders):
            raise InputError(f"move_objects needs {len(self.cylinders)} objects, got {len(objects)}")
        self._core.set_objects(self._solver_objects(objects))
        self.cylinders = objects

    def close(self, target: float, *, start: float = 0.0, q_start: np.ndarray | None = None) -> QuasistaticResult:
        """Drives the closing from ``start`` to ``target`` (tension in N, or excursion in m) until at rest."""
        finger, parameters = self.finger, self.parameters
        if parameters.drive == "tension":
            target = check_tendon_N(target)
            start = check_tendon_N(start, "the ramp's start tension")
        elif not (math.isfinite(target) and math.isfinite(start)):
            raise InputError(f"the tendon excursion must be finite (m), got {start} -> {target}")
        q = np.zeros(finger.num_links) if q_start is None else np.asarray(q_start, dtype=float)
        if q.shape != (finger.num_links,) or not np.all(np.isfinite(q)):
            raise InputError(f"q_start must hold {finger.num_links} finite joint angles")
        rest = self._core.close(target, start=start, q_start=q)
        return self._result(rest)

    def _contact(self, contact: PairContact) -> tuple[Contact, float]:
        """The finger's record of a contact (finger base frame; friction and rolling on the link), its slip."""
        normal = contact.normal[:2] / math.hypot(contact.normal[0], contact.normal[1])
        tangent = contact_tangent(normal)
        rolling_axis = np.cross(contact.tangent, contact.normal)
        length = float(self.finger.link_lengths_m[contact.link - 1])
        along = contact.along_m
        record = Contact(
            link=contact.link, object=contact.object, normal_force_N=contact.normal_force_N,
            tangential_force_N=-float(contact.friction_N[:2] @ tangent),
            point_m=(float(contact.point_m[0]), float(contact.point_m[1])), along_link_m=along,
            on_face=bool(1e-9 < along < length - 1e-9),
            rolling_moment_Nm=-contact.rolling_moment_Nm * float(rolling_axis[2]), mode=contact.mode,
            links=touched_links(self.finger, contact.link, along))
        return record, -float(contact.slip_m[:2] @ tangent)

    def _result(self, rest: RestState) -> QuasistaticResult:
        finger = self.finger
        history = []
        for program in rest.history:
            records = [self._contact(c) for c in program.contacts]
            history.append(QuasistaticStep(float(program.tensions_N[0]), float(program.excursions_m[0]),
                                           program.q_rad, program.step_rad, tuple(r for r, _ in records),
                                           tuple(s for _, s in records)))
        contacts = tuple(sorted((self._contact(c)[0] for c in rest.contacts), key=lambda c: (c.link, c.object)))
        return QuasistaticResult(
            q_rad=rest.q_rad, tendon_N=float(rest.tensions_N[0]),
            excursion_m=float(finger.pulley_radii_m @ rest.q_rad), contacts=contacts, history=tuple(history),
            programs=rest.programs, rest_step_rad=history[-1].step_rad, residual_Nm=rest.residual_Nm,
            max_penetration_m=rest.max_penetration_m, max_contact_gap_m=rest.max_contact_gap_m,
            parameters=self.parameters, solve_time_s=rest.solve_time_s, steps=rest.steps, converged=rest.converged,
            error_estimate_N=rest.error_estimate_N,
            limit_torque_Nm={joint + 1: torque for joint, torque in rest.at_limit},
            corrected_programs=rest.corrected_programs)


def check_rest_state(result: QuasistaticResult, cylinders: Sequence[Cylinder], finger: Finger) -> CoulombCheck:
    """The exact Coulomb check (`drake_hand.physics.statics.coulomb`) of a closing's rest state."""
    last = result.history[-1]
    slips = {(c.link, c.object): slip for c, slip in zip(last.contacts, last.slip_m)}
    return check_coulomb(finger, cylinders, result.q_rad, result.tendon_N, result.contact_forces(),
                         mu=result.parameters.mu, eta_m=result.parameters.eta_m,
                         gravity=result.parameters.gravity, slips_m=slips)


def quasistatic_closing(cylinders: Sequence[Cylinder], target: float,
                        parameters: QuasistaticParameters | None = None, *, model: str = DEFAULT_MODEL,
                        start: float = 0.0) -> QuasistaticResult:
    """`QuasistaticSolver` in one call: the closing from ``start`` to ``target`` (N, or m for a motor)."""
    return QuasistaticSolver(cylinders, parameters, model=model).close(target, start=start)
