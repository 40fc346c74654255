"""One seam for every sweep: plain-data tasks, run on a local process pool or a Dask cluster.

A sweep (a placement map, the reduction check, a design multi-start) is many
independent solves. Each is a `Task`: a key, the finger as plain data
(`FingerRecord`: the model URL, a digest of its files and the kinetostatic
parameters; a hand's `HandRecord`: its URL and digest) and a payload of plain data (a placement, friction settings, a
start point). A module-level function ``function(finger, payload)`` computes one
task's result. Pydrake plants and programs do not pickle, so nothing of Drake
travels: each worker process rebuilds the `Finger` from its record once and keeps
it (`worker_finger`), and a task function builds whatever Drake objects it
needs where it runs, keeping what it can reuse in `worker_cache` (the Coulomb
closing's diagram, whose cylinder is moved from cell to cell).

Engines (`open_executor`):

* `LocalPool` (the default, no service to start): a process pool of ``workers``
  processes on this machine (one: in this process). A pool that breaks because
  a worker died is restarted for the tasks it had not finished.
* `DaskExecutor`: a ``dask.distributed`` cluster, ``Client(address)``, or
  ``local:N`` for a ``LocalCluster`` of N single-threaded worker processes started
  for one run. Tasks go out with ``client.map(..., retries=)`` and come back through
  ``as_completed``; Dask reschedules the tasks of a worker that dies. Dask is an
  optional dependency (``pip install 'drake-hand[dask]'``).

Results stream back as they complete, each with its task key
(`Executor.run`). Only the client writes: `resumable_run` appends every result
to a JSON-lines `PartialFile` whose first line is a header of what the results
depend on, so an interrupted run resumes where it stopped, and since results are
stored by key, a resumed or retried run never counts a task twice.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import hashlib
import json
import os
import signal
import socket
import uuid
from collections.abc import Callable, Hashable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import numpy as np

from drake_hand.errors import DrakeHandError, InputError, ModelError, SolverError
from drake_hand.physics.model.finger import Finger, companion_path, resolve_model_path
from drake_hand.physics.model.hand import Hand, load_hand
from drake_hand.studies.progress import log, track

# Seconds to reach a Dask scheduler before giving up (a wrong address fails fast, not a hang).
CONNECT_TIMEOUT_s = 3.0
# Seconds to wait for the first worker of a scheduler that has none yet.
WORKER_TIMEOUT_s = 30.0
# Times a task runs again after an exception other than a DrakeHandError (Dask's ``retries=``),
# and times the local pool is restarted after a worker process died.
RETRIES = 2
LOCAL_SCHEDULER = "local"

# -- tasks: plain data ----------------------------------------------------------------------------


def _plain(value):
    """numpy arrays and tuples as lists (JSON's types)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


@functools.lru_cache(maxsize=16)
def model_digest(model: str) -> str:
    """SHA-256 of a model's SDF and companion YAML as this process finds them."""
    sdf = resolve_model_path(model)
    companion = companion_path(sdf)
    digest = hashlib.sha256()
    for path in (sdf, companion):
        digest.update(path.read_bytes() if path.is_file() else b"")
    return digest.hexdigest()


def _check_same_model(model: str, digest: str) -> None:
    """Refuses to work on a worker whose model files differ from the client's (their digests)."""
    try:
        here = model_digest(model)
    except DrakeHandError as error:
        raise ModelError(f"on worker {socket.gethostname()}: {error}") from None
    if here != digest:
        raise ModelError(f"on worker {socket.gethostname()}: the model {model} differs from the "
                         "client's; give every worker the same models/ folder (DRAKE_HAND_MODELS)")


@dataclasses.dataclass(frozen=True)
class FingerRecord:
    """A `Finger` as plain data: its model URL (None for a synthetic chain), the digest of the
    model's files, and every parameter (JSON types). ``key`` names it in a worker's cache."""

    model: str | None
    digest: str | None
    parameters: dict
    key: str

    @classmethod
    def of(cls, finger: Finger) -> FingerRecord:
        parameters = {field.name: _plain(getattr(finger, field.name)) for field in dataclasses.fields(Finger)}
        digest = model_digest(finger.model) if finger.model is not None else None
        text = json.dumps({"model": finger.model, "digest": digest, "parameters": parameters}, sort_keys=True)
        return cls(finger.model, digest, parameters, hashlib.sha256(text.encode()).hexdigest())

    def build(self) -> Finger:
        """The finger, after checking that this process has the same model files as the client."""
        if self.model is not None:
            _check_same_model(self.model, self.digest)
        fields = dict(self.parameters)
        fields["phalanges"] = {name: tuple(links) for name, links in fields["phalanges"].items()}
        for name in ("joint_names", "link_names"):
            fields[name] = tuple(fields[name])
        if fields.get("palm_box_m") is not None:
            fields["palm_box_m"] = tuple(tuple(pair) for pair in fields["palm_box_m"])
        return Finger(**fields)


@dataclasses.dataclass(frozen=True)
class HandRecord:
    """A hand model as plain data: its URL and the digest of its files (the hand's parameters all
    live in them). ``key`` names it in a worker's cache."""

    model: str
    digest: str
    key: str

    @classmethod
    def of(cls, hand: Hand) -> HandRecord:
        digest = model_digest(hand.model)
        return cls(hand.model, digest, hashlib.sha256(f"hand {hand.model} {digest}".encode()).hexdigest())

    def build(self) -> Hand:
        """The `Hand`, after checking that this process has the same model files as the client."""
        _check_same_model(self.model, self.digest)
        return load_hand(self.model)


def record_of(model: Finger | Hand) -> FingerRecord | HandRecord:
    """The plain-data record of a finger or a hand."""
    return HandRecord.of(model) if isinstance(model, Hand) else FingerRecord.of(model)


@dataclasses.dataclass(frozen=True)
class Task:
    """One solve: its key (a JSON-able value, unique in its sweep), the finger (or hand) as a record,
    and a payload of plain data."""

    key: Hashable
    finger: FingerRecord | HandRecord
    payload: Any


_CACHE: dict[Hashable, Any] = {}


def worker_cache(key: Hashable, build: Callable[[], Any]) -> Any:
    """``build()`` once per process and ``key``, then the same object for every later task there
    (a finger, a solver's diagram and program: what must not be rebuilt per task, nor pickled)."""
    if key not in _CACHE:
        _CACHE[key] = build()
    return _CACHE[key]


def clear_worker_cache() -> None:
    """Forgets what `worker_cache` kept in this process (the next task builds afresh)."""
    _CACHE.clear()


def worker_finger(record: FingerRecord | HandRecord) -> Finger | Hand:
    """The finger (or hand) of ``record``, built once per process."""
    return worker_cache(("finger", record.key), record.build)


def _execute(function: Callable, task: Task) -> tuple[Hashable, Any, DrakeHandError | None]:
    """Runs one task where it lands: (key, result, None), or (key, None, error) for a DrakeHandError
    (a deterministic failure, reported to the client rather than retried)."""
    try:
        return task.key, function(worker_finger(task.finger), task.payload), None
    except DrakeHandError as error:
        return task.key, None, error


# -- engines --------------------------------------------------------------------------------------


class Executor:
    """Runs tasks somewhere and yields ``(key, result)`` as each completes (in any order)."""

    name = "executor"

    def run(self, function: Callable, tasks: Sequence[Task], *, description: str = "", unit: str = "task",
            progress: bool = True) -> Iterator[tuple[Hashable, Any]]:
        if not tasks:
            return
        outcomes = self._outcomes(function, list(tasks))
        try:
            for key, result, error in track(outcomes, total=len(tasks), description=description, unit=unit,
                                            enabled=progress):
                if error is not None:
                    raise error
                yield key, result
        finally:
            outcomes.close()  # stops the workers when the caller stops early or a task failed

    def _outcomes(self, function: Callable, tasks: list[Task]) -> Iterator[tuple]:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _ignore_interrupt() -> None:
    """Pool workers leave Ctrl-C to the client, which stops them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalPool(Executor):
    """Processes on this machine (``workers``, default every core); one worker runs in this process.

    The processes persist from one `run` to the next until `close` (or the end of a ``with``), so what a
    task keeps in `worker_cache` (a built plant, a solver) serves the later runs' tasks too.
    """

    def __init__(self, workers: int | None = None, *, retries: int = RETRIES) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise InputError(f"--workers must be an integer >= 1, got {workers!r}")
        self.workers = workers or os.cpu_count() or 1
        self.retries = retries
        self.name = f"local pool of {self.workers} process{'es' if self.workers > 1 else ''}"
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None

    def _stop(self, wait: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        pool.shutdown(wait=wait, cancel_futures=True)
        if not wait:
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                process.terminate()

    def _outcomes(self, function: Callable, tasks: list[Task]) -> Iterator[tuple]:
        if self.workers == 1 or (len(tasks) == 1 and self._pool is None):
            for task in tasks:
                yield _execute(function, task)
            return
        pending = {task.key: task for task in tasks}
        for attempt in range(self.retries + 1):
            if self._pool is None:
                self._pool = concurrent.futures.ProcessPoolExecutor(max_workers=self.workers,
                                                                    initializer=_ignore_interrupt)
            try:
                futures = [self._pool.submit(_execute, function, task) for task in pending.values()]
                for future in concurrent.futures.as_completed(futures):
                    outcome = future.result()
                    pending.pop(outcome[0], None)
                    yield outcome
                return
            except BrokenProcessPool:
                self._stop(wait=False)
                if attempt == self.retries:
                    raise SolverError(f"worker processes died {self.retries + 1} times with {len(pending)} tasks "
                                      "unfinished (out of memory?); run with fewer --workers") from None
            except BaseException:  # Ctrl-C, an error, or the caller stopped early: stop the workers now
                self._stop(wait=False)
                raise

    def close(self) -> None:
        self._stop(wait=True)


def _dask():
    try:
        import distributed
    except ImportError:
        raise InputError("--scheduler needs Dask: pip install 'drake-hand[dask]'") from None
    return distributed


class DaskExecutor(Executor):
    """A ``dask.distributed`` cluster: a scheduler ``address`` (``tcp://host:8786``), or ``local:N``
    for a `LocalCluster` of N single-threaded worker processes on loopback, started for this run."""

    def __init__(self, address: str, *, retries: int = RETRIES, connect_timeout_s: float = CONNECT_TIMEOUT_s,
                 worker_timeout_s: float = WORKER_TIMEOUT_s) -> None:
        distributed = _dask()
        self.address, self.retries, self.cluster = address, retries, None
        if address == LOCAL_SCHEDULER or address.startswith(LOCAL_SCHEDULER + ":"):
            count = address.partition(":")[2]
            if count and not (count.isdigit() and int(count) >= 1):
                raise InputError(f"--scheduler local:N needs N >= 1 worker processes, got {address!r}")
            workers = int(count) if count else os.cpu_count() or 1
            self.cluster = distributed.LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                                                    host="127.0.0.1", dashboard_address=":0")  # any free port
            self.client = distributed.Client(self.cluster)
            self.name = f"Dask LocalCluster of {workers} worker process{'es' if workers > 1 else ''}"
            return
        try:
            self.client = distributed.Client(address, timeout=connect_timeout_s)
        except (OSError, ValueError, TypeError) as error:
            reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            raise InputError(f"cannot reach the Dask scheduler at {address!r} ({reason}): start one with "
                             "'dask scheduler' and give its address, or use --scheduler local:N") from None
        try:
            self.client.wait_for_workers(1, timeout=worker_timeout_s)
        except (TimeoutError, OSError):
            self.client.close()
            raise InputError(f"the Dask scheduler at {address} has no worker after {worker_timeout_s:g} s: "
                             f"start some with 'dask worker {address}'") from None
        self.name = f"Dask scheduler {address}"

    def _outcomes(self, function: Callable, tasks: list[Task]) -> Iterator[tuple]:
        distributed = _dask()
        run = uuid.uuid4().hex[:8]
        futures = self.client.map(functools.partial(_execute, function), tasks, retries=self.retries,
                                  key=[f"drake-hand-{function.__name__}-{run}-{i}" for i in range(len(tasks))])
        try:
            for future in distributed.as_completed(futures):
                try:
                    yield future.result()
                except distributed.KilledWorker:
                    raise SolverError(f"a {function.__name__} task killed every worker it ran on (out of "
                                      "memory?); see the workers' logs") from None
        finally:
            self.client.cancel(futures)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def open_executor(*, workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The engine of ``--workers N`` (the local pool, the default) or ``--scheduler ADDRESS|local:N``."""
    if scheduler is not None and workers is not None:
        raise InputError("give --workers (the local pool) or --scheduler (Dask), not both")
    if scheduler is not None:
        return DaskExecutor(scheduler)
    return LocalPool(workers)


def run_all(executor: Executor | None, function: Callable, finger: Finger | Hand, payloads: Sequence, *,
            description: str = "", unit: str = "task", progress: bool = True) -> list:
    """``function(finger, payload)`` for every payload, on ``executor`` (default: the local pool),
    in the order of ``payloads``; ``finger`` may be a `Hand`."""
    record = record_of(finger)
    tasks = [Task(index, record, payload) for index, payload in enumerate(payloads)]
    engine = executor or LocalPool()
    try:
        results = dict(engine.run(function, tasks, description=description, unit=unit, progress=progress))
    finally:
        if executor is None:
            engine.close()
    return [results[index] for index in range(len(tasks))]


# -- the resumable partial file ------------------------------------------------------------------


def _key_from_json(value) -> Hashable:
    return tuple(_key_from_json(item) for item in value) if isinstance(value, list) else value


class PartialFile:
    """A JSON-lines file: ``{"header": ...}``, then ``{"key": ..., "result": ...}`` per finished task.

    A file whose header differs (another run's) is discarded; a line an interruption cut
    short is skipped; a key stored twice counts once.
    """

    def __init__(self, path: str | os.PathLike, header: dict) -> None:
        self.path = Path(path)
        self.header = json.loads(json.dumps(header))

    def load(self) -> dict[Hashable, dict]:
        if not self.path.exists():
            return {}
        lines = self.path.read_text().splitlines()
        try:
            same = json.loads(lines[0]).get("header") == self.header
        except (IndexError, json.JSONDecodeError, AttributeError):
            same = False
        if not same:
            self.path.unlink()
            return {}
        done = {}
        for line in lines[1:]:
            try:
                record = json.loads(line)
                done[_key_from_json(record["key"])] = record["result"]
            except (json.JSONDecodeError, TypeError, KeyError):
                continue  # a line an interruption cut short, or damaged
        return done

    def appender(self, fresh: bool):
        """An open stream positioned for new records (the header first when ``fresh``)."""
        stream = self.path.open("a")
        if fresh:
            stream.write(json.dumps({"header": self.header}) + "\n")
        elif self.path.stat().st_size and not self.path.read_text().endswith("\n"):
            stream.write("\n")  # after a line an interruption cut short
        stream.flush()
        return stream


def resumable_run(executor: Executor | None, function: Callable, tasks: Sequence[Task], partial: PartialFile, *,
                  encode: Callable[[Any], dict], decode: Callable[[dict], Any], description: str = "",
                  unit: str = "task", progress: bool = True) -> tuple[dict[Hashable, Any], int]:
    """Every task's result by key, and how many came from the partial file of an earlier run.

    Tasks already in ``partial`` are not run again; each new result is appended (``encode``d)
    as soon as it arrives, so an interruption loses at most the tasks then running.
    """
    stored = partial.load()
    fresh = not partial.path.exists()
    done = {key: decode(record) for key, record in stored.items()}
    resumed = sum(task.key in done for task in tasks)
    todo = [task for task in tasks if task.key not in done]
    if resumed and progress:
        log(f"{description}: resuming, {resumed} of {len(tasks)} {unit}s done in {partial.path}")
    if todo:
        with partial.appender(fresh) as stream:
            for key, result in (executor or LocalPool()).run(function, todo, description=description, unit=unit,
                                                             progress=progress):
                if key in done:
                    continue  # a task that ran twice (retried) counts once
                done[key] = result
                stream.write(json.dumps({"key": _plain(key), "result": encode(result)}) + "\n")
                stream.flush()
    return done, resumed
