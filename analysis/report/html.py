"""Self-contained HTML report (Jinja2 template, matplotlib figures inlined as PNG).

``stylesheet_text`` and ``html_table`` live in :mod:`._html` and are re-exported here.
"""

from __future__ import annotations

import jinja2
import markupsafe
from perceptlab.analysis.report._pieces import (  # plt: pyplot on the headless backend
    html_table,
    plt,
    stylesheet_text,
)
from perceptlab.analysis.report._pieces import png_base64 as _png

__all__ = ["figures", "html_table", "stylesheet_text", "to_html"]

MAX_FIGURES = 16

TEMPLATE = jinja2.Template(
    """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
{% if stylesheet %}<link rel="stylesheet" href="{{ stylesheet }}">{% else %}<style>
{{ css }}</style>{% endif %}</head><body>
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
<p class="note">Estimated marginal means; error bars are 95 % confidence intervals
(within-participant Cousineau-Morey intervals for effects with within factors,
between-participant intervals otherwise).</p>
{% for fig in figures %}<figure><img alt="{{ fig.alt }}" src="data:image/png;base64,{{ fig.png }}">
<figcaption>{{ fig.alt }}</figcaption></figure>{% endfor %}{% endif %}
<h2>Excluded participants</h2>{{ excluded_table }}
<h2>Rows left out</h2>{{ dropped_table }}
</body></html>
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


def _error_bar(row: dict) -> float:
    """Half-width of the 95 % CI: Cousineau-Morey's where defined, else between-participant."""
    value = row.get("ci_cm") if row.get("ci_cm") is not None else row.get("ci")
    return value or 0.0


def bar_chart(rows: list[dict], factor: str, dv: str) -> dict:
    fig, ax = plt.subplots(figsize=(4.2, 3.2))
    labels = [str(r[factor]) for r in rows]
    ax.bar(
        labels,
        [r["emm"] for r in rows],
        yerr=[_error_bar(r) for r in rows],
        capsize=4,
        color="#7aa6c2",
        edgecolor="#2f5d7c",
    )
    ax.set_xlabel(factor)
    ax.set_ylabel(dv)
    ax.spines[["top", "right"]].set_visible(False)
    return {"alt": f"{dv} by {factor}", "png": _png(fig)}


def interaction_plot(rows: list[dict], x: str, trace: str, dv: str) -> dict:
    fig, ax = plt.subplots(figsize=(4.6, 3.2))
    xs = list(dict.fromkeys(str(r[x]) for r in rows))
    for level in dict.fromkeys(str(r[trace]) for r in rows):
        sub = {str(r[x]): r for r in rows if str(r[trace]) == level}
        ax.errorbar(
            xs,
            [sub[v]["emm"] for v in xs],
            yerr=[_error_bar(sub[v]) for v in xs],
            marker="o",
            capsize=3,
            label=f"{trace}={level}",
        )
    ax.set_xlabel(x)
    ax.set_ylabel(dv)
    ax.legend(frameon=False, fontsize=8)
    ax.spines[["top", "right"]].set_visible(False)
    return {"alt": f"{dv}: {x} × {trace} interaction", "png": _png(fig)}


def figures(result: dict) -> list[dict]:
    """Bar charts of every main effect, interaction plots of every two-way interaction."""
    dv = result.get("meta", {}).get("dv", "response")
    by_effect: dict[str, list[dict]] = {}
    for row in result["descriptives"]:
        by_effect.setdefault(row["effect"], []).append(row)
    out: list[dict] = []
    for effect, rows in by_effect.items():
        factors = effect.split(":")
        if len(out) >= MAX_FIGURES:
            break
        if len(factors) == 1:
            out.append(bar_chart(rows, factors[0], dv))
        elif len(factors) == 2:
            out.append(interaction_plot(rows, factors[1], factors[0], dv))
    return out


def to_html(
    result: dict, data=None, title: str | None = None, stylesheet: str | None = None
) -> str:
    """Render the result of :func:`~.result.analyze` as one HTML page.

    ``stylesheet`` is the URL of ``report.css`` where the page is served under a
    Content-Security-Policy without inline styles; without it the style is inlined, so a
    saved report is self-contained. ``data`` is not needed (the figures are drawn from
    ``result["descriptives"]``) and is accepted for symmetry with the other front ends.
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
        figures=figures(result),
        excluded_table=html_table(result["excluded"]),
        dropped_table=html_table(result.get("dropped_rows", [])),
        warnings=meta.get("warnings", []),
        preregistration=meta.get("preregistration"),
        stylesheet=stylesheet,
        css=markupsafe.Markup(stylesheet_text()) if stylesheet is None else "",
    )
