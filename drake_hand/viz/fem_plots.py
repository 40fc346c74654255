"""Figures of the FEM study (`drake_hand.fem`), in the style of `drake_hand.viz.plots`.

* `plot_segment_study`: the clamped segment's tip paths (FEM at each mesh resolution, the exact
  elastica, the fitted PRB circle) and the mesh convergence (small-load deflection against the
  linear beam; fitted K_Theta against the elastica's and Howell's);
* `plot_closing`: the FEM finger's contact force per phalanx against the PRB finger's.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from drake_hand.output import save_figure_atomic
from drake_hand.viz.plots import _styled


@_styled
def plot_segment_study(study: dict, path: Path) -> Path:
    """Tip paths (left) and mesh convergence (right) of `drake_hand.fem.study.segment_study`."""
    L = study["segment"]["length_m"]
    figure, (paths, convergence) = plt.subplots(1, 2, figsize=(9.5, 4.0))
    exact = study["elastica"]["path"]
    paths.plot([1e3 * L] + [1e3 * p["tip_x_m"] for p in exact], [0] + [1e3 * p["tip_y_m"] for p in exact], "kx-",
               lw=1.2, label="exact elastica")
    gamma = study["resolutions"][-1]["fit"]["gamma"]
    theta = np.linspace(0, max(study["resolutions"][-1]["fit"]["prb_angles_rad"]), 60)
    paths.plot(1e3 * (L * (1 - gamma) + gamma * L * np.cos(theta)), 1e3 * gamma * L * np.sin(theta), "k--", lw=0.8,
               label=f"PRB circle, gamma {gamma:.3f} (finest mesh)")
    for run in study["resolutions"]:
        paths.plot([1e3 * L] + [1e3 * p["tip_x_m"] for p in run["path"]],
                   [0] + [1e3 * p["tip_y_m"] for p in run["path"]], "o-",
                   ms=3.5, lw=0.8, label=f"FEM, {run['resolution']} el. thick ({run['nodes']} nodes)")
    paths.set_xlabel("tip x [mm]")
    paths.set_ylabel("tip y (deflection) [mm]")
    paths.set_aspect("equal", adjustable="datalim")
    paths.grid(True)
    paths.legend(loc="lower left")
    paths.set_title(f"tip path under a tip {study['load']} up to {study['max_load']:.3g} "
                    f"{'N' if study['load'] == 'force' else 'N m'}")
    resolutions = [run["resolution"] for run in study["resolutions"]]
    convergence.plot(resolutions, [run["deflection_ratio"] for run in study["resolutions"]], "o-",
                     label="small-load deflection / linear beam")
    convergence.plot(resolutions, [run["fit"]["K_theta"] / study["elastica"]["fit"]["K_theta"]
                                   for run in study["resolutions"]], "s-", label="K_Theta fitted / elastica's")
    convergence.plot(resolutions, [run["K_theta_locking_corrected"] / study["elastica"]["fit"]["K_theta"]
                                   for run in study["resolutions"]], "^-", label="K_Theta corrected / elastica's")
    convergence.plot(resolutions, [run["fit"]["gamma"] / study["elastica"]["fit"]["gamma"]
                                   for run in study["resolutions"]], "d-", label="gamma fitted / elastica's")
    convergence.axhline(1.0, color="k", lw=0.8)
    convergence.set_xlabel("elements through the thickness")
    convergence.set_ylabel("FEM / continuum")
    convergence.set_xticks(resolutions)
    convergence.grid(True)
    convergence.legend()
    convergence.set_title("mesh convergence (linear tetrahedra lock in bending)")
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=100)


@_styled
def plot_closing(closings: list[dict], path: Path) -> Path:
    """Per cylinder (one panel each): the contact force per phalanx against the tendon, FEM (solid) and PRB
    (dashed)."""
    figure, axes = plt.subplots(1, len(closings), figsize=(3.6 * len(closings) + 0.6, 3.4), squeeze=False)
    colours = {"proximal": "tab:blue", "middle": "tab:orange", "distal": "tab:green"}
    for axis, closing in zip(axes[0], closings):
        tensions = [s["tendon_N"] for s in closing["states"]]
        for name, colour in colours.items():
            fem = [next(p["normal_force_N"] for p in s["phalanges"] if p["phalanx"] == name) for s in closing["states"]]
            prb = [s["prb"]["phalanx_forces_N"][name] for s in closing["states"]]
            axis.plot(tensions, fem, "o-", color=colour, label=f"{name}, FEM")
            axis.plot(tensions, prb, "s--", color=colour, mfc="none", label=f"{name}, PRB")
        cylinder = closing["cylinder"]
        axis.set_title(f"D {1e3 * cylinder['diameter_m']:g} mm at ({1e3 * cylinder['center_m'][0]:g}, "
                       f"{1e3 * cylinder['center_m'][1]:g}) mm; {closing['nodes']} FEM nodes")
        axis.set_xlabel("tendon tension [N]")
        axis.set_ylabel("normal force [N]")
        axis.grid(True)
    axes[0][0].legend(ncol=2)
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=100)
