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


@needs_fork
def test_an_error_in_the_forked_half_is_raised(fitted, tmp_path, monkeypatch):
    import study.viz._study as drawing

    def broken(*args, **kwargs):
        raise ValueError("parameters_plot broke")

    monkeypatch.setattr(drawing, "parameters_plot", broken)  # drawn by the second half
    result, measurements = fitted
    with pytest.raises(ValueError, match="parameters_plot broke"), FigureProcess() as drawer:
        drawer.calibration_figures(tmp_path, result, measurements)
    assert "errors.png" in {p.name for p in tmp_path.iterdir()}  # the first half drew


@needs_fork
def test_a_kill_leaves_no_process_writing(fitted, tmp_path, monkeypatch):
    """Stopped mid-drawing (as on Ctrl-C): the child and the half it forked are gone."""
    import time

    import study.viz._study as drawing

    monkeypatch.setattr(drawing, "parameters_plot", lambda *a: time.sleep(600))  # never ends
    result, measurements = fitted
    from study.viz._background import _gone

    with FigureProcess() as drawer:
        child = drawer._process.pid
        drawer.submit(tmp_path, result, measurements)
        deadline = time.monotonic() + 30
        while not drawer._helper.value and time.monotonic() < deadline:
            time.sleep(0.001)  # until the child has forked its second half
        half = drawer._helper.value
        assert half
        drawer.stop(kill=True)
        written = sorted(p.name for p in tmp_path.iterdir())
        assert _gone(child) and _gone(half)
    time.sleep(1.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == written
