"""roll observe (and roll-observe, the same code): specs run over recorded logs, the run id a log
records, logs of one run id refused, names a log never shows, and its answers to mistakes.

Prolog is one per process and refuses a name defined in two files: names here are this file's own.
Most tests run the command as a user would, in a process of its own.
"""

from __future__ import annotations

import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from roll_exec import EventLog, Executor, routine, sleep
from roll_exec.mcap_log import McapEventWriter
from roll_learn.observe import main

ROLL = Path(sys.executable).with_name("roll")

SPEC = """\
raw_experience(cli_wait_exp,
    anonymous_automaton([ rpl(routine_execution(wait)),
                          begin([ t = time, pose = fluent(robot_pose), s = local(this, seconds) ]),
                          end([ t = time ]) ]),
    []).

abstract_experience(cli_wait_abstract_exp,
    parent_experience(cli_wait_exp),
    anonymous_automaton([ end([ duration = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(database_experience, [database('waits.sqlite')]) ]).
"""


@routine
async def wait(seconds: float) -> None:
    await sleep(seconds)


def record(log: Path, run: str, waits: tuple[float, ...] = (0.5, 1.0, 0.2)) -> Path:
    """A log of a few waits, as roll writes one: the run id in its metadata."""
    log.parent.mkdir(parents=True, exist_ok=True)
    executor = Executor(tick=0.1, events=EventLog([McapEventWriter(log, run)]))
    executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))

    async def plan() -> None:
        for seconds in waits:
            await wait(seconds)

    try:
        executor.run(plan())
    finally:
        executor.events.close()
    return log


def roll(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROLL), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=120,
                          check=False)


def stored_keys(database: Path) -> list[tuple[str, int]]:
    with sqlite3.connect(database) as connection:
        return sorted(connection.execute('SELECT "run", "task" FROM cli_wait_abstract_exp').fetchall())


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    """One spec file for the module: Prolog refuses a name defined again in another file."""
    path = tmp_path_factory.mktemp("spec") / "wait.pl"
    path.write_text(SPEC)
    return path


@pytest.fixture
def recorded(tmp_path: Path) -> Path:
    return record(tmp_path / "waits.mcap", "waits")


def test_a_spec_written_after_the_recording_finds_its_episodes(recorded, spec, tmp_path, capsys) -> None:
    assert main([str(recorded), "--spec", str(spec), "--experience", "cli_wait_exp", "--out", str(tmp_path / "x")]) == 0
    assert capsys.readouterr().out == (f"{recorded}: cli_wait_exp: 3 episodes kept, 0 discarded; "
                                       "stored 3 cli_wait_abstract_exp\n")
    assert stored_keys(tmp_path / "x" / "waits.sqlite") == [("waits", 2), ("waits", 3), ("waits", 4)]


def test_a_refused_spec_is_reported_with_its_line_and_no_traceback(recorded, tmp_path, capsys) -> None:
    spec = tmp_path / "wait_typo.pl"
    spec.write_text(SPEC.replace("var(t, begin)", "var(start, begin)").replace("cli_wait_", "typo_cli_wait_"))
    assert main([str(recorded), "--spec", str(spec), "--experience", "typo_cli_wait_exp"]) == 2
    error = capsys.readouterr().err
    assert f"{spec}:9: " in error and "does not record start at begin" in error and "Traceback" not in error


def test_a_file_that_is_no_log_and_an_unknown_experience_are_named(recorded, spec, capsys) -> None:
    assert main([str(spec), "--spec", str(spec), "--experience", "cli_wait_exp"]) == 2
    assert capsys.readouterr().err == (f"roll-observe: {spec} is not an MCAP file "
                                       "(it does not start with the MCAP magic bytes)\n")
    assert main([str(recorded), "--spec", str(spec), "--experience", "cli_wait_abstract_exp"]) == 2
    assert ("cli_wait_abstract_exp is an abstract experience: observe its raw experience cli_wait_exp"
            in capsys.readouterr().err)


def test_two_logs_called_events_mcap_into_one_folder_keep_every_row(spec, tmp_path) -> None:
    # as two demo runs leave them: each log in a folder of its own, both named events.mcap
    first = record(tmp_path / "demo-seed7-20260101T100000" / "events.mcap", "demo-seed7-20260101T100000")
    second = record(tmp_path / "demo-seed7-20260101T100500" / "events.mcap", "demo-seed7-20260101T100500",
                    waits=(0.3, 0.4))
    result = roll("observe", first, second, "--spec", spec, "--out", "store", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert stored_keys(tmp_path / "store" / "waits.sqlite") == [
        ("demo-seed7-20260101T100000", 2), ("demo-seed7-20260101T100000", 3), ("demo-seed7-20260101T100000", 4),
        ("demo-seed7-20260101T100500", 2), ("demo-seed7-20260101T100500", 3)]


def test_a_second_log_of_a_run_id_the_folder_holds_is_refused_and_nothing_replaced(spec, tmp_path, capsys) -> None:
    first = record(tmp_path / "a" / "events.mcap", "same-run")
    second = record(tmp_path / "b" / "events.mcap", "same-run", waits=(2.0,))
    together = roll("observe", first, second, "--spec", spec, "--out", "store", cwd=tmp_path)
    assert together.returncode == 2
    assert together.stderr == (f"roll observe: {first} and {second} both record run id 'same-run': observed into "
                               "one folder, the second would replace the rows of the first. Observe them into "
                               "different folders, or one at a time with --run-id\n")
    assert not (tmp_path / "store" / "waits.sqlite").exists()

    # the rest as roll-observe, the same code in this process: quicker
    store = str(tmp_path / "store")
    assert main([str(first), "--spec", str(spec), "--out", store]) == 0
    assert main([str(second), "--spec", str(spec), "--out", store]) == 2
    assert f"roll-observe: {second} records run id 'same-run', and {store} already holds the experiences of run " \
           f"'same-run' from {first.resolve()}: storing them would replace those rows" in capsys.readouterr().err
    assert stored_keys(tmp_path / "store" / "waits.sqlite") == [("same-run", 2), ("same-run", 3), ("same-run", 4)]

    # the same log again replaces its own rows (a changed spec); another id keeps both
    assert main([str(first), "--spec", str(spec), "--out", store]) == 0
    assert main([str(second), "--spec", str(spec), "--out", store, "--run-id", "same-run-b"]) == 0
    assert stored_keys(tmp_path / "store" / "waits.sqlite") == [
        ("same-run", 2), ("same-run", 3), ("same-run", 4), ("same-run-b", 2)]


def test_a_refused_experience_class_claims_no_run_so_the_real_log_is_taken_after(spec, tmp_path, capsys) -> None:
    log = record(tmp_path / "a" / "events.mcap", "claimed-run", waits=(2.0,))
    copy = tmp_path / "copy.mcap"
    copy.write_bytes(log.read_bytes())
    no_dir = tmp_path / "no_dir.pl"
    no_dir.write_text(SPEC.replace("cli_wait_", "no_dir_wait_").replace("'waits.sqlite'", "'sub/waits.sqlite'"))
    self_db = tmp_path / "self_db.pl"  # the database would be the log itself
    self_db.write_text(SPEC.replace("cli_wait_", "self_db_wait_").replace("'waits.sqlite'", "'events.mcap'"))
    store = tmp_path / "store"

    assert main([str(copy), "--spec", str(no_dir), "--out", str(store)]) == 2
    assert f"directory {store / 'sub'} does not exist" in capsys.readouterr().err
    assert not store.exists()  # made for the refused observation, and taken away again
    assert main([str(copy), "--spec", str(self_db), "--out", str(log.parent)]) == 2
    assert "database('events.mcap') names events.mcap, the run's MCAP log, which roll keeps in the output folder " \
           "itself" in capsys.readouterr().err  # refused with the spec, before any class is opened
    assert sorted(path.name for path in log.parent.iterdir()) == ["events.mcap"]  # no runs.json

    assert main([str(log), "--spec", str(spec), "--out", str(store)]) == 0
    assert main([str(log), "--spec", str(spec), "--out", str(log.parent)]) == 0
    assert capsys.readouterr().out == 2 * (f"{log}: cli_wait_exp: 1 episode kept, 0 discarded; "
                                           "stored 1 cli_wait_abstract_exp\n")
    assert stored_keys(store / "waits.sqlite") == stored_keys(log.parent / "waits.sqlite") == [("claimed-run", 2)]


def test_a_log_cut_before_its_first_chunk_ends_is_reported_damaged_once(recorded, spec, tmp_path) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(recorded.read_bytes()[:1000])  # inside the first chunk: found as the log is opened
    for command in (["observe", cut, "--spec", spec, "--out", "store"], ["episodes", cut, "--spec", spec]):
        result = roll(*command, cwd=tmp_path)
        assert result.returncode == 1, result.stderr
        damage = [line for line in result.stderr.splitlines() if "is damaged at byte" in line]
        assert len(damage) == 1 and "cut short by the end of the file at byte 1000" in damage[0], result.stderr


def test_names_the_log_never_shows_are_warnings_with_the_nearest_it_does(tmp_path, capsys) -> None:
    log = record(tmp_path / "events.mcap", "typos")
    spec = tmp_path / "typos.pl"
    spec.write_text("raw_experience(typo_exp,\n"
                    "    anonymous_automaton([ rpl(routine_execution(wiat)),\n"
                    "        begin([ p = fluent(robot_pos), s = local(this, secnds) ]) ]), []).\n")
    # as roll-observe, in this process
    assert main([str(log), "--spec", str(spec), "--out", str(tmp_path / "store")]) == 0
    result = capsys.readouterr()
    assert result.out == f"{log}: typo_exp: 0 episodes kept, 0 discarded; stored nothing\n"
    assert result.err.splitlines() == [
        f"roll-observe: warning: {spec}:2: typo_exp: routine_execution(wiat): no routine wiat occurs in {log} "
        "(its routines: wait); did you mean wait?",
        f"roll-observe: warning: {spec}:3: typo_exp: fluent(robot_pos): no fluent robot_pos occurs in {log} "
        "(its fluents: robot_pose); did you mean robot_pose?",
        f"roll-observe: warning: {spec}:3: typo_exp: local(this, secnds): no local variable secnds occurs in "
        f"{log} (its local variables: seconds); did you mean seconds?"]


def test_when_every_abstraction_fails_nothing_is_stored_and_the_exit_status_says_so(tmp_path) -> None:
    log = record(tmp_path / "events.mcap", "zero")
    spec = tmp_path / "zero.pl"
    spec.write_text(SPEC.replace("cli_wait_", "zero_wait_")
                    .replace("var(t, end) - var(t, begin)", "1 / (var(t, begin) - var(t, begin))"))
    result = roll("observe", log, "--spec", spec, "--out", "store", cwd=tmp_path)
    assert result.returncode == 1
    assert result.stdout == (f"{log}: zero_wait_exp: 3 episodes kept, 0 discarded; stored 0 zero_wait_abstract_exp; "
                             "3 left out by a failed abstraction\n")
    assert result.stderr.splitlines()[-1].startswith(
        "roll observe: nothing was stored in store: every abstraction failed (3 episodes; the first, task 2 of "
        "zero_wait_abstract_exp: ")
    assert "a division by zero" in result.stderr and "Traceback" not in result.stderr
