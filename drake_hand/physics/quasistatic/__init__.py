"""The quasi-static Coulomb closing: one contact solver for any mechanism, and its adapters for the
planar finger and the hand.

* `solver`
* `finger`
* `hand`
"""
