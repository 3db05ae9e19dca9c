"""The co-simulation algorithm: who feeds whom, in which order values are exchanged.

At every communication point tₖ the algorithm exchanges values; then every slave steps to
tₖ₊₁.  Two orderings:

* **Gauss-Seidel** (default): slaves are visited in an order derived from the connection
  graph restricted to direct feedthrough (an edge A → B when an output of A feeds an input
  of B that some output of B depends on at the same instant).  Each slave's *early* inputs
  (fed by slaves before it in the order, its feedthrough inputs among them) are set, then
  its outputs are read: a chain of feedthrough slaves (plant → estimator → controller) is
  resolved within the step, without delay.  Its *late* inputs (fed by slaves after it: the
  torques into the plant and the estimator) are set once every output is read, before the
  step, so the plant steps with the torque computed at tₖ.  A slave without feedthrough
  (the plant) breaks the feedback loop.  Each phase is one batched ``setReal``.
* **Jacobi**: all outputs are read first, then all inputs set from them: every feedthrough
  link adds one communication step of delay.

Either way only the inputs some connection feeds are ever set: an input left open keeps the
start value its FMU declares (or the one set as a parameter before initialisation), under
both algorithms and in the initial exchange.

A slave is anything with ``name``, ``input_names``, ``output_names``,
``output_dependencies`` (output → inputs it depends on, None for all), ``inputs`` (a
mutable sequence the algorithm fills), ``set_inputs(indices)`` (send those inputs, all
for None), ``get_outputs()`` and ``do_step(t, h)``: :class:`.fmu_slave.FmuSlave`, or a mock in the tests.
"""

from __future__ import annotations

from ..errors import AlgebraicLoopError, ConfigurationError


def _feedthrough_inputs(slave) -> set:
    """The inputs on which at least one output of ``slave`` depends at the same instant."""
    found = set()
    for output in slave.output_names:
        deps = slave.output_dependencies.get(output)
        found |= set(slave.input_names) if deps is None else set(deps)
    return found


class Wiring:
    """Connections resolved to indices: for each slave, (input index, source slave, output index).

    Parameters
    ----------
    slaves : list
        In the system's order (the SSD's).
    connections : iterable of Connection
        ``start_component.start_connector → end_component.end_connector``.

    Raises
    ------
    ConfigurationError
        For a connection naming an unknown connector, or an input fed twice.

    Attributes
    ----------
    feeds : list of list
        Per slave, ``(input index, source slave index, source output index)``.
    connected : list
        Per slave, the indices of its fed inputs in ascending order, or None when every input
        is fed (what ``set_inputs`` takes).
    """

    def __init__(self, slaves, connections):
        self.slaves = list(slaves)
        by_name = {s.name: i for i, s in enumerate(self.slaves)}
        self.feeds = [[] for _ in self.slaves]
        fed = set()
        for c in connections:
            src, dst = self.slaves[by_name[c.start_component]], self.slaves[by_name[c.end_component]]
            if c.start_connector not in src.output_names:
                raise ConfigurationError(f"connection {c}: {src.name} has no output "
                                         f"{c.start_connector!r}")
            if c.end_connector not in dst.input_names:
                raise ConfigurationError(f"connection {c}: {dst.name} has no input "
                                         f"{c.end_connector!r}")
            if (dst.name, c.end_connector) in fed:
                raise ConfigurationError(f"input {dst.name}.{c.end_connector} is connected twice")
            fed.add((dst.name, c.end_connector))
            self.feeds[by_name[dst.name]].append(
                (dst.input_names.index(c.end_connector), by_name[src.name],
                 src.output_names.index(c.start_connector)))
        self.connected = []
        for slave, feeds in zip(self.slaves, self.feeds):
            fed = tuple(sorted(f[0] for f in feeds))
            self.connected.append(None if len(fed) == len(slave.input_names) else fed)

    def open_inputs(self) -> list[str]:
        """``instance.input`` of every input no connection feeds, in the system's order."""
        return [f"{slave.name}.{name}" for slave, fed in zip(self.slaves, self.connected)
                if fed is not None
                for index, name in enumerate(slave.input_names) if index not in fed]

    def gauss_seidel_order(self) -> list[int]:
        """Slave indices in feedthrough-dependency order (stable: ties keep the SSD order)."""
        needs = []
        for index, slave in enumerate(self.slaves):
            through = _feedthrough_inputs(slave)
            needs.append({src for input_index, src, _ in self.feeds[index]
                          if slave.input_names[input_index] in through and src != index})
        order, placed = [], set()
        while len(order) < len(self.slaves):
            ready = [i for i in range(len(self.slaves)) if i not in placed and needs[i] <= placed]
            if not ready:
                loop = [self.slaves[i].name for i in range(len(self.slaves)) if i not in placed]
                raise AlgebraicLoopError("direct-feedthrough connections form a loop between "
                                         f"{', '.join(loop)}: no exchange order exists")
            order.append(ready[0])
            placed.add(ready[0])
        return order


class GaussSeidel:
    """Exchange in feedthrough order: no delay along feedthrough chains."""

    name = "gauss-seidel"

    def __init__(self, wiring: Wiring):
        self.wiring = wiring
        self.order = wiring.gauss_seidel_order()
        self.latest = [None] * len(wiring.slaves)
        position = {index: p for p, index in enumerate(self.order)}
        self.early, self.late = [], []
        for index, feeds in enumerate(wiring.feeds):
            self.early.append([f for f in feeds if position[f[1]] < position[index]])
            self.late.append([f for f in feeds if position[f[1]] >= position[index]])
        self._early_inputs = [tuple(f[0] for f in feeds) for feeds in self.early]
        self._late_inputs = [tuple(f[0] for f in feeds) for feeds in self.late]

    def exchange(self):
        """Set inputs and read outputs at the current communication point; returns the outputs."""
        slaves, latest = self.wiring.slaves, self.latest
        for index in self.order:
            slave = slaves[index]
            if self.early[index]:
                _fill(slave.inputs, self.early[index], latest)
                slave.set_inputs(self._early_inputs[index])
            latest[index] = slave.get_outputs()
        for index in self.order:
            if self.late[index]:
                slave = slaves[index]
                _fill(slave.inputs, self.late[index], latest)
                slave.set_inputs(self._late_inputs[index])
        return latest


def _fill(inputs, feeds, latest):
    for input_index, src, output_index in feeds:
        inputs[input_index] = latest[src][output_index]


class Jacobi:
    """Read every output, then set every input: one step of delay per feedthrough link."""

    name = "jacobi"

    def __init__(self, wiring: Wiring):
        self.wiring = wiring
        self.latest = [None] * len(wiring.slaves)

    def exchange(self):
        slaves, feeds, connected = self.wiring.slaves, self.wiring.feeds, self.wiring.connected
        latest = self.latest
        for index, slave in enumerate(slaves):  # no copies: nothing is read again before
            latest[index] = slave.get_outputs()  # the inputs are set and the slaves step
        for index, slave in enumerate(slaves):
            if feeds[index]:
                _fill(slave.inputs, feeds[index], latest)
                slave.set_inputs(connected[index])
        return latest


ALGORITHMS = {GaussSeidel.name: GaussSeidel, Jacobi.name: Jacobi}


def _same(a, b) -> bool:
    """Equal value lists, NaN equal to NaN (a refused FMU's outputs are NaN until it is stopped)."""
    return all(x == y or (x != x and y != y) for x, y in zip(a, b))


def initial_exchange(wiring: Wiring, max_passes: int | None = None) -> list:
    """Propagate outputs to inputs in initialisation mode until nothing changes.

    Passes of the Gauss-Seidel exchange are repeated until a pass changes no output (two
    passes for a loop-free system).

    Raises
    ------
    AlgebraicLoopError
        If the values still change after ``max_passes`` (default: slaves + 1), naming the
        slaves whose outputs kept changing.
    """
    exchange = GaussSeidel(wiring)
    passes = max_passes or len(wiring.slaves) + 1
    previous = None
    for _ in range(passes):
        current = [list(values) for values in exchange.exchange()]
        if previous is not None and all(map(_same, current, previous)):
            return current
        changing = ([] if previous is None else
                    [wiring.slaves[i].name for i in range(len(current))
                     if not _same(current[i], previous[i])])
        previous = current
    raise AlgebraicLoopError("the initial exchange did not settle after "
                             f"{passes} passes; still changing: {', '.join(changing)}")
