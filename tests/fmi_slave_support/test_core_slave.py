"""The shared slave layer on its FMI 2.0 wrapper, without an FMU around it: no exception ever
leaves it, and it logs with a category."""

import math

from pythonfmu.enums import Fmi2Status

from flexible_robot_cosim.fmus.shared.fmi_slave_support import ParameterError, SlaveLogic
from flexible_robot_cosim.fmus.shared.fmi_slave_support.fmi2 import Fmi2Adapter


class _Core:
    def __init__(self, fail_with):
        self.fail_with, self.value = fail_with, 1.0

    def step(self):
        if self.fail_with is not None:
            raise self.fail_with
        self.value += 1.0

    def get_state(self):
        return {"value": self.value}

    def set_state(self, state):
        self.value = state["value"]


class _Probe(SlaveLogic, Fmi2Adapter):
    def __init__(self, fail_with=None, **kwargs):
        super().__init__(**kwargs)
        self.fail_with = fail_with
        self.add_parameter("gain", 1.0, "A gain that must be positive", "1")
        self.add_input("u", 0.0, "An input", "1")
        self.add_output("y", "An output", "1", depends_on=())

    def build_core(self):
        if self.gain <= 0.0:
            raise ParameterError([f"gain = {self.gain!r} must be > 0"])
        return _Core(self.fail_with)

    def core_outputs(self):
        return (self._core.value,)

    def core_step(self, current_time, step_size):
        self._core.step()


def _vr(slave, name):
    return next(vr for vr, variable in slave.vars.items() if variable.name == name)


def _errors(slave):
    return [(m.status, m.category, m.msg) for m in slave.log_queue if m.status == Fmi2Status.error]


def _initialised(slave, start_time=0.0):
    slave.setup_experiment(start_time)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def test_an_internal_error_in_a_step_is_logged_with_category_and_discards():
    slave = _initialised(_Probe(fail_with=RuntimeError("boom"), instance_name="probe"), 0.5)
    assert slave.do_step(0.5, 0.1) is False
    (status, category, message), = _errors(slave)
    assert category == "logStatusError" and "internal error" in message and "boom" in message
    assert "t = 0.5 s" in message and "Traceback" in message


def test_an_arithmetic_error_is_a_discarded_step_and_the_state_is_kept():
    slave = _initialised(_Probe(fail_with=FloatingPointError("went non-finite"),
                                instance_name="probe"))
    before = slave.get_real([_vr(slave, "y")])
    assert slave.do_step(0.0, 0.1) is False
    assert "went non-finite" in _errors(slave)[0][2]
    assert slave.get_real([_vr(slave, "y")]) == before
    # The run is over: later steps are refused naming why, until a reset.
    assert slave.do_step(0.0, 0.1) is False
    assert "the run is over: the step from t = 0 s failed (went non-finite)" in _errors(slave)[-1][2]


def test_an_fmu_state_survives_json_and_restores_the_core():
    slave = _initialised(_Probe(instance_name="probe"))
    assert slave.do_step(0.0, 0.1)
    state = slave._get_fmu_state()
    restored = slave._fmu_state_from_bytes(slave._fmu_state_to_bytes(state))
    assert restored == state
    assert slave.do_step(0.1, 0.1) and slave.get_real([_vr(slave, "y")]) == [3.0]
    slave._set_fmu_state(restored)
    assert slave.time == 0.1 and slave.get_real([_vr(slave, "y")]) == [2.0]
    assert slave.do_step(0.1, 0.1) and slave.get_real([_vr(slave, "y")]) == [3.0]


def test_a_state_of_another_model_is_refused_and_nothing_changes():
    slave = _initialised(_Probe(instance_name="probe"))
    state = {**slave._get_fmu_state(), "model": "Other"}
    assert slave.do_step(0.0, 0.1)
    slave._set_fmu_state(state)
    assert "a state of Other, not of _Probe" in _errors(slave)[-1][2]
    assert slave.time == 0.1


def test_refused_parameters_give_nan_outputs_and_refused_steps():
    slave = _Probe(instance_name="probe")
    slave.gain = -2.0
    _initialised(slave)
    assert math.isnan(slave.get_real([_vr(slave, "y")])[0])
    assert slave.do_step(0.0, 0.1) is False
    messages = [m for _, _, m in _errors(slave)]
    assert "probe: invalid parameter gain = -2.0 must be > 0" in messages[0]
    assert "refused" in messages[-1]


def test_a_healthy_step_advances_time_and_outputs():
    slave = _initialised(_Probe(instance_name="probe"), 2.0)
    assert slave.do_step(2.0, 0.25) is True
    assert slave.time == 2.25 and slave.get_real([_vr(slave, "y")]) == [2.0]
