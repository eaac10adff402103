"""Hostile specs: each is refused by `roll check`, and where it names files by `roll observe` and
`roll run` too, with a message naming the file (and line where there is one), exit 1 or 2, no
traceback, and no file written outside the output folder; the files roll keeps in a run or
store folder (the run's log and summary, runs.json) are never touched by an experience class.

Every command runs as a user runs it, in a process of its own (tests/hostile.py).
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from hostile import Outcome, refused_cleanly, run_roll

RAW = """\
raw_experience(hw_exp,
    anonymous_automaton([ rpl(routine_execution(hostile_wait)), begin([ t = time ]), end([ t = time ]) ]),
    []).

"""

PLANS = """\
from roll_exec import routine, sleep


@routine
async def hostile_wait(seconds: float) -> None:
    await sleep(seconds)


async def quick(robot, seed):
    await hostile_wait(0.3)
    await hostile_wait(0.2)
"""


def abstract(class_term: str, name: str = "hw_abs_exp", end: str = "duration = var(t, end) - var(t, begin)") -> str:
    """An abstract experience of hw_exp beginning on line 5 of the spec; its options on line 8."""
    return f"""\
abstract_experience({name},
    parent_experience(hw_exp),
    anonymous_automaton([ end([ {end} ]) ]),
    [ {class_term} ]).
"""


def spec_with(class_term: str, **kwargs: str) -> str:
    return RAW + abstract(class_term, **kwargs)


NO_BYTECODE = {"PYTHONDONTWRITEBYTECODE": "1"}  # importing the plan module writes nothing beside it

CLASS_OPTION = {"database_experience": "database", "csv_experience": "file", "mcap_experience": "file"}
KEPT = {"events.mcap": "the run's MCAP log", "summary.json": "the run's summary",
        "runs.json": "the folder's list of runs"}


@dataclass(frozen=True)
class Hostile:
    """A spec and what roll must say of it: `says` in the refusal of every command it goes
    through (`check`, and `observe`/`run` for a spec that names files), `check_status` the exit
    status of `roll check` (1 for a spec with mistakes, 2 for a file that is no spec)."""

    id: str
    spec: str | bytes
    says: str
    commands: tuple[str, ...] = ("check",)
    check_status: int = 1
    prepare: Callable[[Path], None] | None = None  # makes files in the output folder before observing


def kept_name_cases() -> list[Hostile]:
    cases = []
    for number, (class_name, option) in enumerate(CLASS_OPTION.items()):
        for kept_number, (kept, what) in enumerate(KEPT.items()):
            # refused as the spec is loaded, as every command loads it: each class observed once
            commands = ("check", "observe") if number == kept_number else ("check",)
            cases.append(Hostile(f"{class_name}-{kept}", spec_with(f"experience_class({class_name}, [{option}('{kept}')])"),
                                 f"spec.pl:8: {option}('{kept}') names {kept}, {what}", commands))
    cases.append(Hostile("weka-in-models", spec_with(
        "experience_class(weka_experience, [attribute_types([duration-numeric])])", name="'models/hw_abs_exp'"),
        "spec.pl:5: the name 'models/hw_abs_exp' makes the file models/hw_abs_exp.arff of weka_experience, and "
        "models is the folder of learned models", ("check", "observe")))
    cases.append(Hostile("name-makes-events-mcap", spec_with("experience_class(mcap_experience, [])", name="events"),
                         "spec.pl:5: the name events makes the file events.mcap of mcap_experience",
                         ("check", "run")))
    cases.append(Hostile("lock-file", spec_with("experience_class(csv_experience, [file('.runs.json.lock')])"),
                         "spec.pl:8: file('.runs.json.lock') names .runs.json.lock, a lock or temporary file"))
    return cases


def link_to_runs_json(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "runs.json").write_text("{}\n")
    (out / "link.csv").symlink_to("runs.json")


def directory_target(out: Path) -> None:
    (out / "taken.sqlite").mkdir(parents=True)


def deep_term(depth: int) -> str:
    return "(" * depth + "1" + ")" * depth


TOO_LARGE = (RAW + "% " + "a" * (2 << 20) + "\n").encode()
LATE_BAD_BYTE = (RAW + "% " + "x" * 70_000 + "\n% ").encode() + b"\xff\xfe\n"  # line 6, past the first 64 KB

CASES = [
    *kept_name_cases(),
    Hostile("up-out-of-the-folder", spec_with("experience_class(database_experience, [database('../x.sqlite')])"),
            "spec.pl:8: database('../x.sqlite') goes up with ..", ("check", "run")),
    Hostile("absolute-path", spec_with("experience_class(csv_experience, [file('/tmp/hostile.csv')])"),
            "spec.pl:8: file('/tmp/hostile.csv') names an absolute path", ("check", "observe")),
    Hostile("symbolic-link-to-runs-json", spec_with("experience_class(csv_experience, [file('link.csv')])"),
            "link.csv is a symbolic link (to runs.json)", ("observe",), prepare=link_to_runs_json),
    Hostile("directory-as-target", spec_with("experience_class(database_experience, [database('taken.sqlite')])"),
            "taken.sqlite: it is a directory", ("observe",), prepare=directory_target),
    Hostile("nul-in-a-database-name", spec_with("experience_class(database_experience, [database('a\\0\\b.sqlite')])"),
            "spec.pl:8: database('a\\x0\\b.sqlite') holds a control character", ("check", "observe")),
    Hostile("line-break-in-a-file-name", spec_with("experience_class(csv_experience, [file('a\\nb.csv')])"),
            "spec.pl:8: file('a\\nb.csv') holds a control character"),
    Hostile("file-name-too-long", spec_with(f"experience_class(csv_experience, [file('{'n' * 300}.csv')])"),
            "is too long for a file name"),
    Hostile("ten-thousand-variables", spec_with(
        "experience_class(database_experience, [])", end=", ".join(f"v{i} = var(t, end)" for i in range(10_000))),
        "spec.pl:7: 10,000 variables, more than the 1,995 an SQLite table of database_experience holds",
        ("check", "observe")),
    Hostile("five-thousand-options", spec_with(
        "experience_class(memory_experience, []), " + ", ".join(f"o{i}" for i in range(5_000))),
        "4,900 more mistakes not shown"),
    Hostile("deep-nesting", spec_with("experience_class(memory_experience, [])", end=f"d = {deep_term(5000)}"),
            "spec.pl:7: a term nested more than 256 deep"),
    Hostile("directive-running-code", RAW + ":- initialization(shell('touch pwned')).\n",
            "spec.pl:5: directives are not allowed in spec files"),
    Hostile("including-itself", RAW + ":- include('spec.pl').\n", "spec.pl:5: directives are not allowed"),
    Hostile("very-long-line", RAW + "x" * 900_000 + "\n", "spec.pl:5: syntax error (end_of_file)"),
    Hostile("binary", bytes(range(256)) * 64, "spec.pl is not a spec file", check_status=2),
    Hostile("larger-than-a-spec-may-be", TOO_LARGE, f"spec.pl is not a spec file: {len(TOO_LARGE):,} bytes, more "
            "than a spec file may hold (1,048,576)", check_status=2),
    Hostile("not-utf8-past-64-kb", LATE_BAD_BYTE, f"spec.pl is not a spec file (line 6): byte "
            f"{LATE_BAD_BYTE.index(0xFF)} is not UTF-8 text", check_status=2),
]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    """A folder with a plan module (for `roll run`) and a small log of it (for `roll observe`)."""
    folder = tmp_path_factory.mktemp("hostile")
    (folder / "hostile_plans.py").write_text(PLANS)
    (folder / "clean.pl").write_text(spec_with("experience_class(memory_experience, [])"))
    made = run_roll("run", "hostile_plans:quick", "--spec", "clean.pl", "--out", "made", cwd=folder, out=folder / "made")
    assert made.returncode == 0, made.stderr
    (run,) = (folder / "made").iterdir()
    shutil.copyfile(run / "events.mcap", folder / "small.mcap")
    shutil.rmtree(folder / "made")
    return folder


def command_args(command: str) -> tuple[list[object], str]:
    """The arguments of `command` over spec.pl, and the folder it may write."""
    if command == "check":
        return ["check", "spec.pl"], "nothing"
    if command == "observe":
        return ["observe", "small.mcap", "--spec", "spec.pl", "--out", "out"], "out"
    return ["run", "hostile_plans:quick", "--spec", "spec.pl", "--out", "runs"], "runs"


def kept_files(folder: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in folder.glob("*") if path.is_file() and not path.is_symlink()}


@pytest.mark.parametrize("case", CASES, ids=lambda case: case.id)
def test_a_hostile_spec_is_refused_cleanly(case: Hostile, workspace: Path, tmp_path: Path) -> None:
    for name in ("hostile_plans.py", "small.mcap"):
        shutil.copyfile(workspace / name, tmp_path / name)
    spec = tmp_path / "spec.pl"
    spec.write_bytes(case.spec if isinstance(case.spec, bytes) else case.spec.encode())
    for command in case.commands:
        args, writes = command_args(command)
        out = tmp_path / writes
        if case.prepare is not None and command == "observe":
            case.prepare(out)
        before = kept_files(out) if out.is_dir() else {}
        outcome = run_roll(*args, cwd=tmp_path, out=out, timeout=300, env=NO_BYTECODE)
        refused_cleanly(outcome, says=case.says)
        assert outcome.returncode == (case.check_status if command == "check" else 2), outcome.stderr
        assert len(outcome.stdout) + len(outcome.stderr) < 40_000, "the refusal echoes the file"
        assert kept_files(out) == before if out.is_dir() else True  # nothing in the folder replaced
        assert not list(tmp_path.glob("runs/*")), "a refused run made a run folder"
    assert not (tmp_path / "pwned").exists() and not Path("/tmp/hostile.csv").exists()


def test_a_spec_path_too_long_for_the_system_is_refused_naming_it(tmp_path: Path) -> None:
    path = "/".join(["p" * 200] * 25) + "/spec.pl"  # 5,000 characters: longer than any path may be
    for command in ("check", "observe"):
        args = ["check", path] if command == "check" else ["observe", "small.mcap", "--spec", path, "--out", "out"]
        outcome = run_roll(*args, cwd=tmp_path, out=tmp_path / "out")
        refused_cleanly(outcome, says="File name too long")
        assert outcome.returncode == 2 and "p" * 200 in outcome.stderr


def test_a_run_with_a_spec_that_would_take_its_log_keeps_the_log_and_summary(workspace: Path, tmp_path: Path) -> None:
    """The two cases a probe found: `roll run` turned its MCAP log into a database, and a CSV
    class's rows were replaced by the summary, both with exit status 0."""
    shutil.copyfile(workspace / "hostile_plans.py", tmp_path / "hostile_plans.py")
    for class_term in ("experience_class(database_experience, [database('events.mcap')])",
                       "experience_class(csv_experience, [file('summary.json')])"):
        (tmp_path / "spec.pl").write_text(spec_with(class_term))
        outcome: Outcome = run_roll("run", "hostile_plans:quick", "--spec", "spec.pl", "--out", "runs", cwd=tmp_path,
                                    out=tmp_path / "runs", env=NO_BYTECODE)
        refused_cleanly(outcome, says="which roll keeps in the output folder itself")
        assert outcome.returncode == 2 and not (tmp_path / "runs").exists()
    (tmp_path / "spec.pl").write_text(spec_with("experience_class(csv_experience, [file('rows.csv')])"))
    outcome = run_roll("run", "hostile_plans:quick", "--spec", "spec.pl", "--out", "runs", cwd=tmp_path,
                       out=tmp_path / "runs", env=NO_BYTECODE)
    assert outcome.returncode == 0, outcome.stderr
    (run,) = (tmp_path / "runs").iterdir()
    assert (run / "events.mcap").read_bytes().startswith(b"\x89MCAP0\r\n")
    assert json.loads((run / "summary.json").read_text())["experiences"]["hw_exp"]["rows_stored"] == {"hw_abs_exp": 2}
    assert (run / "rows.csv").read_text().count("\n") == 3  # the header and two rows


def test_an_experience_file_that_is_a_symbolic_link_is_refused_even_inside_the_folder(tmp_path: Path) -> None:
    from roll_learn import ConfigError, open_experience_class

    (tmp_path / "real.csv").write_text("")
    os.symlink("real.csv", tmp_path / "link.csv")
    with pytest.raises(ConfigError, match="link.csv is a symbolic link"):
        open_experience_class("csv_experience", {"file": "link.csv"}, "x", tmp_path)
