"""The calibration figures drawn by a second process: the same bytes, its errors raised, no leftovers."""

from __future__ import annotations

import pytest
from helpers import simulate

from study.calibration import CalibrationSettings, GASettings, calibrate
from study.viz import FigureProcess, calibration_figures
from study.viz._background import _background_possible

NAMES = ("errors.png", "error_map.png", "parameters.png", "convergence.png")

needs_fork = pytest.mark.skipif(not _background_possible(), reason="no fork or a single core")


@pytest.fixture(scope="module")
def fitted(robot):
    """A small ga+lm calibration of noisy simulated points, 24 poses, 6 held out."""
    measurements, _, _ = simulate(robot, poses=24, seed=4)
    settings = CalibrationSettings(
        method="ga+lm", holdout=0.25, ga=GASettings(population=40, generations=15, seed=2)
    )
    return calibrate(robot, measurements, settings, progress=False), measurements


@needs_fork
def test_background_draws_the_same_bytes_as_in_process(fitted, tmp_path):
    result, measurements = fitted
    (tmp_path / "here").mkdir()
    (tmp_path / "there").mkdir()
    calibration_figures(tmp_path / "here", result, measurements)
    with FigureProcess() as drawer:
        assert drawer.background
        child = drawer._process
        drawer.calibration_figures(tmp_path / "there", result, measurements)
        assert child.is_alive()  # it drew them, not this process
    assert not child.is_alive()
    for name in NAMES:
        here, there = ((tmp_path / d / name).read_bytes() for d in ("here", "there"))
        assert here[:8] == b"\x89PNG\r\n\x1a\n" and here == there, name


@needs_fork
def test_an_error_in_the_drawing_is_raised_and_the_child_stopped(fitted, tmp_path):
    result, measurements = fitted
    with pytest.raises(FileNotFoundError), FigureProcess() as drawer:
        child = drawer._process
        drawer.calibration_figures(tmp_path / "no-such-folder", result, measurements)
    assert not child.is_alive()
    assert list(tmp_path.iterdir()) == []


def test_without_a_second_process_it_draws_here(fitted, tmp_path):
    result, measurements = fitted
    with FigureProcess(background=False) as drawer:
        drawer.calibration_figures(tmp_path, result, measurements)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(NAMES)
