"""The geometry of contact: object shapes, closed-form link-object distances and gradients, the
planar cylinders, and the contact records (which links a contact touches).

* `shapes`
* `distance`
* `objects`
* `contact`
"""
