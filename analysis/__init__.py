"""Statistics for rating experiments: repeated-measures / mixed ANOVA, post hoc tests and
planned contrasts under an explicit error model, descriptives, linear mixed models and
reports. A library: it never imports ``server``.

The names below load on first use (each is then a plain attribute of the package), so
``perceptlab.analysis`` and ``perceptlab.analysis.options`` (and with them the design's
validation and ``perceptlab --help``) import without numpy, pandas or scipy. No module
directly in the package shares a name with them (tests/analysis/test_public_api.py).
"""

from importlib import import_module
from typing import Any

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
    "to_html": "report.html",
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


def __getattr__(name: str) -> Any:
    """Load a public name on first access and keep it in the package's namespace."""
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value  # later accesses find it without calling __getattr__
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
