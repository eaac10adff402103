"""The values events and experiences carry, and their encodings: tuples for Prolog, JSON for
MCAP, and cells for tables (SQLite, CSV).

A value is a number, a string, a boolean, None, a list of values, or a compound term written as
a tuple whose first element is its functor, `("pose", x, y, theta)`. Objects offering
`to_term()` (such as a pose) encode as the compound they return. A tuple whose first element is
not a string is a pair as Prolog writes `T-V`: a `during` series is a list of samples
`(time, value)`. Its JSON form is the compound `-`, `{"functor": "-", "args": [T, V]}`, and it
reads back as the tuple of its arguments, as Prolog's `-` terms reach Python (so a compound
whose functor is the string "-" reads back as that tuple, which Prolog takes for the same term).

This module is the one codec of values: `to_json`/`from_json` for JSON (event logs, MCAP
experience files), `to_cell`/`to_text` and `from_cell` for the columns of a table, and
`json_text`, the text json.dumps writes, for the JSON a table holds.
"""

from __future__ import annotations

import json
import json.encoder
import math
import re
import reprlib
import sys
from collections.abc import Callable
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
        if not value or type(value[0]) is not str:  # a pair T-V: the compound -
            return {"functor": "-", "args": value if _flat(value) else [to_json(item) for item in value]}
        args = value[1:]
        return {"functor": value[0], "args": args if _flat(args) else [to_json(arg) for arg in args]}
    if kind is list:
        return value if _flat(value) else [to_json(item) for item in value]
    return value


MAX_DEPTH = 100
"""How deep lists and compounds may nest in a value read: a deeper one is refused (NotDecodable)
rather than recursed into until Python's stack runs out."""


def from_json(value: Any, depth: int = 0) -> Value:
    """Inverse of to_json, for decoded JSON; raises NotDecodable for an object that is no compound,
    or for lists and compounds nested more than MAX_DEPTH deep (`depth`: how deep `value` is).

    A list without objects inside is returned as it is, not copied.
    """
    # This runs for nearly every event read, so its tests are written out, not called.
    kind = type(value)
    if kind is dict:
        functor, args = value.get("functor"), value.get("args")
        if len(value) != 2 or type(functor) is not str or type(args) is not list:
            raise NotDecodable(f'a compound value is {{"functor": name, "args": [...]}}, not {brief(value)}')
        if not _SCALARS.issuperset(map(type, args)):
            if depth + 1 >= MAX_DEPTH:
                raise NotDecodable(_TOO_DEEP)
            args = [from_json(arg, depth + 1) for arg in args]
        return tuple(args) if functor == "-" else (functor, *args)
    if kind is list:
        if _SCALARS.issuperset(map(type, value)):
            return value
        if depth + 1 >= MAX_DEPTH:
            raise NotDecodable(_TOO_DEEP)
        return [from_json(item, depth + 1) for item in value]
    return value


_TOO_DEEP = f"a value nests lists and compounds more than {MAX_DEPTH} deep, the most roll takes"


def brief(value: Any) -> str:
    """The repr of a value cut short, for a message: a log's value may be megabytes, or nested
    thousands deep."""
    return _BRIEF.repr(value)


def shortened(text: str, limit: int = 300) -> str:
    """A text a message quotes, cut to about `limit` characters: a log's values and names may be
    megabytes. Its middle is left out, so that what a message says after a value stays."""
    if len(text) <= limit:
        return text
    half = limit // 2
    return f"{text[:half]} ...({len(text) - 2 * half} characters left out)... {text[-half:]}"


def _brief_repr() -> reprlib.Repr:
    shortened = reprlib.Repr()
    shortened.maxlevel, shortened.maxdict, shortened.maxlist, shortened.maxtuple = 4, 4, 6, 6
    shortened.maxstring, shortened.maxother, shortened.maxlong = 80, 80, 40
    return shortened


_BRIEF = _brief_repr()


class NotDecodable(ValueError):
    """JSON that is not the form of any event value."""


_SCALARS = frozenset({str, int, float, bool, type(None)})


def _make_json_text() -> Callable[[Any], str]:
    """json.dumps with its default options, its C encoder made once: json.dumps makes one at
    each call, more than half its cost for the few numbers of a pose. The same encoder with
    the same options writes the same text. (msgspec is faster still, but writes JSON without
    spaces, other float texts, 1e16 for 1e+16, and NaN as null, which reads back as None.)"""
    make_encoder = getattr(json.encoder, "c_make_encoder", None)
    default = json.JSONEncoder()
    try:
        # markers None: no check for circular data, which to_json would have recursed into first
        encoder = make_encoder(None, default.default, json.encoder.encode_basestring_ascii, None,
                               default.key_separator, default.item_separator, default.sort_keys,
                               default.skipkeys, default.allow_nan)
        probe = {"functor": "pose", "args": (0.5, -1e+16, math.nan, 3, True, None, "é\n")}
        if "".join(encoder(probe, 0)) == json.dumps(probe):
            return lambda data: "".join(encoder(data, 0))
    except TypeError:  # no C part (None), or a Python whose C encoder takes other arguments
        pass
    return json.dumps


json_text: Callable[[Any], str] = _make_json_text()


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


# ---------------------------------------------------------------------------------------------
# Cells of a table: SQLite columns and CSV fields
#
# A number or a string stays what it is, so SQL users compare and average columns as they are;
# every other value (a boolean, a list, a series, a compound, an integer beyond 64 bits, NaN)
# is the JSON text of to_json. A string that would read as JSON (it starts with [, { or ", or
# is a JSON number or literal) is written as a JSON string, "12", so every cell reads back as
# the value stored.

_INT64 = range(-2**63, 2**63)
_JSON_NUMBER = re.compile(r"-?(?:0|[1-9][0-9]*)(?:\.[0-9]+)?(?:[eE][+-]?[0-9]+)?")
_JSON_WORDS = frozenset({"true", "false", "null", "NaN", "Infinity", "-Infinity"})


MAX_INT_DIGITS = sys.get_int_max_str_digits() or 4300
"""The most digits an integer stored may have: Python writes none longer as text (JSON, CSV, an
SQLite cell beyond 64 bits), since doing so takes time quadratic in its length."""
_INT_TEXT_BOUND = 10 ** MAX_INT_DIGITS


def unstorable(value: Value, depth: int = 0) -> str | None:
    """Why a store cannot hold `value` (an integer of more than MAX_INT_DIGITS digits, lists and
    compounds nested more than MAX_DEPTH deep, inside it anywhere), or None if it can."""
    kind = type(value)
    if kind is int:
        if -_INT_TEXT_BOUND < value < _INT_TEXT_BOUND:
            return None
        digits = int(value.bit_length() * math.log10(2)) + 1
        return f"an integer of about {digits} digits, more than the {MAX_INT_DIGITS} a stored value may have"
    if kind is tuple or kind is list:
        if depth + 1 >= MAX_DEPTH and not _flat(value):
            return _TOO_DEEP
        return next((reason for item in value if (reason := unstorable(item, depth + 1)) is not None), None)
    return None


def to_cell(value: Value) -> int | float | str | None:
    """A value as an SQLite column holds it: None stays NULL (the variable is missing)."""
    kind = type(value)  # the common cells first: this runs for every value of every row stored
    if kind is float and value == value or kind is int and value in _INT64:  # NaN is not equal to itself
        return value
    if kind is str:
        return _string_text(value)
    if kind is tuple or kind is list:  # a compound, a pair, a series
        return json_text(to_json(value))
    value = _python_number(value)
    kind = type(value)
    if value is None or kind is int and value in _INT64 or kind is float and not math.isnan(value):
        return value
    return to_text(value)


def to_text(value: Value) -> str:
    """A value as a CSV field: the empty field is a missing value, numbers their JSON text."""
    kind = type(value)
    if kind is tuple or kind is list:
        return json_text(to_json(value))
    if kind is not str:
        value = _python_number(value)  # np.str_("left") too becomes a str
        if value is None:
            return ""
        if type(value) is not str:
            return json_text(to_json(value))
    return _string_text(value)


def _string_text(text: str) -> str:
    """A string as a cell or field: as it is, or its JSON text when it would read as other JSON."""
    return json_text(text) if text == "" or _reads_as_json(text) else text


def _python_number(value: Value) -> Value:
    """A numpy scalar (np.float32(0.5), np.bool_(True)) as Python's number or boolean; other
    values as they are."""
    if type(value) in _SCALARS or getattr(value, "shape", None) != ():
        return value
    return value.item()


def from_cell(cell: int | float | str | None) -> Value:
    """The value of a cell that to_cell or to_text wrote; an empty CSV field is None.

    Raises NotDecodable for text that starts as JSON but is none.
    """
    if type(cell) is not str:
        return cell
    if cell == "":
        return None
    if not _reads_as_json(cell):
        return cell
    try:
        return from_json(json.loads(cell))
    except json.JSONDecodeError as error:
        raise NotDecodable(f"{cell[:60]!r} starts as JSON but is none: {error}") from None


def _reads_as_json(text: str) -> bool:
    first = text[:1]
    if first in _JSON_OPENERS or text in _JSON_WORDS:
        return True
    # only a text starting with - or a digit can be a JSON number: most skip the pattern
    return first in _NUMBER_STARTS and _JSON_NUMBER.fullmatch(text) is not None


_JSON_OPENERS = frozenset('[{"')
_NUMBER_STARTS = frozenset("-0123456789")
