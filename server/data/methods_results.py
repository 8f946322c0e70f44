"""The Results section and the analysis plan's paragraph, from the report's result object.

Every number is the report's: the tests are the report's headlines
(:func:`perceptlab.analysis.report.text.headline`, the correction it names included), the post
hocs and contrasts its lines (:func:`~perceptlab.analysis.report.apa.posthoc_line`), the
means and the choice tables formatted by the same :mod:`~perceptlab.analysis.report.apa`
functions. Nothing here computes or rounds a statistic of its own.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

from perceptlab.analysis.report import apa
from perceptlab.analysis.report.text import headline
from perceptlab.server.data.methods_format import Block
from perceptlab.server.data.methods_text import ADJUSTMENTS, count, listed

if TYPE_CHECKING:
    from perceptlab.server.data.methods import Facts

ALPHA = 0.05
NOTES = {"Greenhouse-Geisser": "Greenhouse–Geisser corrected"}
DDF = {"satterthwaite": "Satterthwaite's", "kenward-roger": "Kenward–Roger's"}


def effect_name(effect: str) -> str:
    """'the main effect of profile', 'the profile × duration interaction'."""
    parts = effect.split(":")
    if len(parts) == 1:
        return f"the main effect of {effect}"
    return f"the {' × '.join(parts)} interaction"


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:]


def test_line(row: dict, meta: dict) -> tuple[str, str, float | None]:
    """The report's headline of ``row`` split into its APA line and its note (the correction
    or the error term, '' for none), and the p-value the line prints."""
    line = headline(row, meta)[len(row["effect"]) + 2 :]
    note = ""
    found = re.fullmatch(r"(.*) \(([^()]*)\)", line)
    if found:
        line, note = found.groups()
    printed = re.search(r"p [<=] [^,]*", line)
    candidates = [row.get(key) for key in ("p_gg", "p_hf", "p")]
    p = next(
        (
            value
            for value in candidates
            if value is not None and printed and apa.fmt_p(value) == printed.group()
        ),
        None,
    )
    return line, note, p


def anova_sentences(result: dict) -> list[str]:
    meta = result.get("meta", {})
    out = []
    for row in result["anova"]:
        line, note, p = test_line(row, meta)
        verdict = (
            "could not be tested"
            if p is None
            else ("was significant" if p < ALPHA else "was not significant")
        )
        told = f", {NOTES.get(note, note)}" if note else ""
        out.append(f"{_sentence(effect_name(row['effect']))} {verdict}, {line}{told}.")
    return out


def multivariate(result: dict) -> list[Block]:
    """The report's multivariate tests (Pillai's trace) of the within effects with more than
    one df, where the ANOVA has them (separate errors): the thesis's Ch2 reports these."""
    rows = [
        row
        for row in result.get("multivariate", [])
        if row.get("test") == "Pillai" and (row.get("df1") or 0) > 1
    ]
    if not rows:
        return []
    return [
        Block("p", "Multivariate tests of the within effects with more than one df:"),
        Block(
            "list",
            items=[
                f"{row['effect'].replace(':', ' × ')}: {apa.multivariate_line(row)}" for row in rows
            ],
        ),
    ]


def _family(rows: list[dict]) -> dict[tuple, list[dict]]:
    families: dict[tuple, list[dict]] = {}
    for row in rows:
        families.setdefault((row["effect"], row.get("by") is not None), []).append(row)
    return families


def _by(row: dict) -> list[str]:
    """A simple effect's 'smile_type=posed, character=KB' as its parts."""
    return [part.strip() for part in str(row.get("by") or "").split(",") if "=" in part]


def _error_model(meta: dict) -> str:
    model = meta.get("posthoc_model")
    if model == "mixed":
        return f"the mixed model, {DDF.get(meta.get('ddf') or '', 'Satterthwaite')} df"
    return {
        "multivariate": "the multivariate error model (each contrast's own error)",
        "univariate": "the univariate error model (the ANOVA's error strata)",
        "pooled": "the pooled error",
    }.get(model or "", f"the {model} error model")


def comparisons(result: dict) -> list[Block]:
    meta = result.get("meta", {})
    out = []
    for (effect, simple), rows in _family(result["posthoc"]).items():
        adjust = ADJUSTMENTS.get(rows[0]["adjust"], rows[0]["adjust"])
        what = effect.replace(":", " × ")
        others = listed(sorted({part.split("=")[0] for row in rows for part in _by(row)}))
        within = f" within each level of {others} (simple effects)" if simple else ""
        out.append(
            Block(
                "p",
                f"Pairwise comparisons of the estimated marginal means of {what}{within}, "
                f"with {adjust} and {_error_model(meta)}:",
            )
        )
        out.append(Block("list", items=[apa.posthoc_line(row) for row in rows]))
    for (effect, _), rows in _family(result.get("contrasts") or []).items():
        adjust = ADJUSTMENTS.get(rows[0]["adjust"], rows[0]["adjust"])
        out.append(
            Block(
                "p",
                f"Planned contrasts of {effect.replace(':', ' × ')} (estimates ψ), with "
                f"{adjust} within the family and {_error_model(meta)}:",
            )
        )
        out.append(Block("list", items=[apa.posthoc_line(row, "ψ") for row in rows]))
    return out


def means_table(facts: Facts, result: dict) -> Block | None:
    """The marginal means (M, SD, n) of each main effect, from the report's descriptives."""
    rows = []
    factors = {f.name for f in facts.design.factors}
    for row in result.get("descriptives", []):
        effect = row.get("effect")
        if effect not in factors:
            continue
        rows.append(
            [
                effect,
                str(row.get(effect)),
                apa.fmt_num(row.get("mean")),
                apa.fmt_num(row.get("sd")),
                str(row.get("n")),
            ]
        )
    if not rows:
        return None
    dv = result["meta"].get("dv", "response")
    return Block(
        "table",
        f"Means (M) and standard deviations (SD) of {dv} per level of each factor, over "
        "the participants' cell means",
        header=["factor", "level", "M", "SD", "n"],
        rows=rows,
    )


def results_section(facts: Facts, result: dict[str, Any]) -> list[Block]:
    out = [Block("h1", "Results")]
    if facts.design.trial == "choice":
        return out + choice_results(facts, result)
    meta = result.get("meta", {})
    out += [
        Block("note", f"the analysis warns: {warning}.") for warning in meta.get("warnings", [])
    ]
    table = means_table(facts, result)
    if table is not None:
        out.append(table)
    out.append(Block("p", " ".join(anova_sentences(result))))
    out += multivariate(result)
    variance = meta.get("variance") or []
    if variance:
        parts = [
            " ".join(str(row[key]) for key in ("group", "var1") if row.get(key))
            + f" σ² = {apa.fmt_num(row.get('vcov'))}"
            for row in variance
            if not row.get("var2")  # a variance, not a covariance
        ]
        out.append(Block("p", f"Random-effect variances: {'; '.join(parts)}."))
    out += comparisons(result)
    out.append(
        Block("note", "say what the significant effects mean for the hypotheses, with a figure.")
    )
    return out


def contrast_words(spec: str) -> str:
    """A contrast as `--contrast` writes it, in words.

    >>> contrast_words("profile=model vs others:2,-1,-1")
    'profile: model vs others (weights 2, −1, −1)'
    >>> contrast_words("duration|character=poly2")
    'the polynomial trends of duration up to degree 2, within each level of character'
    """
    target, _, body = spec.partition("=")
    factor, _, by = target.partition("|")
    within = f", within each level of {by.strip()}" if by else ""
    body = body.strip()
    if body.startswith("poly"):
        degree = body[4:]
        upto = f" up to degree {degree}" if degree else ""
        return f"the polynomial trends of {factor.strip()}{upto}{within}"
    named = []
    for part in filter(None, (p.strip() for p in body.split(";"))):
        name, _, weights = part.rpartition(":")
        shown = ", ".join(w.strip().replace("-", "−") for w in weights.split(","))
        named.append(f"{name.strip()} (weights {shown})")
    return f"{factor.strip()}{within}: {'; '.join(named)}"


def _dv(meta: dict) -> str:
    dv = meta.get("dv") or "response"
    return "ratings" if dv == "response" else f"{dv} values"


def plan_text(facts: Facts, result: dict[str, Any]) -> str:
    """The analysis as it was run (the report's call, which the lock compares)."""
    if facts.design.trial == "choice":
        return choice_plan(facts)
    meta = result.get("meta", {})
    if meta.get("model") == "mixed":
        terms = meta.get("random") or []
        intercepts = [t for t in terms if "|" not in t]
        slopes = [t for t in terms if "|" in t]
        random = [f"random intercepts for {listed(intercepts)}"] if intercepts else []
        random += [f"random slopes {listed(slopes)}"] if slopes else []
        text = (
            f"A linear mixed model of every trial's {meta.get('dv')} (REML, as lme4's lmer), "
            f"with {' and '.join(random) or 'no random terms'}, tested each effect with a "
            f"type 3 F test and {DDF.get(meta.get('ddf') or '', 'Satterthwaite')} "
            "denominator degrees of freedom (as lmerTest)."
        )
    elif meta.get("error") == "pooled":
        text = (
            f"Each participant's {_dv(meta)} were averaged per cell of the design. A "
            "repeated-measures ANOVA tested every within effect against one pooled "
            "participant × cell error term (as R's aov with Error(participant)); "
            "generalised eta squared (η²G) gives the effect sizes."
        )
    else:
        text = (
            f"Each participant's {_dv(meta)} were averaged per cell of the design. A "
            "repeated-measures ANOVA (type 3 sums of squares, as afex's aov_ez) tested each "
            "effect, the within effects with Greenhouse–Geisser's correction of the degrees "
            "of freedom where ε < 1; generalised eta squared (η²G) gives the effect sizes."
        )
    call = facts.declared.call if facts.declared else {}
    posthoc = call.get("posthoc") or []
    if posthoc:
        simple = call.get("simple")
        within = f", as simple effects of {listed(simple)}" if isinstance(simple, list) else ""
        within = ", as simple effects" if simple is True else within
        text += (
            f" The estimated marginal means of {listed([e.replace(':', ' × ') for e in posthoc])}"
            f" were compared pairwise{within}, with "
            f"{ADJUSTMENTS.get(str(call.get('adjust')), call.get('adjust'))} and "
            f"{_error_model(meta)}."
        )
    contrasts = call.get("contrasts") or []
    if contrasts:
        text += (
            f" Planned contrasts: {'; '.join(contrast_words(c) for c in contrasts)}, with "
            f"{ADJUSTMENTS.get(str(call.get('contrast_adjust')), 'no correction')} within each "
            "family."
        )
    return text + f" Tests are two-sided at α = {apa.fmt_prop(ALPHA)}."


def choice_plan(facts: Facts) -> str:
    from perceptlab.server.planning.choice_analysis import grouping, report_options

    design = facts.design
    options = report_options(design)
    text = (
        "An exact binomial test asked whether the first-shown clip was chosen more often "
        "than half the time (order bias)."
    )
    if design.adaptive is not None:
        group = grouping(design)
        per = f"per participant and level of {group}" if group else "per participant and procedure"
        text += (
            f" A {options.get('function', 'logistic')} psychometric function (guess "
            f"{apa.fmt_num(options.get('guess', 0))}, lapse "
            f"{apa.fmt_num(options.get('lapse', 0))}) "
            f"was fitted by maximum likelihood to the choices {per}, and to every participant's "
            "choices pooled. The threshold is the function's location (the x where P(yes) = "
            ".50 when guess and lapse are 0), with 95 % percentile intervals from a bootstrap "
            "over trials (per participant) and over participants (pooled)."
        )
    if design.pairs is not None:
        text += (
            " Each pair's choice proportion was tested against .50 (exact binomial, Holm's "
            "correction), and a Bradley–Terry model scaled the stimuli."
        )
    return text


def _in_design_order(facts: Facts, frame, key: str):
    """The rows in the order of the design's levels of ``key`` (a factor), else as they are."""
    factor = facts.design.factor(key)
    if factor is None or key not in frame.columns:
        return frame
    rank = {level: i for i, level in enumerate(factor.levels)}
    return frame.sort_values(key, key=lambda s: s.astype(str).map(rank), kind="stable")


def choice_results(facts: Facts, result: dict[str, Any]) -> list[Block]:
    out = [Block("note", f"the analysis warns: {w}.") for w in result.get("warnings", [])]
    order = result.get("order")
    text = []
    if order:
        text.append(
            f"The first-shown clip was chosen on {order['k']} of {order['n']} trials "
            f"(proportion {apa.fmt_prop(order['proportion'], 3)}, 95 % CI "
            f"[{apa.fmt_prop(order['ci_low'], 3)}, {apa.fmt_prop(order['ci_high'], 3)}]), "
            f"exact binomial {apa.fmt_p(order['p'])}."
        )
    estimates = result.get("estimates")
    if estimates is not None:
        key = result.get("key") or "procedure"
        pooled = _in_design_order(facts, estimates[estimates["participant"] == "pooled"], key)
        people = _in_design_order(facts, estimates[estimates["participant"] != "pooled"], key)
        lines = [
            f"{key} {row[key]}: threshold = {apa.fmt_num(row['threshold'])}, 95 % CI "
            f"[{apa.fmt_num(row['threshold_ci_low'])}, {apa.fmt_num(row['threshold_ci_high'])}], "
            f"slope = {apa.fmt_num(row['slope'])} ({count(int(row['n_trials']), 'trial')})"
            for _, row in pooled.iterrows()
        ]
        text.append(f"Fitted to every participant's choices pooled, the thresholds per {key} were:")
        out.append(Block("p", " ".join(text)))
        out.append(Block("list", items=lines))
        rows = []
        for level, part in people.groupby(key, observed=True, sort=False):
            values = part["threshold"].dropna()
            rows.append(
                [
                    str(level),
                    apa.fmt_num(values.mean()),
                    apa.fmt_num(values.std()),
                    str(len(values)),
                ]
            )
        out.append(
            Block(
                "table",
                f"The participants' own thresholds per {key} (M, SD over participants)",
                header=[key, "M", "SD", "n"],
                rows=rows,
            )
        )
        text = []
    if result.get("pairs") is not None:
        pairs = result["pairs"]
        items = [
            f"{row['alternative_a']} vs {row['alternative_b']}: {row['alternative_a']} chosen "
            f"on {int(row['k'])} of {int(row['n'])} ({apa.fmt_prop(row['proportion'], 3)}), "
            f"{apa.fmt_p(row['p_adj'])} (Holm)"
            for _, row in pairs.iterrows()
        ]
        out += [Block("p", " ".join(text) + " The pairs:"), Block("list", items=items)]
        text = []
        for scale in result.get("scales", []):
            table = scale["table"]
            out.append(Block("p", f"Bradley–Terry scale values of the {scale['what']}:"))
            out.append(
                Block(
                    "list",
                    items=[
                        f"{row['item']}: {apa.fmt_num(row['scale'])} (SE {apa.fmt_num(row['se'])})"
                        for _, row in table.iterrows()
                    ],
                )
            )
    if text:
        out.append(Block("p", " ".join(text)))
    out.append(Block("note", "say what the thresholds mean for the hypotheses, with a figure."))
    return out
