"""Every choice the analysis offers, said once: the design schema (``analysis:`` in a
design's YAML), ``perceptlab analyze``'s options and the library's checks all read them here.

Standard library only, so the schema and the command line import it without pandas, numpy
or scipy. Each choice is a ``Literal`` (for pydantic and the type checker) and the tuple of
its values in the order they are shown (``typing.get_args`` of it)::

    >>> ADJUSTMENTS
    ('tukey', 'bonferroni', 'holm', 'sidak', 'none')
    >>> "pooled" in ERRORS, "pooled" in POSTHOC_MODELS
    (True, False)

The written form of a planned contrast (``duration=poly``, ``profile=model vs SL:1,0,-1,0,0``)
is parsed by :func:`perceptlab.analysis.anova.contrast_spec.parse_contrast`, also pure Python.
"""

from __future__ import annotations

from typing import Literal, get_args

__all__ = [
    "ADJUSTMENTS",
    "CONTRAST_ADJUSTMENTS",
    "DDF_METHODS",
    "ERRORS",
    "FORMATS",
    "MODELS",
    "POSTHOC_MODELS",
    "P_ADJUSTMENTS",
    "Adjustment",
    "ContrastAdjustment",
    "DdfMethod",
    "ErrorModel",
    "Format",
    "Model",
    "PAdjustment",
    "PosthocModel",
]

# Family-wise adjustment of the post hocs (p-values and intervals): emmeans' adjust.
Adjustment = Literal["tukey", "bonferroni", "holm", "sidak", "none"]
ADJUSTMENTS: tuple[str, ...] = get_args(Adjustment)

# Adjustment of the planned contrasts within each family (emmeans' default: none).
ContrastAdjustment = Literal["none", "bonferroni", "holm", "sidak"]
CONTRAST_ADJUSTMENTS: tuple[str, ...] = get_args(ContrastAdjustment)

# Adjustment of p-values alone (tests without intervals: the choice proportions).
PAdjustment = Literal["holm", "bonferroni", "sidak", "none"]
P_ADJUSTMENTS: tuple[str, ...] = get_args(PAdjustment)

# The model of an analysis (analyze(model=...), `analysis: model:`, --model).
Model = Literal["multivariate", "univariate", "mixed"]
MODELS: tuple[str, ...] = get_args(Model)

# The model of the ANOVA-based post hocs and planned contrasts (pairwise, planned_contrasts):
# the models of MODELS but the trial-level mixed one, which has its own (mixed_pairwise).
PosthocModel = Literal["multivariate", "univariate"]
POSTHOC_MODELS: tuple[str, ...] = get_args(PosthocModel)

# The error terms of the within effects: each its own, or one pooled residual (univariate).
ErrorModel = Literal["separate", "pooled"]
ERRORS: tuple[str, ...] = get_args(ErrorModel)

# Denominator degrees of freedom of the mixed model: lmerTest's or pbkrtest's.
DdfMethod = Literal["satterthwaite", "kenward-roger"]
DDF_METHODS: tuple[str, ...] = get_args(DdfMethod)

# Renderings of a result (to_dict's JSON, to_text, to_html).
Format = Literal["json", "text", "html"]
FORMATS: tuple[str, ...] = get_args(Format)
