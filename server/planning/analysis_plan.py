"""A design's declared analysis as one call of `perceptlab.analysis.report.result.analyze`.

The dashboard's report, `perceptlab analyze SLUG` and the tests all go through
:func:`analysis_call`, so the declared analysis is said once; command-line flags override the
declaration only when they are given.
"""

from __future__ import annotations

from typing import Any

from perceptlab.server.design.schema import Analysis, Design

# the keyword arguments of analyze() that a plan (or a flag) can set
KEYS = (
    "dv",
    "within",
    "between",
    "observed",
    "posthoc",
    "simple",
    "adjust",
    "model",
    "error",
    "random",
    "contrasts",
    "contrast_adjust",
    "ddf",
)


def analysis_call(plan: Analysis | None, given: dict[str, Any] | None = None) -> dict[str, Any]:
    """Keyword arguments for ``analyze(frame, **call)``: the plan, then the given overrides.

    ``given`` holds only what the user said (a flag's None means "not given"). Without a
    plan the library's defaults apply to whatever is not given.

    >>> analysis_call(Analysis(within=["a"], adjust="holm"), {"adjust": "bonferroni"})["adjust"]
    'bonferroni'
    """
    declared = plan or Analysis()
    call: dict[str, Any] = {key: getattr(declared, key) for key in KEYS}
    call["subject"] = "participant"
    for key, value in (given or {}).items():
        if value is not None:
            call[key] = value
    if call["simple"] == "all":
        call["simple"] = True
    call["simple"] = call["simple"] or False
    if call["model"] == "mixed" and not call["random"]:
        call["random"] = ["participant"]
    if call["model"] != "mixed":
        call["random"] = None
        if (given or {}).get("ddf") is None:  # a plan's mixed-model df go with its model
            call["ddf"] = "satterthwaite"
    return call


def in_design_order(design: Design, frame):
    """The frame with each factor column categorical in the design's level order, so tables
    and figures list levels as the design does (and the analysis sees the same order)."""
    import pandas as pd

    out = frame.copy()
    for factor in design.factors:
        if factor.name in out.columns:
            values = out[factor.name].astype(str)
            out[factor.name] = pd.Categorical(values, categories=list(factor.levels))
    return out
