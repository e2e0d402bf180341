"""Write a run directory: ``result.json``, figures as PNG, and ``report.html`` linking them."""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aerolab.errors import InputError


@dataclass(frozen=True)
class Figure:
    """A matplotlib figure to save as ``name`` (a ``.png`` file name) with a caption."""

    name: str
    caption: str
    figure: Any


def _table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def cell(v: Any) -> str:
        return html.escape(f"{v:.4g}" if isinstance(v, float) else str(v))

    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def json_safe(obj: Any) -> Any:
    """``obj`` for JSON: arrays become lists, NaN and inf become None (JSON has neither), through
    dicts, lists and tuples."""
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def text_table(headers: Sequence[str], rows: Sequence[Sequence[Any]], spec: str = ".4g") -> str:
    """A plain-text table: columns padded to their widest cell, floats formatted with ``spec``."""
    cells = [[format(v, spec) if isinstance(v, float) else str(v) for v in row] for row in rows]
    lines = [list(headers), *cells]
    widths = [max(len(c) for c in column) for column in zip(*lines, strict=True)]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(line, widths, strict=True)).rstrip() for line in lines
    )


def write_run_directory(
    out: str | Path,
    title: str,
    result: dict[str, Any],
    headers: Sequence[str] = (),
    rows: Sequence[Sequence[Any]] = (),
    figures: Sequence[Figure] = (),
    notes: str = "",
) -> Path:
    """Create ``out`` (if needed) with ``result.json``, the figures and ``report.html``.

    Returns the path of the report.
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create run directory {out}: {exc.strerror}") from None
    (out / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    import matplotlib.pyplot as plt

    parts = [f"<h1>{html.escape(title)}</h1>"]
    if notes:
        parts.append(f"<p>{html.escape(notes)}</p>")
    if rows:
        parts.append(_table(headers, rows))
    for fig in figures:
        fig.figure.savefig(out / fig.name, dpi=120)
        plt.close(fig.figure)
        parts.append(
            f'<figure><img src="{html.escape(fig.name)}" alt="{html.escape(fig.caption)}">'
            f"<figcaption>{html.escape(fig.caption)}</figcaption></figure>"
        )
    parts.append('<p><a href="result.json">result.json</a></p>')
    style = (
        "body{font-family:sans-serif;max-width:60em;margin:2em auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.3em .6em}"
        "img{max-width:100%}"
    )
    page = (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{style}</style></head><body>{''.join(parts)}</body></html>\n"
    )
    report = out / "report.html"
    report.write_text(page)
    return report
