"""``study run SWEEP.toml --scheduler local``: a sweep on a Dask LocalCluster gives the
same files as ``--workers`` (each point seeded by its config). Dask distributed is the
optional extra ``.[dask]``, which .ci/run installs; without it the test is skipped."""

from __future__ import annotations

import importlib.util
import re

import pytest
from helpers import run_cli, small_config_text

needs_dask = pytest.mark.skipif(
    importlib.util.find_spec("distributed") is None,
    reason="Dask distributed is not installed (pip install -e '.[dask]'; .ci/run installs it)",
)


@needs_dask
def test_local_cluster_gives_the_reports_of_the_workers(tmp_path):
    text = re.sub(r"(?m)^seed = \d+", "seed = [3, 4]", small_config_text(poses=20, generations=20))
    (tmp_path / "sweep.toml").write_text(text, encoding="utf-8")
    done = run_cli(["run", "sweep.toml", "--out", "pool", "--workers", "1", "--quiet"], tmp_path)
    assert done.returncode == 0, done.stderr
    args = ["run", "sweep.toml", "--out", "dask", "--scheduler", "local", "--workers", "2"]
    done = run_cli([*args, "--quiet"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert "on the Dask scheduler local" in done.stdout
    files = sorted(p.relative_to(tmp_path / "pool") for p in (tmp_path / "pool").rglob("*.json"))
    assert len(files) >= 3  # sweep.json and a report.json per point
    assert (
        sorted(p.relative_to(tmp_path / "dask") for p in (tmp_path / "dask").rglob("*.json"))
        == files
    )
    same = [str(f) for f in files if f.name != "timing.json"]  # wall times differ
    for name in [*same, "summary.csv"]:
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "pool" / name).read_bytes(), (
            name
        )


def test_unreachable_scheduler_writes_nothing(tmp_path):
    text = re.sub(r"(?m)^seed = \d+", "seed = [3, 4]", small_config_text(poses=20, generations=20))
    (tmp_path / "sweep.toml").write_text(text, encoding="utf-8")
    done = run_cli(
        ["run", "sweep.toml", "--out", "OUT", "--scheduler", "tcp://127.0.0.1:9", "--quiet"],
        tmp_path,
    )
    assert done.returncode == 2, done.stderr
    assert (
        len(done.stderr.strip().splitlines()) == 1
        and "--scheduler tcp://127.0.0.1:9" in done.stderr
    )
    assert not (tmp_path / "OUT").exists()
