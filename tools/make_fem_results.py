"""Regenerate the cached FEM results the study reads (models/fem/*.json).

FEM runs take minutes on two cores, so the study does not run them: this tool does, once,
and the JSON files are committed. Each file holds its inputs (segment, loads, resolutions,
time step) beside its results.

    python tools/make_fem_results.py                 # rewrite every cached result (~20-30 min)
    python tools/make_fem_results.py --only segment_force --only closing
    python tools/make_fem_results.py --check         # recompute and compare; exit 1 if they differ

``--check`` recomputes (the same minutes) and compares every number with the cached one to a
relative 1e-6 (the runs are deterministic), wall times excepted.
"""

import argparse
import json
import math
import sys

from drake_hand.errors import DrakeHandError
from drake_hand.fem.materials import FEM_POISSON_RATIO
from drake_hand.fem.segment import Segment
from drake_hand.fem.study import best_prb_stiffness, closing_study, model_chain, segment_study
from drake_hand.output import write_json_atomic
from drake_hand.physics.model.finger import DEFAULT_MODEL, models_directory

FOLDER = models_directory() / "fem"
SEGMENT_RESOLUTIONS = {"force": (2, 3, 4, 6), "moment": (2, 3, 4)}


def proximal_segment_study(load: str) -> dict:
    chain = model_chain(DEFAULT_MODEL, "proximal")
    beam = chain["beam"]
    segment = Segment(length_m=chain["length_m"], thickness_m=beam["thickness_m"], width_m=beam["width_m"],
                      youngs_modulus_Pa=beam["youngs_modulus_Pa"], poisson_ratio=FEM_POISSON_RATIO)
    return {"model": DEFAULT_MODEL,
            **segment_study(segment, load=load, levels=6, resolutions=SEGMENT_RESOLUTIONS[load], chain=chain)}


# Three cylinders close to the open finger (0.5 mm gap above its palmar face), proximal to distal.
CLOSING_CYLINDERS = ((0.06, (0.03, 0.0345)), (0.04, (0.04, 0.0245)), (0.03, (0.05, 0.0195)))
CLOSING_TENSIONS_N = (3.5, 4.0, 4.5)


def closings() -> dict:
    from drake_hand.physics.geometry.objects import Cylinder

    return {"model": DEFAULT_MODEL, "tendon_N": 5.0, "tensions_N": list(CLOSING_TENSIONS_N),
            "closings": [closing_study(Cylinder(d, c), 5.0, tensions=CLOSING_TENSIONS_N, resolution=2)
                         for d, c in CLOSING_CYLINDERS]}


def prb_stiffness() -> dict:
    """From the cached closings (no FEM run): the PRB stiffness that agrees best with the FEM finger."""
    cached = json.loads((FOLDER / "closing.json").read_text())
    return best_prb_stiffness(cached["closings"])


# Howell's gamma and K_Theta are those of a slender beam: the same material at L/h = 20.
SLENDER_SEGMENT = {"length_m": 0.08, "thickness_m": 0.004, "width_m": 0.008}


def slender_segment_study() -> dict:
    beam = model_chain(DEFAULT_MODEL, "proximal")["beam"]
    segment = Segment(youngs_modulus_Pa=beam["youngs_modulus_Pa"], poisson_ratio=FEM_POISSON_RATIO, **SLENDER_SEGMENT)
    return {"model": DEFAULT_MODEL, **segment_study(segment, load="force", levels=6, resolutions=(2, 3))}


def closing_convergence() -> dict:
    """The first cylinder's closing at 2, 3 and 4 elements through the thickness: the final state of each."""
    from drake_hand.physics.geometry.objects import Cylinder

    diameter, center = CLOSING_CYLINDERS[0]
    runs = []
    for resolution in (2, 3, 4):
        closing = closing_study(Cylinder(diameter, center), 5.0, tensions=(), resolution=resolution)
        runs.append({key: closing[key] for key in ("resolution", "nodes", "elements", "wall_time_s",
                                                   "simulated_time_s", "phalanges", "same_phalanges", "onset")})
    return {"model": DEFAULT_MODEL, "tendon_N": 5.0, "cylinder": {"diameter_m": diameter, "center_m": list(center)},
            "resolutions": runs}


RESULTS = {
    "segment_force": lambda: proximal_segment_study("force"),
    "segment_slender": slender_segment_study,
    "segment_moment": lambda: proximal_segment_study("moment"),
    "closing": closings,
    "closing_convergence": closing_convergence,
    "prb_stiffness": prb_stiffness,  # after closing: it reads closing.json
}


def differences(cached, fresh, path="") -> list[str]:
    """Where two results differ (numbers to a relative 1e-6; wall times ignored)."""
    if isinstance(cached, dict) and isinstance(fresh, dict):
        if cached.keys() != fresh.keys():
            return [f"{path}: keys {sorted(set(cached) ^ set(fresh))}"]
        return [d for key in cached if key != "wall_time_s"
                for d in differences(cached[key], fresh[key], f"{path}.{key}")]
    if isinstance(cached, list) and isinstance(fresh, list):
        if len(cached) != len(fresh):
            return [f"{path}: {len(cached)} items cached, {len(fresh)} now"]
        return [d for i, (a, b) in enumerate(zip(cached, fresh)) for d in differences(a, b, f"{path}[{i}]")]
    if isinstance(cached, float) or isinstance(fresh, float):
        if not math.isclose(float(cached), float(fresh), rel_tol=1e-6, abs_tol=1e-12):
            return [f"{path}: {cached} cached, {fresh} now"]
        return []
    return [] if cached == fresh else [f"{path}: {cached!r} cached, {fresh!r} now"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=sorted(RESULTS), action="append", help="regenerate only this result")
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a cached result differs")
    args = parser.parse_args(argv)
    stale = []
    try:
        for name in args.only or RESULTS:
            fresh = json.loads(json.dumps(RESULTS[name]()))
            path = FOLDER / f"{name}.json"
            if args.check:
                cached = json.loads(path.read_text()) if path.exists() else None
                found = ["missing"] if cached is None else differences(cached, fresh)
                if found:
                    stale.append(f"{path.name}: " + "; ".join(found[:5]))
            else:
                write_json_atomic(path, fresh)
                print(f"wrote {path}")
    except DrakeHandError as error:
        print(f"make_fem_results: error: {error}", file=sys.stderr)
        return 2
    for line in stale:
        print(f"stale: {line}", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
