"""Figures of the hand's envelope grasps: the planned grasp from two views with a force arrow per
phalanx, and the arm's placement error against random placements.

Everything drawn comes from the plan's JSON (`drake_hand.optimization.envelope.EnvelopePlan.as_dict`,
`perturb_plan`): the digits' joint angles (placed on the hand's plant for their polylines: forward
kinematics only), the object at rest (shape, position, rotation matrix) and the contacts (point,
normal force, friction vector). Nothing here solves.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon, Rectangle  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from drake_hand.physics.geometry import shapes  # noqa: E402
from drake_hand.physics.model.hand import Hand, digit_polylines, load_hand_plant, set_digit_positions  # noqa: E402
from drake_hand.viz import plots  # noqa: E402
from drake_hand.viz.outlines import surface_points_O  # noqa: E402
from drake_hand.viz.palette import DIGIT_COLORS, FIGURE_DPI, FULL_WIDTH_in  # noqa: E402

# The largest force arrow's length (m) in the figures.
ARROW_m = 0.03


def object_points_m(record: dict) -> np.ndarray:
    """Points of the object's surface in the palm frame from its JSON record (`GraspObject.as_dict`): those of
    `outlines.surface_points_O` (their hull is the shape's outline) at the record's pose."""
    points_O = surface_points_O(shapes.shape_from_dict(record["shape"]))
    return points_O @ np.asarray(record["rotation_matrix"]).T + np.asarray(record["position_m"])


def _outline(axis, points_2d: np.ndarray) -> None:
    hull = ConvexHull(points_2d)
    axis.add_patch(Polygon(points_2d[hull.vertices], closed=True, fill=True, facecolor=(0.9, 0.75, 0.3, 0.35),
                           edgecolor="k", lw=1.0, zorder=1))


def contact_forces(grasp: dict) -> list[tuple[str, int, np.ndarray, np.ndarray]]:
    """(digit, link, point, force on the object) of every contact of a grasp's JSON (fingers and palm)."""
    forces = []
    for finger in grasp["fingers"]:
        for c in finger["contacts"]:
            force = c["normal_force_N"] * np.asarray(c["normal"]) + np.asarray(c["friction_vector_N"])
            forces.append((finger["name"], c["link"], np.asarray(c["point_m"]), force))
    for c in grasp["palm_contacts"]:
        friction = c.get("friction_vector_N", c.get("friction_N"))
        friction = np.asarray(friction if isinstance(friction, list) else [0.0, 0.0, 0.0])
        forces.append(("palm", 0, np.asarray(c["point_m"]), c["normal_force_N"] * np.asarray(c["normal"]) + friction))
    return forces


def hand_polylines(hand: Hand, grasp: dict) -> dict[str, np.ndarray]:
    """The digits' polylines (joints and tips, palm frame) at a grasp's joint angles (forward kinematics)."""
    plant, _ = load_hand_plant(hand.model)
    context = plant.CreateDefaultContext()
    set_digit_positions(plant, context, hand, {k: np.asarray(v) for k, v in grasp["q_rad"].items()},
                        {k: np.asarray(v) for k, v in grasp["servo_rad"].items()})
    return digit_polylines(plant, context, hand)


def draw_grasp(side, top, hand: Hand, grasp: dict, *, title: str = "") -> None:
    """The grasp on two axes: side view (x-z, along the palm's y) and top view (x-y, onto the palm), the object
    at rest, the digits (their touching links in the legend), and per contact the force the hand applies on
    the object."""
    (x0, x1), (y0, y1), (z0, z1) = hand.palm_box_m
    side.add_patch(Rectangle((x0, z0), x1 - x0, z1 - z0, color="0.85", zorder=0))
    top.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.9", zorder=0))
    points = object_points_m(grasp["object"])
    _outline(side, points[:, [0, 2]])
    _outline(top, points[:, [0, 1]])
    forces = contact_forces(grasp)
    for name, polyline in hand_polylines(hand, grasp).items():
        color = DIGIT_COLORS.get(name, "C5")
        links = "+".join(str(link) for digit, link, *_ in forces if digit == name) or "-"
        side.plot(polyline[:, 0], polyline[:, 2], "-o", color=color, ms=2.5, lw=2, label=f"{name} (links {links})",
                  zorder=2)
        top.plot(polyline[:, 0], polyline[:, 1], "-o", color=color, ms=2.5, lw=2, zorder=2)
    scale = ARROW_m / max([float(np.linalg.norm(f)) for *_, f in forces] + [1e-9])
    for digit, _, p, force in forces:
        color = DIGIT_COLORS.get(digit, "C5")
        for axis, (i, j) in ((side, (0, 2)), (top, (0, 1))):
            axis.annotate("", xy=(p[i] + scale * force[i], p[j] + scale * force[j]), xytext=(p[i], p[j]),
                          arrowprops={"arrowstyle": "->", "color": color, "lw": 1.4}, zorder=3)
    for axis, labels in ((side, ("x (toward the fingers) [m]", "z (out of the palm) [m]")),
                         (top, ("x [m]", "y (toward the little finger) [m]"))):
        axis.set_aspect("equal")
        axis.xaxis.set_major_locator(MaxNLocator(5))   # an object turned across the palm makes the top view narrow
        axis.set_xlabel(labels[0])
        axis.set_ylabel(labels[1])
        axis.grid(alpha=0.4)
    side.set_title(title or "side view", fontsize=8)
    top.set_title(f"top view (arrows: force on the object, largest {1e3 * ARROW_m:g} mm = "
                  f"{max([float(np.linalg.norm(f)) for *_, f in forces] + [0.0]):.2g} N)", fontsize=8)
    side.legend(fontsize=6, loc="upper left")


def _grasp_title(plan: dict) -> str:
    planned = plan["planned"]
    v = planned["variables"]
    return (f"{plan['object']['text']}: {'held' if planned['held'] else 'dropped'}, {planned['enveloping']} fingers on "
            f">= 2 phalanges, eps {planned['epsilon']:.3g}; yaw {v['yaw_rad']:.2f} rad, thumb x{v['thumb_ratio']:.2f}")


def plot_envelope_grasp(hand: Hand, plan: dict, path) -> Path:
    """The planned envelope grasp of ``plan`` (`EnvelopePlan.as_dict`) from two views, force arrows per phalanx."""
    figure, (side, top) = plt.subplots(1, 2, figsize=(FULL_WIDTH_in, 4.2))
    draw_grasp(side, top, hand, plan["planned"]["grasp"], title=_grasp_title(plan))
    figure.tight_layout()
    return plots.save_figure_atomic(figure, path, dpi=FIGURE_DPI)   # the project's one saving path


def draw_placement_error(axis, perturbation: dict) -> None:
    """Per placement (planned, perturbed, random) its mean links per digit against epsilon; held filled."""
    groups = (("random", "C7", "o"), ("perturbed", "C0", "s"))
    for group, color, marker in groups:
        outcomes = [o for o in perturbation["outcomes"] if o["group"] == group and not o.get("error")]
        for held in (True, False):
            chosen = [o for o in outcomes if bool(o["held"]) == held]
            if chosen:
                axis.scatter([o["links_per_digit"] for o in chosen], [o["epsilon"] for o in chosen], s=24,
                             marker=marker, color=color if held else "none", edgecolors=color,
                             label=f"{group}, {'held' if held else 'dropped'} ({len(chosen)})")
    planned = perturbation["planned"]
    axis.plot(planned["links_per_digit"], planned["epsilon"], "*", ms=16, color="C3", mec="k", label="planned")
    error = perturbation["error"]
    s = perturbation["summary"]
    fraction = s["perturbed"]["held_fraction"]
    axis.set_title(f"placement error {1e3 * error['position_m']:g} mm, {error['rotation_deg']:.3g} deg: "
                   f"held {'-' if fraction is None else f'{100 * fraction:.0f} %'}", fontsize=8)
    axis.set_xlabel("contacts per digit (mean over the digits)")
    axis.set_ylabel("Ferrari-Canny epsilon")
    axis.grid(alpha=0.4)
    axis.legend(fontsize=6)


def draw_search(axis, plan: dict) -> None:
    """The plan's evaluations in order with their score (Eq. 3 of the planner), the planned one starred."""
    scores = [e["score"] for e in plan["evaluations"]]
    valid = [i for i, value in enumerate(scores) if not plan["evaluations"][i].get("error")]
    axis.plot(valid, [scores[i] for i in valid], "o", ms=3, color="C0", label="grasp")
    axis.plot(valid, np.maximum.accumulate([scores[i] for i in valid]), "-", color="C1", label="best so far")
    if plan["best"] is not None:
        axis.plot(plan["best"], scores[plan["best"]], "*", ms=14, color="C3", mec="k", label="planned")
    axis.set_xlabel("evaluation")
    axis.set_ylabel("score")
    axis.set_title(f"search: {len(scores)} grasps, {plan['invalid']} invalid, {plan['failed']} failed", fontsize=8)
    axis.grid(alpha=0.4)
    axis.legend(fontsize=6)


def plot_envelope_plan(hand: Hand, plan: dict, perturbation: dict | None, path) -> Path:
    """``hand plan``'s figure: the planned grasp (two views) and the search's scores or the placement error."""
    figure, axes = plt.subplots(1, 3, figsize=(1.5 * FULL_WIDTH_in, 4.2))
    if plan["planned"] is not None:
        draw_grasp(axes[0], axes[1], hand, plan["planned"]["grasp"], title=_grasp_title(plan))
    else:
        for axis in axes[:2]:
            axis.text(0.5, 0.5, "no valid placement", ha="center", transform=axis.transAxes)
    if perturbation is not None:
        draw_placement_error(axes[2], perturbation)
    else:
        draw_search(axes[2], plan)
    figure.tight_layout()
    return plots.save_figure_atomic(figure, path, dpi=FIGURE_DPI)   # the project's one saving path
