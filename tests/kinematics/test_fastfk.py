"""study.fastfk: the batched tool positions against Pinocchio, on both backends."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from study import ConfigError, DHOffsets, load_robot
from study.kinematics import BatchedFK, batched_fk, batched_tool_positions, parameter_is_angle
from study.kinematics import _fastfk as fastfk
from study.kinematics import _kernel as kernel

POSITION_TOL_M = 1e-9  # against Pinocchio and the NumPy D-H chain
BACKEND_TOL_M = 1e-14  # C against NumPy backend: same operations in the same order
SIGMA_LENGTH_M = 1e-3
SIGMA_ANGLE_RAD = np.deg2rad(0.1)
TOOL_POINT_M = np.array([0.031, -0.047, 0.162])

requires_c = pytest.mark.skipif(
    fastfk.find_compiler() is None, reason="no C compiler: only the NumPy backend can run"
)
BACKENDS = [pytest.param("c", marks=requires_c), "numpy"]


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


def random_offsets(rng: np.random.Generator, n: int) -> np.ndarray:
    """Shape (n, 24): offsets with sigma 1 mm on lengths and 0.1° on angles."""
    sigma = np.where(parameter_is_angle(), SIGMA_ANGLE_RAD, SIGMA_LENGTH_M)
    return rng.normal(0.0, 1.0, size=(n, sigma.size)) * sigma


def tool_in_flange_with(robot, point_m: np.ndarray) -> np.ndarray:
    tool = robot.tool_in_flange.copy()
    tool[:3, 3] = point_m
    return tool


@pytest.mark.parametrize("backend", BACKENDS)
def test_matches_pinocchio(robot, backend):
    rng = np.random.default_rng(11)
    q = robot.sample_configurations(25, rng)
    offsets = random_offsets(rng, 6)
    fk = BatchedFK(robot.dh, q, robot.tool_in_flange[:3, 3], backend=backend)
    assert fk.backend == backend
    got = fk.positions(offsets)
    assert got.shape == (6, 25, 3)
    for p, x in enumerate(offsets):
        expected = robot.tool_position(q, DHOffsets.from_vector(x))
        np.testing.assert_allclose(got[p], expected, rtol=0, atol=POSITION_TOL_M)


@pytest.mark.parametrize("backend", BACKENDS)
def test_tool_point_matches_dh_chain_and_pinocchio(robot, backend):
    rng = np.random.default_rng(12)
    q = robot.sample_configurations(30, rng)
    offsets = random_offsets(rng, 5)
    got = BatchedFK(robot.dh, q, TOOL_POINT_M, backend=backend).positions(offsets)
    expected = batched_tool_positions(robot.dh, q, offsets, TOOL_POINT_M)
    np.testing.assert_allclose(got, expected, rtol=0, atol=POSITION_TOL_M)
    tool = tool_in_flange_with(robot, TOOL_POINT_M)
    for p in (0, 4):
        links = robot.link_transforms(DHOffsets.from_vector(offsets[p]))
        model = robot.model_with_links(links, tool_in_flange=tool)
        np.testing.assert_allclose(
            got[p], robot.tool_position(q, model=model), rtol=0, atol=POSITION_TOL_M
        )


@requires_c
def test_backends_agree(robot):
    rng = np.random.default_rng(13)
    q = robot.sample_configurations(70, rng)  # more than one block of 64 poses
    offsets = random_offsets(rng, 9) * 50.0  # large offsets too
    c = BatchedFK(robot.dh, q, TOOL_POINT_M, backend="c").positions(offsets)
    numpy = BatchedFK(robot.dh, q, TOOL_POINT_M, backend="numpy").positions(offsets)
    np.testing.assert_allclose(c, numpy, rtol=0, atol=BACKEND_TOL_M)


@requires_c
def test_results_do_not_depend_on_threads(robot, monkeypatch):
    rng = np.random.default_rng(14)
    q = robot.sample_configurations(50, rng)
    offsets = random_offsets(rng, 2 * fastfk.MIN_POSITIONS_PER_THREAD // 50 + 7)
    runs = {
        threads: BatchedFK(robot.dh, q, TOOL_POINT_M, threads=threads).positions(offsets)
        for threads in (1, 2, 3)
    }
    np.testing.assert_array_equal(runs[1], runs[2])
    np.testing.assert_array_equal(runs[1], runs[3])
    # Force a split of a small batch, more threads than rows included.
    monkeypatch.setattr(fastfk, "MIN_POSITIONS_PER_THREAD", 1)
    small = offsets[:5]
    reference = BatchedFK(robot.dh, q, TOOL_POINT_M, threads=1).positions(small)
    for threads in (2, 4, 9):
        split = BatchedFK(robot.dh, q, TOOL_POINT_M, threads=threads).positions(small)
        np.testing.assert_array_equal(split, reference)


@pytest.mark.parametrize("backend", BACKENDS)
def test_shapes_and_layouts(robot, backend):
    rng = np.random.default_rng(15)
    q = robot.sample_configurations(4, rng)
    fk = BatchedFK(robot.dh, q, backend=backend)
    offsets = random_offsets(rng, 3)
    reference = fk.positions(offsets)
    assert fk.positions(offsets[1]).shape == (1, 4, 3)
    np.testing.assert_array_equal(fk.positions(offsets[1])[0], reference[1])
    np.testing.assert_array_equal(fk.positions(np.asfortranarray(offsets)), reference)
    np.testing.assert_array_equal(fk.positions(np.repeat(offsets, 2, axis=1)[:, ::2]), reference)
    assert fk.positions(np.zeros((0, 24))).shape == (0, 4, 3)
    assert BatchedFK(robot.dh, np.zeros((0, 6)), backend=backend).positions(offsets).shape == (
        3,
        0,
        3,
    )


def test_zero_offsets_give_nominal_robot(robot):
    rng = np.random.default_rng(16)
    q = robot.sample_configurations(10, rng)
    got = batched_fk(robot.dh, q, robot.tool_in_flange[:3, 3]).positions(np.zeros(24))
    np.testing.assert_allclose(got[0], robot.tool_position(q), rtol=0, atol=POSITION_TOL_M)


def test_bad_arguments_are_refused(robot):
    q = np.zeros((3, 6))
    with pytest.raises(ConfigError, match="q must have shape"):
        BatchedFK(robot.dh, np.zeros((3, 5)))
    with pytest.raises(ConfigError, match="non-finite"):
        BatchedFK(robot.dh, np.full((3, 6), np.nan))
    with pytest.raises(ConfigError, match="tool_point_m"):
        BatchedFK(robot.dh, q, np.zeros(2))
    with pytest.raises(ConfigError, match="threads"):
        BatchedFK(robot.dh, q, threads=0)
    with pytest.raises(ConfigError, match="backend 'fortran' unknown"):
        BatchedFK(robot.dh, q, backend="fortran")
    fk = BatchedFK(robot.dh, q, backend="numpy")
    with pytest.raises(ConfigError, match=r"shape \(P, 24\)"):
        fk.positions(np.zeros((2, 23)))


def test_environment_forces_numpy(robot, monkeypatch):
    monkeypatch.setenv(fastfk.BACKEND_ENV, "numpy")
    assert BatchedFK(robot.dh, np.zeros((2, 6))).backend == "numpy"
    monkeypatch.setenv(fastfk.BACKEND_ENV, "cuda")
    with pytest.raises(ConfigError, match="STUDY_FASTFK_BACKEND"):
        BatchedFK(robot.dh, np.zeros((2, 6)))


def test_fallback_warns_once_without_kernel(robot, monkeypatch):
    monkeypatch.delenv(fastfk.BACKEND_ENV, raising=False)
    monkeypatch.setattr(kernel, "_default_kernel_tried", True)
    monkeypatch.setattr(kernel, "_default_kernel", None)
    monkeypatch.setattr(kernel, "_default_kernel_error", "no C compiler found (test)")
    monkeypatch.setattr(fastfk, "_warned", False)
    q = robot.sample_configurations(3, np.random.default_rng(17))
    with pytest.warns(RuntimeWarning, match="NumPy backend.*no C compiler found"):
        fk = BatchedFK(robot.dh, q)
    assert fk.backend == "numpy"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert BatchedFK(robot.dh, q).backend == "numpy"
    with pytest.raises(ConfigError, match="C backend unavailable"):
        BatchedFK(robot.dh, q, backend="c")


def test_build_without_a_compiler_fails_clearly(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert fastfk.find_compiler() is None
    with pytest.raises(OSError, match="no C compiler"):
        fastfk.build_kernel(tmp_path)
    with pytest.raises(OSError, match="--version failed"):
        fastfk.build_kernel(tmp_path, compiler=["false"])


@requires_c
def test_build_is_cached_and_atomic(tmp_path, robot):
    first = fastfk.build_kernel(tmp_path)
    built = sorted(tmp_path.iterdir())
    assert [path.name for path in built] == [first.path.name]  # no temporary left behind
    stamp = first.path.stat().st_mtime_ns
    second = fastfk.build_kernel(tmp_path)
    assert second.path == first.path and second.path.stat().st_mtime_ns == stamp


@requires_c
def test_builds_agree_bit_for_bit(tmp_path, robot, monkeypatch):
    """The default build (an AVX2 clone where supported) and a plain build round alike."""
    rng = np.random.default_rng(18)
    q = robot.sample_configurations(70, rng)
    offsets = random_offsets(rng, 11)
    fk = BatchedFK(robot.dh, q, TOOL_POINT_M, backend="c")
    reference = fk.positions(offsets)
    monkeypatch.setattr(kernel, "_FLAG_SETS", ((),))
    fk._kernel = fastfk.build_kernel(tmp_path)
    np.testing.assert_array_equal(fk.positions(offsets), reference)
