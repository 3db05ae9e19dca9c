"""An input no connection feeds keeps its start value with the real FMUs, in both algorithms."""

import tempfile
import zipfile
from pathlib import Path

import pytest

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.errors import OpenInputsWarning
from flexible_robot_cosim.orchestrator.master.execution import Execution
from flexible_robot_cosim.orchestrator.master.fmu_slave import FmuSlave
from flexible_robot_cosim.orchestrator.master.scenario import component_parameters
from flexible_robot_cosim.orchestrator.ssp_io.package import extract_ssp, read_scenarios
from flexible_robot_cosim.orchestrator.ssp_io.system_structure import read_ssd

#: The connection left out: the estimator's model no longer hears the joint-2 torque.
OPEN = ('<ssd:Connection startElement="controller" startConnector="tau2" '
        'endElement="estimator" endConnector="tau2"/>')
START = 12.5  # estimator.tau2's start value, set before initialisation


def _without_connection(package: Path, target: Path) -> Path:
    with zipfile.ZipFile(package) as source, zipfile.ZipFile(target, "w") as copy:
        for name in source.namelist():
            data = source.read(name)
            if name == "SystemStructure.ssd":
                text = data.decode("utf-8")
                assert OPEN in text
                data = text.replace(OPEN, "").encode("utf-8")
            copy.writestr(name, data)
    return target


class _InputReader:
    """Reads the estimator's tau2 from the FMU itself at every communication point."""

    def __init__(self, slave):
        self.slave, self.values = slave, []

    def started(self, columns, steps):
        pass

    def step_complete(self, step, time, values):
        self.values.append(self.slave.read_parameter("tau2"))

    def finished(self, status):
        pass


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("package_fixture", ["ssp_package", "ssp_package3"])
def test_the_fmu_keeps_the_start_value_of_an_open_input(request, tmp_path, algorithm,
                                                        package_fixture):
    package = _without_connection(request.getfixturevalue(package_fixture), tmp_path / "open.ssp")
    with tempfile.TemporaryDirectory() as folder:
        ssd = extract_ssp(package, Path(folder))
        structure = read_ssd(ssd)
        scenario = next(s for s in read_scenarios(ssd.parent) if s.id == "lqg-ekf")
        parameters = component_parameters(structure, scenario, {"estimator.tau2": START})
        slaves = [FmuSlave(name, ssd.parent / c.source) for name, c in structure.components.items()]
        reader = _InputReader(next(s for s in slaves if s.name == "estimator"))
        with pytest.warns(OpenInputsWarning, match=r"start values: estimator\.tau2$"):
            execution = Execution(slaves, structure.connections, 0.0, 0.1, 1e-3, algorithm,
                                  [reader])
        execution.run(parameters)
    assert reader.values == [START] * 101


def test_cosim_run_warns_once_naming_the_open_input(ssp_package, tmp_path, capsys):
    package = _without_connection(ssp_package, tmp_path / "open.ssp")
    for extra in (["lqg-ekf", "--algorithm", "jacobi"], ["all", "--workers", "2"],
                  ["all", "--workers", "1"]):
        assert main(["run", *extra, "--ssp", str(package), "--out", str(tmp_path / "out"),
                     "--stop-time", "0.05", "--force"]) == 0
        warnings = [line for line in capsys.readouterr().err.splitlines()
                    if line.startswith("cosim: warning:")]
        assert warnings == ["cosim: warning: inputs no connection feeds, kept at their start "
                            "values: estimator.tau2"]
