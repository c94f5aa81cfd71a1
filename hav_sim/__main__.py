import sys

from hav_sim.cli import main

sys.exit(main())
