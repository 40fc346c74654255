"""Regenerate a finger model (SDF + companion .tendons.yaml) from its YAML spec.

The spec holds the fields of `drake_hand.physics.model.finger_spec.FingerSpec` (link lengths,
phalanx sizes, pulley radii, hinge stiffnesses and limits, the PRB beam, damping, section,
density, palm, contact properties and the source of every number). By default this
regenerates the calibrated finger of the article, models/finger_article.sdf, from
models/finger_article.spec.yaml; ``--check`` only reports whether the shipped files are
up to date (exit status 1 when they are not).

    python tools/make_finger_model.py                       # rewrite models/finger_article.*
    python tools/make_finger_model.py --check               # are they up to date?
    python tools/make_finger_model.py --spec my.spec.yaml --out /tmp/my_finger.sdf
"""

import argparse
import sys
from pathlib import Path

from drake_hand.errors import DrakeHandError
from drake_hand.physics.model.finger import models_directory
from drake_hand.physics.model.finger_spec import load_spec, stale_model_files, write_finger_model


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spec", default=None,
                        help="the YAML spec (default: models/finger_article.spec.yaml)")
    parser.add_argument("--out", default=None,
                        help="the SDF to write; its .tendons.yaml goes beside it (default: the spec's "
                             "name with .sdf for .spec.yaml, in the spec's folder)")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if the SDF or its companion differ from the spec's")
    args = parser.parse_args(argv)
    try:
        spec_path = Path(args.spec) if args.spec else models_directory() / "finger_article.spec.yaml"
        out = Path(args.out) if args.out else spec_path.with_name(spec_path.name.removesuffix(".spec.yaml") + ".sdf")
        spec = load_spec(spec_path)
        if args.check:
            stale = stale_model_files(lambda path: write_finger_model(spec, path), out)
            if stale:
                print(f"out of date with {spec_path}: {', '.join(stale)} (run tools/make_finger_model.py)")
                return 1
            print(f"up to date: {out} and its companion match {spec_path}")
            return 0
        sdf, companion = write_finger_model(spec, out)
    except DrakeHandError as error:
        print(f"make_finger_model: {error}", file=sys.stderr)
        return 2
    print(f"wrote {sdf} and {companion} from {spec_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
