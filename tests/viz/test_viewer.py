"""The 3-D scene page: self-contained, deterministic, safe meshes, and a real browser render."""

from __future__ import annotations

import copy
import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import page_commands as commands
from helpers import page_mesh as _mesh
from matplotlib.image import imread
from scipy import ndimage

from study import load_robot
from study.errors import OutputError, RobotError
from study.viz import (
    DEMO_TARGETS_M,
    SceneFrame,
    SceneRobot,
    demo_scene,
    external_urls,
    screenshot,
    write_scene,
)

UR5_TOML = Path(__file__).resolve().parents[2] / "robots" / "ur5.toml"
TOOL_TOL_M = 1e-3  # the demo postures are rounded to 1e-4 rad: their tools land within 0.1 mm
STATIC_URL = re.compile(
    r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//|url\(\s*["']?\s*(?:https?:)?//""", re.I
)
COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')
# Browser render: what counts as "the robot" in the screenshot.
BACKGROUND_TOL = 0.12  # max channel difference (0..1) from the row's background colour
BLACK_MAX = 0.08  # a pixel whose channels are all below this is "black"
OPENING_PX = 5  # a 5 x 5 opening removes the grid's 1-2 px lines, keeps the robot's blobs
MIN_ROBOT_FRACTION = 0.08  # of the central region (the UR5 covers about 20 % of it)
MAX_EMPTY_FRACTION = 0.005  # the same measure on a scene without robot, frames, targets


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


def test_demo_postures_put_the_tool_down_at_the_targets(robot):
    scene = demo_scene(robot)
    for posture, target in zip(scene["postures"], DEMO_TARGETS_M, strict=True):
        pose = robot.tool_pose(posture.q)
        assert np.linalg.norm(pose[:3, 3] - target) < TOOL_TOL_M
        assert pose[:3, 2] @ np.array([0.0, 0.0, -1.0]) > np.cos(np.radians(0.1))


def _ball_centres(positions: np.ndarray, normals: np.ndarray, radius_m: float) -> np.ndarray:
    """Centres of the spheres of ``radius_m`` in a mesh, in the order they are drawn.

    A sphere's vertices sit at ``centre + radius * normal``: stepping back along the
    normal takes all of them to one point (a tube's vertices, at another radius, spread).
    """
    back, centres = positions - radius_m * normals, []
    while len(back):
        near = np.linalg.norm(back - back[0], axis=1) < 1e-4  # float32: ~1e-7 m near 1 m
        if near.sum() >= 20:
            centres.append(back[near].mean(axis=0))
        back = back[~near]
    return np.array(centres)


def test_demo_errors_read_back_from_the_page(robot, tmp_path):
    """The errors drawn (arrow tips) and stated (legend) are the demo's 0.1 mm and 3 mm."""
    scene = demo_scene(robot)
    page = write_scene(tmp_path / "scene.html", robot, **scene).read_text(encoding="utf-8")
    base_in_world = np.asarray(robot.base_in_world)
    world_to_base = np.linalg.inv(base_in_world)

    def in_base(points_world):
        return points_world @ world_to_base[:3, :3].T + world_to_base[:3, 3]

    targets_m = in_base(_ball_centres(*_mesh(page, "/meshcat/targets"), 0.009))
    tips_m = in_base(_ball_centres(*_mesh(page, "/meshcat/errors"), 1.8 * 0.0035))
    float32_m = 1e-6  # the page's vertices are float32: about 1e-7 m near 1 m
    np.testing.assert_allclose(targets_m, DEMO_TARGETS_M, atol=float32_m)
    errors_mm = 1e3 * np.linalg.norm(tips_m - targets_m, axis=1) / scene["magnify"]
    np.testing.assert_allclose(errors_mm, [0.1, 3.0], atol=1e3 * 2 * float32_m / scene["magnify"])
    stated = re.search(r"errors &times;100 \(max ([\d.]+) mm, mean ([\d.]+) mm\)", page)
    assert stated, "the legend states no errors"
    assert float(stated.group(1)) == pytest.approx(errors_mm.max(), abs=0.005)
    assert float(stated.group(2)) == pytest.approx(errors_mm.mean(), abs=0.005)


def test_page_is_self_contained_deterministic_and_names_its_nodes(robot, tmp_path):
    scene = demo_scene(robot)
    first = write_scene(tmp_path / "a.html", robot, **scene).read_bytes()
    second = write_scene(tmp_path / "b.html", robot, **scene).read_bytes()
    assert first == second
    page = first.decode("utf-8")
    assert STATIC_URL.search(page) is None
    assert external_urls(page) == []
    assert "<link" not in page and "@import" not in page
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.html", "b.html"]  # no temporary left
    assert "<title>UR5: targets and position errors</title>" in page
    assert "errors &times;100" in page and "A (compensated)" in page

    decoded = commands(page)
    objects = {c["path"] for c in decoded if c["type"] == "set_object"}
    links = [
        "base_link_0",
        "shoulder_link_0",
        "upper_arm_link_0",
        "forearm_link_0",
        "wrist_1_link_0",
    ]
    for posture in ("A (compensated)", "B"):
        for link in links + ["wrist_2_link_0", "wrist_3_link_0"]:
            assert f"/meshcat/robots/{posture}/visuals/{link}" in objects
    for frame in ("nominal", "calibrated", "true"):
        for part in ("x", "y", "z", "origin"):
            assert f"/meshcat/frames/{frame}/{part}" in objects
    assert {"/meshcat/targets", "/meshcat/errors"} <= objects
    meshes = [c for c in decoded if c["path"] == "/meshcat/robots/B/visuals/forearm_link_0"]
    (geometry,) = meshes[0]["object"]["geometries"]
    assert set(geometry["data"]["attributes"]) == {
        "position",
        "normal",
    }  # normals sent, not the STL's
    normals = np.frombuffer(
        geometry["data"]["attributes"]["normal"]["array"].data, dtype=np.float32
    )
    np.testing.assert_allclose(np.linalg.norm(normals.reshape(-1, 3), axis=1), 1.0, atol=1e-5)


def test_points_magnify_and_a_rewritten_page(robot, tmp_path):
    rng = np.random.default_rng(1)
    points = rng.uniform([0.3, -0.2, 0.0], [0.6, 0.3, 0.3], size=(50, 3))
    path = tmp_path / "scene.html"
    path.write_text("old", encoding="utf-8")
    write_scene(
        path,
        robot,
        [SceneRobot("A", np.zeros(6))],
        targets_m=points[:3],
        reached_m=points[:3] + 1e-4,
        magnify=250,
        points_m=points,
        point_colors=rng.uniform(size=(50, 3)),
        title="a <b> & c",
    )
    page = path.read_text(encoding="utf-8")
    assert "errors &times;250" in page and "50 points" in page
    assert "<title>a &lt;b&gt; &amp; c</title>" in page
    assert "/meshcat/points" in {c["path"] for c in commands(page)}


def test_bad_arguments_are_refused(robot, tmp_path):
    a = SceneRobot("A", np.zeros(6))
    targets = np.zeros((2, 3))
    with pytest.raises(ValueError, match="q must be 6"):
        write_scene(tmp_path / "x.html", robot, [SceneRobot("A", np.zeros(5))])
    with pytest.raises(ValueError, match="needs targets_m"):
        write_scene(tmp_path / "x.html", robot, [a], reached_m=targets)
    with pytest.raises(ValueError, match=r"expected shape \(2, 3\)"):
        write_scene(tmp_path / "x.html", robot, [a], targets_m=targets, reached_m=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="magnify"):
        write_scene(tmp_path / "x.html", robot, [a], targets_m=targets, magnify=0.0)
    with pytest.raises(ValueError, match="pose_in_base"):
        write_scene(tmp_path / "x.html", robot, [a], frames=[SceneFrame("f", np.eye(3), 0xFFFFFF)])
    with pytest.raises(OutputError, match="does not exist"):
        write_scene(tmp_path / "missing" / "x.html", robot, [a])
    assert list(tmp_path.iterdir()) == []


def _robot_with_mesh(tmp_path: Path, filename: str) -> Path:
    """A robot TOML (the UR5's tables) whose URDF's only mesh is ``filename``."""
    urdf = tmp_path / "robot" / "urdf" / "bad.urdf"
    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    urdf.parent.mkdir()
    urdf.write_text(
        '<robot name="bad"><link name="base_link"><visual><geometry>'
        f'<mesh filename="{filename}"/></geometry></visual></link></robot>',
        encoding="utf-8",
    )
    (tmp_path / "x.stl").write_bytes(b"solid x\nendsolid x\n")
    text = UR5_TOML.read_text(encoding="utf-8")
    text = re.sub(r"^urdf = .*$", 'urdf = "robot/urdf/bad.urdf"', text, count=1, flags=re.M)
    toml = tmp_path / "bad.toml"
    toml.write_text(text, encoding="utf-8")
    return toml


@pytest.mark.parametrize(
    "filename",
    [
        "/etc/passwd",
        "file:///etc/passwd",
        "../../x.stl",
        "package://../x.stl",
        "package://meshes/link.stl",
    ],
)
def test_meshes_outside_the_package_are_refused(tmp_path, filename):
    toml = _robot_with_mesh(tmp_path, filename)
    (tmp_path / "robot" / "meshes" / "link.stl").symlink_to(
        tmp_path / "x.stl"
    )  # inside, to outside
    with pytest.raises(RobotError, match="refused"):
        load_robot(toml)


def test_write_scene_embeds_only_approved_meshes(robot, tmp_path):
    toml = _robot_with_mesh(tmp_path / "r", "../../x.stl")
    bad = copy.copy(robot)
    bad.spec = dataclasses.replace(
        robot.spec, urdf_path=toml.parent / "robot" / "urdf" / "bad.urdf"
    )
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(RobotError, match="refused"):
        write_scene(out / "scene.html", bad, [SceneRobot("A", np.zeros(6))])
    assert list(out.iterdir()) == []


def test_screenshot_without_a_browser(tmp_path):
    with pytest.raises(OutputError, match="cannot run"):
        screenshot(tmp_path / "x.html", tmp_path / "x.png", chromium=str(tmp_path / "no-chromium"))


# --- a real browser ----------------------------------------------------------------------
def _page_requests(net_log: Path) -> list[str]:
    """URLs the page asked for (chromium's own update and sign-in requests left out)."""
    log = json.loads(net_log.read_text(encoding="utf-8"))
    start = log["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    return [
        e["params"]["url"]
        for e in log["events"]
        if e["type"] == start
        and "url" in e.get("params", {})
        and e["params"].get("initiator") != "not an origin"
    ]


def _robot_mask(png: Path) -> tuple[np.ndarray, np.ndarray]:
    """(robot pixels, black pixels) of a screenshot, as boolean images."""
    rgb = imread(png)[..., :3].astype(float)
    h, w, _ = rgb.shape
    # meshcat's background is a vertical gradient: each row's colour, from the right edge
    # (clear of the legend at the top left); the top rows sit under the "Open Controls" bar.
    edge = np.median(rgb[:, int(0.9 * w) :], axis=1)
    edge[: int(0.04 * h)] = edge[int(0.04 * h)]
    differs = np.max(np.abs(rgb - edge[:, None, :]), axis=2) > BACKGROUND_TOL
    black = np.max(rgb, axis=2) < BLACK_MAX
    structure = np.ones((OPENING_PX, OPENING_PX), dtype=bool)
    return ndimage.binary_opening(differs & ~black, structure=structure), black


def _centre(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return image[int(0.2 * h) : int(0.85 * h), int(0.3 * w) : int(0.75 * w)]


@pytest.mark.browser  # skipped without chromium, failed under STUDY_REQUIRE_BROWSER=1 (conftest)
def test_chromium_draws_the_robot_offline(robot, tmp_path):
    page = write_scene(tmp_path / "scene.html", robot, **demo_scene(robot))
    png, net_log = (
        screenshot(page, tmp_path / "scene.png", net_log=tmp_path / "net.json"),
        tmp_path / "net.json",
    )
    assert _page_requests(net_log) == []

    robot_px, black = _robot_mask(png)
    centre = _centre(robot_px)
    assert centre.mean() > MIN_ROBOT_FRACTION, f"robot covers {centre.mean():.1%} of the centre"
    assert _centre(black).mean() < 0.01, "black pixels: meshes drawn without normals?"
    rgb = imread(png)[..., :3]
    luminance = rgb[robot_px] @ np.array([0.299, 0.587, 0.114])
    assert luminance.std() > 0.04, "the robot is drawn flat: no shading"

    # Control: the same page and camera with the robot, frames, targets and errors hidden:
    # the measure finds (almost) nothing. And the network check sees the page's requests.
    hide = "".join(
        f'viewer.set_property(["meshcat", "{node}"], "visible", false);'
        for node in ("robots", "frames", "targets", "errors")
    )
    probe = (
        '<img src="http://probe.invalid/x.png" '
        'style="position:fixed;left:0;top:0;width:1px;height:1px">'
    )
    control = tmp_path / "control.html"
    control.write_text(
        page.read_text(encoding="utf-8").replace(
            "</body>", f"<script>{hide}</script>{probe}</body>"
        )
    )
    control_png = screenshot(control, tmp_path / "control.png", net_log=tmp_path / "control.json")
    assert _centre(_robot_mask(control_png)[0]).mean() < MAX_EMPTY_FRACTION
    assert _page_requests(tmp_path / "control.json") == ["http://probe.invalid/x.png"]
