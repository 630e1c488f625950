"""The vision chain: pinhole camera, homography by DLT, hand-eye calibration, pick loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from study.errors import ConfigError, StudyError, VisionError
from study.vision import (
    CONVEYOR_Z_M,
    CameraSettings,
    Homography,
    PinholeCamera,
    add_pixel_noise,
    calibrate_hand_eye,
    estimate_homography,
    hand_eye_grid,
    homography_report,
    observe,
    pick_loop,
)

PIXEL_TOL = 1e-9  # px: round trips and noise-free fits
POINT_TOL_M = 1e-12  # m: back-projection round trips
HOMOGRAPHY_TOL = 1e-9  # absolute, on entries of H normalised to H[2, 2] = 1 (entries up to ~1.5e3)
SIGMA_PX = 0.1
RMS_REL_TOL = 0.1  # a 20 x 20 grid has 792 residual dof: the RMS scatters by ~2.5 %
POINT_A_M = (0.5155, 0.0, CONVEYOR_Z_M)
POINT_B_M = (0.4323, 0.2567, CONVEYOR_Z_M)
CENTER_XY_M = (0.47, 0.13)
GRID_SIZE_M = 0.3
RAYLEIGH_MEAN = math.sqrt(math.pi / 2)  # mean of |(n1, n2)| for n1, n2 ~ N(0, 1)


def identity(points: np.ndarray) -> np.ndarray:
    return points


@pytest.fixture(scope="module")
def camera() -> PinholeCamera:
    return PinholeCamera.looking_down()


def make_tilted_camera() -> PinholeCamera:
    """A camera tilted 20 deg about x and 10 deg about y, so that H has a perspective row."""
    down = PinholeCamera.looking_down()
    a, b = math.radians(20.0), math.radians(10.0)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    pose = np.array(down.camera_in_base)
    pose[:3, :3] = pose[:3, :3] @ rx @ ry
    pose[:3, 3] += [0.1, -0.25, 0.0]
    return PinholeCamera(1100.0, 1150.0, 630.0, 500.0, 1280, 1024, pose)


@pytest.fixture(scope="module")
def tilted_camera() -> PinholeCamera:
    return make_tilted_camera()


def on_plane(xy: np.ndarray, z: float = CONVEYOR_Z_M) -> np.ndarray:
    return np.column_stack([xy, np.full(len(xy), z)])


def hand_built_homography(camera: PinholeCamera, plane_z_m: float) -> np.ndarray:
    """H = K [r1 r2 (z r3 + t)] from the camera's intrinsics and pose, normalised H[2, 2] = 1."""
    base_in_camera = np.linalg.inv(camera.camera_in_base)
    rotation, translation = base_in_camera[:3, :3], base_in_camera[:3, 3]
    K = np.array([[camera.fx_px, 0, camera.cx_px], [0, camera.fy_px, camera.cy_px], [0, 0, 1]])
    matrix = K @ np.column_stack(
        [rotation[:, 0], rotation[:, 1], plane_z_m * rotation[:, 2] + translation]
    )
    return matrix / matrix[2, 2]


def objects_on_conveyor(rng: np.random.Generator, m: int = 400) -> np.ndarray:
    """(m, 3) objects drawn uniformly inside the hand-eye grid's square, m."""
    half = GRID_SIZE_M / 2 * 0.8
    low, high = np.subtract(CENTER_XY_M, half), np.add(CENTER_XY_M, half)
    return on_plane(rng.uniform(low, high, size=(m, 2)))


def kinematic_like_error(constant_mm=0.0, linear_mm=0.0, curved_mm=0.0, z_mm=0.0):
    """A smooth position-dependent tool position error: constant + linear + curved + z parts."""

    def believed_to_actual(points: np.ndarray) -> np.ndarray:
        xh = (points[:, 0] - CENTER_XY_M[0]) / (GRID_SIZE_M / 2)
        yh = (points[:, 1] - CENTER_XY_M[1]) / (GRID_SIZE_M / 2)
        error_mm = np.column_stack(
            [
                0.8 * constant_mm
                + linear_mm * (0.6 * xh - 0.3 * yh)
                + curved_mm * np.sin(np.pi * xh / 2) * np.cos(np.pi * yh / 2),
                -0.6 * constant_mm + linear_mm * (0.2 * xh + 0.5 * yh) + curved_mm * xh * yh,
                z_mm * xh * yh,
            ]
        )
        return points + error_mm * 1e-3

    return believed_to_actual


def calibrate_and_pick(camera, error, seed=7, sigma_px=SIGMA_PX):
    rng = np.random.default_rng(seed)
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=5)
    homography = calibrate_hand_eye(camera, error, grid, CONVEYOR_Z_M, rng, sigma_px)
    objects = objects_on_conveyor(np.random.default_rng(seed + 1))
    result = pick_loop(camera, homography, objects, error, rng, sigma_px)
    raw_mm = np.linalg.norm(error(objects) - objects, axis=1) * 1e3
    return homography, result, raw_mm


# --- the camera ----------------------------------------------------------------------


def test_default_camera_sees_points_a_and_b_and_centre(camera):
    pixels = camera.project(np.array([POINT_A_M, POINT_B_M, (*CENTER_XY_M, CONVEYOR_Z_M)]))
    assert np.all((pixels >= 0) & (pixels < [1280, 1024]))
    np.testing.assert_allclose(pixels[2], [640.0, 512.0], atol=PIXEL_TOL)
    assert camera.ground_sample_m(CONVEYOR_Z_M) == pytest.approx(0.9 / 1200.0, rel=1e-12)


def test_projection_follows_the_pinhole_formula(camera):
    dx, dy = 0.03, -0.02
    pixel = camera.project(np.array([[CENTER_XY_M[0] + dx, CENTER_XY_M[1] + dy, CONVEYOR_Z_M]]))[0]
    # {V}'s x is {O}'s x and its y is {O}'s -y; depth 0.9 m.
    np.testing.assert_allclose(
        pixel, [640 + 1200 * dx / 0.9, 512 - 1200 * dy / 0.9], atol=PIXEL_TOL
    )


@settings(max_examples=50, deadline=None, database=None)
@given(
    u=st.floats(1.0, 1279.0),  # a pixel on the border may come back a rounding error outside
    v=st.floats(1.0, 1023.0),
    z=st.floats(0.0, 0.5),
)
def test_back_projection_then_projection_round_trip(u, v, z):
    for camera in (PinholeCamera.looking_down(), make_tilted_camera()):
        point = camera.back_project_to_plane(np.array([[u, v]]), z)
        assert point[0, 2] == pytest.approx(z, abs=POINT_TOL_M)
        np.testing.assert_allclose(camera.project(point), [[u, v]], atol=PIXEL_TOL)


def test_projection_then_back_projection_round_trip(camera, tilted_camera):
    rng = np.random.default_rng(0)
    for cam in (camera, tilted_camera):
        pixels = rng.uniform([50, 50], [1200, 950], size=(200, 2))
        points = cam.back_project_to_plane(pixels, CONVEYOR_Z_M)
        again = cam.back_project_to_plane(cam.project(points), CONVEYOR_Z_M)
        np.testing.assert_allclose(again, points, atol=POINT_TOL_M)


def test_point_behind_the_camera_is_refused_by_index(camera):
    points = on_plane(np.array([CENTER_XY_M, CENTER_XY_M]))
    points[1, 2] = CONVEYOR_Z_M + 1.0  # 0.1 m above the camera
    with pytest.raises(VisionError, match=r"point 1 .* behind the camera") as info:
        camera.project(points)
    assert isinstance(info.value, StudyError)


def test_point_outside_the_image_is_refused_with_its_pixel(camera):
    points = on_plane(np.array([CENTER_XY_M, (CENTER_XY_M[0] + 0.6, CENTER_XY_M[1])]))
    with pytest.raises(
        VisionError, match=r"point 1 .* pixel \(1440\.0, 512\.0\) px, outside the 1280x1024"
    ):
        camera.project(points)


def test_camera_pose_must_be_rigid():
    pose = np.eye(4)
    pose[0, 0] = 1.01
    with pytest.raises(VisionError, match="not a rigid pose"):
        PinholeCamera(1200.0, 1200.0, 640.0, 512.0, 1280, 1024, pose)


def test_ray_that_misses_the_plane_is_refused(camera):
    with pytest.raises(VisionError, match="pixel 0 .* does not meet the plane"):
        camera.back_project_to_plane(np.array([[640.0, 512.0]]), CONVEYOR_Z_M + 2.0)


def test_pixel_noise_is_seeded_and_has_its_sigma(camera):
    pixels = np.full((20000, 2), 600.0)
    a = add_pixel_noise(pixels, np.random.default_rng(3), SIGMA_PX)
    b = add_pixel_noise(pixels, np.random.default_rng(3), SIGMA_PX)
    np.testing.assert_array_equal(a, b)
    assert np.std(a - pixels) == pytest.approx(SIGMA_PX, rel=0.03)
    np.testing.assert_array_equal(add_pixel_noise(pixels, np.random.default_rng(3), 0.0), pixels)
    with pytest.raises(VisionError, match="sigma_px"):
        add_pixel_noise(pixels, np.random.default_rng(3), -0.1)


# --- the homography ------------------------------------------------------------------


def test_camera_homography_is_the_hand_built_one(camera, tilted_camera):
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=5)
    for cam in (camera, tilted_camera):
        expected = hand_built_homography(cam, CONVEYOR_Z_M)
        exact = cam.plane_homography(CONVEYOR_Z_M)
        np.testing.assert_allclose(exact.matrix, expected, atol=HOMOGRAPHY_TOL)
        np.testing.assert_allclose(
            exact.to_image(grid), cam.project(on_plane(grid)), atol=PIXEL_TOL
        )


@pytest.mark.parametrize("which", ["down", "tilted"])
def test_dlt_recovers_the_hand_built_homography_without_noise(camera, tilted_camera, which):
    cam = camera if which == "down" else tilted_camera
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=5)
    fitted = estimate_homography(grid, cam.project(on_plane(grid)))
    expected = hand_built_homography(cam, CONVEYOR_Z_M)
    assert fitted.matrix[2, 2] == 1.0
    np.testing.assert_allclose(fitted.matrix, expected, atol=HOMOGRAPHY_TOL)
    assert fitted.rms_px < PIXEL_TOL
    assert fitted.n_points == 25
    np.testing.assert_allclose(fitted.to_plane(fitted.to_image(grid)), grid, atol=POINT_TOL_M)


def test_four_points_give_an_exact_fit(tilted_camera):
    square = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=2)
    fitted = estimate_homography(square, tilted_camera.project(on_plane(square)))
    np.testing.assert_allclose(
        fitted.matrix, hand_built_homography(tilted_camera, CONVEYOR_Z_M), atol=HOMOGRAPHY_TOL
    )


@pytest.mark.parametrize("which", ["down", "tilted"])
def test_dlt_with_noise_has_a_reprojection_rms_near_sigma(camera, tilted_camera, which):
    cam = camera if which == "down" else tilted_camera
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=20)
    pixels = observe(cam, on_plane(grid), np.random.default_rng(11), SIGMA_PX)
    fitted = estimate_homography(grid, pixels)
    k = len(grid)
    expected_rms = SIGMA_PX * math.sqrt((2 * k - 8) / (2 * k))  # 8 parameters fitted
    assert fitted.rms_px == pytest.approx(expected_rms, rel=RMS_REL_TOL)
    # The fitted H is close to the true one: its pixels agree to a fraction of sigma.
    exact = cam.project(on_plane(grid))
    assert np.sqrt(np.mean((fitted.to_image(grid) - exact) ** 2)) < 0.3 * SIGMA_PX
    np.testing.assert_allclose(fitted.residuals_px, fitted.to_image(grid) - pixels, atol=PIXEL_TOL)


def test_refinement_is_no_worse_than_the_noisy_truth(camera):
    """Least squares minimises the reprojection error: the true H cannot beat it."""
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=5)
    pixels = observe(camera, on_plane(grid), np.random.default_rng(12), 1.0)
    fitted = estimate_homography(grid, pixels)
    truth_rms = np.sqrt(
        np.mean((camera.plane_homography(CONVEYOR_Z_M).to_image(grid) - pixels) ** 2)
    )
    assert fitted.rms_px <= truth_rms


def test_fewer_than_four_correspondences_are_refused():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(VisionError, match="at least 4 correspondences, found 3"):
        estimate_homography(xy, xy * 100)


def test_collinear_points_are_refused():
    xy = np.column_stack([np.linspace(0.3, 0.6, 6), np.linspace(0.0, 0.2, 6)])
    pixels = np.column_stack(
        [np.arange(6.0) * 50, np.arange(6.0) * 7 + np.array([0, 1, 0, 1, 0, 1])]
    )
    with pytest.raises(VisionError, match="plane_xy_m: the 6 points are .near-.collinear"):
        estimate_homography(xy, pixels)


def test_three_of_four_collinear_is_refused():
    xy = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.1, 0.1]])
    with pytest.raises(VisionError, match="do not fix a homography"):
        estimate_homography(xy, xy * 1000 + 10)


def test_mismatched_correspondences_are_refused():
    with pytest.raises(VisionError, match="plane_xy_m has 5 points but pixels has 4"):
        estimate_homography(np.zeros((5, 2)), np.zeros((4, 2)))
    with pytest.raises(VisionError, match=r"pixels: expected shape \(N, 2\)"):
        estimate_homography(np.zeros((5, 2)), np.zeros((5, 3)))


def test_homography_cross_checks_with_opencv(tilted_camera):
    cv2 = pytest.importorskip("cv2")
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=6)
    pixels = observe(tilted_camera, on_plane(grid), np.random.default_rng(13), SIGMA_PX)
    ours = estimate_homography(grid, pixels)
    theirs, _ = cv2.findHomography(grid, pixels, 0)
    theirs = Homography(theirs / theirs[2, 2], 0.0, 0.0, 0)
    assert np.max(np.abs(ours.to_image(grid) - theirs.to_image(grid))) < 0.05 * SIGMA_PX


# --- hand-eye calibration and the pick loop ------------------------------------------


def test_hand_eye_grid_is_centred_and_square():
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=5)
    assert grid.shape == (25, 2)
    np.testing.assert_allclose(grid.mean(axis=0), CENTER_XY_M, atol=1e-15)
    np.testing.assert_allclose(np.ptp(grid, axis=0), [GRID_SIZE_M, GRID_SIZE_M], atol=1e-15)
    with pytest.raises(VisionError, match="k must be an integer >= 2"):
        hand_eye_grid(CENTER_XY_M, GRID_SIZE_M, k=1)


def test_pick_loop_of_a_known_robot_is_at_the_noise_floor(camera):
    homography, result, _ = calibrate_and_pick(camera, identity)
    noise_floor_mm = SIGMA_PX * camera.ground_sample_m(CONVEYOR_Z_M) * 1e3  # 0.075 mm per axis
    assert noise_floor_mm == pytest.approx(0.075)
    # The object's own pixel noise alone gives a mean miss of RAYLEIGH_MEAN * floor; the
    # fitted H adds a little (25 points, 8 parameters).
    assert (
        0.8 * RAYLEIGH_MEAN * noise_floor_mm < result.mean_mm < 1.5 * RAYLEIGH_MEAN * noise_floor_mm
    )
    assert result.max_mm < 5 * noise_floor_mm
    assert homography.rms_px == pytest.approx(SIGMA_PX, rel=0.35)
    np.testing.assert_array_equal(result.commands[:, 2], CONVEYOR_Z_M)
    np.testing.assert_array_equal(result.reached, result.commands)
    assert result.error_mm.shape == (400,)


def test_pick_loop_without_noise_is_exact_for_a_known_robot(camera):
    _, result, _ = calibrate_and_pick(camera, identity, sigma_px=0.0)
    assert result.max_mm < 1e-9


def test_an_affine_kinematic_error_is_absorbed_completely(camera):
    error = kinematic_like_error(constant_mm=1.5, linear_mm=1.0)
    homography, result, raw_mm = calibrate_and_pick(camera, error, sigma_px=0.0)
    assert raw_mm.mean() > 1.0
    assert result.max_mm < 1e-6
    assert homography.rms_px < 1e-6
    report = homography_report(
        homography, camera, hand_eye_grid(CENTER_XY_M, GRID_SIZE_M), CONVEYOR_Z_M
    )
    assert report["back_projection_rms_mm"] > 1.0  # H has taken the error in


def test_a_curved_kinematic_error_is_absorbed_only_partially(camera):
    """The paper's claim: H absorbs the kinematic error only in part.

    Measured (seed 7, 5 x 5 grid, 0.1 px): a smooth error of mean 1.80 mm (max 3.7 mm)
    over the objects leaves a mean pick error of 0.63 mm (max 1.28 mm), seven times the
    noise floor's 0.09 mm: the constant and linear parts vanish, the curved part and the
    z part stay (see docs/vision.md).
    """
    error = kinematic_like_error(constant_mm=1.5, linear_mm=1.0, curved_mm=2.0, z_mm=0.3)
    homography, result, raw_mm = calibrate_and_pick(camera, error)
    _, floor, _ = calibrate_and_pick(camera, identity)
    assert 1.5 < raw_mm.mean() < 2.5 and raw_mm.max() < 4.0
    assert result.mean_mm > 4 * floor.mean_mm
    assert result.mean_mm < 0.5 * raw_mm.mean()
    assert homography.rms_px > 5 * SIGMA_PX  # the fit shows it: H cannot follow a curved error


def test_an_error_along_z_is_not_absorbed(camera):
    """The camera looks along z: a height error is (almost) invisible to it and stays whole."""
    error = kinematic_like_error(z_mm=1.0)
    _, result, raw_mm = calibrate_and_pick(camera, error, sigma_px=0.0)
    assert result.mean_mm == pytest.approx(raw_mm.mean(), rel=0.15)


def test_homography_report_names_its_figures(camera):
    error = kinematic_like_error(constant_mm=1.0)
    homography, _, _ = calibrate_and_pick(camera, error, sigma_px=0.0)
    report = homography_report(
        homography, camera, hand_eye_grid(CENTER_XY_M, GRID_SIZE_M), CONVEYOR_Z_M
    )
    assert set(report) == {
        "reprojection_rms_px",
        "reprojection_max_px",
        "n_points",
        "back_projection_rms_mm",
        "back_projection_max_mm",
        "n_checked",
    }
    assert report["back_projection_rms_mm"] == pytest.approx(
        1.0, abs=1e-6
    )  # the 1 mm offset, absorbed


def test_a_point_map_of_the_wrong_shape_is_refused(camera):
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M)
    with pytest.raises(VisionError, match=r"believed_to_actual returned shape \(25, 2\)"):
        calibrate_hand_eye(
            camera, lambda p: p[:, :2], grid, CONVEYOR_Z_M, np.random.default_rng(0), SIGMA_PX
        )


def test_pick_loop_needs_the_plane_height(camera):
    grid = hand_eye_grid(CENTER_XY_M, GRID_SIZE_M)
    homography = estimate_homography(grid, camera.project(on_plane(grid)))
    with pytest.raises(VisionError, match="give plane_z_m"):
        pick_loop(camera, homography, on_plane(grid), identity, np.random.default_rng(0), SIGMA_PX)
    result = pick_loop(
        camera,
        homography,
        on_plane(grid),
        identity,
        np.random.default_rng(0),
        0.0,
        plane_z_m=CONVEYOR_Z_M,
    )
    assert result.max_mm < 1e-9


# --- the [camera] settings -----------------------------------------------------------


def test_default_settings_build_the_default_camera():
    settings = CameraSettings.from_dict({})
    assert settings == CameraSettings()
    built, default = settings.build_camera(), PinholeCamera.looking_down()
    np.testing.assert_array_equal(built.camera_in_base, default.camera_in_base)
    np.testing.assert_array_equal(built.intrinsics, default.intrinsics)
    assert settings.grid_xy_m().shape == (25, 2)
    built.project(on_plane(settings.grid_xy_m()))  # the grid is in view


def test_settings_read_values():
    settings = CameraSettings.from_dict(
        {"width_px": 640, "focal_px": 600, "center_xy_m": [0.5, 0.1], "sigma_px": 0}
    )
    assert settings.focal_px == 600.0 and isinstance(settings.focal_px, float)
    assert settings.center_xy_m == (0.5, 0.1)
    assert settings.build_camera().cx_px == 320.0


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"focal": 1000.0}, r"unknown key 'focal'; did you mean 'focal_px'\?"),
        ({"zzz": 1}, r"unknown key 'zzz'; valid keys"),
        ({"width_px": 1280.5}, r"key 'width_px' must be an integer"),
        ({"grid": True}, r"key 'grid' must be an integer"),
        ({"focal_px": "1200"}, r"key 'focal_px' must be a number"),
        ({"height_above_plane_m": 0.0}, r"key 'height_above_plane_m' must be positive"),
        ({"grid_size_m": -0.1}, r"key 'grid_size_m' must be positive"),
        ({"sigma_px": -0.1}, r"key 'sigma_px' must be >= 0"),
        ({"grid": 1}, r"key 'grid' must be an integer >= 2"),
        ({"focal_px": float("nan")}, r"key 'focal_px' must be finite"),
        ({"center_xy_m": [0.5]}, r"key 'center_xy_m' must be a list of 2 numbers"),
        ({"grid_size_m": 0.8}, r"key 'grid_size_m' = 0.8 m does not fit"),
    ],
)
def test_settings_refuse_bad_values_in_one_line(table, message):
    with pytest.raises(ConfigError, match=message) as info:
        CameraSettings.from_dict(table)
    assert "\n" not in str(info.value)
