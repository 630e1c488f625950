"""The study with ``[plan]``: config validation, the planning section, the ellipsoids in the scene."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import page_mesh as _mesh

from study.calibration import CHI2_95_3DOF
from study.errors import ConfigError
from study.experiment import PlanSection, Study, load_config
from study.export import study_markdown
from study.kinematics import FeasibilityChecker, load_robot
from study.viz import demo_scene, write_scene


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('[plan]\ncriterion = "best"\n', "key 'criterion': expected one of targets, d-optimal"),
        ("[plan]\ncandidates = 0\n", "key 'candidates': expected a value > 0"),
        ("[plan]\nenabled = 1\n", "key 'enabled': expected bool"),
        ("[plan]\ncandidate = 10\n", "did you mean 'candidates'?"),
        ("[plan]\ncandidates = 20\n", "[plan]: key 'candidates': 20 candidates cannot give the 50"),
    ],
)
def test_plan_section_is_validated(tmp_path, text, expected):
    path = tmp_path / "study.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert expected in str(info.value) and str(path) in str(info.value)
    assert "\n" not in str(info.value)


def test_paper_config_plans():
    assert load_config().plan == PlanSection(enabled=True, criterion="targets", candidates=5000)


def small(enabled: bool):
    config = load_config()
    return dataclasses.replace(
        config,
        device=dataclasses.replace(config.device, poses=20),
        ga=dataclasses.replace(config.ga, generations=20, population=40),
        calibration=dataclasses.replace(config.calibration, compare_models=[], method="lm"),
        experiment=dataclasses.replace(config.experiment, workspace_poses=50, scene=False),
        plan=PlanSection(enabled=enabled, candidates=400),
        camera=None,
    )


@pytest.fixture(scope="module")
def planned_run():
    study = Study(small(True), progress=False)
    report, artefacts = study.run()
    return study, report, artefacts


def test_planned_study_measures_the_plan_and_reports_both(planned_run):
    study, report, artefacts = planned_run
    q = artefacts["measured"].q
    assert np.array_equal(q, study.plan.q)
    assert FeasibilityChecker(study.robot).feasible(q).all()
    planning = report["planning"]
    assert planning["poses"] == 20 and planning["candidates"] == 400
    for label in ("planned", "random"):
        assert set(planning[label]["static_error_mm"]) == {"A", "B"}
        assert all(v > 0 for v in planning[label]["predicted_sigma_mm"].values())
    budget = report["error_budget"]
    assert budget["predicted_sigma_mm"] == planning["planned"]["predicted_sigma_mm"]
    first = planning["first_order"]["methods"]
    assert first["ga"]["targets_mm"] < first["random"]["targets_mm"]
    text = study_markdown(report)
    assert "## Planned poses (20 of 400 feasible candidates" in text
    assert "(σ " in text


def test_random_study_has_no_planning_and_feasible_poses():
    study = Study(small(False), progress=False)
    report, artefacts = study.run()
    assert report["planning"] is None and study.plan is None
    assert FeasibilityChecker(study.robot).feasible(artefacts["measured"].q).all()
    assert "Planned poses" not in study_markdown(report)


def test_scene_draws_the_95_percent_ellipsoids(tmp_path):
    robot = load_robot("ur5")
    scene = demo_scene(robot)
    rng = np.random.default_rng(0)
    root = rng.normal(0, 1e-5, (len(scene["targets_m"]), 3, 3))
    covariance = root @ np.swapaxes(root, 1, 2)
    page = write_scene(
        tmp_path / "s.html", robot, **scene, covariances_m2=covariance, ellipsoid_magnify=1000.0
    ).read_text(encoding="utf-8")
    assert "95% ellipsoids &times;1000" in page
    positions, _ = _mesh(page, "/meshcat/ellipsoids")
    world_to_base = np.linalg.inv(np.asarray(robot.base_in_world))
    points = positions @ world_to_base[:3, :3].T + world_to_base[:3, 3]
    per = len(points) // len(covariance)
    for k, (c, target) in enumerate(zip(covariance, scene["targets_m"], strict=True)):
        e = (points[k * per : (k + 1) * per] - target) / 1000.0
        d2 = np.einsum("ni,ij,nj->n", e, np.linalg.inv(c), e)
        assert np.allclose(d2, CHI2_95_3DOF, rtol=1e-2)  # float32 vertices
    with pytest.raises(ValueError, match="covariances_m2"):
        write_scene(tmp_path / "t.html", robot, **scene, covariances_m2=covariance[:1])
