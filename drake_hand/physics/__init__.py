"""The physics core: the finger model, its kinematics, the closed form, the Drake statics,
the equilibrium solvers and the simulation.

* `model`: the SDF + companion data -> `Finger`; Drake plants; strict parsing.
* `kinematics`: the chain's forward kinematics, tendon and spring torques (one place each).
* `objects`: cylinders and link-object gaps.
* `closed_form`: the article's kinetostatics, Eq. (1)-(11), batched.
* `statics`: multibody statics from the plant (`MathematicalProgram`).
* `equilibrium`: the frictionless / fixed-ratio equilibrium on fixed cylinders.
* `simulation`: the SAP simulation of the same scene.
"""
