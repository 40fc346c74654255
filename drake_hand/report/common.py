"""What the study's parts share: the settings, the report's section lookup and the quoting helpers."""

from __future__ import annotations

import contextlib
import dataclasses
import time
from pathlib import Path

from drake_hand.article import (
    SEC41_FINAL_N,
    SEC42_TENSIONS_N,
    SEC52_DIAMETER_m,
)
from drake_hand.errors import InputError
from drake_hand.physics.model.finger import Finger
from drake_hand.report.claims import Facts, const, op, percent, ref
from drake_hand.report.document import Report
from drake_hand.studies.executor import Executor

REDUCTION_NAMES = ("elastic", "contact")
# A relative difference below this is "equal" when the report compares two computed areas or forces.
EQUAL_REL = 1e-9
# The sweep's equilibrium "follows" a closed-form reading when within this fraction of it.
FOLLOWS_REL = 0.05


@dataclasses.dataclass(frozen=True)
class StudySettings:
    """Sizes and loads of the study.

    Args:
        resolution: grid points per axis of each region plane.
        samples_per_region: reduction-check samples per (set, tension, plane).
        crosscheck_samples: random configurations per row of the closed form vs Drake table.
        sweep_points: tendon steps of the sweep.
        quick_placement: the coarse placement grid.
        simulations: placements re-run in the dynamic simulation.
        workers: processes of the local pool (default: every core).
        scheduler: a Dask scheduler address, or ``local:N``, to run the sweeps on instead
            (`drake_hand.studies.executor`).
        tensions_N: the tendon tensions of the regions (the article's Sec. 4.2 figures).
        tendon_N: the tendon tension of the placement maps, cross-checks, plans, design and tour.
        placement_diameters_m: the cylinders of the placement maps (60 mm, and the article's Sec. 5.2 one).
        plan_diameter_m: the cylinder of the planning programs.
        prb_stiffening: factor on the PRB joints' stiffness of the second reduction check.
    """

    resolution: int = 201
    samples_per_region: int = 6
    crosscheck_samples: int = 30
    sweep_points: int = 16
    quick_placement: bool = False
    simulations: int = 4
    workers: int | None = None
    scheduler: str | None = None
    tensions_N: tuple[float, ...] = SEC42_TENSIONS_N
    tendon_N: float = SEC41_FINAL_N
    placement_diameters_m: tuple[float, ...] = (0.06, SEC52_DIAMETER_m)
    plan_diameter_m: float = 0.06
    prb_stiffening: float = 100.0

    @classmethod
    def quick(cls) -> StudySettings:
        return cls(resolution=61, samples_per_region=2, crosscheck_samples=5, sweep_points=6,
                   quick_placement=True, simulations=2)


@dataclasses.dataclass
class StudyRun:
    """One run of the study, handed to each part: the finger, the folder, the settings, the report being
    written and the data files it quotes (`Facts`), the part timings, the executor and the progress switch."""

    finger: Finger
    out: Path
    settings: StudySettings
    report: Report
    facts: Facts
    timings: dict
    executor: Executor
    progress: bool

    @contextlib.contextmanager
    def timed(self, key: str):
        """Stores the wall time of the block as ``timings[key]`` (seconds; `PartTimes` reports it)."""
        started = time.perf_counter()
        yield
        self.timings[key] = time.perf_counter() - started


TIMINGS_FILE = "timings.json"


def section_title(report: Report, number: str) -> str:
    """The heading of the report's section ``number`` ("3", "9b", or a title such as "Files and timings")."""
    for title in report.sections():
        if title == number or title.startswith(number + ". "):
            return title
    raise InputError(f"internal error: the report has no section {number!r}")


# -- report sections --------------------------------------------------------------------------------

SETTINGS = "settings.json"


def tension_extreme(facts: Facts, which: str):
    """The smallest or largest tension of the regions, as an expression."""
    count = len(facts.value(ref(SETTINGS, "settings", "tensions_N")))
    return op(which, *[ref(SETTINGS, "settings", "tensions_N", k) for k in range(count)])


def quote_setting(facts: Facts, key: str, fmt: str = "g", scale: float | None = None):
    expression = ref(SETTINGS, "settings", key)
    return facts.quote(op("mul", expression, const(scale)) if scale else expression, fmt)


# A friction force counts as inside its cone up to this fraction above mu f_n (the solver's tolerance).
CONE_SLACK = 1e-6


def pct(fraction) -> str:
    """A relative error for a table: a percentage, or — where there is none."""
    return "—" if fraction is None else percent(fraction)
