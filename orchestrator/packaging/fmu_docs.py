"""The variable table of a built FMU, in the Markdown form of the FMU READMEs."""

import fmpy


def _range(variable) -> str:
    if variable.min is None and variable.max is None:
        return ""
    return f"[{variable.min if variable.min is not None else '−∞'}, " \
           f"{variable.max if variable.max is not None else '∞'}]"


def variable_table(fmu) -> str:
    """Markdown table of every variable of ``fmu``: name, causality, variability, type,
    start, declared range, unit, description."""
    lines = ["| name | causality | variability | type | start | range | unit | description |",
             "|---|---|---|---|---|---|---|---|"]
    for v in fmpy.read_model_description(str(fmu)).modelVariables:
        start = "" if v.start is None else v.start
        lines.append(f"| `{v.name}` | {v.causality} | {v.variability} | {v.type} | {start} "
                     f"| {_range(v)} | {v.unit or ''} | {v.description} |")
    return "\n".join(lines)
