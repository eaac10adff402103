"""Runs experience specs over recorded MCAP logs, including specs written after the recording.

    roll observe LOG.mcap [LOG.mcap ...] --spec SPEC.pl [--experience NAME] --out DIR
    python -m roll_learn.observe ...   (the same, as `roll-observe`)

Each log is observed as the run whose id it records, so a live run and a later pass over its
log store the same keys. Stored experiences are keyed by (run, task): two different logs of
one run id in one folder would replace each other's rows, so a folder remembers which log
each of its runs came from (`runs.json`) and a second log of a run id it holds is refused
before anything is stored (`--run-id` gives a log an id of its own, `--replace` lets it in).
Names the specs use that never occur in a log (routines, goals, tags, fluents, locals) are
reported as warnings: a misspelt name finds nothing rather than failing.
"""

from __future__ import annotations

import argparse
import difflib
import json
import logging
import os
import re
import shutil
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from roll_exec.mcap_log import McapEventReader, NotAnMcapLog
from roll_exec.prolog import PrologUnavailable, bridge, query_once
from roll_exec.specs import SpecError, load_spec
from roll_exec.values import shortened
from roll_ros2.bag import is_bag
from roll_ros2.reader import open_event_log

from .acquisition import Counts, ExperienceStore, LogNames, observe_log, open_experience_classes
from .errors import RollError
from .locks import locked
from .postgres_store import stored_together

RUNS_FILE = "runs.json"


class RunCollision(RollError):
    """A log records a run id that the output folder already holds from another log."""


# -- which experiences ------------------------------------------------------------------------

def load_specs(specs: Sequence[Path]) -> list[str]:
    """Loads every spec file; the names they define, in order. Raises SpecError."""
    return [name for spec in specs for name in load_spec(spec)]


def is_raw_experience(name: str) -> bool:
    return bool(bridge("py_is_raw_experience", name))


def raw_experiences_to_observe(defined: Sequence[str], requested: Sequence[str]) -> list[str]:
    """The requested raw experiences, or all the specs define when none is requested."""
    raw = [name for name in defined if is_raw_experience(name)]
    if not raw:
        raise RollError("the specs define no raw experience, so there is nothing to observe")
    unknown = [name for name in requested if name not in raw]
    derived = [name for name in unknown if name in defined]
    if derived:  # stored whenever its raw experience is observed
        name = derived[0]
        root = bridge("py_experience_chain", name)[0][0]
        raise RollError(f"{name} is an abstract experience: observe its raw experience {root}, whose episodes "
                        f"it is computed from and stored with; the raw experiences: {', '.join(raw)}")
    if unknown:
        raise RollError(f"no raw experience {', '.join(unknown)} in the specs; observe one of: {', '.join(raw)}")
    return list(requested) or raw


# -- run ids and the folder's runs ----------------------------------------------------------

class RunRegistry:
    """The runs whose experiences a folder holds, each with the log it came from (`runs.json`).

    Observing the same log again replaces its rows, as intended when a spec changed; a
    different log with a run id the folder already holds is refused, since its rows would
    silently replace the first log's.
    """

    def __init__(self, folder: Path) -> None:
        self.path = folder / RUNS_FILE
        self._runs: dict[str, str] = self._read()

    def _read(self) -> dict[str, str]:
        if not self.path.exists():
            return {}
        try:
            runs = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise RollError(f"{self.path} cannot be read ({error}); move it away to start the folder's list "
                            "of runs anew") from None
        if not isinstance(runs, dict) or not all(isinstance(v, str) for v in runs.values()):
            raise RollError(f"{self.path} is not a list of runs written by roll; move it away")
        return runs

    def check(self, run: str, log: Path) -> None:
        """Raises RunCollision when the folder holds `run` from another log."""
        earlier = self._runs.get(run)
        if earlier is not None and earlier != _identity(log):
            raise RunCollision(
                f"{log} records run id {run!r}, and {self.path.parent} already holds the experiences of run "
                f"{run!r} from {earlier}: storing them would replace those rows. Observe it into another "
                "folder, give it an id of its own with --run-id, or pass --replace if it is the same recording")

    def claim(self, run: str, log: Path, *, replace: bool = True) -> None:
        """Records that the folder holds `run` from `log` (see `claim_all`)."""
        self.claim_all([(run, log)], replace=replace)

    def claim_all(self, claims: Sequence[tuple[str, Path]], *, replace: bool) -> None:
        """Records that the folder holds each run from its log, all or none: unless `replace`, a
        run another process claimed from another log since this list was read is refused with
        RunCollision. The list is read again and written under its lock, so of two processes
        claiming at once neither loses the other's runs, and one of two claims of a run is refused."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with locked(self.path):
            self._runs = self._read()
            if not replace:
                for run, log in claims:
                    self.check(run, log)
            self._runs.update((run, _identity(log)) for run, log in claims)
            partial = self.path.with_suffix(".json.partial")
            partial.write_text(json.dumps(self._runs, indent=1, sort_keys=True) + "\n", encoding="utf-8")
            os.replace(partial, self.path)  # a run killed while writing leaves the old list whole


def _identity(log: Path) -> str:
    return str(log.resolve())


def recorded_run_id(log: Path) -> str:
    """The run id an MCAP log records (its `roll.run` metadata)."""
    with reader_warnings(), open_event_log(log) as reader:  # the pass that observes the log reports damage, once
        return reader.run


# -- names the specs use and the log never shows ----------------------------------------------

class _Collected(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@contextmanager
def reader_warnings(passed_on: bool = False) -> Iterator[list[str]]:
    """The warnings the MCAP reader gives about a damaged log meanwhile; shown too if `passed_on`."""
    reader_log = logging.getLogger(McapEventReader.__module__)
    collected = _Collected()
    reader_log.addHandler(collected)
    propagate, reader_log.propagate = reader_log.propagate, passed_on and reader_log.propagate
    try:
        yield collected.messages
    finally:
        reader_log.removeHandler(collected)
        reader_log.propagate = propagate


# The anchors and sources of a raw experience that name something a run must show, with the
# kind of name: (functor, argument holding the name, kind).
_NAME_USES = {"routine_execution": (0, "routine"), "goal_achievement": (0, "goal"), "tagged": (0, "tag"),
              "named": (0, "task"), "child": (1, "task"), "descendant": (1, "task"),
              "fluent": (0, "fluent"), "local": (1, "local"), "arg": (1, "local")}


@dataclass(frozen=True)
class NameUse:
    experience: str
    kind: str  # routine, goal, tag, task (of any kind), fluent or local
    name: str
    written: str  # as the spec writes it, e.g. routine_execution(grpi)


def names_used(experiences: Sequence[str]) -> list[NameUse]:
    """Every routine, goal, tag, task, fluent and local the raw experiences name, anywhere in
    their automata and handling, in spec order, each once."""
    found = query_once(
        "findall(_E-_P, ( member(_E, Exps), roll_spec:spec(_E, raw(_R, _H), _), sub_term(_T, raw(_R, _H)), "
        "compound(_T), ground(_T), functor(_T, _F, _), memberchk(_F, Functors), roll_events:py_value(_T, _P) ), L)",
        {"Exps": list(experiences), "Functors": list(_NAME_USES)})["L"]
    uses: list[NameUse] = []
    for experience, term in found:
        functor, *args = term
        position, kind = _NAME_USES[functor]
        if position < len(args) and isinstance(args[position], str):
            use = NameUse(experience, kind, args[position], _written(term))
            if use not in uses:
                uses.append(use)
    return uses


def _written(term: object) -> str:
    if isinstance(term, tuple):
        functor, *args = term
        return f"{functor}({', '.join(_written(a) for a in args)})"
    return str(term)


def missing_names(uses: Sequence[NameUse], names: LogNames, log: Path) -> list[str]:
    """A warning for each name the specs use that the log never shows, with the nearest it does."""
    warnings = []
    for use in uses:
        shown = _shown(use.kind, names)
        if use.name in shown:
            continue
        what = {"task": "task", "local": "local variable"}.get(use.kind, use.kind)
        warnings.append(f"{_where(use)}: {use.experience}: {use.written}: no {what} {use.name} occurs in "
                        f"{log}{names_shown(use.name, shown, what)}")
    return warnings


def names_shown(name: str, shown: set[str], what: str) -> str:
    """` (its WHATs: a, b, ...); did you mean b?`: what a log shows instead of `name`."""
    near = difflib.get_close_matches(name, sorted(shown), n=1)
    listing = ", ".join(shortened(name, 60) for name in sorted(shown)[:12]) + (", ..." if len(shown) > 12 else "") \
        if shown else "none"
    return f" (its {what}s: {listing})" + (f"; did you mean {near[0]}?" if near else "")


def _shown(kind: str, names: LogNames) -> set[str]:
    if kind == "fluent":
        return names.fluents
    if kind == "local":
        return names.locals
    if kind == "task":
        return set().union(*names.tasks.values()) if names.tasks else set()
    return names.tasks.get(kind, set())


def _where(use: NameUse) -> str:
    """file:line of the name: the first line naming it from where its experience begins (the
    stored spec keeps the term's line only)."""
    file, line = bridge("py_spec_source", use.experience)
    word = re.compile(rf"(?<![\w']){re.escape(use.name)}(?![\w'])")
    try:
        lines = Path(file).read_text(encoding="utf-8").splitlines()
    except OSError:
        return f"{file}:{line}"
    found = next((number for number, text in enumerate(lines[line - 1:], start=line) if word.search(text)), line)
    return f"{file}:{found}"


# -- observing --------------------------------------------------------------------------------

@dataclass
class ObservedLog:
    """What observing one log found; `damage` the reader's warnings about a damaged log (its
    intact records were observed), `warnings` the names the specs use that it never shows."""

    log: Path
    run: str
    counts: dict[str, Counts]
    warnings: list[str]
    damage: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        lines = []
        for name, counts in self.counts.items():
            stored = ", ".join(f"{n} {derived}" for derived, n in counts.stored.items()) or "nothing"
            failed = f"; {counts.failed} left out by a failed abstraction" if counts.failed else ""
            lines.append(f"{self.log}: {name}: {_count(counts.kept, 'episode')} kept, {counts.discarded} discarded; "
                         f"stored {stored}{failed}")
        return lines


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


@dataclass
class Observation:
    logs: list[ObservedLog]

    @property
    def rows_stored(self) -> int:
        return sum(n for log in self.logs for counts in log.counts.values() for n in counts.stored.values())

    @property
    def damaged(self) -> list[Path]:
        return [log.log for log in self.logs if log.damage]

    @property
    def failures(self) -> list[tuple[str, int, str]]:
        """The first failures of each log's experiences (Counts keeps the first ones)."""
        return [failure for log in self.logs for counts in log.counts.values() for failure in counts.failures]

    @property
    def failed(self) -> int:
        """Episodes an abstraction failed on, in all."""
        return sum(counts.failed for log in self.logs for counts in log.counts.values())

    def everything_failed(self) -> bool:
        """Nothing stored, and not for want of episodes: every abstraction failed."""
        return self.rows_stored == 0 and self.failed > 0


def observe(logs: Sequence[Path], specs: Sequence[Path], experiences: Sequence[str], out: Path,
            run_id: str | None = None, replace: bool = False) -> Observation:
    """Observes every log as the run it records (or `run_id`, for one log) into `out`.

    Every check comes first: specs, experiences, logs, run ids, the experience classes; then
    nothing is stored, and no run claimed, when one of them fails.
    """
    chosen = raw_experiences_to_observe(load_specs(specs), experiences)
    missing = [str(log) for log in logs if not (log.is_file() or is_bag(log))]
    if missing:
        raise RollError(f"no such log: {', '.join(missing)}")
    if run_id is not None and len(logs) != 1:
        raise RollError("--run-id names the run of one log; observe the logs one at a time to give each its id")
    runs = [run_id or recorded_run_id(log) for log in logs]
    _check_distinct(logs, runs)
    registry = RunRegistry(out)
    if not replace:
        for log, run in zip(logs, runs, strict=True):
            registry.check(run, log)
    uses = names_used(chosen)
    store = open_storage(chosen, out)
    observed = []
    try:
        # from here on rows of the runs may be stored: the claims stay
        registry.claim_all(list(zip(runs, logs, strict=True)), replace=replace)
        for log, run in zip(logs, runs, strict=True):
            names = LogNames()  # gathered as the log is observed: the log is read once
            # a log's rows are stored when it is done, in one transaction (PostgreSQL) or one a table
            with reader_warnings(passed_on=True) as damage, stored_together(store.opened(), run=run):
                observer = observe_log(log, chosen, store, run=run, names=names)
            observed.append(ObservedLog(log, run, observer.counts, missing_names(uses, names, log), damage))
    finally:
        store.close()
    return Observation(observed)


def open_storage(experiences: Sequence[str], out: Path) -> ExperienceStore:
    """The store under `out` with every experience class the experiences store into opened.

    A class that cannot be opened is refused before the folder claims any run, and a folder
    made for this observation is taken away again: nothing was stored in it.
    """
    made = _first_missing(out)
    store = ExperienceStore(out)
    try:
        open_experience_classes(experiences, store)
    except BaseException:
        store.close()
        if made is not None:
            shutil.rmtree(made, ignore_errors=True)
        raise
    return store


def _first_missing(folder: Path) -> Path | None:
    """The outermost of `folder` and its parents that does not exist yet, if any."""
    missing = None
    for path in (folder, *folder.parents):
        if path.exists():
            return missing
        missing = path
    return missing


def _check_distinct(logs: Sequence[Path], runs: Sequence[str]) -> None:
    first: dict[str, Path] = {}
    for log, run in zip(logs, runs, strict=True):
        if run in first and _identity(first[run]) != _identity(log):
            raise RunCollision(f"{first[run]} and {log} both record run id {run!r}: observed into one folder, the "
                               "second would replace the rows of the first. Observe them into different folders, "
                               "or one at a time with --run-id")
        first.setdefault(run, log)


# -- roll-observe ---------------------------------------------------------------------------

def report(observation: Observation, out: Path, prog: str) -> int:
    """Prints what was observed and the warnings; the exit status."""
    for observed in observation.logs:
        for line in observed.lines():
            print(line)
        for warning in observed.warnings:
            print(f"{prog}: warning: {warning}", file=sys.stderr)
    if observation.everything_failed():
        experience, task, reason = observation.failures[0]
        print(f"{prog}: nothing was stored in {out}: every abstraction failed "
              f"({_count(observation.failed, 'episode')}; "
              f"the first, task {task} of {experience}: {reason})", file=sys.stderr)
        return 1
    if observation.damaged:
        print(f"{prog}: {', '.join(map(str, observation.damaged))}: damaged; the episodes of the intact records "
              "were stored (the warnings above say where the damage starts)", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None, prog: str = "roll-observe") -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("logs", type=Path, nargs="+", help="MCAP logs written by roll")
    parser.add_argument("--spec", type=Path, action="append", required=True, help="a spec file (.pl); repeatable")
    parser.add_argument("--experience", action="append", default=[],
                        help="a raw experience to observe; repeatable (default: every raw experience of the specs)")
    parser.add_argument("--out", type=Path, default=Path("experiences"),
                        help="folder for the experience classes (default: experiences)")
    parser.add_argument("--run-id", help="the run id to store one log's experiences under (default: the log's own)")
    parser.add_argument("--replace", action="store_true",
                        help="let a log replace the rows of a run the folder holds from another log")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format=f"{prog}: warning: %(message)s")
    try:
        observation = observe(args.logs, args.spec, args.experience, args.out, args.run_id, args.replace)
    except SpecError as error:
        print(f"{prog}: the spec was refused:\n{error}", file=sys.stderr)
        return 2
    except (RollError, PrologUnavailable, NotAnMcapLog, OSError) as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 2
    return report(observation, args.out, prog)


if __name__ == "__main__":
    sys.exit(main())
