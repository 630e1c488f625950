"""study.lsq against scipy.optimize.least_squares: the same cost, the same minimiser."""

import numpy as np
import pytest
import scipy.optimize
from helpers import simulate

from study.calibration import (
    check_identifiable,
    effective_sigma,
    least_squares,
    stacked_jacobian,
)
from study.models import WithOrientation, build_model

#: The two solvers stop on their own tolerances (1e-12 of the cost): their minimisers agree
#: to about 1e-7 of the parameters' prior sigmas; this bound leaves room.
X_TOL_SIGMA = 1e-5
COST_RTOL = 1e-9


def calibration_problem(robot, kind="dh", frame="known", poses=50, outliers=0.1, seed=4):
    """Residuals and Jacobian of a UR5 calibration on its identifiable parameters."""
    measurements, _, _ = simulate(
        robot, f"factory-like:seed={seed}", poses=poses, seed=seed, outlier_fraction=outliers
    )
    model = build_model(robot, measurements, kind, frame, frame)
    q, measured = measurements.q, measurements.positions_m
    if kind == "complete" and frame == "known":
        model = WithOrientation(model, 0.05)
        measured = model.targets(measured, np.tile([1.0, 0.0, 0.0, 0.0], (len(q), 1)))
        measured[:, 3:] = model.positions(q, np.zeros(model.n))[:, 3:]  # orientations as nominal
    jacobian_at_zero = stacked_jacobian(model, q, np.zeros(model.n))
    index = check_identifiable(model, q, "test", jacobian_at_zero).identifiable
    prior = model.prior_sigma(1e-3, np.radians(0.1))
    sigma = effective_sigma(jacobian_at_zero, index, prior)[index]
    x = np.zeros(model.n)

    def residual(xr):
        x[index] = xr
        return (model.positions(q, x) - measured).ravel()

    def jacobian(xr):
        x[index] = xr
        return model.jacobians(q, x)[:, :, index].reshape(-1, len(index))

    return residual, jacobian, sigma


def scipy_solution(residual, jacobian, x0, sigma, loss, f_scale):
    return scipy.optimize.least_squares(
        residual,
        x0,
        jac=jacobian,
        method="trf",
        loss=loss,
        f_scale=f_scale,
        x_scale=sigma,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=200,
    )


@pytest.mark.parametrize(
    "kind, frame, loss",
    [
        ("dh", "known", "linear"),
        ("dh", "known", "soft_l1"),
        ("dh", "known", "huber"),
        ("complete", "unknown", "soft_l1"),
        ("complete", "known", "linear"),  # positions and orientations
    ],
)
def test_same_minimiser_as_scipy(robot, kind, frame, loss):
    residual, jacobian, sigma = calibration_problem(robot, kind, frame)
    f_scale = 1.0 if loss == "linear" else 2e-5
    x0 = np.zeros(len(sigma))
    if loss != "linear":  # as study.identify: the robust fit starts from the linear one
        x0 = least_squares(residual, jacobian, x0, sigma).x
    ours = least_squares(residual, jacobian, x0, sigma, loss, f_scale)
    theirs = scipy_solution(residual, jacobian, x0, sigma, loss, f_scale)
    assert ours.success and theirs.success
    assert ours.cost == pytest.approx(theirs.cost, rel=COST_RTOL)
    assert ours.cost <= theirs.cost * (1 + 1e-12)
    assert np.max(np.abs(ours.x - theirs.x) / sigma) < X_TOL_SIGMA
    np.testing.assert_allclose(ours.fun, residual(ours.x), rtol=0, atol=1e-15)
    # the cost as documented, as SciPy defines it
    rho = {
        "linear": lambda z: z,
        "soft_l1": lambda z: 2 * (np.sqrt(1 + z) - 1),
        "huber": lambda z: np.where(z <= 1, z, 2 * np.sqrt(z) - 1),
    }[loss]
    assert ours.cost == pytest.approx(0.5 * f_scale**2 * np.sum(rho(ours.fun**2 / f_scale**2)))


def test_rosenbrock_from_far():
    def residual(x):
        return np.array([10 * (x[1] - x[0] ** 2), 1 - x[0]])

    def jacobian(x):
        return np.array([[-20 * x[0], 10.0], [-1.0, 0.0]])

    result = least_squares(residual, jacobian, np.array([-1.2, 1.0]))
    assert result.success
    np.testing.assert_allclose(result.x, [1.0, 1.0], atol=1e-9)
    reference = scipy.optimize.least_squares(residual, [-1.2, 1.0], jac=jacobian)
    np.testing.assert_allclose(result.x, reference.x, atol=1e-7)


def test_fewer_residuals_than_parameters():
    result = least_squares(
        lambda x: np.array([x[0] + 2 * x[1] - 1.0]),
        lambda x: np.array([[1.0, 2.0]]),
        np.zeros(2),
    )
    assert result.cost < 1e-24 and result.success


def test_a_step_into_non_finite_residuals_is_refused():
    # the residual is NaN beyond x = 0.5: the first Gauss-Newton step (to 1) lands there
    def residual(x):
        return np.array([np.nan if x[0] > 0.5 else np.sin(x[0]) - np.sin(1.0)])

    result = least_squares(residual, lambda x: np.array([[np.cos(x[0])]]), np.array([0.0]))
    assert result.x[0] <= 0.5 and np.isfinite(result.cost)


def test_limits_and_bad_input():
    def residual(x):
        return np.array([10 * (x[1] - x[0] ** 2), 1 - x[0]])

    def jacobian(x):
        return np.array([[-20 * x[0], 10.0], [-1.0, 0.0]])

    capped = least_squares(residual, jacobian, np.array([-1.2, 1.0]), max_nfev=3)
    assert capped.status == 0 and capped.nfev == 3 and not capped.success
    with pytest.raises(ValueError, match="not finite"):
        least_squares(lambda x: np.array([np.nan]), lambda x: np.ones((1, 1)), np.zeros(1))
    with pytest.raises(ValueError, match="loss 'cauchy'"):
        least_squares(residual, jacobian, np.zeros(2), loss="cauchy")


def test_one_scale_per_residual_is_the_minimiser_of_its_cost():
    """f_scale per residual: ½ Σ c_i² ρ(r_i² / c_i²), against SciPy's BFGS on that cost."""
    t = np.linspace(0.0, 2.0, 40)
    rng = np.random.default_rng(3)
    y = 2.0 * np.exp(-1.5 * t) + rng.normal(0.0, 0.01, t.size)
    y[[5, 17, 30]] += 0.5  # gross errors
    scales = np.where(np.arange(t.size) % 2 == 0, 0.02, 0.2)  # two kinds of residual

    def residual(x):
        return x[0] * np.exp(-x[1] * t) - y

    def jacobian(x):
        e = np.exp(-x[1] * t)
        return np.stack([e, -x[0] * t * e], axis=1)

    def cost(x):
        z = residual(x) ** 2 / scales**2
        return 0.5 * np.sum(scales**2 * 2.0 * (np.sqrt(1.0 + z) - 1.0))

    ours = least_squares(residual, jacobian, np.array([1.0, 1.0]), loss="soft_l1", f_scale=scales)
    reference = scipy.optimize.minimize(cost, np.array([1.0, 1.0]), method="BFGS", tol=1e-14)
    np.testing.assert_allclose(ours.x, reference.x, rtol=1e-6)
    assert ours.cost == pytest.approx(cost(ours.x), rel=1e-12)
    same = least_squares(residual, jacobian, np.array([1.0, 1.0]), loss="soft_l1", f_scale=0.2)
    every = least_squares(
        residual, jacobian, np.array([1.0, 1.0]), loss="soft_l1", f_scale=np.full(t.size, 0.2)
    )
    np.testing.assert_allclose(every.x, same.x, rtol=1e-12)
