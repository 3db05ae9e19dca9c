"""The variable table of a built FMU, in the Markdown form of the FMU READMEs."""

import fmpy


def variable_table(fmu) -> str:
    """Markdown table of every variable of ``fmu``: name, causality, type, start, unit, description."""
    lines = ["| name | causality | type | start | unit | description |",
             "|---|---|---|---|---|---|"]
    for v in fmpy.read_model_description(str(fmu)).modelVariables:
        start = "" if v.start is None else v.start
        lines.append(f"| `{v.name}` | {v.causality} | {v.type} | {start} | {v.unit or ''} "
                     f"| {v.description} |")
    return "\n".join(lines)
