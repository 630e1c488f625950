"""The scene's colours and its legend: a key in plain HTML over the 3-D view.

The legend is a ``<style>`` and a ``<div id="study-legend">`` that the page draws at
its top left: the title, a swatch per robot posture, a dot per tool frame, the targets,
the error bars with their magnification, the fitted markers, the point cloud, the grid's cell size.
Labels are HTML-escaped.
"""

from __future__ import annotations

import html as html_lib
from collections.abc import Sequence

import numpy as np

POSTURE_COLORS = (0xC5CCD6, 0xF0A04B, 0x7FB3D5, 0x9CCC65, 0xBA68C8, 0x4DB6AC)
POSTURE_OPACITY = (1.0, 0.6)  # first posture opaque, the others slightly transparent
AXIS_COLORS = (0xE53935, 0x43A047, 0x1E88E5)  # x, y, z
TARGET_COLOR = 0xFFC107
ERROR_COLOR = 0xFF1493
ELLIPSOID_COLOR = 0x00BCD4
MARKER_COLOR = 0x8E24AA
POINT_COLOR = (0.9, 0.9, 0.9)
GRID_CELL_M = 0.1  # meshcat's grid (20 m, 40 cells) is scaled to cells of this size


def posture_colors(n: int) -> list[tuple[int, float]]:
    """``(0xRRGGBB, opacity)`` of each of ``n`` postures: the first opaque, the others not."""
    return [
        (POSTURE_COLORS[i % len(POSTURE_COLORS)], POSTURE_OPACITY[min(i, len(POSTURE_OPACITY) - 1)])
        for i in range(n)
    ]


def css(color: int) -> str:
    """0xRRGGBB as a CSS colour, ``#rrggbb``."""
    return f"#{int(color) & 0xFFFFFF:06x}"


_LEGEND_STYLE = (
    "#study-legend{position:absolute;left:10px;top:10px;z-index:10;max-width:40vw;"
    "background:rgba(255,255,255,0.86);color:#222;border-radius:6px;padding:8px 11px;"
    "font:13px/1.45 sans-serif;box-shadow:0 1px 4px rgba(0,0,0,0.35);pointer-events:none}"
    "#study-legend .t{font-weight:bold;font-size:14px;margin-bottom:3px}"
    "#study-legend .h{color:#555;margin-top:4px}"
    "#study-legend .f{color:#666;font-size:11px;margin-top:5px}"
    "#study-legend .sw{display:inline-block;width:22px;height:11px;margin-right:6px;"
    "border:1px solid #777;vertical-align:-1px}"
    "#study-legend .dot{display:inline-block;width:10px;height:10px;border-radius:50%;"
    "margin:0 8px 0 6px;border:1px solid #555;vertical-align:-1px}"
    "#study-legend .dot.small{width:6px;height:6px;background:#ddd}"
    "#study-legend .bar{display:inline-block;width:22px;height:4px;margin-right:6px;"
    "vertical-align:3px}"
    "#study-legend b{font-weight:bold}"
)


def _swatch(kind: str, color: int, text: str, opacity: float = 1.0) -> str:
    """A legend row: a ``kind`` mark (``sw``, ``dot`` or ``bar``) of ``color``, then ``text``."""
    style = f"background:{css(color)}" + (f";opacity:{opacity:g}" if opacity != 1.0 else "")
    return f'<div><span class="{kind}" style="{style}"></span>{text}</div>'


def _measure_rows(arrows: tuple, markers: Sequence, ellipsoids: tuple) -> list[str]:
    """The legend rows of the arrows, the fitted markers and the 95% ellipsoids."""
    rows = []
    errors_m, magnify, label = arrows
    if errors_m is not None and len(errors_m):
        mm = errors_m * 1e3
        text = f"{html_lib.escape(label)} &times;{magnify:g} (max {mm.max():.2f} mm, mean {mm.mean():.2f} mm)"  # fmt: skip
        rows.append(_swatch("bar", ERROR_COLOR, text))
    if markers:
        mm = [1e3 * np.linalg.norm(np.subtract(m.point_m, m.tool_origin_m)) for m in markers]
        text = f"fitted marker, {max(mm):.1f} mm from the tool frame's origin (to scale)"
        rows.append(_swatch("dot", MARKER_COLOR, text))
    radii_m, factor = ellipsoids
    if radii_m is not None and len(radii_m):
        mm = radii_m * 1e3
        text = f"95% ellipsoids &times;{factor:g} (largest semi-axis {mm.max():.3f} mm)"
        rows.append(_swatch("dot", ELLIPSOID_COLOR, text))
    return rows


def legend(
    title: str,
    postures: list,
    colors: list[tuple[int, float]],
    frames: list,
    n_targets: int,
    arrows: tuple[np.ndarray | None, float, str],
    n_points: int,
    ellipsoids: tuple[np.ndarray | None, float] = (None, 1.0),
    markers: Sequence = (),
) -> str:
    """The legend: a ``<style>`` and a ``<div id="study-legend">``, labels HTML-escaped.

    Args:
        title: the first line (none if empty).
        postures: the :class:`SceneRobot` drawn, with ``colors`` their
            ``(0xRRGGBB, opacity)``.
        colors: see ``postures``.
        frames: the :class:`SceneFrame` drawn.
        n_targets: how many targets are drawn.
        arrows: ``(errors_m, magnify, label)``: the length of each target's arrow (K,),
            m, or None; the factor they are drawn at; what they are (``"errors"``).
        n_points: how many points the point cloud has.
        ellipsoids: ``(largest semi-axis of each 95% ellipsoid (K,), m, or None, factor)``.
        markers: the :class:`SceneMarker` drawn (to scale).

    Returns:
        HTML text, ending in a newline.
    """
    e = html_lib.escape
    rows = [f'<div class="t">{e(title)}</div>'] if title else []
    if postures:
        rows.append('<div class="h">robot postures</div>')
        for posture, (color, opacity) in zip(postures, colors, strict=True):
            rows.append(_swatch("sw", color, e(posture.label), opacity))
    if frames:
        axes = " ".join(
            f'<b style="color:{css(c)}">{a}</b>' for a, c in zip("xyz", AXIS_COLORS, strict=True)
        )
        rows.append(f'<div class="h">tool frames {axes}</div>')
        rows += [_swatch("dot", frame.color, e(frame.label)) for frame in frames]
    if n_targets:
        rows.append('<div class="h">targets</div>')
        rows.append(_swatch("dot", TARGET_COLOR, f"{n_targets} targets"))
    rows += _measure_rows(arrows, markers, ellipsoids)
    if n_points:
        rows.append(f'<div><span class="dot small"></span>{n_points} points</div>')
    hints = "drag: orbit &middot; right-drag: pan &middot; wheel: zoom"
    rows.append(f'<div class="f">grid {GRID_CELL_M:g} m &middot; {hints}</div>')
    return f'<style>{_LEGEND_STYLE}</style>\n<div id="study-legend">{"".join(rows)}</div>\n'
