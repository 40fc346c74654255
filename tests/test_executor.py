"""The executor seam: the local pool and a Dask LocalCluster on loopback give the same maps; a killed
worker's tasks run again; an interrupted map resumes; an unreachable scheduler is one line, status 2."""

import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_hand.cli import main
from drake_hand.errors import InputError, ModelError
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.executor import DaskExecutor, FingerRecord, LocalPool, open_executor, run_all
from drake_hand.studies.placement import box_grid, placement_map

distributed = pytest.importorskip("distributed")

DIAMETER_m = 0.06
GRID_POINTS = 3  # 3 x 3 centres over the default placement box: small, a few seconds on 2 cores


@pytest.fixture(scope="module")
def grid(finger):
    return box_grid(finger, DIAMETER_m, None, GRID_POINTS)


@pytest.fixture(scope="module")
def reference(finger, grid, tmp_path_factory):
    """The map computed in this process, one point after the other (no pool, no cluster)."""
    return placement_map(finger, grid, 5.0, tmp_path_factory.mktemp("serial"), executor=LocalPool(1),
                         progress=False)


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 single-threaded worker processes on loopback."""
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None) as local:
        yield local


def test_serial_map_agrees_with_the_solver(finger, grid, reference):
    """The reference itself: each point is what the equilibrium solver says at that centre."""
    assert len(reference) == GRID_POINTS**2
    for point in reference[::4]:
        direct = solve_equilibrium(finger, [Cylinder(DIAMETER_m, point.center_m)], 5.0)
        assert point.contacts == direct.contact_links
        assert point.forces_N == tuple(direct.forces_by_link().values())


def test_pool_and_dask_maps_are_identical(finger, grid, reference, cluster, tmp_path):
    pool = placement_map(finger, grid, 5.0, tmp_path / "pool", executor=LocalPool(2), progress=False)
    with DaskExecutor(cluster.scheduler_address) as executor:
        dask = placement_map(finger, grid, 5.0, tmp_path / "dask", executor=executor, progress=False)
    # Identical, not close: the same deterministic solve, wherever it ran.
    assert pool == reference and dask == reference
    saved = json.loads((tmp_path / "dask" / "placement_D60mm.json").read_text())  # no friction: no suffix
    assert [cell["center_m"] for cell in saved["cells"]] == [list(p.center_m) for p in reference]
    assert not list((tmp_path / "dask").glob("*.partial.jsonl"))


def test_coulomb_map_on_dask_is_identical(finger, grid, cluster, tmp_path):
    """The Coulomb closing keeps one diagram per worker and moves the cylinder from cell to cell: the cells
    a worker happened to solve before do not change a cell's result."""
    serial = placement_map(finger, grid, 5.0, tmp_path / "serial", mu=0.5, executor=LocalPool(1), progress=False)
    with DaskExecutor(cluster.scheduler_address) as executor:
        dask = placement_map(finger, grid, 5.0, tmp_path / "dask", mu=0.5, executor=executor, progress=False)
    assert dask == serial
    assert any(len(point.contacts) >= 1 for point in serial)  # the map touches the cylinder somewhere


class _KillingExecutor(DaskExecutor):
    """A Dask executor that kills (SIGKILL) a worker busy with a task once the first result is in."""

    killed: list

    def run(self, *args, **kwargs):
        self.killed = []
        for index, outcome in enumerate(super().run(*args, **kwargs)):
            if index == 0:
                busy = [address for address, keys in self.client.processing().items() if keys]
                pids = self.client.run(os.getpid, workers=busy[:1])
                for address, pid in pids.items():
                    os.kill(pid, signal.SIGKILL)
                    self.killed.append((address, len(self.client.processing()[address])))
            yield outcome


def test_killed_worker_tasks_run_again(finger, grid, reference, cluster, tmp_path):
    with _KillingExecutor(cluster.scheduler_address) as executor:
        points = placement_map(finger, grid, 5.0, tmp_path, executor=executor, progress=False)
    assert executor.killed and executor.killed[0][1] >= 1  # a worker died while it held a task
    assert points == reference  # complete, and identical to the run without a death


def _die_once(finger, payload):
    """Squares the value; the first task of value 0 kills its worker process instead."""
    flag, value = payload
    if value == 0 and not os.path.exists(flag):
        open(flag, "w").close()
        os._exit(1)
    return value * value


def test_local_pool_reruns_the_tasks_of_a_dead_worker(finger, tmp_path):
    flag = str(tmp_path / "died")
    results = run_all(LocalPool(2), _die_once, finger, [(flag, value) for value in range(6)], progress=False)
    assert os.path.exists(flag)  # a worker did die
    assert results == [value * value for value in range(6)]  # every task done once the pool restarted


def _refuse(finger, payload):
    raise InputError(f"task {payload} refused")


def test_a_task_error_reaches_the_caller_as_itself(finger, cluster):
    """A drake-hand error in a task is the caller's one-line error, on either engine (not retried)."""
    with pytest.raises(InputError, match="refused"):
        run_all(LocalPool(2), _refuse, finger, [1, 2, 3], progress=False)
    with DaskExecutor(cluster.scheduler_address) as executor, pytest.raises(InputError, match="refused"):
        run_all(executor, _refuse, finger, [1, 2, 3], progress=False)


class _InterruptedDask(DaskExecutor):
    """Ctrl-C after two results have come back."""

    def run(self, *args, **kwargs):
        for index, outcome in enumerate(super().run(*args, **kwargs)):
            yield outcome
            if index == 1:
                raise KeyboardInterrupt


class _RecordingPool(LocalPool):
    """The local pool, remembering the keys of the tasks it was given."""

    def run(self, function, tasks, **kwargs):
        self.keys = [task.key for task in tasks]
        return super().run(function, tasks, **kwargs)


def test_interrupted_map_resumes_without_counting_twice(finger, grid, reference, cluster, tmp_path):
    with _InterruptedDask(cluster.scheduler_address) as executor, pytest.raises(KeyboardInterrupt):
        placement_map(finger, grid, 5.0, tmp_path, executor=executor, progress=False)
    partial = tmp_path / "placement_D60mm.partial.jsonl"
    lines = partial.read_text().splitlines()
    assert len(lines) == 3  # the header and the two finished points
    stored = {tuple(json.loads(line)["key"]) for line in lines[1:]}
    resumed = _RecordingPool(1)
    points = placement_map(finger, grid, 5.0, tmp_path, executor=resumed, progress=False)
    assert set(resumed.keys) == {(p.x_m, p.height_m) for p in reference} - stored  # only the missing ones ran
    assert len(resumed.keys) == GRID_POINTS**2 - 2
    assert points == reference and not partial.exists()


def test_ctrl_c_on_the_command_leaves_a_partial_file_the_next_run_resumes(finger, grid, reference, tmp_path):
    out = tmp_path / "map"
    command = [sys.executable, "-m", "drake_hand.cli", "placement", "--diameter", str(DIAMETER_m),
               "--grid", str(GRID_POINTS), "--out", str(out), "--workers", "2"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    partial = out / "placement_D60mm.partial.jsonl"
    for _ in range(600):  # until the first point is stored (at most a minute), then Ctrl-C
        if partial.exists() and len(partial.read_text().splitlines()) >= 2 or process.poll() is not None:
            break
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    if process.returncode == 0:
        pytest.skip("the map finished before the interruption arrived")
    assert process.returncode == 130
    assert stderr.strip().splitlines()[-1].startswith("drake-hand: interrupted")
    assert "Traceback" not in stderr
    kept = len(partial.read_text().splitlines()) - 1
    assert kept >= 1
    assert main(["placement", "--diameter", str(DIAMETER_m), "--grid", str(GRID_POINTS), "--out", str(out),
                 "--workers", "1"]) == 0
    saved = json.loads((out / "placement_D60mm.json").read_text())
    assert [(tuple(c["contacts"]), tuple(c["forces_N"])) for c in saved["cells"]] == \
        [(p.contacts, p.forces_N) for p in reference]
    assert not partial.exists()


def _free_loopback_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_unreachable_scheduler_is_one_line_status_2(tmp_path, capsys):
    address = f"tcp://127.0.0.1:{_free_loopback_port()}"  # nothing listens there
    status = main(["placement", "--diameter", str(DIAMETER_m), "--grid", "2", "--out", str(tmp_path),
                   "--scheduler", address])
    captured = capsys.readouterr()
    assert status == 2 and captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "cannot reach the Dask scheduler" in lines[0] and address in lines[0]
    assert not list(tmp_path.glob("*.json*"))  # no work started, nothing written


def test_engine_options_are_checked():
    with pytest.raises(InputError, match="not both"):
        open_executor(workers=2, scheduler="local:2")
    with pytest.raises(InputError, match="N >= 1"):
        open_executor(scheduler="local:0")
    with pytest.raises(InputError, match="workers"):
        open_executor(workers=0)


def test_finger_record_rebuilds_the_finger(finger):
    """Plain data in, the same finger out: every parameter, for the model's finger and a changed one."""
    stiff = dataclasses.replace(finger, stiffness_Nm_per_rad=2 * finger.stiffness_Nm_per_rad)
    for original in (finger, stiff):
        record = FingerRecord.of(original)
        json.dumps(record.parameters)  # JSON types only: nothing of Drake, no numpy
        rebuilt = record.build()
        for field in dataclasses.fields(Finger):
            np.testing.assert_array_equal(np.asarray(getattr(rebuilt, field.name), dtype=object),
                                          np.asarray(getattr(original, field.name), dtype=object))
    assert FingerRecord.of(finger).key != FingerRecord.of(stiff).key
    # A worker whose model files differ from the client's refuses the task.
    other = dataclasses.replace(FingerRecord.of(finger), digest="0" * 64)
    with pytest.raises(ModelError, match="DRAKE_HAND_MODELS"):
        other.build()


def test_design_multistart_on_dask_is_identical(finger, cluster):
    from drake_hand.optimization.design import design_finger

    settings = dict(starts=2, resolution=11, final_resolution=21, max_evaluations=20, progress=False)
    local = design_finger(finger, executor=LocalPool(1), **settings)
    with DaskExecutor(cluster.scheduler_address) as executor:
        dask = design_finger(finger, executor=executor, **settings)
    assert dask.as_dict() == local.as_dict()


def test_random_vs_planned_on_dask_is_identical(finger, cluster):
    """The experiments' Fig. 8 closings (random and planned placements) on the seam."""
    from drake_hand.article import RECOMMENDED_SET
    from drake_hand.studies.experiments import PlannedPlacement, random_placements, random_vs_planned

    plan = PlannedPlacement(DIAMETER_m, RECOMMENDED_SET, False, random_placements(finger, DIAMETER_m, 1, seed=5)[0],
                            message="a stand-in plan")
    local = random_vs_planned(finger, [plan], count=2, seed=3, executor=LocalPool(1), progress=False)
    with DaskExecutor(cluster.scheduler_address) as executor:
        dask = random_vs_planned(finger, [plan], count=2, seed=3, executor=executor, progress=False)
    assert dask == local and len(local[0].random) == 2 and local[0].planned_outcome is not None


@pytest.mark.slow
def test_quick_study_on_dask_matches_the_local_pool(tmp_path):
    """The whole quick study with --scheduler local:2 and with the local pool: the same data files."""
    for name, engine in (("pool", ["--workers", "2"]), ("dask", ["--scheduler", "local:2"])):
        assert main(["study", "--quick", "--out", str(tmp_path / name), *engine]) == 0
    for data in ("reduction_check.json", "placement_D60mm.json", "placement_D84mm.json", "design.json"):
        assert json.loads((tmp_path / "pool" / data).read_text()) == json.loads((tmp_path / "dask" / data).read_text())
