"""``python -m flexible_robot_cosim.orchestrator`` is the ``cosim`` command."""

from .cli import entry

entry()
