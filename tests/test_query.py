"""`roll query` and `roll shell`, run as a user runs them: a subprocess over real MCAP logs.

The expected answers come from the logs themselves, read back by McapEventReader, never from
Prolog: the episodes, their goals and durations the question prints must be the log's tasks.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from roll_exec import EventLog, Executor, routine, sleep
from roll_exec.mcap_log import McapEventReader, McapEventWriter

ROOT = Path(__file__).resolve().parents[1]
ROLL = str(Path(sys.executable).with_name("roll"))

SPEC = """\
raw_experience(q_wait_exp,
    anonymous_automaton([ rpl(routine_execution(wait)),
                          begin([ t = time, seconds = arg(this, seconds) ]), end([ t = time ]) ]),
    []).
"""

def readme_question() -> str:
    """The README's `roll query` command, its continuation lines joined."""
    from test_readme import readme_blocks

    commands = next(text for kind, text in readme_blocks() if kind == "sh").replace("\\\n", " ")
    return next(line for line in commands.splitlines() if line.startswith(".venv/bin/roll query "))


def readme_python_question() -> str:
    """The README's Python block that asks Prolog about the episodes of a log."""
    from test_readme import readme_blocks

    return next(text for kind, text in readme_blocks() if kind == "python" and "load_question_api" in text)


def roll(*args: str, stdin: str | None = None, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([ROLL, *args], input=stdin, capture_output=True, text=True, cwd=cwd, timeout=120,
                          check=False)


@routine
async def wait(seconds: float) -> None:
    await sleep(seconds)


@pytest.fixture(scope="module")
def waits(tmp_path_factory) -> tuple[Path, Path]:
    """A log of three waits, run by the executor, and the spec of their episodes."""
    folder = tmp_path_factory.mktemp("waits")
    log = folder / "waits.mcap"
    executor = Executor(tick=0.1, events=EventLog([McapEventWriter(log, "waits")]))

    async def plan() -> None:
        for seconds in (0.5, 1.0, 0.2):
            await wait(seconds)

    try:
        executor.run(plan())
    finally:
        executor.events.close()
    spec = folder / "wait.pl"
    spec.write_text(SPEC)
    return log, spec


def recorded_waits(log: Path) -> list[tuple[int, float, float]]:
    """(task, seconds argument, duration) of every wait task, from the log itself."""
    begins, ends = {}, {}
    with McapEventReader(log) as reader:
        for chunk in reader.batches():
            for event in chunk:
                if event[0] == "task_begin" and event[5] == "wait":
                    begins[event[2]] = (event[1], dict(event[6])["seconds"])
                elif event[0] == "task_end":
                    ends[event[2]] = event[1]
    return [(task, seconds, ends[task] - t) for task, (t, seconds) in sorted(begins.items())]


SOLUTION = re.compile(r"^E = episode\(waits, q_wait_exp, (\d+)\), S = ([\d.]+), D = ([\d.]+)$")


def test_every_solution_is_printed_one_a_line(waits) -> None:
    log, spec = waits
    result = roll("query", str(log), "--spec", str(spec),
                  "episode(q_wait_exp, E), episode_value(E, begin, seconds, S), episode_duration(E, D)")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    found = [(int(m[1]), float(m[2]), float(m[3])) for m in map(SOLUTION.match, lines) if m]
    assert len(found) == len(lines) == 3
    expected = recorded_waits(log)
    assert [(task, seconds) for task, seconds, _ in found] == [(task, seconds) for task, seconds, _ in expected]
    assert [d for _, _, d in found] == pytest.approx([d for _, _, d in expected])
    assert [seconds for _, seconds, _ in found] == [0.5, 1.0, 0.2]


def test_json_over_two_logs_of_one_run_id(waits, tmp_path) -> None:
    log, spec = waits
    again = tmp_path / "again.mcap"
    shutil.copy(log, again)
    result = roll("query", str(log), str(again), "--spec", str(spec), "--format", "json",
                  "episode(q_wait_exp, E), episode_run(E, Run), episode_begin(E, T)")
    assert result.returncode == 0, result.stderr
    answers = json.loads(result.stdout)
    assert [list(answer) for answer in answers] == [["E", "Run", "T"]] * 6
    assert [answer["Run"] for answer in answers] == ["waits"] * 3 + ["waits-2"] * 3
    assert answers[0]["E"] == {"functor": "episode", "args": ["waits", "q_wait_exp", recorded_waits(log)[0][0]]}
    assert f"{again} records run id 'waits', as an earlier log does: its events are run 'waits-2'" in result.stderr


def test_no_solution_is_exit_status_1(waits) -> None:
    log, spec = waits
    result = roll("query", str(log), "--spec", str(spec), "episode(q_wait_exp, E), episode_duration(E, D), D > 5")
    assert (result.returncode, result.stdout) == (1, "")
    assert result.stderr == "roll query: no solution\n"


@pytest.mark.parametrize("goal, reaches", [("shell(ls)", "shell/2 (through shell/1)"),
                                           ("open(f, write, S), close(S)", "open/3")])
def test_a_goal_that_reaches_outside_is_refused_unrun(waits, tmp_path, goal, reaches) -> None:
    log, spec = waits
    result = roll("query", str(log), "--spec", str(spec), goal, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stdout == ""
    assert f"roll query: the goal is refused: it could call {reaches}, which is not a pure read" in result.stderr
    assert f"goal: {goal}" in result.stderr and "Traceback" not in result.stderr
    assert list(tmp_path.iterdir()) == []  # open/3 made no file


def test_a_quote_left_open_is_said_where_it_opens(waits) -> None:
    """The reader names the start of the goal; the message names the quote, past quotes closed."""
    log, spec = waits
    goal = "episode(q_wait_exp, E), A = 'it''s', B = \"a\\\"b\", C = 'abc"
    result = roll("query", str(log), "--spec", str(spec), goal)
    assert result.returncode == 2 and result.stdout == ""
    opened = goal.rindex("'") + 1
    assert result.stderr.startswith(f"roll query: syntax error: end of file in quoted atom, at character {opened} "
                                    f"of the goal, after: {goal[:opened - 1]}")


@pytest.mark.parametrize(("goal", "said"), [
    ("episode(q_wait_exp, E), episode_durration(E, D)",
     "roll query: unknown predicate episode_durration/2 (did you mean episode_duration/2?): "),
    ("episode(q_wait_ex, E)",
     "roll query: the goal raised an error: no experience q_wait_ex in the specs loaded (did you mean q_wait_exp?): "
     "they define q_wait_exp\n"),
])
def test_a_misspelt_name_in_a_goal_is_said_with_the_nearest_one(waits, goal, said) -> None:
    log, spec = waits
    result = roll("query", str(log), "--spec", str(spec), goal)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.startswith(said), result.stderr
    assert "Traceback" not in result.stderr


def test_a_syntax_error_says_where_without_traceback(waits) -> None:
    log, spec = waits
    result = roll("query", str(log), "--spec", str(spec), "episode(q_wait_exp, E), episode_begin(E T)")
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.startswith("roll query: syntax error: operator expected, at character 40 of the goal, "
                                    "after: episode(q_wait_exp, E), episode_begin(E")
    assert "Traceback" not in result.stderr


def test_a_goal_that_raises_is_reported_after_the_solutions_before(waits) -> None:
    log, spec = waits
    result = roll("query", str(log), "--spec", str(spec),
                  "episode(q_wait_exp, E), episode_value(E, begin, seconds, S), X is 1 / (S - 1.0)")
    assert result.returncode == 2
    assert len(result.stdout.splitlines()) == 1  # 0.5 gives a solution, 1.0 divides by zero
    assert result.stderr.startswith("roll query: after 1 solution: the goal raised an error: ")
    assert "zero_divisor" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_shell_answers_and_refuses_under_the_sandbox(waits, tmp_path) -> None:
    log, spec = waits
    typed = ("aggregate_all(count, episode(q_wait_exp, _), N).\n"
             "open(f, write, S).\n"
             "episode(q_wait_exp, E), episode_value(E, begin, seconds, 1.0).\n")
    result = roll("shell", str(log), "--spec", str(spec), stdin=typed, cwd=tmp_path)
    assert result.returncode == 2, result.stderr  # a goal was refused
    task = recorded_waits(log)[1][0]
    assert result.stdout.splitlines() == [
        "?- aggregate_all(count, episode(q_wait_exp, _), N).", "N = 3",
        "?- open(f, write, S).",
        "?- episode(q_wait_exp, E), episode_value(E, begin, seconds, 1.0).", f"E = episode(waits, q_wait_exp, {task})"]
    assert result.stderr.startswith("roll shell: the goal is refused: it could call open/3")
    assert list(tmp_path.iterdir()) == [] and "Traceback" not in result.stderr


def test_a_script_of_goals_gets_every_solution_of_each_goal_in_turn(waits, tmp_path) -> None:
    # the toplevel asks "more?" after a solution and reads the answer from the input: on a pipe it
    # took the next goal's characters for answers, and the goals after a first one with several
    # solutions were lost
    log, spec = waits
    typed = ("episode(q_wait_exp, E), episode_value(E, begin, seconds, S).\n"
             "episode_counts(Run, q_wait_exp, K, _D). % a comment\n"
             "episode(q_wait_exp, episode(_, _, 0)).\n"
             "halt.\n"
             "run(R).\n")
    result = roll("shell", str(log), "--spec", str(spec), stdin=typed, cwd=tmp_path)
    assert (result.returncode, result.stderr) == (0, "")
    tasks = [task for task, _, _ in recorded_waits(log)]
    assert result.stdout.splitlines() == [
        "?- episode(q_wait_exp, E), episode_value(E, begin, seconds, S).",
        *(f"E = episode(waits, q_wait_exp, {task}), S = {seconds}" for task, seconds in zip(tasks, (0.5, 1.0, 0.2))),
        "?- episode_counts(Run, q_wait_exp, K, _D).", "Run = waits, K = 3",
        "?- episode(q_wait_exp, episode(_, _, 0)).", "false."]


def test_a_reader_that_stops_reading_ends_the_answers_without_a_traceback(waits) -> None:
    log, spec = waits
    with subprocess.Popen([ROLL, "query", str(log), "--spec", str(spec), "between(1, 1000000, X)"],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as process:
        assert process.stdout.readline() == "X = 1\n"
        process.stdout.close()  # as `| head -1` does
        stderr = process.stderr.read()
        assert process.wait(timeout=120) == 0
    assert stderr == ""


@pytest.fixture(scope="module")
def navigation_log(tmp_path_factory) -> Path:
    """Three navigations of the robot in the simulated kitchen, logged to MCAP."""
    from roll_sim.plans import navigate
    from roll_sim.robot import Robot
    from roll_sim.world import PLACES, KitchenWorld

    log = tmp_path_factory.mktemp("kitchen") / "events.mcap"
    world = KitchenWorld(seed=3)
    executor = Executor(tick=world.time_step, step=world.step, events=EventLog([McapEventWriter(log, "kitchen")]))
    robot = Robot(world, executor)

    async def errands() -> None:
        for place in ("counter", "table_north", "dishwasher"):
            await navigate(robot, PLACES[place])

    try:
        executor.run(errands())
    finally:
        executor.events.close()
        world.close()
    return log


def recorded_navigations(log: Path) -> list[tuple[int, tuple, float]]:
    """(task, goal pose, duration) of every go2pose that succeeded, from the log itself."""
    begins, ends = {}, {}
    with McapEventReader(log) as reader:
        for chunk in reader.batches():
            for event in chunk:
                if event[0] == "task_begin" and event[5] == "go2pose":
                    begins[event[2]] = (event[1], dict(event[6])["goal"])
                elif event[0] == "task_end" and event[3] == "succeeded":
                    ends[event[2]] = event[1]
    return [(task, goal, ends[task] - t) for task, (t, goal) in sorted(begins.items()) if task in ends]


def test_the_readme_question_runs_as_written(navigation_log) -> None:
    command = readme_question().replace("runs/*/events.mcap", str(navigation_log))
    result = subprocess.run(shlex.split(command), capture_output=True, text=True, cwd=ROOT, timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    pattern = re.compile(r"^E = episode\(kitchen, navigation_time_exp, (\d+)\), Goal = pose\(([^)]*)\), D = (\S+)$")
    found = [pattern.match(line) for line in result.stdout.splitlines()]
    assert found and all(found)
    expected = recorded_navigations(navigation_log)
    assert [int(m[1]) for m in found] == [task for task, _, _ in expected]
    assert [tuple(map(float, m[2].split(", "))) for m in found] == [goal[1:] for _, goal, _ in expected]
    assert [float(m[3]) for m in found] == pytest.approx([d for _, _, d in expected])


def test_the_readme_python_question_runs_as_written(navigation_log, tmp_path) -> None:
    shutil.copy(navigation_log, tmp_path / "run1.mcap")  # the log the README's Python run wrote
    (tmp_path / "specs").symlink_to(ROOT / "specs")
    result = subprocess.run([sys.executable, "-c", readme_python_question()], capture_output=True, text=True, cwd=tmp_path,
                            timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    printed = [line.split() for line in result.stdout.splitlines()]
    expected = recorded_navigations(navigation_log)
    assert [int(task) for task, _ in printed] == [task for task, _, _ in expected]
    assert [float(d) for _, d in printed] == pytest.approx([d for _, _, d in expected])


def prolog_api_examples() -> str:
    """The block of example questions of docs/prolog-api.md, `?- ` prompts taken off."""
    text = (ROOT / "docs" / "prolog-api.md").read_text()
    block = text.split("```prolog\n", 1)[1].split("```", 1)[0]
    return re.sub(r"^\?- ", "", block, flags=re.MULTILINE)


def test_the_example_questions_of_the_prolog_api_run_as_written(navigation_log, tmp_path) -> None:
    examples = prolog_api_examples()
    result = roll("shell", str(navigation_log), "--spec", str(ROOT / "specs" / "navigation_time.pl"),
                  "--spec", str(ROOT / "specs" / "arm_choice.pl"), stdin=examples, cwd=tmp_path)
    assert (result.returncode, result.stderr) == (0, "")  # none refused, none raised
    asked = [line for line in result.stdout.splitlines() if line.startswith("?- ")]
    assert len(asked) == examples.count(".\n") == 7
    tasks = [task for task, _, _ in recorded_navigations(navigation_log)]
    # tasks that ran during an episode: each navigation's own go2pose task first of all
    for task in tasks:
        assert f"E = episode(kitchen, navigation_time_exp, {task}), T = task(kitchen, {task}), Name = go2pose" \
            in result.stdout
    assert f"Run = kitchen, Kept = {len(tasks)}, Discarded = 0" in result.stdout


def test_the_shell_at_a_terminal_is_the_toplevel_with_its_usual_prompt(waits, tmp_path) -> None:
    import os
    import pty

    log, spec = waits
    master, slave = pty.openpty()
    with subprocess.Popen([ROLL, "shell", str(log), "--spec", str(spec)], stdin=slave, stdout=slave, stderr=slave,
                          cwd=tmp_path) as process:
        os.close(slave)
        os.write(master, b"run(R).\nhalt.\n")  # typed ahead: the terminal keeps it until the toplevel reads
        shown = b""
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the shell ended: the terminal's other side is closed
                break
            if not chunk:
                break
            shown += chunk
        assert process.wait(timeout=120) == 0
    os.close(master)
    text = shown.decode()
    assert "R = waits." in text
    assert "1 ?- " in text and "roll_question" not in text  # not the name of the module goals run in
