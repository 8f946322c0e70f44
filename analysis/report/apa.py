"""APA-style formatting of test results ("F(4, 39) = 11.52, p < .001, η²G = .12")."""

from __future__ import annotations

import math


def _defined(x) -> bool:
    return x is not None and not (isinstance(x, float) and math.isnan(x))


def fmt_p(p) -> str:
    """'p < .001', 'p = .034' (no leading zero, three decimals), 'p = n/a' if undefined."""
    if not _defined(p):
        return "p = n/a"
    if p < 0.001:
        return "p < .001"
    return f"p = {p:.3f}".replace("0.", ".", 1) if p < 1 else "p = 1.000"


def fmt_prop(x, digits: int = 2) -> str:
    """A proportion without the leading zero: .12."""
    if not _defined(x):
        return "n/a"
    text = f"{x:.{digits}f}"
    return text.replace("0.", ".", 1) if abs(x) < 1 else text


def fmt_df(df) -> str:
    """Integral df as integers, corrected (fractional) df with two decimals."""
    if not _defined(df):
        return "n/a"
    return str(int(round(df))) if abs(df - round(df)) < 1e-9 else f"{df:.2f}"


# Below this in magnitude a number is a rounding error of an exact 0 (4.44e-16 from
# subtracting two equal means computed in different orders): it is printed as 0.
TINY = 1e-12


def zeroed(x):
    """``x``, or 0.0 where it is a rounding error of 0 (``abs(x) < TINY``; never "-0").

    >>> zeroed(4.44e-16), zeroed(-6.66e-16), zeroed(0.25)
    (0.0, 0.0, 0.25)
    """
    return 0.0 if isinstance(x, float) and abs(x) < TINY else x


def fmt_num(x, digits: int = 2) -> str:
    return "n/a" if not _defined(x) else f"{zeroed(x):.{digits}f}"


def anova_line(row: dict, correction: str | None = None, effect_size: bool = True) -> str:
    """One ANOVA effect: F(df1, df2) = F, p, η²G (optionally GG- or HF-corrected df).

    ``row`` uses the JSON keys of :func:`perceptlab.analysis.report.result.analyze` (df1, df2, F,
    p, ges,
    eps_gg, eps_hf, p_gg, p_hf). ``effect_size=False`` leaves η²G out (a mixed model has none).
    """
    df1, df2, p = row["df1"], row["df2"], row["p"]
    if correction in ("gg", "hf") and _defined(row.get(f"eps_{correction}")):
        eps = min(1.0, row[f"eps_{correction}"])
        df1, df2, p = df1 * eps, df2 * eps, row[f"p_{correction}"]
    line = f"F({fmt_df(df1)}, {fmt_df(df2)}) = {fmt_num(row['F'])}, {fmt_p(p)}"
    return f"{line}, η²G = {fmt_prop(row['ges'])}" if effect_size else line


def multivariate_line(row: dict) -> str:
    """One multivariate test: 'Pillai = .54, F(4, 39) = 11.52, p < .001'."""
    return (
        f"{row['test']} = {fmt_prop(row['statistic'])}, F({fmt_df(row['df1'])}, "
        f"{fmt_df(row['df2'])}) = {fmt_num(row['F'])}, {fmt_p(row['p'])}"
    )


def posthoc_line(row: dict, symbol: str = "Δ") -> str:
    """One comparison: 'a1 - a2: Δ = 1.20, t(42) = 3.10, p = .010 (holm)' (a planned
    contrast's estimate as ψ)."""
    by = f" [{row['by']}]" if row.get("by") else ""
    return (
        f"{row['contrast']}{by}: {symbol} = {fmt_num(row['estimate'])}, "
        f"t({fmt_df(row['df'])}) = {fmt_num(row['t'])}, {fmt_p(row['p_adj'])} "
        f"({row['adjust']})"
    )
