"""Tool positions per second on a GA-shaped batch: population × poses, four ways.

(a) Pinocchio in a Python loop: ``robot.model_with_offsets`` once per parameter set, then
    ``pin.forwardKinematics`` + ``pin.updateFramePlacement`` per pose.
(b) The NumPy batched D-H chain, :func:`study.kinematics.batched_tool_positions`.
(c) CasADi ``Function.map`` over the whole batch, NumPy → DM → NumPy conversion included
    (serial, and with CasADi's own ``"thread"`` map on 2 threads).
(d) :class:`study.kinematics.BatchedFK` (C backend on 1 and 2 threads, and its NumPy backend).

Each figure is the best of ``--repeats`` timings of one whole batch (a repeat runs the
batch several times when one run is short). One-time set-up (building the CasADi map, the
per-pose trigonometry, compiling the C kernel) is outside the timing and printed apart.
Every method is also checked against (a).

Usage:
    python benchmarks/bench_kinematics.py [--seed 0] [--sets 200] [--poses 50] [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import casadi as ca
import numpy as np
import pinocchio as pin

from study import DHOffsets, load_robot
from study.kinematics import BatchedFK, batched_tool_positions, parameter_is_angle
from study.kinematics import _fastfk as fastfk
from study.models import SymbolicModel

SIGMA_LENGTH_M = 1e-3
SIGMA_ANGLE_RAD = np.deg2rad(0.1)
MIN_REPEAT_S = 0.05  # a repeat runs the batch until this long has passed
GOAL_RATE = 10e6  # tool positions / s
GOAL_SPEEDUP = 20.0  # vs (a)


def best_time(function, repeats: int) -> float:
    """The best of ``repeats`` timings of ``function()``, s per call."""
    function()  # warm up
    start = time.perf_counter()
    function()
    once = max(time.perf_counter() - start, 1e-7)
    calls = max(1, int(MIN_REPEAT_S / once))
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def pinocchio_loop(robot, q: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(a): shape (P, N, 3), m, base frame."""
    world_in_base = np.linalg.inv(robot.base_in_world)
    rotation, origin = world_in_base[:3, :3], world_in_base[:3, 3]
    frame = robot.tool_frame_id
    out = np.empty((offsets.shape[0], q.shape[0], 3))
    for p, x in enumerate(offsets):
        model = robot.model_with_offsets(DHOffsets.from_vector(x))
        data = model.createData()
        for n, qn in enumerate(q):
            pin.forwardKinematics(model, data, qn)
            out[p, n] = pin.updateFramePlacement(model, data, frame).translation
    return out @ rotation.T + origin


def casadi_map(function: ca.Function, q: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(c): one mapped call over all P × N (column p·N + n), conversions included."""
    n_sets, n_poses = offsets.shape[0], q.shape[0]
    result = function(np.tile(q.T, (1, n_sets)), np.repeat(offsets.T, n_poses, axis=1))
    return np.array(result).T.reshape(n_sets, n_poses, 3)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0, help="random seed (poses, offsets)")
    parser.add_argument("--sets", type=int, default=200, help="parameter sets P (population)")
    parser.add_argument("--poses", type=int, default=50, help="poses N")
    parser.add_argument("--repeats", type=int, default=7, help="timings kept: the best")
    args = parser.parse_args(argv)

    robot = load_robot("ur5")
    rng = np.random.default_rng(args.seed)
    q = robot.sample_configurations(args.poses, rng)
    sigma = np.where(parameter_is_angle(), SIGMA_ANGLE_RAD, SIGMA_LENGTH_M)
    offsets = rng.normal(size=(args.sets, sigma.size)) * sigma
    tool_point = robot.tool_in_flange[:3, 3]
    batch = args.sets * args.poses

    setup = {}
    start = time.perf_counter()
    position = SymbolicModel.for_robot(robot).position
    serial_map = position.map(batch)
    thread_map = position.map(batch, "thread", 2)
    setup["CasADi functions and maps"] = time.perf_counter() - start
    start = time.perf_counter()
    fast = {threads: BatchedFK(robot.dh, q, tool_point, threads=threads) for threads in (1, 2)}
    setup["BatchedFK (C kernel compiled or loaded)"] = time.perf_counter() - start
    fast_numpy = BatchedFK(robot.dh, q, tool_point, backend="numpy")

    methods = [
        ("(a) Pinocchio, Python loop", lambda: pinocchio_loop(robot, q, offsets)),
        (
            "(b) NumPy batched D-H",
            lambda: batched_tool_positions(robot.dh, q, offsets, tool_point),
        ),
        ("(c) CasADi map, serial", lambda: casadi_map(serial_map, q, offsets)),
        ("(c) CasADi map, 2 threads", lambda: casadi_map(thread_map, q, offsets)),
        (f"(d) BatchedFK {fast[1].backend}, threads=1", lambda: fast[1].positions(offsets)),
        (f"(d) BatchedFK {fast[2].backend}, threads=2 *", lambda: fast[2].positions(offsets)),
        ("(d) BatchedFK numpy backend", lambda: fast_numpy.positions(offsets)),
    ]
    reference = methods[0][1]()
    rows = []
    for name, function in methods:
        deviation = float(np.max(np.abs(function() - reference)))
        seconds = best_time(function, args.repeats)
        rows.append((name, seconds, batch / seconds, deviation))

    print(
        f"UR5, {args.sets} parameter sets x {args.poses} poses = {batch} tool positions "
        f"per batch; best of {args.repeats}; seed {args.seed}"
    )
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs")
    for name, seconds in setup.items():
        print(f"set-up, once: {name}: {seconds * 1e3:.1f} ms")
    header = f"{'method':<34} {'per batch':>11} {'M pos/s':>9} {'vs (a)':>8} {'max |d| vs (a)':>15}"
    print(header)
    print("-" * len(header))
    base_rate = rows[0][2]
    for name, seconds, rate, deviation in rows:
        per_batch = f"{seconds * 1e3:.3f} ms"
        print(
            f"{name:<34} {per_batch:>11} {rate / 1e6:>9.2f} {rate / base_rate:>7.1f}x "
            f"{deviation:>13.1e} m"
        )
    print(
        f"* a second thread starts only from {2 * fastfk.MIN_POSITIONS_PER_THREAD} positions "
        f"per call (study.kinematics.MIN_POSITIONS_PER_THREAD); this batch: "
        f"{'2 threads' if batch >= 2 * fastfk.MIN_POSITIONS_PER_THREAD else '1 thread'}"
    )
    best_rate = max(rate for name, _, rate, _ in rows if name.startswith("(d) BatchedFK c"))
    met = best_rate >= GOAL_RATE and best_rate / base_rate >= GOAL_SPEEDUP
    print(
        f"goal (>= {GOAL_RATE / 1e6:.0f} M/s and >= {GOAL_SPEEDUP:.0f}x (a)): "
        f"{'met' if met else 'NOT met'} ({best_rate / 1e6:.1f} M/s, "
        f"{best_rate / base_rate:.0f}x)"
    )


if __name__ == "__main__":
    main()
