"""Independent implementations of the D-H chain, kept only to check the package's chain.

These are the package's former chains, written each in its own way: the link transform
as a closed-form matrix, the chain on rotation columns (NumPy or CasADi), and the
geometric Jacobian on (3, N) frame axes. The tests check :mod:`study.kinematics`
against them (to the last bit where the operations are the same) and against Pinocchio.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

N_JOINTS = 6


def link_transform(alpha, a, theta, d):
    """Shape (4, 4): Rx(alpha) Dx(a) Rz(theta) Dz(d), written out."""
    ca_, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [ca_ * st, ca_ * ct, -sa, -sa * d],
            [sa * st, sa * ct, ca_, ca_ * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def frame_poses(table, q):
    """The six D-H frame poses (4, 4) at one configuration, by matrix products."""
    pose, out = np.eye(4), []
    for i in range(N_JOINTS):
        pose = pose @ link_transform(
            table.alpha_rad[i], table.a_m[i], table.theta_rad[i] + q[i], table.d_m[i]
        )
        out.append(pose)
    return out


def column_chain(cos_alpha, sin_alpha, a, d, cos_phi, sin_phi):
    """The six links composed column by column: ``(r0, r1, r2, t)`` of frame 6 in frame 0."""
    r0, r1, r2, t = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]
    for i in range(len(a)):
        c, s, cp, sp = cos_alpha[i], sin_alpha[i], cos_phi[i], sin_phi[i]
        u = [c * r1[k] + s * r2[k] for k in range(3)]
        w = [c * r2[k] - s * r1[k] for k in range(3)]
        t = [t[k] + a[i] * r0[k] + d[i] * w[k] for k in range(3)]
        r0, r1 = (
            [cp * r0[k] + sp * u[k] for k in range(3)],
            [cp * u[k] - sp * r0[k] for k in range(3)],
        )
        r2 = w
    return r0, r1, r2, t


def batched_tool_positions(table, q, offsets, tool_point_m):
    """Shape (P, N, 3): the column chain on (P, N) arrays."""
    p = np.atleast_2d(offsets) + table.to_vector()
    alpha, a, theta, d = (p[:, k * N_JOINTS : (k + 1) * N_JOINTS] for k in range(4))
    phi = theta[:, None, :] + q[None, :, :]  # (P, N, 6)
    col = [[x[:, None, i] for i in range(N_JOINTS)] for x in (np.cos(alpha), np.sin(alpha), a, d)]
    trig = [[f(phi[..., i]) for i in range(N_JOINTS)] for f in (np.cos, np.sin)]
    r0, r1, r2, t = column_chain(*col, *trig)
    return np.stack(
        [t[k] + sum(tool_point_m[m] * r[k] for m, r in enumerate((r0, r1, r2))) for k in range(3)],
        axis=-1,
    )


def symbolic_tool_pose(table, tool_in_flange):
    """CasADi ``(q, p) -> (position (3), rotation (3, 3))`` of the column chain."""
    q, p = ca.SX.sym("q", N_JOINTS), ca.SX.sym("p", 4 * N_JOINTS)
    v = table.to_vector() + p
    alpha, a, theta, d = ([v[k * N_JOINTS + i] for i in range(N_JOINTS)] for k in range(4))
    phi = [theta[i] + q[i] for i in range(N_JOINTS)]
    r0, r1, r2, t = column_chain(
        [ca.cos(x) for x in alpha],
        [ca.sin(x) for x in alpha],
        a,
        d,
        [ca.cos(x) for x in phi],
        [ca.sin(x) for x in phi],
    )
    rotation_6 = ca.horzcat(ca.vertcat(*r0), ca.vertcat(*r1), ca.vertcat(*r2))
    position = ca.vertcat(*t) + rotation_6 @ ca.DM(tool_in_flange[:3, 3])
    rotation = rotation_6 @ ca.DM(tool_in_flange[:3, :3])
    return ca.Function("reference_pose", [q, p], [position, rotation])


def tool_point_jacobians(table, q, x, tool_point_m):  # the package's former code
    """Shape (N, 3, 24): the geometric Jacobian of the tool point, on (3, N) frame axes."""
    q = np.atleast_2d(q)
    p = table.to_vector() + np.asarray(x, dtype=float)
    alpha, a, theta, d = (p[k * N_JOINTS : (k + 1) * N_JOINTS] for k in range(4))
    n = q.shape[0]
    cq, sq = np.cos(q.T), np.sin(q.T)
    ex, ey, ez = (np.repeat(np.eye(3)[:, [k]], n, axis=1) for k in range(3))
    origin = np.zeros((3, n))
    frames = []
    for j in range(N_JOINTS):
        c, s = np.cos(alpha[j]), np.sin(alpha[j])
        y_b, z_b = c * ey + s * ez, c * ez - s * ey
        o_c = origin + a[j] * ex
        frames.append((ex, origin, z_b, o_c))
        c, s = np.cos(theta[j]), np.sin(theta[j])
        x_d, y_d = c * ex + s * y_b, c * y_b - s * ex
        origin = o_c + d[j] * z_b
        c, s = cq[j], sq[j]
        ex, ey, ez = c * x_d + s * y_d, c * y_d - s * x_d, z_b
    point = origin + tool_point_m[0] * ex + tool_point_m[1] * ey + tool_point_m[2] * ez
    out = np.empty((4 * N_JOINTS, 3, n))
    for j, (x_a, o_a, z_c, o_c) in enumerate(frames):
        for column, axis, centre in ((j, x_a, o_a), (2 * N_JOINTS + j, z_c, o_c)):
            r = point - centre
            out[column, 0] = axis[1] * r[2] - axis[2] * r[1]
            out[column, 1] = axis[2] * r[0] - axis[0] * r[2]
            out[column, 2] = axis[0] * r[1] - axis[1] * r[0]
        out[N_JOINTS + j] = x_a
        out[3 * N_JOINTS + j] = z_c
    return out.transpose(2, 1, 0)
