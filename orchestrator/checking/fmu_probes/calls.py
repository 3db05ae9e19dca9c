"""FMI calls as data: what a random call sequence is made of, and how it is made.

A call is a JSON-able dict (``{"f": "doStep", "jump": 0.0, "h": 0.001}``; an oversized list
of value references is one reference and a ``repeat`` count), so that the
sequence a probe was running when it died can be read back from its journal and run again
in a fresh process (:func:`.sequences.replay`).  :class:`Executor` makes the calls on one
instance, legal or not for the state it is in, and holds the invariants every call must
keep whatever its arguments: a refused call (a status above Warning) leaves a message in
the log; after Fatal only fmi2FreeInstance is called.
"""

from __future__ import annotations

import math

from fmpy.fmi1 import FMICallException

from . import journal
from .driving import experiment
from .instance import (INTEGER_TYPES, REAL_TYPES, STATUS_DISCARD, STATUS_FATAL, STATUS_NAMES,
                       Instance, handled)
from .solver import Model

#: The types of the getters and setters, and their FMI 2.0 names.
TYPES = {"Real": REAL_TYPES, "Integer": INTEGER_TYPES, "Boolean": ("Boolean",)}


def describe(call: dict) -> str:
    """``call`` as a person reads it: ``doStep(t = now + 0, h = 0.001)``."""
    f = call["f"]
    if f == "doStep":
        t = f"now + {call['jump']!r}" if "jump" in call else repr(call["t"])
        return f"doStep(t = {t}, h = {call['h']!r})"
    if f == "setTime" and "jump" in call:
        return f"setTime(now + {call['jump']!r})"
    if f.startswith(("get", "set")) and "refs" in call:
        times = f" × {call['repeat']}" if "repeat" in call else ""
        values = "" if "values" not in call else f", {call['values']!r}{times}"
        return f"{f}({call['refs']!r}{times}{values})"
    arguments = {k: v for k, v in call.items() if k != "f"}
    return f"{f}({', '.join(f'{k} = {v!r}' for k, v in arguments.items())})"


class Executor:
    """Make :mod:`calls <.calls>` on one fresh instance of ``fmu``.

    Parameters
    ----------
    fmu : str
        The FMU.
    fresh_state : bytes or None
        A serialized state of this FMU made by another instance (after initialisation).
    foreign_states : list of bytes
        Serialized states of other FMUs.
    interface : str
        ``"CoSimulation"`` or ``"ModelExchange"``.

    Attributes
    ----------
    outcomes : list of (call, status, logged)
        Every call made, with its status and how many messages it logged.
    """

    def __init__(self, fmu, fresh_state=None, foreign_states=(), interface="CoSimulation"):
        self.instance = Instance(fmu, "sequence", interface=interface)
        self.model = Model(self.instance) if interface == "ModelExchange" else None
        self.start_time, self.step = experiment(self.instance.description)
        self.now = self.start_time
        self.states, self.made = [], []
        self.fresh_state, self.foreign_states = fresh_state, list(foreign_states)
        self.outcomes: list[tuple[dict, int, int]] = []
        self.fatal = False

    def _bytes(self, spec: dict) -> bytes:
        kind, fresh = spec["kind"], self.fresh_state or b""
        if kind == "garbage":
            return bytes.fromhex(spec["hex"])
        if kind == "fresh":
            return fresh
        if kind == "truncated":
            return fresh[:min(spec["keep"], max(len(fresh) - 1, 0))]
        if kind == "flipped":
            if not fresh:
                return b"\x00"
            at = spec["at"] % len(fresh)
            return fresh[:at] + bytes([fresh[at] ^ spec["xor"]]) + fresh[at + 1:]
        pool = self.made if kind == "made" else self.foreign_states
        return pool[spec["index"] % len(pool)] if pool else fresh

    def _make(self, call: dict):
        slave, f = self.instance.slave, call["f"]
        if f == "setupExperiment":
            slave.setupExperiment(startTime=call["t"])
            self.start_time = self.now = call["t"]
        elif f in ("enterInitializationMode", "exitInitializationMode", "terminate"):
            getattr(slave, f)()
        elif f == "reset":
            slave.reset()
            self.now = self.start_time
        elif f == "doStep":
            t = self.now + call["jump"] if "jump" in call else call["t"]
            slave.doStep(t, call["h"])
            self.now = t + call["h"]
        elif f.startswith("set") and "refs" in call:
            times = call.get("repeat", 1)
            getattr(slave, f)(call["refs"] * times, call["values"] * times)
        elif f.startswith("get") and "refs" in call:
            getattr(slave, f)(call["refs"] * call.get("repeat", 1))
        elif f == "getFMUstate":
            self.states.append(slave.getFMUstate())
        elif f in ("setFMUstate", "freeFMUstate", "serializeFMUstate"):
            if not self.states:
                return "no state"
            index = call["state"] % len(self.states)
            if f == "setFMUstate":
                slave.setFMUstate(self.states[index])
            elif f == "serializeFMUstate":
                self.made.append(slave.serializeFMUstate(self.states[index]))
            else:
                slave.freeFMUstate(self.states.pop(index))
        elif f == "deSerializeFMUstate":
            self.states.append(slave.deSerializeFMUstate(self._bytes(call["bytes"])))
        elif f in MODEL_EXCHANGE_CALLS:
            self._make_model_exchange(call)
        else:
            raise ValueError(f"unknown call {f}")
        return None

    def _make_model_exchange(self, call: dict):
        model, f = self.model, call["f"]
        if f == "setTime":
            t = self.now + call["jump"] if "jump" in call else call["t"]
            model.set_time(t)
            self.now = t
        elif f == "setContinuousStates":
            model.set_states(call["values"], call.get("count"))
        elif f in ("getContinuousStates", "getDerivatives", "getEventIndicators"):
            {"getContinuousStates": model.states, "getDerivatives": model.derivatives,
             "getEventIndicators": model.indicators}[f](call.get("count"))
        elif f == "getNominalsOfContinuousStates":
            model.nominals()
        elif f == "updateDiscreteStates":
            model.update_discrete_states()
        elif f == "completedIntegratorStep":
            model.completed_step()
        else:  # enterEventMode, enterContinuousTimeMode
            getattr(model, {"enterEventMode": "enter_event_mode",
                            "enterContinuousTimeMode": "enter_continuous_time_mode"}[f])()

    def make(self, call: dict) -> int:
        """Make ``call``; return its status.  Raises ``AssertionError`` when the FMU refused
        it without a message.  After Fatal, calls are not made (status Fatal)."""
        if self.fatal:
            return STATUS_FATAL
        journal.write({"step": call})
        count = len(self.instance.log)
        status = 0
        try:
            if self._make(call) == "no state":
                return 0
        except FMICallException as raised:
            status = raised.status
        logged = len(self.instance.log) - count
        self.outcomes.append((call, status, logged))
        if status == STATUS_FATAL or self.instance.fatal():
            self.fatal = True
        assert status < STATUS_DISCARD or logged, (
            f"{describe(call)} returned {STATUS_NAMES[status]} and logged nothing")
        return status

    def free(self):
        """fmi2FreeInstance, legal in every state."""
        journal.write({"step": {"f": "freeInstance"}})
        self.instance.slave.freeInstance()


def value_references(description):
    """``{"Real" | "Integer" | "Boolean": the references of that type}``, and references no
    variable has (above the largest, and the largest 32-bit one)."""
    variables = [v for v in description.modelVariables if handled(v)]
    by_type = {name: [v.valueReference for v in variables if v.type in types]
               for name, types in TYPES.items()}
    largest = max((v.valueReference for v in description.modelVariables), default=0)
    return by_type, [largest + 1, largest + 1000, 2 ** 32 - 1]


#: The calls of Model Exchange (FMI 2.0's fmi2NewDiscreteStates is updateDiscreteStates).
MODEL_EXCHANGE_CALLS = ("setTime", "setContinuousStates", "getContinuousStates",
                        "getDerivatives", "getEventIndicators", "getNominalsOfContinuousStates",
                        "enterEventMode", "updateDiscreteStates", "enterContinuousTimeMode",
                        "completedIntegratorStep")

HOSTILE_FLOATS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 5e-324, 1e-300)
