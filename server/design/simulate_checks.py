"""Checks of a design's `simulate:` model: it fits the design's trials, and names its factors
and levels."""

from __future__ import annotations

from perceptlab.server.design.schema import Design
from perceptlab.server.design.simulation import ChoiceSimulate

Found = list[tuple[tuple, str]]


def check_simulate(design: Design) -> Found:
    """`(loc, message)` for a model of the other trial type, each effect key that is not a
    factor (or `A:B` of factors) and each cell that is not a level (or `a:b` of levels, in the
    key's order); for choice trials, the levels of the observer's thresholds and the worths."""
    model = design.simulate
    if model is None:
        return []
    if isinstance(model, ChoiceSimulate) != (design.trial == "choice"):
        wanted = "observer: or worths:" if design.trial == "choice" else "intercept: and effects:"
        return [(("simulate",), f"simulate: {design.trial} trials are simulated by {wanted}")]
    if isinstance(model, ChoiceSimulate):
        return _check_choice(design, model)
    found: Found = []
    for key, offsets in model.effects.items():
        loc = ("simulate", "effects", key)
        factors = [design.factor(name) for name in key.split(":")]
        unknown = [name for name, f in zip(key.split(":"), factors, strict=True) if f is None]
        if unknown:
            found.append((loc, f"simulate: '{unknown[0]}' is not a factor of the design"))
            continue
        known = [factor for factor in factors if factor is not None]  # all of them, here
        for cell in offsets:
            levels = cell.split(":")
            if len(levels) != len(known) or any(
                level not in factor.levels for level, factor in zip(levels, known, strict=True)
            ):
                expected = ":".join(f"<{factor.name}>" for factor in known)
                found.append(
                    ((*loc, cell), f"simulate: '{cell}' is not a level of {key} ({expected})")
                )
    return found


def _check_choice(design: Design, model: ChoiceSimulate) -> Found:
    found: Found = []
    observer = model.observer
    procedures = design.adaptive.procedures if design.adaptive else []
    if observer is not None and not procedures:
        found.append((("simulate", "observer"), "simulate: observer: the design has no adaptive"))
    for procedure in procedures:
        if observer is None:
            found.append((("simulate",), "simulate: adaptive procedures need an observer:"))
            break
        if observer.threshold_of(dict(procedure.levels)) is None:
            assert isinstance(observer.threshold, dict)  # a number is every procedure's
            ((factor, _),) = observer.threshold.items()
            level = procedure.levels.get(factor)
            found.append(
                (
                    ("simulate", "observer", "threshold", factor),
                    f"simulate: no threshold for procedure '{procedure.name}' "
                    + (f"({factor}: {level})" if level else f"(it has no level of {factor})"),
                )
            )
    if model.worths is not None:
        ((factor, worths),) = model.worths.items()
        loc = ("simulate", "worths", factor)
        compared = design.pairs.compare if design.pairs else None
        if compared != factor:
            found.append((loc, f"simulate: worths: '{factor}' is not the pairs' compare factor"))
        else:
            declared = design.factor(factor)
            for level in worths:
                if declared is None or level not in declared.levels:
                    found.append(((*loc, level), f"simulate: '{level}' is not a level of {factor}"))
    elif design.pairs is not None:
        found.append((("simulate",), "simulate: pairs need worths: (of the compared factor)"))
    return found
