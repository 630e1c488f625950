"""The CLI and a study config set the same calibration settings, through one builder."""

from __future__ import annotations

import dataclasses

import pytest

from study.calibration import CALIBRATION_KEYS, GA_KEYS, MODEL_KEYS, calibration_settings_from
from study.cli import build_parser
from study.cli._calibrate import settings_from_args
from study.experiment import StudyConfig, calibration_settings, load_config
from study.experiment._config import CalibrationSection, GASection

REQUIRED = ["calibrate", "--measurements", "m.csv", "--out", "cal"]
# A value other than the default for every [calibration] and [ga] setting.
CHANGED = {
    "calibration": {
        "method": "lm",
        "fitness": "paper",
        "prior_length_mm": 0.5,
        "prior_angle_deg": 0.05,
        "loss": "huber",
        "ga_poses": 30,
    },
    "ga": {
        "population": 40,
        "generations": 20,
        "threshold": 0.1,
        "crossover_probability": 0.8,
        "mutation_probability": 0.3,
        "tournament": 4,
        "eta": 10.0,
        "bound": 2.5,
        "elite": 1,
    },
}


def _calibrate_options() -> set[str]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    return {s for a in sub.choices["calibrate"]._actions for s in a.option_strings}


def _option(key: str) -> str:
    return "--" + key.replace("_", "-")


def test_every_config_setting_has_a_cli_option():
    options = _calibrate_options()
    config_keys = [f.name for f in dataclasses.fields(CalibrationSection)]
    config_keys += [f.name for f in dataclasses.fields(GASection)]
    # compare_models: a study calibrates several models side by side; the CLI fits one
    missing = [k for k in config_keys if k != "compare_models" and _option(k) not in options]
    assert missing == []
    assert {_option(k) for k in CALIBRATION_KEYS + GA_KEYS} <= options
    assert set(config_keys) <= set(CALIBRATION_KEYS + GA_KEYS + MODEL_KEYS)


def test_changed_values_give_equal_settings(tmp_path):
    assert set(CHANGED["calibration"]) | set(MODEL_KEYS) == {
        f.name for f in dataclasses.fields(CalibrationSection)
    }
    assert set(CHANGED["ga"]) == {f.name for f in dataclasses.fields(GASection)}
    lines = ["seed = 7"]
    for section, values in CHANGED.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {v!r}".replace("'", '"') for k, v in values.items()]
    toml = tmp_path / "changed.toml"
    toml.write_text("\n".join(lines) + "\n", encoding="utf-8")
    from_config = calibration_settings(load_config(toml))

    argv = REQUIRED + ["--seed", "7"]
    for values in CHANGED.values():
        for key, value in values.items():
            argv += [_option(key), str(value)]
    from_cli = settings_from_args(build_parser().parse_args(argv))
    assert from_cli == from_config
    defaults = calibration_settings(StudyConfig(seed=7))
    changed = [
        f.name
        for f in dataclasses.fields(defaults)
        if getattr(defaults, f.name) != getattr(from_cli, f.name)
    ]
    assert "ga" in changed and len(changed) == len(CHANGED["calibration"]) + 1


def test_defaults_are_the_configs():
    """``study calibrate`` with no setting fits like a study config with none."""
    from_cli = settings_from_args(build_parser().parse_args(REQUIRED + ["--seed", "1"]))
    assert from_cli == calibration_settings(StudyConfig(seed=1))


def test_the_builder_refuses_a_key_that_is_no_setting():
    with pytest.raises(ValueError, match="not calibration settings: prior_lenght_mm, ga.popsize"):
        calibration_settings_from({"prior_lenght_mm": 1.0}, {"popsize": 3})
