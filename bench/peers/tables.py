"""bench/peers.py's figures: the summary table, every round's figures, and the audit of stored
trials against acknowledged ones."""

from __future__ import annotations

import argparse
import os
import statistics

NAMES = {"perceptlab": "perceptlab", "psiturk": "psiTurk 3.3.1", "otree": "oTree 6"}


def quantile(values: list[float], q: float) -> float:
    """The q-quantile (0 < q < 1) of `values`, linear between order statistics (R's type 7)."""
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    position = q * (len(ordered) - 1)
    low = int(position)
    high = min(low + 1, len(ordered) - 1)
    return ordered[low] + (ordered[high] - ordered[low]) * (position - low)


def ms(value: float, digits: int = 1) -> str:
    return "-" if value != value else f"{value:.{digits}f}"  # NaN: none in that round


def rate(figures: dict) -> float:
    return figures["trials"] / figures["elapsed_s"]


def summary(rounds: list[dict]) -> dict:
    trials = sum(r["trials"] for r in rounds)
    starts = [x for r in rounds for x in r["starts_ms"]]
    latencies = [x for r in rounds for x in r["trials_ms"]]
    per = 1000 / max(trials, 1)
    return {
        "trials_per_s": statistics.median(rate(r) for r in rounds),
        "server_cpu_ms_per_trial": per * sum(r["server_cpu_s"] for r in rounds),
        "database_cpu_ms_per_trial": per * sum(r["database_cpu_s"] for r in rounds),
        "client_cpu_ms_per_trial": per * sum(r["client_cpu_s"] for r in rounds),
        "start_p50_ms": quantile(starts, 0.5),
        "trial_p50_ms": quantile(latencies, 0.5),
        "trial_p99_ms": quantile(latencies, 0.99),
        "trials": trials,
        "participants": sum(r["participants"] for r in rounds),
        "completed": sum(r["completed"] for r in rounds),
    }


def _round_line(name: str, concurrency: int, number: int, figures: dict) -> str:
    trials = max(figures["trials"], 1)
    return (
        f"| {NAMES[name]} | {concurrency} | {number} | {figures['order'] + 1} | "
        f"{rate(figures):.1f} | {1000 * figures['server_cpu_s'] / trials:.2f} | "
        f"{1000 * figures['database_cpu_s'] / trials:.2f} | "
        f"{ms(quantile(figures['starts_ms'], 0.5), 0)} | "
        f"{ms(quantile(figures['trials_ms'], 0.5))} | {ms(quantile(figures['trials_ms'], 0.99))} | "
        f"{figures['load_average']:.1f} |"
    )


def report(
    results: dict, counts: dict[str, dict[str, int]], args: argparse.Namespace
) -> tuple[bool, str, dict]:
    """(every trial stored exactly once and no error, the text to print, every figure)."""
    ok = True
    lines = [
        f"{args.rounds} rounds of {args.seconds:g} s per platform and concurrency, "
        f"48 trials per participant, no think time; {os.cpu_count()} cores, "
        f"load average now {os.getloadavg()[0]:.1f}",
        "",
        "| platform | in flight | trials/s | perceptlab / it | server CPU ms/trial | "
        "PostgreSQL CPU ms/trial | client CPU ms/trial | start p50 ms | trial p50 ms | "
        "trial p99 ms | participants (completed) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    data: dict = {"args": vars(args) | {"json": str(args.json)}, "summary": [], "counts": counts}
    order = list(NAMES)
    results = dict(sorted(results.items(), key=lambda item: (item[0][1], order.index(item[0][0]))))
    for (name, concurrency), figures in results.items():
        s = summary(figures["rounds"])
        ours = results.get(("perceptlab", concurrency))
        ratio = "" if ours is None or name == "perceptlab" else statistics.median(
            rate(a) / rate(b) for a, b in zip(ours["rounds"], figures["rounds"], strict=True)
        )  # fmt: skip
        s |= {"platform": name, "concurrency": concurrency, "ratio": ratio}
        data["summary"].append(s)
        shown = f"{ratio:.2f}" if ratio != "" else ""
        lines.append(
            f"| {NAMES[name]} | {concurrency} | {s['trials_per_s']:.1f} | {shown} | "
            f"{s['server_cpu_ms_per_trial']:.2f} | {s['database_cpu_ms_per_trial']:.2f} | "
            f"{s['client_cpu_ms_per_trial']:.2f} | {ms(s['start_p50_ms'], 0)} | "
            f"{s['trial_p50_ms']:.1f} | {s['trial_p99_ms']:.1f} | "
            f"{s['participants']} ({s['completed']}) |"
        )
    lines += [
        "",
        "Every round (order: its place in the round's turn):",
        "",
        "| platform | in flight | round | order | trials/s | server CPU ms/trial | "
        "PostgreSQL CPU ms/trial | start p50 ms | trial p50 ms | trial p99 ms | load avg |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (name, concurrency), figures in results.items():
        for number, round_ in enumerate(figures["rounds"], 1):
            lines.append(_round_line(name, concurrency, number, round_))
    lines += ["", "Stored against acknowledged (the warm-up's trials included):", ""]
    for name, count in counts.items():
        everything = [
            r for (n, _), f in results.items() if n == name for r in f["rounds"] + f["warmup"]
        ]
        acknowledged = sum(r["trials"] for r in everything)
        errors = [e for r in everything for e in r["errors"]]
        exact = count["stored"] == acknowledged and count["duplicated"] == 0 and not errors
        ok = ok and exact
        lines.append(
            f"- {NAMES[name]}: {acknowledged} acknowledged, {count['stored']} stored, "
            f"{count['duplicated']} duplicated"
            + (f", errors: {errors[:3]}" if errors else "")
            + (" - each exactly once" if exact else "")
            + (" - MISMATCH" if count["stored"] != acknowledged or count["duplicated"] else "")
        )
        count["acknowledged"] = acknowledged
    data["rounds"] = [
        {"platform": n, "concurrency": c, "warmup": f["warmup"], "rounds": f["rounds"]}
        for (n, c), f in results.items()
    ]
    return ok, "\n".join(lines), data
