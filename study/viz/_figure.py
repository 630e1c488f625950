"""Figures through matplotlib's object API: a ``Figure`` on the Agg canvas, fixed margins.

No ``pyplot`` (its import and state machine cost a third of a second) and no tight
layout (it measures every label's extent, 0.4 s on a small figure): each plot says its
margins in inches, so that the layout costs nothing and does not move from run to run.
matplotlib itself is imported on the first figure drawn, never on importing ``study``.

Ticks and their labels are most of what a small figure costs to draw (each tick five
artists, two of them text): the locators give only the ticks inside the axis
(:func:`in_view`; matplotlib would make, and then not draw, those beyond it), and the text
is rendered without hinting (:data:`RC`), a tenth less time for the same glyphs to the eye.

Example:
    >>> figure, axes = new_figure(4.0, 3.0)
    >>> axes[0][0].plot([0, 1], [1, 2])[0].get_xydata().shape
    (2, 2)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Colours of the nominal model (before) and the calibrated one (after), in every plot.
BEFORE_COLOR = "#d08030"
AFTER_COLOR = "#3070e0"
#: Margins of a figure, inches: left, bottom, right, top.
MARGINS_IN = (0.8, 0.55, 0.2, 0.4)
#: Intervals between ticks on a linear axis, and the multiples of a power of ten they are.
TICK_BINS = 5
TICK_STEPS = (1.0, 2.0, 2.5, 5.0, 10.0)
#: matplotlib settings every figure is drawn under (FreeType's hinting costs 10 % of a
#: figure's drawing time and changes glyphs by a pixel's shade at these sizes).
RC = {"text.hinting": "none"}


def in_view(locator: Any) -> Any:
    """``locator`` giving only its ticks inside the axis' view interval (the drawn ones).

    matplotlib makes a tick (five artists) for every location its locator returns and
    draws those inside the view: a linear locator returns one beyond each end, a
    logarithmic one whole decades beyond. The ticks drawn are the same, so are the
    pixels (kept within matplotlib's own tolerance, 1e-10 of the interval).

    Example:
        >>> from matplotlib.ticker import MultipleLocator
        >>> figure, axes = new_figure(4.0, 3.0)
        >>> axis = axes[0][0].xaxis
        >>> axis.set_view_interval(0.0, 1.0, ignore=True)
        >>> axis.set_major_locator(MultipleLocator(0.5))
        >>> axis.get_majorticklocs().tolist()
        [-0.5, 0.0, 0.5, 1.0, 1.5]
        >>> axis.set_major_locator(in_view(MultipleLocator(0.5)))
        >>> axis.get_majorticklocs().tolist()
        [0.0, 0.5, 1.0]
    """
    from matplotlib.ticker import Locator

    class InView(Locator):
        """The wrapped locator's locations inside the view interval."""

        def set_axis(self, axis: Any) -> None:
            super().set_axis(axis)
            locator.set_axis(axis)

        def __call__(self) -> Any:
            locations = np.asarray(locator())
            scale = self.axis.get_transform()
            low, high = sorted(scale.transform(sorted(self.axis.get_view_interval())))
            where = scale.transform(locations)
            slack = (high - low) * 1e-10
            return locations[(where >= low - slack) & (where <= high + slack)]

        def tick_values(self, vmin: float, vmax: float) -> Any:
            return locator.tick_values(vmin, vmax)

    return InView()


def new_figure(
    width_in: float,
    height_in: float,
    rows: int = 1,
    columns: int = 1,
    margins_in: tuple[float, float, float, float] = MARGINS_IN,
    gap_in: tuple[float, float] = (0.8, 0.6),
) -> tuple[Any, Any]:
    """A figure with a grid of axes and fixed margins: ``(figure, axes[rows][columns])``.

    Args:
        width_in: the figure's width, inches.
        height_in: its height, inches.
        rows: rows of axes.
        columns: columns of axes.
        margins_in: left, bottom, right and top margins, inches (room for the labels).
        gap_in: the horizontal and vertical gaps between axes, inches.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    figure = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(figure)
    left, bottom, right, top = margins_in
    inner_w = width_in - left - right
    inner_h = height_in - bottom - top
    axes_w = (inner_w - gap_in[0] * (columns - 1)) / columns
    axes_h = (inner_h - gap_in[1] * (rows - 1)) / rows
    figure.subplots_adjust(
        left=left / width_in,
        right=1 - right / width_in,
        bottom=bottom / height_in,
        top=1 - top / height_in,
        wspace=gap_in[0] / axes_w if columns > 1 else 0.0,
        hspace=gap_in[1] / axes_h if rows > 1 else 0.0,
    )
    axes = figure.subplots(rows, columns, squeeze=False)
    for axis in axes.flat:  # at most 6 ticks a side: each is 5 artists, 2 of them text
        axis.xaxis.set_major_locator(in_view(MaxNLocator(nbins=TICK_BINS, steps=TICK_STEPS)))
        axis.yaxis.set_major_locator(in_view(MaxNLocator(nbins=TICK_BINS, steps=TICK_STEPS)))
    return figure, axes


def _plain(value: float, _position: int = 0) -> str:
    """A log axis's tick as a plain number (0.05, not 5×10⁻²): at 1, 2 and 5 per decade."""
    if value <= 0:
        return ""
    mantissa = value / 10 ** math.floor(math.log10(value))
    return f"{value:g}" if round(mantissa) in (1, 2, 5) else ""


def log_axis(axis: Any, minor_labels: bool = False) -> None:
    """A logarithmic y axis labelled in plain numbers (no mathtext to parse and lay out).

    Major ticks at 1, 2 and 5 per decade when it spans few decades (at each decade when
    many), no minor ticks: each tick is a handful of artists, the most a small figure
    draws.

    Args:
        axis: a matplotlib ``Axes``.
        minor_labels: also tick and label 2 and 5 in each decade, however many decades.

    Example:
        >>> _plain(0.05), _plain(100.0), _plain(3.0)
        ('0.05', '100', '')
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    axis.set_yscale("log")
    low, high = axis.get_ylim()
    decades = math.log10(max(high, 1e-300) / max(low, 1e-300))
    subs = (1.0, 2.0, 5.0) if minor_labels or decades <= 4.0 else (1.0,)
    axis.yaxis.set_major_locator(in_view(LogLocator(subs=subs)))
    axis.yaxis.set_major_formatter(FuncFormatter(_plain))
    axis.yaxis.set_minor_locator(NullLocator())


def set_title(axis: Any, text: str, pad_pt: float = 6.0, **kwargs: Any) -> None:
    """A title at a fixed height above the axes (not moved clear of the tick labels).

    matplotlib's automatic title placement measures every tick label of the axes (and of
    its twins) on each draw; a title above an axes whose top has no labels needs none.
    """
    axis.set_title(text, y=1.0, pad=pad_pt, **kwargs)


def save_figure(figure: Any, path: Any) -> None:
    """A PNG without metadata that would change from run to run (same seed, same bytes).

    zlib's fastest level: a fifth less time per figure than the default 6, and files
    some 2% larger. Drawn under :data:`RC`. The folder it writes into is the caller's
    temporary one (:func:`study.export.output_folder`), renamed whole at the end.
    """
    from matplotlib import rc_context

    with rc_context(RC):
        figure.savefig(path, dpi=100, metadata={"Software": None}, pil_kwargs={"compress_level": 1})
