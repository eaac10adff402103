"""The baseline of bench_offline.py: a straightforward pure-Python extractor of the episodes
of bench/specs/ten_experiences.pl from an MCAP log.

It reads the log with the `mcap` library's make_reader and `json` per message (either
layout: batches of events on /roll/events, or the earlier one message an event), keeps the
task tree and the changes of fluents and locals in dicts and lists, then finds the
episodes of each experience with a plain Python function written for it. It uses nothing of
roll. The rules are roll's (prolog/automata.pl, anchoring.pl, invariant.pl, intervals.pl):

- an episode is an activity that ended: a task with its end, or a maximal interval of an
  invariant that closed (closed at its begin, open at its end);
- a data point whose source has no value is left out, and so is an empty series;
- a fluent's value at T is that of its last change at or before T; a local's, else the
  task's argument of that name;
- sub-episodes are the anchored tasks below the episode's task (or, in an environment
  activity, the tasks wholly within it), in begin order, ties in spec order then tree order;
- an invariant is evaluated after all changes of an instant, a fluent being unknown before
  its first change; it held *during* a span [TB, TE) when one of its intervals meets it, and
  *throughout* when one covers it;
- experience handling: a broken order discards, else the first rule that holds, else an
  uninteresting invariant that held discards, else keep; edits add end data in order.

Each episode comes out as roll's episode term converted for Python (roll_events:py_value), so
the two can be compared as they are; each kept episode also as the row its abstract
experience NAME_row stores.
"""

from __future__ import annotations

import bisect
import gc
import json
import math
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

from mcap.reader import make_reader

INF = math.inf
MISSING = object()          # a source without value

# ----------------------------------------------------------------------------------------
# Reading the log

_FIELDS = {
    "task_begin": ("task", "parent", "kind", "name", "args"),
    "task_end": ("task", "outcome"),
    "fluent": ("name", "value"),
    "local": ("task", "name", "value"),
}
_OLD_TOPICS = {"/roll/task_begin": "task_begin", "/roll/task_end": "task_end",
               "/roll/fluent": "fluent", "/roll/local": "local"}
_BATCH_TOPIC = "/roll/events"


def decoded(value: Any) -> Any:
    """An event value from its JSON form: a compound {functor, args} becomes a tuple."""
    if isinstance(value, dict):
        return (value["functor"], *[decoded(arg) for arg in value["args"]])
    if isinstance(value, list):
        return [decoded(item) for item in value]
    return value


def event_of_object(kind: str, data: dict) -> tuple:
    """An event from its JSON object: the fields of docs/design.md by name, after "t"."""
    fields = []
    for name in _FIELDS[kind]:
        value = data[name]
        if name == "args":
            fields.append([(key, decoded(arg)) for key, arg in value.items()])
        else:
            fields.append(decoded(value))
    return (kind, data["t"], *fields)


def event_of_array(array: list) -> tuple:
    """An event from a JSON array [kind, t, field, ...], the fields in the order of docs/design.md."""
    kind, t, *fields = array
    if kind == "task_begin":
        task, parent, task_kind, name, args = fields
        pairs = args.items() if isinstance(args, dict) else args
        return (kind, t, task, parent, task_kind, name, [(key, decoded(arg)) for key, arg in pairs])
    return (kind, t, *[decoded(value) for value in fields])


def batch_events(data: Any) -> list[tuple]:
    """The events of one `/roll/events` message, {"events": [...]} (or the bare list): each
    an object tagged by its kind in "event", or an array."""
    items = data["events"] if isinstance(data, dict) else data
    return [event_of_array(item) if isinstance(item, list) else event_of_object(item["event"], item)
            for item in items]


def read_events(path: str) -> list[tuple]:
    """The events of the log in their original order: by message sequence, then within a
    message. Both layouts are read: batches on /roll/events, or one message an event on one
    topic per kind."""
    keyed: list[tuple[int, int, tuple]] = []
    with open(path, "rb") as stream:
        topics = [*_OLD_TOPICS, _BATCH_TOPIC]
        for _, channel, message in make_reader(stream).iter_messages(topics=topics, log_time_order=False):
            data = json.loads(message.data)
            if channel.topic == _BATCH_TOPIC:
                for position, event in enumerate(batch_events(data)):
                    keyed.append((message.sequence, position, event))
            else:
                keyed.append((message.sequence, 0, event_of_object(_OLD_TOPICS[channel.topic], data)))
    keyed.sort(key=lambda item: (item[0], item[1]))
    return [event for _, _, event in keyed]


# ----------------------------------------------------------------------------------------
# The log as tables

@dataclass
class Task:
    id: int
    parent: int | None
    kind: str
    name: str
    args: dict[str, Any]
    begin: float
    end: float | None = None
    outcome: Any = None
    children: list[Task] = field(default_factory=list)


class Series:
    """The changes of one fluent or local, in time order."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.values: list[Any] = []

    def at(self, t: float) -> Any:
        i = bisect.bisect_right(self.times, t)
        return self.values[i - 1] if i else MISSING

    def window(self, t0: float, t1: float) -> list[tuple]:
        """The value holding at t0 (stamped t0), then every change in (t0, t1]."""
        i = bisect.bisect_right(self.times, t0)
        j = bisect.bisect_right(self.times, t1)
        points = [(t0, self.values[i - 1])] if i else []
        points.extend(zip(self.times[i:j], self.values[i:j], strict=True))
        return points


class Log:
    def __init__(self, events: Iterable[tuple]) -> None:
        self.tasks: dict[int, Task] = {}            # in begin order
        self.fluents: dict[str, Series] = {}
        self.locals: dict[tuple[int, str], Series] = {}
        self.events = 0
        for event in events:
            self.events += 1
            kind = event[0]
            if kind == "fluent":
                _, t, name, value = event
                series = self.fluents.get(name) or self.fluents.setdefault(name, Series())
                series.times.append(t)
                series.values.append(value)
            elif kind == "local":
                _, t, task, name, value = event
                series = self.locals.get((task, name)) or self.locals.setdefault((task, name), Series())
                series.times.append(t)
                series.values.append(value)
            elif kind == "task_begin":
                _, t, task, parent, task_kind, name, args = event
                node = Task(task, parent, task_kind, name, {}, t)
                for key, value in args:
                    node.args.setdefault(key, value)
                self.tasks[task] = node
                if parent is not None and parent in self.tasks:
                    self.tasks[parent].children.append(node)
            elif kind == "task_end":
                _, t, task, outcome = event
                self.tasks[task].end, self.tasks[task].outcome = t, outcome

    # -- sources -------------------------------------------------------------------------

    def fluent_at(self, name: str, t: float) -> Any:
        series = self.fluents.get(name)
        return series.at(t) if series else MISSING

    def fluent_window(self, name: str, t0: float, t1: float) -> list[tuple]:
        series = self.fluents.get(name)
        return series.window(t0, t1) if series else []

    def local_at(self, task: Task | None, var: str, t: float) -> Any:
        if task is None:
            return MISSING
        series = self.locals.get((task.id, var))
        value = series.at(t) if series else MISSING
        return task.args.get(var, MISSING) if value is MISSING else value

    def local_window(self, task: Task, var: str, t0: float, t1: float) -> list[tuple]:
        series = self.locals.get((task.id, var))
        points = series.window(t0, t1) if series else []
        if not (points and points[0][0] == t0) and var in task.args:
            points.insert(0, (t0, task.args[var]))
        return points

    def parent(self, task: Task) -> Task | None:
        return self.tasks.get(task.parent) if task.parent is not None else None

    def ended(self, predicate: Callable[[Task], bool]) -> list[Task]:
        return [task for task in self.tasks.values() if task.end is not None and predicate(task)]

    def descendants(self, task: Task) -> Iterator[Task]:
        """Below `task`, depth first, children in begin order."""
        for child in task.children:
            yield child
            yield from self.descendants(child)


def arg(task: Task | None, var: str) -> Any:
    return task.args.get(var, MISSING) if task is not None else MISSING


def status_at(task: Task | None, t: float) -> Any:
    if task is None or task.begin > t:
        return MISSING
    return task.outcome if task.end is not None and task.end <= t else "running"


def status_series(task: Task | None, tb: float, te: float) -> list[tuple]:
    if task is None:
        return []
    points = []
    start = status_at(task, tb)
    if start is not MISSING:
        points.append((tb, start))
    if tb < task.begin <= te:
        points.append((task.begin, "running"))
    if task.end is not None and tb < task.end <= te:
        points.append((task.end, task.outcome))
    return points


def sample_times(tb: float, te: float, dt: float) -> Iterator[float]:
    """tb + k*dt up to te, each computed from k so that rounding does not add up."""
    k = 0
    while (t := tb + k * dt) <= te:
        yield t
        k += 1


def samples(tb: float, te: float, dt: float, value_at: Callable[[float], Any]) -> list[tuple]:
    points = []
    for t in sample_times(tb, te, dt):
        value = value_at(t)
        if value is not MISSING:
            points.append((t, value))
    return points


# ----------------------------------------------------------------------------------------
# Invariants: maximal intervals, found in one pass over the changes of their fluents

def invariant_intervals(log: Log, fluents: list[str], holds: Callable[[dict], bool]) -> list[tuple]:
    """Intervals (T0, T1), T1 INF while it still holds; evaluated after all changes of an instant."""
    changes = sorted(((t, name, value) for name in fluents if name in log.fluents
                      for t, value in zip(log.fluents[name].times, log.fluents[name].values, strict=True)),
                     key=lambda change: change[0])
    values: dict[str, Any] = {}
    truth = holds(values)
    since: float | None = 0 if truth else None
    intervals = []
    i = 0
    while i < len(changes):
        t = changes[i][0]
        while i < len(changes) and changes[i][0] == t:
            values[changes[i][1]] = changes[i][2]
            i += 1
        now = holds(values)
        if truth and not now:
            if since < t:                         # an instant of no length is no interval
                intervals.append((since, t))
            since = None
        elif now and not truth:
            since = t
        truth = now
    if truth:
        intervals.append((since, INF))
    return intervals


def meets(interval: tuple, tb: float, te: float) -> bool:
    t0, t1 = interval
    return t0 <= tb < t1 if tb == te else t0 < te and tb < t1


def covers(interval: tuple, tb: float, te: float) -> bool:
    t0, t1 = interval
    return t0 <= tb and (tb < t1 if tb == te else te <= t1)


def is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def someone_in_kitchen(values: dict) -> bool:
    return values.get("person_in_kitchen", MISSING) is True


def low_battery_alone(values: dict) -> bool:
    battery = values.get("battery", MISSING)
    return is_number(battery) and battery < 40 and not someone_in_kitchen(values)


def interval_id(t0: float) -> str:
    """Roll names an interval activity by its begin, as Prolog writes the number."""
    return f"interval@{t0!r}"


# ----------------------------------------------------------------------------------------
# Episodes, in roll's converted form

def point(data: list, phase: str, var: str, value: Any) -> None:
    if value is not MISSING:
        data.append(("data", phase, var, value))


def series(data: list, var: str, points: list) -> None:
    if points:
        data.append(("data", "during", var, points))


def sub(name: str, task: Task, data: list) -> tuple:
    return ("sub", name, task.id, task.begin, task.end, task.outcome, data)


def sorted_subs(runs: list[tuple[int, tuple]]) -> list[tuple]:
    """Sub-episodes by begin; the runs come in spec order, then tree order, which ties keep."""
    return sorted(runs, key=lambda run: run[3])


def is_failure(outcome: Any, class_name: str | None = None) -> bool:
    return isinstance(outcome, tuple) and outcome[0] == "failed" and class_name in (None, outcome[1])


def episode(task_id: Any, tb: float, te: float, outcome: Any, reaction: str, data: list) -> tuple:
    return ("episode", task_id, tb, te, outcome, "discard" if reaction == "discard" else "keep", data)


def value_of(data: list, phase: str, var: str) -> Any:
    for item in data:
        if item[0] == "data" and item[1] == phase and item[2] == var:
            return item[3]
    return MISSING


def runs_of(data: list, path: list[str]) -> list[tuple]:
    """The runs at the end of `path` (sub-automaton names from the root), in data order."""
    runs = [item for item in data if item[0] == "sub" and item[1] == path[0]]
    for name in path[1:]:
        runs = [item for run in runs for item in run[6] if item[0] == "sub" and item[1] == name]
    return runs


def add_end(data: list, var: str, value: Any) -> list:
    """keep([add(Var = Value)]): an end data point after the data points, before the subs."""
    points = [item for item in data if item[0] == "data"]
    subs = [item for item in data if item[0] == "sub"]
    return [*points, ("data", "end", var, value), *subs]


def row_dict(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    return {name: value for name, value in pairs if value is not MISSING}


def sub_ids(data: list) -> list[Any]:
    ids = []
    for item in data:
        if item[0] == "sub":
            ids.append(item[2])
            ids.extend(sub_ids(item[6]))
    return ids


class Extraction:
    """The episodes, counts and stored rows of one experience."""

    def __init__(self, row_name: str) -> None:
        self.row_name = row_name
        self.episodes: dict[Any, tuple] = {}
        self.rows: dict[Any, tuple] = {}
        self.kept = 0
        self.discarded = 0

    def add(self, term: tuple, row: Callable[[list], tuple[dict, dict]]) -> None:
        _, task_id, tb, te, _, reaction, data = term
        self.episodes[task_id] = term
        if reaction == "discard":
            self.discarded += 1
            return
        self.kept += 1
        begin, end = row(data)
        self.rows[task_id] = (tb, te, begin, end, (task_id, *sub_ids(data)))


def first_sub_value(data: list, path: list[str], phase: str, var: str) -> Any:
    """var(X, Sub, Phase): X in the first run of Sub; missing if that run lacks it."""
    runs = runs_of(data, path)
    return value_of(runs[0][6], phase, var) if runs else MISSING


def duration(run: tuple) -> float:
    return value_of(run[6], "end", "t") - value_of(run[6], "begin", "t")


# 1. navigations ---------------------------------------------------------------------------

def navigation(log: Log) -> Extraction:
    out = Extraction("bench_navigation_row")
    for task in log.ended(lambda task: task.kind == "routine" and task.name == "go2pose"):
        tb, te = task.begin, task.end
        data: list = []
        point(data, "begin", "t", tb)
        point(data, "begin", "start", log.fluent_at("robot_pose", tb))
        point(data, "begin", "goal", arg(task, "goal"))
        point(data, "begin", "left", log.local_at(task, "distance_left", tb))
        point(data, "end", "t", te)
        point(data, "end", "pose", log.fluent_at("robot_pose", te))
        point(data, "end", "left", log.local_at(task, "distance_left", te))
        point(data, "end", "outcome", task.outcome)
        reaction = "discard" if task.outcome == "aborted" or is_failure(task.outcome) else "keep"
        out.add(episode(task.id, tb, te, task.outcome, reaction, data), navigation_row)
    return out


def navigation_row(data: list) -> tuple[dict, dict]:
    return (row_dict([("t0", value_of(data, "begin", "t")), ("start", value_of(data, "begin", "start")),
                      ("goal", value_of(data, "begin", "goal")), ("left0", value_of(data, "begin", "left"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("pose", value_of(data, "end", "pose")),
                      ("left1", value_of(data, "end", "left")), ("outcome", value_of(data, "end", "outcome"))]))


# 2. grips of a pick_up ----------------------------------------------------------------------

def grip(log: Log) -> Extraction:
    out = Extraction("bench_grip_row")

    def under_pick_up(task: Task) -> bool:
        parent = log.parent(task)
        return task.name == "grip" and parent is not None and parent.kind == "routine" and parent.name == "pick_up"

    for task in log.ended(under_pick_up):
        tb, te = task.begin, task.end
        data: list = []
        point(data, "begin", "t", tb)
        point(data, "begin", "entity", arg(task, "entity"))
        point(data, "begin", "arm", arg(log.parent(task), "arm"))
        point(data, "begin", "robot", log.fluent_at("robot_pose", tb))
        point(data, "end", "t", te)
        point(data, "end", "object", log.local_at(task, "object_pose", te))
        point(data, "end", "outcome", task.outcome)
        series(data, "seen", log.local_window(task, "object_pose", tb, te))
        series(data, "state", [(tb, "running"), (te, task.outcome)])
        reaction = "keep"
        if is_failure(task.outcome, "GripFailure"):
            data = add_end(data, "failed", 1)
        elif task.outcome == "aborted":
            reaction = "discard"
        out.add(episode(task.id, tb, te, task.outcome, reaction, data), grip_row)
    return out


def grip_row(data: list) -> tuple[dict, dict]:
    return (row_dict([("t0", value_of(data, "begin", "t")), ("entity", value_of(data, "begin", "entity")),
                      ("arm", value_of(data, "begin", "arm")), ("robot", value_of(data, "begin", "robot"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("object", value_of(data, "end", "object")),
                      ("outcome", value_of(data, "end", "outcome")), ("seen", value_of(data, "during", "seen")),
                      ("state", value_of(data, "during", "state"))]))


# 3. fetching: a hierarchy and an order ---------------------------------------------------------

def fetch(log: Log) -> Extraction:
    out = Extraction("bench_fetch_row")
    for task in log.ended(lambda task: task.kind == "goal" and task.name == "entity_at_place"):
        tb, te = task.begin, task.end
        data: list = []
        point(data, "begin", "t", tb)
        point(data, "begin", "entity", arg(task, "entity"))
        point(data, "begin", "arm", arg(task, "arm"))
        point(data, "end", "t", te)
        point(data, "end", "outcome", task.outcome)
        below = [t for t in log.descendants(task) if t.end is not None]
        runs = [pick_up_run(log, t) for t in below if t.kind == "routine" and t.name == "pick_up"]
        runs += [put_down_run(log, t) for t in below if t.name == "put_down"]
        data.extend(sorted_subs(runs))
        pick_ups, put_downs = runs_of(data, ["pick_up"]), runs_of(data, ["put_down"])
        reaction = "keep"
        if pick_ups and put_downs and max(r[3] for r in pick_ups) > min(r[3] for r in put_downs):
            reaction = "discard"                             # the order is broken
        elif task.outcome == "aborted" or not runs_of(data, ["pick_up", "grip"]):
            reaction = "discard"
        elif is_failure(task.outcome):
            data = add_end(data, "failed", 1)
            data = add_end(data, "grips", len(runs_of(data, ["pick_up", "grip"])))
        out.add(episode(task.id, tb, te, task.outcome, reaction, data), fetch_row)
    return out


def pick_up_run(log: Log, task: Task) -> tuple:
    data: list = []
    point(data, "begin", "t", task.begin)
    point(data, "end", "t", task.end)
    point(data, "end", "outcome", task.outcome)
    grips = []
    for below in log.descendants(task):
        if below.end is not None and below.kind == "routine" and below.name == "grip":
            grip_data: list = []
            point(grip_data, "begin", "t", below.begin)
            point(grip_data, "end", "t", below.end)
            point(grip_data, "end", "outcome", below.outcome)
            grips.append(sub("grip", below, grip_data))
    data.extend(sorted_subs(grips))
    return sub("pick_up", task, data)


def put_down_run(log: Log, task: Task) -> tuple:
    data: list = []
    point(data, "begin", "t", task.begin)
    point(data, "begin", "pose", log.fluent_at("robot_pose", task.begin))
    point(data, "end", "t", task.end)
    drops = []
    for below in log.descendants(task):
        if below.end is not None and below.name == "drop":
            drop_data: list = []
            point(drop_data, "end", "t", below.end)
            drops.append(sub("drop", below, drop_data))
    data.extend(sorted_subs(drops))
    return sub("put_down", task, data)


def fetch_row(data: list) -> tuple[dict, dict]:
    grips = runs_of(data, ["pick_up", "grip"])
    return (row_dict([("t0", value_of(data, "begin", "t")), ("entity", value_of(data, "begin", "entity")),
                      ("arm", value_of(data, "begin", "arm"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("outcome", value_of(data, "end", "outcome")),
                      ("pick_ups", len(runs_of(data, ["pick_up"]))), ("grip_runs", len(grips)),
                      ("first_grip", first_sub_value(data, ["pick_up", "grip"], "begin", "t")),
                      ("last_grip_outcome", value_of(grips[-1][6], "end", "outcome") if grips else MISSING),
                      ("grip_time", sum(duration(run) for run in grips)),
                      ("put_down_pose", first_sub_value(data, ["put_down"], "begin", "pose")),
                      ("drop_end", first_sub_value(data, ["put_down", "drop"], "end", "t")),
                      ("drops", len(runs_of(data, ["put_down", "drop"])))]))


# 4. rounds: series and sub-episodes ---------------------------------------------------------------

def rounds(log: Log) -> Extraction:
    out = Extraction("bench_round_row")
    for task in log.ended(lambda task: task.kind == "tag" and task.name == "round"):
        tb, te = task.begin, task.end
        data: list = []
        point(data, "begin", "t", tb)
        point(data, "begin", "battery", log.fluent_at("battery", tb))
        point(data, "end", "t", te)
        point(data, "end", "battery", log.fluent_at("battery", te))
        point(data, "end", "outcome", task.outcome)
        series(data, "path", samples(tb, te, 2.0, lambda t: log.fluent_at("robot_pose", t)))
        series(data, "people", log.fluent_window("person_in_kitchen", tb, te))
        navigations = []
        for below in log.descendants(task):
            if below.end is not None and below.kind == "routine" and below.name == "go2pose":
                nav: list = []
                point(nav, "begin", "t", below.begin)
                point(nav, "begin", "goal", arg(below, "goal"))
                point(nav, "end", "t", below.end)
                point(nav, "end", "outcome", below.outcome)
                navigations.append(sub("navigation", below, nav))
        data.extend(sorted_subs(navigations))
        reaction = "keep"
        if task.outcome == "aborted":
            reaction = "discard"
        elif is_failure(task.outcome):
            data = add_end(data, "completed", 0)
            data = add_end(data, "span", value_of(data, "end", "t") - value_of(data, "begin", "t"))
        out.add(episode(task.id, tb, te, task.outcome, reaction, data), round_row)
    return out


def round_row(data: list) -> tuple[dict, dict]:
    navigations = runs_of(data, ["navigation"])
    return (row_dict([("t0", value_of(data, "begin", "t")), ("battery0", value_of(data, "begin", "battery"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("battery1", value_of(data, "end", "battery")),
                      ("outcome", value_of(data, "end", "outcome")), ("path", value_of(data, "during", "path")),
                      ("people", value_of(data, "during", "people")), ("navigations", len(navigations)),
                      ("last_goal", value_of(navigations[-1][6], "begin", "goal") if navigations else MISSING),
                      ("navigation_time", sum(duration(run) for run in navigations))]))


# 5 and 6. environment anchors ------------------------------------------------------------------------

def within(tasks: list[Task], begins: list[float], t0: float, t1: float) -> list[Task]:
    """The ended tasks wholly within [t0, t1]; `tasks` in begin order, `begins` their begins."""
    inside = []
    for task in tasks[bisect.bisect_left(begins, t0):bisect.bisect_right(begins, t1)]:
        if task.end is not None and task.end <= t1:
            inside.append(task)
    return inside


def presence(log: Log) -> Extraction:
    out = Extraction("bench_presence_row")
    navigations = [task for task in log.tasks.values() if task.kind == "routine" and task.name == "go2pose"]
    begins = [task.begin for task in navigations]
    for t0, t1 in invariant_intervals(log, ["person_in_kitchen"], someone_in_kitchen):
        if t1 == INF:
            continue                                  # still holding: not ended
        data: list = []
        point(data, "begin", "t", t0)
        point(data, "begin", "pose", log.fluent_at("robot_pose", t0))
        point(data, "begin", "battery", log.fluent_at("battery", t0))
        point(data, "end", "t", t1)
        point(data, "end", "pose", log.fluent_at("robot_pose", t1))
        for task in within(navigations, begins, t0, t1):
            nav: list = []
            point(nav, "begin", "t", task.begin)
            point(nav, "end", "t", task.end)
            point(nav, "end", "outcome", task.outcome)
            data.append(sub("navigation", task, nav))
        out.add(episode(interval_id(t0), t0, t1, "succeeded", "keep", data), presence_row)
    return out


def presence_row(data: list) -> tuple[dict, dict]:
    navigations = runs_of(data, ["navigation"])
    return (row_dict([("t0", value_of(data, "begin", "t")), ("pose0", value_of(data, "begin", "pose")),
                      ("battery", value_of(data, "begin", "battery"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("pose1", value_of(data, "end", "pose")),
                      ("navigations", len(navigations)),
                      ("first_navigation", value_of(navigations[0][6], "begin", "t") if navigations else MISSING),
                      ("longest_navigation", max(duration(run) for run in navigations) if navigations else MISSING)]))


def low_battery(log: Log) -> Extraction:
    out = Extraction("bench_low_battery_row")
    grips = [task for task in log.tasks.values() if task.kind == "routine" and task.name == "grip"]
    begins = [task.begin for task in grips]
    for t0, t1 in invariant_intervals(log, ["battery", "person_in_kitchen"], low_battery_alone):
        if t1 == INF:
            continue
        data: list = []
        point(data, "begin", "t", t0)
        point(data, "begin", "battery", log.fluent_at("battery", t0))
        point(data, "end", "t", t1)
        point(data, "end", "battery", log.fluent_at("battery", t1))
        series(data, "level", log.fluent_window("battery", t0, t1))
        for task in within(grips, begins, t0, t1):
            grip_data: list = []
            point(grip_data, "end", "t", task.end)
            point(grip_data, "end", "outcome", task.outcome)
            data.append(sub("grip", task, grip_data))
        out.add(episode(interval_id(t0), t0, t1, "succeeded", "keep", data), low_battery_row)
    return out


def low_battery_row(data: list) -> tuple[dict, dict]:
    grips = runs_of(data, ["grip"])
    return (row_dict([("t0", value_of(data, "begin", "t")), ("battery0", value_of(data, "begin", "battery"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("battery1", value_of(data, "end", "battery")),
                      ("level", value_of(data, "during", "level")), ("grips", len(grips)),
                      ("last_grip", value_of(grips[-1][6], "end", "t") if grips else MISSING)]))


# 7. navigations while someone is in the kitchen ------------------------------------------------------

def watched_navigation(log: Log) -> Extraction:
    out = Extraction("bench_watched_navigation_row")
    intervals = invariant_intervals(log, ["person_in_kitchen"], someone_in_kitchen)
    starts = [t0 for t0, _ in intervals]
    for task in log.ended(lambda task: task.kind == "routine" and task.name == "go2pose"):
        tb, te = task.begin, task.end
        i = bisect.bisect_right(starts, tb) - 1          # the one interval that could cover it
        if i < 0 or not covers(intervals[i], tb, te):
            continue
        data: list = []
        point(data, "begin", "t", tb)
        point(data, "begin", "goal", log.local_at(task, "goal", tb))
        point(data, "end", "t", te)
        point(data, "end", "outcome", task.outcome)
        reaction = "discard" if is_failure(task.outcome) else "keep"
        out.add(episode(task.id, tb, te, task.outcome, reaction, data), watched_navigation_row)
    return out


def watched_navigation_row(data: list) -> tuple[dict, dict]:
    return (row_dict([("t0", value_of(data, "begin", "t")), ("goal", value_of(data, "begin", "goal"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("outcome", value_of(data, "end", "outcome"))]))


# 8. navigations nobody disturbed ----------------------------------------------------------------------

def undisturbed_navigation(log: Log) -> Extraction:
    out = Extraction("bench_undisturbed_navigation_row")
    intervals = invariant_intervals(log, ["person_in_kitchen"], someone_in_kitchen)
    ends = [t1 for _, t1 in intervals]
    for task in log.ended(lambda task: task.kind == "routine" and task.name == "go2pose"):
        tb, te = task.begin, task.end
        data: list = []
        point(data, "begin", "t", tb)
        point(data, "begin", "start", log.fluent_at("robot_pose", tb))
        point(data, "end", "t", te)
        series(data, "progress", log.local_window(task, "distance_left", tb, te))
        first = bisect.bisect_right(ends, tb)            # the first interval that ends after its begin
        disturbed = first < len(intervals) and meets(intervals[first], tb, te)
        failed = is_failure(task.outcome)
        reaction = "keep"
        if disturbed and failed:
            data = add_end(data, "disturbed", 1)
        elif task.outcome == "aborted" or failed or disturbed:
            reaction = "discard"
        out.add(episode(task.id, tb, te, task.outcome, reaction, data), undisturbed_navigation_row)
    return out


def undisturbed_navigation_row(data: list) -> tuple[dict, dict]:
    return (row_dict([("t0", value_of(data, "begin", "t")), ("start", value_of(data, "begin", "start"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("progress", value_of(data, "during", "progress"))]))


# 9. drops of a fetch ----------------------------------------------------------------------------------

def drops(log: Log) -> Extraction:
    out = Extraction("bench_drop_row")

    def in_fetch(task: Task) -> bool:
        if task.name != "drop":
            return False
        above = log.parent(task)
        while above is not None:
            if above.kind == "goal" and above.name == "entity_at_place":
                return True
            above = log.parent(above)
        return False

    for task in log.ended(in_fetch):
        tb, te, parent = task.begin, task.end, log.parent(task)
        data: list = []
        point(data, "begin", "t", tb)
        point(data, "begin", "arm", arg(task, "arm"))
        point(data, "begin", "entity", arg(parent, "entity"))
        point(data, "begin", "holder", log.local_at(parent, "held", tb))
        point(data, "end", "t", te)
        point(data, "end", "outcome", task.outcome)
        point(data, "end", "put_down", status_at(parent, te))
        series(data, "sampled", [(t, task.outcome if t >= te else "running") for t in sample_times(tb, te, 0.5)])
        if value_of(data, "begin", "holder") is MISSING:
            data = add_end(data, "unknown_holder", 1)
        out.add(episode(task.id, tb, te, task.outcome, "keep", data), drop_row)
    return out


def drop_row(data: list) -> tuple[dict, dict]:
    return (row_dict([("t0", value_of(data, "begin", "t")), ("arm", value_of(data, "begin", "arm")),
                      ("entity", value_of(data, "begin", "entity")), ("holder", value_of(data, "begin", "holder"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("outcome", value_of(data, "end", "outcome")),
                      ("put_down", value_of(data, "end", "put_down")), ("sampled", value_of(data, "during", "sampled"))]))


# 10. the first step of every round ---------------------------------------------------------------------

def first_step(log: Log) -> Extraction:
    out = Extraction("bench_first_step_row")
    firsts = [task.children[0] for task in log.tasks.values()
              if task.kind == "tag" and task.name == "round" and task.children]
    for task in firsts:
        if task.end is None:
            continue
        tb, te, parent = task.begin, task.end, log.parent(task)
        data: list = []
        point(data, "begin", "t", tb)
        point(data, "begin", "goal", arg(task, "goal"))
        point(data, "begin", "battery", log.fluent_at("battery", tb))
        point(data, "end", "t", te)
        point(data, "end", "outcome", task.outcome)
        point(data, "end", "round", status_at(parent, te))
        series(data, "round_state", status_series(parent, tb, te))
        series(data, "pose", samples(tb, te, 1.0, lambda t: log.fluent_at("robot_pose", t)))
        reaction = "keep"
        if task.outcome == "aborted":
            reaction = "discard"
        elif is_failure(task.outcome, "NavigationFailure"):
            data = add_end(data, "blocked", 1)
        out.add(episode(task.id, tb, te, task.outcome, reaction, data), first_step_row)
    return out


def first_step_row(data: list) -> tuple[dict, dict]:
    return (row_dict([("t0", value_of(data, "begin", "t")), ("goal", value_of(data, "begin", "goal")),
                      ("battery", value_of(data, "begin", "battery"))]),
            row_dict([("t1", value_of(data, "end", "t")), ("outcome", value_of(data, "end", "outcome")),
                      ("round", value_of(data, "end", "round")),
                      ("round_state", value_of(data, "during", "round_state")),
                      ("pose", value_of(data, "during", "pose"))]))


EXPERIENCES: dict[str, Callable[[Log], Extraction]] = {
    "bench_navigation_exp": navigation,
    "bench_grip_exp": grip,
    "bench_fetch_exp": fetch,
    "bench_round_exp": rounds,
    "bench_presence_exp": presence,
    "bench_low_battery_exp": low_battery,
    "bench_watched_navigation_exp": watched_navigation,
    "bench_undisturbed_navigation_exp": undisturbed_navigation,
    "bench_drop_exp": drops,
    "bench_first_step_exp": first_step,
}


def extract(path: str) -> tuple[int, dict[str, Extraction]]:
    """The number of events in the log at `path`, and every experience's episodes in it."""
    # Building millions of tuples would set off the cyclic garbage collector again and again,
    # each time over everything built so far (at 10M events it took most of the time); they
    # hold no cycles. Roll's reader pauses it too.
    gc.disable()
    try:
        log = Log(read_events(path))
        return log.events, {name: find(log) for name, find in EXPERIENCES.items()}
    finally:
        gc.enable()


if __name__ == "__main__":
    for name, found in extract(sys.argv[1])[1].items():
        print(f"{name}: {found.kept} kept, {found.discarded} discarded")
