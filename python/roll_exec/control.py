"""A control loop around a learned control routine (RoLL paper, 5.1: a routine is embedded into
a control loop, where a prediction model is simply called).

    commands = await control_loop(executor.models.controller("drive"), act=drive,
                                  done=lambda: arrived(), situation=lambda: {"target": goal})

Every tick the controller is called with the situation, its commands (a dict, in the order
of the spec's output conversion) go to `act`, until `done()` holds or `timeout` passes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .executor import current_executor, sleep
from .failures import TimeoutFailure


async def control_loop(controller: Callable[..., Any], act: Callable[[Any], None], done: Callable[[], bool],
                       situation: Callable[[], dict[str, Any]] = dict, timeout: float | None = None) -> int:
    """Runs `controller` once a tick until `done()`; returns how many ticks it ran.

    Raises TimeoutFailure (a plan failure) when `timeout` seconds pass first.
    """
    executor = current_executor()
    start, ticks = executor.now, 0
    while not done():
        if timeout is not None and executor.now - start >= timeout:
            raise TimeoutFailure(f"the control loop did not finish within {timeout} s")
        act(controller(**situation()))
        ticks += 1
        await sleep(executor.tick)
    return ticks
