"""A scripted slave for testing the master without FMUs (libcosim's mock_slave idea)."""

from __future__ import annotations

from flexible_robot_cosim.orchestrator.errors import FmuDiscard


class MockSlave:
    """Outputs ``compute(state, inputs, time)``; ``advance(state, inputs, time, h)`` steps.

    Parameters
    ----------
    name : str
    inputs, outputs : list of str
    compute : callable
        ``(state, inputs, time) -> list of outputs``.
    advance : callable, optional
        ``(state, inputs, time, h) -> new state``; default keeps the state.
    feedthrough : bool
        Whether every output depends on every input (else on none).
    discard_at : int, optional
        Step index at which ``do_step`` raises :class:`FmuDiscard`.
    start : dict, optional
        Start values of inputs (default 0.0): what the slave sees of an input never set.
        The master's own copy, :attr:`inputs`, starts at 0.0 as the real slave's does.
    """

    def __init__(self, name, inputs, outputs, compute, advance=None, feedthrough=True,
                 state=0.0, discard_at=None, calls=None, start=None):
        self.name, self.input_names, self.output_names = name, list(inputs), list(outputs)
        self.output_dependencies = {o: (None if feedthrough else frozenset()) for o in outputs}
        self.compute, self.advance = compute, advance or (lambda s, u, t, h: s)
        self.state, self.discard_at = state, discard_at
        self.inputs = [0.0] * len(self.input_names)
        self._sent = [(start or {}).get(n, 0.0) for n in self.input_names]
        self.calls = [] if calls is None else calls  # shared across slaves for the global order
        self.step_times, self.parameters, self.closed, self.time = [], {}, False, 0.0
        self.seen = []  # the inputs as the slave had them at each step

    def instantiate(self):
        self.calls.append((self.name, "instantiate"))

    def setup(self, start_time, stop_time=None):
        self.time = start_time

    def set_parameters(self, values):
        self.parameters.update(values)

    def enter_initialization(self):
        pass

    def exit_initialization(self):
        self.calls.append((self.name, "exit_initialization"))

    def set_inputs(self, indices=None):
        for i in range(len(self.inputs)) if indices is None else indices:
            self._sent[i] = self.inputs[i]
        self.calls.append((self.name, "set_inputs", None if indices is None else tuple(indices)))

    def get_outputs(self):
        self.calls.append((self.name, "get_outputs"))
        return list(self.compute(self.state, self._sent, self.time))

    def do_step(self, time, step):
        if self.discard_at is not None and len(self.step_times) == self.discard_at:
            raise FmuDiscard(self.name, "fmi2DoStep", time, 2, ["scripted discard"])
        self.step_times.append(time)
        self.seen.append(list(self._sent))
        self.state = self.advance(self.state, self._sent, time, step)
        self.time = time + step

    def close(self):
        self.closed = True
