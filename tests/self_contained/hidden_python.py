"""Run a command as on a machine with no Python at all: in a private mount namespace
(``unshare -m``, root only) where every interpreter, libpython, standard library, venv and
site-packages of this machine is covered by an empty folder (or, a file, by /dev/null),
under ``env -i``.  The script proves, before it runs the command, that no interpreter it
hid still starts (an executable bound to /dev/null "runs" and exits 0, so it checks their
output, not their exit code)."""

from __future__ import annotations

import os
from pathlib import Path
import shlex
import shutil
import subprocess
import sys

#: Exit code of the script when an interpreter it hid still prints.
STILL_RUNS = 97


def can_hide() -> str | None:
    """None where hiding works here, else why not."""
    if os.geteuid() != 0:
        return "hiding every Python needs root (a private mount namespace)"
    if shutil.which("unshare") is None:
        return "unshare (util-linux) is not installed"
    done = subprocess.run(["unshare", "-m", "--propagation", "private", "true"],
                          capture_output=True, text=True)
    return None if done.returncode == 0 else f"unshare -m fails here: {done.stderr.strip()}"


def pythons(extra=()) -> tuple[list[Path], list[Path]]:
    """``(folders, files)`` to hide: this interpreter's prefixes, the system's Pythons, ``extra``."""
    folders = {Path(sys.prefix), Path(sys.base_prefix), *map(Path, extra)}
    pyenv = Path.home() / ".pyenv"
    if pyenv.is_dir():
        folders.add(pyenv)
    for pattern in ("/usr/lib/python3*", "/usr/local/lib/python3*", "/usr/lib64/python3*"):
        folders.update(p for p in Path("/").glob(pattern.lstrip("/")) if p.is_dir())
    folders = {d for d in folders if not any(o in d.parents for o in folders)}  # outermost
    files = set()
    for pattern in ("usr/lib/*/libpython3*", "usr/lib/libpython3*", "usr/local/lib/libpython3*",
                    "usr/bin/python3*", "usr/local/bin/python3*", "usr/bin/python"):
        files.update(p for p in Path("/").glob(pattern) if p.is_file() or p.is_symlink())
    return sorted(folders), sorted(f for f in files if not any(d in f.parents for d in folders))


def run_without_python(command, extra=(), timeout=600, cwd=None,
                       environment=None) -> subprocess.CompletedProcess:
    """``command`` (a list) under ``env -i`` (plus ``environment``) with every Python of this
    machine hidden, in ``cwd``."""
    folders, files = pythons(extra)
    interpreters = [sys.executable, getattr(sys, "_base_executable", sys.executable),
                    *map(str, (f for f in files if "bin/python" in str(f)))]
    lines = ["set -e"]
    lines += [f"mount -t tmpfs none {shlex.quote(str(d))}" for d in folders]
    lines += [f"mount --bind /dev/null {shlex.quote(str(f))}" for f in files
              if f.exists() and not f.is_symlink()]
    for interpreter in interpreters:
        lines.append(f"if [ \"$({shlex.quote(interpreter)} -c 'print(12345)' 2>/dev/null "
                     f"|| true)\" = 12345 ]; then echo 'still runs: {interpreter}'; "
                     f"exit {STILL_RUNS}; fi")
    variables = [f"{k}={v}" for k, v in (environment or {}).items()]
    lines.append("exec env -i " + " ".join(shlex.quote(str(c)) for c in [*variables, *command]))
    return subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c",
                           "\n".join(lines)], capture_output=True, text=True, timeout=timeout,
                          cwd=cwd)
