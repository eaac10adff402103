"""Runs every benchmark of this folder, each in its own process, then sums up the targets.

    python bench/run_all.py [--large]

`--large` is passed to bench_offline.py (a log of 10M events as well: many minutes more).
Exits non-zero when a benchmark fails (roll and the extractor disagreeing, say); a missed
target is reported, not a failure.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from targets import TARGET_PREFIX

HERE = Path(__file__).parent


def run(script: Path, args: list[str]) -> tuple[int, list[str]]:
    """Runs one benchmark, echoing its output; returns its exit status and target lines."""
    print(f"== {script.stem}", flush=True)
    process = subprocess.Popen([sys.executable, str(script), *args], stdout=subprocess.PIPE, text=True)
    assert process.stdout is not None
    targets = []
    for line in process.stdout:
        print(line, end="", flush=True)
        if line.startswith(TARGET_PREFIX):
            targets.append(line.rstrip())
    return process.wait(), targets


def main() -> None:
    large = "--large" in sys.argv[1:]
    failed, summary = [], []
    for script in sorted(HERE.glob("bench_*.py")):
        args = ["--large"] if large and script.stem == "bench_offline" else []
        status, targets = run(script, args)
        summary += targets
        if status:
            failed.append(script.stem)
    print("== targets")
    print("\n".join(summary))
    if failed:
        sys.exit(f"FAILED: {', '.join(failed)}")


if __name__ == "__main__":
    main()
