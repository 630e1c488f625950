"""One arm, one path: the UR5 as a ``[chain]`` and the UR5 of robots/ur5.toml are one robot.

tests/data/ur5_chain.toml names the same URDF's six joints and no D-H table; robots/ur5.toml
types its [dh] table, which loading only checks against the derived one. Both derive the
same D-H table from the URDF and so get the same model family, the same frames and the
same fit: every output file of ``study calibrate`` is byte-identical but for the line
naming the robot file (and timing.json, wall times).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli

from study import load_robot
from study.models import DH_FAMILY, model_family

CHAIN_UR5 = Path(__file__).parent.parent / "data" / "ur5_chain.toml"
SIMULATE = ["simulate", "--robot", "ur5", "--truth", "factory-like:seed=1", "--poses", "40"]
SIMULATE += ["--noise-mm", "0.02", "--seed", "1", "--out", "m.csv"]


def test_the_chain_ur5_is_the_typed_ur5():
    chain, typed = load_robot(CHAIN_UR5), load_robot("ur5")
    assert model_family(chain) is model_family(typed) is DH_FAMILY
    assert chain.dh is not None and typed.dh is not None
    for column in ("alpha_rad", "a_m", "theta_rad", "d_m"):
        np.testing.assert_array_equal(getattr(chain.dh, column), getattr(typed.dh, column))
    for mine, theirs in zip(chain.dh_to_joint, typed.dh_to_joint, strict=True):
        np.testing.assert_array_equal(mine, theirs)
    np.testing.assert_array_equal(chain.tool_in_flange, typed.tool_in_flange)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("onearm")
    run_cli(SIMULATE, out, check=True)
    return out


@pytest.mark.parametrize("model", ["complete", "auto"])
def test_both_descriptions_calibrate_to_the_same_bytes(folder, model):
    outputs = {}
    for label, robot in (("typed", "ur5"), ("chain", str(CHAIN_UR5))):
        out = f"cal_{model}_{label}"
        args = ["calibrate", "--robot", robot, "--measurements", "m.csv", "--out", out]
        run_cli([*args, "--model", model, "--quiet"], folder, check=True)
        outputs[label] = {
            p.name: p.read_bytes() for p in sorted((folder / out).iterdir()) if p.is_file()
        }
    typed, chain = outputs["typed"], outputs["chain"]
    assert typed.keys() == chain.keys() and "calibration.yaml" in typed
    typed_file = str(load_robot("ur5").spec.source).encode()
    for name in typed.keys() - {"timing.json"}:
        assert typed[name].replace(typed_file, str(CHAIN_UR5.resolve()).encode()) == chain[name], (
            name
        )
