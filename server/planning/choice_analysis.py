"""The analysis of a choice design: its report (`perceptlab.analysis.choice_report`) on the
screened export, as `perceptlab analyze SLUG` and the dashboard's report give it.

What the design says is said once, here: the report's factors are the design's; the
thresholds are estimated per level of the `analysis.within` factors (the procedures' `levels`,
e.g. `profile`: the two staircases of a profile pooled), or per procedure without them; the
psychometric function fitted is the procedures' declared `function`; the axis is the
procedures' parameter, with their grid's range shaded. Pair trials need nothing declared.
"""

from __future__ import annotations

import json
from typing import Any

import pandas as pd
from perceptlab.server.design.schema import Design


def grouping(design: Design) -> str | None:
    """The column the thresholds are estimated per level of: the one `analysis.within`
    factor, `a:b` for several (a column made by :func:`prepared`), or None (per procedure)."""
    within = design.analysis.within if design.analysis else []
    return ":".join(within) or None


def prepared(design: Design, data: pd.DataFrame) -> pd.DataFrame:
    """The export's rows as the report reads them: the grouping column of several factors."""
    group = grouping(design)
    frame = data.copy()
    if group is not None and group not in frame.columns:
        parts = group.split(":")
        frame[group] = frame[parts].astype(str).agg(":".join, axis=1)
    return frame


def report_options(design: Design) -> dict[str, Any]:
    """Keyword arguments of `choice_report` and `choice_figures` for this design."""
    options: dict[str, Any] = {
        "factors": [factor.name for factor in design.factors],
        "group": grouping(design),
    }
    procedures = design.adaptive.procedures if design.adaptive else []
    if procedures:
        functions = {procedure.function for procedure in procedures}
        if len(functions) > 1:  # threshold_estimates fits one function to every procedure
            raise ValueError(
                "the procedures declare different psychometric functions; the report fits one"
            )
        (function,) = functions
        options.update(function=function.type, guess=function.guess, lapse=function.lapse)
        parameters = {procedure.parameter for procedure in procedures}
        if len(parameters) == 1:
            options["parameter"] = parameters.pop()
        options["x_range"] = (
            min(procedure.grid.start for procedure in procedures),
            max(procedure.grid.to for procedure in procedures),
        )
    return options


def analysed(design: Design, data: pd.DataFrame, **given: Any) -> dict:
    """Every table and figure of the report, computed once (`given` overrides the options,
    e.g. `n_boot`)."""
    from perceptlab.analysis.choice.report import analyse

    return analyse(prepared(design, data), **{**report_options(design), **given})


def report_html(
    design: Design,
    data: pd.DataFrame,
    result: dict | None = None,
    stylesheet: str | None = None,
    **given: Any,
) -> str:
    """The report's page; `result` (from :func:`analysed`) saves estimating again."""
    from perceptlab.analysis.choice.report import choice_report

    options = {**report_options(design), **given}
    if result is not None and result.get("estimates") is not None:
        options["estimates"] = result["estimates"]
    return choice_report(
        prepared(design, data),
        title=design.title,
        summary=_summary(design),
        stylesheet=stylesheet,
        **options,
    )


def _summary(design: Design) -> str:
    group = grouping(design)
    if design.adaptive is None:
        return "Fixed pairs of stimuli."
    names = ", ".join(procedure.name for procedure in design.adaptive.procedures)
    per = f"per {group} (its procedures pooled)" if group else "per procedure"
    return f"Adaptive procedures {names}; thresholds {per}."


def _table(frame: pd.DataFrame | None, keys: list[str]) -> str:
    """A table as the rating analysis's text prints one (`perceptlab.analysis.report.text`)."""
    if frame is None or frame.empty:
        return "  (none)"
    shown = frame[[key for key in keys if key in frame.columns]]
    return shown.to_string(index=False, float_format=lambda x: f"{x:.4g}", na_rep="-")


PAIR_KEYS = ["pair", "alternative_a", "alternative_b", "n", "k", "proportion", "p", "p_adj",
             "ci_low", "ci_high"]  # fmt: skip
SCALE_KEYS = ["item", "scale", "se", "ci_low", "ci_high", "worth", "wins", "n_comparisons"]
ESTIMATE_KEYS = ["n_trials", "threshold", "threshold_ci_low", "threshold_ci_high", "slope",
                 "slope_ci_low", "slope_ci_high", "reversals_mean", "at_bound"]  # fmt: skip


def report_text(design: Design, result: dict, excluded: list[dict]) -> str:
    """Plain text for a terminal: order bias, pairs, Bradley-Terry and thresholds tables."""
    lines = [f"Choice trials of {design.slug}: {_summary(design)}", ""]
    lines += [f"Warning: {warning}" for warning in result["warnings"]]
    order = result["order"]
    if order:
        lines += [
            f"Order bias: the first shown chosen on {order['k']} of {order['n']} trials "
            f"({order['proportion']:.3f}, CI [{order['ci_low']:.3f}, {order['ci_high']:.3f}]), "
            f"exact binomial p = {order['p']:.4g}",
            "",
        ]
    if result["pairs"] is not None:
        lines += ["Pairs (k: alternative a chosen, of n)", _table(result["pairs"], PAIR_KEYS), ""]
    for scale in result["scales"]:
        by = [scale["by"]] if scale.get("by") else []
        lines += [f"Bradley-Terry scale values: {scale['what']}"]
        lines += [_table(scale["table"], by + SCALE_KEYS), ""]
    estimates = result["estimates"]
    if estimates is not None:
        key = result["key"]
        lines += [f"Thresholds per participant and {key} (participant 'pooled': all of them)"]
        pooled = estimates["participant"] == "pooled"
        frame = pd.concat([estimates[pooled], estimates[~pooled]])  # pooled first: the result
        lines += [_table(frame, ["participant", key, *ESTIMATE_KEYS]), ""]
    lines += ["Excluded participants"]
    lines += [f"  {e.get('participant')}: {e.get('reason')}" for e in excluded] or ["  (none)"]
    return "\n".join(lines) + "\n"


def report_json(result: dict, excluded: list[dict]) -> str:
    """The tables as JSON (records), without the figures."""

    def records(frame):
        return None if frame is None else json.loads(frame.to_json(orient="records"))

    out = {
        "order_bias": result["order"],
        "pairs": records(result["pairs"]),
        "scales": [
            {"what": s["what"], "by": s.get("by"), "table": records(s["table"])}
            for s in result["scales"]
        ],
        "thresholds": records(result["estimates"]),
        "warnings": result["warnings"],
        "excluded": excluded,
    }
    return json.dumps(out, indent=2, ensure_ascii=False, default=str) + "\n"


def write_figures(result: dict, directory) -> list:
    """The report's figures as PNG files `<name>.png` in `directory`; their paths."""
    from pathlib import Path

    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (_, png) in result["figures"].items():
        path = folder / f"{name}.png"
        path.write_bytes(png)
        paths.append(path)
    return paths


def run_cli(screened, args) -> int:
    """`perceptlab analyze SLUG` of a choice design: text (default), html or json to stdout or
    `--output`; with `--figures DIR`, the figures as PNG files too."""
    import sys
    from pathlib import Path

    design = screened.design
    if screened.data.empty:
        raise ValueError(f"slug: experiment '{design.slug}' has no responses to analyse yet")
    given = {"n_boot": args.n_boot} if getattr(args, "n_boot", None) is not None else {}
    result = analysed(design, screened.data, **given)
    fmt = getattr(args, "format", "text")
    if fmt == "html":
        text = report_html(design, screened.data, result, **given)
    elif fmt == "json":
        text = report_json(result, screened.excluded)
    else:
        text = report_text(design, result, screened.excluded)
    if getattr(args, "output", None):
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    if getattr(args, "figures", None):
        for path in write_figures(result, args.figures):
            print(f"wrote {path}", file=sys.stderr)
    return 0
