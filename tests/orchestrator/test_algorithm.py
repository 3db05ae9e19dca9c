"""The master against mock slaves: ordering, delay, integer time, initial exchange, errors."""

import pytest

from flexible_robot_cosim.orchestrator.master.algorithm import (
    GaussSeidel, Wiring, initial_exchange)
from flexible_robot_cosim.orchestrator.errors import (AlgebraicLoopError, ConfigurationError,
                                                      FmuDiscard, OpenInputsWarning)
from flexible_robot_cosim.orchestrator.master.execution import (
    COMPLETED, FAILED, Execution, step_count)
from flexible_robot_cosim.orchestrator.reporting.observers import CsvRecorder, MemoryRecorder
from flexible_robot_cosim.orchestrator.ssp_io.system_structure import Connection

from .mock_slave import MockSlave


def _counter(name="source", **kw):
    """No inputs; outputs its step count; no feedthrough."""
    return MockSlave(name, [], ["y"], lambda s, u, t: [s], lambda s, u, t, h: s + 1.0,
                     feedthrough=False, **kw)


def _plus_one(name, **kw):
    return MockSlave(name, ["u"], ["y"], lambda s, u, t: [u[0] + 1.0], **kw)


def _chain(**kw):
    # Declared out of order: the master must derive source → middle → end itself.
    slaves = [_plus_one("end", **kw), _counter(**kw), _plus_one("middle", **kw)]
    connections = [Connection("source", "y", "middle", "u"), Connection("middle", "y", "end", "u")]
    return slaves, connections


def _run(slaves, connections, algorithm, steps=5, h=0.5, parameters=None, observers=()):
    memory = MemoryRecorder()
    execution = Execution(slaves, connections, 0.0, steps * h, h, algorithm, [memory, *observers])
    execution.run(parameters or {})
    return execution, memory


def test_gauss_seidel_order_follows_feedthrough_not_declaration():
    slaves, connections = _chain()
    order = Wiring(slaves, connections).gauss_seidel_order()
    assert [slaves[i].name for i in order] == ["source", "middle", "end"]


def test_gauss_seidel_resolves_a_feedthrough_chain_without_delay():
    _, memory = _run(*_chain(), "gauss-seidel")
    source, end = memory.column("source.y"), memory.column("end.y")
    assert list(end) == [s + 2.0 for s in source]


def test_jacobi_delays_each_feedthrough_link_by_one_step():
    _, memory = _run(*_chain(), "jacobi")
    source, end = list(memory.column("source.y")), list(memory.column("end.y"))
    # Initial exchange settles everything at t0; afterwards end(k) = source(k - 2) + 2.
    assert end[:2] == [2.0, 2.0]
    assert end[2:] == [s + 2.0 for s in source[:-2]]


def test_late_inputs_reach_a_plant_before_it_steps():
    """Plant x' = u (no feedthrough), controller u = -x (feedthrough): explicit Euler, no delay."""
    plant = MockSlave("plant", ["u"], ["x"], lambda s, u, t: [s], lambda s, u, t, h: s + h * u[0],
                      feedthrough=False, state=1.0)
    controller = MockSlave("controller", ["x"], ["u"], lambda s, u, t: [-u[0]])
    connections = [Connection("plant", "x", "controller", "x"),
                   Connection("controller", "u", "plant", "u")]
    _, memory = _run([controller, plant], connections, "gauss-seidel", steps=10, h=0.1)
    expected = [0.9**k for k in range(11)]
    assert list(memory.column("plant.x")) == pytest.approx(expected, rel=1e-12)


def test_one_set_per_input_group_and_one_get_per_slave_per_step():
    calls = []
    plant = MockSlave("plant", ["u"], ["x"], lambda s, u, t: [s], feedthrough=False, calls=calls)
    controller = MockSlave("controller", ["x"], ["u"], lambda s, u, t: [-u[0]], calls=calls)
    connections = [Connection("plant", "x", "controller", "x"),
                   Connection("controller", "u", "plant", "u")]
    wiring = Wiring([plant, controller], connections)
    exchange = GaussSeidel(wiring)
    calls.clear()
    exchange.exchange()
    assert calls == [("plant", "get_outputs"), ("controller", "set_inputs", (0,)),
                     ("controller", "get_outputs"), ("plant", "set_inputs", (0,))]


def test_time_comes_from_an_integer_step_counter():
    source = _counter()
    execution, memory = _run([source], [], "gauss-seidel", steps=1000, h=0.1)
    assert source.step_times[-1] == 0.1 * 999 and source.step_times[-1] == 99.9
    assert memory.column("time")[-1] == 100.0
    total = 0.0
    for _ in range(1000):
        total += 0.1
    assert total != 100.0  # what t += h would have given


def test_step_must_divide_the_interval():
    assert step_count(0.0, 42.0, 1e-3) == 42000
    with pytest.raises(ConfigurationError, match="does not divide"):
        step_count(0.0, 1.0, 0.3)
    with pytest.raises(ConfigurationError, match="must be > 0"):
        step_count(0.0, 1.0, 0.0)


def test_initial_exchange_settles_outputs_before_initialisation_ends():
    slaves, connections = _chain()
    wiring = Wiring(slaves, connections)
    values = initial_exchange(wiring)
    assert values[0] == [2.0]  # end = source + 2 at t0


def test_algebraic_loop_is_named():
    a = _plus_one("a")
    b = _plus_one("b")
    connections = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    with pytest.raises(AlgebraicLoopError, match="a, b"):
        Wiring([a, b], connections).gauss_seidel_order()


def test_parameters_are_applied_per_instance_and_unknown_instances_refused():
    slaves, connections = _chain()
    _run(slaves, connections, "gauss-seidel", parameters={"middle": {"gain": 3.0}})
    assert slaves[2].parameters == {"gain": 3.0}
    with pytest.raises(ConfigurationError, match="no component named 'nope'"):
        _run(*_chain(), "gauss-seidel", parameters={"nope": {"x": 1}})


def test_bad_connections_are_refused():
    slaves, _ = _chain()
    with pytest.raises(ConfigurationError, match="no output 'z'"):
        Wiring(slaves, [Connection("source", "z", "middle", "u")])
    with pytest.raises(ConfigurationError, match="connected twice"):
        Wiring(slaves, [Connection("source", "y", "middle", "u"),
                        Connection("end", "y", "middle", "u")])


def test_a_discard_stops_the_run_closes_every_slave_and_keeps_the_csv(tmp_path):
    slaves, connections = _chain()
    slaves[2].discard_at = 3  # "middle" discards its fourth step
    csv_path = tmp_path / "run.csv"
    memory = MemoryRecorder()
    execution = Execution(slaves, connections, 0.0, 5.0, 0.5, "gauss-seidel",
                          [memory, CsvRecorder(csv_path, flush_rows=1000)])
    with pytest.raises(FmuDiscard) as raised:
        execution.run({})
    assert raised.value.instance == "middle" and raised.value.time == 1.5
    assert "scripted discard" in str(raised.value) and "t = 1.5 s" in str(raised.value)
    assert execution.status == FAILED and execution.time == 1.5
    assert all(slave.closed for slave in slaves)
    rows = csv_path.read_text().splitlines()
    assert rows[0] == "time,end.y,source.y,middle.y" and len(rows) == 1 + 4  # t = 0 … 1.5
    assert len(memory.table) == 4


def test_a_completed_run_reports_completed_and_closes():
    slaves, connections = _chain()
    execution, _ = _run(slaves, connections, "gauss-seidel")
    assert execution.status == COMPLETED and all(s.closed for s in slaves)


def _open_input_system():
    """source → adder.u; adder.v left open with start value 7 (its own, not the master's 0)."""
    source = _counter()
    adder = MockSlave("adder", ["u", "v"], ["y"], lambda s, u, t: [u[0] + u[1]],
                      start={"v": 7.0})
    return [adder, source], [Connection("source", "y", "adder", "u")]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_an_open_input_keeps_its_start_value_and_is_never_set(algorithm):
    slaves, connections = _open_input_system()
    with pytest.warns(OpenInputsWarning, match=r"kept at their start values: adder\.v$"):
        _, memory = _run(slaves, connections, algorithm, steps=6)
    adder = slaves[0]
    assert [seen[1] for seen in adder.seen] == [7.0] * 6
    assert {call[2] for call in adder.calls if call[1] == "set_inputs"} == {(0,)}
    delay = 0 if algorithm == "gauss-seidel" else 1
    source = list(memory.column("source.y"))
    assert list(memory.column("adder.y"))[1 + delay:] == [s + 7.0 for s in source[1:len(source) - delay]]


def test_a_fully_connected_system_warns_nothing(recwarn):
    _run(*_chain(), "jacobi")
    assert not [w for w in recwarn if issubclass(w.category, OpenInputsWarning)]
    assert Wiring(*_chain()).open_inputs() == []
