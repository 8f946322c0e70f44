"""The report's figures: point-and-interval plots of the estimated marginal means, written as
inline SVG.

SVG by hand rather than a matplotlib PNG: the page's text stays one font (the SVG's labels
inherit the page's), the figure is readable by a screen reader (its title and a description
listing every mean and interval), and it needs no style attribute, which the dashboard's
Content-Security-Policy would block. The y axis is the rating scale's own range when the
caller knows it (a library knows no design: ``scale_range``), else the data's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import markupsafe
import numpy as np
import pandas as pd
from perceptlab.analysis.anova._cells import build_cells
from perceptlab.analysis.anova.descriptives import _within_average
from perceptlab.analysis.report.apa import fmt_num

WIDTH, HEIGHT = 440, 280
LEFT, RIGHT, TOP, BOTTOM = 52, 12, 14, 46
INK, MUTED = "#222222", "#555555"
# Dark enough for 3:1 against white (graphics, WCAG 1.4.11); a marker shape each as well.
COLOURS = ["#1f4e79", "#a63d12", "#2e6b30", "#5e3a8c", "#7a5c00", "#8c2d5b"]
SHAPES = ["circle", "square", "diamond", "triangle"]

Key = tuple[str, ...]


def interval_name(row: dict) -> str:
    """What the whisker of ``row`` (a descriptives row) is, as :func:`half_width` takes it."""
    if row.get("ci_cm") is not None:
        return (
            "95 % CI, within-participant (Cousineau 2005 normalisation with Morey's 2008 "
            "correction, t with n - 1 df)"
        )
    return "95 % CI, between-participant (t with n - 1 df)"


def half_width(row: dict) -> float:
    """The 95 % interval's half-width: Cousineau-Morey's where defined, else between."""
    value = row.get("ci_cm") if row.get("ci_cm") is not None else row.get("ci")
    return value or 0.0


def participant_means(data: pd.DataFrame, meta: dict, factors: list[str]) -> dict[Key, list]:
    """Each participant's marginal mean per level combination of ``factors`` (the analysis'
    own averaging: trials per cell, then cells equally over the other within factors), keyed
    by the levels as text in ``factors``' order."""
    within, between = meta.get("within") or None, meta.get("between") or None
    cells = build_cells(
        data, meta.get("dv", "response"), meta.get("subject", "participant"), within, between, False
    )
    avg, labels = _within_average(cells, factors)
    z = cells.y @ avg
    out: dict[Key, list] = {}
    for i in range(cells.n_subjects):
        groups = {
            f: cells.between_levels[f][cells.between_codes[i, k]]
            for k, f in enumerate(cells.between)
        }
        wf = [f for f in cells.within if f in factors]
        for c, label in enumerate(labels):
            levels = {**groups, **dict(zip(wf, label, strict=True))}
            key = tuple(str(levels[f]) for f in factors)
            out.setdefault(key, []).append(float(z[i, c]))
    return out


def axis(values: Sequence[float], scale_range: tuple[float, float] | None) -> list[float]:
    """The y axis' ticks, first and last its ends: the scale's range, or the data's rounded
    out to a nice step."""
    if scale_range is not None:
        lo, hi = scale_range
    else:
        lo, hi = (min(values), max(values)) if values else (0.0, 1.0)
        if hi - lo < 1e-12:
            lo, hi = lo - 1, hi + 1
    step = _nice_step((hi - lo) / 6)
    if scale_range is None:
        lo, hi = math.floor(lo / step) * step, math.ceil(hi / step) * step
    if float(hi - lo).is_integer() and hi - lo <= 10:
        step = 1.0  # a Likert scale's every point
    first = math.ceil(lo / step - 1e-9) * step
    ticks = [lo] + [t for t in np.arange(first, hi + step / 2, step) if lo < t < hi] + [hi]
    return [float(t) for t in ticks]


def _nice_step(raw: float) -> float:
    power = 10 ** math.floor(math.log10(raw))
    return next(m * power for m in (1, 2, 2.5, 5, 10) if m * power >= raw)


def _tick(value: float) -> str:
    return f"{value:g}"


def _marker(shape: str, x: float, y: float, colour: str) -> str:
    if shape == "square":
        return f'<rect x="{x - 4:.1f}" y="{y - 4:.1f}" width="8" height="8" fill="{colour}"/>'
    if shape == "diamond":
        points = f"{x:.1f},{y - 5:.1f} {x + 5:.1f},{y:.1f} {x:.1f},{y + 5:.1f} {x - 5:.1f},{y:.1f}"
        return f'<polygon points="{points}" fill="{colour}"/>'
    if shape == "triangle":
        points = f"{x:.1f},{y - 5:.1f} {x + 5:.1f},{y + 4:.1f} {x - 5:.1f},{y + 4:.1f}"
        return f'<polygon points="{points}" fill="{colour}"/>'
    return f'<circle cx="{x:.1f}" cy="{y:.1f}" r="4.5" fill="{colour}"/>'


def means_plot(
    rows: list[dict],
    factors: list[str],
    dv: str,
    number: int,
    participants: dict[Key, list] | None = None,
    scale_range: tuple[float, float] | None = None,
) -> dict:
    """One effect's means (``rows``: its descriptives) with their intervals, and each
    participant's mean faintly behind them: the last factor on the x axis, the first (of an
    interaction) as coloured traces. ``{"svg", "caption"}``; ``number`` makes its ids unique."""
    x_factor, trace = factors[-1], (factors[0] if len(factors) == 2 else None)
    xs = list(dict.fromkeys(str(r[x_factor]) for r in rows))
    traces = list(dict.fromkeys(str(r[trace]) for r in rows)) if trace else [""]
    people = participants or {}
    spread = [r["emm"] + s * half_width(r) for r in rows for s in (-1, 1)]
    ticks = axis(spread + [v for vs in people.values() for v in vs], scale_range)
    lo, hi = ticks[0], ticks[-1]
    plot_w, plot_h = WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM

    def y_of(value: float) -> float:
        clipped = min(hi, max(lo, value))  # an interval past the scale's end stops at it
        return TOP + plot_h * (hi - clipped) / (hi - lo)

    slot = plot_w / len(xs)
    dodge = min(18.0, slot / (len(traces) + 1))

    def x_of(level: str, t: int) -> float:
        return LEFT + slot * (xs.index(level) + 0.5) + dodge * (t - (len(traces) - 1) / 2)

    parts = [f'<g class="y-axis" fill="{INK}" font-size="12" text-anchor="end">']
    for t in ticks:
        y = y_of(t)
        parts.append(
            f'<line x1="{LEFT}" x2="{WIDTH - RIGHT}" y1="{y:.1f}" y2="{y:.1f}" stroke="#e4e4e4"/>'
            f'<text x="{LEFT - 6}" y="{y + 4:.1f}">{_tick(t)}</text>'
        )
    parts.append("</g>")
    parts.append(f'<g class="x-axis" fill="{INK}" font-size="12" text-anchor="middle">')
    for level in xs:
        x = LEFT + slot * (xs.index(level) + 0.5)
        parts.append(f'<text x="{x:.1f}" y="{TOP + plot_h + 18}">{_esc(level)}</text>')
    parts.append(
        f'<text x="{LEFT + plot_w / 2:.1f}" y="{HEIGHT - 6}" fill="{MUTED}">{_esc(x_factor)}</text>'
        "</g>"
        f'<text transform="rotate(-90)" x="{-(TOP + plot_h / 2):.1f}" y="14" font-size="12" '
        f'text-anchor="middle" fill="{MUTED}">{_esc(dv)}</text>'
        f'<line x1="{LEFT}" x2="{LEFT}" y1="{TOP}" y2="{TOP + plot_h}" stroke="{MUTED}"/>'
    )
    by_key = {
        tuple(str(r[f]) for f in ([trace, x_factor] if trace else [x_factor])): r for r in rows
    }
    if people:  # behind the means: drawn first
        parts.append('<g class="participants" fill-opacity="0.22">')
        for t, name in enumerate(traces):
            for level in xs:
                values = people.get((name, level) if trace else (level,), [])
                for i, value in enumerate(values):
                    jitter = (((i * 0.618034) % 1) - 0.5) * min(dodge, 14.0)
                    parts.append(
                        f'<circle cx="{x_of(level, t) + jitter:.1f}" cy="{y_of(value):.1f}" '
                        f'r="2.5" fill="{COLOURS[t % len(COLOURS)]}"/>'
                    )
        parts.append("</g>")
    described = []
    parts.append('<g class="means">')
    for t, name in enumerate(traces):
        colour, shape = COLOURS[t % len(COLOURS)], SHAPES[t % len(SHAPES)]
        points = []
        for level in xs:
            row = by_key.get((name, level) if trace else (level,))
            if row is None:
                continue
            x, half = x_of(level, t), half_width(row)
            points.append(f"{x:.1f},{y_of(row['emm']):.1f}")
            parts.append(
                f'<line class="interval" x1="{x:.1f}" x2="{x:.1f}" '
                f'y1="{y_of(row["emm"] - half):.1f}" y2="{y_of(row["emm"] + half):.1f}" '
                f'stroke="{colour}" stroke-width="2"/>'
            )
            parts.append(_marker(shape, x, y_of(row["emm"]), colour))
            where = f"{trace} {name}, {x_factor} {level}" if trace else f"{x_factor} {level}"
            described.append(
                f"{where}: {fmt_num(row['emm'])} "
                f"[{fmt_num(row['emm'] - half)}, {fmt_num(row['emm'] + half)}]"
            )
        if trace and len(points) > 1:
            parts.append(
                f'<polyline points="{" ".join(points)}" fill="none" stroke="{colour}" '
                'stroke-opacity="0.6"/>'
            )
    parts.append("</g>")
    if trace:
        parts.append(f'<g class="legend" font-size="12" fill="{INK}">')
        for t, name in enumerate(traces):
            x = LEFT + 8 + t * 110
            parts.append(_marker(SHAPES[t % len(SHAPES)], x, -8, COLOURS[t % len(COLOURS)]))
            parts.append(f'<text x="{x + 9}" y="-4">{_esc(f"{trace}={name}")}</text>')
        parts.append("</g>")
    title = f"{dv} by {' × '.join(factors)}"
    interval = interval_name(rows[0])
    desc = (
        f"Estimated marginal means with their {interval}; "
        f"{'each participant’s mean drawn faintly behind them; ' if people else ''}"
        f"axis {_tick(lo)} to {_tick(hi)}. " + "; ".join(described) + "."
    )
    above = 18 if trace else 0  # the legend's row
    svg = (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 {-above} {WIDTH} {HEIGHT + above}" '
        f'width="{WIDTH}" height="{HEIGHT + above}" role="img" '
        f'aria-labelledby="fig{number}-title fig{number}-desc" data-range="{_tick(lo)} '
        f'{_tick(hi)}"><title id="fig{number}-title">{_esc(title)}</title>'
        f'<desc id="fig{number}-desc">{_esc(desc)}</desc>{"".join(parts)}</svg>'
    )
    return {
        "svg": markupsafe.Markup(svg),
        "caption": f"{title}: means and {interval}.",
        "alt": title,
    }


def _esc(text: str) -> str:
    return str(markupsafe.escape(text))


def ratings_plot(
    by_condition: dict[str, list[float]],
    dv: str,
    scale_range: tuple[float, float] | None = None,
    x_title: str = "condition",
    title: str = "ratings by condition",
) -> markupsafe.Markup:
    """One participant's ratings: each trial's a dot in its condition's column, their mean a
    bar across it; the y axis the scale's range where given. Inline SVG, described in words;
    wider with more conditions, so that their names stay apart."""
    conditions = list(by_condition)
    width = max(WIDTH, LEFT + RIGHT + 84 * len(conditions))
    values = [v for vs in by_condition.values() for v in vs]
    ticks = axis(values, scale_range)
    lo, hi = ticks[0], ticks[-1]
    plot_w, plot_h = width - LEFT - RIGHT, HEIGHT - TOP - BOTTOM
    slot = plot_w / max(1, len(conditions))

    def y_of(value: float) -> float:
        return TOP + plot_h * (hi - min(hi, max(lo, value))) / (hi - lo)

    parts = [f'<g class="y-axis" fill="{INK}" font-size="12" text-anchor="end">']
    for t in ticks:
        parts.append(
            f'<line x1="{LEFT}" x2="{width - RIGHT}" y1="{y_of(t):.1f}" y2="{y_of(t):.1f}" '
            f'stroke="#e4e4e4"/><text x="{LEFT - 6}" y="{y_of(t) + 4:.1f}">{_tick(t)}</text>'
        )
    parts.append(f'</g><g class="x-axis" fill="{INK}" font-size="11" text-anchor="middle">')
    described = []
    for c, name in enumerate(conditions):
        parts.append(
            f'<text x="{LEFT + slot * (c + 0.5):.1f}" y="{TOP + plot_h + 18}">{_esc(name)}</text>'
        )
    parts.append(
        f'<text x="{LEFT + plot_w / 2:.1f}" y="{HEIGHT - 6}" fill="{MUTED}">{_esc(x_title)}</text>'
        f'</g><text transform="rotate(-90)" x="{-(TOP + plot_h / 2):.1f}" y="14" font-size="12" '
        f'text-anchor="middle" fill="{MUTED}">{_esc(dv)}</text>'
        f'<line x1="{LEFT}" x2="{LEFT}" y1="{TOP}" y2="{TOP + plot_h}" stroke="{MUTED}"/>'
        f'<g class="trials" fill="{COLOURS[0]}" fill-opacity="0.55">'
    )
    for c, name in enumerate(conditions):
        centre, ratings = LEFT + slot * (c + 0.5), by_condition[name]
        for i, value in enumerate(ratings):
            jitter = (((i * 0.618034) % 1) - 0.5) * min(slot / 3, 24.0)
            parts.append(f'<circle cx="{centre + jitter:.1f}" cy="{y_of(value):.1f}" r="3.5"/>')
        mean = sum(ratings) / len(ratings)
        parts.append(
            f'<line class="mean" x1="{centre - 16:.1f}" x2="{centre + 16:.1f}" '
            f'y1="{y_of(mean):.1f}" y2="{y_of(mean):.1f}" stroke="{INK}" stroke-width="2.5"/>'
        )
        shown = ", ".join(f"{v:g}" for v in ratings)
        described.append(f"{name}: mean {fmt_num(mean)} of {len(ratings)} ({shown})")
    parts.append("</g>")
    desc = f"Each trial's rating, and the mean per condition; axis {_tick(lo)} to {_tick(hi)}. "
    svg = (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {HEIGHT}" '
        f'width="{width}" height="{HEIGHT}" role="img" aria-labelledby="ratings-title '
        f'ratings-desc" data-range="{_tick(lo)} {_tick(hi)}"><title id="ratings-title">'
        f'{_esc(title)}</title><desc id="ratings-desc">{_esc(desc + "; ".join(described))}.'
        f"</desc>{''.join(parts)}</svg>"
    )
    return markupsafe.Markup(svg)
