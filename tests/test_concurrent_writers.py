"""Observers in processes of their own, started together on one output folder: the folder's
list of runs (runs.json) and the experience files each rewrites are read and written under a
lock, so a second log of a run id is refused and two runs both keep their entry and their rows.

Each try starts two `roll_learn.observe.observe` processes that load their spec, then wait at
a barrier (a file the test makes once both are ready), so their claims meet within a
millisecond or so rather than seconds of start-up apart.
"""

from __future__ import annotations

import csv
import json
import shutil
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from roll_exec import EventLog, Executor, routine, sleep
from roll_exec.mcap_log import McapEventWriter

SPEC = """\
raw_experience(lock_wait_exp,
    anonymous_automaton([ rpl(routine_execution(lock_wait)), begin([ t = time ]), end([ t = time ]) ]),
    []).

abstract_experience(lock_wait_db_exp,
    parent_experience(lock_wait_exp),
    anonymous_automaton([ end([ duration = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(database_experience, [database('waits.sqlite')]) ]).

abstract_experience(lock_wait_csv_exp,
    parent_experience(lock_wait_exp),
    anonymous_automaton([ end([ duration = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(csv_experience, [file('waits.csv')]) ]).
"""

OBSERVER = """\
import sys, time
from pathlib import Path
from roll_learn.observe import RunCollision, load_specs, observe
log, spec, out, ready, go = map(Path, sys.argv[1:])
load_specs([spec])  # Prolog started and the spec read before the barrier
ready.touch()
while not go.exists():
    time.sleep(0.0002)
try:
    observe([log], [spec], [], out)
except RunCollision:
    print("refused")
else:
    print("stored")
"""

TRIES = 3
WAITS = (0.5, 1.0, 0.2)


@routine
async def lock_wait(seconds: float) -> None:
    await sleep(seconds)


def record(log: Path, run: str) -> Path:
    executor = Executor(tick=0.1, events=EventLog([McapEventWriter(log, run)]))

    async def plan() -> None:
        for seconds in WAITS:
            await lock_wait(seconds)

    try:
        executor.run(plan())
    finally:
        executor.events.close()
    return log


def observe_together(logs: list[Path], spec: Path, out: Path) -> list[str]:
    """Observes each log into `out` in a process of its own, released at once; what each said."""
    gate = out.parent / f"{out.name}-gate"
    gate.mkdir()
    processes = [subprocess.Popen([sys.executable, "-c", OBSERVER, str(log), str(spec), str(out),
                                   str(gate / f"ready{number}"), str(gate / "go")],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for number, log in enumerate(logs)]
    deadline = time.monotonic() + 120
    while not all((gate / f"ready{number}").exists() for number in range(len(logs))):
        assert time.monotonic() < deadline and all(p.poll() is None for p in processes), \
            [p.communicate() for p in processes if p.poll() is not None]
        time.sleep(0.01)
    (gate / "go").touch()
    said = []
    for process in processes:
        stdout, stderr = process.communicate(timeout=120)
        assert process.returncode == 0, stderr
        said.append(stdout.strip())
    return said


def database_runs(database: Path) -> list[tuple[str, int]]:
    with sqlite3.connect(database) as connection:
        return sorted(connection.execute("SELECT run, task FROM lock_wait_db_exp").fetchall())


def csv_runs(file: Path) -> list[tuple[str, int]]:
    with open(file, newline="", encoding="utf-8") as stream:
        return sorted((row["run"], int(row["task"])) for row in csv.DictReader(stream))


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "lock_wait.pl"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("logs")
    return {run: record(folder / f"{run}.mcap", run) for run in ("run-a", "run-b")}


@pytest.mark.parametrize("attempt", range(TRIES))
def test_of_two_copies_of_one_log_observed_at_once_exactly_one_is_refused(spec, recorded, tmp_path, attempt):
    copies = [tmp_path / "first.mcap", tmp_path / "second.mcap"]
    for copy in copies:
        shutil.copyfile(recorded["run-a"], copy)
    out = tmp_path / "out"
    said = observe_together(copies, spec, out)
    assert sorted(said) == ["refused", "stored"]
    stored_from = copies[said.index("stored")]
    assert json.loads((out / "runs.json").read_text()) == {"run-a": str(stored_from.resolve())}
    tasks = database_runs(out / "waits.sqlite")
    assert len(tasks) == len(WAITS) and {run for run, _ in tasks} == {"run-a"}


@pytest.mark.parametrize("attempt", range(TRIES))
def test_two_runs_observed_at_once_both_keep_their_entry_and_their_rows(spec, recorded, tmp_path, attempt):
    out = tmp_path / "out"
    assert observe_together([recorded["run-a"], recorded["run-b"]], spec, out) == ["stored", "stored"]
    assert json.loads((out / "runs.json").read_text()) == {run: str(log.resolve()) for run, log in recorded.items()}
    for stored in (database_runs(out / "waits.sqlite"), csv_runs(out / "waits.csv")):
        assert [run for run, _ in stored] == ["run-a"] * len(WAITS) + ["run-b"] * len(WAITS)
