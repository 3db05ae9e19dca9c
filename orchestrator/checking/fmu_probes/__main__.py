"""``python -m fmu_probes PROBE SPEC_FILE RESULT_FILE``: run one probe, write its verdict.

The verdict, a JSON object ``{"verdict": "holds" | "fails" | "n/a", "detail": ..., "data":
...}``, goes to RESULT_FILE; a process that ends without writing it crashed, and the journal
(:mod:`.journal`) says in which call.  The process ends with ``os._exit`` once the verdict is
written: pythonfmu 0.7's teardown of the interpreter reads freed memory at process exit and
now and then aborts a process whose every instance was freed (FMI-NOTES, "Exit-time bug").
"""

import json
import os
import sys
import traceback

from . import contract, hosting, instance, model_exchange
from . import PARENT_VARIABLE
from .driving import NotApplicable


def _probe(name):
    if name in contract.PROBES:
        return contract.PROBES[name][0]
    if name in hosting.PROBES:
        return hosting.PROBES[name][0]
    if name in model_exchange.PROBES:
        return model_exchange.PROBES[name][0]
    from . import sequences  # hypothesis is needed by these only
    return sequences.PROBES[name][0]


def main(argv) -> dict:
    """Run the probe ``argv[1]`` on the spec in the JSON file ``argv[2]``; its verdict."""
    with open(argv[2], encoding="utf-8") as stream:
        probe, spec = argv[1], json.load(stream)
    try:
        done = _probe(probe)(spec) or {}
    except NotApplicable as reason:
        return {"verdict": "n/a", "detail": str(reason)}
    except AssertionError as failure:
        message = str(failure) or traceback.format_exc().strip().splitlines()[-1]
        return {"verdict": "fails", "detail": message, "traceback": traceback.format_exc()}
    except Exception as error:  # an FMI call the FMU refused outright, a missing binary...
        return {"verdict": "fails", "detail": f"{type(error).__name__}: {error}",
                "traceback": traceback.format_exc()}
    return {"verdict": "holds", **done}


def die_with_the_checker() -> None:
    """Be killed (SIGKILL) when the checker that started this probe ends, however it ends
    (Linux's PR_SET_PDEATHSIG; the probe runs in a session of its own, so a terminal's
    signals do not reach it); where the checker is gone already, end now."""
    parent = os.environ.get(PARENT_VARIABLE)
    if parent is None or not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    if os.getppid() != int(parent):
        os._exit(1)


if __name__ == "__main__":
    die_with_the_checker()
    verdict = main(sys.argv)
    with open(sys.argv[3] + ".part", "w", encoding="utf-8") as stream:
        json.dump(verdict, stream)
    os.replace(sys.argv[3] + ".part", sys.argv[3])  # whole, or not there
    instance.remove_extracted()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
