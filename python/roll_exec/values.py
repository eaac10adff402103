"""The values events carry, and their two encodings: tuples for Prolog, JSON for MCAP.

A value is a number, a string, a boolean, None, a list of values, or a compound term written as
a tuple whose first element is its functor, `("pose", x, y, theta)`. Objects offering
`to_term()` (such as a pose) encode as the compound they return.
"""

from __future__ import annotations

from typing import Any

Value = Any


class NotEncodable(TypeError):
    """A value that events cannot carry."""


def encode(value: Any) -> Value:
    """The event value of a Python value; raises NotEncodable for other objects."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    to_term = getattr(value, "to_term", None)
    if to_term is not None:
        return _compound(to_term())
    if isinstance(value, tuple) and value and isinstance(value[0], str):
        return _compound(value)
    if isinstance(value, list | tuple):
        return [encode(item) for item in value]
    raise NotEncodable(f"cannot record a {type(value).__name__} in an event")


def _compound(term: tuple) -> tuple:
    functor, *args = term
    if not isinstance(functor, str):
        raise NotEncodable(f"a compound term needs a string functor, not {functor!r}")
    return (functor, *(encode(arg) for arg in args))


def to_json(value: Value) -> Any:
    """JSON form of an event value: compounds become {"functor": f, "args": [...]}."""
    if isinstance(value, tuple):
        functor, *args = value
        return {"functor": functor, "args": [to_json(arg) for arg in args]}
    if isinstance(value, list):
        return [to_json(item) for item in value]
    return value


def from_json(value: Any) -> Value:
    """Inverse of to_json."""
    if isinstance(value, dict):
        return (value["functor"], *(from_json(arg) for arg in value["args"]))
    if isinstance(value, list):
        return [from_json(item) for item in value]
    return value
