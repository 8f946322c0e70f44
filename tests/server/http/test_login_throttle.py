"""Wrong admin tokens are throttled per address, on SQLite and PostgreSQL: past the limit the
login form and a Bearer token get 429 with Retry-After, the right token too, from that address
only; a valid session cookie keeps working; the limit is shared by every process."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app
from perceptlab.server.http.login_throttle import LOGIN_LIMIT

TOKEN = "the-right-admin-token-0123456789"
BURST = LOGIN_LIMIT.burst


def admin_app(database_url: str, experiments_dir):
    app = create_app(
        Settings(database_url=database_url, experiments_dir=experiments_dir, admin_token=TOKEN)
    )
    throttle = app.state.login_throttle
    # A clock that stands still: nothing refills or lapses while the test runs.
    throttle.clock = throttle.refused.clock = lambda: 1_000_000.0
    return app


@pytest.fixture
def app(database_url, experiments_dir):
    return admin_app(database_url, experiments_dir)


def log_in(client: TestClient, token: str):
    return client.post(
        "/admin/login",
        content=f"token={token}",
        headers={"Content-Type": "application/x-www-form-urlencoded"},
        follow_redirects=False,
    )


def test_wrong_logins_from_one_address_are_throttled(app):
    with TestClient(app, client=("10.0.0.5", 4000)) as guesser:
        assert [log_in(guesser, f"guess-{i}").status_code for i in range(BURST)] == [401] * BURST
        refused = log_in(guesser, "guess-again")
        assert refused.status_code == 429
        assert 1 <= int(refused.headers["retry-after"]) <= 60 / LOGIN_LIMIT.per_minute + 1
        assert "too many wrong admin tokens" in refused.text.lower()
        assert log_in(guesser, TOKEN).status_code == 429  # the right one says nothing now
        assert guesser.get("/admin").status_code == 401
    with TestClient(app, client=("10.0.0.6", 4000)) as experimenter:
        assert log_in(experimenter, TOKEN).status_code == 303  # another address is not held


def test_wrong_bearer_tokens_are_throttled_but_a_session_cookie_is_not(app):
    with TestClient(app, client=("10.0.0.7", 4000)) as same_address:
        assert log_in(same_address, TOKEN).status_code == 303  # logged in before the guessing
        cookie = dict(same_address.cookies)
        same_address.cookies.clear()

        def bearer(token: str):
            return same_address.get(
                "/admin/api/experiments", headers={"Authorization": f"Bearer {token}"}
            )

        assert bearer(TOKEN).status_code == 200  # a right token costs nothing
        assert [bearer(f"guess-{i}").status_code for i in range(BURST)] == [401] * BURST
        refused = bearer("guess-again")
        assert refused.status_code == 429 and int(refused.headers["retry-after"]) >= 1
        assert refused.json()["detail"][0]["type"] == "rate_limited"
        assert bearer(TOKEN).status_code == 429
        same_address.cookies.update(cookie)
        assert same_address.get("/admin/api/experiments").status_code == 200


def test_the_throttle_is_shared_by_every_process(database_url, experiments_dir):
    """Two apps on one database stand for two workers: wrong tokens sent to either count."""
    one, two = (admin_app(database_url, experiments_dir) for _ in range(2))
    with (
        TestClient(one, client=("10.0.0.8", 4000)) as first,
        TestClient(two, client=("10.0.0.8", 4000)) as second,
    ):
        codes = [log_in((first, second)[i % 2], f"guess-{i}").status_code for i in range(BURST)]
        assert codes == [401] * BURST
        assert log_in(first, "guess").status_code == 429
        assert log_in(second, "guess").status_code == 429
