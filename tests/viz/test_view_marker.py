"""``study view`` of a calibration with a fitted marker: the marker is a marker, not an error.

A calibration with ``--tool-point unknown`` fits the measured point on the tool (here
88 mm from the tool frame's origin). The scene must draw it on the tool, to scale, and
its arrows (the correction compensation makes) must not hold that offset: drawn as an
error, it was 100 times the marker, metres long.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import page_commands, page_mesh, run_cli

MARKER_MM = (30.0, -20.0, 80.0)
NOISE_MM = 0.02
MAGNIFY = 100.0
ERROR_BALL_M = 1.8 * 0.0035  # the arrows' end balls (study.viz._meshes.arrows)
TARGET_BALL_M = 0.009
#: The truth's D-H offsets are drawn with σ 1 mm and 0.1° (study.simulation): on a 1 m
#: arm a correction is a few mm. Ten of those is still well below the 88 mm marker.
CORRECTION_BOUND_MM = 10 * (1.0 + 1000 * np.radians(0.1))


@pytest.fixture(scope="module")
def marker_view(tmp_path_factory):
    folder = tmp_path_factory.mktemp("view")
    run_cli(["simulate", "--robot", "ur5", "--poses", "40", "--noise-mm", str(NOISE_MM),
             "--marker-mm", ",".join(f"{v:g}" for v in MARKER_MM), "--seed", "3",
             "--out", "m.csv"], folder, check=True)  # fmt: skip
    run_cli(["calibrate", "--robot", "ur5", "--measurements", "m.csv", "--tool-point", "unknown",
             "--model", "dh", "--method", "lm", "--cv", "0", "--quiet", "--out", "cal"],
            folder, check=True)  # fmt: skip
    run_cli(["view", "--calibration", "cal"], folder, check=True)
    return folder / "cal"


def _centres(positions: np.ndarray, normals: np.ndarray, radius_m: float) -> np.ndarray:
    """Centres of the balls of ``radius_m`` in a mesh (a tube's vertices spread out)."""
    back, centres = positions - radius_m * normals, []
    while len(back):
        near = np.linalg.norm(back - back[0], axis=1) < 1e-4
        if near.sum() >= 20:
            centres.append(back[near].mean(axis=0))
        back = back[~near]
    return np.array(centres)


def test_the_fitted_marker_is_drawn_on_the_tool_not_as_an_error(marker_view):
    page = (marker_view / "scene.html").read_text(encoding="utf-8")
    tool = [c for c in page_commands(page) if c["path"].startswith("/meshcat/errors")]
    if tool:  # arrows, if any, are corrections of a few mm, not the 88 mm marker
        targets = _centres(*page_mesh(page, "/meshcat/targets"), TARGET_BALL_M)
        tips = _centres(*page_mesh(page, "/meshcat/errors"), ERROR_BALL_M)
        drawn_mm = 1e3 * np.linalg.norm(tips - targets, axis=1) / MAGNIFY
        assert drawn_mm.max() < CORRECTION_BOUND_MM, drawn_mm

    # each marker: a ball on the tool, about |marker| from the nominal tool frame's origin
    paths = {c["path"] for c in page_commands(page) if c["type"] == "set_object"}
    assert {"/meshcat/markers/A marker", "/meshcat/markers/B marker"} <= paths
    for name in "AB":
        positions, normals = page_mesh(page, f"/meshcat/markers/{name} marker")
        (ball,) = _centres(positions, normals, 0.006)
        origin = _frame_origin(page, f"/meshcat/frames/{name} nominal")
        offset_mm = 1e3 * np.linalg.norm(ball - origin)
        assert abs(offset_mm - np.linalg.norm(MARKER_MM)) < CORRECTION_BOUND_MM, offset_mm

    legend = re.search(r'<div id="study-legend">(.*?)</div>\n', page, re.S).group(1)
    assert "fitted marker, " in legend and "(to scale)" in legend
    assert "errors &times;" not in legend  # nothing measured at the targets: no "errors"


def _frame_origin(page: str, path: str) -> np.ndarray:
    """The world position of a node from its set_transform (a column-major 4 x 4)."""
    (command,) = [
        c for c in page_commands(page) if c["type"] == "set_transform" and c["path"] == path
    ]
    matrix = np.asarray(command["matrix"], dtype=float).reshape(4, 4).T
    return matrix[:3, 3]
