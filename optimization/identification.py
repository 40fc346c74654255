"""Parameter identification: which finger parameters explain measured contact forces?

Data: rows of (link, tendon force T, measured normal force f), each a single
contact that began at the onset tension T_onset (a column, or one value for
all rows), the finger then held at its onset configuration, as in the
article's Sec. 4.1 experiment. The model is the closed form at the locked
onset configuration q_on = q0 + T_onset r / k under a chosen reduction:

* ``contact`` (the article's literal reading): f_j = tau_j / l_j^x with
  tau_j = (T - T_onset) r_j, so only r_j / l_j^x is seen by the data;
* ``elastic``: the elastic joint of the link's phalanx is kept, and the
  onset geometry (hence the stiffnesses) enters through J[j, a].

Parameters that can be fitted: the pulley radii r_1..r_n (``radii``; the
output also gives the ratios r_i / r_1 the article's Eq. (11) uses), the
stiffnesses of the elastic joints (``stiffness``, as factors on the model's),
and the contact positions l_j^x / l_j of the links in the data (``positions``).
The fit is `scipy.optimize.least_squares` — a small bounded
nonlinear least-squares problem whose Jacobian at the solution gives the
covariance s^2 (J^T J)^-1 of the identifiable parameters, s^2 = RSS / (m - rank);
a MathematicalProgram would solve the same problem but offers no covariance.
Parameters in a direction the data cannot see (the null space of the Jacobian)
are reported as not identifiable and keep the model's value; an exact fit (as
many identifiable directions as data) reports no uncertainty, not a made-up one.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from drake_hand.article import sec41_model_outputs
from drake_hand.errors import InputError
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.statics.closed_form import contact_forces

FIT_GROUPS = ("radii", "stiffness", "positions")
# Pulley radii the fit may choose (m): from a thin cable guide to a moment arm wider than any finger.
RADIUS_BOUNDS_m = (0.0005, 0.03)
# The article's Sec. 4.1 data: contact at T = 3.5 N, forces at T = 5 N.
ARTICLE_DATA = sec41_model_outputs()


@dataclasses.dataclass(frozen=True)
class Measurement:
    link: int
    tendon_N: float
    force_N: float
    tendon_onset_N: float


def read_measurements(path: str | Path, tendon_onset_N: float | None = None) -> list[Measurement]:
    """Rows of a CSV with columns link, tendon_N, force_N (and tendon_onset_N, or the argument)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"data file not found: {path}")
    try:
        with path.open(newline="", encoding="utf-8") as stream:
            reader = csv.DictReader(stream)
            missing = {"link", "tendon_N", "force_N"} - set(reader.fieldnames or [])
            if missing:
                raise InputError(f"{path}: needs columns link, tendon_N, force_N (missing {sorted(missing)})")
            rows = []
            for number, row in enumerate(reader, start=2):
                onset = row.get("tendon_onset_N") or tendon_onset_N
                if onset is None:
                    raise InputError(f"{path}:{number}: no tendon_onset_N column and no --onset given")
                try:
                    rows.append(Measurement(int(row["link"]), float(row["tendon_N"]), float(row["force_N"]),
                                            float(onset)))
                except (TypeError, ValueError):
                    raise InputError(f"{path}:{number}: link, tendon_N and force_N must be numbers, "
                                     f"got {dict(row)}") from None
    except (UnicodeDecodeError, csv.Error) as error:
        raise InputError(f"{path} is not a readable UTF-8 CSV file: {error}") from None
    return rows


@dataclasses.dataclass(frozen=True)
class Fit:
    """The fitted parameters.

    Args:
        names: parameter names.
        values: fitted values; initial: the model's values they started from.
        standard_errors: one sigma each; None where not identifiable, or for an exact fit.
        identifiable: False for parameters in a direction the data cannot see (they keep the
            model's value).
        residuals_N: measured minus modelled force per row; rms_N their RMS.
        finger: the finger with the fitted parameters.
        exact: as many identifiable directions as data: the fit is exact and leaves nothing to
            estimate an uncertainty from.
    """

    names: list[str]
    values: np.ndarray
    initial: np.ndarray
    standard_errors: list[float | None]
    identifiable: list[bool]
    residuals_N: np.ndarray
    rms_N: float
    reduction: str
    finger: Finger
    exact: bool = False

    def as_dict(self) -> dict:
        return {
            "reduction": self.reduction,
            "parameters": [
                {"name": name, "value": float(value), "initial": float(start), "standard_error": error,
                 "identifiable": ok}
                for name, value, start, error, ok in zip(self.names, self.values, self.initial,
                                                         self.standard_errors, self.identifiable)
            ],
            "residuals_N": [float(r) for r in self.residuals_N],
            "rms_N": self.rms_N,
            "exact_fit": self.exact,
            "pulley_radii_m": [float(v) for v in self.finger.pulley_radii_m],
            "pulley_radius_ratios": [float(v / self.finger.pulley_radii_m[0]) for v in self.finger.pulley_radii_m],
        }


class _Model:
    """Maps a parameter vector to a finger and the measured rows to predicted forces."""

    def __init__(self, finger: Finger, data: list[Measurement], groups: tuple[str, ...], reduction: str):
        self.finger, self.data, self.reduction = finger, data, reduction
        self.links = sorted({m.link for m in data})
        self.elastic = [int(i) for i in np.flatnonzero(finger.elastic)]
        self.names, initial, lower, upper = [], [], [], []
        if "radii" in groups:
            for i in range(finger.num_links):
                self.names.append(f"r{i + 1} [m]")
                initial.append(finger.pulley_radii_m[i])
                lower.append(RADIUS_BOUNDS_m[0])
                upper.append(RADIUS_BOUNDS_m[1])
        if "stiffness" in groups:
            for i in self.elastic:
                self.names.append(f"k{i + 1} factor")
                initial.append(1.0)
                lower.append(0.1)
                upper.append(10.0)
        if "positions" in groups:
            for link in self.links:
                self.names.append(f"contact on {link} / l{link}")
                initial.append(0.5)
                lower.append(0.05)
                upper.append(0.95 if link < finger.num_links else 1.0)
        self.groups = groups
        self.initial, self.lower, self.upper = map(np.array, (initial, lower, upper))

    def finger_of(self, theta: np.ndarray) -> tuple[Finger, dict[int, float]]:
        finger, k = self.finger, 0
        radii, stiffness = finger.pulley_radii_m.copy(), finger.stiffness_Nm_per_rad.copy()
        positions = {link: 0.5 for link in self.links}
        if "radii" in self.groups:
            radii = np.asarray(theta[k:k + finger.num_links], float)
            k += finger.num_links
        if "stiffness" in self.groups:
            stiffness[self.elastic] *= theta[k:k + len(self.elastic)]
            k += len(self.elastic)
        if "positions" in self.groups:
            positions = {link: float(theta[k + i]) for i, link in enumerate(self.links)}
        return dataclasses.replace(finger, pulley_radii_m=radii, stiffness_Nm_per_rad=stiffness), positions

    def predict(self, theta: np.ndarray) -> np.ndarray:
        finger, positions = self.finger_of(theta)
        predicted = []
        for m in self.data:
            q_onset = finger.free_closing_angles(m.tendon_onset_N)
            result = contact_forces(finger, q_onset, (m.link,), m.tendon_N, contact_at=positions[m.link],
                                    reduction=self.reduction, singular="nan")
            predicted.append(float(result.normal_N[0]))
        return np.array(predicted)


def identify(finger: Finger, data: list[Measurement], *, fit: tuple[str, ...] = ("radii",),
             reduction: str = "contact") -> Fit:
    """Least-squares fit of the chosen parameter groups to the measurements."""
    if not data:
        raise InputError("no measurements: give at least one row of link, tendon_N, force_N")
    unknown = [group for group in fit if group not in FIT_GROUPS]
    if unknown or not fit:
        raise InputError(f"fit takes some of {FIT_GROUPS}, got {list(fit)}")
    for m in data:
        if not 1 <= m.link <= finger.num_links:
            raise InputError(f"measurement on unknown link {m.link}: this finger has links 1..{finger.num_links}")
        if not all(math.isfinite(v) for v in (m.tendon_N, m.force_N, m.tendon_onset_N)):
            raise InputError(f"measurement {m} holds NaN or infinity")
        if not 0 <= m.tendon_onset_N <= m.tendon_N:
            raise InputError(f"measurement {m}: need 0 <= tendon_onset_N <= tendon_N")
    model = _Model(finger, data, tuple(fit), reduction)
    measured = np.array([m.force_N for m in data])

    def residual(theta):
        predicted = model.predict(theta)
        return np.where(np.isfinite(predicted), predicted - measured, 1e3)

    solution = least_squares(residual, model.initial, bounds=(model.lower, model.upper), x_scale="jac",
                             xtol=1e-12, ftol=1e-12, gtol=1e-12)
    J = solution.jac
    m_rows, p = J.shape
    singular_values = np.linalg.svd(J, compute_uv=False)
    # A finite-difference Jacobian: directions below 1e-6 of the strongest are not seen by the data.
    rank = int(np.sum(singular_values > 1e-6 * singular_values[0])) if singular_values.size else 0
    _, _, Vt = np.linalg.svd(J)
    null = Vt[rank:]
    identifiable = [bool(np.all(np.abs(null[:, i]) < 1e-3)) for i in range(p)]
    # What the data cannot see keeps the model's value, rather than wherever the solver left it.
    values = np.where(identifiable, solution.x, model.initial)
    residuals = measured - model.predict(values)
    errors: list[float | None] = [None] * p
    seen = np.flatnonzero(identifiable)
    exact = m_rows <= rank
    if seen.size and not exact:
        J_seen = J[:, seen]
        sigma2 = float(np.sum(residuals**2)) / (m_rows - rank)
        covariance = sigma2 * np.linalg.pinv(J_seen.T @ J_seen)
        for k, i in enumerate(seen):
            errors[i] = float(np.sqrt(max(covariance[k, k], 0.0)))
    fitted_finger, _ = model.finger_of(values)
    return Fit(model.names, values, model.initial, errors, identifiable, residuals,
               float(np.sqrt(np.mean(residuals**2))), reduction, fitted_finger, exact)


def synthetic_data(finger: Finger, links, tensions, tendon_onset_N: float, *, noise_N: float, seed: int = 0,
                   reduction: str = "contact", contact_at: float = 0.5) -> list[Measurement]:
    """Forces the closed form predicts for ``finger``, plus Gaussian noise: for testing the fit."""
    rng = np.random.default_rng(seed)
    rows = []
    for link in links:
        for tension in tensions:
            force = contact_forces(finger, finger.free_closing_angles(tendon_onset_N), (link,), tension,
                                   contact_at=contact_at, reduction=reduction).normal_N[0]
            rows.append(Measurement(link, float(tension), float(force + rng.normal(0, noise_N)), tendon_onset_N))
    return rows
