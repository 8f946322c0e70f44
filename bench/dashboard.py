"""Benchmark: the dashboard's participant rows against the export of the same data, in the same
run; prints medians and the ratios.

    .venv/bin/python bench/dashboard.py [--participants 500] [--database sqlite|postgresql]
                                        [--rounds 5]

The study is load-48 (48 trials each) with every participant's trials answered, written
straight into a fresh database. Measured, each as the median of `--rounds`: `export_rows` (the
baseline: the data the analysis reads); a changed poll (`roster`: every row, and the exclusions
recomputed); a changed poll within `EXCLUSIONS_MAX_AGE_S` of the last (the rows only); and an
unchanged poll (the stamp only: what an open dashboard costs while nothing happens).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import design_folder, fresh_database  # noqa: E402
from perceptlab.server.catalog.registry import Registry  # noqa: E402
from perceptlab.server.data.export import export_rows  # noqa: E402
from perceptlab.server.review import roster as roster_module  # noqa: E402
from perceptlab.server.store.db import make_engine, make_sessionmaker  # noqa: E402
from perceptlab.server.store.models import Participant, Response, Trial  # noqa: E402
from sqlalchemy import insert, select  # noqa: E402

SLUG = "load-48"


def fill(sessions, registry: Registry, participants: int) -> None:
    """`participants` sessions of the served version, each with every trial answered."""
    from perceptlab.server.design.schedule import schedule

    served = registry.get(SLUG)
    with sessions() as session, session.begin():
        for number in range(participants):
            token = uuid.uuid4().hex
            session.execute(
                insert(Participant).values(
                    version_id=served.version_id,
                    token=token,
                    client_id=token,
                    seed=number,
                    between={},
                    panel={},
                )
            )
            pid = session.scalar(select(Participant.id).where(Participant.token == token))
            for trial in schedule(served.design, number, {}):
                trial_id = session.execute(
                    insert(Trial)
                    .values(
                        participant_id=pid,
                        index=trial.index,
                        block=trial.block,
                        stimulus=trial.stimulus,
                        levels=trial.levels,
                        practice=trial.practice,
                    )
                    .returning(Trial.id)
                ).scalar_one()
                session.execute(
                    insert(Response).values(
                        trial_id=trial_id,
                        participant_id=pid,
                        idempotency_key=uuid.uuid4().hex,
                        value=float(1 + (number + trial.index) % 100),
                        rt_ms=800.0,
                        plays=1,
                    )
                )


def median_seconds(work, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=500)
    parser.add_argument("--database", choices=["sqlite", "postgresql"], default="sqlite")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    with (
        design_folder() as folder,
        tempfile.TemporaryDirectory() as tmp,
        fresh_database(args.database, Path(tmp)) as url,
    ):
        engine = make_engine(url)
        sessions = make_sessionmaker(engine)
        registry = Registry(sessions)
        registry.load_folder(folder)
        fill(sessions, registry, args.participants)
        with sessions() as session:

            def changed():
                roster_module._EXCLUSIONS.clear()  # as after a change: rows and exclusions anew
                return roster_module.roster(session, registry, SLUG)

            stamp = changed()["stamp"]
            figures = {
                "export_s": median_seconds(lambda: export_rows(session, SLUG), args.rounds),
                "changed_poll_s": median_seconds(changed, args.rounds),
                # within EXCLUSIONS_MAX_AGE_S of the last: the rows anew, the exclusions kept
                "changed_poll_cached_s": median_seconds(
                    lambda: roster_module.roster(session, registry, SLUG), args.rounds
                ),
                "unchanged_poll_s": median_seconds(
                    lambda: roster_module.roster(session, registry, SLUG, stamp), args.rounds
                ),
            }
        engine.dispose()
    figures = {name: round(value, 4) for name, value in figures.items()}
    figures["changed_over_export"] = round(figures["changed_poll_s"] / figures["export_s"], 2)
    figures["unchanged_over_export"] = round(figures["unchanged_poll_s"] / figures["export_s"], 4)
    print(json.dumps({"participants": args.participants, "database": args.database, **figures}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
