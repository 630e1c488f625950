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

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from study.errors import ConfigError
from study.kinematics import N_JOINTS, DHOffsets, parameter_is_angle
from study.kinematics._ur import (  # noqa: F401
    UR5_DEFAULT_KINEMATICS,
    UR5_STANDARD_DH,
    UR_JOINTS,
    JointChain,
    _homogeneous,
    _read_yaml,
    _rot,
    _rpy,
    chain_in_dh_frames,
    standard_dh_chain,
    ur_yaml_chain,
)
from study.resources import DATA_ENV, find_data_file

FACTORY_FILES = {
    "tungkw": "ur_real_calibration_ur5_tungkw.yaml",
    "foodbanana": "ur_real_calibration_ur5_foodbanana.yaml",
    "calibconf": "ur_real_calibration_ur5_calibconf_issue179.yaml",
}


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
    if name_or_path.endswith((".yaml", ".yml")):
        path = Path(name_or_path)
        if not path.is_file():
            raise ConfigError(f"truth 'factory:{name_or_path}': file {path} not found")
    elif name_or_path not in FACTORY_FILES:
        raise ConfigError(
            f"truth 'factory:{name_or_path}': unknown calibration; available: {', '.join(FACTORY_FILES)} or a .yaml path"
        )
    else:
        found, looked = find_data_file(FACTORY_FILES[name_or_path])
        if found is None:
            raise ConfigError(
                f"truth 'factory:{name_or_path}': {FACTORY_FILES[name_or_path]} not found in "
                f"{', '.join(map(str, looked))}; set ${DATA_ENV} to the folder of real data, or give a .yaml path"
            )
        path = found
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
