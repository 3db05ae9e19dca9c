"""The FMUs and the SSP outside the project: in a venv holding only fmpy, libcosimpy and the
FMUs' declared requirements (the per-FMU conformance checks run there too)."""

import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from tests.engines.engine_runs import SYSTEM_VARIABLES, align


def test_the_clean_room_holds_nothing_of_the_project(clean_room):
    """Its site-packages has the importers and the FMUs' requirements, not the project.

    Nor scikit-fuzzy: the fuzzy FMUs evaluate their systems without it."""
    site = next((clean_room.python.parent.parent / "lib").glob("python3.*/site-packages"))
    installed = {p.name.split("-")[0].lower() for p in site.glob("*.dist-info")}
    assert {"fmpy", "libcosimpy", "numpy", "scipy"} <= installed
    assert not {"flexible_robot_cosim", "pythonfmu", "dask", "matplotlib", "scikit_fuzzy",
                "networkx"} & installed
    assert not list(site.glob("*flexible_robot_cosim*"))


def test_the_ssp_in_libcosim_in_the_clean_room_equals_our_master(ssp_package, clean_room, tmp_path):
    """The SSD's default parameter set is the baseline; libcosim's algorithm is Jacobi."""
    out = tmp_path / "libcosim.npz"
    clean_room.check("ssp_in_libcosim", ssp=str(ssp_package), stop_time=1.0,
                     variables=SYSTEM_VARIABLES, out=str(out))
    theirs = np.load(out)
    ours = run_scenario(ssp_package, "baseline", tmp_path / "ours", stop_time=1.0,
                        algorithm="jacobi", progress=False)
    assert ours.metrics["status"] == "completed"
    for name in SYSTEM_VARIABLES:
        mine, values = align(theirs["time"], theirs[name], ours.recorder.column("time"),
                             ours.recorder.column(name))
        scale = 1.0 + np.abs(mine).max()
        assert np.abs(mine - values).max() <= 1e-9 * scale, name
    assert theirs["time"][-1] == pytest.approx(0.999)  # every sample of the second compared
