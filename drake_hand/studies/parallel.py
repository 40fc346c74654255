"""Running many independent solves on every core, with a progress bar.

Worker processes are started once with the `Finger` they need (held in
`worker_finger`), then map a function over tasks; results come back in task
order as they finish, so a caller can store each one (resumable studies).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from drake_hand.physics.model import Finger

_FINGER: Finger | None = None


def _start(finger: Finger) -> None:
    global _FINGER
    _FINGER = finger


def worker_finger() -> Finger:
    """The finger of this worker process."""
    if _FINGER is None:
        raise RuntimeError("worker_finger() is only available inside parallel_map")
    return _FINGER


# Progress bars: tqdm disable=None shows them on a terminal and stays quiet in logs (CI, pipes).


def parallel_map(function: Callable, tasks: list, finger: Finger, *, workers: int | None = None,
                 description: str = "", progress: bool = True) -> Iterator:
    """``function(task)`` for every task, on ``workers`` processes (default: every core)."""
    count = workers or os.cpu_count() or 1
    if count == 1 or len(tasks) <= 1:
        _start(finger)
        results: Iterable = map(function, tasks)
        yield from tqdm(results, total=len(tasks), desc=description, disable=None if progress else True)
        return
    with ProcessPoolExecutor(max_workers=count, initializer=_start, initargs=(finger,)) as pool:
        yield from tqdm(pool.map(function, tasks, chunksize=1), total=len(tasks), desc=description,
                        disable=None if progress else True)
