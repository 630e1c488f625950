"""Helpers for the tests: simulated measurements, the CLI in a subprocess, real data files."""

from __future__ import annotations

import base64
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import umsgpack

from study.measurements import Measurements
from study.resources import DATA_ENV, data_dir
from study.simulation import MeasuringDevice, make_truth

REPO = Path(__file__).resolve().parent.parent
#: The folder of real data files: $STUDY_SHARED_DATA, else ../shared/data beside the checkout.
SHARED_DATA = data_dir() or REPO.parent / "shared" / "data"


#: Set to 1 (as .ci/run does) to make a real-data test whose file is absent fail, not skip.
REQUIRE_DATA_ENV = "STUDY_REQUIRE_DATA"


def require_data(*names: str) -> None:
    """The one place a real-data test meets its files: absent ones skip it, naming the files
    and the folder looked in, or fail it under ``STUDY_REQUIRE_DATA=1``."""
    missing = [name for name in names if not has_data(name)]
    if not missing:
        return
    reason = f"real data file {', '.join(missing)} not found in {SHARED_DATA} (set ${DATA_ENV})"
    if os.environ.get(REQUIRE_DATA_ENV) == "1":
        pytest.fail(f"{reason}; {REQUIRE_DATA_ENV}=1 forbids skipping it", pytrace=False)
    pytest.skip(reason)


def data_file(name: str) -> Path:
    """The real data file ``name``, through :func:`require_data`."""
    require_data(name)
    return SHARED_DATA / name


def has_data(name: str) -> bool:
    """Whether the real data file ``name`` is there."""
    return (SHARED_DATA / name).is_file()


def needs_data(*names: str) -> pytest.MarkDecorator:
    """The mark of a test that reads the real data files ``names``: tests/conftest.py passes
    them to :func:`require_data` before the test runs."""
    return pytest.mark.data(*names)


def simulate(robot, truth_spec="offsets", poses=50, noise_m=2e-5, seed=0, outlier_fraction=0.0):
    """Measurements of a hidden true robot, and the truth."""
    truth = make_truth(robot, truth_spec, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    q = robot.sample_configurations(poses, rng)
    device = MeasuringDevice(noise_m=noise_m, outlier_fraction=outlier_fraction)
    positions, _, outliers = device.measure(truth.tool_pose(q), rng)
    return Measurements.from_arrays(q, positions, source="<test>"), truth, outliers


def fresh_rms_mm(robot, truth, result, n=300, seed=99):
    """RMS over fresh noise-free configurations of |true − calibrated| tool position, mm."""
    q = robot.sample_configurations(n, np.random.default_rng(seed))
    calibrated = robot.tool_position(q, model=result.model.pinocchio_model(result.x))
    return float(np.sqrt(np.mean(np.sum((calibrated - truth.tool_position(q)) ** 2, axis=1)))) * 1e3


CLI_TIMEOUT_S = 300


def run_cli(args: list[str], cwd: Path, check: bool = False) -> subprocess.CompletedProcess:
    """``python -m study ARGS`` in ``cwd``, the environment (STUDY_CACHE_DIR too) unchanged.

    The checkout under test comes first on ``PYTHONPATH``: a worktree beside an editable
    install runs its own ``study``, not the installed one.
    With ``check``, a non-zero exit status fails the test with the command's stderr.
    """
    path = os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))
    done = subprocess.run(
        [sys.executable, "-m", "study", *args],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": path},
        capture_output=True,
        text=True,
        timeout=CLI_TIMEOUT_S,
    )
    if check:
        assert done.returncode == 0, done.stderr
    return done


def small_config_text(poses: int = 30, generations: int = 40) -> str:
    """configs/paper.toml cut down to run in seconds: few poses and generations, no model
    comparison, scene or camera."""
    text = (REPO / "configs" / "paper.toml").read_text(encoding="utf-8")
    text = text[: text.index("[camera]")]
    replacements = {
        r"(?m)^poses = \d+": f"poses = {poses}",
        r"(?m)^generations = \d+": f"generations = {generations}",
        r"(?m)^workspace_poses = \d+": "workspace_poses = 50",
        r"(?m)^compare_models = .*$": "compare_models = []",
        r"(?m)^scene = .*$": "scene = false",
    }
    for pattern, new in replacements.items():
        text, count = re.subn(pattern, new, text)
        assert count == 1, pattern
    return text


# --- meshcat static pages ---------------------------------------------------------------
#: A meshcat command embedded in a static page (base64 of msgpack).
COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')


def page_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in a static page, decoded."""
    return [umsgpack.unpackb(base64.b64decode(b)) for b in COMMAND.findall(page)]


def page_mesh(page: str, path: str) -> tuple[np.ndarray, np.ndarray]:
    """(positions, normals) of the shaded mesh a page sends to ``path``, float32 as sent."""
    (command,) = [c for c in page_commands(page) if c["type"] == "set_object" and c["path"] == path]
    (geometry,) = command["object"]["geometries"]
    attributes = geometry["data"]["attributes"]
    return tuple(
        np.frombuffer(attributes[k]["array"].data, dtype=np.float32).reshape(-1, 3).astype(float)
        for k in ("position", "normal")
    )


# --- D-H offsets ------------------------------------------------------------------------
#: Sigmas of random D-H offsets for kinematics tests (m, rad).
OFFSET_SIGMA_LENGTH_M = 1e-3
OFFSET_SIGMA_ANGLE_RAD = float(np.deg2rad(0.1))


def random_offsets(rng: np.random.Generator):
    """Random D-H offsets (a :class:`study.kinematics.DHOffsets`): 1 mm and 0.1° sigmas."""
    from study.kinematics import DHOffsets, parameter_is_angle

    sigma = np.where(parameter_is_angle(), OFFSET_SIGMA_ANGLE_RAD, OFFSET_SIGMA_LENGTH_M)
    return DHOffsets.from_vector(rng.normal(0, 1, 24) * sigma)


def position_jacobian_fd(model, q: np.ndarray, x: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """(N, 3, n): ∂P/∂x of ``model.positions(q, x)`` by central differences of step h."""
    return np.stack(
        [
            (model.positions(q, x + h * e) - model.positions(q, x - h * e)) / (2 * h)
            for e in np.eye(len(x))
        ],
        axis=2,
    )


# --- serial arms from a URDF written in the test -----------------------------------------
def chain_description(
    path: Path, name: str, urdf: str, base: str, tool: str, joints, locked: str = ""
) -> Path:
    """Write a robot TOML with a ``[chain]`` table (a serial arm from ``urdf``) at ``path``."""
    quoted = ", ".join(f'"{j}"' for j in joints)
    text = (
        f'name = "{name}"\nurdf = "{urdf}"\nbase_frame = "{base}"\ntool_frame = "{tool}"\n'
        f"[chain]\njoints = [{quoted}]\n{locked}"
    )
    path.write_text(text, encoding="utf-8")
    return path


def tilted_z1(folder: Path, yaw_rad: float) -> Path:
    """robots/z1.toml with joint 3's axis turned by ``yaw_rad`` about z (its URDF copied
    into ``folder``, meshes dropped): joints 2 and 3 are then that far from parallel."""
    from study.kinematics._robot import _urdf_location

    source, _ = _urdf_location("example-robot-data:z1", folder)
    text = re.sub(
        r"<(visual|collision)>.*?</\1>", "", source.read_text(encoding="utf-8"), flags=re.S
    )
    old = '<origin rpy="0 0 0" xyz="-0.35 0 0"/>'
    assert text.count(old) == 1, "joint3's origin in the Z1 URDF"
    new = f'<origin rpy="0 0 {yaw_rad!r}" xyz="-0.35 0 0"/>'
    (folder / "z1_tilted.urdf").write_text(text.replace(old, new), encoding="utf-8")
    joints = [f"joint{i}" for i in range(1, 7)]
    locked = "locked = { jointGripper = 0.0 }\n"
    path = folder / "z1_tilted.toml"
    return chain_description(
        path, "z1_tilted", "z1_tilted.urdf", "link00", "gripperStator", joints, locked
    )


def ur5_target_sigma_mm(q: np.ndarray, noise_m: float = 2e-5) -> tuple[np.ndarray, int]:
    """The UR5 complete model's predicted σ (mm) at the paper's A and B from poses q, and its rank.

    An independent check of ``study.planning``'s SVD figures: the identifiable columns by
    a pivoted QR of the prior-scaled Jacobian (SciPy), then a QR solve on them. q: (N, 6)
    rad; ``noise_m`` the noise per axis (the planner's default 0.02 mm).
    """
    import scipy.linalg

    from study.kinematics import load_robot
    from study.models import Parameterization
    from study.planning import default_targets_q

    robot = load_robot("ur5")
    model = Parameterization(robot, "complete")
    j = model.jacobians(q, np.zeros(model.n)).reshape(-1, model.n)
    scale = model.prior_sigma(1e-3, np.radians(0.1))
    _, r, pivot = scipy.linalg.qr(j * scale, pivoting=True, mode="economic")
    rank = int(np.sum(np.abs(np.diag(r)) > 1e-9 * abs(r[0, 0])))
    keep = np.sort(pivot[:rank])
    _, r_kept = np.linalg.qr(j[:, keep])
    jt = model.jacobians(default_targets_q(robot), np.zeros(model.n))[:, :, keep]
    half = np.linalg.solve(r_kept.T, np.swapaxes(jt, 1, 2))
    return noise_m * np.sqrt(np.sum(half**2, axis=(1, 2))) * 1e3, rank
