"""Benchmark of drake-hand: every speed figure of the project, measured in one run.

Everything single-process is measured on one core (BLAS threads pinned to 1), so the printed
ratios compare like with like. The default run measures:

* the closed form's throughput against a per-configuration loop (aim: >= 1e6 configurations/s
  and >= 50x the loop) and one Drake statics solve (aim: <= 2 ms);
* the median equilibrium solve (closing from the open finger, T = 5 N) and the simulation's wall
  time per simulated second;
* the 32 regions (8 sets x 2 tensions x 2 reductions) of one 201 x 201 plane (aim: about a
  second) and of both default planes;
* one quasi-static frictional closing to 5 N (mu = 0.5, the 84 mm cylinder reaching {3, 7}),
  wall and CPU time (the CPU time is what the closing costs when other processes share the
  core), and a small placement map with friction;
* the converged closing against a fixed ramp of 40 increments and the closing by 40 programs,
  with their errors against it, and the hand's quasi-static grasp (``--closing`` measures only
  these, in seconds);
* the same placement map (D = 60 mm, fixed friction) serially, on the local pool of 2 processes
  and on a Dask LocalCluster of 1 and of 2 workers (clusters started and warmed before the clock
  starts): the speed-up with 2 workers, and the per-task overhead of each engine from tasks that
  do nothing (the pool's includes starting its processes); these use both cores;
* one hand grasp (60 mm cylinder, fixed and free), quasi-static and simulated in SAP to rest,
  each with its set-up (aim: under 5 s each on one core).

``--fem`` measures instead (only) the FEM runs at their default resolution: the wall time of one
``fem segment`` bending (the proximal segment, a tip force in 6 levels, 4 elements through the
thickness) and of one ``fem closing`` (60 mm cylinder, T = 5 N, 2 elements), with their
nodes and tetrahedra counts (minutes).
``--envelope`` measures instead (only) the hand's envelope plans: one plan per object (its default
design and budget, on the local pool of 2 processes), and a batch of 50 perturbed placements
(5 mm, 5 deg) of the 60 mm cylinder's plan on the local pool of 2 and on a Dask LocalCluster of 2
workers (minutes).
"""

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from drake_hand.errors import DrakeHandError  # noqa: E402
from drake_hand.physics.geometry.objects import Cylinder  # noqa: E402
from drake_hand.physics.model.finger import load_finger  # noqa: E402
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver  # noqa: E402
from drake_hand.physics.simulation.sap import simulate  # noqa: E402
from drake_hand.physics.statics.closed_form import applied_torques, contact_forces, contact_jacobian  # noqa: E402
from drake_hand.physics.statics.drake_statics import DrakeStatics  # noqa: E402
from drake_hand.physics.statics.equilibrium import solve_equilibrium  # noqa: E402
from drake_hand.studies.executor import DaskExecutor, FingerRecord, LocalPool, Task  # noqa: E402
from drake_hand.studies.friction import SWEEP_STEPS  # noqa: E402
from drake_hand.studies.placement import box_grid, placement_map  # noqa: E402
from drake_hand.studies.regions import all_regions  # noqa: E402

# Cylinders of the solvers' agreement tests: 1, 2 and 3 contacts.
PLACEMENTS = [Cylinder(0.04, (0.02, 0.032)), Cylinder(0.084, (0.02, 0.05)), Cylinder(0.06, (0.03, 0.0345))]

ALL_LINKS = tuple(range(1, 8))


def best_rate(function, count: int, repeats: int) -> float:
    """Largest items per second over ``repeats`` timed calls of ``function``."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return count / best


def quasistatic_timings(finger, repeats: int, map_side: int) -> dict:
    """One frictional closing (solver built once): converged by default, and the 40-step ramp of
    the sweeps with its error against the converged one; a map_side^2 placement map with friction."""
    timings = closing_timings(repeats)
    return {**timings, **placement_map_timings(finger, map_side)}


def _largest_difference(first, second) -> tuple[float, float]:
    """Largest difference of a contact's (f_n, f_t) between two finger closings, and the first's largest force."""
    reference = {c.link: np.array([c.normal_force_N, c.tangential_force_N]) for c in first.contacts}
    other = {c.link: np.array([c.normal_force_N, c.tangential_force_N]) for c in second.contacts}
    error = max(float(np.linalg.norm(reference.get(k, np.zeros(2)) - other.get(k, np.zeros(2))))
                for k in {*reference, *other})
    return error, max(float(np.linalg.norm(v)) for v in reference.values())


def closing_timings(repeats: int) -> dict:
    """The benchmark closing (mu 0.5, the 84 mm cylinder reaching {3, 7}, to 5 N; solver built once),
    median wall and CPU time of ``repeats``: converged by default (exact steps between events, two
    runs compared), a fixed ramp of the sweeps' 40 increments, and the programs' closing of 40 steps
    (a convex program and its exact correction per step, ``events=False``), each 40-step closing's
    error against the converged one, and the converged closing's wall time over each 40-step one's."""

    def timed(parameters):
        solver = QuasistaticSolver([PLACEMENTS[1]], parameters)
        solver.close(5.0)  # warm-up
        wall, cpu = [], []
        for _ in range(repeats):
            start_wall, start_cpu = time.perf_counter(), time.process_time()
            result = solver.close(5.0)
            wall.append(time.perf_counter() - start_wall)
            cpu.append(time.process_time() - start_cpu)
        return result, 1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu))

    converged, converged_ms, converged_cpu_ms = timed(QuasistaticParameters(mu=0.5))
    fixed, fixed_ms, fixed_cpu_ms = timed(QuasistaticParameters(mu=0.5, steps=SWEEP_STEPS, tolerance=None))
    programs, programs_ms, programs_cpu_ms = timed(QuasistaticParameters(mu=0.5, steps=SWEEP_STEPS, tolerance=None,
                                                                         events=False))
    error, largest = _largest_difference(converged, fixed)
    programs_error, _ = _largest_difference(converged, programs)
    return {
        "quasistatic_closing_ms": converged_ms,
        "quasistatic_closing_cpu_ms": converged_cpu_ms,
        "quasistatic_closing_programs": converged.programs,
        "quasistatic_closing_steps": converged.steps,
        "quasistatic_closing_exact_steps": len(converged.history),
        "quasistatic_closing_converged": converged.converged,
        "quasistatic_closing_error_estimate_N": converged.error_estimate_N,
        "quasistatic_closing_contacts": list(converged.contact_links),
        "quasistatic_closing_40_steps_ms": fixed_ms,
        "quasistatic_closing_40_steps_cpu_ms": fixed_cpu_ms,
        "quasistatic_closing_40_steps_programs": fixed.programs,
        "quasistatic_closing_40_steps_error_N": error,
        "quasistatic_closing_40_steps_error_fraction": error / largest,
        "quasistatic_closing_40_programs_ms": programs_ms,
        "quasistatic_closing_40_programs_cpu_ms": programs_cpu_ms,
        "quasistatic_closing_40_programs_programs": programs.programs,
        "quasistatic_closing_40_programs_error_fraction": programs_error / largest,
        "quasistatic_closing_ratio_to_40_steps": converged_ms / fixed_ms,
        "quasistatic_closing_ratio_to_40_programs": converged_ms / programs_ms,
    }


def placement_map_timings(finger, map_side: int) -> dict:
    """A map_side^2 placement map with friction on one core (40 increments per closing, unrefined)."""
    # A small map on one core: one solver, the cylinder moved to each placement and closed on.
    diameter = 0.06
    lift = float(np.max(finger.contact_surface_offset_m)) + 0.5 * diameter
    start_map, failed = time.perf_counter(), 0
    mapper = QuasistaticSolver([Cylinder(diameter, (0.03, lift + 0.01))],
                               QuasistaticParameters(mu=0.5, steps=SWEEP_STEPS, tolerance=None))
    for x in np.linspace(-0.01, 0.07, map_side):
        for height in np.linspace(0.0005, 0.0205, map_side):
            try:
                mapper.move_objects([Cylinder(diameter, (float(x), lift + float(height)))])
                mapper.close(5.0)
            except DrakeHandError:
                failed += 1  # a placement the closing reports as an error still counts its time
    map_time = time.perf_counter() - start_map
    return {
        f"quasistatic_placement_map_{map_side}x{map_side}_s": map_time,
        "quasistatic_placement_point_ms": 1e3 * map_time / map_side**2,
        "quasistatic_placement_map_errors": failed,
    }


def _nothing(finger, payload):
    """A task that does nothing: what is left of its time is the engine's."""
    return payload


def executor_timings(finger, side: int, empty_tasks: int, repeats: int) -> dict:
    """One side x side placement map on every engine, and the engines' per-task overhead.

    The machine is shared, so each figure is the best of ``repeats`` runs, the engines taking
    turns (a burst of other work then slows one run of each, not every run of one engine)."""
    grid = box_grid(finger, 0.06, None, side)
    record = FingerRecord.of(finger)
    empty = [Task(index, record, index) for index in range(empty_tasks)]

    def timed_map(executor) -> float:
        with tempfile.TemporaryDirectory() as folder:
            started = time.perf_counter()
            placement_map(finger, grid, 5.0, folder, executor=executor, progress=False)
            return time.perf_counter() - started

    def per_task_ms(executor) -> float:
        started = time.perf_counter()
        for _ in executor.run(_nothing, empty, progress=False):
            pass
        return 1e3 * (time.perf_counter() - started) / empty_tasks

    times: dict[str, float] = {}

    def keep_best(name: str, value: float) -> None:
        times[name] = min(times.get(name, np.inf), value)

    started = time.perf_counter()
    with DaskExecutor("local:1") as dask_1, DaskExecutor("local:2") as dask_2:
        cluster_start = (time.perf_counter() - started) / 2
        for dask in (dask_1, dask_2):  # warm: imports done and the finger built before the clock starts
            dask.client.run(__import__, "drake_hand.studies.placement")
            per_task_ms(dask)
        for _ in range(repeats):
            keep_best("serial", timed_map(LocalPool(1)))
            keep_best("pool_2", timed_map(LocalPool(2)))
            keep_best("dask_1", timed_map(dask_1))
            keep_best("dask_2", timed_map(dask_2))
            keep_best("empty_pool_2", per_task_ms(LocalPool(2)))
            keep_best("empty_dask_2", per_task_ms(dask_2))
    pool_ms, dask_ms = times.pop("empty_pool_2"), times.pop("empty_dask_2")
    cells = side * side
    return {
        "executor_map_cells": cells,
        **{f"executor_map_{name}_s": value for name, value in times.items()},
        "executor_dask_speedup_2_workers": times["dask_1"] / times["dask_2"],
        "executor_pool_speedup_2_workers": times["serial"] / times["pool_2"],
        "executor_dask_2_over_pool_2": times["dask_2"] / times["pool_2"],
        "executor_empty_task_pool_2_ms": pool_ms,
        "executor_empty_task_dask_2_ms": dask_ms,
        "executor_dask_overhead_per_task_ms": dask_ms - pool_ms,
        "executor_dask_local_cluster_start_s": cluster_start,
        "executor_load_average_1min": os.getloadavg()[0],  # other processes on the 2 cores during the run
    }


def hand_timings(repeats: int) -> dict:
    """One hand grasp of the default 60 mm cylinder at the default tension, fixed and free,
    quasi-static (building the solver included) and simulated in SAP to rest (building the diagram
    included; the free object closed on, released and held, "held" as in the study); the median of
    ``repeats`` (aim: under 5 s each on one core)."""
    from drake_hand.physics.model.hand import load_hand
    from drake_hand.physics.quasistatic.hand import DEFAULT_GRASP_TENDON_N, HandGraspSolver, default_cylinder
    from drake_hand.physics.simulation.hand import simulate_hand_grasp

    cylinder = default_cylinder(load_hand(), 0.06)
    timings = {}
    for free in (False, True):
        label = "free" if free else "fixed"
        quasistatic, simulated, simulated_s = [], [], []
        for _ in range(repeats):
            start = time.perf_counter()
            HandGraspSolver(cylinder, free=free).grasp(DEFAULT_GRASP_TENDON_N)
            quasistatic.append(time.perf_counter() - start)
            start = time.perf_counter()
            result = simulate_hand_grasp(cylinder, DEFAULT_GRASP_TENDON_N, free=free)
            simulated.append(time.perf_counter() - start)
            simulated_s.append(result.sim_time_s)
        timings[f"hand_grasp_quasistatic_{label}_s"] = float(np.median(quasistatic))
        timings[f"hand_grasp_simulated_{label}_s"] = float(np.median(simulated))
        timings[f"hand_grasp_simulated_{label}_sim_time_s"] = float(np.median(simulated_s))
    return timings


def hand_closing_timings(repeats: int) -> dict:
    """The hand's quasi-static grasp of the default 60 mm cylinder at the default tension (solver
    built each time, as `hand grasp` does), median wall time: fixed and free with the hand's default
    (exact steps between events, refined to 1 %), and with the searches' surrogate (one ramp of
    corrected programs, not refined)."""
    from drake_hand.physics.model.hand import load_hand
    from drake_hand.physics.quasistatic.hand import (
        DEFAULT_GRASP_TENDON_N,
        HandGraspSolver,
        HandQuasistaticParameters,
        default_cylinder,
    )

    cylinder = default_cylinder(load_hand(), 0.06)
    timings = {}
    surrogate = HandQuasistaticParameters().surrogate()
    for label, free, parameters in (("fixed", False, None), ("free", True, None),
                                    ("fixed_surrogate", False, surrogate), ("free_surrogate", True, surrogate)):
        wall, result = [], None
        for _ in range(repeats):
            start = time.perf_counter()
            result = HandGraspSolver(cylinder, parameters, free=free).grasp(DEFAULT_GRASP_TENDON_N)
            wall.append(time.perf_counter() - start)
        timings[f"hand_grasp_quasistatic_{label}_ms"] = 1e3 * float(np.median(wall))
        timings[f"hand_grasp_quasistatic_{label}_programs"] = result.programs
        timings[f"hand_grasp_quasistatic_{label}_converged"] = result.converged
    return timings


def run(batch: int, loop_count: int, drake_count: int, repeats: int, dynamics: int, map_side: int,
        executor_side: int, empty_tasks: int) -> dict:
    finger = load_finger()
    rng = np.random.default_rng(0)
    q = rng.uniform(0.0, 1.4, (batch, 7))
    tendon = 5.0

    closed_all = best_rate(lambda: contact_forces(finger, q, ALL_LINKS, tendon, singular="nan"), batch, repeats)
    closed_three = best_rate(lambda: contact_forces(finger, q, (2, 6, 7), tendon, singular="nan"), batch, repeats)

    contact_x = 0.5 * finger.link_lengths_m

    def loop() -> None:
        for q_i in q[:loop_count]:
            J = contact_jacobian(q_i, finger.link_lengths_m, contact_x)
            np.linalg.solve(J.T, applied_torques(finger, q_i, tendon))

    loop_rate = best_rate(loop, loop_count, repeats)

    statics = DrakeStatics(finger)
    times = []
    for q_i in q[:drake_count]:
        start = time.perf_counter()
        statics.solve(q_i, (2, 6, 7), tendon)
        times.append(time.perf_counter() - start)
    cone_times = []
    for q_i in q[: max(1, drake_count // 4)]:
        start = time.perf_counter()
        statics.solve(q_i, (2, 6, 7), tendon, mu=0.1, eta=1e-3, friction="cone")
        cone_times.append(time.perf_counter() - start)

    # 8 sets x 2 tensions x 2 reductions on a 201 x 201 plane, and both planes.
    one_plane = 1.0 / best_rate(lambda: all_regions(finger, planes=("pip-dip",)), 1, repeats)
    both_planes = 1.0 / best_rate(lambda: all_regions(finger), 1, max(1, repeats // 2))

    equilibrium_times, wall, simulated = [], 0.0, 0.0
    for cylinder in PLACEMENTS * dynamics:
        equilibrium_times.append(solve_equilibrium(finger, [cylinder], tendon).solve_time_s)
    for cylinder in PLACEMENTS[:dynamics]:
        result = simulate([cylinder], tendon)
        wall, simulated = wall + result.wall_time_s, simulated + result.sim_time_s

    return {
        "closed_form_configs_per_s": closed_all,
        "closed_form_three_contact_configs_per_s": closed_three,
        "loop_configs_per_s": loop_rate,
        "closed_form_over_loop": closed_all / loop_rate,
        "drake_statics_solve_ms": 1e3 * float(np.median(times)),
        "drake_statics_cone_solve_ms": 1e3 * float(np.median(cone_times)),
        "regions_one_plane_201x201_s": one_plane,
        "regions_both_planes_201x201_s": both_planes,
        "equilibrium_solve_median_s": float(np.median(equilibrium_times)),
        "simulation_wall_s_per_simulated_s": wall / simulated,
        **quasistatic_timings(finger, max(3, 3 * repeats), map_side),
        **executor_timings(finger, executor_side, empty_tasks, max(1, repeats // 2)),
        **hand_timings(max(1, repeats // 2)),
        "batch_size": batch,
        "contacts": "all 7 links (Eq. 9); three-contact entry: {2, 6, 7}, elastic",
        "threads": 1,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    parser.add_argument("--fem", action="store_true", help="only the FEM runs' wall times and mesh sizes (minutes)")
    parser.add_argument("--closing", action="store_true",
                        help="only the quasi-static closings: the finger's (converged, 40 increments, 40 programs) "
                             "and the hand's grasp (seconds)")
    parser.add_argument("--envelope", action="store_true",
                        help="only the hand's envelope plans per object and a perturbed batch of 50 (minutes)")
    args = parser.parse_args()
    if args.fem:
        return _print(fem_timings(), args.json)
    if args.closing:
        return _print({**closing_timings(3 if args.quick else 9), **hand_closing_timings(1 if args.quick else 3),
                       "load_average_1min": os.getloadavg()[0]}, args.json)
    if args.envelope:
        return _print(envelope_timings(quick=args.quick), args.json)
    sizes = dict(batch=20_000, loop_count=500, drake_count=50, repeats=2, dynamics=1, map_side=2, executor_side=2,
                 empty_tasks=20) if args.quick \
        else dict(batch=200_000, loop_count=5_000, drake_count=300, repeats=5, dynamics=3, map_side=5, executor_side=6,
                  empty_tasks=200)
    return _print(run(**sizes), args.json)


def fem_timings() -> dict:
    """``--fem``: the default FEM segment bending and FEM finger closing, wall time and mesh size."""
    from drake_hand.fem.finger import fem_closing
    from drake_hand.fem.segment import DEFAULT_RESOLUTION, Segment, bend_segment
    from drake_hand.fem.study import model_chain

    chain = model_chain()
    beam = chain["beam"]
    segment = Segment(chain["length_m"], beam["thickness_m"], beam["width_m"], beam["youngs_modulus_Pa"])
    loads = np.linspace(5 / 6, 5, 6) * segment.bending_stiffness_Nm2 / segment.length_m**2
    run = bend_segment(segment, loads, resolution=DEFAULT_RESOLUTION)
    closing = fem_closing(Cylinder(0.06, (0.03, 0.0345)), 5.0)
    return {"fem_segment_wall_s": run.wall_time_s, "fem_segment_nodes": run.num_nodes,
            "fem_segment_elements": run.num_elements, "fem_closing_wall_s": closing["wall_time_s"],
            "fem_closing_simulated_s": closing["simulated_time_s"], "fem_closing_nodes": closing["nodes"],
            "fem_closing_elements": closing["elements"]}


ENVELOPE_OBJECTS = ("cylinder,0.06", "cylinder,0.05", "cylinder,0.09", "sphere,0.07", "box,0.05,0.05,0.15", "bottle",
                    "mug")


def envelope_timings(quick: bool = False) -> dict:
    """``--envelope``: the wall time of one envelope plan per object (local pool of 2) and of 50 perturbed
    placements of the 60 mm cylinder's plan, on the local pool of 2 and on a Dask LocalCluster of 2."""
    from drake_hand.optimization.envelope import EnvelopeSettings, perturb_plan, plan_envelope

    from drake_hand.physics.model.hand import load_hand

    hand = load_hand()
    settings = EnvelopeSettings(design=4, budget=6) if quick else EnvelopeSettings()
    samples = 4 if quick else 50
    timings, plans = {}, {}
    with LocalPool(2) as pool:
        for text in ENVELOPE_OBJECTS[:2] if quick else ENVELOPE_OBJECTS:
            plan = plan_envelope(hand, text, settings, executor=pool, progress=False)
            plans[text] = plan
            timings[f"envelope_plan_{text}_s"] = plan.wall_time_s
            timings[f"envelope_plan_{text}_grasps"] = len(plan.evaluations)
        base = plans["cylinder,0.06"]
        batch = perturb_plan(hand, base, samples=samples, random_count=0, seed=0, executor=pool, progress=False)
        timings[f"perturbed_{samples}_local_pool_2_s"] = batch["wall_time_s"]
        timings["perturbed_held_fraction"] = batch["summary"]["perturbed"]["held_fraction"]
    try:
        with DaskExecutor("local:2") as dask:
            batch = perturb_plan(hand, base, samples=samples, random_count=0, seed=0, executor=dask, progress=False)
            timings[f"perturbed_{samples}_dask_local_2_s"] = batch["wall_time_s"]
    except DrakeHandError as error:   # Dask not installed
        timings[f"perturbed_{samples}_dask_local_2_s"] = f"not run: {error}"
    return timings


def _print(result: dict, as_json: bool) -> int:
    if as_json:
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        for key, value in result.items():
            print(f"{key:>42}: {value:.4g}" if isinstance(value, float) else f"{key:>42}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
