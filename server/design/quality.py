"""`quality:` in a design: the rules that hold a junk session back from its completion code.

A session that breaks one completes (its answers are stored and exported) but is given no code
and no redirect to the panel; the experimenter sees why (`perceptlab codes`, the dashboard, the
participants listing) and may still approve it with an *include* decision. The rules are judged
on the server's data only: its clock from the start to the completion, and the answers stored
(`perceptlab.server.trust.quality` applies them). Without the block no rule applies.
Each rule is turned off with `null`.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class Quality(BaseModel):
    """The rules of a session that earns its code (each one off with null).

    min_response_ms: the session must last the clips' playing time plus this for every trial.
    straight_lining: one rating on every main trial, when there are at least this many.
    fast_rt_ms and max_fast_share: more than this share of the main trials answered faster
    than fast_rt_ms. max_failed_catch: more failed catch trials than this.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    min_response_ms: float | None = Field(
        300,
        ge=0,
        le=60_000,
        description="Added to each trial's playing time: a session shorter than the sum, on "
        "the server's clock, is held back (nobody answers a whole study in no time).",
    )
    straight_lining: int | None = Field(
        10,
        ge=2,
        le=100_000,
        description="Held back: the same rating on every main trial, when the session has at "
        "least this many.",
    )
    fast_rt_ms: float = Field(
        150, ge=0, le=60_000, description="An rt below this counts as a fast answer."
    )
    max_fast_share: float | None = Field(
        0.5,
        ge=0,
        lt=1,
        description="Held back: more than this share of the main trials answered faster than "
        "fast_rt_ms.",
    )
    max_failed_catch: int | None = Field(
        0, ge=0, description="Held back: more failed catch trials than this (with catch_trials)."
    )
