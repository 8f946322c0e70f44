"""Several scales in one trial (`scales:`): each value checked against its own scale, a
refused answer storing nothing, and each scale its own column of the export."""

from __future__ import annotations

import asyncio
import json
import random
import uuid

import pytest
from helpers.paths import TESTS
from helpers.taking_part import count, start
from perceptlab.server.data.export import describe, export_rows
from perceptlab.server.data.psychds import description, tables
from perceptlab.server.design.loading import load_design
from perceptlab.server.design.schema import Analysis, Simulate
from perceptlab.server.planning.bots import simulate
from perceptlab.server.planning.power import simulated_power
from perceptlab.server.planning.simulated_ratings import RatingModel, ratings, slots
from perceptlab.server.review.exclusions import screened_data
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Response


def send(client, state, index, value, scales):
    body = {
        "trial_index": index,
        "value": value,
        "rt_ms": 950.0,
        "plays": 1,
        "idempotency_key": uuid.uuid4().hex,
        "rating_enabled_at": "2026-12-14T10:00:01.200Z",
    }
    if scales is not None:
        body["scales"] = scales
    return client.post(f"/api/participants/{state['token']}/responses", json=body)


def refusal(reply) -> tuple[list, str]:
    assert reply.status_code == 422, reply.text
    [problem] = reply.json()["detail"]
    return problem["loc"], problem["msg"]


def test_a_wrong_value_on_one_scale_stores_nothing_and_each_scale_is_a_column(client, settings):
    state = start(client, "two-scales")
    # The first answer of a session takes the checked path, later ones the one-statement path:
    # both refuse a value off one of the scales, and the refusal names that scale.
    for index in (0, 1):
        loc, msg = refusal(send(client, state, index, 4, {"natural": 4, "genuine": 101}))
        assert (loc, msg) == (["scales"], "scales.genuine must be between 0 and 100")
        loc, msg = refusal(send(client, state, index, 4.5, {"natural": 4.5, "genuine": 50}))
        assert msg == "scales.natural must be an integer from 1 to 7"
        loc, msg = refusal(send(client, state, index, 4, {"natural": 4}))
        assert msg == "scales must give a value for natural, genuine"
        loc, msg = refusal(send(client, state, index, 4, {"natural": 4, "genuine": 9, "x": 1}))
        assert msg == "scales must give a value for natural, genuine"
        loc, msg = refusal(send(client, state, index, 4, None))
        assert msg == "scales must give a value for natural, genuine"
        loc, msg = refusal(send(client, state, index, 5, {"natural": 4, "genuine": 9}))
        assert (loc, msg) == (["value"], "value must be the first scale's (natural)")
        assert count(settings, Response) == 0 if index == 0 else 1
        given = {"natural": 2 + index, "genuine": 17.5 + index * 60}
        reply = send(client, state, index, given["natural"], given)
        assert reply.status_code == 200, reply.text
        assert count(settings, Response) == index + 1
    assert client.post(f"/api/participants/{state['token']}/complete").status_code == 200

    with make_sessionmaker(make_engine(settings.database_url))() as session:
        columns, rows = export_rows(session, "two-scales")
        screened = screened_data(session, "two-scales")
        parts = tables(session, "two-scales")
        meta = description("two-scales", screened.design, parts, 1)
    at = columns.index("response")
    assert columns[at : at + 4] == ["response", "natural", "genuine", "rt_ms"]
    assert "scales" not in columns
    assert [(r["response"], r["natural"], r["genuine"]) for r in rows] == [
        (2, 2, 17.5),
        (3, 3, 77.5),
    ]
    docs = describe(columns)
    assert docs["genuine"] == "the rating on the design's scale of this name ('genuine')"
    assert docs["rt_ms"].startswith("milliseconds") and docs["profile"].endswith("factor")
    [responses] = [part for part in parts if part.name == "responses"]
    assert list(responses.columns)[at : at + 3] == ["response", "natural", "genuine"]
    ranges = {v["name"]: v for v in meta["variableMeasured"]}
    assert (ranges["genuine"]["minValue"], ranges["genuine"]["maxValue"]) == (0, 100)
    assert ranges["natural"]["unitText"] == "7-point"
    # `analysis: {dv: genuine}` analyses the genuineness column of the screened frame.
    assert screened.design.analysis.dv == "genuine"
    assert sorted(screened.data["genuine"]) == [17.5, 77.5]


def test_a_one_scale_design_refuses_several_values(client, settings):
    state = start(client)
    loc, msg = refusal(send(client, state, 0, 4, {"natural": 4, "genuine": 50}))
    assert (loc, msg) == (["scales"], "this design has one scale: send only 'value'")
    assert count(settings, Response) == 0
    assert send(client, state, 0, 4, None).status_code == 200


def test_bots_rate_every_scale_and_the_export_has_them(live_server):
    summary = asyncio.run(simulate(live_server.url, "two-scales", 2, 2, seed=3))
    assert (summary["completed"], summary["errors"]) == (2, []), summary
    exported = live_server.cli("export", "two-scales", "--format", "json")
    rows = json.loads(exported.stdout)["rows"]
    assert len(rows) == 4
    assert all(row["natural"] == row["response"] and 1 <= row["natural"] <= 7 for row in rows)
    assert all(0 <= row["genuine"] <= 100 for row in rows)


def test_power_simulates_the_first_scale_and_refuses_a_dv_it_does_not_model():
    loaded = load_design(TESTS / "designs" / "two-scales.yaml", check_files=False)
    model = Simulate(intercept=4, effects={"profile": {"model": 2}}, residual_sd=0.0)
    design = loaded.design.model_copy(
        update={"simulate": model, "analysis": Analysis(dv="natural", within=["profile"])}
    )
    rows = list(ratings(RatingModel.of(design), slots(design, 1), random.Random(1)))
    # No noise but the participant's intercept: model is 2 above linear on both columns.
    by = {row["profile"]: row for row in rows}
    assert by["model"]["natural"] - by["linear"]["natural"] == 2
    assert all(row["natural"] == row["response"] for row in rows)
    table = simulated_power(design, [4], runs=2)
    assert table.failed[4] == 0
    other = design.model_copy(update={"analysis": Analysis(dv="genuine", within=["profile"])})
    with pytest.raises(ValueError, match="models the first scale \\(natural\\)"):
        simulated_power(other, [4], runs=2)
