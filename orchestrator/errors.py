"""Typed errors of the master: each names the instance, the call and the simulated time."""

from __future__ import annotations

STATUS_NAMES = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class StandaloneRunError(RuntimeError):
    """An FMU run alone (``cosim simulate``) failed; the message holds the call, its status
    and the FMU's own log."""


class CosimError(RuntimeError):
    """Base class of the master's errors."""


class FmuCallError(CosimError):
    """An FMU call did not return OK (or the FMU logged errors during it).

    Attributes
    ----------
    instance, call : str
        The component instance and the FMI function.
    time : float
        Simulated time of the call [s].
    status : int
        The FMI status returned.
    messages : list of str
        What the FMU logged (status Warning and above) during the run.
    """

    def __init__(self, instance: str, call: str, time: float, status: int, messages=()):
        self.instance, self.call, self.time, self.status = instance, call, time, status
        self.messages = list(messages)
        text = (f"{instance}: {call} at t = {time:.6g} s returned "
                f"{STATUS_NAMES.get(status, status)}")
        if self.messages:
            text += "".join(f"\n  {m}" for m in self.messages[-10:])
        super().__init__(text)

    def __reduce__(self):  # pickled by its fields (a run in a worker process reports it)
        return type(self), (self.instance, self.call, self.time, self.status, self.messages)


class FmuDiscard(FmuCallError):
    """The FMU discarded a step (it could not complete it: a non-finite value, a diverging state)."""


class FmuFailure(FmuCallError):
    """The FMU returned Error or Fatal, or refused its parameters."""


class ConfigurationError(CosimError, ValueError):
    """Bad input to the master (unknown variable, ill-typed value, bad step); names it and the value."""


class ParametersRefused(FmuFailure, ConfigurationError):
    """An FMU refused its parameters at initialisation (it logged errors naming them)."""

    def __init__(self, instance: str, call: str, time: float, status: int, messages=()):
        super().__init__(instance, call, time, status, messages)
        self.args = (f"{instance}: parameters refused at initialisation, before any step:"
                     + "".join(f"\n  {m}" for m in self.messages),)

    def __str__(self):
        return self.args[0]


class AlgebraicLoopError(CosimError):
    """Direct-feedthrough connections form a loop: no exchange order exists."""


class OpenInputsWarning(UserWarning):
    """Some inputs of the system are fed by no connection: they keep their start values."""
