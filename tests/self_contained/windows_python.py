"""A Windows Python with FMPy, for the host-Python path under Wine: the embeddable CPython of
the FMUs' Windows runtime (the same release, its ``python.exe`` kept), numpy of that runtime
and FMPy with the least it imports (lxml, attrs) at the versions installed here, as Windows
wheels from PyPI into the runtime's cache; deliberately no scipy, which the FMUs that need it
then offer from their own runtime.  :data:`SCRIPT` runs in it: FMPy simulates each
(unpacked) FMU given and saves its result."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
import zipfile

from flexible_robot_cosim.orchestrator.packaging.self_contained.windows_runtime import (
    WHEELS, WindowsRuntime)

#: What the Windows Python has besides the standard library.
PACKAGES = {"numpy": WHEELS["numpy"],
            **{name: importlib.metadata.version(name) for name in ("fmpy", "lxml", "attrs")}}

BINARY = {"numpy", "lxml"}

#: Run as ``python.exe SCRIPT OUT STOP STEP FOLDER...``: ``OUT/<i>.npy`` is FMPy's result of
#: the i-th unpacked FMU; ``OUT/<i>.txt`` what it logged.
SCRIPT = '''
import sys
from pathlib import Path
import numpy as np
import fmpy
out, stop, step, folders = Path(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4:]
for i, folder in enumerate(folders):
    lines = []
    result = fmpy.simulate_fmu(folder, stop_time=stop, step_size=step, output_interval=step,
                               logger=lambda *a: lines.append(str(a)))
    np.save(out / f"{i}.npy", result)
    (out / f"{i}.txt").write_text("\\n".join(lines), encoding="utf-8")
print("scipy from", getattr(sys.modules.get("scipy"), "__file__", None))
'''


def make_windows_python(folder: Path, runtime: WindowsRuntime) -> Path:
    """Lay the Windows Python out in ``folder``; its ``python.exe``."""
    runtime.unpack_embeddable(folder, left_out={"_wmi.pyd"})  # python.exe kept: the host
    for name, version in PACKAGES.items():
        wheel = runtime.download(
            f"the Windows wheel of {name} {version}",
            ["--platform", "win_amd64", "--python-version", runtime.version, "--implementation",
             "cp", "--only-binary", ":all:", f"{name}=={version}"],
            f"{name}-{version}-*-{'win_amd64' if name in BINARY else 'none-any'}.whl")
        with zipfile.ZipFile(wheel) as archive:
            archive.extractall(folder / "site-packages")
    (folder / "script.py").write_text(SCRIPT, encoding="utf-8")
    return folder / "python.exe"
