"""The README opens with the two commands a newcomer runs, and CI runs exactly its test command."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _first_bash_block() -> list[str]:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"```bash\n(.*?)```", text, re.S)
    assert m, "README.md has no bash block"
    return [line for line in m.group(1).splitlines() if line and not line.startswith("#")]


def test_readme_opens_with_install_and_demo_then_the_tests():
    install, tests = _first_bash_block()[:2]
    assert "pip install" in install and install.endswith("sctmot demo --out runs/demo")
    assert tests == ". .venv/bin/activate && python -m pytest -q"


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    command = _first_bash_block()[1].split("&&")[-1].strip()
    assert "\n" + command + "\n" in ci and '"$rc" -eq 5' in ci  # no test collected is a failure too
