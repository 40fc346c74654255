"""Statics: the article's planar closed form (Eq. 1-11), the multibody statics of the plant, the
frictionless / fixed-ratio equilibrium, the exact Coulomb check of rest states and grasp quality.

* `closed_form`
* `drake_statics`
* `equilibrium`
* `coulomb`
* `grasp_quality`
"""
