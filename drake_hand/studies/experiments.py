r"""The article's experiments (its Sec. 5) in simulation; its claims are in `drake_hand.studies.article_claims`.

One function per figure of the article computes that figure's data on a finger
model and returns a typed result (``as_dict()`` gives the JSON written beside the
figure); `evaluate_claims` turns the written data into one verdict per sentence.

* Fig. 5 (Sec. 5.1), `sensor_pin_curves`: a stiff sensor, a small fixed pin on the
  palmar face at mid-link, under one link at a time (links 1 and 5, 2 and 3, 4
  and 6, the article's pairs, and link 7 for Sec. 4.1's f7), placed where the freely
  closing finger reaches it at T_onset = 3.5 N; the tendon is ramped from 0 to 5 N.
  Two readings: *free*, the frictional quasi-static closing with every joint free
  (`drake_hand.physics.quasistatic.finger`), the probe seated in a notch of the pad so that it
  sticks (`SENSOR_MU`); and *locked*, the article's model, the closed form at the onset
  configuration with the proximal joints locked (``contact`` rule: the contact balanced
  by the joint at the base of its own link; the ``elastic`` rule beside it). With every
  joint free the soft MCP hinge balances the pin as well:

      f_j J1[j, 1] = T r_1 - k_1 (q_1 - q0_1)                                   (1)

  (J1[j, 1] the normal force's lever about the MCP, the article's Eq. (8)); each curve
  records both sides of (1) at the final tension, and whether the pin slid.
* Fig. 7 (Sec. 5.2), `grasp_histories`: the article's set-up. Its sensors sat on links
  {1, 6, 7} or {2, 6, 7} and the cylinder where the finger's contact points fall on
  them; `sensor_setup` places the cylinder where the finger's geometry (proximal
  pseudo-rigid-body joints straight) is tangent to the three sensor links:

      a = (R + d) tan(q_PIP / 2),  b = a,  c = L_mid - b = (R + d) tan(q_DIP / 2)   (2)

  (a the proximal contact's distance before the PIP, b the middle one's after it, c the
  distal one's after the DIP, R the radius, d the palmar offset), with the PIP angle that
  puts the three contacts most centrally on their links. The finger then closes from open
  with rubber-pad friction, force-driven (tension ramp) and motor-driven (excursion
  ramp, stall at the final tension), quasi-statically, and in the SAP simulation
  (`drake_hand.physics.simulation.sap`); the sensors read the forces on their links. Beside
  it, {2, 6, 7} placed by a planner with the same friction (passed in as a function:
  this module sits below the optimization package and never imports it), and the
  closed form's forces at the set-up posture (its prediction).
* Fig. 8 (Sec. 5.3), `random_vs_planned`: for each diameter, N random placements
  (seeded) against the planned one, all closed the same way: the number of
  contacts and the force margin (smallest contact force).
* The Sec. 4.2 regions of the claims, `claim_regions`: every set, tension, reduction and
  plane at two grid resolutions (the fine one and every other node of it), the positions
  plane at one posture for both tensions.

Units are SI; a contact is *pressed* when its normal force exceeds `PRESSED_N`, the
resolution we assume of the article's film sensors.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from drake_hand.article import (
    RECOMMENDED_SET,
    SEC41_FINAL_N,
    SEC41_ONSET_N,
    SEC41_PAIRS,
    SEC42_TENSIONS_N,
    SEC52_SENSOR_SETS,
    SEC52_DIAMETER_m,
)
from drake_hand.errors import DrakeHandError, InputError
from drake_hand.output import contact_label
from drake_hand.physics.geometry.contact import JOINT_ZONE_m, forces_by_link
from drake_hand.physics.geometry.objects import (
    Cylinder,
    MAX_DIAMETER_m,
    cylinder_on_face,
    face_gaps,
    palm_clearance_m,
    validate_cylinders,
)
from drake_hand.physics.model.finger import Finger, check_tendon_N
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver
from drake_hand.physics.simulation.sap import simulate
from drake_hand.physics.statics.closed_form import (
    REDUCTIONS,
    contact_forces,
    one_contact_per_phalanx,
    validate_contacts,
)
from drake_hand.studies.article_claims import (  # noqa: F401  (the claims' names, re-exported)
    SENSOR_RESOLUTION_N,
    VERDICTS,
    Claim,
    evaluate_claims,
    link1_spike,
)
from drake_hand.studies.executor import Executor, LocalPool, run_all, worker_cache
from drake_hand.studies.placement import PLACEMENT_HEIGHT_m, placement_box
from drake_hand.studies.progress import track
from drake_hand.studies.regions import enveloping_posture, pip_dip_plane, positions_plane, region
from drake_hand.studies.sweep import onset_cylinder

# Friction of the article's rubber pads (Sec. 5.2). The article gives no value; dry rubber on
# rigid surfaces (plastics, metals) has a coefficient of about 0.5-1.0 in engineering friction
# tables, and we take 0.8 from that range. An assumption, not a measurement: --mu changes it.
RUBBER_PAD_MU = 0.8
# The Sec. 5.1 six-axis sensor presses the link with a probe seated in a notch of the pad: it does
# not slide along the link (a free probe, dry plastic on metal at ~0.3, slides off a short link to
# its neighbour). Modelled as friction 2: the tangential force may reach twice the normal force,
# the lock a notch of ~60 deg half-angle gives; each curve records whether the pin slid anyway.
SENSOR_MU = 2.0
# Diameter of the stiff sensor pin (m): small against the links (11-20 mm), as the pins of the
# reduction check; reduced by `onset_cylinder` where it would touch another link first.
PIN_DIAMETER_m = 0.006
# The blunter pin a failed closing is retried with (m): still under the shortest links of a phalanx.
PIN_RETRY_DIAMETER_m = 0.01
# A pin "slid" when its contact moved along the link by more than this in total (m): 1 mm moves
# the lever of a 10-20 mm link by 5-10 %.
PIN_SLIP_m = 1e-3
# Fig. 5's links: the article's pairs, and link 7 (Sec. 4.1 gives f7).
PIN_LINKS = tuple(link for pair in SEC41_PAIRS for link in pair) + (7,)
# Diameters of Fig. 7/8 (m): the minimum set, the article's named 84 mm among them.
FIG7_DIAMETERS_m = (0.05, 0.06, 0.07, SEC52_DIAMETER_m)
# The two sensor layouts of Sec. 5.2.
FIG7_SETS = SEC52_SENSOR_SETS
GRASP_TENDON_N = SEC41_FINAL_N
# A contact carries force (is "pressed") above the resolution we assume of the article's film
# sensors (`drake_hand.studies.article_claims.SENSOR_RESOLUTION_N`, 0.05 N: 0.5 % of 0-10 N).
PRESSED_N = SENSOR_RESOLUTION_N
# The set-up posture's MCP angles tried in order (rad): 0.2 first, the Sec. 4.2 planes' MCP angle.
SETUP_MCP_rad = (0.2, 0.3, 0.1, 0.4, 0.0, 0.5, 0.6, 0.8)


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
        force_N: the pin's force on ``link``, every joint free (the frictional closing) (K,).
        other_links_N: the largest force on any other link (K,): zero when only the pin is touched.
        closed_form_contact_N, closed_form_elastic_N: the article's single-contact model at the
            locked onset configuration, ``contact`` rule (proximal joints locked) and ``elastic``
            rule, 0 before the onset (K,).
        sliding: whether the pin has slid, by then, more than `PIN_SLIP_m` along the link in
            total (K,).
        mcp_torque_Nm, mcp_lever_m: the two sides of Eq. (1) at the final tension: the MCP
            hinge's net torque T r_1 - k_1 (q_1 - q0_1) and the normal force's lever about it.
        mcp_onset_torque_Nm, mcp_onset_lever_m: the same at the final tension with the finger
            held at the onset posture and the contact at mid-link (what Eq. (1) allows whatever
            the closing does).
        error: why the closing failed ("" when it did not; the arrays are then empty).
    """

    link: int
    pin: Cylinder
    tendon_N: np.ndarray
    force_N: np.ndarray
    other_links_N: np.ndarray
    closed_form_contact_N: np.ndarray
    closed_form_elastic_N: np.ndarray
    sliding: np.ndarray
    mcp_torque_Nm: float | None
    mcp_lever_m: float | None
    mcp_onset_torque_Nm: float | None = None
    mcp_onset_lever_m: float | None = None
    error: str = ""

    @property
    def mcp_balance_N(self) -> float | None:
        """Eq. (1)'s force: the MCP's net torque over the lever (None when the closing failed)."""
        if self.mcp_torque_Nm is None or not self.mcp_lever_m or self.mcp_lever_m <= 0:
            return None
        return self.mcp_torque_Nm / self.mcp_lever_m

    def for_plot(self) -> PinCurve:
        """A copy a plot can draw: a failed closing's force as NaN on the ramp's tensions (never written)."""
        if not self.error:
            return self
        nan = np.full(len(self.tendon_N), np.nan)
        return dataclasses.replace(self, force_N=nan, other_links_N=nan, sliding=np.zeros(len(self.tendon_N), bool))

    def mean_abs_difference_N(self, rule: str, tendon_onset_N: float) -> float:
        """Mean |closing - closed form| over the steps from the onset on."""
        model = self.closed_form_contact_N if rule == "contact" else self.closed_form_elastic_N
        after = self.tendon_N >= tendon_onset_N - 1e-12
        return float(np.mean(np.abs(self.force_N[after] - model[after])))

    def as_dict(self) -> dict:
        return {"link": self.link, "pin": self.pin.as_dict(), "tendon_N": self.tendon_N.tolist(),
                "force_N": self.force_N.tolist(), "other_links_N": self.other_links_N.tolist(),
                "closed_form_contact_N": self.closed_form_contact_N.tolist(),
                "closed_form_elastic_N": self.closed_form_elastic_N.tolist(),
                "sliding": [bool(v) for v in self.sliding], "mcp_torque_Nm": self.mcp_torque_Nm,
                "mcp_lever_m": self.mcp_lever_m, "mcp_onset_torque_Nm": self.mcp_onset_torque_Nm,
                "mcp_onset_lever_m": self.mcp_onset_lever_m, "error": self.error}


@dataclasses.dataclass(frozen=True)
class SensorPinResult:
    """Fig. 5: one `PinCurve` per pinned link."""

    curves: tuple[PinCurve, ...]
    pairs: tuple[tuple[int, int], ...]
    tendon_onset_N: float
    tendon_final_N: float
    mu: float

    def curve(self, link: int) -> PinCurve:
        return next(curve for curve in self.curves if curve.link == link)

    def as_dict(self) -> dict:
        differences = {str(c.link): {rule: c.mean_abs_difference_N(rule, self.tendon_onset_N)
                                     for rule in ("contact", "elastic")} for c in self.curves if not c.error}
        return {"tendon_onset_N": self.tendon_onset_N, "tendon_final_N": self.tendon_final_N, "mu": self.mu,
                "pairs": [list(pair) for pair in self.pairs], "curves": [c.as_dict() for c in self.curves],
                "closing_minus_closed_form_N": differences}


def mcp_lever_m(finger: Finger, q: np.ndarray, link: int, along_m: float) -> float:
    """J1[link, 1] of Eq. (8): the lever about the MCP of a normal force on ``link`` at ``along_m``."""
    q = np.asarray(q, float)
    lever = float(along_m)
    for m in range(1, link):  # links 1 .. link-1, angles summed from m+1 to link (1-based)
        lever += float(finger.link_lengths_m[m - 1]) * math.cos(float(np.sum(q[m:link])))
    return lever


def _pin_closed_forms(finger: Finger, q_onset: np.ndarray, link: int, tendon: np.ndarray,
                      tendon_onset_N: float) -> dict[str, np.ndarray]:
    """The article's single-contact model on ``link`` at the locked onset posture, per rule, 0 before the onset."""
    model = {}
    for rule in ("contact", "elastic"):
        values = contact_forces(finger, np.broadcast_to(q_onset, (len(tendon), finger.num_links)), (link,),
                                tendon, reduction=rule).normal_N[:, 0]
        model[rule] = np.where(tendon >= tendon_onset_N, np.maximum(values, 0.0), 0.0)
    return model


def sensor_pin_curves(finger: Finger, *, tendon_onset_N: float = SEC41_ONSET_N,
                      tendon_final_N: float = SEC41_FINAL_N, steps: int = 50, mu: float = SENSOR_MU,
                      pin_diameter_m: float = PIN_DIAMETER_m, pairs=SEC41_PAIRS, links=None,
                      progress: bool = True) -> SensorPinResult:
    """Fig. 5: the force on each link of ``links`` (default: the pairs' and link 7) pressed on a pin,
    tendon 0 -> ``tendon_final_N``, in both readings (see the module docstring)."""
    _check_article_links(finger)
    tendon_final_N = check_tendon_N(tendon_final_N)
    if not 0 < tendon_onset_N < tendon_final_N:
        raise InputError(f"need 0 < T_onset < T_final, got {tendon_onset_N} and {tendon_final_N}")
    links = tuple(dict.fromkeys([link for pair in pairs for link in pair] + [finger.num_links])) \
        if links is None else tuple(links)
    parameters = QuasistaticParameters(mu=mu, steps=steps, tolerance=None)
    q_onset = finger.free_closing_angles(tendon_onset_N)
    curves = []
    for link in track(links, total=len(links), description="Fig. 5 sensor pins", unit="link", enabled=progress):
        onset = {"mcp_onset_torque_Nm": float(tendon_final_N * finger.pulley_radii_m[0] - finger.stiffness_Nm_per_rad[0]
                                              * (q_onset[0] - finger.spring_reference_rad[0])),
                 "mcp_onset_lever_m": mcp_lever_m(finger, q_onset, link, 0.5 * float(finger.link_lengths_m[link - 1]))}
        result, error = None, ""
        # A sticking pin is a stiff problem for the closing's programs: a ramp that fails is retried with
        # finer steps, then with a blunter pin (`PIN_RETRY_DIAMETER_m`), before the curve is given up (and
        # its free-reading claims made untestable); the pin used is recorded with the curve.
        # A pin the link leaves before the final tension (it rolled off a short link) is retried blunter too,
        # and the first closing kept if the blunter pin does no better.
        kept = None
        for diameter, attempt in [(d, n) for d in (pin_diameter_m, PIN_RETRY_DIAMETER_m)
                                  for n in (steps, 2 * steps, steps + steps // 2)]:
            if kept is not None and diameter == pin_diameter_m:
                continue
            pin = onset_cylinder(finger, link, tendon_onset_N, diameter)
            try:
                result = QuasistaticSolver([pin], dataclasses.replace(parameters, steps=attempt),
                                           model=finger.model).close(tendon_final_N)
            except DrakeHandError as failure:
                error = str(failure).splitlines()[0]
                continue
            pressed = sum(c.normal_force_N for c in result.contacts if c.link == link) > PRESSED_N
            if pressed or diameter != pin_diameter_m:
                if not pressed and kept is not None:
                    pin, result = kept
                break
            kept, result = (pin, result), None
        if result is None and kept is not None:
            pin, result = kept
        if result is None:
            pin = onset_cylinder(finger, link, tendon_onset_N, pin_diameter_m)
        if result is None:
            # The closing failed; the article's model (closed form) is read on the ramp's tensions all the same.
            tendon = np.linspace(0.0, tendon_final_N, steps + 1)
            model = _pin_closed_forms(finger, q_onset, link, tendon, tendon_onset_N)
            empty = np.zeros(0)
            curves.append(PinCurve(link, pin, tendon, empty, empty, model["contact"], model["elastic"],
                                   np.zeros(0, bool), None, None, error=error, **onset))
            continue
        # The last program of each ramp value is its quasi-static state.
        last = [index + 1 == len(result.history) or result.history[index + 1].tendon_N != step.tendon_N
                for index, step in enumerate(result.history)]
        history = [step for step, keep in zip(result.history, last) if keep]
        tendon = np.array([0.0] + [step.tendon_N for step in history])
        forces = np.vstack([np.zeros(finger.num_links)] + [_force_rows(step.contacts, finger.num_links)
                                                           for step in history])
        slip = np.cumsum([sum(abs(float(v)) for c, v in zip(step.contacts, step.slip_m)
                              if c.link == link and c.normal_force_N > PRESSED_N) for step in result.history])
        sliding = np.array([False] + [bool(total > PIN_SLIP_m) for total, keep in zip(slip, last) if keep])
        others = np.max(np.delete(forces, link - 1, axis=1), axis=1)
        model = _pin_closed_forms(finger, q_onset, link, tendon, tendon_onset_N)
        # Eq. (1) at the final tension: the MCP's net torque and the pin force's lever about it.
        q_final = np.asarray(result.q_rad, float)
        on_link = [c for c in result.contacts if c.link == link and c.along_link_m is not None]
        along = on_link[0].along_link_m if on_link else 0.5 * float(finger.link_lengths_m[link - 1])
        torque = float(tendon_final_N * finger.pulley_radii_m[0]
                       - finger.stiffness_Nm_per_rad[0] * (q_final[0] - finger.spring_reference_rad[0]))
        curves.append(PinCurve(link, pin, tendon, forces[:, link - 1], others, model["contact"], model["elastic"],
                               sliding, torque, mcp_lever_m(finger, q_final, link, along), **onset))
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
class SensorSetup:
    """Where the article's set-up puts the cylinder for one sensor layout (Eq. (2)).

    Args:
        diameter_m, sensors: the question (one sensor link per phalanx).
        found: a placement was found.
        center_m: the cylinder's centre (finger base frame), None when not found.
        posture_rad: the set-up posture (proximal PRB joints straight), None when not found.
        along_m: each sensor contact's distance from its link's joint at that posture.
        message: why no placement was found ("" when found).
    """

    diameter_m: float
    sensors: tuple[int, ...]
    found: bool
    center_m: tuple[float, float] | None = None
    posture_rad: tuple[float, ...] | None = None
    along_m: tuple[float, ...] = ()
    message: str = ""

    def as_dict(self) -> dict:
        return {"diameter_m": self.diameter_m, "sensors": list(self.sensors), "found": self.found,
                "center_m": None if self.center_m is None else list(self.center_m),
                "posture_rad": None if self.posture_rad is None else list(self.posture_rad),
                "along_m": list(self.along_m), "message": self.message}


def _link_at(lengths: Sequence[float], links: Sequence[int], distance_m: float) -> tuple[int, float, float]:
    """(link, distance from its joint, margin to its nearer end) of a point ``distance_m`` along a phalanx
    made of ``links`` (lengths in order); the last link's far end (the fingertip) counts as no end."""
    start = 0.0
    for index, (link, length) in enumerate(zip(links, lengths)):
        if distance_m <= start + length or index == len(links) - 1:
            along = distance_m - start
            far = length - along if index < len(links) - 1 else math.inf
            return link, along, min(along, far)
        start += length
    raise AssertionError("unreachable")


def sensor_setup(finger: Finger, diameter_m: float, sensors: Sequence[int], *, pip_points: int = 400) -> SensorSetup:
    """The cylinder tangent to the palmar faces of the three ``sensors`` links (Eq. (2)), the PIP angle
    putting the three contacts most centrally on their links, the first MCP angle of `SETUP_MCP_rad`
    at which the cylinder clears the palm, the open finger and every other link."""
    sensors = validate_contacts(finger, sensors)
    phalanges = finger.phalanges
    if len(sensors) != 3 or sensors not in one_contact_per_phalanx(finger):
        raise InputError(f"a sensor layout needs one link per phalanx, got {list(sensors)}")
    proximal, middle, distal = (phalanges[name] for name in ("proximal", "middle", "distal"))
    lengths = finger.link_lengths_m
    l_prox = [float(lengths[k - 1]) for k in proximal]
    l_mid = [float(lengths[k - 1]) for k in middle]
    l_dist = [float(lengths[k - 1]) for k in distal]
    radius = 0.5 * float(diameter_m)
    rho = radius + float(np.max(finger.contact_surface_offset_m[[k - 1 for k in sensors]]))
    pip, dip = middle[0], distal[0]
    lo5, hi5 = max(0.0, finger.lower_limits_rad[pip - 1]), min(math.pi - 1e-3, finger.upper_limits_rad[pip - 1])
    best = None
    for q5 in np.linspace(lo5, hi5, pip_points)[1:]:
        a = rho * math.tan(0.5 * q5)                     # Eq. (2)
        c = sum(l_mid) - a
        if a >= sum(l_prox) or c <= 0:
            continue
        q7 = 2.0 * math.atan(c / rho)
        if not finger.lower_limits_rad[dip - 1] <= q7 <= finger.upper_limits_rad[dip - 1]:
            continue
        hits = [_link_at(l_prox, proximal, sum(l_prox) - a), _link_at(l_mid, middle, a), _link_at(l_dist, distal, c)]
        if tuple(hit[0] for hit in hits) != sensors:
            continue
        margin = min(hit[2] for hit in hits)
        if margin > JOINT_ZONE_m and (best is None or margin > best[0]):
            best = (margin, q5, q7, tuple(hit[1] for hit in hits))
    if best is None:
        return SensorSetup(float(diameter_m), sensors, False, message=(
            f"no PIP angle makes a {1e3 * diameter_m:.0f} mm cylinder tangent to links {contact_label(sensors)} "
            "with the proximal joints straight"))
    _, q5, q7, along = best
    for q1 in SETUP_MCP_rad:
        q = np.zeros(finger.num_links)
        q[0], q[pip - 1], q[dip - 1] = q1, q5, q7
        if not (finger.lower_limits_rad[0] <= q1 <= finger.upper_limits_rad[0]):
            continue
        cylinder = cylinder_on_face(finger, q, sensors[0], along[0], diameter_m)
        try:
            validate_cylinders(finger, [cylinder])
        except InputError:
            continue
        gaps = face_gaps(finger, q, [cylinder]).gap_m
        touching = [k for k in sensors if abs(gaps[k - 1]) < 1e-4]
        clear = all(gaps[k - 1] > -1e-6 for k in range(1, finger.num_links + 1) if k not in sensors)
        if touching == list(sensors) and clear:
            return SensorSetup(float(diameter_m), sensors, True, tuple(float(v) for v in cylinder.center_m),
                               tuple(float(v) for v in q), tuple(float(v) for v in along))
    return SensorSetup(float(diameter_m), sensors, False, message=(
        f"the {1e3 * diameter_m:.0f} mm cylinder tangent to links {contact_label(sensors)} overlaps the palm, the open "
        "finger or another link at every MCP angle tried"))


def setup_prediction(finger: Finger, setup: SensorSetup, tendon_N: float) -> dict[str, list[float | None]]:
    """The closed form's forces on the sensor links at the set-up posture, per reduction (the article's
    model: contacts on the link axes, no friction); None at a singular configuration."""
    if not setup.found:
        return {}
    fractions = [along / float(finger.link_lengths_m[k - 1]) for k, along in zip(setup.sensors, setup.along_m)]
    out = {}
    for reduction in REDUCTIONS:
        result = contact_forces(finger, np.asarray(setup.posture_rad), setup.sensors, tendon_N,
                                contact_at=np.asarray(fractions), reduction=reduction, singular="nan")
        out[reduction] = [None if not math.isfinite(f) else float(f) for f in np.asarray(result.normal_N).ravel()]
    return out


@dataclasses.dataclass(frozen=True)
class GraspRun:
    """One cylinder and sensor layout of Fig. 7: where it was placed and the three closings there.

    Args:
        diameter_m, sensors: the cylinder and the links carrying a sensor.
        placement: ``geometric`` (`sensor_setup`, the article's set-up) or ``planned`` (the planner).
        center_m: the placement (None: none found).
        setup: the geometric set-up (None for a planned run).
        plan: the planner's answer (None for a geometric run).
        model_prediction: `setup_prediction` (empty for a planned run).
        histories: the closings.
    """

    diameter_m: float
    sensors: tuple[int, ...]
    placement: str
    center_m: tuple[float, float] | None
    setup: SensorSetup | None
    plan: PlannedPlacement | None
    model_prediction: dict
    histories: tuple[ContactHistory, ...]

    def history(self, source: str) -> ContactHistory | None:
        return next((h for h in self.histories if h.source == source), None)

    @property
    def planned(self) -> PlannedPlacement:
        """The placement as a planner's answer: the plan, or the set-up (achievable when found)."""
        if self.plan is not None:
            return self.plan
        return PlannedPlacement(self.diameter_m, self.sensors, bool(self.setup and self.setup.found), self.center_m,
                                message=self.setup_message)

    @property
    def setup_message(self) -> str:
        if self.setup is not None:
            return self.setup.message
        if self.plan is not None and not self.plan.achievable:
            return self.plan.message or "the plan is not achievable"
        return ""

    def as_dict(self) -> dict:
        return {"diameter_m": self.diameter_m, "sensors": list(self.sensors), "placement": self.placement,
                "center_m": None if self.center_m is None else list(self.center_m),
                "setup": None if self.setup is None else self.setup.as_dict(),
                "planned": None if self.plan is None else self.plan.as_dict(),
                "setup_message": self.setup_message, "model_prediction": self.model_prediction,
                "histories": [h.as_dict() for h in self.histories]}


@dataclasses.dataclass(frozen=True)
class GraspHistories:
    """Fig. 7: one `GraspRun` per (diameter, layout, placement)."""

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


def _closings(finger: Finger, cylinder: Cylinder, tension: QuasistaticParameters, motor: QuasistaticParameters,
              mu: float, tendon_N: float, simulation: dict) -> tuple[ContactHistory, ...]:
    force_driven, excursion_m = _quasistatic_history(finger, cylinder, tension, tendon_N, "quasistatic-tension")
    histories = [force_driven]
    if not force_driven.error:
        # The motor reels the tendon in 5 % beyond the force-driven closing's excursion and stalls
        # at the same final tension: the rest state of a tension ramp, reached excursion-controlled.
        histories.append(_quasistatic_history(finger, cylinder, motor, 1.05 * excursion_m, "quasistatic-motor")[0])
    histories.append(_simulated_history(finger, cylinder, mu, tendon_N, **simulation))
    return tuple(histories)


def grasp_histories(finger: Finger, planner: Planner | None, *, diameters_m: Sequence[float] = FIG7_DIAMETERS_m,
                    sets=FIG7_SETS, planned_sets=(RECOMMENDED_SET,), mu: float = RUBBER_PAD_MU,
                    tendon_N: float = GRASP_TENDON_N, steps: int = 40, ramp_time_s: float = 0.5, hold_s: float = 1.0,
                    time_step_s: float | None = None, sample_period_s: float = 0.001,
                    progress: bool = True) -> GraspHistories:
    """Fig. 7: for each diameter and sensor layout, the article's set-up (`sensor_setup`) and, for the
    layouts of ``planned_sets``, the ``planner``'s placement (None: no planned runs); the finger closing
    on each.

    The simulation ramps the tendon over ``ramp_time_s`` and holds it ``hold_s`` (with friction it
    creeps and never settles exactly: see `drake_hand.physics.simulation.sap`), at ``time_step_s``
    (None: the simulation's default, 0.1 ms with friction), sampled every ``sample_period_s`` (1 ms: a
    sensor of 1 kHz, which resolves the 2-3 ms impact of a first touch).
    """
    _check_article_links(finger)
    diameters = check_diameters(finger, diameters_m, tendon_N)
    layouts = [validate_contacts(finger, target) for target in sets]
    tension = QuasistaticParameters(mu=mu, steps=steps, tolerance=None)
    motor = QuasistaticParameters(mu=mu, steps=steps, tolerance=None, drive="excursion", stall_N=tendon_N)
    simulation = {"ramp_time_s": ramp_time_s, "hold_s": hold_s, "time_step_s": time_step_s,
                  "sample_period_s": sample_period_s}
    tasks = [(diameter, layout, "geometric") for diameter in diameters for layout in layouts]
    if planner is not None:
        tasks += [(diameter, layout, "planned") for diameter in diameters for layout in layouts
                  if tuple(layout) in {tuple(s) for s in planned_sets}]
    runs = []
    for diameter, layout, placement in track(tasks, total=len(tasks), description="Fig. 7 grasps", unit="grasp",
                                             enabled=progress):
        setup, plan, prediction = None, None, {}
        if placement == "geometric":
            setup = sensor_setup(finger, diameter, layout)
            center = setup.center_m
            prediction = setup_prediction(finger, setup, tendon_N)
        else:
            plan = planner(finger, diameter, tuple(layout), tendon_N)
            center = plan.center_m if plan.achievable else None
        histories = () if center is None else _closings(finger, Cylinder(diameter, center), tension, motor, mu,
                                                        tendon_N, simulation)
        runs.append(GraspRun(float(diameter), tuple(layout), placement, center, setup, plan, prediction, histories))
    return GraspHistories(tuple(runs), float(mu), float(tendon_N))


# -- Sec. 4.2: the regions of the claims ---------------------------------------------------------------


def claim_regions(finger: Finger, resolution: int = 201, *, tensions=SEC42_TENSIONS_N) -> list[dict]:
    """Every (plane, tension, reduction, set) region at ``resolution`` and at ``(resolution + 1) // 2``
    (every other node: the grid-convergence check of the claims), as `Region.as_dict` rows with their
    ``resolution`` and ``cell_area``. The positions plane sits at one posture for both tensions, the
    `enveloping_posture` of the largest tension (where the ranking is read)."""
    if isinstance(resolution, bool) or not isinstance(resolution, int) or resolution < 5:
        raise InputError(f"the claims' region grid needs at least 5 points per axis, got {resolution!r}")
    posture = enveloping_posture(finger, max(tensions))
    rows = []
    for points in (resolution, (resolution + 1) // 2):
        for plane in (pip_dip_plane(finger, points), positions_plane(finger, posture, points)):
            for tendon in tensions:
                for reduction in REDUCTIONS:
                    for contacts in one_contact_per_phalanx(finger):
                        row = region(finger, contacts, tendon, reduction, plane).as_dict()
                        rows.append({**row, "resolution": points, "cell_area": plane.cell_area})
    return rows


def finger_facts(finger: Finger) -> dict:
    """The finger's parameters the claims read (JSON)."""
    return {"link_lengths_m": finger.link_lengths_m.tolist(), "pulley_radii_m": finger.pulley_radii_m.tolist(),
            "stiffness_Nm_per_rad": finger.stiffness_Nm_per_rad.tolist(),
            "spring_reference_rad": finger.spring_reference_rad.tolist(), "elastic": [bool(e) for e in finger.elastic],
            "contact_surface_offset_m": finger.contact_surface_offset_m.tolist(),
            "phalanges": {name: list(links) for name, links in finger.phalanges.items()}}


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
    """Per diameter, the plan Fig. 8 compares with: the planned run of the recommended set, else the first
    planned run (achievable or not: its best placement found)."""
    by_diameter: dict[float, list[PlannedPlacement]] = {}
    for run in runs:
        if run.plan is not None:
            by_diameter.setdefault(run.diameter_m, []).append(run.plan)
    chosen = []
    for plans in by_diameter.values():
        recommended = [p for p in plans if p.target == RECOMMENDED_SET]
        chosen.append((recommended or plans)[0])
    return chosen
