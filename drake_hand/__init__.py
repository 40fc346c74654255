"""drake-hand: contact forces and stable contacts of tendon-driven rigid-soft fingers.

Subpackages, each holding one kind of thing:

* `drake_hand.physics`: the model, kinematics, closed form, Drake statics, equilibrium
  solvers and simulation (the physics core every study is built on).
* `drake_hand.studies`: the tendon sweep, stable regions, reduction check, placement maps,
  cross-check, and the executor that runs sweeps.
* `drake_hand.viz`: Meshcat recordings and the system diagram.
* `drake_hand.report`: the study assembly and its Markdown/HTML document.
* `drake_hand.optimization` (the checkout's top-level `optimization/` folder): planning,
  design and identification programs; only the command line and the study call them.
* `drake_hand.cli`: the ``drake-hand`` command; `errors`, `output`: error types, atomic files.
"""

__version__ = "0.1.0"
