"""Learned navigation routines drive the base (Table 1, "Routines - Navigation with Bezier curves").

    python -m roll_sim.learned_navigation --out out/learned_navigation [--seed N] [--goals 50]

Three stages, each in a kitchen world of its own, all physics (the base is only ever driven
by its wheels):

1. **Following waypoints** (a control routine, specs/waypoint_following.pl). The base is
   driven with varied rotational and translational velocity commands, each held for
   :data:`COMMAND_PERIOD` (`drive_command`); the observer records the pose before, the pose
   after and the command, and abstracts the pair of poses into Figure 8's features (distance,
   start angle, end angle). A neural network learns the command from the features; called
   every tick with the robot's pose and a waypoint, its output conversion gives the speeds of
   the left and the right wheels. `follow_path` runs it in `roll_exec.control.control_loop`,
   the waypoint being the point :data:`LOOKAHEAD` metres ahead along a path (with the heading
   of the arc from the base to it), until the base's pivot is on the goal's; the base comes to
   rest and the same learned routine turns it on the spot, its waypoint the pose a turn about
   the pivot leads to.
2. **Bezier curve parameters** (a parameterisation, specs/bezier_navigation.pl). In each trial
   (`compare_curves`) the robot drives from where it stands to a goal along curves of several
   randomly drawn parameters (`follow_bezier`, with the learned follower), going back to the
   start with the hand-written `go2pose` between them. The trial's row is the situation and
   the parameters of its fastest curve that arrived; a neural network learns them.
3. **The comparison**: the same seeded goals, one after the other, driven once by the learned
   routine (`navigate_learned`: the learned parameters, the learned follower) and once by the
   hand-written go-to-pose controller (`roll_sim.robot.go2pose`), each in a fresh world of the
   same seed: success rate, mean time and mean final position error, and `paths.png`.

A navigation succeeds when the base ends within :data:`SUCCESS_POSITION` metres and
:data:`SUCCESS_ANGLE` radians of the goal, within :data:`TIME_LIMIT` seconds, without touching
furniture or walls; either way the next goal starts from where the base stopped.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import random
import shutil
import sys
import time
import warnings
from collections.abc import Callable, Coroutine
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from sklearn.exceptions import ConvergenceWarning

from roll_exec import EventLog, Executor, PlanFailure, TimeoutFailure, current_executor, current_task, pursue
from roll_exec import routine, sleep, with_timeout
from roll_exec.control import control_loop
from roll_exec.prolog import PrologEventStore, PrologUnavailable
from roll_exec.specs import SpecError, bundled_spec, load_spec
from roll_learn import RollError
from roll_learn.acquisition import ExperienceStore, Observer
from roll_learn.evaluation import compare_to_mean
from roll_learn.problems import LearningResult, learn, register

from .bezier import PARAMETER_BOUNDS, BezierCurve, SampledPath
from .control import STOP_ANGLE, STOP_POSITION
from .demo import Session
from .geometry import Pose, normalize_angle
from .robot import CONTROL_PERIOD, Robot, go2pose
from .world import SURFACES, TRACK_WIDTH, WHEEL_RADIUS, WHEEL_SEPARATION_MULTIPLIER, KitchenWorld

__all__ = ["COMMAND_PERIOD", "FREE_AREA", "LOOKAHEAD", "Collision", "NavigationResult", "Sizes",
           "compare_curves", "drive_command", "drive_wheels", "feature_angles", "follow_bezier", "follow_path",
           "learned_navigation_row", "navigate_learned", "navigation_goals"]

log = logging.getLogger(__name__)

WAYPOINT_SPEC, BEZIER_SPEC = "waypoint_following", "bezier_navigation"
WAYPOINT_EXPERIENCE, CURVE_EXPERIENCE = "waypoint_exp", "curve_trial_exp"
FOLLOWER_PROBLEM, PARAMETER_PROBLEM = "follow_waypoint_control", "follow_bezier_parameterisation"
FOLLOWER, CURVE_ROUTINE = "follow_waypoint", "follow_bezier"

COMMAND_PERIOD = 0.5
"""Seconds a velocity command is held while the base is driven to learn from: the waypoint a
learned command aims at is where the base gets in this time."""

LOOKAHEAD = 0.4
"""Metres along the path between the point the base has got to and the waypoint it aims at:
about how far it gets in a command period at full speed."""

POSITION_TOLERANCE, ANGLE_TOLERANCE = STOP_POSITION, STOP_ANGLE
"""The follower's approach ends with the base's pivot within half the first (m) of the goal's
pivot, or within it once the base has come to a stop; its turn on the spot within the second
(rad) of the goal's heading. They are go2pose's (roll_sim.control), whose approach also aims
at half its position tolerance: both routines stop on the same terms."""

SUCCESS_POSITION, SUCCESS_ANGLE = 0.15, 0.25
"""A navigation succeeded if it ended this close to the goal (m, rad): the same for both routines."""

TIME_LIMIT = 30.0
"""Seconds a navigation may take, either routine."""

FREE_AREA = (-1.85, 2.35, -1.75, 1.15)
"""x0, x1, y0, y1 of the rectangle goals are drawn in: the base origin 0.85 m or more from every
piece of furniture and wall (the base reaches 0.61 m from its origin), so that it turns on the
spot anywhere in it, and a straight line between two goals stays inside it."""

_BABBLE_AREA = (-1.4, 1.9, -1.3, 0.7)  # outside it, the commands drawn turn the base back
_TRANS_RANGE, _ROT_RANGE = (-0.3, 1.0), (-1.5, 1.5)  # m/s and rad/s of the commands drawn
_GOAL_DISTANCES = (1.2, 3.5)  # m between one goal and the next
_HALF_TRACK = 0.5 * TRACK_WIDTH * WHEEL_SEPARATION_MULTIPLIER
_MAX_TURN = _ROT_RANGE[1] * COMMAND_PERIOD  # rad a command period turns at most

TURN_FIRST = 1.0
"""Radians off its heading beyond which the follower turns on the spot towards its waypoint."""

PIVOT_OFFSET = 0.145
"""Metres behind its origin the skid-steer base turns about (roll_sim.world)."""


class Collision(PlanFailure):
    """The base touched furniture or a wall."""


@dataclass(frozen=True)
class Sizes:
    """How much each stage runs."""

    commands: int = 600  # velocity commands of COMMAND_PERIOD to learn the follower from
    trials: int = 30  # situations to compare curves in
    candidates: int = 4  # curves driven in each


# -- the base -------------------------------------------------------------------------------

def drive_wheels(robot: Robot, left: float, right: float) -> None:
    """Turns the left and the right wheels at these speeds (rad/s): the world's drive takes
    the forward and angular speed they amount to, and sets the wheels from them."""
    trans = 0.5 * WHEEL_RADIUS * (left + right)
    rot = WHEEL_RADIUS * (right - left) / (2.0 * _HALF_TRACK)
    robot.world.set_base_velocity(trans, rot)


def touching(robot: Robot) -> set[str]:
    """The pieces of furniture and the walls the base touches (the table's top is above it)."""
    world = robot.world
    return {name for name, body in world.furniture.items()
            if world.client.getContactPoints(bodyA=world.robot, bodyB=body)}


async def watch_contacts(robot: Robot) -> None:
    """Fails with Collision as soon as the base touches something it did not touch when the
    watch began; run it beside a motion. (A base that starts against a wall may drive off it.)"""
    before = touching(robot)
    while True:
        new = touching(robot) - before
        if new:
            raise Collision(f"the base touched the {', '.join(sorted(new))} at {robot.pose.value}")
        await sleep(CONTROL_PERIOD)


def within(pose: Pose, goal: Pose, position: float, angle: float) -> bool:
    return (math.hypot(goal.x - pose.x, goal.y - pose.y) <= position
            and abs(normalize_angle(goal.theta - pose.theta)) <= angle)


def feature_angles(start: Pose, end: Pose) -> tuple[float, float, float]:
    """Figure 8's features of a pair of poses, computed here as the spec's abstraction does:
    the distance, and both headings relative to the line from start to end."""
    offset = math.atan2(end.y - start.y, end.x - start.x)
    return (math.hypot(end.x - start.x, end.y - start.y),
            normalize_angle(start.theta - offset), normalize_angle(end.theta - offset))


def arc_waypoint(pose: Pose, point: Pose) -> Pose:
    """The waypoint at ``point``'s position with the heading the base arrives with on the
    circular arc from ``pose`` to it: the poses a command held for a while leads to, and so
    those the follower learned from (its end angle is minus its start angle). A point more
    than :data:`TURN_FIRST` off the heading gives instead the waypoint of a turn on the spot
    towards it: an arc to a point beside the base would make it circle round the point."""
    chord = math.atan2(point.y - pose.y, point.x - pose.x)
    if abs(normalize_angle(chord - pose.theta)) > TURN_FIRST:
        return turn_waypoint(pose, chord)
    return Pose(point.x, point.y, normalize_angle(2.0 * chord - pose.theta))


def pivot(pose: Pose) -> tuple[float, float]:
    """The point the base turns about, :data:`PIVOT_OFFSET` behind its origin."""
    return (pose.x - PIVOT_OFFSET * math.cos(pose.theta), pose.y - PIVOT_OFFSET * math.sin(pose.theta))


def turn_waypoint(pose: Pose, heading: float) -> Pose:
    """The waypoint of a turn on the spot towards ``heading``, at most as far as a command
    period's turn at full speed: where the base origin gets turning about its pivot,
    :data:`PIVOT_OFFSET` behind it, and the heading it gets to."""
    turn = max(-_MAX_TURN, min(_MAX_TURN, normalize_angle(heading - pose.theta)))
    px, py = pivot(pose)
    theta = pose.theta + turn
    return Pose(px + PIVOT_OFFSET * math.cos(theta), py + PIVOT_OFFSET * math.sin(theta), normalize_angle(theta))


async def come_to_rest(robot: Robot, limit: float = 1.0) -> None:
    """Stops the wheels and waits until the base moves less than 2 mm a control period
    (at most ``limit`` seconds)."""
    robot.world.stop()
    last = robot.pose.value
    for _ in range(round(limit / CONTROL_PERIOD)):
        await sleep(CONTROL_PERIOD)
        pose = robot.pose.value
        if math.hypot(pose.x - last.x, pose.y - last.y) < 0.002:
            return
        last = pose


# -- 1. following waypoints -----------------------------------------------------------------

@routine
async def drive_command(robot: Robot, rot: float, trans: float) -> None:
    """Drives the base at ``trans`` m/s and ``rot`` rad/s for :data:`COMMAND_PERIOD`, then
    runs `command_outcome` where that brought it; fails with Collision if it touched anything.
    Its local ``start_pose`` is where the base stood when the command was given."""
    current_task().set_local("start_pose", robot.pose.value)
    robot.world.set_base_velocity(trans, rot)
    await pursue(sleep(COMMAND_PERIOD), watch_contacts(robot))
    await command_outcome(robot)


@routine
async def command_outcome(robot: Robot) -> None:
    """The moment a command's period is over: the pose it led to is the robot's pose now."""


def next_command(rng: random.Random, last: tuple[float, float], pose: Pose) -> tuple[float, float]:
    """A command ``(rot, trans)`` to learn from: mostly a step of a random walk from the last
    one, sometimes a fresh draw or a turn on the spot; outside the babbling area one that
    turns the base back towards its middle, with noise."""
    x0, x1, y0, y1 = _BABBLE_AREA
    if not (x0 <= pose.x <= x1 and y0 <= pose.y <= y1):
        error = normalize_angle(math.atan2(0.5 * (y0 + y1) - pose.y, 0.5 * (x0 + x1) - pose.x) - pose.theta)
        rot = 2.0 * error + rng.gauss(0.0, 0.3)
        trans = (0.6 * math.cos(error) if abs(error) < math.pi / 2 else -0.2) + rng.gauss(0.0, 0.1)
    else:
        draw = rng.random()
        if draw < 0.15:
            rot, trans = rng.uniform(*_ROT_RANGE), rng.uniform(*_TRANS_RANGE)
        elif draw < 0.25:
            rot, trans = rng.uniform(*_ROT_RANGE), 0.0
        else:
            rot, trans = last[0] + rng.gauss(0.0, 0.5), last[1] + rng.gauss(0.0, 0.25)
    return (min(max(rot, _ROT_RANGE[0]), _ROT_RANGE[1]), min(max(trans, _TRANS_RANGE[0]), _TRANS_RANGE[1]))


async def babble(robot: Robot, rng: random.Random, commands: int) -> None:
    """Drives the base with ``commands`` varied velocity commands, one after the other; one
    that ends touching something is left out by the spec, and the next one goes on."""
    last = (0.0, 0.0)
    for _ in range(commands):
        last = next_command(rng, last, robot.pose.value)
        try:
            await drive_command(robot, *last)
        except Collision:
            last = (0.0, 0.0)
    robot.world.stop()


async def follow_path(robot: Robot, path: SampledPath, timeout: float) -> int:
    """Drives the base along ``path`` with the learned control routine of follow_waypoint,
    called every tick with the robot's pose and the waypoint :data:`LOOKAHEAD` ahead of its
    progress, until it is within the tolerances of the path's end; returns the ticks it took.
    Fails with TimeoutFailure after ``timeout`` seconds, with Collision if the base touches
    anything."""
    controller = current_executor().models.controller(FOLLOWER)
    progress = 0.0
    goal = path.goal

    pivot_goal = pivot(goal)

    def along() -> dict[str, Any]:
        nonlocal progress
        pose = robot.pose.value
        progress = path.progress(pose.x, pose.y, progress, window=2.0 * LOOKAHEAD)
        if progress + LOOKAHEAD < path.length:
            return {"pose": pose, "waypoint": arc_waypoint(pose, path.carrot(progress, LOOKAHEAD))}
        # the last stretch: to where the origin is when the pivot is on the goal's, so that
        # the turn to the goal's heading about the pivot brings the origin onto the goal
        end = Pose(pivot_goal[0] + PIVOT_OFFSET * math.cos(pose.theta),
                   pivot_goal[1] + PIVOT_OFFSET * math.sin(pose.theta), pose.theta)
        return {"pose": pose, "waypoint": arc_waypoint(pose, end)}

    def turning() -> dict[str, Any]:
        pose = robot.pose.value
        return {"pose": pose, "waypoint": turn_waypoint(pose, goal.theta)}

    def act(command: dict[str, float]) -> None:
        drive_wheels(robot, command["left_wheel"], command["right_wheel"])

    last = robot.pose.value

    def at_goal() -> bool:
        # close enough with room for the pivot's drift in the turn (5 cm), or within the
        # tolerance where the base has come to a stop: close by, the waypoint lies beside it
        nonlocal last
        pose, before, last = robot.pose.value, last, robot.pose.value
        gap = math.dist(pivot(pose), pivot_goal)
        return gap <= 0.5 * POSITION_TOLERANCE or (
            gap <= POSITION_TOLERANCE and math.hypot(pose.x - before.x, pose.y - before.y) < 0.002)

    def aligned() -> bool:
        return abs(normalize_angle(goal.theta - robot.pose.value.theta)) <= ANGLE_TOLERANCE

    async def drive() -> int:
        # along the path until the pivot is on the goal's, then a turn on the spot to the
        # goal's heading, which leaves the pivot (about) where it is
        end = current_executor().now + timeout
        ticks = await control_loop(controller, act, at_goal, along, timeout=timeout)
        await come_to_rest(robot)  # a turn begun at speed would carry the base on sideways
        return ticks + await control_loop(controller, act, aligned, turning, timeout=end - current_executor().now)

    try:
        return await pursue(drive(), watch_contacts(robot))
    finally:
        robot.world.stop()


# -- 2. Bezier curve parameters -------------------------------------------------------------

@routine
async def follow_bezier(robot: Robot, goal: Pose, a: float, b: float) -> str:
    """Drives along the Bezier curve of parameters ``a`` and ``b`` from where the base stands
    to ``goal`` with the learned waypoint follower. Returns how it ended: "arrived" (within
    the success tolerances), "off_goal", "timeout" or "collision"; its local ``arrived`` is 1
    for the first, 0 for the others."""
    path = BezierCurve.between(robot.pose.value, goal, a, b).path()
    try:
        await follow_path(robot, path, TIME_LIMIT)
        ended = "arrived" if within(robot.pose.value, goal, SUCCESS_POSITION, SUCCESS_ANGLE) else "off_goal"
    except TimeoutFailure:
        ended = "timeout"
    except Collision as collision:
        log.info("%s", collision)
        ended = "collision"
    current_task().set_local("arrived", 1 if ended == "arrived" else 0)
    return ended


@routine
async def compare_curves(robot: Robot, goal: Pose, candidates: list[list[float]]) -> None:
    """From where the base stands, drives to ``goal`` along the curve of each candidate
    ``[a, b]``, going back to the start with the hand-written go2pose in between."""
    start = robot.pose.value
    for k, (a, b) in enumerate(candidates):
        if k > 0:
            await pursue(with_timeout(TIME_LIMIT, go2pose(robot, start)), watch_contacts(robot))
        await follow_bezier(robot, goal, a, b)


def draw_candidates(rng: random.Random, n: int) -> list[list[float]]:
    low, high = PARAMETER_BOUNDS
    return [[round(rng.uniform(low, high), 3), round(rng.uniform(low, high), 3)] for _ in range(n)]


async def curve_trials(robot: Robot, rng: random.Random, sizes: Sizes) -> None:
    """Trials of curves to goals drawn one after the other; a trial whose way back failed is
    left out by the spec, and the next one starts where the base stopped."""
    for _ in range(sizes.trials):
        goal = next_goal(rng, robot.pose.value)
        try:
            await compare_curves(robot, goal, draw_candidates(rng, sizes.candidates))
        except PlanFailure as failure:
            log.info("a curve trial failed: %s", failure)


@routine
async def navigate_learned(robot: Robot, goal: Pose) -> str:
    """The learned routine: the curve the parameterisation gives, driven by the learned follower."""
    parameters = current_executor().models.parameters(CURVE_ROUTINE, goal=goal)
    return await follow_bezier(robot, goal, parameters["a"], parameters["b"])


async def navigate_handwritten(robot: Robot, goal: Pose) -> str:
    """Today's go2pose under the same time limit, stopped by the same contact watch."""
    try:
        await pursue(with_timeout(TIME_LIMIT, go2pose(robot, goal)), watch_contacts(robot))
    except TimeoutFailure:
        return "timeout"
    except Collision:
        return "collision"
    return "arrived" if within(robot.pose.value, goal, SUCCESS_POSITION, SUCCESS_ANGLE) else "off_goal"


# -- goals ----------------------------------------------------------------------------------

def next_goal(rng: random.Random, near: Pose) -> Pose:
    """A pose in :data:`FREE_AREA`, any heading, 1.2 to 3.5 m from ``near``."""
    x0, x1, y0, y1 = FREE_AREA
    while True:  # most draws fit: the area is 4.2 m by 2.9 m
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        if _GOAL_DISTANCES[0] <= math.hypot(x - near.x, y - near.y) <= _GOAL_DISTANCES[1]:
            return Pose(round(x, 3), round(y, 3), round(rng.uniform(-math.pi, math.pi), 3))


def navigation_goals(seed: int, n: int, start: Pose) -> list[Pose]:
    """The same ``n`` goals for every routine compared, each drawn near the one before."""
    rng = random.Random(seed)
    goals = [next_goal(rng, start)]
    while len(goals) < n:
        goals.append(next_goal(rng, goals[-1]))
    return goals


START = Pose(0.5, -1.25, math.pi / 2)
"""Where the base stands when each stage's world is built (the place table_south)."""


# -- sessions -------------------------------------------------------------------------------

def open_session(run: str, seed: int, store: ExperienceStore | None = None,
                 experiences: tuple[str, ...] = ()) -> Session:
    world = KitchenWorld(seed=seed, start=START)
    steps = round(CONTROL_PERIOD / world.time_step)
    sinks = [PrologEventStore(run)] if experiences else []
    executor = Executor(tick=CONTROL_PERIOD, step=lambda: world.step(steps), events=EventLog(sinks))
    observer = Observer(run, list(experiences), store, retention=10.0) if store is not None and experiences else None
    return Session(world, executor, Robot(world, executor), observer)


def load_navigation_specs() -> None:
    load_spec(bundled_spec(WAYPOINT_SPEC))
    load_spec(bundled_spec(BEZIER_SPEC))


def learn_follower(store: ExperienceStore, seed: int, commands: int) -> LearningResult:
    """Stage 1: the base driven with varied commands under observation; the follower learned."""
    session = open_session(f"waypoints-seed{seed}", seed, store, (WAYPOINT_EXPERIENCE,))
    try:
        session.observed(babble(session.robot, random.Random(seed), commands), "babble")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            return learn(FOLLOWER_PROBLEM, store, session.executor)
    finally:
        session.close()


def learn_parameters(store: ExperienceStore, seed: int, follower: LearningResult, sizes: Sizes) -> LearningResult:
    """Stage 2: curve trials with the learned follower under observation; the parameters learned."""
    session = open_session(f"curves-seed{seed}", seed + 1, store, (CURVE_EXPERIENCE,))
    register(follower.problem, follower.model, session.executor)
    try:
        session.observed(curve_trials(session.robot, random.Random(seed + 1), sizes), "curve_trials")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            return learn(PARAMETER_PROBLEM, store, session.executor)
    finally:
        session.close()


# -- 3. the comparison ----------------------------------------------------------------------

@dataclass
class NavigationResult:
    """One navigation: its goal, how it ended, its time (s), the final position and heading
    errors (m, rad), and the positions the base passed, a control period apart."""

    goal: tuple[float, float, float]
    ended: str
    seconds: float
    position_error: float
    angle_error: float
    path: list[tuple[float, float]] = field(default_factory=list)

    @property
    def succeeded(self) -> bool:
        return (self.ended not in ("timeout", "collision") and self.position_error <= SUCCESS_POSITION
                and self.angle_error <= SUCCESS_ANGLE)


def drive_to_goals(seed: int, goals: list[Pose], navigate: Callable[[Robot, Pose], Coroutine[Any, Any, str]],
                   learned: tuple[LearningResult, ...] = ()) -> list[NavigationResult]:
    """Each goal in turn, from where the base stopped before, in a fresh world of ``seed``."""
    session = open_session(f"goals-seed{seed}", seed)
    for result in learned:
        register(result.problem, result.model, session.executor)
    robot, executor, results = session.robot, session.executor, []
    trace: list[tuple[float, float]] = []
    executor.every(CONTROL_PERIOD, lambda: trace.append((robot.pose.value.x, robot.pose.value.y)))

    async def tour() -> None:
        for goal in goals:
            trace.clear()
            begin = executor.now
            ended = await navigate(robot, goal)
            pose = robot.pose.value
            results.append(NavigationResult(
                (goal.x, goal.y, goal.theta), ended, executor.now - begin,
                math.hypot(goal.x - pose.x, goal.y - pose.y), abs(normalize_angle(goal.theta - pose.theta)),
                list(trace)))

    try:
        session.observed(tour(), "tour")
    finally:
        session.close()
    return results


def summary(results: list[NavigationResult]) -> dict[str, float | None]:
    """Success rate; mean time and mean final position error over the successful navigations
    (None if none succeeded), and over all of them."""
    succeeded = [r for r in results if r.succeeded]
    return {
        "success_rate": len(succeeded) / len(results),
        "mean_time_s": _mean([r.seconds for r in succeeded]),
        "final_error_m": _mean([r.position_error for r in succeeded]),
        "collisions": sum(r.ended == "collision" for r in results),
        "timeouts": sum(r.ended == "timeout" for r in results),
        "mean_time_all_s": _mean([r.seconds for r in results]),
        "final_error_all_m": _mean([r.position_error for r in results]),
    }


def _against_mean(result: LearningResult) -> dict[str, float | int]:
    """The model's held-out error beside that of predicting the training mean."""
    return compare_to_mean(result.model, result.training.X, result.training.y,
                           result.validation.X, result.validation.y)


def _mean(values: list[float]) -> float | None:
    """The mean, or None (null in JSON) of no values."""
    return float(sum(values) / len(values)) if values else None


def plot_paths(file: Path, learned: list[NavigationResult], handwritten: list[NavigationResult]) -> None:
    """The paths of both routines over the kitchen's furniture, side by side."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    figure, axes = plt.subplots(1, 2, figsize=(13, 6.2), sharey=True)
    for axis, results, title, colour in ((axes[0], learned, "learned: Bezier parameters + waypoint follower", "tab:blue"),
                                         (axes[1], handwritten, "hand-written go2pose", "tab:orange")):
        axis.add_patch(Rectangle((-3.2, -2.6), 6.4, 5.2, fill=False, lw=2, color="0.3"))
        for surface in SURFACES.values():
            dashed = surface.name == "table"  # the base passes under the table top
            axis.add_patch(Rectangle((surface.x0, surface.y0), surface.x1 - surface.x0, surface.y1 - surface.y0,
                                     color="0.6", alpha=0.25 if dashed else 0.7, ls="--" if dashed else "-"))
            axis.text(0.5 * (surface.x0 + surface.x1), 0.5 * (surface.y0 + surface.y1), surface.name,
                      ha="center", va="center", fontsize=8)
        for result in results:
            xs, ys = zip(*result.path, strict=True) if result.path else ((), ())
            axis.plot(xs, ys, color=colour if result.succeeded else "tab:red", lw=0.8, alpha=0.8)
            gx, gy, gt = result.goal
            axis.arrow(gx, gy, 0.2 * math.cos(gt), 0.2 * math.sin(gt), head_width=0.06, color="k", lw=0.5)
        rate = sum(r.succeeded for r in results) / max(1, len(results))
        axis.set_title(f"{title}\n{rate:.0%} succeeded (red: failed)", fontsize=10)
        axis.set_xlim(-3.4, 3.4)
        axis.set_ylim(-2.8, 2.8)
        axis.set_aspect("equal")
    figure.tight_layout()
    figure.savefig(file, dpi=110)
    plt.close(figure)


OUTPUTS = ("waypoints.sqlite", "curves.sqlite", "curve_trials.sqlite", "models", "paths.png", "results.json")
"""What the row writes into its folder (the experience files are named in the specs)."""


def clear_outputs(folder: Path) -> None:
    """Removes what an earlier row left in ``folder``, so that it learns from its own experiences only."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in OUTPUTS:
        path = folder / name
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)


def learned_navigation_row(folder: Path, seed: int, goals: int = 50, sizes: Sizes | None = None) -> dict[str, Any]:
    """Learns the follower and the curve parameters, then drives the same ``goals`` goals with
    the learned routine and with the hand-written controller; writes ``paths.png`` and
    ``results.json`` (every navigation) into ``folder`` and returns the figures."""
    sizes = sizes or Sizes()
    began = time.perf_counter()
    clear_outputs(folder)
    load_navigation_specs()
    store = ExperienceStore(folder)
    try:
        follower = learn_follower(store, seed, sizes.commands)
        parameters = learn_parameters(store, seed, follower, sizes)
    finally:
        store.close()
    learned_at = time.perf_counter()
    targets = navigation_goals(seed + 2, goals, START)
    learned = drive_to_goals(seed + 2, targets, navigate_learned, (follower, parameters))
    handwritten = drive_to_goals(seed + 2, targets, navigate_handwritten)
    plot_paths(folder / "paths.png", learned, handwritten)
    mine, theirs = summary(learned), summary(handwritten)
    (folder / "results.json").write_text(json.dumps(
        {"learned": [asdict(r) for r in learned], "handwritten": [asdict(r) for r in handwritten]}))
    return {
        **{f"learned_{key}": value for key, value in mine.items()},
        **{f"handwritten_{key}": value for key, value in theirs.items()},
        "goals": goals,
        "waypoint_experiences": len(follower.training) + len(follower.validation),
        "follower_validation_mae": _against_mean(follower)["model_mae"],
        "follower_mean_mae": _against_mean(follower)["mean_mae"],
        "curve_trials_learned_from": len(parameters.training) + len(parameters.validation),
        "parameters_validation_mae": _against_mean(parameters)["model_mae"],
        "parameters_mean_mae": _against_mean(parameters)["mean_mae"],
        "learning_wall_s": round(learned_at - began, 1),
        "wall_s": round(time.perf_counter() - began, 1),
        "paths_png": str(folder / "paths.png"),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/learned_navigation"))
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--goals", type=int, default=50)
    parser.add_argument("--commands", type=int, default=Sizes.commands, help="velocity commands to learn the follower from")
    parser.add_argument("--trials", type=int, default=Sizes.trials, help="curve trials to learn the parameters from")
    parser.add_argument("--candidates", type=int, default=Sizes.candidates, help="curves driven in each trial")
    args = parser.parse_args(argv)
    if args.goals < 1:
        parser.error(f"--goals must be 1 or more, not {args.goals}")
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        row = learned_navigation_row(args.out, args.seed, args.goals, Sizes(args.commands, args.trials, args.candidates))
    except (SpecError, RollError, PrologUnavailable) as error:
        print(f"roll: {error}", file=sys.stderr)
        return 2
    print(json.dumps(row, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
