"""The fit's parameter covariance in a calibration folder: ``covariance.json``.

``covariance.json`` holds the parameter names (in the order of ``parameters.json``), the
covariance (n, n) in SI units (m², m·rad, rad²; null where not finite, e.g. a fit with no
degree of freedom) and the fit's estimated noise per axis in mm. From it the predicted
uncertainty of any point follows (:func:`study.calibration.point_covariance`). Folders
written before it existed have none: :func:`load_covariance` then returns None.

Example:
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> write_covariance(folder, ("a", "b"), np.diag([1e-10, 4e-10]), 0.02)
    >>> load_covariance(folder, ("a", "b")).diagonal().tolist()
    [1e-10, 4e-10]
    >>> load_covariance(pathlib.Path(tempfile.mkdtemp()), ("a", "b")) is None
    True
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from study.errors import ConfigError

from ._atomic import write_json

COVARIANCE_FILE = "covariance.json"


def write_covariance(folder: Path, names, covariance: np.ndarray | None, noise_mm: float) -> None:
    """Write ``covariance.json`` into ``folder`` (nothing when there is no covariance).

    Args:
        folder: the calibration folder.
        names: the n parameter names.
        covariance: shape (n, n), SI units, or None (no least squares ran).
        noise_mm: the fit's estimated noise per axis, mm.
    """
    if covariance is None:
        return
    write_json(
        Path(folder) / COVARIANCE_FILE,
        {
            "units": "SI (m, rad): entry (i, j) in unit_i * unit_j",
            "noise_mm_per_axis": noise_mm,
            "parameters": list(names),
            "covariance": np.asarray(covariance, float),
        },
    )


def load_covariance(folder: Path | str, names) -> np.ndarray | None:
    """Read ``covariance.json`` back: shape (n, n), SI units (NaN where it was null).

    Args:
        folder: the calibration folder.
        names: the model's parameter names (must match the file's).

    Returns:
        The covariance, or None when the folder has no ``covariance.json``.

    Raises:
        ConfigError: the file is malformed or its parameters differ from ``names``.
    """
    path = Path(folder) / COVARIANCE_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        listed = [str(n) for n in data["parameters"]]
        rows = [[np.nan if v is None else float(v) for v in row] for row in data["covariance"]]
        covariance = np.array(rows, dtype=float)
    except (KeyError, TypeError, ValueError) as error:
        raise ConfigError(f"{path}: malformed ({type(error).__name__}: {error})") from None
    n = len(listed)
    if tuple(listed) != tuple(names) or covariance.shape != (n, n):
        raise ConfigError(
            f"{path}: expected a {len(names)}x{len(names)} covariance of the parameters "
            "of parameters.json"
        )
    return covariance
