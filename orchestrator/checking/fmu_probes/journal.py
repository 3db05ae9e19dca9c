"""The probe's journal: one JSON line per event, written before the event happens.

The checker (:mod:`..isolation`) gives each probe process a journal file in the environment
variable ``FMU_CHECK_JOURNAL``.  Every line is written with one unbuffered ``os.write``, so
when the process dies (a signal, an abort) or stops answering, the journal's last line is
the FMI call it was in; without the variable, nothing is written.
"""

from __future__ import annotations

import json
import os

VARIABLE = "FMU_CHECK_JOURNAL"

_path = os.environ.get(VARIABLE)
_fd = os.open(_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644) if _path else None


def write(entry: dict) -> None:
    """Append ``entry`` as one JSON line (NaN and infinities as JSON's extensions)."""
    if _fd is not None:
        os.write(_fd, (json.dumps(entry) + "\n").encode())
