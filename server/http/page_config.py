"""What the participant's page runs on: one design version's settings and texts.

The page embeds the config of the version being served (`/e/{slug}`), and the same model is
served at `GET /api/e/{slug}/config`. Once the participant is known the page switches to their
own version's config (`GET /api/participants/{token}/config`), so a session started before a
design was edited keeps its scale, playback and texts after a reload.
"""

from __future__ import annotations

from typing import Literal

from markupsafe import Markup
from perceptlab.server.design.choice import Choice
from perceptlab.server.design.pairs import practice_count
from perceptlab.server.design.participation import DeviceClass
from perceptlab.server.design.questions import Question
from perceptlab.server.design.schema import Calibration, Design, NamedScale, Playback, Scale
from perceptlab.server.http.markdown import render_markdown
from perceptlab.server.messages import Texts
from perceptlab.server.panels.protocols import MTURK_PREVIEW, no_consent_url, panel_params
from perceptlab.server.participation.entry import Entry
from pydantic import BaseModel, Field


class Preview(BaseModel):
    """The panel shows the study before it is accepted when `param` has this `value`."""

    param: str
    value: str


class PageTexts(BaseModel):
    """The design's texts. The HTML is rendered from Markdown with any HTML in it escaped."""

    title: str
    description: str
    consent_html: str = Field(description="empty when the design asks for no consent")
    instructions_html: str
    keys_html: str = Field(description="how a trial is played and answered, with <kbd> keys")
    end_html: str


class PageConfig(BaseModel):
    """One design version as the participant's page needs it (no factor levels, no answers)."""

    slug: str
    version: int = Field(description="the version's number within its experiment, from 1")
    scale: Scale = Field(description="the only scale, or the first of `scales`")
    scales: list[NamedScale] | None = Field(
        description="the design's several scales (`scales:`), or null for one scale"
    )
    trial: Literal["rating", "choice"] = Field(
        description="rating: one clip rated on `scale`; choice: two clips, choose one"
    )
    choice: Choice | None = Field(description="how a choice trial asks (choice designs)")
    playback: Playback
    practice_trials: int
    calibration: Calibration | None
    clip_width: int = Field(description="the clip's size in CSS pixels unless calibrated")
    clip_height: int
    recruitment: Literal["link", "prolific", "mturk", "custom"]
    id_param: str | None = Field(description="the URL parameter holding the panel's id")
    panel_params: list[str] = Field(description="the URL parameters stored with the session")
    preview: Preview | None
    texts: PageTexts
    # The participant's side of the design (participation.py), and the page's own texts in
    # its language (the scripts' catalog).
    withdrawal: Literal["delete", "keep"]
    no_consent_code: str | None
    no_consent_url: str | None = Field(
        description="where someone who declines goes (the panel's URL with the no-consent code)"
    )
    devices: list[DeviceClass]
    questions: list[Question]
    language: str
    messages: dict[str, str] = Field(description="the message catalog in the design's language")
    entry: Entry | None = Field(
        description="why a newcomer cannot start now (the page says so before its consent); "
        "set only in the config a page is rendered with (`/e/{slug}`)"
    )


def page_config(design: Design, version: int) -> PageConfig:
    """The page config of `design`, stored as version number `version`."""
    id_param, params = panel_params(design)
    preview = Preview(param="assignmentId", value=MTURK_PREVIEW)
    texts = Texts(design.language, design.texts)
    return PageConfig(
        slug=design.slug,
        version=version,
        scale=design.first_scale,
        scales=design.scales,
        trial=design.trial,
        choice=design.choice_options if design.trial == "choice" else None,
        playback=design.playback,
        practice_trials=practice_count(design),
        calibration=design.calibration,
        clip_width=design.clips.width,
        clip_height=design.clips.height,
        recruitment=design.recruitment,
        id_param=id_param,
        panel_params=params,
        preview=preview if design.recruitment == "mturk" else None,
        texts=PageTexts(
            title=design.title,
            description=design.description,
            consent_html=render_markdown(design.consent) if design.consent.strip() else "",
            instructions_html=render_markdown(design.instructions),
            keys_html=_keys_html(design, texts),
            end_html=render_markdown(_end_message(design)),
        ),
        withdrawal=design.withdrawal,
        no_consent_code=design.no_consent_code,
        no_consent_url=no_consent_url(design),
        devices=design.devices,
        questions=design.questions,
        language=design.language,
        messages=texts.table,
        entry=None,  # the page's route sets it: it depends on the study's state and the URL
    )


def _end_message(design: Design) -> str:
    """The design's end message, or nothing when it gave none: the end screen's own heading
    thanks the participant and its last line says the answers are stored, once each."""
    given = design.end_message != Design.model_fields["end_message"].default
    return design.end_message if given else ""


def _keys_html(design: Design, t: Texts) -> Markup:
    """How a trial is played and answered, with the keys in <kbd> (the page puts the touch
    wording in its place on a touch screen)."""
    practice = practice_count(design)
    first = Markup("{} ").format(t("keys.practice", count=practice)) if practice else ""
    if design.trial == "choice":
        answer = {"first": "1", "f": "F", "second": "2", "j": "J"}
        if design.playback.self_initiated:
            key = t(f"key.{design.playback.start_key}")
            keys = t.markup("keys.choice_play", key=key, **answer)
        else:
            keys = t.markup("keys.choice_auto", **answer)
        return Markup("{}{}.").format(first, keys)
    if design.playback.self_initiated:
        play = t.markup("keys.play_key", key=t(f"key.{design.playback.start_key}"))
    else:
        play = t("keys.auto")
    if design.scales is not None:
        keys = t.markup("keys.scales", enter=t("key.Enter"))
    elif design.scale.type == "likert":
        keys = t.markup("keys.likert", first="1", last=str(design.scale.points))
    else:
        keys = t.markup("keys.slider", enter=t("key.Enter"))
    return Markup("{}{} {}.").format(first, play, keys)
