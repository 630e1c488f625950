"""What a calibration folder keeps for a new measurement's uncertainty, and its residual map.

``new_measurement.json``: the leftover variance τ² per axis (m²) that k-fold
cross-validation on the training rows found (:mod:`study.calibration._newmeasure`), so
that ``predict`` and ``compensate`` give σ_new. ``residual_map.npz``: a
:class:`study.calibration.ResidualMap` as plain arrays (training inputs, dual weights,
hyperparameters, output scaling) and a 0-d string array ``frame``, read with
``allow_pickle=False``: a folder received from someone else runs no code. The map is kept
in the robot's base frame (``frame = "base"``: the arm's error, which does not turn with
the tracker); ``predict`` turns it into the folder's device frame, so a folder written by
``study register`` applies it with the new station's rotation. A tampered or truncated
file, or one without ``frame`` (a map in the old station's device frame, written before
maps were kept in the base frame), is a one-line :class:`~study.errors.ConfigError`; so is
a missing one where ``new_measurement.json`` says its τ² was fitted beside a map (without
it, predictions would lose the map's correction and σ_new its variance, silently).

Example:
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> from study.calibration import fit_residual_map
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> rng = np.random.default_rng(0)
    >>> q = rng.uniform(-3, 3, (30, 6))
    >>> fitted = fit_residual_map(q, 1e-4 * np.sin(q[:, :3]), seed=0, rotation=np.eye(3))
    >>> write_residual_map(folder, fitted)
    >>> again = load_residual_map(folder)
    >>> bool(np.abs(again.predict(q)[0] - fitted.predict(q)[0]).max() < 1e-12)
    True
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from study.errors import ConfigError

from ._atomic import write_json

NEW_MEASUREMENT_FILE = "new_measurement.json"
RESIDUAL_MAP_FILE = "residual_map.npz"
#: The arrays of ``residual_map.npz`` and their number of dimensions.
_ARRAYS = {
    "inputs": 2,
    "alpha": 2,
    "constant": 0,
    "length_scales": 1,
    "noise": 0,
    "y_mean": 1,
    "y_std": 1,
}
#: The frame of every map ``residual_map.npz`` keeps (its ``frame`` array).
STORED_FRAME = "base"


def write_new_measurement(
    folder: Path, tau2_m2: np.ndarray, summary: dict[str, Any], residual_map: bool = False
) -> None:
    """Write ``new_measurement.json``: τ² per axis (m²), the CV it came from, a map's flag.

    ``residual_map``: τ² was fitted beside a residual map, so the folder needs its
    ``residual_map.npz`` (whose variance τ² leaves out).
    """
    write_json(
        Path(folder) / NEW_MEASUREMENT_FILE,
        {
            "leftover_variance_m2_per_axis": np.asarray(tau2_m2, float),
            "leftover_sigma_mm_per_axis": np.sqrt(np.asarray(tau2_m2, float)) * 1e3,
            "residual_map": bool(residual_map),
            "cross_validation": summary,
        },
    )


def _map_expected(folder: Path) -> bool:
    """Whether the folder's ``new_measurement.json`` says τ² was fitted beside a map.

    Its ``residual_map`` key; a folder written before that key says it by its CV
    summary's ``with_map_mean_mm``. A missing or unreadable file expects none (its own
    loader reports it).
    """
    try:
        data = json.loads((folder / NEW_MEASUREMENT_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if not isinstance(data, dict):
        return False
    if "residual_map" in data:
        return data["residual_map"] is True
    summary = data.get("cross_validation")
    summary = summary.get("cross_validation") if isinstance(summary, dict) else None
    return isinstance(summary, dict) and "with_map_mean_mm" in summary


def load_new_measurement(folder: Path | str) -> np.ndarray | None:
    """τ² per axis (3,), m², from ``new_measurement.json``; None when the folder has none.

    Raises:
        ConfigError: the file is malformed (not JSON, a key missing, not 3 values >= 0).
    """
    path = Path(folder) / NEW_MEASUREMENT_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        tau2 = np.array(data["leftover_variance_m2_per_axis"], dtype=float)
    except (KeyError, TypeError, ValueError) as error:
        raise ConfigError(f"{path}: malformed ({type(error).__name__}: {error})") from None
    if tau2.shape != (3,) or not np.all(np.isfinite(tau2)) or np.any(tau2 < 0):
        raise ConfigError(f"{path}: expected 3 finite variances >= 0 (m²), one per axis")
    return tau2


def write_residual_map(folder: Path, fitted: Any) -> None:
    """Write ``residual_map.npz``: the map's arrays and its frame, uncompressed, no objects.

    Raises:
        ValueError: the map is not in the base frame (a bug: calibrate fits it there).
    """
    if fitted.frame != STORED_FRAME:
        raise ValueError(
            f"a residual map in the {fitted.frame} frame; only base-frame maps are kept"
        )
    arrays = {name: np.asarray(getattr(fitted, name), float) for name in _ARRAYS}
    with open(Path(folder) / RESIDUAL_MAP_FILE, "wb") as handle:
        np.savez(handle, **arrays, frame=np.array(STORED_FRAME))


def _check_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Refuse arrays of the wrong shapes or with non-finite values."""
    for name, ndim in _ARRAYS.items():
        if arrays[name].ndim != ndim or not np.all(np.isfinite(arrays[name])):
            raise ConfigError(f"{path}: array {name!r} is not a finite {ndim}-D array")
    rows, width = arrays["inputs"].shape
    consistent = (
        arrays["alpha"].shape == (rows, 3)
        and arrays["length_scales"].shape == (width,)
        and width % 2 == 0
        and arrays["y_mean"].shape == arrays["y_std"].shape == (3,)
        and float(arrays["constant"]) > 0
        and float(arrays["noise"]) >= 0
        and np.all(arrays["length_scales"] > 0)
    )
    if not consistent:
        raise ConfigError(
            f"{path}: the arrays do not fit together (inputs {arrays['inputs'].shape}, "
            f"alpha {arrays['alpha'].shape}, length_scales {arrays['length_scales'].shape})"
        )


def _check_frame(path: Path, frame: np.ndarray | None) -> None:
    """Refuse a map without its ``frame`` array, or one that is not ``"base"``."""
    if frame is None:
        raise ConfigError(
            f"{path}: no 'frame' array: a residual map in its station's device frame, written "
            "before maps were kept in the robot's base frame; calibrate again with --residual-map"
        )
    if frame.dtype.kind != "U" or frame.ndim != 0 or str(frame) != STORED_FRAME:
        found = repr(frame.tolist())[:40] if frame.size <= 3 else f"shape {frame.shape}"
        raise ConfigError(
            f"{path}: array 'frame' is {found}; expected the 0-D string {STORED_FRAME!r} "
            "(the robot's base frame)"
        )


def load_residual_map(folder: Path | str) -> Any:
    """The folder's :class:`study.calibration.ResidualMap`, or None when it has none.

    Raises:
        ConfigError: the file is not a readable NPZ of the expected float arrays, or it
            is missing where the folder's ``new_measurement.json`` was fitted with it.
    """
    from study.calibration import ResidualMap

    path = Path(folder) / RESIDUAL_MAP_FILE
    if not path.is_file():
        if _map_expected(Path(folder)):
            raise ConfigError(
                f"{path}: missing, while {NEW_MEASUREMENT_FILE} beside it was fitted with a "
                "residual map (the calibration kept one); expected the file 'study calibrate' "
                "wrote: put it back, or calibrate again"
            )
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: np.asarray(data[name], dtype=float) for name in _ARRAYS}
            frame = data["frame"] if "frame" in data.files else None
    except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
        raise ConfigError(
            f"{path}: not a readable residual map ({type(error).__name__}: {error}); "
            "expected the arrays 'study calibrate --residual-map' writes"
        ) from None
    _check_arrays(path, arrays)
    _check_frame(path, frame)
    return ResidualMap(
        inputs=arrays["inputs"],
        alpha=arrays["alpha"],
        constant=float(arrays["constant"]),
        length_scales=arrays["length_scales"],
        noise=float(arrays["noise"]),
        y_mean=arrays["y_mean"],
        y_std=arrays["y_std"],
        frame=STORED_FRAME,
    )
