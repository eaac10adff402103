"""Offline recognition: roll over a recorded MCAP log, against a plain Python extractor.

    python bench/bench_offline.py [--events N] [--large] [--seed S]

A robot's day (robot_log.py) of N events (default 1M) is written once to an MCAP log with
roll's writer and kept in the temp folder for the next run. Then, each in a fresh process
whose peak memory is its own: roll's observe_log of the ten raw experiences of
specs/ten_experiences.pl, its rows stored in SQLite (read back, after the memory is measured, for
the comparison), and extractor.py, which finds the same episodes
in plain Python. Both are timed from the file to the episodes, in processor time (of all
threads), which on a shared machine varies far less with the load of others than the time on
the clock; the clock is shown beside, and roll's may be the shorter when it reads the log in a
thread of its own. Their episodes, counts and stored rows must be equal, else the benchmark fails.
Then `--pairs` - 1 more runs of the two, timed only, side by side, the first of them alternating;
the ratio of processor times is that of the median pair, since the load of others moves by
tens of percent within minutes. `--large` does the same for 10N events, once, and compares
roll's time and memory with those of two runs over the N-event log, just before and just after
it, so that both sides of the ratio see the load of the same minutes.
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import extractor
import robot_log
from targets import figure, peak_rss_mb, target

HERE = Path(__file__).parent
SPEC = HERE / "specs" / "ten_experiences.pl"
RUN = "bench_offline"


def row_name(experience: str) -> str:
    return experience.removesuffix("_exp") + "_row"


# ----------------------------------------------------------------------------------------
# The log, written once for each size, seed and version of the generator and the writer

def log_file(count: int, seed: int) -> Path:
    from roll_exec import mcap_log

    sources = b"".join(Path(f).read_bytes() for f in (robot_log.__file__, mcap_log.__file__))
    version = hashlib.sha256(sources).hexdigest()[:12]
    folder = Path(tempfile.gettempdir()) / "roll-bench"
    folder.mkdir(exist_ok=True)
    path = folder / f"day-{count}-seed{seed}-{version}.mcap"
    if not path.exists():
        start = time.perf_counter()
        partial = path.with_suffix(".partial")
        written = robot_log.write_log(partial, count, seed)
        partial.rename(path)
        print(f"  wrote {written:,} events to {path} in {time.perf_counter() - start:.1f} s")
    return path


# ----------------------------------------------------------------------------------------
# The two contenders, each run in a child process

def roll_child(log: Path, with_episodes: bool) -> dict[str, Any]:
    """observe_log storing the rows in SQLite, timed, its peak memory taken; then, untimed, the rows
    read back from the file, and the raw episodes if asked."""
    from roll_exec.specs import load_spec
    from roll_learn.acquisition import ExperienceStore, observe_log

    load_spec(SPEC)
    names = list(extractor.EXPERIENCES)
    with tempfile.TemporaryDirectory() as folder:
        cpu, start = time.process_time(), time.perf_counter()
        observer = observe_log(log, names, ExperienceStore(folder), run=RUN)
        cpu, seconds = time.process_time() - cpu, time.perf_counter() - start
        memory = peak_rss_mb()
        stored = {name: observer.store[row_name(name)].retrieve() for name in names}
        observer.store.close()
    rows = {name: {e.key[1]: (e.begin_time, e.end_time, e.begin, e.end, e.provenance.tasks) for e in experiences}
            for name, experiences in stored.items()}
    rows_mb = sum(experience_size(e) for experiences in stored.values() for e in experiences) / 2**20
    counts = {name: (c.kept, c.discarded) for name, c in observer.counts.items()}
    episodes = raw_episodes(log, names) if with_episodes else None
    return {"cpu": cpu, "seconds": seconds, "memory": memory, "counts": counts, "rows": rows, "episodes": episodes,
            "rows_mb": rows_mb, "store_size": store_size(observer)}


def store_size(observer: Any) -> tuple | None:
    """(tasks, chunks, changes) the Prolog store holds after the observer's last forgetting,
    where the observer says it."""
    size = getattr(observer, "store_size", None)
    return tuple(size()) if callable(size) else size


def experience_size(experience: Any) -> int:
    """About the bytes one stored experience holds; the chain of specs its provenance names is
    shared by all and not counted."""
    provenance = experience.provenance
    return (sys.getsizeof(experience) + sys.getsizeof(experience.__dict__) + value_size(experience.key)
            + value_size(experience.begin) + value_size(experience.end) + sys.getsizeof(provenance)
            + sys.getsizeof(provenance.__dict__) + value_size(provenance.tasks) + value_size(provenance.time_span))


def value_size(value: Any) -> int:
    """Bytes of a value and what it holds, each object counted where it is referred to."""
    size = sys.getsizeof(value)
    if isinstance(value, dict):
        size += sum(value_size(key) + value_size(item) for key, item in value.items())
    elif isinstance(value, list | tuple):
        size += sum(value_size(item) for item in value)
    return size


def raw_episodes(log: Path, names: list[str]) -> dict[str, dict[Any, tuple]]:
    """Every raw episode with its data and reaction, as Prolog answers roll_automata:episode/3
    over the whole log. An observer forgets what its open episodes no longer need, so the log
    is stored again here, every event kept, in batches cut where the time changes."""
    from roll_exec.mcap_log import read_events
    from roll_exec.prolog import PrologEventStore, query_once
    from roll_learn.acquisition import observed_batches

    _, events = read_events(log)
    store = PrologEventStore(RUN + "_whole")
    for batch in observed_batches([events], 5000):
        store.write_batch(batch)
    del events
    episodes = {}
    for name in names:
        terms = query_once("findall(_E, roll_automata:episode(R, X, _E), _Es), "
                           "maplist(roll_events:py_value, _Es, Es)", {"R": store.run, "X": name})["Es"]
        episodes[name] = {term[1]: term for term in terms}
    return episodes


def extractor_child(log: Path, with_episodes: bool) -> dict[str, Any]:
    cpu, start = time.process_time(), time.perf_counter()
    events, found = extractor.extract(str(log))
    cpu, seconds = time.process_time() - cpu, time.perf_counter() - start
    return {"cpu": cpu, "seconds": seconds, "memory": peak_rss_mb(), "events": events,
            "counts": {name: (e.kept, e.discarded) for name, e in found.items()},
            "rows": {name: e.rows for name, e in found.items()},
            "episodes": {name: e.episodes for name, e in found.items()} if with_episodes else None}


CHILDREN = {"roll": roll_child, "extractor": extractor_child}


def in_child(kind: str, log: Path, with_episodes: bool) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "result.pickle"
        subprocess.run([sys.executable, __file__, "--child", kind, str(log), str(out), str(int(with_episodes))],
                       check=True)
        return pickle.loads(out.read_bytes())


# ----------------------------------------------------------------------------------------
# Equal results, or a loud failure

def differences(roll: dict[str, Any], baseline: dict[str, Any]) -> list[str]:
    problems = []
    for name in extractor.EXPERIENCES:
        if roll["counts"][name] != baseline["counts"][name]:
            problems.append(f"{name}: roll kept/discarded {roll['counts'][name]}, "
                            f"the extractor {baseline['counts'][name]}")
        for what in ("episodes", "rows"):
            if roll[what] is None or baseline[what] is None:
                continue
            mine, theirs = roll[what][name], baseline[what][name]
            keys = sorted({*mine, *theirs}, key=str)
            wrong = [key for key in keys if mine.get(key) != theirs.get(key)]
            if wrong:
                key = wrong[0]
                problems.append(f"{name}: {len(wrong)} of {len(keys)} {what} differ, the first {key!r}:\n"
                                f"    roll:      {_short(mine.get(key))}\n    extractor: {_short(theirs.get(key))}")
    return problems


def _short(value: Any, limit: int = 1500) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + " ..."


def timing(result: dict[str, Any], count: int) -> str:
    return (f"{result['cpu']:.1f} s processor ({count / result['cpu']:,.0f} events/s), {result['seconds']:.1f} s clock, "
            f"peak RSS {result['memory']:.0f} MB")


def episode_count(result: dict[str, Any]) -> int:
    return sum(kept + discarded for kept, discarded in result["counts"].values())


def measure(count: int, seed: int, with_episodes: bool = True,
            beside: Path | None = None) -> tuple[dict[str, Any], dict[str, Any], list[dict[str, Any]]]:
    """Roll and the extractor over the log of `count` events; fails unless they agree: their
    stored rows and counts, and with `with_episodes` every raw episode. Roll also observes the
    log `beside`, if given, just before and just after its run (timed only): those two runs."""
    log = log_file(count, seed)
    baseline = in_child("extractor", log, with_episodes)
    around = [in_child("roll", beside, False)] if beside else []
    roll = in_child("roll", log, with_episodes)
    around += [in_child("roll", beside, False)] if beside else []
    problems = differences(roll, baseline)
    if problems:
        print("\n".join(problems))
        raise SystemExit(f"FAILED: roll and the extractor disagree over {log}")
    episodes = episode_count(roll)
    count = baseline["events"]
    compared = "episodes, rows and counts" if with_episodes else "rows and counts"
    print(f"{count:,} events ({log.stat().st_size / 1e6:.0f} MB of MCAP), {episodes:,} episodes of "
          f"10 raw experiences, {compared} equal in roll and the extractor")
    figure("roll, observe_log storing its rows in SQLite", timing(roll, count),
           f"pure-Python extractor {timing(baseline, count)}")
    figure("of roll's memory", f"the rows (stored in SQLite, read back after) about {roll['rows_mb']:.0f} MB; the Prolog store after the "
           f"last forgetting (tasks, chunks, changes) {roll['store_size']}")
    return roll, baseline, around


def timed_pairs(count: int, seed: int, first: tuple[dict[str, Any], dict[str, Any]],
                pairs: int) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """`first` and `pairs - 1` more runs of roll and the extractor, timed only, one after the
    other, which of the two goes first alternating: the load of others on a shared machine
    moves by tens of percent within minutes, and a pair run side by side sees the same load."""
    log = log_file(count, seed)
    runs = [first]
    for pair in range(1, pairs):
        kinds = ("extractor", "roll") if pair % 2 else ("roll", "extractor")
        results = {kind: in_child(kind, log, False) for kind in kinds}
        runs.append((results["roll"], results["extractor"]))
    return runs


def median_pair(runs: list[tuple[dict[str, Any], dict[str, Any]]]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The pair whose ratio of processor times is the median."""
    return sorted(runs, key=lambda pair: pair[0]["cpu"] / pair[1]["cpu"])[len(runs) // 2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--events", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--pairs", type=int, default=3,
                        help="runs of roll and the extractor, side by side, whose median ratio is taken (odd)")
    parser.add_argument("--large", action="store_true", help="also a log ten times longer (takes many minutes)")
    args = parser.parse_args()
    if args.pairs < 1:
        parser.error("--pairs is at least 1")
    roll, baseline, _ = measure(args.events, args.seed)
    runs = timed_pairs(args.events, args.seed, (roll, baseline), args.pairs)
    roll, baseline = median_pair(runs)
    label = f"{args.events / 1e6:g}M"
    figure("roll's time over the extractor's", f"{roll['cpu'] / baseline['cpu']:.2f}x in processor time, "
           f"{roll['seconds'] / baseline['seconds']:.2f}x on the clock (the median of {len(runs)} pairs: "
           + ", ".join(f"{r['cpu']:.1f} s / {b['cpu']:.1f} s" for r, b in runs) + ")")
    target(f"offline {label}: roll's processor time over the extractor's", roll["cpu"] / baseline["cpu"], 0.5, "x")
    target(f"offline {label}: roll's peak RSS", max(r["memory"] for r, _ in runs), 400, " MB")
    if args.large:
        # Every raw episode of the large log would need its whole store held once more: rows only.
        # It is compared with runs of the N-event log just before and just after it, which see
        # the load of the same minutes, not with the pairs of minutes before.
        large, _, around = measure(10 * args.events, args.seed, with_episodes=False,
                                   beside=log_file(args.events, args.seed))
        label10 = f"{10 * args.events / 1e6:g}M"
        small_cpu = sum(run["cpu"] for run in around) / len(around)
        small_memory = sum(run["memory"] for run in around) / len(around)
        figure(f"roll over the {label} log just before and just after the {label10} one",
               ", ".join(f"{run['cpu']:.1f} s, {run['memory']:.0f} MB" for run in around))
        target(f"offline {label10} over {label}: roll's processor time", large["cpu"] / small_cpu, 10.5, "x")
        target(f"offline {label10} over {label}: roll's peak RSS", large["memory"] / small_memory, 1.2, "x")


if __name__ == "__main__":
    if len(sys.argv) == 6 and sys.argv[1] == "--child":
        _, _, kind, log, out, with_episodes = sys.argv
        Path(out).write_bytes(pickle.dumps(CHILDREN[kind](Path(log), with_episodes == "1")))
    else:
        main()
