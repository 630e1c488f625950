"""The simulated cell: a hidden true robot, a measuring device, a pose sampler.

The true robot is either the nominal robot plus D-H offsets drawn with given sigmas,
or a real factory calibration (``ur_description`` kinematics YAML, or a UR controller's
``calibration.conf`` D-H deltas) read into a Pinocchio model.

Truth specs (``--truth``):
    ``offsets`` / ``offsets:length_mm=0.5,angle_deg=0.05``: random D-H offsets;
    ``factory:tungkw``, ``factory:foodbanana``, ``factory:calibconf``: the real UR5
    calibrations in ``shared/data`` (or ``factory:PATH.yaml``).

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("ur5")
    >>> truth = make_truth(robot, "factory:tungkw", np.random.default_rng(0))
    >>> q = robot.sample_configurations(200, np.random.default_rng(1))
    >>> miss_mm = np.linalg.norm(truth.tool_position(q) - robot.tool_position(q), axis=1) * 1e3
    >>> bool(1.0 < miss_mm.mean() < 3.0)
    True
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .dh import N_JOINTS, DHOffsets, parameter_is_angle
from .errors import ConfigError

FACTORY_FILES = {
    "tungkw": "ur_real_calibration_ur5_tungkw.yaml",
    "foodbanana": "ur_real_calibration_ur5_foodbanana.yaml",
    "calibconf": "ur_real_calibration_ur5_calibconf_issue179.yaml",
}


def _shared_data() -> Path:
    """``$STUDY_SHARED_DATA``, else ``shared/data`` beside the repository, else the package's copy."""
    if os.environ.get("STUDY_SHARED_DATA"):
        return Path(os.environ["STUDY_SHARED_DATA"])
    beside = Path(__file__).resolve().parents[2] / "shared" / "data"
    return (
        beside
        if (beside / FACTORY_FILES["tungkw"]).is_file()
        else Path(__file__).resolve().parent / "data"
    )


SHARED_DATA = _shared_data()

# ur_description's default UR5 kinematics (x, y, z, roll, pitch, yaw per joint).
UR5_DEFAULT_KINEMATICS = {
    "shoulder": (0, 0, 0.089159, 0, 0, 0),
    "upper_arm": (0, 0, 0, np.pi / 2, 0, 0),
    "forearm": (-0.425, 0, 0, 0, 0, 0),
    "wrist_1": (-0.39225, 0, 0.10915, 0, 0, 0),
    "wrist_2": (0, -0.09465, 0, np.pi / 2, 0, 0),
    "wrist_3": (0, 0.0823, 0, np.pi / 2, np.pi, np.pi),
}
UR_JOINTS = ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")
# UR5 standard D-H (the frame of calibration.conf deltas).
UR5_STANDARD_DH = {
    "a": (0, -0.425, -0.39225, 0, 0, 0),
    "d": (0.089159, 0, 0, 0.10915, 0.09465, 0.0823),
    "alpha": (np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0),
    "theta": (0, 0, 0, 0, 0, 0),
}


def _homogeneous(rotation: np.ndarray, translation) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rotation, translation
    return out


def _rpy(roll, pitch, yaw) -> np.ndarray:
    return pin.rpy.rpyToMatrix(float(roll), float(pitch), float(yaw))


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass(frozen=True)
class JointChain:
    """A serial chain in joint frames: J_i = J_{i-1} · links[i] · Rz(q_i); tool = J_6 · tool.

    Each joint frame has its z axis on the joint axis. All (4, 4), m.
    """

    links: tuple[np.ndarray, ...]
    tool: np.ndarray

    def frames(self) -> list[np.ndarray]:
        """Joint frames at q = 0, each (4, 4)."""
        pose, out = np.eye(4), []
        for link in self.links:
            pose = pose @ link
            out.append(pose)
        return out


def ur_yaml_chain(kinematics: dict) -> JointChain:
    """The chain of a ``ur_description`` kinematics dict (joint origin x, y, z, roll, pitch, yaw)."""
    links = []
    for name in UR_JOINTS:
        entry = kinematics[name]
        if isinstance(entry, dict):
            values = [entry[k] for k in ("x", "y", "z", "roll", "pitch", "yaw")]
        else:
            values = list(entry)
        links.append(_homogeneous(_rpy(*values[3:]), values[:3]))
    # flange = wrist_3 · rpy(0, -pi/2, -pi/2); tool0 = flange · rpy(pi/2, 0, pi/2)
    tool = _homogeneous(_rpy(0, -np.pi / 2, -np.pi / 2) @ _rpy(np.pi / 2, 0, np.pi / 2), [0, 0, 0])
    return JointChain(tuple(links), tool)


def standard_dh_chain(a, d, alpha, theta) -> JointChain:
    """The chain of a standard D-H table: F_i = F_{i-1} Rz(θ_i + q_i) Tz(d_i) Tx(a_i) Rx(α_i)."""
    after = [
        _homogeneous(np.eye(3), [0, 0, d[i]])
        @ _homogeneous(np.eye(3), [a[i], 0, 0])
        @ _homogeneous(_rot("x", alpha[i]), [0, 0, 0])
        for i in range(N_JOINTS)
    ]
    before = [_homogeneous(_rot("z", theta[i]), [0, 0, 0]) for i in range(N_JOINTS)]
    links = [before[0]] + [after[i - 1] @ before[i] for i in range(1, N_JOINTS)]
    return JointChain(tuple(links), after[-1])


def chain_in_dh_frames(
    robot, chain: JointChain, nominal: JointChain
) -> tuple[list[np.ndarray], np.ndarray]:
    """Express a chain in the robot's D-H frames, through the nominal version of the same chain.

    The nominal chain fixes the constant transform M_i between D-H frame i and joint frame i
    (both ride on link i with z on axis i). Returns six link transforms and the tool in
    D-H frame 6, as :meth:`study.robot.Robot.model_with_links` takes them.
    """
    dh_frames, pose = [], np.eye(4)
    for link in robot.link_transforms():
        pose = pose @ link
        dh_frames.append(pose)
    joint_to_dh = [
        np.linalg.inv(dh) @ joint for dh, joint in zip(dh_frames, nominal.frames(), strict=True)
    ]
    previous = np.eye(4)
    links = []
    for i in range(N_JOINTS):
        links.append(previous @ chain.links[i] @ np.linalg.inv(joint_to_dh[i]))
        previous = joint_to_dh[i]
    return links, joint_to_dh[-1] @ chain.tool


def _read_yaml(path: Path) -> dict:
    """A tiny reader for the two YAML shapes of ``shared/data`` (no YAML dependency, nothing evaluated)."""
    out: dict = {}
    stack: list[tuple[int, dict]] = [(-1, out)]
    for number, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        indent = len(line) - len(line.lstrip())
        key, sep, value = line.strip().partition(":")
        if not sep:
            raise ConfigError(
                f"{path}: line {number}: expected 'key: value', found {raw.strip()!r}"
            )
        while stack[-1][0] >= indent:
            stack.pop()
        parent = stack[-1][1]
        value = value.strip()
        if not value:
            parent[key] = {}
            stack.append((indent, parent[key]))
        elif value.startswith("["):
            parent[key] = [float(v) for v in value.strip("[]").split(",")]
        else:
            try:
                parent[key] = float(value)
            except ValueError:
                parent[key] = value
    return out


@dataclass(frozen=True)
class TrueRobot:
    """The hidden robot of a simulated cell.

    Attributes:
        robot: the nominal :class:`study.robot.Robot` it differs from.
        model: a Pinocchio model realising the truth.
        description: what it is (for reports).
        offsets: the D-H offsets, when the truth is D-H offsets; else None.
    """

    robot: object
    model: pin.Model
    description: str
    offsets: DHOffsets | None = None

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        return self.robot.tool_pose(q, model=self.model)

    def tool_position(self, q: np.ndarray) -> np.ndarray:
        """Shape (N, 3) or (3,): where the real tool is, in the base frame, m."""
        return self.robot.tool_position(q, model=self.model)


def draw_offsets(length_mm: float, angle_deg: float, rng: np.random.Generator) -> DHOffsets:
    """Gaussian D-H offsets: lengths with sigma ``length_mm``, angles with sigma ``angle_deg``."""
    sigma = np.where(parameter_is_angle(), np.deg2rad(angle_deg), length_mm * 1e-3)
    return DHOffsets.from_vector(rng.normal(0.0, 1.0, 4 * N_JOINTS) * sigma)


def factory_truth(robot, name_or_path: str) -> TrueRobot:
    """A real UR5 factory calibration as the true robot."""
    path = (
        Path(name_or_path)
        if name_or_path.endswith((".yaml", ".yml"))
        else SHARED_DATA / FACTORY_FILES.get(name_or_path, "")
    )
    if name_or_path not in FACTORY_FILES and not name_or_path.endswith((".yaml", ".yml")):
        raise ConfigError(
            f"truth 'factory:{name_or_path}': unknown calibration; available: {', '.join(FACTORY_FILES)} or a .yaml path"
        )
    if not path.is_file():
        raise ConfigError(f"truth 'factory:{name_or_path}': file {path} not found")
    data = _read_yaml(path)
    if "kinematics" in data:
        chain, nominal = ur_yaml_chain(data["kinematics"]), ur_yaml_chain(UR5_DEFAULT_KINEMATICS)
    elif "mounting" in data:
        deltas = data["mounting"]
        values = {
            k: np.add(UR5_STANDARD_DH[k], deltas[f"delta_{k}"])
            for k in ("a", "d", "alpha", "theta")
        }
        chain, nominal = standard_dh_chain(**values), standard_dh_chain(**UR5_STANDARD_DH)
    else:
        raise ConfigError(f"{path}: expected a 'kinematics' or a 'mounting' section")
    links, tool = chain_in_dh_frames(robot, chain, nominal)
    return TrueRobot(robot, robot.model_with_links(links, tool), f"factory calibration {path.name}")


def make_truth(robot, spec: str, rng: np.random.Generator) -> TrueRobot:
    """Build the true robot from a spec string (see the module docstring)."""
    kind, _, rest = spec.partition(":")
    if kind == "factory":
        return factory_truth(robot, rest)
    if kind == "offsets":
        settings = {"length_mm": 0.5, "angle_deg": 0.05}
        for item in filter(None, rest.split(",")):
            key, _, value = item.partition("=")
            if key not in settings:
                raise ConfigError(
                    f"truth {spec!r}: unknown setting {key!r}; expected length_mm or angle_deg"
                )
            try:
                settings[key] = float(value)
            except ValueError:
                raise ConfigError(
                    f"truth {spec!r}: {key} must be a number, found {value!r}"
                ) from None
            if settings[key] < 0:
                raise ConfigError(f"truth {spec!r}: {key} must be >= 0, found {value}")
        offsets = draw_offsets(settings["length_mm"], settings["angle_deg"], rng)
        return TrueRobot(
            robot, robot.model_with_offsets(offsets), f"D-H offsets, sigma {settings}", offsets
        )
    raise ConfigError(
        f"truth {spec!r}: expected 'offsets[:length_mm=..,angle_deg=..]' or 'factory:NAME'"
    )


@dataclass(frozen=True)
class MeasuringDevice:
    """A position (and optionally orientation) sensor with Gaussian noise and gross outliers.

    Attributes:
        noise_m: sigma per axis of position noise, m.
        orientation_noise_rad: sigma of a small random rotation, rad (0: no orientation).
        outlier_fraction: fraction of rows that get a gross error.
        outlier_m: size of a gross error, m (random direction).
    """

    noise_m: float = 2e-5
    orientation_noise_rad: float = 0.0
    outlier_fraction: float = 0.0
    outlier_m: float = 5e-3

    def measure(
        self, tool_in_base: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measure poses (N, 4, 4).

        Returns:
            positions (N, 3) m, rotations (N, 3, 3), and the indices of the outlier rows.
        """
        n = tool_in_base.shape[0]
        positions = tool_in_base[:, :3, 3] + rng.normal(0.0, self.noise_m, (n, 3))
        n_out = int(round(self.outlier_fraction * n))
        outliers = np.sort(rng.choice(n, size=n_out, replace=False)) if n_out else np.zeros(0, int)
        direction = rng.normal(size=(n_out, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        positions[outliers] += self.outlier_m * direction
        rotations = tool_in_base[:, :3, :3].copy()
        if self.orientation_noise_rad > 0:
            for k in range(n):
                rotations[k] = rotations[k] @ pin.exp3(
                    rng.normal(0.0, self.orientation_noise_rad, 3)
                )
        return positions, rotations, outliers
