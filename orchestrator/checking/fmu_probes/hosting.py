"""What real hosts do with an FMU besides running one instance at a time: one row each.

Thread pools that instantiate at once (ctypes releases the GIL around every FMI call, so
Python threads call the FMU concurrently), every form of the resource location the standard
allows, a folder whose name holds a space and letters outside ASCII, an FMU unloaded and
loaded again from another folder, and native threads that each call the FMU once and end.
Each run is compared bit for bit with an undisturbed run of the same process
(:func:`.contract._undisturbed`): a race, a wrong path or a state kept from the folder
before shows as a difference, a failed instantiation or a crash.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path
import shutil
import tempfile
import threading

import fmpy

from . import journal
from .contract import _assert_unchanged, _undisturbed
from .driving import Drive, NotApplicable
from .instance import description_and_folder, open_instance

#: Threads of the concurrent instantiation, steps of each run.
THREADS, STEPS = 4, 10
#: A folder name as users' folders have them.
AWKWARD_FOLDER = "folder with space zoë ü"


def _run(drive, name, **where):
    """Instantiate (``where``: Instance's folder and resource), initialise, run STEPS, free."""
    with open_instance(drive.fmu, name, **where) as instance:
        drive.initialize(instance)
        return drive.run(instance, STEPS)


def concurrent_instantiation(spec):
    """THREADS threads released together each instantiate the FMU, initialise it and run:
    every instance valid, every run equal to an undisturbed one."""
    drive = Drive(spec)
    expected = _undisturbed(drive, STEPS)
    barrier, runs, errors = threading.Barrier(THREADS), [None] * THREADS, []

    def thread(k):
        try:
            barrier.wait()
            runs[k] = _run(drive, f"concurrent{k}")
        except Exception as error:  # reported below, naming the thread
            errors.append(f"thread {k}: {type(error).__name__}: {error}")

    journal.write({"call": f"{THREADS} threads instantiating at once"})
    threads = [threading.Thread(target=thread, args=(k,)) for k in range(THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors[0]
    for k, rows in enumerate(runs):
        _assert_unchanged(rows, expected, f"an instantiation concurrent with {THREADS - 1} others "
                                          f"(thread {k})")
    return {"detail": f"{THREADS} instances made at once, each run equal to an undisturbed one"}


def resource_forms(fmi_version: int, resources: Path) -> dict:
    """``{what: resource location}``: every form the standard allows for ``resources``."""
    if fmi_version == 3:
        return {"path with its separator": f"{resources}/", "path without it": str(resources),
                "NULL": None}
    uri = resources.as_uri()
    return {"file:/// percent-encoded": uri, "file:/": f"file:{resources}",
            "file://localhost/": f"file://localhost{resources}", "a trailing /": f"{uri}/",
            "%2F for /": uri.replace("/", "%2F").replace("file:%2F%2F%2F", "file:///")}


def every_resource_form(spec):
    """An instance for every resource-location form (FMI 2.0: file:/p, file:///p,
    file://localhost/p, percent-encoded, a trailing /; FMI 3.0: the path with or without its
    separator, NULL) runs as the plain form's does."""
    drive = Drive(spec)
    expected = _undisturbed(drive, STEPS)
    _, folder = description_and_folder(drive.fmu)
    version = int(drive.description.fmiVersion[0])
    forms = resource_forms(version, Path(folder) / "resources")
    for what, form in forms.items():
        journal.write({"call": f"instantiate with resource location {what}: {form!r}"})
        try:
            rows = _run(drive, "resource_form", resource=form)
        except Exception as error:
            raise AssertionError(f"resource location {what} ({form!r}): "
                                 f"{type(error).__name__}: {error}") from None
        _assert_unchanged(rows, expected, f"the resource location {what}")
    return {"detail": f"{len(forms)} forms: {', '.join(forms)}"}


def awkward_folder(spec):
    """Extracted into a folder whose name holds a space and letters outside ASCII, the FMU
    runs as it does elsewhere."""
    drive = Drive(spec)
    expected = _undisturbed(drive, STEPS)
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch) / AWKWARD_FOLDER
        fmpy.extract(drive.fmu, str(folder))
        _assert_unchanged(_run(drive, "awkward", folder=folder), expected,
                          f"extracting into {AWKWARD_FOLDER!r}")
    return {"detail": f"extracted into {AWKWARD_FOLDER!r}: the same outputs"}


#: Loads of the reload probe.
RELOADS = 5


def unload_and_reload(spec):
    """RELOADS times: instantiate from a folder, run, free, unload the binary, move the folder
    away; then from the folder's new place: every run equal to an undisturbed one."""
    drive = Drive(spec)
    expected = _undisturbed(drive, STEPS)
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch) / "reload0"
        fmpy.extract(drive.fmu, str(folder))
        for k in range(RELOADS):
            with open_instance(drive.fmu, f"reload{k}", folder=folder) as instance:
                drive.initialize(instance)
                rows = drive.run(instance, STEPS)
            journal.write({"call": f"unload the binary (load {k + 1})"})
            instance.slave.freeLibrary()
            _assert_unchanged(rows, expected, f"{k} unloads and loads from new folders")
            moved = Path(scratch) / f"reload{k + 1}"
            shutil.move(str(folder), str(moved))
            folder = moved
    return {"detail": f"{RELOADS} loads, each from a new folder after an unload"}


#: Native threads of the churn, and the resident memory they may add after the first tenth.
CHURN_THREADS, CHURN_BOUND_KB = 2000, 1024


def _resident_kb() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def thread_churn(spec):
    """CHURN_THREADS native threads (pthread_create, as a C++ host's pools make them), one
    after another, each calling fmi2Terminate (fmi3Terminate) once on a terminated instance
    and ending: the resident memory stays within CHURN_BOUND_KB kB after the first tenth (a
    Python thread state made per thread and never freed grows it by about 1.4 kB each)."""
    drive = Drive(spec)
    libc = ctypes.CDLL(None, use_errno=True)
    if not hasattr(libc, "pthread_create") or not Path("/proc/self/statm").exists():
        raise NotApplicable("needs POSIX threads and /proc (Linux)")
    libc.pthread_create.argtypes = [ctypes.POINTER(ctypes.c_ulong), ctypes.c_void_p,
                                    ctypes.c_void_p, ctypes.c_void_p]
    libc.pthread_join.argtypes = [ctypes.c_ulong, ctypes.c_void_p]
    with open_instance(drive.fmu, "churned") as instance:
        drive.initialize(instance)
        drive.run(instance, 1)
        instance.slave.terminate()
        version = int(drive.description.fmiVersion[0])
        terminate = ctypes.cast(getattr(instance.slave.dll, f"fmi{version}Terminate"),
                                ctypes.c_void_p)
        handle = ctypes.c_void_p(instance.slave.component)
        journal.write({"call": f"{CHURN_THREADS} native threads calling fmi{version}Terminate"})
        resident = []
        for k in range(CHURN_THREADS):
            thread = ctypes.c_ulong()
            assert libc.pthread_create(ctypes.byref(thread), None, terminate, handle) == 0, \
                f"pthread_create failed (errno {ctypes.get_errno()})"
            libc.pthread_join(thread, None)
            if (k + 1) % (CHURN_THREADS // 10) == 0:
                resident.append(_resident_kb())
    grown = resident[-1] - resident[0]
    assert grown <= CHURN_BOUND_KB, (
        f"{CHURN_THREADS} threads that called the FMU once and ended grew the resident memory "
        f"by {grown} kB after the first {CHURN_THREADS // 10} (~{1024 * grown // (CHURN_THREADS * 9 // 10)} "
        f"bytes a thread)")
    return {"detail": f"{CHURN_THREADS} native threads: resident memory grew {grown} kB "
                      f"after the first tenth", "data": {"resident_kb": resident}}


PROBES = {
    "concurrent_instantiation": (concurrent_instantiation,
                                 f"{THREADS} threads instantiating at once: valid, same outputs"),
    "resource_forms": (every_resource_form, "every resource-location form the standard allows"),
    "awkward_folder": (awkward_folder, "a folder with a space and non-ASCII letters"),
    "unload_and_reload": (unload_and_reload, "unloaded and loaded again from a new folder"),
    "thread_churn": (thread_churn, f"{CHURN_THREADS} short-lived native threads: memory bounded"),
}
