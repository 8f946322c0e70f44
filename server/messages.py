"""The participant-facing texts, from one catalog per language (`web/messages/LANG.json`).

A catalog maps a key to a text with `{name}` placeholders. English is complete by definition;
`tests/server/design/test_messages.py` checks that every shipped language has every key with the
same
placeholders, so a participant never meets a stray English sentence in a translated study.
A design in another language (`language: he`) gives every text itself (`texts:`), and any
design may reword a text of its language's catalog the same way.
"""

from __future__ import annotations

import json
from functools import cache
from importlib.resources import files

from markupsafe import Markup, escape

DEFAULT = "en"
# Languages written right to left: the page gets dir="rtl".
RIGHT_TO_LEFT = frozenset({"ar", "fa", "he", "ur", "yi"})


@cache
def _load(language: str) -> dict[str, str]:
    path = files("perceptlab.web") / "messages" / f"{language}.json"
    return json.loads(path.read_text(encoding="utf-8"))


def languages() -> list[str]:
    """Every language a catalog ships for."""
    return list(_shipped())


@cache
def _shipped() -> tuple[str, ...]:
    # The catalogs ship with the package: read once (every page asks, through `base`).
    folder = files("perceptlab.web") / "messages"
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json")))


def keys() -> frozenset[str]:
    return frozenset(_load(DEFAULT))


def base(language: str) -> str:
    """The shipped catalog a language tag uses (`de-AT` uses `de`), or '' when none ships."""
    for tag in (language, language.split("-")[0]):
        if tag in _shipped():
            return tag
    return ""


def missing(language: str, texts: dict[str, str]) -> list[str]:
    """The keys a design in `language` must still give in `texts:` (none for a shipped one)."""
    return [] if base(language) else sorted(keys() - set(texts))


def catalog(language: str = DEFAULT, texts: dict[str, str] | None = None) -> dict[str, str]:
    """Every text in `language`, with the design's own `texts` over its catalog (English
    stands in only for a key a design in an unshipped language failed to give, which
    validation refuses)."""
    shipped = base(language)
    found = {**_load(DEFAULT), **(_load(shipped) if shipped else {})}
    return {**found, **(texts or {})}


def direction(language: str) -> str:
    return "rtl" if language.split("-")[0] in RIGHT_TO_LEFT else "ltr"


class Texts:
    """A catalog as templates use it: ``t("key", name=value)``."""

    def __init__(self, language: str = DEFAULT, texts: dict[str, str] | None = None) -> None:
        self.language = language
        self.direction = direction(language)
        self.table = catalog(language, texts)

    def __call__(self, key: str, /, **values: object) -> str:
        text = self.table[key]
        return text.format(**values) if values else text

    def markup(self, key: str, /, **keys: str) -> Markup:
        """The text, escaped, with each value shown as a key (`<kbd>`)."""
        kbd = {name: Markup("<kbd>{}</kbd>").format(value) for name, value in keys.items()}
        return Markup(escape(self.table[key]).format(**kbd))


def negotiate(accept_language: str) -> str:
    """The shipped language a browser's Accept-Language prefers (for pages about no study)."""
    ranked = []
    for index, part in enumerate(accept_language.split(",")):
        tag, _, quality = part.strip().partition(";q=")
        try:
            weight = float(quality) if quality else 1.0
        except ValueError:
            continue
        ranked.append((-weight, index, tag.strip().lower()))
    for _, _, tag in sorted(ranked):
        found = base(tag) if tag and tag != "*" else ""
        if found:
            return found
    return DEFAULT
