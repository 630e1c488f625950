"""The plan's figure: the GA's Pareto front of predicted accuracy against measuring time.

Example:
    >>> import numpy as np
    >>> figure = plan_plot(np.array([0.013, 0.014, 0.017]), np.array([35.0, 31.0, 27.0]),
    ...                    {"greedy": (0.015, 43.0), "random": (0.044, 47.0)},
    ...                    "predicted RMS position error at the targets (mm)")
    >>> len(figure.axes)
    1
"""

from __future__ import annotations

import numpy as np


def plan_plot(front_value: np.ndarray, front_path_rad: np.ndarray, methods: dict, label: str):
    """A matplotlib figure: the front (F,) and each method's (value, path) as a point.

    Args:
        front_value: shape (F,), the front's criterion values.
        front_path_rad: shape (F,), their path lengths, rad.
        methods: method name -> (criterion value, path length in rad).
        label: the criterion in words and units, for the axis
            (:data:`study.planning.CRITERION_LABELS`).
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.4, 4.2))
    axes = figure.add_subplot()
    axes.plot(front_path_rad, front_value, "o-", color="tab:blue", label="GA front (NSGA-II)")
    markers = iter("s^vDP*")
    for name, (value, path) in methods.items():
        axes.plot([path], [value], next(markers, "x"), markersize=8, label=name)
    axes.set_xlabel("joint travel of the measuring order (rad)")
    axes.set_ylabel(label)
    axes.grid(True, alpha=0.3)
    axes.legend()
    figure.tight_layout()
    return figure
