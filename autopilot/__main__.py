"""``python -m autopilot`` is the ``dualduct`` command."""

import sys

from autopilot.cli import main

sys.exit(main())
