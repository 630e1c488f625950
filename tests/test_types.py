"""Static types: mypy clean on kinematics/, models/, measurements/ and calibration/ (the layers the fits rest on)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
CHECKED = ("study/kinematics", "study/models", "study/measurements", "study/calibration")


def test_mypy_is_clean_on_the_typed_layers():
    pytest.importorskip("mypy", reason="mypy is in the [test] extra; pip install -e '.[test]'")
    done = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-incremental", *CHECKED],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
