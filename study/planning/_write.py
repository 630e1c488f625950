"""The plan's files: ``plan.csv`` (the poses, in measuring order) and ``plan.json`` beside it.

``plan.csv`` has a header ``q1,...,qn`` (the robot's n joints) and one row per pose, joint angles in rad written
with ``repr`` (they read back bit for bit). ``plan.json`` holds what was asked, each
method's criteria (``targets_mm``, ``d_optimal``, ``o1_mm``, ``o3_mm``), its predicted σ
per target in mm and its path length in rad, and the GA's Pareto front. Both are written
atomically (:func:`study.export.output_file`): either both are there, whole, or neither
is new.

Example:
    >>> import tempfile, pathlib
    >>> from study.kinematics import load_robot
    >>> from study.planning import GASettings, plan
    >>> result = plan(load_robot("ur5"), 10, candidates=200, ga=GASettings(population=4, accuracy_generations=1, front_generations=1))
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> csv_path, json_path = write_plan(result, folder / "plan.csv")
    >>> csv_path.read_text().splitlines()[0], len(csv_path.read_text().splitlines())
    ('q1,q2,q3,q4,q5,q6', 11)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from study.export import joint_table_csv, output_file, write_json


def plan_csv(q: np.ndarray, n_joints: int = 6) -> str:
    """The text of ``plan.csv`` for poses q (N, n_joints), rad; one more column: payload_kg."""
    q = np.asarray(q, float)
    names = [f"q{j + 1}" for j in range(n_joints)] + ["payload_kg"] * (q.shape[1] > n_joints)
    return joint_table_csv(q, names)


def plan_summary(plan, after: str | None = None) -> dict:
    """The JSON-ready content of ``plan.json``.

    A plan after poses measured already (``plan.given`` > 0) says so: ``after`` holds
    their count and where they came from (``after``, e.g. the calibration folder); its
    methods' figures are of the union.
    """
    summary = {
        "criterion": plan.criterion,
        "poses": int(len(plan.q)),
        "candidates": int(plan.candidates),
        "identifiable_parameters": int(plan.rank),
        "feasibility": plan.feasibility,
        "targets_mm": {k: [v * 1e3 for v in p] for k, p in plan.targets_m.items()},
        "methods": plan.methods,
        "front": {"value": plan.front_value, "path_rad": plan.front_path_rad},
    }
    if plan.given:
        summary["after"] = {"poses": int(plan.given), "from": after, **plan.given_figures}
    return summary


def write_plan(plan, path: Path | str, force: bool = False) -> tuple[Path, Path]:
    """Write ``plan.csv`` at ``path`` and ``plan.json`` beside it (same stem).

    Returns:
        The two paths written.
    """
    csv_path = Path(path)
    json_path = csv_path.with_suffix(".json")
    with output_file(csv_path, force) as csv_tmp, output_file(json_path, force) as json_tmp:
        Path(csv_tmp).write_text(plan_csv(plan.q, plan.n_joints), encoding="utf-8")
        write_json(Path(json_tmp), plan_summary(plan))
    return csv_path, json_path
