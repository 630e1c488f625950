"""``study simulate/calibrate/predict/compensate`` with payloads and joint compliances.

The issue's compliant UR5 (shoulder 1e5 Nm/rad, elbow 5e4, wrists 1e4), payloads 0-5 kg,
60 poses, 0.02 mm noise: ``calibrate --compliance`` then ``predict`` on held-out poses and
payloads (noise free: the prediction's own error) must be within 0.03 mm RMS.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from helpers import REPO, run_cli

from study import load_robot
from study.export import load_calibration, read_urdf_compliance
from study.kinematics import read_spec
from study.measurements import read_measurements
from study.models import CompliantModel

TRUTH = ["--truth-compliance", "0,1e-5,2e-5,1e-4,1e-4,1e-4"]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("compliance")
    simulate = ["simulate", *TRUTH, "--payload-kg", "0:5"]
    run_cli([*simulate, "--poses", "60", "--seed", "1", "--out", "train.csv"], folder, True)
    held = [*simulate, "--poses", "200", "--seed", "2", "--noise-mm", "0", "--out", "held.csv"]
    run_cli(held, folder, True)
    calibrate = ["calibrate", "--measurements", "train.csv", "--quiet", "--cv", "0"]
    run_cli([*calibrate, "--compliance", "--out", "compliant"], folder, True)
    run_cli([*calibrate, "--model", "complete", "--out", "rigid"], folder, True)
    return folder


def predicted_rms_mm(folder, calibration: str) -> float:
    done = run_cli(
        ["predict", "--calibration", calibration, "--measurements", "held.csv", "--out", "p.csv"]
        + ["--force"],
        folder,
        True,
    )
    return float(re.search(r"RMS error ([0-9.]+) mm", done.stdout).group(1))


def test_calibrate_compliance_then_predict(folder):
    header = (folder / "train.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.endswith(",payload_kg")
    compliant_mm = predicted_rms_mm(folder, "compliant")
    rigid_mm = predicted_rms_mm(folder, "rigid")
    assert compliant_mm < 0.03 < 0.2 < rigid_mm
    report = json.loads((folder / "compliant" / "report.json").read_text(encoding="utf-8"))
    status = [j["status"] for j in report["compliance"]["joints"]]
    assert status[0] == status[5] == "not loaded"
    assert any(
        "compliance of joint(s) 1, 6 (shoulder_pan_joint, wrist_3_joint) held at 0" in note
        for note in report["notes"]
    )


def test_the_folder_stores_and_loads_the_compliances(folder):
    robot, model, x = load_calibration(folder / "compliant")
    assert isinstance(model, CompliantModel) and model.n == 48
    sidecar = json.loads((folder / "compliant" / "compliance.json").read_text(encoding="utf-8"))
    values = [j["compliance_rad_per_nm"] for j in sidecar["joints"]]
    assert np.array_equal(model.compliance(x), values)
    in_urdf = read_urdf_compliance(folder / "compliant" / "calibrated.urdf")
    assert [in_urdf[name] for name in robot.joint_names] == values
    import pinocchio as pin  # the extension leaves the URDF readable

    assert pin.buildModelFromUrdf(str(folder / "compliant" / "calibrated.urdf")).nq == 6
    assert not (folder / "rigid" / "compliance.json").exists()


def test_compensate_with_a_payload(folder):
    args = ["compensate", "--calibration", "compliant", "--target", "0.45,0.1,0.25"]
    light = json.loads(run_cli([*args, "--payload-kg", "0"], folder, True).stdout)
    heavy = json.loads(run_cli([*args, "--payload-kg", "5"], folder, True).stdout)
    assert heavy["compliance"] and heavy["payload_kg"] == 5.0
    lift = np.subtract(heavy["q_calibrated_rad"], light["q_calibrated_rad"])
    assert 1e-4 < np.max(np.abs(lift)) < 1e-2  # the joints are commanded up against the load


def test_simulate_with_payloads_is_deterministic(folder):
    args = ["simulate", *TRUTH, "--payload-kg", "0:5", "--poses", "5", "--seed", "4"]
    run_cli([*args, "--out", "a.csv"], folder, True)
    run_cli([*args, "--out", "b.csv"], folder, True)
    assert (folder / "a.csv").read_bytes() == (folder / "b.csv").read_bytes()
    m = read_measurements(folder / "a.csv")
    assert np.all((m.payload_kg >= 0) & (m.payload_kg <= 5)) and len(set(m.payload_kg)) == 5
    run_cli(["simulate", "--poses", "5", "--seed", "4", "--out", "c.csv"], folder, True)
    assert "payload_kg" not in (folder / "c.csv").read_text(encoding="utf-8")


def one_line_error(done, *expected: str) -> None:
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    for text in expected:
        assert text in lines[0], lines[0]


def test_bad_payloads_in_the_file(folder):
    table = [line.split(",") for line in (folder / "train.csv").read_text().splitlines()]
    column = table[0].index("payload_kg")
    for name, line, value, expected in (
        ("negative.csv", 4, "-2.0", "negative.csv: line 4, column 'payload_kg': found -2"),
        ("partial.csv", 5, "", "partial.csv: line 5, column 'payload_kg': empty"),
    ):
        rows = [list(r) for r in table]
        rows[line - 1][column] = value
        (folder / name).write_text("\n".join(",".join(r) for r in rows) + "\n")
        done = run_cli(["calibrate", "--measurements", name, "--out", "bad", "--quiet"], folder)
        one_line_error(done, expected)
        assert not (folder / "bad").exists()
    done = run_cli(["simulate", "--payload-kg", "3:1", "--out", "bad.csv"], folder)
    one_line_error(done, "--payload-kg: found '3:1'")


def test_compliance_needs_inertias(folder):
    spec = read_spec("ur5")
    text = spec.urdf_path.read_text(encoding="utf-8")
    for element in ("inertial", "visual", "collision"):  # no masses, no meshes to find
        text = re.sub(rf"<{element}>.*?</{element}>", "", text, flags=re.S)
    (folder / "massless.urdf").write_text(text)
    toml = (REPO / "robots" / "ur5.toml").read_text(encoding="utf-8")
    toml = re.sub(r'(?m)^urdf = ".*"$', 'urdf = "massless.urdf"', toml)
    (folder / "massless.toml").write_text(toml + "\n[payload]\ncom_in_tool_mm = [0.0, 0.0, 40.0]\n")
    robot = load_robot(folder / "massless.toml")
    assert np.allclose(robot.spec.payload_com_in_tool_m, [0.0, 0.0, 0.04])
    args = ["calibrate", "--robot", "massless.toml", "--measurements", "train.csv"]
    done = run_cli([*args, "--compliance", "--out", "bad", "--quiet"], folder)
    one_line_error(done, "massless.urdf", "carry no inertias")
    assert not (folder / "bad").exists()
    (folder / "badkey.toml").write_text(toml + "\n[payload]\ncom_mm = [0.0, 0.0, 40.0]\n")
    done = run_cli(["check", "--robot", "badkey.toml", "--poses", "5"], folder)
    one_line_error(done, "badkey.toml [payload]", "com_mm")
