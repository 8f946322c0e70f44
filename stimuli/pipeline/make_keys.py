"""Reading ``make`` values: integers, choices and yes/no flags, with errors naming the key.

Examples
--------
>>> flag("s1", "blur", "none"), integer("s1", "sample", "3", lo=1)
(False, 3)
>>> tenths("s1", "duration_frames", "7.5", lo=3), tenths("s1", "duration_frames", 9.0, lo=3)
(7.5, 9)
"""

from __future__ import annotations

import math

_TRUE = {"1", "yes", "true", "with", "blur", "on", "guideline"}
_FALSE = {"0", "no", "false", "without", "none", "off"}


def flag(stimulus: str, key: str, value: object) -> bool:
    """A yes/no-like value (yes/no, true/false, 1/0, with/without, blur/none, on/off)."""
    text = str(value).strip().lower()
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    raise ValueError(f"stimulus {stimulus!r}: make key {key!r} must be yes/no-like, got {value!r}")


def integer(stimulus: str, key: str, value: object, lo: int = 0) -> int:
    """An integer >= ``lo`` (``"3"``, ``3`` and ``3.0`` are 3; ``3.5`` is an error)."""
    try:
        number = int(float(str(value)))
    except ValueError:
        number = lo - 1
    if number < lo or float(str(value)) != number:
        raise ValueError(
            f"stimulus {stimulus!r}: make key {key!r} must be an integer >= {lo}, got {value!r}"
        )
    return number


def tenths(stimulus: str, key: str, value: object, lo: int = 0) -> int | float:
    """A number >= ``lo`` in steps of 0.1 (``7``, ``"7.5"``, ``7.5``; ``7.25`` is an error).

    Whole values come back as ``int`` (``9.0`` is ``9``), so they behave exactly like
    :func:`integer`'s; others as the float of one decimal nearest to them (``8.5 - 1.2`` is
    ``7.3``: a sum of grid values is accepted despite its rounding error).
    """
    try:
        number = float(str(value))
    except ValueError:
        number = math.nan
    scaled = number * 10
    if not math.isfinite(number) or number < lo or abs(scaled - round(scaled)) > 1e-6:
        raise ValueError(
            f"stimulus {stimulus!r}: make key {key!r} must be a number >= {lo} in steps of 0.1 "
            f"(such as 9 or 7.5), got {value!r}"
        )
    whole = round(scaled)
    return whole // 10 if whole % 10 == 0 else whole / 10


def choice(stimulus: str, key: str, value: object, choices: dict[str, str]) -> str:
    """One of ``choices`` (lower-cased spelling → canonical value)."""
    found = choices.get(str(value).strip().lower())
    if found is None:
        raise ValueError(
            f"stimulus {stimulus!r}: make key {key!r} must be one of "
            f"{sorted(set(choices.values()))}, got {value!r}"
        )
    return found


def named(stimulus: str, key: str, error: object) -> str:
    """A model's ValueError message with the stimulus and make key in front."""
    return f"stimulus {stimulus!r}: make key {key!r}: {error}"
