"""Compensation (the paper's step 7): the joint angles that put the real tool on target.

Two strategies:
    ``ik``: inverse kinematics directly on the calibrated Pinocchio model;
    ``first-order``: command P_cmd = P_target − ΔP on the *nominal* model, where ΔP is the
    error predicted by the first-order model N·Δx at the commanded configuration,
    iterated a few times (what a controller that only knows the nominal model can do).

IK is damped Gauss-Newton on SE(3) (Pinocchio's frame Jacobian and ``log6``), from a seed
configuration, inside the URDF joint limits. An unreachable target, or a solution outside
the limits, raises :class:`~study.errors.CompensationError` naming the target.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("ur5")
    >>> target = tool_down_pose([0.5155, 0.0, 0.1325])
    >>> q = solve_ik(robot, robot.model, target)
    >>> float(np.linalg.norm(robot.tool_position(q) - target[:3, 3])) < 1e-9
    True
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from study.errors import CompensationError
from study.models import CompliantModel, DriftModel, HarmonicModel

IK_TOL = 1e-11  # norm of the 6-D pose error (m, rad)
IK_ITERATIONS = 200
#: The damping of a step is λ² = IK_DAMPING + |error|² (Sugihara's Levenberg-Marquardt IK,
#: 2011): far from the target, or near a singularity where the error cannot be closed
#: quickly, it is large and the step short; at the solution it vanishes, and the last steps
#: are Gauss-Newton's. At the wrist singularity (q5 = 0) joints 4 and 6 turn about one axis,
#: and an undamped step along their difference is unbounded.
IK_DAMPING = 1e-12
#: No step moves the joints by more than this (rad, norm over the six): Gauss-Newton's
#: linear model holds for small steps only.
IK_MAX_STEP_RAD = 0.25
FIRST_ORDER_ITERATIONS = 4
STRATEGIES = ("ik", "first-order")
#: A seed with the tool pointing down, elbow up, wrist down; joint 1 turns towards the target.
DEFAULT_SEED_Q = np.array([np.pi, -1.8, 1.9, -1.67, -1.5708, 0.0])


def tool_down_pose(position_m, yaw_rad: float = 0.0) -> np.ndarray:
    """(4, 4): the tool at ``position_m`` (3,), its z axis pointing down (−z of the base)."""
    pose = np.eye(4)
    pose[:3, :3] = pin.rpy.rpyToMatrix(np.pi, 0.0, float(yaw_rad))
    pose[:3, 3] = position_m
    return pose


def _seed_towards(position_m: np.ndarray) -> np.ndarray:
    seed = DEFAULT_SEED_Q.copy()
    seed[0] = (
        np.arctan2(position_m[1], position_m[0]) + np.pi
    )  # the UR base frame faces -x at q = 0
    return seed


#: m per rad: how a posture's orientation error weighs against its position error when
#: :func:`nearest_posture` picks the IK's seed (a 0.1 m lever).
ORIENTATION_WEIGHT_M = 0.1


def nearest_posture(
    robot, postures: np.ndarray, tool_in_base: np.ndarray, position_only: bool = False
) -> np.ndarray:
    """The posture (n,) whose nominal tool pose lies nearest ``tool_in_base`` (4, 4).

    Distance: |Δp| (m), plus :data:`ORIENTATION_WEIGHT_M` · |log(ΔR)| (rad) unless
    ``position_only``. Seeding the IK there keeps the answer on the branch (elbow, wrist,
    joint angles ± 2π) the postures were measured on.

    Args:
        robot: the robot.
        postures: (M, n) joint angles, rad (a calibration's training postures).
        tool_in_base: the target pose, m, base frame.
        position_only: the orientation is free.
    """
    poses = robot.tool_pose(np.atleast_2d(postures))
    distance = np.linalg.norm(poses[:, :3, 3] - tool_in_base[:3, 3], axis=1)
    if not position_only:
        relative = np.einsum("kji,jl->kil", poses[:, :3, :3], tool_in_base[:3, :3])
        cosine = np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
        distance = distance + ORIENTATION_WEIGHT_M * np.arccos(cosine)
    return np.array(postures[int(np.argmin(distance))], dtype=float)


#: A serial arm's IK without a seed restarts from this many seeded random configurations.
SERIAL_IK_RESTARTS = 32


def _solve_serial(
    robot, model: pin.Model, tool_in_base: np.ndarray, label: str, position_only: bool = False
) -> np.ndarray:
    """IK of a serial arm without a seed: the middle of the limits, then seeded restarts."""
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    rng = np.random.default_rng(0)  # same target, same answer
    seeds = [(low + high) / 2, *rng.uniform(low, high, (SERIAL_IK_RESTARTS, model.nq))]
    for seed in seeds[:-1]:
        try:
            return solve_ik(robot, model, tool_in_base, seed, label, position_only)
        except CompensationError:
            continue
    return solve_ik(robot, model, tool_in_base, seeds[-1], label, position_only)


def ik_step(jacobian: np.ndarray, error: np.ndarray) -> np.ndarray:
    """The damped Gauss-Newton step (6,) rad that reduces a pose error, limited in size.

    Damping λ² = :data:`IK_DAMPING` + |error|², then the step is scaled down to at most
    :data:`IK_MAX_STEP_RAD`.

    Args:
        jacobian: shape (6, n), d error / d q (m and rad per rad; n joints).
        error: shape (6,), the pose error (m, rad).
    """
    damping = IK_DAMPING + float(error @ error)
    normal = jacobian.T @ jacobian + damping * np.eye(jacobian.shape[1])
    step = np.linalg.solve(normal, jacobian.T @ error)
    size = float(np.linalg.norm(step))
    return step if size <= IK_MAX_STEP_RAD else step * (IK_MAX_STEP_RAD / size)


def wrap_near(
    q: np.ndarray, reference: np.ndarray, low: np.ndarray, high: np.ndarray
) -> np.ndarray:
    """The joint angles equivalent to ``q`` (mod 2π) nearest ``reference``, kept in the limits.

    Joints with a range of ±2π have two angles for one pose: the one on the reference's
    branch is kept. Where it is outside the limits, the equivalent 2π away is taken if
    that one is inside.

    Args:
        q: shape (6,), the solution, rad.
        reference: shape (6,), the seed whose branch is kept, rad.
        low: shape (6,), the lower joint limits, rad.
        high: shape (6,), the upper joint limits, rad.
    """
    near = reference + np.mod(q - reference + np.pi, 2 * np.pi) - np.pi
    for shift in (2 * np.pi, -2 * np.pi):
        outside = (near < low - 1e-9) | (near > high + 1e-9)
        moved = near + shift
        near = np.where(outside & (moved >= low - 1e-9) & (moved <= high + 1e-9), moved, near)
    return near


def _error_and_jacobian(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    frame: int,
    target: pin.SE3,
    position_only: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The tool's error to the target, (6,) log6 or (3,) m in the world, and its Jacobian."""
    pin.forwardKinematics(model, data, q)
    current = pin.updateFramePlacement(model, data, frame)
    if position_only:  # the point on target, the orientation free
        jacobian = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        return target.translation - current.translation, jacobian[:3]
    error = pin.log6(current.actInv(target)).vector
    jacobian = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)
    return error, pin.Jlog6(current.actInv(target)) @ jacobian


def solve_ik(
    robot,
    model: pin.Model,
    tool_in_base: np.ndarray,
    q_seed: np.ndarray | None = None,
    label: str = "target",
    position_only: bool = False,
) -> np.ndarray:
    """Joint angles (n,) at which ``model`` puts the tool frame at ``tool_in_base`` (4, 4).

    Damped Gauss-Newton steps (:func:`ik_step`) from ``q_seed``; the answer is the
    solution's angles on the seed's branch (:func:`wrap_near`), or in [-π, π) without a
    seed. ``position_only``: the tool frame's origin on the target's, any orientation.

    Raises:
        CompensationError: no solution within the tolerance, or outside the joint limits.
    """
    typed_dh = robot.dh is not None  # a UR's D-H frames: the seed towards the target
    if q_seed is None and not typed_dh:
        return _solve_serial(robot, model, tool_in_base, label, position_only)
    data = model.createData()
    target_in_world = pin.SE3(robot.base_in_world @ tool_in_base)
    q = _seed_towards(tool_in_base[:3, 3]) if q_seed is None else np.array(q_seed, dtype=float)
    frame = robot.tool_frame_id
    error_norm = np.inf
    for _ in range(IK_ITERATIONS):
        error, jacobian = _error_and_jacobian(model, data, q, frame, target_in_world, position_only)
        error_norm = float(np.linalg.norm(error))
        if error_norm < IK_TOL:
            break
        q = q + ik_step(jacobian, error)
        if not typed_dh:  # any other arm: stay inside the limits, the other joints take over
            q = np.clip(q, model.lowerPositionLimit, model.upperPositionLimit)
    position = tool_in_base[:3, 3] * 1e3
    if not error_norm < 1e-8:
        raise CompensationError(
            f"{label} at ({position[0]:.1f}, {position[1]:.1f}, {position[2]:.1f}) mm: unreachable "
            f"(IK pose error {error_norm:.3g}, m and rad, after {IK_ITERATIONS} iterations); expected a pose inside the "
            f"workspace (within {robot.reach_m:.2f} m of the base)"
        )
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    q = wrap_near(q, np.zeros(model.nq) if q_seed is None else np.asarray(q_seed, float), low, high)
    if np.any(q < low - 1e-9) or np.any(q > high + 1e-9):
        joint = int(np.argmax((q < low) | (q > high)))
        raise CompensationError(
            f"{label} at ({position[0]:.1f}, {position[1]:.1f}, {position[2]:.1f}) mm: joint {joint + 1} would be at "
            f"{q[joint]:.4f} rad, outside its limits [{low[joint]:.4f}, {high[joint]:.4f}]"
        )
    return q


def compensate(
    robot,
    parameterization,
    x: np.ndarray,
    tool_in_base: np.ndarray,
    strategy: str = "ik",
    label: str = "target",
    payload_kg: float = 0.0,
    position_only: bool = False,
    drift_value: float | None = None,
    q_seed: np.ndarray | None = None,
) -> np.ndarray:
    """The joint angles to command so that the calibrated robot reaches ``tool_in_base``.

    A :class:`study.models.HarmonicModel` puts its links on target, then inverts the shift;
    a :class:`study.models.CompliantModel` puts its geometry on target (q_link, by
    ``strategy``), then commands q = q_link + C·g(q_link, payload), at which the joints,
    twisting under gravity and the payload, put the links there (exact: the deflection's
    own equation q_link = q − C·g(q_link)).

    Args:
        robot: the :class:`study.robot.Robot`.
        parameterization: the calibrated model's :class:`study.parameterization.Parameterization`.
        x: its identified parameters (n,).
        tool_in_base: (4, 4) the commanded tool pose, m, base frame.
        strategy: ``"ik"`` or ``"first-order"``.
        label: the target's name in messages.
        payload_kg: the mass at the tool, kg (a compliant model only).
        position_only: reach the target's position in any orientation (``ik`` only).
        drift_value: a :class:`study.models.DriftModel`'s variable at the target (°C, s).
        q_seed: (n,) where the nominal IK starts, its branch kept (e.g.
            :func:`nearest_posture` of the training postures); None, or no solution from
            there: the default seed.

    Returns:
        q, shape (n,), rad.

    Raises:
        CompensationError: a drift model without ``drift_value``.
    """
    if strategy not in STRATEGIES:
        raise CompensationError(f"strategy {strategy!r}: expected one of {', '.join(STRATEGIES)}")
    args = (tool_in_base, strategy, label, payload_kg, position_only, drift_value, q_seed)
    wrapped = _through_wrapper(robot, parameterization, x, *args)
    if wrapped is not None:
        return wrapped
    if strategy == "first-order" and robot.dh is None:
        raise CompensationError(
            f"--strategy first-order: needs a typed D-H table (its error model is the D-H "
            f"one); robot {robot.name!r} has none: it compensates with --strategy ik"
        )
    seed = seeded_ik(robot, tool_in_base, q_seed, label, position_only)
    if strategy == "ik":
        calibrated = parameterization.pinocchio_model(x)
        return solve_ik(robot, calibrated, tool_in_base, seed, label, position_only)
    return _first_order(robot, parameterization, x, tool_in_base, seed, label)


def _first_order(robot, parameterization, x, tool_in_base, seed, label) -> np.ndarray:
    """The first-order strategy: the nominal IK at P_target − N·Δx, iterated from ``seed``."""
    kinematic = _kinematic_twin(parameterization)
    x_kin = x[: kinematic.n]
    command = tool_in_base.copy()
    q = seed
    for _ in range(FIRST_ORDER_ITERATIONS):
        predicted_error = kinematic.jacobians(q[None], np.zeros(kinematic.n))[0] @ x_kin
        command[:3, 3] = tool_in_base[:3, 3] - predicted_error
        q = solve_ik(robot, robot.model, command, q, label)
    return q


def seeded_ik(robot, tool_in_base, q_seed, label="target", position_only=False) -> np.ndarray:
    """The nominal IK from ``q_seed`` (its branch kept), else from the default seed."""
    if q_seed is not None:
        try:
            return solve_ik(robot, robot.model, tool_in_base, q_seed, label, position_only)
        except CompensationError:  # not from there (out of the limits, say): the default
            pass
    return solve_ik(robot, robot.model, tool_in_base, label=label, position_only=position_only)


def _through_wrapper(
    robot,
    parameterization,
    x,
    tool_in_base,
    strategy,
    label,
    payload_kg,
    position_only,
    drift,
    q_seed,
) -> np.ndarray | None:
    """:func:`compensate` for a drift, harmonic or compliant model (None: none of these)."""
    if isinstance(parameterization, DriftModel):  # the wrapped model aimed off the drift
        if drift is None:
            raise CompensationError(
                f"{label}: the calibration drifts with {parameterization.variable}; expected its value"
            )
        aimed = tool_in_base.copy()
        aimed[:3, 3] = parameterization.target_at(x, tool_in_base[:3, 3], drift)
        geometry = parameterization.base, x[: parameterization.n_base]
        rest = (strategy, label, payload_kg, position_only, None, q_seed)
        return compensate(robot, *geometry, aimed, *rest)
    if isinstance(parameterization, HarmonicModel):  # the links on target, then the encoders
        args = (tool_in_base, strategy, label, payload_kg, position_only, None, q_seed)
        geometry = parameterization.base, x[: parameterization.n_base]
        return parameterization.encoder_angles(compensate(robot, *geometry, *args), x)  # type: ignore[arg-type]
    if isinstance(parameterization, CompliantModel):
        geometry = parameterization.base, parameterization.geometric(x)
        rest = (strategy, label, 0.0, position_only, None, q_seed)
        q_link = compensate(robot, *geometry, tool_in_base, *rest)
        torque = parameterization.gravity.torques(q_link[None], np.array([payload_kg]))[0]
        return q_link + parameterization.compliance(x) * torque
    return None


def _kinematic_twin(parameterization):
    """The same arm model without a measurement frame: positions in the base frame."""
    from study.models import Parameterization

    if parameterization.measurement_frame == "known" and np.allclose(
        parameterization.base_in_measurement, np.eye(4)
    ):
        return parameterization
    return Parameterization(
        parameterization.robot, parameterization.kind, None, "known", parameterization.tool_point
    )
