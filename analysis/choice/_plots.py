"""Figures of the choice report: Bradley-Terry scale values, staircase tracks, thresholds."""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pandas as pd
from matplotlib.colors import ListedColormap
from perceptlab.analysis.report._pieces import plt

MAX_TRACKS = 24  # participants drawn in the staircase figure (a demo run of 20 fits)
# tab10 is a ListedColormap of ten RGB tuples (its stubs say a Colormap of any colours)
COLORS = cast(
    tuple[tuple[float, float, float], ...], cast(ListedColormap, plt.get_cmap("tab10")).colors
)
# axis labels of the procedures' parameters (a make key) where a unit is known
PARAMETER_LABELS = {"duration_frames": "blink duration (frames at 30 fps)"}


def parameter_label(parameter: str | None) -> str:
    """Axis label of x: a known parameter's name and unit, else the parameter's name."""
    if parameter is None:
        return "x (the procedure's stimulus value)"
    return PARAMETER_LABELS.get(parameter, parameter)


def turning_points(x: np.ndarray) -> np.ndarray:
    """Indices where the track changes direction: a staircase's reversals.

    Repeated values (a step not taken) do not break a run; the reversal is the last value
    before x moves the other way.

    Examples
    --------
    >>> turning_points(np.array([8, 9, 10, 10, 9, 9.5, 9.5, 10]))
    array([3, 4])
    """
    moves = np.flatnonzero(np.diff(x) != 0)
    signs = np.sign(np.diff(x)[moves])
    return moves[1:][signs[1:] != signs[:-1]]


def _natural(label: str) -> tuple:
    """Sort key of participant labels: 2 before 10 (numbers as numbers), text after."""
    return (0, int(label), "") if label.isdigit() else (1, 0, label)


def _style(ax) -> None:
    ax.spines[["top", "right"]].set_visible(False)


def scale_plot(scale: pd.DataFrame, title: str, ci: float):
    """Scale values with their Wald intervals, one row per item, the highest on top."""
    rows = scale.sort_values("scale").reset_index(drop=True)
    fig, ax = plt.subplots(figsize=(5.2, 0.45 * len(rows) + 1.2))
    y = np.arange(len(rows))
    err = np.vstack([rows["scale"] - rows["ci_low"], rows["ci_high"] - rows["scale"]]).astype(
        float
    )  # NaN for the reference: no bar (a Wald interval holds its estimate)
    ax.errorbar(rows["scale"], y, xerr=np.nan_to_num(err), fmt="o", color="#2f5d7c", capsize=3)
    reference = rows["se"].isna()
    ax.plot(rows.loc[reference, "scale"], y[reference], "s", color="#c2553a", label="reference")
    ax.axvline(0, color="#999", lw=0.8, zorder=0)
    ax.set_yticks(y, [str(v) for v in rows["item"]])
    ax.set_xlabel(f"Bradley-Terry scale value (log worth), {ci:.0%} CI")
    ax.set_title(title, fontsize=10)
    ax.legend(frameon=False, fontsize=8, loc="lower right")
    _style(ax)
    return fig


def tracks_plot(
    adaptive: pd.DataFrame,
    participant: str,
    procedure: str,
    x_label: str,
    trial: str | None,
    method: str | None,
    group: str | None = None,
):
    """Small multiples of each participant's tracks: x per trial of each procedure (with
    ``group``, one colour per level of it, as in the thresholds figure, and one line style
    per procedure within a level)."""
    people = sorted(adaptive[participant].astype(str).unique(), key=_natural)
    drawn = people[:MAX_TRACKS]
    procedures = sorted(adaptive[procedure].astype(str).unique())
    color = {p: COLORS[n % len(COLORS)] for n, p in enumerate(procedures)}
    dashes = dict.fromkeys(procedures, "-")
    if group is not None and group in adaptive.columns:
        level = adaptive.groupby(adaptive[procedure].astype(str))[group].first().astype(str)
        levels = sorted(level.unique())  # the thresholds figure's order of colours
        for p in procedures:
            same = [q for q in procedures if level[q] == level[p]]
            color[p] = COLORS[levels.index(level[p]) % len(COLORS)]
            dashes[p] = ("-", "--", ":", "-.")[same.index(p) % 4]
    cols = min(4, len(drawn))
    rows = math.ceil(len(drawn) / cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(2.6 * cols + 0.6, 2.1 * rows + 0.9), sharex=True, sharey=True,
        squeeze=False,
    )  # fmt: skip
    ids = adaptive[participant].astype(str)
    for ax, person in zip(axes.flat, drawn, strict=False):
        mine = adaptive[ids == person]
        for name, track in mine.groupby(mine[procedure].astype(str), sort=True):
            if trial is not None:
                track = track.sort_values(trial, kind="stable")
            x = track["x"].to_numpy(dtype=float)
            n = np.arange(1, len(x) + 1)
            ax.plot(n, x, marker="o", ls=dashes[name], ms=2.5, lw=1, color=color[name], label=name)
            quest = method is not None and str(track[method].iloc[0]).lower() == "quest"
            if not quest:
                turns = turning_points(x)
                ax.plot(n[turns], x[turns], "o", mfc="none", mec="black", ms=6, mew=0.8)
        ax.set_title(person, fontsize=9)
        _style(ax)
    for ax in list(axes.flat)[len(drawn) :]:
        ax.set_visible(False)
    for col in range(cols):  # tick labels under the lowest panel drawn in each column
        lowest = max(r for r in range(rows) if r * cols + col < len(drawn))
        axes[lowest, col].xaxis.set_tick_params(labelbottom=True)
    fig.supxlabel("trial of the procedure", fontsize=9)
    fig.supylabel(x_label, fontsize=9)
    handles = [plt.Line2D([], [], color=color[p], ls=dashes[p], marker="o", ms=3, label=p)
               for p in procedures]  # fmt: skip
    handles.append(
        plt.Line2D([], [], ls="none", marker="o", mfc="none", mec="black", label="reversal")
    )
    fig.legend(handles=handles, loc="upper center", ncol=min(6, len(handles)), frameon=False,
               fontsize=8, bbox_to_anchor=(0.5, 1.0))  # fmt: skip
    left = len(people) - len(drawn)
    note = f"; {left} more participant(s) not drawn" if left else ""
    fig.suptitle(f"Each participant's tracks, reversals circled{note}", fontsize=10, y=1.06)
    fig.tight_layout()
    return fig, left


def forest_plot(estimates: pd.DataFrame, key: str, x_label: str, ci: float, x_range=None):
    """Thresholds with their intervals per participant (one colour per ``key``), pooled last."""
    keys = sorted(estimates[key].astype(str).unique())
    color = {k: COLORS[n % len(COLORS)] for n, k in enumerate(keys)}
    people = [p for p in dict.fromkeys(estimates["participant"].astype(str)) if p != "pooled"]
    people = sorted(people, key=_natural) + (
        ["pooled"] if (estimates["participant"] == "pooled").any() else []
    )
    position = {p: len(people) - 1 - n for n, p in enumerate(people)}  # first on top
    fig, ax = plt.subplots(figsize=(6.0, 0.32 * len(people) * max(1, len(keys) / 2) + 1.4))
    if x_range is not None:
        ax.axvspan(*x_range, color="#eeeeee", zorder=0,
                   label=f"the procedures' grid ({x_range[0]:g}–{x_range[1]:g})")  # fmt: skip
        margin = (x_range[1] - x_range[0]) / 2  # intervals beyond this are cut at the axis
        ax.set_xlim(x_range[0] - margin, x_range[1] + margin)
    offsets = np.linspace(0.25, -0.25, len(keys)) if len(keys) > 1 else [0.0]  # first on top
    for offset, k in zip(offsets, keys, strict=True):
        rows = estimates[estimates[key].astype(str) == k]
        y = np.array([position[str(p)] for p in rows["participant"]]) + offset
        pooled = (rows["participant"] == "pooled").to_numpy()
        t = rows["threshold"].to_numpy(dtype=float)
        # A percentile interval need not hold its estimate (an estimate at a bound of the fit,
        # resamples that fall on one side): the bar then starts at the estimate.
        err = np.clip(
            np.vstack(
                [t - rows["threshold_ci_low"].to_numpy(float), rows["threshold_ci_high"] - t]
            ),
            0,
            None,
        )
        for mask, marker, size in ((~pooled, "o", 4), (pooled, "D", 7)):
            if mask.any():
                label = k if marker == "o" else None
                ax.errorbar(t[mask], y[mask], xerr=np.nan_to_num(err[:, mask]), fmt=marker,
                            ms=size, capsize=2, color=color[k], label=label)  # fmt: skip
    ax.set_yticks(list(position.values()), list(position))
    if "pooled" in position:
        ax.get_yticklabels()[-1].set_fontweight("bold")
        ax.axhline(0.5, color="#bbb", lw=0.8)
    ax.set_xlabel(f"threshold: {x_label} ({ci:.0%} bootstrap CI)")
    ax.set_ylabel("participant")
    ax.legend(frameon=False, fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    _style(ax)
    return fig
