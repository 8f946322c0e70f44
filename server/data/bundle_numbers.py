"""The numbers of perceptlab's report as ``key -> value``: the bundle's `analysis/numbers.tsv`.

The keys are those `analysis.R` prints (``NUMBER<TAB>key<TAB>value``, `bundle_r.py`): a
table's name, the row's labels and the statistic, joined by ``/``, e.g.
``anova/profile/F``, ``posthoc/profile/-/model - linear/p_adj`` (``-``: no `by` group),
``descriptives/profile:duration/profile=model,duration=9/mean``,
``thresholds/pooled/model/threshold``. A value is a number, or None where the report shows
none (R prints NA there). :data:`TOLERANCES` says how closely R's value is expected to agree
with each, the tolerances the analysis tests use against the same R functions.
"""

from __future__ import annotations

import math
from typing import Any

ANOVA_STATS = ("df1", "df2", "mse", "F", "p", "ges", "pes", "eps_gg", "eps_hf", "p_gg", "p_hf")
MIXED_STATS = ("df1", "df2", "F", "p")
MULTIVARIATE_STATS = ("statistic", "F", "df1", "df2", "p")
COMPARISON_STATS = ("estimate", "se", "df", "t", "p", "p_adj", "ci_low", "ci_high")
DESCRIPTIVE_STATS = ("n", "mean", "sd", "se", "se_cm", "ci", "ci_cm", "emm")
BINOMIAL_STATS = ("n", "k", "proportion", "p", "ci_low", "ci_high")


def _number(value: Any) -> float | None:
    if value is None or isinstance(value, str):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def rating_numbers(result: dict) -> dict[str, float | None]:
    """The numbers of :func:`perceptlab.analysis.report.result.analyze`'s result."""
    meta = result["meta"]
    mixed = meta.get("model") == "mixed"
    out: dict[str, float | None] = {"n_participants": _number(meta["n_participants"])}
    if mixed:
        out["n_trials"] = _number(meta.get("n_trials"))
        for row in meta.get("variance") or []:
            var2 = row.get("var2") or "-"
            key = f"variance/{row['group']}/{row['var1'] or '-'}/{var2}/vcov"
            out[key] = _number(row["vcov"])
    for row in result["anova"]:
        for stat in MIXED_STATS if mixed else ANOVA_STATS:
            out[f"anova/{row['effect']}/{stat}"] = _number(row.get(stat))
    for row in result["sphericity"]:
        for stat in ("W", "p"):
            out[f"sphericity/{row['effect']}/{stat}"] = _number(row[stat])
    for row in result["multivariate"]:
        for stat in MULTIVARIATE_STATS:
            out[f"multivariate/{row['effect']}/{row['test']}/{stat}"] = _number(row[stat])
    for table in ("posthoc", "contrasts"):
        for row in result.get(table) or []:
            by = row.get("by") or "-"
            for stat in COMPARISON_STATS:
                key = f"{table}/{row['effect']}/{by}/{row['contrast']}/{stat}"
                out[key] = _number(row[stat])
    factors = [*meta.get("between", []), *meta.get("within", [])]
    for row in result["descriptives"]:
        named = [f for f in factors if f in row and row[f] is not None and row[f] == row[f]]
        label = ",".join(f"{f}={row[f]}" for f in named)
        for stat in DESCRIPTIVE_STATS:
            out[f"descriptives/{row['effect']}/{label}/{stat}"] = _number(row.get(stat))
    return out


def choice_numbers(result: dict) -> dict[str, float | None]:
    """The numbers of the choice report (`planning/choice_analysis.analysed`) that R
    recomputes: the order bias, the pairs and the psychometric fits' estimates (not their
    bootstrap intervals, nor the Bradley-Terry scale values)."""
    out: dict[str, float | None] = {}
    if result.get("order"):
        for stat in BINOMIAL_STATS:
            out[f"order/{stat}"] = _number(result["order"][stat])
    pairs = result.get("pairs")
    if pairs is not None:
        for row in pairs.to_dict("records"):
            for stat in (*BINOMIAL_STATS, "p_adj"):
                out[f"pairs/{row['pair']}/{stat}"] = _number(row[stat])
    estimates = result.get("estimates")
    if estimates is not None:
        key = result.get("key") or "procedure"
        for row in estimates.to_dict("records"):
            prefix = f"thresholds/{row['participant']}/{row[key]}"
            out[f"{prefix}/n_trials"] = _number(row["n_trials"])
            if row.get("at_bound") or _number(row.get("threshold")) is None:
                continue  # a bound of the fit, not an estimate: nothing for R to agree with
            out[f"{prefix}/threshold"] = _number(row["threshold"])
            out[f"{prefix}/slope"] = _number(row["slope"])
    return out


# (relative, absolute) tolerance by the key's table and statistic; the first match applies.
TOLERANCES: list[tuple[str, str | None, tuple[float, float]]] = [
    # R's ptukey is not accurate to 1e-6 relative at small df (test_posthoc.py: 5e-3, 1e-9)
    ("posthoc", "p_adj", (5e-3, 1e-9)),
    ("contrasts", "p_adj", (5e-3, 1e-9)),
    # lme4's optimiser against perceptlab's profiled REML (test_mixed_model.py: 1e-4)
    ("variance", None, (1e-4, 1e-8)),
    ("thresholds", "slope", (1e-5, 1e-9)),  # test_psychometric.py: slope 1e-5, threshold 1e-6
    ("thresholds", "threshold", (1e-6, 1e-9)),
    ("", None, (1e-6, 1e-9)),  # the ANOVA, post hoc and binomial tests' 1e-6 relative
]
MIXED_TOLERANCE = (1e-4, 1e-8)  # every number of a mixed model (test_mixed_model.py, KR tests)


def tolerance(key: str, mixed: bool = False) -> tuple[float, float]:
    """(relative, absolute) agreement expected of R's value of ``key``."""
    table, stat = key.split("/")[0], key.split("/")[-1]
    if mixed and table in ("anova", "posthoc", "contrasts", "variance", "n_trials"):
        return MIXED_TOLERANCE if stat != "p_adj" else (5e-3, 1e-8)
    for prefix, wanted, found in TOLERANCES:
        if table.startswith(prefix) and (wanted is None or wanted == stat):
            return found
    return TOLERANCES[-1][2]


def to_tsv(numbers: dict[str, float | None]) -> str:
    """``key<TAB>value`` lines (NA for a value the report does not show)."""
    lines = ["key\tvalue"]
    lines += [f"{key}\t{'NA' if value is None else repr(value)}" for key, value in numbers.items()]
    return "\n".join(lines) + "\n"


def parse_r_output(text: str) -> dict[str, float | None]:
    """The ``NUMBER<TAB>key<TAB>value`` lines of analysis.R's output."""
    out: dict[str, float | None] = {}
    for line in text.splitlines():
        if line.startswith("NUMBER\t"):
            _, key, value = line.split("\t", 2)
            out[key] = None if value.strip() == "NA" else float(value)
    return out
