"""Plan failures, as RPL has them: exceptions with a class, handled by plans or ending tasks."""

from __future__ import annotations


class PlanFailure(Exception):
    """A failure of a plan: caught by failure handling or it ends the task as failed."""


class TimeoutFailure(PlanFailure):
    """A task ran past the time it was given and was aborted."""


class Aborted(BaseException):
    """Thrown into a task to abort it. A BaseException, so `except Exception` cannot swallow it."""
