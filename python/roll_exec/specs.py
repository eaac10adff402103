"""Loading experience and learning-problem specs (`.pl` files) into Prolog.

A spec with mistakes is refused whole, with every mistake's file, line and what to write
instead; what was loaded before stays loaded, so a running executor is not disturbed.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from .prolog import bridge, query_once


@dataclass(frozen=True)
class SpecMistake:
    file: str
    line: int
    message: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line else self.file  # line 0: the file as a whole
        return f"{where}: {self.message}"


class SpecError(Exception):
    """A spec file was refused; `mistakes` says where and why."""

    def __init__(self, mistakes: list[SpecMistake]) -> None:
        self.mistakes = mistakes
        super().__init__("\n".join(str(mistake) for mistake in mistakes))


def load_spec(path: str | Path) -> list[str]:
    """Loads a spec file; returns the names it defines or raises SpecError."""
    path = Path(path)
    problem = spec_file_problem(path)
    if problem is not None:
        raise SpecError([problem])
    content = path.read_bytes()
    content_hash = hashlib.sha256(content).hexdigest()
    deep_line = too_deep_line(content.decode("utf-8"))
    if deep_line is not None:
        message = query_once("roll_messages:message_text(roll_spec(too_deep(D)), M)", {"D": MAX_TERM_DEPTH})["M"]
        raise SpecError([SpecMistake(str(path.resolve()), deep_line, message)])  # named as Prolog names files
    names, mistakes = bridge("py_load_spec", str(path.resolve()))
    if mistakes:
        shown = [SpecMistake(str(f), int(line), str(m)) for f, line, m in mistakes[:MAX_MISTAKES_SHOWN]]
        if len(mistakes) > MAX_MISTAKES_SHOWN:
            shown.append(SpecMistake(str(path.resolve()), 0, f"{len(mistakes) - MAX_MISTAKES_SHOWN:,} more mistakes "
                                                            "not shown: correct these first"))
        raise SpecError(shown)
    _content_hashes[str(path.resolve())] = content_hash
    return list(names)


_content_hashes: dict[str, str] = {}


MAX_MISTAKES_SHOWN = 100
"""A spec's mistakes past the first hundred are counted, not listed: a file of thousands of
mistakes (a generated one, say) would bury the first under pages."""

MAX_SPEC_BYTES = 1 << 20
"""A spec file larger than this (1 MiB) is refused before it is read: specs are a few pages,
and Prolog's reader and checks hold a file's terms whole."""


def spec_file_problem(path: str | Path) -> SpecMistake | None:
    """Why `path` is refused before Prolog reads it: no file, larger than MAX_SPEC_BYTES, or
    not UTF-8 text (the line of its first byte that is not); None when Prolog may read it.
    The file's text is never part of the message."""
    path = Path(path)
    try:
        if not path.is_file():
            return SpecMistake(str(path.absolute()), 0, "no such spec file: give the path of an existing file")
        size = path.stat().st_size
        if size > MAX_SPEC_BYTES:
            return SpecMistake(str(path.resolve()), 0, f"{size:,} bytes, more than a spec file may hold "
                                                       f"({MAX_SPEC_BYTES:,}): split it into spec files "
                                                       "loaded one after the other")
        content = path.read_bytes()
    except (OSError, ValueError) as error:  # a name too long, a NUL byte in it, no permission
        return SpecMistake(str(path), 0, f"cannot read it ({getattr(error, 'strerror', None) or error}): "
                                         "give the path of a readable spec file")
    try:
        content.decode("utf-8")
    except UnicodeDecodeError as error:
        return SpecMistake(str(path.resolve()), content.count(b"\n", 0, error.start) + 1,
                           f"byte {error.start} is not UTF-8 text: save the file as UTF-8")
    return None


def no_clause_reads(path: str | Path) -> SpecMistake | None:
    """The first syntax error of a file in which Prolog, reading it as load_spec does, finds syntax
    errors and not one clause (a callable term): Markdown, JSON and such. None for any other
    file, an empty one included: load_spec says what is wrong with it."""
    if spec_file_problem(path) is not None:
        return None  # load_spec refuses it before Prolog reads it
    if too_deep_line(Path(path).read_text(encoding="utf-8")) is not None:
        return None  # Prolog's reader would recurse in C over it; load_spec refuses it before
    unread = bridge("py_no_clause_reads", str(Path(path).resolve()), fail=None)  # as load_spec names it
    return None if unread is None else SpecMistake(str(path), unread[0], unread[1])


MAX_TERM_DEPTH = 256
"""Brackets nested deeper than this refuse a spec before Prolog reads it (prolog/spec.pl's
max_term_depth/1 refuses terms nested deeper): Prolog's reader recurses in C for each
bracket, and under janus a term nested thousands deep would crash the process."""


def too_deep_line(text: str, limit: int = MAX_TERM_DEPTH) -> int | None:
    """The line where brackets ( [ { of `text` first nest deeper than `limit`, or None.

    Brackets inside quotes, 0'c character codes and comments are not counted: the text is
    walked as Prolog's reader tokenises it (prolog/text_scan.pl), never read."""
    return bridge("py_too_deep_line", text, limit, fail=None)


def content_hash(spec_file: str) -> str:
    """SHA-256 of a spec file as it was when loaded: provenance names the spec that was used."""
    return _content_hashes[spec_file]


def bundled_spec(name: str) -> Path:
    """A spec shipped with roll, e.g. `bundled_spec("navigation_time")`."""
    return Path(str(files("roll_specs") / f"{name}.pl"))
