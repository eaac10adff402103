"""The mapping from a bag's messages to roll's events, as the loaded specs write it.

The terms (`ros2_action/2`, `ros2_fluent/2`, `ros2_tasks/2`, prolog/ros2_mapping.pl, where
they are checked) are read once from Prolog and compiled into Python functions: a message is
turned into events in Python, as fast as it is decoded, and Prolog sees only the events.
Every event is stamped with its message's log time.
"""

from __future__ import annotations

import math
import uuid as uuids
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from roll_exec.events import Event

Expr = Callable[[Any], Any]

# action_msgs/msg/GoalStatus
ACCEPTED, EXECUTING, CANCELING, SUCCEEDED, CANCELED, ABORTED = 1, 2, 3, 4, 5, 6
_STARTED = {ACCEPTED, EXECUTING, CANCELING}
_TERMINAL = {SUCCEEDED, CANCELED, ABORTED}
_NOTHING = object()


class MissingField(Exception):
    """An expression names a field its message does not have."""

    def __init__(self, name: str, message: Any) -> None:
        super().__init__(name)
        self.name = name
        self.message = message


def mapping_terms() -> list[Any]:
    """The mapping terms of the loaded specs (as janus gives terms: tuples, lists, strings)."""
    from roll_exec.prolog import query_once

    return query_once("roll_ros2_mapping:mapping_terms(_Ts), maplist(roll_events:py_value, _Ts, Ts)")["Ts"]


# -- expressions over a message -------------------------------------------------------------

def compile_expr(term: Any) -> Expr:
    if isinstance(term, (int, float)):
        return lambda _message: term
    functor, *args = term
    if functor == "field":
        return _field(args[0].split(".") if isinstance(args[0], str) else list(args[0]))
    if functor == "pose":
        inner = compile_expr(args[0])
        return lambda message: as_pose(inner(message))
    if functor == "yaw":
        inner = compile_expr(args[0])
        return lambda message: _yaw(inner(message))
    left, right = compile_expr(args[0]), compile_expr(args[1])
    operation = {"+": float.__add__, "-": float.__sub__, "*": float.__mul__, "/": float.__truediv__}[functor]
    return lambda message: operation(float(left(message)), float(right(message)))


def _field(path: list[str]) -> Expr:
    def value(message: Any) -> Any:
        for name in path:
            try:
                message = getattr(message, name)
            except AttributeError:
                raise MissingField(name, message) from None
        return _plain(message)
    return value


def _plain(value: Any) -> Any:
    """A field's value as an event value: numbers and strings stay, arrays become lists."""
    if isinstance(value, (int, float, str, bool)) or value is None:
        return value
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    return value  # a message: a function of it (pose, yaw) takes it further


def as_pose(value: Any) -> tuple[str, float, float, float]:
    """A Pose, PoseStamped, PoseWithCovariance(Stamped), Odometry, Transform(Stamped) as pose(X, Y, Yaw)."""
    while not hasattr(value, "orientation") and not hasattr(value, "rotation"):
        for inner in ("pose", "transform"):
            if hasattr(value, inner):
                value = getattr(value, inner)
                break
        else:
            raise MissingField("pose", value)
    position = value.position if hasattr(value, "position") else value.translation
    rotation = value.orientation if hasattr(value, "orientation") else value.rotation
    return ("pose", float(position.x), float(position.y), _yaw(rotation))


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


# -- transforms -------------------------------------------------------------------------------

Transform = tuple[float, float, float, float, float, float, float]  # x, y, z, qx, qy, qz, qw
_IDENTITY: Transform = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def _compose(a: Transform, b: Transform) -> Transform:
    """a then b: b expressed in a's parent frame."""
    ax, ay, az, aqx, aqy, aqz, aqw = a
    bx, by, bz, bqx, bqy, bqz, bqw = b
    rx, ry, rz = _rotate((aqx, aqy, aqz, aqw), (bx, by, bz))
    return (ax + rx, ay + ry, az + rz,
            aqw * bqx + aqx * bqw + aqy * bqz - aqz * bqy,
            aqw * bqy - aqx * bqz + aqy * bqw + aqz * bqx,
            aqw * bqz + aqx * bqy - aqy * bqx + aqz * bqw,
            aqw * bqw - aqx * bqx - aqy * bqy - aqz * bqz)


def _rotate(q: tuple[float, float, float, float], v: tuple[float, float, float]) -> tuple[float, float, float]:
    qx, qy, qz, qw = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (qy * vz - qz * vy), 2.0 * (qz * vx - qx * vz), 2.0 * (qx * vy - qy * vx)
    return (vx + qw * tx + qy * tz - qz * ty, vy + qw * ty + qz * tx - qx * tz, vz + qw * tz + qx * ty - qy * tx)


def _inverse(t: Transform) -> Transform:
    x, y, z, qx, qy, qz, qw = t
    ix, iy, iz = _rotate((-qx, -qy, -qz, qw), (x, y, z))
    return (-ix, -iy, -iz, -qx, -qy, -qz, qw)


class TfTree:
    """The latest transform of each frame from its parent, /tf and /tf_static alike."""

    def __init__(self) -> None:
        self.parent: dict[str, tuple[str, Transform]] = {}

    def take(self, message: Any) -> None:
        for stamped in message.transforms:
            t, r = stamped.transform.translation, stamped.transform.rotation
            self.parent[stamped.child_frame_id.lstrip("/")] = (
                stamped.header.frame_id.lstrip("/"), (t.x, t.y, t.z, r.x, r.y, r.z, r.w))

    def frames(self) -> set[str]:
        return set(self.parent) | {parent for parent, _ in self.parent.values()}

    def _to_root(self, frame: str) -> tuple[str, Transform]:
        """The frame's root and its transform in it."""
        chain = _IDENTITY
        seen = {frame}
        while frame in self.parent:
            frame, step = self.parent[frame]
            chain = _compose(step, chain)
            if frame in seen:
                break  # a loop in a damaged tree
            seen.add(frame)
        return frame, chain

    def pose(self, parent: str, child: str) -> tuple[str, float, float, float] | None:
        child_root, child_in_root = self._to_root(child)
        parent_root, parent_in_root = self._to_root(parent)
        if child_root != parent_root or (child not in self.parent and parent not in self.parent):
            return None
        x, y, _, qx, qy, qz, qw = _compose(_inverse(parent_in_root), child_in_root)
        return ("pose", x, y, math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))


TF_TOPICS = ("/tf", "/tf_static")


# -- sources of fluents -----------------------------------------------------------------------

@dataclass
class TopicSource:
    topic: str
    expr: Expr

    def topics(self) -> set[str]:
        return {self.topic}

    def value(self, topic: str, message: Any, tf: TfTree) -> Any:
        return self.expr(message) if topic == self.topic else _NOTHING


@dataclass
class TfSource:
    parent: str
    child: str
    given: bool = False  # whether the frames were ever connected

    def topics(self) -> set[str]:
        return set(TF_TOPICS)

    def value(self, topic: str, message: Any, tf: TfTree) -> Any:
        if topic not in TF_TOPICS:
            return _NOTHING
        pose = tf.pose(self.parent, self.child)
        if pose is None:
            return _NOTHING
        self.given = True
        return pose


@dataclass
class FirstOf:
    """The first source that has given a value: once it has, the later ones are no longer heard."""

    sources: list[Any]
    best: int = 10 ** 9
    changed: bool = False  # the best source changed: the topics heard are fewer

    def topics(self) -> set[str]:
        return set().union(*(source.topics() for source in self.sources))

    def live_topics(self) -> set[str]:
        """The topics of the sources still heard."""
        return set().union(*(source.topics() for source in self.sources[:self.best + 1]))

    def value(self, topic: str, message: Any, tf: TfTree) -> Any:
        found = _NOTHING
        for index, source in enumerate(self.sources[:self.best + 1]):
            value = source.value(topic, message, tf)
            if value is not _NOTHING:
                self.changed = self.changed or index != self.best
                self.best = index
                found = value
                break
        return found


def compile_source(term: Any) -> Any:
    functor, *args = term
    if functor == "topic":
        return TopicSource(args[0], compile_expr(args[1]))
    if functor == "tf_pose":
        return TfSource(args[0].lstrip("/"), args[1].lstrip("/"))
    return FirstOf([compile_source(source) for source in args[0]])


@dataclass
class FluentMap:
    name: str
    source: Any
    last: Any = _NOTHING

    def events(self, t: float, topic: str, message: Any, tf: TfTree) -> list[Event]:
        value = self.source.value(topic, message, tf)
        if value is _NOTHING or value == self.last:
            return []
        self.last = value
        return [("fluent", t, self.name, value)]


# -- tasks ------------------------------------------------------------------------------------

class TaskIds:
    """Task ids across the whole mapping, and the tasks running (innermost last), for nesting."""

    def __init__(self) -> None:
        self.next = 1
        self.running: list[int] = []

    def begin(self) -> int:
        task, self.next = self.next, self.next + 1
        self.running.append(task)
        return task

    def end(self, task: int) -> None:
        if task in self.running:
            self.running.remove(task)


@dataclass
class ActionMap:
    """Goals of one action as tasks: begun at ACCEPTED or EXECUTING, ended at a terminal status."""

    name: str
    action: str
    kind: str
    args: list[tuple[str, Expr]]
    goal_topic: str | None
    failure_class: str
    goals: dict[bytes, int] = field(default_factory=dict)  # goal id → task
    ended: set[bytes] = field(default_factory=set)
    requests: dict[bytes, Any] = field(default_factory=dict)  # goal id → goal, from send_goal events
    last_goal: Any = None
    begun_without_goal: int = 0

    @property
    def status_topic(self) -> str:
        return f"{self.action}/_action/status"

    @property
    def send_goal_topic(self) -> str:
        return f"{self.action}/_action/send_goal/_service_event"

    def topics(self) -> set[str]:
        return {self.status_topic, self.send_goal_topic} | ({self.goal_topic} if self.goal_topic else set())

    def events(self, t: float, topic: str, message: Any, ids: TaskIds) -> list[Event]:
        if topic == self.goal_topic:
            self.last_goal = message
            return []
        if topic == self.send_goal_topic:
            for request in message.request:  # Jazzy's service introspection: the request, once
                self.requests[bytes(request.goal_id.uuid)] = request.goal
            return []
        if topic != self.status_topic:
            return []
        events: list[Event] = []
        for status in message.status_list:
            goal = bytes(status.goal_info.goal_id.uuid)
            if goal in self.ended:
                continue
            if goal not in self.goals and (status.status in _STARTED or status.status in _TERMINAL):
                events.append(self._begin(t, goal, ids))
            if status.status in _TERMINAL:
                events.append(self._end(t, goal, status.status, ids))
        return events

    def _begin(self, t: float, goal: bytes, ids: TaskIds) -> Event:
        source = self.requests.get(goal)
        if source is None:
            source = self.last_goal
        # the arguments first: an expression that fails on the goal leaves no task half begun
        args = [] if source is None else [(name, expr(source)) for name, expr in self.args]
        if source is None:
            self.begun_without_goal += 1
        self.requests.pop(goal, None)
        parent = ids.running[-1] if ids.running else None
        task = ids.begin()
        self.goals[goal] = task
        return ("task_begin", t, task, parent, self.kind, self.name, args)

    def _end(self, t: float, goal: bytes, status: int, ids: TaskIds) -> Event:
        task = self.goals[goal]
        self.ended.add(goal)
        ids.end(task)
        if status == SUCCEEDED:
            outcome: Any = "succeeded"
        elif status == CANCELED:
            outcome = "aborted"
        else:
            outcome = ("failed", self.failure_class, f"{self.action} goal {uuids.UUID(bytes=goal)} was aborted")
        return ("task_end", t, task, outcome)


@dataclass
class TopicTasks:
    """A topic's messages as tasks: each names a task and gives its status."""

    topic: str
    each: Expr | None
    name: Expr
    status: Expr
    begin: set[Any]
    succeeded: set[Any]
    failed: set[Any]
    aborted: set[Any]
    kind: str
    failure_class: str
    running: dict[str, int] = field(default_factory=dict)  # name → task
    seen: set[Any] = field(default_factory=set)  # the status values the topic gave

    def topics(self) -> set[str]:
        return {self.topic}

    def unseen(self) -> list[tuple[str, Any]]:
        """(option, value) of each status value the mapping names that the topic never gave."""
        return [(option, value) for option in ("begin", "succeeded", "failed", "aborted")
                for value in sorted(getattr(self, option), key=str) if value not in self.seen]

    def events(self, t: float, topic: str, message: Any, ids: TaskIds) -> list[Event]:
        if topic != self.topic:
            return []
        events: list[Event] = []
        for item in (self.each(message) if self.each else [message]):
            name, status = str(self.name(item)), self.status(item)
            self.seen.add(status)
            if status in self.begin and name not in self.running:
                parent = ids.running[-1] if ids.running else None
                self.running[name] = ids.begin()
                events.append(("task_begin", t, self.running[name], parent, self.kind, name, []))
            elif name in self.running and status in self.succeeded | self.failed | self.aborted:
                events.extend(self._end(t, name, status, ids))
        return events

    def _end(self, t: float, name: str, status: Any, ids: TaskIds) -> list[Event]:
        task = self.running.pop(name)
        # the tasks begun inside it and still running end with it, as halted
        inner = [(n, k) for n, k in self.running.items() if k > task and k in ids.running]
        events: list[Event] = []
        for inner_name, inner_task in sorted(inner, key=lambda pair: -pair[1]):
            del self.running[inner_name]
            ids.end(inner_task)
            events.append(("task_end", t, inner_task, "aborted"))
        ids.end(task)
        if status in self.succeeded:
            outcome: Any = "succeeded"
        elif status in self.failed:
            outcome = ("failed", self.failure_class, f"{name} ended with {status}")
        else:
            outcome = "aborted"
        events.append(("task_end", t, task, outcome))
        return events


# -- the whole mapping ------------------------------------------------------------------------

def _options(options: Iterable[Any]) -> dict[str, Any]:
    return {option[0]: option[1] for option in options}


@dataclass
class Mapping:
    actions: list[ActionMap]
    fluents: list[FluentMap]
    tasks: list[TopicTasks]

    @classmethod
    def from_terms(cls, terms: Iterable[Any]) -> Mapping:
        actions, fluents, tasks = [], [], []
        for functor, first, second in terms:
            if functor == "ros2_action":
                o = _options(second)
                args = [(arg[1], compile_expr(arg[2])) for arg in o.get("args", [])]
                actions.append(ActionMap(first, o["action"], o.get("kind", "routine"), args, o.get("goal_topic"),
                                         o.get("failure_class", "action_aborted")))
            elif functor == "ros2_fluent":
                fluents.append(FluentMap(first, compile_source(second)))
            else:
                o = _options(second)
                tasks.append(TopicTasks(first, compile_expr(o["each"]) if "each" in o else None,
                                        compile_expr(o["name"]), compile_expr(o["status"]), set(o["begin"]),
                                        set(o.get("succeeded", [])), set(o.get("failed", [])),
                                        set(o.get("aborted", [])), o.get("kind", "tag"),
                                        o.get("failure_class", "task_failed")))
        return cls(actions, fluents, tasks)

    @classmethod
    def loaded(cls) -> Mapping:
        return cls.from_terms(mapping_terms())

    def empty(self) -> bool:
        return not (self.actions or self.fluents or self.tasks)

    def topics(self) -> set[str]:
        """Every topic a message of which can change an event."""
        found: set[str] = set()
        for part in (*self.actions, *self.tasks):
            found |= part.topics()
        for fluent in self.fluents:
            found |= fluent.source.topics()
        return found

    def uses(self) -> list[tuple[str, str]]:
        """(what, topic) for each topic the mapping reads, `what` naming the term that reads it."""
        uses = []
        for action in self.actions:
            uses.append((f"ros2_action({action.name})", action.status_topic))
            if action.goal_topic:
                uses.append((f"ros2_action({action.name}) goal_topic", action.goal_topic))
        for fluent in self.fluents:
            sources = fluent.source.sources if isinstance(fluent.source, FirstOf) else [fluent.source]
            uses.extend((f"ros2_fluent({fluent.name})", s.topic) for s in sources if isinstance(s, TopicSource))
            if any(isinstance(s, TfSource) for s in sources) and not any(isinstance(s, TopicSource) for s in sources):
                uses.append((f"ros2_fluent({fluent.name})", "/tf"))
        uses.extend((f"ros2_tasks({tasks.topic})", tasks.topic) for tasks in self.tasks)
        return uses


_EXPRESSION_ERRORS = (MissingField, TypeError, ValueError, ArithmeticError, AttributeError, IndexError, KeyError)


class Mapper:
    """Applies a mapping to a bag's messages in log order: `events(topic, t, message)`."""

    def __init__(self, mapping: Mapping) -> None:
        self.mapping = mapping
        self.tf = TfTree()
        self.ids = TaskIds()
        self.tasks_begun = 0
        by_topic: dict[str, list[Callable[[float, str, Any], list[Event]]]] = {}
        for part in (*mapping.actions, *mapping.tasks):
            for topic in part.topics():
                by_topic.setdefault(topic, []).append(lambda t, topic, m, part=part: part.events(t, topic, m, self.ids))
        for fluent in mapping.fluents:
            for topic in fluent.source.topics():
                by_topic.setdefault(topic, []).append(
                    lambda t, topic, m, fluent=fluent: fluent.events(t, topic, m, self.tf))
        self._by_topic = by_topic
        self.errors: list[Exception] = []  # what the terms' expressions raised, for the reader to tell
        self._first_ofs = [f.source for f in mapping.fluents if isinstance(f.source, FirstOf)]
        self.live = self._live_topics()

    def _live_topics(self) -> set[str]:
        """The topics whose messages can still change an event: a source first_of no longer hears
        (the tf pose has come, odometry is no longer needed) need not be decoded."""
        live: set[str] = set()
        for part in (*self.mapping.actions, *self.mapping.tasks):
            live |= part.topics()
        for fluent in self.mapping.fluents:
            source = fluent.source
            live |= source.live_topics() if isinstance(source, FirstOf) else source.topics()
        return live

    def events(self, topic: str, t: float, message: Any) -> list[Event]:
        if topic in TF_TOPICS:
            self.tf.take(message)
        events: list[Event] = []
        for handle in self._by_topic.get(topic, ()):
            try:
                events.extend(handle(t, topic, message))
            except _EXPRESSION_ERRORS as error:  # this term's events of the message are lost, the others' kept
                self.errors.append(error)
        for first_of in self._first_ofs:
            if first_of.changed:
                first_of.changed = False
                self.live = self._live_topics()
        for event in events:
            if event[0] == "task_begin":
                self.tasks_begun += 1
        return events
