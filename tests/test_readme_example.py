"""The README's Python API example runs as it is written, from an empty folder."""

from pathlib import Path
import re
import subprocess
import sys

import pytest

README = Path(__file__).parents[1] / "README.md"


def _python_blocks(section: str) -> list[str]:
    text = README.read_text(encoding="utf-8").split(f"## {section}\n")[1].split("\n## ")[0]
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.mark.slow
def test_the_python_api_example_runs(tmp_path):
    (code,) = _python_blocks("Python API")
    (tmp_path / "example.py").write_text(code, encoding="utf-8")
    ran = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)
    assert ran.returncode == 0, ran.stderr
    lines = ran.stdout.splitlines()
    assert lines[0].startswith("completed RMS e = ") and lines[1].startswith("5001 m ")
    assert (tmp_path / "results-kn25" / "fls-lqg-ekf" / "results.csv").exists()
    assert (tmp_path / "build" / "ssp" / "FlexibleRobot.ssp").exists()
    assert any(line.startswith("The FLAEKF is better than the EKF: ") for line in lines)
    # Only what the example asked for was written.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["build", "example.py", "results-kn25"]
