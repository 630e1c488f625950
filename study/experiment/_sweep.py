"""Study runs: one config, or a grid of them in parallel worker processes.

A sweep writes each grid point into its own folder (whole or not at all), so a sweep
that is stopped and restarted carries on from the runs already finished. Results do not
depend on the number of workers: each point is seeded by its own config.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from pathlib import Path

from study.export import output_folder, write_json

from ._config import StudyConfig, grid_label, sweep_keys
from ._study import Study, write_study

SUMMARY_FIELDS = (
    "label",
    "calibrated_mean_mm",
    "calibrated_max_mm",
    "conventional_mean_mm",
    "conventional_max_mm",
    "workspace_after_rms_mm",
)


def run_study(
    config: StudyConfig,
    out: Path,
    force: bool,
    progress: bool,
    figures: Callable | None = None,
) -> dict:
    """Run one study and write its folder; return its report.

    Args:
        config: the study.
        out: the folder to write (whole or not at all).
        force: replace an existing folder.
        progress: show a progress bar.
        figures: draws the plots and scene into the folder,
            ``figures(folder, report, artefacts, study)``: :func:`study.viz.study_figures`.
    """
    start = time.perf_counter()
    with output_folder(out, force) as folder:
        study = Study(config, progress=progress)
        report, artefacts = study.run()
        study.timing["total_s"] = round(time.perf_counter() - start, 6)
        write_study(folder, report, artefacts, study, figures)
    return report


def _print_summary(report: dict, out: Path) -> None:
    s = report["summary"]
    print(f"study {report['name']} (seed {report['seed']}): wrote {out}")
    print("              mean mm   max mm   trimmed mm   (paper: mean / max)")
    for key in ("calibrated", "conventional"):
        p = report["paper"][key]
        print(
            f"  {key:<12}{s[key]['mean_mm']:>8.3f}{s[key]['max_mm']:>9.3f}{s[key]['trimmed_mean_mm']:>13.3f}   ({p['mean_mm']} / {p['max_mm']})"
        )
    if report.get("vision"):
        v = report["vision"]["summary"]
        print(
            f"  pick loop   calibrated {v['calibrated']['mean_mm']:.3f} mm mean, conventional {v['conventional']['mean_mm']:.3f} mm mean"
        )


def run_one(
    config: StudyConfig, out: Path, force: bool, progress: bool, figures: Callable | None = None
) -> int:
    """Run one study, write its folder and print its summary; return the exit status 0."""
    report = run_study(config, out, force, progress, figures)
    _print_summary(report, out)
    return 0


def _summary_row(label: str, report: dict) -> dict:
    s = report["summary"]
    return {
        "label": label,
        "calibrated_mean_mm": s["calibrated"]["mean_mm"],
        "calibrated_max_mm": s["calibrated"]["max_mm"],
        "conventional_mean_mm": s["conventional"]["mean_mm"],
        "conventional_max_mm": s["conventional"]["max_mm"],
        "workspace_after_rms_mm": report["workspace"]["after"]["rms_mm"],
    }


def _grid_job(args):
    config, path, figures = args
    import json

    if (path / "report.json").is_file():  # finished by an earlier, interrupted sweep
        return json.loads((path / "report.json").read_text(encoding="utf-8")), True
    return run_study(config, path, force=True, progress=False, figures=figures), False


#: ``--scheduler local``: a Dask ``LocalCluster`` of ``workers`` processes, one thread each.
LOCAL_SCHEDULER = "local"


def _dask_client(stack: ExitStack, workers: int, scheduler: str):
    """A Dask distributed client, closed with ``stack``.

    On a scheduler's address, or on a ``LocalCluster`` of ``workers`` single-threaded
    processes for ``"local"``.

    Raises:
        ConfigError: Dask is not installed, or the scheduler cannot be reached.
    """
    from study.errors import ConfigError

    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            f"--scheduler {scheduler}: needs Dask distributed; install the extra: "
            "pip install 'study[dask]' (or pip install 'dask[distributed]')"
        ) from None
    if scheduler == LOCAL_SCHEDULER:
        cluster = stack.enter_context(
            LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None)
        )
        return stack.enter_context(Client(cluster))
    try:
        return stack.enter_context(Client(scheduler, timeout=SCHEDULER_TIMEOUT_S))
    except (OSError, TimeoutError, ValueError) as error:
        raise ConfigError(
            f"--scheduler {scheduler}: cannot reach the Dask scheduler ({error}); "
            "expected an address such as tcp://host:8786, or 'local'"
        ) from None


#: Seconds to wait for a Dask scheduler's answer.
SCHEDULER_TIMEOUT_S = 10


def run_sweep(
    base: StudyConfig,
    grid: list[StudyConfig],
    out: Path,
    force: bool,
    workers: int | None,
    progress: bool,
    figures: Callable | None = None,
    sweep_figure: Callable | None = None,
    scheduler: str | None = None,
) -> int:
    """Run every grid point (resuming finished ones) and write a summary CSV and plot.

    The points run in ``workers`` local processes, or, given ``scheduler`` (a Dask
    scheduler's address, or ``"local"`` for a ``LocalCluster`` of ``workers`` processes),
    on Dask distributed: the same reports either way, each point seeded by its config.
    """
    from tqdm import tqdm

    with ExitStack() as stack:  # the cluster first: nothing is written if it fails
        workers = workers or base.workers
        client = None if scheduler is None else _dask_client(stack, workers, scheduler)
        out = Path(out)
        if out.exists() and force:
            import shutil

            shutil.rmtree(out)
        (out / "runs").mkdir(parents=True, exist_ok=True)
        jobs = [(config, out / "runs" / grid_label(config, base), figures) for config in grid]
        if client is None:
            results = stack.enter_context(ProcessPoolExecutor(max_workers=workers)).map(
                _grid_job, jobs
            )
        else:
            results = (f.result() for f in client.map(_grid_job, jobs, pure=False))
        reports, resumed = [], 0
        for report, was_done in tqdm(results, total=len(jobs), desc="sweep", disable=not progress):
            reports.append(report)
            resumed += was_done
    keys = sweep_keys(base)
    text = io.StringIO()
    fields = [key for _, key, _ in keys] + list(SUMMARY_FIELDS)
    writer = csv.DictWriter(text, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for (config, path, _), report in zip(jobs, reports, strict=True):
        row = _summary_row(path.name, report)
        for section, key, _ in keys:
            row[key] = getattr(getattr(config, section), key) if section else getattr(config, key)
        writer.writerow(row)
    (out / "summary.csv").write_text(text.getvalue(), encoding="utf-8")
    write_json(
        out / "sweep.json",
        {"points": len(jobs), "swept": [f"{s}.{k}" if s else k for s, k, _ in keys]},
    )
    if sweep_figure is not None:
        sweep_figure([config for config, _, _ in jobs], reports, out / "sweep.png")
    where = f"with {workers} workers" if scheduler is None else f"on the Dask scheduler {scheduler}"
    print(f"sweep of {len(jobs)} runs ({resumed} resumed) {where}: wrote {out / 'summary.csv'}")
    return 0


__all__ = ["run_one", "run_study", "run_sweep"]
