"""Simulate one built FMU on its own with ``fmpy.simulate_fmu`` (inputs at their start values)."""

from __future__ import annotations

from ctypes import byref
from pathlib import Path
import time

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, printLogMessage
from fmpy.util import write_csv

from ..errors import StandaloneRunError

#: FMI status codes from fmi2Warning up, which the FMU's logger messages are kept for.
_WARNING = 1

#: fmpy's own logger (it prints), as a C callback that lives as long as the process.
_FMPY_LOGGER = fmi2CallbackLoggerTYPE(printLogMessage)


def _give_fmpy_its_logger_back() -> None:
    """Point fmpy's FMI 2.0 logging proxy at fmpy's own logger again.

    ``fmpy.simulate_fmu(..., logger=...)`` hands the logger to a native proxy that formats
    the messages, and the proxy keeps it in one global of the process
    (``fmpy/logging``'s ``addLoggerProxy``), which every later FMI 2.0 FMU instantiated with
    fmpy's default callbacks logs through. That logger dies with the run; the next FMU's
    first message would then call freed memory (a segfault, measured: ``cosim simulate``
    in-process, then ``FlexibleRobotSystem.fmu`` in fmpy).
    """
    from fmpy.logging import addLoggerProxy
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _FMPY_LOGGER
    addLoggerProxy(byref(callbacks))


def parse_assignments(assignments) -> dict[str, float | int | bool]:
    """Turn ``["name=value", ...]`` into a dict of start values.

    Values are read as int, then float, then ``true``/``false``; anything else is an error
    naming the assignment.
    """
    values = {}
    for assignment in assignments:
        name, sep, text = assignment.partition("=")
        if not sep or not name:
            raise ValueError(f"--set {assignment!r}: expected NAME=VALUE")
        values[name.strip()] = parse_value(name, text.strip())
    return values


def parse_value(name: str, text: str):
    """``text`` as int, then float, then true/false; ValueError naming ``name`` otherwise."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    raise ValueError(f"--set {name}={text!r}: not a number or true/false")


def _as_lines(messages) -> str:
    return "".join(f"\n  {message}" for message in messages)


def simulate_alone(fmu: Path, stop_time: float, step_size: float, start_values: dict,
                   out: Path | None = None):
    """Run ``fmu`` alone from 0 to ``stop_time`` with communication step ``step_size``.

    Parameters
    ----------
    fmu : Path
        The FMU file.
    stop_time, step_size : float
        Stop time and communication step [s].
    start_values : dict
        Parameter or input start values by variable name.
    out : Path, optional
        CSV file for the results (written when given).

    Returns
    -------
    result : numpy structured array
        fmpy's result, one row per communication point.
    wall_time : float
        Seconds the simulation took.
    """
    names = {v.name for v in fmpy.read_model_description(str(fmu)).modelVariables}
    unknown = sorted(set(start_values) - names)
    if unknown:
        raise ValueError(f"{fmu.name}: no variable named {', '.join(unknown)}")
    messages = []

    def keep_message(*entry):
        # FMI 2.0: (environment, instance, status, category, message);
        # FMI 3.0: (environment, status, category, message).
        status, message = entry[-3], entry[-1]
        if status >= _WARNING:
            messages.append(message.decode("utf-8", "replace"))

    started = time.perf_counter()
    try:
        # pythonfmu drops every log message unless logging is on, errors included.
        result = fmpy.simulate_fmu(str(fmu), stop_time=stop_time, step_size=step_size,
                                   output_interval=step_size, start_values=start_values,
                                   debug_logging=True, logger=keep_message)
    except FMICallException as error:
        raise StandaloneRunError(f"{fmu.name}: {error}" + _as_lines(messages)) from None
    finally:
        _give_fmpy_its_logger_back()
    wall_time = time.perf_counter() - started
    if result["time"][-1] < stop_time - 0.5 * step_size:  # fmpy stops quietly on fmi2Discard
        raise StandaloneRunError(f"{fmu.name}: the step from t = {result['time'][-1]:g} s was "
                                 "discarded" + _as_lines(messages))
    if messages:  # errors logged at initialisation, e.g. refused parameters
        raise StandaloneRunError(f"{fmu.name}: the FMU reported errors" + _as_lines(messages))
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        write_csv(str(out), result)
    return result, wall_time
