"""The dashboard's study links its Method and Results text and its replication bundle; both
are downloads behind the admin token."""

from __future__ import annotations

import io
import zipfile

import pytest
from helpers.taking_part import take_part
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app

TOKEN = "t0ken-for-the-methods-link-tests"
METHODS = "/admin/e/demo/methods.md"
BUNDLE = "/admin/e/demo/bundle.zip"


@pytest.fixture
def app_settings(sqlite_url, experiments_dir) -> Settings:
    return Settings(database_url=sqlite_url, experiments_dir=experiments_dir, admin_token=TOKEN)


@pytest.mark.slow
def test_the_study_links_its_methods_text_and_bundle_for_the_admin_only(app_settings):
    from fastapi.testclient import TestClient

    with TestClient(create_app(app_settings)) as client:
        for offset in range(4):
            take_part(client, "demo", offset)
        # nobody logged in: refused, and nothing of the study in the answer
        for path in (METHODS, BUNDLE):
            refused = client.get(path)
            assert refused.status_code == 401, path
            assert refused.json()["detail"][0]["loc"] == ["token"]
            assert "demo" not in refused.text
        wrong = client.get(METHODS, headers={"Authorization": "Bearer " + "x" * len(TOKEN)})
        assert wrong.status_code == 401
        login = client.post("/admin/login", data={"token": TOKEN}, follow_redirects=False)
        assert login.status_code == 303
        page = client.get("/admin")
        assert page.status_code == 200
        assert f'<a href="{METHODS}" download data-name="methods-link">' in page.text
        assert f'<a href="{BUNDLE}" download data-name="bundle-link">' in page.text

        methods = client.get(METHODS)
        assert methods.status_code == 200, methods.text[:300]
        assert methods.headers["content-type"] == "text/markdown; charset=utf-8"
        disposition = methods.headers["content-disposition"]
        assert disposition == 'attachment; filename="demo-methods.md"'
        text = methods.text
        assert text.startswith("# How natural is this blink?\n\n# Method\n")
        assert (
            "4 people started the study" in text and "The analysis includes 4 participants" in text
        )
        assert "# Results" in text and "The main effect of profile" in text

        bundle = client.get(BUNDLE)
        assert bundle.status_code == 200, bundle.text[:300]
        assert bundle.headers["content-type"] == "application/zip"
        assert bundle.headers["content-disposition"] == 'attachment; filename="demo-bundle.zip"'
        names = zipfile.ZipFile(io.BytesIO(bundle.content)).namelist()
        assert any(name.endswith("README.md") for name in names), names
        assert any(name.endswith("analysis.R") for name in names), names

        # a program's Bearer token gets the same text
        bearer = client.get(METHODS, headers={"Authorization": f"Bearer {TOKEN}"})
        assert bearer.status_code == 200 and bearer.text == text
