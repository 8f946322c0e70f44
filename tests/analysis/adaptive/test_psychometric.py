"""Psychometric functions and their ML fit, against R (tests/r/make_psychometric_fixtures.R)."""

import json

import numpy as np
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.adaptive.psychometric import (
    fit_counts_batch,
    fit_psychometric,
    psychometric,
)
from scipy import special

FIXTURE = json.loads((TESTS / "fixtures" / "analysis" / "psychometric.json").read_text())


def trials(k: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The fixture's binomial counts as one row per trial."""
    x = np.repeat(FIXTURE["x"], FIXTURE["n"])
    yes = np.concatenate(
        [[1] * kk + [0] * (nn - kk) for kk, nn in zip(k, FIXTURE["n"], strict=True)]
    )
    return x, yes


@pytest.mark.parametrize("function", ["logistic", "normal", "weibull"])
def test_fit_matches_r_glm(function):
    # expected: R, fits[function]["call"] in the fixture, i.e.
    #   logistic: glm(cbind(k, n - k) ~ x, family = binomial): threshold = -b0/b1, slope = b1
    #   normal:   glm(..., family = binomial(link = "probit"))
    #   weibull:  glm(cbind(k, n - k) ~ log(x), family = binomial(link = "cloglog")):
    #             threshold = exp(-b0/b1), slope = b1
    ref = FIXTURE["fits"][function]
    fit = fit_psychometric(*trials(FIXTURE["k"]), function=function)
    # maximum-likelihood fits (ours and glm's IRLS) agree to their convergence: relative
    # tolerances, as the threshold is in the stimulus's units (1e-7 of the fixture's ~10)
    assert fit["threshold"] == pytest.approx(ref["threshold"], rel=1e-7)
    assert fit["slope"] == pytest.approx(ref["slope"], rel=1e-6)
    # R's logLik of a binomial glm includes the log binomial coefficients
    n, k = np.array(FIXTURE["n"]), np.array(FIXTURE["k"])
    log_choose = special.gammaln(n + 1) - special.gammaln(k + 1) - special.gammaln(n - k + 1)
    assert fit["log_likelihood"] + log_choose.sum() == pytest.approx(ref["log_likelihood"], 1e-9)
    assert fit["n"] == sum(FIXTURE["n"]) and not fit["at_bound"]


def test_fit_with_guess_and_lapse_matches_r_optim():
    # expected: R optim (BFGS then Nelder-Mead) of the binomial likelihood with
    # P = 0.5 + 0.48 * plogis((x - t) * s): fits$logistic_guess_lapse in the fixture
    ref = FIXTURE["fits"]["logistic_guess_lapse"]
    fit = fit_psychometric(*trials(ref["k"]), guess=ref["guess"], lapse=ref["lapse"])
    # two optimisers, each to its convergence: relative tolerances (the threshold is in the
    # stimulus's units); the log likelihood's absolute one is a likelihood ratio of 1 + 1e-8
    assert fit["threshold"] == pytest.approx(ref["threshold"], rel=1e-6)
    assert fit["slope"] == pytest.approx(ref["slope"], rel=1e-5)
    assert fit["log_likelihood"] == pytest.approx(ref["log_likelihood"], abs=1e-8)


@pytest.mark.parametrize("function", ["logistic", "normal", "weibull"])
def test_batch_fit_agrees_with_the_single_fit(function):
    rng = np.random.default_rng(3)
    x = np.array(FIXTURE["x"])
    n = np.full((50, x.size), 6)
    k = rng.binomial(6, psychometric(x, 10, 1.5), size=n.shape)
    t, s, _ = fit_counts_batch(x, k, n, function=function)
    t0, s0, _ = fit_counts_batch(x, k, n, function=function, start=(10.0, 1.5))
    for b in range(0, 50, 7):
        yes = np.concatenate([[1] * kk + [0] * (6 - kk) for kk in k[b]])
        fit = fit_psychometric(np.repeat(x, 6), yes, function=function)
        # batch Fisher scoring and the single fit (polished by L-BFGS-B), each to its convergence
        assert t[b] == pytest.approx(fit["threshold"], rel=1e-7) == t0[b]
        assert s[b] == pytest.approx(fit["slope"], rel=1e-5) == s0[b]


def test_psychometric_values():
    # logistic: 1 / (1 + exp(-2)) = 0.880797; normal: pnorm(1) = 0.841345 (R)
    assert psychometric(11.0, 10.0, 2.0) == pytest.approx(0.8807970779778823)
    assert psychometric(11.0, 10.0, 1.0, "normal") == pytest.approx(0.8413447460685429)
    # weibull at x = threshold: 1 - exp(-1); with guess 0.5 and lapse 0.02: 0.5 + 0.48 F
    assert psychometric(3.0, 3.0, 4.0, "weibull") == pytest.approx(1 - np.exp(-1))
    assert psychometric(3.0, 3.0, 4.0, "weibull", 0.5, 0.02) == pytest.approx(
        0.5 + 0.48 * (1 - np.exp(-1))
    )
    assert psychometric(0.0, 3.0, 4.0, "weibull", guess=0.5) == 0.5
    grid = psychometric(np.array([8.0, 9.0])[:, None], np.array([8.5, 9.5]), 1.0)
    assert grid.shape == (2, 2) and grid[0, 0] == pytest.approx(1 / (1 + np.exp(0.5)))


def test_no_estimate_raises_clearly():
    with pytest.raises(ValueError, match="no trials"):
        fit_psychometric([], [])
    with pytest.raises(ValueError, match="every answer is 'no'"):
        fit_psychometric([8, 9, 10], [0, 0, 0])
    with pytest.raises(ValueError, match="same x"):
        fit_psychometric([9, 9, 9], [0, 1, 1])
    with pytest.raises(ValueError, match="differ in length"):
        fit_psychometric([9, 10], [1])
    with pytest.raises(ValueError, match="0/1"):
        fit_psychometric([9, 10], [1, 2])
    with pytest.raises(ValueError, match="x > 0"):
        fit_psychometric([0, 1], [0, 1], function="weibull")
    with pytest.raises(ValueError, match="function must be"):
        psychometric(1, 1, 1, function="gumbel")
    with pytest.raises(ValueError, match="guess"):
        psychometric(1, 1, 1, guess=0.6, lapse=0.5)


def test_separated_answers_give_the_bounded_estimate_flagged():
    # every yes above every no: the ML slope is infinite; the estimate sits at the slope bound
    # (1000 / span) with the threshold midway between the last no and the first yes
    fit = fit_psychometric([8, 9, 10, 11], [0, 0, 1, 1])
    assert fit["at_bound"] and fit["threshold"] == 9.5 and fit["slope"] == pytest.approx(1000 / 3)
    # answers falling with x: the slope goes to its lower bound
    fit = fit_psychometric([8, 9, 10, 11], [1, 1, 0, 0])
    assert fit["at_bound"] and fit["slope"] == pytest.approx(0.01 / 3)
    fit = fit_psychometric([8, 9, 10, 11], [0, 0, 1, 1], slope_bounds=(0.1, 5.0))
    assert fit["slope"] == pytest.approx(5.0)
    t, s, b = fit_counts_batch(np.array([8.0, 9.0]), [[0, 2], [2, 2]], [[2, 2], [2, 2]])
    assert t[0] == 8.5 and b[0] and np.isnan(t[1]) and not b[1]
