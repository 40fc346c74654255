"""Which closed-form reduction is right: the full equilibrium against pins decides.

At a sample point of a grasp-state plane (a configuration q_s and three planned
contact points), a pin (a small fixed cylinder, D = 6 mm by default) is placed
touching each planned contact point on the link's palmar surface. The full
equilibrium solver (every joint free, PRB joints deflect) starts at q_s with
the tendon at T and follows the finger to the equilibrium it reaches. The
true verdict is *stable* when that equilibrium lies near q_s (every joint
within ``near_rad``) and all three pins stay pressed. Each reduction of the
closed form predicts a verdict (and forces, evaluated with contacts on the
palmar surface, where the pins are); the check reports how often each agrees
with the truth and, where the truth is stable, how far its forces are.

Friction: ``friction="cone"`` with mu (and eta) decides the truth by the
quasi-static Coulomb closing (`drake_hand.physics.quasistatic.finger`) from q_s at
tension T instead: the pins' friction holds links that would slide off them
without it. ``friction="fixed"`` with mu > 0 is the article's fixed ratio in the
equilibrium solver; the reductions' predictions stay frictionless.

Samples: half uniform over the plane, half from the union of the two
reductions' stable regions, where the two can disagree (a uniform sample
alone would be mostly points that both call unstable).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_hand.errors import DrakeHandError, InputError
from drake_hand.physics.geometry.objects import Cylinder, cylinder_on_face
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.statics.closed_form import REDUCTIONS, contact_forces
from drake_hand.physics.statics.equilibrium import EquilibriumSolver
from drake_hand.studies.executor import Executor, LocalPool, run_all, worker_cache
from drake_hand.studies.friction import coulomb_parameters
from drake_hand.studies.regions import Region

PIN_DIAMETER_m = 0.006
# The true verdict is 'stable' when the equilibrium stays this close to the sample (every joint).
NEAR_rad = 0.1


@dataclasses.dataclass(frozen=True)
class Verdict:
    """One sample: the truth and each reduction's prediction."""

    contacts: tuple[int, int, int]
    tendon_N: float
    plane: str
    q_rad: tuple[float, ...]
    contact_at: tuple[float, float, float]
    true_stable: bool | None  # None: the sample could not be set up (pins overlap the finger)
    true_forces_N: tuple[float, float, float] | None
    predicted_stable: dict[str, bool]
    predicted_forces_N: dict[str, tuple[float, float, float] | None]
    moved_rad: float | None
    note: str = ""


def pins_for(finger: Finger, q: np.ndarray, contacts, contact_at, diameter_m: float) -> list[Cylinder]:
    """Pins touching the palmar surface at the planned contact points of configuration q."""
    return [cylinder_on_face(finger, q, link, fraction * finger.link_lengths_m[link - 1], diameter_m)
            for link, fraction in zip(contacts, contact_at)]


def true_verdict(finger: Finger, q: np.ndarray, contacts, contact_at, tendon_N: float, *,
                 pin_diameter_m: float = PIN_DIAMETER_m, near_rad: float = NEAR_rad, friction: str = "fixed",
                 mu: float = 0.0, eta_m: float = 0.0) -> Verdict:
    """The full-equilibrium verdict at one sample (the Coulomb closing with ``friction="cone"``),
    beside both reductions' predictions."""
    coulomb = coulomb_parameters(friction, mu, eta_m)
    predicted_stable, predicted_forces = {}, {}
    for reduction in REDUCTIONS:
        result = contact_forces(finger, q, contacts, tendon_N, contact_at=contact_at, reduction=reduction,
                                on_surface=True, singular="nan")
        predicted_stable[reduction] = bool(result.stable)
        # A singular prediction has no forces (None, never NaN in the data).
        predicted_forces[reduction] = None if result.singular else tuple(float(v) for v in result.normal_N)
    common = dict(contacts=tuple(contacts), tendon_N=float(tendon_N), q_rad=tuple(float(v) for v in q),
                  contact_at=tuple(float(v) for v in contact_at), predicted_stable=predicted_stable,
                  predicted_forces_N=predicted_forces)
    pins = pins_for(finger, q, contacts, contact_at, pin_diameter_m)
    try:
        if coulomb is None:
            solver = EquilibriumSolver(finger, pins, mu=mu, from_open_finger=False)
            result = solver.solve(tendon_N, q_start=q, tendon_start_N=tendon_N, tendon_steps=1)
        else:
            result = _coulomb_truth(finger, pins, q, tendon_N, coulomb)
    except DrakeHandError as error:
        return Verdict(plane="", true_stable=None, true_forces_N=None, moved_rad=None,
                       note=str(error).splitlines()[0], **common)
    forces = np.zeros(3)
    for contact in result.contacts:
        if contact.object < 3 and contact.link == contacts[contact.object]:
            forces[contact.object] = contact.normal_force_N
    moved = float(np.max(np.abs(result.q_rad - q)))
    stable = bool(np.all(forces > 0) and moved <= near_rad)
    return Verdict(plane="", true_stable=stable, true_forces_N=tuple(float(v) for v in forces), moved_rad=moved,
                   **common)


def _coulomb_truth(finger: Finger, pins: list[Cylinder], q: np.ndarray, tendon_N: float, parameters):
    """The Coulomb closing from the sample at constant tension T (one ramp step, then to rest)."""
    from drake_hand.physics.quasistatic.finger import QuasistaticSolver

    if finger.model is None:
        raise InputError("the Coulomb closing needs a finger loaded from its SDF (finger.model)")
    parameters = dataclasses.replace(parameters, steps=1)
    # One solver per worker process and (model, pin diameters, parameters), its pins moved per sample.
    solver = worker_cache(("reduction-check closing", finger.model, tuple(pin.diameter_m for pin in pins), parameters),
                          lambda: QuasistaticSolver(pins, parameters, model=finger.model, from_open_finger=False))
    solver.move_objects(pins)
    return solver.close(tendon_N, start=tendon_N, q_start=q)


def sample_points(finger: Finger, regions_by_key: dict, per_region: int, seed: int) -> list[tuple]:
    """(set, tension, plane name, q, contact_at) samples: half uniform, half in a stable region."""
    rng = np.random.default_rng(seed)
    samples = []
    for (contacts, tendon, plane_name), (elastic, contact) in sorted(regions_by_key.items()):
        q_grid, at_grid = elastic.plane.grid(finger, contacts)
        rows, columns = q_grid.shape[:2]
        chosen = [(int(rng.integers(rows)), int(rng.integers(columns))) for _ in range(per_region - per_region // 2)]
        union = np.argwhere(elastic.stable | contact.stable)
        if len(union):
            picks = rng.choice(len(union), size=min(per_region // 2, len(union)), replace=False)
            chosen += [tuple(union[i]) for i in picks]
        samples += [(contacts, tendon, plane_name, q_grid[i, j], at_grid[i, j]) for i, j in chosen]
    return samples


def _run_sample(finger: Finger, sample: tuple) -> Verdict:
    contacts, tendon, plane_name, q, at, friction = sample
    return dataclasses.replace(true_verdict(finger, np.asarray(q), contacts, at, tendon, **friction),
                               plane=plane_name)


def reduction_check(finger: Finger, regions: list[Region], *, per_region: int = 6, seed: int = 0,
                    executor: Executor | None = None, workers: int | None = None, progress: bool = True,
                    friction: str = "fixed", mu: float = 0.0, eta_m: float = 0.0,
                    label: str = "reduction check") -> list[Verdict]:
    """Verdicts at sample points of every (set, tension, plane), in the order of the samples, on
    ``executor`` (`drake_hand.studies.executor`; default: the local pool of ``workers`` processes)
    (the truth with ``friction``, ``mu`` and ``eta_m`` as `true_verdict`); ``label`` names its progress lines."""
    coulomb_parameters(friction, mu, eta_m)
    options = {"friction": friction, "mu": float(mu), "eta_m": float(eta_m)}
    by_key: dict = {}
    for item in regions:
        by_key.setdefault((item.contacts, item.tendon_N, item.plane.name), {})[item.reduction] = item
    paired = {key: (value["elastic"], value["contact"]) for key, value in by_key.items()
              if {"elastic", "contact"} <= set(value)}
    payloads = [(tuple(contacts), float(tendon), plane, [float(v) for v in q], [float(v) for v in at], options)
                for contacts, tendon, plane, q, at in sample_points(finger, paired, per_region, seed)]
    return run_all(executor or LocalPool(workers), _run_sample, finger, payloads, description=label,
                   unit="sample", progress=progress)


def summarize(verdicts: list[Verdict]) -> dict[str, dict]:
    """Per reduction: agreement rate with the truth, and force error where the truth is stable."""
    valid = [v for v in verdicts if v.true_stable is not None]
    summary = {}
    for reduction in REDUCTIONS:
        agree = [v.predicted_stable[reduction] == v.true_stable for v in valid]
        errors = [
            float(np.max(np.abs(np.subtract(v.predicted_forces_N[reduction], v.true_forces_N)))
                  / max(np.max(np.abs(v.true_forces_N)), 1e-12))
            for v in valid if v.true_stable and v.predicted_forces_N[reduction] is not None
        ]
        summary[reduction] = {
            "samples": len(valid),
            "agreement_rate": float(np.mean(agree)) if agree else None,
            "false_stable": int(sum(v.predicted_stable[reduction] and not v.true_stable for v in valid)),
            "false_unstable": int(sum(not v.predicted_stable[reduction] and v.true_stable for v in valid)),
            "median_force_error_rel": float(np.median(errors)) if errors else None,
            "max_force_error_rel": float(np.max(errors)) if errors else None,
        }
    summary["setup_failures"] = {"count": len(verdicts) - len(valid)}
    summary["truth"] = {"stable": int(sum(bool(v.true_stable) for v in valid)), "samples": len(valid)}
    return summary
