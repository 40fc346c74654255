"""``drake-hand fem ...``: soft finger segments as finite elements (Drake deformable bodies).

Registered by `drake_hand.cli` as the command group ``fem``; the commands share its `Command`
table, its error handling and its ``--json`` output. FEM runs take minutes: the study reads
their cached results (``tools/make_fem_results.py``).
"""

from __future__ import annotations

import argparse

from drake_hand.cli_base import Command, _write_folder
from drake_hand.errors import InputError
from drake_hand.physics.model import DEFAULT_MODEL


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
