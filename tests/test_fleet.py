"""Many logs on Dask distributed (roll_fleet.observe): a real LocalCluster of two worker processes
for the module, a real PostgreSQL server (tests/postgres.py), logs written by roll's own writer.

Serial and distributed runs store the same rows (their values), in SQLite and in PostgreSQL; a
log observed again changes nothing; a worker killed with SIGKILL in the middle of a log loses
and duplicates nothing; a damaged log and a log that is none are reported, the others stored;
an external `dask scheduler` with two `dask worker` processes is used through --scheduler; and
roll learn --database learns from what the workers stored.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import psycopg
import pytest

from roll_exec import Executor
from roll_exec.specs import bundled_spec
from roll_fleet.observe import STARTED_TOPIC, expand_logs, observe_fleet
from roll_learn import DatabaseExperience
from roll_learn.observe import load_specs, observe
from roll_learn.postgres_store import PostgresExperience
from roll_learn.problems import load_models

sys.path.insert(0, str(Path(__file__).parents[1] / "bench"))
from robot_log import write_log  # noqa: E402 - the benchmarks' synthetic robot logs

BIN = Path(sys.executable).parent
SPEC = bundled_spec("navigation_time")  # navigation_time_abstract_exp in navigation.sqlite
TABLE = "navigation_time_abstract_exp"
LOGS = 20


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> list[str]:
    """LOGS small robot logs, each its own run and seed, in run folders as roll run writes them."""
    folder = tmp_path_factory.mktemp("fleet")
    for robot in range(LOGS):
        (folder / f"robot{robot:02d}").mkdir()
        write_log(folder / f"robot{robot:02d}" / "events.mcap", 1500, seed=robot + 1, run=f"robot{robot:02d}")
    return expand_logs([str(folder)])


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=50) as cluster, Client(cluster) as connected:
        yield connected


@pytest.fixture(scope="module")
def serial_rows(logs, tmp_path_factory) -> list:
    """The rows of every log observed one after another in this process: what all must equal."""
    out = tmp_path_factory.mktemp("serial")
    observation = observe([Path(log) for log in logs], [SPEC], [], out)  # the one-process roll observe
    assert not observation.damaged and len(observation.logs) == LOGS
    return sqlite_rows(out / "navigation.sqlite")


def sqlite_rows(path: Path) -> list:
    with DatabaseExperience(path, TABLE) as table:
        return sorted(table.retrieve(), key=lambda e: e.key)


def postgres_rows(url: str) -> list:
    return sorted(PostgresExperience(url, TABLE).retrieve(), key=lambda e: e.key)


def test_logs_on_two_workers_store_the_rows_of_the_serial_run(logs, client, serial_rows, tmp_path):
    observation = observe_fleet(logs, [SPEC], [], tmp_path / "out", client=client)
    assert [result.status for result in observation.results] == ["done"] * LOGS
    assert len(serial_rows) > 2 * LOGS
    assert sqlite_rows(tmp_path / "out" / "navigation.sqlite") == serial_rows
    assert sum(result.rows for result in observation.results) == len(serial_rows)


def test_postgres_holds_the_rows_sqlite_holds_and_a_second_pass_changes_nothing(logs, client, serial_rows,
                                                                                  postgres_url, tmp_path):
    observe_fleet(logs, [SPEC], [], tmp_path / "out", client=client, database=postgres_url)
    assert postgres_rows(postgres_url) == serial_rows
    assert not (tmp_path / "out" / "navigation.sqlite").exists()
    observe_fleet(logs, [SPEC], [], tmp_path / "out", client=client, database=postgres_url)
    with psycopg.connect(postgres_url) as connection:
        count, runs = connection.execute(f"SELECT count(*), count(DISTINCT run) FROM {TABLE}").fetchone()
    assert (count, runs) == (len(serial_rows), LOGS)
    assert postgres_rows(postgres_url) == serial_rows


def test_a_worker_killed_in_the_middle_of_a_log_loses_and_duplicates_nothing(logs, client, serial_rows,
                                                                               postgres_url, tmp_path):
    long_log = tmp_path / "long" / "events.mcap"
    long_log.parent.mkdir()
    write_log(long_log, 150000, seed=99, run="long_day")  # about a second of a quiet worker's time
    everything = [str(long_log), *logs]
    killed: list[int] = []

    def kill_the_worker_of_the_long_log() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            for _, event in client.get_events(STARTED_TOPIC):
                if event["log"] == str(long_log):
                    time.sleep(0.1)  # inside the log, which has only begun
                    os.kill(event["pid"], signal.SIGKILL)
                    killed.append(event["pid"])
                    return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_the_worker_of_the_long_log)
    killer.start()
    try:
        observation = observe_fleet(everything, [SPEC], [], tmp_path / "out", client=client, database=postgres_url)
    finally:
        killer.join()
    assert killed, "the long log never started"
    long_result = observation.results[0]
    assert long_result.status == "retried" and long_result.attempts == 2, long_result
    assert all(result.status in ("done", "retried") for result in observation.results)
    # the long log's rows, as observed in this process
    alone = tmp_path / "alone"
    observe_fleet([str(long_log)], [SPEC], [], alone, workers=1)
    expected = sorted(serial_rows + sqlite_rows(alone / "navigation.sqlite"), key=lambda e: e.key)
    got = postgres_rows(postgres_url)
    bad = [(a, b) for a, b in zip(got, expected) if a != b][:1]
    assert got == expected, (len(got), len(expected), bad)


def test_a_damaged_log_and_a_log_that_is_none_are_reported_and_the_others_stored(logs, client, serial_rows,
                                                                                    tmp_path):
    whole = tmp_path / "whole.mcap"
    write_log(whole, 20000, seed=77, run="damaged_day")  # several chunks: the first ones stay intact
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(whole.read_bytes()[: whole.stat().st_size * 2 // 3])
    not_a_log = tmp_path / "notes.mcap"
    not_a_log.write_text("these are notes, not a log\n")
    everything = [*logs, str(damaged), str(not_a_log)]
    summary = tmp_path / "summary.json"
    result = subprocess.run([str(BIN / "roll"), "observe", *everything, "--spec", str(SPEC), "--out",
                             str(tmp_path / "out"), "--workers", "2", "--summary", str(summary)],
                            capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    by_log = {entry["log"]: entry for entry in json.loads(summary.read_text())["logs"]}
    assert by_log[str(damaged)]["status"] == "damaged"
    assert any("damaged at byte" in line for line in by_log[str(damaged)]["damage"])
    assert by_log[str(not_a_log)]["status"] == "failed" and "not an MCAP" in by_log[str(not_a_log)]["error"]
    assert f"{not_a_log}: failed:" in result.stdout
    assert all(by_log[log]["status"] == "done" for log in logs)
    stored = sqlite_rows(tmp_path / "out" / "navigation.sqlite")
    assert [row for row in stored if row.key[0] != "damaged_day"] == serial_rows
    intact = [row for row in stored if row.key[0] == "damaged_day"]
    assert len(intact) == by_log[str(damaged)]["rows"] > 0


def test_an_external_scheduler_with_two_dask_workers_is_used(logs, serial_rows, tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                  "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = []
    try:
        deadline = time.monotonic() + 120
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        workers = [subprocess.Popen([str(BIN / "dask"), "worker", address, "--nthreads", "1", "--nworkers", "1",
                                     "--host", "127.0.0.1", "--no-dashboard"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
        from distributed import Client

        with Client(address) as waiting:
            waiting.wait_for_workers(2, timeout=120)
        listing = tmp_path / "logs.txt"
        listing.write_text("# the fleet's logs\n" + "\n".join(logs) + "\n")
        result = subprocess.run([str(BIN / "roll"), "observe", f"@{listing}", "--spec", str(SPEC), "--out",
                                 str(tmp_path / "out"), "--scheduler", address],
                                capture_output=True, text=True, timeout=600, check=False)
        assert result.returncode == 0, result.stderr
        assert f"{LOGS} logs: {LOGS} done; {len(serial_rows)} rows stored" in result.stderr
        assert sqlite_rows(tmp_path / "out" / "navigation.sqlite") == serial_rows
    finally:
        for process in [*workers, scheduler]:
            process.terminate()
        for process in [*workers, scheduler]:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_roll_learn_from_the_rows_of_several_workers_and_a_second_executor_loads_the_model(
        logs, client, postgres_url, tmp_path):
    observation = observe_fleet(logs, [SPEC], [], tmp_path / "observed", client=client, database=postgres_url)
    with psycopg.connect(postgres_url) as connection:
        robots = connection.execute(f"SELECT count(DISTINCT run) FROM {TABLE}").fetchone()[0]
    assert robots == LOGS and observation.rows_stored > 20
    store = tmp_path / "fleet-store"
    result = subprocess.run([str(BIN / "roll"), "learn", "go2pose_time_model", "--spec", str(SPEC),
                             "--database", postgres_url, "--store", str(store)],
                            capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr
    learned = re.search(r"learned go2pose_time_model \(.*\) from (\d+) experiences, (\d+) held out", result.stdout)
    assert learned and int(learned[1]) + int(learned[2]) == observation.rows_stored, result.stdout
    load_specs([SPEC])
    robot = Executor()
    loaded = load_models(store / "models", robot, ["go2pose_time_model"])
    assert list(loaded.registered) == ["go2pose_time_model"] and not loaded.refused
    assert robot.models.function("model", "go2pose", "time") is not None


def test_the_postgres_server_going_away_is_named_and_the_logs_not_stored_are_listed(logs, tmp_path, capsys):
    from postgres import PostgresServer

    from roll_fleet.observe import report

    server = PostgresServer().start()
    url = server.create_database("going")
    stopped = []

    def stop_after_the_first(result, done, total) -> None:
        if not stopped:
            server.stop()
            stopped.append(result.log)

    try:
        observation = observe_fleet(logs[:3], [SPEC], [], tmp_path / "out", workers=1, database=url,
                                    progress=stop_after_the_first)
    finally:
        if not stopped:
            server.stop()
    assert [result.status for result in observation.results] == ["done", "failed", "failed"]
    assert observation.not_stored == logs[1:3]
    assert report(observation, "roll observe") == 1
    message = capsys.readouterr().err
    assert f"the PostgreSQL database {url}" in message and f"the logs not stored: {', '.join(logs[1:3])}" in message


def test_a_log_given_as_a_file_url_is_observed_and_named_by_its_url(logs, serial_rows, tmp_path):
    url = Path(logs[1]).as_uri()
    [result] = observe_fleet([url], [SPEC], [], tmp_path / "out", workers=1).results
    assert result.status == "done" and result.run == "robot01"
    rows = sqlite_rows(tmp_path / "out" / "navigation.sqlite")
    assert {row.provenance.source for row in rows} == {url}
    expected = [row for row in serial_rows if row.key[0] == "robot01"]
    assert [replace(row, provenance=None) for row in rows] == [replace(row, provenance=None) for row in expected]
