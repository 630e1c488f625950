"""Factory-like truths: a seeded true UR5 with the link errors real UR5s have.

A kinematic chain has 12 gauge freedoms: each joint frame may slide along its own axis
and turn about it, the next link taking the change up, without changing any tool pose.
Errors are therefore measured in one fixed gauge. Going down the chain, the true frame
*i* is taken on the true axis *i*, at the point nearest to where the nominal link would
put it from the true frame *i-1* (``ref_i = true_{i-1} · nominal_link_i``), turned by the
smallest rotation that takes ``ref_i``'s z onto the true axis (no twist). The link error

    error_i = ref_i⁻¹ · true_i,      i = 1..6 (D-H frames of ``robots/ur5.toml``),

is then a 4-D error: translation x, y and rotation x, y in D-H frame *i* (z components are
zero but for second-order terms), and the tool error ``(true_6 · nominal_tool)⁻¹ ·
true_tool`` is 6-D: 24 + 6 = the 30 parameters a 6R chain's kinematics has. Joint 1's
axis defines the base frame, so its error is zero.

:data:`FACTORY_LINK_SIGMA_MM_DEG` holds, per link and component, the RMS of these
errors over the three real UR5 factory calibrations of ``shared/data`` (tungkw,
foodbanana, calibconf), measured by ``python benchmarks/factory_errors.py``. A
factory-like truth draws each component from a normal distribution with that sigma.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("ur5")
    >>> links, tool = draw_factory_like(robot, np.random.default_rng(0))
    >>> errors = link_errors(robot, links, tool)
    >>> errors.shape, bool(np.abs(errors[0]).max() < 1e-12)
    ((7, 6), True)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from study.kinematics import N_JOINTS

#: Rows: links 1..6 then the tool; columns: translation x, y, z (mm), rotation x, y, z
#: (deg), in D-H frame i (the tool row: in the nominal tool frame). RMS over the three
#: real UR5 calibrations of shared/data (tungkw, foodbanana, calibconf) of the link
#: errors defined in the module docstring, measured by benchmarks/factory_errors.py
#: (printed to 4 decimals there). Zeros: the gauge (z of links 1..6) and joint 1, which
#: defines the base frame; the few-1e-3 mm z values are second-order terms of the tilts.
#: Of note: link 5 y (1.0, 2.1, 2.1 mm on the three robots) is d2 + d3 + d4, the offset
#: along the parallel axes; the tilts of links 2..4 (0.1-0.4 deg) put joints 2-4 a few
#: mrad off parallel.
FACTORY_LINK_SIGMA_MM_DEG = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.2310, 0.2700, 0.0004, 0.0605, 0.0018, 0.0],
        [0.4420, 0.0004, 0.0013, 0.1813, 0.1289, 0.0],
        [0.2264, 0.4993, 0.0038, 0.2764, 0.1237, 0.0],
        [0.0449, 1.8351, 0.0010, 0.0261, 0.0059, 0.0],
        [0.0387, 0.1876, 0.0001, 0.0214, 0.0034, 0.0],
        [0.0, 0.0, 0.2042, 0.0, 0.0, 0.0025],
    ]
)


def _frames(links: list[np.ndarray]) -> list[np.ndarray]:
    """The frames of a chain at q = 0: running products of (4, 4) links."""
    pose, out = np.eye(4), []
    for link in links:
        pose = pose @ link
        out.append(pose)
    return out


def frame_on_axis(reference: np.ndarray, axis_frame: np.ndarray) -> np.ndarray:
    """The frame on ``axis_frame``'s z axis nearest to ``reference``, without twist.

    Args:
        reference: (4, 4) the frame to stay near.
        axis_frame: (4, 4) any frame whose z axis is the joint axis.

    Returns:
        (4, 4): origin at the point of the axis nearest ``reference``'s origin, rotation
        ``reference``'s turned by the smallest rotation taking its z onto the axis.
    """
    z_ref, z_axis = reference[:3, 2], axis_frame[:3, 2]
    cross = np.cross(z_ref, z_axis)
    sine = np.linalg.norm(cross)
    turn = np.eye(3)
    if sine > 0:
        turn = pin.exp3(cross / sine * np.arctan2(sine, float(z_ref @ z_axis)))
    point = axis_frame[:3, 3]
    out = np.eye(4)
    out[:3, :3] = turn @ reference[:3, :3]
    out[:3, 3] = point + z_axis * float((reference[:3, 3] - point) @ z_axis)
    return out


def _error_vector(error: np.ndarray) -> np.ndarray:
    """(6,) translation (mm) and rotation vector (deg) of a (4, 4) error transform."""
    return np.r_[error[:3, 3] * 1e3, np.rad2deg(pin.log3(error[:3, :3]))]


def _error_transform(vector_mm_deg: np.ndarray) -> np.ndarray:
    """The (4, 4) transform of a (6,) translation (mm) and rotation vector (deg)."""
    out = np.eye(4)
    out[:3, :3] = pin.exp3(np.deg2rad(vector_mm_deg[3:]))
    out[:3, 3] = vector_mm_deg[:3] * 1e-3
    return out


def link_errors(robot, links: list[np.ndarray], tool_in_flange: np.ndarray) -> np.ndarray:
    """The gauge-fixed link errors of a chain against the robot's nominal D-H chain.

    Args:
        robot: a :class:`study.kinematics.Robot` (its D-H table is the nominal).
        links: six (4, 4) link transforms in D-H frames, as
            :meth:`study.kinematics.Robot.model_with_links` takes them.
        tool_in_flange: (4, 4) the tool in D-H frame 6 of that chain.

    Returns:
        Shape (7, 6): links 1..6 then the tool; translation x, y, z (mm), rotation
        vector x, y, z (deg), each in its reference frame (see the module docstring).
    """
    nominal = robot.link_transforms()
    true_frames = _frames(links)
    previous, rows = np.eye(4), []
    for i in range(N_JOINTS):
        reference = previous @ nominal[i]
        previous = frame_on_axis(reference, true_frames[i])
        rows.append(_error_vector(np.linalg.inv(reference) @ previous))
    reference = previous @ robot.tool_in_flange
    rows.append(_error_vector(np.linalg.inv(reference) @ true_frames[-1] @ tool_in_flange))
    return np.array(rows)


def chain_from_errors(robot, errors_mm_deg: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """Links and tool of the chain with the given link errors (the inverse of :func:`link_errors`).

    Args:
        robot: the nominal robot.
        errors_mm_deg: shape (7, 6), as :func:`link_errors` returns.

    Returns:
        Six (4, 4) links in D-H frames and the (4, 4) tool in D-H frame 6.
    """
    nominal = robot.link_transforms()
    links = [nominal[i] @ _error_transform(errors_mm_deg[i]) for i in range(N_JOINTS)]
    return links, robot.tool_in_flange @ _error_transform(errors_mm_deg[N_JOINTS])


def draw_factory_like(
    robot, rng: np.random.Generator, scale: float = 1.0
) -> tuple[list[np.ndarray], np.ndarray]:
    """A random chain whose link errors have the real UR5s' magnitudes.

    Args:
        robot: the nominal robot (a UR5: the magnitudes are a UR5's).
        rng: the source of the draw (42 standard normals).
        scale: a factor on every sigma of :data:`FACTORY_LINK_SIGMA_MM_DEG`.

    Returns:
        Six (4, 4) links in D-H frames and the (4, 4) tool in D-H frame 6.
    """
    draw = rng.standard_normal(FACTORY_LINK_SIGMA_MM_DEG.shape)
    return chain_from_errors(robot, draw * FACTORY_LINK_SIGMA_MM_DEG * scale)
