"""docker-compose.yml is checked by docker-compose itself (no engine needed for `config`)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # docker-compose checks the compose file

ROOT = Path(__file__).resolve().parent.parent


def compose_command() -> list[str]:
    if shutil.which("docker-compose"):
        return ["docker-compose"]
    if shutil.which("docker"):
        probe = subprocess.run(["docker", "compose", "version"], capture_output=True, check=False)
        if probe.returncode == 0:
            return ["docker", "compose"]
    pytest.skip(
        "neither docker-compose nor 'docker compose' is installed (apt-get install docker-compose)"
    )


def test_the_compose_file_is_valid_and_runs_the_app_on_postgres_16():
    result = subprocess.run(
        [*compose_command(), "config"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert "postgres:16" in result.stdout
    assert "postgresql+psycopg://perceptlab:perceptlab@db:5432/perceptlab" in result.stdout
    assert "pg_isready" in result.stdout
    # The app sits behind the shipped nginx configuration and trusts only its forwarded headers.
    assert "nginx" in result.stdout and "deploy/nginx.conf" in result.stdout
    assert "FORWARDED_ALLOW_IPS" in result.stdout
