"""Consistency checks of a design that a schema alone cannot express.

Each check returns `(loc, message)` pairs; `loc` is the path of the offending value in the YAML
(or the stimulus CSV), which `design_file` turns into a line and column.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from perceptlab.analysis.anova.contrast_spec import parse_contrast
from perceptlab.analysis.mixed.random_spec import parse_random
from perceptlab.server.design.pair_checks import check_pairs
from perceptlab.server.design.schema import Design, Stimulus
from perceptlab.server.design.simulate_checks import check_simulate

Found = list[tuple[tuple, str]]


def check_design(design: Design, clip_dir: Path | None) -> Found:
    """Every problem of `design`; clip files are looked for in `clip_dir` unless it is None."""
    found = _check_factors(design) + _check_ids(design)
    found += _check_levels(design.stimuli, design, "stimuli", required=True)
    found += _check_levels(design.practice.stimuli, design, ("practice", "stimuli"), required=False)
    found += _check_levels(design.catch_trials, design, ("catch_trials",), required=False)
    found += _check_blocks(design) + _check_between_cells(design) + _check_analysis(design)
    found += check_simulate(design) + _check_scales(design) + check_pairs(design)
    found += [
        (("catch_trials", index, "answer"), f"catch trial '{catch.id}': answer is off the scale")
        for index, catch in enumerate(design.catch_trials)
        if not design.first_scale.accepts(catch.answer)
    ]
    if clip_dir is not None:
        found += _check_files(design, clip_dir)
    return found


def _check_factors(design: Design) -> Found:
    counts = Counter(factor.name for factor in design.factors)
    return [
        (("factors", index, "name"), f"factor '{factor.name}' is declared twice")
        for index, factor in enumerate(design.factors)
        if counts[factor.name] > 1 and design.factors.index(factor) != index
    ]


def _check_scales(design: Design) -> Found:
    """Each of several scales is a column of the export and a possible dv: its name must be
    its own."""
    found: Found = []
    taken = {name: "an export column's" for name in ("response", "rt_ms")}
    taken.update({factor.name: "a factor's" for factor in design.factors})
    for index, scale in enumerate(design.scales or []):
        if scale.name in taken:
            message = f"scales: the name '{scale.name}' is already {taken[scale.name]} name"
            found.append((("scales", index, "name"), message))
        taken[scale.name] = "another scale's"
    if design.analysis is not None:
        dvs = ["response", "rt_ms", *(scale.name for scale in design.scales or [])]
        if design.analysis.dv not in dvs:
            message = f"analysis.dv: '{design.analysis.dv}' is none of {', '.join(dvs)}"
            found.append((("analysis", "dv"), message))
    return found


def _check_ids(design: Design) -> Found:
    found: Found = []
    seen: set[str] = set()
    for source, stimuli in design.stimulus_sources:
        for index, stimulus in enumerate(stimuli):
            if stimulus.id in seen:
                found.append(((*source, index, "id"), f"stimulus id '{stimulus.id}' is used twice"))
            seen.add(stimulus.id)
    return found


def _check_levels(stimuli: Sequence[Stimulus], design: Design, source, *, required: bool) -> Found:
    source = source if isinstance(source, tuple) else (source,)
    factors = {factor.name: factor for factor in design.factors}
    found: Found = []
    for index, stimulus in enumerate(stimuli):
        loc = (*source, index, "levels")
        for name, level in stimulus.levels.items():
            if name not in factors:
                found.append(((*loc, name), f"stimulus '{stimulus.id}': no factor named '{name}'"))
            elif level not in factors[name].levels:
                declared = ", ".join(factors[name].levels)
                message = (
                    f"stimulus '{stimulus.id}': level '{level}' of factor '{name}' "
                    f"is not declared ({declared})"
                )
                found.append(((*loc, name), message))
        missing = [name for name in factors if name not in stimulus.levels]
        if required and missing:
            message = f"stimulus '{stimulus.id}' has no level for factor(s): {', '.join(missing)}"
            found.append((loc, message))
    return found


def _check_blocks(design: Design) -> Found:
    blocks = design.blocks
    found: Found = []
    if blocks.by is not None:
        factor = design.factor(blocks.by)
        if factor is None:
            found.append((("blocks", "by"), f"blocks.by: no factor named '{blocks.by}'"))
        elif factor.type == "between":
            found.append((("blocks", "by"), f"blocks.by: '{blocks.by}' is a between factor"))
    if blocks.lists is not None:
        ids = {stimulus.id for stimulus in design.stimuli}
        listed: set[str] = set()
        for name, members in blocks.lists.items():
            for index, member in enumerate(members):
                if member not in ids:
                    loc = ("blocks", "lists", name, index)
                    found.append((loc, f"blocks.lists.{name}: no stimulus with id '{member}'"))
            listed.update(members)
        unlisted = sorted(ids - listed)
        if unlisted:
            message = f"blocks.lists: stimuli in no block: {', '.join(unlisted[:5])}"
            found.append((("blocks", "lists"), message + (" ..." if len(unlisted) > 5 else "")))
    return found


def _check_between_cells(design: Design) -> Found:
    """Every combination of between levels must leave a participant something to rate."""
    between = design.between
    if not between:
        return []
    found: Found = []
    for combination in itertools.product(*(factor.levels for factor in between)):
        wanted = dict(zip((factor.name for factor in between), combination, strict=True))
        if not any(_matches(stimulus, wanted) for stimulus in design.stimuli):
            cell = ", ".join(f"{name}={level}" for name, level in wanted.items())
            found.append((("factors",), f"no stimulus for between-participant cell {cell}"))
    return found


def _matches(stimulus: Stimulus, between: dict[str, str]) -> bool:
    return all(stimulus.levels.get(name) == level for name, level in between.items())


def _check_analysis(design: Design) -> Found:
    if design.analysis is None:
        return []
    found: Found = []
    for role in ("within", "between"):
        declared = {factor.name for factor in getattr(design, role)}
        for index, name in enumerate(getattr(design.analysis, role)):
            if name not in declared:
                message = f"analysis.{role}: '{name}' is not a {role} factor of this design"
                found.append((("analysis", role, index), message))
    names = {factor.name for factor in design.factors}
    for index, effect in enumerate(design.analysis.posthoc):
        unknown = [part for part in effect.split(":") if part not in names]
        if unknown:
            message = f"analysis.posthoc: '{effect}' names no factor '{unknown[0]}'"
            found.append((("analysis", "posthoc", index), message))
    interactions = [effect.split(":") for effect in design.analysis.posthoc if ":" in effect]
    simple = [] if design.analysis.simple == "all" else design.analysis.simple
    for index, name in enumerate(simple):
        outside = [":".join(e) for e in interactions if name not in e]
        if name not in names:
            message = f"analysis.simple: '{name}' names no factor"
        elif not interactions:
            message = f"analysis.simple: '{name}' has no interaction post hoc to apply to"
        elif outside:
            message = f"analysis.simple: '{name}' is not a factor of the post hoc '{outside[0]}'"
        else:
            continue
        found.append((("analysis", "simple", index), message))
    return found + _check_contrasts(design) + _check_random(design)


def _analysed_levels(design: Design) -> dict[str, list[str]]:
    """The levels the analysis will see of each factor it names: those the stimuli use (all
    the declared ones where no stimulus names the factor)."""
    assert design.analysis is not None
    used = {level for stimulus in design.stimuli for level in stimulus.levels.items()}
    return {
        factor.name: [level for level in factor.levels if (factor.name, level) in used]
        or list(factor.levels)
        for factor in design.factors
        if factor.name in (*design.analysis.within, *design.analysis.between)
    }


def _not_analysed(design: Design, name: str) -> str:
    if design.factor(name) is None:
        return f"no factor named '{name}'"
    return f"'{name}' is not one of the analysis's factors (within, between)"


def _check_contrasts(design: Design) -> Found:
    """Each planned contrast names factors of the analysis, with one weight per cell."""
    assert design.analysis is not None
    levels = _analysed_levels(design)
    found: Found = []
    for index, text in enumerate(design.analysis.contrasts):
        spec = parse_contrast(text)  # the schema has parsed it already
        where, say = ("analysis", "contrasts", index), f"analysis.contrasts: '{text}'"
        unknown = [name for name in spec.effect + spec.by if name not in levels]
        if unknown:
            found.append((where, f"{say}: {_not_analysed(design, unknown[0])}"))
            continue
        cells = math.prod(len(levels[name]) for name in spec.effect)
        if spec.method == "poly":
            highest = cells - 1 if spec.degree is None else spec.degree
            if not 1 <= highest <= cells - 1:
                message = f"a polynomial of {cells} levels has degree 1 to {cells - 1}"
                found.append((where, f"{say}: {message}"))
            continue
        for name, weights in spec.weights:
            if len(weights) != cells:
                message = (
                    f"'{name}' has {len(weights)} weights, not {cells} (one per level of "
                    f"{spec.label}, in the design's order)"
                )
                found.append((where, f"{say}: {message}"))
    return found


def _check_random(design: Design) -> Found:
    """Each random term groups by a column the data has, its slopes are analysed factors."""
    assert design.analysis is not None
    analysed = {*design.analysis.within, *design.analysis.between}
    columns = ["participant", "stimulus", *(factor.name for factor in design.factors)]
    found: Found = []
    for index, text in enumerate(design.analysis.random):
        where, say = ("analysis", "random", index), f"analysis.random: '{text}'"
        [(group, slopes)] = parse_random(text)  # the schema has parsed it already
        if group not in columns:
            message = f"no column '{group}' to group by ({', '.join(columns)})"
            found.append((where, f"{say}: {message}"))
        for name in slopes:
            if name not in analysed:
                found.append((where, f"{say}: slope: {_not_analysed(design, name)}"))
    return found


def _check_files(design: Design, clip_dir: Path) -> Found:
    found: Found = []
    root = clip_dir.resolve()
    for source, stimuli in design.stimulus_sources:
        for index, stimulus in enumerate(stimuli):
            path = (root / stimulus.file).resolve()
            if not path.is_relative_to(root):
                message = f"stimulus '{stimulus.id}': clip '{stimulus.file}' is outside {root}"
                found.append(((*source, index, "file"), message))
            elif not path.is_file():
                message = f"stimulus '{stimulus.id}': clip file not found: {path}"
                found.append(((*source, index, "file"), message))
    return found
