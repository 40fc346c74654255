"""Planning commands: plan, design, identify, placement."""

from __future__ import annotations

import argparse
from pathlib import Path

from drake_hand.cli.base import (
    Command,
    _add_engine,
    _executor,
    _floats,
    _write_folder,
    register,
)
from drake_hand.cli.options import (
    _add_diameter_or_object,
    _add_friction,
    _add_reduction,
    _check_reach,
    _ints,
    _one_object,
    _target,
)
from drake_hand.errors import InputError
from drake_hand.output import human_parameter
from drake_hand.physics.geometry.objects import Cylinder, validate_cylinders
from drake_hand.physics.model.finger import Finger, load_finger
from drake_hand.physics.statics.equilibrium import FRICTION_MODES

# -- plan, design, identify: a result, its figure and its JSON in one folder ---------------------


def plan(args: argparse.Namespace) -> dict:
    """Where to place a cylinder (or an object of another shape) so that the target contact set holds with
    the largest margin."""
    from drake_hand.optimization.planning import plan_placement
    from drake_hand.studies.figure_data import plan_rest_state
    from drake_hand.viz.plots import plot_plan

    finger = load_finger(args.model)
    _one_object(args, "plan")
    if args.object is not None and args.mu and args.friction != "cone":
        raise InputError("--object with --mu needs --friction cone (the fixed ratio's equilibrium solver takes "
                         "cylinders)")
    box = None
    if args.box is not None:
        if len(args.box) != 4:
            raise InputError("--box takes x_min,x_max,y_min,y_max (m) of the object's centre")
        box = ((args.box[0], args.box[1]), (args.box[2], args.box[3]))
    result = plan_placement(finger, args.diameter, args.target, args.tendon, box=box, friction=args.friction,
                            mu=args.mu, eta_m=args.eta, object_text=args.object)  # progress lines per part
    return _write_folder(args.out, "plan", result.as_dict(),
                         lambda path: plot_plan(finger, result, plan_rest_state(finger, result), path))


def _plan_arguments(parser: argparse.ArgumentParser) -> None:
    _add_diameter_or_object(parser, "centred in the finger plane")
    parser.add_argument("--target", type=_target, default=[2, 6, 7],
                        help="contact set, e.g. 2,6,7, or 'best' (default 2,6,7)")
    parser.add_argument("--tendon", type=float, default=5.0, help="tendon tension in N (default 5)")
    parser.add_argument("--box", type=_floats, default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                        help="search box of the object's centre in m (default: the placement-map range)")
    parser.add_argument("--out", default="out/plan", help="output folder (default out/plan)")
    _add_friction(parser)


def _show_plan(payload: dict) -> None:
    best = payload["placement"] or payload["best_found"]
    placed = (payload["object"]["text"] if payload.get("object")
              else f"D = {1e3 * payload['diameter_m']:.0f} mm cylinder")
    if payload["achievable"]:
        print(f"place the {placed} at "
              f"({1e3 * best['center_m'][0]:.2f}, {1e3 * best['center_m'][1]:.2f}) mm: contacts "
              f"{best['contacts']}, forces " + ", ".join(f"{f:.3f}" for f in best["forces_N"])
              + f" N; stays pressed down to T = {payload['min_tendon_N']:.2f} N")
    else:
        print(payload["message"])
    print(f"{payload['equilibrium_solves']} equilibrium solves, {payload['programs']} programs, "
          f"{payload['wall_time_s']:.1f} s; plot {payload['plot']}")


register(Command("plan", "where to place a cylinder or an object so that a contact set holds best", plan,
                 arguments=_plan_arguments, show=_show_plan, outputs=(("out", "folder"),)))


def design(args: argparse.Namespace) -> dict:
    """Pulley radii and hinge stiffnesses that maximise the stable area of the chosen sets."""
    from drake_hand.optimization.design import Bounds, design_finger
    from drake_hand.studies.figure_data import design_regions
    from drake_hand.viz.plots import plot_design

    finger = load_finger(args.model)
    for name in ("radius_bounds", "stiffness_bounds"):
        if len(getattr(args, name)) != 2:
            raise InputError(f"--{name.replace('_', '-')} takes lower,upper")
    bounds = Bounds(tuple(args.radius_bounds), tuple(args.stiffness_bounds))
    sets = [tuple(s) for s in args.sets] if args.sets else [(2, 6, 7)]
    with _executor(args) as executor:  # a progress line per start
        result = design_finger(finger, sets=sets, weights=args.weights, tendon_N=args.tendon, bounds=bounds,
                               starts=args.starts, reduction=args.reduction, executor=executor)
    return _write_folder(args.out, "design", result.as_dict(),
                         lambda path: plot_design(result, design_regions(result), path))


def _design_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sets", type=_ints, action="append", metavar="A,B,7",
                        help="contact set to enlarge (repeatable; default 2,6,7)")
    parser.add_argument("--weights", type=_floats, default=None, help="one weight per --sets (default equal)")
    parser.add_argument("--tendon", type=float, default=5.0, help="tendon tension in N (default 5)")
    _add_reduction(parser)
    parser.add_argument("--radius-bounds", type=_floats, default=[0.002, 0.009], help="pulley radius bounds in m")
    parser.add_argument("--stiffness-bounds", type=_floats, default=[0.01, 0.1],
                        help="elastic-joint stiffness bounds in N m/rad")
    parser.add_argument("--starts", type=int, default=4, help="multi-start count (default 4)")
    parser.add_argument("--out", default="out/design", help="output folder (default out/design)")
    _add_engine(parser)


def _show_design(payload: dict) -> None:
    print(f"stable area {payload['area_before']:.4g} -> {payload['area_after']:.4g} {payload['area_units']}")
    for parameter in payload["parameters"]:
        print(f"  {parameter['name']:<16} {parameter['before']:.4g} -> {parameter['after']:.4g}")
    print("starts: " + ", ".join(f"{s['from']} {s['area']:.4g}" for s in payload["starts"]))
    print(f"plot {payload['plot']}")


register(Command("design", "pulley radii and hinge stiffnesses that enlarge the stable region", design,
                 arguments=_design_arguments, show=_show_design, outputs=(("out", "folder"),)))


def identify_command(args: argparse.Namespace) -> dict:
    """Least-squares fit of pulley radii, stiffnesses or contact positions to measured forces."""
    from drake_hand.optimization.identification import ARTICLE_DATA, Measurement, identify, read_measurements
    from drake_hand.viz.plots import plot_fit

    finger = load_finger(args.model)
    if (args.data is None) == (not args.article):
        raise InputError("give --data FILE.csv (columns link, tendon_N, force_N[, tendon_onset_N]) or --article")
    data = [Measurement(*row) for row in ARTICLE_DATA] if args.article else read_measurements(args.data, args.onset)
    fit = identify(finger, data, fit=tuple(args.fit.split(",")), reduction=args.reduction)
    return _write_folder(args.out, "identify", fit.as_dict(), lambda path: plot_fit(
        fit, data, path, data_label="the article's Sec. 4.1 force [N]" if args.article else "measured force [N]"))


def _identify_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", default=None, metavar="FILE.csv",
                        help="measurements: columns link, tendon_N, force_N[, tendon_onset_N]")
    parser.add_argument("--article", action="store_true", help="use the article's Sec. 4.1 numbers as data")
    parser.add_argument("--onset", type=float, default=None, help="onset tension in N for rows without one")
    parser.add_argument("--fit", default="radii", help="parameter groups: radii,stiffness,positions (default radii)")
    _add_reduction(parser, default="contact",
                   help_text="the model's reduction: contact (the article's, default) or elastic")
    parser.add_argument("--out", default="out/identify", help="output folder (default out/identify)")


def _show_identify(payload: dict) -> None:
    for parameter in payload["parameters"]:
        error = "not identifiable from these data (model value kept)" if not parameter["identifiable"] \
            else "(exact fit: no data left for an uncertainty)" if payload["exact_fit"] \
            else "± " + human_parameter(parameter["name"], parameter["standard_error"]).split(" = ")[1]
        print(f"  {human_parameter(parameter['name'], parameter['value']):<28} {error}")
    print(f"RMS residual {payload['rms_N']:.3g} N; plot {payload['plot']}")


register(Command("identify", "fit finger parameters to measured contact forces", identify_command,
                 arguments=_identify_arguments, show=_show_identify, outputs=(("out", "folder"),)))


# -- placement: one object-placement map ---------------------------------------------------------

# Centres per axis of a map over --box without --grid.
PLACEMENT_GRID_POINTS = 21


def placement_command(args: argparse.Namespace) -> dict:
    """The object-placement map of one cylinder: at each centre of a grid, the contact set the finger
    closing from open reaches, its forces, and whether every phalanx holds a pressed contact (stable).
    Without --grid and --box: the study's grid (2.5 mm in x, 1 mm in y). An interrupted run resumes."""
    from drake_hand.studies.placement import box_grid, default_grid, placement_map, placement_stem, placement_summary
    from drake_hand.viz.plots import plot_placement

    finger = load_finger(args.model)
    _one_object(args, "placement")
    if args.object is not None and args.mu is not None and args.friction != "cone":
        raise InputError("--object with --mu needs --friction cone (the fixed ratio's equilibrium solver takes "
                         "cylinders)")
    if args.box is not None and len(args.box) != 4:
        raise InputError("--box takes x_min,x_max,y_min,y_max (m) of the object's centre")
    if args.grid is None and args.box is None:
        grid = default_grid(args.diameter, object_text=args.object)
    else:
        box = None if args.box is None else ((args.box[0], args.box[1]), (args.box[2], args.box[3]))
        grid = box_grid(finger, args.diameter, box, PLACEMENT_GRID_POINTS if args.grid is None else args.grid,
                        object_text=args.object)
    _check_some_placement_valid(finger, grid)
    with _executor(args) as executor:
        points = placement_map(finger, grid, args.tendon, args.out, mu=args.mu, friction=args.friction,
                               executor=executor)
        engine = executor.name
    stem = placement_stem(grid.diameter_m, args.mu, args.friction, grid.object_text)
    payload = {"model": finger.model, "engine": engine,
               **placement_summary(grid, points, args.tendon, args.mu, args.friction),
               "csv": str(Path(args.out) / f"{stem}.csv")}
    return _write_folder(args.out, stem, payload,
                         lambda path: plot_placement(grid, points, args.tendon, path))


def _check_some_placement_valid(finger: Finger, grid) -> None:
    """Refuses a map none of whose cells is a valid placement within reach (each would only repeat
    why), before any work."""
    first_error = None
    for height in grid.height_m:
        for x in grid.x_m:
            try:
                placed = grid.placed(grid.center(finger, x, height))
                # Another shape is checked against the open finger by the closing itself, cell by cell.
                cylinders = validate_cylinders(finger, [placed]) if isinstance(placed, Cylinder) else [placed]
                _check_reach(finger, cylinders)
                return
            except InputError as error:
                first_error = first_error or error
    raise InputError(f"no cell of the map is a valid placement; the first: {first_error}")


def _placement_arguments(parser: argparse.ArgumentParser) -> None:
    _add_diameter_or_object(parser, "its centre moved over the grid")
    parser.add_argument("--grid", type=int, default=None, metavar="N",
                        help=f"N x N centres over the box (default {PLACEMENT_GRID_POINTS} with --box)")
    parser.add_argument("--box", type=_floats, default=None, metavar="X0,X1,Y0,Y1",
                        help="range of the object's centre in m, finger base frame (default: the placement range)")
    parser.add_argument("--tendon", type=float, default=5.0, metavar="T", help="tendon tension in N (default 5)")
    parser.add_argument("--mu", type=float, default=None,
                        help="friction coefficient (default: none, the frictionless equilibrium)")
    parser.add_argument("--friction", choices=FRICTION_MODES, default="cone",
                        help="with --mu: cone (default), Coulomb friction |f_t| <= mu f, the quasi-static "
                             "closing; fixed, the article's f_t = mu f in the equilibrium solver")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (JSON, CSV, PNG)")
    _add_engine(parser)


def _show_placement(payload: dict) -> None:
    cells = payload["cells"]
    counts: dict[str, int] = {}
    for cell in cells:
        counts[cell["label"]] = counts.get(cell["label"], 0) + 1
    friction = payload.get("friction")
    friction = f"{friction['model']} friction, mu = {friction['mu']:g}" if friction else "no friction"
    placed = payload["object"]["text"] if payload.get("object") else f"D = {1e3 * payload['diameter_m']:g} mm"
    print(f"{placed}, T = {payload['tendon_N']:g} N, {friction}, {len(cells)} cells on {payload['engine']}")
    print("contact sets: " + ", ".join(f"{label} {count}" for label, count in
                                      sorted(counts.items(), key=lambda item: -item[1])))
    print(f"stable (a pressed contact on every phalanx): {sum(c['stable'] for c in cells)} cells")
    print(f"files: {payload['csv']}, {payload['plot']}")


register(Command("placement", "object-placement map of one cylinder or object (JSON, CSV, PNG)", placement_command,
                 arguments=_placement_arguments, show=_show_placement, outputs=(("out", "folder"),)))
