"""The README's Python example runs as written (so the front page cannot drift from the API)."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).parent.parent


def test_readme_python_example_runs(capsys):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python example"
    cwd = os.getcwd()
    os.chdir(ROOT)  # the example reads problems/ relative to the repository
    try:
        namespace: dict = {}
        exec(compile(blocks[0], "README.md", "exec"), namespace)  # noqa: S102
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    assert "INFEASIBLE" in out  # the Fig. 1 primitive at T = 4 s cannot be flown as it is
    assert namespace["fixed"].report.feasible  # and its repair is certified
