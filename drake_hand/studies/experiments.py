r"""The article's experiments (its Sec. 5) in simulation, and its claims as predicates.

One function per figure of the article computes that figure's data on a finger
model and returns a typed result (``as_dict()`` gives the JSON written beside the
figure); `evaluate_claims` turns the written data into the claims table.

* Fig. 5 (Sec. 5.1), `sensor_pin_curves`: a stiff sensor, a small fixed pin on the
  palmar face at mid-link, under one link at a time (links 1 and 5, 2 and 3, 4
  and 6, the article's pairs), placed where the freely closing finger reaches it
  at T_onset = 3.5 N; the tendon is ramped from 0 to 5 N in the frictional
  quasi-static closing (`drake_hand.physics.quasistatic`), whose history gives
  the pin force against the tendon. Beside it the article's single-contact model
  (the closed form at the locked onset configuration, ``contact`` rule, and the
  ``elastic`` rule), and their mean absolute difference from the closing, to
  compare with the article's model-experiment errors
  (`drake_hand.article.SEC51_MEAN_ABS_ERROR_N`).
* Fig. 7 (Sec. 5.2), `grasp_histories`: cylinders of several diameters placed by a
  planner (passed in as a function: this module sits below the optimization
  package and never imports it) to engage {1, 6, 7} and {2, 6, 7}; the finger
  closes from open with rubber-pad friction, force-driven (tension ramp) and
  motor-driven (excursion ramp, stall at the final tension), quasi-statically, and
  in the SAP simulation (`drake_hand.physics.simulation`), whose first contact
  shows any impact. A set the planner cannot reach is recorded as such, and the
  closings run at its best placement found.
* Fig. 8 (Sec. 5.3), `random_vs_planned`: for each diameter, N random placements
  (seeded) against the planned one, all closed the same way: the number of
  contacts and the force margin (smallest contact force).

Units are SI; a contact is *pressed* when its normal force exceeds `PRESSED_N`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from drake_hand.article import (
    RECOMMENDED_SET,
    SEC41_FINAL_N,
    SEC41_FORCES_N,
    SEC41_ONSET_N,
    SEC41_PAIRS,
    SEC42_RANKING,
    SEC51_MEAN_ABS_ERROR_N,
    SEC52_DIAMETER_m,
)
from drake_hand.errors import DrakeHandError, InputError
from drake_hand.output import contact_label
from drake_hand.physics.closed_form import contact_forces, validate_contacts
from drake_hand.physics.contact import forces_by_link
from drake_hand.physics.model import Finger, check_tendon_N
from drake_hand.physics.objects import Cylinder, MAX_DIAMETER_m, face_gaps, palm_clearance_m
from drake_hand.physics.quasistatic import QuasistaticParameters, QuasistaticSolver
from drake_hand.physics.simulation import simulate
from drake_hand.studies.executor import Executor, LocalPool, run_all, worker_cache
from drake_hand.studies.placement import PLACEMENT_HEIGHT_m, placement_box
from drake_hand.studies.progress import track
from drake_hand.studies.sweep import onset_cylinder

# Friction of the article's rubber pads (Sec. 5.2). The article gives no value; dry rubber on
# rigid surfaces (plastics, metals) has a coefficient of about 0.5-1.0 in engineering friction
# tables, and we take 0.8 from that range. An assumption, not a measurement: --mu changes it.
RUBBER_PAD_MU = 0.8
# The Sec. 5.1 six-axis sensor presses the link with a hard probe: dry plastic on metal, ~0.2-0.4.
SENSOR_MU = 0.3
# Diameter of the stiff sensor pin (m): small against the links (11-20 mm), as the pins of the
# reduction check; reduced by `onset_cylinder` where it would touch another link first.
PIN_DIAMETER_m = 0.006
# Diameters of Fig. 7/8 (m): the minimum set, the article's named 84 mm among them.
FIG7_DIAMETERS_m = (0.05, 0.06, 0.07, SEC52_DIAMETER_m)
# The two sensor layouts of Sec. 5.2.
FIG7_SETS = ((1, 6, 7), RECOMMENDED_SET)
GRASP_TENDON_N = SEC41_FINAL_N
# A contact carries force (is "pressed") above this normal force (N). The closing's own
# tolerance is 1e-6 N; 1 mN stays far below what the article's 0-10 N thin-film sensors resolve,
# so "no force" here is no force to any sensor, and a pressed contact is one a sensor could see.
PRESSED_N = 1e-3
# Fig. 7: a first contact "comes with an impact" when, within IMPACT_WINDOW_s after it, the
# simulated force exceeds the quasi-static force at the same tension by this fraction of the
# link's final quasi-static force.
IMPACT_WINDOW_s = 0.1
IMPACT_EXCESS_FRACTION = 0.1
# Sec. 4.2 ranking: supported when at least this fraction of the pairs of sets the article
# orders strictly are ordered alike by our stable areas (3/4: most of its ordering holds).
RANKING_CONCORDANCE = 0.75
VERDICTS = ("supported", "contradicted", "untestable")


# -- shared checks ---------------------------------------------------------------------------------


def _check_article_links(finger: Finger) -> None:
    needed = max(max(pair) for pair in SEC41_PAIRS)
    if finger.num_links < needed:
        raise InputError(f"the article's experiments name links up to {needed}; this model has "
                         f"{finger.num_links} links: use a 7-link finger model")


def check_diameters(finger: Finger, diameters_m: Sequence[float], tendon_N: float = GRASP_TENDON_N) -> tuple:
    """The diameters (m) as floats, each one the finger can touch: refused with a message otherwise.

    A diameter is touchable when some placement of the placement box (`placement_box`: centre x
    along the finger, lowest point 0.5-20.5 mm above the palmar surface) clear of the palm is
    reached by the freely closing finger before the tendon reaches ``tendon_N``.
    """
    tendon_N = check_tendon_N(tendon_N)
    diameters = []
    for value in diameters_m:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or not 0 < value <= MAX_DIAMETER_m:
            raise InputError(f"cylinder diameter must be in (0, {MAX_DIAMETER_m}] m (60 mm is 0.06), got {value!r}")
        diameters.append(float(value))
    if not diameters:
        raise InputError("give at least one cylinder diameter (m), e.g. 0.06")
    for diameter in diameters:
        if not _touchable(finger, diameter, tendon_N):
            raise InputError(
                f"the finger cannot touch a {1e3 * diameter:.1f} mm cylinder: no placement of the "
                f"placement box clear of the palm is reached by the closing finger up to T = {tendon_N:g} N; "
                "choose another diameter")
    return tuple(diameters)


def _touchable(finger: Finger, diameter_m: float, tendon_N: float) -> bool:
    (x_lo, x_hi), (y_lo, y_hi) = placement_box(finger, diameter_m)
    radius = 0.5 * diameter_m
    centers = [(x, y) for x in np.linspace(x_lo, x_hi, 17) for y in np.linspace(y_lo, y_hi, 5)
               if palm_clearance_m(finger, (x, y), radius) >= 0]
    if not centers:
        return False
    cylinders = [Cylinder(diameter_m, center) for center in centers]
    for tension in np.linspace(0.0, tendon_N, 41)[1:]:
        gaps = face_gaps(finger, finger.free_closing_angles(tension), cylinders).gap_m
        if np.min(gaps) <= 0.0:
            return True
    return False


def _force_rows(contacts, num_links: int) -> np.ndarray:
    row = np.zeros(num_links)
    for contact in contacts:
        if contact.mode != "separated":
            row[contact.link - 1] += contact.normal_force_N
    return row


# -- Fig. 5: a stiff sensor under one link -----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PinCurve:
    """The sensor pin under one link, tendon ramped from 0 (Fig. 5).

    Args:
        link: the link pressed on the pin.
        pin: the pin (a small fixed cylinder) at mid-link of ``link`` at the onset configuration.
        tendon_N: the tendon at each recorded step (K,), increasing.
        force_N: the pin's force on ``link`` (K,).
        other_links_N: the largest force on any other link (K,): zero when only the pin is touched.
        closed_form_contact_N, closed_form_elastic_N: the article's single-contact model at the
            locked onset configuration, ``contact`` and ``elastic`` rules, 0 before the onset (K,).
    """

    link: int
    pin: Cylinder
    tendon_N: np.ndarray
    force_N: np.ndarray
    other_links_N: np.ndarray
    closed_form_contact_N: np.ndarray
    closed_form_elastic_N: np.ndarray

    def mean_abs_error_N(self, rule: str, tendon_onset_N: float) -> float:
        """Mean |closing - closed form| over the steps from the onset on (the article's error measure)."""
        model = self.closed_form_contact_N if rule == "contact" else self.closed_form_elastic_N
        after = self.tendon_N >= tendon_onset_N - 1e-12
        return float(np.mean(np.abs(self.force_N[after] - model[after])))

    def as_dict(self) -> dict:
        return {"link": self.link, "pin": self.pin.as_dict(), "tendon_N": self.tendon_N.tolist(),
                "force_N": self.force_N.tolist(), "other_links_N": self.other_links_N.tolist(),
                "closed_form_contact_N": self.closed_form_contact_N.tolist(),
                "closed_form_elastic_N": self.closed_form_elastic_N.tolist()}


@dataclasses.dataclass(frozen=True)
class SensorPinResult:
    """Fig. 5: one `PinCurve` per link of the article's pairs."""

    curves: tuple[PinCurve, ...]
    pairs: tuple[tuple[int, int], ...]
    tendon_onset_N: float
    tendon_final_N: float
    mu: float

    def curve(self, link: int) -> PinCurve:
        return next(curve for curve in self.curves if curve.link == link)

    def as_dict(self) -> dict:
        errors = {f"{a},{b}": {rule: {str(link): self.curve(link).mean_abs_error_N(rule, self.tendon_onset_N)
                                      for link in (a, b)} for rule in ("contact", "elastic")}
                  for a, b in self.pairs}
        return {"tendon_onset_N": self.tendon_onset_N, "tendon_final_N": self.tendon_final_N, "mu": self.mu,
                "pairs": [list(pair) for pair in self.pairs], "curves": [c.as_dict() for c in self.curves],
                "mean_abs_error_N": errors}


def sensor_pin_curves(finger: Finger, *, tendon_onset_N: float = SEC41_ONSET_N,
                      tendon_final_N: float = SEC41_FINAL_N, steps: int = 50, mu: float = SENSOR_MU,
                      pin_diameter_m: float = PIN_DIAMETER_m, pairs=SEC41_PAIRS,
                      progress: bool = True) -> SensorPinResult:
    """Fig. 5: the force on each link of ``pairs`` pressed on a pin, tendon 0 -> ``tendon_final_N``."""
    _check_article_links(finger)
    tendon_final_N = check_tendon_N(tendon_final_N)
    if not 0 < tendon_onset_N < tendon_final_N:
        raise InputError(f"need 0 < T_onset < T_final, got {tendon_onset_N} and {tendon_final_N}")
    links = [link for pair in pairs for link in pair]
    parameters = QuasistaticParameters(mu=mu, steps=steps, tolerance=None)
    q_onset = finger.free_closing_angles(tendon_onset_N)
    curves = []
    for link in track(links, total=len(links), description="Fig. 5 sensor pins", unit="link", enabled=progress):
        pin = onset_cylinder(finger, link, tendon_onset_N, pin_diameter_m)
        result = QuasistaticSolver([pin], parameters, model=finger.model).close(tendon_final_N)
        # The last program of each ramp value is its quasi-static state.
        history = [step for index, step in enumerate(result.history)
                   if index + 1 == len(result.history) or result.history[index + 1].tendon_N != step.tendon_N]
        tendon = np.array([0.0] + [step.tendon_N for step in history])
        forces = np.vstack([np.zeros(finger.num_links)] + [_force_rows(step.contacts, finger.num_links)
                                                           for step in history])
        others = np.max(np.delete(forces, link - 1, axis=1), axis=1)
        model = {}
        for rule in ("contact", "elastic"):
            values = contact_forces(finger, np.broadcast_to(q_onset, (len(tendon), finger.num_links)), (link,),
                                    tendon, reduction=rule).normal_N[:, 0]
            model[rule] = np.where(tendon >= tendon_onset_N, np.maximum(values, 0.0), 0.0)
        curves.append(PinCurve(link, pin, tendon, forces[:, link - 1], others, model["contact"], model["elastic"]))
    return SensorPinResult(tuple(curves), tuple(tuple(pair) for pair in pairs), float(tendon_onset_N),
                           float(tendon_final_N), float(mu))


# -- the planner seam ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PlannedPlacement:
    """What a planner answers for one diameter and target set.

    Args:
        diameter_m, target: the question.
        achievable: the planner found a placement whose closing reaches ``target``.
        center_m: that placement, or the best found when not achievable (None: nothing found).
        contacts, forces_N: what the planner's own verification reached there.
        message: the planner's reason when not achievable.
    """

    diameter_m: float
    target: tuple[int, ...]
    achievable: bool
    center_m: tuple[float, float] | None
    contacts: tuple[int, ...] = ()
    forces_N: tuple[float, ...] = ()
    message: str = ""

    def as_dict(self) -> dict:
        return {"diameter_m": self.diameter_m, "target": list(self.target), "achievable": self.achievable,
                "center_m": None if self.center_m is None else list(self.center_m),
                "contacts": list(self.contacts), "forces_N": list(self.forces_N), "message": self.message}


# planner(finger, diameter_m, target, tendon_N) -> PlannedPlacement
Planner = Callable[[Finger, float, tuple, float], PlannedPlacement]


# -- Fig. 7: contact forces during the grasp -----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ContactHistory:
    """Force on every link along one closing.

    Args:
        source: ``quasistatic-tension``, ``quasistatic-motor`` or ``simulation``.
        axis: the closing's progress per sample: the drive over its final value (quasi-static),
            or the time in s (simulation).
        tendon_N: the tension per sample.
        forces_N: (K, n) normal force on each link (all objects summed).
        error: why the closing failed ("" when it did not).
    """

    source: str
    axis: np.ndarray
    tendon_N: np.ndarray
    forces_N: np.ndarray
    error: str = ""

    @property
    def final_N(self) -> np.ndarray:
        return self.forces_N[-1] if len(self.forces_N) else np.zeros(0)

    def as_dict(self) -> dict:
        return {"source": self.source, "axis": self.axis.tolist(), "tendon_N": self.tendon_N.tolist(),
                "forces_N": self.forces_N.tolist(), "error": self.error}


@dataclasses.dataclass(frozen=True)
class GraspRun:
    """One cylinder and target set of Fig. 7: the plan and the three closings at its placement."""

    planned: PlannedPlacement
    histories: tuple[ContactHistory, ...]
    first_contact_link: int | None
    impact_excess_N: float | None

    def history(self, source: str) -> ContactHistory | None:
        return next((h for h in self.histories if h.source == source), None)

    def as_dict(self) -> dict:
        return {"planned": self.planned.as_dict(), "histories": [h.as_dict() for h in self.histories],
                "first_contact_link": self.first_contact_link, "impact_excess_N": self.impact_excess_N}


@dataclasses.dataclass(frozen=True)
class GraspHistories:
    """Fig. 7: one `GraspRun` per (diameter, set)."""

    runs: tuple[GraspRun, ...]
    mu: float
    tendon_N: float

    def as_dict(self) -> dict:
        return {"mu": self.mu, "tendon_N": self.tendon_N, "pressed_N": PRESSED_N,
                "runs": [run.as_dict() for run in self.runs]}


def _quasistatic_history(finger: Finger, cylinder: Cylinder, parameters: QuasistaticParameters, target: float,
                         source: str) -> tuple[ContactHistory, float]:
    """The closing's history and its final tendon excursion (m; NaN when it failed)."""
    try:
        result = QuasistaticSolver([cylinder], parameters, model=finger.model).close(target)
    except DrakeHandError as error:
        empty = np.zeros((0, finger.num_links))
        return ContactHistory(source, np.zeros(0), np.zeros(0), empty, str(error).splitlines()[0]), math.nan
    tension_drive = parameters.drive == "tension"
    axis = [0.0] + [(step.tendon_N if tension_drive else step.excursion_m) / target for step in result.history]
    tendon = [0.0] + [step.tendon_N for step in result.history]
    forces = [np.zeros(finger.num_links)] + [_force_rows(step.contacts, finger.num_links) for step in result.history]
    return ContactHistory(source, np.array(axis), np.array(tendon), np.array(forces)), result.excursion_m


def _simulated_history(finger: Finger, cylinder: Cylinder, mu: float, tendon_N: float, *, ramp_time_s: float,
                       hold_s: float, time_step_s: float | None, sample_period_s: float) -> ContactHistory:
    try:
        result = simulate([cylinder], tendon_N, model=finger.model, mu=mu, ramp_time_s=ramp_time_s,
                          time_step_s=time_step_s, sample_period_s=sample_period_s,
                          max_time_s=ramp_time_s + hold_s)
    except DrakeHandError as error:
        empty = np.zeros((0, finger.num_links))
        return ContactHistory("simulation", np.zeros(0), np.zeros(0), empty, str(error).splitlines()[0])
    times = [0.0] + [sample[0] for sample in result.trajectory]
    tendon = [0.0] + [sample[2] for sample in result.trajectory]
    forces = [np.zeros(finger.num_links)]
    for sample in result.trajectory:
        row = np.zeros(finger.num_links)
        for contact in sample[3]:
            row[contact.link - 1] += max(contact.normal_force_N, 0.0)
        forces.append(row)
    return ContactHistory("simulation", np.array(times), np.array(tendon), np.array(forces))


def impact(simulation: ContactHistory, quasistatic: ContactHistory) -> tuple[int | None, float | None]:
    """(first link the simulation touches, its largest force excess over the quasi-static force at the
    same tension within `IMPACT_WINDOW_s` after the touch); (None, None) when nothing is touched."""
    if not len(simulation.forces_N) or not len(quasistatic.forces_N):
        return None, None
    pressed = np.argwhere(simulation.forces_N > PRESSED_N)
    if not len(pressed):
        return None, None
    first_sample = int(pressed[0, 0])
    link = int(np.argmax(simulation.forces_N[first_sample])) + 1
    window = (simulation.axis >= simulation.axis[first_sample]) & \
        (simulation.axis <= simulation.axis[first_sample] + IMPACT_WINDOW_s)
    order = np.argsort(quasistatic.tendon_N, kind="stable")
    static = np.interp(simulation.tendon_N[window], quasistatic.tendon_N[order],
                       quasistatic.forces_N[order, link - 1])
    return link, float(np.max(simulation.forces_N[window, link - 1] - static))


def grasp_histories(finger: Finger, planner: Planner, *, diameters_m: Sequence[float] = FIG7_DIAMETERS_m,
                    sets=FIG7_SETS, mu: float = RUBBER_PAD_MU, tendon_N: float = GRASP_TENDON_N,
                    steps: int = 40, ramp_time_s: float = 0.5, hold_s: float = 1.0, time_step_s: float | None = None,
                    sample_period_s: float = 0.005, progress: bool = True) -> GraspHistories:
    """Fig. 7: for each diameter and set, the planned placement and the finger closing on it.

    The simulation ramps the tendon over ``ramp_time_s`` and holds it ``hold_s`` (with friction it
    creeps and never settles exactly: see `drake_hand.physics.simulation`), at ``time_step_s``
    (None: the simulation's default, 0.1 ms with friction), sampled every ``sample_period_s``.
    """
    _check_article_links(finger)
    diameters = check_diameters(finger, diameters_m, tendon_N)
    targets = [validate_contacts(finger, target) for target in sets]
    tension = QuasistaticParameters(mu=mu, steps=steps, tolerance=None)
    motor = QuasistaticParameters(mu=mu, steps=steps, tolerance=None, drive="excursion",
                                  stall_N=tendon_N)
    tasks = [(diameter, target) for diameter in diameters for target in targets]
    runs = []
    for diameter, target in track(tasks, total=len(tasks), description="Fig. 7 grasps", unit="grasp",
                                  enabled=progress):
        planned = planner(finger, diameter, tuple(target), tendon_N)
        if planned.center_m is None:
            runs.append(GraspRun(planned, (), None, None))
            continue
        cylinder = Cylinder(diameter, planned.center_m)
        force_driven, excursion_m = _quasistatic_history(finger, cylinder, tension, tendon_N, "quasistatic-tension")
        histories = [force_driven]
        if not force_driven.error:
            # The motor reels the tendon in 5 % beyond the force-driven closing's excursion and stalls
            # at the same final tension: the rest state of a tension ramp, reached excursion-controlled.
            histories.append(_quasistatic_history(finger, cylinder, motor, 1.05 * excursion_m,
                                                  "quasistatic-motor")[0])
        simulated = _simulated_history(finger, cylinder, mu, tendon_N, ramp_time_s=ramp_time_s, hold_s=hold_s,
                                       time_step_s=time_step_s, sample_period_s=sample_period_s)
        histories.append(simulated)
        link, excess = impact(simulated, force_driven)
        runs.append(GraspRun(planned, tuple(histories), link, excess))
    return GraspHistories(tuple(runs), float(mu), float(tendon_N))


# -- Fig. 8: random against planned placements ----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class GraspOutcome:
    """Where one closing ends: contacts pressed, their forces, the margin (0 with no contact)."""

    center_m: tuple[float, float]
    contacts: tuple[int, ...]
    forces_N: tuple[float, ...]
    error: str = ""

    @property
    def margin_N(self) -> float:
        return min(self.forces_N) if self.forces_N else 0.0

    def as_dict(self) -> dict:
        return {"center_m": list(self.center_m), "contacts": list(self.contacts), "forces_N": list(self.forces_N),
                "margin_N": self.margin_N, "error": self.error}


@dataclasses.dataclass(frozen=True)
class RandomVsPlanned:
    """Fig. 8 for one diameter."""

    diameter_m: float
    seed: int
    planned: PlannedPlacement
    planned_outcome: GraspOutcome | None
    random: tuple[GraspOutcome, ...]

    def as_dict(self) -> dict:
        return {"diameter_m": self.diameter_m, "seed": self.seed, "planned": self.planned.as_dict(),
                "planned_outcome": None if self.planned_outcome is None else self.planned_outcome.as_dict(),
                "random": [outcome.as_dict() for outcome in self.random]}


def random_placements(finger: Finger, diameter_m: float, count: int, seed: int) -> list[tuple[float, float]]:
    """``count`` cylinder centres drawn uniformly over the placement box, clear of the palm.

    The generator is seeded by (seed, diameter in um), so a diameter's placements do not depend on
    which other diameters are drawn.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InputError(f"the number of random placements must be an integer >= 1, got {count!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"the seed must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng([seed, int(round(1e6 * diameter_m))])
    (x_lo, x_hi), _ = placement_box(finger, diameter_m)
    lift = float(np.max(finger.contact_surface_offset_m)) + 0.5 * diameter_m
    centers: list[tuple[float, float]] = []
    for _ in range(1000 * count):
        x = float(rng.uniform(x_lo, x_hi))
        y = lift + float(rng.uniform(*PLACEMENT_HEIGHT_m))
        if palm_clearance_m(finger, (x, y), 0.5 * diameter_m) >= 0:
            centers.append((x, y))
            if len(centers) == count:
                return centers
    raise InputError(f"no placement of a {1e3 * diameter_m:.1f} mm cylinder in the placement box is clear "
                     "of the palm: choose a smaller diameter")


def _close_outcome(finger: Finger, task: tuple) -> GraspOutcome:
    diameter, center, mu, tendon, steps = task
    center = tuple(center)
    cylinder = Cylinder(diameter, center)
    try:
        # Per worker process: one quasi-static solver per (model, D, mu, steps), moved from placement to placement.
        solver = worker_cache(("fig8 closing", finger.model, diameter, mu, steps), lambda: QuasistaticSolver(
            [cylinder], QuasistaticParameters(mu=mu, steps=steps, tolerance=None), model=finger.model))
        solver.move_objects([cylinder])
        result = solver.close(tendon)
    except DrakeHandError as error:
        return GraspOutcome(center, (), (), str(error).splitlines()[0])
    forces = forces_by_link(result.contacts, pressed_N=PRESSED_N)  # a joint contact counts on both links
    return GraspOutcome(center, tuple(forces), tuple(forces.values()))


def random_vs_planned(finger: Finger, planned: Sequence[PlannedPlacement], *, count: int, seed: int,
                      mu: float = RUBBER_PAD_MU, tendon_N: float = GRASP_TENDON_N, steps: int = 40,
                      executor: Executor | None = None, workers: int | None = None,
                      progress: bool = True) -> list[RandomVsPlanned]:
    """Fig. 8: per planned placement (one per diameter), ``count`` random ones, all closed alike
    (the frictional quasi-static closing, force-driven), on ``executor`` (`drake_hand.studies.executor`;
    default: the local pool of ``workers`` processes)."""
    tendon_N = check_tendon_N(tendon_N)
    check_diameters(finger, [p.diameter_m for p in planned], tendon_N)
    tasks, owners = [], []
    for index, plan in enumerate(planned):
        centers = random_placements(finger, plan.diameter_m, count, seed)
        if plan.center_m is not None:
            tasks.append((plan.diameter_m, tuple(plan.center_m), mu, tendon_N, steps))
            owners.append((index, "planned"))
        tasks += [(plan.diameter_m, center, mu, tendon_N, steps) for center in centers]
        owners += [(index, "random")] * len(centers)
    outcomes = run_all(executor or LocalPool(workers), _close_outcome, finger, tasks,
                       description="Fig. 8 random vs planned", progress=progress)
    results = []
    for index, plan in enumerate(planned):
        mine = [(kind, outcome) for (owner, kind), outcome in zip(owners, outcomes) if owner == index]
        planned_outcome = next((outcome for kind, outcome in mine if kind == "planned"), None)
        results.append(RandomVsPlanned(plan.diameter_m, seed, plan, planned_outcome,
                                       tuple(outcome for kind, outcome in mine if kind == "random")))
    return results


def planned_for_fig8(runs: Sequence[GraspRun]) -> list[PlannedPlacement]:
    """Per diameter, the plan Fig. 8 compares with: the recommended set's when achievable, else the first
    achievable set's, else the recommended set's best placement found."""
    by_diameter: dict[float, list[PlannedPlacement]] = {}
    for run in runs:
        by_diameter.setdefault(run.planned.diameter_m, []).append(run.planned)
    chosen = []
    for plans in by_diameter.values():
        recommended = [p for p in plans if p.target == RECOMMENDED_SET]
        achievable = [p for p in plans if p.achievable]
        chosen.append((recommended if recommended and recommended[0].achievable else achievable or recommended
                       or plans)[0])
    return chosen


# -- the claims table -------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Claim:
    """One claim of the article, in our words, with the verdict our data gives and the number that decided it."""

    id: str
    section: str
    claim: str
    model: str
    verdict: str
    evidence: str

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _verdict(holds: bool) -> str:
    return "supported" if holds else "contradicted"


def _pin_forces_at_final(fig5: dict) -> dict[int, float]:
    return {curve["link"]: curve["force_N"][-1] for curve in fig5["curves"]}


def _pair_scale_N(link: int) -> float:
    """The article's mean model-experiment error of the pair holding ``link`` (the largest for others)."""
    for pair, error in SEC51_MEAN_ABS_ERROR_N.items():
        if link in pair:
            return error
    return max(SEC51_MEAN_ABS_ERROR_N.values())


def _sec41_claims(fig5: dict) -> list[tuple[str, str, str, str, str]]:
    claims = []
    final = _pin_forces_at_final(fig5)
    given = {link: force for link, force in SEC41_FORCES_N.items() if force is not None and link in final}
    deviations = {link: final[link] - force for link, force in given.items()}
    worst = max(deviations, key=lambda link: abs(deviations[link]) / _pair_scale_N(link))
    within = all(abs(d) <= _pair_scale_N(link) for link, d in deviations.items())
    claims.append(("sec41-force-values", "4.1",
                   "single-contact forces at 5 N after contact at 3.5 N equal the article's values within its "
                   "Sec. 5.1 model-experiment error of the link's pair",
                   _verdict(within),
                   f"worst: link {worst} {final[worst]:.3f} N vs {given[worst]:.2f} N (|diff| "
                   f"{abs(deviations[worst]):.3f} N, scale {_pair_scale_N(worst):.2f} N); "
                   + ", ".join(f"f{link} = {final[link]:.3f}" for link in sorted(given))))
    curves = {curve["link"]: curve for curve in fig5["curves"]}
    differences = {}
    for a, b in (tuple(pair) for pair in fig5["pairs"]):
        tendon = np.array(curves[a]["tendon_N"])
        grid = np.linspace(fig5["tendon_onset_N"], fig5["tendon_final_N"], 21)
        fa = np.interp(grid, tendon, curves[a]["force_N"])
        fb = np.interp(grid, np.array(curves[b]["tendon_N"]), curves[b]["force_N"])
        differences[(a, b)] = float(np.mean(np.abs(fa - fb)))
    alike = all(differences[pair] <= SEC51_MEAN_ABS_ERROR_N.get(pair, _pair_scale_N(pair[0])) for pair in differences)
    claims.append(("sec41-pairs-alike", "4.1",
                   "the force on links 1 and 5, on 2 and 3, and on 4 and 6 changes alike with the tendon "
                   "(mean difference within the article's error of that pair)",
                   _verdict(alike),
                   "; ".join(f"links {a},{b}: mean |f{a} - f{b}| = {d:.3f} N (scale "
                             f"{SEC51_MEAN_ABS_ERROR_N.get((a, b), 0.0):.2f} N)" for (a, b), d in differences.items())))
    others = {link: force for link, force in final.items() if link not in (2, 3)}
    if 2 in final and 3 in final and others:
        best_other = max(others, key=others.get)
        claims.append(("sec41-links23-best", "4.1",
                       "a single contact on link 2 or 3 receives more force per tendon force than one on any "
                       "other link",
                       _verdict(min(final[2], final[3]) > others[best_other]),
                       f"f2 = {final[2]:.3f} N, f3 = {final[3]:.3f} N; largest other: f{best_other} = "
                       f"{others[best_other]:.3f} N at {fig5['tendon_final_N']:g} N"))
    errors = fig5["mean_abs_error_N"]
    rows = {tuple(int(v) for v in key.split(",")): values["contact"] for key, values in errors.items()}
    worst_pair = max(rows, key=lambda pair: max(rows[pair].values()) / SEC51_MEAN_ABS_ERROR_N.get(pair, 1.0))
    agree = all(max(values.values()) <= SEC51_MEAN_ABS_ERROR_N.get(pair, 0.0) for pair, values in rows.items())
    claims.append(("sec51-model-error", "5.1",
                   "the article's single-contact model (locked onset configuration, contact rule) predicts the "
                   "pin force along the ramp within the article's mean model-experiment error of each pair",
                   _verdict(agree),
                   "; ".join(f"links {a},{b}: " + ", ".join(f"{float(v):.3f}" for v in rows[(a, b)].values())
                             + f" N (article {SEC51_MEAN_ABS_ERROR_N.get((a, b), 0.0):.2f} N)" for a, b in rows)
                   + f"; worst pair {contact_label(worst_pair)}"))
    return claims


def _areas(regions: list[dict], plane: str, reduction: str, tendon_N: float) -> dict[tuple, float]:
    return {tuple(r["contacts"]): r["stable_area"] for r in regions
            if r["plane"] == plane and r["reduction"] == reduction and math.isclose(r["tendon_N"], tendon_N)}


def _sec42_claims(regions: list[dict]) -> list[tuple[str, str, str, str, str]]:
    claims = []
    low, high = 4.0, 5.0
    combos = sorted({(r["plane"], r["reduction"]) for r in regions})
    article_rank = {tuple(s): rank for s, rank in SEC42_RANKING}
    for plane, reduction in combos:
        tag = f"{reduction}, {plane} plane"
        a_low, a_high = _areas(regions, plane, reduction, low), _areas(regions, plane, reduction, high)
        if not a_high:
            continue
        units = next(r["area_units"] for r in regions if r["plane"] == plane)
        if a_low:
            smaller = [s for s in a_high if s in a_low and a_high[s] < a_low[s]]
            claims.append((f"sec42-larger-tension/{reduction}/{plane}", "4.2",
                           f"every three-contact set has a stable region at 5 N at least as large as at 4 N ({tag})",
                           _verdict(not smaller),
                           f"{len(a_high) - len(smaller)}/{len(a_high)} sets not smaller at 5 N"
                           + (f"; smaller: {', '.join(contact_label(s) for s in smaller)}" if smaller else "")))
        pairs = [(s, t) for s in article_rank for t in article_rank if article_rank[s] < article_rank[t]
                 and s in a_high and t in a_high]
        concordant = sum(a_high[s] > a_high[t] for s, t in pairs)
        order = " > ".join(f"{contact_label(s)} {a_high[s]:.3g}" for s in sorted(a_high, key=lambda s: -a_high[s]))
        claims.append((f"sec42-ranking/{reduction}/{plane}", "4.2",
                       f"the 8 sets rank by stable area as the article orders them, at least "
                       f"{RANKING_CONCORDANCE:.0%} of its strictly ordered pairs alike ({tag}, 5 N)",
                       _verdict(bool(pairs) and concordant >= RANKING_CONCORDANCE * len(pairs)),
                       f"{concordant}/{len(pairs)} pairs alike; ours ({units}): {order}"))
        with_one = [s for s in a_high if 1 in s]
        without = [s for s in a_high if 1 not in s]
        if with_one and without:
            mean_one = float(np.mean([a_high[s] for s in with_one]))
            mean_other = float(np.mean([a_high[s] for s in without]))
            claims.append((f"sec42-avoid-link1/{reduction}/{plane}", "4.2",
                           f"sets with a contact on link 1 have smaller stable regions than the others ({tag}, 5 N)",
                           _verdict(mean_one < mean_other),
                           f"mean area with link 1 {mean_one:.3g} {units}, without {mean_other:.3g} {units}"))
        if RECOMMENDED_SET in a_high:
            best = max(a_high.values())
            tied = [s for s in a_high if s != RECOMMENDED_SET and math.isclose(a_high[s], best, rel_tol=1e-9)]
            first = math.isclose(a_high[RECOMMENDED_SET], best, rel_tol=1e-9)
            leader = max(a_high, key=a_high.get)
            claims.append((f"sec42-best-set/{reduction}/{plane}", "4.2",
                           f"{{2,6,7}} has the largest stable region of the 8 sets ({tag}, 5 N)",
                           _verdict(first),
                           f"{{2,6,7}} {a_high[RECOMMENDED_SET]:.3g} {units}, largest "
                           f"{contact_label(leader)} {best:.3g} {units}"
                           + (f"; tied with {', '.join(contact_label(s) for s in tied)}" if first and tied else "")))
    return claims


def _pressed_after_all(forces: np.ndarray, links: Sequence[int]) -> tuple[bool, float]:
    """Whether, once every link of ``links`` is pressed, all stay pressed to the end; and the smallest force then."""
    columns = forces[:, [link - 1 for link in links]]
    together = np.flatnonzero(np.all(columns > PRESSED_N, axis=1))
    if not len(together):
        return False, float(np.max(np.min(columns, axis=1))) if len(columns) else 0.0
    after = columns[together[0]:]
    return bool(np.all(after > PRESSED_N)), float(np.min(after))


def _sec52_claims(fig7: dict) -> list[tuple[str, str, str, str, str]]:
    claims = []
    runs = fig7["runs"]
    sources = ("quasistatic-tension", "quasistatic-motor", "simulation")

    def runs_for(target):
        return [run for run in runs if tuple(run["planned"]["target"]) == tuple(target)]

    def unreachable(chosen):
        return "; ".join(f"{1e3 * run['planned']['diameter_m']:.0f} mm: {run['planned']['message'] or 'not achievable'}"
                         for run in chosen if not run["planned"]["achievable"])

    def history(run, source):
        found = [h for h in run["histories"] if h["source"] == source and not h["error"] and h["forces_N"]]
        return np.array(found[0]["forces_N"]) if found else None

    for source in sources:
        chosen = runs_for((1, 6, 7))
        testable = [(run, history(run, source)) for run in chosen if run["planned"]["achievable"]]
        testable = [(run, forces) for run, forces in testable if forces is not None]
        text = f"with the placement planned for {{1,6,7}}, link 6 carries no force throughout the closing ({source})"
        if not testable:
            reason = unreachable(chosen) or "no closing finished"
            claims.append((f"sec52-167-link6-unloaded/{source}", "5.2", text, "untestable",
                           reason if chosen else "no {1,6,7} runs"))
        else:
            peaks = {run["planned"]["diameter_m"]: float(np.max(forces[:, 5])) for run, forces in testable}
            claims.append((f"sec52-167-link6-unloaded/{source}", "5.2", text,
                           _verdict(all(p <= PRESSED_N for p in peaks.values())),
                           ", ".join(f"{1e3 * d:.0f} mm: max f6 {p:.3f} N" for d, p in peaks.items())))
        at84 = [run for run in chosen if math.isclose(run["planned"]["diameter_m"], SEC52_DIAMETER_m)]
        text = (f"with the placement planned for {{1,6,7}} on a {1e3 * SEC52_DIAMETER_m:.0f} mm cylinder, link 1 "
                f"touches and then loses contact as the finger closes ({source})")
        forces = history(at84[0], source) if at84 and at84[0]["planned"]["achievable"] else None
        if forces is None:
            reason = ("84 mm not among the diameters" if not at84 else
                      unreachable(at84) or "the closing did not finish")
            claims.append((f"sec52-167-84mm-link1-lost/{source}", "5.2", text, "untestable", reason))
        else:
            touched, final = float(np.max(forces[:, 0])), float(forces[-1, 0])
            claims.append((f"sec52-167-84mm-link1-lost/{source}", "5.2", text,
                           _verdict(touched > PRESSED_N and final <= PRESSED_N),
                           f"max f1 {touched:.3f} N, final f1 {final:.3f} N"))
        chosen = runs_for(RECOMMENDED_SET)
        testable = [(run, history(run, source)) for run in chosen if run["planned"]["achievable"]]
        testable = [(run, forces) for run, forces in testable if forces is not None]
        text = (f"with the placement planned for {{2,6,7}}, links 2, 6 and 7 all stay pressed from the moment "
                f"all three touch to the end ({source})")
        if not testable:
            reason = unreachable(chosen) or "no closing finished"
            claims.append((f"sec52-267-all-pressed/{source}", "5.2", text, "untestable",
                           reason if chosen else "no {2,6,7} runs"))
        else:
            checks = {run["planned"]["diameter_m"]: _pressed_after_all(forces, RECOMMENDED_SET)
                      for run, forces in testable}
            claims.append((f"sec52-267-all-pressed/{source}", "5.2", text,
                           _verdict(all(held for held, _ in checks.values())),
                           ", ".join(f"{1e3 * d:.0f} mm: {'held' if held else 'not held'}, smallest {m:.3f} N"
                                     for d, (held, m) in checks.items())))
    link1_first = [run for run in runs if run["first_contact_link"] == 1 and run["impact_excess_N"] is not None]
    text = ("a first contact on link 1 comes with an impact: the simulated force overshoots the quasi-static one "
            f"by more than {IMPACT_EXCESS_FRACTION:.0%} of its final value within {IMPACT_WINDOW_s:g} s")
    if not link1_first:
        claims.append(("sec52-link1-impact", "5.2", text, "untestable",
                       "in no simulated closing is link 1 the first link touched"))
    else:
        ratios = []
        for run in link1_first:
            forces = history(run, "quasistatic-tension")
            final = float(forces[-1, 0]) if forces is not None else 0.0
            ratios.append((run, run["impact_excess_N"], final))
        holds = all(final > 0 and excess > IMPACT_EXCESS_FRACTION * final for _, excess, final in ratios)
        claims.append(("sec52-link1-impact", "5.2", text, _verdict(holds),
                       ", ".join(f"{1e3 * run['planned']['diameter_m']:.0f} mm "
                                 f"{contact_label(run['planned']['target'])}: excess {excess:.3f} N of {final:.3f} N"
                                 for run, excess, final in ratios)))
    return claims


def _sec53_claims(fig8: list[dict]) -> list[tuple[str, str, str, str, str]]:
    claims = []
    rows = []
    for entry in fig8:
        random_counts = [len(o["contacts"]) for o in entry["random"] if not o["error"]]
        planned = entry["planned_outcome"]
        if planned is None or planned["error"] or not random_counts:
            continue
        rows.append((entry["diameter_m"], len(planned["contacts"]), float(np.mean(random_counts)),
                     entry["planned"]["achievable"]))
    text = "planned placements make more contacts than random ones (for every diameter, more than the random mean)"
    if not rows:
        claims.append(("sec53-planned-more-contacts", "5.3", text, "untestable",
                       "no planned placement, or no random closing finished"))
    else:
        claims.append(("sec53-planned-more-contacts", "5.3", text,
                       _verdict(all(planned > mean for _, planned, mean, _ in rows)),
                       ", ".join(f"{1e3 * d:.0f} mm: planned {p} vs random mean {m:.2f}"
                                 + ("" if ok else " (plan not achievable: best found)") for d, p, m, ok in rows)))
    counts = [len(o["contacts"]) for entry in fig8 for o in entry["random"] if not o["error"]]
    text = "random placements give a single contact (the median number of contacts is 1)"
    if not counts:
        claims.append(("sec53-random-one-contact", "5.3", text, "untestable", "no random closing finished"))
    else:
        median = float(np.median(counts))
        claims.append(("sec53-random-one-contact", "5.3", text, _verdict(median == 1.0),
                       f"median {median:g} of {len(counts)} random closings; "
                       + ", ".join(f"{k} contacts: {counts.count(k)}" for k in sorted(set(counts)))))
    return claims


def evaluate_claims(data: dict, model: str) -> list[Claim]:
    """The claims table from the experiments' data (the JSON of each part, as written).

    ``data`` may hold ``fig5`` (`SensorPinResult.as_dict`), ``regions`` (a list of
    `Region.as_dict`), ``fig7`` (`GraspHistories.as_dict`) and ``fig8`` (a list of
    `RandomVsPlanned.as_dict`); a part that is missing makes its claims ``untestable``.
    """
    rows: list[tuple[str, str, str, str, str]] = []
    parts = (("fig5", _sec41_claims, ("sec41-force-values", "4.1")), ("regions", _sec42_claims, ("sec42", "4.2")),
             ("fig7", _sec52_claims, ("sec52", "5.2")), ("fig8", _sec53_claims, ("sec53", "5.3")))
    for key, evaluate, (stem, section) in parts:
        if data.get(key):
            rows += evaluate(data[key])
        else:
            rows.append((f"{stem}-missing", section, f"the claims of Sec. {section}", "untestable",
                         f"the {key} data was not computed"))
    return [Claim(id=i, section=s, claim=c, model=model, verdict=v, evidence=e) for i, s, c, v, e in rows]
