"""The README's code blocks, run as written, in order, in a folder of their own.

The first block (`make demo`, `make test`) is what CI and a new user run; every block marked
`sh` or `python` after it runs here, from a folder that holds the project's `.venv` and
`specs` as the project's own folder does, so each path in the README resolves as it would there.
"""

from __future__ import annotations

import json
import re
import sqlite3
import subprocess
from pathlib import Path

import pytest
from matplotlib import image

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.MULTILINE | re.DOTALL)


def readme_blocks() -> list[tuple[str, str]]:
    return [(kind, text) for kind, text in BLOCK.findall((ROOT / "README.md").read_text()) if kind in ("sh", "python")]


@pytest.fixture(scope="module")
def ran(tmp_path_factory) -> tuple[Path, list[subprocess.CompletedProcess]]:
    """Every block run in turn; the folder they ran in and what each printed."""
    folder = tmp_path_factory.mktemp("readme")
    for name in (".venv", "specs"):
        (folder / name).symlink_to(ROOT / name)
    results = []
    for kind, text in readme_blocks():
        command = ["bash", "-euo", "pipefail", "-c", text] if kind == "sh" else [str(folder / ".venv/bin/python"), "-c", text]
        results.append(subprocess.run(command, cwd=folder, capture_output=True, text=True, timeout=900))
    return folder, results


def test_the_readme_has_the_blocks_this_test_knows() -> None:
    assert [kind for kind, _ in readme_blocks()] == ["sh", "python", "python"]


def test_every_block_runs_as_written(ran) -> None:
    _, results = ran
    for result in results:
        assert result.returncode == 0, f"{result.args[-1][:200]}...\nstdout:\n{result.stdout[-2000:]}\nstderr:\n{result.stderr[-3000:]}"
        assert "Traceback" not in result.stderr


def test_the_commands_write_a_run_its_experiences_a_model_and_pictures(ran) -> None:
    folder, results = ran
    [run] = (folder / "runs").iterdir()
    summary = json.loads((run / "summary.json").read_text())
    kept = summary["experiences"]["navigation_time_exp"]["episodes_kept"]
    rows = sqlite3.connect(folder / "experiences" / "navigation.sqlite").execute(
        "SELECT count(*) FROM navigation_time_abstract_exp WHERE run = ?", (summary["run"],)).fetchone()[0]
    assert rows == kept > 0  # observed again offline, the log gives what the live run kept
    assert list((folder / "experiences" / "models").glob("go2pose_time_model*"))
    answers = [line for line in results[0].stdout.splitlines() if line.startswith("E = ")]
    assert len(answers) == rows  # one solution of the question for each navigation observed
    pictures = list(run.glob("**/*.png"))
    assert pictures and all(len(set(map(tuple, image.imread(p).reshape(-1, image.imread(p).shape[-1])))) > 20
                            for p in pictures)


def test_the_python_blocks_learn_and_then_answer_a_question_per_episode(ran) -> None:
    folder, results = ran
    learned = re.search(r"(\d+) experiences learned from, validation error ([\d.]+) s", results[1].stdout)
    assert learned, results[1].stdout
    database = sqlite3.connect(folder / "experiences" / "navigation.sqlite")
    episodes = database.execute("SELECT count(*) FROM navigation_time_abstract_exp WHERE run = 'run1'").fetchone()[0]
    stored = database.execute("SELECT count(*) FROM navigation_time_abstract_exp").fetchone()[0]
    assert int(learned.group(1)) < stored  # learned from the store, the commands' run too, a part held out
    answers = [line.split() for line in results[2].stdout.splitlines()]
    assert len(answers) == episodes > 0  # one answer for each navigation of run1
    assert all(float(duration) > 0 for _, duration in answers)
