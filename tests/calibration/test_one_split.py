"""One calibration draws its training/held-out split once: ``study calibrate``'s fit draws
it and hands it down (``calibrate_model`` → ``calibrate_compliant`` → ``calibrate``)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import simulate

from study import load_robot
from study.calibration import _calibrate, _compliant, split_rows
from study.cli import _calfit, build_parser
from study.cli._calfit import fit
from study.cli._calibrate import settings_from_args


@pytest.mark.parametrize("compliance", [False, True])
def test_the_split_is_drawn_once_and_is_the_result_s(compliance, monkeypatch, tmp_path):
    robot = load_robot("ur5")
    data, _, _ = simulate(robot, "offsets", poses=40, noise_m=2e-5, seed=4)
    words = ["calibrate", "--measurements", "m.csv", "--out", str(tmp_path / "cal")]
    words += ["--method", "lm", "--quiet", "--holdout", "0.25", "--seed", "7"]
    args = build_parser().parse_args(words + (["--compliance"] if compliance else []))
    args.model = "complete" if compliance else "dh"  # as the command's run sets it
    drawn: list[int] = []

    def counting(n, fraction, seed):
        drawn.append(n)
        return split_rows(n, fraction, seed)

    for module in (_calfit, _calibrate, _compliant):
        monkeypatch.setattr(module, "split_rows", counting, raising=False)
    monkeypatch.setattr("study.calibration.split_rows", counting)
    result, _, _ = fit(args, robot, data, settings_from_args(args))
    assert drawn == [len(data)]  # once, by the command's fit
    train, held = split_rows(len(data), 0.25, 7)
    assert np.array_equal(result.train_index, train)
    assert np.array_equal(result.holdout_index, held)
