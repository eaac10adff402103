"""The process's SWI-Prolog, with roll's modules loaded, and the event sink that feeds it.

Prolog starts on the first call of `prolog()`, not on import. janus-swi needs to know where
SWI-Prolog lives; when SWI_HOME_DIR is not set it is asked from the `swipl` beside this
Python (the venv's) or on PATH.
"""

from __future__ import annotations

import functools
import logging
import os
import shutil
import subprocess
import sys
from importlib.resources import files
from pathlib import Path
from types import ModuleType
from typing import Any

from .events import Event
from .values import shortened

MODULES = ("events", "environment", "anchoring", "automata", "abstraction", "spec", "python_functions", "retention",
           "bridge")

log = logging.getLogger(__name__)


class PrologUnavailable(RuntimeError):
    """SWI-Prolog or janus-swi cannot be started."""


def swipl_executable() -> str | None:
    """The `swipl` beside this Python (the venv's, which janus-swi was built against), else on PATH."""
    beside_python = Path(sys.executable).with_name("swipl")
    return str(beside_python) if beside_python.exists() else shutil.which("swipl")


def _swipl_home() -> str | None:
    swipl = swipl_executable()
    if swipl is None:
        return None
    dump = subprocess.run([swipl, "--dump-runtime-variables"], capture_output=True, text=True, check=False)
    for line in dump.stdout.splitlines():
        if line.startswith("PLBASE="):
            return line.split('"')[1]
    return None


@functools.cache
def prolog() -> ModuleType:
    """janus_swi, with roll's Prolog modules loaded."""
    if "SWI_HOME_DIR" not in os.environ:
        home = _swipl_home()
        if home is None:
            raise PrologUnavailable("SWI-Prolog 9.2 or newer is needed: run `make setup` or put swipl on PATH")
        os.environ["SWI_HOME_DIR"] = home
    try:
        import janus_swi as janus
    except ImportError as error:
        raise PrologUnavailable(f"janus-swi is not installed: {error}") from error
    for module in MODULES:
        janus.query_once("atom_string(F, S), use_module(F)", {"S": prolog_file(module)})
    return janus


def prolog_file(module: str) -> str:
    """Path of one of roll's Prolog modules, inside the installed package."""
    return str(files("roll_prolog") / f"{module}.pl")


_RAISE = object()


def bridge(predicate: str, *inputs: Any, fail: Any = _RAISE) -> Any:
    """The result of `roll_bridge:predicate(*inputs, Result)`: how roll's Python calls Prolog.

    `prolog/bridge.pl` is the one module Python calls; it checks the values it is given once.
    When the predicate fails, `fail` is returned if given, else janus raises PrologError.
    """
    if fail is _RAISE:
        return prolog().apply_once("roll_bridge", predicate, *inputs)
    return prolog().apply_once("roll_bridge", predicate, *inputs, fail=fail)


def query_once(goal: str, bindings: dict[str, Any] | None = None) -> dict[str, Any]:
    """One solution of a Prolog question `goal` with `bindings` as inputs; raises on failure."""
    answer = prolog().query_once(goal, bindings or {})
    if not answer.pop("truth"):
        raise RuntimeError(f"Prolog goal failed: {goal}")
    return answer


@functools.cache
def janus_overcounts_tuples() -> bool:
    """Whether janus gives the elements of the tuples it makes a reference too many, so that
    nothing inside a tuple it hands to Python is ever freed: janus-swi 1.5.3 as published does
    (janus.c, py_from_prolog: Py_INCREF before PyTuple_SetItem); `make setup` builds it with
    scripts/janus-tuple-references.patch, which does not. A number janus makes inside a tuple
    then has the references of one it makes inside a list."""
    janus = prolog()
    in_tuple = janus.query_once("X = -(0.123456789)")["X"]
    in_list = janus.query_once("X = [0.123456789]")["X"]
    return sys.getrefcount(in_tuple[0]) > sys.getrefcount(in_list[0])


@functools.cache
def warn_if_janus_leaks() -> bool:
    """Warns, once, and returns True, when the janus installed keeps what it puts in tuples
    (an observer asks when it starts)."""
    if not janus_overcounts_tuples():
        return False
    log.warning("this janus-swi never frees what it puts in the tuples it hands to Python, so a long "
                "observation keeps growing (about 19 MB a million events): run `make setup`, which builds it "
                "fixed (scripts/install-janus.sh, with SWI-Prolog's swipl first on PATH)")
    return True


class PrologEventStore:
    """An event sink storing each batch in Prolog's event store, one bridge call a batch.

    Events out of time order, repeated, or ending a task that never began are not stored;
    the first PROBLEMS_KEPT are logged as warnings and kept in `problems`, the others counted
    in `problems_count` (one event far in the future puts every later one out of order: a
    warning for each of a million events would bury the first).
    """

    PROBLEMS_KEPT = 20

    def __init__(self, run: str) -> None:
        self.run = run
        self.problems: list[str] = []
        self.problems_count = 0
        bridge("py_clear_run", run)

    def write_batch(self, events: list[Event]) -> None:
        for problem in bridge("py_ingest", self.run, events):
            self.problems_count += 1
            if self.problems_count <= self.PROBLEMS_KEPT:
                problem = shortened(problem)  # it quotes the event, whose value may be megabytes
                log.warning("%s", problem)
                self.problems.append(problem)
            elif self.problems_count == self.PROBLEMS_KEPT + 1:
                log.warning("run %s: more events than the %d above are not stored; they are counted, not shown",
                            self.run, self.PROBLEMS_KEPT)

    def close(self) -> None:
        pass
