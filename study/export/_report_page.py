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


def choice_lines(report: dict) -> list[str]:
    """What ``calibrate`` printed beyond the fit: the model chosen, CV, σ_new, the map.

    Empty for a report without those sections (``--cv 0``, a folder of ``study run``).
    """
    lines = []
    choice = report.get("model_choice")
    if choice:
        stages = choice.get("stages", [])
        steps = f" (stages: {' -> '.join(stages)})" if len(stages) > 1 else ""
        lines.append(
            f"- model chosen by `--model auto` ({choice['rule']}): {choice['chosen']}{steps}"
        )
    cv = report.get("cross_validation")
    if cv:
        lines.append(
            f"- {cv['k']}-fold cross-validated RMS over the {cv['rows']} training rows: "
            f"{cv['rms_mm']:.4f} mm"
        )
    new = report.get("new_measurement")
    if new:
        tau = ", ".join(f"{v:.4f}" for v in new["leftover_sigma_mm_per_axis"])
        lines.append(
            f"- a new measurement's leftover σ per axis ({tau}) mm, from "
            f"{new['cross_validation']['k']}-fold CV on the training rows (`sigma_new_mm` of "
            "`study predict`)"
        )
    mapped = report.get("residual_map")
    if report.get("residual_map_choice") or mapped:
        lines.append(_map_line(mapped))
    stage = (report.get("residual_map_choice") or {}).get("lines", [])
    if len(stage) > 2:  # the map weighed over the stage-1 choice too (study.cli._mapstage)
        figures = "; ".join(
            f"{line['name']} {line['cv_rms_mm']:.4f} ± {line['cv_rms_se_mm']:.4f} mm "
            f"({line['parameters']:.0f})"
            for line in stage
        )
        chosen = report["residual_map_choice"]["chosen"]
        lines.append(
            f"- map stage (5-fold CV RMS ± SE, effective parameters): {figures}; chose {chosen}"
        )
    return ["", *lines] if lines else []


def _map_line(mapped: dict | None) -> str:
    """The residual map's line: not kept, or its CV gain (and the held-out rows with it)."""
    if not mapped:
        return "- residual map: not kept (`--model auto`'s last stage)"
    line = (
        f"- residual map kept (`residual_map.npz`, {mapped['rows']} rows): CV mean |e| "
        f"{mapped['cv_mean_mm_without']:.4f} -> {mapped['cv_mean_mm_with']:.4f} mm"
    )
    held = mapped.get("holdout_with_map")
    if held:
        line += (
            f"; held-out RMS with it {held['rms_mm']:.4f} mm ({held['rows']} rows; the table's "
            "held-out row is the model's alone)"
        )
    return line


def model_label(described: dict) -> str:
    """A model's name from its description (``report.json``'s ``model``): the family, then its terms.

    Example:
        >>> model_label({"kind": "complete", "harmonics": {"order": 2, "joints": 6}})
        'complete+harmonics2'
        >>> model_label({"kind": "dh", "subset": "dh+frame+tool", "compliance": {}})
        'dh+frame+tool+compliance'
    """
    name = str(described.get("subset", described["kind"]))
    if "compliance" in described:
        name += "+compliance"
    if "harmonics" in described:
        name += f"+harmonics{described['harmonics']['order']}"
    if "drift" in described:
        name += f"+drift_{described['drift']['variable']}"
    return name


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
        f"- model: {model_label(report['model'])} ({report['identifiability']['rank']} of "
        f"{report['identifiability']['n_parameters']} parameters identifiable, condition number "
        f"{report['identifiability']['condition_number']:.3g}); method: {report['method']}, seed {report['seed']}",
        "",
        *residual_lines(res, "before"),
    ]
    lines += choice_lines(report)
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
