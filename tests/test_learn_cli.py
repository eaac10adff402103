"""`roll learn` and `roll models` on a store written by hand: the specs read from the store's
provenance (and refused when gone or changed), the baseline beside the model's error, the
refusal of a model no better than the mean and `--force`, and `roll models --json` worded as
its table, without float noise.

The store is a real SQLite experience database, as `roll run` writes it, with the provenance
of every row naming a copy of specs/navigation_time.pl; each command runs as a process.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from roll_learn.experience import Experience, Provenance
from roll_learn.experience_classes import DatabaseExperience

ROLL = Path(sys.executable).with_name("roll")
NAVIGATION = Path(__file__).resolve().parents[1] / "specs" / "navigation_time.pl"
PROBLEM = "go2pose_time_model"


def roll(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROLL), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300,
                          check=False, env=dict(os.environ))


def store_with(folder: Path, spec: Path, times) -> Path:
    """A store of navigation_time_abstract_exp rows (dist, navigation_time), whose provenance names `spec`."""
    sha = hashlib.sha256(spec.read_bytes()).hexdigest()
    chain = (("navigation_time_exp", str(spec), sha), ("navigation_time_abstract_exp", str(spec), sha))
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for i, (dist, time) in enumerate(times):
        begin = 10.0 * i
        rows.append(Experience(("synthetic", i), begin, begin + time,
                               {"dist": dist, "start_phi": 0.1 * (i % 7), "end_phi": -0.1 * (i % 5)},
                               {"navigation_time": time},
                               Provenance("live", "synthetic", i, (begin, begin + time), (i,), chain)))
    with DatabaseExperience(folder / "navigation.sqlite", "navigation_time_abstract_exp") as database:
        database.store(rows)
    return folder


def proportional(n: int) -> list[tuple[float, float]]:
    rng = random.Random(4)
    return [(dist, 1.0 + 1.5 * dist + rng.gauss(0.0, 0.05)) for dist in (rng.uniform(0.5, 5.0) for _ in range(n))]


def noise(n: int) -> list[tuple[float, float]]:
    rng = random.Random(7)  # a seed whose tree fits the noise worse than the mean: 0.89 s against 0.56 s
    return [(rng.uniform(0.5, 5.0), 6.0 + rng.gauss(0.0, 1.0)) for _ in range(n)]


@pytest.fixture
def spec_copy(tmp_path) -> Path:
    copy = tmp_path / "specs" / "navigation_time.pl"
    copy.parent.mkdir()
    shutil.copy(NAVIGATION, copy)
    return copy


def test_roll_learn_reads_the_specs_from_the_store_and_prints_the_baseline(spec_copy, tmp_path) -> None:
    store = store_with(tmp_path / "store", spec_copy, proportional(30))
    learned = roll("learn", PROBLEM, "--store", store, cwd=tmp_path)
    assert learned.returncode == 0, learned.stderr
    assert f"roll learn: the specs the store's experiences were made with: {spec_copy}" in learned.stderr
    assert "only 7 held-out experiences" in learned.stderr  # a warning: under 10
    lines = learned.stdout.splitlines()
    assert lines[0] == f"learned {PROBLEM} (regression_tree) from 23 experiences, 7 held out"
    assert lines[1].startswith("  held out (7): navigation_time: mean absolute error ")
    assert "(predicting the mean: " in lines[1] and ", R² 0.9" in lines[1]
    assert lines[2].startswith("  cross-validation (5 folds over 30): navigation_time: mean absolute error ")
    assert lines[3].startswith("  the first model") and "; now in use; model in use: " in lines[3]
    record = json.loads(roll("models", "--store", store, "--json", cwd=tmp_path).stdout)
    assert record["outcome"] == "first model"  # as the table says it, not "registered"


def test_a_spec_gone_or_changed_since_the_store_was_made_is_refused_by_name(spec_copy, tmp_path) -> None:
    store = store_with(tmp_path / "store", spec_copy, proportional(12))
    spec_copy.write_text(spec_copy.read_text() + "\n% changed\n")
    changed = roll("learn", PROBLEM, "--store", store, cwd=tmp_path)
    assert changed.returncode == 2 and changed.stdout == ""
    assert (f"roll learn: {spec_copy} has changed since the store's experiences were made with it (sha256 "
            in changed.stderr) and f"give --spec {spec_copy} to learn with it as it is now" in changed.stderr
    spec_copy.unlink()
    gone = roll("learn", PROBLEM, "--store", store, cwd=tmp_path)
    assert gone.returncode == 2
    assert f"roll learn: {spec_copy}, a spec the store's experiences were made with, is gone" in gone.stderr
    assert "Traceback" not in changed.stderr + gone.stderr


def test_a_model_no_better_than_the_mean_is_refused_and_force_puts_it_in_use(spec_copy, tmp_path) -> None:
    store = store_with(tmp_path / "store", spec_copy, noise(40))
    refused = roll("learn", PROBLEM, "--store", store, cwd=tmp_path)
    assert refused.returncode == 1, refused.stderr
    assert "no better than predicting the mean: navigation_time " in refused.stdout
    assert "refused, the model is kept in the history only" in refused.stdout and "not in use" in refused.stdout
    assert not (store / "models" / f"{PROBLEM}.skops").exists()
    forced = roll("learn", PROBLEM, "--store", store, "--spec", spec_copy, "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert "put in use as forced; now in use" in forced.stdout
    assert (store / "models" / f"{PROBLEM}.skops").is_file()
    listed = [json.loads(line) for line in roll("models", "--store", store, "--json", cwd=tmp_path).stdout.splitlines()]
    assert [entry["outcome"] for entry in listed] == ["refused: no better than its baseline", "first model"]
    table = roll("models", "--store", store, cwd=tmp_path).stdout
    assert "refused: no better" in table and "baseline error" in table


def test_roll_models_json_has_no_float_noise(spec_copy, tmp_path) -> None:
    store = store_with(tmp_path / "store", spec_copy, proportional(12))
    history = store / "models" / "history.jsonl"
    history.parent.mkdir()
    entry = {"problem": PROBLEM, "learned_at": "2026-12-23T00:00:00+00:00", "outcome": "registered",
             "reason": "the first model", "validation_error": 0.4240000000000029, "previous_error": None,
             "training": 9, "held_out": 3, "file": "history/x.skops", "executor_time": 6.3999999999999915,
             "errors": {"navigation_time": 0.4240000000000029}, "baseline_errors": {"navigation_time": 0.7}}
    history.write_text(json.dumps(entry) + "\n")
    line = roll("models", "--store", store, "--json", cwd=tmp_path).stdout
    assert json.loads(line)["validation_error"] == 0.424 and '"executor_time": 6.4' in line
    assert "0000000" not in line and "99999" not in line
