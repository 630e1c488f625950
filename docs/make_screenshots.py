"""Make ``docs/images/scene.png``, the picture of the 3-D scene page in the documentation.

Run from anywhere (needs Debian's ``chromium``: ``apt-get install chromium``)::

    study run --out runs/paper                     # the paper's study (configs/paper.toml)
    python docs/make_screenshots.py --study runs/paper

With ``--study FOLDER`` it renders that study run's ``scene.html`` (what
``docs/results.md`` shows: the scene of a real study run). Without it, it renders the
demo scene of :func:`study.viz.demo_scene` (the UR5 at two postures, the nominal,
calibrated and true tool frames, two targets with errors of 0.1 mm and 3 mm drawn
x100), written to a temporary page with :func:`study.viz.write_scene`. Either page is
rendered with headless chromium at 1024 x 768 (:func:`study.viz.screenshot`) and saved
as a 720 x 540 copy (RGB, 160-220 kB: a palette would band meshcat's background
gradient). ``--html PATH`` keeps the demo page too; ``--out PATH`` writes the PNG elsewhere.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from PIL import Image

from study import load_robot
from study.viz import demo_scene, screenshot, write_scene

DOCS = Path(__file__).resolve().parent
RENDER_SIZE = (1024, 768)
PNG_SIZE = (720, 540)
MAX_PNG_BYTES = 250_000  # a study run's scene is about 215 kB (its point cloud)


def make_scene_png(out: Path, html: Path | None = None, study: Path | None = None) -> Path:
    """Render a scene to ``out`` (PNG, :data:`PNG_SIZE`).

    ``study``: a ``study run`` folder, whose ``scene.html`` is rendered; else the demo
    scene, its page kept at ``html``.
    """
    with tempfile.TemporaryDirectory(prefix="study-screenshot-") as folder:
        if study is not None:
            page = study / "scene.html"
            if not page.is_file():
                raise SystemExit(f"{page}: not found; run 'study run --out {study}' first")
        else:
            robot = load_robot("ur5")
            page = write_scene(html or Path(folder) / "scene.html", robot, **demo_scene(robot))
        raw = screenshot(page, Path(folder) / "raw.png", size=RENDER_SIZE)
        with Image.open(raw) as image:
            small = image.convert("RGB").resize(PNG_SIZE, Image.Resampling.LANCZOS)
    out.parent.mkdir(parents=True, exist_ok=True)
    temporary = out.with_name(f".{out.name}.tmp")
    small.save(temporary, format="PNG", optimize=True)
    temporary.replace(out)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=DOCS / "images" / "scene.png", help="the PNG to write"
    )
    parser.add_argument("--html", type=Path, default=None, help="also keep the demo page here")
    parser.add_argument("--study", type=Path, default=None, help="render this study run's scene")
    args = parser.parse_args(argv)
    out = make_scene_png(args.out, args.html, args.study)
    size = out.stat().st_size
    print(f"{out}: {size / 1e3:.0f} kB")
    if size > MAX_PNG_BYTES:
        print(f"warning: {out} is over {MAX_PNG_BYTES / 1e3:.0f} kB", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
