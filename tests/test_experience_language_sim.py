"""Every construct of the experience language, run in the simulation (paper, sections 3 and 4).

One observed run sets the table and prepares pasta with a person walking in and out; the
experiences of specs/arm_choice.pl (Figure 4), specs/pasta.pl (section 4.3) and
specs/people.pl (environment anchors, uninteresting conditions) are checked against what the
event log itself says.
"""

from __future__ import annotations

import pytest

from roll_exec import EventLog, Executor, MemorySink, pursue
from roll_exec.prolog import PrologEventStore, query_once
from roll_exec.specs import bundled_spec, load_spec
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_learn.functions import abstraction_function
from roll_sim import KitchenWorld
from roll_sim.plans import prepare_pasta, set_the_table
from roll_sim.robot import ObjectOutOfReach, Robot, grip

RAW = ["arm_choice_exp", "pasta_exp", "presence_exp", "watched_navigation_exp", "undisturbed_navigation_exp",
       "grip_attempt_exp", "first_pasta_step_exp", "laden_navigation_exp"]

# A user's own anchor, a Prolog rule: the tasks of Anchor that gripped something before they ended.
# (Variables start with _ so that janus keeps them in Prolog.)
LADEN_ANCHOR = """assertz((roll_anchoring:user_anchor(_R, laden(_Anchor), _Id) :-
    roll_anchoring:anchored_task(_R, _Anchor, _Id),
    once(( roll_events:task(_R, _P, _Id, routine, pick_up, _), roll_events:task_end(_R, _P, _, succeeded) ))))"""
RUN = "language"

# Failure reactions that edit the data, and an abstraction function written in Python.
TEST_SPEC = """\
raw_experience(grip_attempt_exp,
    anonymous_automaton([ rpl(routine_execution(grip)),
                          begin([ t = time, arm = arg(this, arm), entity = arg(this, entity) ]),
                          end([ t = time, outcome = status ]),
                          during([ joints = on_change(fluent(arm_joints)) ]) ]),
    [ experience_handling([ event(abort) -> discard,
                            % kept only if the arm had moved before it failed: the reaction depends on
                            % the data recorded before the failure
                            (event(fail('ObjectOutOfReach')), recorded(var(joints, during))) ->
                                keep([ add(failed = 1), replace(outcome = "out of reach"), delete(entity) ]),
                            event(fail) -> discard ]) ]).

% Navigating the task tree: the first step of the pasta plan, and a user's own anchor (the
% navigations the robot took while holding something) used inside a built-in one.
raw_experience(first_pasta_step_exp,
    anonymous_automaton([ rpl(subtask(tagged(prepare_pasta), 1)), begin([ t = time ]), end([ t = time ]) ]),
    []).

raw_experience(laden_navigation_exp,
    anonymous_automaton([ rpl(child(laden(goal_achievement(entity_at_place)), go2pose)),
                          begin([ t = time, entity = arg(parent(this), entity) ]) ]),
    []).

abstract_experience(grip_attempt_abstract_exp,
    parent_experience(grip_attempt_exp),
    anonymous_automaton([ begin([ arm = var(arm, begin) ]),
                          end([ duration = var(t, end) - var(t, begin),
                                joint_travel = joint_travel(var(joints, during)),
                                failed = if(var(outcome, end) == "out of reach", 1, 0) ]) ]),
    [ experience_class(memory_experience, []) ]).
"""


@abstraction_function
def joint_travel(series):
    """How far the joints moved in all, summed over joints: a Python function in a spec."""
    values = [joints for _, joints in series]
    return sum(abs(b - a) for before, after in zip(values, values[1:], strict=False)
               for a, b in zip(before, after, strict=True))


class Log:
    """What the event log says, computed in Python, independently of the Prolog rules."""

    def __init__(self, events: list) -> None:
        self.events = events
        self.begins = {e[2]: e for e in events if e[0] == "task_begin"}
        self.ends = {e[2]: e for e in events if e[0] == "task_end"}

    def tasks(self, name: str) -> list[int]:
        return [i for i, e in self.begins.items() if e[5] == name and i in self.ends]

    def span(self, task: int) -> tuple[float, float]:
        return self.begins[task][1], self.ends[task][1]

    def children(self, task: int) -> list[int]:
        return [i for i, e in self.begins.items() if e[3] == task]

    def below(self, task: int, name: str) -> list[int]:
        found = []
        for child in self.children(task):
            if self.begins[child][5] == name:
                found.append(child)
            found.extend(self.below(child, name))
        return found

    def intervals(self, fluent: str) -> list[tuple[float, float | None]]:
        """Maximal intervals in which a boolean fluent was true (None: still true at the end)."""
        spans, start = [], None
        for e in self.events:
            if e[0] == "fluent" and e[2] == fluent:
                if e[3] is True and start is None:
                    start = e[1]
                elif e[3] is not True and start is not None:
                    spans.append((start, e[1]))
                    start = None
        return [*spans, (start, None)] if start is not None else spans


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    for spec in ("arm_choice", "pasta", "people"):
        load_spec(bundled_spec(spec))
    query_once(LADEN_ANCHOR)
    test_spec = tmp_path_factory.mktemp("spec") / "grip_attempts.pl"
    test_spec.write_text(TEST_SPEC)
    load_spec(test_spec)
    world = KitchenWorld(seed=21)
    memory = MemorySink()
    events = EventLog([PrologEventStore(RUN), memory])
    executor = Executor(tick=world.time_step, step=world.step, events=events)
    robot = Robot(world, executor)
    observer = Observer(RUN, RAW, ExperienceStore(tmp_path_factory.mktemp("language")))

    async def day() -> None:
        try:
            await grip(robot, "fork", "left")  # out of reach from the door: a failed grip
        except ObjectOutOfReach:
            pass
        await set_the_table(robot, seed=21, rounds=2)
        await prepare_pasta(robot, seed=21)

    executor.run(pursue(acquire_experiences(observer), day()))
    world.close()
    return observer, Log(memory.events)


def stored(observer: Observer, name: str) -> list:
    return observer.store[name].retrieve()


def episodes(experience: str) -> list:
    """Every episode as a tuple ("episode", Id, Begin, End, Outcome, Reaction, Data)."""
    return query_once("findall(_E, roll_automata:episode(R, X, _E), _Es), maplist(roll_events:py_value, _Es, Es)",
                      {"R": RUN, "X": experience})["Es"]


def test_figure_4_gives_one_flat_experience_per_carried_object(run) -> None:
    observer, log = run
    carried = [g for g in log.tasks("entity_at_place") if log.ends[g][3] == "succeeded" and log.below(g, "grip")]
    rows = stored(observer, "arm_choice_abstract_exp")
    assert [e.key[1] for e in rows] == carried and len(carried) >= 5
    for experience in rows:
        goal = experience.key[1]
        grip = log.below(goal, "grip")[0]
        put_down = log.below(goal, "put_down")[-1]
        assert experience.end["time_difference"] == pytest.approx(log.span(put_down)[1] - log.span(grip)[0])
        assert experience.begin["arm"] == dict(log.begins[grip][6])["arm"]
        assert experience.end["grips"] == len(log.below(goal, "grip"))
        assert 0.0 < experience.begin["object_distance"] < 2.0
    assert {e.begin["arm"] for e in rows} == {"left", "right"}


def test_joint_angles_are_recorded_during_the_goal_and_sub_episodes_have_their_own_data(run) -> None:
    _, log = run
    episode = next(e for e in episodes("arm_choice_exp") if e[5] == "keep")
    _, goal, begin, end, _, _, data = episode
    (joints,) = [d[3] for d in data if d[0] == "data" and d[1] == "during" and d[2] == "joints"]
    changes = [e for e in log.events if e[0] == "fluent" and e[2] == "arm_joints" and begin < e[1] <= end]
    assert len(joints) == len(changes) + 1 and all(begin <= t <= end for t, _ in joints)
    subs = {d[1]: d[2] for d in data if d[0] == "sub"}
    assert subs["pick_up"] == log.below(goal, "pick_up")[0] and subs["put_down"] == log.below(goal, "put_down")[-1]


def test_the_pasta_plan_gives_two_abstract_experiences_from_one_raw_one(run) -> None:
    observer, log = run
    (plan,) = log.tasks("prepare_pasta")
    (statistics,) = stored(observer, "pasta_plan_statistics_exp")
    (durations,) = stored(observer, "pasta_subplan_durations_exp")
    navigations = log.below(plan, "go2pose")
    assert statistics.key[1] == durations.key[1] == plan
    assert statistics.end["navigations"] == len(navigations) >= 3
    assert statistics.end["grips"] == len(log.below(plan, "grip"))
    assert statistics.end["total_time"] == pytest.approx(log.span(plan)[1] - log.span(plan)[0])
    mean = sum(log.span(n)[1] - log.span(n)[0] for n in navigations) / len(navigations)
    assert durations.end["mean_navigation_time"] == pytest.approx(mean)
    assert statistics.end["distance_driven"] > 1.0


def test_the_environment_automaton_runs_exactly_while_someone_is_in_the_kitchen(run) -> None:
    observer, log = run
    closed = [(b, e) for b, e in log.intervals("person_in_kitchen") if e is not None]
    assert closed, "the person never came and went"
    rows = stored(observer, "presence_abstract_exp")
    assert [(e.begin_time, e.end_time) for e in rows] == closed
    for experience in rows:
        inside = [t for t in log.tasks("go2pose")
                  if experience.begin_time <= log.span(t)[0] and log.span(t)[1] <= experience.end_time]
        assert experience.end["navigations"] == len(inside)


def test_navigations_while_someone_is_in_the_kitchen_combine_both_anchorings(run) -> None:
    _, log = run
    spans = log.intervals("person_in_kitchen")
    watched = [t for t in log.tasks("go2pose")
               if any(b <= log.span(t)[0] and (e is None or log.span(t)[1] <= e) for b, e in spans)]
    found = [e[1] for e in episodes("watched_navigation_exp")]
    assert found == watched and 0 < len(watched) < len(log.tasks("go2pose"))


def test_a_person_crossing_the_path_makes_a_navigation_uninteresting(run) -> None:
    observer, log = run
    near = log.intervals("person_in_path")
    crossed = [t for t in log.tasks("go2pose")
               if any(b <= log.span(t)[1] and (e is None or log.span(t)[0] < e) for b, e in near)]
    counts = observer.counts["undisturbed_navigation_exp"]
    assert counts.discarded == len(crossed) > 0
    assert counts.kept + counts.discarded == len(log.tasks("go2pose"))
    why = query_once("roll_automata:episode_reaction(R, undisturbed_navigation_exp, I, Reaction, _W), "
                     "_W =.. [F|_]", {"R": RUN, "I": crossed[0]})
    assert (why["Reaction"], why["F"]) == ("discard", "uninteresting")


def test_provenance_names_the_tasks_of_the_episode_and_its_sub_episodes(run) -> None:
    observer, log = run
    for experience in stored(observer, "arm_choice_abstract_exp"):
        goal = experience.key[1]
        expected = {goal, *log.below(goal, "pick_up"), *log.below(goal, "grip"), *log.below(goal, "put_down"),
                    *log.below(goal, "drop")}
        assert experience.provenance.tasks[0] == goal and set(experience.provenance.tasks) == expected


def test_a_third_abstraction_stage_is_computed_from_the_second(run) -> None:
    observer, _ = run
    (statistics,) = stored(observer, "pasta_plan_statistics_exp")
    (pace,) = stored(observer, "pasta_plan_pace_exp")  # read back from an MCAP file
    assert pace.key == statistics.key
    assert pace.end["mean_speed"] == pytest.approx(statistics.end["distance_driven"] / statistics.end["total_time"])
    assert pace.end["time_per_grip"] == pytest.approx(statistics.end["total_time"] / statistics.end["grips"])
    assert [name for name, _, _ in pace.provenance.experiences] == [
        "pasta_exp", "pasta_plan_statistics_exp", "pasta_plan_pace_exp"]


def test_a_failed_grip_is_kept_with_the_edits_its_reaction_names(run) -> None:
    observer, log = run
    failed = [g for g in log.tasks("grip") if log.ends[g][3] != "succeeded"]
    assert failed and log.ends[failed[0]][3][1] == "ObjectOutOfReach"
    attempt = next(e for e in episodes("grip_attempt_exp") if e[1] == failed[0])
    begin_and_end = {(d[1], d[2]): d[3] for d in attempt[6] if d[0] == "data" and d[1] != "during"}
    assert begin_and_end[("end", "failed")] == 1 and begin_and_end[("end", "outcome")] == "out of reach"
    assert ("begin", "entity") not in begin_and_end and begin_and_end[("begin", "arm")] == "left"
    rows = {e.key[1]: e for e in stored(observer, "grip_attempt_abstract_exp")}
    assert rows[failed[0]].end["failed"] == 1
    assert sum(row.end["failed"] for row in rows.values()) == len(failed)
    assert len(rows) == len(log.tasks("grip"))


def test_a_python_function_computes_a_feature_from_the_joint_angles_recorded_during_a_grip(run) -> None:
    observer, log = run
    for experience in stored(observer, "grip_attempt_abstract_exp"):
        grip_task = experience.key[1]
        begin, end = log.span(grip_task)
        points = [e[3] for e in log.events if e[0] == "fluent" and e[2] == "arm_joints" and e[1] <= end]
        before = [e for e in log.events if e[0] == "fluent" and e[2] == "arm_joints" and e[1] <= begin]
        inside = points[len(before) - 1:] if before else points
        expected = sum(abs(b - a) for x, y in zip(inside, inside[1:], strict=False) for a, b in zip(x, y, strict=True))
        assert experience.end["joint_travel"] == pytest.approx(expected)
    assert max(e.end["joint_travel"] for e in stored(observer, "grip_attempt_abstract_exp")) > 0.5


def test_the_first_step_of_a_plan_is_found_by_navigating_the_task_tree(run) -> None:
    _, log = run
    (plan,) = log.tasks("prepare_pasta")
    first = min(log.children(plan), key=lambda task: (log.begins[task][1], task))
    assert [e[1] for e in episodes("first_pasta_step_exp")] == [first]


def test_a_users_own_anchor_composes_with_the_built_in_ones(run) -> None:
    _, log = run
    expected = [n for g in log.tasks("entity_at_place")
                if any(log.ends[p][3] == "succeeded" for p in log.children(g) if log.begins[p][5] == "pick_up")
                for n in log.children(g) if log.begins[n][5] == "go2pose" and n in log.ends]
    found = {e[1]: e[6] for e in episodes("laden_navigation_exp")}
    assert sorted(found) == sorted(expected) and found
    for navigation, data in found.items():  # an argument of another task, reached through the tree
        goal = log.begins[navigation][3]
        assert ("data", "begin", "entity", dict(log.begins[goal][6])["entity"]) in data
