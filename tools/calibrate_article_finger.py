"""Calibrate the article's finger to what the article measured; or check the shipped calibration.

Fits the pulley radii (r2 = r3 = r4) and the three hinge stiffnesses of
models/finger_article.spec.yaml, within physical bounds, to the article's §5.1 pair agreement
(links 1/5, 2/3, 4/6 differ by 0.09, 0.03, 0.12 N on its Fig. 5 sensor) and its §5.2 sensor
observations ({1,6,7}: f1, f7 > 0, f6 = 0, link 1 lost at 84 mm; {2,6,7}: all three > 0), each
in the full closing (every joint free, joint limits kept): `drake_hand.optimization.calibration`
states the set-ups and the cost. The §4.1 values stay a check of the article's model reading
(proximal joints locked), printed and recorded as such, and the tool prints the article
statements no plausible finger satisfies, with the numbers of why.

Writes the spec back, the model (models/finger_article.sdf and its companion
finger_article.tendons.yaml) and the record models/finger_article.calibration.json (parameters
before and after, every candidate, the residuals, the §4.1 check, the findings), then plans
{2,6,7} at every article diameter (`drake-hand plan`, contacts kept inside their links), each
plan checked by closing from open and by the simulation. The shipped fit scored 99 candidates
in 50 min (``--max-minutes 50``; 10-60 s a candidate on this project's 2 cores shared with other
jobs), the final scoring and the plans 3 min more; run it under ``nice``: one progress line per
candidate. ``--quick`` fits 3 candidates on a coarse grid into ``--out`` (a smoke test, under
a minute); ``--check`` recomputes the shipped record's residuals on the shipped model (seconds)
and exits 1 on a mismatch; ``--plan-only`` reruns the plans; ``--rescore`` recomputes the record's
scoring of the shipped parameters (after a change of the solver: the fit's candidates and the
plans are kept, the residuals, observations and bounds recomputed; 2-4 min).
"""

import argparse
import json
import math
import sys
from pathlib import Path

from drake_hand.optimization import calibration

from drake_hand.errors import DrakeHandError
from drake_hand.output import write_json_atomic, write_text_atomic
from drake_hand.physics.model.finger import models_directory
from drake_hand.physics.model.finger_spec import load_spec, spec_yaml, write_finger_model

SPEC_HEADER = """Spec of the finger calibrated to the article (models/finger_article.sdf).
Regenerate the model with tools/make_finger_model.py; tools/calibrate_article_finger.py
rewrites pulley_radii_m and hinge_stiffness_Nm_per_rad (the fit to the article's Sec. 5.1 and
Sec. 5.2 measurements in the full closing) and the calibration record beside it. Units SI;
'sources' says where each number comes from (models/README.md, section "finger_article.sdf")."""
QUICK_GRID = (5, 2)


def _paths(spec_arg: str | None) -> tuple[Path, str]:
    spec_path = Path(spec_arg) if spec_arg else models_directory() / "finger_article.spec.yaml"
    return spec_path, spec_path.name.removesuffix(".spec.yaml")


def plan_into(record_path: Path, model: str) -> None:
    """Plans {2,6,7} at every article diameter on ``model``; adds them (and the best) to the record."""
    record = json.loads(record_path.read_text())
    plans = calibration.plan_targets(model, log=print)
    record["plans"] = plans
    record["plan"] = calibration.best_plans(plans)
    write_json_atomic(record_path, record)
    print(f"wrote the plans into {record_path}")


def rescore(spec_path: Path, stem: str, workers: int) -> None:
    """The record's scoring recomputed on the shipped parameters; the fit's history and the plans kept."""
    record_path = spec_path.with_name(f"{stem}.calibration.json")
    record = json.loads(record_path.read_text())
    record.update(calibration.score(load_spec(spec_path), workers=workers))
    write_json_atomic(record_path, record)
    print("\n".join(calibration.summary_lines(record)))
    print(f"rescored {record_path}")


def check_shipped(spec_path: Path, stem: str) -> int:
    record = json.loads(spec_path.with_name(f"{stem}.calibration.json").read_text())
    spec = load_spec(spec_path)
    problems = calibration.check(spec, record, str(spec_path.with_name(f"{stem}.sdf")))
    print("\n".join(calibration.summary_lines(record)))
    if problems:
        print("the shipped calibration does not match a recomputation:\n  " + "\n  ".join(problems))
        return 1
    print("the shipped calibration matches a recomputation of its residuals (parameters, Sec. 4.1 check, "
          "Sec. 5.1 pins, Sec. 5.2 best placements)")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spec", default=None, help="the spec (default models/finger_article.spec.yaml)")
    parser.add_argument("--out", default=None, help="folder to write into (default: the spec's folder)")
    parser.add_argument("--evaluations", type=int, default=120, help="candidates the fit may score (default 120)")
    parser.add_argument("--max-minutes", type=float, default=math.inf,
                        help="score no new candidate after this many minutes (default: no limit)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--quick", action="store_true", help="3 candidates on a coarse grid, no plans: a smoke test")
    parser.add_argument("--check", action="store_true",
                        help="recompute the shipped record's residuals on the shipped model; exit 1 on a mismatch")
    parser.add_argument("--plan-only", action="store_true", help="keep the spec; (re)run only the plans of {2,6,7}")
    parser.add_argument("--rescore", action="store_true",
                        help="keep the spec, the fit's history and the plans; recompute the record's scoring")
    args = parser.parse_args(argv)
    spec_path, stem = _paths(args.spec)
    try:
        if args.check:
            return check_shipped(spec_path, stem)
        if args.rescore:
            rescore(spec_path, stem, args.workers)
            return 0
        if args.plan_only:
            plan_into(spec_path.with_name(f"{stem}.calibration.json"), str(spec_path.with_name(f"{stem}.sdf")))
            return 0
        if args.evaluations < 1:
            raise DrakeHandError(f"--evaluations must be at least 1, got {args.evaluations}")
        if not args.max_minutes > 0:
            raise DrakeHandError(f"--max-minutes must be a positive number of minutes, got {args.max_minutes}")
        out = Path(args.out) if args.out else spec_path.parent
        spec = load_spec(spec_path)
        grids = {"fit_grid": QUICK_GRID, "report_grid": QUICK_GRID} if args.quick else {}
        fitted, record = calibration.calibrate(spec, evaluations=3 if args.quick else args.evaluations,
                                               workers=args.workers, max_seconds=60 * args.max_minutes, **grids)
        record["spec"] = spec_path.name
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / spec_path.name, spec_yaml(fitted, SPEC_HEADER))
        write_json_atomic(out / f"{stem}.calibration.json", record)
        sdf, companion = write_finger_model(fitted, out / f"{stem}.sdf")
        print("\n".join(calibration.summary_lines(record)))
        print(f"wrote {out / spec_path.name}, {out / f'{stem}.calibration.json'}, {sdf} and {companion}")
        if not args.quick:
            plan_into(out / f"{stem}.calibration.json", str(sdf))
    except DrakeHandError as error:
        print(f"calibrate_article_finger: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
