"""`roll run`: a plan in the pybullet kitchen, with the specs' experiences acquired in parallel.

The run writes `<out>/<run-id>/`: the MCAP log `events.mcap` (which records the run id, so a
later `roll observe` of it stores the same keys), the experience class files, and
`summary.json`.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import json
import signal
import sys
import time
import traceback
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.console import Console

from .common import (PROBLEMS_FOUND, database_option, default_spec, fail, require_out_folder, require_spec_files,
                     use_database, user_mistakes, warnings_to_stderr)

if TYPE_CHECKING:
    from roll_learn.acquisition import Observer

BUILT_IN_PLANS = ("table-setting", "pasta")
PROGRESS_PERIOD = 5.0  # simulated seconds between two updates of the status line

Plan = Callable[[Any, int], Coroutine[Any, Any, Any]]


@dataclass(frozen=True)
class RunSummary:
    run: str
    plan: str
    seed: int
    rounds: int
    specs: list[str]
    outcome: str
    simulated_seconds: float
    wall_seconds: float
    experiences: dict[str, dict[str, Any]]

    def write(self, path: Path) -> None:
        path.write_text(json.dumps(self.__dict__, indent=2) + "\n", encoding="utf-8")


def plan_function(plan: str, rounds: int) -> tuple[str, Plan]:
    """The plan's short name and an async function of (robot, seed) that runs it."""
    if plan == "table-setting":
        from roll_sim.plans import set_the_table
        return "table-setting", lambda robot, seed: set_the_table(robot, seed=seed, rounds=rounds)
    if rounds != 1:
        raise fail("run", f"--rounds is for table-setting; {plan} runs once (leave --rounds out)")
    if plan == "pasta":
        from roll_sim.plans import prepare_pasta
        return "pasta", prepare_pasta
    if ":" not in plan:
        near = difflib.get_close_matches(plan, BUILT_IN_PLANS, n=1)
        raise fail("run", f"unknown plan {plan!r}{f' (did you mean {near[0]}?)' if near else ''}: write "
                          "table-setting, pasta, or module:function for a plan of your own (an async function "
                          "taking robot and seed)")
    return user_plan(plan)


def user_plan(plan: str) -> tuple[str, Plan]:
    """A user's `module:function`, imported with the current folder on the path."""
    module_name, _, function_name = plan.partition(":")
    if not all(part.isidentifier() for part in module_name.split(".")) or not function_name.isidentifier():
        raise fail("run", f"plan {plan}: write module:function with a module's name (my_plans, or "
                          "package.my_plans), not a file's path, and a function's name: run roll from the "
                          "module's folder or put that folder on PYTHONPATH, e.g. my_plans:tidy_up")
    if str(Path.cwd()) not in sys.path:
        sys.path.insert(0, str(Path.cwd()))
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise fail("run", f"plan {plan}: module {module_name} cannot be imported ({error}); write the name of a "
                          "module in the current folder or on PYTHONPATH, e.g. my_plans:tidy_up") from None
    except SyntaxError as error:
        raise fail("run", f"plan {plan}: {error.filename}:{error.lineno}: {error.msg}; correct the module "
                          f"{module_name}") from None
    except Exception as error:  # the module's own code raised while it was imported
        raise fail("run", f"plan {plan}: importing module {module_name} raised {type(error).__name__}: {error} "
                          f"({_innermost(error)}); correct the module") from None
    function = getattr(module, function_name, None)
    if function is None or not inspect.iscoroutinefunction(function):
        found = "has no function" if function is None else "has a function that is not async:"
        raise fail("run", f"plan {plan}: module {module_name} {found} {function_name}; the plan must be "
                          f"`async def {function_name}(robot, seed)`")
    try:  # called as plan(robot, seed) once the kitchen is built: a mismatch is found before that
        inspect.signature(function).bind("robot", "seed")
    except TypeError:
        raise fail("run", f"plan {plan}: {function_name}{inspect.signature(function)} cannot be called with a robot "
                          f"and a seed; the plan must be `async def {function_name}(robot, seed)`") from None
    return function_name, function


def run_id(plan_name: str, seed: int) -> str:
    """The plan, the seed and the second the run starts, e.g. table-setting-seed7-20260101T120000."""
    return f"{plan_name}-seed{seed}-{datetime.now():%Y%m%dT%H%M%S}"


def new_run_folder(out: Path, base: str) -> tuple[str, Path]:
    """A fresh folder `out/base`; if it exists, `base-2`, `base-3`, ...: no run is overwritten."""
    out.mkdir(parents=True, exist_ok=True)
    for number in range(1, 1000):
        run = base if number == 1 else f"{base}-{number}"
        try:
            (out / run).mkdir()
        except FileExistsError:
            continue
        return run, out / run
    raise fail("run", f"{out} already holds 999 runs named {base}; choose another --out")


def run_plan(plan: Plan, plan_name: str, run: str, folder: Path, seed: int, experiences: list[str],
             console: Console) -> tuple[str, float, Observer]:
    """Runs the plan in a fresh kitchen with the experiences observed; (outcome, simulated
    seconds, observer). The MCAP log records the run id."""
    from roll_exec import EventLog, Executor, PlanFailure
    from roll_exec.mcap_log import McapEventWriter
    from roll_exec.prolog import PrologEventStore
    from roll_learn.acquisition import ExperienceStore, Observer
    from roll_sim.demo import Session
    from roll_sim.robot import Robot
    from roll_sim.world import KitchenWorld

    store = ExperienceStore(folder)
    world = KitchenWorld(seed=seed)
    executor = Executor(tick=world.time_step, step=world.step,
                        events=EventLog([PrologEventStore(run), McapEventWriter(folder / "events.mcap", run)]))
    session = Session(world, executor, Robot(world, executor), Observer(run, experiences, store))
    try:
        with console.status(f"{run}: starting", spinner="dots") as status:
            def show_progress() -> None:
                kept = sum(c.kept for c in session.observer.counts.values())
                status.update(f"{run}: {executor.now:.0f} s simulated, {kept} episodes kept")

            executor.every(PROGRESS_PERIOD, show_progress)
            try:
                session.observed(plan(session.robot, seed), plan_name)
                outcome = "succeeded"
            except PlanFailure as failure:  # the robot's failure is a result of the run, not a crash
                outcome = f"failed: {type(failure).__name__}: {failure}"
            except (Exception, GeneratorExit) as error:  # a mistake in a plan's code: its log and summary are
                # kept all the same; GeneratorExit too, which a plan may raise though it is no Exception
                outcome = f"raised {type(error).__name__}: {error} ({where_raised(error, plan)})"
        return outcome, executor.now, session.observer
    finally:
        try:
            session.close()
        finally:
            store.close()


def _innermost(error: BaseException) -> str:
    frame = traceback.extract_tb(error.__traceback__)[-1]
    return f"{frame.filename}:{frame.lineno} in {frame.name}"


def where_raised(error: BaseException, plan: Plan) -> str:
    """`file:line in function` of the line of the plan's own file nearest to where it raised (the
    line its author can change), else of the innermost frame."""
    frames = traceback.extract_tb(error.__traceback__)
    try:
        plan_file = inspect.getsourcefile(plan)
    except TypeError:  # a lambda wrapping a built-in plan has a file; anything else may not
        plan_file = None
    own = [frame for frame in frames if plan_file and frame.filename == plan_file]
    frame = (own or frames)[-1]
    return f"{frame.filename}:{frame.lineno} in {frame.name}"


def experience_summary(observer: Observer) -> dict[str, dict[str, Any]]:
    return {name: {"episodes_kept": counts.kept, "episodes_discarded": counts.discarded,
                   "rows_stored": dict(counts.stored), "failed": counts.failed,
                   "failures": [{"experience": e, "task": t, "reason": r} for e, t, r in counts.failures]}
            for name, counts in observer.counts.items()}


def discard_if_unrecorded(folder: Path) -> bool:
    """Removes a run folder that holds nothing of its run (its runs.json, an empty log), so that
    no folder passes for a run that never began; True if it did."""
    files = {path.name: path for path in folder.iterdir()}
    log = files.get("events.mcap")
    if set(files) - {"runs.json", "events.mcap"} or (log is not None and log.stat().st_size > 0):
        return False
    for path in files.values():
        path.unlink()
    folder.rmdir()
    return True


def _stop(signum: int, frame: object) -> None:
    raise KeyboardInterrupt  # a terminated run closes its log as an interrupted one does


def run_command(
    plan: str = typer.Argument("table-setting", help="table-setting, pasta, or module:function (an async "
                                                     "function of robot and seed)", metavar="PLAN"),
    spec: list[Path] = typer.Option([default_spec()], "--spec", help="a spec file (.pl); repeatable"),
    experience: list[str] = typer.Option([], "--experience",
                                         help="a raw experience to acquire; repeatable (default: all the specs')"),
    seed: int = typer.Option(7, "--seed", min=0, max=2**32 - 1,
                             help="seed of the world and the plan: the same seed, the same log"),
    rounds: int = typer.Option(1, "--rounds", min=1, help="rounds of setting and clearing the table "
                                                          "(table-setting only; about 100 s simulated each)"),
    out: Path = typer.Option(Path("runs"), "--out", help="folder in which the run's own folder is made"),
    database: str = database_option(),
) -> None:
    """Runs a plan in the simulated kitchen while the specs' raw experiences are acquired in parallel.

    Writes OUT/RUN-ID/ with events.mcap, the experience class files and summary.json.
    """
    signal.signal(signal.SIGTERM, _stop)
    use_database(database)
    try:  # seconds of imports and spec loading come first: a Ctrl-C then is answered too
        from roll_learn.observe import RunRegistry, load_specs, raw_experiences_to_observe

        warnings_to_stderr("run")
        require_spec_files("run", spec)
        require_out_folder("run", out)
        plan_name, function = plan_function(plan, rounds)
        with user_mistakes("run"):
            experiences = raw_experiences_to_observe(load_specs(spec), experience)
    except KeyboardInterrupt:
        raise fail("run", "interrupted before the run began; nothing was written", 130) from None
    with user_mistakes("run"):
        run, folder = new_run_folder(out, run_id(plan_name, seed))
        RunRegistry(folder).claim(run, folder / "events.mcap")
        console = Console(stderr=True)
        wall = time.perf_counter()
        try:
            outcome, simulated, observer = run_plan(function, plan_name, run, folder, seed, experiences, console)
        except KeyboardInterrupt:
            if discard_if_unrecorded(folder):
                raise fail("run", "interrupted before anything was recorded; nothing was written", 130) from None
            raise fail("run", f"interrupted; what was recorded so far is in {folder}/", 130) from None
        except BaseException:
            discard_if_unrecorded(folder)
            raise
        summary = RunSummary(run, plan, seed, rounds, [str(s) for s in spec], outcome, round(simulated, 3),
                             round(time.perf_counter() - wall, 3), experience_summary(observer))
        summary.write(folder / "summary.json")
    for name, counts in summary.experiences.items():
        stored = ", ".join(f"{n} {derived}" for derived, n in counts["rows_stored"].items()) or "nothing"
        print(f"{name}: {counts['episodes_kept']} episodes kept, {counts['episodes_discarded']} discarded; "
              f"stored {stored}")
    print(f"run {run}: plan {outcome}, {simulated:.1f} s simulated in {summary.wall_seconds:.1f} s; "
          f"written to {folder}/")
    if outcome != "succeeded":
        raise typer.Exit(PROBLEMS_FOUND)


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("run")(run_command)
