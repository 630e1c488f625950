"""Shared fixtures: the UR5 from local files, seeded generators; the browser marker's rule."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from study import load_robot

# tests/ on the path, so that the subfolders import helpers and reference_kinematics by name
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def robot():
    return load_robot("ur5")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


#: Set to 1 (as .ci/run does) to make a missing chromium fail the browser tests, not skip them.
REQUIRE_BROWSER_ENV = "STUDY_REQUIRE_BROWSER"


def pytest_runtest_setup(item: pytest.Item) -> None:
    """Tests marked ``data`` need their real data files, tests marked ``browser`` Debian's
    chromium: each skipped without them, failed under CI (helpers.require_data)."""
    from helpers import require_data

    for mark in item.iter_markers("data"):
        require_data(*mark.args)
    if item.get_closest_marker("browser") is None or shutil.which("chromium") is not None:
        return
    reason = "needs Debian's chromium (apt-get install chromium)"
    if os.environ.get(REQUIRE_BROWSER_ENV) == "1":
        pytest.fail(f"{reason}; {REQUIRE_BROWSER_ENV}=1 forbids skipping it", pytrace=False)
    pytest.skip(reason)
