"""``python -m sitl``: run the SITL (see :mod:`sitl.cli`)."""

import sys

from sitl.cli import main

sys.exit(main())
