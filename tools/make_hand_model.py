"""Regenerate the hand model (models/hand.sdf + hand.tendons.yaml) from its description.

The description (models/hand.yaml, `drake_hand.physics.model.hand_spec.HandSpec`) holds the
palm, the finger template, each finger's phalanx lengths and base, the thumb and the
hand's mass; ``--check`` only reports whether the shipped files are up to date (exit
status 1 when they are not).

    python tools/make_hand_model.py                      # rewrite models/hand.*
    python tools/make_hand_model.py --check              # are they up to date?
    python tools/make_hand_model.py --spec my_hand.yaml --out /tmp/my_hand.sdf
"""

import argparse
import sys
from pathlib import Path

from drake_hand.errors import DrakeHandError
from drake_hand.physics.model.finger_spec import stale_model_files
from drake_hand.physics.model.hand_spec import hand_spec_path, load_hand_spec, write_hand_model


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spec", default=None, help="the hand description (default: models/hand.yaml)")
    parser.add_argument("--out", default=None,
                        help="the SDF to write; its .tendons.yaml goes beside it (default: hand.sdf beside the spec)")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if the SDF or its companion differ from the description's")
    args = parser.parse_args(argv)
    try:
        spec_path = Path(args.spec) if args.spec else hand_spec_path()
        out = Path(args.out) if args.out else spec_path.with_suffix(".sdf")
        spec = load_hand_spec(spec_path)
        if args.check:
            stale = stale_model_files(lambda path: write_hand_model(spec, path), out)
            if stale:
                print(f"out of date with {spec_path}: {', '.join(stale)} (run tools/make_hand_model.py)")
                return 1
            print(f"up to date: {out} and its companion match {spec_path}")
            return 0
        sdf, companion = write_hand_model(spec, out)
    except DrakeHandError as error:
        print(f"make_hand_model: {error}", file=sys.stderr)
        return 2
    print(f"wrote {sdf} and {companion} from {spec_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
