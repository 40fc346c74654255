"""Every figure of drake-hand, drawn with one matplotlib backend and one style.

The computation modules (`drake_hand.physics`, `drake_hand.studies`,
`drake_hand.optimization`) import no matplotlib: they return result objects,
and the functions here draw them. Each function takes a result (or plain
arrays), a target path, and returns the path of the PNG it wrote atomically
(`drake_hand.output.save_figure_atomic`). Nothing here solves nor imports a
solver, a study or an optimization program: results are read by attribute, and
what a figure needs beyond its result is computed by the caller
(`drake_hand.studies.figure_data`).

Figures:

* `plot_regions`, `plot_ranking`: stable regions of the three-contact sets (article Fig. 4);
* `plot_placement`: the object-placement map;
* `plot_sweep`: the tendon sweep (article Fig. 3);
* `plot_friction`: the friction study (Coulomb maps at every mu, where the fixed ratio differs);
* `plot_finger_rest`: the finger at rest on its objects (any shape: their sections in its plane);
* `plot_plan`, `plot_design`, `plot_fit`: planning, design and identification;
* `plot_sensor_pins`, `plot_grasp_histories`, `plot_random_vs_planned`: the article's
  experiments (Fig. 5, 7, 8; `drake_hand.studies.experiments`);
* `plot_hand_grasp`: the hand on its object (any shape: its outlines) with the contact forces (the
  envelope plans' figures: `drake_hand.viz.hand_figures`).

Objects are drawn as `drake_hand.viz.outlines` gives them: the finger's figures draw an object's
section by the finger's plane (a cylinder's or a sphere's circle, a box's polygon, a mesh's convex
section), the hand's its outline seen along the palm's axes.
"""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window: the one backend setup of the project

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch, Polygon, Rectangle  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from drake_hand.article import RECOMMENDED_SET, SEC41_FORCES_N, SEC42_RANKING  # noqa: E402
from drake_hand.output import contact_label, save_figure_atomic  # noqa: E402
from drake_hand.physics.model.finger import Finger  # noqa: E402
from drake_hand.physics.model.kinematics import chain_pose  # noqa: E402
from drake_hand.viz.outlines import contact_direction, grasp_object, outline, section  # noqa: E402
from drake_hand.viz.palette import AXIS_LABELS, CONTACT_SETS, DIGIT_COLORS, FIGURE_DPI, FULL_WIDTH_in  # noqa: E402

# The one style of every figure; applied per figure so that it never leaks into a caller's plots.
STYLE = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 7,
    "grid.alpha": 0.3,
    "image.origin": "lower",
}
# Colour scale of the margin fields (N): clipped to +-1 so that small margins stay visible.
MARGIN_CLIP_N = 1.0
MARGIN_COLORMAP = "RdBu"


def _styled(draw):
    """Runs a plot function inside the project's style."""
    @functools.wraps(draw)
    def wrapped(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return draw(*args, **kwargs)
    return wrapped


def _draw_section(axis, item, *, scale: float = 1e3, **style) -> bool:
    """The object's section by the finger plane (z = 0), in mm by default; False when the plane misses it."""
    polygon = section(item)
    if polygon is None:
        return False
    axis.add_patch(Polygon(scale * polygon, closed=True, **({"fill": False, "lw": 2, "color": "0.3"} | style)))
    return True


def _margin_image(axis, margin_N: np.ndarray, x: np.ndarray, y: np.ndarray):
    return axis.imshow(np.clip(margin_N, -MARGIN_CLIP_N, MARGIN_CLIP_N), extent=[x[0], x[-1], y[0], y[-1]],
                       aspect="auto", cmap=MARGIN_COLORMAP, vmin=-MARGIN_CLIP_N, vmax=MARGIN_CLIP_N)


# -- stable regions (drake_hand.studies.regions) ---------------------------------------------------------


@_styled
def plot_regions(regions, plane: str, tendon_N: float, path: Path) -> Path:
    """Fig. 4 style: one panel per set; margin field (elastic) with both reductions' stable boundaries."""
    chosen = {(r.contacts, r.reduction): r for r in regions if r.plane.name == plane and r.tendon_N == tendon_N}
    sets = sorted({contacts for contacts, _ in chosen}, key=lambda c: (c[1], c[0]))
    columns = 4
    rows = -(-len(sets) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(FULL_WIDTH_in, 2.9 * rows + 0.7), squeeze=False)
    image = None
    for axis, contacts in zip(axes.flat, sets):
        elastic, contact = chosen[(contacts, "elastic")], chosen[(contacts, "contact")]
        x, y = elastic.plane.x, elastic.plane.y
        image = _margin_image(axis, elastic.margin_N, x, y)
        for item, style, color in ((elastic, "-", "k"), (contact, "--", "m")):
            if np.any(item.stable) and not np.all(item.stable):
                axis.contour(x, y, item.stable.astype(float), levels=[0.5], colors=color, linestyles=style)
        axis.set_title(f"{contact_label(contacts)}: stable area\nelastic {elastic.stable_area:.3g}, "
                       f"contact {contact.stable_area:.3g} {elastic.plane.units}", fontsize=8)
        axis.set_xlabel(elastic.plane.x_label, fontsize=8)
        axis.set_ylabel(elastic.plane.y_label, fontsize=8)
    for axis in list(axes.flat)[len(sets):]:
        axis.axis("off")
    figure.subplots_adjust(hspace=0.75, wspace=0.45, left=0.07, right=0.88, top=0.86, bottom=0.1)
    if image is not None:
        figure.colorbar(image, cax=figure.add_axes([0.89, 0.2, 0.012, 0.6]),
                        label=f"margin min f [N] ('elastic', clipped to ±{MARGIN_CLIP_N:g})")
    figure.suptitle(f"Stable contact regions, plane '{plane}', T = {tendon_N:g} N\nblack: 'elastic' boundary, "
                    "magenta dashed: 'contact' boundary (stable side: margin > 0)", fontsize=10)
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


def _article_ranking_text() -> str:
    """The article's largest and smallest sets, from `drake_hand.article.SEC42_RANKING`."""
    ranks = [rank for _, rank in SEC42_RANKING]
    largest = [contact_label(c) for c, rank in SEC42_RANKING if rank == min(ranks)]
    smallest = [contact_label(c) for c, rank in SEC42_RANKING if rank == max(ranks)]
    return f"article: largest {' and '.join(largest)}; smallest {' and '.join(smallest)}"


@_styled
def plot_ranking(regions, path: Path) -> Path:
    """Stable area of every set, per plane, tension and reduction."""
    planes = list(dict.fromkeys(r.plane.name for r in regions))  # in the order of the study
    figure, axes = plt.subplots(1, len(planes), figsize=(FULL_WIDTH_in, 4.0), squeeze=False)
    for axis, plane in zip(axes.flat, planes):
        chosen = [r for r in regions if r.plane.name == plane]
        sets = sorted({r.contacts for r in chosen})
        variants = sorted({(r.reduction, r.tendon_N) for r in chosen})
        width = 0.8 / len(variants)
        for k, (reduction, tendon) in enumerate(variants):
            areas = [next(r.stable_area for r in chosen if r.contacts == c and r.reduction == reduction
                          and r.tendon_N == tendon) for c in sets]
            axis.bar(np.arange(len(sets)) + (k - (len(variants) - 1) / 2) * width, areas, width=width,
                     label=f"{reduction}, T = {tendon:g} N")
        axis.set_xticks(np.arange(len(sets)))
        axis.set_xticklabels([contact_label(c) for c in sets], rotation=40, ha="right")
        axis.set_ylabel(f"stable area [{chosen[0].plane.units}]")
        axis.set_title(f"plane '{plane}'")
        axis.grid(axis="y")
    # One legend for both panels, below them: none covers a bar.
    handles, labels = axes.flat[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    figure.suptitle(f"Stable area of the 8 three-contact sets ({_article_ranking_text()})", fontsize=10)
    figure.tight_layout(rect=(0, 0.07, 1, 1))
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


# -- placement map (drake_hand.studies.placement) --------------------------------------------------------


@_styled
def plot_placement(grid, points, tendon_N: float, path: Path) -> Path:
    """The map: colour = contact set reached, circle = a pressed contact on every phalanx,
    star = the article's recommended set reached."""
    labels = sorted({p.label for p in points}, key=lambda s: (len(s), s))
    index = {label: i for i, label in enumerate(labels)}
    shape = (len(grid.height_m), len(grid.x_m))
    codes = np.array([index[p.label] for p in points]).reshape(shape)
    every = np.array([p.every_phalanx for p in points]).reshape(shape)
    recommended = np.array([p.contacts == RECOMMENDED_SET for p in points]).reshape(shape)
    x_mm, h_mm = 1e3 * np.asarray(grid.x_m), 1e3 * np.asarray(grid.height_m)
    figure, axis = plt.subplots(figsize=(FULL_WIDTH_in, 5.0))
    dx = (x_mm[1] - x_mm[0]) if len(x_mm) > 1 else 1.0
    dh = (h_mm[1] - h_mm[0]) if len(h_mm) > 1 else 1.0
    extent = [x_mm[0] - dx / 2, x_mm[-1] + dx / 2, h_mm[0] - dh / 2, h_mm[-1] + dh / 2]
    axis.imshow(codes, extent=extent, cmap=CONTACT_SETS.colormap(labels), vmin=-0.5, vmax=len(labels) - 0.5,
                aspect="auto", interpolation="nearest")
    X, H = np.meshgrid(x_mm, h_mm)
    axis.scatter(X[every], H[every], marker="o", s=14, facecolors="none", edgecolors="k", linewidths=0.8,
                 label="a pressed contact on every phalanx")
    axis.scatter(X[recommended], H[recommended], marker="*", s=70, c="gold", edgecolors="k", linewidths=0.6,
                 label=f"{contact_label(RECOMMENDED_SET)} reached")
    handles = [Patch(color=CONTACT_SETS.color(label), label=label) for label in labels]
    legend = axis.legend(handles=handles, title="contact set", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axis.add_artist(legend)
    axis.legend(loc="lower left", bbox_to_anchor=(1.01, 0.0))
    axis.set_xlabel(AXIS_LABELS["center_x"] if getattr(grid, "object_text", None) is None else
                    "object centre x [mm] (along the straight finger)")
    axis.set_ylabel(AXIS_LABELS["height"])
    text = getattr(grid, "object_text", None)
    placed = f"a D = {1e3 * grid.diameter_m:.0f} mm cylinder" if text is None else \
        "the object " + ",".join(Path(item).name for item in text.split(",")) + " (centre moved, h its lowest point)"
    axis.set_title(f"Where the closing finger grips {placed}\n(T = {tendon_N:g} N, from the open finger)", fontsize=10)
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


# -- friction study (drake_hand.studies.friction) --------------------------------------------------------


@_styled
def plot_friction(data: dict, path: Path) -> Path:
    """One map per (cylinder, mu): colour = contact set of the Coulomb closing, x = the article's fixed
    ratio reaches another set there, white = the Coulomb closing failed, o = the fixed-ratio equilibrium
    failed (`drake_hand.studies.friction` data)."""
    mus = data["settings"]["mus"]
    labels = sorted({"+".join(map(str, r["contacts"])) or "none" for d in data["diameters"] for p in d["points"]
                     for r in p["coulomb"] if not r["error"]}, key=lambda s: (s.count("+"), s))
    index = {label: i for i, label in enumerate(labels)}
    colors = CONTACT_SETS.colormap(labels)
    rows, columns = len(data["diameters"]), len(mus)
    width_in = max(FULL_WIDTH_in, 2.6 * columns + 1.8)
    figure, axes = plt.subplots(rows, columns, figsize=(width_in, 2.5 * rows + 0.6), squeeze=False)
    for row, diameter in enumerate(data["diameters"]):
        x_mm, h_mm = 1e3 * np.array(diameter["x_m"]), 1e3 * np.array(diameter["height_m"])
        shape = (len(h_mm), len(x_mm))
        for column, mu in enumerate(mus):
            axis = axes[row, column]
            codes = np.full(shape, np.nan)
            differs = np.zeros(shape, dtype=bool)
            fixed_failed = np.zeros(shape, dtype=bool)
            for k, point in enumerate(diameter["points"]):
                coulomb, fixed = point["coulomb"][column], point["fixed"][column]
                i, j = divmod(k, len(x_mm))
                fixed_failed[i, j] = bool(fixed["error"])
                if not coulomb["error"]:
                    codes[i, j] = index["+".join(map(str, coulomb["contacts"])) or "none"]
                    differs[i, j] = not fixed["error"] and fixed["contacts"] != coulomb["contacts"]
            dx = x_mm[1] - x_mm[0] if len(x_mm) > 1 else 1.0
            dh = h_mm[1] - h_mm[0] if len(h_mm) > 1 else 1.0
            axis.set_facecolor("white")
            axis.imshow(np.ma.masked_invalid(codes), cmap=colors, vmin=-0.5, vmax=len(labels) - 0.5,
                        extent=[x_mm[0] - dx / 2, x_mm[-1] + dx / 2, h_mm[0] - dh / 2, h_mm[-1] + dh / 2],
                        aspect="auto", interpolation="nearest")
            X, H = np.meshgrid(x_mm, h_mm)
            axis.scatter(X[differs], H[differs], marker="x", s=18, c="k", linewidths=0.8)
            axis.scatter(X[fixed_failed], H[fixed_failed], marker="o", s=18, facecolors="none", edgecolors="k",
                         linewidths=0.8)
            axis.set_title(f"D = {1e3 * diameter['diameter_m']:.0f} mm, μ = {mu:g}")
    handles = [Patch(color=CONTACT_SETS.color(label),
                     label=label if label == "none" else "{" + label.replace("+", ",") + "}") for label in labels]
    handles.append(plt.Line2D([], [], marker="x", color="k", linestyle="", label="fixed ratio: another set"))
    handles.append(plt.Line2D([], [], marker="o", color="k", markerfacecolor="none", linestyle="",
                              label="fixed ratio failed"))
    handles.append(Patch(facecolor="white", edgecolor="k", label="Coulomb closing failed"))
    figure.legend(handles=handles, loc="center right", title="Coulomb contact set")
    figure.supxlabel(AXIS_LABELS["center_x"], fontsize=9)  # one label per axis for every panel
    figure.supylabel(AXIS_LABELS["height"], fontsize=9)
    figure.suptitle(f"Friction study: contact sets of the quasi-static Coulomb closing to T = "
                    f"{data['settings']['tendon_N']:g} N (η = {1e3 * data['settings']['eta_m']:g} mm)", fontsize=10)
    figure.tight_layout(rect=(0, 0, 1 - 1.7 / width_in, 0.95))
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


# -- tendon sweep (drake_hand.studies.sweep) -------------------------------------------------------------


@_styled
def plot_sweep(sweeps, path: Path) -> Path:
    """Fig. 3 style: one panel per link, force against tendon force; a bar chart at T_final."""
    columns = 4
    panels = len(sweeps) + 1
    rows = -(-panels // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(FULL_WIDTH_in, 2.7 * rows + 0.5), squeeze=False)
    for axis, sweep in zip(axes.flat, sweeps):
        j = sweep.link - 1
        coulomb = (sweep.friction or {}).get("model") == "coulomb"
        solved = f"Coulomb closing, μ = {sweep.friction['mu']:g}" if coulomb else "equilibrium (all joints free)"
        axis.plot(sweep.tendon_N, sweep.forces_N[:, j], "o-", color="C0", ms=3, label=solved)
        for other in range(sweep.forces_N.shape[1]):
            if other != j and np.any(sweep.forces_N[:, other] > 0):
                axis.plot(sweep.tendon_N, sweep.forces_N[:, other], "-", lw=1, color="C3",
                          label=f"link {other + 1} (also touched)")
        axis.plot(sweep.tendon_N, sweep.closed_form_contact_N, "--", color="C2", label="closed form, 'contact' rule")
        axis.plot(sweep.tendon_N, sweep.closed_form_elastic_N, ":", color="C1", label="closed form, 'elastic' rule")
        article = SEC41_FORCES_N.get(sweep.link)
        if article is not None:
            axis.plot([sweep.tendon_N[-1]], [article], "k*", ms=9, label="article §4.1")
        axis.set_title(f"contact on link {sweep.link} (D = {1e3 * sweep.cylinder.diameter_m:.0f} mm)")
        axis.set_xlabel("tendon force T [N]")
        axis.set_ylabel(f"f_{sweep.link} [N]")
        axis.grid()
        axis.legend(fontsize=6, loc="upper left")
    bars = axes.flat[len(sweeps)]
    links = [s.link for s in sweeps]
    bars.bar(np.array(links) - 0.2, [s.forces_N[-1, s.link - 1] for s in sweeps], width=0.4, label="ours")
    article = [SEC41_FORCES_N.get(link) for link in links]
    bars.bar(np.array(links) + 0.2, [a if a is not None else 0 for a in article], width=0.4, color="k",
             alpha=0.6, label="article (where given)")
    bars.set_xticks(links)
    bars.set_xlabel("link")
    bars.set_ylabel(f"force at T = {sweeps[0].tendon_N[-1]:g} N [N]")
    bars.set_title("force per link\nat the final tendon force")
    bars.legend()
    for axis in list(axes.flat)[panels:]:
        axis.axis("off")
    figure.suptitle(f"Tendon sweep: single contact at mid-link from T = {sweeps[0].tendon_N[0]:g} N "
                    "(article Fig. 3 study; our model's parameters, not the article's)", fontsize=10)
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


# -- planning, design, identification (drake_hand.optimization) -----------------------------------------


def _finger_at_rest(axis, finger: Finger, q_rad, contacts, objects, arrow_mm_per_N: float) -> None:
    """The finger's joints and tip at ``q_rad``, the objects' sections, and each contact's normal force as an
    arrow from its point along the push direction (`outlines.contact_direction`), in mm."""
    pose = chain_pose(finger, np.asarray(q_rad, dtype=float))
    tip = pose.point(finger.num_links, finger.link_lengths_m[-1], 0.0)
    points = 1e3 * np.vstack([pose.joints, tip])
    axis.plot(points[:, 0], points[:, 1], "-o", color="C1", lw=6, ms=4, solid_capstyle="round")
    for item in objects:
        _draw_section(axis, item)
    for contact in contacts:
        start = 1e3 * np.asarray(contact.point_m)
        direction = arrow_mm_per_N * contact.normal_force_N * contact_direction(
            objects[contact.object], contact.point_m, finger, q_rad, contact.link)
        axis.arrow(*start, *direction, width=0.4, color="C3", length_includes_head=True)
        axis.annotate(f"{contact.link}: {contact.normal_force_N:.2f} N", start, fontsize=8)


@_styled
def plot_finger_rest(finger: Finger, q_rad, contacts, objects, path, title: str = "") -> Path:
    """The finger at rest (joint angles ``q_rad``) on ``objects`` (planar `Cylinder`s or `shapes.GraspObject`s
    of any shape, finger base frame; each drawn as its section by the finger's plane) with the contacts'
    normal forces (`Contact` records; ``object`` indexes ``objects``)."""
    arrow_mm_per_N = 20.0
    figure, axis = plt.subplots(figsize=(6.5, 5.5))
    if finger.palm_box_m is not None:
        (x0, x1), (y0, y1) = finger.palm_box_m
        axis.add_patch(Rectangle((1e3 * x0, 1e3 * y0), 1e3 * (x1 - x0), 1e3 * (y1 - y0), color="0.6"))
    _finger_at_rest(axis, finger, q_rad, contacts, list(objects), arrow_mm_per_N)
    kinds = ", ".join(grasp_object(item).kind for item in objects) or "no object"
    axis.set_title((title + "\n" if title else "") + f"{kinds}: section in the finger plane; arrows "
                   f"{arrow_mm_per_N:g} mm per N")
    axis.set_aspect("equal")
    axis.autoscale_view()
    axis.set_xlabel(AXIS_LABELS["x"])
    axis.set_ylabel(AXIS_LABELS["y"])
    axis.grid()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


@_styled
def plot_plan(finger: Finger, result, rest, path) -> Path:
    """The finger at rest on the planned placement (a `PlanResult`), with the contact forces.

    ``rest``: the closing's rest state on that placement (``q_rad``, ``contacts``;
    `drake_hand.studies.figure_data.plan_rest_state`), None when the plan found no placement."""
    arrow_mm_per_N = 20.0
    figure, axis = plt.subplots(figsize=(6.5, 5.5))
    shown = result.placement or result.best_found
    if finger.palm_box_m is not None:
        (x0, x1), (y0, y1) = finger.palm_box_m
        axis.add_patch(Rectangle((1e3 * x0, 1e3 * y0), 1e3 * (x1 - x0), 1e3 * (y1 - y0), color="0.6"))
    if shown is not None and rest is not None:
        _finger_at_rest(axis, finger, rest.q_rad, rest.contacts, [result.placed(shown.center_m)], arrow_mm_per_N)
    verdict = (f"margin {result.placement.margin_N:.3f} N, stays pressed down to T = {result.min_tendon_N:.2f} N"
               if result.achievable and result.min_tendon_N is not None else
               f"margin {result.placement.margin_N:.3f} N" if result.achievable else "NOT achievable")
    axis.set_title(f"Plan for {contact_label(result.target)}, {result.object_label}, "
                   f"T = {result.tendon_N:g} N: {verdict}\n(arrows: {arrow_mm_per_N:g} mm per N)")
    axis.set_aspect("equal")
    axis.set_xlabel(AXIS_LABELS["x"])
    axis.set_ylabel(AXIS_LABELS["y"])
    axis.grid()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


@_styled
def plot_design(result, regions, path: str | Path) -> Path:
    """Before/after stable regions of the first set of a `DesignResult` (``regions``: its
    `drake_hand.studies.figure_data.design_regions`), and the sensitivity bars."""
    figure, axes = plt.subplots(1, 3, figsize=(FULL_WIDTH_in, 3.6))
    contacts = result.sets[0]
    for axis, entry in zip(axes[:2], regions):
        item, plane = entry.region, entry.region.plane
        _margin_image(axis, item.margin_N, plane.x, plane.y)
        if np.any(item.stable) and not np.all(item.stable):
            axis.contour(plane.x, plane.y, item.stable.astype(float), levels=[0.5], colors="k")
        axis.set_title(f"{entry.label}: {contact_label(contacts)}\nstable area {item.stable_area:.4g} {plane.units}")
        axis.set_xlabel(plane.x_label)
        axis.set_ylabel(plane.y_label)
    names = list(result.sensitivity)
    axes[2].barh(names, [result.sensitivity[n] for n in names])
    axes[2].set_xlabel(f"stable-area change per +5 % [{result.units}]")
    axes[2].xaxis.set_major_locator(MaxNLocator(4))
    axes[2].set_title("sensitivity at the optimum")
    figure.suptitle(f"Finger design, T = {result.tendon_N:g} N, '{result.reduction}' reduction "
                    f"(weighted area {result.area_before:.4g} -> {result.area_after:.4g} {result.units})",
                    fontsize=10)
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


@_styled
def plot_fit(fit, data, path, data_label: str = "measured force [N]") -> Path:
    """The data's forces against the fitted model's, one colour per link (a `Fit` and its data rows;
    ``data_label`` names where the data come from, e.g. the article's numbers)."""
    measured = np.array([m.force_N for m in data])
    fitted = measured - fit.residuals_N
    figure, axis = plt.subplots(figsize=(6.5, 5))
    links = sorted({m.link for m in data})
    for index, link in enumerate(links):
        rows = [k for k, m in enumerate(data) if m.link == link]
        tensions = ", ".join(f"{data[k].tendon_N:g}" for k in rows)
        axis.plot(measured[rows], fitted[rows], "os^vD<>"[index % 7], color=f"C{index}", ms=6,
                  label=f"link {link} (T = {tensions} N)")
    top = 1.1 * max(float(np.max(measured)), float(np.max(fitted)), 1e-3)
    axis.plot([0, top], [0, top], "k--", lw=1, label="fit = data")
    axis.set_xlabel(data_label)
    axis.set_ylabel("fitted model force [N]")
    axis.set_title(f"Identification ({fit.reduction} rule): RMS residual {fit.rms_N:.3g} N")
    axis.legend(fontsize=7, loc="upper left")
    axis.grid()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


# -- the article's experiments (drake_hand.studies.experiments) ----------------------------------------


@_styled
def plot_sensor_pins(result, path) -> Path:
    """Fig. 5 style: one panel per pair of links, pin force against tendon force (a `SensorPinResult`)."""
    figure, axes = plt.subplots(1, len(result.pairs), figsize=(FULL_WIDTH_in, 3.6), squeeze=False)
    for axis, pair in zip(axes.flat, result.pairs):
        for colour, link in zip(("C0", "C3"), pair):
            curve = result.curve(link)
            axis.plot(curve.tendon_N, curve.force_N, "-", color=colour, lw=2, label=f"link {link}: closing on the pin")
            axis.plot(curve.tendon_N, curve.closed_form_contact_N, "--", color=colour, lw=1,
                      label=f"link {link}: closed form, 'contact' rule")
            axis.plot(curve.tendon_N, curve.closed_form_elastic_N, ":", color=colour, lw=1,
                      label=f"link {link}: closed form, 'elastic' rule")
            article = SEC41_FORCES_N.get(link)
            if article is not None:
                axis.plot([result.tendon_final_N], [article], "*", color=colour, ms=9, mec="k",
                          label=f"link {link}: article Sec. 4.1")
        axis.set_title(f"sensor pin under link {pair[0]},\nthen link {pair[1]} (μ = {result.mu:g})")
        axis.set_xlabel("tendon force T [N]")
        axis.set_ylabel("pin force [N]")
        axis.grid()
        axis.legend(fontsize=5.5, loc="upper left")
    figure.suptitle(f"Fig. 5 in simulation: a stiff pin at mid-link, first touched at T = {result.tendon_onset_N:g} N",
                    fontsize=10)
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


def _history_panel(axis, history, x_label: str) -> None:
    if history is None or history.error or not len(history.forces_N):
        axis.text(0.5, 0.5, "closing failed" if history is not None and history.error else "no closing",
                  ha="center", va="center", transform=axis.transAxes)
        return
    for link in range(history.forces_N.shape[1]):
        if np.any(history.forces_N[:, link] > 0):
            axis.plot(history.axis, history.forces_N[:, link], "-", color=f"C{link}", lw=1.5, label=f"f{link + 1}")
    axis.set_xlabel(x_label)
    axis.grid()
    axis.legend(fontsize=6, loc="upper left")


@_styled
def plot_grasp_histories(result, path, source: str = "quasistatic-tension") -> Path:
    """Fig. 7 style: rows of diameters, columns of planned sets; every link's contact force along one
    kind of closing (``source``: ``quasistatic-tension``, ``quasistatic-motor`` or ``simulation``)."""
    diameters = sorted({run.planned.diameter_m for run in result.runs})
    targets = sorted({run.planned.target for run in result.runs})
    # One time axis for every panel: a closing that ends early shows where it ended, not a shorter axis.
    figure, axes = plt.subplots(len(diameters), len(targets), figsize=(FULL_WIDTH_in, 2.5 * len(diameters) + 0.5),
                                squeeze=False, sharex=True)
    x_label = {"quasistatic-tension": "tendon T / T_final", "quasistatic-motor": "excursion / final excursion",
               "simulation": "time [s]"}[source]
    for run in result.runs:
        axis = axes[diameters.index(run.planned.diameter_m), targets.index(run.planned.target)]
        _history_panel(axis, run.history(source), x_label)
        state = "planned" if run.planned.achievable else "NOT achievable, best found"
        axis.set_title(f"D = {1e3 * run.planned.diameter_m:.0f} mm, {contact_label(run.planned.target)}: {state}",
                       fontsize=8)
        axis.set_ylabel("contact force [N]")
    figure.suptitle(f"Fig. 7 in simulation ({source}, mu = {result.mu:g}, T = {result.tendon_N:g} N)", fontsize=10)
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)


@_styled
def plot_random_vs_planned(results, path) -> Path:
    """Fig. 8 style: per diameter, the number of contacts and the force margin of random placements
    (a list of `RandomVsPlanned`), the planned placement marked."""
    figure, (counts, margins) = plt.subplots(1, 2, figsize=(FULL_WIDTH_in, 3.6))
    width = 0.8 / max(1, len(results))
    for index, entry in enumerate(results):
        numbers = [len(o.contacts) for o in entry.random if not o.error]
        values, frequency = np.unique(numbers, return_counts=True)
        counts.bar(values + (index - (len(results) - 1) / 2) * width, frequency / max(1, len(numbers)), width=width,
                   color=f"C{index}", label=f"D = {1e3 * entry.diameter_m:.0f} mm, random (N = {len(numbers)})")
        position = 1 + index
        margins.scatter(np.full(len(entry.random), position) + 0.08 * np.random.default_rng(index).standard_normal(
            len(entry.random)), [o.margin_N for o in entry.random], s=10, color=f"C{index}", alpha=0.6)
        if entry.planned_outcome is not None:
            planned = len(entry.planned_outcome.contacts)  # drawn at its value, not at its bar's offset
            counts.axvline(planned, color=f"C{index}", ls=("--", ":", "-.", (0, (5, 1)))[index % 4], lw=1.5,
                           label=f"D = {1e3 * entry.diameter_m:.0f} mm, planned: {planned} contacts")
            margins.plot([position], [entry.planned_outcome.margin_N], "*", ms=12, color=f"C{index}", mec="k")
    counts.set_xlabel("number of contacts")
    counts.set_ylabel("fraction of random placements")
    counts.set_title("contacts: random (bars) vs planned (dashed)")
    counts.legend(fontsize=6)
    counts.grid()
    margins.set_xticks(range(1, len(results) + 1), [f"{1e3 * e.diameter_m:.0f} mm" for e in results])
    margins.set_ylabel("force margin (smallest contact force) [N]")
    margins.set_title("margin: random (dots) vs planned (star)")
    margins.grid()
    figure.suptitle("Fig. 8 in simulation: random against planned placements", fontsize=10)
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)




@_styled
def plot_hand_grasp(polylines: dict, cylinder, contacts, palm_box_m, path, title: str = "") -> Path:
    """The hand on its object, side view (along the palm's y) and top view (along its z).

    Args:
        polylines: digit -> (n + 1, 3) joints and tip in the palm frame (`model.hand.digit_polylines`).
        cylinder: the object: a `GraspCylinder` or a `shapes.GraspObject` of any shape (palm frame), drawn
            as its outline seen along each view's axis.
        contacts: `HandContact` records; each drawn as the force the hand applies on the object.
        palm_box_m: ((x0, x1), (y0, y1), (z0, z1)).
    """
    figure, (side, top) = plt.subplots(1, 2, figsize=(FULL_WIDTH_in, 4.4))
    (x0, x1), (y0, y1), (z0, z1) = palm_box_m
    side.add_patch(Rectangle((x0, z0), x1 - x0, z1 - z0, color="0.85", zorder=0))
    top.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.9", zorder=0))
    for axis, axes in ((side, (0, 2)), (top, (0, 1))):
        axis.add_patch(Polygon(outline(cylinder, axes), closed=True, fill=False, color="k", lw=1.2))
    for name, points in polylines.items():
        color = DIGIT_COLORS.get(name, "C5")
        side.plot(points[:, 0], points[:, 2], "-o", color=color, ms=2.5, lw=2, label=name)
        top.plot(points[:, 0], points[:, 1], "-o", color=color, ms=2.5, lw=2)
    forces = [c_.force_N for c_ in contacts]
    scale = 0.03 / max([float(np.linalg.norm(f)) for f in forces] + [1e-9])  # the largest arrow 30 mm
    for contact, force in zip(contacts, forces):
        p = np.asarray(contact.point_m)
        color = DIGIT_COLORS.get(contact.digit, "C5")
        side.annotate("", xy=(p[0] + scale * force[0], p[2] + scale * force[2]), xytext=(p[0], p[2]),
                      arrowprops={"arrowstyle": "->", "color": color, "lw": 1.2})
        top.annotate("", xy=(p[0] + scale * force[0], p[1] + scale * force[1]), xytext=(p[0], p[1]),
                     arrowprops={"arrowstyle": "->", "color": color, "lw": 1.2})
    for axis, (label_x, label_y) in ((side, ("x (toward the fingers) [m]", "z (out of the palm) [m]")),
                                     (top, ("x [m]", "y (toward the little finger) [m]"))):
        axis.set_aspect("equal")
        axis.set_xlabel(label_x)
        axis.set_ylabel(label_y)
        axis.grid()
        axis.autoscale_view()
    side.set_title("side view (palm y into the page)")
    top.set_title("top view (looking at the palm)")
    side.legend(loc="upper left", fontsize=6)
    largest = max([float(np.linalg.norm(f)) for f in forces], default=0.0)
    figure.suptitle((title + "; " if title else "") + f"arrows: contact forces on the object (largest {largest:.2f} N "
                    "= 30 mm)", fontsize=9)
    figure.tight_layout()
    return save_figure_atomic(figure, path, dpi=FIGURE_DPI)
