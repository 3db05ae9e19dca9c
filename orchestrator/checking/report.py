"""``cosim check``'s output: a Markdown table a person reads, JSON a CI reads."""

from __future__ import annotations

from itertools import groupby
import json
from pathlib import Path

#: How each verdict is shown in the table.
SHOWN = {"holds": "holds", "n/a": "n/a", "fails": "**fails**", "crashed": "**crashed**",
         "hung": "**hung**"}


def _cell(text: str, limit: int = 400) -> str:
    text = " ".join(str(text).split()).replace("|", "\\|")
    return text if len(text) <= limit else text[:limit - 1] + "…"


def markdown(rows) -> str:
    """One table per FMU (check, verdict, detail, seconds) and a closing line of counts."""
    parts = []
    for fmu, group in groupby(rows, key=lambda row: row.fmu):
        group = list(group)
        failed = sum(not row.passed for row in group)
        verdict = ("every row holds" if not failed
                   else "1 row fails" if failed == 1 else f"{failed} rows fail")
        parts.append(f"## {fmu}: {verdict}\n")
        parts.append("| check | verdict | detail | s |\n|---|---|---|---:|")
        parts += [f"| {_cell(row.title)} | {SHOWN.get(row.verdict, row.verdict)} | "
                  f"{_cell(row.detail)} | {row.seconds:.1f} |" for row in group]
        parts.append("")
    failed = [row for row in rows if not row.passed]
    fmus = len({row.fmu for row in rows})
    parts.append(f"{len(rows)} rows on {fmus} FMU{'s' if fmus != 1 else ''}: "
                 + ("every row holds." if not failed
                    else "1 does not hold." if len(failed) == 1 else f"{len(failed)} do not hold."))
    return "\n".join(parts) + "\n"


def write_json(rows, path: Path) -> None:
    """``{"passed": bool, "rows": [...]}`` (each row as :meth:`.runner.Row.as_json`)."""
    document = {"passed": all(row.passed for row in rows), "rows": [r.as_json() for r in rows]}
    Path(path).write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
