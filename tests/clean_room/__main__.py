"""``python -m clean_room CHECK SPEC_JSON``: run one check, exit 0 if it holds.

Refuses to run (exit 3) where the project itself is importable: then the FMU's bundled
code could be shadowed by the source and the check would prove nothing.

The process ends with ``os._exit`` once the verdict is printed: pythonfmu 0.7's teardown
of the interpreter reads freed memory at process exit and now and then aborts a process
whose every instance was freed (shared/FMI-NOTES.md, "Exit-time bug"; seen here as
``corrupted double-linked list``, exit -6, after a check had passed).  A crash *during* a
check still ends the process without a verdict and fails the test.
"""

import importlib.util
import json
import os
import sys
import traceback

from fmu_probes import instance

from . import checks

CHECKS = checks.CHECKS

#: Names under which the project's code could be imported instead of an FMU's own copy.
PROJECT_NAMES = ("flexible_robot_cosim", "fmus", "orchestrator")


def main(argv) -> int:
    check, spec = argv[1], json.loads(argv[2])
    importable = [name for name in PROJECT_NAMES if importlib.util.find_spec(name) is not None]
    if importable:
        print(f"not a clean room: {', '.join(importable)} importable from {sys.path}")
        return 3
    try:
        CHECKS[check](spec)
    except AssertionError:
        traceback.print_exc(file=sys.stdout)
        return 1
    return 0


if __name__ == "__main__":
    code = main(sys.argv)
    instance.remove_extracted()
    print("passed" if code == 0 else f"exit {code}")
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
