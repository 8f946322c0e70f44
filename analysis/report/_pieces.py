"""Pieces shared by the HTML reports: table rendering, PNG figures and the stylesheet."""

from __future__ import annotations

import base64
import html
import io

import markupsafe
import matplotlib

matplotlib.use("Agg")  # headless: reports are written by servers and CI
import matplotlib.pyplot as plt  # noqa: E402
from perceptlab.analysis.report import apa  # noqa: E402


def _cell(value) -> str:
    if isinstance(value, float):
        value = apa.zeroed(value)
        return apa.fmt_num(value, 4) if abs(value) >= 1e-3 or value == 0 else f"{value:.3g}"
    return "–" if value is None else html.escape(str(value))


def html_table(rows: list[dict], keys: list[str] | None = None) -> markupsafe.Markup:
    if not rows:
        return markupsafe.Markup("<p>(none)</p>")
    keys = keys or list(rows[0])
    head = "".join(f"<th>{html.escape(k)}</th>" for k in keys)
    body = "".join(
        "<tr>" + "".join(f"<td>{_cell(r.get(k))}</td>" for k in keys) + "</tr>" for r in rows
    )
    return markupsafe.Markup(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


def png_bytes(fig) -> bytes:
    """The figure as PNG bytes; the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def png_base64(fig) -> str:
    return base64.b64encode(png_bytes(fig)).decode("ascii")


def stylesheet_text() -> str:
    """The report's CSS (package data ``perceptlab/analysis/report.css``)."""
    from importlib.resources import files

    return files("perceptlab.analysis.report").joinpath("report.css").read_text(encoding="utf-8")
