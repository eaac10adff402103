"""What every hostile input must get from `roll`: a clear message and exit 1 or 2, never a
traceback or a signal, and no file written outside the folder the command was given.

The corpus tests (tests/test_hostile_*.py) each build their inputs and call `refused_cleanly`.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROLL = Path(sys.executable).with_name("roll")

# what a Python traceback, a fatal Prolog error or an uncaught janus error looks like on stderr
_CRASH_MARKS = ("Traceback (most recent call last)", "Fatal Python error", "SIGSEGV", "Segmentation fault",
                "Unknown message:", "janus.PrologError", "could not allocate memory")


@dataclass(frozen=True)
class Outcome:
    returncode: int
    stdout: str
    stderr: str
    written_outside: list[str]


def _files_under(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in folder.rglob("*") if p.is_file()}


def run_roll(*args: object, cwd: Path, out: Path | None = None, timeout: float = 120,
             env: dict[str, str] | None = None, stdin: str | None = None) -> Outcome:
    """Runs `roll ARGS` in `cwd`; any file made or changed under `cwd` outside `out` (the folder
    the command may write) is listed in `written_outside`."""
    before = _files_under(cwd)
    result = subprocess.run([str(ROLL), *map(str, args)], capture_output=True, text=True, cwd=cwd,
                            timeout=timeout, check=False, input=stdin,
                            env={**os.environ, "COLUMNS": "200", **(env or {})})
    after = _files_under(cwd)
    allowed = None if out is None else out.resolve()
    changed = [name for name, stamp in after.items() if before.get(name) != stamp
               and (allowed is None or allowed not in (cwd / name).resolve().parents)]
    return Outcome(result.returncode, result.stdout, result.stderr, sorted(changed))


def refused_cleanly(outcome: Outcome, *, says: str | None = None) -> None:
    """Asserts the command ended with a message of its own: exit 1 or 2 (never a signal), no
    traceback, no file written outside its folder, and, given `says`, that text in its output."""
    text = outcome.stdout + outcome.stderr
    assert outcome.returncode in (1, 2), f"exit {outcome.returncode}:\n{text[-3000:]}"
    for mark in _CRASH_MARKS:
        assert mark not in text, f"{mark!r} in the output:\n{text[-3000:]}"
    assert outcome.written_outside == [], f"files written outside the output folder: {outcome.written_outside}"
    assert text.strip(), "refused without a word"
    if says is not None:
        assert says.lower() in text.lower(), f"{says!r} not in:\n{text[-3000:]}"
