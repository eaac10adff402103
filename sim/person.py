"""A person who comes into the kitchen now and then, walks about in it and leaves again.

The person is scripted, not simulated: from the seed, a :class:`PersonScript` draws how long
they stay away, the spots they walk to in the kitchen, how long they stand at each and how fast
they walk, and their position is a function of time along that script. The world shows them as
a body without a collision shape, so they walk through the robot rather than block it.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

__all__ = ["OUTSIDE", "PersonScript", "in_kitchen"]

OUTSIDE = (2.2, -3.6)
"""Where the person waits while not in the kitchen: in the corridor beyond the door."""

_DOOR_OUTSIDE = (2.2, -3.0)
_DOOR_INSIDE = (2.2, -2.2)
_ROOM = (-3.2, 3.2, -2.6, 2.6)  # x0, x1, y0, y1 of the kitchen's inside

# Rectangles (x0, x1, y0, y1) the person does not stand in: the furniture, the table and a
# margin around them.
_OCCUPIED = (
    (-2.8, -0.2, 1.7, 2.6),  # counter
    (1.5, 3.2, 1.7, 2.6),  # dishwasher
    (-3.2, -2.4, -1.5, 0.3),  # cupboard
    (-0.55, 1.55, -0.8, 0.8),  # table
)


def in_kitchen(x: float, y: float) -> bool:
    """Whether a point is inside the kitchen's walls."""
    x0, x1, y0, y1 = _ROOM
    return x0 < x < x1 and y0 < y < y1


class PersonScript:
    """The person's whereabouts over time, drawn from ``seed``: away for 5 to 40 s, then in the
    kitchen for one to three stops of 3 to 15 s at random free spots, walking at 0.8 to 1.3
    m/s, then away again. The script is extended as far as it is asked about; the same seed
    gives the same positions at the same times."""

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng([seed, 0x9E05])
        # piecewise linear: at time _times[i] the person is at _points[i]
        self._times: list[float] = [0.0]
        self._points: list[tuple[float, float]] = [OUTSIDE]

    def position(self, t: float) -> tuple[float, float]:
        """Where the person is at time ``t`` (seconds): a point on the floor."""
        while self._times[-1] < t:
            self._extend()
        i = bisect.bisect_right(self._times, t) - 1
        if i >= len(self._times) - 1:
            return self._points[-1]
        t0, t1 = self._times[i], self._times[i + 1]
        (x0, y0), (x1, y1) = self._points[i], self._points[i + 1]
        s = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        return (x0 + s * (x1 - x0), y0 + s * (y1 - y0))

    def in_kitchen(self, t: float) -> bool:
        return in_kitchen(*self.position(t))

    def _extend(self) -> None:
        """Appends one visit: a wait outside, the way in, the stops, the way out."""
        rng = self._rng
        self._stay(float(rng.uniform(5.0, 40.0)))
        speed = float(rng.uniform(0.8, 1.3))
        self._walk(_DOOR_OUTSIDE, speed)
        self._walk(_DOOR_INSIDE, speed)
        for _ in range(int(rng.integers(1, 4))):
            self._walk(self._free_spot(), speed)
            self._stay(float(rng.uniform(3.0, 15.0)))
        self._walk(_DOOR_INSIDE, speed)
        self._walk(_DOOR_OUTSIDE, speed)
        self._walk(OUTSIDE, speed)

    def _free_spot(self) -> tuple[float, float]:
        x0, x1, y0, y1 = _ROOM
        while True:  # the free floor is more than half the room: a few draws suffice
            x = float(self._rng.uniform(x0 + 0.4, x1 - 0.4))
            y = float(self._rng.uniform(y0 + 0.4, y1 - 0.4))
            if not any(a <= x <= b and c <= y <= d for a, b, c, d in _OCCUPIED):
                return (x, y)

    def _stay(self, seconds: float) -> None:
        self._times.append(self._times[-1] + seconds)
        self._points.append(self._points[-1])

    def _walk(self, to: tuple[float, float], speed: float) -> None:
        here = self._points[-1]
        self._times.append(self._times[-1] + math.dist(here, to) / speed)
        self._points.append(to)
