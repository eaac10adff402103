"""Tampered model files and odd plans: roll refuses each with a message naming the file and what
to do, exit 1 or 2, never a traceback, a signal or a hang, and writes nothing outside its folder.

The models are learned once from a handful of experiences written straight into a store's
experience database, then each case copies the store and damages one model file: in its
zip and skops content (a tree's arrays, a network's weights, the encoder's symbols, the
record) or as bytes. Each damaged store goes through `roll report`, `roll models`,
`load_models` and last `roll learn` (whose comparison with the model in use is where a damaged
model was first called).
"""

from __future__ import annotations

import json
import math
import random
import shutil
import struct
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import skops.io
from sklearn.dummy import DummyRegressor
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeRegressor

from hostile import refused_cleanly, run_roll
from roll_exec import Executor
from roll_exec.mcap_log import McapEventReader
from roll_exec.specs import bundled_spec, load_spec
from roll_learn import TRUSTED_TYPES
from roll_learn.acquisition import ExperienceStore
from roll_learn.experience import Experience
from roll_learn.experience_classes import DatabaseExperience
from roll_learn.problems import learn, load_models

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")  # a small network

NAVIGATION = Path(str(bundled_spec("navigation_time")))
TREE, CLASSES, M5, NETWORK = "go2pose_time_model", "go2pose_hostile_side_model", "go2pose_hostile_m5_model", \
    "go2pose_hostile_net_model"

# A classification tree of a nominal input (so a one-hot encoding pipeline), a model tree and a
# neural network, over the paper's navigation experiences; go2pose_time_model is the bundled
# regression tree.
HOSTILE_SPEC = """\
learning_problem(
    function(model(go2pose, hostile_side)),
    use_experience(parent_experience(navigation_time_abstract_exp),
        anonymous_automaton([ begin([ dist = var(dist, begin), side = if(var(start_phi, begin) > 0, "left", "right") ]),
                              end([ slow = if(var(navigation_time, end) > 2.5, "slow", "fast") ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(classification_tree, []),
    input_conversion(generate(in_experience(navigation_time_exp), set_var(goal_pose), to(arg(goal)))),
    output_conversion(slow)).

learning_problem(
    function(model(go2pose, hostile_m5)),
    use_experience(parent_experience(navigation_time_abstract_exp),
        anonymous_automaton([ begin([ dist = var(dist, begin), start_phi = var(start_phi, begin) ]),
                              end([ navigation_time = var(navigation_time, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(model_tree, [pruning(false)]),
    input_conversion(generate(in_experience(navigation_time_exp), set_var(goal_pose), to(arg(goal)))),
    output_conversion(navigation_time)).

learning_problem(
    function(model(go2pose, hostile_net)),
    use_experience(parent_experience(navigation_time_abstract_exp),
        anonymous_automaton([ begin([ dist = var(dist, begin), start_phi = var(start_phi, begin) ]),
                              end([ navigation_time = var(navigation_time, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(neural_network, [hidden_layer_sizes([4]), max_iter(200)]),
    input_conversion(generate(in_experience(navigation_time_exp), set_var(goal_pose), to(arg(goal)))),
    output_conversion(navigation_time)).
"""


def write_experiences(store: Path, count: int = 32) -> None:
    """Navigation experiences as the bundled spec's abstraction stores them, without a run."""
    store.mkdir(parents=True, exist_ok=True)
    database = DatabaseExperience(store / "navigation.sqlite", "navigation_time_abstract_exp")
    rng = random.Random(3)
    rows = []
    for number in range(count):
        dist, start, end = rng.uniform(0, 5), rng.uniform(-3, 3), rng.uniform(-3, 3)
        time = 0.5 + 0.8 * dist + (1.5 if start > 0 else 0.0) * abs(start)
        rows.append(Experience(("hostile", number), 10.0 * number, 10.0 * number + time,
                               {"dist": dist, "start_phi": start, "end_phi": end}, {"navigation_time": time}))
    database.store(rows)
    database.close()


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> tuple[Path, Path]:
    """(a store with a model of each problem in use, the spec of the problems)."""
    folder = tmp_path_factory.mktemp("hostile")
    spec = folder / "hostile.pl"
    spec.write_text(HOSTILE_SPEC)
    load_spec(NAVIGATION)
    load_spec(spec)
    store_dir = folder / "store"
    write_experiences(store_dir)
    store = ExperienceStore(store_dir)
    try:
        for problem in (TREE, CLASSES, M5, NETWORK):
            # in use whatever its baseline scores: what is tested is the file, not how good it is
            learn(problem, store, Executor(), min_examples=4, models_dir=store_dir / "models", force=True)
    finally:
        store.close()
    return store_dir, spec


# -- skops and zip editing ---------------------------------------------------------------------------

def content_of(path: Path) -> dict:
    return skops.io.load(path, trusted=list(TRUSTED_TYPES))


def rewrite(path: Path, change: Callable[[dict], object]) -> None:
    """Loads the model file's dict as it is stored, changes it and writes it back as is."""
    content = content_of(path)
    change(content)
    skops.io.dump(content, path)


def learner(content: dict):
    """The learner inside roll's one-hot encoding pipeline, or the estimator itself."""
    estimator = content["estimator"]
    return estimator.steps[-1][1] if hasattr(estimator, "steps") else estimator


def inner_node(left: np.ndarray) -> int:
    inner = np.flatnonzero(left >= 0)
    assert len(inner), "the learned tree has no split to tamper with"
    return int(inner[0])


def tree_arrays(content: dict) -> tuple[dict, str, str, str]:
    """(the dict holding a tree's arrays, its left, right and feature keys) of a decision tree
    (its packed tree) or of the model tree (its own attributes)."""
    estimator = learner(content)
    if isinstance(estimator.__dict__.get("tree_"), dict):
        return estimator.tree_, "left_child", "right_child", "feature"
    return estimator.__dict__, "left_", "right_", "feature_"


def huge_feature(content: dict) -> None:
    arrays, left, _, feature = tree_arrays(content)
    arrays[feature][inner_node(arrays[left])] = 10 ** 9


def huge_left_child(content: dict) -> None:
    arrays, left, _, _ = tree_arrays(content)
    arrays[left][inner_node(arrays[left])] = 10 ** 9


def own_child(content: dict) -> None:
    arrays, left, _, _ = tree_arrays(content)
    node = inner_node(arrays[left])
    arrays[left][node] = node


def back_to_the_root(content: dict) -> None:
    arrays, _, right, _ = tree_arrays(content)
    arrays[right][int(np.flatnonzero(arrays[right] >= 0)[-1])] = 0


def nan_threshold(content: dict) -> None:
    arrays, left, _, _ = tree_arrays(content)
    key = "threshold" if "threshold" in arrays else "threshold_"
    arrays[key][inner_node(arrays[left])] = math.nan


def leaf_with_one_child(content: dict) -> None:
    arrays, left, _, _ = tree_arrays(content)
    leaf = int(np.flatnonzero(arrays[left] < 0)[0])
    arrays[left][leaf] = leaf + 1 if leaf + 1 < len(arrays[left]) else 1


def node_count_lies(content: dict) -> None:
    tree_arrays(content)[0]["node_count"] = 10 ** 12


def values_of_another_shape(content: dict) -> None:
    tree = tree_arrays(content)[0]
    tree["values"] = tree["values"][:, :, :1].copy()


def network_layer_transposed(content: dict) -> None:
    network = content["estimator"].named_steps["mlp"]
    network.coefs_[0] = network.coefs_[0].T.copy()


def network_layer_missing(content: dict) -> None:
    network = content["estimator"].named_steps["mlp"]
    network.coefs_ = network.coefs_[:1]


def encoder_knows_other_symbols(content: dict) -> None:
    encoder = content["estimator"].named_steps["encode"].named_transformers_["nominal"]
    encoder.categories_ = [np.array(["left", "middle", "right"], dtype=object)]


def record_lies_about_symbols(content: dict) -> None:
    content["record"]["categories"] = {"side": ["left", "right", "up"]}


def record_lies_about_kinds(content: dict) -> None:
    content["record"]["input_kinds"] = {"dist": "numeric", "side": "numeric"}


def record_lies_about_inputs(content: dict) -> None:
    learner(content).n_features_in_ = 5


def another_estimator(content: dict) -> None:
    content["estimator"] = DummyRegressor().fit([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], [0.0, 1.0])


def scaler_as_the_estimator(content: dict) -> None:
    content["estimator"] = StandardScaler().fit([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])


def estimator_as_the_record(content: dict) -> None:
    content["record"] = DummyRegressor().fit([[0.0]], [0.0])


def format_of_another_type(content: dict) -> None:
    content["format_version"] = "2"


def tree_skops_builds(path: Path) -> None:
    """The form roll wrote before: scikit-learn's Tree, which skops itself does not trust."""
    content = content_of(path)
    content["estimator"] = DecisionTreeRegressor(min_samples_leaf=3).fit(np.arange(30.0).reshape(10, 3),
                                                                          np.arange(10.0))
    skops.io.dump(content, path)


def truncated(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[:len(data) * 2 // 3])


def zero_bytes(path: Path) -> None:
    path.write_bytes(b"")


def random_bytes(path: Path) -> None:
    path.write_bytes(random.Random(5).randbytes(4096))


def zip_claims_huge_member(path: Path) -> None:
    """A member whose uncompressed size the zip's directory says is 4 GB."""
    data = bytearray(path.read_bytes())
    entry = data.index(b"PK\x01\x02")  # the first central directory entry
    data[entry + 24:entry + 28] = struct.pack("<I", 0xFFFFFFF0)
    path.write_bytes(bytes(data))
    assert sum(m.file_size for m in zipfile.ZipFile(path).infolist()) > 1 << 31


def edited(change: Callable[[dict], object]) -> Callable[[Path], None]:
    def damage(path: Path) -> None:
        rewrite(path, change)
    damage.__name__ = change.__name__
    return damage


TREE_ATTACKS = (huge_feature, huge_left_child, own_child)
CASES = [
    *[(problem, edited(attack)) for problem in (TREE, CLASSES, M5) for attack in TREE_ATTACKS],
    (TREE, edited(back_to_the_root)), (M5, edited(back_to_the_root)),
    (TREE, edited(nan_threshold)), (M5, edited(nan_threshold)),
    (TREE, edited(leaf_with_one_child)), (TREE, edited(node_count_lies)), (CLASSES, edited(values_of_another_shape)),
    (NETWORK, edited(network_layer_transposed)), (NETWORK, edited(network_layer_missing)),
    (CLASSES, edited(encoder_knows_other_symbols)), (CLASSES, edited(record_lies_about_symbols)),
    (CLASSES, edited(record_lies_about_kinds)), (TREE, edited(record_lies_about_inputs)),
    (M5, edited(another_estimator)), (NETWORK, edited(scaler_as_the_estimator)),
    (M5, edited(estimator_as_the_record)), (NETWORK, edited(format_of_another_type)),
    (CLASSES, tree_skops_builds), (NETWORK, truncated), (TREE, zero_bytes), (M5, random_bytes),
    (NETWORK, zip_claims_huge_member),
]


def grouped(cases: list[tuple[str, Callable[[Path], None]]]) -> list[list[tuple[str, Callable[[Path], None]]]]:
    """The cases in groups of different problems: a store holds one damaged file of each, so that
    one run of roll report and roll models checks them all."""
    groups: list[list[tuple[str, Callable[[Path], None]]]] = []
    for case in cases:
        group = next((g for g in groups if case[0] not in {problem for problem, _ in g}), None)
        if group is None:
            groups.append(group := [])
        group.append(case)
    return groups


GROUPS = grouped(CASES)


def test_the_corpus_holds_every_attack() -> None:
    assert len(CASES) >= 15 and sum(len(group) for group in GROUPS) == len(CASES)
    assert {problem for problem, damage in CASES if damage.__name__ == "own_child"} == {TREE, CLASSES, M5}


@pytest.mark.parametrize("cases", GROUPS, ids=["+".join(f"{p.split('_')[-2]}-{d.__name__}" for p, d in group)
                                               for group in GROUPS])
def test_a_tampered_model_file_is_refused_by_every_command_naming_it(pristine, tmp_path, cases) -> None:
    source, spec = pristine
    store = tmp_path / "store"
    shutil.copytree(source, store)
    for problem, damage in cases:
        damage(store / "models" / f"{problem}.skops")
    specs = ["--spec", NAVIGATION, "--spec", spec]
    problems = [problem for problem, _ in cases]

    report = run_roll("report", store, *specs, cwd=tmp_path, out=store / "report", timeout=240)
    refused_cleanly(report, says=f"{len(cases)} model file")
    for problem in problems:
        assert f"{store / 'models' / problem}.skops" in report.stdout
        assert f"learn {problem} again" in report.stdout

    models = run_roll("models", "--store", store, "--check", cwd=tmp_path, timeout=120)
    refused_cleanly(models)
    for problem in problems:
        assert f"the model in use {store / 'models' / problem}.skops" in models.stderr
        assert f"learn {problem} again" in models.stderr

    loaded = load_models(store / "models", Executor(), problems)
    assert set(loaded.damaged) == set(problems) and not set(loaded.registered) & set(problems)
    for problem in problems:
        message = loaded.refused[problem]
        assert message.startswith(f"{store / 'models' / problem}.skops: ") and f"learn {problem} again" in message

    for problem in problems:
        learned = run_roll("learn", problem, "--store", store, "--min-examples", 4, "--force", *specs, cwd=tmp_path,
                           out=store, timeout=240)
        refused_cleanly(learned, says=f"the model in use {store / 'models' / problem}.skops")
        assert "it was not compared with, and the new model replaced it" in learned.stderr
        assert "now in use" in learned.stdout  # the damaged file is replaced by a sound model
    assert load_models(store / "models", Executor(), problems).damaged == {}


def test_damaged_history_lines_are_skipped_naming_their_line(pristine, tmp_path) -> None:
    source, spec = pristine
    store = tmp_path / "store"
    shutil.copytree(source, store)
    history = store / "models" / "history.jsonl"
    intact = len(history.read_bytes().splitlines())
    with history.open("ab") as file:
        file.write(b'{"problem": 5, "learned_at": "x", "outcome": "kept", "reason": ""}\n'
                   b'"a text"\n\xff\xfe not UTF-8\n'
                   b'{"problem": "p", "learned_at": "x", "outcome": "kept", "reason": "", "training": "many"}\n')
    models = run_roll("models", "--store", store, "--json", cwd=tmp_path, timeout=120)
    refused_cleanly(models, says=f"{history}:{intact + 3}: a damaged history entry is skipped")
    for line in range(intact + 1, intact + 5):
        assert f"{history}:{line}: a damaged history entry is skipped" in models.stderr
    assert len(models.stdout.splitlines()) == intact  # the intact ones are all listed
    report = run_roll("report", store, "--spec", NAVIGATION, "--spec", spec, cwd=tmp_path, out=store / "report",
                      timeout=240)
    assert report.returncode == 0, report.stderr
    assert f"{history}:{intact + 3}: a damaged history entry is skipped" in report.stderr
    assert "learning_curves: " in report.stdout and "Traceback" not in report.stderr


# -- plans ---------------------------------------------------------------------------------------

PLANS = {
    "with_a_syntax_error.py": "async def plan(robot, seed)\n    pass\n",
    "raising_on_import.py": "raise RuntimeError('no kitchen today')\n\nasync def plan(robot, seed):\n    pass\n",
    "closing.py": "async def plan(robot, seed):\n    raise GeneratorExit('the plan closes itself')\n",
    "ending_the_process.py": ("import os\nfrom roll_exec import sleep\n\nasync def at_once(robot, seed):\n"
                              "    os._exit(0)\n\nasync def later(robot, seed):\n    await sleep(2.5)\n"
                              "    os._exit(0)\n"),
}


@pytest.fixture
def plans(tmp_path) -> Path:
    for name, text in PLANS.items():
        (tmp_path / name).write_text(text)
    return tmp_path


@pytest.mark.parametrize(("plan", "says"), [
    ("../x:y", "plan ../x:y: write module:function with a module's name"),
    ("with_a_syntax_error:plan", "with_a_syntax_error.py:1: expected ':'; correct the module"),
    ("raising_on_import:plan", "importing module raising_on_import raised RuntimeError: no kitchen today ("),
])
def test_a_plan_that_cannot_be_imported_is_refused_before_any_folder_is_made(plans, plan, says) -> None:
    outcome = run_roll("run", plan, "--out", "runs", cwd=plans, out=plans / "runs")
    refused_cleanly(outcome, says=says)
    assert outcome.returncode == 2 and not (plans / "runs").exists()


def test_a_negative_seed_is_refused_before_any_folder_is_made(tmp_path) -> None:
    outcome = run_roll("run", "table-setting", "--seed", -1, "--out", "runs", cwd=tmp_path, out=tmp_path / "runs")
    refused_cleanly(outcome, says="--seed")
    assert outcome.returncode == 2 and not (tmp_path / "runs").exists()


def test_a_plan_raising_generator_exit_is_a_plan_that_raised(plans) -> None:
    outcome = run_roll("run", "closing:plan", "--out", "runs", cwd=plans, out=plans / "runs")
    refused_cleanly(outcome, says="plan raised GeneratorExit: the plan closes itself (")
    (folder,) = (plans / "runs").iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["outcome"].startswith(f"raised GeneratorExit: the plan closes itself ({plans / 'closing.py'}:2")


@pytest.mark.parametrize("plan", ["at_once", "later"])
def test_a_plan_ending_the_process_leaves_the_log_of_what_it_did_and_no_summary(plans, plan) -> None:
    # the process ends at once: no summary is written and the exit status is the plan's; what
    # the log recorded until the last batch before it is on disk, and readers say it is unfinished
    outcome = run_roll("run", f"ending_the_process:{plan}", "--out", "runs", cwd=plans, out=plans / "runs")
    assert outcome.returncode == 0 and "plan succeeded" not in outcome.stdout
    (folder,) = (plans / "runs").iterdir()
    assert not (folder / "summary.json").exists()
    with McapEventReader(folder / "events.mcap") as log:
        events = [event for batch in log.batches() for event in batch]
        assert log.run == folder.name
    if plan == "later":  # the events of the seconds before are there; at once, the last second's are lost
        assert any(event[0] == "task_begin" and plan in event[3:6] for event in events), events[:5]
    episodes = run_roll("episodes", folder / "events.mcap", cwd=plans, out=plans / "runs")
    assert episodes.returncode == 1
    assert "the file ends before its footer (its writer did not finish)" in episodes.stderr
