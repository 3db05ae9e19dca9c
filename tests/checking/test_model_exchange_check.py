"""``cosim check`` on Model Exchange: the rows hold on the Model Exchange plant as built
(``tests/flexible_robot/test_model_exchange.py``) and on an FMI 2.0 Model Exchange FMU in C
(a bouncing ball), and each row fails on a mutant of the plant that breaks what the row
checks.  The probes run in the clean room, on the FMU's bundled code."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

from .mutants import cosim_check, model_class, with_entry_code, without_the_layer

HERE = Path(__file__).parent


def _patched(method: str, body: str) -> str:
    """Entry-module code replacing the model class's ``method(self, *arguments)`` by one
    whose body is ``body`` (``original`` is the method replaced)."""
    return (f"original = globals().setdefault('original', MODEL.{method})\n"
            f"def _mutant(self, *arguments):\n    {body}\n"
            f"MODEL.{method} = _mutant")


#: Per row, a mutant that breaks what it checks.
MUTANTS = {
    "me_life_cycle": _patched("get_continuous_state_derivatives",
                              "return [float('nan')] * len(original(self))"),
    "me_continuous_states": _patched("set_continuous_states", "return None"),
    # A model that advances a hidden state whenever the time changes (setTime taken for a
    # step): at one time its derivatives are a function of the states, but a solver's
    # stages move it, so the solution depends on the number of evaluations.
    "me_derivatives": (_patched("set_time", "self._moved = getattr(self, '_moved', 0) + "
                                            "(arguments[0] != self.time)\n"
                                            "    return original(self, *arguments)")
                       .replace("original", "original_set_time") + "\n"
                       + _patched("state_derivatives",
                                  "d = original(self)\n"
                                  "    return [*d[:-1], d[-1] + 1e-3 * getattr(self, '_moved', 0)]")),
    # An event that nothing caused moves a state.
    "me_events": _patched("update_discrete_states",
                          "self.dq1 = self.dq1 + 1e-9\n    return original(self)"),
}


#: What each row's detail says of its mutant.
EXPECTED = {"me_life_cycle": "non-finite", "me_continuous_states": "read back",
            "me_derivatives": "RK4's is 4", "me_events": "an event nothing caused changed"}


@pytest.mark.parametrize("row", list(MUTANTS))
def test_a_mutant_fails_the_row_of_what_it_breaks(built_fmus3, clean_room, tmp_path, row):
    fmu = built_fmus3["FlexibleRobotME"]
    code = MUTANTS[row].replace("MODEL", model_class(fmu))
    mutant = with_entry_code(fmu, tmp_path / fmu.name, code)
    exit_code, rows, output = cosim_check([mutant], clean_room, tmp_path, "--only", row,
                                          "--sequences", "0")
    assert exit_code == 1, output
    assert rows[row]["verdict"] == "fails", rows[row]
    assert EXPECTED[row] in rows[row]["detail"], rows[row]


def test_pythonfmu3s_binary_alone_fails_the_state_machine_and_our_layer_keeps_it(
        built_fmus3, clean_room, tmp_path):
    """pythonfmu3's binary takes every Model Exchange call in every state and trusts the
    importer's sizes; our layer refuses what FMI 3.0's state machine does not allow."""
    bare = without_the_layer(built_fmus3["FlexibleRobotME"], tmp_path / "FlexibleRobotME.fmu")
    exit_code, rows, output = cosim_check([bare], clean_room, tmp_path, "--only", "me_misuse",
                                          "--sequences", "0")
    assert exit_code == 1, output
    row = rows["me_misuse"]
    assert row["verdict"] == "fails" and "accepted" in row["detail"], row


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_an_fmi2_model_exchange_fmu_in_c_holds_every_row(clean_room, tmp_path):
    """bouncing_ball.c keeps FMI 2.0's Model Exchange contract: every row holds through the
    FMI 2.0 calls (fmi2GetDerivatives, fmi2NewDiscreteStates), and the explicit solver
    sees the bounce (h reaches 0 at t = sqrt(2 h0 / g) = 0.45 s, within the run's 1 s) as a
    state event."""
    binary = tmp_path / "BouncingBall.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    "-o", str(binary), str(HERE / "bouncing_ball.c"), "-lm"], check=True)
    fmu = tmp_path / "BouncingBall.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.write(HERE / "bouncing_ball.xml", "modelDescription.xml")
        archive.write(binary, "binaries/linux64/BouncingBall.so")
    exit_code, rows, output = cosim_check([fmu], clean_room, tmp_path, "--sequences", "15")
    assert exit_code == 0, output
    assert {"me_misuse", "me_sequences"} <= set(rows) and "life_cycle" not in rows, rows
    assert rows["me_life_cycle"]["data"]["state_events"] >= 1, rows["me_life_cycle"]
