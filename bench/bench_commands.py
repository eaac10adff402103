"""roll's commands as a user runs them, each a whole process from start-up to exit, against the
plain-Python extractor run the same way.

    python bench/bench_commands.py [--events N] [--seed S] [--runs R] [--before DIR]

`roll observe LOG --spec specs/navigation_time.pl` over the log of bench_offline.py (N events,
default 1M; written there once), `python bench/extractor.py LOG`, which finds the ten
experiences of bench/specs/ten_experiences.pl in it, and `python bench/polars_pipeline.py LOG`,
which finds the rows of navigation_time.pl's abstract experience with polars (when polars is
installed: bench/requirements.txt); its rows must be those roll stored, else the benchmark
fails. `roll --help`, `roll --version` and `roll models` beside. Each is run R times (default 3), the contenders taking turns, and the
least processor time (user and system, of all threads) of each is shown: the load of others on
a shared machine only ever adds to it. Peak memory, that of the run with the least time, is
shown for the passes over the log only: a child's peak counts the memory of this process at
the fork, more than a short command's own.

`--before DIR` runs the same commands with the roll of another checkout too (e.g. one made by
`git worktree add DIR COMMIT` or `git archive COMMIT | tar -x -C DIR`), in turn with this one,
so that both see the load of the same minutes.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import sqlite3
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from targets import figure, target

HERE = Path(__file__).parent
ROOT = HERE.parent
SPEC = ROOT / "specs" / "navigation_time.pl"
# roll's packages and where they are in a checkout (pyproject.toml's package-dir)
PACKAGES = {"roll_cli": "python/roll_cli", "roll_exec": "python/roll_exec", "roll_learn": "python/roll_learn",
            "roll_prolog": "prolog", "roll_sim": "sim", "roll_specs": "specs"}
ROLL = "import sys; from roll_cli.main import main; sys.argv[0] = 'roll'; main()"


@dataclass(frozen=True)
class Run:
    cpu: float  # seconds, user and system
    memory: float  # peak RSS, MB


def timed(command: list[str], env: dict[str, str] | None = None, cwd: Path | None = None) -> Run:
    """Runs `command` to its end; its processor time and peak memory, from the kernel's account
    of the child. Fails loudly if it fails."""
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=cwd)
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    stderr = process.stderr.read().decode() if process.stderr else ""
    if process.returncode != 0:
        raise SystemExit(f"FAILED: {' '.join(command)} exited with {process.returncode}:\n{stderr}")
    return Run(usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024)


def checkout_env(checkout: Path, scratch: Path) -> dict[str, str]:
    """An environment whose Python finds roll's packages in `checkout` before the installed ones."""
    packages = scratch / "packages"
    packages.mkdir()
    for name, where in PACKAGES.items():
        (packages / name).symlink_to(checkout.resolve() / where)
    return {**os.environ, "PYTHONPATH": str(packages)}


def least(runs: list[Run]) -> Run:
    return min(runs, key=lambda run: run.cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--events", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--runs", type=int, default=3, help="runs of each command, in turn; the least is shown")
    parser.add_argument("--before", type=Path, help="a checkout of an earlier roll, run in turn with this one")
    args = parser.parse_args()
    import bench_offline  # the log, written once for each size and seed

    log = bench_offline.log_file(args.events, args.seed)
    with tempfile.TemporaryDirectory(prefix="roll-bench-commands-") as folder:
        scratch = Path(folder)
        rolls = {"roll": dict(os.environ)}
        if args.before:
            rolls["before"] = checkout_env(args.before, scratch)
        store = models_store(scratch)
        results = measure(log, rolls, store, scratch, args.runs)
    report(results, args.events, log)


def models_store(scratch: Path) -> Path:
    """A store whose history records two learned models, as `roll models` lists them."""
    from roll_learn.model_files import HistoryEntry, ModelHistory

    store = scratch / "store"
    history = ModelHistory(store / "models")
    for n, problem in enumerate(("go2pose_time", "arm_choice"), start=1):
        history.append(HistoryEntry(problem, f"2026-01-01T1{n}:00:00", "registered", "first model", 0.4, None,
                                    24, 6, f"history/{problem}-1.skops"))
    return store


def measure(log: Path, rolls: dict[str, dict[str, str]], store: Path, scratch: Path,
            runs: int) -> dict[str, list[Run]]:
    """Every command of every roll, and the extractor, `runs` times, taking turns (the order
    turned about each round)."""
    commands: dict[str, tuple[list[str], dict[str, str]]] = {
        "extractor": ([sys.executable, str(HERE / "extractor.py"), str(log)], dict(os.environ))}
    if importlib.util.find_spec("polars") is not None:
        commands["polars"] = ([sys.executable, str(HERE / "polars_pipeline.py"), str(log),
                               str(scratch / "polars-rows.json")], dict(os.environ))
    else:
        print("  polars is not installed (pip install -r bench/requirements.txt): its pipeline is left out")
    for label, env in rolls.items():
        out = scratch / f"experiences-{label}"
        commands[f"{label} observe"] = ([sys.executable, "-c", ROLL, "observe", str(log), "--spec", str(SPEC),
                                         "--out", str(out), "--replace"], env)
        commands[f"{label} --help"] = ([sys.executable, "-c", ROLL, "--help"], env)
        commands[f"{label} --version"] = ([sys.executable, "-c", ROLL, "--version"], env)
        commands[f"{label} models"] = ([sys.executable, "-c", ROLL, "models", "--store", str(store)], env)
    results: dict[str, list[Run]] = {name: [] for name in commands}
    for round_ in range(runs):
        order = list(commands) if round_ % 2 == 0 else list(reversed(commands))
        for name in order:
            command, env = commands[name]
            results[name].append(timed(command, env=env, cwd=scratch))
        print(f"  round {round_ + 1}: " + ", ".join(f"{name} {results[name][-1].cpu:.2f} s" for name in commands),
              flush=True)
    if "polars" in commands:
        check_rows(scratch / "experiences-roll" / "navigation.sqlite", scratch / "polars-rows.json")
    return results


def check_rows(database: Path, polars_rows: Path) -> None:
    """roll's stored rows of navigation_time_abstract_exp are the polars pipeline's, to 1e-12."""
    theirs = {int(task): row for task, row in json.loads(polars_rows.read_text()).items()}
    with sqlite3.connect(database) as connection:
        mine = {task: list(row) for task, *row in connection.execute(
            "SELECT task, episode_begin, episode_end, begin_dist, begin_start_phi, begin_end_phi, "
            "end_navigation_time FROM navigation_time_abstract_exp")}
    wrong = sorted(task for task in {*mine, *theirs} if task not in mine or task not in theirs or not all(
        math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12) for a, b in zip(mine[task], theirs[task], strict=True)))
    if wrong or not mine:
        raise SystemExit(f"FAILED: roll and the polars pipeline disagree on {len(wrong)} of {len(mine)} rows, "
                         f"the first task {wrong[:1]}: roll {mine.get(wrong[0]) if wrong else None}, "
                         f"polars {theirs.get(wrong[0]) if wrong else None}")
    print(f"  {len(mine):,} rows of navigation_time_abstract_exp, equal in roll and the polars pipeline")


def report(results: dict[str, list[Run]], events: int, log: Path) -> None:
    extractor = least(results["extractor"])
    label = f"{events / 1e6:g}M"
    print(f"{log} ({log.stat().st_size / 1e6:.0f} MB), the least of {len(results['extractor'])} runs each, "
          "processor time of the whole process")
    for name in results:
        if name.endswith("observe"):
            run = least(results[name])
            figure(f"{name} --spec specs/navigation_time.pl", f"{run.cpu:.2f} s, {run.memory:.0f} MB, "
                   f"{run.cpu / extractor.cpu:.2f}x the extractor's",
                   f"extractor.py {extractor.cpu:.2f} s, {extractor.memory:.0f} MB")
    if "polars" in results:
        polars = least(results["polars"])
        figure("polars_pipeline.py (navigation_time's rows)", f"{polars.cpu:.2f} s, {polars.memory:.0f} MB")
    for name in results:
        if not name.endswith("observe") and name not in ("extractor", "polars"):
            run = least(results[name])
            figure(f"{name}", f"{run.cpu:.2f} s")
    observe = least(results["roll observe"])
    target(f"roll observe {label}: processor time over the extractor's", observe.cpu / extractor.cpu, 0.6, "x")
    if "polars" in results:
        target(f"roll observe {label}: processor time over the polars pipeline's",
               observe.cpu / least(results["polars"]).cpu, 0.8, "x")
    target(f"roll observe {label}: peak RSS", observe.memory, 400, " MB")
    target("roll --help: processor time", least(results["roll --help"]).cpu, 0.3, " s")
    target("roll --version: processor time", least(results["roll --version"]).cpu, 0.3, " s")
    target("roll models: processor time", least(results["roll models"]).cpu, 1.0, " s")


if __name__ == "__main__":
    main()
