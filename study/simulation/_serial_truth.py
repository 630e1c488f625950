"""The hidden true robot of a simulated serial arm: seeded errors on every joint placement.

A serial arm from its URDF (:class:`study.kinematics.SerialRobot`) has no D-H table to
perturb. Its truth is the nominal arm with the error model the calibration fits
(:class:`study.models.SerialParameterization`, the measurement frame and the marker known):
a 6-D error on every joint placement, in the joint's aligned frame, each translation drawn
with σ :data:`SERIAL_TRUTH_SIGMA_M` and each small rotation with σ
:data:`SERIAL_TRUTH_SIGMA_RAD`, Gaussian and independent.

Truth spec (``--truth``, a serial arm): ``placement-errors`` /
``placement-errors:seed=1,length_mm=1,angle_mrad=1``: the draw from ``seed`` if given,
else from the study's seed; ``length_mm`` and ``angle_mrad`` are the σ per component.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("z1")
    >>> truth = serial_truth(robot, "placement-errors:seed=3", np.random.default_rng(0))
    >>> truth.description
    'placement errors of the z1 (seed 3, sigma 1 mm and 1 mrad per component)'
    >>> q = robot.sample_configurations(200, np.random.default_rng(1))
    >>> miss_mm = np.linalg.norm(truth.tool_position(q) - robot.tool_position(q), axis=1) * 1e3
    >>> bool(1.0 < miss_mm.mean() < 10.0)
    True
"""

from __future__ import annotations

import numpy as np

from study.errors import ConfigError
from study.models import SerialParameterization

from ._truth import TrueRobot, _settings

#: σ of each translation component of a joint placement's true error, m.
SERIAL_TRUTH_SIGMA_M = 1e-3
#: σ of each small rotation component of a joint placement's true error, rad.
SERIAL_TRUTH_SIGMA_RAD = 1e-3
#: ``--truth`` for a serial arm when none is given: one robot whatever ``--seed``.
SERIAL_DEFAULT_TRUTH = "placement-errors:seed=1"
SERIAL_TRUTH_SPEC = "placement-errors[:seed=..,length_mm=..,angle_mrad=..]"


def draw_placement_errors(
    model, rng: np.random.Generator, length_m: float, angle_rad: float
) -> np.ndarray:
    """Shape (model.n,): Gaussian errors, σ ``length_m`` on lengths, ``angle_rad`` on angles."""
    sigma = np.where(model.is_angle, angle_rad, length_m)
    return rng.normal(0.0, 1.0, model.n) * sigma


def serial_truth(robot, spec: str, rng: np.random.Generator) -> TrueRobot:
    """The true serial arm of a truth spec (see the module docstring).

    Args:
        robot: the nominal :class:`study.kinematics.SerialRobot`.
        spec: ``placement-errors[:seed=..,length_mm=..,angle_mrad=..]``.
        rng: the draw's source when the spec gives no ``seed``.

    Raises:
        ConfigError: a spec of a 6R D-H arm (``factory-like``, ``offsets``, ``factory``),
            an unknown setting, a value that is not a number >= 0 or a seed not whole.
    """
    kind, _, rest = spec.partition(":")
    if kind != "placement-errors":
        raise ConfigError(
            f"truth {spec!r}: the serial arm {robot.name!r} has no D-H table to perturb; "
            f"expected '{SERIAL_TRUTH_SPEC}'"
        )
    defaults = {
        "seed": -1.0,
        "length_mm": SERIAL_TRUTH_SIGMA_M * 1e3,
        "angle_mrad": SERIAL_TRUTH_SIGMA_RAD * 1e3,
    }
    settings = _settings(spec, rest, defaults)
    seed = settings["seed"]
    if seed >= 0:
        if seed != int(seed):
            raise ConfigError(f"truth {spec!r}: seed must be a whole number, found {seed}")
        rng = np.random.default_rng(int(seed))
    model = SerialParameterization(robot, "known", "known")
    x = draw_placement_errors(
        model, rng, settings["length_mm"] * 1e-3, settings["angle_mrad"] * 1e-3
    )
    where = f"seed {int(seed)}" if seed >= 0 else "the run's seed"
    return TrueRobot(
        robot,
        model.pinocchio_model(x),
        f"placement errors of the {robot.name} ({where}, sigma {settings['length_mm']:g} mm "
        f"and {settings['angle_mrad']:g} mrad per component)",
    )
