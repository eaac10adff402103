"""A cooperative, deterministic plan executor in the spirit of RPL.

Plans are `async def` functions. They run as fibers of one scheduler, stepped by the
simulation clock, so a run is deterministic and everything happens on one thread. Routines,
goals and tagged blocks are tasks in a task tree; `par` and `pursue` run branches concurrently.
Every task begin and end, fluent change and local-variable change is an event in the log.
"""

from __future__ import annotations

import contextvars
import functools
import heapq
import inspect
import math
from collections import deque
from collections.abc import Callable, Coroutine, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from .events import EventLog
from .failures import Aborted, TimeoutFailure
from .models import ModelRegistry
from .values import NotEncodable, encode

_current_task: contextvars.ContextVar[Task | None] = contextvars.ContextVar("task", default=None)
_current_executor: contextvars.ContextVar[Executor] = contextvars.ContextVar("executor")


def current_task() -> Task:
    """The task the calling plan code runs in."""
    task = _current_task.get()
    if task is None:
        raise RuntimeError("not inside a task: run the plan with Executor.run")
    return task


def current_executor() -> Executor:
    try:
        return _current_executor.get()
    except LookupError:
        raise RuntimeError("not inside a plan: run it with Executor.run") from None


@dataclass(eq=False)
class Task:
    """A node of the task tree: a routine, a goal, a tagged block or a top-level plan."""

    id: int
    kind: str
    name: str
    args: dict[str, Any]
    parent: Task | None
    begin: float
    locals: dict[str, Any] = field(default_factory=dict)
    children: list[Task] = field(default_factory=list)
    end: float | None = None
    outcome: str | None = None
    failure: BaseException | None = None

    def set_local(self, name: str, value: Any) -> None:
        """Sets a local variable; the change is an event, as RPL's task tree exposes it."""
        self.locals[name] = value
        executor = current_executor()
        executor._emit(("local", executor.now, self.id, name, encode(value)))


class _Request:
    """What a fiber yields to the scheduler: what it waits for."""

    def __await__(self) -> Iterator[_Request]:
        return (yield self)


@dataclass(eq=False)
class _Sleep(_Request):
    wake_tick: int


@dataclass(eq=False)
class _WaitFluent(_Request):
    fluent: Fluent
    predicate: Callable[[Any], bool]


@dataclass(eq=False)
class _Join(_Request):
    fibers: list[_Fiber]
    done: Callable[[list[_Fiber]], bool]


@dataclass(eq=False)
class _Fiber:
    coro: Coroutine[Any, Any, Any]
    context: contextvars.Context
    done: bool = False
    result: Any = None
    error: BaseException | None = None
    joiners: list[_Fiber] = field(default_factory=list)
    waiting: _Request | None = None
    finish_order: int = 0


class Fluent:
    """A named state variable whose changes other fibers notice (RPL's fluents)."""

    def __init__(self, executor: Executor, name: str, value: Any = None) -> None:
        self.executor = executor
        self.name = name
        self._value = value
        self._waiters: list[tuple[_Fiber, Callable[[Any], bool]]] = []
        if value is not None:
            executor._emit(("fluent", executor.now, name, encode(value)))

    @property
    def value(self) -> Any:
        return self._value

    def set(self, value: Any) -> None:
        """Changes the value; a change is an event and wakes the fibers waiting for it."""
        if value == self._value:
            return
        self._value = value
        self.executor._emit(("fluent", self.executor.now, self.name, encode(value)))
        waiting, self._waiters = self._waiters, []
        for fiber, predicate in waiting:
            if predicate(value):
                self.executor._make_ready(fiber, value)
            else:
                self._waiters.append((fiber, predicate))

    def _forget(self, fiber: _Fiber) -> None:
        self._waiters = [(f, p) for f, p in self._waiters if f is not fiber]


class Executor:
    """Runs plans on a simulated clock that advances one tick at a time.

    `step` is called once a tick (the physics step of a simulation); `tick` is its length in
    seconds. The executor's time is the number of ticks times `tick`, exactly.
    """

    def __init__(
        self,
        *,
        tick: float = 1 / 240,
        step: Callable[[], None] | None = None,
        events: EventLog | None = None,
    ) -> None:
        self.tick = tick
        self.ticks = 0
        self.events = events if events is not None else EventLog()
        self.fluents: dict[str, Fluent] = {}
        self.models = ModelRegistry()
        self._step = step or (lambda: None)
        self._ready: deque[tuple[_Fiber, Any, BaseException | None]] = deque()
        self._sleepers: list[tuple[int, int, _Fiber, _Sleep]] = []
        self._periodic: list[tuple[int, Callable[[], None]]] = []
        self._sequence = 0
        self._next_task_id = 1
        self._live: list[_Fiber] = []

    @property
    def now(self) -> float:
        return self.ticks * self.tick

    def fluent(self, name: str, value: Any = None) -> Fluent:
        """The fluent of that name, created on first use."""
        if name not in self.fluents:
            self.fluents[name] = Fluent(self, name, value)
        return self.fluents[name]

    def every(self, seconds: float, callback: Callable[[], None]) -> Callable[[], None]:
        """Calls `callback` every `seconds` of simulated time (sensing, e.g. the robot pose).

        Callbacks run at the start of a tick, in the order they were registered, before any
        plan runs in it. Returns a function that stops the calls.
        """
        entry = (max(1, self._ticks_for(seconds)), callback)
        self._periodic.append(entry)
        return lambda: self._periodic.remove(entry)

    def run(self, plan: Coroutine[Any, Any, Any], name: str = "main") -> Any:
        """Runs a plan as the top-level task until it ends; returns its result or raises."""
        token = _current_executor.set(self)
        try:
            root = self._spawn(_run_as_task("plan", name, {}, plan))
            while not root.done:
                self._run_ready()
                if not root.done:
                    self._advance()
        finally:
            self._close_live_fibers()
            _current_executor.reset(token)
            self.events.flush()
        if root.error is not None:
            raise root.error
        return root.result

    # -- tasks -----------------------------------------------------------------------------

    def _begin_task(self, kind: str, name: str, args: dict[str, Any], parent: Task | None) -> Task:
        task = Task(self._next_task_id, kind, name, args, parent, self.now, locals=dict(args))
        self._next_task_id += 1
        if parent is not None:
            parent.children.append(task)
        logged = [(key, encode(v)) for key, v in args.items() if _encodable(v)]
        parent_id = parent.id if parent is not None else None
        self._emit(("task_begin", self.now, task.id, parent_id, kind, name, logged))
        return task

    def _end_task(self, task: Task, outcome: str, failure: BaseException | None = None) -> None:
        task.end, task.outcome, task.failure = self.now, outcome, failure
        logged: Any = outcome
        if outcome == "failed":
            logged = ("failed", type(failure).__name__, str(failure))
        self._emit(("task_end", self.now, task.id, logged))

    def _emit(self, event: tuple[Any, ...]) -> None:
        self.events.append(event)

    # -- scheduling ------------------------------------------------------------------------

    def _spawn(self, coro: Coroutine[Any, Any, Any]) -> _Fiber:
        fiber = _Fiber(coro, contextvars.copy_context())
        self._live.append(fiber)
        self._make_ready(fiber, None)
        return fiber

    def _close_live_fibers(self) -> None:
        """Closes fibers left suspended when a run stops early (a deadlock, an interrupt)."""
        for fiber in self._live:
            if not fiber.done:
                fiber.context.run(fiber.coro.close)
        self._live.clear()
        self._ready.clear()
        self._sleepers.clear()

    def _make_ready(self, fiber: _Fiber, value: Any, error: BaseException | None = None) -> None:
        fiber.waiting = None
        self._ready.append((fiber, value, error))

    def _run_ready(self) -> None:
        while self._ready:
            fiber, value, error = self._ready.popleft()
            if not fiber.done:
                self._resume(fiber, value, error)

    def _resume(self, fiber: _Fiber, value: Any, error: BaseException | None) -> None:
        try:
            if error is not None:
                request = fiber.context.run(fiber.coro.throw, error)
            else:
                request = fiber.context.run(fiber.coro.send, value)
        except StopIteration as stop:
            self._finish(fiber, result=stop.value)
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as failure:
            self._finish(fiber, error=failure)
        else:
            self._wait(fiber, request)

    def _wait(self, fiber: _Fiber, request: _Request) -> None:
        fiber.waiting = request
        if isinstance(request, _Sleep):
            self._sequence += 1
            heapq.heappush(self._sleepers, (request.wake_tick, self._sequence, fiber, request))
        elif isinstance(request, _WaitFluent):
            request.fluent._waiters.append((fiber, request.predicate))
        elif isinstance(request, _Join):
            for child in request.fibers:
                child.joiners.append(fiber)
            self._check_join(fiber)
        else:
            raise TypeError(f"a plan awaited {request!r}; await roll_exec primitives only")

    def _finish(self, fiber: _Fiber, result: Any = None, error: BaseException | None = None) -> None:
        fiber.done, fiber.result, fiber.error = True, result, error
        self._live.remove(fiber)
        self._sequence += 1
        fiber.finish_order = self._sequence
        for joiner in fiber.joiners:
            self._check_join(joiner)

    def _check_join(self, fiber: _Fiber) -> None:
        request = fiber.waiting
        if isinstance(request, _Join) and request.done(request.fibers):
            self._make_ready(fiber, None)

    def _advance(self) -> None:
        if not self._sleepers and not self._periodic and not self._ready:
            raise RuntimeError("deadlock: every plan waits for a fluent that nothing changes")
        self.ticks += 1
        self._step()
        for period, callback in list(self._periodic):
            if self.ticks % period == 0:
                callback()
        while self._sleepers and self._sleepers[0][0] <= self.ticks:
            _, _, fiber, request = heapq.heappop(self._sleepers)
            if fiber.waiting is request:
                self._make_ready(fiber, None)

    def _abort(self, fibers: list[_Fiber]) -> None:
        """Aborts fibers now, so their tasks end at this instant."""
        for fiber in fibers:
            if fiber.done:
                continue
            if isinstance(fiber.waiting, _WaitFluent):
                fiber.waiting.fluent._forget(fiber)
            fiber.waiting = None
            self._resume(fiber, None, Aborted())
            if not fiber.done:
                # The plan caught the abort and waited again: it may not outlive its parent.
                fiber.context.run(fiber.coro.close)
                self._finish(fiber, error=Aborted())

    def _ticks_for(self, seconds: float) -> int:
        return math.ceil(seconds / self.tick - 1e-9)


def _encodable(value: Any) -> bool:
    try:
        encode(value)
    except NotEncodable:
        return False
    return True


# -- what plans await ----------------------------------------------------------------------


async def sleep(seconds: float) -> None:
    """Waits `seconds` of simulated time (at least one tick)."""
    executor = current_executor()
    await _Sleep(executor.ticks + max(1, executor._ticks_for(seconds)))


async def wait_for(fluent: Fluent, predicate: Callable[[Any], bool] = bool) -> Any:
    """Waits until the fluent's value satisfies `predicate`; returns that value."""
    if predicate(fluent.value):
        return fluent.value
    return await _WaitFluent(fluent, predicate)


async def changed(fluent: Fluent) -> Any:
    """Waits for the next change of the fluent; returns the new value."""
    old = fluent.value
    return await wait_for(fluent, lambda value: value != old)


async def par(*branches: Coroutine[Any, Any, Any]) -> list[Any]:
    """Runs branches in parallel until all end; a failing branch aborts the others and fails par."""
    fibers = await _join(list(branches), lambda fs: all(f.done for f in fs) or _failed(fs))
    _raise_first_failure([f for f in fibers if f.error is not None])
    return [fiber.result for fiber in fibers]


async def pursue(*branches: Coroutine[Any, Any, Any]) -> Any:
    """Runs branches in parallel until the first ends; aborts the rest; returns its result.

    A branch that fails while it is aborted (its cleanup raised: an observer's last collect,
    say) fails pursue after the first branch's own failure: an error is never dropped."""
    fibers = await _join(list(branches), lambda fs: any(f.done for f in fs))
    first = min((f for f in fibers if f.done), key=lambda f: f.finish_order)
    _raise_first_failure([first])
    _raise_first_failure([f for f in fibers if f is not first])
    return first.result


async def with_timeout(seconds: float, plan: Coroutine[Any, Any, Any]) -> Any:
    """Runs `plan`, aborting it with a TimeoutFailure if it runs longer than `seconds`."""

    async def timer() -> None:
        await sleep(seconds)
        raise TimeoutFailure(f"timed out after {seconds:.2f} s")

    return await pursue(plan, timer())


def _failed(fibers: list[_Fiber]) -> bool:
    return any(fiber.done and fiber.error is not None for fiber in fibers)


def _raise_first_failure(fibers: list[_Fiber]) -> None:
    """Raises the failure that ended a branch first; branches aborted by the join don't count."""
    failed = [f for f in fibers if f.error is not None and not isinstance(f.error, Aborted)]
    if failed:
        raise min(failed, key=lambda f: f.finish_order).error


async def _join(branches: list[Coroutine[Any, Any, Any]], done: Callable[[list[_Fiber]], bool]):
    executor = current_executor()
    fibers = [executor._spawn(branch) for branch in branches]
    try:
        await _Join(fibers, done)
    finally:
        executor._abort([fiber for fiber in fibers if not fiber.done])
    return fibers


# -- tasks: routines, goals, tags ---------------------------------------------------------


async def _run_as_task(kind: str, name: str, args: dict[str, Any], body: Coroutine) -> Any:
    executor = current_executor()
    task = executor._begin_task(kind, name, args, _current_task.get())
    token = _current_task.set(task)
    try:
        result = await body
    except GeneratorExit:
        raise
    except Aborted:
        executor._end_task(task, "aborted")
        raise
    except BaseException as failure:
        executor._end_task(task, "failed", failure)
        raise
    else:
        executor._end_task(task, "succeeded")
        return result
    finally:
        _current_task.reset(token)


def routine(fn: Callable[..., Coroutine[Any, Any, Any]]) -> Callable[..., Coroutine[Any, Any, Any]]:
    """Makes an `async def` a routine: each call runs as a task named after it.

    The routine's parameters are the task's arguments and its first local variables; those
    that events can carry (numbers, strings, poses, ...) are logged with the task's begin.
    """
    signature = inspect.signature(fn)

    @functools.wraps(fn)
    async def call(*args: Any, **kwargs: Any) -> Any:
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        return await _run_as_task("routine", fn.__name__, dict(bound.arguments), fn(*args, **kwargs))

    return call


_goal_plans: dict[str, Callable[..., Coroutine[Any, Any, Any]]] = {}


def goal_plan(name: str) -> Callable[[Callable[..., Coroutine]], Callable[..., Coroutine]]:
    """Declares the plan that achieves goal `name`: `achieve(name, ...)` runs it."""

    def register(fn: Callable[..., Coroutine[Any, Any, Any]]) -> Callable[..., Coroutine]:
        known = _goal_plans.get(name)
        if known is not None and known.__qualname__ != fn.__qualname__:
            raise ValueError(f"goal {name!r} is already achieved by {known.__qualname__}")
        _goal_plans[name] = fn
        return fn

    return register


async def achieve(name: str, *args: Any, **kwargs: Any) -> Any:
    """Achieves a goal by running its plan as a task of kind `goal`."""
    try:
        plan = _goal_plans[name]
    except KeyError:
        known = ", ".join(sorted(_goal_plans)) or "none"
        raise LookupError(f"no plan achieves goal {name!r}; known goals: {known}") from None
    bound = inspect.signature(plan).bind(*args, **kwargs)
    bound.apply_defaults()
    return await _run_as_task("goal", name, dict(bound.arguments), plan(*args, **kwargs))


@contextmanager
def tag(name: str) -> Iterator[Task]:
    """Marks a block of a plan as a task: `with tag("fetch"): await ...`."""
    executor = current_executor()
    task = executor._begin_task("tag", name, {}, _current_task.get())
    token = _current_task.set(task)
    try:
        yield task
    except GeneratorExit:
        raise
    except Aborted:
        executor._end_task(task, "aborted")
        raise
    except BaseException as failure:
        executor._end_task(task, "failed", failure)
        raise
    else:
        executor._end_task(task, "succeeded")
    finally:
        _current_task.reset(token)
