"""The human-readable report of a study run: Table 1 beside the paper's numbers."""

from __future__ import annotations

from pathlib import Path


def _row(label, stats, paper=None):
    cells = (
        [
            label,
            f"{stats['mean_mm']:.3f}",
            f"{stats['max_mm']:.3f}",
            f"{stats['trimmed_mean_mm']:.3f}",
        ]
        if "trimmed_mean_mm" in stats
        else [label, f"{stats['mean_mm']:.3f}", f"{stats['max_mm']:.3f}", "–"]
    )
    if paper:
        cells += [f"{paper['mean_mm']:.1f}", f"{paper['max_mm']:.1f}"]
    return "| " + " | ".join(cells) + " |"


def study_markdown(report: dict) -> str:
    """The human-readable report of a study: Table 1 beside the paper's numbers."""
    s, paper = report["summary"], report["paper"]
    loaded = any("payload_kg" in r for r in report["table1"])
    lines = [
        f"# Study `{report['name']}` (seed {report['seed']})",
        "",
        f"True robot: {report['truth']}. Model: {report['identification']['model']['kind']}, method "
        f"{report['identification']['method']}, {report['identification']['measurements']['rows']} poses.",
        "",
        "## Table 1: absolute position deviation, mm",
        "",
        "Like for like: a simulated cell with a known measurement frame and a purely geometric "
        "true robot (unless a payload section below says otherwise), against the paper's real "
        "cell; *conventional* here is the nominal model, the paper's is its hand-eye method.",
        "",
        "| trial | point | target (mm) | calibrated | conventional |"
        + (" payload kg |" if loaded else ""),
        "|---|---|---|---|---|" + ("---|" if loaded else ""),
    ]
    for r in report["table1"]:
        t = ", ".join(f"{v:.1f}" for v in r["target_mm"])
        lines.append(
            f"| {r['trial']} | {r['point']} | ({t}) | {r['calibrated_mm']:.3f} | {r['conventional_mm']:.3f} |"
            + (f" {r['payload_kg']:.2f} |" if loaded else "")
        )
    lines += [
        "",
        "| | mean | max | trimmed mean | paper mean | paper max |",
        "|---|---|---|---|---|---|",
        _row("calibrated", s["calibrated"], paper["calibrated"]),
        _row("conventional", s["conventional"], paper["conventional"]),
        "",
        "## ISO 9283 at the targets, mm",
        "",
        "| point | model | AP | RP |",
        "|---|---|---|---|",
    ]
    for point, per in report["iso9283"].items():
        for model, v in per.items():
            lines.append(f"| {point} | {model} | {v['AP_mm']:.3f} | {v['RP_mm']:.3f} |")
    lines += _payload_lines(report)
    lines += _budget_lines(report)
    lines += _planning_lines(report.get("planning"))
    lines += _vision_lines(report.get("vision"))
    lines += [
        "",
        "![trials](trials.png) ![workspace](workspace.png)",
        "",
        "![offsets](offsets.png)",
    ]
    if report["identification"]["ga"]:
        lines.append("![GA convergence](convergence.png)")
    if report.get("vision"):
        lines.append("![vision](vision.png)")
    return "\n".join(lines) + "\n"


def _budget_lines(report: dict) -> list[str]:
    """Where the remaining error comes from: static error, noise-free fit, models, strategies."""
    budget = report["error_budget"]
    ws = report["workspace"]
    sigma = budget.get("predicted_sigma_mm") or {}
    lines = [
        "",
        "## Where the remaining error comes from",
        "",
        "- static error of the calibrated model at the targets (no repeatability), beside the "
        "fit's predicted uncertainty σ there: "
        + ", ".join(
            f"{k} {v:.4f} mm (σ {_mm(sigma.get(k))})" for k, v in budget["static_error_mm"].items()
        ),
        "- the same fit on noise-free measurements (what the model structure leaves): "
        + ", ".join(f"{k} {v:.4f} mm" for k, v in budget["noise_free_fit_static_error_mm"].items()),
        f"- robot repeatability per trial: sigma {budget['repeatability_sigma_mm']:.4f} mm per axis",
        f"- over {ws['poses']} random feasible configurations: RMS {ws['before']['rms_mm']:.3f} mm before, "
        f"{ws['after']['rms_mm']:.4f} mm after",
    ]
    for kind, c in report["model_comparison"].items():
        lines.append(
            f"- the `{kind}` model on the same data: static error "
            + ", ".join(f"{k} {v:.3f} mm" for k, v in c["static_error_mm"].items())
            + f", workspace RMS {c['workspace_rms_mm']:.3f} mm"
        )
    gap = report["strategies"]
    lines.append(
        f"- strategies `{gap['used']}` and `{gap['other']}` end up "
        + ", ".join(f"{k} {v:.4f} mm" for k, v in gap["gap_mm"].items())
        + " apart"
    )
    return lines


def _mm(value) -> str:
    """A figure in mm, or a dash where there is none."""
    return "–" if value is None else f"{value:.4f} mm"


def _planning_lines(planning: dict | None) -> list[str]:
    """Planned beside random poses: predicted σ and measured static error at the targets."""
    if not planning:
        return []
    lines = [
        "",
        f"## Planned poses ({planning['poses']} of {planning['candidates']} feasible candidates, "
        f"criterion `{planning['criterion']}`) beside random feasible ones",
        "",
        "| poses | target | predicted σ (fit) | measured static error | first-order σ (plan) |",
        "|---|---|---|---|---|",
    ]
    first = planning["first_order"]["methods"]
    for label, method in (("planned", "ga"), ("random", "random")):
        part = planning[label]
        for name, error in part["static_error_mm"].items():
            plan_sigma = first[method]["sigma_mm"].get(name)
            lines.append(
                f"| {label} | {name} | {_mm(part['predicted_sigma_mm'].get(name))} | "
                f"{error:.4f} mm | {_mm(plan_sigma)} |"
            )
    lines.append("")
    lines.append(
        "First-order predicted RMS at the targets per method (nominal noise): "
        + ", ".join(f"{m} {v['targets_mm']:.4f} mm" for m, v in first.items())
        + " (random: the median of 21 draws)."
    )
    return lines


def _vision_lines(vision: dict | None) -> list[str]:
    """The pick loop's table and summary, if the study had a camera."""
    lines: list[str] = []
    if vision:
        lines += [
            "",
            "## Vision chain: pick loop through the hand-eye homography, mm",
            "",
            "| trial | point | calibrated | conventional |",
            "|---|---|---|---|",
        ]
        for r in vision["table"]:
            lines.append(
                f"| {r['trial']} | {r['point']} | {r['calibrated_mm']:.3f} | {r['conventional_mm']:.3f} |"
            )
        lines += [
            "",
            "| | mean (all picks) | max (all picks) | mean at targets | H reprojection RMS px | H back-projection RMS mm |",
            "|---|---|---|---|---|---|",
        ]
        for key in ("calibrated", "conventional"):
            v, h = vision["summary"][key], vision["homography"][key]
            lines.append(
                f"| {key} | {v['mean_mm']:.3f} | {v['max_mm']:.3f} | {v['targets_mean_mm']:.3f} | {h['reprojection_rms_px']:.3f} | {h['back_projection_rms_mm']:.3f} |"
            )
        lines.append(f"\nPixel-noise floor of a pick: {vision['noise_floor_mm']:.3f} mm mean.")
    return lines


def _payload_lines(report: dict) -> list[str]:
    """The products carried and the joint compliances: true and fitted, if any."""
    payload = report.get("payload")
    if not payload:
        return []
    span = payload["payload_kg"]
    truth = payload["truth_compliance_rad_per_nm"]
    fitted = {
        j["joint"]: j for j in report["identification"].get("compliance", {}).get("joints", [])
    }
    lines = [
        "",
        "## Payload and joint compliance",
        "",
        "- payloads: "
        + (f"{span[0]:g}-{span[1]:g} kg, one per pose and per trial" if span else "none")
        + f"; static figures carry {payload['static_payload_kg']:g} kg",
        "- calibrated model: " + ("compliant (joint compliances fitted)" if fitted else "rigid"),
        "",
        "| joint | true, rad/Nm | fitted, rad/Nm | status |",
        "|---|---|---|---|",
    ]
    for j in range(1, 7):
        true = f"{truth[j - 1]:.3g}" if truth else "0 (rigid)"
        row = fitted.get(j)
        value = f"{row['compliance_rad_per_nm']:.3g}" if row else "–"
        lines.append(f"| {j} | {true} | {value} | {row['status'] if row else 'not fitted'} |")
    return lines


def table1_csv(rows: list[dict]) -> str:
    """Table 1 as CSV: one line per trial (targets in mm, and the payload if any has one)."""
    payload = any("payload_kg" in r for r in rows)
    lines = ["trial,point,target_x_mm,target_y_mm,target_z_mm,calibrated_mm,conventional_mm"]
    lines[0] += ",payload_kg" if payload else ""
    for r in rows:
        cells = [str(r["trial"]), r["point"], *map(repr, r["target_mm"])]
        cells += [repr(r["calibrated_mm"]), repr(r["conventional_mm"])]
        lines.append(",".join(cells + ([repr(r["payload_kg"])] if payload else [])))
    return "\n".join(lines) + "\n"


def write_study_pages(folder: Path, report: dict) -> None:
    """``report.md`` and the self-contained ``report.html`` of a study folder."""
    from ._html import write_report_html

    text = study_markdown(report)
    (folder / "report.md").write_text(text, encoding="utf-8")
    write_report_html(folder, f"Study {report['name']}", text)
