"""``study.models._mapped.Mapped``: CasADi's mapped evaluation into NumPy, the same numbers to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from study import load_robot
from study.measurements import Measurements
from study.models import CANDIDATES
from study.models._mapped import Mapped, mapped_function


@pytest.mark.parametrize("side", [0, 1])
def test_mapped_gives_what_casadi_s_own_call_gives(side):
    """Positions (side 0) and the sparse Jacobian (side 1) of the complete model, 40 poses."""
    robot = load_robot("ur5")
    rng = np.random.default_rng(4)
    q = robot.sample_configurations(40, rng)
    rows = Measurements.from_arrays(q, robot.tool_position(q) + [0.5, 0.2, 0.1])
    model = CANDIDATES["complete+frame+tool"](robot, rows)
    function = model.symbolic()[side]
    mapped = Mapped(function, q)
    for x in (np.zeros(model.n), rng.normal(0, 1e-3, model.n)):
        expected = function.map(len(q))(np.ascontiguousarray(q.T), x).full()
        out = mapped(x)
        assert out.shape == expected.shape and out.flags.c_contiguous  # as DM.full() lays it
        assert np.array_equal(out, expected)
    assert not function.sparsity_out(0).is_dense() or side == 0  # the scatter is exercised


def test_the_map_is_built_once_per_function_and_row_count():
    """Two Mapped of one function at N rows share its map; other poses, their own numbers."""
    robot = load_robot("ur5")
    rng = np.random.default_rng(5)
    q = robot.sample_configurations(60, rng)
    rows = Measurements.from_arrays(q, robot.tool_position(q) + [0.5, 0.2, 0.1])
    model = CANDIDATES["complete+frame+tool"](robot, rows)
    jacobian = model.symbolic()[1]
    first, _ = mapped_function(jacobian, 30)
    assert mapped_function(jacobian, 30)[0] is first  # reused, not rebuilt
    assert mapped_function(jacobian, 31)[0] is not first  # another row count, another map
    other = CANDIDATES["complete+frame+tool"](robot, rows).symbolic()[1]
    assert mapped_function(other, 30)[0] is not first  # another function, another map
    x = rng.normal(0, 1e-3, model.n)
    for poses in (q[:30], q[30:]):  # the same map at other poses: their own Jacobian
        expected = jacobian.map(30)(np.ascontiguousarray(poses.T), x).full()
        assert np.array_equal(Mapped(jacobian, poses)(x), expected)
