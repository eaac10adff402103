"""`parquet_experience`: experiences in a Parquet file, flat columns for pandas, polars and DuckDB.

One row an episode, the columns of the other tables roll writes (`run`, `task`,
`episode_begin`, `episode_end`, `begin_VAR`, `end_VAR`, `provenance`), except that a compound
is a column per argument (roll_exec.flat_values: `begin_goal_x`, `begin_goal_y`,
`begin_goal_theta` for a pose), so `pandas.read_parquet(file)` gives numbers to compute with.
A column of numbers is a double column (an integer one int64), of symbols a string column, of
booleans a boolean one; a list, a series or a variable of mixed kinds is a string column of
its JSON text (roll_exec.values.to_text). The file's metadata `roll.experiences` keeps each
variable's layout and each column's kind, so the file reads back equal; a Parquet file
without it is refused, never replaced.

pyarrow is imported when such a file is first opened: roll's other commands never load it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from roll_exec.flat_values import Shape, flat_table, unflatten
from roll_exec.values import Value, from_cell, to_text

from .experience import Experience, Provenance
from .experience_classes import _RewrittenFile

METADATA_KEY = b"roll.experiences"
FORMAT = "roll-experiences"
_INT64 = range(-2**63, 2**63)
_EXACT = 2**53  # an integer a double holds exactly


class ParquetExperience(_RewrittenFile):
    """Experiences in a Parquet file, compounds as flat columns (see the module's text)."""

    kind = "Parquet experience file"

    def _write(self, path: Path, experiences: Sequence[Experience]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = [{**{f"begin_{k}": v for k, v in e.begin.items()}, **{f"end_{k}": v for k, v in e.end.items()}}
                for e in experiences]
        variables = list(dict.fromkeys(column for row in rows for column in row))
        columns, flat_rows, shapes = flat_table(rows, variables)
        arrays: dict[str, Any] = {
            "run": pa.array([e.key[0] for e in experiences], pa.string()),
            "task": pa.array([to_text(e.key[1]) for e in experiences], pa.string()),  # a number or an interval's text
            "episode_begin": pa.array([e.begin_time for e in experiences], pa.float64()),
            "episode_end": pa.array([e.end_time for e in experiences], pa.float64()),
        }
        kinds, integers = {}, {}
        for column in columns:
            values = [row.get(column) for row in flat_rows]
            kinds[column], arrays[column] = arrow_column(values)
            if kinds[column] == "number" and any(type(value) is int for value in values):
                # a double column, 0 beside 8.2: which rows were integers, so they read back as such
                integers[column] = [i for i, value in enumerate(values) if type(value) is int]
        arrays["provenance"] = pa.array([e.provenance.to_json() if e.provenance else None for e in experiences],
                                        pa.string())
        metadata = {"format": FORMAT, "shapes": [shape.to_dict() for shape in shapes], "kinds": kinds,
                    "integers": integers}
        table = pa.table(arrays).replace_schema_metadata({METADATA_KEY: json.dumps(metadata).encode()})
        pq.write_table(table, path)

    def _read(self) -> list[Experience]:
        import pyarrow.parquet as pq

        table = pq.read_table(self.path)
        metadata = _roll_metadata(table.schema.metadata or {})
        shapes = [Shape.from_dict(shape) for shape in metadata["shapes"]]
        kinds: dict[str, str] = metadata["kinds"]
        data = table.to_pydict()
        for column, rows in metadata.get("integers", {}).items():
            whole = set(rows)
            data[column] = [int(value) if i in whole and value is not None else value
                            for i, value in enumerate(data[column])]
        experiences = []
        for i in range(table.num_rows):
            cells = {column: _value(kinds[column], data[column][i]) for column in kinds}
            values = {shape.column: unflatten(shape, cells) for shape in shapes}
            provenance = data["provenance"][i]
            experiences.append(Experience(
                key=(data["run"][i], from_cell(data["task"][i])), begin_time=data["episode_begin"][i],
                end_time=data["episode_end"][i],
                begin={k.removeprefix("begin_"): v for k, v in values.items() if k.startswith("begin_") and v is not None},
                end={k.removeprefix("end_"): v for k, v in values.items() if k.startswith("end_") and v is not None},
                provenance=Provenance.from_json(provenance) if provenance else None))
        return experiences


def _roll_metadata(metadata: dict[bytes, bytes]) -> dict[str, Any]:
    text = metadata.get(METADATA_KEY)
    if text is None:
        raise ValueError("it is a Parquet file roll did not write (no roll.experiences metadata); "
                         "name another file")
    content = json.loads(text)
    if content.get("format") != FORMAT:
        raise ValueError(f"its roll.experiences metadata is of format {content.get('format')!r}, not {FORMAT}")
    return content


def arrow_column(values: list[Value]) -> tuple[str, Any]:
    """(the kind, the pyarrow array) of a flat column's values; None is a missing value."""
    import pyarrow as pa

    present = [value for value in values if value is not None]
    if present and all(type(value) is bool for value in present):
        return "boolean", pa.array(values, pa.bool_())
    if present and all(type(value) is int and value in _INT64 for value in present):
        return "integer", pa.array(values, pa.int64())
    if present and all(type(value) is float or type(value) is int and abs(value) <= _EXACT for value in present):
        return "number", pa.array([None if value is None else float(value) for value in values], pa.float64())
    if present and all(type(value) is str for value in present):
        return "string", pa.array(values, pa.string())
    return "json", pa.array([None if value is None else to_text(value) for value in values], pa.string())


def _value(kind: str, cell: Any) -> Value:
    if cell is None:
        return None
    return from_cell(cell) if kind == "json" else cell
