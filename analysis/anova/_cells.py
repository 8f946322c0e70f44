"""Validation and aggregation of long-format data into a participant x cell matrix.

Every public function of the package goes through :func:`build_cells`, so the
validation messages, the level order and the exclusion rules are the same for
the ANOVA, the post-hoc tests and the descriptives.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class CellMatrix:
    """A validated cell matrix: one row per participant, one column per within cell.

    ``y[i, c]`` is the mean of participant ``i``'s trials in within cell ``c``
    (cells in C order over ``within``, the first factor varying slowest);
    ``counts[i, c]`` is the number of trials averaged into it.
    """

    dv: str
    subject: str
    within: tuple[str, ...]
    between: tuple[str, ...]
    within_levels: dict[str, list]
    between_levels: dict[str, list]
    subjects: np.ndarray
    y: np.ndarray
    counts: np.ndarray
    between_codes: np.ndarray  # participants x between factors, level codes
    excluded: list[dict] = field(default_factory=list)

    @property
    def levels(self) -> dict[str, list]:
        """Every factor's levels, between factors first."""
        return {**self.between_levels, **self.within_levels}

    @property
    def n_subjects(self) -> int:
        return self.y.shape[0]

    @property
    def within_shape(self) -> tuple[int, ...]:
        return tuple(len(self.within_levels[f]) for f in self.within)

    @property
    def between_shape(self) -> tuple[int, ...]:
        return tuple(len(self.between_levels[f]) for f in self.between)

    @property
    def group(self) -> np.ndarray:
        """Index of each participant's between cell (0 when there is no between factor)."""
        if not self.between:
            return np.zeros(self.n_subjects, dtype=np.int64)
        return np.ravel_multi_index(self.between_codes.T, self.between_shape)

    @property
    def n_groups(self) -> int:
        return int(np.prod(self.between_shape)) if self.between else 1


def as_list(value: str | Sequence[str] | None, name: str) -> list[str]:
    """Normalise a factor argument (None, a name, or a list of names) to a list."""
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    if not all(isinstance(v, str) for v in value):
        raise ValueError(f"`{name}` must be a column name or a list of column names")
    return list(value)


def terms(factors: Sequence[str]) -> list[tuple[str, ...]]:
    """All main effects and interactions, in R's order (by order, then by position)."""
    out: list[tuple[str, ...]] = []
    for k in range(1, len(factors) + 1):
        out.extend(combinations(factors, k))
    return out


def effect_name(factors: Sequence[str]) -> str:
    return ":".join(factors)


def _check_columns(data: pd.DataFrame, dv: str, subject: str, within: list, between: list):
    if not isinstance(data, pd.DataFrame):
        raise ValueError("`data` must be a pandas DataFrame in long format")
    for arg, col in [("dv", dv), ("subject", subject)]:
        if not isinstance(col, str) or col not in data.columns:
            raise ValueError(f"`{arg}` column {col!r} is not in data")
    for arg, cols in [("within", within), ("between", between)]:
        for col in cols:
            if col not in data.columns:
                raise ValueError(f"`{arg}` factor {col!r} is not a column of data")
    names = [dv, subject, *within, *between]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"columns used twice among dv, subject, within and between: {dupes}")
    if not pd.api.types.is_numeric_dtype(data[dv]):
        raise ValueError(f"`dv` column {dv!r} must be numeric")


def factorize(column: pd.Series) -> tuple[np.ndarray, list]:
    """Integer codes and levels (one hashing pass).

    Levels are the categories of a categorical column (a design's declared order), else
    the sorted values, numbers in numeric order even when stored as text ("9" before "13").

    >>> factorize(pd.Series(["13", "9", "11", "9"]))[1]
    ['9', '11', '13']
    """
    if isinstance(column.dtype, pd.CategoricalDtype):
        column = column.cat.remove_unused_categories()
        codes, levels = column.cat.codes.to_numpy(np.int64), list(column.cat.categories)
    else:
        codes, uniques = pd.factorize(column)
        levels = sorted(uniques.tolist(), key=_numeric_key(uniques.tolist()))
        rank = {v: i for i, v in enumerate(levels)}
        codes = (
            np.array([rank[u] for u in uniques.tolist()], dtype=np.int64)[codes]
            if (codes >= 0).all()
            else codes
        )
    if (codes < 0).any():
        raise ValueError(f"column {column.name!r} has missing values")
    return codes.astype(np.int64, copy=False), levels


def _numeric_key(values: list):
    """Sort key: numerically when every value reads as a number, else as the values."""
    try:
        [float(v) for v in values]
    except (TypeError, ValueError):
        return None
    return float


def _between_codes(subj: np.ndarray, n: int, codes: list[np.ndarray], names: list[str]):
    """One code per participant and factor; a participant in two levels is an error."""
    out = np.zeros((n, len(codes)), dtype=np.int64)
    for j, (code, name) in enumerate(zip(codes, names, strict=True)):
        first = np.empty(n, dtype=np.int64)
        first[subj[::-1]] = code[::-1]  # the last write wins: each participant's first row
        if np.any(first[subj] != code):
            raise ValueError(f"`between` factor {name!r} varies within a participant")
        out[:, j] = first
    return out


def build_cells(data, dv, subject, within=None, between=None, warn=True) -> CellMatrix:
    """Validate long-format data and average trials per participant x within cell.

    Rows with a missing ``dv`` are ignored; participants without data in every
    within cell are dropped (and named in a warning and in ``CellMatrix.excluded``).
    """
    within, between = as_list(within, "within"), as_list(between, "between")
    _check_columns(data, dv, subject, within, between)
    missing = data[dv].isna().to_numpy()
    if missing.any():
        data = data[~missing]
    if data.empty:
        raise ValueError(f"`dv` column {dv!r} has no non-missing values")
    coded = {f: factorize(data[f]) for f in [subject, *within, *between]}
    wlev = {f: coded[f][1] for f in within}
    blev = {f: coded[f][1] for f in between}
    for f, lev in {**wlev, **blev}.items():
        if len(lev) < 2:
            raise ValueError(f"factor {f!r} needs at least two levels, has {lev}")
    subj, subj_levels = coded[subject]
    shape = tuple(len(wlev[f]) for f in within)
    n_cells = int(np.prod(shape)) if within else 1
    cell = (
        np.ravel_multi_index([coded[f][0] for f in within], shape)
        if within
        else np.zeros(len(data), dtype=np.int64)
    )
    n = len(subj_levels)
    flat = subj * n_cells + cell
    values = data[dv].to_numpy(dtype=float)
    counts = np.bincount(flat, minlength=n * n_cells).reshape(n, n_cells)
    sums = np.bincount(flat, weights=values, minlength=n * n_cells).reshape(n, n_cells)
    bcodes = _between_codes(subj, n, [coded[f][0] for f in between], between)
    keep = (counts > 0).all(axis=1)
    excluded = _exclusions(np.asarray(subj_levels, dtype=object), counts, keep, within, wlev)
    if excluded and warn:
        names = ", ".join(str(e["participant"]) for e in excluded)
        warnings.warn(
            f"dropped {len(excluded)} participant(s) missing a within cell: {names}", stacklevel=3
        )
    if keep.sum() < 2:
        raise ValueError("fewer than two participants have data in every within cell")
    cells = CellMatrix(
        dv,
        subject,
        tuple(within),
        tuple(between),
        wlev,
        blev,
        np.asarray(subj_levels, dtype=object)[keep],
        sums[keep] / counts[keep],
        counts[keep],
        bcodes[keep],
        excluded,
    )
    _check_groups(cells)
    return cells


def _exclusions(subjects, counts, keep, within, wlev) -> list[dict]:
    out = []
    for i in np.flatnonzero(~keep):
        missing = np.flatnonzero(counts[i] == 0)
        labels = [cell_label(within, wlev, c) for c in missing[:5]]
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        out.append(
            {
                "participant": subjects[i].item() if hasattr(subjects[i], "item") else subjects[i],
                "reason": f"missing cell(s): {'; '.join(labels)}{more}",
            }
        )
    return out


def cell_label(factors: Sequence[str], levels: dict, index: int) -> str:
    """'A=a1, B=b2' for the within cell with flat C-order ``index``."""
    if not factors:
        return "all"
    idx = np.unravel_index(index, tuple(len(levels[f]) for f in factors))
    return ", ".join(f"{f}={levels[f][i]}" for f, i in zip(factors, idx, strict=True))


def _check_groups(cells: CellMatrix) -> None:
    if not cells.between:
        return
    sizes = np.bincount(cells.group, minlength=cells.n_groups)
    if (sizes == 0).any():
        empty = np.flatnonzero(sizes == 0)[0]
        label = cell_label(cells.between, cells.between_levels, empty)
        raise ValueError(
            f"between cell ({label}) has no participants; "
            "Type III tests need every combination of the `between` levels"
        )
    if cells.n_subjects <= cells.n_groups:
        raise ValueError("need more participants than between cells to estimate the error")
