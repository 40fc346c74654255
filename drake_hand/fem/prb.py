"""The pseudo-rigid-body (PRB) model of a cantilever and its fit to a tip path.

Howell's PRB model (L. L. Howell, "Compliant Mechanisms", Wiley 2001, ch. 5) replaces a
cantilever of length L, clamped at x = 0, by a rigid link of length gamma L pinned at
x = (1 - gamma) L with a torsion spring K. With the PRB angle Theta the tip sits at

    a = L (1 - gamma (1 - cos Theta)),   b = gamma L sin Theta,                                  (1)

and for a tip force F of fixed direction perpendicular to the undeformed beam (Howell's
n = 0) the spring balances F's moment about the pin, F gamma L cos Theta = K Theta, with

    K = gamma K_Theta E I / L    <=>    alpha^2 = F L^2 / (E I) = K_Theta Theta / cos Theta.      (2)

Howell's values for n = 0: gamma = 0.8517 (rounded 0.85), K_Theta = 2.65 (2.61-2.68 over the
range), good to 0.5 % in tip position up to Theta ~ 64 deg. For a pure tip moment M the
spring balances M = K Theta directly:

    beta = M L / (E I) = gamma K_Theta Theta.                                                   (3)

Fits (`fit_prb`): gamma minimises the squared distance of the tip points from the PRB
circle of radius gamma L about the pin, Eq. (1),

    gamma* = argmin sum_i (|p_i - ((1 - gamma) L, 0)| - gamma L)^2,                             (4)

then Theta_i = atan2(b_i, a_i - (1 - gamma) L) and K_Theta is the least-squares slope of
Eq. (2) (force) or Eq. (3) (moment) through the origin.

Reference solutions the fit is checked on (`elastica_tip_force`, `arc_tip_moment`): the
inextensible Euler elastica. Under a tip force F along +y, theta(s) the slope at arc length s,

    E I theta'' = -F cos theta,   theta(0) = 0,   theta'(L) = 0,                                (5)
    x' = cos theta,   y' = sin theta,                                                            (6)

solved by shooting on theta'(0); under a tip moment the beam is a circular arc of curvature
kappa = M / (E I):  a = sin(kappa L) / kappa,  b = (1 - cos(kappa L)) / kappa,  theta_0 = kappa L. (7)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from drake_hand.errors import InputError

HOWELL_GAMMA = 0.85
HOWELL_K_THETA = 2.65
LOADS = ("force", "moment")


@dataclasses.dataclass(frozen=True)
class PrbFit:
    """The fitted PRB parameters of one tip path.

    Args:
        gamma: characteristic radius factor, Eq. (4).
        K_theta: stiffness coefficient, Eq. (2) or (3).
        prb_angles_rad: Theta of each tip point under the fitted gamma.
        max_position_error: the largest distance of a tip point from the fitted PRB circle, over L.
        stiffness_Nm_per_rad: K = gamma K_Theta E I / L.
    """

    gamma: float
    K_theta: float
    prb_angles_rad: np.ndarray
    max_position_error: float
    stiffness_Nm_per_rad: float

    def as_dict(self) -> dict:
        return {"gamma": self.gamma, "K_theta": self.K_theta, "stiffness_Nm_per_rad": self.stiffness_Nm_per_rad,
                "max_position_error_over_length": self.max_position_error,
                "prb_angles_rad": [float(v) for v in self.prb_angles_rad]}


def fit_prb(tip_m: np.ndarray, loads: np.ndarray, load: str, *, length_m: float, bending_stiffness_Nm2: float
            ) -> PrbFit:
    """Eq. (4) then Eq. (2)/(3) for tip points ``tip_m`` (k x 2: a, b in the clamp frame) under
    tip ``loads`` (N for a force, N m for a moment)."""
    if load not in LOADS:
        raise InputError(f"load must be one of {', '.join(LOADS)}, got {load!r}")
    tip_m, loads = np.asarray(tip_m, float), np.asarray(loads, float)
    if len(tip_m) < 2:
        raise InputError("a PRB fit needs two or more tip points")
    L = float(length_m)

    def residual(gamma: float) -> np.ndarray:  # Eq. (4)
        return np.hypot(tip_m[:, 0] - (1 - gamma) * L, tip_m[:, 1]) - gamma * L

    gamma = float(minimize_scalar(lambda g: float(np.sum(residual(g) ** 2)), bounds=(0.3, 1.0),
                                  method="bounded", options={"xatol": 1e-7}).x)
    theta = np.arctan2(tip_m[:, 1], tip_m[:, 0] - (1 - gamma) * L)
    normalized = loads * (L**2 if load == "force" else L) / bending_stiffness_Nm2
    regressor = theta / np.cos(theta) if load == "force" else gamma * theta  # Eq. (2), (3)
    K_theta = float(regressor @ normalized / (regressor @ regressor))
    return PrbFit(gamma, K_theta, theta, float(np.max(np.abs(residual(gamma)))) / L,
                  gamma * K_theta * bending_stiffness_Nm2 / L)


def elastica_tip_force(force_N: float, *, length_m: float, bending_stiffness_Nm2: float) -> tuple[float, float, float]:
    """Eq. (5)-(6): tip (a, b, theta_0) of the cantilever under a tip force along +y."""
    if force_N == 0.0:
        return length_m, 0.0, 0.0
    c = force_N / bending_stiffness_Nm2

    def shoot(curvature0: float):
        return solve_ivp(lambda s, u: [u[1], -c * math.cos(u[0]), math.cos(u[0]), math.sin(u[0])],
                         (0.0, length_m), [0.0, curvature0, 0.0, 0.0], rtol=1e-11, atol=1e-13)

    # theta'(0) = F x_tip / EI lies in (0, c L]: the tip's x is at most L.
    curvature0 = brentq(lambda k0: shoot(k0).y[1, -1], 1e-12 * c * length_m, c * length_m, xtol=1e-14)
    end = shoot(curvature0).y[:, -1]
    return float(end[2]), float(end[3]), float(end[0])


def arc_tip_moment(moment_Nm: float, *, length_m: float, bending_stiffness_Nm2: float) -> tuple[float, float, float]:
    """Eq. (7): tip (a, b, theta_0) of the cantilever under a tip moment about +z."""
    kappa = moment_Nm / bending_stiffness_Nm2
    if abs(kappa * length_m) < 1e-9:
        return length_m, 0.5 * kappa * length_m**2, kappa * length_m
    return (math.sin(kappa * length_m) / kappa, (1 - math.cos(kappa * length_m)) / kappa, kappa * length_m)
