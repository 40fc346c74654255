import sys

from drake_hand.cli import main

sys.exit(main())
