"""The readable pages of a calibration folder: ``report.md`` and ``report.html``."""

from __future__ import annotations

from pathlib import Path

from ._html import CALIBRATION_FIGURES, parameter_lines, write_report_html


def residual_lines(residuals: dict, first: str) -> list[str]:
    """The table of RMS ``first`` (before, start) and after, mean and max, per split with rows."""

    def cell(v):
        return "–" if v is None else f"{v:.4f}"

    lines = [
        f"| rows | {first} RMS mm | after RMS mm | after mean mm | after max mm |",
        "|---|---|---|---|---|",
    ]
    for label in ("train", "holdout"):
        b, a = residuals[label]["before"], residuals[label]["after"]
        if a["rows"]:
            lines.append(
                f"| {label} ({a['rows']}) | {cell(b['rms_mm'])} | {cell(a['rms_mm'])} | "
                f"{cell(a['mean_mm'])} | {cell(a['max_mm'])} |"
            )
    return lines


def markdown(report: dict, figures: tuple[str, ...] = (), parameters: list | None = None) -> str:
    """The readable report of a calibration, with its figures (file names) and parameters.

    Args:
        report: :func:`calibration_report`'s dict.
        figures: the figure files drawn in the folder, shown in :data:`CALIBRATION_FIGURES`'s order.
        parameters: :meth:`~study.calibration.CalibrationResult.parameters`, tabled with σ.
    """
    res = report["residuals"]
    lines = [
        f"# Calibration of {report['robot']}",
        "",
        f"- measurements: `{report['measurements']['file']}` ({report['measurements']['rows']} rows, "
        f"{report['measurements']['holdout_rows']} held out)",
        f"- model: {report['model'].get('subset', report['model']['kind'])} ({report['identifiability']['rank']} of "
        f"{report['identifiability']['n_parameters']} parameters identifiable, condition number "
        f"{report['identifiability']['condition_number']:.3g}); method: {report['method']}, seed {report['seed']}",
        "",
        *residual_lines(res, "before"),
    ]
    lines += ["", "## Notes", ""] + [f"- {n}" for n in report["notes"]]
    check = report["first_order_check"]
    lines += [
        "",
        f"First-order model check: largest |ΔP − N·Δx| {check['max_remainder_mm']:.3g} mm over "
        f"{check['poses']} poses (displacement up to {check['max_displacement_mm']:.3g} mm); "
        f"ratio at half step {check['remainder_ratio']:.3g} (4 = quadratic).",
    ]
    lines += parameter_lines(parameters or [])
    for name, caption in CALIBRATION_FIGURES:
        if name in figures:
            lines += ["", f"![{caption}]({name})"]
    return "\n".join(lines) + "\n"


def write_calibration_pages(folder: Path, report: dict, parameters: list) -> None:
    """``report.md`` and ``report.html`` of a calibration folder, with the figures it holds."""
    drawn = tuple(name for name, _ in CALIBRATION_FIGURES if (folder / name).is_file())
    text = markdown(report, drawn, parameters)
    (folder / "report.md").write_text(text, encoding="utf-8")
    write_report_html(folder, f"Calibration of {report['robot']}", text)
