"""Many logs on Dask: serial `roll observe` against `--workers 2`, Dask's cost per log, a
projection to 100 workers, and PostgreSQL's rows per second with 1 and 2 writers beside SQLite's.

    python bench/bench_fleet.py [logs] [events]     (default 40 logs of 50,000 events)

The logs are written by roll's writer (bench/robot_log.py), each its own run and seed, and
observed with the ten experiences of bench/specs/ten_experiences.pl (their rows in one SQLite
file). Serial is `roll observe --workers 1` (one process, the logs one after another); the
speed-up is wall time, both runs' processor time is shown beside. The rows of both runs are
compared value for value. Dask's cost per log is what a worker spends on a log outside the
log's own processing, from the summary: the time from handing out the first log to the last
result, times the workers, less the sum of the tasks' own time, plus the time the tasks spent
storing their rows, per log, as a share of a log's processing time. The cluster's start is
shown apart: it is paid once, not per log.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import resource
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from robot_log import write_log
from targets import figure, target

HERE = Path(__file__).resolve().parent
SPEC = HERE / "specs" / "ten_experiences.pl"
ROLL = Path(sys.executable).with_name("roll")
ROWS_FILE = "bench_rows.sqlite"


def make_logs(folder: Path, count: int, events: int) -> list[Path]:
    logs = []
    for robot in range(count):
        log = folder / f"robot{robot:02d}" / "events.mcap"
        log.parent.mkdir(parents=True, exist_ok=True)
        write_log(log, events, seed=robot + 1, run=f"robot{robot:02d}")
        logs.append(log)
    return logs


def observe(folder: Path, out: Path, workers: int) -> tuple[float, float, dict]:
    """Wall and processor seconds (this command's processes) of `roll observe`, and its summary."""
    summary = out.with_suffix(".json")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([str(ROLL), "observe", str(folder), "--spec", str(SPEC), "--out", str(out),
                    "--workers", str(workers), "--summary", str(summary)], check=True, capture_output=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return wall, cpu, json.loads(summary.read_text())


def all_rows(database: Path) -> dict[str, list[tuple]]:
    """Every table's rows, their values in the order of the column names (the order of a table's
    columns is the order its variables were first seen in, which differs from run to run)."""
    with sqlite3.connect(database) as connection:
        tables = [row[0] for row in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        rows = {}
        for table in tables:
            columns = sorted(row[0] for row in connection.execute("SELECT name FROM pragma_table_info(?)", (table,)))
            listed = ", ".join(f'"{column}"' for column in columns)
            rows[table] = sorted(connection.execute(f'SELECT {listed} FROM "{table}"').fetchall(), key=repr)
        return rows


# -- writers -------------------------------------------------------------------------------------

def experiences(writer: int, count: int) -> list:
    from roll_learn.experience import Experience, Provenance

    return [Experience((f"writer{writer}", task), task * 1.0, task + 2.5,
                       {"dist": 1.5 + task % 7, "goal": ("pose", 1.0, 2.0, 0.5), "arm": "left"},
                       {"t": 2.5, "outcome": "succeeded"},
                       Provenance("day.mcap", f"writer{writer}", task, (task * 1.0, task + 2.5), (task,),
                                  (("bench_exp", "/specs/bench.pl", "ab" * 32),)))
            for task in range(count)]


def write_rows(target: str, writer: int, count: int, batch: int, ready, go) -> None:
    """One writer: `count` rows in transactions of `batch`, as an observer of a log stores them."""
    from roll_learn.postgres_store import open_database_target

    rows = experiences(writer, count)
    table = open_database_target(target, "bench_writers")
    ready.set()
    go.wait()
    for start in range(0, count, batch):
        table.store(rows[start:start + batch])
    table.close()


def rows_per_second(target: str, writers: int, count: int, batch: int = 500) -> float:
    context = multiprocessing.get_context("spawn")
    readies = [context.Event() for _ in range(writers)]
    go = context.Event()
    processes = [context.Process(target=write_rows, args=(target, w + writers * 10, count, batch, readies[w], go))
                 for w in range(writers)]
    for process in processes:
        process.start()
    for ready in readies:
        ready.wait()
    start = time.perf_counter()
    go.set()
    for process in processes:
        process.join()
        if process.exitcode:
            raise RuntimeError(f"a writer failed (exit status {process.exitcode})")
    return writers * count / (time.perf_counter() - start)


def bench_writers(folder: Path, count: int) -> None:
    sys.path.insert(0, str(HERE.parent / "tests"))
    from postgres import PostgresServer

    server = PostgresServer().start()
    try:
        url = server.create_database("bench")
        print(f"rows per second, {count} rows a writer in transactions of 500 (upserts):")
        for writers in (1, 2):
            postgres = rows_per_second(url, writers, count)
            sqlite = rows_per_second(str(folder / f"writers{writers}.sqlite"), writers, count)
            figure(f"PostgreSQL, {writers} writer{'s' if writers > 1 else ''} at once", f"{postgres:,.0f} rows/s",
                   f"SQLite {sqlite:,.0f} rows/s")
    finally:
        server.stop()


def main() -> int:
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    events = int(sys.argv[2]) if len(sys.argv) > 2 else 50_000
    print(f"{count} logs of about {events:,} events; {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="roll-bench-fleet-") as scratch:
        folder = Path(scratch) / "logs"
        start = time.perf_counter()
        make_logs(folder, count, events)
        print(f"  logs written in {time.perf_counter() - start:.1f} s")
        serial_wall, serial_cpu, serial = observe(folder, Path(scratch) / "serial", 1)
        dask_wall, dask_cpu, dask = observe(folder, Path(scratch) / "dask", 2)
        serial_rows, dask_rows = (all_rows(Path(scratch) / run / ROWS_FILE) for run in ("serial", "dask"))
        equal = serial_rows == dask_rows
        for table in sorted(set(serial_rows) | set(dask_rows)):
            if serial_rows.get(table) != dask_rows.get(table):
                first = next((a, b) for a, b in zip(serial_rows.get(table, [None]), dask_rows.get(table, [None]))
                             if a != b)
                print(f"  rows differ in {table}: first serial {first[0]}, --workers 2 {first[1]}")
        figure("serial roll observe --workers 1", f"{serial_wall:.1f} s wall, {serial_cpu:.1f} s processor")
        figure("roll observe --workers 2", f"{dask_wall:.1f} s wall, {dask_cpu:.1f} s processor "
               f"(of which the logs {dask['tasks_seconds']:.1f} s, the rest the cluster's start and stop)")
        figure("rows", f"{dask['rows']} stored, equal to serial's values: {equal}", f"serial {serial['rows']}")
        target("speed-up of --workers 2 (wall)", serial_wall / dask_wall, 1.7, "x", at_least=True)

        logs = dask["logs"]
        own = sum(log["seconds"] - log["store_seconds"] for log in logs) / len(logs)
        store = sum(log["store_seconds"] for log in logs) / len(logs)
        scheduling = max(0.0, dask["tasks_seconds"] * dask["workers"] - sum(log["seconds"] for log in logs)) / len(logs)
        figure("a log's own processing", f"{own:.3f} s", f"serial {serial_wall / count:.3f} s a log, wall")
        figure("Dask's cost per log", f"scheduling and transfer {scheduling * 1000:.1f} ms, store {store * 1000:.1f} ms")
        target("Dask's cost per log, share of its processing", (scheduling + store) / own * 100, 2.0, " %")
        per_worker = 1 / (own + scheduling + store)
        figure("projected throughput of 100 workers", f"{100 * per_worker * 3600:,.0f} logs an hour "
               f"({100 * per_worker * events * 3600 / 1e6:,.0f} M events an hour) — a projection: 100 times one "
               "worker's rate here, if the scheduler, the shared storage and the database keep up")
        bench_writers(Path(scratch), 20_000)
    return 0 if equal else 1


if __name__ == "__main__":
    sys.exit(main())
