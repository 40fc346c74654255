"""The physics core, one subpackage per concern:

* `model`: the models: the finger (SDF + companion data -> `Finger`, its plant), the hand (its
  YAML description -> a multi-digit plant), their typed descriptions and the chain's kinematics.
* `geometry`: object shapes, closed-form link-object distances and gradients, the finger plane's
  cylinders, the contact records and the hand's held rule.
* `statics`: the article's planar closed form (Eq. 1-11), the multibody statics of the plant, the
  frictionless / fixed-ratio equilibrium, the exact Coulomb check of rest states, grasp quality.
* `quasistatic`: the quasi-static Coulomb closing: one contact solver for any mechanism and its
  adapters for the planar finger and the hand.
* `simulation`: the dynamic check, Drake's SAP simulation of the finger and the hand.
"""
