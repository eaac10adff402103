"""The built wheel works outside the checkout: its Prolog modules and specs travel inside it."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

USE_FROM_ELSEWHERE = textwrap.dedent("""
    import roll_prolog, roll_exec
    from roll_exec import EventLog, Executor, routine, sleep
    from roll_exec.prolog import PrologEventStore, query_once
    from roll_exec.specs import bundled_spec, load_spec

    @routine
    async def go2pose(goal):
        await sleep(1.0)

    print(roll_prolog.__file__)
    print(load_spec(bundled_spec("navigation_time")))
    executor = Executor(tick=0.5, events=EventLog([PrologEventStore("wheel")]))
    executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))
    executor.run(go2pose(("pose", 3.0, 4.0, 0.0)))
    print(query_once("aggregate_all(count, roll_automata:episode(wheel, navigation_time_exp, _), N)")["N"])
""")


def test_the_wheel_works_outside_the_checkout(tmp_path: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                    "-w", str(tmp_path / "dist"), str(ROOT)], check=True, capture_output=True)
    (wheel,) = (tmp_path / "dist").glob("roll-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {"roll_prolog/automata.pl", "roll_prolog/anchoring.pl", "roll_specs/navigation_time.pl"} <= set(names)

    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    result = subprocess.run([sys.executable, "-c", USE_FROM_ELSEWHERE], cwd=elsewhere, capture_output=True,
                            text=True, env={**os.environ, "PYTHONPATH": str(site)}, check=False)
    assert result.returncode == 0, result.stderr
    module_file, names_line, episodes = result.stdout.splitlines()[-3:]
    assert Path(module_file).is_relative_to(site)
    assert "navigation_time_exp" in names_line and episodes == "1"
