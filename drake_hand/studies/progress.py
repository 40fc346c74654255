"""Progress reports of long runs: a tqdm bar on a terminal, a line per finished part otherwise.

Progress goes to stderr (stdout stays for results and ``--json``): a tqdm bar
when stderr is a terminal, otherwise one line per finished part with the elapsed
time, so CI logs and pipes show how far a long run got (`track`, `timed_part`,
`PartTimes`). The sweeps of `drake_hand.studies.executor` report through `track`.

A run of named parts (`PartTimes` with ``parts``) says ``part k/N`` with the time
elapsed and an estimate of the time left,

    left = t_done * (sum of the weights of the parts not done) / (sum of the weights done) - t_running,

with t_done the time until the last part finished and t_running the time in the current one,

the weights being the parts' times in an earlier run (``previous``, e.g. the
study's ``timings.json`` in its folder) or 1 each; and while a part runs, a line at
least every `HEARTBEAT_s` seconds without other progress says which part is
working and for how long, so that a log is never silent for long.
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from collections.abc import Iterable, Iterator

from tqdm import tqdm

# Without a terminal, a loop reports at most about this many lines (one per part when it has fewer parts).
PROGRESS_LINES = 10
# A run of parts writes a line at least this often (s) while it works, when nothing else did.
HEARTBEAT_s = 10.0
_last_line = [time.perf_counter()]


def _on_terminal() -> bool:
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty())


def log(line: str) -> None:
    """One line on stderr (progress and notes; stdout stays for results)."""
    sys.stderr.write(line + "\n")
    sys.stderr.flush()
    _last_line[0] = time.perf_counter()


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
        now = time.perf_counter()
        if done % every == 0 or done == total or now - _last_line[0] >= HEARTBEAT_s:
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


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.1f} min"


class PartTimes(dict):
    """Wall times of a run's parts, ``{"regions_s": 3.2, ...}``; storing one reports it on stderr
    (when ``enabled``), a line per finished part.

    Without ``parts``: ``PREFIX: regions done in 3.2 s``. With ``parts`` (the keys the run will
    store, in order): ``PREFIX: part 1/11 regions done in 3.2 s; 3 s elapsed, about 2.1 min left``
    (module docstring), and a heartbeat thread reports the running part every `HEARTBEAT_s` of
    silence until `close` (or the last part). ``previous``: an earlier run's times, the weights of
    the estimate.
    """

    def __init__(self, prefix: str, enabled: bool = True, *, parts: list[str] | None = None,
                 previous: dict | None = None, heartbeat_s: float = HEARTBEAT_s) -> None:
        super().__init__()
        self.prefix, self.enabled = prefix, enabled
        self.parts = list(parts or [])
        previous = previous or {}
        known = [float(previous[p]) for p in self.parts if isinstance(previous.get(p), (int, float))]
        fallback = sum(known) / len(known) if known else 1.0
        self.weights = {p: max(float(previous[p]), 1e-3) if isinstance(previous.get(p), (int, float)) else fallback
                        for p in self.parts}
        self.started = time.perf_counter()
        self.part_started = self.started
        self._stop = threading.Event()
        self._thread = None
        if enabled and self.parts:
            self._thread = threading.Thread(target=self._heartbeat, args=(heartbeat_s,), daemon=True)
            self._thread.start()

    def _name(self, key: str) -> str:
        return key.removesuffix("_s").replace("_", " ")

    def left_s(self) -> float | None:
        """The estimated time left (s), from the parts done and the weights; None before the first."""
        done = [p for p in self.parts if p in self]
        if not done:
            return None
        remaining = sum(self.weights[p] for p in self.parts if p not in self)
        rate = (self.part_started - self.started) / sum(self.weights[p] for p in done)  # s per unit of weight
        return max(0.0, rate * remaining - (time.perf_counter() - self.part_started))

    def _progress(self) -> str:
        elapsed = time.perf_counter() - self.started
        left = self.left_s()
        return f"{_duration(elapsed)} elapsed" + ("" if left is None else f", about {_duration(left)} left")

    def _heartbeat(self, period_s: float) -> None:
        while not self._stop.wait(min(1.0, period_s)):
            now = time.perf_counter()
            if now - _last_line[0] < period_s:
                continue
            running = next((k for k, p in enumerate(self.parts) if p not in self), None)
            if running is None:
                return
            log(f"{self.prefix}: part {running + 1}/{len(self.parts)} {self._name(self.parts[running])} working, "
                f"{_duration(now - self.part_started)} in it; {self._progress()}")

    def close(self) -> None:
        """Stops the heartbeat (the run ended, or failed)."""
        self._stop.set()

    def __setitem__(self, key: str, seconds: float) -> None:
        super().__setitem__(key, seconds)
        self.part_started = time.perf_counter()
        if all(p in self for p in self.parts):
            self.close()
        if not self.enabled:
            return
        if key in self.parts:
            log(f"{self.prefix}: part {self.parts.index(key) + 1}/{len(self.parts)} {self._name(key)} done in "
                f"{seconds:.1f} s; {self._progress()}")
        else:
            log(f"{self.prefix}: {self._name(key)} done in {seconds:.1f} s")
