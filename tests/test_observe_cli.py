"""roll-observe: specs run over recorded logs, and its answers to mistakes.

Prolog is one per process and refuses a name defined in two files: names here are this file's own.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from roll_exec import EventLog, Executor, routine, sleep
from roll_exec.mcap_log import McapEventWriter
from roll_learn.observe import main

SPEC = """\
raw_experience(cli_wait_exp,
    anonymous_automaton([ rpl(routine_execution(wait)),
                          begin([ t = time ]), end([ t = time ]) ]),
    []).

abstract_experience(cli_wait_abstract_exp,
    parent_experience(cli_wait_exp),
    anonymous_automaton([ end([ duration = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(database_experience, [database('waits.sqlite')]) ]).
"""


@routine
async def wait(seconds: float) -> None:
    await sleep(seconds)


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    """One spec file for the module: Prolog refuses a name defined again in another file."""
    path = tmp_path_factory.mktemp("spec") / "wait.pl"
    path.write_text(SPEC)
    return path


@pytest.fixture
def recorded(tmp_path: Path) -> Path:
    log = tmp_path / "waits.mcap"
    executor = Executor(tick=0.1, events=EventLog([McapEventWriter(log, "waits")]))

    async def plan() -> None:
        for seconds in (0.5, 1.0, 0.2):
            await wait(seconds)

    try:
        executor.run(plan())
    finally:
        executor.events.close()
    return log


def test_a_spec_written_after_the_recording_finds_its_episodes(recorded, spec, tmp_path, capsys) -> None:
    assert main([str(recorded), "--spec", str(spec), "--experience", "cli_wait_exp", "--out", str(tmp_path / "x")]) == 0
    assert capsys.readouterr().out == (f"{recorded}: cli_wait_exp: 3 episodes kept, 0 discarded; "
                                       "stored 3 cli_wait_abstract_exp\n")
    assert (tmp_path / "x" / "waits.sqlite").stat().st_size > 0


def test_a_refused_spec_is_reported_with_its_line_and_no_traceback(recorded, tmp_path, capsys) -> None:
    spec = tmp_path / "wait_typo.pl"
    spec.write_text(SPEC.replace("var(t, begin)", "var(start, begin)").replace("cli_wait_", "typo_cli_wait_"))
    assert main([str(recorded), "--spec", str(spec), "--experience", "typo_cli_wait_exp"]) == 2
    error = capsys.readouterr().err
    assert f"{spec}:8: " in error and "does not record start at begin" in error and "Traceback" not in error


def test_a_file_that_is_no_log_and_an_unknown_experience_are_named(recorded, spec, capsys) -> None:
    assert main([str(spec), "--spec", str(spec), "--experience", "cli_wait_exp"]) == 2
    assert capsys.readouterr().err == (f"roll-observe: {spec} is not an MCAP file "
                                       "(it does not start with the MCAP magic bytes)\n")
    assert main([str(recorded), "--spec", str(spec), "--experience", "cli_wait_abstract_exp"]) == 2
    assert "observe one of: cli_wait_exp" in capsys.readouterr().err
