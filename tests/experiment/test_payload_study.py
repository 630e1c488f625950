"""The paper study with payloads: ``[truth] compliance``, ``[device] payload_kg``,
``[calibration] compliance`` (validated, deterministic), and what the compliant fit buys.

The cell: the issue's compliant UR5 (shoulder 1e5 Nm/rad, elbow 5e4, wrists 1e4) picking
products of 0-5 kg, 40 poses, 0.02 mm noise per axis, least squares. The bound on the
compliant fit's static error at A and B (carrying 5 kg) is a multiple of the noise floor
σ·sqrt(p/3n) per axis (σ 0.02 mm, p the identified parameters, n the poses), √3 for 3-D.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from study.errors import ConfigError
from study.experiment import Study, expand_grid, grid_label, load_config, parse_config, run_study
from study.resources import configs_dir

COMPLIANCE = [0.0, 1e-5, 2e-5, 1e-4, 1e-4, 1e-4]
NOISE_MM = 0.02


def payload_config(compliance: bool, payload=(0.0, 5.0), truth=COMPLIANCE, seed: int = 3):
    raw = {
        "name": "payload",
        "seed": seed,
        "truth": {} if truth is None else {"compliance": list(truth)},
        "device": {"poses": 40, "noise_mm": NOISE_MM}
        | ({} if payload is None else {"payload_kg": list(payload)}),
        "calibration": {"method": "lm", "compare_models": [], "compliance": compliance},
        "experiment": {"workspace_poses": 60, "trials": 3, "scene": False},
    }
    return parse_config(raw, "payload.toml")


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        (
            {"truth": {"compliance": [0, 1e-5]}},
            "s.toml [truth]: key 'compliance': expected 6 compliances >= 0 (rad/Nm, joints 1 to 6), found [0, 1e-05]",
        ),
        ({"truth": {"compliance": [0, 0, 0, -1e-4, 0, 0]}}, "key 'compliance': expected 6"),
        ({"truth": {"compliance": [0, 0, 0, math.nan, 0, 0]}}, "key 'compliance': expected 6"),
        ({"truth": {"compliance": "soft"}}, "key 'compliance': expected list | None"),
        (
            {"device": {"payload_kg": [5, 1]}},
            "s.toml [device]: key 'payload_kg': found [5, 1]; expected masses >= 0 kg, low <= high",
        ),
        ({"device": {"payload_kg": -2}}, "key 'payload_kg': found -2; expected masses >= 0"),
        ({"device": {"payload_kg": [0, 5, 6]}}, "expected a mass in kg or [low, high]"),
        ({"device": {"payload_kg": [0, "a"]}}, "expected a mass in kg (2) or a range"),
        ({"device": {"payload_kgs": 2}}, "unknown key 'payload_kgs'; did you mean 'payload_kg'?"),
        (
            {"calibration": {"compliance": "yes"}},
            "s.toml [calibration]: key 'compliance': expected bool, found str 'yes'",
        ),
    ],
)
def test_bad_payload_keys_are_refused(raw, message):
    with pytest.raises(ConfigError) as caught:
        parse_config(raw, "s.toml")
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_good_payload_keys_and_the_rigid_vs_compliant_grid():
    config = parse_config({"device": {"payload_kg": 2}}, "s.toml")
    assert config.device.payload_kg == 2 and config.calibration.compliance is False
    example = load_config(configs_dir() / "paper_payload.toml")
    assert example.truth.compliance == COMPLIANCE
    assert example.device.payload_kg == [0.0, 5.0]
    grid = expand_grid(example)
    assert [grid_label(g, example) for g in grid] == ["compliance=False", "compliance=True"]
    assert [g.calibration.compliance for g in grid] == [False, True]


def test_no_payload_keys_draw_nothing_new():
    """Without payload keys a study's report has no payload section and no masses."""
    config = payload_config(False, payload=None, truth=None)
    study = Study(config, progress=False)
    assert study.cell.section() is None and study.truth.compliance is None
    measured, _, _ = study.measure()
    assert not measured.has_payload


def test_a_payload_study_is_deterministic(tmp_path):
    config = payload_config(True)
    first = run_study(config, tmp_path / "a", force=False, progress=False)
    second = run_study(config, tmp_path / "b", force=False, progress=False)
    for name in ("report.json", "table1.csv", "report.md", "calibration/parameters.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert json.dumps(first, sort_keys=True) == json.dumps(second, sort_keys=True)
    masses = [r["payload_kg"] for r in first["table1"]]
    assert all(0.0 <= m <= 5.0 for m in masses) and len(set(masses)) == len(masses)
    assert (tmp_path / "a" / "table1.csv").read_text().splitlines()[0].endswith(",payload_kg")
    assert first["payload"]["payload_kg"] == [0.0, 5.0]
    assert first["payload"]["truth_compliance_rad_per_nm"] == COMPLIANCE
    joints = first["identification"]["compliance"]["joints"]
    assert [j["status"] for j in joints][0] == "not loaded"
    assert "## Payload and joint compliance" in (tmp_path / "a" / "report.md").read_text()
    assert (tmp_path / "a" / "calibration" / "compliance.json").is_file()


def test_the_compliant_fit_reaches_the_targets_under_payload():
    """Carrying 5 kg at A and B: the compliant fit is at the noise floor, the rigid one not."""
    rigid, rigid_parts = _static(payload_config(False))
    compliant, parts = _static(payload_config(True))
    result = parts["result"]
    p, n = int(np.sum(result.identified)), len(parts["measured"])
    floor_mm = NOISE_MM * math.sqrt(p / (3 * n)) * math.sqrt(3)
    assert max(compliant.values()) < 3 * floor_mm, (compliant, floor_mm)
    assert min(rigid.values()) > 5 * floor_mm, (rigid, floor_mm)
    fitted = result.model.compliance(result.x)
    assert np.allclose(fitted[1:3], COMPLIANCE[1:3], rtol=0.3)
    # the compliant model commands each pick for its own mass: the commands differ
    study = Study(payload_config(True), progress=False)
    pose = parts["commands"]["A"]["pose"]
    light = study.cell.command(study.robot, result, pose, "ik", "A", 0.0)
    heavy = study.cell.command(study.robot, result, pose, "ik", "A", 5.0)
    assert np.max(np.abs(heavy - light)) > 1e-4


def _static(config):
    report, artefacts = Study(config, progress=False).run()
    return report["error_budget"]["static_error_mm"], artefacts


def test_the_payload_section_is_left_out_of_a_rigid_study():
    config = dataclasses.replace(load_config(), camera=None)
    assert Study(config, progress=False).cell.section() is None


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("3:1", "--payload-kg: found '3:1'; expected masses >= 0 kg, low <= high"),
        ("-1", "--payload-kg: found '-1'; expected masses >= 0 kg, low <= high"),
        ("abc", "--payload-kg: found 'abc'; expected a mass in kg (2) or a range low:high (0:5)"),
        ("1:2:3", "--payload-kg: found '1:2:3'; expected a mass in kg (2) or a range"),
        ("nan", "--payload-kg: found 'nan'; expected a mass in kg (2) or a range"),
    ],
)
def test_bad_payload_specs(spec, message):
    """The messages of docs/errors.md's ``--payload-kg`` rows."""
    from study.simulation import payload_range

    with pytest.raises(ConfigError, match="^" + message.replace("(", r"\(").replace(")", r"\)")):
        payload_range(spec)
