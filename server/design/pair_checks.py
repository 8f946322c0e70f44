"""Checks of a choice design's pairs (`pairs`, `practice.pairs`) that the schema cannot make.

Each returns `(loc, message)` pairs, as `checks.py` does, `loc` the path of the offending value
in the YAML (or the stimulus CSV).
"""

from __future__ import annotations

from perceptlab.server.design.pairs import compare_cells, design_pairs
from perceptlab.server.design.schedule import between_cells
from perceptlab.server.design.schema import Design

Found = list[tuple[tuple, str]]
# The export's columns of choice trials (`data/export_choice.py` documents them; a test keeps
# the two lists equal): a factor of a choice design named so would have no column of its own.
EXPORT_COLUMNS: tuple[str, ...] = (
    "trial_type",
    "first",
    "second",
    "chosen",
    "unchosen",
    "order",
    "procedure",
)
EXPORT_COLUMNS += ("x", "yes", "chosen_level", "unchosen_level")


def check_pairs(design: Design) -> Found:
    """Every problem of the design's pairs; for a rating design, only choice keys in it."""
    if design.trial != "choice":
        if design.practice.pairs is not None:
            message = "practice.pairs belongs to choice trials: add 'trial: choice'"
            return [(("practice", "pairs"), message)]
        return []
    found = _check_practice(design)
    for index, factor in enumerate(design.factors):
        if factor.name in EXPORT_COLUMNS:
            message = f"factor '{factor.name}': the name is an export column of choice trials"
            found.append((("factors", index, "name"), message))
    if design.catch_trials:
        message = (
            "catch trials are not part of choice designs (a choice has no instructed answer): "
            "remove catch_trials"
        )
        found.append((("catch_trials",), message))
    if design.pairs is None:
        return found
    source = _check_list(design) if design.pairs.list is not None else _check_compare(design)
    return found + (source or _check_made(design))


def _check_practice(design: Design) -> Found:
    practice = design.practice
    if practice.pairs is None:
        if practice.stimuli:
            message = "practice: the practice stimuli of a choice design are shown as pairs: "
            return [(("practice", "stimuli"), message + "list them in practice.pairs")]
        return []
    ids = {stimulus.id for stimulus in practice.stimuli}
    return [
        (("practice", "pairs", index, side), f"practice.pairs: '{name}' is no practice stimulus")
        for index, pair in enumerate(practice.pairs)
        for side, name in enumerate(pair)
        if name not in ids
    ]


def _check_list(design: Design) -> Found:
    assert design.pairs is not None and design.pairs.list is not None  # (check_pairs)
    stimuli = {stimulus.id: stimulus for stimulus in design.stimuli}
    between = [factor.name for factor in design.between]
    found: Found = []
    for index, pair in enumerate(design.pairs.list):
        unknown = [(side, name) for side, name in enumerate(pair) if name not in stimuli]
        for side, name in unknown:
            found.append((("pairs", "list", index, side), f"pairs.list: no stimulus '{name}'"))
        if unknown:
            continue
        a, b = (stimuli[name] for name in pair)
        mixed = [name for name in between if a.levels.get(name) != b.levels.get(name)]
        if mixed:
            message = (
                f"pairs.list: '{a.id}' and '{b.id}' differ in the between factor '{mixed[0]}': "
                "no participant would see both"
            )
            found.append((("pairs", "list", index), message))
    return found


def _check_compare(design: Design) -> Found:
    assert design.pairs is not None and design.pairs.compare is not None  # (check_pairs)
    name = design.pairs.compare
    loc = ("pairs", "compare")
    factor = design.factor(name)
    if factor is None:
        return [(loc, f"pairs.compare: no factor named '{name}'")]
    if factor.type == "between":
        return [(loc, f"pairs.compare: '{name}' is a between factor: a participant sees one level")]
    found: Found = []
    for key, by_level in compare_cells(design, design.stimuli).items():
        counts = {level: len(by_level.get(level, [])) for level in factor.levels}
        if len(set(counts.values())) > 1:
            cell = ", ".join(f"{k}={v}" for k, v in key) or "the design"
            numbers = ", ".join(f"{level}: {count}" for level, count in counts.items())
            message = (
                f"pairs.compare: in {cell} the levels of '{name}' have different numbers of "
                f"stimuli ({numbers}); each level needs as many"
            )
            found.append((loc, message))
    return found


def _check_made(design: Design) -> Found:
    """The pairs made: some for every between group, and each in a block."""
    assert design.pairs is not None  # (check_pairs)
    pairs = design_pairs(design)
    if not pairs:
        how = (
            f"no two stimuli differ in '{design.pairs.compare}' alone"
            if design.pairs.compare
            else "the list names none"
        )
        return [(("pairs",), f"pairs: the design makes no pairs ({how})")]
    found: Found = []
    for cell in between_cells(design) if design.between else []:
        if not any(all(pair.levels.get(k) == v for k, v in cell.items()) for pair in pairs):
            group = ", ".join(f"{k}={v}" for k, v in cell.items())
            found.append((("pairs",), f"pairs: no pair for between-participant cell {group}"))
    blocks = design.blocks
    if blocks.lists is not None:
        message = "blocks.lists does not apply to pairs: group them with blocks.by"
        found.append((("blocks", "lists"), message))
    if blocks.by is not None and design.factor(blocks.by) is not None:
        apart = [pair.id for pair in pairs if blocks.by not in pair.levels]
        if apart:
            message = (
                f"blocks.by: the two stimuli of pair '{apart[0]}' differ in '{blocks.by}' "
                "(a pair's block is a level both share)"
            )
            found.append((("blocks", "by"), message))
    return found
