"""Object-placement map: where to put a cylinder so that the closing finger holds it well.

For a cylinder of diameter D, a grid of centre positions (x along the finger,
and the height h of the cylinder's lowest point above the finger's palmar
surface, so that y = d + h + D/2) is swept. At each position the equilibrium
solver closes the finger from open at tendon T and reports the contact set
reached and its forces. The map shows the contact set, marks the positions
where every phalanx holds a pressed contact (the article's "stable contact"
on one link per phalanx), and where the set {2, 6, 7} the article recommends
is reached: the planning answer "put the object here".

The grid runs on every core with a progress bar. Finished points are
appended to ``<out>/placement_D<mm>.partial.jsonl`` as they come; a run that
is interrupted resumes from them, and the final JSON/CSV are written whole
(atomically) before the partial file is removed.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from drake_hand.errors import DrakeHandError, InputError
from drake_hand.output import contact_label, write_csv_atomic, write_json_atomic
from drake_hand.physics.equilibrium import solve_equilibrium
from drake_hand.physics.model import Finger, check_tendon_N
from drake_hand.physics.objects import Cylinder
from drake_hand.studies.parallel import parallel_map, worker_finger


@dataclasses.dataclass(frozen=True)
class PlacementGrid:
    """Centre x values and lowest-point heights h above the palmar surface (m)."""

    diameter_m: float
    x_m: np.ndarray
    height_m: np.ndarray

    def center(self, finger: Finger, x: float, height: float) -> tuple[float, float]:
        return (float(x), float(np.max(finger.contact_surface_offset_m) + height + 0.5 * self.diameter_m))


# Where a cylinder is placed in maps and planning: centre x along the finger, and the
# height h of its lowest point above the palmar surface of the straight finger.
PLACEMENT_X_m = (-0.01, 0.07)
PLACEMENT_HEIGHT_m = (0.0005, 0.0205)


def placement_box(finger: Finger, diameter_m: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """((x_min, x_max), (y_min, y_max)) of the cylinder centres of the placement ranges."""
    lift = float(np.max(finger.contact_surface_offset_m)) + 0.5 * diameter_m
    return PLACEMENT_X_m, (PLACEMENT_HEIGHT_m[0] + lift, PLACEMENT_HEIGHT_m[1] + lift)


def default_grid(diameter_m: float, *, quick: bool = False) -> PlacementGrid:
    """The placement ranges on a grid of 2.5 mm in x and 1 mm in h (9 x 5 points when quick)."""
    if not np.isfinite(diameter_m) or diameter_m <= 0:
        raise InputError(f"diameter must be a positive number of m, got {diameter_m}")
    if quick:
        return PlacementGrid(diameter_m, np.linspace(*PLACEMENT_X_m, 9), np.linspace(*PLACEMENT_HEIGHT_m, 5))
    return PlacementGrid(diameter_m, np.arange(PLACEMENT_X_m[0], PLACEMENT_X_m[1] + 1e-4, 0.0025),
                         np.arange(PLACEMENT_HEIGHT_m[0], PLACEMENT_HEIGHT_m[1] + 1e-4, 0.001))


@dataclasses.dataclass(frozen=True)
class PlacementPoint:
    x_m: float
    height_m: float
    center_m: tuple[float, float]
    contacts: tuple[int, ...]
    forces_N: tuple[float, ...]
    every_phalanx: bool
    error: str = ""

    @property
    def label(self) -> str:
        if self.error:
            return "invalid"
        return contact_label(self.contacts) if self.contacts else "none"


# Per worker process: the quasi-static solver of each (model, D, mu), moved from point to point.
_CLOSINGS: dict = {}


def _coulomb_closing(finger: Finger, cylinder: Cylinder, tendon_N: float, mu: float):
    """The quasi-static Coulomb closing (`drake_hand.physics.quasistatic`) on one placement."""
    from drake_hand.physics.quasistatic import QuasistaticParameters, QuasistaticSolver

    if finger.model is None:
        raise InputError("the Coulomb closing needs a finger loaded from its SDF (finger.model)")
    key = (finger.model, cylinder.diameter_m, mu)
    if key not in _CLOSINGS:
        _CLOSINGS[key] = QuasistaticSolver([cylinder], QuasistaticParameters(mu=mu), model=finger.model)
    solver = _CLOSINGS[key]
    solver.move_objects([cylinder])
    return solver.close(tendon_N)


def _solve_point(task) -> PlacementPoint:
    x, height, center, diameter, tendon, mu = task
    finger = worker_finger()
    try:
        if mu is None:
            result = solve_equilibrium(finger, [Cylinder(diameter, center)], tendon)
        else:
            result = _coulomb_closing(finger, Cylinder(diameter, center), tendon, mu)
    except DrakeHandError as error:
        return PlacementPoint(x, height, center, (), (), False, str(error).splitlines()[0])
    forces = result.forces_by_link()
    links = tuple(forces)
    every = all(any(link in members for link in links) for members in finger.phalanges.values())
    return PlacementPoint(x, height, center, links, tuple(forces.values()), every)


def placement_stem(diameter_m: float, mu: float | None = None) -> str:
    """File stem of a map: placement_D60mm, placement_D59.6mm (placement_D60mm_mu0.5 with Coulomb friction)."""
    return f"placement_D{1e3 * diameter_m:.6g}mm" + ("" if mu is None else f"_mu{mu:g}")


def _resume(partial: Path, header: dict) -> dict[tuple[float, float], PlacementPoint]:
    """Finished points of an interrupted run with the same header; otherwise none (file removed)."""
    if not partial.exists():
        return {}
    lines = partial.read_text().splitlines()
    try:
        same = json.loads(lines[0]).get("header") == json.loads(json.dumps(header))
    except (IndexError, json.JSONDecodeError, AttributeError):
        same = False
    if not same:
        partial.unlink()
        return {}
    done = {}
    for line in lines[1:]:
        try:
            record = json.loads(line)
            point = PlacementPoint(**{**record, "center_m": tuple(record["center_m"]),
                                      "contacts": tuple(record["contacts"]), "forces_N": tuple(record["forces_N"])})
        except (json.JSONDecodeError, TypeError, KeyError):
            continue  # a line an interruption cut short, or damaged
        done[(point.x_m, point.height_m)] = point
    return done


def placement_map(finger: Finger, grid: PlacementGrid, tendon_N: float, out_dir: str | os.PathLike, *,
                  workers: int | None = None, progress: bool = True,
                  mu: float | None = None) -> list[PlacementPoint]:
    """Solves every grid point (resuming from a partial file), writes placement_D<mm>.json/.csv.

    ``mu`` (>= 0) closes the finger with Coulomb friction |f_t| <= mu f_n (the quasi-static
    closing of `drake_hand.physics.quasistatic`); None, the frictionless equilibrium.
    """
    tendon_N = check_tendon_N(tendon_N)
    if mu is not None and (not np.isfinite(mu) or mu < 0):
        raise InputError(f"mu must be a finite number >= 0, got {mu}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = placement_stem(grid.diameter_m, mu)
    partial = out / f"{stem}.partial.jsonl"
    # The partial file starts with what its points depend on; a file of another run is discarded.
    header = {"diameter_m": grid.diameter_m, "tendon_N": float(tendon_N), "model": finger.model,
              "x_m": [float(v) for v in grid.x_m], "height_m": [float(v) for v in grid.height_m],
              "finger": {key: [float(v) for v in getattr(finger, key)] for key in
                         ("link_lengths_m", "pulley_radii_m", "stiffness_Nm_per_rad", "spring_reference_rad",
                          "contact_surface_offset_m")}}
    if mu is not None:
        header["friction"] = {"model": "coulomb", "mu": float(mu)}
    done = _resume(partial, header)
    tasks = [(float(x), float(h), grid.center(finger, x, h), grid.diameter_m, float(tendon_N),
              None if mu is None else float(mu))
             for h in grid.height_m for x in grid.x_m if (float(x), float(h)) not in done]
    if tasks:
        with partial.open("a") as stream:
            if not done:
                stream.write(json.dumps({"header": header}) + "\n")
            elif not partial.read_text().endswith("\n"):
                stream.write("\n")  # after a line an interruption cut short
            label = f"placement D = {1e3 * grid.diameter_m:g} mm"
            for point in parallel_map(_solve_point, tasks, finger, workers=workers, description=label,
                                      progress=progress):
                stream.write(json.dumps(dataclasses.asdict(point)) + "\n")
                stream.flush()
                done[(point.x_m, point.height_m)] = point
    points = [done[(float(x), float(h))] for h in grid.height_m for x in grid.x_m]
    summary = {
        "diameter_m": grid.diameter_m,
        "tendon_N": tendon_N,
        "x_m": [float(v) for v in grid.x_m],
        "height_m": [float(v) for v in grid.height_m],
        "points": [dataclasses.asdict(point) | {"label": point.label} for point in points],
    }
    if mu is not None:
        summary["friction"] = {"model": "coulomb", "mu": float(mu)}
    write_json_atomic(out / f"{stem}.json", summary)
    write_csv_atomic(out / f"{stem}.csv", [
        {"x_m": p.x_m, "height_m": p.height_m, "center_x_m": p.center_m[0], "center_y_m": p.center_m[1],
         "contacts": p.label, "forces_N": " ".join(f"{f:.6g}" for f in p.forces_N),
         "every_phalanx": p.every_phalanx, "error": p.error}
        for p in points
    ])
    partial.unlink(missing_ok=True)
    return points
