"""``python -m hav_sim``: the ``hav-sim`` command."""

import sys

from hav_sim.cli import main

sys.exit(main())
