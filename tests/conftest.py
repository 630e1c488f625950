"""Shared fixtures: the UR5 from local files, seeded generators."""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot


@pytest.fixture(scope="session")
def robot():
    return load_robot("ur5")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
