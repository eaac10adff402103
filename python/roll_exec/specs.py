"""Loading experience and learning-problem specs (`.pl` files) into Prolog.

A spec with mistakes is refused whole, with every mistake's file, line and what to write
instead; what was loaded before stays loaded, so a running executor is not disturbed.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from .prolog import bridge


@dataclass(frozen=True)
class SpecMistake:
    file: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.message}"


class SpecError(Exception):
    """A spec file was refused; `mistakes` says where and why."""

    def __init__(self, mistakes: list[SpecMistake]) -> None:
        self.mistakes = mistakes
        super().__init__("\n".join(str(mistake) for mistake in mistakes))


def load_spec(path: str | Path) -> list[str]:
    """Loads a spec file; returns the names it defines or raises SpecError."""
    path = Path(path)
    if not path.is_file():
        raise SpecError([SpecMistake(str(path), 0, "no such spec file")])
    content_hash = hashlib.sha256(path.read_bytes()).hexdigest()
    names, mistakes = bridge("py_load_spec", str(path.resolve()))
    if mistakes:
        raise SpecError([SpecMistake(str(f), int(line), str(m)) for f, line, m in mistakes])
    _content_hashes[str(path.resolve())] = content_hash
    return list(names)


_content_hashes: dict[str, str] = {}


def content_hash(spec_file: str) -> str:
    """SHA-256 of a spec file as it was when loaded: provenance names the spec that was used."""
    return _content_hashes[spec_file]


def bundled_spec(name: str) -> Path:
    """A spec shipped with roll, e.g. `bundled_spec("navigation_time")`."""
    return Path(str(files("roll_specs") / f"{name}.pl"))
