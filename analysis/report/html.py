"""Self-contained HTML report (Jinja2 template, figures inlined as SVG by :mod:`.plots`).

``stylesheet_text`` and ``html_table`` live in :mod:`._pieces` and are re-exported here.
"""

from __future__ import annotations

import jinja2
import markupsafe
from perceptlab.analysis.report._pieces import html_table, stylesheet_text
from perceptlab.analysis.report.plots import means_plot, participant_means

__all__ = ["figures", "html_table", "stylesheet_text", "to_html"]

MAX_FIGURES = 16

TEMPLATE = jinja2.Template(
    """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
{% if stylesheet %}<link rel="stylesheet" href="{{ stylesheet }}">{% else %}<style>
{{ css }}</style>{% endif %}</head><body><main>
<h1>{{ title }}</h1>
<p class="note">{{ summary }}</p>
{% if preregistration %}<p id="preregistration"
 class="{{ 'note' if preregistration.matches else 'warn' }}">
Preregistration: {{ preregistration.message }}</p>{% endif %}
<h2>Results</h2>
{% if warnings %}<ul class="warn">{% for w in warnings %}<li>{{ w }}</li>{% endfor %}</ul>
{% endif %}
<ul class="apa">{% for line in apa_lines %}<li>{{ line }}</li>{% endfor %}</ul>
{% if mixed %}<h2>Linear mixed model</h2>{{ anova_table }}
<p class="note">Type 3 F tests of the sum-to-zero coded fixed effects on every trial (REML
fit), {{ ddf_note }}</p>
<h2>Random effects</h2>{{ variance_table }}{% else %}
<h2>ANOVA</h2>{{ anova_table }}
<p class="note">Type III sums of squares (sum-to-zero coding); MSE and F use the uncorrected
df; ε (Greenhouse-Geisser, Huynh-Feldt with Lecoutre's correction, reported uncapped) and the
corrected p-values are given for within effects; η²G is generalized eta squared.</p>
<h2>Sphericity (Mauchly's test)</h2>{{ sphericity_table }}
<h2>Multivariate tests</h2>{{ multivariate_table }}{% endif %}
{% if posthoc_table %}<h2>Pairwise comparisons</h2>{{ posthoc_table }}
<p class="note">{{ posthoc_note }}</p>{% endif %}
{% if contrasts_table %}<h2>Planned contrasts</h2>{{ contrasts_table }}
<p class="note">{{ contrasts_note }}</p>{% endif %}
{% if figures %}<h2>Figures</h2>
<p class="note">Estimated marginal means (points) with 95 % confidence intervals (lines):
within-participant intervals (Cousineau's normalisation with Morey's correction) for effects
with within factors, between-participant intervals otherwise; each figure names its own.
{% if scale_range %}The y axis is the rating scale's range. {% endif %}{% if with_participants
%}The faint dots are each participant's means.{% endif %}</p>
{% for fig in figures %}<figure>{{ fig.svg }}
<figcaption>{{ fig.caption }}</figcaption></figure>{% endfor %}{% endif %}
<h2>Excluded participants</h2>{{ excluded_table }}
<h2>Rows left out</h2>{{ dropped_table }}
</main></body></html>
""",
    autoescape=True,
)

POSTHOC_NOTES = {
    "multivariate": "Multivariate error model (afex's default): each contrast's own standard "
    "error from the within-group covariance of the cells, df = N - groups.",
    "univariate": "Univariate error model (emmeans): the aov error strata, combined with "
    "Satterthwaite's df where a contrast spans strata; sphericity assumed within each.",
    "pooled": "Pooled error: every within contrast against the one participant x cell "
    "residual (aov(y ~ ... + Error(participant))).",
    "mixed": "Linear mixed model: contrasts of the model's estimated marginal means with "
    "the model's df (Satterthwaite's, or Kenward-Roger's where the report says so).",
}
ADJUST_NOTES = {
    "tukey": "Tukey HSD (studentized range, each contrast's df).",
    "bonferroni": "Bonferroni-adjusted.",
    "holm": "Holm-adjusted; intervals are Bonferroni's.",
    "sidak": "Šidák-adjusted.",
    "none": "Not adjusted for multiple comparisons.",
}


def figures(result: dict, data=None, scale_range: tuple[float, float] | None = None) -> list[dict]:
    """A point-and-interval plot (:func:`~.plots.means_plot`) of every main effect and every
    two-way interaction; each participant's means drawn behind them where ``data`` (the
    frame analysed) is given; the y axis the scale's ``scale_range`` where given."""
    meta = result.get("meta", {})
    dv = meta.get("dv", "response")
    by_effect: dict[str, list[dict]] = {}
    for row in result["descriptives"]:
        by_effect.setdefault(row["effect"], []).append(row)
    out: list[dict] = []
    for effect, rows in by_effect.items():
        factors = effect.split(":")
        if len(out) >= MAX_FIGURES:
            break
        if len(factors) <= 2:
            people = participant_means(data, meta, factors) if data is not None else None
            out.append(means_plot(rows, factors, dv, len(out), people, scale_range))
    return out


def to_html(
    result: dict,
    data=None,
    title: str | None = None,
    stylesheet: str | None = None,
    scale_range: tuple[float, float] | None = None,
) -> str:
    """Render the result of :func:`~.result.analyze` as one HTML page.

    ``stylesheet`` is the URL of ``report.css`` where the page is served under a
    Content-Security-Policy without inline styles; without it the style is inlined, so a
    saved report is self-contained. ``data``, the frame that was analysed, adds each
    participant's means to the figures (drawn faintly behind the means).
    ``scale_range`` (low, high), the rating scale's ends, is the figures' y axis (without
    it, the data's range).
    """
    from perceptlab.analysis.report.result import (
        ANOVA_KEYS,
        MIXED_KEYS,
        MULTIVARIATE_KEYS,
        POSTHOC_KEYS,
    )
    from perceptlab.analysis.report.text import design_summary, headlines

    meta = result.get("meta", {})
    lines = headlines(result)
    summary = f"Dependent variable {design_summary(meta)}."
    return TEMPLATE.render(
        title=title or f"Analysis of {meta.get('dv', 'response')}",
        summary=summary,
        apa_lines=lines,
        mixed=meta.get("model") == "mixed",
        ddf_note=(
            "with Kenward-Roger's denominator df, adjusted covariance and scaled F, as "
            "pbkrtest computes them."
            if meta.get("ddf") == "kenward-roger"
            else "with Satterthwaite's denominator df, as lmerTest computes them."
        ),
        anova_table=html_table(
            result["anova"], MIXED_KEYS if meta.get("model") == "mixed" else ANOVA_KEYS
        ),
        variance_table=html_table(meta.get("variance") or []),
        sphericity_table=html_table(result["sphericity"]),
        multivariate_table=html_table(result["multivariate"], MULTIVARIATE_KEYS),
        posthoc_table=html_table(result["posthoc"], POSTHOC_KEYS) if result["posthoc"] else "",
        posthoc_note=(
            f"{POSTHOC_NOTES.get(meta.get('posthoc_model'), '')} "
            f"{ADJUST_NOTES.get(meta.get('adjust'), '')}"
        ),
        contrasts_table=(
            html_table(result["contrasts"], POSTHOC_KEYS) if result.get("contrasts") else ""
        ),
        contrasts_note=(
            f"{POSTHOC_NOTES.get(meta.get('posthoc_model'), '')} "
            f"{ADJUST_NOTES.get(meta.get('contrast_adjust'), '')} Polynomial weights are "
            "emmeans' (integer orthogonal polynomials of equally spaced levels, in the "
            "levels' order, whatever their values)."
        ),
        figures=figures(result, data, scale_range),
        scale_range=scale_range,
        with_participants=data is not None,
        excluded_table=html_table(result["excluded"]),
        dropped_table=html_table(result.get("dropped_rows", [])),
        warnings=meta.get("warnings", []),
        preregistration=meta.get("preregistration"),
        stylesheet=stylesheet,
        css=markupsafe.Markup(stylesheet_text()) if stylesheet is None else "",
    )
