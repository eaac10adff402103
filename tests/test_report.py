"""`roll report`: pictures of a short simulated run, written by the command as a user runs it.

One run in the kitchen (a few navigations observed live into events.mcap, one of them aborted
by a short timeout; the time model learned twice), then `roll report` in a subprocess. Each
picture must hold content, and what it shows (report.json, the counts the plotting functions
return) must match the run's own files read back by their own libraries.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from roll_exec import TimeoutFailure
from roll_exec.mcap_log import read_events
from roll_exec.specs import bundled_spec, load_spec
from roll_learn.acquisition import ExperienceStore
from roll_learn.model_files import ModelHistory, read_model_file
from roll_learn.problems import learn

PROBLEM = "go2pose_time_model"
ROLL = str(Path(sys.executable).with_name("roll"))
FIRST_ERRANDS = ["table_north", "counter", "table_south", "cupboard", "table_north"]
LATER_ERRANDS = ["dishwasher", "table_south", "counter"]
PICTURES = ["paths", "episodes", "predictions", "learning_curves"]


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    from roll_sim.demo import open_session
    from roll_sim.plans import FIXED_TIMEOUT, navigate
    from roll_sim.world import PLACES

    folder = tmp_path_factory.mktemp("runs") / "errands-seed3"
    folder.mkdir()
    load_spec(bundled_spec("navigation_time"))
    store = ExperienceStore(folder)
    session = open_session("errands-seed3", 3, store, folder / "events.mcap")

    async def errands(places: list[str], then_hurried: bool) -> None:
        for place in places:
            await navigate(session.robot, PLACES[place], FIXED_TIMEOUT)
        if then_hurried:
            try:  # far too little time: aborted, its episode discarded
                await navigate(session.robot, PLACES["door"], 0.5)
            except TimeoutFailure:
                pass

    try:
        session.observed(errands(FIRST_ERRANDS, then_hurried=True), "errands")
        learn(PROBLEM, store, session.executor, min_examples=4)
        session.observed(errands(LATER_ERRANDS, then_hurried=False), "errands")
        learn(PROBLEM, store, session.executor, min_examples=4)
    finally:
        session.close()
        store.close()
    return folder


def roll_report(*arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([ROLL, "report", *arguments], capture_output=True, text=True, timeout=300, check=False)


@pytest.fixture(scope="module")
def reported(run_folder, tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("pictures")
    result = roll_report(str(run_folder), "--out", str(out))
    assert result.returncode == 0, result.stderr
    # every line on stderr is roll's (pybullet printed its build time there on import)
    assert all(line.startswith("roll report: ") for line in result.stderr.splitlines()), result.stderr
    for picture in PICTURES:
        assert f"{picture}: {out / picture}.png (" in result.stdout
    shown = json.loads((out / "report.json").read_text())
    assert shown["skipped"] == [] and "not drawn" not in result.stdout
    return out, shown


def episodes_channel(log: Path) -> list[dict]:
    with open(log, "rb") as stream:
        return [json.loads(m.data) for _, _, m in make_reader(stream).iter_messages(topics=["/roll/episodes"])]


@pytest.mark.parametrize("picture", PICTURES)
def test_each_picture_is_a_png_with_content(reported, picture) -> None:
    out, shown = reported
    image = matplotlib.image.imread(out / f"{picture}.png")
    assert shown["drawn"][picture]["file"] == f"{picture}.png"
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200
    colours = np.unique(image.reshape(-1, image.shape[2]), axis=0)
    assert len(colours) > 20  # lines, text and fills, not a blank canvas


def test_one_path_for_each_navigation_with_its_outcome(run_folder, reported) -> None:
    _, shown = reported
    _, events = read_events(run_folder / "events.mcap")
    navigations = {e[2] for e in events if e[0] == "task_begin" and e[5] == "go2pose"}
    aborted = {e[2] for e in events if e[0] == "task_end" and e[2] in navigations and e[3] == "aborted"}
    poses = [e for e in events if e[0] == "fluent" and e[2] == "robot_pose"]
    paths = shown["drawn"]["paths"]["shows"]
    assert len(navigations) == len(FIRST_ERRANDS) + 1 + len(LATER_ERRANDS) and len(aborted) == 1
    assert paths["paths"] == len(navigations)
    assert paths["outcomes"] == {"aborted": 1, "succeeded": len(navigations) - 1}
    # each path holds the pose at its begin and every change during it: about the whole trace
    assert len(navigations) < paths["points"] <= len(poses) + len(navigations)


def test_the_timeline_shows_the_episodes_of_the_log_s_channel(run_folder, reported) -> None:
    _, shown = reported
    logged = episodes_channel(run_folder / "events.mcap")
    timeline = shown["drawn"]["episodes"]["shows"]["experiences"]
    assert len(logged) == len(FIRST_ERRANDS) + 1 + len(LATER_ERRANDS)
    assert timeline == {"navigation_time_exp": {
        "episodes": len(logged), "kept": sum(e["reaction"] == "keep" for e in logged), "sub_episodes": 0}}
    assert timeline["navigation_time_exp"]["kept"] == len(logged) - 1


def test_predictions_are_the_model_s_own_on_its_experiences(run_folder, reported) -> None:
    _, shown = reported
    _, record = read_model_file(run_folder / "models" / f"{PROBLEM}.skops")
    groups = shown["drawn"]["predictions"]["shows"]["models"][f"{PROBLEM}.navigation_time"]
    assert groups["fit on"]["points"] == len(record.experiences)
    assert groups["held out"]["points"] == len(record.held_out)
    # the held-out error drawn is the one learning measured and recorded
    assert groups["held out"]["mean_absolute_error"] == pytest.approx(record.validation_error)


def test_the_learning_curve_has_a_point_for_each_attempt(run_folder, reported) -> None:
    _, shown = reported
    attempts = ModelHistory(run_folder / "models").entries(PROBLEM)
    assert len(attempts) == 2
    assert shown["drawn"]["learning_curves"]["shows"] == {"problems": {PROBLEM: 2}}


def without_episodes(source: Path, target: Path) -> None:
    """A copy of a log without its episodes channels, as a log written before them."""
    with open(source, "rb") as stream, open(target, "wb") as copy:
        reader = make_reader(stream)
        writer = Writer(copy)
        writer.start()
        for metadata in reader.iter_metadata():
            writer.add_metadata(metadata.name, metadata.metadata)
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic.startswith("/roll/episodes"):
                continue
            if channel.id not in channels:
                schema_id = writer.register_schema(schema.name, schema.encoding, schema.data)
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding, schema_id)
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        writer.finish()


def test_a_log_without_episodes_is_observed_with_the_spec_its_model_was_learned_with(run_folder, reported,
                                                                                       tmp_path) -> None:
    _, shown = reported
    older = tmp_path / "older-run"
    older.mkdir()
    without_episodes(run_folder / "events.mcap", older / "events.mcap")
    shutil.copytree(run_folder / "models", older / "models")
    assert episodes_channel(older / "events.mcap") == []
    result = roll_report(str(older), "--out", str(tmp_path / "pictures"))
    assert result.returncode == 0, result.stderr
    again = json.loads((tmp_path / "pictures" / "report.json").read_text())
    assert again["drawn"]["episodes"]["shows"] == shown["drawn"]["episodes"]["shows"]
    assert again["drawn"]["paths"]["shows"] == shown["drawn"]["paths"]["shows"]
    # no experiences were copied: that picture is skipped, saying why
    assert "predictions" not in again["drawn"]
    (skipped,) = again["skipped"]
    assert skipped["picture"] == "predictions" and skipped["reason"].startswith("go2pose_time_model.skops: ")
    assert f"predictions: not drawn: {skipped['reason']}" in result.stdout


def test_observing_a_log_without_episodes_for_an_experience_the_spec_lacks_says_which_it_has(run_folder,
                                                                                             tmp_path) -> None:
    from roll_learn.report import Skipped, write_report

    without_episodes(run_folder / "events.mcap", tmp_path / "events.mcap")
    spec = bundled_spec("navigation_time")
    report = write_report(tmp_path, specs=[spec], experiences=["navigation_time_abstract_exp"])
    assert [drawn.name for drawn in report.drawn] == ["paths"]
    assert Skipped("episodes", f"observing {tmp_path / 'events.mcap'} with {spec}: navigation_time_abstract_exp is "
                               "an abstract experience: observe its raw experience navigation_time_exp, whose episodes "
                               "it is computed from and stored with; the raw experiences: navigation_time_exp"
                   ) in report.skipped


def test_an_experience_the_run_s_specs_lack_is_refused_naming_those_they_have(run_folder, tmp_path) -> None:
    result = roll_report(str(run_folder), "--experience", "nosuch_exp", "--out", str(tmp_path / "pictures"))
    assert (result.returncode, result.stdout) == (2, "")
    assert result.stderr.splitlines()[-1] == ("roll report: no raw experience nosuch_exp in the specs; observe one "
                                              "of: navigation_time_exp")
    assert "Traceback" not in result.stderr and not (tmp_path / "pictures" / "report.json").exists()


def test_a_path_routine_the_log_never_runs_is_warned_of_with_the_nearest_it_runs(run_folder, tmp_path) -> None:
    result = roll_report(str(run_folder), "--path-routine", "go2pos", "--out", str(tmp_path / "pictures"))
    assert result.returncode == 0, result.stderr
    (warning,) = [line for line in result.stderr.splitlines() if "go2pos " in line]
    assert warning == (f"roll report: warning: paths: the whole trace of robot_pose is drawn as one path: no routine "
                       f"go2pos runs in {run_folder / 'events.mcap'} (its routines: go2pose); did you mean go2pose?")


def test_a_folder_without_a_run_gets_each_picture_skipped_with_why(tmp_path) -> None:
    from fractions import Fraction

    from roll_learn.learners import save_model

    # a model file of a type roll does not trust: refused before anything in it is built
    (tmp_path / "models").mkdir()
    save_model({"format": "roll-model", "format_version": 1, "estimator": Fraction(1, 3), "record": {}},
               tmp_path / "models" / "odd.skops")
    result = roll_report(str(tmp_path))
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert result.stdout.splitlines() == [
        f"paths: not drawn: {tmp_path} has no events.mcap (nor a single other .mcap file)",
        f"episodes: not drawn: {tmp_path} has no events.mcap (nor a single other .mcap file)",
        f"predictions: not drawn: odd.skops: {tmp_path / 'models' / 'odd.skops'}: holds types roll does not "
        "trust, so it is not loaded: Untrusted types found in the file: ['fractions.Fraction']; learn odd again "
        "(roll learn odd) to replace it",
        f"learning_curves: not drawn: {tmp_path / 'models' / 'history.jsonl'} records no learning attempt "
        "with a validation error"]
    assert not (tmp_path / "report" / "paths.png").exists()


def test_a_missing_run_folder_is_a_clear_mistake(tmp_path) -> None:
    result = roll_report(str(tmp_path / "nowhere"))
    assert result.returncode == 2
    assert result.stderr.strip().endswith(f"roll report: no such run folder: {tmp_path / 'nowhere'} "
                                          "(give the folder `roll run` or `make demo` wrote)")
    assert "Traceback" not in result.stderr


def test_docs_list_the_types_model_files_may_hold_beyond_skops_own() -> None:
    from roll_learn.learners import TRUSTED_TYPES

    text = (Path(__file__).parents[1] / "docs" / "logs.md").read_text()
    section = text.split("## Model files and the types they may hold", 1)[1]
    documented = set()
    for line in section.splitlines():
        if line.startswith("| `"):  # the type column: names, a `...Name` in the module of the one before
            names = re.findall(r"`([^`]+)`", line.split("|")[1])
            module = names[0].rsplit(".", 1)[0]
            documented |= {f"{module}.{name[3:]}" if name.startswith("...") else name for name in names}
    assert documented == set(TRUSTED_TYPES)


def test_the_timeline_has_a_row_for_each_experience_and_each_of_its_sub_automata(tmp_path) -> None:
    from roll_exec.mcap_log import Failure, RecognisedEpisode, SubEpisode
    from roll_learn.report import plot_timeline

    slipped = Failure("Slipped", "slipped")
    grip = SubEpisode("grip", 4, 1.2, 2.0, "failed", slipped, [])
    regrip = SubEpisode("grip", 5, 2.1, 3.0, "succeeded", None, [])
    pick_up = SubEpisode("pick_up", 3, 1.0, 3.0, "succeeded", None, [grip, regrip])
    episodes = [RecognisedEpisode("r", "handover_exp", 2, 0.5, 4.0, 3.5, "succeeded", None, "keep", [pick_up]),
                RecognisedEpisode("r", "handover_exp", 6, 4.5, 6.0, 1.5, "aborted", None, "discard", []),
                RecognisedEpisode("r", "navigation_time_exp", 7, 6.0, 9.0, 3.0, "succeeded", None, "keep", [])]
    shows = plot_timeline(episodes, tmp_path / "timeline.png", "r")
    # handover_exp, its pick_up, its pick_up/grip, navigation_time_exp
    assert shows == {"rows": 4, "experiences": {
        "handover_exp": {"episodes": 2, "kept": 1, "sub_episodes": 3},
        "navigation_time_exp": {"episodes": 1, "kept": 1, "sub_episodes": 0}}}
    image = matplotlib.image.imread(tmp_path / "timeline.png")
    assert len(np.unique(image.reshape(-1, image.shape[2]), axis=0)) > 20


def test_a_path_runs_from_the_pose_holding_at_the_routine_s_begin_to_its_end() -> None:
    from roll_learn.report import DrivenPath, driven_paths

    events = [("task_begin", 0.0, 1, None, "plan", "main", []),
              ("fluent", 0.0, "robot_pose", ("pose", 0.0, 0.0, 0.0)),
              ("task_begin", 0.5, 2, 1, "routine", "go2pose", []),
              ("fluent", 1.0, "robot_pose", ("pose", 1.0, 0.0, 0.0)),
              ("fluent", 1.5, "robot_pose", ("pose", 1.5, 0.5, 0.0)),
              ("task_end", 1.5, 2, ("failed", "Stuck", "a wheel")),
              ("fluent", 1.75, "robot_pose", ("pose", 1.6, 0.5, 0.0)),  # between the two: in neither
              ("task_begin", 2.0, 3, 1, "routine", "go2pose", []),
              ("fluent", 2.5, "robot_pose", ("pose", 2.0, 0.0, 0.0))]  # the log ends while it runs
    assert driven_paths(events) == [
        DrivenPath(2, 0.5, 1.5, "failed", [(0.0, 0.0), (1.0, 0.0), (1.5, 0.5)]),
        DrivenPath(3, 2.0, 2.5, "running", [(1.6, 0.5), (2.0, 0.0)])]
    # without the routine, the whole trace is one path
    assert driven_paths(events, routine="pick_up") == [
        DrivenPath(None, 0.0, 2.5, "succeeded", [(0.0, 0.0), (1.0, 0.0), (1.5, 0.5), (1.6, 0.5), (2.0, 0.0)])]


def test_the_python_example_of_docs_logs_md_runs_as_written_in_a_run_folder(run_folder) -> None:
    text = (Path(__file__).parents[1] / "docs" / "logs.md").read_text()
    (example,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    result = subprocess.run([sys.executable, "-c", example], capture_output=True, text=True, cwd=run_folder,
                            timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    logged = episodes_channel(run_folder / "events.mcap")
    assert result.stdout.splitlines() == [f"{e['experience']} {e['episode']} {e['outcome']} {e['reaction']}"
                                          for e in logged]
