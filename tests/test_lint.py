"""Lint and format: ruff's rules of pyproject.toml (Google-style docstrings among them) hold."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TREES = ("study", "tests", "benchmarks", "docs")


@pytest.mark.parametrize("command", [["check"], ["format", "--check"]], ids=["check", "format"])
def test_ruff_is_clean(command):
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is in the [test] extra; pip install -e '.[test]'")
    done = subprocess.run(
        [ruff, *command, *TREES], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout + done.stderr
