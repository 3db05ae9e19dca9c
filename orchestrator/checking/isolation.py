"""Each probe in a child process: a crash or a hang becomes a verdict, never a dead checker,
and a killed checker leaves no probe behind (each dies with it: PR_SET_PDEATHSIG).

The child is ``python -m fmu_probes`` (:mod:`.fmu_probes`) in an interpreter of the caller's
choice, in a folder of its own whose only addition to ``sys.path`` holds nothing but the
probes (a link to them), and whose ``TMPDIR`` is that folder, so whatever it unpacks goes
when it ends, however it ends.  It writes its verdict to a file; it writes a journal line
before every FMI call, so when it dies without a verdict the journal's last call is where it
died, and when the journal stops growing for ``hang_timeout`` seconds it is killed and
reported as hung in that call.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time

#: The probes' package, linked into each child's own ``sys.path`` folder.
PROBES = Path(__file__).parent / "fmu_probes"
JOURNAL_VARIABLE = "FMU_CHECK_JOURNAL"

from . import HANG_TIMEOUT
from .fmu_probes import PARENT_VARIABLE

#: The probe processes running now (each its own process group), killed if the checker is
#: interrupted or fails: a child never outlives the checker.
_running: set[int] = set()
_running_lock = threading.Lock()


def kill_running_probes() -> None:
    """Kill every probe process still running (on Ctrl-C or an error of the checker)."""
    with _running_lock:
        for pid in list(_running):
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        _running.clear()


@dataclass
class Outcome:
    """What one probe process gave.

    Attributes
    ----------
    verdict : str
        ``holds``, ``fails``, ``n/a``, ``crashed`` or ``hung``.
    detail : str
        One line for the table.
    data : dict
        What the probe saw (see each probe's docstring).
    journal : list of dict
        The child's journal (for a crash: the calls up to it).
    seconds : float
        Wall-clock time of the process.
    output : str
        What the child printed, and the traceback of a failed probe.
    """

    verdict: str
    detail: str = ""
    data: dict = field(default_factory=dict)
    journal: list = field(default_factory=list)
    seconds: float = 0.0
    output: str = ""


def child_environment(journal: Path, root: Path) -> dict:
    """This process's environment with ``root`` (holding the probes) as the only addition to
    ``sys.path``, ``TMPDIR`` in the child's folder and the journal's path."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "VIRTUAL_ENV")}
    env.update(PYTHONPATH=str(root), PYTHONNOUSERSITE="1", PYTHONUNBUFFERED="1",
               TMPDIR=str(journal.parent), **{JOURNAL_VARIABLE: str(journal),
                                              PARENT_VARIABLE: str(os.getpid())})
    return env


def probes_root(folder: Path) -> Path:
    """``folder/root``, holding only a link to the probes' package."""
    root = folder / "root"
    root.mkdir(exist_ok=True)
    if not (root / PROBES.name).exists():
        (root / PROBES.name).symlink_to(PROBES, target_is_directory=True)
    return root


def _read_journal(path: Path) -> list:
    if not path.exists():
        return []
    entries = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        try:
            entries.append(json.loads(line))
        except ValueError:  # a line cut by the kill
            break
    return entries


def last_call(journal: list) -> str:
    """Where a journal ends: ``fmi2DoStep (call 57 of the probe)``."""
    calls = [entry["call"] for entry in journal if "call" in entry]
    if not calls:
        return "before its first FMI call"
    return f"in {calls[-1]} (call {len(calls)} of the probe)"


def run_probe(probe: str, spec: dict, python=None, hang_timeout: float = HANG_TIMEOUT,
              timeout: float = 3600.0) -> Outcome:
    """Run the probe ``probe`` of :mod:`.fmu_probes` on ``spec`` in a child process.

    Parameters
    ----------
    probe : str
        A key of ``PROBES`` of ``fmu_probes.contract``, ``.hosting``, ``.model_exchange`` or
        ``.sequences``.
    spec : dict
        JSON data: ``fmu`` and what the probe takes (see :class:`.fmu_probes.driving.Drive`).
    python : path, optional
        The interpreter of the child (default: this one); it needs fmpy (and hypothesis for
        the sequences).
    hang_timeout : float
        Seconds without progress (a journal line) after which the child is killed [s].
    timeout : float
        Seconds the child may take in all [s].

    Returns
    -------
    Outcome
        The probe's verdict, or ``crashed`` (the signal or exit code and the call it died
        in) or ``hung`` (the call that gave no answer).
    """
    with tempfile.TemporaryDirectory(prefix="cosim_check_") as folder:
        folder = Path(folder)
        journal, result = folder / "journal.jsonl", folder / "result.json"
        (folder / "spec.json").write_text(json.dumps(spec), encoding="utf-8")
        command = [str(python or sys.executable), "-m", "fmu_probes", probe,
                   str(folder / "spec.json"), str(result)]
        started = time.monotonic()
        with open(folder / "output.txt", "wb") as output:
            try:
                child = subprocess.Popen(command, cwd=folder, stdout=output,
                                         stderr=subprocess.STDOUT, start_new_session=True,
                                         env=child_environment(journal, probes_root(folder)))
            except OSError as error:  # a --python that is not one
                return Outcome("crashed", f"the probe process did not start: {error}")
            with _running_lock:
                _running.add(child.pid)
            try:
                ended = _watch(child, journal, started, hang_timeout, timeout)
            finally:
                if child.poll() is None:
                    os.killpg(child.pid, signal.SIGKILL)
                    child.wait()
                with _running_lock:
                    _running.discard(child.pid)
        seconds = time.monotonic() - started
        entries = _read_journal(journal)
        text = (folder / "output.txt").read_text(encoding="utf-8", errors="replace")
        if ended is not None:
            return Outcome("hung", f"{ended} {last_call(entries)}", journal=entries,
                           seconds=seconds, output=text)
        if result.exists():
            verdict = json.loads(result.read_text(encoding="utf-8"))
            return Outcome(verdict["verdict"], verdict.get("detail", ""), verdict.get("data", {}),
                           entries, seconds, text + verdict.get("traceback", ""))
        code = child.returncode
        how = (signal.Signals(-code).name if code < 0 and -code in signal.valid_signals()
               else f"exit {code}")
        tail = next((line for line in reversed(text.strip().splitlines()) if line.strip()), "")
        return Outcome("crashed", f"{how} {last_call(entries)}" + (f": {tail}" if tail else ""),
                       journal=entries, seconds=seconds, output=text)


def _watch(child, journal: Path, started: float, hang_timeout: float, timeout: float):
    """Wait for ``child``; kill it when its journal stops growing for ``hang_timeout`` s or it
    runs past ``timeout`` s.  None when it ended by itself, else what ended it."""
    progress = (started, -1)
    while child.poll() is None:
        time.sleep(0.05)
        now = time.monotonic()
        size = journal.stat().st_size if journal.exists() else 0
        if size != progress[1]:
            progress = (now, size)
        if now - progress[0] > hang_timeout:
            ended = f"no answer in {hang_timeout:.0f} s"
        elif now - started > timeout:
            ended = f"not done in {timeout:.0f} s (still answering)"
        else:
            continue
        os.killpg(child.pid, signal.SIGKILL)
        child.wait()
        return ended
    return None
