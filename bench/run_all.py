"""Runs every benchmark of this folder, each in its own process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

for script in sorted(Path(__file__).parent.glob("bench_*.py")):
    print(f"== {script.stem}")
    subprocess.run([sys.executable, str(script)], check=True)
