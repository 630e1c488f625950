"""The batched NumPy paths against their references: CasADi's graph, Pinocchio, SciPy.

The serial model's Jacobian by the chain rule over the rows (``chain_at``) against the
CasADi graph it replaced and central differences; the gravity torques, their
derivatives and the tool Jacobian over all rows against Pinocchio row by row; the MAP
fit through the package's least squares against SciPy's trust-region solver.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from study import load_robot
from study.calibration import map_stage
from study.kinematics import GravityModel
from study.models import SerialParameterization
from study.models._chain_batch import chain_at


@pytest.fixture(scope="module", params=["tiago", "z1"])
def arm(request):
    return load_robot(request.param)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("frame", ["known", "unknown"])
@pytest.mark.parametrize("tool", ["known", "unknown"])
def test_batched_jacobian_is_casadis(arm, frame, tool):
    rng = np.random.default_rng(3)
    start = np.eye(4)
    start[:3, 3] = [0.4, -3.2, 0.2]
    start[:3, :3] = pin.exp3(np.array([0.3, -0.2, 1.4]))
    model = SerialParameterization(arm, frame, tool, start)
    q = arm.sample_configurations(40, rng)
    x = rng.normal(0.0, 0.02, model.n)  # errors of 2 cm and 20 mrad: far from nominal
    fast, graph = chain_at(model, q), model.casadi_at(q)
    assert _relative(fast.jacobians(x), graph.jacobians(x)) <= 1e-12
    assert _relative(fast.positions(x), graph.positions(x)) <= 1e-12


def test_batched_jacobian_is_central_differences(arm):
    rng = np.random.default_rng(4)
    model = SerialParameterization(arm, "unknown", "unknown")
    q = arm.sample_configurations(10, rng)
    x = rng.normal(0.0, 0.01, model.n)
    at = chain_at(model, q)
    h = 1e-6
    numeric = np.stack(
        [(at.positions(x + h * e) - at.positions(x - h * e)) / (2 * h) for e in np.eye(model.n)],
        axis=2,
    )
    # Central differences of step h err by about h² · |P'''| ~ 1e-12 m and rounding 1e-16 / h.
    assert _relative(at.jacobians(x), numeric) <= 1e-8


@pytest.mark.parametrize("name", ["ur5", "tiago"])
def test_batched_gravity_is_pinocchios(name):
    robot = load_robot(name)
    gravity = GravityModel(robot.model, robot.tool_frame_id, np.array([0.01, -0.02, 0.05]))
    rng = np.random.default_rng(5)
    q = robot.sample_configurations(30, rng)
    payload = rng.uniform(0.0, 5.0, 30)
    payload[::3] = 0.0
    with_payload = [gravity.with_payload(m) for m in payload]
    torques = np.array(
        [
            pin.computeGeneralizedGravity(m, m.createData(), qk)
            for m, qk in zip(with_payload, q, strict=True)
        ]
    )
    derivatives = np.array(
        [
            pin.computeGeneralizedGravityDerivatives(m, m.createData(), qk)
            for m, qk in zip(with_payload, q, strict=True)
        ]
    )
    assert _relative(gravity.torques(q, payload), torques) <= 1e-12
    assert _relative(gravity.torque_derivatives(q, payload), derivatives) <= 1e-12
    data = robot.model.createData()
    frame_jacobians = np.array(
        [
            pin.computeFrameJacobian(
                robot.model, data, qk, robot.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
            )[:3]
            for qk in q
        ]
    )
    assert _relative(gravity.tool_jacobians(robot.model, q), frame_jacobians) <= 1e-12


def _map_against_scipy(tool: str):
    """The MAP fit of a simulated Z1 (60 rows), and SciPy's on the same residuals."""
    import scipy.optimize

    from study.calibration import MAP_NOISE_M

    robot = load_robot("z1")
    rng = np.random.default_rng(6)
    model = SerialParameterization(robot, "known", tool, map_scale=1.0)
    q = robot.sample_configurations(60, rng)
    truth = rng.normal(0.0, 5e-4, model.n)
    measured = model.positions(q, truth) + rng.normal(0.0, 5e-5, (60, 3))
    stage, _ = map_stage(model, q, measured)
    sigma = model.map_sigma()
    prior = np.isfinite(sigma)
    at = model.at(q)

    def residual(x):
        fit = (at.positions(x) - measured).ravel() / MAP_NOISE_M
        return np.concatenate([fit, x[prior] / sigma[prior]])

    def jacobian(x):
        fit = at.jacobians(x).reshape(-1, model.n) / MAP_NOISE_M
        return np.vstack([fit, np.eye(model.n)[prior] / sigma[prior, None]])

    reference = scipy.optimize.least_squares(
        residual,
        np.zeros(model.n),
        jacobian,
        x_scale=model.prior_sigma(1e-3, 1e-3),
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=200,
        method="trf",
    )
    return model, q, stage, reference, residual


@pytest.mark.parametrize("tool", ["known", "unknown"])
def test_map_fit_reaches_scipys_optimum(tool):
    """The package's Levenberg-Marquardt and SciPy's trust region stop at the same MAP point.

    The joints' own offsets and the marker have a flat prior, and some directions of them
    the data do not see (the Z1's joint-6 offset: its tool point is on that axis; with
    an unknown marker, the marker against it): the optimum is flat along those, and
    each solver may stop anywhere on it (SciPy's walks 3 mrad along the joint-6 offset,
    ours stays at 3e-10). The cost and the predicted points are the same; a parameter
    under a prior moves with that walk only to second order (Rz·Ry·Rx: 3 mrad · 2 µrad
    on joint 6's rx), a thousandth of its posterior σ.
    """
    model, q, stage, reference, residual = _map_against_scipy(tool)
    assert stage.record["status"] > 0
    cost = 0.5 * float(residual(stage.x) @ residual(stage.x))
    assert cost <= reference.cost * (1 + 1e-10)
    prior = np.isfinite(model.map_sigma())
    posterior = np.sqrt(np.diag(stage.covariance))[prior]
    assert np.max(np.abs(stage.x - reference.x)[prior] / posterior) <= 1e-3
    assert np.max(np.abs(model.positions(q, stage.x) - model.positions(q, reference.x))) <= 1e-9
