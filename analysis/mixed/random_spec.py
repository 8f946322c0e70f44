"""The written form of a mixed model's random terms, shared by ``analysis: {random: [...]}`` in
a design's YAML and ``perceptlab analyze --random``.

Pure Python (no numpy), so validating a design does not load the statistics::

    participant                     a random intercept per participant
    head | participant              and a random slope of head, correlated with it
    1 + head + smile | participant  the same with two slopes (lme4's (1 + head + smile | g))

Left of ``|`` the slopes, factors joined by ``+`` (``1``, the intercept, is always there and
may be written), right of it the grouping column. Spaces around ``+`` and ``|`` are optional.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

_NAME = re.compile(r"^[^\s|+()]+$")  # a column name: no spaces, no lme4 operators


def parse_random(spec: str | Sequence[str] | None) -> list[tuple[str, list[str]]]:
    """``["participant", "head | participant", "stimulus"]`` -> [(group, slope factors)].

    A bare name is a random intercept, ``"A + B | g"`` adds random slopes of A and B (their
    sum-to-zero columns) for each level of g, correlated with the intercept, as lme4's
    ``(1 + A + B | g)``. Raise ValueError saying what is wrong with a term.

    >>> parse_random(["participant", "1+head|participant"])
    [('participant', []), ('participant', ['head'])]
    >>> parse_random("1 + head + smile | participant")
    [('participant', ['head', 'smile'])]
    """
    if spec is None:
        return []
    items = [spec] if isinstance(spec, str) else list(spec)
    if not all(isinstance(item, str) for item in items):
        raise ValueError("`random` must be a column name or a list of column names")
    return [_term(item) for item in items]


def _term(item: str) -> tuple[str, list[str]]:
    if "|" not in item:
        group, slopes = item.strip(), []
    else:
        left, group = (part.strip() for part in item.split("|", 1))
        if "|" in group:
            raise ValueError(f"random term {item!r} has more than one '|'")
        slopes = [s.strip() for s in left.split("+")]
        if "0" in slopes or "-" in left:
            raise ValueError(f"random term {item!r}: a term without its intercept is not offered")
        slopes = [s for s in slopes if s != "1"]
        bad = [s for s in slopes if not _NAME.match(s)]
        if bad:
            raise ValueError(
                f"random term {item!r}: {bad[0]!r} is not a factor name (write 'A + B | group')"
            )
        if len(set(slopes)) != len(slopes):
            raise ValueError(f"random term {item!r} names a slope twice")
    if not group:
        raise ValueError(f"random term {item!r} names no grouping column")
    return group, slopes
