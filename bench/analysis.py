"""Benchmark: full rm_anova against statsmodels' AnovaRM on a 2 x 2 x 2 x 2 within design.

    .venv/bin/python bench/analysis.py [--participants 10000] [--trials 20] [--repeats 5]
    .venv/bin/python bench/analysis.py --whole-process [--participants 100] [--repeats 5]
    .venv/bin/python bench/analysis.py --growth 1000,10000 [--repeats 5]

``--whole-process`` times whole processes on one CSV file, alternating in the same run:
``perceptlab analyze --data FILE.csv`` (its default report: the ANOVA table with epsilons,
Mauchly's and the multivariate tests, descriptives), a Python running only AnovaRM's F
tests on the same file, and ``python -c "import pandas"`` (the floor of any analysis that
reads its data with pandas); it prints the medians of wall time and of CPU (user + system)
and the ratios. ``--growth`` times ``analyze()`` in this process (the imports done) at each
participant count and prints the growth of its median against the count's.

Both run in this process on the same trial-level data (AnovaRM with
``aggregate_func="mean"``, which gives only the uncorrected F tests; rm_anova also
computes the epsilons, Mauchly's tests and the multivariate tests). AnovaRM fits an OLS
with a dense participant x within-effect dummy matrix of about 15 N columns by 16 N rows,
so beyond a few hundred participants it needs more memory than a machine has: it is then
timed at the largest size that fits (--anovarm-max-gb) and the skip is printed.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from perceptlab.analysis.anova.repeated_measures import rm_anova  # noqa: E402
from statsmodels.stats.anova import AnovaRM  # noqa: E402

FACTORS = ["A", "B", "D", "E"]  # "C" is reserved by patsy, which AnovaRM uses


def simulate(participants: int, trials: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    cells = np.array(np.meshgrid(*[[0, 1]] * 4, indexing="ij")).reshape(4, -1).T
    n_rows = participants * len(cells) * trials
    pid = np.repeat(np.arange(participants), len(cells) * trials)
    cell = np.tile(np.repeat(np.arange(len(cells)), trials), participants)
    response = (
        rng.normal(0, 1, participants)[pid]
        + 0.2 * cells[cell, 0]
        + 0.1 * cells[cell, 1] * cells[cell, 2]
        + rng.normal(0, 1, n_rows)
    )
    frame = pd.DataFrame({"participant": pid, "response": response})
    for j, name in enumerate(FACTORS):
        frame[name] = np.where(cells[cell, j] == 1, f"{name.lower()}2", f"{name.lower()}1")
    return frame


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def anovarm_gb(participants: int) -> float:
    """Memory of AnovaRM's dense design matrix (16 N rows x about 15 N + 1 columns)."""
    return 16 * participants * (15 * participants + 1) * 8 / 1e9


def run_rm_anova(data):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a dropped participant would be a benchmark bug
        return rm_anova(data, "response", "participant", within=FACTORS)


def run_anovarm(data):
    return AnovaRM(data, "response", "participant", within=FACTORS, aggregate_func="mean").fit()


def compare(participants: int, trials: int, repeats: int) -> tuple[float, float]:
    data = simulate(participants, trials)
    ours = median_time(lambda: run_rm_anova(data), repeats)
    theirs = median_time(lambda: run_anovarm(data), max(1, repeats // 2))
    mine = run_rm_anova(data).anova.set_index("effect")["F"]
    ref = run_anovarm(data).anova_table["F Value"]
    assert np.allclose(mine[ref.index], ref, rtol=1e-8), "the two F tables disagree"
    return ours, theirs


ANOVARM_SCRIPT = f"""
import sys
import pandas as pd
from statsmodels.stats.anova import AnovaRM
data = pd.read_csv(sys.argv[1])
fit = AnovaRM(data, "response", "participant", within={FACTORS!r}, aggregate_func="mean").fit()
print(fit)
"""


def process_times(command: list[str]) -> tuple[float, float]:
    """Wall time and CPU (user + system, the child's) of one run of ``command``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def whole_process(participants: int, trials: int, repeats: int) -> None:
    """The three commands in turn, ``repeats`` rounds; medians and ratios."""
    with tempfile.TemporaryDirectory() as folder:
        csv = Path(folder) / "data.csv"
        simulate(participants, trials).to_csv(csv, index=False)
        commands = {
            "perceptlab analyze --data": [
                sys.executable,
                "-m",
                "perceptlab",
                "analyze",
                "--data",
                str(csv),
                "--within",
                ",".join(FACTORS),
            ],
            "AnovaRM (F tests only)": [sys.executable, "-c", ANOVARM_SCRIPT, str(csv)],
            'python -c "import pandas"': [sys.executable, "-c", "import pandas"],
        }
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in commands}
        for _ in range(repeats):
            for name, command in commands.items():
                times[name].append(process_times(command))
    print(
        f"{participants} participants x 16 cells, {trials} trials per cell; "
        f"medians of {repeats} alternating rounds; load average before {os.getloadavg()[0]:.1f}"
    )
    medians = {}
    for name, runs in times.items():
        wall = statistics.median(w for w, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        medians[name] = wall, cpu
        rounds = ", ".join(f"{w:.2f}" for w, _ in runs)
        print(f"  {name}: wall {wall:.3f} s, CPU {cpu:.3f} s (rounds' wall: {rounds})")
    ours, theirs, floor = medians.values()
    print(
        f"  analyze / AnovaRM: wall {ours[0] / theirs[0]:.3f}, CPU {ours[1] / theirs[1]:.3f}; "
        f"analyze / import pandas: wall {ours[0] / floor[0]:.2f}, CPU {ours[1] / floor[1]:.2f}"
    )


def growth(sizes: list[int], trials: int, repeats: int) -> None:
    """``analyze()`` (the command's default report, as text) at each participant count."""
    from perceptlab.analysis.report.result import analyze
    from perceptlab.analysis.report.text import to_text

    medians = []
    for n in sizes:
        data = simulate(n, trials)
        # the first call outside the timing: lazy imports and caches are start-up, not growth
        to_text(analyze(data, dv="response", subject="participant", within=FACTORS))
        medians.append(
            median_time(
                lambda data=data: to_text(
                    analyze(data, dv="response", subject="participant", within=FACTORS)
                ),
                repeats,
            )
        )
        print(f"N={n} ({len(data):,} trials): analyze() + text median {medians[-1]:.3f} s")
    for i in range(1, len(sizes)):
        n0, n1, t0, t1 = sizes[i - 1], sizes[i], medians[i - 1], medians[i]
        print(f"N {n0} -> {n1} (x{n1 / n0:g}): time x{t1 / t0:.2f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=None, help="default 10000")
    parser.add_argument("--trials", type=int, default=20, help="trials per participant x cell")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--anovarm-max-gb", type=float, default=2.0)
    parser.add_argument(
        "--whole-process",
        action="store_true",
        help="time whole processes (perceptlab analyze --data, AnovaRM, import pandas); "
        "--participants defaults to 100 here",
    )
    parser.add_argument(
        "--growth", default=None, help="participant counts to time analyze() at: 1000,10000"
    )
    parser.add_argument(
        "--anovarm-sizes",
        default="25,50,100",
        help="participant counts to time AnovaRM at when N does not fit "
        "(its time grows about as N^3: 255 participants took minutes)",
    )
    args = parser.parse_args(argv)
    if args.whole_process:
        whole_process(args.participants or 100, args.trials, args.repeats)
        return 0
    if args.growth:
        growth([int(x) for x in args.growth.split(",")], args.trials, args.repeats)
        return 0
    n, trials = args.participants or 10_000, args.trials
    print(f"2x2x2x2 within, {trials} trials per cell; medians of {args.repeats} runs")
    if anovarm_gb(n) <= args.anovarm_max_gb:
        ours, theirs = compare(n, trials, args.repeats)
        print(
            f"N={n}: rm_anova (full) {ours:.3f} s, AnovaRM {theirs:.3f} s, "
            f"ratio AnovaRM / rm_anova = {theirs / ours:.1f}"
        )
        return 0
    data = simulate(n, trials)
    ours = median_time(lambda: run_rm_anova(data), args.repeats)
    print(f"N={n} ({len(data):,} trials): rm_anova (full) median {ours:.3f} s")
    print(f"N={n}: AnovaRM not run: its design matrix needs ~{anovarm_gb(n):,.0f} GB")
    for size in [int(x) for x in args.anovarm_sizes.split(",")]:
        ours_s, theirs_s = compare(size, trials, args.repeats)
        print(
            f"N={size}: rm_anova (full) {ours_s:.3f} s, AnovaRM {theirs_s:.3f} s, "
            f"ratio AnovaRM / rm_anova = {theirs_s / ours_s:.1f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
