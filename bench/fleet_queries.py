"""What the fleet's pages ask the database, in-process, at 100,000 flights: the fleet's rows, one
airframe's summary, a page of its history, and the queue counts.

    python bench/fleet_queries.py [--flights 100000] [--airframes 200] [--database-url URL] [--seeded]
                                  [--runs 7]

Seeds a new SQLite file (or the empty database at URL) as bench/scale.py does, or with --seeded uses
the database at URL as it is (a copy of this script in a worktree of an older commit then times that
commit's queries on the same data); then times each service call in a session of its own; medians and
the slowest of RUNS. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from scale import seed
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db.engine import make_engine, session_factory
from app.db.models import Airframe, FlightLog
from app.services import history


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--flights", type=int, default=100_000)
    parser.add_argument("--airframes", type=int, default=200)
    parser.add_argument("--database-url", help="an empty database (default: a new SQLite file)")
    parser.add_argument("--seeded", action="store_true", help="URL holds a seeded fleet already")
    parser.add_argument("--runs", type=int, default=7)
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    with tempfile.TemporaryDirectory() as tmp:
        url = args.database_url or f"sqlite:///{Path(tmp) / 'fleet.db'}"
        if args.seeded:
            if not args.database_url:
                parser.error("--seeded needs --database-url")
        else:
            seed(url, args.flights, args.airframes)
        engine = make_engine(url)
        factory = session_factory(engine)
        with factory() as session:
            frames = list(session.scalars(select(Airframe.id).order_by(Airframe.id)))
            flights = session.scalar(select(func.count()).select_from(FlightLog)) or 0
        calls: dict[str, Callable[[Session], Any]] = {
            "history.fleet (the fleet page's and GET /api/v1/airframes' rows)":
                lambda s: history.fleet(session=s),
            "history.summary (one airframe)": lambda s: history.summary(session=s, airframe_id=frames[5]),
            "history.history (its first page, 100 flights)":
                lambda s: history.history(session=s, airframe_id=frames[5]),
            "history.counts (the queue header)": lambda s: history.counts(session=s),
        }
        print(f"{flights:,} flights over {len(frames)} airframes on {engine.dialect.name}; "
              f"{args.runs} runs each\n")
        print("| call | median ms | max ms |\n|---|---:|---:|")
        for name, call in calls.items():
            times = []
            for _ in range(args.runs):
                with factory() as session:
                    started = time.perf_counter()
                    call(session)
                    times.append((time.perf_counter() - started) * 1000)
            print(f"| {name} | {statistics.median(times):.1f} | {max(times):.1f} |")
        engine.dispose()


if __name__ == "__main__":
    main()
