"""The simulated cell's hidden true robot, for every arm: one entry point, :func:`make_truth`.

The true robot is the nominal robot plus D-H offsets drawn with given sigmas, a seeded
factory-like robot (link errors drawn with the magnitudes of real UR5 factory
calibrations, see :mod:`study.simulation._factory`), a real factory calibration
(``ur_description`` kinematics YAML, or a UR controller's ``calibration.conf`` D-H deltas)
read into a Pinocchio model, or seeded errors on every joint placement. Which kinds a
robot takes is decided by what it has (:func:`truth_kinds`): the first three perturb a
six-row D-H table (``robot.dh``), the last one any chain.

Truth specs (``--truth``):
    ``factory-like`` / ``factory-like:seed=7,scale=1``: a drawn factory-like UR5 (from the
    study's seed unless ``seed`` is given; needs no data files); a 6R D-H table;
    ``offsets`` / ``offsets:length_mm=0.5,angle_deg=0.05``: random D-H offsets; a 6R D-H
    table;
    ``factory:tungkw``, ``factory:foodbanana``, ``factory:calibconf``: the real UR5
    calibrations in ``$STUDY_SHARED_DATA`` or ``../shared/data`` (or ``factory:PATH.yaml``);
    a UR's 6R D-H table;
    ``placement-errors`` / ``placement-errors:seed=1,length_mm=1,angle_mrad=1``: a 6-D
    error on every joint placement, σ per component (:func:`placement_truth`); any arm.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("ur5")
    >>> truth = make_truth(robot, "factory-like:seed=3", np.random.default_rng(0))
    >>> q = robot.sample_configurations(200, np.random.default_rng(1))
    >>> miss_mm = np.linalg.norm(truth.tool_position(q) - robot.tool_position(q), axis=1) * 1e3
    >>> bool(1.0 < miss_mm.mean() < 3.0)
    True
    >>> tiago = load_robot("tiago")  # no six-row D-H table: placement errors only
    >>> truth_kinds(tiago), make_truth(tiago, "placement-errors:seed=3", np.random.default_rng(0)).description
    (('placement-errors',), 'placement errors of the tiago (seed 3, sigma 1 mm and 1 mrad per component)')
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from study.errors import ConfigError
from study.kinematics import N_JOINTS, DHOffsets, parameter_is_angle
from study.kinematics._ur import (
    UR5_DEFAULT_KINEMATICS,
    UR5_STANDARD_DH,
    _read_yaml,
    chain_in_dh_frames,
    standard_dh_chain,
    ur_yaml_chain,
)
from study.resources import DATA_ENV, find_data_file

from ._factory import draw_factory_like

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
        compliance: (6,) joint compliances, rad/Nm, or None (a rigid robot): the links
            then sit at q − C·g(q_link, payload) (:class:`study.kinematics.GravityModel`
            on the model's inertias).
        payload_com_in_tool_m: (3,) the payload's centre of mass in the tool frame, m
            (None: the tool frame's origin).
    """

    robot: object
    model: pin.Model
    description: str
    offsets: DHOffsets | None = None
    compliance: np.ndarray | None = None
    payload_com_in_tool_m: np.ndarray | None = None

    def with_compliance(
        self, compliance: np.ndarray, payload_com_in_tool_m: np.ndarray | None = None
    ) -> TrueRobot:
        """The same robot with joint compliances (n_joints,), rad/Nm (m/N if prismatic), >= 0."""
        compliance = np.asarray(compliance, float)
        n = int(self.model.nv)
        if compliance.shape != (n,) or np.any(compliance < 0):
            raise ConfigError(
                f"truth compliance {compliance.tolist()}: expected {n} compliances >= 0, rad/Nm"
            )
        text = ",".join(f"{c:g}" for c in compliance)
        return replace(
            self,
            description=f"{self.description}, compliances {text} rad/Nm",
            compliance=compliance,
            payload_com_in_tool_m=payload_com_in_tool_m,
        )

    def link_angles(self, q: np.ndarray, payload_kg: np.ndarray | float = 0.0) -> np.ndarray:
        """Shape (N, n): where the links are for encoder angles q (N, n) and payloads (N,)."""
        q = np.atleast_2d(np.asarray(q, float))
        if self.compliance is None or not np.any(self.compliance):
            return q
        from study.kinematics import GravityModel

        gravity = GravityModel(
            self.model, self.robot.tool_frame_id, self.payload_com_in_tool_m, "the true robot"
        )
        mass = np.broadcast_to(np.asarray(payload_kg, float), (q.shape[0],))
        return gravity.link_angles(q, mass, self.compliance)

    def tool_pose(self, q: np.ndarray, payload_kg: np.ndarray | float = 0.0) -> np.ndarray:
        """Shape (N, 4, 4) or (4, 4): the real tool's pose in the base frame, m."""
        if self.compliance is None:
            return self.robot.tool_pose(q, model=self.model)
        poses = self.robot.tool_pose(self.link_angles(q, payload_kg), model=self.model)
        return poses[0] if np.ndim(q) == 1 else poses

    def tool_position(self, q: np.ndarray, payload_kg: np.ndarray | float = 0.0) -> np.ndarray:
        """Shape (N, 3) or (3,): where the real tool is, in the base frame, m."""
        return self.tool_pose(q, payload_kg)[..., :3, 3]


def draw_offsets(length_mm: float, angle_deg: float, rng: np.random.Generator) -> DHOffsets:
    """Gaussian D-H offsets: lengths with sigma ``length_mm``, angles with sigma ``angle_deg``."""
    sigma = np.where(parameter_is_angle(), np.deg2rad(angle_deg), length_mm * 1e-3)
    return DHOffsets.from_vector(rng.normal(0.0, 1.0, 4 * N_JOINTS) * sigma)


def factory_chain(robot, name_or_path: str) -> tuple[list[np.ndarray], np.ndarray, Path]:
    """A real UR5 factory calibration as a chain in the robot's D-H frames.

    Args:
        robot: the nominal UR5.
        name_or_path: a name of :data:`FACTORY_FILES` or a ``.yaml`` path.

    Returns:
        Six (4, 4) links, the (4, 4) tool in D-H frame 6, and the file read.

    Raises:
        ConfigError: an unknown name, a file not found (naming where it looked), a bad file.
    """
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
            where = f"in {', '.join(map(str, looked))}" if looked else f"(${DATA_ENV} is not set)"
            raise ConfigError(
                f"truth 'factory:{name_or_path}': {FACTORY_FILES[name_or_path]} not found {where}; "
                f"set ${DATA_ENV} to the folder of real data, or give a .yaml path"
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
    return links, tool, path


def factory_truth(robot, name_or_path: str) -> TrueRobot:
    """A real UR5 factory calibration as the true robot (see :func:`factory_chain`)."""
    links, tool, path = factory_chain(robot, name_or_path)
    return TrueRobot(robot, robot.model_with_links(links, tool), f"factory calibration {path.name}")


def _settings(spec: str, rest: str, defaults: dict[str, float]) -> dict[str, float]:
    """The ``key=value,...`` settings of a truth spec, checked against ``defaults``' keys."""
    settings = dict(defaults)
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        if key not in settings:
            raise ConfigError(
                f"truth {spec!r}: unknown setting {key!r}; expected {' or '.join(defaults)}"
            )
        try:
            settings[key] = float(value)
        except ValueError:
            raise ConfigError(f"truth {spec!r}: {key} must be a number, found {value!r}") from None
        if settings[key] < 0:
            raise ConfigError(f"truth {spec!r}: {key} must be >= 0, found {value}")
    return settings


def _seeded(spec: str, seed: float, rng: np.random.Generator) -> tuple[np.random.Generator, str]:
    """The generator of a truth's draw (its own ``seed`` if >= 0, else ``rng``) and its words."""
    if seed < 0:
        return rng, "the run's seed"
    if seed != int(seed):
        raise ConfigError(f"truth {spec!r}: seed must be a whole number, found {seed}")
    return np.random.default_rng(int(seed)), f"seed {int(seed)}"


def factory_like_truth(robot, spec: str, rest: str, rng: np.random.Generator) -> TrueRobot:
    """A drawn factory-like UR5 (``factory-like[:seed=N,scale=S]``).

    Args:
        robot: the nominal robot.
        spec: the whole spec, for messages.
        rest: the settings after ``factory-like:``.
        rng: the draw's source when no ``seed`` is given.
    """
    settings = _settings(spec, rest, {"seed": -1.0, "scale": 1.0})
    rng, where = _seeded(spec, settings["seed"], rng)
    links, tool = draw_factory_like(robot, rng, settings["scale"])
    return TrueRobot(
        robot,
        robot.model_with_links(links, tool),
        f"factory-like UR5 ({where}, scale {settings['scale']:g})",
    )


#: σ of each translation component of a joint placement's true error, m (``placement-errors``).
PLACEMENT_SIGMA_M = 1e-3
#: σ of each small rotation component of a joint placement's true error, rad.
PLACEMENT_SIGMA_RAD = 1e-3
#: The truth specs, each with what it needs of the robot (for ``--help`` and messages).
TRUTH_KINDS = {
    "factory-like": "factory-like[:seed=..,scale=..] (needs a 6R D-H table)",
    "offsets": "offsets[:length_mm=..,angle_deg=..] (needs a 6R D-H table)",
    "factory": "factory:NAME (a real UR5 calibration: needs a UR's 6R D-H table)",
    "placement-errors": "placement-errors[:seed=..,length_mm=..,angle_mrad=..] (every arm)",
}
#: The kinds that perturb a six-row D-H table (``robot.dh``).
DH_KINDS = ("factory-like", "offsets", "factory")


def truth_kinds(robot) -> tuple[str, ...]:
    """The truth kinds ``robot`` can be simulated with: what it has decides, not its type.

    Every arm takes ``placement-errors``; one with a six-row D-H table (``robot.dh`` not
    None) also takes ``factory-like``, ``offsets`` and ``factory``.
    """
    return (*(DH_KINDS if robot.dh is not None else ()), "placement-errors")


def default_truth(robot) -> str:
    """The truth when none is given: one robot whatever the run's seed.

    ``factory-like:seed=1`` where the robot has a six-row D-H table, else
    ``placement-errors:seed=1``.
    """
    return "factory-like:seed=1" if robot.dh is not None else "placement-errors:seed=1"


def draw_placement_errors(
    model, rng: np.random.Generator, length_m: float, angle_rad: float
) -> np.ndarray:
    """Shape (model.n,): Gaussian errors, σ ``length_m`` on lengths, ``angle_rad`` on angles."""
    sigma = np.where(model.is_angle, angle_rad, length_m)
    return rng.normal(0.0, 1.0, model.n) * sigma


def placement_truth(robot, spec: str, rest: str, rng: np.random.Generator) -> TrueRobot:
    """Seeded errors on every joint placement (``placement-errors[:..]``), any arm.

    The nominal arm with the error model the calibration fits
    (:class:`study.models.ChainParameterization`, the measurement frame and the marker
    known): a 6-D error on every joint placement, each translation drawn with σ
    ``length_mm`` (default :data:`PLACEMENT_SIGMA_M`) and each small rotation with σ
    ``angle_mrad`` (:data:`PLACEMENT_SIGMA_RAD`), from ``seed`` if given, else ``rng``.
    """
    from study.models import ChainParameterization

    defaults = {
        "seed": -1.0,
        "length_mm": PLACEMENT_SIGMA_M * 1e3,
        "angle_mrad": PLACEMENT_SIGMA_RAD * 1e3,
    }
    settings = _settings(spec, rest, defaults)
    rng, where = _seeded(spec, settings["seed"], rng)
    model = ChainParameterization(robot, "known", "known")
    x = draw_placement_errors(
        model, rng, settings["length_mm"] * 1e-3, settings["angle_mrad"] * 1e-3
    )
    return TrueRobot(
        robot,
        model.pinocchio_model(x),
        f"placement errors of the {robot.name} ({where}, sigma {settings['length_mm']:g} mm "
        f"and {settings['angle_mrad']:g} mrad per component)",
    )


def make_truth(robot, spec: str, rng: np.random.Generator) -> TrueRobot:
    """Build the true robot of any arm from a spec string (see the module docstring).

    Args:
        robot: the nominal robot.
        spec: one of :data:`TRUTH_KINDS` (those of :func:`truth_kinds` for this robot).
        rng: the source of a drawn truth.

    Raises:
        ConfigError: a spec that names no truth, a kind the robot lacks what it needs
            for, a bad setting, a file not found.
    """
    kind, _, rest = spec.partition(":")
    if kind not in TRUTH_KINDS:
        forms = [text.split(" (")[0] for text in TRUTH_KINDS.values()]
        raise ConfigError(f"truth {spec!r}: expected {', '.join(forms[:-1])} or {forms[-1]}")
    if kind not in truth_kinds(robot):
        raise ConfigError(
            f"truth {spec!r}: the robot {robot.name!r} has no D-H table to perturb ({kind} "
            f"needs a 6R D-H table: a [dh] description); expected "
            f"'{TRUTH_KINDS['placement-errors'].split(' (')[0]}'"
        )
    if kind == "placement-errors":
        return placement_truth(robot, spec, rest, rng)
    if kind == "factory":
        return factory_truth(robot, rest)
    if kind == "factory-like":
        return factory_like_truth(robot, spec, rest, rng)
    settings = _settings(spec, rest, {"length_mm": 0.5, "angle_deg": 0.05})
    offsets = draw_offsets(settings["length_mm"], settings["angle_deg"], rng)
    return TrueRobot(
        robot, robot.model_with_offsets(offsets), f"D-H offsets, sigma {settings}", offsets
    )
