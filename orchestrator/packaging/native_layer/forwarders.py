"""The C functions of the native layer that pass every FMI call on to pythonfmu's binary.

They are generated from the FMI headers fmpy ships (``fmpy/c-code``), so that every function
the standard declares is exported with the standard's own signature (the headers' function
declarations check it when the layer is compiled).  Each forwarder makes sure the calling
thread keeps a Python thread state (``ENTER()``, :file:`layer.c`), then calls the same
function of pythonfmu's binary; a function that binary lacks returns an error status and
says so through the instance's logger (``MISSING``).  The instantiation functions
(``INSTANTIATE``) bring Python up under the process-wide lock, hand pythonfmu the resource
folder in the form it reads, and report a failure through the importer's logger instead of
crashing.  ``GetVersion`` and ``GetTypesPlatform`` return
the header's constants: an importer may call them before anything is loaded.  The FMI 3.0
functions of :data:`MODEL_EXCHANGE_RULES` check a Model Exchange instance's state, array
sizes and time first (:file:`model_exchange.h`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import re

import fmpy

#: The FMI headers (fmpy's copies of the standard's).
HEADERS = Path(fmpy.__file__).parent / "c-code"

_QUALIFIERS = {"const", "struct", "unsigned"}


@dataclass(frozen=True)
class Function:
    """One FMI function: its name, return type and parameters (declarations and names)."""

    name: str
    returns: str
    declarations: tuple[str, ...]
    names: tuple[str, ...]


def _parameter(text: str, index: int) -> tuple[str, str]:
    """``(declaration, name)`` of one parameter; an unnamed one (``fmi2Byte[]``) gets one."""
    text = " ".join(text.split())
    array = text.endswith("]")
    body = re.sub(r"\[\s*\]$", "", text).strip()
    tokens = [t for t in re.findall(r"\w+", body) if t not in _QUALIFIERS]
    if len(tokens) >= 2 and not body.endswith("*"):
        return text, tokens[-1]
    name = f"argument{index}"
    return f"{body} {name}{'[]' if array else ''}", name


def functions(fmi_version: int) -> list[Function]:
    """Every function ``fmi{version}Functions.h`` declares, in its order."""
    types = re.sub(r"/\*.*?\*/", "", (HEADERS / f"fmi{fmi_version}FunctionTypes.h").read_text(),
                   flags=re.S)
    declared = {}
    pattern = rf"typedef\s+((?:const\s+)?\w+\s*\**)\s*(fmi{fmi_version}\w+)TYPE\s*\(([^;]*?)\)\s*;"
    for returns, name, parameters in re.findall(pattern, types):
        parts = [p for p in parameters.split(",") if p.strip() not in ("", "void")]
        pairs = [_parameter(p, i) for i, p in enumerate(parts)]
        declared[name] = Function(name, " ".join(returns.split()), tuple(d for d, _ in pairs),
                                  tuple(n for _, n in pairs))
    exported = re.findall(rf"FMI{fmi_version}_Export\s+\w+TYPE\s+(fmi{fmi_version}\w+)\s*;",
                          (HEADERS / f"fmi{fmi_version}Functions.h").read_text())
    return [declared[name] for name in exported]


#: The parameter of each instantiation function that names the resources.
RESOURCE_PARAMETERS = ("fmuResourceLocation", "resourcePath")


@dataclass(frozen=True)
class ModeRule:
    """What the layer checks of one FMI 3.0 function on a Model Exchange instance
    (:file:`model_exchange.h`): the states it is allowed in, the state it leads to, the size
    argument it checks (``(size, array, COUNT_STATES | COUNT_INDICATORS)``), the time argument."""

    allowed: str
    becomes: str = "MODE_UNCHANGED"  # the state stays
    size: tuple[str, str, str] | None = None
    time: str | None = None


_EVALUATED = "MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS_TIME | MODE_TERMINATED"

#: The FMI 3.0 Model Exchange state machine (FMI 3.0, section 3.2), as the layer keeps it.
MODEL_EXCHANGE_RULES = {
    "fmi3EnterInitializationMode": ModeRule("MODE_INSTANTIATED", "MODE_INITIALIZATION"),
    "fmi3ExitInitializationMode": ModeRule("MODE_INITIALIZATION", "MODE_EVENT"),
    "fmi3EnterEventMode": ModeRule("MODE_CONTINUOUS_TIME", "MODE_EVENT"),
    "fmi3UpdateDiscreteStates": ModeRule("MODE_EVENT"),
    "fmi3EnterContinuousTimeMode": ModeRule("MODE_EVENT", "MODE_CONTINUOUS_TIME"),
    "fmi3CompletedIntegratorStep": ModeRule("MODE_CONTINUOUS_TIME"),
    "fmi3Terminate": ModeRule("MODE_EVENT | MODE_CONTINUOUS_TIME", "MODE_TERMINATED"),
    "fmi3Reset": ModeRule("MODE_ANY", "MODE_INSTANTIATED"),
    "fmi3SetTime": ModeRule("MODE_EVENT | MODE_CONTINUOUS_TIME", time="time"),
    "fmi3SetContinuousStates": ModeRule(
        "MODE_CONTINUOUS_TIME", size=("nContinuousStates", "continuousStates", "COUNT_STATES")),
    "fmi3GetContinuousStateDerivatives": ModeRule(
        _EVALUATED, size=("nContinuousStates", "derivatives", "COUNT_STATES")),
    "fmi3GetEventIndicators": ModeRule(
        _EVALUATED, size=("nEventIndicators", "eventIndicators", "COUNT_INDICATORS")),
    "fmi3GetContinuousStates": ModeRule(
        _EVALUATED, size=("nContinuousStates", "continuousStates", "COUNT_STATES")),
    "fmi3GetNominalsOfContinuousStates": ModeRule(
        _EVALUATED, size=("nContinuousStates", "nominals", "COUNT_STATES")),
}


def _checked_call(function: Function, call: str) -> str:
    """The statements that return ``call`` (an expression ending in ``;``), with the checks of :data:`MODEL_EXCHANGE_RULES`."""
    rule = MODEL_EXCHANGE_RULES.get(function.name)
    if rule is None:
        return f"    return {call}"
    handle, name = function.names[0], f'"{function.name}"'
    checks = [f"mode_allows({handle}, {rule.allowed}, {name})"]
    if rule.size:
        size, array, what = rule.size
        checks.append(f"size_matches({handle}, {what}, {size}, {array}, {name})")
    if rule.time:
        checks.append(f"time_finite({handle}, {rule.time}, {name})")
    refused = f"    if (!({' && '.join(checks)})) return fmi3Error;\n"
    if rule.becomes == "MODE_UNCHANGED":
        return f"{refused}    return {call}"
    return (f"{refused}    fmi3Status status = {call}\n"
            f"    if (status <= fmi3Warning) mode_becomes({handle}, {rule.becomes});\n"
            f"    return status;")


def _definition(function: Function, fmi_version: int) -> str:
    prefix = f"fmi{fmi_version}"
    signature = (f"FMI{fmi_version}_Export {function.returns} {function.name}"
                 f"({', '.join(function.declarations) or 'void'})")
    if function.name == f"{prefix}GetVersion":
        return f"{signature}\n{{\n    return {prefix}Version;\n}}"
    if function.name == f"{prefix}GetTypesPlatform":
        return f"{signature}\n{{\n    return {prefix}TypesPlatform;\n}}"
    if function.name.startswith(f"{prefix}Instantiate"):
        (given,) = [n for n in function.names if n in RESOURCE_PARAMETERS]
        arguments = ", ".join("handed" if n == given else n for n in function.names)
        return (f"{signature}\n{{\n    INSTANTIATE({function.returns}, {function.name}, {given}, "
                f"real_{function.name}({arguments}));\n}}")
    failed = {"void": "", f"{prefix}Status": f" {prefix}Error"}.get(function.returns, " NULL")
    handle = function.names[0]
    call = f"real_{function.name}({', '.join(function.names)});"
    if function.name == f"{prefix}FreeInstance":
        call += f"\n    FREED({handle});"
    body = f"    {call}" if function.returns == "void" else _checked_call(function, call)
    return (f"{signature}\n{{\n    ENTER();\n    if (real_{function.name} == NULL) {{\n"
            f"        MISSING({handle}, \"{function.name}\");\n        return{failed};\n    }}\n"
            f"{body}\n}}")


def forwarders_source(fmi_version: int) -> str:
    """The C source of the forwarders and of ``resolve(library)``, which looks up every
    function of pythonfmu's binary (included by :file:`layer.c`)."""
    every = functions(fmi_version)
    pointers = [f"static {f.name}TYPE *real_{f.name};" for f in every]
    resolve = ["static void resolve(library original)", "{"]
    resolve += [f"    real_{f.name} = ({f.name}TYPE *)library_symbol(original, \"{f.name}\");"
                for f in every]
    resolve.append("}")
    definitions = [_definition(f, fmi_version) for f in every]
    machine = ['#include "model_exchange.h"', ""] if fmi_version == 3 else []
    return "\n".join([f"/* Generated by {__name__}: do not edit. */", *pointers, "",
                      *resolve, "", *machine, *(d + "\n" for d in definitions)])
