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
    """JSON form of an event value: compounds become {"functor": f, "args": [...]}.

    Arguments and lists without compounds inside are passed through as they are (a JSON
    encoder writes a tuple as an array), so the common flat values cost no copy. JSON has no
    NaN or infinity: encoders write such a float as null.
    """
    kind = type(value)
    if kind is tuple:
        args = value[1:]
        return {"functor": value[0], "args": args if _flat(args) else [to_json(arg) for arg in args]}
    if kind is list:
        return value if _flat(value) else [to_json(item) for item in value]
    return value


def from_json(value: Any) -> Value:
    """Inverse of to_json, for decoded JSON; raises NotDecodable for an object that is no compound.

    A list without objects inside is returned as it is, not copied.
    """
    # This runs for nearly every event read, so its tests are written out, not called.
    kind = type(value)
    if kind is dict:
        functor, args = value.get("functor"), value.get("args")
        if len(value) != 2 or type(functor) is not str or type(args) is not list:
            raise NotDecodable(f'a compound value is {{"functor": name, "args": [...]}}, not {value!r}')
        if _SCALARS.issuperset(map(type, args)):
            return (functor, *args)
        return (functor, *[from_json(arg) for arg in args])
    if kind is list:
        return value if _SCALARS.issuperset(map(type, value)) else [from_json(item) for item in value]
    return value


class NotDecodable(ValueError):
    """JSON that is not the form of any event value."""


_SCALARS = frozenset({str, int, float, bool, type(None)})


def _flat(items: tuple | list) -> bool:
    # The type test runs in C over the whole sequence, much cheaper than a Python loop.
    return _SCALARS.issuperset(map(type, items))


# JSON Schema definitions of the JSON form of values, for schemas that reference "#/$defs/Value".
VALUE_JSON_SCHEMA_DEFS: dict[str, Any] = {
    "Value": {
        "description": "an event value: a number, string, boolean, null, an array of values, or a compound term",
        "anyOf": [
            {"type": ["number", "string", "boolean", "null"]},
            {"type": "array", "items": {"$ref": "#/$defs/Value"}},
            {"$ref": "#/$defs/Compound"},
        ],
    },
    "Compound": {
        "description": "a compound term such as pose(x, y, theta): its functor and its arguments",
        "type": "object",
        "properties": {
            "functor": {"type": "string"},
            "args": {"type": "array", "items": {"$ref": "#/$defs/Value"}},
        },
        "required": ["functor", "args"],
        "additionalProperties": False,
    },
}
