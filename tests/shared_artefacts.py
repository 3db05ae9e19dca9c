"""Artefacts made once per pytest run and shared by all its xdist workers.

A session fixture is per process: with ``-n 2`` each worker would build the FMUs, the clean
room, the self-contained FMUs and the venvs again.  :func:`made_once` makes an artefact in a
folder every worker of the run sees (the run's base temporary folder, the parent of the
workers' own), under an exclusive lock on a file beside it: the first worker to ask makes
it, the others wait for it and reuse it.  An artefact whose making failed leaves no
``.done`` mark, so the next worker to ask makes it again (and fails the same way, with its
own traceback).  Run alone (``pytest path::test``, no xdist) the folder is the session's
own and the fixture works the same.

A fixture that makes one is declared with :func:`artefact`, so that the suite knows which
tests need none (``conftest.pytest_collection_modifyitems`` runs those first).  A pytest run
started by a test (``test_across_cpus.py``) reuses its parent's artefacts: the parent sets
:data:`SHARED` to its folder.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import shutil
from typing import Callable

import pytest

#: The folder of a parent run's shared artefacts, to reuse instead of making them again.
SHARED = "COSIM_TESTS_SHARED"

_DONE = ".done"

#: The names of the fixtures declared with :func:`artefact`.
ARTEFACT_FIXTURES: set[str] = set()


def artefact(function):
    """``function`` as a session fixture that makes a shared artefact (with :func:`made_once`),
    its name recorded in :data:`ARTEFACT_FIXTURES`."""
    ARTEFACT_FIXTURES.add(function.__name__)
    return pytest.fixture(scope="session")(function)


def shared_root(tmp_path_factory) -> Path:
    """The folder every worker of this pytest run shares (or the parent run's)."""
    if os.environ.get(SHARED):
        return Path(os.environ[SHARED])
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # BASE/popen-gwN is the worker's own; BASE is the run's
    return base / "shared"


def made_once(tmp_path_factory, name: str, make: Callable[[Path], None]) -> Path:
    """The folder ``name`` of :func:`shared_root`, filled by ``make(folder)`` the first time
    any worker of the run asks for it.

    Parameters
    ----------
    tmp_path_factory : pytest.TempPathFactory
        The session's factory (it knows the run's base folder).
    name : str
        The artefact's folder name, unique in the run.
    make : callable
        ``make(folder)`` fills the empty ``folder``; an exception leaves it unmarked.

    Returns
    -------
    Path
        The folder, complete.
    """
    root = shared_root(tmp_path_factory)
    root.mkdir(parents=True, exist_ok=True)
    folder = root / name
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (folder / _DONE).exists():
            shutil.rmtree(folder, ignore_errors=True)  # what a failed attempt left
            folder.mkdir()
            make(folder)
            (folder / _DONE).touch()
    return folder
