"""Plain-text rendering of :func:`~.result.analyze`'s result, and the headlines and design
summary that the HTML report shares."""

from __future__ import annotations

import pandas as pd
from perceptlab.analysis.report import apa
from perceptlab.analysis.report.result import (
    ANOVA_KEYS,
    MIXED_KEYS,
    MULTIVARIATE_KEYS,
    SPHERICITY_KEYS,
)


def design_summary(meta: dict) -> str:
    """What was analysed, and how the data entered the model (text header, HTML summary).

    >>> print(design_summary({"dv": "rating", "n_participants": 3, "within": ["a"],
    ...                       "model": "mixed", "n_trials": 30, "random": ["participant"]}))
    ... # doctest: +NORMALIZE_WHITESPACE
    rating, 3 participants, 30 trials (one row per trial, none averaged; random intercepts:
    participant); within: a
    """
    if meta.get("model") == "mixed":
        terms = meta.get("random") or []
        intercepts = [t for t in terms if "|" not in t]
        slopes = [t for t in terms if "|" in t]
        parts = [f"random intercepts: {', '.join(intercepts)}"] if intercepts else []
        parts += [f"random slopes: {', '.join(slopes)}"] if slopes else []
        random = "; ".join(parts) or "no random terms"
        how = f"{meta.get('n_trials', '?')} trials (one row per trial, none averaged; {random})"
    else:
        how = "trials averaged per participant x cell"
    factors = [
        f"{kind}: {', '.join(meta[kind])}" for kind in ("within", "between") if meta.get(kind)
    ]  # a kind without factors is not named ("between: -" said nothing)
    return "; ".join(
        [f"{meta.get('dv', 'response')}, {meta.get('n_participants', '?')} participants, {how}"]
        + factors
    )


def _table(rows: list[dict], keys: list[str]) -> str:
    if not rows:
        return "  (none)"
    frame = pd.DataFrame(rows)[keys]
    return frame.to_string(index=False, float_format=lambda x: f"{apa.zeroed(x):.4g}", na_rep="-")


def _title(meta: dict) -> str:
    if meta.get("model") == "mixed":
        return "Linear mixed model"
    if meta.get("error") == "pooled":
        return "Repeated-measures ANOVA (pooled error)"
    return "Repeated-measures ANOVA"


def headline(row: dict, meta: dict) -> str:
    """One effect's test, the correction named: the line every report leads with.

    The within effects of the separate-error ANOVA use Greenhouse-Geisser's correction
    where epsilon < 1; the pooled-error and mixed-model tests say which they are.
    """
    error, model = meta.get("error", "separate"), meta.get("model")
    if model == "mixed":
        line = apa.anova_line(row, effect_size=False)
        return f"{row['effect']}: {line} (mixed model, {_ddf(meta)} df)"
    if error == "pooled" and row.get("eps_gg") is None and _is_within(row, meta):
        return f"{row['effect']}: {apa.anova_line(row)} (pooled error)"
    if row.get("eps_gg") is not None and row["eps_gg"] < 1:
        return f"{row['effect']}: {apa.anova_line(row, 'gg')} (Greenhouse-Geisser)"
    return f"{row['effect']}: {apa.anova_line(row)}"


def _is_within(row: dict, meta: dict) -> bool:
    return bool(set(row["effect"].split(":")) & set(meta.get("within", [])))


def _ddf(meta: dict) -> str:
    return "Kenward-Roger" if meta.get("ddf") == "kenward-roger" else "Satterthwaite"


def headlines(result: dict) -> list[str]:
    """The headline of every effect (see :func:`headline`)."""
    meta = result.get("meta", {})
    return [headline(row, meta) for row in result["anova"]]


def to_text(result: dict) -> str:
    """Plain-text report: APA lines, then the full tables."""
    meta = result.get("meta", {})
    lines = [f"{_title(meta)} of {design_summary(meta)}", ""]
    if meta.get("preregistration"):  # the caller's note of the plan this report follows
        lines += [f"Preregistration: {meta['preregistration']['message']}", ""]
    lines += [f"Warning: {w}" for w in meta.get("warnings", [])]
    lines += headlines(result)
    if meta.get("model") == "mixed":
        lines += [
            "",
            f"Type 3 F tests ({_ddf(meta)} denominator df)",
            _table(result["anova"], MIXED_KEYS),
            "",
            "Random effects (variances and covariances)",
            _table(meta.get("variance") or [], ["group", "var1", "var2", "vcov"]),
        ]
    else:
        lines += [
            "",
            "ANOVA table",
            _table(result["anova"], ANOVA_KEYS),
            "",
            "Mauchly's test of sphericity",
            _table(result["sphericity"], SPHERICITY_KEYS),
            "",
            "Multivariate tests",
            _table(result["multivariate"], MULTIVARIATE_KEYS),
        ]
    model = meta.get("posthoc_model")
    model = f"linear mixed model, {_ddf(meta)} df" if model == "mixed" else f"{model} error model"
    if result["posthoc"]:
        lines += ["", f"Pairwise comparisons (estimated marginal means; {model})"]
        lines += [f"{r['effect']}: {apa.posthoc_line(r)}" for r in result["posthoc"]]
    if result.get("contrasts"):
        lines += ["", f"Planned contrasts (estimated marginal means; {model})"]
        lines += [f"{r['effect']}: {apa.posthoc_line(r, 'ψ')}" for r in result["contrasts"]]
    lines += ["", "Rows left out"]
    lines += [f"  {d['rows']}: {d['reason']}" for d in result.get("dropped_rows", [])] or [
        "  (none)"
    ]
    lines += ["", "Excluded participants"]
    lines += [f"  {e.get('participant')}: {e.get('reason')}" for e in result["excluded"]] or [
        "  (none)"
    ]
    return "\n".join(lines) + "\n"
