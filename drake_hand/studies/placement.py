"""Object-placement map: where to put a cylinder so that the closing finger holds it well.

For a cylinder of diameter D, a grid of centre positions (x along the finger,
and the height h of the cylinder's lowest point above the finger's palmar
surface, so that y = d + h + D/2) is swept. At each position the equilibrium
solver closes the finger from open at tendon T and reports the contact set
reached and its forces. The map shows the contact set, marks the positions
where every phalanx holds a pressed contact (the article's "stable contact"
on one link per phalanx), and where the set {2, 6, 7} the article recommends
is reached: the planning answer "put the object here".

The object may have another shape (`PlacementGrid.object_text`: a sphere, a box, a capsule or a
cylinder along z, a convex mesh; its frame's axes along the finger base's): its centre moves
over the grid, h is the height of its lowest point (`half_height_m` below the centre), and
the closing is the contact solver's (`drake_hand.physics.quasistatic.finger`, frictionless or
Coulomb; the equilibrium solver takes cylinders only).

Without friction (``mu=None``) the closing is the equilibrium solver's; with
a friction coefficient ``mu`` it is the quasi-static Coulomb closing
(``friction="cone"``, `drake_hand.physics.quasistatic.finger`: |f_t| <= mu f_n, one
solver per worker process, its cylinder moved from point to point) or the
equilibrium solver with the article's fixed ratio f_t = mu f
(``friction="fixed"``). The grid's points are
tasks of `drake_hand.studies.executor` (every core by default, or a Dask
cluster), with a progress bar. Finished points are appended to
``<out>/placement_D<mm>.partial.jsonl`` as they come; a run that is
interrupted resumes from them, and the final JSON/CSV are written whole
(atomically) before the partial file is removed.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from pathlib import Path

import numpy as np

from drake_hand.errors import DrakeHandError, InputError
from drake_hand.output import contact_label, write_csv_atomic, write_json_atomic
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.contact import FRICTION_MODES
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import Finger, check_tendon_N, load_finger
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.executor import (
    Executor,
    FingerRecord,
    LocalPool,
    PartialFile,
    Task,
    resumable_run,
    worker_cache,
)


@dataclasses.dataclass(frozen=True)
class PlacementGrid:
    """Centre x values and lowest-point heights h above the palmar surface (m).

    Args:
        diameter_m: the cylinder's diameter; for another shape its extent along y (twice
            ``half_height_m``).
        object_text: the object of another shape than the planar cylinder, as the CLI's ``--object``
            text (`shapes.parse_object`; its frame's axes along the finger base's), None for a cylinder.
        half_height_m: how far the object reaches below its centre along -y (None: D / 2).
    """

    diameter_m: float
    x_m: np.ndarray
    height_m: np.ndarray
    object_text: str | None = None
    half_height_m: float | None = None

    def center(self, finger: Finger, x: float, height: float) -> tuple[float, float]:
        half = 0.5 * self.diameter_m if self.half_height_m is None else self.half_height_m
        return (float(x), float(np.max(finger.contact_surface_offset_m) + height + half))

    def placed(self, center_m) -> Cylinder | shapes.GraspObject:
        """The object with its centre at ``center_m`` (x, y) in the finger plane."""
        return placed_object(self.diameter_m, self.object_text, center_m)


def placed_object(diameter_m: float | None, object_text: str | None, center_m) -> Cylinder | shapes.GraspObject:
    """The planar cylinder of ``diameter_m``, or the ``object_text``'s shape (its frame's axes along the
    finger base's), with its centre at ``center_m`` (x, y) in the finger plane."""
    if object_text is None:
        return Cylinder(diameter_m, (float(center_m[0]), float(center_m[1])))
    return shapes.GraspObject(placement_shape(object_text), [float(center_m[0]), float(center_m[1]), 0.0],
                              OBJECT_MASS_kg)


# A placed object is fixed: its mass does not enter the closing.
OBJECT_MASS_kg = 0.2


@functools.lru_cache(maxsize=8)
def placement_shape(text: str) -> shapes.Shape:
    """The shape of an ``--object`` text, read once per process (a mesh's file is parsed once)."""
    return shapes.parse_object(text)


def half_height_m(shape: shapes.Shape) -> float:
    """How far ``shape`` (its frame's axes along the finger base's) reaches below its origin along -y:
    max over its points of -y (the radius of a cylinder or capsule along z and of a sphere, Y/2 of a box,
    the lowest vertex of a mesh)."""
    if isinstance(shape, shapes.ConvexMesh):
        return float(np.max(-shape.vertices_m[:, 1]))
    if isinstance(shape, shapes.Box):
        return float(shape.half_size_m[1])
    return float(shape.radius_m)


def object_grid(text: str, x_m, height_m) -> PlacementGrid:
    """A grid of the ``--object`` text's shape: its centres at ``x_m`` and lowest points ``height_m`` above
    the palmar surface."""
    shape = placement_shape(text)
    half = half_height_m(shape)
    return PlacementGrid(2 * half, np.asarray(x_m, dtype=float), np.asarray(height_m, dtype=float), text, half)


# Where a cylinder is placed in maps and planning: centre x along the finger, and the
# height h of its lowest point above the palmar surface of the straight finger.
PLACEMENT_X_m = (-0.01, 0.07)
PLACEMENT_HEIGHT_m = (0.0005, 0.0205)


def placement_box(finger: Finger, diameter_m: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """((x_min, x_max), (y_min, y_max)) of the cylinder centres of the placement ranges."""
    lift = float(np.max(finger.contact_surface_offset_m)) + 0.5 * diameter_m
    return PLACEMENT_X_m, (PLACEMENT_HEIGHT_m[0] + lift, PLACEMENT_HEIGHT_m[1] + lift)


def default_grid(diameter_m: float | None, *, quick: bool = False, object_text: str | None = None) -> PlacementGrid:
    """The placement ranges on a grid of 2.5 mm in x and 1 mm in h (9 x 5 points when quick), of a
    cylinder of ``diameter_m`` or of the ``object_text``'s shape."""
    if quick:
        x_m, height_m = np.linspace(*PLACEMENT_X_m, 9), np.linspace(*PLACEMENT_HEIGHT_m, 5)
    else:
        x_m = np.arange(PLACEMENT_X_m[0], PLACEMENT_X_m[1] + 1e-4, 0.0025)
        height_m = np.arange(PLACEMENT_HEIGHT_m[0], PLACEMENT_HEIGHT_m[1] + 1e-4, 0.001)
    if object_text is not None:
        return object_grid(object_text, x_m, height_m)
    if diameter_m is None or not np.isfinite(diameter_m) or diameter_m <= 0:
        raise InputError(f"diameter must be a positive number of m, got {diameter_m}")
    return PlacementGrid(diameter_m, x_m, height_m)


def box_grid(finger: Finger, diameter_m: float | None, box=None, points: int = 21, *,
             object_text: str | None = None) -> PlacementGrid:
    """``points`` x ``points`` object centres over ``box`` = ((x_min, x_max), (y_min, y_max)) in m
    (default: `placement_box`), as a grid of x and heights above the palmar surface; the object is a
    cylinder of ``diameter_m`` or the ``object_text``'s shape."""
    if object_text is not None:
        diameter_m = 2 * half_height_m(placement_shape(object_text))
    if diameter_m is None or not np.isfinite(diameter_m) or diameter_m <= 0:
        raise InputError(f"diameter must be a positive number of m, got {diameter_m}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise InputError(f"the grid needs at least 1 point per axis, got {points!r}")
    (x_min, x_max), (y_min, y_max) = box if box is not None else placement_box(finger, diameter_m)
    if not all(np.isfinite([x_min, x_max, y_min, y_max])) or x_min > x_max or y_min > y_max:
        raise InputError(f"the box needs finite x_min <= x_max and y_min <= y_max (m), got "
                         f"{x_min},{x_max},{y_min},{y_max}")
    lift = float(np.max(finger.contact_surface_offset_m)) + 0.5 * diameter_m
    if y_min < lift:
        raise InputError(f"the box's y_min = {y_min:.6g} m puts the object into the finger: its centre needs "
                         f"y >= {lift:.6g} m (palmar surface + {'D/2' if object_text is None else 'its half height'})")
    x_m, height_m = np.linspace(x_min, x_max, points), np.linspace(y_min - lift, y_max - lift, points)
    if object_text is not None:
        return object_grid(object_text, x_m, height_m)
    return PlacementGrid(diameter_m, x_m, height_m)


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


def _coulomb_closing(finger: Finger, cylinder, tendon_N: float, mu: float, object_text: str | None = None):
    """The quasi-static Coulomb closing (`drake_hand.physics.quasistatic.finger`) on one placement: one solver
    per worker process and (model, mu, object), its object moved from point to point."""
    from drake_hand.physics.quasistatic.finger import QuasistaticSolver
    from drake_hand.studies.friction import coulomb_parameters

    if finger.model is None:
        raise InputError("the Coulomb closing needs a finger loaded from its SDF (finger.model)")
    parameters = coulomb_parameters("cone", mu)
    solver = worker_cache(("quasistatic", finger.model, parameters, object_text),
                          lambda: QuasistaticSolver([cylinder], parameters, model=finger.model))
    solver.move_objects([cylinder])
    return solver.close(tendon_N)


def _solve_point(finger: Finger, task: dict) -> PlacementPoint:
    """One grid point: the closing from the open finger on the cylinder at ``task["center_m"]``."""
    center = tuple(task["center_m"])
    text = task.get("object")
    try:
        grid = PlacementGrid(task["diameter_m"], np.zeros(0), np.zeros(0), text)
        cylinder = grid.placed(center)
        if text is not None and (task["mu"] is None or task["friction"] == "cone"):
            # The equilibrium solver takes cylinders; the contact solver without friction is its rest state.
            result = _coulomb_closing(finger, cylinder, task["tendon_N"], task["mu"] or 0.0, text)
        elif task["mu"] is None:
            result = solve_equilibrium(finger, [cylinder], task["tendon_N"])
        elif task["friction"] == "cone":
            result = _coulomb_closing(finger, cylinder, task["tendon_N"], task["mu"])
        else:
            result = solve_equilibrium(finger, [cylinder], task["tendon_N"], mu=task["mu"])
    except DrakeHandError as error:
        return PlacementPoint(task["x_m"], task["height_m"], center, (), (), False, str(error).splitlines()[0])
    forces = result.forces_by_link()
    links = tuple(forces)
    every = all(any(link in members for link in links) for members in finger.phalanges.values())
    return PlacementPoint(task["x_m"], task["height_m"], center, links, tuple(forces.values()), every)


def _point_of(record: dict) -> PlacementPoint:
    return PlacementPoint(**{**record, "center_m": tuple(record["center_m"]), "contacts": tuple(record["contacts"]),
                             "forces_N": tuple(record["forces_N"])})


def placement_stem(diameter_m: float, mu: float | None = None, friction: str = "cone",
                   object_text: str | None = None) -> str:
    """File stem of a map: placement_D60mm, placement_D59.6mm (placement_D60mm_mu0.5 with Coulomb
    friction, placement_D60mm_mu0.5_fixed with the fixed ratio); another shape is named by its kind and
    its extent along y: placement_box30mm, placement_sphere60mm."""
    suffix = "" if mu is None else f"_mu{mu:g}" + ("" if friction == "cone" else f"_{friction}")
    name = "D" if object_text is None else placement_shape(object_text).kind
    return f"placement_{name}{1e3 * diameter_m:.6g}mm" + suffix


def _check_friction(finger: Finger, friction: str, mu: float | None) -> None:
    if friction not in FRICTION_MODES:
        raise InputError(f"unknown friction {friction!r}: use one of {', '.join(FRICTION_MODES)}")
    if mu is None:
        return
    if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not math.isfinite(mu) or mu < 0:
        raise InputError(f"mu must be a finite number >= 0, got {mu!r}")
    if friction == "cone":  # the Coulomb closing builds its plant from the model file
        model_finger = load_finger(finger.model) if finger.model is not None else None
        if model_finger is None or FingerRecord.of(model_finger).parameters != FingerRecord.of(finger).parameters:
            raise InputError("the Coulomb closing (friction cone) builds the finger from its model file: "
                             "give the model's finger, or write the changed parameters into a model file")


def _friction_record(mu: float | None, friction: str) -> dict | None:
    return None if mu is None else {"model": "coulomb" if friction == "cone" else "fixed ratio", "mu": float(mu)}


def placement_summary(grid: PlacementGrid, points: list[PlacementPoint], tendon_N: float, mu: float | None = None,
                      friction: str = "cone") -> dict:
    """The map as JSON: the grid, and per cell its centre, contact set, forces and stability."""
    summary = {
        "diameter_m": grid.diameter_m,
        "tendon_N": float(tendon_N),
        "x_m": [float(v) for v in grid.x_m],
        "height_m": [float(v) for v in grid.height_m],
        # stable: a pressed contact on every phalanx (the article's stable contact, one link per phalanx).
        "cells": [dataclasses.asdict(point) | {"label": point.label, "stable": point.every_phalanx}
                  for point in points],
    }
    if mu is not None:
        summary["friction"] = _friction_record(mu, friction)
    if grid.object_text is not None:
        summary["object"] = {"text": grid.object_text, "shape": placement_shape(grid.object_text).as_dict(),
                             "half_height_m": grid.half_height_m}
    return summary


def placement_map(finger: Finger, grid: PlacementGrid, tendon_N: float, out_dir: str | os.PathLike, *,
                  mu: float | None = None, friction: str = "cone", executor: Executor | None = None,
                  workers: int | None = None, progress: bool = True) -> list[PlacementPoint]:
    """Solves every grid point (resuming from a partial file), writes placement_D<mm>.json/.csv.

    ``mu`` (>= 0) closes the finger with friction: Coulomb (``friction="cone"``, the quasi-static
    closing) or the article's fixed ratio (``"fixed"``); None, the frictionless equilibrium.
    ``executor`` runs the points (`drake_hand.studies.executor`; default: the local pool of
    ``workers`` processes, every core).
    """
    tendon_N = check_tendon_N(tendon_N)
    _check_friction(finger, friction, mu)
    if grid.object_text is not None and mu is not None and friction != "cone":
        raise InputError("an object of another shape than the cylinder needs friction 'cone' with mu (the fixed "
                         "ratio's equilibrium solver takes cylinders)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = placement_stem(grid.diameter_m, mu, friction, grid.object_text)
    record = FingerRecord.of(finger)
    # The partial file starts with what its points depend on; a file of another run is discarded.
    header = {"diameter_m": grid.diameter_m, "tendon_N": float(tendon_N),
              "friction": _friction_record(mu, friction), "model": finger.model, "model_digest": record.digest,
              "object": grid.object_text,
              "x_m": [float(v) for v in grid.x_m], "height_m": [float(v) for v in grid.height_m],
              "finger": {key: record.parameters[key] for key in
                         ("link_lengths_m", "pulley_radii_m", "stiffness_Nm_per_rad", "spring_reference_rad",
                          "contact_surface_offset_m")}}
    tasks = [Task((float(x), float(h)), record,
                  {"x_m": float(x), "height_m": float(h), "center_m": grid.center(finger, x, h),
                   "diameter_m": grid.diameter_m, "tendon_N": float(tendon_N), "friction": friction,
                   "mu": None if mu is None else float(mu), "object": grid.object_text})
             for h in grid.height_m for x in grid.x_m]
    partial = PartialFile(out / f"{stem}.partial.jsonl", header)
    done, _ = resumable_run(executor or LocalPool(workers), _solve_point, tasks, partial,
                            encode=dataclasses.asdict, decode=_point_of,
                            description=f"placement {grid.object_text or f'D = {1e3 * grid.diameter_m:g} mm'}",
                            unit="point",
                            progress=progress)
    points = [done[(float(x), float(h))] for h in grid.height_m for x in grid.x_m]
    write_json_atomic(out / f"{stem}.json", placement_summary(grid, points, tendon_N, mu, friction))
    write_csv_atomic(out / f"{stem}.csv", [
        {"x_m": p.x_m, "height_m": p.height_m, "center_x_m": p.center_m[0], "center_y_m": p.center_m[1],
         "contacts": p.label, "forces_N": " ".join(f"{f:.6g}" for f in p.forces_N),
         "every_phalanx": p.every_phalanx, "error": p.error}
        for p in points
    ])
    partial.path.unlink(missing_ok=True)
    return points
