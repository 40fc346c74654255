"""drake-hand: contact forces and stable contacts of tendon-driven rigid-soft fingers.

Modules, one concept each:

* `drake_hand.model`: the finger SDF + companion data -> `Finger`, Drake plants.
* `drake_hand.kinetostatics`: the article's closed-form model, Eq. (1)-(11).
* `drake_hand.statics`: full multibody statics from the plant (MathematicalProgram).
* `drake_hand.cli`: the ``drake-hand`` command.
"""

__version__ = "0.1.0"
