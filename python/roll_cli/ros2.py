"""`roll topics` and `roll convert`: what a ROS 2 bag holds, and a bag written as roll's own log."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from .common import fail, require_files, require_spec_files, user_mistakes, warnings_to_stderr


def topics_command(
    bag: Path = typer.Argument(..., help="a rosbag2 bag: its folder, or one .mcap file", show_default=False),
) -> None:
    """Lists a bag's topics, types and message counts (as `ros2 bag info` does), then a starting mapping
    (specs/nav2.pl's terms) for the action and pose topics it recognises."""
    from roll_ros2.bag import open_bag
    from roll_ros2.starting import starting_mapping

    warnings_to_stderr("topics")
    require_files("topics", [bag], "log")
    with user_mistakes("topics"):
        opened = open_bag(bag)
        for _ in opened.messages(wanted=set()):  # counts every topic's messages, decodes none
            pass
    width = max((len(name) for name in opened.topics), default=5)
    print(f"{opened.path}: {opened.storage} storage, {len(opened.files)} file{'s' if len(opened.files) != 1 else ''}"
          + (f", ROS 2 {opened.distro}" if opened.distro else ""))
    for topic in sorted(opened.topics.values(), key=lambda t: t.name):
        readable = "" if topic.schema else "  (no schema: not readable)"
        print(f"  {topic.name:<{width}}  {topic.type}  {topic.count}{readable}")
    print()
    print(starting_mapping(opened.topics), end="")
    if opened.damaged:
        raise typer.Exit(1)


def convert_command(
    bag: Path = typer.Argument(..., help="a rosbag2 bag: its folder, or one .mcap file", show_default=False),
    spec: list[Path] = typer.Option(..., "--spec", help="a spec file with the mapping (e.g. specs/nav2.pl); "
                                                        "repeatable"),
    out: Path = typer.Option(..., "--out", help="the roll log to write (.mcap)"),
) -> None:
    """Writes roll's own MCAP log of a bag's events, through the mapping of the specs."""
    from roll_exec.mcap_log import McapEventWriter
    from roll_learn.observe import load_specs, reader_warnings
    from roll_ros2.reader import BagEventReader

    warnings_to_stderr("convert")
    require_spec_files("convert", spec)
    require_files("convert", [bag], "log")
    if out.exists() and out.is_dir():
        raise fail("convert", f"--out {out} is a folder: give the file to write, e.g. {out / 'events.mcap'}")
    with user_mistakes("convert"):
        load_specs(spec)
        with reader_warnings(passed_on=True) as damage, BagEventReader(bag) as reader:
            out.parent.mkdir(parents=True, exist_ok=True)
            writer = McapEventWriter(out, reader.run)
            events = 0
            try:
                for batch in reader.batches():
                    writer.write_batch(batch)
                    events += len(batch)
            finally:
                writer.close()
    print(f"{out}: run {reader.run}, {events} events from {bag}")
    if damage:
        print(f"roll convert: {bag}: damaged; the events of its intact messages were written", file=sys.stderr)
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("topics")(topics_command)
    app.command("convert")(convert_command)
