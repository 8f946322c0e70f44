"""The data-driven profile model: PCA over phase-normalised training profiles.

It follows Ch2 §2.2.3 "Model profiles" and Ch4
§4.2.1: each training series is split at its extreme, each phase resampled (monotone cubic, PCHIP)
to the median phase length, the two phase scales (duration / median duration) appended as the last
two columns, PCA on the rows, the first k components kept (k is the smallest reaching 98 % of the
variance), new rows from coefficients drawn uniformly within ±1 SD of the training coefficients,
invalid rows (values outside the valid range, non-positive scales) rejected.

References
----------
Trutoiu, L. C. (2014). Perceptually Valid Dynamics for Smiles and Blinks. PhD thesis, Carnegie
Mellon University. Ch2 §2.2.3, Ch4 §4.2.1.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from perceptlab.stimuli.models.profiles import retime


@dataclass
class PCAProfileModel:
    """Data-driven profile model: PCA over phase-normalised profiles plus two phase scales.

    Attributes
    ----------
    fps : float
        Frame rate of the training series (durations are in its frames).
    closing_len, opening_len : int
        Median phase durations in frame intervals (the normalised phase lengths).
    mean : numpy.ndarray
        Mean row (``closing_len + opening_len + 1`` profile values, then two scales).
    components : numpy.ndarray
        Kept principal axes, shape ``(k, row_length)``.
    sd : numpy.ndarray
        Standard deviation of the training coefficients per kept component.
    explained : numpy.ndarray
        Variance fraction of every component (all of them, for reporting).
    valid : tuple of float
        Valid value range of generated profiles (with ``tolerance``).
    tolerance : float
        Slack allowed outside ``valid``.
    extreme : {"max", "min"}
        Whether the apex is the maximum (closure, smile weight) or the minimum (raw distance).
    """

    fps: float
    closing_len: int
    opening_len: int
    mean: np.ndarray
    components: np.ndarray
    sd: np.ndarray
    explained: np.ndarray
    valid: tuple[float, float] = (0.0, 1.0)
    tolerance: float = 0.05
    extreme: Literal["max", "min"] = "max"

    @property
    def n_components(self) -> int:
        """Number of kept components k."""
        return len(self.components)

    @classmethod
    def fit(
        cls,
        series: list[np.ndarray],
        fps: float,
        *,
        variance: float = 0.98,
        n_components: int | None = None,
        valid: tuple[float, float] = (0.0, 1.0),
        tolerance: float = 0.05,
        extreme: Literal["max", "min"] = "max",
    ) -> PCAProfileModel:
        """Fit the model on training series (one array per blink or smile).

        Parameters
        ----------
        series : list of numpy.ndarray
            Profiles sampled at ``fps``, each with its extreme strictly inside.
        fps : float
            Their frame rate.
        variance : float
            Keep the fewest components whose cumulative variance fraction reaches this.
        n_components : int, optional
            Keep exactly this many instead (``len(series)`` keeps all of them).
        valid, tolerance, extreme
            See the class attributes.

        Raises
        ------
        ValueError
            Naming ``series`` (fewer than 2, or an extreme at an end), ``variance`` or
            ``n_components``.
        """
        if len(series) < 2:
            raise ValueError(f"series: need at least 2 training series, got {len(series)}")
        if not 0 < variance <= 1:
            raise ValueError(f"variance: must be in (0, 1], got {variance}")
        apexes = [_apex(np.asarray(s, float), extreme) for s in series]
        for i, (s, a) in enumerate(zip(series, apexes, strict=True)):
            if not 0 < a < len(s) - 1:
                raise ValueError(f"series: item {i} has its {extreme} at an end (index {a})")
        closing = np.array([a for a in apexes], dtype=float)
        opening = np.array([len(s) - 1 - a for s, a in zip(series, apexes, strict=True)], float)
        c_len, o_len = int(np.median(closing)), int(np.median(opening))
        rows = np.array(
            [
                [*retime(np.asarray(s, float), a, c_len, o_len), c / c_len, o / o_len]
                for s, a, c, o in zip(series, apexes, closing, opening, strict=True)
            ]
        )
        mean = rows.mean(axis=0)
        _, sing, vt = np.linalg.svd(rows - mean, full_matrices=False)
        var = sing**2
        explained = var / var.sum() if var.sum() > 0 else np.ones_like(var) / len(var)
        if n_components is None:
            k = int(np.searchsorted(np.cumsum(explained), variance - 1e-12) + 1)
        elif 1 <= n_components <= len(sing):
            k = n_components
        else:
            raise ValueError(f"n_components: must be in 1..{len(sing)}, got {n_components}")
        scores = (rows - mean) @ vt[:k].T
        return cls(
            fps=float(fps),
            closing_len=c_len,
            opening_len=o_len,
            mean=mean,
            components=vt[:k],
            sd=scores.std(axis=0, ddof=1),
            explained=explained,
            valid=(float(valid[0]), float(valid[1])),
            tolerance=float(tolerance),
            extreme=extreme,
        )

    def project(self, profile: np.ndarray) -> np.ndarray:
        """Coefficients of a training-style series (normalised as in :meth:`fit`)."""
        row = self._row(np.asarray(profile, float))
        return (row - self.mean) @ self.components.T

    def _row(self, s: np.ndarray) -> np.ndarray:
        a = _apex(s, self.extreme)
        c, o = a, len(s) - 1 - a
        body = retime(s, a, self.closing_len, self.opening_len)
        return np.array([*body, c / self.closing_len, o / self.opening_len])

    def generate(self, coefficients: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Profile from coefficients: ``(normalised profile, closing, opening)``.

        The normalised profile has ``closing_len + opening_len + 1`` frames with the apex at
        ``closing_len``; ``closing`` and ``opening`` are the generated phase durations in training
        frame intervals (scale × median). Re-time it with :func:`retime` or :meth:`profile`.
        """
        coefficients = np.asarray(coefficients, dtype=float)
        if coefficients.shape != (self.n_components,):
            raise ValueError(
                f"coefficients: expected shape ({self.n_components},), got {coefficients.shape}"
            )
        row = self.mean + coefficients @ self.components
        body = row[:-2]
        return body, row[-2] * self.closing_len, row[-1] * self.opening_len

    def is_valid(self, body: np.ndarray, closing: float, opening: float) -> bool:
        """True if values lie within ``valid`` ± ``tolerance`` and both durations are >= 1."""
        lo, hi = self.valid
        return bool(
            body.min() >= lo - self.tolerance
            and body.max() <= hi + self.tolerance
            and closing >= 1
            and opening >= 1
        )

    def sample(
        self, rng: np.random.Generator | int, *, max_tries: int = 1000
    ) -> tuple[np.ndarray, float, float]:
        """Draw one valid profile (coefficients uniform within ±1 SD; invalid ones rejected).

        Parameters
        ----------
        rng : numpy.random.Generator or int
            Random source or seed (same seed → same profile).
        max_tries : int
            Give up (``RuntimeError``) after this many rejections.

        Returns
        -------
        tuple
            ``(normalised profile, closing, opening)`` as in :meth:`generate`.
        """
        rng = np.random.default_rng(rng)
        for _ in range(max_tries):
            coefficients = rng.uniform(-self.sd, self.sd)
            body, closing, opening = self.generate(coefficients)
            if self.is_valid(body, closing, opening):
                return body, closing, opening
        raise RuntimeError(f"no valid profile in {max_tries} draws; check the training data")

    def profile(
        self,
        body: np.ndarray,
        closing: float,
        opening: float,
        fps: float,
        n_frames: int | None = None,
    ) -> tuple[np.ndarray, int]:
        """Re-time a generated profile to ``fps``; return ``(values, apex frame)``.

        With ``n_frames`` the total length is forced to exactly that many frames and the closing
        fraction ``closing / (closing + opening)`` is kept (rounded to a frame).
        """
        ratio = fps / self.fps
        if n_frames is None:
            n_c = max(int(round(closing * ratio)), 1)
            n_o = max(int(round(opening * ratio)), 1)
        else:
            if n_frames < 3:
                raise ValueError(f"n_frames: must be >= 3, got {n_frames}")
            total = n_frames - 1
            n_c = min(max(int(round(total * closing / (closing + opening))), 1), total - 1)
            n_o = total - n_c
        return retime(body, self.closing_len, n_c, n_o), n_c

    def to_json(self) -> dict:
        """The fitted model as a JSON-ready dict."""
        return {
            "kind": "PCAProfileModel",
            "fps": self.fps,
            "closing_len": self.closing_len,
            "opening_len": self.opening_len,
            "mean": self.mean.tolist(),
            "components": self.components.tolist(),
            "sd": self.sd.tolist(),
            "explained": self.explained.tolist(),
            "valid": list(self.valid),
            "tolerance": self.tolerance,
            "extreme": self.extreme,
        }

    def save(self, path: Path) -> Path:
        """Write :meth:`to_json` to ``path``."""
        Path(path).write_text(json.dumps(self.to_json(), indent=1))
        return Path(path)

    @classmethod
    def load(cls, path: Path) -> PCAProfileModel:
        """Read a model written by :meth:`save`."""
        data = json.loads(Path(path).read_text())
        if data.get("kind") != "PCAProfileModel":
            raise ValueError(f"kind: {path} is not a saved PCAProfileModel")
        return cls(
            fps=data["fps"],
            closing_len=data["closing_len"],
            opening_len=data["opening_len"],
            mean=np.array(data["mean"]),
            components=np.array(data["components"]).reshape(-1, len(data["mean"])),
            sd=np.array(data["sd"]),
            explained=np.array(data["explained"]),
            valid=tuple(data["valid"]),
            tolerance=data["tolerance"],
            extreme=data["extreme"],
        )


def _apex(series: np.ndarray, extreme: str) -> int:
    if extreme not in ("max", "min"):
        raise ValueError(f"extreme: must be 'max' or 'min', got {extreme!r}")
    return int(np.argmax(series) if extreme == "max" else np.argmin(series))
