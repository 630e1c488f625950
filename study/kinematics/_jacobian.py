"""The geometric Jacobian of the tool point with respect to the 24 D-H offsets.

Joint j moves the frame A (after joint j-1) by Rx(α) Dx(a) Rz(θ) Dz(d) Rz(q): the tool
point P turns about A's x axis through A's origin (α), slides along it (a), turns about
the axis z_C through o_C = o_A + a·x_A (θ) and slides along z_C (d). The frames are those
of :func:`study.kinematics.chain_frames`, run on one row of stacked columns: each entry is
a (3, N) array, one column per pose, so that the chain is vectorised over the poses and
the three axes at once. The result is exact (no differences); the tests check it against
CasADi's derivative of the same chain.

Example:
    >>> import numpy as np
    >>> from study import load_robot
    >>> robot = load_robot("ur5")
    >>> tool_point_jacobians(robot.dh, np.zeros((2, 6)), np.zeros(24), np.zeros(3)).shape
    (2, 3, 24)
"""

from __future__ import annotations

import numpy as np

from ._chain import chain_frames
from ._dh import N_JOINTS, DHTable
from ._transforms import NUMPY, dh_factors, rot_z


def tool_point_jacobians(
    table: DHTable,
    q: np.ndarray,
    x: np.ndarray,
    tool_point_m: np.ndarray,
    trig: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Shape (N, 3, 24): ∂P/∂x of the tool point of the D-H chain (m/rad, m/m).

    Args:
        table: the nominal D-H table.
        q: shape (N, 6), rad.
        x: shape (24,), the D-H offsets (order of :func:`parameter_names`).
        tool_point_m: shape (3,), the tool point in D-H frame 6, m.
        trig: ``(cos q.T, sin q.T)``, each (6, N), if the caller has them.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    p = table.to_vector() + np.asarray(x, dtype=float)
    n = q.shape[0]
    cq, sq = trig if trig is not None else (np.cos(q.T), np.sin(q.T))  # (6, N)
    # (1,)-shaped parameters: never taken for a literal 0.0 or 1.0, so every term is computed.
    alpha, a, theta, d = (p[k * N_JOINTS : (k + 1) * N_JOINTS, None] for k in range(4))
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    pose = [[*(np.repeat(np.eye(3)[:, [k]], n, axis=1) for k in range(3)), np.zeros((3, n))]]
    frames = []  # per joint: the poses after Rx(α) and after Dx(a)
    for j in range(N_JOINTS):
        link = [*dh_factors(ca[j], sa[j], a[j], ct[j], st[j], d[j]), rot_z(cq[j], sq[j])]
        after = chain_frames([link], NUMPY, pose)[0]
        frames.append((after[0][0], after[1][0]))
        pose = after[-1]
    ex, ey, ez, origin = pose[0]
    point = origin + tool_point_m[0] * ex + tool_point_m[1] * ey + tool_point_m[2] * ez
    out = np.empty((4 * N_JOINTS, 3, n))
    for j, (after_rx, after_dx) in enumerate(frames):
        x_a, _, _, o_a = after_rx  # x axis and origin of A
        _, _, z_c, o_c = after_dx  # z axis and origin of C
        for column, axis, centre in ((j, x_a, o_a), (2 * N_JOINTS + j, z_c, o_c)):
            r = point - centre
            out[column, 0] = axis[1] * r[2] - axis[2] * r[1]
            out[column, 1] = axis[2] * r[0] - axis[0] * r[2]
            out[column, 2] = axis[0] * r[1] - axis[1] * r[0]
        out[N_JOINTS + j] = x_a
        out[3 * N_JOINTS + j] = z_c
    return out.transpose(2, 1, 0)
