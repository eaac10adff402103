"""Every command that reads a log reads it once: `roll observe`, `roll episodes`, `roll report`
and `roll query` each pass over a log's events one time, however many things they find in it
(episodes, the names it shows for the warnings of names it never shows, the paths of a picture).

The passes are counted at the reader: each call of McapEventReader.batches() is a pass over the
file's records. Opening a log to read its run id reads its summary and first records, not a pass.
Prolog is one per process and refuses a name defined in two files: names here are this file's own.
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import pytest
from typer.testing import CliRunner

from roll_cli.main import app
from roll_exec import EventLog, Executor, routine, sleep
from roll_exec.mcap_log import McapEventReader, McapEventWriter
from roll_learn.observe import main as roll_observe

SPEC = """\
raw_experience(once_wait_exp,
    anonymous_automaton([ rpl(routine_execution(once_wait)),
                          begin([ t = time, pose = fluent(robot_pose), s = local(this, seconds) ]),
                          end([ t = time ]) ]),
    []).

abstract_experience(once_wait_abstract_exp,
    parent_experience(once_wait_exp),
    anonymous_automaton([ end([ duration = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(database_experience, [database('once_waits.sqlite')]) ]).

raw_experience(once_typo_exp,
    anonymous_automaton([ rpl(routine_execution(once_wiat)), begin([ p = fluent(robot_pos) ]) ]),
    []).
"""


@routine
async def once_wait(seconds: float) -> None:
    await sleep(seconds)


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "once.pl"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    """A log of three waits with a pose fluent, as `roll run` writes one (no episodes channel)."""
    path = tmp_path_factory.mktemp("run") / "events.mcap"
    executor = Executor(tick=0.1, events=EventLog([McapEventWriter(path, "once")]))
    executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))

    async def plan() -> None:
        for seconds in (0.5, 1.0, 0.2):
            await once_wait(seconds)

    try:
        executor.run(plan())
    finally:
        executor.events.close()
    return path


@pytest.fixture
def passes(monkeypatch) -> Counter[Path]:
    """How many times each log's events are read from its file."""
    counted: Counter[Path] = Counter()
    batches = McapEventReader.batches

    def counting(reader: McapEventReader):
        counted[reader.path.resolve()] += 1
        return batches(reader)

    monkeypatch.setattr(McapEventReader, "batches", counting)
    return counted


def roll(*args: object) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, [str(a) for a in args], terminal_width=200)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result.exit_code, result.stdout, result.stderr


def test_roll_observe_reads_the_log_once_and_still_warns_of_names_it_never_shows(log, spec, tmp_path, passes,
                                                                                 capsys) -> None:
    assert roll_observe([str(log), "--spec", str(spec), "--out", str(tmp_path / "store")]) == 0
    result = capsys.readouterr()
    assert f"{log}: once_wait_exp: 3 episodes kept, 0 discarded; stored 3 once_wait_abstract_exp" in result.out
    # the warnings need every name the log shows: gathered as it was observed
    assert (f"once_typo_exp: routine_execution(once_wiat): no routine once_wiat occurs in {log} "
            "(its routines: once_wait); did you mean once_wait?") in result.err
    assert (f"once_typo_exp: fluent(robot_pos): no fluent robot_pos occurs in {log} "
            "(its fluents: robot_pose); did you mean robot_pose?") in result.err
    assert "no local variable" not in result.err and "no routine once_wait " not in result.err
    assert passes == {log.resolve(): 1}


def test_roll_episodes_reads_the_log_once(log, spec, passes) -> None:
    status, out, err = roll("episodes", log, "--spec", spec, "--experience", "once_wait_abstract_exp",
                            "--format", "csv")
    assert status == 0, err
    assert len(out.splitlines()) == 1 + 3  # the header and a row for each wait
    assert passes == {log.resolve(): 1}


def test_roll_query_reads_the_log_once(log, spec, passes, capfd) -> None:
    status, _, err = roll("query", log, "episode(once_wait_exp, E), episode_duration(E, D)", "--spec", spec)
    assert status == 0, err
    assert len(capfd.readouterr().out.splitlines()) == 3  # Prolog writes the answers to the process's stdout
    assert passes == {log.resolve(): 1}


def test_roll_report_observes_a_log_without_episodes_from_the_events_it_read_for_the_paths(log, spec, passes,
                                                                                           tmp_path) -> None:
    from roll_learn.report import TIMELINE, write_report

    report = write_report(log.parent, tmp_path / "report", specs=[spec], experiences=["once_wait_exp"],
                          path_routine="once_wait", kitchen=False)
    assert TIMELINE in [drawn.name for drawn in report.drawn], report.skipped
    assert passes == {log.resolve(): 1}
    assert not os.path.exists(log.parent / "once_waits.sqlite")  # the run folder is left as it was


def test_observing_a_log_runs_the_collector_less_often_and_leaves_its_settings_as_they_were(log, spec,
                                                                                          tmp_path) -> None:
    import gc

    from roll_exec.specs import load_spec
    from roll_learn.acquisition import ExperienceStore, observe_log

    load_spec(spec)
    before = gc.get_threshold()
    seen: list[tuple[int, int, int]] = []

    class Sink:  # told of each collection's episodes, while the pass goes on
        def write_episodes(self, episodes: list) -> None:
            seen.append(gc.get_threshold())

    observe_log(log, ["once_wait_exp"], ExperienceStore(tmp_path), run="collector", episode_sinks=[Sink()])
    assert seen and all(threshold[0] >= 20_000 for threshold in seen)
    assert gc.get_threshold() == before
