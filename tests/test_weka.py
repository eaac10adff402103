"""The ARFF file of the navigation learning problem loads in WEKA 3.8 (its own ArffLoader)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from roll_exec.specs import bundled_spec, load_spec
from roll_learn import Experience, open_experience_class
from roll_learn.problems import learning_problem

LOADER = Path(__file__).parent / "weka" / "LoadArff.java"


def weka_jar() -> str:
    jar = os.environ.get("ROLL_WEKA_JAR", str(Path(__file__).parents[1] / ".deps/weka/weka-stable-3.8.7.jar"))
    if not Path(jar).is_file():
        raise pytest.UsageError(f"WEKA is not installed at {jar}: run `make test`, which fetches it")
    return jar


def test_the_navigation_arff_loads_in_weka(tmp_path) -> None:
    load_spec(bundled_spec("navigation_time"))
    problem = learning_problem("go2pose_time_model")
    arff = open_experience_class(problem.experience_class, problem.class_options, problem.id, tmp_path)
    arff.store([Experience(("run", task), task * 10.0, task * 10.0 + 4.5 + task,
                           {"dist": 1.5 * task, "start_phi": -0.25 * task, "end_phi": 3.0 / task},
                           {"navigation_time": 4.5 + task}) for task in range(1, 8)])
    result = subprocess.run(["java", "-cp", weka_jar(), str(LOADER), str(tmp_path / f"{problem.id}.arff")],
                            capture_output=True, text=True, check=False, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [
        "relation go2pose_time_model",
        "attribute dist numeric", "attribute start_phi numeric", "attribute end_phi numeric",
        "attribute navigation_time numeric",
        "instances 7",
        "first 1.5,-0.25,3,5.5",
    ]
