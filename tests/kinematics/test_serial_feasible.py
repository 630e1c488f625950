"""Feasibility of serial arms from their URDF: joint limits, and self-collision (SRDF or generated pairs).

The checker places the collision meshes with the reduced model (the locked joints held);
checked here against Pinocchio and coal on the full URDF's models, reduced by
``pin.buildReducedModel`` with the geometry, the same SRDF pairs removed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from study.errors import ConfigError
from study.kinematics import FeasibilityChecker, load_robot, sample_feasible, srdf_path


@pytest.fixture(scope="module")
def z1():
    return load_robot("z1")


def _full_reduced_collisions(robot, q: np.ndarray) -> np.ndarray:
    """Self-collision of q (N, 6) by the full URDF's model and geometry, reduced by Pinocchio."""
    dirs = [str(p) for p in robot.spec.package_dirs]
    full = pin.buildModelFromUrdf(str(robot.spec.urdf_path))
    geom = pin.buildGeomFromUrdf(full, str(robot.spec.urdf_path), pin.COLLISION, package_dirs=dirs)
    lock = [i for i in range(1, full.njoints) if full.names[i] not in robot.joint_names]
    model, (geom,) = pin.buildReducedModel(full, [geom], lock, pin.neutral(full))
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(model, geom, str(srdf_path(robot)))
    data, gdata = model.createData(), geom.createData()
    out = []
    for qi in q:
        pin.updateGeometryPlacements(model, data, geom, gdata, qi)
        out.append(pin.computeCollisions(geom, gdata, True))
    return np.array(out)


def test_z1_self_collision_is_the_full_urdf_reduced(z1):
    checker = FeasibilityChecker(z1)
    assert checker.self_collision and "z1.srdf" in checker.description
    q = z1.sample_configurations(400, np.random.default_rng(3))
    collide = _full_reduced_collisions(z1, q)
    assert 0.01 < collide.mean() < 0.5  # some draws collide, most do not: the test can fail
    assert np.array_equal(checker.feasible(q), ~collide)


def test_limits_and_shape(z1):
    checker = FeasibilityChecker(z1)
    inside = np.array([[0.0, 1.5, -1.0, 0.0, 0.0, 0.0]])
    outside = inside.copy()
    outside[0, 2] = 0.5  # joint3 is in [-2.88, 0]
    assert checker.feasible(np.vstack([inside, outside])).tolist() == [True, False]
    with pytest.raises(ConfigError, match=r"expected shape \(N, 6\)"):
        checker.feasible(np.zeros((2, 8)))


def test_tiago_without_srdf_generates_its_disabled_pairs():
    tiago = load_robot("tiago")
    checker = FeasibilityChecker(tiago)
    assert checker.self_collision and checker.plane is None  # tiago.toml has no [workcell]
    assert "no SRDF" in checker.description and "adjacent links" in checker.description
    geometry = checker.geometry
    joint = [g.parentJoint for g in geometry.geometryObjects]
    for pair in geometry.collisionPairs:  # no pair of one joint or of a joint and its parent
        a, b = joint[pair.first], joint[pair.second]
        assert a != b and tiago.model.parents[a] != b and tiago.model.parents[b] != a
    neutral = np.zeros((1, 8))
    assert checker.feasible(neutral).tolist() == [True]  # resting contacts are disabled
    q = tiago.sample_configurations(400, np.random.default_rng(0))
    ok = checker.feasible(q)
    assert 0.02 < 1 - ok.mean() < 0.2  # the hand into the torso or the base: about 9 %
    # a colliding draw really brings two links into contact: their distance is zero or less
    bad = q[np.flatnonzero(~ok)[0]]
    data, gdata = tiago.model.createData(), geometry.createData()
    pin.forwardKinematics(tiago.model, data, bad)
    pin.updateGeometryPlacements(tiago.model, data, geometry, gdata)
    pin.computeDistances(geometry, gdata)
    assert min(r.min_distance for r in gdata.distanceResults) <= 0.0
    sampled = sample_feasible(tiago, 50, np.random.default_rng(0), checker)
    assert sampled.shape == (50, 8) and checker.feasible(sampled).all()
    sighted = FeasibilityChecker(tiago, tracker_m=(2.0, 0.0, 1.0))  # any arm with meshes
    assert "line of sight" in sighted.description
    assert np.isfinite(sighted.check(sampled[:5]).incidence_deg).all()


def test_sample_feasible_on_z1_same_seed_same_poses(z1):
    checker = FeasibilityChecker(z1)
    a = sample_feasible(z1, 30, np.random.default_rng(1), checker)
    b = sample_feasible(z1, 30, np.random.default_rng(1), checker)
    assert a.shape == (30, 6) and np.array_equal(a, b) and checker.feasible(a).all()
