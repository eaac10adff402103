"""Learned navigation routines (roll_sim.learned_navigation), on small cases.

- the specs' abstractions give Figure 8's features of known pose pairs, through the observer
  (plans of routines of the same names, without physics);
- the trial abstraction keeps the parameters of the fastest curve that arrived;
- a waypoint follower learned from a short drive with varied commands reaches a near
  waypoint in free space, in the kitchen's physics;
- the Bezier parameterisation returns parameters within their bounds, and the follower
  drives the curve they give to its goal.
"""

from __future__ import annotations

import math
import random

import pytest

from roll_exec import EventLog, Executor, current_executor, current_task, pursue, routine, sleep
from roll_exec.prolog import PrologEventStore
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_learn.experience import Experience
from roll_learn.problems import learn, register
from roll_sim import learned_navigation as ln
from roll_sim.bezier import PARAMETER_BOUNDS, BezierCurve, SampledPath
from roll_sim.geometry import Pose


@pytest.fixture(scope="module", autouse=True)
def specs():
    ln.load_navigation_specs()


def observed(run: str, experience: str, plan, store: ExperienceStore, pose: Pose) -> None:
    """Runs ``plan`` beside an observer of ``experience``, the fluent robot_pose at ``pose``."""
    executor = Executor(tick=0.05, events=EventLog([PrologEventStore(run)]))
    executor.fluent("robot_pose", pose)
    observer = Observer(run, [experience], store)
    executor.run(pursue(acquire_experiences(observer), plan))


def move_to(pose: Pose) -> None:
    current_executor().fluents["robot_pose"].set(pose)


# -- the abstractions -----------------------------------------------------------------------

PAIRS = [  # (pose before, pose after): ahead and to the left, behind, turning on the spot
    (Pose(1.0, 2.0, 0.3), Pose(1.3, 2.2, 0.5)),
    (Pose(-0.5, 0.4, 3.0), Pose(-0.8, 0.5, -3.1)),
    (Pose(0.0, 0.0, -1.2), Pose(0.05, -0.1, -0.6)),
]


@routine
async def drive_command(rot: float, trans: float, after: Pose) -> None:
    """As roll_sim.learned_navigation's, the pose it leads to given."""
    current_task().set_local("start_pose", current_executor().fluents["robot_pose"].value)
    await sleep(0.5)
    move_to(after)
    await command_outcome()


@routine
async def command_outcome() -> None:
    pass


def test_the_waypoint_abstraction_gives_figure_8s_features_of_each_pose_pair(tmp_path) -> None:
    async def plan() -> None:
        for k, (before, after) in enumerate(PAIRS):
            move_to(before)
            await drive_command(0.1 * k, 0.2 + k, after)
            await sleep(0.05)  # the pose is sensed once a tick, as in the kitchen

    store = ExperienceStore(tmp_path)
    observed("waypoints", ln.WAYPOINT_EXPERIENCE, plan(), store, PAIRS[0][0])
    rows = sorted(store["waypoint_abstract_exp"].retrieve(), key=lambda e: e.begin_time)
    assert len(rows) == len(PAIRS)
    for k, (row, (before, after)) in enumerate(zip(rows, PAIRS, strict=True)):
        assert [row.begin[name] for name in ("distance", "start_phi", "end_phi")] == pytest.approx(
            ln.feature_angles(before, after), abs=1e-9)
        assert row.end == pytest.approx({"rot": 0.1 * k, "trans": 0.2 + k})
    # the first pair by hand: 0.36 m towards 33.7 degrees, headings 0.3 and 0.5 relative to it
    chord = math.atan2(0.2, 0.3)
    assert rows[0].begin["distance"] == pytest.approx(math.hypot(0.3, 0.2))
    assert (rows[0].begin["start_phi"], rows[0].begin["end_phi"]) == pytest.approx((0.3 - chord, 0.5 - chord))
    # the second moves backwards: start angle near pi, end angle wrapped into [-pi, pi)
    assert rows[1].begin["start_phi"] == pytest.approx(3.0 - math.atan2(0.1, -0.3))
    assert rows[1].begin["end_phi"] == pytest.approx(-3.1 - math.atan2(0.1, -0.3) + 2 * math.pi)


@routine
async def compare_curves(goal: Pose, candidates: list[list[float]]) -> None:
    """As roll_sim.learned_navigation's: each candidate [a, b, seconds, arrived] a curve run."""
    start = current_executor().fluents["robot_pose"].value
    for a, b, seconds, arrived in candidates:
        move_to(start)
        await follow_bezier(goal, a, b, seconds, arrived)


@routine
async def follow_bezier(goal: Pose, a: float, b: float, seconds: float, arrived: int) -> None:
    await sleep(seconds)
    move_to(goal)
    current_task().set_local("arrived", arrived)


def test_a_curve_trial_keeps_the_parameters_of_its_fastest_curve_that_arrived(tmp_path) -> None:
    start, goal = Pose(0.0, 0.0, 0.0), Pose(2.0, 1.0, 1.5)
    candidates = [[0.2, 0.3, 4.0, 1], [0.7, 0.1, 2.0, 0], [0.5, 0.6, 3.0, 1], [0.1, 0.1, 5.0, 1]]

    async def plan() -> None:
        await compare_curves(goal, candidates)
        await compare_curves(goal, [[0.3, 0.3, 1.0, 0], [0.4, 0.4, 1.5, 0]])  # none arrived

    store = ExperienceStore(tmp_path)
    observed("curves", ln.CURVE_EXPERIENCE, plan(), store, start)
    found, nothing = sorted(store["curve_trial_abstract_exp"].retrieve(), key=lambda e: e.begin_time)
    assert [found.begin[name] for name in ("dist", "start_phi", "end_phi")] == pytest.approx(
        ln.feature_angles(start, goal))
    # the 2 s curve did not arrive: the fastest that did took 3 s, with a = 0.5 and b = 0.6
    assert (found.end["best_a"], found.end["best_b"], found.end["fastest_time"]) == pytest.approx((0.5, 0.6, 3.0))
    assert all(nothing.end.get(name) is None or math.isnan(nothing.end[name]) for name in ("best_a", "best_b"))
    runs = store["curve_run_exp"].retrieve()
    assert sorted((r.begin["a"], round(r.end["duration"], 6), r.end["arrived"]) for r in runs) == sorted(
        [(0.2, 4.0, 1), (0.7, 2.0, 0), (0.5, 3.0, 1), (0.1, 5.0, 1), (0.3, 1.0, 0), (0.4, 1.5, 0)])


# -- in the kitchen -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def follower(tmp_path_factory):
    """The follower learned from 160 velocity commands (80 s of driving)."""
    store = ExperienceStore(tmp_path_factory.mktemp("waypoints"))
    yield ln.learn_follower(store, seed=3, commands=160)
    store.close()


def drive(plan_of, follower, learned=(), seed: int = 5):
    """The result of ``plan_of(robot)`` in a fresh kitchen with the learned functions registered."""
    session = ln.open_session("drive", seed)
    for result in (follower, *learned):
        register(result.problem, result.function.model, session.executor)
    try:
        return session.observed(plan_of(session.robot), "drive")
    finally:
        session.close()


def test_the_learned_follower_reaches_a_near_waypoint_in_free_space(follower) -> None:
    assert len(follower.training) + len(follower.validation) >= 150  # a command touching a wall is left out
    start = ln.START
    waypoint = Pose(start.x + 0.4, start.y + 0.9, start.theta - 0.4)
    path = SampledPath([start, Pose(start.x + 0.2, start.y + 0.45, start.theta - 0.2), waypoint])
    reached = {}

    async def plan(robot) -> int:
        begin = current_executor().now
        ticks = await ln.follow_path(robot, path, timeout=10.0)
        reached.update(pose=robot.pose.value, seconds=current_executor().now - begin)
        return ticks

    ticks = drive(plan, follower)
    pose = reached["pose"]
    assert math.hypot(pose.x - waypoint.x, pose.y - waypoint.y) <= ln.SUCCESS_POSITION
    assert abs(ln.normalize_angle(pose.theta - waypoint.theta)) <= ln.SUCCESS_ANGLE
    assert ticks >= 10 and reached["seconds"] < 10.0  # the learned commands, a tick each


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")  # lbfgs on 18 rows
def test_the_bezier_parameterisation_stays_within_bounds_and_its_curve_is_driven(follower, tmp_path) -> None:
    # trial rows whose best parameters grow with the distance, beyond the bounds at the far end
    rng = random.Random(4)
    rows = []
    for i in range(24):
        dist, start_phi, end_phi = rng.uniform(1.0, 3.5), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)
        rows.append(Experience(("synthetic", i), float(i), i + 1.0,
                               {"dist": dist, "start_phi": start_phi, "end_phi": end_phi},
                               {"best_a": 0.5 * dist - 0.6, "best_b": 0.4 * dist - 0.3, "fastest_time": 3.0 * dist}))
    store = ExperienceStore(tmp_path)
    store["curve_trial_abstract_exp"].store(rows)
    low, high = PARAMETER_BOUNDS
    found = {}

    async def plan(robot) -> str:
        executor = current_executor()
        near, far = Pose(robot.pose.value.x + 1.1, robot.pose.value.y + 0.4, 1.0), Pose(3.2, 2.0, 0.0)
        found.update(near=executor.models.parameters("follow_bezier", goal=near),
                     far=executor.models.parameters("follow_bezier", goal=far))
        return await ln.follow_bezier(robot, near, found["near"]["a"], found["near"]["b"])

    parameters = learn(ln.PARAMETER_PROBLEM, store, Executor(), models_dir=tmp_path / "m")
    ended = drive(plan, follower, learned=(parameters,))
    for name in ("near", "far"):
        assert list(found[name]) == ["a", "b"] and all(low <= v <= high for v in found[name].values())
    assert found["far"]["a"] == pytest.approx(high) and found["near"]["a"] == pytest.approx(low, abs=0.05)
    assert ended == "arrived"


def test_a_bezier_curve_leaves_the_start_and_arrives_at_the_goal_along_their_headings() -> None:
    start, goal = Pose(0.0, 0.0, 0.5), Pose(2.0, 1.0, -1.0)
    curve = BezierCurve.between(start, goal, 0.3, 0.4)
    assert curve.point(0.0) == pytest.approx((0.0, 0.0)) and curve.point(1.0) == pytest.approx((2.0, 1.0))
    assert curve.heading(0.0) == pytest.approx(0.5) and curve.heading(1.0) == pytest.approx(-1.0)
    path = curve.path()
    assert path.length > math.hypot(2.0, 1.0)
    end = path.carrot(path.length - 0.1, 0.5)
    assert (end.x, end.y, end.theta) == pytest.approx((goal.x, goal.y, goal.theta))


def test_the_comparison_counts_a_navigation_a_success_only_within_the_tolerances_and_untouched() -> None:
    results = [ln.NavigationResult((0.0, 0.0, 0.0), "arrived", 4.0, 0.05, 0.1),
               ln.NavigationResult((0.0, 0.0, 0.0), "arrived", 6.0, 0.15, 0.25),
               ln.NavigationResult((0.0, 0.0, 0.0), "off_goal", 5.0, 0.2, 0.1),  # too far from the goal
               ln.NavigationResult((0.0, 0.0, 0.0), "collision", 1.0, 0.01, 0.01),  # close, but it touched
               ln.NavigationResult((0.0, 0.0, 0.0), "timeout", 30.0, 0.01, 0.01)]
    figures = ln.summary(results)
    assert figures["success_rate"] == pytest.approx(0.4)
    assert figures["mean_time_s"] == pytest.approx(5.0) and figures["final_error_m"] == pytest.approx(0.1)
    assert (figures["collisions"], figures["timeouts"]) == (1, 1)
    assert figures["mean_time_all_s"] == pytest.approx(46.0 / 5)
    assert ln.summary(results[2:])["mean_time_s"] is None  # none succeeded


def test_the_learned_routine_and_go2pose_stop_within_the_same_tolerances() -> None:
    # a looser stop would let one routine end sooner than the other for the same goal
    from roll_sim.control import Go2PoseController

    controller = Go2PoseController()
    assert (ln.POSITION_TOLERANCE, ln.ANGLE_TOLERANCE) == (controller.position_tolerance, controller.angle_tolerance)
