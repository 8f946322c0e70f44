"""Settings, read once from the environment (and a `.env` file if present)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import AliasChoices, Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

# Tokens copied from examples and templates: never accepted in production.
WEAK_TOKENS = {"changeme", "change-me-please", "change-me-in-production", "0123456789abcdef"}
MAX_RENDER_WORKERS = 64


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PERCEPTLAB_", env_file=".env", extra="ignore")

    database_url: str = Field(
        "sqlite:///perceptlab.db",
        validation_alias=AliasChoices("DATABASE_URL", "PERCEPTLAB_DATABASE_URL"),
        description="SQLAlchemy URL; the default is the SQLite file perceptlab.db.",
    )
    experiments_dir: Path = Path("experiments")
    admin_token: str | None = None
    environment: Literal["development", "production"] = "development"
    max_body_bytes: int = 64_000
    frame_ancestors: list[str] = Field(
        default_factory=list,
        description='Origins that may frame the pages, e.g. ["https://worker.panel.example"].',
    )
    session_starts_per_minute: float = Field(60, gt=0, description="Per client address.")
    session_start_burst: int = Field(30, ge=1)
    rate_limit_exempt: list[str] = Field(default_factory=list, description="Client addresses.")
    places_per_address: int = Field(
        3,
        ge=1,
        description="Places of a quota that one client address may hold at once with "
        "participants the panel has not verified (completed or still able to finish); the "
        "addresses of rate_limit_exempt hold any number.",
    )
    prolific_api_token: str | None = Field(
        None,
        description="A Prolific API token: a Prolific design then admits only a PROLIFIC_PID "
        "with an active submission in the study named by the link's STUDY_ID.",
    )
    prolific_api_url: str | None = Field(
        None, description="Another service than Prolific's own API (the tests' loopback one)."
    )
    allow_simulated: bool = Field(
        False,
        description="Take simulated participants (`perceptlab simulate`) on panel designs, with "
        "made-up panel ids: for a test, pilot or load-test server, never a live study.",
    )
    db_threads: int = Field(
        20,
        ge=1,
        le=500,
        description="Worker threads for database work per process; the pool holds as many "
        "connections (with PostgreSQL, workers x this must stay under max_connections).",
    )
    db_queue: int = Field(
        1000, ge=1, description="Requests waiting for a database thread beyond this get a 503."
    )
    watch_designs: bool = Field(
        True, description="Serve edited designs and newly built clips without a restart."
    )
    clip_base_url: str | None = Field(
        None, description="Serve clips from here (a CDN or bucket) as BASE/{slug}/{file}."
    )
    render_workers: int = Field(
        1,
        description="Processes rendering clips on demand (adaptive designs); 0 turns rendering "
        "off: only clips built beforehand with `perceptlab stimuli build` are served.",
    )

    @field_validator("render_workers")
    @classmethod
    def _render_workers(cls, value: int) -> int:
        if not 0 <= value <= MAX_RENDER_WORKERS:
            raise ValueError(
                f"PERCEPTLAB_RENDER_WORKERS must be 0 (rendering off) or a number of worker "
                f"processes up to {MAX_RENDER_WORKERS}, got {value}"
            )
        return value

    def check_production(self) -> None:
        """Refuse to serve participants in production with no admin token or a known one."""
        if self.environment != "production":
            return
        token = self.admin_token
        if token is None or len(token) < 16 or token.lower() in WEAK_TOKENS:
            raise RuntimeError(
                "PERCEPTLAB_ADMIN_TOKEN must be set to a secret of at least 16 characters "
                "in production (e.g. python -c 'import secrets; print(secrets.token_urlsafe(32))')"
            )


@lru_cache
def get_settings() -> Settings:
    return Settings()
