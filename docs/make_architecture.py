"""Draw the import graph of study's subpackages to docs/images/architecture.png.

    python docs/make_architecture.py [--out docs/images/architecture.png]

The graph comes from the same ``ast`` walk as ``tests/test_architecture.py`` (its
:func:`import_graph` and :data:`LAYERS`): one box per subpackage (or layer-0 module),
one row per layer (0 at the bottom), one arrow per importing unit -> imported unit (imports of layer 0, which anything
may import, left out).
"""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def architecture_checks() -> ModuleType:
    """``tests/test_architecture.py``, loaded as a module (its walk and its layers)."""
    spec = importlib.util.spec_from_file_location(
        "_architecture", ROOT / "tests" / "test_architecture.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def positions(graph: dict[str, set[str]], layers: dict[str, int]) -> dict[str, tuple[float, float]]:
    """Box centres: x spread within the layer's row, y the layer; the entry point on top."""
    rows: dict[int, list[str]] = {}
    top = max(layers.values()) + 1
    for unit in sorted(graph):
        rows.setdefault(layers.get(unit, top), []).append(unit)
    out = {}
    for layer, units in rows.items():
        for i, unit in enumerate(units):
            out[unit] = ((i - (len(units) - 1) / 2) * 2.2, float(layer))
    return out


def draw(out: Path) -> None:
    """Draw the graph and write it to ``out`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    checks = architecture_checks()
    graph = checks.import_graph()
    where = positions(graph, checks.LAYERS)
    fig, ax = plt.subplots(figsize=(9, 9))
    for unit, targets in sorted(graph.items()):
        for target in sorted(targets):
            if checks.LAYERS.get(target) == 0:
                continue  # layer 0 (errors, resources) may be imported by anything: left out
            span = abs(where[unit][1] - where[target][1])
            ax.annotate(
                "",
                xy=where[target],
                xytext=where[unit],
                arrowprops={
                    "arrowstyle": "-|>",
                    "color": "0.6",
                    "lw": 0.8,
                    "shrinkA": 14,
                    "shrinkB": 14,
                    "connectionstyle": f"arc3,rad={0.0 if span <= 1 else 0.1 + 0.03 * span}",
                },
            )
    for unit, (x, y) in where.items():
        layer = checks.LAYERS.get(unit)
        label = f"{unit}\n(layer {layer})" if layer is not None else f"{unit}\n(entry point)"
        ax.text(
            x,
            y,
            label,
            ha="center",
            va="center",
            fontsize=9,
            bbox={"boxstyle": "round", "fc": "#e8f0fa", "ec": "#3a6ea5"},
        )
    xs = [x for x, _ in where.values()]
    ax.set_xlim(min(xs) - 1.5, max(xs) + 1.5)
    ax.set_ylim(-0.7, max(y for _, y in where.values()) + 0.7)
    ax.set_axis_off()
    ax.set_title(
        "study: which subpackage imports which (arrows point down; imports of layer 0 left out)"
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    """Parse the arguments and draw."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "architecture.png")
    args = parser.parse_args()
    draw(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
