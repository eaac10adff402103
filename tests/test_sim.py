"""Tests of ``roll_sim``: the kitchen world's physics, the go-to-pose controller driving it,
faults, determinism and the independence of worlds; the arms, grasping, the tableware and the
person (the routines and plans that use them are in test_sim_plans.py)."""

from __future__ import annotations

import itertools
import math

import pytest

from roll_sim import (
    AREAS,
    ARMS,
    PLACES,
    SURFACES,
    TABLEWARE,
    WHEELS,
    Go2PoseController,
    KitchenWorld,
    PersonScript,
    Phase,
    Pose,
    arms,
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
        obstacles = [w.table, *w.furniture.values(), *w.objects.values(), *w.tableware.values()]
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


# -- the arms ------------------------------------------------------------------------------------

def test_inverse_kinematics_reaches_the_point_it_is_given():
    for arm, point in itertools.product(ARMS, ((0.9, 0.3, 0.95), (0.8, -0.4, 0.7), (1.1, 0.0, 1.0),
                                               (0.62, 0.17, 1.15), (0.5, -0.6, 0.8))):
        joints = arms.inverse_kinematics(arm, point)
        assert joints is not None, (arm, point)
        assert arms.tool_point(arm, joints) == pytest.approx(point, abs=1e-9)
        yaw, pitch, elbow, wrist = joints
        assert pitch + elbow + wrist == pytest.approx(math.pi / 2)  # the gripper points down
    assert arms.inverse_kinematics("left", (2.0, 0.0, 0.9)) is None  # beyond its reach
    assert arms.inverse_kinematics("left", (-0.5, -0.5, 0.9)) is None  # behind: past the yaw limit


def test_arms_move_under_physics(world):
    tucked = {arm: world.arm_joints(arm) for arm in ARMS}
    for arm in ARMS:
        assert tucked[arm] == pytest.approx(arms.TUCKED, abs=0.01)
    world.step(240)  # not commanded: the motors hold the arms against gravity
    for arm in ARMS:
        assert world.arm_joints(arm) == pytest.approx(tucked[arm], abs=0.005)

    goal = arms.inverse_kinematics("left", (0.9, 0.35, 0.95))
    world.command_arm("left", goal)  # a jump in the target: the motors' torques limit the motion
    world.step(12)
    halfway = world.arm_joints("left")
    assert 0.01 < abs(halfway[0] - tucked["left"][0]) < abs(goal[0] - tucked["left"][0]) - 0.05
    world.step(480)
    assert world.arm_joints("left") == pytest.approx(goal, abs=0.05)  # sagging a little
    tool = world.to_base_frame(world.tool_position("left"))
    assert tool == pytest.approx((0.9, 0.35, 0.95), abs=0.05)
    assert world.arm_joints("right") == pytest.approx(tucked["right"], abs=0.01)  # the other stays
    assert distance(world.robot_pose(), PLACES["door"]) < 0.05  # and so does the base


def test_grasp_attaches_the_object_and_release_frees_it():
    probe = KitchenWorld(seed=0)
    x, y, z = probe.object_position("fork")
    probe.close()
    with KitchenWorld(seed=0, start=Pose(x + 0.2, y - 0.95, math.pi / 2)) as w:
        w.step(120)
        top = (x, y, z + 0.006)
        w.command_arm("left", arms.inverse_kinematics("left", w.to_base_frame(top)))
        w.step(480)
        assert math.dist(w.tool_position("left"), top) < 0.04
        w.grasp("left", "fork")
        assert w.held("left") == "fork" and w.held_objects() == {"fork"}
        with pytest.raises(RuntimeError):
            w.grasp("right", "fork")
        lifted = (x, y, z + 0.25)
        w.command_arm("left", arms.inverse_kinematics("left", w.to_base_frame(lifted)))
        w.step(480)
        assert w.object_position("fork")[2] > z + 0.15  # it came along
        assert w.surface_under("fork") is None
        assert w.release("left") == "fork" and w.held("left") is None
        w.step(240)
        fallen = w.object_position("fork")
        assert fallen[2] < z + 0.02 and w.surface_under("fork") == "counter"  # back on the counter


# -- tableware and the person ---------------------------------------------------------------------

def test_tableware_stands_in_the_areas_of_the_pick_places():
    with KitchenWorld(seed=8) as w:
        first = {name: w.object_position(name) for name in w.tableware}
        w.step(240)
        assert set(w.tableware) == set(TABLEWARE)
        for name in w.tableware:
            where = w.surface_under(name)
            assert where in ("counter", "cupboard", "dishwasher"), name
            x, y, _ = w.object_position(name)
            assert AREAS[where].contains(x, y) and SURFACES[where].contains(x, y, w.object_radius(name))
            assert math.dist(w.object_position(name), first[name]) < 0.01  # standing still
        assert w.surface_under("pot") == w.surface_under("pasta") == "cupboard"
    with KitchenWorld(seed=8) as again, KitchenWorld(seed=9) as other:
        assert {n: again.object_position(n) for n in again.tableware} == first
        assert {n: other.object_position(n) for n in other.tableware} != first


def test_the_person_comes_and_goes_as_the_seed_says():
    script, again = PersonScript(9), PersonScript(9)
    times = [0.25 * k for k in range(2000)]
    track = [script.position(t) for t in times]
    assert track == [again.position(t) for t in times]
    assert track != [PersonScript(10).position(t) for t in times]
    inside = [script.in_kitchen(t) for t in times]
    assert not inside[0]
    changes = sum(a != b for a, b in zip(inside, inside[1:], strict=False))
    assert changes >= 4  # in and out at least twice in 500 s
    speeds = [math.dist(a, b) / 0.25 for a, b in zip(track, track[1:], strict=False)]
    assert max(speeds) <= 1.31
    assert script.position(7.0) == pytest.approx(script.position(7.0))  # asking again is the same


def test_the_person_walks_through_the_robot():
    with KitchenWorld(seed=9) as w:
        assert w.client.getCollisionShapeData(w.person, -1) == ()  # nothing to collide with
        assert not w.person_in_kitchen()
        w.step(int(12.0 / w.time_step))  # the person walks in through the door at 10 s
        assert w.person_in_kitchen()
        assert math.dist(w.person_position(), (PLACES["door"].x, PLACES["door"].y)) < 1.5
        assert distance(w.robot_pose(), PLACES["door"]) < 0.05  # the robot was not pushed
