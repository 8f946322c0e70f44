"""The message catalogs: every shipped language has every text, with the same placeholders, so
a translated study never shows a stray English sentence or a broken `{name}`; a design in a
language without a catalog must give every text, and says which are missing."""

from __future__ import annotations

import json
import re
from importlib.resources import files

import pytest
from perceptlab.server import messages
from perceptlab.server.design.loading import DesignError, load_design

PLACEHOLDER = re.compile(r"\{(\w+)\}")


def table(language: str) -> dict[str, str]:
    path = files("perceptlab.web") / "messages" / f"{language}.json"
    return json.loads(path.read_text(encoding="utf-8"))


def test_the_shipped_languages_are_english_and_german():
    assert messages.languages() == ["de", "en"]


@pytest.mark.parametrize("language", ["de"])
def test_a_translation_has_every_text_with_the_same_placeholders(language):
    english, other = table("en"), table(language)
    assert set(other) == set(english)
    for key, text in english.items():
        assert set(PLACEHOLDER.findall(other[key])) == set(PLACEHOLDER.findall(text)), key
        assert other[key].strip(), key
    # Translated, not copied: no text is left as its English.
    same = {key for key in english if english[key] == other[key]}
    assert same == set(), same


def test_texts_fall_back_only_within_a_language():
    assert messages.catalog("de")["consent.decline"] == "Ich stimme nicht zu"
    assert messages.catalog("de-AT")["consent.decline"] == "Ich stimme nicht zu"
    own = messages.catalog("de", {"consent.decline": "Nein, danke"})
    assert own["consent.decline"] == "Nein, danke"
    assert messages.direction("he") == "rtl" and messages.direction("de") == "ltr"
    assert messages.negotiate("fr-CH, de;q=0.9, en;q=0.8") == "de"
    assert messages.negotiate("fr, ja") == "en"


def test_a_design_in_a_language_without_a_catalog_must_give_every_text(tmp_path):
    path = tmp_path / "hebrew.yaml"
    path.write_text(
        "slug: hebrew\ntitle: t\nlanguage: he\nscale: {type: likert}\n"
        "stimuli: [{id: a, file: a.mp4}]\n"
    )
    with pytest.raises(DesignError) as raised:
        load_design(path, check_files=False)
    assert "language 'he' has no shipped catalog (de, en)" in str(raised.value)
    assert "hebrew.yaml:1:1" in str(raised.value)


def test_a_design_naming_an_unknown_text_is_told_where(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text(
        "slug: typo\ntitle: t\nscale: {type: likert}\nstimuli: [{id: a, file: a.mp4}]\n"
        "texts: {consent.agre: Ja}\n"
    )
    with pytest.raises(DesignError) as raised:
        load_design(path, check_files=False)
    assert "texts: no such text: consent.agre" in str(raised.value)
