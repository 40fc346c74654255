"""The Drake system diagram of the closing simulation, as SVG (graphviz through pydot).

The diagram is the one `drake_hand.physics.simulation.sap.build_scene` builds from the scene's
description (the objects, the tension and the `SimulationSettings`; nothing is simulated) with a
Meshcat visualizer attached: the MultibodyPlant ``plant`` (finger and
cylinders), the ``scene_graph``, the ``finger_tendon_source`` (the tension ramp) into the
``finger_tendon`` (`TendonActuation`, tension to joint actuation), the
``finger_spring_rest_angles`` of the implicit joint springs and the MeshcatVisualizer. Without graphviz's
``dot`` program the Graphviz source is written instead, with a message saying
how to get the SVG.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path

import pydot

from drake_hand.errors import InputError
from drake_hand.output import write_text_atomic
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import DEFAULT_MODEL
from drake_hand.physics.simulation.sap import SimulationSettings, build_scene
from drake_hand.viz.meshcat_scene import start_meshcat


def diagram_dot(cylinders: Sequence[Cylinder] = (), tendon_N: float = 5.0, settings: SimulationSettings | None = None,
                *, model: str = DEFAULT_MODEL) -> str:
    """Graphviz source of the simulation diagram (systems and their ports) of the objects ``cylinders``
    (planar `Cylinder`s or `shapes.GraspObject`s), the tension and the run's ``settings``."""
    scene = build_scene(cylinders, tendon_N, settings, model=model, meshcat=start_meshcat())
    return scene.diagram.GetGraphvizString(max_depth=1)


def write_diagram(path: str | os.PathLike, cylinders: Sequence[Cylinder] = (), tendon_N: float = 5.0,
                  settings: SimulationSettings | None = None, *, model: str = DEFAULT_MODEL) -> dict:
    """Writes ``path`` (.svg) or, without graphviz, ``path`` with suffix .dot; says which."""
    target = Path(path)
    if target.suffix.lower() != ".svg":
        raise InputError(f"--out must name an .svg file, got {target}")
    dot = diagram_dot(cylinders, tendon_N, settings, model=model)
    if shutil.which("dot") is None:
        fallback = write_text_atomic(target.with_suffix(".dot"), dot)
        return {"svg": None, "dot": str(fallback),
                "message": "graphviz's `dot` is not installed: wrote the Graphviz source instead; "
                           "install graphviz (apt-get install graphviz, done by `make`) for the SVG"}
    graphs = pydot.graph_from_dot_data(dot)
    if not graphs:
        raise InputError("Drake produced a diagram pydot cannot read")
    svg = graphs[0].create_svg().decode("utf-8")
    return {"svg": str(write_text_atomic(target, svg)), "dot": None, "message": ""}
