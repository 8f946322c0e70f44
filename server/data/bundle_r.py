"""`analysis.R` of a replication bundle: a self-contained R script that reads the bundle's data
and runs the design's declared analysis as perceptlab ran it.

The script is the settings of this experiment's analysis (the analysis call of
`planning/analysis_plan.py`, or the choice report's options of `planning/choice_analysis.py`)
written as R values, above one fixed body per kind of design (`bundle_r_ratings.py`,
`bundle_r_choice.py`). It prints each number of perceptlab's report as a line
``NUMBER<TAB>key<TAB>value``, keyed as the bundle's `analysis/numbers.tsv` holds perceptlab's
own (`bundle_numbers.py`), so a reader can set the two side by side and the test suite
compares them (tests/server/data/test_bundle_r.py).
"""

from __future__ import annotations

import math
from typing import Any

from perceptlab.server.data.bundle_r_choice import CHOICE_R
from perceptlab.server.data.bundle_r_exclusions import EXCLUSIONS_R
from perceptlab.server.data.bundle_r_ratings import RATINGS_R

# The R packages each kind of script loads (the README lists them with the versions checked).
RATING_PACKAGES = ("afex", "emmeans", "car", "lmerTest", "pbkrtest")
CHOICE_PACKAGES: tuple[str, ...] = ()  # base R's stats only

HEAD = r"""# analysis.R: the declared analysis of the perceptlab experiment '{slug}',
# as perceptlab's report ran it, on this bundle's data. Run from anywhere:
#     Rscript analysis/analysis.R          (in the bundle's folder)
# It prints every number of the report as a line NUMBER<TAB>key<TAB>value; the same keys
# with perceptlab's values are in analysis/numbers.tsv. Written by perceptlab {version}.
{libraries}
args <- commandArgs(trailingOnly = FALSE)
script <- sub("^--file=", "", grep("^--file=", args, value = TRUE))
ROOT <- if (length(script)) normalizePath(file.path(dirname(script[1]), "..")) else getwd()
RESPONSES <- {responses}
EXCLUSIONS <- "analysis/exclusions.csv"  # participants the design's rules and decisions left out
"""
LIBRARIES = """suppressPackageStartupMessages({
  library(afex)     # aov_ez; car's Anova tables underneath
  library(emmeans)  # estimated marginal means, pairs, contrasts
})
afex_options(emmeans_model = "multivariate")
emm_options(parens = NULL)  # levels such as "AL-ease" in contrasts as they are, unbracketed"""


def r_value(value: Any) -> str:
    """A Python value as an R literal: None NULL, a bool TRUE/FALSE, a list c(...) (list(...)
    when it holds dicts or lists), a dict a named list.

    >>> r_value(["a", "b"]), r_value({"x": [1.5, 2]}), r_value(None), r_value([])
    ('c("a", "b")', 'list(`x` = c(1.5, 2))', 'NULL', 'character(0)')
    """
    if value is None:
        return "NULL"
    if isinstance(value, bool):
        return "TRUE" if value else "FALSE"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            return "NA"
        return repr(value) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"')
        return f'"{escaped}"'
    if isinstance(value, dict):
        named = ", ".join(f"`{key}` = {r_value(item)}" for key, item in value.items())
        return f"list({named})"
    items = list(value)
    if not items:
        return "character(0)"
    inner = ", ".join(r_value(item) for item in items)
    nested = any(isinstance(item, (list, tuple, dict)) for item in items)
    return f"list({inner})" if nested else f"c({inner})"


def _head(slug: str, responses: str, libraries: str) -> str:
    from perceptlab.server.data.bundle_readme import perceptlab_version

    return HEAD.format(
        slug=slug, version=perceptlab_version(), libraries=libraries, responses=r_value(responses)
    )


def _contrasts(specs: list[str]) -> list[dict]:
    """The planned contrasts as the R body reads them: effect, by, degree, named weights."""
    from perceptlab.analysis.anova.contrast_spec import parse_contrast

    out = []
    for text in specs:
        spec = parse_contrast(text)
        out.append(
            {
                "effect": list(spec.effect),
                "by": list(spec.by),
                "degree": spec.degree,
                "weights": {name: list(weights) for name, weights in spec.weights},
            }
        )
    return out


def ratings_script(
    slug: str, responses: str, call: dict[str, Any], levels: dict, checks: dict | None = None
) -> str:
    """The script of a rating design analysed by ``analyze(frame, **call)``; ``levels``: each
    factor's levels in the design's order; ``checks``: the settings of the exclusion rules'
    recomputation (`bundle_r_exclusions.exclusion_settings`; None: not recomputed)."""
    model = call.get("model") or ("univariate" if call.get("error") == "pooled" else "multivariate")
    simple = call.get("simple") or False
    settings = {
        "DV": call.get("dv", "response"),
        "WITHIN": list(call.get("within") or []),
        "BETWEEN": list(call.get("between") or []),
        "OBSERVED": list(call.get("observed") or []),
        "POSTHOC": list(call.get("posthoc") or []),
        "SIMPLE": simple if isinstance(simple, bool) else list(simple),
        "ADJUST": call.get("adjust", "bonferroni"),
        "MODEL": model,
        "ERROR": call.get("error", "separate"),
        "RANDOM": list(call.get("random") or ["participant"]),
        "DDF": call.get("ddf", "satterthwaite"),
        "CONTRASTS": _contrasts(list(call.get("contrasts") or [])),
        "CONTRAST_ADJUST": call.get("contrast_adjust", "none"),
        "LEVELS": {name: [str(level) for level in values] for name, values in levels.items()},
    }
    libraries = LIBRARIES
    if model == "mixed" and settings["DDF"] == "kenward-roger":
        libraries += "\nsuppressPackageStartupMessages(library(pbkrtest))  # Kenward-Roger df"
    return _script(slug, responses, libraries, settings, RATINGS_R, checks)


def choice_script(
    slug: str, responses: str, options: dict[str, Any], checks: dict | None = None
) -> str:
    """The script of a choice design's report with `choice_analysis.report_options`
    (``checks`` as for :func:`ratings_script`)."""
    settings = {
        "GROUP": options.get("group"),
        "FUNCTION": options.get("function", "logistic"),
        "GUESS": float(options.get("guess", 0.0)),
        "LAPSE": float(options.get("lapse", 0.0)),
        "CI": 0.95,
        "PAIR_ADJUST": "holm",  # the choice report's adjustment over the pairs
    }
    return _script(slug, responses, "", settings, CHOICE_R, checks)


def _script(
    slug: str, responses: str, libraries: str, settings: dict, body: str, checks: dict | None
) -> str:
    lines = [_head(slug, responses, libraries), "# ---- the declared analysis " + "-" * 60]
    lines += [
        f"{name} <- {r_value(value)}" for name, value in {**settings, **(checks or {})}.items()
    ]
    if checks:
        lines.append(EXCLUSIONS_R)
    packages = RATING_PACKAGES if body is RATINGS_R else CHOICE_PACKAGES
    listed = "".join(f', {name} = version_of("{name}")' for name in packages)
    footer = (
        "\n# ---- what it ran on " + "-" * 68 + "\n"
        "version_of <- function(p)\n"
        '  tryCatch(as.character(packageVersion(p)), error = function(e) "-")\n'
        f"versions <- c(R = R.version$version.string{listed})\n"
        'for (name in names(versions)) cat("VERSION\\t", name, "\\t", versions[[name]], "\\n", '
        'sep = "")\n'
    )
    return "\n".join(lines) + "\n" + body + footer
