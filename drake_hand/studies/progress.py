"""Progress reports of long runs: a tqdm bar on a terminal, a line per finished part otherwise.

Progress goes to stderr (stdout stays for results and ``--json``): a tqdm bar
when stderr is a terminal, otherwise one line per finished part with the elapsed
time, so CI logs and pipes show how far a long run got (`track`, `timed_part`,
`PartTimes`). The sweeps of `drake_hand.studies.executor` report through `track`.
"""

from __future__ import annotations

import contextlib
import math
import sys
import time
from collections.abc import Iterable, Iterator

from tqdm import tqdm

# Without a terminal, a loop reports at most about this many lines (one per part when it has fewer parts).
PROGRESS_LINES = 10


def _on_terminal() -> bool:
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty())


def log(line: str) -> None:
    """One line on stderr (progress and notes; stdout stays for results)."""
    sys.stderr.write(line + "\n")
    sys.stderr.flush()


def track(items: Iterable, *, total: int, description: str, unit: str = "part",
          enabled: bool = True) -> Iterator:
    """Yields ``items`` and reports on stderr each part the caller finished with.

    On a terminal: a tqdm bar. Otherwise a line ``DESCRIPTION: UNIT k/total done in t s, T s elapsed``
    once the caller asks for the next item (or ends the loop), so the time includes the caller's work
    on the item; a long loop reports every ``ceil(total / PROGRESS_LINES)`` parts. ``enabled=False``
    reports nothing.
    """
    if not enabled:
        yield from items
        return
    if _on_terminal():
        yield from tqdm(items, total=total, desc=description, unit=unit)
        return
    every = max(1, math.ceil(total / PROGRESS_LINES))
    started = last = time.perf_counter()
    first = done = 0
    for item in items:
        yield item
        done += 1
        if done % every == 0 or done == total:
            now = time.perf_counter()
            parts = f"{unit} {done}" if done - first == 1 else f"{unit}s {first + 1}-{done}"
            log(f"{description}: {parts}/{total} done in {now - last:.2f} s, {now - started:.1f} s elapsed")
            first, last = done, now


@contextlib.contextmanager
def timed_part(description: str, enabled: bool = True) -> Iterator[None]:
    """Reports ``DESCRIPTION: done, t s`` on stderr when the block finishes (one-piece parts)."""
    started = time.perf_counter()
    yield
    if enabled:
        log(f"{description}: done, {time.perf_counter() - started:.1f} s")


class PartTimes(dict):
    """Wall times of a run's parts, ``{"regions_s": 3.2, ...}``; storing one reports
    ``PREFIX: regions done in 3.2 s`` on stderr (when ``enabled``), a line per finished part."""

    def __init__(self, prefix: str, enabled: bool = True) -> None:
        super().__init__()
        self.prefix, self.enabled = prefix, enabled

    def __setitem__(self, key: str, seconds: float) -> None:
        super().__setitem__(key, seconds)
        if self.enabled:
            log(f"{self.prefix}: {key.removesuffix('_s').replace('_', ' ')} done in {seconds:.1f} s")
