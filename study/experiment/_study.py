"""The paper's experiment (Section 3): calibrate, compensate at A and B, Table 1.

One study: a simulated cell (true robot, measuring device, poses) is measured, the
robot is calibrated, and the commanded poses at the targets are compensated. Each
target is attempted ``trials`` times by the true robot, with its repeatability noise.
"Conventional" commands come from the nominal model, "calibrated" ones from the
identified model. Every random draw comes from one seed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from study.calibration import (
    CalibrationSettings,
    calibration_settings_from,
    fit_subspace,
    norm_stats_mm,
)
from study.compensation import STRATEGIES, solve_ik, tool_down_pose
from study.export import (
    calibration_report,
    table1_csv,
    write_calibration,
    write_calibration_pages,
    write_json,
    write_study_pages,
)
from study.kinematics import sample_feasible
from study.measurements import Measurements
from study.models import build_model
from study.simulation import REFERENCE_FIT_POSES, RP_PER_SIGMA, iso9283, trimmed_mean
from study.vision import vision_section

from ._config import StudyConfig
from ._payload import PayloadCell
from ._planning import planned_poses, planning_section, predicted_sigma_mm

PAPER_TABLE1 = {
    "calibrated": {"mean_mm": 0.8, "max_mm": 1.2},
    "conventional": {"mean_mm": 3.2, "max_mm": 5.0},
}


def calibration_settings(config: StudyConfig) -> CalibrationSettings:
    """The :class:`CalibrationSettings` a study config asks for (its [ga] and [calibration])."""
    options = {**dataclasses.asdict(config.calibration), "seed": config.seed}
    return calibration_settings_from(options, dataclasses.asdict(config.ga))


def _stats(values_mm) -> dict:
    values_mm = np.asarray(values_mm, dtype=float)
    stats = norm_stats_mm(values_mm)
    return {
        "mean_mm": stats["mean_mm"],
        "max_mm": stats["max_mm"],
        "trimmed_mean_mm": trimmed_mean(values_mm),
    }


class Study:
    """One run of the experiment; :meth:`run` returns the report and writes nothing."""

    def __init__(self, config: StudyConfig, progress: bool = True):
        from study.kinematics import FeasibilityChecker, load_robot
        from study.simulation import MeasuringDevice, make_truth

        self.config, self.progress = config, progress
        streams = np.random.SeedSequence(config.seed).spawn(7)
        self.rng = dict(
            zip(
                ("truth", "poses", "noise", "trials", "workspace", "vision", "baseline"),
                map(np.random.default_rng, streams),
                strict=True,
            )
        )
        self.robot = load_robot(config.robot)
        #: Every pose the cell measures or evaluates is feasible (study.kinematics).
        self.checker = FeasibilityChecker(self.robot)
        self.plan = None
        self.cell = PayloadCell(config, self.robot)
        self.truth = self.cell.truth(make_truth(self.robot, config.truth.spec, self.rng["truth"]))
        d = config.device
        self.device = MeasuringDevice(
            noise_m=d.noise_mm * 1e-3,
            outlier_fraction=d.outlier_fraction,
            outlier_m=d.outlier_mm * 1e-3,
        )
        self.timing: dict[str, float] = {}

    def _clock(self, label, start):
        self.timing[label] = round(time.perf_counter() - start, 6)

    def measure(self):
        """The cell's measurements: at planned poses with [plan] enabled, else random feasible."""
        if self.config.plan.enabled:
            q, self.plan = planned_poses(self)
        else:
            q = sample_feasible(
                self.robot, self.config.device.poses, self.rng["poses"], self.checker
            )
        payload = self.cell.draw(len(q))
        poses = self.truth.tool_pose(q, 0.0 if payload is None else payload)
        positions, _, outliers = self.device.measure(poses, self.rng["noise"])
        measured = Measurements.from_arrays(
            q,
            positions,
            source=f"{self.config.source or self.config.name} [device] (simulated cell)",
            payload_kg=payload,
        )
        exact = Measurements.from_arrays(
            q, poses[:, :3, 3], source="<simulated cell, noise free>", payload_kg=payload
        )
        return measured, exact, outliers

    def calibrate(self, measurements, model_kind):
        model = build_model(self.robot, measurements, model_kind)
        return self.cell.fit(self.robot, measurements, calibration_settings(self.config), model)

    def compensated(self, result, strategy):
        """Joint angles per target: conventional (nominal IK) and calibrated."""
        out = {}
        for name, xyz_mm in self.config.experiment.targets_mm.items():
            pose = tool_down_pose(np.array(xyz_mm) * 1e-3)
            label = f"target {name}"
            out[name] = {
                "pose": pose,
                "conventional": solve_ik(self.robot, self.robot.model, pose, label=label),
                "calibrated": self.cell.command(self.robot, result, pose, strategy, label),
            }
        return out

    def trials(self, commands, result=None) -> tuple[list[dict], dict, dict]:
        e, kinds = self.config.experiment, ("calibrated", "conventional")
        sigma = e.repeatability_mm * 1e-3 / RP_PER_SIGMA
        rows, attained = [], {}
        for name, c in commands.items():
            target = c["pose"][:3, 3]
            attained[name] = {k: [] for k in kinds}
            for trial in range(1, e.trials + 1):
                reached, mass = self.cell.trial(self, result, name, c)
                jitter = self.rng["trials"].normal(0.0, sigma, 3)
                row = {"trial": trial, "point": name, "target_mm": (target * 1e3).tolist()}
                row.update({} if mass is None else {"payload_kg": mass})
                for k in kinds:
                    position = reached[k] + jitter
                    attained[name][k].append(position)
                    row[f"{k}_mm"] = float(np.linalg.norm(position - target)) * 1e3
                rows.append(row)
        iso = {
            name: {k: iso9283(np.array(v), commands[name]["pose"][:3, 3]) for k, v in per.items()}
            for name, per in attained.items()
        }
        static = {
            name: {
                k: float(np.linalg.norm(self._true(c[k]) - c["pose"][:3, 3])) * 1e3
                for k in ("calibrated", "conventional")
            }
            for name, c in commands.items()
        }
        return rows, iso, static

    def workspace(self, result):
        q = sample_feasible(
            self.robot, self.config.experiment.workspace_poses, self.rng["workspace"], self.checker
        )
        mass = self.cell.draw(len(q), "workspace")
        mass = 0.0 if mass is None else mass
        true_positions = self.truth.tool_position(q, mass)
        kinematic = self.cell.predicted(self.robot, result, q, mass)
        before = np.linalg.norm(self.robot.tool_position(q) - true_positions, axis=1) * 1e3
        after = np.linalg.norm(kinematic - true_positions, axis=1) * 1e3
        return q, before, after

    def _static_mm(self, commands: dict) -> dict[str, float]:
        """|true − target| of the calibrated command at each target, mm."""
        return {
            name: float(np.linalg.norm(self._true(c["calibrated"]) - c["pose"][:3, 3])) * 1e3
            for name, c in commands.items()
        }

    def _strategies(self, result) -> tuple[dict, dict]:
        """The commands of the configured strategy, and how far the other one lands from them."""
        used = self.config.experiment.strategy
        commands = self.compensated(result, used)
        other = [s for s in STRATEGIES if s != used][0]
        other_commands = self.compensated(result, other)
        gap = {
            name: float(
                np.linalg.norm(
                    self._true(commands[name]["calibrated"])
                    - self._true(other_commands[name]["calibrated"])
                )
            )
            * 1e3
            for name in commands
        }
        return commands, {"used": used, "other": other, "gap_mm": gap}

    def _error_budget(self, result, exact) -> tuple[dict, np.ndarray]:
        """The noise-free fit's static errors, and the reference fit on many noise-free poses."""
        config = self.config
        exact_result = self.cell.fit(
            self.robot,
            exact,
            dataclasses.replace(calibration_settings(config), method="lm", loss="linear"),
            build_model(self.robot, exact, config.calibration.model),
        )
        exact_static = self._static_mm(self.compensated(exact_result, config.experiment.strategy))
        q_ref = sample_feasible(
            self.robot, REFERENCE_FIT_POSES, np.random.default_rng(config.seed + 7919), self.checker
        )
        sigma = result.model.prior_sigma(
            config.calibration.prior_length_mm * 1e-3,
            math.radians(config.calibration.prior_angle_deg),
        )
        x_reference = fit_subspace(
            result.model, q_ref, self.truth.tool_position(q_ref), result.identified, sigma
        )
        return exact_static, x_reference

    def _comparison(self, measured) -> dict:
        """The other models of ``compare_models``, calibrated on the same data."""
        comparison = {}
        for kind in self.config.calibration.compare_models:
            if kind == self.config.calibration.model:
                continue
            other_result = self.calibrate(measured, kind)
            other_commands = self.compensated(other_result, self.config.experiment.strategy)
            _, _, other_after = self.workspace(other_result)
            comparison[kind] = {
                "static_error_mm": self._static_mm(other_commands),
                "workspace_rms_mm": norm_stats_mm(other_after)["rms_mm"],
                "training_rms_mm": other_result.residuals["train"]["after"]["rms_mm"],
                "identifiable": other_result.identifiability.rank,
            }
        return comparison

    def _true(self, q: np.ndarray) -> np.ndarray:
        """(3,): where the true robot puts the tool at q carrying the static payload, m."""
        return self.truth.tool_position(q, self.cell.static_kg)

    def _step(self, steps, name: str, work: Callable, *args):
        """Run one stage, timed as ``name``, and advance the progress bar."""
        start = time.perf_counter()
        out = work(*args)
        self._clock(name, start)
        steps.update(1)
        return out

    def run(self) -> tuple[dict, dict]:
        """Run the study: returns ``(report, artefacts)``; artefacts hold arrays for plots."""
        from tqdm import tqdm

        config = self.config
        steps = tqdm(total=7, desc=f"study {config.name}", disable=not self.progress, leave=False)
        measured, exact, outliers = self._step(steps, "simulate_s", self.measure)
        result = self._step(
            steps, "calibrate_s", self.calibrate, measured, config.calibration.model
        )

        def compensation():
            commands, strategies = self._strategies(result)
            return commands, strategies, self.trials(commands, result)

        commands, strategies, (rows, iso, static) = self._step(steps, "compensate_s", compensation)
        planning = self._step(
            steps,
            "planning_s",
            lambda: self.plan and planning_section(self, self.plan, result, commands),
        )

        def analysis():
            return self.workspace(result), self._error_budget(result, exact)

        (_, before, after), (exact_static, x_reference) = self._step(steps, "analysis_s", analysis)
        comparison = self._step(steps, "compare_s", self._comparison, measured)
        vision = self._step(
            steps, "vision_s", lambda: self.vision(result) if config.camera is not None else None
        )
        steps.close()
        parts = {
            "table1": rows,
            "iso9283": iso,
            "static_error_mm": static,
            "strategies": strategies,
            "exact_static": exact_static,
            "before": before,
            "after": after,
            "comparison": comparison,
            "outliers": outliers,
            "vision": vision,
            "planning": planning,
            "predicted_sigma": predicted_sigma_mm(result, commands),
        }
        report = self._report(measured, result, parts)
        artefacts = {
            "result": result,
            "measured": measured,
            "commands": commands,
            "before": before,
            "after": after,
            "x_reference": x_reference,
            "vision": vision,
        }
        return report, artefacts

    def _report(self, measured, result, parts: dict) -> dict:
        """The study's report.json, from the stages' parts."""
        config, static = self.config, parts["static_error_mm"]
        calibrated = [r["calibrated_mm"] for r in parts["table1"]]
        conventional = [r["conventional_mm"] for r in parts["table1"]]
        identification = calibration_report(self.robot, measured, result)
        return {
            "name": config.name,
            "seed": config.seed,
            "truth": self.truth.description,
            "table1": parts["table1"],
            "summary": {"calibrated": _stats(calibrated), "conventional": _stats(conventional)},
            "paper": PAPER_TABLE1,
            "iso9283": parts["iso9283"],
            "static_error_mm": static,
            "strategies": parts["strategies"],
            "error_budget": {
                "note": "static_error_mm: calibrated model, no repeatability noise; noise_free_fit: the same poses measured "
                "without noise (what the model structure leaves); predicted_sigma_mm: the fit's predicted uncertainty "
                "there (its parameter covariance through the Jacobian); repeatability_sigma_mm: per-axis sigma of the trials.",
                "static_error_mm": {n: static[n]["calibrated"] for n in static},
                "predicted_sigma_mm": parts["predicted_sigma"],
                "noise_free_fit_static_error_mm": parts["exact_static"],
                "repeatability_sigma_mm": config.experiment.repeatability_mm / RP_PER_SIGMA,
            },
            "workspace": {
                "poses": int(len(parts["before"])),
                "before": norm_stats_mm(parts["before"]),
                "after": norm_stats_mm(parts["after"]),
            },
            "model_comparison": parts["comparison"],
            "simulated_outlier_rows": [int(measured.rows[i]) for i in parts["outliers"]],
            "identification": identification,
            "first_order_check": identification["first_order_check"],
            "vision": parts["vision"],
            "planning": parts["planning"],
            **({"payload": self.cell.section()} if self.cell.section() else {}),
            "config": config.to_dict(),
        }

    def vision(self, result) -> dict:
        """The vision section of the report: the hand-eye homography and the pick loop."""
        return vision_section(self, result)


def write_study(
    folder: Path,
    report: dict,
    artefacts: dict,
    study: Study,
    figures: Callable[[Path, dict, dict, Study], None] | None = None,
) -> None:
    """Write a study's files into ``folder`` (a temporary folder, renamed by the caller).

    Args:
        folder: the (empty) folder to write into.
        report: the study's report (:meth:`Study.run`).
        artefacts: the arrays of :meth:`Study.run`, for the calibration folder and figures.
        study: the study that ran (its robot and timing).
        figures: called as ``figures(folder, report, artefacts, study)`` to draw the
            plots and the scene (:func:`study.viz.study_figures`); None draws none.
    """
    write_json(folder / "report.json", report)
    write_json(folder / "config.json", report["config"])
    write_json(folder / "timing.json", study.timing)
    (folder / "table1.csv").write_text(table1_csv(report["table1"]), encoding="utf-8")
    calibration = folder / "calibration"
    calibration.mkdir()
    result = artefacts["result"]
    part = write_calibration(calibration, study.robot, artefacts["measured"], result)
    if figures is not None:
        figures(folder, report, artefacts, study)
        write_calibration_pages(calibration, part, result.parameters())
    write_study_pages(folder, report)
