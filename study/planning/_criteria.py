"""What a set of poses buys: the parameter covariance it gives and the criteria that rank it.

Every candidate pose i has its identification Jacobian J_i (3, n) at the nominal robot.
Only the parameters the candidates can identify (QR with column pivoting on the stacked,
column-scaled Jacobian, :func:`study.calibration.analyse`) are kept, and their columns are
scaled by the prior sigmas the calibration uses (:func:`study.calibration.effective_sigma`),
so that metres and radians compare: A_i = J_i[:, I] · diag(s_I) (3, r), in m per prior sigma.

For a set S of poses measured with noise σ per axis, the covariance of the scaled
parameters is σ² (A_Sᵀ A_S)⁻¹, computed from the SVD of A_S (its singular values s_k and
right vectors V), never by inverting a matrix of mixed units. Criteria:

``targets`` (default, lower is better): the predicted RMS position error at the target
    poses, sqrt(mean_t trace(B_t C B_tᵀ)) with B_t the targets' scaled Jacobians: the
    "test-pose" criterion of Klimchik and Pashkevich. It is the same whichever identifiable
    subset is fitted and however the columns are scaled.
``d-optimal`` (higher): log det of the information matrix A_SᵀA_S / σ².
``o1`` (higher): Sun & Hollerbach's O1 = (Π s_k)^(1/r) / sqrt(3N), mm per prior sigma.
``o3`` (higher): O3 = s_min, the smallest singular value, mm per prior sigma.

A set that leaves some identifiable parameter unseen (rank below r) has infinite predicted
error, O3 = 0 and d-optimal = -inf. The searches (:mod:`._greedy`, :mod:`._ga`) instead
minimise a ``cost`` with the prior added to the information (A_SᵀA_S/σ² + I): finite for
any set, and within a fraction 1e-3 of the prior-free value once the set sees everything.

Example:
    >>> import numpy as np
    >>> from study.kinematics import load_robot, sample_feasible
    >>> from study.models import Parameterization
    >>> robot = load_robot("ur5")
    >>> q = sample_feasible(robot, 300, np.random.default_rng(0))
    >>> space = DesignSpace(Parameterization(robot, "complete"), q, default_targets_q(robot))
    >>> space.rank
    25
    >>> values = space.criteria(np.arange(50))
    >>> bool(0.005 < values["targets_mm"] < 0.05)
    True
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from study.calibration import analyse, effective_sigma
from study.compensation import solve_ik, tool_down_pose
from study.errors import CompensationError, ConfigError
from study.models import WithInputs

CRITERIA = ("targets", "d-optimal", "o1", "o3")
#: The paper's targets A and B, base frame, m (the tool pointing down at each).
PAPER_TARGETS_M = {"A": (0.5155, 0.0, 0.1325), "B": (0.4323, 0.2567, 0.1325)}
#: A serial arm's default target: the tool at the middle of the joint limits.
SERIAL_TARGET = "mid"
#: A serial arm's target is reached when the tool is this close, m.
POINT_TOL_M = 1e-9
#: Seeded starts tried after the middle of the limits, for a target a serial arm reaches.
POINT_RESTARTS = 8
NOISE_M = 2e-5
PRIOR_LENGTH_M = 1e-3
PRIOR_ANGLE_RAD = math.radians(0.1)
#: Singular values below this fraction of the largest count as unseen.
RANK_RTOL = 1e-9


def default_targets_q(robot, targets_m: dict | None = None) -> np.ndarray:
    """Joint angles (T, n) putting the tool down at each target (default: the paper's A, B)."""
    targets_m = PAPER_TARGETS_M if targets_m is None else targets_m
    return np.array([solve_ik(robot, robot.model, tool_down_pose(p)) for p in targets_m.values()])


def reach_point(robot, position_m, label: str = "target") -> np.ndarray:
    """Joint values (n,) putting a serial arm's tool at ``position_m`` (3,), m, any orientation.

    Bounded least squares on the position alone (SciPy's trust-region reflective, the
    Jacobian by Pinocchio), inside the sampling limits, from the middle of the limits,
    then from :data:`POINT_RESTARTS` seeded draws within them (same point, same answer).

    Raises:
        CompensationError: the point is not reached within :data:`POINT_TOL_M`.
    """
    from scipy.optimize import least_squares

    model, data = robot.model, robot.model.createData()
    low, high = np.asarray(robot.lower_rad, float), np.asarray(robot.upper_rad, float)
    target = np.asarray(position_m, float)
    base_from_world = np.linalg.inv(robot.base_in_world)[:3, :3]

    def jacobian(q):
        frame = pin.LOCAL_WORLD_ALIGNED
        return (
            base_from_world
            @ pin.computeFrameJacobian(model, data, q, robot.tool_frame_id, frame)[:3]
        )

    starts = [
        (low + high) / 2,
        *np.random.default_rng(0).uniform(low, high, (POINT_RESTARTS, len(low))),
    ]
    miss = np.inf
    for start in starts:
        fit = least_squares(
            lambda q: robot.tool_position(q) - target,
            start,
            jacobian,
            bounds=(low, high),
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
        )
        miss = min(miss, float(np.linalg.norm(fit.fun)))
        if np.linalg.norm(fit.fun) < POINT_TOL_M:
            return fit.x
    mm = ", ".join(f"{v * 1e3:.1f}" for v in target)
    raise CompensationError(
        f"{label} at ({mm}) mm: unreachable by the {robot.name} within its joint limits "
        f"(closest {miss * 1e3:.3g} mm away); expected a point inside the workspace "
        f"(within {robot.reach_m:.2f} m of the base)"
    )


def plan_targets(robot, targets_m: dict | None = None) -> tuple[dict, np.ndarray]:
    """The targets (name -> (3,) m) and their poses (T, n): given, else the cell's default.

    The default targets are the ones the robot file's ``[workcell]`` declares
    (``targets_mm``: the URs' files, the paper's A and B); without them one target,
    ``mid``: the tool where the middle of the joint limits puts it. A cell with
    ``approach = "down"`` puts the tool on a target pointing down; otherwise a target
    puts the tool's origin there in any orientation (:func:`reach_point`).
    """
    cell = robot.workcell
    if targets_m is None and (cell is None or cell.targets_m is None):
        q = (np.asarray(robot.lower_rad) + np.asarray(robot.upper_rad)) / 2
        return {SERIAL_TARGET: tuple(map(float, robot.tool_position(q)))}, q[None, :]
    targets_m = dict(cell.targets_m if targets_m is None else targets_m)  # type: ignore[union-attr]
    if robot.approach_down:
        return targets_m, default_targets_q(robot, targets_m)
    q = [reach_point(robot, p, f"target {name}") for name, p in targets_m.items()]
    return targets_m, np.array(q)


class DesignSpace:
    """Candidate poses and targets of one model, reduced to the identifiable, scaled columns.

    Args:
        model: a parameterization (``jacobians(q, x)`` (N, 3, n), ``prior_sigma``, ``n``).
        candidates_q: shape (C, k), rad: the poses to choose from (k: the robot's joints,
            and a payload column, kg, for a compliant model).
        targets_q: shape (T, k), rad: the poses whose accuracy matters.
        noise_m: the measurement noise per axis, m.
        criterion: what ``cost`` minimises, one of :data:`CRITERIA`.
        given_q: shape (G, k), rad: poses measured already (default none). Every figure
            is then of the union, the given poses before the chosen ones: their
            information is added to every set's, and they count in the identifiable
            columns and their scale as if they were the first candidates.
    """

    def __init__(
        self,
        model,
        candidates_q: np.ndarray,
        targets_q: np.ndarray,
        noise_m: float = NOISE_M,
        criterion: str = "targets",
        given_q: np.ndarray | None = None,
    ):
        if criterion not in CRITERIA:
            raise ConfigError(f"criterion {criterion!r}: expected one of {', '.join(CRITERIA)}")
        if not noise_m > 0:
            raise ConfigError(f"noise {noise_m!r} m: expected > 0")
        self.model, self.criterion, self.noise_m = model, criterion, float(noise_m)
        self.candidates_q = np.asarray(candidates_q, dtype=float)
        self.targets_q = np.atleast_2d(np.asarray(targets_q, dtype=float))
        #: The joint columns of the poses (a compliant model's last column is a payload).
        self.n_joints = self.candidates_q.shape[1] - int(isinstance(model, WithInputs))
        k = self.candidates_q.shape[1]
        self.given_q = np.zeros((0, k)) if given_q is None else np.asarray(given_q, float)
        if self.given_q.ndim != 2 or self.given_q.shape[1] != k:
            raise ConfigError(
                f"given poses of shape {self.given_q.shape}: expected (G, {k}), as the candidates"
            )
        zero = np.zeros(model.n)
        jacobians = model.jacobians(np.vstack([self.given_q, self.candidates_q]), zero)
        stacked = jacobians.reshape(-1, model.n)
        report = analyse(stacked, model.names)
        self.index = report.identifiable
        self.rank = int(report.rank)
        prior = model.prior_sigma(PRIOR_LENGTH_M, PRIOR_ANGLE_RAD)
        self.scale = effective_sigma(stacked, self.index, prior)[self.index]
        scaled = jacobians[:, :, self.index] * self.scale
        #: (G, 3, r), (C, 3, r) and (T, 3, r): scaled Jacobians, m per prior sigma.
        self.given_a, self.a = scaled[: self.n_given], scaled[self.n_given :]
        self.b = model.jacobians(self.targets_q, zero)[:, :, self.index] * self.scale
        #: (C, r, r): each candidate's information, A_iᵀA_i / σ² (dimensionless).
        self.information = np.einsum("cki,ckj->cij", self.a, self.a) / self.noise_m**2
        #: (r, r): the given poses' information, in every set's.
        self.given_information = (
            np.einsum("gki,gkj->ij", self.given_a, self.given_a) / self.noise_m**2
        )

    @property
    def n_given(self) -> int:
        return len(self.given_q)

    @property
    def n_candidates(self) -> int:
        return len(self.candidates_q)

    # --- exact (prior-free) figures -----------------------------------------------------
    def _svd(self, indices) -> tuple[np.ndarray, np.ndarray]:
        """Singular values (r,) (zeros padded) and right vectors (r, r) of A_S, m.

        The given poses' rows come first: S is the union of the given and ``indices``.
        """
        a = np.concatenate([self.given_a, self.a[np.asarray(indices, int)]])
        a = a.reshape(-1, self.rank)
        _, s, vt = np.linalg.svd(a, full_matrices=True)
        return np.concatenate([s, np.zeros(self.rank - s.size)]), vt

    def target_covariances(self, indices, q: np.ndarray | None = None) -> np.ndarray:
        """Shape (T, 3, 3), m²: the predicted covariance of each target's position error.

        Args:
            indices: the set of candidates measured (N,).
            q: other poses (T, 6) to predict at, rad (default: the targets).
        """
        b = self.b
        if q is not None:
            zero = np.zeros(self.model.n)
            b = self.model.jacobians(np.atleast_2d(q), zero)[:, :, self.index] * self.scale
        s, vt = self._svd(indices)
        if not s[-1] > RANK_RTOL * s[0]:
            return np.full((len(b), 3, 3), np.inf)
        half = (b @ vt.T) * (self.noise_m / s)  # B V S⁻¹ σ, (T, 3, r)
        return half @ np.swapaxes(half, 1, 2)

    def predicted_sigma_m(self, indices, q: np.ndarray | None = None) -> np.ndarray:
        """Shape (T,), m: sqrt(trace) of each target's (or pose q's) predicted error covariance."""
        return np.sqrt(np.trace(self.target_covariances(indices, q), axis1=1, axis2=2))

    def criteria(self, indices) -> dict[str, float]:
        """Every criterion of the set (with the given poses), prior-free, and σ per target (mm)."""
        indices = np.asarray(indices, int)
        s, _ = self._svd(indices)
        seen = bool(s[-1] > RANK_RTOL * s[0])
        sigma = self.predicted_sigma_m(indices)
        with np.errstate(divide="ignore"):
            logdet = float(np.sum(np.log(s**2 / self.noise_m**2))) if seen else -math.inf
        return {
            "targets_mm": float(np.sqrt(np.mean(sigma**2))) * 1e3,
            "d_optimal": logdet,
            "o1_mm": float(np.exp(np.mean(np.log(s))))
            / math.sqrt(3 * (self.n_given + len(indices)))
            * 1e3
            if seen
            else 0.0,
            "o3_mm": float(s[-1]) * 1e3 if seen else 0.0,
            "sigma_mm": (sigma * 1e3).tolist(),
        }

    # --- what the searches minimise (prior included) ------------------------------------
    def information_of(self, indices: np.ndarray) -> np.ndarray:
        """Shape (..., r, r): prior (identity), the given poses' and the sets' (..., N) information.

        The indices are summed in sorted order: a set's cost does not depend on its order.
        """
        ordered = np.sort(np.asarray(indices, int), axis=-1)
        prior = np.eye(self.rank) + self.given_information
        return prior + self.information[ordered].sum(axis=-3)

    def cost_of_information(self, information: np.ndarray) -> np.ndarray:
        """The criterion to minimise from information matrices (..., r, r): shape (...)."""
        if self.criterion == "targets":
            # trace(B M⁻¹ Bᵀ): the mean squared target error, m² (M⁻¹ holds σ² already).
            b = self.b.reshape(-1, self.rank).T  # (r, 3T)
            solved = np.linalg.solve(
                information, np.broadcast_to(b, information.shape[:-1] + b.shape[1:])
            )
            return np.einsum("...ij,ij->...", solved, b) / len(self.b)
        eigenvalues = np.linalg.eigvalsh(information)
        if self.criterion == "o3":
            return -eigenvalues[..., 0]
        return -np.sum(np.log(eigenvalues), axis=-1)  # d-optimal and O1 (same order at fixed N)

    def cost(self, indices: np.ndarray) -> np.ndarray:
        """The cost of sets of candidate indices (..., N): shape (...)."""
        return self.cost_of_information(self.information_of(indices))
