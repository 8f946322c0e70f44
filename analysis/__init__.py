"""Statistics for rating experiments: repeated-measures / mixed ANOVA, post hoc tests and
planned contrasts under an explicit error model, descriptives, linear mixed models and
reports. A library: it never imports ``server``.

The names below load on first use, so ``perceptlab.analysis.cli`` (and ``perceptlab --help``)
start without pandas or scipy. ``to_html`` lives in :mod:`perceptlab.analysis.report`.
"""

from importlib import import_module

_EXPORTS = {
    # choice (2AFC) trials and their report
    "pair_proportions": "choice",
    "order_bias": "choice",
    "bradley_terry": "scale_values",
    "bradley_terry_test": "scale_values",
    "choice_report": "choice_html",
    "choice_figures": "choice_html",
    "RMAnova": "anova",
    "rm_anova": "anova",
    "descriptives": "descriptives",
    "MixedResult": "mixed",
    "mixed_model": "mixed",
    "mixed_pairwise": "mixed",
    "pairwise": "posthoc",
    "planned_contrasts": "planned",
    "analyze": "result",
    "to_text": "text",
    # adaptive procedures and threshold estimates
    "Observer": "observers",
    "QuestPlus": "quest",
    "Staircase": "staircase",
    "fit_psychometric": "psychometric",
    "psychometric": "psychometric",
    "simulate_observer": "observers",
    "threshold_estimates": "thresholds",
    "track_reversals": "staircase",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
