"""report.html of a calibration folder: self-contained, its figures embedded, same bytes per seed."""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from pathlib import Path

import pytest

from study.export import CALIBRATION_FIGURES
from study.viz import CHROMIUM_FLAGS, find_chromium

ROOT = Path(__file__).resolve().parents[2]
IMAGE = re.compile(r'<img alt="[^"]*" src="data:image/png;base64,([A-Za-z0-9+/=]+)">')
EXTERNAL = re.compile(r"https?://", re.I)


def _study(*args: str, cwd: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "study", *args], cwd=cwd, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Two calibrations of the same file and seed, 30 poses, 7 held out."""
    tmp = tmp_path_factory.mktemp("report")
    _study("simulate", "--truth", "factory-like:seed=1", "--poses", "30", "--noise-mm", "0.02",
           "--seed", "1", "--out", str(tmp / "m.csv"), cwd=ROOT)  # fmt: skip
    out = []
    for name in ("a", "b"):
        _study("calibrate", "--measurements", str(tmp / "m.csv"), "--out", str(tmp / name),
               "--holdout", "0.25", "--generations", "30", "--cv", "0", "--quiet", cwd=ROOT)  # fmt: skip
        out.append(tmp / name)
    return out


def test_report_embeds_every_figure_and_links_nothing_outside(folders):
    page = (folders[0] / "report.html").read_text(encoding="utf-8")
    images = IMAGE.findall(page)
    assert len(images) == len(CALIBRATION_FIGURES)
    for name, _ in CALIBRATION_FIGURES:
        assert base64.b64encode((folders[0] / name).read_bytes()).decode() in images
    assert not EXTERNAL.search(page)
    assert "|---" not in page  # every markdown table became HTML
    assert "<th>σ</th>" in page and "Notes" in page


def test_same_seed_same_bytes(folders):
    for name in ["report.html", "report.md"] + [n for n, _ in CALIBRATION_FIGURES]:
        assert (folders[0] / name).read_bytes() == (folders[1] / name).read_bytes(), name


@pytest.mark.browser  # skipped without chromium, failed under STUDY_REQUIRE_BROWSER=1 (conftest)
def test_chromium_renders_the_report_and_loads_every_image(folders, tmp_path):
    page = (folders[0] / "report.html").read_text(encoding="utf-8")
    probe = (
        "<script>window.addEventListener('load',()=>{const i=[...document.images];"
        "document.title='IMAGES '+i.length+' '+i.filter(x=>x.complete&&x.naturalWidth>0).length;"
        "});</script></body>"
    )
    probed = tmp_path / "report.html"
    probed.write_text(page.replace("</body>", probe), encoding="utf-8")
    done = subprocess.run(
        [find_chromium() or "chromium", *CHROMIUM_FLAGS, "--virtual-time-budget=5000",
         "--dump-dom", probed.as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    title = re.search(r"<title>IMAGES (\d+) (\d+)</title>", done.stdout)
    assert title, done.stderr[-2000:]
    assert int(title.group(1)) == len(CALIBRATION_FIGURES) == int(title.group(2))
