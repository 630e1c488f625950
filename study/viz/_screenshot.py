"""Rendering a scene page to PNG with Debian's headless ``chromium``.

WebGL runs on SwiftShader (no GPU); host names are unresolvable, so a page that
asked for anything outside itself would show it in the network log.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from study.errors import OutputError

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--host-resolver-rules=MAP * ~NOTFOUND",
)


def find_chromium() -> str | None:
    """The path of Debian's ``chromium`` (or ``chromium-browser``), or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(
    page: str | os.PathLike,
    png: str | os.PathLike,
    *,
    size: tuple[int, int] = (1024, 768),
    budget_ms: int = 8000,
    net_log: str | os.PathLike | None = None,
    chromium: str | None = None,
    timeout_s: float = 120.0,
) -> Path:
    """Render an HTML page to PNG with headless chromium (WebGL on SwiftShader).

    Chromium runs with :data:`CHROMIUM_FLAGS` (no sandbox, no GPU, no background
    networking, every host name unresolvable) and a fresh, temporary profile.

    Args:
        page: the ``.html`` file.
        png: the PNG to write.
        size: window width and height, pixels.
        budget_ms: virtual time the page gets before the capture, ms.
        net_log: if given, chromium writes its network log (JSON) there.
        chromium: the browser executable (default: :func:`find_chromium`).
        timeout_s: wall-clock limit, s.

    Returns:
        ``png``, as a :class:`~pathlib.Path`.

    Raises:
        OutputError: no chromium, or it wrote no PNG.
    """
    browser = chromium or find_chromium()
    if browser is None:
        raise OutputError(
            "chromium not found: install Debian's chromium (apt-get install chromium)"
        )
    page, png = Path(page).resolve(), Path(png).resolve()
    with tempfile.TemporaryDirectory(prefix="study-chromium-") as profile:
        command = [
            browser,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={int(budget_ms)}",
            f"--screenshot={png}",
            *([] if net_log is None else [f"--log-net-log={Path(net_log).resolve()}"]),
            page.as_uri(),
        ]
        png.unlink(missing_ok=True)
        result = _run_browser(command, png, browser, timeout_s)
    if not png.is_file():
        tail = " ".join(result.stderr.strip().splitlines()[-3:])
        raise OutputError(
            f"{png}: chromium wrote no screenshot (exit status {result.returncode}): {tail}"
        )
    return png


def _run_browser(
    command: list[str], png: Path, browser: str, timeout_s: float
) -> subprocess.CompletedProcess:
    """Run chromium; its failures to start or finish as one-line OutputErrors."""
    try:
        return subprocess.run(
            command, capture_output=True, text=True, timeout=timeout_s, check=False
        )
    except subprocess.TimeoutExpired:
        raise OutputError(f"{png}: chromium did not finish within {timeout_s:g} s") from None
    except OSError as error:
        raise OutputError(f"{png}: cannot run {browser}: {error.strerror}") from None
