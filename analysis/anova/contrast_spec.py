"""The one written form of a planned contrast, shared by ``analysis: {contrasts: [...]}`` in a
design's YAML and ``perceptlab analyze --contrast``.

Pure Python (no numpy), so validating a design does not load the statistics::

    duration=poly                   linear, quadratic, cubic trends of duration's levels
    duration=poly2                  the trends up to quadratic
    duration|character=poly         the trends within each character
    profile=model vs rest:4,-1,-1,-1,-1
    profile=model vs SL:1,0,-1,0,0; AL vs SL:0,1,-1,0,0
    smile:head=head effect, posed:0,0,1,-1,0,0,-1,1

Left of ``=`` the effect (``A`` or ``A:B``) and, after ``|``, factors held fixed (a family per
level combination, as emmeans' ``~ A | B``). Right of it ``poly`` (optionally its highest
degree) or ``;``-separated ``name:weights``, one weight per level of the effect in the
design's order (for ``A:B``, per cell, the first factor varying fastest: emmeans' order).
Weights are numbers or fractions (``1/3``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_POLY = re.compile(r"^poly(\d*)$")


@dataclass(frozen=True)
class ContrastSpec:
    """A parsed planned contrast (see the module's docstring for the written form)."""

    effect: tuple[str, ...]
    by: tuple[str, ...] = ()
    degree: int | None = None  # poly: highest degree (None: emmeans' min(6, k - 1))
    weights: tuple[tuple[str, tuple[float, ...]], ...] = ()  # custom: (name, weights)

    @property
    def method(self) -> str:
        return "custom" if self.weights else "poly"

    @property
    def label(self) -> str:
        return ":".join(self.effect)


def _factors(text: str, what: str, spec: str) -> tuple[str, ...]:
    parts = tuple(p.strip() for p in text.split(sep=":" if what == "effect" else ","))
    if not parts or not all(_NAME.match(p) for p in parts):
        raise ValueError(f"contrast {spec!r}: {what} {text.strip()!r} is not a factor name")
    return parts


def _number(text: str, spec: str) -> float:
    try:
        return float(Fraction(text.strip()))
    except (ValueError, ZeroDivisionError):
        raise ValueError(f"contrast {spec!r}: weight {text.strip()!r} is not a number") from None


def parse_contrast(spec: str) -> ContrastSpec:
    """Parse one written contrast; raise ValueError saying what is wrong.

    >>> parse_contrast("duration|character=poly2")
    ContrastSpec(effect=('duration',), by=('character',), degree=2, weights=())
    >>> parse_contrast("profile=model vs rest:4,-1,-1,-1,-1").weights
    (('model vs rest', (4.0, -1.0, -1.0, -1.0, -1.0)),)
    """
    if not isinstance(spec, str) or "=" not in spec:
        raise ValueError(
            f"contrast {spec!r} must read EFFECT=poly or EFFECT=name:w1,w2,... "
            "(e.g. duration=poly, profile=model vs SL:1,0,-1,0,0)"
        )
    left, right = (s.strip() for s in spec.split("=", 1))
    effect_text, _, by_text = left.partition("|")
    effect = _factors(effect_text, "effect", spec)
    by = _factors(by_text, "by", spec) if by_text.strip() else ()
    if len(set(effect + by)) != len(effect + by):
        raise ValueError(f"contrast {spec!r} names a factor twice")
    poly = _POLY.match(right)
    if poly:
        if len(effect) != 1:
            raise ValueError(f"contrast {spec!r}: polynomial trends need one factor, not {left!r}")
        degree = int(poly.group(1)) if poly.group(1) else None
        if degree is not None and degree < 1:
            raise ValueError(f"contrast {spec!r}: the polynomial degree must be at least 1")
        return ContrastSpec(effect, by, degree)
    weights = []
    for item in (s.strip() for s in right.split(";")):
        name, sep, values = item.rpartition(":")
        if not sep or not name.strip() or not values.strip():
            raise ValueError(
                f"contrast {spec!r}: {item!r} must read name:w1,w2,... (or the method be poly)"
            )
        weights.append((name.strip(), tuple(_number(v, spec) for v in values.split(","))))
    names = [n for n, _ in weights]
    if len(set(names)) != len(names):
        raise ValueError(f"contrast {spec!r} uses a contrast name twice")
    return ContrastSpec(effect, by, None, tuple(weights))
