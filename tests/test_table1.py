"""Table 1 (roll_sim.table1) with tiny sizes: its keys, types and sane figures, its ARFF sets."""

from __future__ import annotations

import json
import math

import pytest

from roll_learn import ArffExperience
from roll_learn.problems import learning_problem
from roll_sim import table1

LEARNING_ROUNDS, TEST_ROUNDS = 2, 1  # 20 navigations learned from, 10 tested on
CONTINUAL_ROUNDS, RELEARN_EVERY = 2, 3  # 20 navigations, re-learned every 3: 6 points
ARM_LEARNING_ROUNDS, ARM_TASKS = 2, 5  # 10 pick-and-places learned from, 5 measured each way


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("table1")
    status = table1.main(["--rows", "navigation_timeout", "meta_learning", "continual", "arm_choice",
                          "--out", str(out), "--seed", "11", "--seeds", "1",
                          "--learning-rounds", str(LEARNING_ROUNDS), "--test-rounds", str(TEST_ROUNDS),
                          "--continual-rounds", str(CONTINUAL_ROUNDS), "--relearn-every", str(RELEARN_EVERY),
                          "--arm-learning-rounds", str(ARM_LEARNING_ROUNDS), "--arm-tasks", str(ARM_TASKS)])
    assert status == 0
    return json.loads((out / "summary.json").read_text())


def is_error(value) -> bool:
    return isinstance(value, float) and math.isfinite(value) and value >= 0.0


def test_navigation_timeout(summary):
    row = summary["navigation_timeout"]
    assert is_error(row["learned_mae"]) and is_error(row["mean_mae"])
    # the learned timeout catches the jammed wheel, and sooner than the fixed one at its limit
    assert 0.0 < row["learned_detect_s"] < row["fixed_detect_s"]
    assert row["fixed_detect_s"] == pytest.approx(row["fixed_timeout_s"], abs=0.1)
    assert row["healthy_navigations"] == 10 * TEST_ROUNDS
    for key in ("false_alarms_learned", "false_alarms_fixed"):
        assert isinstance(row[key], int) and 0 <= row[key] <= row["healthy_navigations"]


def test_meta_learning(summary):
    row = summary["meta_learning"]
    for system in table1.META_SYSTEMS:
        assert is_error(row[f"{system}_mae"])
    assert row["best"] in table1.META_SYSTEMS
    assert row[f"{row['best']}_mae"] == min(row[f"{s}_mae"] for s in table1.META_SYSTEMS)
    assert (row["n_train"], row["n_test"]) == (10 * LEARNING_ROUNDS, 10 * TEST_ROUNDS)


def test_meta_learning_arff_sets_load(summary):
    row = summary["meta_learning"]
    problem = learning_problem(table1.PROBLEM)
    for key, size in (("train_arff", row["n_train"]), ("test_arff", row["n_test"])):
        experiences = ArffExperience(row[key], problem.id, problem.class_options["attribute_types"]).retrieve()
        assert len(experiences) == size
        assert all(e.end["navigation_time"] > 0.0 and set(e.begin) == set(problem.inputs) for e in experiences)


def test_continual_curve(summary):
    row = summary["continual"]
    assert row["failed"] == []
    curve = row["curve"]
    assert len(curve) >= 5
    assert [p["experiences"] for p in curve] == sorted(p["experiences"] for p in curve)
    assert all(isinstance(p["experiences"], int) and is_error(p["mae"]) and isinstance(p["replaced"], bool)
               for p in curve)
    # the first model has no model in use to beat: it is put in use unless no better than the mean
    assert curve[0]["replaced"] != curve[0]["refused"]
    assert 0 <= row["rounds_aborted_by_timeout"] <= CONTINUAL_ROUNDS


def test_the_continual_curve_is_scored_on_one_test_set_from_a_world_the_learner_never_saw(summary):
    row = summary["continual"]
    # the run's world is its seed, its rounds seeds seed to seed + rounds - 1
    assert row["test_seed"] not in range(row["seed"], row["seed"] + CONTINUAL_ROUNDS)
    assert row["n_test"] == 10 * TEST_ROUNDS
    assert all(is_error(p["test_mae"]) for p in row["curve"])
    assert row["first_test_mae"] == row["curve"][0]["test_mae"] and row["last_test_mae"] == row["curve"][-1]["test_mae"]


def test_arm_choice_runs_the_same_tasks_four_ways(summary):
    row = summary["arm_choice"]
    assert row["tasks"] == ARM_TASKS
    for way in ("learned", "left", "right", "heuristic"):
        # every task either ends or is counted as failed; an ended one takes some seconds
        assert isinstance(row[f"{way}_total_s"], float) and row[f"{way}_total_s"] > 0.0
    assert isinstance(row["learned_failures"], int) and 0 <= row["learned_failures"] <= ARM_TASKS
    assert row["tasks_done_learned"] + row["learned_failures"] <= ARM_TASKS
    assert row["n_train"] >= 4
    assert is_error(row["time_validation_mae"]) and is_error(row["grasp_validation_mae"])


def test_rows_carry_time(summary):
    assert summary and all(summary[row]["seconds"] >= 0.0 for row in summary)


def test_a_figure_over_seeds_is_their_mean_with_a_95_percent_interval():
    samples = [{"seed": 7 + 100 * k, "learned_mae": value, "best": "mean", "curve": [k]}
               for k, value in enumerate([1.0, 2.0, 3.0, 4.0, 5.0])]
    row = table1.over_seeds("navigation_timeout", samples)
    assert row["learned_mae"] == pytest.approx(3.0)
    # sd sqrt(2.5), t(0.975, 4) = 2.776: 3 +- 1.963
    assert row["spread"]["learned_mae"]["low"] == pytest.approx(3.0 - 1.9632, abs=1e-3)
    assert row["spread"]["learned_mae"]["high"] == pytest.approx(3.0 + 1.9632, abs=1e-3)
    assert row["spread"]["learned_mae"]["n"] == 5 and "seed" not in row["spread"]
    assert row["seeds"] == [7, 107, 207, 307, 407] and row["per_seed"] == samples
    assert row["curve"] == [0]  # what is no number is the first seed's


def test_the_table_seeds_are_apart_from_every_world_a_row_uses():
    seeds = table1.seeds_of(7, 5)
    assert len(set(seeds)) == 5
    for a in seeds:
        for b in seeds:
            if a < b:  # a row uses its seed and some 30 after it; the continual test world 500 after
                assert b - a > 30
                assert table1.unseen_seed(a, 16) not in range(b, b + 31)
