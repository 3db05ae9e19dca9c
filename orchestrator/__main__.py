"""``python -m flexible_robot_cosim.orchestrator`` is the ``cosim`` command."""

import sys

from .cli import main

sys.exit(main())
