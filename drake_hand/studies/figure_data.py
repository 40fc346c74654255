"""The solves behind the figures of a plan and of a design: `drake_hand.viz.plots` draws
results and never solves, so what a figure shows beyond its result is computed here.

* `plan_rest_state`: where the finger comes to rest on the planned placement (the closing
  the plan was verified with: the frictionless or fixed-ratio equilibrium, or the
  quasi-static Coulomb closing);
* `design_regions`: the stable region of the design's first contact set before and after,
  on the pip-dip plane of each finger.
"""

from __future__ import annotations

import dataclasses

from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.regions import Region, pip_dip_plane, region


def plan_rest_state(finger: Finger, result):
    """The rest state (``q_rad``, ``contacts``) of the closing on the placement of a `PlanResult`
    (its achieved placement, or the best found); None when the plan found none."""
    shown = result.placement or result.best_found
    if shown is None:
        return None
    placed = result.placed(shown.center_m)
    friction = getattr(result, "friction", None) or {}
    if friction.get("friction") == "cone" or not isinstance(placed, Cylinder):
        # A plan verified with Coulomb friction, or on another shape: the plan's own verification closing.
        from drake_hand.physics.quasistatic.finger import quasistatic_closing
        from drake_hand.studies.friction import coulomb_parameters

        return quasistatic_closing([placed], result.tendon_N, coulomb_parameters(
            "cone", friction.get("mu", 0.0), friction.get("eta_m", 0.0)), model=finger.model)
    return solve_equilibrium(finger, [placed], result.tendon_N, mu=friction.get("mu", 0.0))


@dataclasses.dataclass(frozen=True)
class DesignRegion:
    """The stable region of one finger of a design (``label``: "before" or "after"; its plane is
    ``region.plane``)."""

    label: str
    region: Region


def design_regions(result, resolution: int = 201) -> list[DesignRegion]:
    """The region of the first set of a `DesignResult` on the pip-dip plane, before and after."""
    contacts = result.sets[0]
    regions = []
    for finger, label in ((result.finger_before, "before"), (result.finger_after, "after")):
        plane = pip_dip_plane(finger, resolution)
        regions.append(DesignRegion(label, region(finger, contacts, result.tendon_N, result.reduction, plane)))
    return regions
