"""``drake-hand fem ...``: soft finger segments as finite elements (Drake deformable bodies).

Registered by `drake_hand.cli` as the command group ``fem``; the commands share its `Command`
table, its error handling and its ``--json`` output. FEM runs take minutes: the study reads
their cached results (``tools/make_fem_results.py``).
"""

from __future__ import annotations

import argparse

from drake_hand.cli.base import Command, _floats, _write_folder
from drake_hand.errors import InputError
from drake_hand.physics.model.finger import DEFAULT_MODEL


def _resolutions(text: str) -> list[int]:
    try:
        values = [int(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None
    return values


def _segment_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--phalanx", default="proximal",
                        help="the model's phalanx whose segment is bent, its size and material the defaults "
                             "(default proximal)")
    parser.add_argument("--length", type=float, default=None, help="segment length in m (default: the phalanx's)")
    parser.add_argument("--width", type=float, default=None, help="segment width in m (default: the model's)")
    parser.add_argument("--thickness", type=float, default=None,
                        help="segment thickness in m, its size in the flexion plane (default: the model's)")
    parser.add_argument("--youngs", type=float, default=None, help="Young's modulus in Pa (default: the model's)")
    parser.add_argument("--poisson", type=float, default=None, help="Poisson's ratio (default 0.3: see docs/fem.md)")
    load = parser.add_mutually_exclusive_group()
    load.add_argument("--force", type=float, default=None,
                      help="largest tip force in N, along the palmar normal (default: F L^2/(E I) = 5)")
    load.add_argument("--moment", type=float, default=None,
                      help="largest tip moment in N m, flexing (default with --moment-load: M L/(E I) = 1.5)")
    load.add_argument("--moment-load", action="store_true", help="a tip moment of the default size")
    parser.add_argument("--levels", type=int, default=6, help="load levels up to the largest (default 6)")
    parser.add_argument("--resolution", type=_resolutions, default=[2, 3, 4],
                        help="elements through the thickness, one or more (default 2,3,4)")
    parser.add_argument("--out", default="out/fem_segment", help="output folder (default out/fem_segment)")


def fem_segment(args: argparse.Namespace) -> dict:
    """Bends one clamped soft segment in FEM (tip force or moment, small to large deflection) at one or more
    mesh resolutions; fits Howell's PRB gamma and K_Theta to the tip path, beside Howell's values, the exact
    elastica's fit and the model's own PRB stiffness."""
    from drake_hand.fem.materials import FEM_POISSON_RATIO
    from drake_hand.fem.mesh import box_divisions
    from drake_hand.fem.segment import Segment
    from drake_hand.fem.study import model_chain, segment_study
    from drake_hand.viz.fem_plots import plot_segment_study

    chain = model_chain(args.model, args.phalanx)
    beam = chain["beam"]
    segment = Segment(length_m=chain["length_m"] if args.length is None else args.length,
                      thickness_m=beam["thickness_m"] if args.thickness is None else args.thickness,
                      width_m=beam["width_m"] if args.width is None else args.width,
                      youngs_modulus_Pa=beam["youngs_modulus_Pa"] if args.youngs is None else args.youngs,
                      poisson_ratio=FEM_POISSON_RATIO if args.poisson is None else args.poisson)
    if not args.resolution:
        raise InputError("--resolution needs one or more whole numbers (elements through the thickness)")
    for resolution in args.resolution:  # every mesh is checked before the first run starts
        box_divisions(segment.length_m, segment.thickness_m, segment.width_m, resolution)
    load = "moment" if (args.moment is not None or args.moment_load) else "force"
    max_load = args.moment if load == "moment" else args.force
    payload = {"model": args.model,
               **segment_study(segment, load=load, max_load=max_load, levels=args.levels,
                               resolutions=args.resolution, chain=chain)}
    return _write_folder(args.out, "fem_segment", payload, lambda path: plot_segment_study(payload, path))


def _show_segment(payload: dict) -> None:
    segment = payload["segment"]
    print(f"segment {1e3 * segment['length_m']:g} x {1e3 * segment['thickness_m']:g} x "
          f"{1e3 * segment['width_m']:g} mm, E {segment['youngs_modulus_Pa'] / 1e6:.3g} MPa, "
          f"nu {segment['poisson_ratio']:g}; tip {payload['load']} up to {payload['max_load']:.4g}")
    print(f"{'resolution':>10} {'nodes':>6} {'elements':>8} {'small-load/beam':>15} {'gamma':>6} {'K_theta':>7} "
          f"{'corrected':>9} {'wall [s]':>8}")
    for run in payload["resolutions"]:
        print(f"{run['resolution']:>10} {run['nodes']:>6} {run['elements']:>8} {run['deflection_ratio']:>15.3f} "
              f"{run['fit']['gamma']:>6.3f} {run['fit']['K_theta']:>7.3f} {run['K_theta_locking_corrected']:>9.3f} "
              f"{run['wall_time_s']:>8.1f}")
    ref, howell = payload["elastica"]["fit"], payload["howell"]
    print(f"elastica: gamma {ref['gamma']:.3f}, K_theta {ref['K_theta']:.3f}; Howell: {howell['gamma']:g}, "
          f"{howell['K_theta']:g}")
    if "model_prb" in payload:
        chain = payload["model_prb"]
        print(f"model PRB ({chain['phalanx']}): joints {', '.join(f'{k:.3g}' for k in chain['stiffness_Nm_per_rad'])} "
              f"N m/rad, one-pin equivalent {chain['equivalent_stiffness_Nm_per_rad']:.3g} N m/rad; FEM "
              f"{payload['prb_stiffness_Nm_per_rad']:.3g}, Howell {payload['howell_stiffness_Nm_per_rad']:.3g}")
    print(f"files: {payload['plot']}")


FEM_COMMANDS = (
    Command("segment", "one clamped soft segment bent in FEM; PRB gamma, K_Theta and the mesh convergence",
            fem_segment, arguments=_segment_arguments, show=_show_segment, outputs=(("out", "folder"),),
            model_default=DEFAULT_MODEL),
)


def _closing_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--diameter", type=float, required=True, help="cylinder diameter in m")
    parser.add_argument("--center", type=_floats, required=True, help="cylinder axis X,Y in the finger base frame, m")
    parser.add_argument("--tendon", type=float, default=5.0, help="final tendon tension in N (default 5)")
    parser.add_argument("--mu", type=float, default=0.0, help="friction coefficient (default 0)")
    parser.add_argument("--tensions", type=_floats, default=[3.5, 4.0, 4.5],
                        help="tensions below --tendon at which the state is reported too (default 3.5,4,4.5)")
    parser.add_argument("--resolution", type=int, default=2,
                        help="elements through the segments' thickness (default 2, coarse: see docs/fem.md)")
    parser.add_argument("--out", default="out/fem_closing", help="output folder (default out/fem_closing)")
    parser.add_argument("--record", default=None, metavar="HTML",
                        help="also write a Meshcat recording (standalone HTML) of the closing to this file")


def fem_closing(args: argparse.Namespace) -> dict:
    """The finger with FEM proximal and middle segments closing on a fixed cylinder as the tendon ramps: per
    phalanx the contact force, patch and segment deformation at first contact and at each tension, beside the PRB
    finger's equilibrium at the same placement."""
    from drake_hand.fem.mesh import box_divisions
    from drake_hand.fem.study import closing_study, model_chain
    from drake_hand.physics.geometry.objects import Cylinder
    from drake_hand.viz.fem_plots import plot_closing

    if len(args.center) != 2:
        raise InputError(f"--center needs X,Y (two numbers in m), got {len(args.center)}")
    for phalanx in ("proximal", "middle"):
        chain = model_chain(args.model, phalanx)
        box_divisions(chain["length_m"], chain["beam"]["thickness_m"], chain["beam"]["width_m"], args.resolution)
    if args.record is not None:  # checked before the minutes of FEM, as `main` checks --out
        from drake_hand.cli import _check_destination

        _check_destination("--record", args.record, "file")
    cylinder = Cylinder(args.diameter, (args.center[0], args.center[1]))
    snapshots, scene = [], {}

    def on_window(dut, tendon_N):
        if args.record is not None:
            scene.setdefault("dut", dut)
            snapshots.append(dut.snapshot())

    payload = closing_study(cylinder, args.tendon, model=args.model, mu=args.mu, resolution=args.resolution,
                            tensions=args.tensions, on_window=on_window)
    if args.record is not None:
        payload["recording"] = write_closing_recording(args.record, payload, scene["dut"], snapshots)
    return _write_folder(args.out, "fem_closing", payload, lambda path: plot_closing([payload], path))


def write_closing_recording(path: str, payload: dict, dut, snapshots: list) -> str:
    """The Meshcat recording of a closing run (`drake_hand.viz.fem_recording`)."""
    from drake_hand.viz.fem_recording import record_fem_closing
    from drake_hand.viz.recording import write_recording

    cylinder = dut.cylinder
    forces = "; ".join(f"{p['phalanx']} {p['normal_force_N']:.3f} N (PRB {p['prb_normal_force_N']:.3f})"
                       for p in payload["phalanges"])
    legend = [f"tendon ramped to {payload['tendon_N']:g} N in steps of 0.5 N, each held to rest; "
              f"{len(snapshots)} snapshots", f"contact forces at {payload['tendon_N']:g} N: {forces}",
              f"{payload['nodes']} FEM nodes, {payload['elements']} tetrahedra (coarse mesh, Drake SAP)"]
    title = (f"drake-hand: the finger with FEM segments closing on a {1e3 * cylinder.diameter_m:g} mm cylinder")
    page = record_fem_closing(snapshots, {name: d["mesh"] for name, d in dut.segments.items()}, dut.rigid_boxes,
                              cylinder, title=title, legend=legend)
    return write_recording(path, page)


def _show_closing(payload: dict) -> None:
    print(f"FEM finger ({payload['nodes']} nodes, {payload['elements']} tetrahedra) on a "
          f"{1e3 * payload['cylinder']['diameter_m']:g} mm cylinder, T = {payload['tendon_N']:g} N, "
          f"{payload['wall_time_s']:.0f} s")
    onset = payload["onset"]
    if onset is not None:
        touching = ", ".join(p["phalanx"] for p in onset["phalanges"] if p["touching"])
        print(f"first contact at T = {onset['tendon_N']:g} N on {touching}; bends "
              + ", ".join(f"{k} {v['bend_rad']:.3f} rad" for k, v in onset["deformation"].items()))
    print(f"{'phalanx':<9} {'FEM f [N]':>9} {'PRB f [N]':>9} {'diff [N]':>9} {'patch [mm]':>10}")
    for entry in payload["phalanges"]:
        patch = f"{1e3 * entry['patch_extent_m']:.1f}" if entry["touching"] else "-"
        print(f"{entry['phalanx']:<9} {entry['normal_force_N']:>9.3f} {entry['prb_normal_force_N']:>9.3f} "
              f"{entry['difference_N']:>9.3f} {patch:>10}")
    files = [payload['plot']] + ([payload['recording']] if payload.get('recording') else [])
    print(f"same phalanges touch: {payload['same_phalanges']}; files: {', '.join(files)}")


FEM_COMMANDS = FEM_COMMANDS + (
    Command("closing", "the finger with FEM segments closing on a cylinder, beside the PRB finger", fem_closing,
            arguments=_closing_arguments, show=_show_closing, outputs=(("out", "folder"),),
            model_default=DEFAULT_MODEL),
)
