"""Study commands: study, experiments, sweep-tendon."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

from drake_hand.cli.base import (
    Command,
    _add_engine,
    _floats,
    register,
)
from drake_hand.cli.options import _add_friction, _ints
from drake_hand.errors import InputError
from drake_hand.output import contact_label
from drake_hand.physics.model.finger import load_finger
from drake_hand.studies.sweep import summary_rows, summary_table, tendon_sweep, write_sweep

# -- study and sweep-tendon ---------------------------------------------------------------------


def study(args: argparse.Namespace) -> dict:
    """The article's Sec. 4 study on the model, the placement maps and the cross-checks, as a report folder."""
    from drake_hand.report.study import StudySettings, run_study

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    settings = StudySettings.quick() if args.quick else StudySettings()
    settings = dataclasses.replace(settings, workers=args.workers, scheduler=args.scheduler)
    return run_study(load_finger(args.model), args.out, settings)


def _study_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="report", help="report folder (default report/)")
    parser.add_argument("--quick", action="store_true", help="small grids and samples: under a minute (CI)")
    _add_engine(parser)


def _show_study(payload: dict) -> None:
    print(f"report: {payload['report']} (and {payload['html']})")
    for name, rows in payload["ranking"].items():
        print(f"  {name}: " + " ".join(contact_label(c) for c, _, _ in rows))
    check = payload["reduction_check"]
    rates = {r: check[r]["agreement_rate"] for r in ("elastic", "contact")}
    print("  reduction check, agreement with the full equilibrium: "
          + ", ".join(f"{r} {'—' if v is None else f'{v:.0%}'}" for r, v in rates.items()))
    print("  timings: " + ", ".join(f"{k} {v:.1f}" for k, v in payload["timings_s"].items()))


register(Command("study", "the full study as a report folder (report.md, report.html, figures, data)", study,
                 arguments=_study_arguments, show=_show_study, outputs=(("out", "folder"),)))


def experiments(args: argparse.Namespace) -> dict:
    """The article's experiments (Sec. 5: Fig. 5, 7, 8) in simulation on a finger model, and the table of
    its claims (supported, contradicted or untestable, each with the number that decided it)."""
    from drake_hand.report.experiments import ExperimentSettings, run_experiments, summary
    from drake_hand.studies.experiments import check_diameters

    finger = load_finger(args.model)
    overrides = {"seed": args.seed}
    if args.random is not None:
        overrides["random_count"] = args.random
    if args.mu is not None:
        overrides["mu"] = args.mu
    if args.diameters is not None:
        overrides["diameters_m"] = check_diameters(finger, args.diameters)
    if args.workers is not None:
        overrides["workers"] = args.workers
    if args.scheduler is not None:
        overrides["scheduler"] = args.scheduler
    for name in ("random_count", "seed", "workers"):
        value = overrides.get(name)
        if value is not None and value < (0 if name == "seed" else 1):
            raise InputError(f"--{name.replace('_count', '').replace('_', '-')} must be >= "
                             f"{0 if name == 'seed' else 1}, got {value}")
    if "mu" in overrides and not (math.isfinite(overrides["mu"]) and overrides["mu"] >= 0):
        raise InputError(f"--mu must be a finite number >= 0, got {overrides['mu']}")
    settings = ExperimentSettings.quick(**overrides) if args.quick else ExperimentSettings(**overrides)
    return summary(run_experiments(finger, args.out, settings, progress=True))


def _experiments_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="out/experiments", help="output folder (default out/experiments)")
    parser.add_argument("--quick", action="store_true", help="small grids and two diameters (under a minute)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random placements (default 0)")
    parser.add_argument("--random", type=int, default=None, metavar="N",
                        help="random placements per diameter (default 20, quick 6)")
    parser.add_argument("--diameters", type=_floats, default=None, metavar="D1,D2,..",
                        help="cylinder diameters in m (default 0.05,0.06,0.07,0.084; quick 0.06,0.084)")
    parser.add_argument("--mu", type=float, default=None, help="rubber-pad friction (default 0.8)")
    _add_engine(parser)  # for Fig. 8


def _show_experiments(payload: dict) -> None:
    for claim in payload["claims"]:
        print(f"  §{claim['section']:<4} {claim['verdict']:<13} {claim['id']}: {claim['evidence']}")
    counts = payload["verdicts"]
    print(", ".join(f"{verdict}: {count}" for verdict, count in counts.items())
          + f"; report {payload['files']['markdown']} (and {payload['files']['html']})")


register(Command("experiments", "the article's experiments (Fig. 5, 7, 8) and the table of its claims", experiments,
                 arguments=_experiments_arguments, show=_show_experiments, outputs=(("out", "folder"),)))


def sweep_tendon(args: argparse.Namespace) -> dict:
    """The article's Fig. 3 study: contact force on each link against the tendon force."""
    from drake_hand.viz.plots import plot_sweep

    finger = load_finger(args.model)
    sweeps = tendon_sweep(finger, links=args.links, tendon_onset_N=args.onset, tendon_final_N=args.final,
                          points=args.points, diameter_m=args.diameter, friction=args.friction, mu=args.mu,
                          eta_m=args.eta)
    files = {**write_sweep(sweeps, args.out), "plot": plot_sweep(sweeps, Path(args.out) / "sweep.png")}
    rows = summary_rows(sweeps)
    return {"rows": rows, "files": {key: str(path) for key, path in files.items()}, "table": summary_table(rows)}


def _sweep_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="out/sweep_tendon", help="output folder (default out/sweep_tendon)")
    parser.add_argument("--links", type=_ints, default=None, help="links to sweep (default all)")
    parser.add_argument("--onset", type=float, default=3.5, help="tendon force at first contact in N (default 3.5)")
    parser.add_argument("--final", type=float, default=5.0, help="final tendon force in N (default 5)")
    parser.add_argument("--points", type=int, default=16, help="tendon steps (default 16)")
    parser.add_argument("--diameter", type=float, default=0.02,
                        help="cylinder diameter in m (default 0.02; reduced where it would touch early)")
    _add_friction(parser)


def _show_sweep(payload: dict) -> None:
    print(payload["table"], end="")
    print("files: " + ", ".join(payload["files"].values()))


register(Command("sweep-tendon", "contact force on each link against the tendon force (Fig. 3)", sweep_tendon,
                 arguments=_sweep_arguments, show=_show_sweep, outputs=(("out", "folder"),)))
