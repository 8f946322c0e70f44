"""The dashboard behind nginx with two instances on one PostgreSQL: a login, its polls and its
actions go to either instance, and what one is told the other does at once."""

from __future__ import annotations

import re
import uuid

import httpx
import pytest
from helpers.servers import LiveServer, Nginx

pytestmark = pytest.mark.slow  # two `perceptlab serve` processes behind nginx

TOKEN = "t0ken-for-the-instances-dashboard"


def test_two_instances_share_rows_decisions_and_recruiting(
    postgres_server, experiments_dir, tmp_path
):
    from helpers.postgres import fresh_postgres
    from perceptlab.server.store.migrate import upgrade

    url, drop = fresh_postgres(postgres_server)
    upgrade(url)
    env = {"PERCEPTLAB_ADMIN_TOKEN": TOKEN, "PERCEPTLAB_RATE_LIMIT_EXEMPT": '["127.0.0.1"]'}
    first, second = LiveServer(url, experiments_dir, **env), LiveServer(url, experiments_dir, **env)
    first.start()
    second.start()
    proxy = Nginx(tmp_path, [first.port, second.port])
    try:
        with httpx.Client(base_url=proxy.url) as browser:
            assert browser.post("/admin/login", data={"token": TOKEN}).status_code == 303
            page = browser.get("/admin").text
            csrf = re.search(r'data-csrf="([0-9a-f]{64})"', page).group(1)
            start = {"client_id": uuid.uuid4().hex}
            state = browser.post("/api/e/demo/participants", json=start).json()
            for _ in range(4):  # polls land on both instances: the same rows
                reply = browser.get("/admin/e/demo/participants").json()
                assert [row["answered"] for row in reply["rows"]] == [0]
            number = reply["rows"][0]["participant"]
            decided = browser.post(
                "/admin/e/demo/decisions",
                data={"participant": number, "decision": "exclude", "reason": "test", "csrf": csrf},
            )
            assert decided.status_code == 303
            paused = browser.post(
                "/admin/e/demo/recruiting", data={"action": "pause", "csrf": csrf}
            )
            assert paused.status_code == 303
            for instance in (first, second):  # each instance refuses a newcomer now
                refused = httpx.post(
                    f"{instance.url}/api/e/demo/participants", json={"client_id": uuid.uuid4().hex}
                )
                assert refused.status_code == 403 and "paused" in refused.text
                seen = httpx.get(
                    f"{instance.url}/admin/e/demo/participants",
                    headers={"Authorization": f"Bearer {TOKEN}"},
                ).json()
                assert seen["recruiting"] == "paused"
                assert seen["rows"][0]["exclusion_reason"] == "excluded by the experimenter: test"
            # The started participant still answers, through either instance.
            body = {"trial_index": 0, "value": 4, "rt_ms": 500, "plays": 1}
            for instance in (first, second):
                answered = httpx.post(
                    f"{instance.url}/api/participants/{state['token']}/responses",
                    json={**body, "idempotency_key": "same-answer-twice"},
                )
                assert answered.status_code == 200
    finally:
        proxy.stop()
        first.stop()
        second.stop()
        drop()
