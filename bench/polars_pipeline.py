"""A second baseline of bench_commands.py: the rows of specs/navigation_time.pl's abstract
experience, navigation_time_abstract_exp, found with polars from an MCAP log.

    python bench/polars_pipeline.py LOG [OUT.json]

It uses nothing of roll: the events come from extractor.py's plain reader (the `mcap` library
and `json`), then polars does the rest. A navigation is a run of the routine go2pose that
succeeded (spec: aborted and failed runs are discarded); at its begin, the robot's pose is the
last change of the fluent robot_pose at or before that time (an as-of join) and the goal pose
its argument goal; the row is the distance between them, the start and goal headings against
the line joining them, each in (-pi, pi] (prolog/expression.pl's geometry), and the time it took.

polars is a benchmark-only dependency (bench/requirements.txt), not one of roll's.
"""

from __future__ import annotations

import gc
import json
import math
import sys
from pathlib import Path

import polars as pl

import extractor

ROUTINE, FLUENT, GOAL = "go2pose", "robot_pose", "goal"


def frames(events: list[tuple]) -> tuple[pl.DataFrame, pl.DataFrame, pl.DataFrame]:
    """The go2pose runs begun (with their goal), the tasks ended, and the robot's poses."""
    begun = [(task, t, dict(args)[GOAL]) for kind, t, task, _, task_kind, name, args, *_ in
             (e for e in events if e[0] == "task_begin") if task_kind == "routine" and name == ROUTINE]
    ended = [(e[2], e[1], e[3]) for e in events if e[0] == "task_end"]
    poses = [(e[1], e[3]) for e in events if e[0] == "fluent" and e[2] == FLUENT]
    runs = pl.DataFrame({"task": [b[0] for b in begun], "begin": [float(b[1]) for b in begun],
                         "gx": [float(b[2][1]) for b in begun], "gy": [float(b[2][2]) for b in begun],
                         "gtheta": [float(b[2][3]) for b in begun]})
    ends = pl.DataFrame({"task": [e[0] for e in ended], "end": [float(e[1]) for e in ended],
                         "outcome": [e[2] if isinstance(e[2], str) else e[2][0] for e in ended]})
    pose = pl.DataFrame({"t": [float(p[0]) for p in poses], "sx": [float(p[1][1]) for p in poses],
                         "sy": [float(p[1][2]) for p in poses], "stheta": [float(p[1][3]) for p in poses]})
    # the last change at an instant is the value then
    return runs, ends, pose.unique(subset="t", keep="last", maintain_order=True)


def difference_radian(a: pl.Expr, b: pl.Expr) -> pl.Expr:
    d = a - b
    return d - 2 * math.pi * ((d - math.pi) / (2 * math.pi)).ceil()


def navigation_rows(events: list[tuple]) -> pl.DataFrame:
    runs, ends, pose = frames(events)
    joined = (runs.sort("begin")
              .join_asof(pose, left_on="begin", right_on="t", strategy="backward")
              .join(ends, on="task", how="inner")
              .filter(pl.col("outcome") == "succeeded"))
    offset = pl.arctan2(pl.col("gy") - pl.col("sy"), pl.col("gx") - pl.col("sx"))
    return joined.select(
        "task", "begin", "end",
        ((pl.col("gx") - pl.col("sx")) ** 2 + (pl.col("gy") - pl.col("sy")) ** 2).sqrt().alias("dist"),
        difference_radian(pl.col("stheta"), offset).alias("start_phi"),
        difference_radian(pl.col("gtheta"), offset).alias("end_phi"),
        (pl.col("end") - pl.col("begin")).alias("navigation_time"),
    ).sort("task")


def rows(path: str) -> dict[int, list[float]]:
    """task -> [begin, end, dist, start_phi, end_phi, navigation_time]."""
    gc.disable()  # millions of tuples and no cycles, as extractor.extract does
    try:
        found = navigation_rows(extractor.read_events(path))
    finally:
        gc.enable()
    return {row[0]: list(row[1:]) for row in found.iter_rows()}


if __name__ == "__main__":
    found = rows(sys.argv[1])
    if len(sys.argv) > 2:
        Path(sys.argv[2]).write_text(json.dumps(found))
    print(f"{len(found)} rows of navigation_time_abstract_exp")
