"""Calibrate the article's finger: refit models/finger_article.spec.yaml and regenerate the model.

Reads the spec (lengths, section, beam, limits: chosen by hand from the tangent
geometry within adult ranges, see models/README.md), fits the pulley radii to the article's
§4.1 forces with `identify` (``contact`` reading), searches the PIP and DIP hinge stiffnesses on
a small grid for the reachability of {1,6,7} and {2,6,7} (frictional closing, mu of rubber),
writes the spec back, the calibration record models/finger_article.calibration.json (§4.1
residuals, every candidate's shares, the final shares with and without friction) and the model
(tools/make_finger_model.py's job). ``--plan-only`` then adds the plans of {2,6,7} at every
diameter, each checked by closing from open and by the simulation (the record's ``plans`` and
``plan``, which tests/test_article_finger.py reads). The search took 25 min wall on this
project's 2 cores shared with other jobs (load average ~8), the plans 3 min; ``--quick``
scores one candidate on a coarse grid (smoke test, ~10 s) and writes into ``--out``.
"""

import argparse
import json
import sys
import tempfile
from pathlib import Path

from drake_hand.optimization import calibration

from drake_hand.errors import DrakeHandError
from drake_hand.output import write_json_atomic, write_text_atomic
from drake_hand.physics.finger_spec import load_spec, spec_yaml, write_finger_model
from drake_hand.physics.model import models_directory

SPEC_HEADER = """Spec of the finger calibrated to the article (models/finger_article.sdf).
Regenerate the model with tools/make_finger_model.py; tools/calibrate_article_finger.py
rewrites pulley_radii_m (the §4.1 fit) and hinge_stiffness_Nm_per_rad (the reachability
search) and the calibration record beside it. Units SI; 'sources' says where each number
comes from (models/README.md, section "finger_article.sdf")."""


def plan_only(spec_path: Path) -> int:
    """Plans {2,6,7} and {1,6,7} at every article diameter on the shipped model; adds them to the record."""
    stem = spec_path.name.removesuffix(".spec.yaml")
    record_path = spec_path.with_name(f"{stem}.calibration.json")
    record = json.loads(record_path.read_text())
    model = str(spec_path.with_name(f"{stem}.sdf"))
    plans = calibration.plan_targets(model, log=print)
    record["plans"] = plans
    best = {}
    for key, rows in plans.items():
        reached = [row for row in rows if row["achievable"] and row["verified_open"]]
        if reached:
            best[key] = max(reached, key=lambda row: row["margin_N"])
    record["plan"] = best
    write_json_atomic(record_path, record)
    print(f"wrote the plans into {record_path}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spec", default=None, help="the spec (default models/finger_article.spec.yaml)")
    parser.add_argument("--out", default=None, help="folder to write into (default: the spec's folder)")
    parser.add_argument("--pip", default="0.016,0.020,0.024", help="PIP stiffnesses to try, N m/rad")
    parser.add_argument("--dip", default="0.028,0.032,0.036", help="DIP stiffnesses to try, N m/rad")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--quick", action="store_true", help="one candidate, coarse grid: a smoke test")
    parser.add_argument("--plan-only", action="store_true",
                        help="keep the spec; (re)run only the plans of {2,6,7} and {1,6,7} into the record")
    args = parser.parse_args(argv)
    try:
        if args.plan_only:
            return plan_only(Path(args.spec) if args.spec else models_directory() / "finger_article.spec.yaml")
        spec_path = Path(args.spec) if args.spec else models_directory() / "finger_article.spec.yaml"
        out = Path(args.out) if args.out else spec_path.parent
        stem = spec_path.name.removesuffix(".spec.yaml")
        spec = load_spec(spec_path)
        spec, fit = calibration.sec41_radii(spec)
        print(f"§4.1 fit: radii {[round(1e3 * r, 3) for r in spec.pulley_radii_m]} mm, rms {fit['rms_N']:.2e} N")
        if args.quick:
            calibration.SEARCH_GRID = (5, 2)
            pips, dips = [spec.hinge_stiffness_Nm_per_rad[1]], [spec.hinge_stiffness_Nm_per_rad[2]]
        else:
            pips, dips = ([float(v) for v in text.split(",")] for text in (args.pip, args.dip))
        spec, candidates = calibration.search_hinges(spec, pips, dips, workers=args.workers)
        final = {}
        with tempfile.TemporaryDirectory() as folder:
            for mu in (calibration.RUBBER_MU, 0.0):
                final[f"mu={mu:g}"] = calibration.final_reachability(spec, folder, mu=mu).as_dict()
                print(f"reachable shares at mu = {mu:g}: {final[f'mu={mu:g}']['fraction']}")
        record = {
            "spec": str(spec_path.name),
            "sec41": {"model_N": calibration.sec41_forces(spec), "residual_N": calibration.sec41_residuals(spec),
                      "identify": fit},
            "search": {"grid": list(calibration.SEARCH_GRID), "box": [list(v) for v in calibration.SEARCH_BOX],
                       "diameters_m": list(calibration.ARTICLE_DIAMETERS_m), "mu": calibration.RUBBER_MU,
                       "candidates": candidates},
            "final": final,
        }
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / spec_path.name, spec_yaml(spec, SPEC_HEADER))
        write_json_atomic(out / f"{stem}.calibration.json", record)
        sdf, companion = write_finger_model(spec, out / f"{stem}.sdf")
    except DrakeHandError as error:
        print(f"calibrate_article_finger: {error}", file=sys.stderr)
        return 2
    print(f"wrote {out / spec_path.name}, {out / f'{stem}.calibration.json'}, {sdf} and {companion}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
