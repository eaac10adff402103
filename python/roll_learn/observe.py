"""Runs experience specs over recorded MCAP logs, including specs written after the recording.

    python -m roll_learn.observe LOG.mcap [LOG.mcap ...] --spec SPEC.pl --experience NAME --out DIR

Each log is observed as a run of its own; what the abstract experiences derive is stored
through their experience classes, with files under --out.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from roll_exec.mcap_log import NotAnMcapLog
from roll_exec.prolog import PrologUnavailable, bridge
from roll_exec.specs import SpecError, load_spec

from .acquisition import ExperienceStore, observe_log
from .errors import RollError


def observe(logs: list[Path], specs: list[Path], experiences: list[str], out: Path) -> list[str]:
    """Observes every log; returns one summary line per log and experience."""
    defined = [name for spec in specs for name in load_spec(spec)]
    raw = [name for name in defined if _is_raw_experience(name)]
    unknown = [name for name in experiences if name not in raw]
    if unknown:
        raise RollError(f"no raw experience {', '.join(unknown)} in the specs; observe one of: {', '.join(raw)}")
    missing = [str(log) for log in logs if not log.is_file()]
    if missing:
        raise RollError(f"no such log: {', '.join(missing)}")
    out.mkdir(parents=True, exist_ok=True)
    store = ExperienceStore(out)
    lines = []
    try:
        for log in logs:
            observer = observe_log(log, experiences, store, run=log.stem)
            for name, counts in observer.counts.items():
                stored = ", ".join(f"{n} {derived}" for derived, n in counts.stored.items()) or "nothing"
                lines.append(f"{log}: {name}: {counts.kept} episodes kept, {counts.discarded} discarded; "
                             f"stored {stored}")
    finally:
        store.close()
    return lines


def _is_raw_experience(name: str) -> bool:
    return bool(bridge("py_is_raw_experience", name))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="roll-observe", description=__doc__.splitlines()[0])
    parser.add_argument("logs", type=Path, nargs="+", help="MCAP logs written by roll")
    parser.add_argument("--spec", type=Path, action="append", required=True, help="a spec file (.pl); repeatable")
    parser.add_argument("--experience", action="append", required=True, help="a raw experience to observe")
    parser.add_argument("--out", type=Path, default=Path("experiences"), help="folder for the experience classes")
    args = parser.parse_args(argv)
    try:
        for line in observe(args.logs, args.spec, args.experience, args.out):
            print(line)
    except SpecError as error:
        print(f"roll-observe: the spec was refused:\n{error}", file=sys.stderr)
        return 2
    except (RollError, PrologUnavailable, NotAnMcapLog) as error:
        print(f"roll-observe: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
