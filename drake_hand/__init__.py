"""drake-hand: contact forces and stable contacts of tendon-driven rigid-soft fingers.

Modules, one concept each:

* `drake_hand.model`: the finger SDF + companion data -> `Finger`, Drake plants.
* `drake_hand.kinetostatics`: the article's closed-form model, Eq. (1)-(11).
* `drake_hand.statics`: full multibody statics from the plant (MathematicalProgram).
* `drake_hand.planar`, `drake_hand.objects`: chain kinematics, cylinders and link gaps.
* `drake_hand.equilibrium`: equilibrium on fixed cylinders, every joint free.
* `drake_hand.simulation`: the SAP simulation of the same scene.
* `drake_hand.sweep`, `drake_hand.regions`, `drake_hand.reduction_check`, `drake_hand.placement`:
  the studies; `drake_hand.study` and `drake_hand.report`: the report.
* `drake_hand.recording`, `drake_hand.diagram`: Meshcat animations and the system diagram.
* `drake_hand.crosscheck`, `drake_hand.parallel`, `drake_hand.output`: support.
* `drake_hand.cli`: the ``drake-hand`` command. Planning, design and identification live in
  the top-level `optimization` package.
"""

__version__ = "0.1.0"
