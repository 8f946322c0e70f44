"""Statistics for rating experiments: repeated-measures / mixed ANOVA, post hoc tests and
planned contrasts under an explicit error model, descriptives, linear mixed models and
reports. A library: it never imports ``server``.

The names below load on first use, so ``perceptlab.analysis.cli`` (and ``perceptlab --help``)
start without pandas or scipy. ``to_html`` lives in :mod:`perceptlab.analysis.report.html`.
"""

from importlib import import_module

_EXPORTS = {
    # choice (2AFC) trials and their report
    "pair_proportions": "choice.proportions",
    "order_bias": "choice.proportions",
    "bradley_terry": "choice.scale_values",
    "bradley_terry_test": "choice.scale_values",
    "choice_report": "choice.report",
    "choice_figures": "choice.report",
    "RMAnova": "anova.repeated_measures",
    "rm_anova": "anova.repeated_measures",
    "descriptives": "anova.descriptives",
    "MixedResult": "mixed.model",
    "mixed_model": "mixed.model",
    "mixed_pairwise": "mixed.model",
    "pairwise": "anova.posthoc",
    "planned_contrasts": "anova.planned",
    "analyze": "report.result",
    "to_text": "report.text",
    # adaptive procedures and threshold estimates
    "Observer": "adaptive.observers",
    "QuestPlus": "adaptive.quest",
    "Staircase": "adaptive.staircase",
    "fit_psychometric": "adaptive.psychometric",
    "psychometric": "adaptive.psychometric",
    "simulate_observer": "adaptive.observers",
    "threshold_estimates": "adaptive.thresholds",
    "track_reversals": "adaptive.staircase",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
