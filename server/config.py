"""Settings, read once from the environment (and a `.env` file if present)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import AliasChoices, Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PERCEPTLAB_", env_file=".env", extra="ignore")

    database_url: str = Field(
        "sqlite:///perceptlab.db",
        validation_alias=AliasChoices("DATABASE_URL", "PERCEPTLAB_DATABASE_URL"),
        description="SQLAlchemy URL; the default is the SQLite file perceptlab.db.",
    )
    experiments_dir: Path = Path("experiments")
    admin_token: str | None = None
    max_body_bytes: int = 64_000


@lru_cache
def get_settings() -> Settings:
    return Settings()
