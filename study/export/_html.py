r"""``report.html``: a folder's report.md as one self-contained page a user can send.

The markdown the reports are written in (headings, paragraphs, lists, tables, images,
``code``, *emphasis*) becomes HTML; each image is embedded as a base64 PNG (``data:``
URL), so the page needs no other file and no network. The 3-D scene, when the folder has
one, is linked relatively (``scene.html``): it is a page of its own.

Example:
    >>> page = html_page("T", "# Title\n\n| a | b |\n|---|---|\n| 1 | *2* |\n", Path("."))
    >>> "<td>1</td><td><em>2</em></td>" in page
    True
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

#: The figures of a calibration folder, in the order shown, with what each shows.
CALIBRATION_FIGURES = (
    ("errors.png", "error per pose before and after calibration, and its spread against the noise"),
    ("error_map.png", "where the measured points are, coloured by their error after calibration"),
    ("parameters.png", "the fitted parameters with their standard deviations"),
    ("convergence.png", "convergence through every stage: the GA, then least squares"),
)
STYLE = (
    "body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #bbb;padding:.2em .5em}"
    "th{background:#eee}img{max-width:100%;display:block;margin:.8em 0}"
    "figure{margin:1em 0}figcaption{color:#555;font-size:90%}code{background:#f3f3f3}"
)
_INLINE = (
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
    (re.compile(r"\*\*([^*]+)\*\*"), r"<strong>\1</strong>"),
    (re.compile(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])"), r"<em>\1</em>"),
    (re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)"), r'<a href="\2">\1</a>'),
)
_IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)")


def _inline(text: str) -> str:
    out = html.escape(text, quote=False)
    for pattern, replacement in _INLINE:
        out = pattern.sub(replacement, out)
    return out


def _image(folder: Path, alt: str, name: str) -> str:
    """An embedded PNG with its caption; a missing file says so instead."""
    path = folder / name
    if not path.is_file():
        return f"<p>({html.escape(name)}: not drawn)</p>"
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    caption = html.escape(alt)
    return (
        f'<figure><img alt="{caption}" src="data:image/png;base64,{data}">'
        f"<figcaption>{caption} ({html.escape(name)})</figcaption></figure>"
    )


def _table(rows: list[str]) -> str:
    cells = [[c.strip() for c in r.strip().strip("|").split("|")] for r in rows]
    body = [r for r in cells[1:] if not all(set(c) <= set("-: ") for c in r)]
    head = "".join(f"<th>{_inline(c)}</th>" for c in cells[0])
    lines = ["".join(f"<td>{_inline(c)}</td>" for c in r) for r in body]
    return f"<table><tr>{head}</tr>" + "".join(f"<tr>{r}</tr>" for r in lines) + "</table>"


def _block(lines: list[str], folder: Path) -> str:
    """One block of markdown (lines between blank lines) as HTML."""
    first = lines[0]
    if first.startswith("#"):
        level = len(first) - len(first.lstrip("#"))
        return f"<h{level}>{_inline(first[level:].strip())}</h{level}>" + (
            _block(lines[1:], folder) if lines[1:] else ""
        )
    if all(line.startswith("|") for line in lines):
        return _table(lines)
    if all(line.startswith("- ") or line.startswith("  ") for line in lines):
        items: list[str] = []
        for line in lines:
            if line.startswith("- "):
                items.append(line[2:])
            else:
                items[-1] += " " + line.strip()
        return "<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in items) + "</ul>"
    text = " ".join(lines)
    images = _IMAGE.findall(text)
    if images and not _IMAGE.sub("", text).strip():
        return "".join(_image(folder, alt, name) for alt, name in images)
    return f"<p>{_inline(text)}</p>"


def html_page(title: str, markdown_text: str, folder: Path) -> str:
    """The self-contained page of ``markdown_text``, images read from ``folder``.

    Args:
        title: the page's title.
        markdown_text: the report (the subset of markdown the reports use).
        folder: where the images and ``scene.html`` are.
    """
    blocks, current = [], []
    for line in markdown_text.splitlines():
        if line.strip():
            current.append(line.rstrip())
        elif current:
            blocks.append(current)
            current = []
    if current:
        blocks.append(current)
    body = "\n".join(_block(b, folder) for b in blocks)
    if (folder / "scene.html").is_file():
        body += '\n<p>The 3-D scene: <a href="scene.html">scene.html</a> (beside this file).</p>'
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>\n"
        f"<body>\n{body}\n</body></html>\n"
    )


def write_report_html(folder: Path, title: str, markdown_text: str) -> None:
    """Write ``folder/report.html`` whole (through a temporary file renamed into place)."""
    from ._atomic import output_file

    with output_file(folder / "report.html", force=True) as temporary:
        temporary.write_text(html_page(title, markdown_text, folder), encoding="utf-8")


def parameter_lines(parameters: list) -> list[str]:
    """The fitted parameters with their σ, in mm, mrad or as fitted."""
    shown = {"m": (1e3, "mm"), "rad": (1e3, "mrad")}
    lines = [
        "",
        "## Parameters",
        "",
        "| name | value | σ | unit | fitted |",
        "|---|---|---|---|---|",
    ]
    for p in parameters:
        factor, unit = shown.get(p["unit"], (1.0, p["unit"]))
        std = "–" if p["std"] is None else f"{p['std'] * factor:.4g}"
        fitted = "yes" if p["identified"] else "no (prior)"
        lines.append(f"| {p['name']} | {p['value'] * factor:.4g} | {std} | {unit} | {fitted} |")
    return lines
