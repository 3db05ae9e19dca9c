"""Random FMI call sequences (hypothesis's stateful testing), and the replay of one.

:func:`sequences` runs ``count`` sequences of up to ``steps`` calls on fresh instances of
the FMU: at each step hypothesis either advances the life cycle (the next legal call with
valid arguments, so that sequences reach step mode and beyond) or makes any call in any
state with hostile arguments: NaN, ±inf, ±1e308, subnormals, negative and zero steps, time
jumps, empty and oversized (thousands of references) lists of known, unknown and
wrong-typed value references, and, where the FMU declares FMU state, garbage, truncated,
bit-flipped and foreign serialized states.  On a Model Exchange interface (``spec["interface"]``)
the calls are those of Model Exchange instead of steps: times (hostile, and jumps from the
FMU's time), states of hostile values and sizes, reads of states, derivatives, indicators
and nominals of any size, event and continuous-time mode, event iterations, completed
integrator steps; the life cycle advances through the initial event into Continuous-Time
Mode and then steps time.  A sequence that breaks an invariant of
:class:`.calls.Executor` is shrunk by hypothesis to a minimal one.  A sequence that kills
the process or hangs is read back from the journal by the checker, which shrinks it by
:func:`replay` in fresh processes (:mod:`..crash_shrinking`).
"""

from __future__ import annotations

from hypothesis import HealthCheck, Phase, seed, settings, strategies as st
from hypothesis.stateful import RuleBasedStateMachine, rule, run_state_machine_as_test

from . import journal
from .calls import HOSTILE_FLOATS, Executor, describe, value_references
from .instance import (STATUS_DISCARD, STATUS_NAMES, Instance, description_and_folder,
                       interface_of)

MODEL_EXCHANGE = "ModelExchange"

#: Calls per sequence at most.
STEPS = 40


def _interface(spec) -> str:
    return spec.get("interface", "CoSimulation")


def _serialized_state(fmu, interface):
    """A serialized state of ``fmu`` after initialisation, or None (not declared, refused,
    not loadable: an FMU that cannot make one gives none)."""
    journal.write({"preparing": f"a state of {fmu}"})
    try:
        description, _ = description_and_folder(fmu)
        declared = interface_of(description, interface)
        if declared is None or not declared.canSerializeFMUstate:
            return None
        instance = Instance(fmu, "state_source", interface=interface)
    except Exception:
        return None
    try:
        instance.initialize()
        state = instance.slave.getFMUstate()
        data = instance.slave.serializeFMUstate(state)
        instance.slave.freeFMUstate(state)
        return data
    except Exception:
        return None
    finally:
        instance.slave.freeInstance()


def _states(spec):
    """This FMU's serialized state and the other FMUs', where this FMU deserializes any."""
    description, _ = description_and_folder(spec["fmu"])
    interface = _interface(spec)
    if not interface_of(description, interface).canSerializeFMUstate:
        return None, []
    foreign = [s for f in spec.get("foreign_fmus", []) if (s := _serialized_state(f, interface))]
    return _serialized_state(spec["fmu"], interface), foreign


def _model_exchange_calls(description, floats):
    """The strategies of Model Exchange's hostile calls."""
    n, nz = len(description.derivatives), int(description.numberOfEventIndicators or 0)
    counts = st.one_of(st.none(), st.integers(0, max(n, nz) + 3))
    return [st.builds(dict, f=st.just("setTime"), t=floats),
            st.builds(dict, f=st.just("setTime"), jump=st.one_of(st.just(1e-3), floats)),
            st.builds(dict, f=st.just("setContinuousStates"),
                      values=st.lists(floats, min_size=max(n - 1, 0), max_size=n + 1),
                      count=counts),
            st.builds(dict, f=st.sampled_from(["getContinuousStates", "getDerivatives",
                                               "getEventIndicators"]), count=counts),
            st.sampled_from([{"f": "getNominalsOfContinuousStates"}, {"f": "enterEventMode"},
                             {"f": "updateDiscreteStates"}, {"f": "enterContinuousTimeMode"},
                             {"f": "completedIntegratorStep"}])]


def _strategies(description, interface):
    """The strategy of one hostile call on an FMU of ``description``."""
    by_type, unknown = value_references(description)
    every = sorted({r for refs in by_type.values() for r in refs}) or [0]
    floats = st.one_of(st.sampled_from(HOSTILE_FLOATS), st.floats(allow_nan=True),
                       st.floats(-10.0, 10.0))
    values = {"Real": floats, "Integer": st.integers(-2 ** 31, 2 ** 31 - 1),
              "Boolean": st.booleans()}
    calls = [st.builds(dict, f=st.just("setupExperiment"), t=floats),
             st.sampled_from([{"f": "enterInitializationMode"}, {"f": "exitInitializationMode"},
                              {"f": "terminate"}, {"f": "reset"}])]
    if interface == MODEL_EXCHANGE:
        calls += _model_exchange_calls(description, floats)
    else:
        calls += [st.builds(dict, f=st.just("doStep"), jump=st.one_of(st.just(0.0), floats),
                            h=st.one_of(st.just(1e-3), floats)),
                  st.builds(dict, f=st.just("doStep"), t=floats, h=floats)]
    for kind in by_type:
        own = by_type[kind] or every
        reference = st.one_of(st.sampled_from(own), st.sampled_from(every),
                              st.sampled_from(unknown))
        lists = st.lists(reference, max_size=4)
        oversized = st.integers(500, 5000)  # one reference that many times
        calls += [st.builds(dict, f=st.just(f"get{kind}"), refs=lists),
                  st.builds(dict, f=st.just(f"get{kind}"), refs=reference.map(lambda r: [r]),
                            repeat=oversized),
                  lists.flatmap(lambda refs, kind=kind: st.builds(
                      dict, f=st.just(f"set{kind}"), refs=st.just(refs),
                      values=st.lists(values[kind], min_size=len(refs), max_size=len(refs)))),
                  st.builds(dict, f=st.just(f"set{kind}"), refs=reference.map(lambda r: [r]),
                            values=values[kind].map(lambda v: [v]), repeat=oversized)]
    capabilities = interface_of(description, interface)
    if capabilities.canGetAndSetFMUstate:
        index = st.integers(0, 3)
        calls += [st.just({"f": "getFMUstate"}), st.builds(dict, f=st.just("setFMUstate"), state=index),
                  st.builds(dict, f=st.just("freeFMUstate"), state=index)]
        if capabilities.canSerializeFMUstate:
            blob = st.one_of(
                st.builds(dict, kind=st.just("garbage"), hex=st.binary(max_size=64).map(bytes.hex)),
                st.just({"kind": "fresh"}),
                st.builds(dict, kind=st.just("truncated"), keep=st.integers(0, 10_000)),
                st.builds(dict, kind=st.just("flipped"), at=st.integers(0, 10_000),
                          xor=st.integers(1, 255)),
                st.builds(dict, kind=st.sampled_from(["made", "foreign"]), index=index))
            calls += [st.builds(dict, f=st.just("serializeFMUstate"), state=index),
                      st.builds(dict, f=st.just("deSerializeFMUstate"), bytes=blob)]
    return st.one_of(calls)


def _advance(executor, phase, step):
    """The next call of the life cycle from ``phase``, with valid arguments: setup, enter
    and exit initialisation, then steps (after terminate too: a step the FMU must refuse);
    on Model Exchange, after initialisation an event iteration, Continuous-Time Mode, then
    steps of time."""
    if phase == "instantiated":
        return {"f": "setupExperiment", "t": executor.start_time}
    if phase == "set up":
        return {"f": "enterInitializationMode"}
    if phase == "initialisation":
        return {"f": "exitInitializationMode"}
    if executor.model is None:
        return {"f": "doStep", "jump": 0.0, "h": step}
    if phase == "event mode":
        return {"f": "updateDiscreteStates"}
    if phase == "updated":
        return {"f": "enterContinuousTimeMode"}
    return {"f": "setTime", "jump": step}


#: The phase each life-cycle call leads to when the FMU accepts it.
_NEXT_PHASE = {"setupExperiment": "set up", "enterInitializationMode": "initialisation",
               "exitInitializationMode": "step mode", "terminate": "terminated",
               "reset": "instantiated"}
#: The same on Model Exchange.
_NEXT_MODEL_EXCHANGE_PHASE = {**_NEXT_PHASE, "exitInitializationMode": "event mode",
                              "enterEventMode": "event mode", "updateDiscreteStates": "updated",
                              "enterContinuousTimeMode": "continuous time"}


def _machine(spec, statistics, last):
    """The state machine class for the FMU of ``spec``, counting into ``statistics`` and
    keeping the executor of the latest sequence in ``last``."""
    fmu, interface = spec["fmu"], _interface(spec)
    description, _ = description_and_folder(fmu)
    call = _strategies(description, interface)
    fresh, foreign = _states(spec)
    phases = _NEXT_MODEL_EXCHANGE_PHASE if interface == MODEL_EXCHANGE else _NEXT_PHASE

    class Sequence(RuleBasedStateMachine):
        def __init__(self):
            super().__init__()
            statistics["sequences"] += 1
            journal.write({"sequence": statistics["sequences"]})
            self.executor = Executor(fmu, fresh, foreign, interface)
            last[:] = [self.executor]
            self.phase = "instantiated"

        def _make(self, made):
            if self.executor.fatal:  # only fmi2FreeInstance now, at the teardown
                return
            status = self.executor.make(made)
            statistics["calls"] += 1
            statistics["refused"] += status >= STATUS_DISCARD
            if status < STATUS_DISCARD and made["f"] in phases:
                self.phase = phases[made["f"]]

        @rule()
        def advance(self):
            self._make(_advance(self.executor, self.phase, self.executor.step))

        @rule(made=call)
        def hostile(self, made):
            self._make(made)

        def teardown(self):
            statistics["fatal"] += self.executor.fatal
            self.executor.free()

    return Sequence


def sequences(spec):
    """``count`` random call sequences from ``seed``: no call refused without a message.
    ``data`` counts the sequences, calls, refusals and Fatal results (each ends its
    sequence: after Fatal only fmi2FreeInstance may be called)."""
    statistics = {"sequences": 0, "calls": 0, "refused": 0, "fatal": 0}
    last = []
    machine = _machine(spec, statistics, last)
    chosen = settings(max_examples=spec["count"], stateful_step_count=STEPS,
                      deadline=None, database=None, print_blob=False,
                      phases=[Phase.generate, Phase.shrink], report_multiple_bugs=False,
                      suppress_health_check=list(HealthCheck))
    try:
        run_state_machine_as_test(seed(spec["seed"])(machine), settings=chosen)
    except AssertionError as failure:
        outcomes = last[0].outcomes if last else []
        raise AssertionError(f"{failure}; minimal sequence ({len(outcomes)} calls): "
                             + ", ".join(_shown(o) for o in outcomes)) from None
    return {"detail": f"{statistics['sequences']} sequences, {statistics['calls']} calls, "
                      f"{statistics['refused']} refused, each with a message; "
                      f"{statistics['fatal']} ended in Fatal",
            "data": statistics}


def _shown(outcome):
    made, status, logged = outcome
    return f"{describe(made)} → {STATUS_NAMES[status]}" + (" (logged)" if logged else "")


def replay(spec):
    """The calls ``spec["calls"]`` on a fresh instance, in order, the invariants held."""
    executor = Executor(spec["fmu"], *_states(spec), _interface(spec))
    try:
        for made in spec["calls"]:
            executor.make(made)
    finally:
        executor.free()
    return {"detail": ", ".join(_shown(o) for o in executor.outcomes)}


PROBES = {"sequences": (sequences, "random call sequences"),
          "me_sequences": (sequences, "random call sequences of Model Exchange"),
          "replay": (replay, "one sequence")}
