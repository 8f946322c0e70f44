"""Coding matrices: sum-to-zero columns for between factors, orthonormal contrasts for within."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def contr_sum(k: int) -> np.ndarray:
    """R's ``contr.sum(k)``: identity on top of a row of -1 (k x (k-1))."""
    return np.vstack([np.eye(k - 1), -np.ones((1, k - 1))])


def orthonormal_contrasts(k: int) -> np.ndarray:
    """An orthonormal basis (k x (k-1)) of the vectors orthogonal to the constant.

    Every statistic computed from it (SS, epsilons, Mauchly, multivariate tests)
    is invariant to which orthonormal basis is used.
    """
    out = np.zeros((k, k - 1))
    for j in range(1, k):  # normalised Helmert: the first j levels against level j + 1
        out[:j, j - 1] = 1.0
        out[j, j - 1] = -j
        out[:, j - 1] /= np.sqrt(j * (j + 1))
    return out


def within_matrix(shape: Sequence[int], members: Sequence[bool]) -> np.ndarray:
    """Transformation of the cell vector for one within effect.

    The Kronecker product over factors of the orthonormal contrasts (factor in
    the effect) or the normalised average ``1/sqrt(k)`` (factor not in it): its
    columns are orthonormal, so traces of transformed SSP matrices are the
    univariate sums of squares on the cell-mean scale.
    """
    out = np.ones((1, 1))
    for k, member in zip(shape, members, strict=True):
        part = orthonormal_contrasts(k) if member else np.full((k, 1), 1 / np.sqrt(k))
        out = np.kron(out, part)
    return out


def between_matrix(
    codes: np.ndarray, shape: Sequence[int], terms: Sequence[Sequence[int]]
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Model matrix with intercept and sum-to-zero coded terms, and each term's columns.

    ``codes`` is participants x factors; ``terms`` lists factor positions per term.
    Returns the matrix and, for the intercept followed by every term, its column indices.
    """
    n = codes.shape[0]
    coded = [contr_sum(k)[codes[:, j]] for j, k in enumerate(shape)]
    blocks = [np.ones((n, 1))]
    for term in terms:
        block = np.ones((n, 1))
        for j in term:
            # row-wise Kronecker product: all products of the factors' columns
            block = (block[:, :, None] * coded[j][:, None, :]).reshape(n, -1)
        blocks.append(block)
    cols, start = [], 0
    for block in blocks:
        cols.append(np.arange(start, start + block.shape[1]))
        start += block.shape[1]
    return np.hstack(blocks), cols


POLY_NAMES = ("linear", "quadratic", "cubic", "quartic")


def poly_weights(k: int, degree: int | None = None) -> tuple[np.ndarray, list[str]]:
    """emmeans' ``poly.emmc(levels, max.degree)``: integer orthogonal-polynomial weights.

    The columns of ``poly(1:k, degree)`` (equally spaced scores 1..k, whatever the levels'
    values), each scaled to its smallest integer multiple as emmeans scales it: for k = 4,
    linear -3 -1 1 3, quadratic 1 -1 -1 1, cubic -1 3 -3 1. Returns degree x k weights and
    the names ("linear", ..., "degree 5"). The default degree is min(6, k - 1), as emmeans'.

    >>> poly_weights(4)[0].astype(int).tolist()
    [[-3, -1, 1, 3], [1, -1, -1, 1], [-1, 3, -3, 1]]
    """
    degree = min(6, k - 1) if degree is None else degree
    if not 1 <= degree <= k - 1:
        raise ValueError(f"a polynomial of {k} levels has degree 1 to {k - 1}, not {degree}")
    scores = np.arange(1, k + 1, dtype=float)
    # poly(): QR of the Vandermonde matrix of the centred scores, columns after the constant
    vander = np.vander(scores - scores.mean(), degree + 1, increasing=True)
    q, r = np.linalg.qr(vander)
    basis = q[:, 1:] * np.sign(np.diag(r)[1:])
    out = np.empty((degree, k))
    for j in range(degree):
        con = basis[:, j]
        con = con / np.min(con[con > 0.01])
        z = np.max(np.abs(con - np.round(con)))
        while z > 0.05:  # emmeans' loop: rescale until every weight is near an integer
            con = con / z
            z = np.max(np.abs(con - np.round(con)))
        out[j] = np.round(con)
    names = [POLY_NAMES[j] if j < len(POLY_NAMES) else f"degree {j + 1}" for j in range(degree)]
    return out, names
