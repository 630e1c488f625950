"""Same inputs and seed, same bytes; and an interrupted run leaves nothing behind.

Each command runs twice, each time in its own fresh folder with the same relative paths,
as a user would rerun it. Only ``timing.json`` may differ.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import run_cli, small_config_text

ALLOWED_TO_DIFFER = {"timing.json"}
SIMULATE = ["simulate", "--robot", "ur5", "--truth", "factory-like:seed=1", "--poses", "30"]
SIMULATE += ["--noise-mm", "0.02", "--seed", "1", "--out", "good.csv"]


def files_of(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def assert_same_outputs(a: Path, b: Path, must_match: tuple[str, ...]) -> None:
    files_a, files_b = files_of(a), files_of(b)
    assert files_a.keys() == files_b.keys()
    for name in must_match:
        assert name in files_a, name
    differ = sorted(name for name in files_a if files_a[name] != files_b[name])
    assert all(Path(name).name in ALLOWED_TO_DIFFER for name in differ), differ


@pytest.fixture(scope="module")
def twice(tmp_path_factory) -> tuple[Path, Path]:
    """Two fresh folders, each with good.csv from the same 'study simulate' command."""
    folders = tmp_path_factory.mktemp("first"), tmp_path_factory.mktemp("second")
    for folder in folders:
        run_cli(SIMULATE, folder, check=True)
    return folders


def test_simulate_is_byte_identical(twice):
    first, second = twice
    assert (first / "good.csv").read_bytes() == (second / "good.csv").read_bytes()


def test_calibrate_ga_lm_is_byte_identical(twice):
    for folder in twice:
        args = ["calibrate", "--robot", "ur5", "--measurements", "good.csv", "--out", "cal"]
        run_cli([*args, "--method", "ga+lm", "--seed", "3", "--quiet"], folder, check=True)
    first, second = (folder / "cal" for folder in twice)
    assert_same_outputs(first, second, ("parameters.json", "report.json"))


def test_run_is_byte_identical(twice):
    for folder in twice:
        (folder / "small.toml").write_text(small_config_text(), encoding="utf-8")
        run_cli(["run", "small.toml", "--out", "run", "--seed", "5", "--quiet"], folder, check=True)
    first, second = (folder / "run" for folder in twice)
    assert_same_outputs(first, second, ("report.json", "table1.csv", "timing.json"))


@pytest.mark.parametrize("delay_s", [0.0, 1.0], ids=["at-start", "mid-way"])
def test_interrupted_run_leaves_nothing(tmp_path, delay_s):
    """Ctrl-C (SIGINT) once the temporary folder exists: no target, no temporary folder."""
    (tmp_path / "small.toml").write_text(small_config_text(generations=300), encoding="utf-8")
    process = subprocess.Popen(
        [sys.executable, "-m", "study", "run", "small.toml", "--out", "OUT", "--quiet"],
        cwd=tmp_path,
        env=dict(os.environ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".OUT.partial-*")):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "no temporary folder appeared"
            time.sleep(0.01)
        time.sleep(delay_s)
        assert process.poll() is None, "the run ended before it could be interrupted"
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    # 130, or killed by SIGINT (a shell shows 130 too): CPython exits by SIGINT when the
    # interrupt landed inside an extension's PyRun_* call (e.g. while importing), even
    # though the command line caught it and returned 130.
    assert process.returncode in (130, -signal.SIGINT), stderr
    assert "Traceback" not in stdout + stderr
    assert stderr.strip() == "study run: interrupted; nothing was written"
    assert not (tmp_path / "OUT").exists()
    assert not list(tmp_path.glob(".OUT.*")), "a temporary folder remains"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml"]


def test_swallowed_interrupt_still_writes_nothing(monkeypatch, capsys, tmp_path):
    """A Ctrl-C that a library swallows (CasADi's callbacks do) still stops the output."""
    import study.cli
    import study.cli._check
    from study.export import output_folder

    def swallowing(args):
        with output_folder(tmp_path / "OUT") as folder:
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1)  # the handler runs here
            except KeyboardInterrupt:
                pass  # what the library does
            (folder / "report.json").write_text("{}\n", encoding="utf-8")
        return 0

    monkeypatch.setattr(study.cli._check, "run", swallowing)
    assert study.cli.main(["check"]) == 130
    assert capsys.readouterr().err.strip() == "study check: interrupted; nothing was written"
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
