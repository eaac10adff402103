"""A command imports what it uses: observing, showing episodes, asking questions, checking specs
and listing models import neither scikit-learn, matplotlib nor pybullet (seconds of start-up
that learning, drawing and simulating need, and these commands do not).

Each command runs as a user would, in a process of its own, through a small wrapper that writes
the modules loaded when the process exits. The public names of roll_learn, imported when first
used, stay where docs/ and README.md show them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from roll_exec import EventLog, Executor, routine, sleep
from roll_exec.mcap_log import McapEventWriter

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "navigation_time.pl"  # a raw and an abstract experience and a learning problem
HEAVY = ("sklearn", "matplotlib", "pybullet")

# Runs roll's command line with the arguments after the first, then writes to the file named by
# the first the top-level packages loaded by then.
WRAPPER = """
import atexit, json, sys
out, sys.argv = sys.argv[1], ["roll", *sys.argv[2:]]
atexit.register(lambda: open(out, "w").write(json.dumps(sorted({m.split(".")[0] for m in sys.modules}))))
from roll_cli.main import main
main()
"""


@routine
async def go2pose(goal: tuple) -> None:
    await sleep(1.0)


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    """A log of two navigations, with the pose fluent and goal the spec names."""
    path = tmp_path_factory.mktemp("run") / "events.mcap"
    executor = Executor(tick=0.1, events=EventLog([McapEventWriter(path, "imports")]))
    executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))

    async def plan() -> None:
        await go2pose(("pose", 1.0, 0.0, 0.0))
        await go2pose(("pose", 1.0, 2.0, 1.5))

    try:
        executor.run(plan())
    finally:
        executor.events.close()
    return path


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Path:
    """A store whose models history records two attempts, written by roll's own ModelHistory."""
    from roll_learn.model_files import HistoryEntry, ModelHistory

    folder = tmp_path_factory.mktemp("store")
    history = ModelHistory(folder / "models")
    history.append(HistoryEntry("go2pose_time", "2026-01-01T10:00:00", "registered", "first model", 0.4, None,
                                24, 6, "history/go2pose_time-1.skops"))
    history.append(HistoryEntry("go2pose_time", "2026-01-01T11:00:00", "kept", "validated worse", 0.5, 0.4,
                                30, 8, "history/go2pose_time-2.skops"))
    return folder


def loaded_by(tmp_path: Path, *args: object) -> tuple[subprocess.CompletedProcess[str], set[str]]:
    """Runs `roll ARGS...`; the process and the top-level packages it had loaded at exit."""
    out = tmp_path / "modules.json"
    result = subprocess.run([sys.executable, "-c", WRAPPER, str(out), *map(str, args)], capture_output=True,
                            text=True, cwd=tmp_path, timeout=300, check=False)
    return result, set(json.loads(out.read_text()))


def commands(log: Path, store: Path) -> dict[str, list[object]]:
    return {
        "help": ["--help"],
        "version": ["--version"],
        "observe": ["observe", log, "--spec", SPEC, "--out", "experiences"],
        "episodes": ["episodes", log, "--spec", SPEC, "--experience", "navigation_time_abstract_exp"],
        "query": ["query", log, "episode(navigation_time_exp, E)", "--spec", SPEC],
        "check": ["check", SPEC],
        "models": ["models", "--store", store],
    }


@pytest.mark.parametrize("command", ["help", "version", "observe", "episodes", "query", "check", "models"])
def test_a_command_that_learns_draws_and_simulates_nothing_imports_none_of_their_libraries(command, log, store,
                                                                                           tmp_path) -> None:
    result, loaded = loaded_by(tmp_path, *commands(log, store)[command])
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    assert loaded.isdisjoint(HEAVY), sorted(loaded & set(HEAVY))
    # it did its work all the same
    expected = {"observe": "navigation_time_exp: 2 episodes kept, 0 discarded; stored 2 navigation_time_abstract_exp",
                "episodes": "navigation_time_abstract_exp", "query": "E = episode(imports, navigation_time_exp, ",
                "models": "go2pose_time", "help": "observe", "version": "roll "}.get(command, "")
    assert expected in result.stdout


def test_learning_does_import_scikit_learn(tmp_path) -> None:
    """The wrapper sees what a command imports: building an estimator brings scikit-learn."""
    out = tmp_path / "modules.json"
    code = WRAPPER.replace("from roll_cli.main import main\nmain()",
                           "from roll_learn import make_learner\nmake_learner('regression_tree', {})")
    subprocess.run([sys.executable, "-c", code, str(out)], check=True, timeout=300)
    assert "sklearn" in json.loads(out.read_text())


def test_the_options_stated_for_each_learning_system_are_those_of_its_estimator() -> None:
    """`roll check` takes a bundled system's option names from the table, building no estimator:
    they must be the estimator's own, as scikit-learn names them."""
    from roll_learn.learners import LEARNING_SYSTEMS

    for name, system in LEARNING_SYSTEMS.items():
        assert system.stated_options is not None, name
        assert list(system.stated_options) == system.option_names(system.build()), name


def test_every_public_name_of_roll_learn_is_there_when_first_used() -> None:
    script = ("import sys, roll_learn\n"
              "assert 'sklearn' not in sys.modules\n"
              "from roll_learn import *\n"
              "from roll_learn.acquisition import ExperienceStore, observe_log\n"
              "from roll_learn import ModelTreeRegressor, compare_to_mean, learn, RollError, ConfigError\n"
              "missing = [n for n in roll_learn.__all__ if n not in dir(roll_learn) or not hasattr(roll_learn, n)]\n"
              "assert not missing, missing\n"
              "print(ModelTreeRegressor.__module__, compare_to_mean.__module__, ExperienceStore.__module__)\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["roll_learn.model_tree", "roll_learn.evaluation", "roll_learn.acquisition"]
    unknown = subprocess.run([sys.executable, "-c", "import roll_learn; roll_learn.no_such_name"],
                             capture_output=True, text=True, timeout=300, check=False)
    assert "AttributeError: module 'roll_learn' has no attribute 'no_such_name'" in unknown.stderr
