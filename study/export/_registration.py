"""What a re-registration writes: a complete calibration folder of the registered model.

The same files as ``study calibrate`` writes (``parameters.json``, ``parameters.csv``,
``covariance.json``, ``measurement_frame.json``, ``timing.json``, ``calibrated.urdf``, for
a UR ``calibration.yaml``, for a compliant model ``compliance.json``), written by the same
functions from the registration's :class:`study.calibration.CalibrationResult`; the
calibration's ``training_postures.csv`` is copied (the arm was fitted on those postures,
so ``study predict``'s posture groups judge against them), and so is its
``new_measurement.json`` (the leftover variance of the arm model, for ``sigma_new``), and
its ``residual_map.npz`` (kept in the robot's base frame: ``predict`` turns it with the new
station's rotation, ``compensate`` applies it as it is). ``report.json`` and
``report.md`` and ``report.html`` say it is a re-registration: of which folder, from which rows, the station's
move and the residual.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from study.models import frame_notes

from ._atomic import clean, write_json
from ._compliance import write_compliance
from ._html import write_report_html
from ._newmeasure import NEW_MEASUREMENT_FILE, RESIDUAL_MAP_FILE, STORED_FRAME
from ._postures import POSTURES_FILE
from ._report import _compliance, _write_models, _write_parameters, measurements_section
from ._report_page import residual_lines


def calibration_identified(folder: Path | str) -> dict[str, bool]:
    """Each parameter's ``identified`` flag in a calibration folder's ``parameters.json``.

    The folder has been read by :func:`study.export.load_calibration` already (which
    refuses a malformed one); a parameter without the flag counts as identified.
    """
    data = json.loads((Path(folder) / "parameters.json").read_text(encoding="utf-8"))
    return {p["name"]: bool(p.get("identified", True)) for p in data["parameters"]}


def registration_report(source: Path | str, robot, measurements, registration) -> dict:
    """The JSON-ready report of a re-registration (no wall times)."""
    result = registration.result
    move = registration.move
    marker = registration.marker_m
    notes = [
        f"a re-registration of {source}: the arm's parameters are the calibration's, unchanged; "
        f"only {', '.join(registration.refitted)} were fitted to these rows.",
        "covariance: the calibration's arm block is kept; the frame's own (from these rows' "
        "noise) is added, with the frame's correlation to the arm it was fitted on.",
        "sigma_new: the calibration's leftover variance (new_measurement.json, per axis of its "
        "measuring frame) is carried over unchanged; sigma_new reads its sum over the axes, "
        "which the station's rotation does not change.",
    ]
    carried = (Path(source) / RESIDUAL_MAP_FILE).is_file()
    if carried:
        notes.append(
            f"the calibration's residual map ({RESIDUAL_MAP_FILE}) is carried over: it is kept "
            "in the robot's base frame; the frame was fitted to the arm's points with the map's "
            "correction added (the residuals are after it); predict turns the correction (and "
            "its variance per axis) into this station's frame, compensate applies it in the "
            "base frame."
        )
    return clean(
        {
            "robot": robot.name,
            "re_registration_of": str(source),
            "measurements": measurements_section(measurements, result),
            "model": result.model.describe(),
            "refitted": list(registration.refitted),
            "seed": result.settings.seed,
            "measurement_frame_before": registration.before,
            "measurement_frame": registration.after,
            "station_move": move,
            "marker_mm": None
            if marker is None
            else {"before": marker[0] * 1e3, "after": marker[1] * 1e3},
            "residuals": result.residuals,
            "noise_mm_per_axis_estimated": result.noise_mm,
            "residual_map": {"file": RESIDUAL_MAP_FILE, "carried": True, "frame": STORED_FRAME}
            if carried
            else None,
            "identifiability": result.identifiability.summary(),
            "least_squares": result.lm,
            "notes": notes + frame_notes(result.model),
        }
    )


def registration_markdown(report: dict) -> str:
    """``report.md`` of a re-registration."""
    move, res = report["station_move"], report["residuals"]
    t = ", ".join(f"{v:.3f}" for v in move["translation_mm"])
    lines = [
        f"# Re-registration of {report['robot']}",
        "",
        f"- of the calibration `{report['re_registration_of']}`, its arm kept",
        f"- measurements: `{report['measurements']['file']}` ({report['measurements']['rows']} "
        f"rows, {report['measurements']['holdout_rows']} held out)",
        f"- refitted: {', '.join(report['refitted'])}",
        f"- the station moved {move['distance_mm']:.3f} mm ({t} mm, the new device's origin "
        f"in the old frame) and turned {move['rotation_deg']:.4f} deg",
        "",
        *residual_lines(res, "start"),
    ]
    lines += ["", "## Notes", ""] + [f"- {n}" for n in report["notes"]]
    return "\n".join(lines) + "\n"


def write_registration(
    folder: Path, source: Path | str, robot, measurements, registration
) -> dict[str, Any]:
    """Write the registered calibration into ``folder`` (empty); return its report.

    Args:
        folder: the folder to write into (from :func:`study.export.output_folder`).
        source: the calibration folder re-registered.
        robot: the robot.
        measurements: the rows of the moved device.
        registration: the :class:`study.calibration.Registration`.
    """
    result = registration.result
    report = registration_report(source, robot, measurements, registration)
    write_json(folder / "report.json", report)
    _write_parameters(folder, robot, result)
    _write_models(folder, robot, result)
    summary = _compliance(result)
    if summary:
        write_compliance(folder, summary)
    # the arm's postures, leftover variance and residual map (base frame)
    for name in (POSTURES_FILE, NEW_MEASUREMENT_FILE, RESIDUAL_MAP_FILE):
        if (Path(source) / name).is_file():
            shutil.copyfile(Path(source) / name, folder / name)
    text = registration_markdown(report)
    (folder / "report.md").write_text(text, encoding="utf-8")
    write_report_html(folder, f"Re-registration of {report['robot']}", text)
    return report
