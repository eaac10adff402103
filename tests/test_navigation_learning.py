"""The whole loop on real parts: simulation, Prolog episodes, SQLite, MCAP, learning, timeout."""

from __future__ import annotations

import hashlib
import sqlite3

import pytest

from roll_exec import EventLog, Executor, MemorySink, TimeoutFailure, pursue
from roll_exec.mcap_log import McapEventWriter
from roll_exec.prolog import PrologEventStore, query_once
from roll_exec.specs import bundled_spec, load_spec
from roll_learn import NotEnoughExperiences
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences, observe_log
from roll_learn.problems import learn
from roll_sim import PLACES, KitchenWorld
from roll_sim.plans import navigate, set_the_table
from roll_sim.robot import Robot

RAW, ABSTRACT, PROBLEM = "navigation_time_exp", "navigation_time_abstract_exp", "go2pose_time_model"


class Run:
    """One observed simulation run with its own Prolog run id, MCAP file and store folder."""

    def __init__(self, folder, run: str, seed: int) -> None:
        load_spec(bundled_spec("navigation_time"))
        self.world = KitchenWorld(seed=seed)
        self.memory = MemorySink()
        self.mcap = folder / "events.mcap"
        self.events = EventLog([PrologEventStore(run), McapEventWriter(self.mcap, run), self.memory])
        self.executor = Executor(tick=self.world.time_step, step=self.world.step, events=self.events)
        self.robot = Robot(self.world, self.executor)
        self.store = ExperienceStore(folder)
        self.observer = Observer(run, [RAW], self.store, retention=None)  # episodes are asked afterwards
        self.run = run

    def set_the_table(self, seed: int, rounds: int) -> None:
        plan = set_the_table(self.robot, seed=seed, rounds=rounds)
        self.executor.run(pursue(acquire_experiences(self.observer), plan))

    def close(self) -> None:
        self.events.close()
        self.world.close()


@pytest.fixture(scope="module")
def observed(tmp_path_factory):
    run = Run(tmp_path_factory.mktemp("observed"), "observed", seed=3)
    run.set_the_table(seed=3, rounds=3)
    yield run
    run.close()


def go2pose_runs(events: list) -> list[tuple[int, float, float, str]]:
    begins = {e[2]: e for e in events if e[0] == "task_begin" and e[5] == "go2pose"}
    return [(e[2], begins[e[2]][1], e[1], e[3]) for e in events if e[0] == "task_end" and e[2] in begins]


def test_every_run_of_go2pose_is_an_episode_with_its_begin_and_end_data(observed) -> None:
    runs = go2pose_runs(observed.memory.events)
    counts = observed.observer.counts[RAW]
    assert len(runs) == 30 and counts.kept == 30 and counts.discarded == 0
    stored = observed.store[ABSTRACT].retrieve()
    assert [(e.key[1], e.begin_time, e.end_time) for e in stored] == [(t, b, e) for t, b, e, _ in runs]
    for experience in stored:
        assert experience.end["navigation_time"] == pytest.approx(experience.end_time - experience.begin_time)
        assert 0.0 < experience.begin["dist"] < 8.0


def test_the_abstraction_is_computed_from_the_recorded_poses(observed) -> None:
    """dist is the distance between the robot's pose at the begin and the goal argument."""
    events = observed.memory.events
    first = next(e for e in events if e[0] == "task_begin" and e[5] == "go2pose")
    goal = dict(first[6])["goal"]
    pose = [e[3] for e in events if e[0] == "fluent" and e[2] == "robot_pose" and e[1] <= first[1]][-1]
    stored = observed.store[ABSTRACT].retrieve()[0]
    expected = ((goal[1] - pose[1]) ** 2 + (goal[2] - pose[2]) ** 2) ** 0.5
    assert stored.begin["dist"] == pytest.approx(expected, rel=1e-12)


def test_the_experience_database_is_a_real_file_that_outlives_the_store(observed) -> None:
    path = observed.store.base_dir / "navigation.sqlite"
    with sqlite3.connect(path) as connection:
        (count,) = connection.execute(f'SELECT COUNT(*) FROM "{ABSTRACT}"').fetchone()
    assert count == 30


def test_the_mcap_log_observed_again_gives_the_same_experiences(observed, tmp_path) -> None:
    observed.events.flush()
    again = observe_log(observed.mcap, [RAW], ExperienceStore(tmp_path), run="replayed")
    assert again.counts[RAW].kept == observed.observer.counts[RAW].kept
    live = [(e.key[1], e.begin, e.end) for e in observed.store[ABSTRACT].retrieve()]
    replayed = [(e.key[1], e.begin, e.end) for e in again.store[ABSTRACT].retrieve()]
    assert replayed == live


def test_the_episodes_are_queryable_in_prolog(observed) -> None:
    answer = query_once("aggregate_all(count, roll_automata:episode(R, navigation_time_exp, _), N)",
                        {"R": observed.run})
    assert answer["N"] == 30


def test_learning_registers_a_time_model_called_with_a_goal_pose(tmp_path) -> None:
    run = Run(tmp_path, "learning", seed=11)
    try:
        run.set_the_table(seed=11, rounds=3)
        result = learn(PROBLEM, run.store, run.executor)
        assert result.model_path.exists() and len(result.training.y) + len(result.validation.y) == 30
        model = run.executor.models.get("go2pose", "time")
        near, far = model(goal=PLACES["table_north"]), model(goal=PLACES["door"])
        assert 1.0 < near < 15.0 and 1.0 < far < 15.0
        arff = (tmp_path / f"{PROBLEM}.arff").read_text()
        assert "@attribute dist numeric" in arff and arff.count("\n%") >= 30

        run.world.jam_wheel("front_left")

        async def stuck() -> str:
            try:
                await navigate(run.robot, PLACES["dishwasher"])
            except TimeoutFailure:
                return "timed out"
            return "arrived"

        start = run.executor.now
        limit = 1.5 * model(goal=PLACES["dishwasher"]) + 1.0
        assert run.executor.run(stuck()) == "timed out"
        assert run.executor.now - start == pytest.approx(limit, abs=run.world.time_step * 2)
    finally:
        run.close()


def test_learning_from_too_few_experiences_says_how_many_it_has_and_needs(tmp_path) -> None:
    run = Run(tmp_path, "too_few", seed=5)
    try:
        run.set_the_table(seed=5, rounds=1)
        with pytest.raises(NotEnoughExperiences, match="needs at least 20 experiences, has 10"):
            learn(PROBLEM, run.store, run.executor, min_examples=20)
    finally:
        run.close()


def test_the_same_seed_gives_the_same_event_log() -> None:
    def table_setting_events(seed: int) -> list:
        world = KitchenWorld(seed=seed)
        memory = MemorySink()
        executor = Executor(tick=world.time_step, step=world.step, events=EventLog([memory]))
        executor.run(set_the_table(Robot(world, executor), seed=seed, rounds=1))
        world.close()
        return memory.events

    first, again, other = table_setting_events(2), table_setting_events(2), table_setting_events(4)
    assert first == again and len(first) > 1000
    assert first != other


def test_every_experience_keeps_where_it_came_from(observed, tmp_path) -> None:
    spec = bundled_spec("navigation_time")
    digest = hashlib.sha256(spec.read_bytes()).hexdigest()
    runs = {task: (begin, end) for task, begin, end, _ in go2pose_runs(observed.memory.events)}
    for experience in observed.store[ABSTRACT].retrieve():  # read back from the SQLite file
        origin = experience.provenance
        assert (origin.source, origin.run, origin.tasks) == ("live", "observed", (origin.episode,))
        assert origin.time_span == runs[origin.episode]
        assert origin.experiences == ((RAW, str(spec), digest), (ABSTRACT, str(spec), digest))
    observed.events.flush()
    replayed = observe_log(observed.mcap, [RAW], ExperienceStore(tmp_path), run="traced")
    assert {e.provenance.source for e in replayed.store[ABSTRACT].retrieve()} == {str(observed.mcap)}


SECOND_PROBLEM = """\
learning_problem(
    function(model(go2pose, time_estimate)),
    use_experience(
        parent_experience(navigation_time_abstract_exp),
        anonymous_automaton([ begin([ dist = var(dist, begin), start_phi = var(start_phi, begin),
                                      end_phi = var(end_phi, begin) ]),
                              end([ navigation_time = var(navigation_time, end) ]) ]),
        [ experience_class(csv_experience, []) ]),
    learning_system(mean, []),
    input_conversion(generate(in_experience(navigation_time_exp), set_var(goal_pose), to(arg(goal)))),
    output_conversion(navigation_time)).
"""


def test_one_stored_stage_serves_several_learning_problems_without_observing_again(observed, tmp_path) -> None:
    spec = tmp_path / "second_problem.pl"
    spec.write_text(SECOND_PROBLEM)
    load_spec(spec)
    events_before = len(observed.memory.events)
    first = learn(PROBLEM, observed.store, observed.executor)
    second = learn("go2pose_time_estimate_model", observed.store, observed.executor)
    assert len(observed.memory.events) == events_before  # nothing was run or observed again
    assert len(first.training.y) + len(first.validation.y) == 30
    assert first.training.keys() == second.training.keys()  # the same held-out experiences
    times = [e.end["navigation_time"] for e in second.training.experiences]
    estimate = observed.executor.models.get("go2pose", "time_estimate")
    assert estimate(goal=PLACES["door"]) == pytest.approx(sum(times) / len(times))
    assert observed.executor.models.get("go2pose", "time") is first.function
    assert (observed.store.base_dir / "go2pose_time_estimate_model.csv").read_text().count("\n") == 31
