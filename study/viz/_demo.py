"""The scene of the documentation's picture (``docs/images/scene.png``).

Made by ``python docs/make_screenshots.py``: :func:`demo_scene` gives the inputs of
:func:`study.viz.write_scene`, :func:`study.viz.screenshot` renders the page.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from study.kinematics import Robot

import numpy as np
import pinocchio as pin

from ._inputs import SceneFrame, SceneRobot
from ._meshes import unit

DEMO_Q_A = np.array([0.2134, -1.8881, -2.0418, -0.7826, 1.5708, -1.3574])
DEMO_Q_B = np.array([0.7547, -1.8637, -2.0774, -0.7713, 1.5708, -0.8161])
DEMO_TARGETS_M = np.array([[0.5155, 0.0, 0.1325], [0.4323, 0.2567, 0.1325]])


def demo_scene(robot: Robot) -> dict[str, object]:
    """Inputs of :func:`write_scene` for the documentation's picture.

    Two postures with the tool pointing down at the two targets (0.5155, 0, 0.1325) and
    (0.4323, 0.2567, 0.1325) m (base frame), three tool frames at posture A (a made-up
    true tool 2.5 mm and 0.8 degrees off the nominal one, and a calibration 0.1 mm off
    the true one), errors of 0.1 mm and 3 mm.

    Args:
        robot: the UR5 (``load_robot("ur5")``).

    Returns:
        Keyword arguments of :func:`write_scene` (all but ``path`` and ``robot``).
    """
    nominal = robot.tool_pose(DEMO_Q_A)
    true = nominal.copy()
    true[:3, :3] = nominal[:3, :3] @ pin.exp3(np.radians([0.6, -0.4, 0.3]))
    true[:3, 3] += [0.0015, -0.0015, 0.0013]
    calibrated = true.copy()
    calibrated[:3, 3] += [0.0001, 0.0, 0.0]
    directions = np.array([[1.0, 0.0, 0.0], [-0.2, 0.8, 0.6]])
    errors = np.array([0.0001, 0.003])[:, None] * unit(directions)
    return {
        "postures": [SceneRobot("A (compensated)", DEMO_Q_A), SceneRobot("B", DEMO_Q_B)],
        "frames": [
            SceneFrame("nominal", nominal, 0xFFFFFF),
            SceneFrame("calibrated", calibrated, 0x00BCD4),
            SceneFrame("true", true, 0xFF6D00),
        ],
        "targets_m": DEMO_TARGETS_M.copy(),
        "reached_m": DEMO_TARGETS_M + errors,
        "magnify": 100.0,
        "title": "UR5: targets and position errors",
    }
