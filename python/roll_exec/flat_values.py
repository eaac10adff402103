"""Values as flat tables: a compound as a column per argument, and numbers without float noise.

A pandas or polars user wants `goal_x, goal_y, goal_theta` rather than a cell of JSON. A
compound term (roll_exec.values: a tuple whose first element is its functor) becomes a column
per argument, named after the argument where the functor is known (`pose(X, Y, Theta)`:
`_x`, `_y`, `_theta`) and by position otherwise (`_1` .. `_n`), recursively for compounds
inside compounds. A variable is flattened only when every row holds the same functor with the
same number of arguments there, none of them None; lists, series (`T-V` samples) and variables of mixed kinds
stay one column, which roll_exec.values writes as JSON text.

`flat_table` keeps, for each flattened variable, its functor and the columns of its
arguments (`Shape`), so `unflatten` builds the compounds again: a table written flat reads
back equal (roll_learn.parquet_experience).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from .values import Value

# argument names of the compounds robots use most, by (functor, arity)
ARGUMENT_NAMES: dict[tuple[str, int], tuple[str, ...]] = {
    ("pose", 3): ("x", "y", "theta"),
    ("pose", 7): ("x", "y", "z", "qx", "qy", "qz", "qw"),
    ("point", 2): ("x", "y"),
    ("point", 3): ("x", "y", "z"),
    ("position", 3): ("x", "y", "z"),
    ("quaternion", 4): ("x", "y", "z", "w"),
    ("twist", 3): ("vx", "vy", "omega"),
}


def argument_names(functor: str, arity: int) -> tuple[str, ...]:
    return ARGUMENT_NAMES.get((functor, arity), tuple(str(i) for i in range(1, arity + 1)))


def is_compound(value: Value) -> bool:
    return type(value) is tuple and bool(value) and type(value[0]) is str


@dataclass(frozen=True)
class Shape:
    """How a variable is laid out in columns: one `column` (a value, kind given by the
    writer), or a compound `functor` whose arguments are `args`, each a Shape of its own."""

    column: str
    functor: str | None = None
    args: tuple[Shape, ...] = field(default=())

    def columns(self) -> list[str]:
        return [self.column] if self.functor is None else [c for arg in self.args for c in arg.columns()]

    def to_dict(self) -> dict[str, Any]:
        if self.functor is None:
            return {"column": self.column}
        return {"column": self.column, "functor": self.functor, "args": [arg.to_dict() for arg in self.args]}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Shape:
        return cls(data["column"], data.get("functor"), tuple(cls.from_dict(arg) for arg in data.get("args", ())))


def shape_of(column: str, values: Sequence[Value]) -> Shape:
    """The layout of a variable's values over all rows (None is a missing value)."""
    present = [value for value in values if value is not None]
    if not present or not all(is_compound(value) for value in present):
        return Shape(column)
    functor, arity = present[0][0], len(present[0]) - 1
    if arity == 0 or any(value[0] != functor or len(value) - 1 != arity or None in value[1:] for value in present):
        return Shape(column)  # (an argument None would read back as a missing value)
    args = tuple(shape_of(f"{column}_{name}", [None if value is None else value[i + 1] for value in values])
                 for i, name in enumerate(argument_names(functor, arity)))
    return Shape(column, functor, args)


def flat_cells(shape: Shape, value: Value) -> list[tuple[str, Value]]:
    """(column, value) of one row's value laid out by `shape`."""
    if shape.functor is None:
        return [(shape.column, value)]
    return [cell for i, arg in enumerate(shape.args)
            for cell in flat_cells(arg, None if value is None else value[i + 1])]


def unflatten(shape: Shape, row: dict[str, Value]) -> Value:
    """The value `flat_cells` laid out, from a row of columns; None when all its columns are empty."""
    if shape.functor is None:
        return row.get(shape.column)
    args = [unflatten(arg, row) for arg in shape.args]
    return None if all(arg is None for arg in args) else (shape.functor, *args)


def flat_table(rows: Sequence[dict[str, Value]], columns: Sequence[str]) -> tuple[list[str], list[dict[str, Value]],
                                                                                  list[Shape]]:
    """The flat columns, rows and shapes of rows keyed by `columns` (in that order)."""
    shapes = [shape_of(column, [row.get(column) for row in rows]) for column in columns]
    flat_columns = [name for shape in shapes for name in shape.columns()]
    if len(set(flat_columns)) != len(flat_columns):  # a flat name clashes with another column: keep them whole
        shapes = [Shape(column) for column in columns]
        flat_columns = list(columns)
    flat_rows = [dict(cell for shape in shapes for cell in flat_cells(shape, row.get(shape.column))) for row in rows]
    return flat_columns, flat_rows, shapes


SIGNIFICANT_DIGITS = 12


def without_noise(value: Any) -> Any:
    """Floats rounded to 12 significant digits, inside lists, tuples and dicts too: a time that
    is a sum of ticks, 51.449999999999996, is shown 51.45; a value measured to more digits than
    that is no measurement a robot makes."""
    kind = type(value)
    if kind is float:
        return float(f"{value:.{SIGNIFICANT_DIGITS}g}") if math.isfinite(value) else value
    if kind is list or kind is tuple:
        return kind(without_noise(item) for item in value)
    if kind is dict:
        return {key: without_noise(item) for key, item in value.items()}
    return value
