"""The PRB parameters of a soft segment identified from FEM, with the mesh convergence.

`segment_study` bends one clamped `Segment` at several mesh resolutions (`bend_segment`):
first a small tip load (0.1 % of the largest), compared with the linear beam,

    force:  delta = F L^3 / (3 E I) + F L / (k G A)     (Timoshenko, segment.py Eq. (3))      (1)
    moment: delta = M L^2 / (2 E I)                      (pure bending has no shear)          (2)

then ``levels`` loads up to the largest, whose tip path is fitted with Howell's PRB
(`drake_hand.fem.prb.fit_prb`). The same fit on the exact elastica (prb.py Eq. (5)-(7)) at
the same loads gives the continuum's own PRB parameters: the fit's reference, which
Howell's published values (force 0.85 / 2.65, moment 0.7346 / 2.0643) summarise.

Linear tetrahedra are too stiff in bending (locking), so the fitted K_Theta over-estimates
the continuum's at a coarse mesh by about the small-load ratio delta / delta_FEM; the
study reports K_Theta as fitted and divided by that ratio ("locking-corrected"), and the
gap of each to the elastica's.

The model's own PRB. In the finger model a phalanx of length L carries PRB joints at
x_j (from its proximal hinge) with springs k_j; under a small tip force F its tip moves

    delta_chain = F sum_j (L - x_j)^2 / k_j,                                                  (3)

and the single Howell pin that moves it as far, delta = F (gamma L)^2 / K, has

    K_equivalent = (gamma L)^2 / sum_j (L - x_j)^2 / k_j.                                      (4)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import yaml

from drake_hand.errors import InputError
from drake_hand.fem.prb import HOWELL_GAMMA, HOWELL_K_THETA, arc_tip_moment, elastica_tip_force, fit_prb
from drake_hand.fem.segment import DEFAULT_RESOLUTION, Segment, TIME_STEP_s, bend_segment
from drake_hand.physics.model.finger import DEFAULT_MODEL, companion_path, load_finger, resolve_model_path

# Howell's values for an end moment (Compliant Mechanisms, Table 5.1 / section 5.4).
HOWELL_MOMENT_GAMMA, HOWELL_MOMENT_K_THETA = 0.7346, 2.0643
# The largest loads by default: alpha^2 = F L^2 / (E I) = 5 (Theta ~ 57 deg, inside the range of
# Howell's fit) and beta = M L / (E I) = 1.5 (tip rotation 86 deg).
DEFAULT_FORCE_LOAD, DEFAULT_MOMENT_LOAD = 5.0, 1.5
SMALL_LOAD_FRACTION = 1e-3
DEFAULT_RESOLUTIONS = (2, 3, DEFAULT_RESOLUTION)


def howell(load: str) -> dict:
    gamma, k_theta = (HOWELL_GAMMA, HOWELL_K_THETA) if load == "force" else (HOWELL_MOMENT_GAMMA,
                                                                              HOWELL_MOMENT_K_THETA)
    return {"gamma": gamma, "K_theta": k_theta}


def default_max_load(segment: Segment, load: str) -> float:
    EI, L = segment.bending_stiffness_Nm2, segment.length_m
    return DEFAULT_FORCE_LOAD * EI / L**2 if load == "force" else DEFAULT_MOMENT_LOAD * EI / L


def model_chain(model: str = DEFAULT_MODEL, phalanx: str = "proximal") -> dict:
    """The PRB joints of one phalanx of the finger model, its segment's geometry and material (the
    companion file's ``prb_beam``) and Eq. (3)-(4)."""
    finger = load_finger(model)
    if phalanx not in finger.phalanges:
        raise InputError(f"the model has no phalanx {phalanx!r}; it has {', '.join(finger.phalanges)}")
    links = finger.phalanges[phalanx]
    lengths = [float(finger.link_lengths_m[i - 1]) for i in links]
    L = sum(lengths)
    positions = np.cumsum(lengths)[:-1]  # joints of links 2.. of the phalanx, from its proximal hinge
    stiffness = [float(finger.stiffness_Nm_per_rad[i - 1]) for i in links[1:]]
    with open(companion_path(resolve_model_path(model))) as stream:
        beam = (yaml.safe_load(stream) or {}).get("prb_beam")
    if beam is None:
        raise InputError(f"{model} has no prb_beam in its companion file: give the segment's size and material")
    compliance = float(sum((L - x) ** 2 / k for x, k in zip(positions, stiffness)))  # Eq. (3)
    return {"model": model, "phalanx": phalanx, "length_m": L, "joint_positions_m": [float(x) for x in positions],
            "stiffness_Nm_per_rad": stiffness, "tip_compliance_m_per_N": compliance,
            "equivalent_stiffness_Nm_per_rad": (HOWELL_GAMMA * L) ** 2 / compliance if compliance else None,  # (4)
            "beam": {"thickness_m": float(beam["thickness_m"]), "width_m": float(beam["width_m"]),
                     "youngs_modulus_Pa": float(beam["youngs_modulus_Pa"]), "gamma": float(beam["gamma"]),
                     "K_theta": float(beam["K_theta"])}}


def segment_study(segment: Segment, *, load: str = "force", max_load: float | None = None, levels: int = 6,
                  resolutions: Sequence[int] = DEFAULT_RESOLUTIONS, chain: dict | None = None) -> dict:
    """The small-load check, tip path and PRB fit at every resolution, the elastica's fit and Howell's."""
    if levels < 2:
        raise InputError(f"--levels must be 2 or more (a PRB fit needs two tip points), got {levels}")
    if not resolutions:
        raise InputError("give one or more resolutions (elements through the thickness)")
    max_load = default_max_load(segment, load) if max_load is None else float(max_load)
    if not math.isfinite(max_load) or max_load == 0.0:
        raise InputError(f"the largest tip load must be a non-zero number, got {max_load:g}")
    loads = np.linspace(max_load / levels, max_load, levels)
    small = SMALL_LOAD_FRACTION * max_load
    EI, L = segment.bending_stiffness_Nm2, segment.length_m
    if load == "force":
        linear = segment.timoshenko_tip_deflection_m(small)  # Eq. (1)
        exact = [elastica_tip_force(v, length_m=L, bending_stiffness_Nm2=EI) for v in loads]
    else:
        linear = small * L**2 / (2 * EI)  # Eq. (2)
        exact = [arc_tip_moment(v, length_m=L, bending_stiffness_Nm2=EI) for v in loads]
    exact = np.array(exact)
    reference = fit_prb(exact[:, :2], loads, load, length_m=L, bending_stiffness_Nm2=EI)
    runs = []
    for resolution in sorted(set(int(r) for r in resolutions)):
        run = bend_segment(segment, [small, *loads], load=load, resolution=resolution)
        path = run.states[1:]
        fit = fit_prb(np.array([s.tip_m for s in path]), loads, load, length_m=L, bending_stiffness_Nm2=EI)
        ratio = run.states[0].tip_m[1] / linear
        runs.append({
            "resolution": resolution, "nodes": run.num_nodes, "elements": run.num_elements,
            "wall_time_s": run.wall_time_s,
            "small_load": run.states[0].load, "tip_deflection_m": run.states[0].tip_m[1],
            "linear_beam_tip_deflection_m": linear, "deflection_ratio": ratio,
            "path": [s.as_dict(load) for s in path],
            "fit": fit.as_dict(),
            "K_theta_locking_corrected": fit.K_theta * ratio,
            "gamma_error": fit.gamma - reference.gamma,
            "K_theta_error": fit.K_theta / reference.K_theta - 1,
        })
    finest = runs[-1]
    result = {
        "segment": segment.as_dict(), "load": load, "max_load": max_load,
        "loads": [float(v) for v in loads], "time_step_s": TIME_STEP_s,
        "elastica": {"path": [{"tip_x_m": float(a), "tip_y_m": float(b), "tip_angle_rad": float(t)}
                              for a, b, t in exact],
                     "fit": reference.as_dict()},
        "howell": howell(load),
        "howell_stiffness_Nm_per_rad": howell(load)["gamma"] * howell(load)["K_theta"] * EI / L,
        "resolutions": runs,
        "gamma": finest["fit"]["gamma"], "K_theta": finest["fit"]["K_theta"],
        "K_theta_locking_corrected": finest["K_theta_locking_corrected"],
        "prb_stiffness_Nm_per_rad": finest["fit"]["stiffness_Nm_per_rad"],
        "tip_deflection_m": finest["tip_deflection_m"], "deflection_ratio": finest["deflection_ratio"],
    }
    if chain is not None:
        result["model_prb"] = chain
    return result


def prb_answer(cylinder, tendon_N: float, *, model: str = DEFAULT_MODEL, mu: float = 0.0) -> dict:
    """The PRB finger's equilibrium at the same placement and tension: force per phalanx (summed over its links)."""
    from drake_hand.physics.statics.equilibrium import solve_equilibrium

    finger = load_finger(model)
    result = solve_equilibrium(finger, [cylinder], tendon_N, mu=mu)
    forces = result.forces_by_link()
    per_phalanx = {name: float(sum(forces.get(link, 0.0) for link in links))
                   for name, links in finger.phalanges.items()}
    return {"tendon_N": tendon_N, "contact_links": list(result.contact_links),
            "forces_by_link_N": {str(k): float(v) for k, v in forces.items()}, "phalanx_forces_N": per_phalanx,
            "q_rad": [float(v) for v in result.q_rad]}


def closing_study(cylinder, tendon_N: float, *, model: str = DEFAULT_MODEL, mu: float = 0.0, resolution: int = 2,
                  tensions: Sequence[float] = (3.5, 4.0, 4.5), visualize=None, on_level=None,
                  on_window=None) -> dict:
    """`drake_hand.fem.finger.fem_closing` with the PRB finger's answer beside every recorded state:
    per phalanx the FEM force, the PRB force, their difference; ``phalanges`` is the state at ``tendon_N``."""
    from drake_hand.fem.finger import fem_closing

    result = fem_closing(cylinder, tendon_N, model=model, mu=mu, resolution=resolution, tensions=tensions,
                         visualize=visualize, on_level=on_level, on_window=on_window)
    for state in result["states"]:
        prb = prb_answer(cylinder, state["tendon_N"], model=model, mu=mu)
        state["prb"] = prb
        for entry in state["phalanges"]:
            entry["prb_normal_force_N"] = prb["phalanx_forces_N"][entry["phalanx"]]
            entry["prb_touching"] = entry["prb_normal_force_N"] > 0.0
            entry["difference_N"] = entry["normal_force_N"] - entry["prb_normal_force_N"]
        state["same_phalanges"] = all(e["touching"] == e["prb_touching"] for e in state["phalanges"])
    final = result["states"][-1]
    result["phalanges"] = final["phalanges"]
    result["same_phalanges"] = final["same_phalanges"]
    return result


DEFAULT_STIFFNESS_SCALES = tuple(float(v) for v in np.geomspace(0.1, 3.0, 13))


def best_prb_stiffness(closings: Sequence[dict], *, model: str = DEFAULT_MODEL, mu: float = 0.0,
                       scales: Sequence[float] = DEFAULT_STIFFNESS_SCALES) -> dict:
    """The PRB joints' stiffness (the model's times a common scale s) that makes the PRB finger's phalanx forces
    agree best with the FEM finger's at the final tension of each closing: the RMS over cylinders and phalanges of
    f_PRB(s) - f_FEM, for each s of ``scales`` (and s = 1, the model)."""
    import dataclasses

    from drake_hand.errors import DrakeHandError
    from drake_hand.physics.geometry.objects import Cylinder
    from drake_hand.physics.statics.equilibrium import solve_equilibrium

    finger = load_finger(model)
    prb = ~np.asarray(finger.elastic, bool)
    rows = []
    for scale in sorted(set(scales) | {1.0}):
        stiffness = np.where(prb, scale * finger.stiffness_Nm_per_rad, finger.stiffness_Nm_per_rad)
        scaled = dataclasses.replace(finger, stiffness_Nm_per_rad=stiffness)
        errors, failed = [], 0
        for closing in closings:
            final = closing["states"][-1]
            cylinder = Cylinder(closing["cylinder"]["diameter_m"], tuple(closing["cylinder"]["center_m"]))
            try:
                result = solve_equilibrium(scaled, [cylinder], final["tendon_N"], mu=mu)
            except DrakeHandError:
                failed += 1
                continue
            forces = result.forces_by_link()
            for entry in final["phalanges"]:
                f_prb = sum(forces.get(link, 0.0) for link in finger.phalanges[entry["phalanx"]])
                errors.append(f_prb - entry["normal_force_N"])
        rows.append({"scale": scale, "prb_stiffness_Nm_per_rad": [float(v) for v in stiffness[prb]],
                     "rms_error_N": float(np.sqrt(np.mean(np.square(errors)))) if errors else None,
                     "failed": failed})
    valid = [row for row in rows if row["rms_error_N"] is not None and row["failed"] == 0]
    best = min(valid, key=lambda row: row["rms_error_N"]) if valid else None
    model_row = next(row for row in rows if row["scale"] == 1.0)
    return {"model": model, "scan": rows, "best": best, "model_rms_error_N": model_row["rms_error_N"]}
