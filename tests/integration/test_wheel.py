"""The wheel works anywhere: built from the checkout, installed in a fresh venv, run elsewhere.

``pip wheel --no-deps`` builds the wheel from a copy of the package's files; it goes into
a new virtual environment and runs from a folder outside the repository with no
``../shared`` beside it: ``study run`` (the shipped ``configs/paper.toml``, the
factory-like truth, no data files) and the UR10e calibration of the README (when the
real file is in ``$STUDY_SHARED_DATA`` or ``../shared/data``). Both must write the same
results as the checkout.

The venv's dependencies come from the interpreter running the tests (a ``.pth`` file
naming its site-packages; quick, offline), or, with ``STUDY_WHEEL_DEPS=index``, from
the package index. ``study`` itself always comes from the wheel: the tests check where
it was imported from. Marked ``wheel``: ``python -m pytest -m "not wheel"`` leaves
them out; ``.ci/run`` runs them.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest
from helpers import data_file

REPO = Path(__file__).resolve().parents[2]
#: What the wheel is built from (copied, so that no stale build/ of the checkout leaks in).
SOURCES = ("pyproject.toml", "README.md", "study", "robots", "configs", "docs")
DEPS_ENV = "STUDY_WHEEL_DEPS"
UR10E_FILE = "figaroh_ur10e_calibration.csv"
UR10E_ARGS = [
    "--mapping",
    "figaroh_ur10e",
    "--measurement-frame",
    "unknown",
    "--tool-point",
    "unknown",
    "--model",
    "auto",
    "--holdout",
    "0.3043",
    "--seed",
    "2",
]
#: Whole-command limit, s (a study run takes about 4 s; pip about 10 s).
COMMAND_TIMEOUT_S = 600


def _run(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    """Run a command; on failure, fail the test with its output."""
    done = subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S
    )
    if done.returncode != 0:
        pytest.fail(
            f"{' '.join(map(str, args))} exited {done.returncode}:\n{done.stdout}\n{done.stderr}"
        )
    return done


def _clean_env(**extra: str) -> dict[str, str]:
    """The environment without anything that points at the checkout or at data."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "STUDY_SHARED_DATA")}
    env.pop("VIRTUAL_ENV", None)
    return {**env, **extra}


def _normalised(path: Path) -> str:
    """A JSON output with its file paths reduced to their names."""
    return re.sub(r'"(/[^"]*/)([^"/]+)"', r'"\2"', path.read_text(encoding="utf-8"))


def _give_dependencies(site_packages: Path) -> None:
    """Give a venv this interpreter's packages, but not an editable ``study``.

    Writes a module that adds this interpreter's site-packages folders and runs their
    ``.pth`` files (compiled packages such as Pinocchio's cmeel prefix are found through
    them), except setuptools' ``__editable__`` ones, which would point ``study`` back at
    the checkout; and a ``.pth`` file that imports it at start-up.
    """
    folders = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    (site_packages / "_study_test_dependencies.py").write_text(
        "import os\nimport site\nimport sys\n\n"
        f"for folder in {folders!r}:\n"
        "    sys.path.append(folder)\n"
        "    for name in sorted(os.listdir(folder)):\n"
        "        if name.endswith('.pth') and not name.startswith('__editable__'):\n"
        "            site.addpackage(folder, name, set())\n"
    )
    (site_packages / "_study_test_dependencies.pth").write_text("import _study_test_dependencies\n")


@pytest.fixture(scope="module")
def venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv with the wheel installed; returns its bin folder."""
    root = tmp_path_factory.mktemp("wheel")
    source, wheels = root / "source", root / "wheels"
    source.mkdir()
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(
                REPO / name, source / name, ignore=shutil.ignore_patterns("__pycache__")
            )
        else:
            shutil.copy2(REPO / name, source / name)
    env = _clean_env()
    _run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(source), "-w", str(wheels)],
        root,
        env,
    )
    (wheel,) = wheels.glob("study-*.whl")
    _run([sys.executable, "-m", "venv", "--without-pip", str(root / "venv")], root, env)
    bin_dir = root / "venv" / "bin"
    pip = [sys.executable, "-m", "pip", "--python", str(bin_dir / "python"), "install", "-q"]
    if os.environ.get(DEPS_ENV) == "index":
        _run([*pip, str(wheel)], root, env)
    else:
        purelib = _run(
            [
                str(bin_dir / "python"),
                "-c",
                "import sysconfig; print(sysconfig.get_paths()['purelib'])",
            ],
            root,
            env,
        ).stdout.strip()
        _give_dependencies(Path(purelib))
        _run([*pip, "--no-deps", str(wheel)], root, env)
    return bin_dir


def test_pyproject_lists_every_subpackage() -> None:
    """Every folder of study/ with an __init__.py is in pyproject's explicit package list."""
    listed = set(
        tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    on_disk = {
        ".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "study").rglob("__init__.py")
    }
    assert on_disk - listed == set(), (
        f"add to [tool.setuptools] packages: {sorted(on_disk - listed)}"
    )
    shipped = {
        "study._share.robots",
        "study._share.robots.ur10e",
        "study._share.configs",
        "study._share.configs.mappings",
        "study._share.docs",
        "study._share.docs.cli",
    }
    assert listed - on_disk == shipped


@pytest.mark.wheel
def test_the_installed_package_is_the_wheel(venv: Path, tmp_path: Path) -> None:
    """study and its robots and configs resolve inside the venv, not in the checkout."""
    probe = (
        "import study, study.resources as r; "
        "print(study.__file__); print(r.robots_dir()); print(r.configs_dir()); print(r.data_dir())"
    )
    lines = _run([str(venv / "python"), "-c", probe], tmp_path, _clean_env()).stdout.split()
    package, robots, configs, data = (Path(line) for line in lines)
    assert package.is_relative_to(venv.parent), package
    assert robots == package.parent / "_share" / "robots"
    assert configs == package.parent / "_share" / "configs"
    assert str(data) == "None"
    assert (robots / "ur10e" / "ur10e.urdf").is_file()
    assert (configs / "mappings" / "figaroh_ur10e.toml").is_file()


@pytest.mark.wheel
def test_shipped_configs_and_docs_from_the_wheel(venv: Path, tmp_path: Path) -> None:
    """From a folder outside the repository: configs by name or repository path, and the docs
    that help texts point to (``study help``), all from inside the installed package."""
    probe = (
        "from study.experiment import resolve_config_path as r; "
        "print(r('paper_payload')); print(r('configs/paper_payload.toml'))"
    )
    env = _clean_env()
    by_name, by_path = _run([str(venv / "python"), "-c", probe], tmp_path, env).stdout.split()
    assert by_name == by_path and Path(by_name).is_relative_to(venv.parent), by_name
    assert Path(by_name).read_bytes() == (REPO / "configs" / "paper_payload.toml").read_bytes()
    page = _run([str(venv / "study"), "help", "measurements"], tmp_path, env).stdout
    assert page == (REPO / "docs" / "measurements.md").read_text(encoding="utf-8")
    topics = _run([str(venv / "study"), "help"], tmp_path, env).stdout
    assert "cli/calibrate" in topics and "measurements" in topics
    usage = _run([str(venv / "study"), "calibrate", "--help"], tmp_path, env).stdout
    assert "study help measurements" in " ".join(usage.split()) and "docs/" not in usage


@pytest.mark.wheel
def test_study_run_from_the_wheel_matches_the_checkout(venv: Path, tmp_path: Path) -> None:
    """The default ``study run`` needs no data files and writes the checkout's Table 1."""
    _run([str(venv / "study"), "run", "--out", "wheel", "--quiet"], tmp_path, _clean_env())
    checkout = _clean_env(PYTHONPATH=str(REPO))
    _run([sys.executable, "-m", "study", "run", "--out", "checkout", "--quiet"], tmp_path, checkout)
    wheel_report = json.loads((tmp_path / "wheel" / "report.json").read_text())
    checkout_report = json.loads((tmp_path / "checkout" / "report.json").read_text())
    assert wheel_report["truth"].startswith("factory-like")
    assert wheel_report["summary"] == checkout_report["summary"]
    table = "table1.csv"
    assert (tmp_path / "wheel" / table).read_bytes() == (tmp_path / "checkout" / table).read_bytes()


@pytest.mark.wheel
def test_ur10e_calibration_from_the_wheel_matches_the_checkout(venv: Path, tmp_path: Path) -> None:
    """The README's UR10e command, run from the wheel, gives the checkout's parameters."""
    measurements = data_file(UR10E_FILE)
    args = ["calibrate", "--robot", "ur10e", "--measurements", str(measurements), *UR10E_ARGS]
    _run([str(venv / "study"), *args, "--out", "wheel"], tmp_path, _clean_env())
    checkout = _clean_env(PYTHONPATH=str(REPO))
    _run([sys.executable, "-m", "study", *args, "--out", "checkout"], tmp_path, checkout)
    for name in ("parameters.json", "report.json"):
        assert _normalised(tmp_path / "wheel" / name) == _normalised(
            tmp_path / "checkout" / name
        ), name
