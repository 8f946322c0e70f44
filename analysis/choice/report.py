"""Self-contained HTML report of choice (2AFC) designs: pairs and adaptive procedures.

Same page style and helpers as :mod:`.report`. Pair trials (a ``chosen`` and ``unchosen``,
no ``procedure``) give the proportions per pair, the order-bias test and Bradley-Terry scale
values; adaptive trials (``procedure``, ``x``, ``yes``) give each participant's tracks and
the threshold estimates of :func:`perceptlab.analysis.threshold_estimates`.
"""

from __future__ import annotations

import base64

import jinja2
import markupsafe
import pandas as pd
from perceptlab.analysis.choice._plots import forest_plot, parameter_label, scale_plot, tracks_plot
from perceptlab.analysis.choice.proportions import order_bias, pair_proportions
from perceptlab.analysis.choice.scale_values import bradley_terry, bradley_terry_test
from perceptlab.analysis.report import apa
from perceptlab.analysis.report._pieces import html_table, png_bytes, stylesheet_text

TEMPLATE = jinja2.Template(
    """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }}</title>
{% if stylesheet %}<link rel="stylesheet" href="{{ stylesheet }}">{% else %}<style>
{{ css }}</style>{% endif %}</head><body><main>
<h1>{{ title }}</h1>
{% if summary %}<p class="note">{{ summary }}</p>{% endif %}
<p class="note">{{ counts }}</p>
{% if warnings %}<ul class="warn">{% for w in warnings %}<li>{{ w }}</li>{% endfor %}</ul>
{% endif %}
{% if order_line %}<h2>Order bias</h2><p id="order-bias" class="apa">{{ order_line }}</p>
{% endif %}
{% if pairs_table %}<h2>Pairs</h2>{{ pairs_table }}
<p class="note">k: the trials on which alternative a was chosen, of n; p: exact two-sided
binomial test of a proportion of 1/2; CI: Clopper-Pearson ({{ ci_pct }}); p_adj: {{ adjust }}
over the pairs. {{ pooling_note }}</p>{% endif %}
{% for bt in scales %}<h2>Bradley-Terry scale values: {{ bt.what }}</h2>{{ bt.table }}
<p class="note">Log worths by maximum likelihood (logistic regression on the difference design
matrix), {{ bt.reference }} fixed at 0; Wald {{ ci_pct }} intervals; worth: exp(scale)
normalized to sum 1. {{ bt.test }}</p>{% endfor %}
{% if estimates_table %}<h2>Adaptive procedures: thresholds</h2>{{ estimates_table }}
<p class="note">{{ estimates_note }}</p>{% endif %}
{% if figures %}<h2>Figures</h2>
{% for fig in figures %}<figure><img alt="{{ fig.alt }}" src="data:image/png;base64,{{ fig.png }}">
<figcaption>{{ fig.alt }}</figcaption></figure>{% endfor %}{% endif %}
</main></body></html>
""",
    autoescape=True,
)
PAIR_KEYS = ["pair", "alternative_a", "alternative_b", "n", "k", "proportion", "p", "p_adj",
             "ci_low", "ci_high", "participants"]  # fmt: skip
SCALE_KEYS = ["item", "scale", "se", "ci_low", "ci_high", "worth", "wins", "n_comparisons"]
ESTIMATE_KEYS = ["participant", "n_trials", "threshold", "threshold_ci_low", "threshold_ci_high",
                 "slope", "slope_ci_low", "slope_ci_high", "reversals_mean", "at_bound",
                 "method"]  # fmt: skip


def _filled(data: pd.DataFrame, column: str) -> pd.Series:
    if column not in data.columns:
        return pd.Series(False, index=data.index)
    return data[column].notna() & (data[column].astype(str) != "")


def split_trials(data: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The pair trials and the adaptive trials of an export (rating rows are left out)."""
    if "trial_type" in data.columns:
        data = data[data["trial_type"].astype(str) == "choice"]
    adaptive = _filled(data, "procedure")
    pairs = ~adaptive & _filled(data, "chosen") & _filled(data, "unchosen")
    return data[pairs], data[adaptive]


def _records(frame: pd.DataFrame) -> list[dict]:
    """Table rows; a missing value (the reference's SE, a level pairs do not share) shows "–"."""
    return [
        {k: None if isinstance(v, float) and v != v else v for k, v in row.items()}
        for row in frame.to_dict("records")
    ]


def _level(value):
    """A factor level as text: 9, not 9.0, where a CSV reader made numbers of the levels."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return None if value is None or value != value else str(value)


def _constant(values: pd.Series):
    """The one level of a set of trials, None where they have several (or none)."""
    values = values.dropna()
    return _level(values.iloc[0]) if values.nunique() == 1 else None


def _procedure_levels(adaptive: pd.DataFrame, estimates: pd.DataFrame, factors, key) -> None:
    """Add each factor's level of the procedure (or group) a row of estimates is about."""
    for factor in factors:
        if factor != key and factor in adaptive.columns:
            levels = adaptive.groupby(adaptive[key].astype(str))[factor].agg(_constant)
            estimates[factor] = estimates[key].astype(str).map(levels)


def _shared_levels(pairs: pd.DataFrame, table: pd.DataFrame, factors: list[str]) -> None:
    """Add each factor's level shared by a pair's trials (empty where they differ)."""
    chosen, unchosen = pairs["chosen"].astype(str), pairs["unchosen"].astype(str)
    masks = [
        ((chosen == a) & (unchosen == b)) | ((chosen == b) & (unchosen == a))
        for a, b in zip(table["alternative_a"], table["alternative_b"], strict=True)
    ]
    for factor in factors:
        if factor in pairs.columns:
            table[factor] = [_constant(pairs.loc[mask, factor]) for mask in masks]


def _levels_by_factor(pairs: pd.DataFrame, factors, ci: float, warnings: list) -> list[dict]:
    """Scale values of the compared factor's levels per level of each other factor."""
    compared = pairs[_filled(pairs, "chosen_level")]
    out = []
    for factor in factors:
        if factor not in compared.columns or compared[factor].dropna().nunique() < 2:
            continue
        what = f"levels of the compared factor, by {factor}"
        rows = compared.assign(**{factor: compared[factor].map(_level)})
        try:
            scale = bradley_terry(rows, "chosen_level", "unchosen_level", by=factor, ci=ci)
            test = bradley_terry_test(rows, "chosen_level", "unchosen_level", by=factor)
        except ValueError as error:
            warnings.append(f"Bradley-Terry scale values of the {what}: {error}")
            continue
        out.append({"what": what, "table": scale, "test": test, "by": factor})
    return out


def _estimates(adaptive, trial, function, guess, lapse, n_boot, ci, group) -> pd.DataFrame:
    """The adaptive procedures' estimates, by :func:`perceptlab.analysis.threshold_estimates`."""
    import inspect

    from perceptlab.analysis import threshold_estimates

    options = dict(x="x", yes="yes", participant="participant", procedure="procedure",
                   function=function, guess=guess, lapse=lapse, n_boot=n_boot, ci=ci, seed=0,
                   group=group)  # fmt: skip
    if trial is not None and "trial_order" in inspect.signature(threshold_estimates).parameters:
        options["trial_order"] = trial  # so reversals_mean is computed
    return threshold_estimates(adaptive, **options)


def analyse(
    data: pd.DataFrame,
    *,
    factors: list[str] | None = None,
    group: str | None = None,
    function: str = "logistic",
    guess: float = 0.0,
    lapse: float = 0.0,
    n_boot: int = 1000,
    adjust: str = "holm",
    ci: float = 0.95,
    parameter: str | None = None,
    x_range: tuple[float, float] | None = None,
    estimates: pd.DataFrame | None = None,
) -> dict:
    """Every table and figure of the report, as data (``figures``: name -> (alt, PNG))."""
    pairs, adaptive = split_trials(data)
    out: dict = {"pairs": None, "order": None, "scales": [], "estimates": None, "figures": {},
                 "warnings": [], "n_pairs": len(pairs), "n_adaptive": len(adaptive)}  # fmt: skip
    if len(pairs) + len(adaptive) == 0:
        raise ValueError("choice_report: the data have no choice trials (pairs or procedures)")
    chosen = pd.concat([pairs, adaptive])
    if _filled(chosen, "response").any() or _filled(chosen, "first").any():
        out["order"] = order_bias(chosen, ci=ci)
    if len(pairs):
        table = pair_proportions(pairs, adjust=adjust, ci=ci)
        _shared_levels(pairs, table, factors or [])
        out["pairs"] = table
        kinds = [("stimuli", "chosen", "unchosen")]
        if _filled(pairs, "chosen_level").any():
            kinds.append(("levels of the compared factor", "chosen_level", "unchosen_level"))
        for what, winner, loser in kinds:
            try:
                scale = bradley_terry(pairs, winner, loser, ci=ci)
                test = bradley_terry_test(pairs, winner, loser)
            except ValueError as error:
                out["warnings"].append(f"Bradley-Terry scale values of the {what}: {error}")
                continue
            out["scales"].append({"what": what, "table": scale, "test": test})
            fig = scale_plot(scale, f"Bradley-Terry scale values of the {what}", ci)
            name = "bradley_terry" if winner == "chosen" else "bradley_terry_levels"
            out["figures"][name] = (f"Bradley-Terry scale values of the {what}", png_bytes(fig))
        out["scales"] += _levels_by_factor(pairs, factors or [], ci, out["warnings"])
    if len(adaptive):
        x_label = parameter_label(parameter)
        trial = "trial" if "trial" in adaptive.columns else None
        method = "method" if "method" in adaptive.columns else None
        fig, left = tracks_plot(adaptive, "participant", "procedure", x_label, trial, method, group)
        out["figures"]["staircases"] = (
            "Each participant's tracks: x per trial of each procedure, reversals circled"
            + (f" ({left} participant(s) not drawn)" if left else ""),
            png_bytes(fig),
        )
        if estimates is None:
            estimates = _estimates(adaptive, trial, function, guess, lapse, n_boot, ci, group)
        key = group or "procedure"
        estimates = estimates.copy()
        estimates["participant"] = estimates["participant"].astype(str)
        _procedure_levels(adaptive, estimates, factors or [], key)
        out["estimates"] = estimates
        fig = forest_plot(estimates, key, x_label, ci, x_range)
        out["figures"]["thresholds"] = (
            f"Thresholds per participant and pooled, by {key}",
            png_bytes(fig),
        )
        out["key"] = key
    return out


def choice_figures(data: pd.DataFrame, **options) -> dict[str, bytes]:
    """The report's figures as PNG bytes by name (``bradley_terry``, ``bradley_terry_levels``,
    ``staircases``, ``thresholds``, those the data allow); options: those of
    :func:`choice_report` but ``title``, ``summary`` and ``stylesheet``.

    Examples
    --------
    >>> trials = pd.DataFrame({"chosen": ["A", "A", "B"], "unchosen": ["B", "B", "A"]})
    >>> {name: png[:4] for name, png in choice_figures(trials).items()}
    {'bradley_terry': b'\x89PNG'}
    """
    return {name: png for name, (_, png) in analyse(data, **options)["figures"].items()}


def choice_report(
    data: pd.DataFrame,
    *,
    title: str,
    factors: list[str] | None = None,
    group: str | None = None,
    function: str = "logistic",
    guess: float = 0.0,
    lapse: float = 0.0,
    n_boot: int = 1000,
    summary: str = "",
    adjust: str = "holm",
    ci: float = 0.95,
    parameter: str | None = None,
    x_range: tuple[float, float] | None = None,
    estimates: pd.DataFrame | None = None,
    stylesheet: str | None = None,
) -> str:
    """One HTML page of a choice design's export (one row per response).

    Parameters
    ----------
    data : DataFrame
        The export: pair trials (``chosen``, ``unchosen``, ``response`` or ``first``) and/or
        adaptive trials (``participant``, ``procedure``, ``trial``, ``x``, ``yes``).
    title, summary : str
        The page's heading and a sentence under it.
    factors : list of str, optional
        Factor columns whose level a pair's trials share, shown in the pairs table (and the
        procedures' levels in the thresholds table).
    group : str, optional
        A factor column: thresholds per participant and level of it (procedures pooled),
        drawn in one colour per level; default per procedure.
    function, guess, lapse, n_boot : see :func:`perceptlab.analysis.threshold_estimates`.
    adjust, ci : the pairs' multiplicity adjustment and every interval's level.
    parameter : str, optional
        The procedures' parameter (a make key) for the axis labels: ``duration_frames`` reads
        "blink duration (frames at 30 fps)".
    x_range : (float, float), optional
        A range of x shaded in the thresholds figure (e.g. the durations the clips span).
    estimates : DataFrame, optional
        Threshold estimates already computed (the columns of ``threshold_estimates``).
    stylesheet : str, optional
        URL of ``report.css``; without it the style is inlined (a self-contained page).

    Examples
    --------
    >>> trials = pd.DataFrame({"participant": ["p1"] * 4, "response": [1, 2, 2, 1],
    ...     "chosen": ["A", "A", "B", "A"], "unchosen": ["B", "B", "A", "B"]})
    >>> page = choice_report(trials, title="Pilot")
    >>> page.startswith("<!doctype html>"), "A vs B" in page, "data:image/png" in page
    (True, True, True)
    """
    result = analyse(
        data, factors=factors, group=group, function=function, guess=guess, lapse=lapse,
        n_boot=n_boot, adjust=adjust, ci=ci, parameter=parameter, x_range=x_range,
        estimates=estimates,
    )  # fmt: skip
    ci_pct = f"{ci:.0%}"
    order = result["order"]
    order_line = (
        f"The first-shown alternative was chosen on {order['k']} of {order['n']} choice trials "
        f"({apa.fmt_num(order['proportion'], 3)}, {ci_pct} CI [{apa.fmt_num(order['ci_low'], 3)}, "
        f"{apa.fmt_num(order['ci_high'], 3)}]), exact binomial test against .5: "
        f"{apa.fmt_p(order['p'])}."
        if order
        else ""
    )
    scales = []
    for bt in result["scales"]:
        table, by = bt["table"], bt.get("by")
        references = sorted(set(table.loc[table["se"].isna(), "item"].astype(str)))
        lines = []
        for test in bt["test"].to_dict("records"):
            lines.append(
                (f"{by} = {test[by]}: " if by else "")
                + f"χ²({test['df']}) = {apa.fmt_num(test['chi2'])}, {apa.fmt_p(test['p'])}; "
                f"residual deviance {apa.fmt_num(test['deviance'])} on {test['deviance_df']} df"
            )
        scales.append({
            "what": bt["what"],
            "table": html_table(_records(table), ([by] if by else []) + SCALE_KEYS),
            "reference": f"the reference {' / '.join(references)}",
            "test": "Likelihood-ratio test of equal scale values: " + "; ".join(lines) + ".",
        })  # fmt: skip
    pairs = result["pairs"]
    estimates = result["estimates"]
    keys = list(PAIR_KEYS) + [f for f in (factors or []) if pairs is not None and f in pairs]
    estimate_keys = []
    if estimates is not None:
        extra = [f for f in (factors or []) if f in estimates.columns and f != result["key"]]
        estimate_keys = ["participant", result["key"], *extra]
        estimate_keys += [k for k in ESTIMATE_KEYS[1:] if k in estimates.columns]
    n_people = data["participant"].nunique() if "participant" in data.columns else None
    counts = f"{result['n_pairs']} pair trial(s) and {result['n_adaptive']} adaptive trial(s)" + (
        f" of {n_people} participant(s)." if n_people is not None else "."
    )
    return TEMPLATE.render(
        title=title,
        summary=summary,
        counts=counts,
        warnings=result["warnings"],
        order_line=order_line,
        pairs_table=html_table(_records(pairs), keys) if pairs is not None else "",
        ci_pct=ci_pct,
        adjust=adjust,
        pooling_note=pairs.attrs.get("note", "") if pairs is not None else "",
        scales=scales,
        estimates_table=(
            html_table(_records(estimates), estimate_keys) if estimates is not None else ""
        ),
        estimates_note=(
            f"Per participant and {result.get('key')}; participant 'pooled': all participants "
            f"(cluster bootstrap over participants). {function} psychometric function, guess "
            f"{guess:g}, lapse {lapse:g}; {ci_pct} bootstrap intervals."
        ),
        figures=[
            {"alt": alt, "png": base64.b64encode(png).decode("ascii")}
            for alt, png in result["figures"].values()
        ],
        stylesheet=stylesheet,
        css=markupsafe.Markup(stylesheet_text()) if stylesheet is None else "",
    )
