"""Learning while the robot works: `learn` inside a plan, and re-learning as experiences come.

The paper (section 6.3) lets `learn` be called at any place of a plan. Here

    await learn_in_plan("go2pose_time_model", store)

learns at that instant of the plan and returns the LearningResult, or None when learning
failed: the failure is logged and in the models' history, the model in use stays, the plan
goes on. And

    relearning = relearn_every(10, "go2pose_time_model", store)
    executor.run(pursue(plan(), acquire_experiences(observer), relearning.loop()))
    relearning.curve.points

re-learns each time 10 more experiences are stored, beside the plan and the observer;
`relearning.curve` is its learning curve: the validation error against the number of
experiences, and whether each new model replaced the one in use. `learn_continually` runs
all three and returns the curve.

The fit runs in the plan's thread, inside one tick of the executor (the executor is
single-threaded, Prolog is called from it only): the simulated clock does not move while it
fits, and a fit of these sizes takes milliseconds (a depth-8 tree on 1e3 rows, 5 ms).
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Coroutine
from dataclasses import dataclass, field
from typing import Any, NoReturn

from roll_exec import Executor, current_executor, pursue, routine, sleep

from .acquisition import ExperienceStore, Observer, acquire_experiences
from .errors import RollError
from .problems import DEFAULT_HELD_OUT_FRACTION, DEFAULT_MIN_EXAMPLES, LearningResult, learn, learning_problem

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LearningOptions:
    """How `learn` is called: see roll_learn.problems.learn."""

    min_examples: int = DEFAULT_MIN_EXAMPLES
    models_dir: str | os.PathLike[str] | None = None
    held_out_fraction: float = DEFAULT_HELD_OUT_FRACTION
    force: bool = False  # put every new model in use, better than its baseline and the model in use or not


def attempt_learning(problem_id: str, store: ExperienceStore, executor: Executor,
                     options: LearningOptions = LearningOptions()) -> tuple[LearningResult | None, str | None]:
    """(the result, None) or (None, why learning failed): never raises an Exception."""
    try:
        return learn(problem_id, store, executor, options.min_examples, models_dir=options.models_dir,
                     held_out_fraction=options.held_out_fraction, force=options.force), None
    except RollError as error:
        log.warning("learning %s failed, the model in use stays: %s", problem_id, error)
        return None, str(error)
    except Exception as error:  # a learner's bug must not end the plan that learns
        log.warning("learning %s failed, the model in use stays", problem_id, exc_info=True)
        return None, f"{type(error).__name__}: {error}"


@routine
async def learn_in_plan(problem_id: str, store: ExperienceStore, options: LearningOptions = LearningOptions()
                        ) -> LearningResult | None:
    """Learns `problem_id` now, from inside a plan; a routine, so the log shows when.

    Returns the LearningResult, or None when learning failed (logged, kept in the history);
    it never fails the plan.
    """
    result, _ = attempt_learning(problem_id, store, current_executor(), options)
    return result


@routine
async def relearn(problem_id: str, store: ExperienceStore, options: LearningOptions
                  ) -> tuple[LearningResult | None, str | None]:
    """One re-learning of the continual loop, a routine as learn_in_plan is."""
    return attempt_learning(problem_id, store, current_executor(), options)


@dataclass(frozen=True)
class CurvePoint:
    """One re-learning: at executor time `time`, with `experiences` stored.

    `validation_error` is the new model's on its held-out experiences, `previous_error` the
    model in use's on the same ones; `refused` says the new model was no better than its
    baseline, so not put in use; `error` says why learning failed (the others are then None or
    0), `seconds` is the wall time the attempt took.
    """

    time: float
    experiences: int
    training: int = 0
    held_out: int = 0
    validation_error: float | None = None
    previous_error: float | None = None
    replaced: bool = False
    error: str | None = None
    seconds: float = 0.0
    refused: bool = False


@dataclass
class LearningCurve:
    """The re-learnings of one problem, in order."""

    problem: str
    points: list[CurvePoint] = field(default_factory=list)

    def errors(self) -> list[tuple[int, float]]:
        """(experiences stored, validation error) of each successful re-learning."""
        return [(p.experiences, p.validation_error) for p in self.points if p.validation_error is not None]


class Relearning:
    """Re-learns a problem every `every` new experiences of its parent; see `relearn_every`."""

    def __init__(self, every: int, problem_id: str, store: ExperienceStore, period: float,
                 options: LearningOptions) -> None:
        if every < 1:
            raise ValueError(f"re-learning needs a positive number of new experiences, not {every}")
        self.every = every
        self.problem_id = problem_id
        self.store = store
        self.period = period
        self.options = options
        self.curve = LearningCurve(problem_id)
        self._learned_at = 0  # experiences stored at the last re-learning

    async def loop(self) -> NoReturn:
        """Runs beside the plan until it is aborted (by the `pursue` it is in)."""
        executor = current_executor()
        while True:
            await sleep(self.period)
            stored = self._stored()
            if stored is not None and stored - self._learned_at >= self.every:
                self._learned_at = stored
                await self._relearn(executor, stored)

    async def _relearn(self, executor: Executor, stored: int) -> None:
        start = time.perf_counter()
        result, failure = await relearn(self.problem_id, self.store, self.options)
        seconds = time.perf_counter() - start
        if result is None:
            point = CurvePoint(executor.now, stored, error=failure, seconds=seconds)
        else:
            point = CurvePoint(executor.now, stored, len(result.training), len(result.validation),
                               result.validation_error, result.previous_error, result.replaced, seconds=seconds,
                               refused=result.refused)
        self.curve.points.append(point)

    def _stored(self) -> int | None:
        """How many experiences the problem's parent has stored, or None when that cannot be
        asked now (its spec is not loaded): re-learning waits, it does not stop."""
        try:
            return len(self.store[learning_problem(self.problem_id).parent])
        except Exception as error:  # whatever storage raises, the loop must go on
            log.warning("re-learning %s: cannot count its experiences: %s", self.problem_id, error)
            return None


def relearn_every(n_new_experiences: int, problem_id: str, store: ExperienceStore, *, period: float = 1.0,
                  options: LearningOptions = LearningOptions()) -> Relearning:
    """Re-learning of `problem_id` each time `n_new_experiences` more experiences are stored.

    Run its `loop()` beside the plan and the observer that stores the experiences; it looks
    every `period` seconds of the executor's clock. Each re-learning is a point of its
    `curve`; one that fails is logged and recorded, and the loop goes on.
    """
    return Relearning(n_new_experiences, problem_id, store, period, options)


def learn_continually(executor: Executor, plan: Coroutine[Any, Any, Any], observer: Observer, problem_id: str,
                      every: int, *, period: float = 1.0,
                      options: LearningOptions = LearningOptions()) -> LearningCurve:
    """Runs `plan` with its experiences acquired by `observer` and `problem_id` re-learned
    every `every` new ones; returns the learning curve when the plan ends."""
    relearning = relearn_every(every, problem_id, observer.store, period=period, options=options)
    executor.run(pursue(plan, acquire_experiences(observer), relearning.loop()), name="learn_continually")
    return relearning.curve
