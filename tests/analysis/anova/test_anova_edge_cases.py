"""Degenerate data gives undefined statistics (null in JSON), never an exception."""

from __future__ import annotations

import json
import warnings

import pandas as pd
from perceptlab.analysis.report.result import analyze


def test_identical_ratings_give_null_statistics():
    rows = [
        {"participant": p, "A": a, "B": b, "response": 4}
        for p in range(6)
        for a in ("a1", "a2", "a3")
        for b in ("b1", "b2")
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = analyze(
            pd.DataFrame(rows),
            "response",
            "participant",
            ["A", "B"],
            [],
            posthoc=["A"],
            adjust="bonferroni",
        )
    text = json.dumps(result, allow_nan=False)  # no NaN may reach the JSON
    anova = {row["effect"]: row for row in json.loads(text)["anova"]}
    assert anova["A"]["F"] is None and anova["A"]["ges"] is None
    assert (anova["A"]["df1"], anova["A"]["df2"]) == (2, 10)


def test_constant_dv_claims_no_sphericity_violation():
    rows = [
        {"participant": p, "A": a, "response": 3.0} for p in range(6) for a in ("a1", "a2", "a3")
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = analyze(pd.DataFrame(rows), within="A")
    assert result["sphericity"][0]["W"] is None and result["sphericity"][0]["p"] is None
    assert result["anova"][0]["eps_gg"] is None and result["anova"][0]["mse"] == 0
    assert "same value in every cell" in result["meta"]["warnings"][0]


def test_two_participants_give_null_not_negative_statistics():
    rows = [
        {"participant": p, "A": a, "B": b, "response": float(p + i + 2 * j + (p * i) % 3)}
        for p in range(2)
        for i, a in enumerate(("a1", "a2", "a3"))
        for j, b in enumerate(("b1", "b2"))
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = analyze(pd.DataFrame(rows), within=["A", "B"])
    for row in result["anova"]:
        assert row["mse"] is None or row["mse"] >= 0
        assert row["eps_hf"] is None or row["eps_hf"] >= 0
    assert all(row["W"] is None for row in result["sphericity"])
    assert any("fewer than the 5 within contrasts" in w for w in result["meta"]["warnings"])


def test_missing_dv_rows_are_counted_and_reported():
    rows = [
        {"participant": p, "A": a, "response": None if (p, a) == (0, "a1") else float(p)}
        for p in range(5)
        for a in ("a1", "a2")
        for _trial in range(2)
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        result = analyze(pd.DataFrame(rows), within="A")
    assert result["dropped_rows"] == [{"rows": 2, "reason": "missing response (rows ignored)"}]
    assert [e["participant"] for e in result["excluded"]] == [0]  # then without cell a1
