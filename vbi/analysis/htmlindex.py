"""``index.html``: every figure of a report with its caption, readable in any browser.

A static page with relative links (no scripts, no network), written next to
``summary.md`` so that the report folder can be opened, copied or served as it is.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class FigureEntry:
    """One figure of a report: its files (first = shown), caption and metadata.

    Parameters
    ----------
    name : file stem
    files : the written files (first = the one shown)
    caption : what the figure shows
    info : metadata (:func:`vbi.analysis.figinfo.describe_figure`)
    """

    name: str
    files: tuple[Path, ...]
    caption: str
    info: dict = field(default_factory=dict, compare=False)


STYLE = """
body { font-family: sans-serif; max-width: 72rem; margin: 1.5rem auto; padding: 0 1rem;
       color: #222; line-height: 1.4; }
figure { margin: 2rem 0; border-top: 1px solid #ddd; padding-top: 1rem; }
figure img { max-width: 100%; height: auto; display: block; }
figcaption { font-size: 0.92rem; color: #333; margin-top: 0.4rem; }
.formats { font-size: 0.85rem; color: #666; }
ul.facts { font-size: 0.92rem; }
"""


def _shown(entry: FigureEntry) -> Path:
    """The file the page embeds: PNG if written, else SVG (browsers show both)."""
    for suffix in (".png", ".svg"):
        for f in entry.files:
            if f.suffix == suffix:
                return f
    return entry.files[0]


def write_index(
    out: Path, title: str, facts: Sequence[str], entries: Sequence[FigureEntry]
) -> Path:
    """Write ``out/index.html`` listing ``entries`` in order; returns its path.

    Parameters
    ----------
    out : Path
        The report folder (figure paths are written relative to it).
    title : str
        Page heading.
    facts : sequence of str
        Short lines shown above the figures (store, coverage, ...), plain text.
    entries : sequence of FigureEntry
    """
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        '<ul class="facts">' + "".join(f"<li>{html.escape(f)}</li>" for f in facts) + "</ul>",
        '<p><a href="summary.md">summary.md</a> (critical-speed tables) &middot; '
        '<a href="critical_speeds.csv">critical_speeds.csv</a> &middot; '
        '<a href="figures.json">figures.json</a> (what each figure shows)</p>',
    ]
    for k, entry in enumerate(entries, start=1):
        shown = _shown(entry)
        links = " &middot; ".join(
            f'<a href="{html.escape(f.name)}">{html.escape(f.suffix[1:].upper())}</a>'
            for f in entry.files
        )
        parts += [
            f'<figure id="{html.escape(entry.name)}">',
            f'<img src="{html.escape(shown.name)}" alt="{html.escape(entry.caption)}">',
            f"<figcaption><b>Figure {k}.</b> {html.escape(entry.caption)} "
            f'<span class="formats">[{links}]</span></figcaption>',
            "</figure>",
        ]
    parts.append("</body></html>")
    path = out / "index.html"
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return path
