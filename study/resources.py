"""Where the package's own files are: robots, configs, column mappings, and real data.

One resolver for every file the package ships or reads by name. The robot descriptions
(``robots/``) and the configs (``configs/``, with ``configs/mappings/``) live at the top
of the repository; a wheel carries them inside the package as ``study/_share/robots`` and
``study/_share/configs`` (a setuptools package-dir mapping in ``pyproject.toml``). Either
way the same call finds them:

- installed from a wheel: ``<site-packages>/study/_share/<name>``;
- a checkout or an editable install: ``<repository>/<name>``.

The documentation (``docs/*.md`` and ``docs/cli/*.md``) ships the same way, as
``study/_share/docs``: ``study help TOPIC`` prints one page (:func:`doc_topics`).

Real data files (factory calibrations, FIGAROH's files) are never shipped: they are read
from a folder the user gives, ``$STUDY_SHARED_DATA``, or, in this repository's checkout,
``../shared/data`` beside it.

Example:
    >>> from study.resources import robots_dir, configs_dir
    >>> (robots_dir() / "ur5.toml").is_file(), (configs_dir() / "paper.toml").is_file()
    (True, True)
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = [
    "DATA_ENV",
    "configs_dir",
    "data_dir",
    "doc_topics",
    "docs_dir",
    "shipped_config",
    "find_data_file",
    "mappings_dir",
    "robots_dir",
]

#: The environment variable naming a folder of real data files.
DATA_ENV = "STUDY_SHARED_DATA"

_PACKAGE = Path(__file__).resolve().parent


def _shipped(name: str) -> Path:
    """The folder ``name`` of the wheel, else of the checkout the package sits in."""
    installed = _PACKAGE / "_share" / name
    if installed.is_dir():
        return installed
    return _PACKAGE.parent / name


def robots_dir() -> Path:
    """The folder of robot descriptions (``<name>.toml`` and their URDFs)."""
    return _shipped("robots")


def configs_dir() -> Path:
    """The folder of study configs (``paper.toml``)."""
    return _shipped("configs")


def docs_dir() -> Path:
    """The folder of the documentation (``<topic>.md``, ``cli/<command>.md``)."""
    return _shipped("docs")


def doc_topics() -> dict[str, Path]:
    """Each documentation page by topic: ``measurements``, ``cli/calibrate``, ...

    Example:
        >>> topics = doc_topics()
        >>> topics["measurements"].name, topics["cli/calibrate"].name
        ('measurements.md', 'calibrate.md')
    """
    folder = docs_dir()
    pages = sorted(folder.glob("*.md")) + sorted(folder.glob("cli/*.md"))
    return {page.relative_to(folder).with_suffix("").as_posix(): page for page in pages}


def shipped_config(name: str | Path) -> Path | None:
    """A shipped study config by name or by its repository path; None when neither.

    The name is ``paper_payload`` or ``configs/paper_payload.toml``.

    Example:
        >>> shipped_config("paper_payload").name, shipped_config("configs/paper.toml").name
        ('paper_payload.toml', 'paper.toml')
        >>> shipped_config("elsewhere/paper.toml") is None
        True
    """
    parts = Path(name).parts
    if len(parts) == 2 and parts[0] == "configs":
        parts = parts[1:]
    if len(parts) != 1:
        return None
    stem = parts[0][: -len(".toml")] if parts[0].endswith(".toml") else parts[0]
    path = configs_dir() / f"{stem}.toml"
    return path if path.is_file() else None


def mappings_dir() -> Path:
    """The folder of column mappings (``<name>.toml``)."""
    return configs_dir() / "mappings"


def _beside_checkout() -> list[Path]:
    """``shared/data`` beside the checkout the package sits in; none for an installed one."""
    if not (_PACKAGE.parent / "pyproject.toml").is_file():
        return []
    return [_PACKAGE.parent.parent / "shared" / "data"]


def data_dir() -> Path | None:
    """The folder of real data: ``$STUDY_SHARED_DATA``, else ``shared/data`` beside the checkout.

    Returns:
        The folder, or None when neither is there (an installed package with no data).
    """
    if os.environ.get(DATA_ENV):
        return Path(os.environ[DATA_ENV])
    beside = [folder for folder in _beside_checkout() if folder.is_dir()]
    return beside[0] if beside else None


def find_data_file(name: str) -> tuple[Path | None, list[Path]]:
    """A real data file by name, and the folders that were looked in.

    Args:
        name: the file's name, e.g. ``"ur_real_calibration_ur5_tungkw.yaml"``.

    Returns:
        ``(path, looked_in)``: the file, or None when it is not found, and the folders
        searched (for an error message that says where it looked; empty for an installed
        package with ``$STUDY_SHARED_DATA`` unset).
    """
    looked = []
    if os.environ.get(DATA_ENV):
        looked.append(Path(os.environ[DATA_ENV]))
    looked += _beside_checkout()
    for folder in looked:
        if (folder / name).is_file():
            return folder / name, looked
    return None, looked
