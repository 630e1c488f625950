"""Study configs: TOML read with ``tomllib`` into frozen dataclasses that reject unknown keys.

A config has a few sections (see ``configs/paper.toml``). A scalar key given as a list
(``noise_mm = [0.01, 0.02]``) turns the config into a sweep: :func:`expand_grid` gives
one config per combination. Nothing in a config is evaluated: it is data only.

Example:
    >>> config = load_config("configs/paper.toml")
    >>> config.name, config.device.poses, config.experiment.trials
    ('paper', 50, 5)
    >>> len(expand_grid(config))
    1
"""

from __future__ import annotations

import dataclasses
import itertools
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path

from study.calibration import GASettings
from study.errors import ConfigError, StudyError
from study.planning import CRITERIA
from study.resources import configs_dir, shipped_config
from study.validation import Field, check_value, type_ok, unknown_key

from ._payload_keys import check_payload_keys

#: The paper's points A and B, mm, in the robot's base frame (tool pointing down).
PAPER_TARGETS_MM = {"A": (515.5, 0.0, 132.5), "B": (432.3, 256.7, 132.5)}


@dataclass(frozen=True)
class TruthSection:
    """The hidden true robot: a :func:`study.cell.make_truth` spec."""

    spec: str = "factory-like"
    #: Joint compliances c1..c6, rad/Nm (>= 0): the joints twist under gravity and payload.
    compliance: list | None = None


@dataclass(frozen=True)
class DeviceSection:
    """The measuring device and the measurement poses."""

    poses: int = 50
    noise_mm: float = 0.02
    outlier_fraction: float = 0.0
    outlier_mm: float = 5.0
    #: The products' masses, kg: a fixed mass or [low, high] (uniform); None: no payload.
    payload_kg: float | list | None = None


@dataclass(frozen=True)
class CalibrationSection:
    """How the study calibrates (see :class:`study.identify.CalibrationSettings`)."""

    model: str = "complete"
    method: str = "ga+lm"
    fitness: str = "absolute"
    prior_length_mm: float = 1.0
    prior_angle_deg: float = 0.1
    loss: str = "soft_l1"
    ga_poses: int = 50
    compare_models: list = field(default_factory=lambda: ["dh"])
    compliance: bool = False


@dataclass(frozen=True)
class GASection:
    """The genetic algorithm (see :class:`study.ga.GASettings`)."""

    population: int = GASettings.population
    generations: int = GASettings.generations
    threshold: float = GASettings.threshold
    crossover_probability: float = GASettings.crossover_probability
    mutation_probability: float = GASettings.mutation_probability
    tournament: int = GASettings.tournament
    eta: float = GASettings.eta
    bound: float = GASettings.bound
    elite: int = GASettings.elite


@dataclass(frozen=True)
class ExperimentSection:
    """The paper's Section 3: trials at the targets, compensated."""

    targets_mm: dict = field(
        default_factory=lambda: {k: list(v) for k, v in PAPER_TARGETS_MM.items()}
    )
    trials: int = 5
    repeatability_mm: float = 0.1
    strategy: str = "ik"
    workspace_poses: int = 500
    scene: bool = True


@dataclass(frozen=True)
class PlanSection:
    """Planned poses (:func:`study.planning.plan`).

    ``enabled`` makes the study measure ``[device] poses`` planned poses instead of random
    feasible ones, and report both.
    """

    enabled: bool = False
    criterion: str = "targets"
    candidates: int = 5000


@dataclass(frozen=True)
class StudyConfig:
    """A whole study."""

    name: str = "paper"
    robot: str = "ur5"
    seed: int = 1
    workers: int = 2
    truth: TruthSection = field(default_factory=TruthSection)
    device: DeviceSection = field(default_factory=DeviceSection)
    calibration: CalibrationSection = field(default_factory=CalibrationSection)
    ga: GASection = field(default_factory=GASection)
    experiment: ExperimentSection = field(default_factory=ExperimentSection)
    plan: PlanSection = field(default_factory=PlanSection)
    camera: dict | None = None
    source: str = ""

    def to_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out.pop("source")
        return out


SECTIONS = {f.name: f.type for f in dataclasses.fields(StudyConfig)}
_POSITIVE = {
    "poses",
    "candidates",
    "population",
    "generations",
    "trials",
    "ga_poses",
    "tournament",
    "workspace_poses",
    "workers",
    "eta",
    "bound",
    "prior_length_mm",
    "prior_angle_deg",
}
_NON_NEGATIVE = {
    "noise_mm",
    "outlier_fraction",
    "outlier_mm",
    "repeatability_mm",
    "threshold",
    "elite",
    "seed",
}
_FRACTIONS = {"outlier_fraction", "crossover_probability", "mutation_probability"}
_CHOICES = {
    "model": ("dh", "complete"),
    "method": ("ga", "lm", "ga+lm"),
    "fitness": ("absolute", "paper"),
    "loss": ("linear", "soft_l1", "huber"),
    "strategy": ("ik", "first-order"),
    "criterion": CRITERIA,
}
_MINIMUM = {"population": 2}
#: Beyond these the simulation and the fit overflow or stop meaning anything (1 m of noise, a 180° prior).
_MAXIMUM = {
    "noise_mm": 1000.0,
    "outlier_mm": 1000.0,
    "repeatability_mm": 1000.0,
    "prior_length_mm": 1000.0,
    "prior_angle_deg": 180.0,
}
#: Top-level keys that may be given as a list (a sweep); see :func:`sweep_keys`.
_TOP_LEVEL_SWEEPS = ("seed", "robot", "name")
#: Smallest similarity of a suggested key to an unknown one (a little looser than the default).
_CUTOFF = 0.5


def _field(key: str, kind) -> Field:
    """What the validator checks of ``key`` (of type ``kind``): its kind and its range."""
    return Field(
        kind,
        above=0 if key in _POSITIVE else None,
        minimum=_MINIMUM.get(key, 0 if key in _NON_NEGATIVE else None),
        maximum=_MAXIMUM.get(key),
        fraction=key in _FRACTIONS,
        choices=_CHOICES.get(key),
    )


def _check_value(key: str, value, kind, where: str) -> None:
    check_value(key, value, _field(key, kind), where)


def _check_sweep(key: str, values: list, kind, where: str) -> None:
    """A key given as a list: at least one value, each valid, no two the same (one folder each)."""
    if not values:
        raise ConfigError(f"{where}: key {key!r}: an empty list sweeps nothing")
    seen = set()
    for item in values:
        _check_value(key, item, kind, where)
        label = str(float(item) if kind is float else item)
        if label in seen:
            raise ConfigError(
                f"{where}: key {key!r}: {item!r} is listed twice; expected distinct values"
            )
        seen.add(label)


def _unknown(key: str, allowed, where: str) -> ConfigError:
    return unknown_key(key, allowed, where, cutoff=_CUTOFF)


def _section(cls, table: dict, where: str):
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected a table, found {type(table).__name__}")
    hints = typing.get_type_hints(cls)
    values = {}
    for key, value in table.items():
        if key not in hints:
            raise _unknown(key, hints, where)
        kind = hints[key]
        scalar = kind in (int, float, str, bool)
        if scalar and isinstance(value, list):  # a sweep
            _check_sweep(key, value, kind, where)
            values[key] = list(value)
        else:
            _check_value(key, value, kind, where)
            values[key] = value
        if kind is float and not isinstance(value, list):
            values[key] = float(value)
        if kind is float and isinstance(value, list):
            values[key] = [float(v) for v in value]
    return cls(**values)


def _check_targets(targets, where: str) -> None:
    if not targets:
        raise ConfigError(f"{where}: key 'targets_mm': expected at least one target")
    for name, xyz in targets.items():
        if not (isinstance(xyz, list) and len(xyz) == 3 and all(type_ok(v, float) for v in xyz)):
            raise ConfigError(
                f"{where}: key 'targets_mm.{name}': expected [x, y, z] in mm, found {xyz!r}"
            )


def parse_config(raw: dict, source: str) -> StudyConfig:
    """Validate a config table (as read from TOML)."""
    values = {}
    for key, value in raw.items():
        if key not in SECTIONS or key == "source":
            raise _unknown(key, [k for k in SECTIONS if k != "source"], source)
        kind = typing.get_type_hints(StudyConfig)[key]
        if dataclasses.is_dataclass(kind):
            values[key] = _section(kind, value, f"{source} [{key}]")
        elif key == "camera":
            if not isinstance(value, dict):
                raise ConfigError(f"{source}: [camera] must be a table")
            from study.vision import CameraSettings

            try:
                CameraSettings.from_dict(value)  # validates, one clear line on error
            except StudyError as error:  # its messages start "[camera] ...": add the file
                raise ConfigError(f"{source} {error}") from None
            values[key] = value
        else:
            scalar = kind in (int, str) and key in _TOP_LEVEL_SWEEPS
            if scalar and isinstance(value, list):
                _check_sweep(key, value, kind, source)
            else:
                _check_value(key, value, kind, source)
            values[key] = value
    config = StudyConfig(**values, source=source)
    _check_targets(config.experiment.targets_mm, f"{source} [experiment]")
    poses, candidates = config.device.poses, config.plan.candidates
    if isinstance(poses, int) and isinstance(candidates, int) and candidates < poses:
        raise ConfigError(
            f"{source} [plan]: key 'candidates': {candidates} candidates cannot give the "
            f"{poses} poses of [device]; expected at least {poses}"
        )
    check_payload_keys(config, source)
    for model in config.calibration.compare_models:
        if model not in _CHOICES["model"]:
            raise ConfigError(
                f"{source} [calibration]: key 'compare_models': unknown model {model!r}; expected dh or complete"
            )
    return config


def resolve_config_path(path: str | Path | None) -> Path:
    """The config file ``path`` names: a file, else a shipped config; None: ``configs/paper.toml``.

    A shipped config is found by name or by its repository path (``paper_payload``,
    ``configs/paper_payload.toml``) from any folder, a wheel's too
    (:func:`study.resources.shipped_config`).
    """
    path = Path("configs/paper.toml" if path is None else path)
    if path.is_file():
        return path
    shipped = shipped_config(path)
    if shipped is None:
        names = ", ".join(sorted(p.stem for p in configs_dir().glob("*.toml")))
        raise ConfigError(f"{path}: config file not found (nor a shipped config: {names})")
    return shipped


def load_config(path: str | Path | None = None) -> StudyConfig:
    """Read and validate a study config (TOML)."""
    path = resolve_config_path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML: arrays or tables nested too deeply") from None
    return parse_config(raw, str(path))


def sweep_keys(config: StudyConfig) -> list[tuple[str, str, list]]:
    """The (section, key, values) of every key given as a list."""
    out = []
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            hints = typing.get_type_hints(type(value))
            for g in dataclasses.fields(value):
                item = getattr(value, g.name)
                if isinstance(item, list) and hints[g.name] in (int, float, str, bool):
                    out.append((f.name, g.name, item))
        elif isinstance(value, list) and f.name in ("seed", "robot", "name"):
            out.append(("", f.name, value))
    return out


def expand_grid(config: StudyConfig) -> list[StudyConfig]:
    """One config per combination of the swept keys (a single config when none is swept)."""
    keys = sweep_keys(config)
    if not keys:
        return [config]
    out = []
    for combination in itertools.product(*(values for _, _, values in keys)):
        point = config
        for (section, key, _), value in zip(keys, combination, strict=True):
            if section:
                point = dataclasses.replace(
                    point, **{section: dataclasses.replace(getattr(point, section), **{key: value})}
                )
            else:
                point = dataclasses.replace(point, **{key: value})
        out.append(point)
    return out


def grid_label(config: StudyConfig, base: StudyConfig) -> str:
    """A folder name for one grid point, e.g. ``noise_mm=0.02,poses=50``."""
    parts = []
    for section, key, _ in sweep_keys(base):
        value = getattr(getattr(config, section), key) if section else getattr(config, key)
        parts.append(f"{key}={value}")
    return ",".join(parts) or "run"
