"""Power by simulation: the design's declared analysis on datasets its `simulate:` model makes.

For each number of participants, `runs` datasets are drawn offline (the schedule and the
generator of `simulated_ratings.py`, the same the bots rate with; no server), each is analysed
by the design's `analysis:` section (`analysis_plan.analysis_call`) and every ANOVA effect
counts as significant when its headline p (Greenhouse-Geisser where epsilon < 1, as the report
states it) is below alpha. Power is the share of significant runs; its Monte Carlo standard
error is the binomial sqrt(p (1 - p) / runs). Post hocs are left out: they do not change the
F tests and would only slow the runs.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from pathlib import Path

from perceptlab.server.design.schema import Design
from perceptlab.server.planning.analysis_plan import analysis_call, in_design_order
from perceptlab.server.planning.simulated_ratings import RatingModel, ratings, slots


@dataclass
class PowerTable:
    alpha: float
    runs: int
    participants: list[int]
    # effect -> one share of significant runs per entry of `participants`
    power: dict[str, list[float]] = field(default_factory=dict)
    failed: dict[int, int] = field(default_factory=dict)  # N -> runs the analysis refused

    def se(self, share: float) -> float:
        """The Monte Carlo standard error of a share of `runs` independent runs."""
        return math.sqrt(share * (1 - share) / self.runs)

    def to_dict(self) -> dict:
        return {
            "alpha": self.alpha,
            "runs": self.runs,
            "participants": self.participants,
            "effects": {
                effect: [
                    {"participants": n, "power": p, "mc_se": round(self.se(p), 4)}
                    for n, p in zip(self.participants, shares, strict=True)
                ]
                for effect, shares in self.power.items()
            },
            "failed_runs": self.failed,
        }

    def to_text(self) -> str:
        head = f"{'effect':<24}" + "".join(f"{'N=' + str(n):>18}" for n in self.participants)
        lines = [
            f"power at alpha = {self.alpha} ({self.runs} simulated datasets per N; "
            "± Monte Carlo SE)",
            head,
        ]
        for effect, shares in self.power.items():
            cells = "".join(f"{p:>10.3f} ± {self.se(p):.3f}" for p in shares)
            lines.append(f"{effect:<24}{cells}")
        lines += [f"N={n}: {k} run(s) could not be analysed" for n, k in self.failed.items() if k]
        return "\n".join(lines) + "\n"


def headline_p(row: dict) -> float | None:
    """The p the report's headline gives: Greenhouse-Geisser's where epsilon < 1."""
    eps = row.get("eps_gg")
    return row.get("p_gg") if eps is not None and eps < 1 else row.get("p")


def simulated_power(
    design: Design,
    participants: list[int],
    runs: int,
    *,
    alpha: float = 0.05,
    seed: int = 1,
    progress=None,
) -> PowerTable:
    """The power of each effect of the design's analysis at each N (see the module's text)."""
    import pandas as pd
    from perceptlab.analysis.report.result import analyze

    if design.trial == "choice":
        raise ValueError(
            f"design '{design.slug}' has choice trials: power is simulated for rating designs "
            "only (simulate the choice design's bots with `perceptlab simulate` instead)"
        )
    if runs < 1 or not participants or min(participants) < 1:
        raise ValueError("--runs and every --participants must be at least 1")
    if design.analysis is None:
        raise ValueError(f"design '{design.slug}' declares no analysis: section to run")
    model = RatingModel.of(design)
    call = {**analysis_call(design.analysis), "posthoc": []}
    if design.scales and call["dv"] not in ("response", design.scales[0].name):
        raise ValueError(
            f"simulate: models the first scale ({design.scales[0].name}); analysis.dv "
            f"'{call['dv']}' is another scale, which it does not simulate"
        )
    table = PowerTable(alpha, runs, list(participants))
    rng = random.Random(seed)
    for column, n in enumerate(participants):
        # Trial order has no part in the model, so the N schedules are made once per N.
        people = slots(design, n, seed)
        significant: dict[str, int] = {}
        table.failed[n] = 0
        for run in range(runs):
            frame = in_design_order(design, pd.DataFrame(list(ratings(model, people, rng))))
            try:
                result = analyze(frame, **call)
            except (ValueError, ArithmeticError):  # e.g. N too small for a between design
                table.failed[n] += 1
                continue
            for row in result["anova"]:
                p = headline_p(row)
                hit = p is not None and not math.isnan(p) and p < alpha
                significant[row["effect"]] = significant.get(row["effect"], 0) + hit
            if progress and (run + 1) % 100 == 0:
                progress(f"N={n}: {run + 1}/{runs} runs")
        for effect, hits in significant.items():
            shares = table.power.setdefault(effect, [math.nan] * len(participants))
            shares[column] = hits / runs
    return table


def plot(table: PowerTable, path: Path, title: str = "") -> Path:
    """Power against N per effect, with ±1.96 Monte Carlo SE bars and the alpha line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    for effect, shares in table.power.items():
        errors = [1.96 * table.se(p) if not math.isnan(p) else 0 for p in shares]
        ax.errorbar(table.participants, shares, yerr=errors, marker="o", capsize=3, label=effect)
    ax.axhline(table.alpha, color="grey", linestyle=":", label=f"α = {table.alpha}")
    ax.axhline(0.8, color="grey", linestyle="--", linewidth=0.8, label="0.8")
    ax.set_xlabel("participants")
    ax.set_ylabel("power (bars: ±1.96 Monte Carlo SE)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{title or 'power by simulation'} ({table.runs} datasets per N)", fontsize=10)
    ax.legend(fontsize="small", loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
