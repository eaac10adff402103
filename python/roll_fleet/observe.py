"""Many robots' logs observed at once on Dask distributed, one log a task.

    roll observe runs/ --spec nav.pl --database postgresql://lab-db/roll --workers 8
    roll observe @logs.txt --spec nav.pl --database postgresql://lab-db/roll --scheduler tcp://10.0.0.5:8786

One log is one task: a log is observed as one run in one Prolog (the events of a run are
recognised in order and may not be split), its rows are stored in one transaction when it is
done (roll_learn.postgres_store.stored_together), so a task is also the unit that is retried
whole: a worker killed mid-log has stored nothing of it, and Dask runs the log again on another
worker. Each worker process holds its own SWI-Prolog with the specs loaded once, by the
WorkerPlugin `SpecsOnWorker`, not once a log.

The driver checks everything first (the specs, the experiences, the experience classes, the
run ids the folder holds), as the serial `roll observe` does, then hands the logs out. A log
that raises is reported by name and the others finish; a damaged one is reported with where
its damage starts, its intact part used.

dask and distributed are imported only here, and this module only when logs go to workers.
"""

from __future__ import annotations

import asyncio
import glob
import json
import logging
import os
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit
from urllib.request import url2pathname

from roll_learn.errors import RollError

STARTED_TOPIC = "roll-log-started"


# -- which logs ----------------------------------------------------------------------------------

def is_url(text: str) -> bool:
    return "://" in text


def expand_logs(arguments: Sequence[str]) -> list[str]:
    """The logs the arguments name: paths, globs, folders (every *.mcap below them, a folder of
    run folders included), `@list.txt` (one log a line; # starts a comment), fsspec URLs. A run
    folder itself (one holding events.mcap) stays as it is given: roll observe says to give its
    log, rather than taking whatever else lies in it."""
    logs: list[str] = []
    missing: list[str] = []
    for argument in arguments:
        if argument.startswith("@"):
            logs += _listed(Path(argument[1:]))
        elif is_url(argument):
            logs += _url_logs(argument)
        elif glob.has_magic(argument):
            found = sorted(glob.glob(argument, recursive=True))
            logs += found
            missing += [] if found else [argument]
        elif Path(argument).is_dir() and not (Path(argument) / "events.mcap").is_file():
            found = sorted(str(path) for path in Path(argument).rglob("*.mcap") if path.is_file())
            logs += found or [argument]  # a folder without logs is said to be no log, as before
        else:
            logs.append(argument)
    if missing:
        raise RollError(f"no log matches {', '.join(missing)}")
    return list(dict.fromkeys(logs))


def _listed(listing: Path) -> list[str]:
    try:
        lines = listing.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise RollError(f"@{listing}: the list of logs cannot be read ({error})") from None
    logs = [line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")]
    if not logs:
        raise RollError(f"@{listing} lists no log: write one log path or URL a line")
    # a relative path in the list is taken from the list's folder, as a user reads it
    return [log if is_url(log) or Path(log).is_absolute() else str(listing.parent / log) for log in logs]


def _url_logs(url: str) -> list[str]:
    if not glob.has_magic(url.split("://", 1)[1]):
        return [url]
    import fsspec

    filesystem, _, paths = fsspec.get_fs_token_paths(url)
    found = sorted(filesystem.unstrip_protocol(path) for path in paths)
    if not found:
        raise RollError(f"no log matches {url}")
    return found


def local_path(log: str) -> Path:
    """The path of a log given as a path or a file:// URL."""
    if log.startswith("file://"):
        return Path(url2pathname(urlsplit(log).path))
    return Path(log)


@contextmanager
def local_copy(log: str) -> Iterator[Path]:
    """A local path of the log: itself, or for a URL a copy in a temporary folder, removed after."""
    if not is_url(log) or log.startswith("file://"):
        yield local_path(log)
        return
    import fsspec

    folder = tempfile.mkdtemp(prefix="roll-log-")
    try:
        copy = Path(folder) / "log.mcap"
        try:
            with fsspec.open(log, "rb") as source, open(copy, "wb") as target:
                shutil.copyfileobj(source, target, 1 << 20)
        except ImportError as error:
            raise RollError(f"{log}: reading this kind of URL needs a package not installed here ({error})") from None
        except (OSError, ValueError) as error:
            raise RollError(f"{log} cannot be read: {error}") from None
        yield copy
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# -- one log: the task -------------------------------------------------------------------------

@dataclass
class LogResult:
    """What became of one log: done, retried, damaged (its intact part used) or failed."""

    log: str
    status: str = "done"
    run: str | None = None
    experiences: dict[str, dict[str, Any]] = field(default_factory=dict)  # raw → kept, discarded, stored
    warnings: list[str] = field(default_factory=list)
    damage: list[str] = field(default_factory=list)
    error: str | None = None
    database_gone: bool = False
    attempts: int = 1
    seconds: float = 0.0        # in the task, the store included
    store_seconds: float = 0.0  # of which storing the log's rows

    @property
    def rows(self) -> int:
        return sum(n for counts in self.experiences.values() for n in counts["stored"].values())

    def lines(self) -> list[str]:
        if self.error is not None:
            return [f"{self.log}: failed: {self.error}"]
        from roll_learn.observe import _count

        lines = []
        for name, counts in self.experiences.items():  # as roll_learn.observe.ObservedLog says it
            stored = ", ".join(f"{n} {derived}" for derived, n in counts["stored"].items()) or "nothing"
            failed = f"; {counts['failed']} left out by a failed abstraction" if counts["failed"] else ""
            lines.append(f"{self.log}: {name}: {_count(counts['kept'], 'episode')} kept, {counts['discarded']} "
                         f"discarded; stored {stored}{failed}")
        return lines


def observe_one(log: str, experiences: Sequence[str], out: str, run_id: str | None = None) -> LogResult:
    """Observes one log in this process (its Prolog holds the specs); never raises for the log's
    own faults: they are the result's `error`, so the other logs go on."""
    from roll_exec.mcap_log import NotAnMcapLog
    from roll_exec.prolog import PrologUnavailable, bridge
    from roll_exec.specs import SpecError
    from roll_learn.acquisition import ExperienceStore, LogNames, observe_log
    from roll_learn.observe import missing_names, names_used, reader_warnings, recorded_run_id
    from roll_learn.postgres_store import DatabaseUnavailable

    _announce(log)
    started = time.perf_counter()
    result = LogResult(log)
    try:
        with local_copy(log) as path:
            if not path.is_file():
                raise RollError(f"no such log: {log}")
            run = result.run = run_id or recorded_run_id(path)
            store = ExperienceStore(out)
            try:
                with reader_warnings() as damage, stored_together_of(store, experiences, run, recorded_robot(path)):
                    names = LogNames()  # gathered as the log is observed: the log is read once
                    observer = observe_log(path, experiences, store, run=run, source=log, names=names)
                    observed = time.perf_counter()
                result.store_seconds = time.perf_counter() - observed  # the log's rows written together
                result.damage = list(damage)
            finally:
                store.close()
                bridge("py_clear_run", run)  # the next log of this worker starts from an empty store
            result.experiences = {name: {"kept": c.kept, "discarded": c.discarded, "stored": dict(c.stored),
                                         "failed": c.failed} for name, c in observer.counts.items()}
            result.warnings = missing_names(names_used(experiences), names, Path(log))
            result.status = "damaged" if result.damage else "done"
    except DatabaseUnavailable as error:
        result.status, result.error, result.database_gone = "failed", str(error), True
    except (RollError, SpecError, NotAnMcapLog, PrologUnavailable, OSError) as error:
        result.status, result.error = "failed", str(error).splitlines()[0] if str(error) else type(error).__name__
    except Exception as error:  # a fault of roll's own: named, with where it arose, and the others go on
        where = traceback.extract_tb(error.__traceback__)[-1]
        result.status = "failed"
        result.error = f"{type(error).__name__}: {error} ({Path(where.filename).name}:{where.lineno})"
    result.seconds = time.perf_counter() - started
    return result


@contextmanager
def stored_together_of(store: Any, experiences: Sequence[str], run: str, robot: str | None) -> Iterator[None]:
    from roll_learn.acquisition import open_experience_classes
    from roll_learn.postgres_store import stored_together

    open_experience_classes(experiences, store)
    with stored_together(store.opened(), run=run, robot=robot):
        yield


def recorded_robot(path: Path) -> str | None:
    """The robot name a log records (`robot` in its roll.run metadata, or a roll.robot record), if any."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as stream:
            for record in make_reader(stream).iter_metadata():
                if record.name in ("roll.run", "roll.robot"):
                    name = record.metadata.get("robot") or record.metadata.get("name")
                    if name:
                        return name
    except Exception:  # a damaged log: the reader reports it; no robot name is no error
        return None
    return None


def _announce(log: str) -> None:
    """Tells the scheduler that this worker began the log: a log begun twice was retried."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return  # observed in this process, no cluster
    worker.log_event(STARTED_TOPIC, {"log": log, "pid": os.getpid(), "worker": worker.address})


# -- the worker plugin ---------------------------------------------------------------------------

def specs_plugin(specs: Sequence[str], database: str | None) -> Any:
    """The WorkerPlugin that loads the specs once a worker process (and sets its database)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class SpecsOnWorker(WorkerPlugin):
        name = "roll-specs"

        def __init__(self) -> None:
            self.specs = list(specs)
            self.database = database

        async def setup(self, worker: Any) -> None:
            if self.database:
                os.environ["ROLL_DATABASE"] = self.database
            else:  # a worker of an earlier observation with --database: its rows go to their spec's file now
                os.environ.pop("ROLL_DATABASE", None)
            # in the thread that runs the tasks: SWI-Prolog started on the worker's event loop
            # thread and then called from the task thread takes the worker process down
            await asyncio.wrap_future(worker.executors["default"].submit(_load_specs, self.specs))

    return SpecsOnWorker()


def _load_specs(specs: Sequence[str]) -> None:
    from roll_learn.observe import load_specs

    load_specs([Path(spec) for spec in specs])


# -- the driver ----------------------------------------------------------------------------------

@dataclass
class FleetObservation:
    results: list[LogResult]
    dashboard: str | None = None
    not_stored: list[str] = field(default_factory=list)
    tasks_seconds: float = 0.0  # from handing out the first log to the last result
    workers: int = 1

    @property
    def rows_stored(self) -> int:
        return sum(result.rows for result in self.results)

    def summary(self) -> dict[str, Any]:
        counts: dict[str, int] = {}
        for result in self.results:
            counts[result.status] = counts.get(result.status, 0) + 1
        return {"logs": [asdict(result) | {"rows": result.rows} for result in self.results],
                "counts": counts, "rows": self.rows_stored, "not_stored": self.not_stored,
                "workers": self.workers, "tasks_seconds": round(self.tasks_seconds, 3)}


def observe_fleet(logs: Sequence[str], specs: Sequence[Path], experiences: Sequence[str], out: Path, *,
                  workers: int | None = None, scheduler: str | None = None, database: str | None = None,
                  replace: bool = False, progress: Callable[[LogResult, int, int], None] | None = None,
                  client: Any = None, on_dashboard: Callable[[str], None] | None = None) -> FleetObservation:
    """Observes `logs` into `out` (or `database`) on a Dask cluster: `client`'s, the one at
    `scheduler`, or a LocalCluster of `workers` processes; `workers=1` without either observes
    them in this process, one after another. Checks come first, as for roll_learn.observe."""
    from roll_learn.postgres_store import overriding_database

    with overriding_database(database):
        return _observe_fleet(logs, specs, experiences, out, workers, scheduler, replace, progress, client,
                              on_dashboard)


def _observe_fleet(logs: Sequence[str], specs: Sequence[Path], experiences: Sequence[str], out: Path,
                   workers: int | None, scheduler: str | None, replace: bool,
                   progress: Callable[[LogResult, int, int], None] | None, client: Any,
                   on_dashboard: Callable[[str], None] | None) -> FleetObservation:
    from roll_learn.observe import load_specs, raw_experiences_to_observe

    chosen = raw_experiences_to_observe(load_specs(specs), experiences)
    missing = [log for log in logs if (not is_url(log) or log.startswith("file://")) and not local_path(log).is_file()]
    if missing:
        raise RollError(f"no such log: {', '.join(missing)}")
    claim = checked_runs(logs, out, replace)  # as the serial observe: the runs, then the classes, then the claim
    refuse_rewritten_files(chosen, out, many_writers=workers != 1 or scheduler is not None or client is not None)
    claim()
    spec_paths = [str(Path(spec).resolve()) for spec in specs]
    started = time.perf_counter()
    if client is None and scheduler is None and workers == 1:
        results = []
        for log in logs:
            results.append(observe_one(log, chosen, str(out)))
            if progress:
                progress(results[-1], len(results), len(logs))
        return _finished(results, None, time.perf_counter() - started, 1)
    with _client(client, scheduler, workers) as (dask_client, dashboard):
        if on_dashboard and dashboard:
            on_dashboard(dashboard)
        dask_client.register_plugin(specs_plugin(spec_paths, os.environ.get("ROLL_DATABASE")))
        started = time.perf_counter()
        results = _run_tasks(dask_client, logs, chosen, str(out.resolve()), progress)
        elapsed = time.perf_counter() - started
        count = len(dask_client.scheduler_info(n_workers=-1)["workers"])
    return _finished(results, dashboard, elapsed, count)


def _finished(results: list[LogResult], dashboard: str | None, seconds: float, workers: int) -> FleetObservation:
    gone = [result for result in results if result.database_gone]
    not_stored = [result.log for result in results if result.status == "failed"] if gone else []
    return FleetObservation(results, dashboard, not_stored, seconds, workers)


def _run_tasks(client: Any, logs: Sequence[str], experiences: Sequence[str], out: str,
               progress: Callable[[LogResult, int, int], None] | None) -> list[LogResult]:
    from distributed import as_completed

    # one task a log, keyed by its place so that two listings of a log name two tasks
    futures = client.map(observe_one, list(logs), experiences=list(experiences), out=out, pure=False,
                         key=[f"roll-observe-{i}" + "-" + os.urandom(4).hex() for i in range(len(logs))])
    log_of = {future.key: log for future, log in zip(futures, logs, strict=True)}
    by_log: dict[str, LogResult] = {}
    try:
        for done, future in enumerate(as_completed(futures), start=1):
            log = log_of[future.key]
            try:
                result = future.result()
            except Exception as error:  # the task itself was lost (its workers kept dying)
                result = LogResult(log, status="failed", error=f"{type(error).__name__}: {error}")
            by_log[log] = result
            if progress:
                progress(result, done, len(logs))
    except BaseException:
        client.cancel(futures, force=True)
        raise
    starts: dict[str, int] = {}
    for _, event in client.get_events(STARTED_TOPIC):
        starts[event["log"]] = starts.get(event["log"], 0) + 1
    results = [by_log[log] for log in logs]
    for result in results:
        result.attempts = max(1, starts.get(result.log, 1))
        if result.attempts > 1 and result.status == "done":
            result.status = "retried"
    return results


@contextmanager
def _client(client: Any, scheduler: str | None, workers: int | None) -> Iterator[tuple[Any, str]]:
    if client is not None:
        yield client, _dashboard(client)
        return
    for name in ("distributed", "tornado", "bokeh"):  # their INFO lines are no user's warnings
        logging.getLogger(name).setLevel(logging.ERROR)
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            with Client(scheduler, timeout="20s") as connected:
                yield connected, _dashboard(connected)
        except OSError as error:
            raise RollError(f"no Dask scheduler answers at {scheduler} ({error}): start one with `dask scheduler` "
                            "and workers with `dask worker ADDRESS`") from None
        return
    n = workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=50) as cluster, Client(cluster) as local:
        yield local, _dashboard(local)


def _dashboard(client: Any) -> str:
    """The dashboard's address, or the scheduler's where no dashboard is served (it needs bokeh)."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return f"none (the dashboard needs bokeh); the scheduler is at {client.scheduler.address}"
    return client.dashboard_link


def refuse_rewritten_files(experiences: Sequence[str], out: Path, many_writers: bool) -> None:
    """Opens every experience class once here, so a class that cannot be opened is refused before
    any log goes out; with many writers, a class that rewrites its file whole (CSV, ARFF, MCAP)
    is refused too: two workers would each write the file without the other's rows."""
    from roll_learn.experience_classes import ArffExperience, _RewrittenFile
    from roll_learn.observe import open_storage

    store = open_storage(experiences, out)
    try:
        rewritten = [name for name, opened in store._open.items() if isinstance(opened, _RewrittenFile | ArffExperience)]
    finally:
        store.close()
    if many_writers and rewritten:
        raise RollError(f"the experience class of {', '.join(rewritten)} rewrites its file whole, so logs observed on "
                        "several workers would overwrite each other's rows: store it with database_experience "
                        "(and --database), or observe with --workers 1")


def checked_runs(logs: Sequence[str], out: Path, replace: bool) -> Callable[[], None]:
    """The run ids of the local logs checked against each other and the folder's runs.json, as
    the serial observe does; returns what claims them. A URL's log is named by its URL, its run
    id read by its worker."""
    from roll_learn.observe import RunRegistry, _check_distinct, recorded_run_id

    local = [local_path(log) for log in logs if not is_url(log) or log.startswith("file://")]
    runs = [_safe_run(log, recorded_run_id) for log in local]
    known = [(log, run) for log, run in zip(local, runs, strict=True) if run is not None]
    _check_distinct([log for log, _ in known], [run for _, run in known])
    registry = RunRegistry(out)
    if not replace:
        for log, run in known:
            registry.check(run, log)

    def claim() -> None:
        for log, run in known:
            registry.claim(run, log)

    return claim


def _safe_run(log: Path, recorded_run_id: Callable[[Path], str]) -> str | None:
    """The log's run id; None for a log that cannot be opened: its task reports it by name."""
    try:
        return recorded_run_id(log)
    except Exception:
        return None


# -- what the command prints -------------------------------------------------------------------

def report(observation: FleetObservation, prog: str, summary_file: Path | None = None) -> int:
    """Prints each log's outcome and the warnings; writes the summary; the exit status (docs/cli.md)."""
    for result in observation.results:
        for line in result.lines():
            print(line)
        for warning in result.warnings:
            print(f"{prog}: warning: {warning}", file=sys.stderr)
        for damage in result.damage:
            print(f"{prog}: warning: {damage}", file=sys.stderr)
    summary = observation.summary()
    if summary_file is not None:
        summary_file.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    counts = summary["counts"]
    print(f"{prog}: {len(observation.results)} logs: " + ", ".join(f"{n} {status}" for status, n in counts.items())
          + f"; {observation.rows_stored} rows stored", file=sys.stderr)
    failed = [result for result in observation.results if result.status == "failed"]
    if observation.not_stored:
        gone = next(result for result in failed if result.database_gone)
        print(f"{prog}: {gone.error}; the logs not stored: {', '.join(observation.not_stored)}", file=sys.stderr)
    elif failed:
        print(f"{prog}: failed: {', '.join(result.log for result in failed)} (the errors above); the others "
              "were stored", file=sys.stderr)
    damaged = [result.log for result in observation.results if result.status == "damaged"]
    if damaged:
        print(f"{prog}: {', '.join(damaged)}: damaged; the episodes of the intact records were stored (the warnings "
              "above say where the damage starts)", file=sys.stderr)
    return 1 if failed or damaged or (observation.rows_stored == 0 and any(
        counts.get("failed") for result in observation.results for counts in result.experiences.values())) else 0
