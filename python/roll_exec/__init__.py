"""roll_exec: the plan executor of roll (tasks, fluents, par/pursue, failures, events)."""

from .events import EventLog, MemorySink
from .executor import (
    Executor,
    Fluent,
    Task,
    achieve,
    changed,
    current_executor,
    current_task,
    goal_plan,
    par,
    pursue,
    routine,
    sleep,
    tag,
    wait_for,
    with_timeout,
)
from .failures import Aborted, PlanFailure, TimeoutFailure

__all__ = [
    "Aborted",
    "EventLog",
    "Executor",
    "Fluent",
    "MemorySink",
    "PlanFailure",
    "Task",
    "TimeoutFailure",
    "achieve",
    "changed",
    "current_executor",
    "current_task",
    "goal_plan",
    "par",
    "pursue",
    "routine",
    "sleep",
    "tag",
    "wait_for",
    "with_timeout",
]
