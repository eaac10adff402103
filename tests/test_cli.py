"""The `roll` command as a user runs it: a plan in the kitchen, its log observed again, its
episodes shown, a model learned and listed, specs checked, and every mistake one message.

One round of table setting (about 100 s simulated, a few seconds of wall time) is run once for
the module; the commands after it work on its folder.
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.writer import Writer
from typer.testing import CliRunner

from roll_cli.main import app
from roll_cli.run import new_run_folder
from roll_exec.mcap_log import McapEventReader
from roll_exec.values import from_cell

ROLL = Path(sys.executable).with_name("roll")
NAVIGATION = Path(__file__).resolve().parents[1] / "specs" / "navigation_time.pl"


def roll(*args: object, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROLL), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300,
                          check=False, env={**os.environ, **(env or {})})


def in_process(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    """The same command as the same app, called in this process: a second call of a command
    that a test has already run in a process of its own need not pay seconds of imports again."""
    previous = Path.cwd()
    try:
        os.chdir(cwd)
        result = CliRunner().invoke(app, [str(a) for a in args], terminal_width=200)
    finally:
        os.chdir(previous)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return subprocess.CompletedProcess(args, result.exit_code, result.stdout, result.stderr)


def navigation_keys(database: Path) -> list[tuple[str, int]]:
    with sqlite3.connect(database) as connection:
        return sorted(connection.execute('SELECT "run", "task" FROM navigation_time_abstract_exp').fetchall())


@pytest.fixture(scope="module")
def kitchen_run(tmp_path_factory) -> tuple[Path, dict, subprocess.CompletedProcess[str]]:
    """`roll run` of one round of table setting: (its folder, its summary, the process)."""
    cwd = tmp_path_factory.mktemp("kitchen")
    # as on a terminal, where the run shows its progress (rich reads TTY_COMPATIBLE)
    result = roll("run", "table-setting", "--seed", 3, "--rounds", 1, "--out", "runs", cwd=cwd,
                  env={"TTY_COMPATIBLE": "1"})
    assert result.returncode == 0, result.stderr
    (folder,) = (cwd / "runs").iterdir()
    return folder, json.loads((folder / "summary.json").read_text()), result


def test_roll_run_writes_the_log_the_experiences_and_a_summary(kitchen_run) -> None:
    folder, summary, result = kitchen_run
    assert folder.name == summary["run"] and summary["run"].startswith("table-setting-seed3-")
    assert (summary["plan"], summary["seed"], summary["rounds"], summary["outcome"]) == ("table-setting", 3, 1,
                                                                                         "succeeded")
    assert 60 < summary["simulated_seconds"] < 200 and 0 < summary["wall_seconds"] < summary["simulated_seconds"]
    navigation = summary["experiences"]["navigation_time_exp"]
    kept = navigation["episodes_kept"]
    assert kept >= 5 and navigation["rows_stored"] == {"navigation_time_abstract_exp": kept}
    assert navigation["failures"] == []
    # the log records the run id; the database holds a row per kept episode, keyed by it
    with McapEventReader(folder / "events.mcap") as log:
        assert log.run == summary["run"]
        go2pose = [e for batch in log.batches() for e in batch if e[0] == "task_begin" and e[5] == "go2pose"]
    assert len(go2pose) == kept
    assert navigation_keys(folder / "navigation.sqlite") == sorted((summary["run"], e[2]) for e in go2pose)
    assert f"{summary['run']}: 50 s simulated, " in result.stderr  # the status line on the way
    assert "pybullet build time" not in result.stderr  # printed by pybullet's import: no line of roll's
    assert result.stdout.splitlines()[-2:] == [
        f"navigation_time_exp: {kept} episodes kept, 0 discarded; stored {kept} navigation_time_abstract_exp",
        f"run {summary['run']}: plan succeeded, {summary['simulated_seconds']:.1f} s simulated in "
        f"{summary['wall_seconds']:.1f} s; written to runs/{summary['run']}/"]


def test_the_log_observed_offline_gets_the_run_id_of_the_live_run(kitchen_run, tmp_path) -> None:
    folder, summary, _ = kitchen_run
    result = roll("observe", folder / "events.mcap", "--out", "offline", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert navigation_keys(tmp_path / "offline" / "navigation.sqlite") == navigation_keys(folder / "navigation.sqlite")
    # observed again into the run's own folder, the log is the live run's own: its rows are replaced
    again = in_process("observe", folder / "events.mcap", "--out", folder, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert len(navigation_keys(folder / "navigation.sqlite")) == summary["experiences"]["navigation_time_exp"][
        "episodes_kept"]


def test_roll_episodes_shows_raw_and_abstract_episodes(kitchen_run, tmp_path) -> None:
    folder, summary, _ = kitchen_run
    log = folder / "events.mcap"
    raw = roll("episodes", log, "--format", "json", cwd=tmp_path)
    assert raw.returncode == 0, raw.stderr
    episodes = json.loads(raw.stdout)
    assert [(e["run"], e["episode"]) for e in episodes] == navigation_keys(folder / "navigation.sqlite")
    first = episodes[0]
    assert (first["experience"], first["outcome"], first["reaction"]) == ("navigation_time_exp", "succeeded", "keep")
    assert first["begin_start_pose"]["functor"] == "pose" and len(first["begin_start_pose"]["args"]) == 3
    assert first["end_timestep"] - first["begin_timestep"] == pytest.approx(first["end"] - first["begin"])

    abstract = in_process("episodes", log, "--experience", "navigation_time_abstract_exp", "--format", "csv", cwd=tmp_path)
    assert abstract.returncode == 0, abstract.stderr
    rows = list(csv.DictReader(io.StringIO(abstract.stdout)))
    assert len(rows) == len(episodes)
    assert {"begin_dist", "begin_start_phi", "end_navigation_time"} <= set(rows[0])
    assert float(rows[0]["end_navigation_time"]) == pytest.approx(first["end"] - first["begin"], abs=1e-4)

    raw_csv = in_process("episodes", log, "--experience", "navigation_time_exp", "--format", "csv", cwd=tmp_path)
    flat = list(csv.DictReader(io.StringIO(raw_csv.stdout)))[0]  # a pose as three columns, for pandas
    assert "begin_start_pose" not in flat
    x, y, theta = first["begin_start_pose"]["args"]
    assert [float(flat[f"begin_start_pose_{name}"]) for name in ("x", "y", "theta")] == [x, y, theta]
    json_cells = in_process("episodes", log, "--experience", "navigation_time_exp", "--format", "csv", "--cells",
                            "json", cwd=tmp_path)
    pose = list(csv.DictReader(io.StringIO(json_cells.stdout)))[0]["begin_start_pose"]
    assert from_cell(pose) == ("pose", x, y, theta)  # the CSV class's codec reads it back


PATH_SPEC = """\
raw_experience(path_exp,
    anonymous_automaton([ rpl(routine_execution(go2pose)), during([ path = every(0.5, fluent(robot_pose)) ]) ]),
    []).
raw_experience(grip_joints_exp,
    anonymous_automaton([ rpl(routine_execution(grip)), during([ joints = on_change(fluent(arm_joints)) ]) ]),
    []).
"""


def test_a_series_in_a_table_is_its_samples_as_prolog_writes_them_cut_short(kitchen_run, tmp_path) -> None:
    folder, _, _ = kitchen_run
    (tmp_path / "path.pl").write_text(PATH_SPEC)
    full = json.loads(in_process("episodes", folder / "events.mcap", "--spec", "path.pl", "--experience", "path_exp",
                                 "--format", "json", cwd=tmp_path).stdout)
    shown = in_process("episodes", folder / "events.mcap", "--spec", "path.pl", "--experience", "path_exp",
                       cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr
    rows = [line for line in shown.stdout.splitlines() if line.startswith("│")]
    assert len(rows) == len(full)  # a row a line: a series of many samples no longer fills a screen
    series = full[0]["during_path"]
    assert len(series) > 5 and series[0]["functor"] == "-"
    t, (x, y, theta) = series[0]["args"][0], series[0]["args"][1]["args"]
    last_t, (last_x, last_y, last_theta) = series[-1]["args"][0], series[-1]["args"][1]["args"]
    assert f"[{t:.6g}-pose({x:.6g}, {y:.6g}, {theta:.6g}), " in rows[0]  # T-Value, as Prolog writes it
    assert (f", ... {len(series) - 3} more, {last_t:.6g}-pose({last_x:.6g}, {last_y:.6g}, {last_theta:.6g})]"
            in rows[0])
    # a list that is a value, the arm's eight joint angles, is shown whole
    grips = json.loads(in_process("episodes", folder / "events.mcap", "--spec", "path.pl", "--experience",
                                  "grip_joints_exp", "--format", "json", cwd=tmp_path).stdout)
    t, joints = grips[0]["during_joints"][0]["args"]
    shown = in_process("episodes", folder / "events.mcap", "--spec", "path.pl", "--experience", "grip_joints_exp",
                       cwd=tmp_path).stdout
    assert len(joints) == 8 and f"[{t:.6g}-[{', '.join(f'{q:.6g}' for q in joints)}]" in shown.replace("│", "")


def test_roll_learn_writes_a_model_and_roll_models_lists_each_with_its_verdict(kitchen_run, tmp_path) -> None:
    folder, _, _ = kitchen_run
    # ten experiences, two held out: forced, since on two a tree may well do no better than the mean
    first = roll("learn", "go2pose_time_model", "--store", folder, "--min-examples", 4, "--force", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "the first model" in first.stdout and "now in use" in first.stdout
    assert "(predicting the mean: " in first.stdout and "only 2 held-out experiences" in first.stderr
    assert (folder / "models" / "go2pose_time_model.skops").stat().st_size > 0
    second = in_process("learn", "go2pose_time_model", "--store", folder, "--min-examples", 4, cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    # the same data: it validates as well as the first, which is no gain beyond noise
    assert "not better beyond noise" in second.stdout and "; kept the latter; not in use" in second.stdout

    listed = roll("models", "--store", folder, "--json", cwd=tmp_path)
    entries = [json.loads(line) for line in listed.stdout.splitlines()]
    assert [(e["problem"], e["outcome"]) for e in entries] == [("go2pose_time_model", "first model"),
                                                               ("go2pose_time_model", "kept the previous")]
    assert entries[0]["previous_error"] is None and entries[1]["previous_error"] == entries[0]["validation_error"]
    table = in_process("models", "--store", folder, cwd=tmp_path).stdout
    assert "first model" in table and "kept the previous" in table
    assert f"{entries[0]['validation_error']:.4g}" in table


def test_roll_check_prints_every_problem_with_its_line_and_exits_for_ci(tmp_path) -> None:
    broken = tmp_path / "broken.pl"  # refused by Prolog when it loads
    broken.write_text(NAVIGATION.read_text().replace("navigation_time", "check_broken")
                      .replace("model(go2pose, time)", "model(go2pose, broken_time)")
                      .replace("routine_execution(go2pose)", "routine_exec(go2pose)"))
    unknown = tmp_path / "unknown.pl"  # loads, but names a class and a learning system no one registered
    unknown.write_text(NAVIGATION.read_text().replace("navigation_time", "check_unknown")
                       .replace("model(go2pose, time)", "model(go2pose, unknown_time)")
                       .replace("regression_tree", "regresion_tree").replace("database_experience", "databse_experience"))
    result = roll("check", NAVIGATION, broken, unknown, cwd=tmp_path)
    assert result.returncode == 1
    problems = result.stdout.splitlines()
    assert len(problems) == 3, problems
    assert problems[0].startswith(f"{broken}:8: unknown anchor routine_exec(go2pose): write rpl(routine_execution(")
    assert problems[1].startswith(f"{unknown}:18: ") and "databse_experience" in problems[1]
    assert "write experience_class(Class, Options) with Class one of" in problems[1]
    assert problems[2].startswith(f"{unknown}:34: ") and "no learning system regresion_tree" in problems[2]
    assert "regression_tree instead" in problems[2]
    assert result.stderr == "roll check: 3 problems in 3 files\n"

    clean = in_process("check", NAVIGATION, cwd=tmp_path)
    assert (clean.returncode, clean.stdout) == (0, "1 spec file checked: no problems\n")
    missing = in_process("check", tmp_path / "none.pl", cwd=tmp_path)
    assert (missing.returncode, missing.stderr) == (2, f"roll check: no such spec file: {tmp_path / 'none.pl'}\n")


def test_every_help_shows_the_defaults(tmp_path) -> None:
    assert in_process("--version", cwd=tmp_path).stdout.startswith("roll ")
    for command, defaults in {"run": ["table-setting", "runs", "7", "navigation_time.pl"],
                              "observe": ["experiences", "navigation_time.pl"],
                              "episodes": ["table", "navigation_time.pl"],
                              "learn": ["experiences", "10"], "models": ["experiences"]}.items():
        shown = CliRunner(env={"COLUMNS": "400"}).invoke(app, [command, "--help"])  # a long default path unbroken
        assert shown.exit_code == 0
        for default in defaults:
            assert f"[default: {default}" in shown.stdout or f"{default}]" in shown.stdout, (command, default)


def test_the_usage_lines_name_arguments_alike_and_flags_show_no_value() -> None:
    usage = {command: next(line.split(command, 1)[1].split() for line in CliRunner().invoke(app, [command, "--help"])
                           .stdout.splitlines() if "Usage:" in line)
             for command in ("observe", "episodes", "query", "check", "report", "learn")}
    assert usage == {"observe": ["[OPTIONS]", "{LOG}..."], "episodes": ["[OPTIONS]", "{LOG}..."],
                     "query": ["[OPTIONS]", "{LOG}...", "{GOAL}"], "check": ["[OPTIONS]", "{SPEC}..."],
                     "report": ["[OPTIONS]", "{RUN_FOLDER}"], "learn": ["[OPTIONS]", "{PROBLEM}"]}
    wide = CliRunner(env={"COLUMNS": "200"})
    flags = [line for line in (wide.invoke(app, ["--help"]).stdout + wide.invoke(app, ["observe", "--help"]).stdout)
             .splitlines() if "--version" in line or "--replace" in line]
    assert len(flags) == 2 and not any("<bool>" in line for line in flags), flags


def test_a_help_paragraph_is_wrapped_to_the_terminal_not_where_its_source_breaks() -> None:
    # query's docstring breaks its second paragraph after "or the"; report's first after "each model's"
    wide = CliRunner(env={"COLUMNS": "200"})  # rich reads the width from COLUMNS
    shown = wide.invoke(app, ["query", "--help"]).stdout
    assert "a goal that could reach files, processes or the network is refused." in shown
    listed = wide.invoke(app, ["--help"]).stdout
    assert "each model's predictions against the measured values" in listed


def test_the_help_of_roll_learn_shows_the_default_learn_uses() -> None:
    import roll_cli.learn
    import roll_learn.problems

    assert roll_cli.learn.DEFAULT_MIN_EXAMPLES == roll_learn.problems.DEFAULT_MIN_EXAMPLES


def test_roll_report_observes_a_log_without_episodes_and_specs_of_its_own_with_the_bundled_spec(kitchen_run,
                                                                                                tmp_path) -> None:
    from test_report import without_episodes

    folder, summary, _ = kitchen_run
    older = tmp_path / "older-run"  # no summary.json, no models: nothing names the specs the run used
    older.mkdir()
    without_episodes(folder / "events.mcap", older / "events.mcap")
    result = in_process("report", older, cwd=tmp_path)
    assert "no spec to observe it with" not in result.stdout
    shown = json.loads((older / "report" / "report.json").read_text())["drawn"]["episodes"]["shows"]
    # the bundled spec's episodes are the ones the live run kept
    assert shown["experiences"]["navigation_time_exp"]["episodes"] == \
        summary["experiences"]["navigation_time_exp"]["episodes_kept"] > 0
    assert f"episodes: {older / 'report' / 'episodes.png'}" in result.stdout


def test_a_run_id_already_used_gets_a_suffix(tmp_path) -> None:
    assert new_run_folder(tmp_path, "pasta-seed1-20260101T120000") == ("pasta-seed1-20260101T120000",
                                                                       tmp_path / "pasta-seed1-20260101T120000")
    assert new_run_folder(tmp_path, "pasta-seed1-20260101T120000")[0] == "pasta-seed1-20260101T120000-2"
    assert new_run_folder(tmp_path, "pasta-seed1-20260101T120000")[0] == "pasta-seed1-20260101T120000-3"


@pytest.fixture
def mistakes(tmp_path: Path) -> Path:
    (tmp_path / "bad.pl").write_text("raw_experience(mistake_exp, anonymous_automaton([ rpl(routine_exec(go)) ]), []).\n")
    (tmp_path / "not_a_log.mcap").write_text("hello\n")
    (tmp_path / "binary.pl").write_bytes(b"%\xff\xfe\x00raw_experience(")
    (tmp_path / "no_plans.py").write_text("def sync_plan(robot, seed):\n    pass\n"
                                          "async def without_seed(robot):\n    pass\n")
    (tmp_path / "store").mkdir()
    with (tmp_path / "camera.mcap").open("wb") as file:  # an MCAP file of another program
        writer = Writer(file)
        writer.start()
        schema = writer.register_schema("image", "jsonschema", b"{}")
        writer.add_message(writer.register_channel("/camera", "json", schema), 0, b"{}", 0)
        writer.finish()
    (tmp_path / "run").mkdir()  # a run folder, as `roll run` writes one
    (tmp_path / "run" / "events.mcap").write_bytes((tmp_path / "camera.mcap").read_bytes())
    # Prolog reads terms of these, but not one clause: "1." is a number, the rest syntax errors
    (tmp_path / "notes.md").write_text("# Notes\n\nThe robot drove to the table.\n\n1. go there\n2. come back\n")
    (tmp_path / "summary.json").write_text('{"run": "table-setting-seed3", "rounds": 1}\n')
    return tmp_path


# (arguments, the one message on stderr); {d} is the test's folder
MISTAKES = [
    (["run", "--spec", "none.pl"], "roll run: no such spec file: none.pl"),
    (["run", "cooking"], "roll run: unknown plan 'cooking': write table-setting, pasta, or module:function"),
    (["run", "tabel-setting"], "roll run: unknown plan 'tabel-setting' (did you mean table-setting?): write "),
    (["run", "pasta", "--rounds", "2"], "roll run: --rounds is for table-setting; pasta runs once"),
    (["run", "no_such_module:plan"], "roll run: plan no_such_module:plan: module no_such_module cannot be imported"),
    (["run", "no_plans:sync_plan"], "roll run: plan no_plans:sync_plan: module no_plans has a function that is not "
                                    "async: sync_plan; the plan must be `async def sync_plan(robot, seed)`"),
    (["run", "no_plans:without_seed"], "roll run: plan no_plans:without_seed: without_seed(robot) cannot be called "
                                       "with a robot and a seed; the plan must be `async def without_seed(robot, seed)`"),
    (["run", "--spec", "bad.pl"], "roll run: the spec was refused:\n{d}/bad.pl:1: "),
    (["run", "--experience", "navigation_exp"], "roll run: no raw experience navigation_exp in the specs; "
                                                "observe one of: navigation_time_exp"),
    (["observe", "missing.mcap"], "roll observe: no such log: missing.mcap"),
    (["check", "camera.mcap"], "roll check: camera.mcap is an MCAP log, not a spec file: a spec is a Prolog file "
                               "(.pl) of raw_experience/3, abstract_experience/4 and learning_problem/5 terms; to run "
                               "specs over the log, write roll observe camera.mcap --spec SPEC.pl\n"),
    (["observe", "camera.mcap", "--spec", "camera.mcap"], "roll observe: camera.mcap is an MCAP log, not a spec"),
    (["check", "no_plans.py"], "roll check: no_plans.py is a Python file, not a spec file"),
    (["check", "not_a_log.mcap", "binary.pl"], "roll check: binary.pl is not a spec file: byte 1 is not UTF-8 text"),
    (["observe", "not_a_log.mcap"], "roll observe: not_a_log.mcap is not an MCAP file"),
    (["observe", "camera.mcap"], "roll observe: camera.mcap holds no roll events: it has no /roll/events channel "
                                 "(its channels are /camera)"),
    (["episodes", "not_a_log.mcap", "--experience", "navigation"], "roll episodes: no experience navigation in "
                                                                   "the specs; show one of: navigation_time_exp, "
                                                                   "navigation_time_abstract_exp"),
    (["episodes", "not_a_log.mcap", "--format", "xml"], "Invalid value for '--format'"),
    (["learn", "go2pose_time", "--store", "store"], "roll learn: no learning problem go2pose_time in the specs"),
    (["learn", "navigation_time_exp", "--store", "store"], "roll learn: no learning problem navigation_time_exp in "
                                                           "the specs; learn one of: go2pose_time_model\n"),
    (["learn", "go2pose_time_model", "--store", "store"], "roll learn: learning go2pose_time_model needs at least 10 "
                                                          "experiences, has 0: observe more runs into the store "
                                                          "(roll observe LOG... --out store), or lower --min-examples"),
    (["learn", "go2pose_time_model", "--store", "nowhere"], "roll learn: no such store folder: nowhere"),
    (["models", "--store", "nowhere"], "roll models: no such store folder: nowhere"),
    (["observe", "run/"], "roll observe: run is a folder, not a log: give run/events.mcap\n"),
    (["episodes", "run"], "roll episodes: run is a folder, not a log: give run/events.mcap\n"),
    (["query", "run", "true"], "roll query: run is a folder, not a log: give run/events.mcap\n"),
    (["observe", "store"], "roll observe: store is a folder, not a log\n"),
    (["check", "store"], "roll check: store is a folder, not a spec file\n"),
    (["observe", "camera.mcap", "--out", "bad.pl"], "roll observe: --out bad.pl is a file, not a folder: give a "
                                                    "folder (it is made if missing)\n"),
    (["observe", "camera.mcap", "--out", "bad.pl/classes"], "roll observe: --out bad.pl/classes cannot be made: "
                                                            "bad.pl is a file, not a folder"),
    (["run", "--out", "bad.pl"], "roll run: --out bad.pl is a file, not a folder: give a folder (it is made if "
                                 "missing)\n"),
    (["report", "run", "--out", "bad.pl"], "roll report: --out bad.pl is a file, not a folder"),
    (["check", "notes.md"], "roll check: notes.md is not a spec file: Prolog reads not one clause of it (line "),
    (["check", "summary.json"], "roll check: summary.json is not a spec file: Prolog reads not one clause of it "
                                "(line 1: syntax error"),
    (["observe", "camera.mcap", "--spec", "notes.md"], "roll observe: notes.md is not a spec file: Prolog reads "
                                                       "not one clause of it"),
    (["query", "camera.mcap"], "roll query: the goal is missing: write it after the logs, roll query LOG... GOAL, "
                               "e.g. roll query camera.mcap 'episode(navigation_time_exp, E)'\n"),
    (["query", "camera.mcap", "camera.mcap"], "roll query: the goal is missing: the last argument, camera.mcap, is "
                                              "a log; the goal comes last, roll query LOG... GOAL"),
    (["query", "episode(E)"], "roll query: no log given before the goal episode(E): roll query LOG... GOAL"),
    (["query"], "roll query: give the logs and the goal: roll query LOG... GOAL"),
    (["observe", "camera.mcap", "--experience", "navigation_time_abstract_exp"],
     "roll observe: navigation_time_abstract_exp is an abstract experience: observe its raw experience "
     "navigation_time_exp, whose episodes it is computed from and stored with"),
]


@pytest.mark.parametrize(("arguments", "message"), MISTAKES, ids=[" ".join(a) for a, _ in MISTAKES])
def test_a_mistake_is_one_message_and_a_non_zero_exit(mistakes, arguments, message, monkeypatch) -> None:
    # in this process, as the same app: a process each would take seconds of imports per mistake
    monkeypatch.chdir(mistakes)
    result = CliRunner().invoke(app, arguments, terminal_width=200)
    assert result.exit_code == 2, (result.stdout, result.stderr)
    assert message.format(d=mistakes) in result.stderr
    assert "Traceback" not in result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit)  # no error escaped the command


def test_a_damaged_log_gives_the_episodes_of_its_intact_part_and_says_where(kitchen_run, tmp_path) -> None:
    folder, summary, _ = kitchen_run
    whole = (folder / "events.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole[: len(whole) * 6 // 10])
    result = roll("observe", cut, "--out", "store", cwd=tmp_path)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert f"roll observe: warning: {cut} is damaged at byte " in result.stderr
    assert result.stderr.rstrip().endswith(f"roll observe: {cut}: damaged; the episodes of the intact records were "
                                           "stored (the warnings above say where the damage starts)")
    stored = navigation_keys(tmp_path / "store" / "navigation.sqlite")
    assert 0 < len(stored) < summary["experiences"]["navigation_time_exp"]["episodes_kept"]
    assert set(stored) <= set(navigation_keys(folder / "navigation.sqlite"))
    shown = in_process("episodes", cut, "--format", "json", cwd=tmp_path)
    assert shown.returncode == 1 and f"roll episodes: {cut}: damaged; shown are the episodes of the intact " \
                                     "records" in shown.stderr
    assert [(e["run"], e["episode"]) for e in json.loads(shown.stdout)] == stored


USER_PLAN = """\
from roll_exec import PlanFailure
from roll_sim.plans import navigate
from roll_sim.world import PLACES


async def to_the_counter(robot, seed):
    await navigate(robot, PLACES["counter"])


async def give_up(robot, seed):
    raise PlanFailure("the kitchen is closed")


async def mistaken(robot, seed):
    await navigate(robot, PLACES["the_counter"])
"""


def test_roll_run_runs_a_plan_of_ones_own(tmp_path) -> None:
    (tmp_path / "my_plans.py").write_text(USER_PLAN)
    result = in_process("run", "my_plans:to_the_counter", "--seed", 2, "--out", "runs", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    (folder,) = (tmp_path / "runs").iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert folder.name.startswith("to_the_counter-seed2-") and summary["plan"] == "my_plans:to_the_counter"
    assert summary["experiences"]["navigation_time_exp"]["episodes_kept"] == 1
    assert len(navigation_keys(folder / "navigation.sqlite")) == 1


def test_a_plan_that_fails_still_writes_its_log_and_summary_and_exits_1(tmp_path) -> None:
    (tmp_path / "my_failing_plans.py").write_text(USER_PLAN)
    result = in_process("run", "my_failing_plans:give_up", "--out", "runs", cwd=tmp_path)
    assert result.returncode == 1
    (folder,) = (tmp_path / "runs").iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["outcome"] == "failed: PlanFailure: the kitchen is closed"
    with McapEventReader(folder / "events.mcap") as log:
        assert log.run == summary["run"]


def test_a_plan_whose_code_raises_keeps_its_log_and_summary_and_names_its_line(tmp_path) -> None:
    (tmp_path / "my_mistaken_plans.py").write_text(USER_PLAN)
    result = in_process("run", "my_mistaken_plans:mistaken", "--out", "runs", cwd=tmp_path)
    assert result.returncode == 1
    (folder,) = (tmp_path / "runs").iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    line = USER_PLAN.splitlines().index('    await navigate(robot, PLACES["the_counter"])') + 1
    assert summary["outcome"] == (f"raised KeyError: 'the_counter' ({tmp_path / 'my_mistaken_plans.py'}:{line} "
                                  "in mistaken)")
    assert f"plan {summary['outcome']}" in result.stdout
    with McapEventReader(folder / "events.mcap") as log:
        assert log.run == summary["run"]


def test_a_ctrl_c_before_the_run_began_says_so_and_writes_nothing(tmp_path) -> None:
    # the plan's module takes its time to import, as roll's own imports do: the interrupt lands then
    started = tmp_path / "importing"
    (tmp_path / "slow_plans.py").write_text(f"import pathlib, time\npathlib.Path({str(started)!r}).touch()\n"
                                            "time.sleep(60)\n\nasync def tidy_up(robot, seed):\n    pass\n")
    # a shell starts background jobs with SIGINT ignored, and the child would inherit that: not a user's Ctrl-C
    with subprocess.Popen([str(ROLL), "run", "slow_plans:tidy_up", "--out", "runs"], cwd=tmp_path, text=True,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)) as process:
        for _ in range(6000):  # roll's own imports come first: on a loaded machine they take long
            if started.exists() or process.poll() is not None:
                break
            time.sleep(0.05)
        assert started.exists(), "the plan's module was never imported"
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=120)
    assert (process.returncode, stdout) == (130, "")
    assert stderr == "roll run: interrupted before the run began; nothing was written\n"
    assert not (tmp_path / "runs").exists()


def test_a_store_that_is_not_there_is_answered_with_the_run_folders_there_are(tmp_path) -> None:
    run = tmp_path / "runs" / "table-setting-seed1-20260101T000000"
    run.mkdir(parents=True)
    (run / "summary.json").write_text("{}")
    for command in (["learn", "go2pose_time_model"], ["models"]):
        result = in_process(*command, cwd=tmp_path)
        assert result.returncode == 2
        assert result.stderr == (f"roll {command[0]}: no such store folder: experiences; give --store a folder of "
                                 "stored experiences: a run folder of roll run such as "
                                 "runs/table-setting-seed1-20260101T000000, or roll observe's --out\n")


ZERO_SPEC = """\
raw_experience(zero_exp, anonymous_automaton([ rpl(routine_execution(go2pose)), begin([ t = time ]) ]), []).
abstract_experience(zero_abstract_exp, parent_experience(zero_exp),
    anonymous_automaton([ begin([ ratio = 1 / 0 ]) ]),
    [ experience_class(database_experience, [database('zero.sqlite')]) ]).
"""


def test_roll_episodes_of_an_abstraction_failing_on_every_episode_says_so_and_exits_1(kitchen_run, tmp_path) -> None:
    folder, summary, _ = kitchen_run
    (tmp_path / "zero.pl").write_text(ZERO_SPEC)
    result = in_process("episodes", folder / "events.mcap", "--spec", "zero.pl", "--experience", "zero_abstract_exp",
                        cwd=tmp_path)
    assert (result.returncode, result.stdout) == (1, "")
    kept = summary["experiences"]["navigation_time_exp"]["episodes_kept"]
    with McapEventReader(folder / "events.mcap") as log:
        first = next(e[2] for batch in log.batches() for e in batch if e[0] == "task_begin" and e[5] == "go2pose")
    last = result.stderr.splitlines()[-1]
    assert last.startswith(f"roll episodes: no rows: every abstraction failed ({kept} episodes; the first, task "
                           f"{first} of zero_abstract_exp: ")
    assert "a division by zero" in last and "no episodes found" not in result.stderr


def test_roll_episodes_writes_parquet_with_flat_columns_and_floats_without_noise(kitchen_run, tmp_path) -> None:
    import pyarrow.parquet as pq

    folder, _, _ = kitchen_run
    log = folder / "events.mcap"
    written = in_process("episodes", log, "--format", "parquet", "--out", tmp_path / "e.parquet", cwd=tmp_path)
    assert written.returncode == 0, written.stderr
    table = pq.read_table(tmp_path / "e.parquet")
    assert {"begin_goal_pose_x", "begin_goal_pose_y", "begin_goal_pose_theta"} <= set(table.column_names)
    assert str(table.schema.field("begin_goal_pose_x").type) == "double"
    episodes = json.loads(in_process("episodes", log, "--format", "json", cwd=tmp_path).stdout)
    assert table.column("begin_goal_pose_theta").to_pylist() == [e["begin_goal_pose"]["args"][2] for e in episodes]
    as_json = in_process("episodes", log, "--format", "parquet", "--cells", "json", "--out", tmp_path / "j.parquet",
                         cwd=tmp_path)
    assert as_json.returncode == 0 and "begin_goal_pose" in pq.read_table(tmp_path / "j.parquet").column_names
    # a time that is a sum of ticks (51.449999999999996) or a difference of two (6.3999999999999915)
    abstract = in_process("episodes", log, "--experience", "navigation_time_abstract_exp", "--format", "csv",
                          cwd=tmp_path).stdout
    assert not any(noise in abstract for noise in ("0000000000", "9999999999"))
