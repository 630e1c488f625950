"""The parser's shared parts: one-line usage errors, checked argument types, common options.

Every command module (``_check``, ``_simulate``, ...) has ``add_parser(subparsers)``,
which declares its options with these helpers, and ``run(args)``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

import numpy as np


class OneLineParser(argparse.ArgumentParser):
    """Usage errors in one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:
        """Print ``message`` and where to find help, on one line; exit with status 2."""
        print(f"{self.prog}: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


class ChoicesOf(Sequence):
    """An option's choices: a tuple constant of a module, imported when argparse first looks.

    Set it as the action's ``choices`` after ``add_argument`` (which would look at once):
    the help, the usage and the check of a given value read it; building the parser of
    every command does not (``study calibrate`` need not import ``study.planning``).

    Example:
        >>> choices = ChoicesOf("study.planning", "CRITERIA")
        >>> "o1" in choices, list(choices)
        (True, ['targets', 'd-optimal', 'o1', 'o3'])
    """

    def __init__(self, module: str, name: str) -> None:
        self.module, self.name = module, name

    def _values(self) -> tuple[Any, ...]:
        return tuple(getattr(importlib.import_module(self.module), self.name))

    def __getitem__(self, index):  # noqa: D105
        return self._values()[index]

    def __len__(self) -> int:  # noqa: D105
        return len(self._values())


def floats(text: str, n: int | None, what: str) -> np.ndarray:
    """``n`` comma-separated finite numbers, e.g. ``"1,2,3"``, as an array of shape (n,).

    ``n`` None takes any count (checked by the command, e.g. one per joint).

    Raises:
        argparse.ArgumentTypeError: naming ``what``, for anything else.
    """
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{what}: expected {n or 'some'} comma-separated numbers, found {text!r}"
        ) from None
    if len(values) != (n or len(values)) or not all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(
            f"{what}: expected {n} comma-separated finite numbers, found {text!r}"
        )
    return np.array(values)


def floats_type(n: int | None, what: str) -> Callable[[str], np.ndarray]:
    """An argparse type: :func:`floats` of ``n`` numbers for option ``what``."""
    return lambda text: floats(text, n, what)


def _checked(text: str, convert, ok, expected: str):
    """``convert(text)`` if it parses and passes ``ok``, else an argparse error naming ``expected``."""
    try:
        value = convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected {' '.join(expected.split()[:2])}, found {text!r}"
        ) from None
    if not ok(value):
        raise argparse.ArgumentTypeError(f"expected {expected}, found {text!r}")
    return value


def fraction(text: str) -> float:
    """An argparse type: a number in [0, 1)."""
    return _checked(text, float, lambda v: 0 <= v < 1, "a number in [0, 1)")


def probability(text: str) -> float:
    """An argparse type: a number in [0, 1]."""
    return _checked(text, float, lambda v: 0 <= v <= 1, "a number in [0, 1]")


def non_negative(text: str) -> float:
    """An argparse type: a number >= 0."""
    return _checked(text, float, lambda v: v >= 0, "a number >= 0")


def positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    return _checked(text, float, lambda v: 0 < v < float("inf"), "a number > 0")


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _checked(text, int, lambda v: v >= 1, "an integer >= 1")


def non_negative_int(text: str) -> int:
    """An argparse type: an integer >= 0."""
    return _checked(text, int, lambda v: v >= 0, "an integer >= 0")


def add_robot(parser: argparse.ArgumentParser) -> None:
    """``--robot``: a robot of robots/ or a robot TOML file (default ur5)."""
    from study.kinematics import available_robots

    parser.add_argument(
        "--robot",
        default="ur5",
        help=f"a robot of robots/ ({', '.join(available_robots())}) or a robot TOML file (default ur5)",
    )


def add_calibration(parser: argparse.ArgumentParser) -> None:
    """``--calibration``: a folder written by ``study calibrate``."""
    parser.add_argument(
        "--calibration", required=True, help="a folder written by 'study calibrate'"
    )


def add_force(parser: argparse.ArgumentParser, what: str) -> None:
    """``--force``: replace an existing ``what``."""
    parser.add_argument("--force", action="store_true", help=f"replace an existing {what}")


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress bars."""
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def add_payload_com(parser: argparse.ArgumentParser) -> None:
    """``--payload-com-mm``: the payload's centre of mass in the tool frame."""
    parser.add_argument(
        "--payload-com-mm",
        type=floats_type(3, "--payload-com-mm"),
        help="the payload's centre of mass in the tool frame, x,y,z mm (default: the robot "
        "file's [payload] com_in_tool_mm, else the tool frame's origin)",
    )


def payload_com_m(args: argparse.Namespace, robot=None) -> np.ndarray | None:
    """The payload's centre of mass (3,), m: ``--payload-com-mm``, else the robot file's."""
    if getattr(args, "payload_com_mm", None) is not None:
        return np.asarray(args.payload_com_mm, float) * 1e-3
    return None if robot is None else robot.spec.payload_com_in_tool_m


def require_dh_table(robot, what: str, instead: str) -> None:
    """Refuse ``what`` for a robot without a six-row D-H table (``robot.dh`` is None).

    Raises:
        RobotError: the one line names the robot, its file, what needs a D-H table and
            ``instead``.
    """
    if robot.dh is not None:
        return
    from study.errors import RobotError
    from study.kinematics import TableRobot

    origin = (
        "built from its [dh_table], no URDF to check it against"
        if isinstance(robot, TableRobot)
        else "a [chain] from its URDF"
    )
    raise RobotError(
        f"{robot.spec.source}: robot {robot.name!r} has no typed D-H table ({origin}): "
        f"{what} needs one; {instead}"
    )


def read_for_calibration(path, mapping, robot, model, calibration, frame=None):
    """The measurements of ``path`` for a calibration's model (its frame, the device's if fitted).

    ``frame`` (``"device"`` or ``"base"``) overrides the model's: a re-registration reads
    the rows of a moved device.

    Raises:
        ConfigError, MeasurementError: the reader's one line, with what robot (and joints)
            the calibration ``calibration`` is of (the file may be another robot's).
    """
    from study.errors import ConfigError, MeasurementError
    from study.measurements import read_measurements

    if frame is None:
        frame = "device" if model.measurement_frame == "unknown" else "base"
    try:
        return read_measurements(path, mapping=mapping, robot=robot, frame=frame)
    except (ConfigError, MeasurementError) as error:
        joints = robot.joint_names
        raise type(error)(
            f"{error} (the calibration {calibration} is of the {robot.name}, joints "
            f"{', '.join(joints)})"
        ) from None
