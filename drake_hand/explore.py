"""``drake-hand explore``: a live Meshcat viewer whose sliders re-solve the finger's closing.

Drake's Meshcat server (on localhost only) shows the finger, the cylinder it closes on and
the contact forces as arrows (20 mm per N, red pressing), with sliders for

* the tendon force T [N],
* the friction coefficient μ (0: frictionless),
* the cylinder's diameter D [mm], its centre x [mm] along the straight finger and its height
  h [mm] (of its lowest point above the straight finger's palmar surface, as in the placement
  maps: y = d + h + D/2),
* a target contact set: 0 none, 1..8 the article's three-contact sets {a, b, 7} (`TARGET_SETS`);
  the object turns green when the closing presses exactly that set, and the log says so.

On each change (`Explorer.update`) the quasi-static closing (`drake_hand.physics.quasistatic.finger`:
the tendon ramped from 0, one convex program per step, Coulomb friction |f_t| <= μ f) is solved
again from the open finger, and the finger, the object and the arrows are published. A placement
the closing cannot take (the cylinder overlapping the open finger or the palm, a closing that
never comes to rest) turns the object red and leaves the finger open, with the reason on stderr.

This is an application of the library, not a picture: it solves (physics) and draws (viz); the
viz modules never solve.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np
from pydrake.geometry import Cylinder as CylinderShape
from pydrake.geometry import Meshcat, MeshcatParams, Rgba
from pydrake.math import RigidTransform

from drake_hand.errors import DrakeHandError, InputError
from drake_hand.output import contact_label
from drake_hand.physics.geometry.objects import Cylinder, validate_cylinders
from drake_hand.physics.model.finger import DEFAULT_MODEL, load_finger
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver
from drake_hand.physics.simulation.sap import build_scene
from drake_hand.studies.frames import rest_arrows
from drake_hand.viz.recording import FORCES_PATH, frame_camera, show_arrows

OBJECT_PATH = "/explore/object"
OBJECT_COLOR = Rgba(0.9, 0.75, 0.3, 0.6)
INVALID_COLOR = Rgba(0.9, 0.2, 0.2, 0.6)
REACHED_COLOR = Rgba(0.3, 0.8, 0.35, 0.6)
# The target slider's sets: the article's {a, b, 7}, a in 1..4, b in 5..6.
TARGET_SETS = tuple((a, b, 7) for a in range(1, 5) for b in (5, 6))
OBJECT_LENGTH_m = 0.03  # drawn along z, the cylinder's axis (normal to the finger plane)
ARROW_SLOTS = 7  # at most one contact per link


@dataclasses.dataclass(frozen=True)
class Slider:
    """One slider: its Meshcat name, range, step and initial value (in the unit of its name)."""

    name: str
    low: float
    high: float
    step: float
    value: float


SLIDERS = {
    "tendon_N": Slider("tendon T [N]", 0.0, 10.0, 0.1, 5.0),
    "mu": Slider("friction mu", 0.0, 1.2, 0.05, 0.0),
    "diameter_mm": Slider("diameter D [mm]", 10.0, 100.0, 1.0, 60.0),
    "x_mm": Slider("centre x [mm]", -10.0, 90.0, 0.5, 30.0),
    "height_mm": Slider("height h [mm]", 0.0, 40.0, 0.5, 0.5),
    "target": Slider("target set (0 none, 1-8)", 0, len(TARGET_SETS), 1, 0),
}


@dataclasses.dataclass
class Shown:
    """What the viewer shows: the slider values it was solved at and the answer."""

    values: dict
    q_rad: np.ndarray
    contacts: tuple
    error: str = ""

    @property
    def target(self) -> tuple[int, ...] | None:
        index = int(round(self.values["target"]))
        return TARGET_SETS[index - 1] if index > 0 else None

    @property
    def pressed(self) -> tuple[int, ...]:
        """The links pressed (a contact at a joint presses both)."""
        return tuple(sorted({link for c in self.contacts if c.normal_force_N > 0 for link in c.links}))

    @property
    def target_reached(self) -> bool | None:
        return None if self.target is None else self.pressed == self.target


class Explorer:
    """The viewer and its sliders (module docstring); `update` re-solves when a slider moved."""

    def __init__(self, model: str = DEFAULT_MODEL, meshcat: Meshcat | None = None, *, port: int | None = None,
                 log=None):
        self.model = model
        self.finger = load_finger(model)
        if meshcat is None:
            parameters = MeshcatParams()
            parameters.host = "localhost"
            if port is not None:
                parameters.port = port
            meshcat = Meshcat(parameters)
        self.meshcat = meshcat
        self.log = log or (lambda line: print(line, file=sys.stderr, flush=True))
        self.scene = build_scene([], 0.0, model=model, meshcat=meshcat)
        self.context = self.scene.diagram.CreateDefaultContext()
        self.plant_context = self.scene.plant.GetMyContextFromRoot(self.context)
        for slider in SLIDERS.values():
            meshcat.AddSlider(slider.name, slider.low, slider.high, slider.step, slider.value)
        self.solvers: dict[float, QuasistaticSolver] = {}
        self.shown: Shown | None = None
        self.solves = 0
        self._publish_finger(np.zeros(self.finger.num_links))
        reach = float(np.sum(self.finger.link_lengths_m))
        frame_camera(meshcat, np.array([[-0.02, -0.02, 0.0], [reach, 0.6 * reach, 0.0]]))

    def values(self) -> dict:
        """The sliders' values, in SI units (``tendon_N``, ``mu``, ``diameter_m``, ``x_m``, ``height_m``)."""
        raw = {key: float(self.meshcat.GetSliderValue(slider.name)) for key, slider in SLIDERS.items()}
        return {"tendon_N": raw["tendon_N"], "mu": raw["mu"], "diameter_m": 1e-3 * raw["diameter_mm"],
                "x_m": 1e-3 * raw["x_mm"], "height_m": 1e-3 * raw["height_mm"], "target": raw["target"]}

    def cylinder(self, values: dict) -> Cylinder:
        lift = float(np.max(self.finger.contact_surface_offset_m))
        return Cylinder(values["diameter_m"], (values["x_m"], lift + values["height_m"] + 0.5 * values["diameter_m"]))

    def _solver(self, cylinder: Cylinder, mu: float) -> QuasistaticSolver:
        key = round(mu, 6)
        solver = self.solvers.get(key)
        if solver is None:
            solver = QuasistaticSolver([cylinder], QuasistaticParameters(mu=mu), model=self.model)
            self.solvers[key] = solver
        else:
            solver.move_objects([cylinder])
        return solver

    def update(self) -> bool:
        """Re-solves and publishes when a slider moved since the last solve; True when it did."""
        values = self.values()
        if self.shown is not None and values == self.shown.values:
            return False
        cylinder = self.cylinder(values)
        try:
            validate_cylinders(self.finger, [cylinder])
            result = self._solver(cylinder, values["mu"]).close(values["tendon_N"])
            self.shown = Shown(values, np.asarray(result.q_rad, dtype=float), tuple(result.contacts))
        except DrakeHandError as error:
            self.shown = Shown(values, np.zeros(self.finger.num_links), (), str(error).splitlines()[0])
        self.solves += 1
        self._publish(cylinder)
        return True

    def _publish_finger(self, q: np.ndarray) -> None:
        positions = np.zeros(self.scene.plant.num_positions())
        positions[self.scene.q_index] = q
        self.scene.plant.SetPositions(self.plant_context, positions)
        self.scene.diagram.ForcedPublish(self.context)

    def _publish(self, cylinder: Cylinder) -> None:
        shown = self.shown
        self._publish_finger(shown.q_rad)
        color = INVALID_COLOR if shown.error else REACHED_COLOR if shown.target_reached else OBJECT_COLOR
        self.meshcat.SetObject(OBJECT_PATH, CylinderShape(cylinder.radius_m, OBJECT_LENGTH_m), color)
        self.meshcat.SetTransform(OBJECT_PATH, RigidTransform([*cylinder.center_m, 0.0]))
        arrows = rest_arrows([cylinder], shown.contacts, with_friction=shown.values["mu"] > 0)
        show_arrows(self.meshcat, arrows, path=FORCES_PATH, slots=ARROW_SLOTS)
        values = shown.values
        where = (f"D = {1e3 * values['diameter_m']:g} mm at x = {1e3 * values['x_m']:g} mm, "
                 f"h = {1e3 * values['height_m']:g} mm, T = {values['tendon_N']:g} N, mu = {values['mu']:g}")
        if shown.error:
            self.log(f"explore: {where}: {shown.error}")
        else:
            forces = ", ".join(f"{c.link}: {c.normal_force_N:.3f} N" for c in shown.contacts) or "no contact"
            links = contact_label(sorted({c.link for c in shown.contacts}))
            target = "" if shown.target is None else (
                f"; target {contact_label(shown.target)} {'reached' if shown.target_reached else 'not reached'}")
            self.log(f"explore: {where}: contacts {links} ({forces}){target}")

    def run(self, duration_s: float | None = None, period_s: float = 0.1) -> dict:
        """Serves until Ctrl-C (or ``duration_s``), re-solving on every slider change."""
        self.log(f"explore: open {self.meshcat.web_url()} in a browser (Ctrl-C ends)")
        started = time.monotonic()
        try:
            while duration_s is None or time.monotonic() - started < duration_s:
                self.update()
                time.sleep(period_s)
        except KeyboardInterrupt:
            pass
        return {"url": self.meshcat.web_url(), "solves": self.solves}


def explore(model: str = DEFAULT_MODEL, *, port: int | None = None, duration_s: float | None = None) -> dict:
    """Opens the viewer and serves it (`Explorer.run`); returns its URL and the number of solves."""
    if duration_s is not None and not duration_s > 0:
        raise InputError(f"--duration must be > 0 s, got {duration_s}")
    if port is not None and not 0 < port < 65536:
        raise InputError(f"--port must be in 1..65535, got {port}")
    return Explorer(model, port=port).run(duration_s)
