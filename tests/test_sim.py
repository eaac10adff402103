"""Tests of ``roll_sim``: the kitchen world's physics, the go-to-pose controller driving it,
faults, determinism and the independence of worlds."""

from __future__ import annotations

import itertools
import math

import pytest

from roll_sim import (
    PLACES,
    WHEELS,
    Go2PoseController,
    KitchenWorld,
    Phase,
    Pose,
    distance,
    normalize_angle,
)

CONTROL_STEPS = 12  # physics steps per controller command: 0.05 s at 240 Hz


def navigate(world: KitchenWorld, goal: Pose, time_limit: float) -> float | None:
    """Drive ``world``'s base to ``goal`` in closed loop; the sim time it took, or None if it
    did not arrive within ``time_limit`` seconds."""
    controller = Go2PoseController(period=CONTROL_STEPS * world.time_step)
    start = world.now
    while world.now - start < time_limit:
        v, w, done = controller.command(world.robot_pose(), goal)
        if done:
            world.stop()
            return world.now - start
        world.set_base_velocity(v, w)
        world.step(CONTROL_STEPS)
    world.stop()
    return None


def drive(world: KitchenWorld, commands: list[tuple[float, float]]) -> list[Pose]:
    """Apply each ``(v, w)`` for one control period; the pose after each."""
    poses = []
    for v, w in commands:
        world.set_base_velocity(v, w)
        world.step(CONTROL_STEPS)
        poses.append(world.robot_pose())
    return poses


COMMANDS = [(0.8, 0.0)] * 20 + [(0.0, 1.2)] * 20 + [(0.5, -0.6)] * 20


@pytest.fixture
def world():
    with KitchenWorld(seed=1) as w:
        yield w


# -- geometry -----------------------------------------------------------------------------

def test_pose_term_and_helpers():
    pose = Pose(1, 2, 0.5)
    assert pose.to_term() == ("pose", 1.0, 2.0, 0.5)
    assert all(isinstance(x, float) for x in pose.to_term()[1:])
    with pytest.raises(AttributeError):
        pose.x = 3.0  # type: ignore[misc]
    assert distance(Pose(0, 0, 0), Pose(3, 4, 1)) == 5.0
    assert normalize_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert normalize_angle(-math.pi / 2 - 2 * math.pi) == pytest.approx(-math.pi / 2)
    assert -math.pi <= normalize_angle(math.pi) < math.pi


# -- the controller on its own --------------------------------------------------------------

def test_controller_done_within_tolerances():
    controller = Go2PoseController()
    assert controller.command(Pose(1.05, 2.0, 0.05), Pose(1.0, 2.0, 0.0)) == (0.0, 0.0, True)
    assert controller.phase is Phase.DONE


def test_controller_turns_on_the_spot_before_driving():
    controller = Go2PoseController()
    v, w, done = controller.command(Pose(0, 0, 0), Pose(0, 3, 0))  # goal to the left
    assert (v, done) == (0.0, False) and w > 0
    assert controller.phase is Phase.TURN_TO_POINT


def test_controller_drives_when_facing_the_goal():
    controller = Go2PoseController()
    for _ in range(40):  # speed rises by at most 1 m/s^2 * 0.05 s a call
        v, w, done = controller.command(Pose(0, 0, 0), Pose(3, 0, 0))
    assert controller.phase is Phase.DRIVE
    assert v == pytest.approx(controller.max_linear) and abs(w) < 1e-9 and not done


def test_controller_backs_up_to_a_goal_close_behind():
    controller = Go2PoseController()
    for _ in range(10):
        v, w, _ = controller.command(Pose(0, 0, 0), Pose(-0.3, 0, 0))
    assert controller.phase is Phase.DRIVE and v < 0


def test_controller_limits_and_acceleration():
    cases = itertools.product(((-2.0, 0.0, 0.0), (1.5, 0.3, 2.0), (0.0, 0.0, -3.0)),
                              ((2.5, -1.0, 0.0), (0.0, 0.2, 3.1), (-0.3, 0.0, 1.0)))
    for (x, y, theta), (gx, gy, gtheta) in cases:
        controller = Go2PoseController()
        dv = controller.linear_acceleration * controller.period + 1e-12
        dw = controller.angular_acceleration * controller.period + 1e-12
        last_v = last_w = 0.0
        for _ in range(60):
            v, w, _ = controller.command(Pose(x, y, theta), Pose(gx, gy, gtheta))
            assert abs(v) <= controller.max_linear and abs(w) <= controller.max_angular
            assert abs(v) <= abs(last_v) + dv and abs(w) <= abs(last_w) + dw
            last_v, last_w = v, w


def test_controller_starts_afresh_on_a_new_goal():
    controller = Go2PoseController()
    for _ in range(30):
        controller.command(Pose(0, 0, 0), Pose(3, 0, 0))
    assert controller.phase is Phase.DRIVE
    v, w, _ = controller.command(Pose(0, 0, 0), Pose(0, -3, 0))
    assert controller.phase is Phase.TURN_TO_POINT and v == 0.0 and w < 0


# -- the world --------------------------------------------------------------------------------

def test_places():
    assert 5 <= len(PLACES) <= 7
    for (a, pa), (b, pb) in itertools.combinations(PLACES.items(), 2):
        assert 1.5 <= distance(pa, pb) <= 5.0, (a, b)


def test_places_are_clear_of_furniture_at_every_heading():
    with KitchenWorld(seed=0) as w:
        client = w.client
        obstacles = [w.table, *w.furniture.values(), *w.objects.values()]
        for name, place in PLACES.items():
            for k in range(8):
                theta = place.theta + k * math.pi / 4
                client.resetBasePositionAndOrientation(
                    w.robot, [place.x, place.y, 0.0], client.getQuaternionFromEuler([0, 0, theta]))
                near = [o for o in obstacles
                        if client.getClosestPoints(bodyA=w.robot, bodyB=o, distance=0.05)]
                assert near == [], (name, theta)


def test_start_pose_and_time(world):
    pose, door = world.robot_pose(), PLACES["door"]
    assert (pose.x, pose.y, pose.theta) == pytest.approx((door.x, door.y, door.theta))
    assert world.now == 0.0
    world.step(12)
    world.step()
    assert world.steps == 13 and world.now == 13 * world.time_step


def test_loading_prints_nothing(capfd):
    KitchenWorld(seed=2).close()
    assert capfd.readouterr().out == ""


def test_objects_on_the_table_follow_the_seed():
    def positions(seed: int) -> dict[str, tuple[float, float, float]]:
        with KitchenWorld(seed) as w:
            w.step(60)
            return {name: w.object_position(name) for name in w.objects}

    first, again, other = positions(3), positions(3), positions(4)
    assert first == again
    assert first != other
    for x, y, z in first.values():  # still on the table top after settling
        assert -0.25 < x < 1.25 and -0.5 < y < 0.5 and 0.6 < z < 0.8


def test_base_moves_under_physics(world):
    start = world.robot_pose()
    world.step(240)  # not commanded: stays put
    assert distance(world.robot_pose(), start) < 0.01
    world.set_base_velocity(0.5, 0.0)
    world.step(480)  # 2 s at 0.5 m/s along the heading, south
    moved = world.robot_pose()
    assert moved.y - start.y == pytest.approx(-1.0, abs=0.1)
    assert abs(moved.x - start.x) < 0.05
    world.set_base_velocity(0.0, 1.0)
    world.step(240)
    assert abs(normalize_angle(world.robot_pose().theta - moved.theta)) > 0.4


def test_navigates_between_places():
    with KitchenWorld(seed=0, start="door") as w:
        took = navigate(w, PLACES["counter"], time_limit=15.0)
        assert took is not None and 4.0 < took < 12.0
        end = w.robot_pose()
        assert distance(end, PLACES["counter"]) <= 0.1
        assert abs(normalize_angle(end.theta - PLACES["counter"].theta)) <= 0.1
        # and on from there, without a fresh world
        assert navigate(w, PLACES["table_south"], time_limit=15.0) is not None


def test_navigation_time_grows_with_distance_and_turning():
    times = {}
    for goal in (Pose(0.0, -1.2, 0.0), Pose(2.0, -1.2, 0.0), Pose(2.0, -1.2, math.pi)):
        with KitchenWorld(seed=0, start=Pose(-1.5, -1.2, 0.0)) as w:
            times[goal] = navigate(w, goal, time_limit=20.0)
    near, far, far_turned = times.values()
    assert near is not None and far is not None and far_turned is not None
    assert far > near + 1.0 and far_turned > far + 1.0


def test_jammed_wheel_stops_the_navigation():
    with KitchenWorld(seed=0, start="door") as w:
        normal = navigate(w, PLACES["counter"], time_limit=15.0)
    assert normal is not None
    with KitchenWorld(seed=0, start="door") as w:
        w.jam_wheel("front_left")
        assert w.faults == {"front_left"}
        jammed = navigate(w, PLACES["counter"], time_limit=3 * normal)
        assert jammed is None or jammed > 1.5 * normal
        w.clear_faults()
        assert w.faults == frozenset()
        assert navigate(w, PLACES["counter"], time_limit=15.0) is not None


def test_jam_wheel_names():
    with KitchenWorld(seed=0) as w:
        w.jam_wheel(3)
        w.jam_wheel("front_right_wheel")
        assert w.faults == {WHEELS[3], "front_right"}
        with pytest.raises(ValueError):
            w.jam_wheel("middle")
        with pytest.raises(ValueError):
            w.jam_wheel(4)


def test_same_seed_same_trajectory():
    with KitchenWorld(seed=5) as a, KitchenWorld(seed=5) as b:
        assert drive(a, COMMANDS) == drive(b, COMMANDS)  # exact, not approximate
        assert a.now == b.now


def test_worlds_in_one_process_are_independent():
    with KitchenWorld(seed=6) as solo:
        alone = drive(solo, COMMANDS)
    with KitchenWorld(seed=6) as a, KitchenWorld(seed=6, start="counter") as b:
        b.jam_wheel("rear_left")
        interleaved = []
        for v, w in COMMANDS:  # b runs other commands at the same time
            b.set_base_velocity(-v, w)
            b.step(CONTROL_STEPS)
            interleaved.extend(drive(a, [(v, w)]))
        assert interleaved == alone
        assert a.faults == frozenset()
        assert distance(b.robot_pose(), PLACES["counter"]) > 0.2


def test_closed_world():
    w = KitchenWorld(seed=0)
    w.close()
    w.close()  # twice is fine
    with pytest.raises(RuntimeError):
        w.step()
