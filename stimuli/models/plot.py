"""PNG figures: the curve families (after the thesis's Figures 2.8, 2.11a, 4.2, 4.8) and the
curves of single built clips (smile, head pitch per neck joint, blink; Figure 4.6's view).

Examples
--------
>>> import tempfile, pathlib
>>> [p.name for p in plot_families(pathlib.Path(tempfile.mkdtemp()))]  # doctest: +ELLIPSIS
['blink-profiles.png', 'blink-durations.png', 'smile-profiles.png', 'smile-model-samples.png']
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never open a window (servers, CI)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from perceptlab.stimuli.models.blinks import DURATIONS, blink_curve  # noqa: E402
from perceptlab.stimuli.models.pca_profile import PCAProfileModel  # noqa: E402
from perceptlab.stimuli.models.profiles import ease_profile  # noqa: E402
from perceptlab.stimuli.models.recordings import blink_data, smile_data  # noqa: E402
from perceptlab.stimuli.models.smiles import blend_weight, fit_smile_model, smile_weight  # noqa: E402
from perceptlab.stimuli.pipeline.clip import read_curve_csv  # noqa: E402

BLINK_COLOURS = {
    "model": "tab:blue",
    "SL": "tab:green",
    "AL": "tab:red",
    "SL-ease": "tab:purple",
    "AL-ease": "black",
}


def _blink_profiles(out: Path, model: PCAProfileModel, real: list[np.ndarray]) -> Path:
    """Figure 2.8: the five profiles for 61- and 101-frame blinks at 300 fps (7 and 11 at 30)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, n30 in zip(axes, (7, 11), strict=True):
        for name, colour in BLINK_COLOURS.items():
            w = blink_curve(name, duration_frames=n30, model=model, real=real, exemplar=1)
            ax.plot(np.arange(len(w)), 1.0 - w, color=colour, label=name, lw=1.6)
        ax.set_title(
            f"({'ab'[n30 == 11]}) {10 * (n30 - 1) + 1} frames at 300 fps ({n30} at 30 fps)"
        )
        ax.set_xlabel("frame (300 fps)")
    axes[0].set_ylabel("inter-eyelid distance (1 = open)")
    axes[1].legend(loc="lower right", fontsize=8)
    return _save(fig, out / "blink-profiles.png")


def _blink_durations(out: Path, model: PCAProfileModel, real: list[np.ndarray]) -> Path:
    """Figure 2.11a: model blinks at the four durations of Ch2 Exp2, five exemplars each."""
    fig, axes = plt.subplots(1, len(DURATIONS), figsize=(12, 3), sharey=True)
    for ax, n30 in zip(axes, DURATIONS, strict=True):
        for e in range(1, 6):
            w = blink_curve("model", duration_frames=n30, model=model, real=real, exemplar=e)
            ax.plot(np.arange(len(w)) / 10.0, 1.0 - w, color="tab:blue", alpha=0.7, lw=1)
        ax.set_title(f"{n30} frames")
        ax.set_xlabel("frame (30 fps)")
    axes[0].set_ylabel("inter-eyelid distance")
    return _save(fig, out / "blink-durations.png")


def _smile_profiles(out: Path) -> Path:
    """Figure 4.2: the SD spontaneous smiles' rc(t) (blue) and ease curves with that peak (red)."""
    smiles = [s for s in smile_data() if s.actor == "SD" and s.smile_type == "spontaneous"]
    cols = 5
    rows = int(np.ceil(len(smiles) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 1.9 * rows), squeeze=False)
    for ax, s in zip(axes.ravel(), smiles, strict=False):
        rc = blend_weight(s.vertices)
        ax.plot(rc, color="tab:blue", lw=1.2)
        ax.plot(ease_profile(len(rc), apex=int(np.argmax(rc))), color="tab:red", lw=1)
        ax.set_title(s.smile, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(smiles) :]:
        ax.axis("off")
    fig.supxlabel("frame (120 fps)")
    fig.supylabel("interpolation function")
    return _save(fig, out / "smile-profiles.png")


def _smile_model_samples(out: Path, n: int = 12) -> Path:
    """Figure 4.8: twelve model interpolation functions (blue) and their ease twins (red)."""
    smiles = [s for s in smile_data() if s.actor == "SD" and s.smile_type == "spontaneous"]
    model = fit_smile_model([blend_weight(s.vertices) for s in smiles], smiles[0].fps)
    fig, axes = plt.subplots(3, 4, figsize=(11, 6), squeeze=False)
    for k, ax in enumerate(axes.ravel()[:n], start=1):
        w, _ = smile_weight(model, "model", k, smiles[0].fps)
        e, _ = smile_weight(model, "ease", k, smiles[0].fps)
        ax.plot(w, color="tab:blue", lw=1.2)
        ax.plot(e, color="tab:red", lw=1)
        ax.set_title(f"sample {k}", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.supxlabel("frame (120 fps)")
    fig.supylabel("interpolation function")
    return _save(fig, out / "smile-model-samples.png")


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_families(out_dir: Path) -> list[Path]:
    """Draw the curve families as PNG files in ``out_dir`` (created); return their paths.

    Parameters
    ----------
    out_dir : pathlib.Path
        Destination folder.

    Returns
    -------
    list of pathlib.Path
        ``blink-profiles.png`` (Figure 2.8), ``blink-durations.png`` (Figure 2.11a),
        ``smile-profiles.png`` (Figure 4.2), ``smile-model-samples.png`` (Figure 4.8).

    Notes
    -----
    Curves come from the models fitted on ``stimuli/data`` (SYNTHETIC recordings by default), so
    the shapes follow the thesis's recipes but not its recorded data.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model, real = blink_data()
    return [
        _blink_profiles(out, model, list(real)),
        _blink_durations(out, model, list(real)),
        _smile_profiles(out),
        _smile_model_samples(out),
    ]


CLIP_CHANNELS = {
    "smile": ("smile (0 neutral … 1 peak)", "tab:blue"),
    "head_pitch_deg": ("head pitch (°, back +)", "black"),
    "neck_lower_deg": ("lower neck (°)", "tab:orange"),
    "neck_upper_deg": ("upper neck (°)", "tab:green"),
    "blink": ("blink (0 open … 1 closed)", "tab:red"),
}


def plot_clip(curve: Path, out_dir: Path) -> Path:
    """Plot one built clip's curves: ``<stem>-curves.png`` in ``out_dir``.

    Parameters
    ----------
    curve : pathlib.Path
        The clip's curve CSV, or the clip itself (its curve CSV is beside it, same stem).
    out_dir : pathlib.Path
        Destination folder (created).

    Returns
    -------
    pathlib.Path
        The PNG: the smile channel on the left axis, head pitch (total and per neck joint) on
        the right, blinks shaded, time in seconds.

    Raises
    ------
    ValueError
        Naming ``curve`` if the curve CSV is not there (build the clip first).
    """
    curve = Path(curve)
    if curve.suffix.lower() != ".csv":
        curve = curve.with_suffix(".csv")
    if not curve.is_file():
        raise ValueError(f"curve: {curve} not found; build the clip first")
    data = read_curve_csv(curve)
    t = data["time_ms"] / 1000.0
    fig, ax = plt.subplots(figsize=(8, 3.2))
    label, colour = CLIP_CHANNELS["smile"]
    ax.plot(t, data["smile"], color=colour, lw=1.6, label=label)
    ax.fill_between(
        t,
        0,
        data["blink"],
        color=CLIP_CHANNELS["blink"][1],
        alpha=0.25,
        label=CLIP_CHANNELS["blink"][0],
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("smile, blink")
    right = ax.twinx()
    for name in ("head_pitch_deg", "neck_lower_deg", "neck_upper_deg"):
        if name in data:
            label, colour = CLIP_CHANNELS[name]
            right.plot(
                t,
                data[name],
                color=colour,
                lw=1.0 if name != "head_pitch_deg" else 1.4,
                label=label,
            )
    right.set_ylabel("degrees")
    lines = ax.get_legend_handles_labels()
    more = right.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], fontsize=7, loc="upper right")
    ax.set_title(curve.stem, fontsize=9)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return _save(fig, out / f"{curve.stem}-curves.png")
