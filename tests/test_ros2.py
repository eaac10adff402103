"""ROS 2 bags observed with roll's specs through a mapping (python/roll_ros2, prolog/ros2_mapping.pl).

The bags are written by rosbags' writer (the Nav2 bags, from a kitchen run's events or message by
message here) and by rosbag2 itself (tests/fixtures/rosbag2, rosbag2's own test bags)."""

from __future__ import annotations

import json
import logging
import math
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from roll_exec.mcap_log import read_events
from roll_exec.specs import SpecError, load_spec
from roll_ros2.mapping import Mapping
from roll_ros2.nav2_bag import write_nav2_bag
from roll_ros2.reader import BagEventReader

ROOT = Path(__file__).resolve().parents[1]
ROLL = Path(sys.executable).with_name("roll")
NAV2 = ROOT / "specs" / "nav2.pl"
NAV2_TIME = ROOT / "specs" / "nav2_navigation_time.pl"
NAVIGATION = ROOT / "specs" / "navigation_time.pl"
FIXTURES = ROOT / "tests" / "fixtures" / "rosbag2"
ROSBAG2_BAGS = ["mcap/talker", "mcap/talker/talker.mcap", "mcap/convert_a", "mcap/convert_b", "mcap/wbag",
                "mcap/reindex_test_bags/multiple_files", "sqlite3/talker", "sqlite3/convert_a", "sqlite3/convert_b",
                "sqlite3/wbag"]


def roll(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROLL), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300,
                          check=False)


def assert_clean(result: subprocess.CompletedProcess[str]) -> None:
    assert "Traceback" not in result.stderr, result.stderr


# -- bags written message by message ------------------------------------------------------------

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
NAV2_TYPES = {
    "nav2_msgs/msg/BehaviorTreeStatusChange": "builtin_interfaces/Time timestamp\nstring node_name\n"
                                              "string uid\nstring previous_status\nstring current_status\n",
    "nav2_msgs/msg/BehaviorTreeLog": "builtin_interfaces/Time timestamp\n"
                                     "nav2_msgs/BehaviorTreeStatusChange[] event_log\n",
    "nav2_msgs/msg/NavigateToPoseGoal": "geometry_msgs/PoseStamped pose\nstring behavior_tree\n",
    "nav2_msgs/msg/NavigateToPoseSendGoalRequest": "unique_identifier_msgs/UUID goal_id\n"
                                                   "nav2_msgs/NavigateToPoseGoal goal\n",
    "nav2_msgs/msg/NavigateToPoseSendGoalEvent": "service_msgs/ServiceEventInfo info\n"
                                                 "nav2_msgs/NavigateToPoseSendGoalRequest[<=1] request\n",
}
for _name, _text in NAV2_TYPES.items():
    STORE.register(get_types_from_msg(_text, _name))


def pose_msg(x: float, y: float, theta: float):
    return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                       orientation=T["geometry_msgs/msg/Quaternion"](
                                           x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)))


def stamp(ns: int):
    return T["builtin_interfaces/msg/Time"](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)


def header(ns: int, frame: str):
    return T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame)


def transform(ns: int, parent: str, child: str, x: float, y: float, theta: float):
    p = pose_msg(x, y, theta)
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(ns, parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0), rotation=p.orientation))


def statuses(ns: int, goals: list[tuple[bytes, int]]):
    return T["action_msgs/msg/GoalStatusArray"](status_list=[T["action_msgs/msg/GoalStatus"](
        goal_info=T["action_msgs/msg/GoalInfo"](
            goal_id=T["unique_identifier_msgs/msg/UUID"](uuid=np.frombuffer(goal, dtype=np.uint8)), stamp=stamp(ns)),
        status=status) for goal, status in goals])


class BagOf:
    """A bag written with rosbags, message by message: `put(topic, type, ns, message)`."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections: dict[str, object] = {}

    def put(self, topic: str, msgtype: str, ns: int, message: object) -> None:
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=STORE)
        self.writer.write(self.connections[topic], ns, STORE.serialize_cdr(message, msgtype))

    def close(self) -> Path:
        self.writer.close()
        return self.path


STATUS = "/navigate_to_pose/_action/status"
ARRAY = "action_msgs/msg/GoalStatusArray"
S = 10 ** 9


def three_goals_bag(path: Path, send_goal_events: bool, filler: int = 0) -> Path:
    """Goals a (succeeded), b (canceled) and c (aborted), the robot on /tf map -> odom -> base_link;
    `filler` transforms of another frame after each goal, for a bag of several chunks."""
    bag = BagOf(path)
    tf = "tf2_msgs/msg/TFMessage"
    bag.put("/tf_static", tf, 0, T[tf](transforms=[transform(0, "map", "odom", 1.0, 0.0, math.pi / 2)]))
    a, b, c = (uuid.UUID(int=n).bytes for n in (1, 2, 3))
    for n, goal in enumerate((a, b, c)):
        ns = (10 * n + 1) * S
        if send_goal_events:
            request = T["nav2_msgs/msg/NavigateToPoseSendGoalRequest"](
                goal_id=T["unique_identifier_msgs/msg/UUID"](uuid=np.frombuffer(goal, dtype=np.uint8)),
                goal=T["nav2_msgs/msg/NavigateToPoseGoal"](
                    pose=T["geometry_msgs/msg/PoseStamped"](header=header(ns, "map"), pose=pose_msg(n, 5.0, 0.0)),
                    behavior_tree=""))
            info = T["service_msgs/msg/ServiceEventInfo"](event_type=0, stamp=stamp(ns), client_gid=np.zeros(16, np.uint8),
                                                          sequence_number=n)
            bag.put("/navigate_to_pose/_action/send_goal/_service_event", "nav2_msgs/msg/NavigateToPoseSendGoalEvent",
                    ns - 10, T["nav2_msgs/msg/NavigateToPoseSendGoalEvent"](info=info, request=[request]))
        # a goal pose on /goal_pose that the send_goal event, where there is one, overrides
        bag.put("/goal_pose", "geometry_msgs/msg/PoseStamped", ns - 5,
                T["geometry_msgs/msg/PoseStamped"](header=header(ns, "map"), pose=pose_msg(-n, -5.0, 0.0)))
        earlier = [(g, s) for g, s in zip((a, b, c), (4, 5, 6), strict=True)][:n]
        bag.put(STATUS, ARRAY, ns, statuses(ns, earlier + [(goal, 1)]))
        bag.put(STATUS, ARRAY, ns + 1, statuses(ns, earlier + [(goal, 2)]))
        bag.put("/tf", tf, ns + 2 * S, T[tf](transforms=[transform(ns + 2 * S, "odom", "base_link", 2.0, 1.0, 0.5)]))
        bag.put(STATUS, ARRAY, ns + 5 * S, statuses(ns, earlier + [(goal, (4, 5, 6)[n])]))
        for k in range(filler):
            at = ns + 6 * S + k * 1000
            bag.put("/tf", tf, at, T[tf](transforms=[transform(at, "base_link", "laser", 0.1, 0.0, 0.0)]))
    return bag.close()


def events_of(path: Path, mapping_text: str | None = None, tmp: Path | None = None) -> list[tuple]:
    if mapping_text is not None:
        spec = tmp / "mapping.pl"
        spec.write_text(mapping_text)
        load_spec(spec)
    else:
        load_spec(NAV2)
    with BagEventReader(path) as reader:
        return [event for batch in reader.batches() for event in batch]


@pytest.fixture()
def only_mapping(tmp_path):
    """specs/nav2.pl unloaded, so that a test's own mapping of robot_pose is the one."""
    from roll_exec.prolog import query_once

    query_once("roll_spec:unload_spec_file(F)", {"F": str(NAV2)})
    yield
    query_once("roll_spec:unload_spec_file(F)", {"F": str(tmp_path / "mapping.pl")})


@pytest.mark.parametrize("send_goal_events", [False, True], ids=["goal_pose", "send_goal"])
def test_goals_become_tasks_with_their_outcomes_and_goal_poses(tmp_path, send_goal_events) -> None:
    events = events_of(three_goals_bag(tmp_path / "bag", send_goal_events))
    begins = [e for e in events if e[0] == "task_begin"]
    ends = {e[2]: (e[1], e[3]) for e in events if e[0] == "task_end"}
    assert [(e[1], e[4], e[5]) for e in begins] == [(1.0, "routine", "navigate_to_pose"),
                                                    (11.0, "routine", "navigate_to_pose"),
                                                    (21.0, "routine", "navigate_to_pose")]
    goals = [dict(e[6])["goal"] for e in begins]
    if send_goal_events:  # Jazzy's service events name each goal's pose by its id
        assert [g[:3] for g in goals] == [("pose", 0.0, 5.0), ("pose", 1.0, 5.0), ("pose", 2.0, 5.0)]
    else:  # the last /goal_pose before each begin
        assert [g[:3] for g in goals] == [("pose", 0.0, -5.0), ("pose", -1.0, -5.0), ("pose", -2.0, -5.0)]
    outcomes = [ends[e[2]] for e in begins]
    assert [o[0] for o in outcomes] == [6.0, 16.0, 26.0]
    assert outcomes[0][1] == "succeeded" and outcomes[1][1] == "aborted"
    assert outcomes[2][1][:2] == ("failed", "navigation_aborted")


def test_the_pose_is_chained_through_tf_and_tf_static(tmp_path) -> None:
    events = events_of(three_goals_bag(tmp_path / "bag", False))
    poses = [e for e in events if e[0] == "fluent" and e[2] == "robot_pose"]
    # map -> odom: (1, 0) turned a quarter; odom -> base_link: (2, 1, 0.5): base_link in map (0, 2, pi/2 + 0.5)
    (_, t, _, (functor, x, y, theta)), = poses  # the same pose thrice: one change
    assert (t, functor) == (3.0, "pose")
    assert (x, y, theta) == pytest.approx((0.0, 2.0, math.pi / 2 + 0.5), abs=1e-12)


def test_odometry_gives_the_pose_where_the_bag_has_no_map(tmp_path) -> None:
    bag = BagOf(tmp_path / "bag")
    odometry = T["nav_msgs/msg/Odometry"](header=header(S, "odom"), child_frame_id="base_link",
                                          pose=T["geometry_msgs/msg/PoseWithCovariance"](
                                              pose=pose_msg(3.0, 4.0, 0.25), covariance=np.zeros(36)),
                                          twist=T["geometry_msgs/msg/TwistWithCovariance"](
                                              twist=T["geometry_msgs/msg/Twist"](
                                                  linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                                  angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                                              covariance=np.zeros(36)))
    bag.put("/odom", "nav_msgs/msg/Odometry", S, odometry)
    bag.put("/tf", "tf2_msgs/msg/TFMessage", S, T["tf2_msgs/msg/TFMessage"](
        transforms=[transform(S, "odom", "base_link", 3.0, 4.0, 0.25)]))
    events = events_of(bag.close())
    [pose] = [e[3] for e in events if e[0] == "fluent"]
    assert pose == pytest.approx(("pose", 3.0, 4.0, 0.25))


def test_behavior_tree_log_gives_nested_tasks(tmp_path) -> None:
    bag = BagOf(tmp_path / "bag")
    log, change = "nav2_msgs/msg/BehaviorTreeLog", "nav2_msgs/msg/BehaviorTreeStatusChange"

    def changes(ns: int, *items: tuple[str, str, str]) -> object:
        return T[log](timestamp=stamp(ns), event_log=[T[change](timestamp=stamp(ns), node_name=n, uid="",
                                                                previous_status=p, current_status=c)
                                                      for n, p, c in items])
    bag.put("/behavior_tree_log", log, 1 * S, changes(1 * S, ("NavigateRecovery", "IDLE", "RUNNING"),
                                                      ("ComputePathToPose", "IDLE", "RUNNING")))
    bag.put("/behavior_tree_log", log, 2 * S, changes(2 * S, ("ComputePathToPose", "RUNNING", "SUCCESS"),
                                                      ("FollowPath", "IDLE", "RUNNING")))
    bag.put("/behavior_tree_log", log, 3 * S, changes(3 * S, ("FollowPath", "RUNNING", "FAILURE")))
    bag.put("/behavior_tree_log", log, 4 * S, changes(4 * S, ("Spin", "IDLE", "RUNNING")))
    bag.put("/behavior_tree_log", log, 5 * S, changes(5 * S, ("NavigateRecovery", "RUNNING", "IDLE")))
    events = events_of(bag.close())
    begins = {e[5]: e for e in events if e[0] == "task_begin"}
    ends = {e[2]: e for e in events if e[0] == "task_end"}
    root = begins["NavigateRecovery"][2]
    assert begins["NavigateRecovery"][3] is None and begins["NavigateRecovery"][4] == "goal"
    assert {name: begins[name][3] for name in ("ComputePathToPose", "FollowPath", "Spin")} == \
        dict.fromkeys(("ComputePathToPose", "FollowPath", "Spin"), root)
    assert ends[begins["ComputePathToPose"][2]][1:] == (2.0, begins["ComputePathToPose"][2], "succeeded")
    assert ends[begins["FollowPath"][2]][3][:2] == ("failed", "behavior_tree_node_failed")
    # halting the root halts the node still running inside it, first
    assert [e[1:] for e in events if e[0] == "task_end"][-2:] == [(5.0, begins["Spin"][2], "aborted"),
                                                                   (5.0, root, "aborted")]


def test_status_values_a_topic_never_gives_are_warned_about(tmp_path, only_mapping, caplog) -> None:
    bag = BagOf(tmp_path / "bag")
    log, change = "nav2_msgs/msg/BehaviorTreeLog", "nav2_msgs/msg/BehaviorTreeStatusChange"
    for n, status in enumerate(("RUNNING", "SUCCESS"), start=1):
        bag.put("/behavior_tree_log", log, n * S, T[log](timestamp=stamp(n * S), event_log=[T[change](
            timestamp=stamp(n * S), node_name="Spin", uid="", previous_status="IDLE", current_status=status)]))
    with caplog.at_level(logging.WARNING):
        events = events_of(bag.close(), "ros2_tasks('/behavior_tree_log', [ each(field(event_log)), "
                                        "name(field(node_name)), status(field(current_status)), begin(['RUNNING']), "
                                        "succeeded(['SUCCES']) ]).\n", tmp_path)
    assert [e[0] for e in events] == ["task_begin"]
    assert "ros2_tasks(/behavior_tree_log): status values that never occur on /behavior_tree_log: " \
           "succeeded('SUCCES') (did you mean 'SUCCESS'?) (its values: RUNNING, SUCCESS)" in caplog.text


def test_a_mapping_of_fields_and_functions_of_them(tmp_path, only_mapping) -> None:
    events = events_of(three_goals_bag(tmp_path / "bag", False), """
ros2_fluent(goal_x, topic('/goal_pose', field('pose.position.x'))).
ros2_fluent(goal_heading, topic('/goal_pose', yaw(field([pose, orientation])) * 2)).
""", tmp_path)
    xs = [e[3] for e in events if e[2] == "goal_x"]
    assert xs == [0.0, -1.0, -2.0]
    assert [e[3] for e in events if e[2] == "goal_heading"] == [0.0]


def test_names_the_bag_never_has_are_warned_about_with_its_topics_frames_and_fields(tmp_path, only_mapping,
                                                                                      caplog) -> None:
    with caplog.at_level(logging.WARNING):
        events_of(three_goals_bag(tmp_path / "bag", False), """
ros2_fluent(robot_pose, tf_pose(map, base_lnk)).
ros2_fluent(speed, topic('/odometry', field('twist.twist.linear.x'))).
ros2_fluent(goal_x, topic('/goal_pose', field('pose.positon.x'))).
""", tmp_path)
    text = caplog.text
    assert "no frame base_lnk on /tf and /tf_static (its frames: base_link, map, odom); did you mean base_link?" in text
    assert "ros2_fluent(speed): /odometry" in text and "/goal_pose (geometry_msgs/msg/PoseStamped, 3)" in text
    assert "the mapping names the field positon, which geometry_msgs/msg/Pose does not have (its fields: position, " \
           "orientation); did you mean position?" in text


def test_mapping_mistakes_are_named_with_file_line_and_what_to_write(tmp_path) -> None:
    spec = tmp_path / "bad.pl"
    spec.write_text("ros2_action(go, [ action(navigate) ]).\n"
                    "ros2_fluent(pose, tf_pose(map)).\n"
                    "ros2_tasks('/bt', [ name(field(node_name)), begin(running) ]).\n")
    with pytest.raises(SpecError) as refused:
        load_spec(spec)
    lines = [(m.line, m.message) for m in refused.value.mistakes]
    assert (1, "navigate is not a ROS 2 topic or action name: write one that starts with /, quoted, such as '/odom'") \
        in lines
    assert (2, "unknown fluent source tf_pose(map): write topic(Topic, Expression), tf_pose(ParentFrame, ChildFrame) "
               "or first_of([Source, ...])") in lines
    assert any(line == 3 and message.startswith("running is not a list of status values for begin") for line, message
               in lines)
    assert (3, "the option status is missing: add it to the options, e.g. status(field(current_status))") in lines


def test_specs_nav2_is_checked_and_maps_what_docs_say() -> None:
    load_spec(NAV2)
    mapping = Mapping.loaded()
    assert [a.name for a in mapping.actions] == ["navigate_to_pose"]
    assert mapping.actions[0].status_topic == STATUS and mapping.actions[0].goal_topic == "/goal_pose"
    assert {"/tf", "/tf_static", "/odom", "/behavior_tree_log"} <= mapping.topics()


# -- rosbag2's own bags ---------------------------------------------------------------------------

@pytest.mark.parametrize("bag", ROSBAG2_BAGS)
def test_rosbag2s_test_bags_are_read_and_said_to_map_to_no_task(bag, caplog) -> None:
    load_spec(NAV2)
    with caplog.at_level(logging.WARNING), BagEventReader(FIXTURES / bag) as reader:
        assert [event for batch in reader.batches() for event in batch] == []
    assert "the bag maps to no task; its topics: " in caplog.text
    assert "damaged" not in caplog.text
    assert reader.bag.topics and all(topic.type for topic in reader.bag.topics.values())


def test_roll_topics_lists_a_rosbag2_bag_as_ros2_bag_info_does(tmp_path) -> None:
    result = roll("topics", FIXTURES / "mcap" / "talker", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "/rosout            rcl_interfaces/msg/Log  10" in result.stdout
    assert "/topic             std_msgs/msg/String  10" in result.stdout
    assert "no action, pose or behaviour tree topic recognised" in result.stdout


def test_roll_observe_of_a_rosbag2_bag_says_it_maps_to_no_task(tmp_path) -> None:
    result = roll("observe", FIXTURES / "sqlite3" / "talker", "--spec", NAV2, "--spec", NAV2_TIME, "--out", "x",
                  cwd=tmp_path)
    assert_clean(result)
    assert result.returncode == 0, result.stderr
    assert "nav2_navigation_time_exp: 0 episodes kept" in result.stdout
    assert "the bag maps to no task; its topics: /parameter_events (rcl_interfaces/msg/ParameterEvent, 0), " \
           "/rosout (rcl_interfaces/msg/Log, 10), /topic (std_msgs/msg/String, 10)" in result.stderr


# -- bad input ------------------------------------------------------------------------------------

def test_a_truncated_bag_gives_its_intact_messages_and_names_the_byte(tmp_path) -> None:
    whole = three_goals_bag(tmp_path / "bag", False, filler=8000) / "bag.mcap"
    cut = tmp_path / "cut.mcap"
    data = whole.read_bytes()
    cut.write_bytes(data[: len(data) // 2])  # within the second of its chunks
    result = roll("episodes", cut, "--spec", NAV2, "--spec", NAV2_TIME, "--format", "json", cwd=tmp_path)
    assert_clean(result)
    assert result.returncode == 1
    assert f"{cut} is damaged from byte " in result.stderr and "the messages before it are used" in result.stderr
    # the first goal, in the intact first chunk, is an episode
    assert [(row["begin"], row["end"]) for row in json.loads(result.stdout)] == [(1.0, 6.0)]


def test_a_message_its_schema_cannot_decode_is_named_and_skipped(tmp_path) -> None:
    bag = BagOf(tmp_path / "bag")
    bag.put("/goal_pose", "geometry_msgs/msg/PoseStamped", S, T["geometry_msgs/msg/PoseStamped"](
        header=header(S, "map"), pose=pose_msg(1.0, 2.0, 0.0)))
    bag.writer.write(bag.connections["/goal_pose"], 2 * S, b"\x00\x01\x00\x00\x05")  # another layout's bytes
    bag.put("/goal_pose", "geometry_msgs/msg/PoseStamped", 3 * S, T["geometry_msgs/msg/PoseStamped"](
        header=header(S, "map"), pose=pose_msg(3.0, 2.0, 0.0)))
    bag.close()
    spec = tmp_path / "mapping.pl"
    spec.write_text("ros2_fluent(goal_x, topic('/goal_pose', field('pose.position.x'))).\n")
    result = roll("convert", tmp_path / "bag", "--spec", spec, "--out", tmp_path / "run.mcap", cwd=tmp_path)
    assert_clean(result)
    assert "topic /goal_pose, the message in the record at byte " in result.stderr
    assert "cannot be decoded with the bag's schema of geometry_msgs/msg/PoseStamped" in result.stderr
    _, events = read_events(tmp_path / "run.mcap")
    assert [e[3] for e in events] == [1.0, 3.0]


def test_a_topic_without_a_schema_is_named(tmp_path, only_mapping, caplog) -> None:
    from mcap.writer import Writer as McapWriter

    path = tmp_path / "mystery.mcap"
    with open(path, "wb") as stream:  # a ROS 2 channel whose schema the recorder left out (schema id 0)
        writer = McapWriter(stream)
        writer.start(profile="ros2", library="test")
        channel = writer.register_channel("/mystery", "cdr", 0)
        writer.add_message(channel, log_time=S, publish_time=S, data=b"\x00\x01\x00\x00" + b"\x00" * 8)
        writer.finish()
    with caplog.at_level(logging.WARNING):
        events_of(path, "ros2_fluent(x, topic('/mystery', field(x))).\n", tmp_path)
    assert "topic /mystery: its type ? has no schema in the bag and none is known: its messages are not read" \
        in caplog.text


def test_a_metadata_file_naming_files_outside_its_folder_is_refused(tmp_path) -> None:
    bag = tmp_path / "bag"
    shutil.copytree(FIXTURES / "mcap" / "talker", bag)
    metadata = bag / "metadata.yaml"
    metadata.write_text(metadata.read_text().replace("- talker.mcap", "- ../../talker.mcap"))
    result = roll("episodes", bag, "--spec", NAV2, "--spec", NAV2_TIME, cwd=tmp_path)
    assert_clean(result)
    assert result.returncode == 2
    assert "names files outside the bag's folder" in result.stderr


def test_an_expression_that_fails_on_a_message_skips_it_with_a_warning(tmp_path, only_mapping, caplog) -> None:
    with caplog.at_level(logging.WARNING):
        events = events_of(three_goals_bag(tmp_path / "bag", False), """
ros2_fluent(nonsense, topic('/goal_pose', field('header.frame_id') * 2)).
ros2_fluent(goal_x, topic('/goal_pose', field('pose.position.x'))).
""", tmp_path)
    assert "topic /goal_pose, the message in the record at byte " in caplog.text
    assert "the mapping's expressions fail on it (TypeError" in caplog.text or "(ValueError" in caplog.text
    assert [e[3] for e in events if e[2] == "goal_x"] == [0.0, -1.0, -2.0]  # the other term's events are kept


def test_a_db3_file_alone_is_refused_saying_to_give_the_folder_or_convert(tmp_path) -> None:
    db3 = tmp_path / "talker.db3"
    shutil.copy(FIXTURES / "sqlite3" / "talker" / "talker.db3", db3)
    result = roll("episodes", db3, "--spec", NAV2, "--spec", NAV2_TIME, cwd=tmp_path)
    assert_clean(result)
    assert result.returncode == 2
    assert "give the bag's folder (with its metadata.yaml), or convert it with `ros2 bag convert`" in result.stderr


# -- the same navigations, from roll's log and from a Nav2 bag ------------------------------------

@pytest.fixture(scope="module")
def kitchen_and_bag(tmp_path_factory) -> tuple[Path, Path, Path]:
    cwd = tmp_path_factory.mktemp("kitchen")
    result = roll("run", "table-setting", "--seed", 3, "--rounds", 1, "--out", "runs", "--spec", NAVIGATION, cwd=cwd)
    assert result.returncode == 0, result.stderr
    (folder,) = (cwd / "runs").iterdir()
    _, events = read_events(folder / "events.mcap")
    write_nav2_bag(events, cwd / "nav2bag")
    return cwd, folder / "events.mcap", cwd / "nav2bag"


def _rows(result: subprocess.CompletedProcess[str]) -> list[dict]:
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_navigation_time_over_a_nav2_bag_equals_it_over_roll_s_log(kitchen_and_bag) -> None:
    cwd, log, bag = kitchen_and_bag
    ours = _rows(roll("episodes", log, "--spec", NAVIGATION, "--experience", "navigation_time_exp",
                      "--experience", "navigation_time_abstract_exp", "--format", "json", cwd=cwd))
    theirs = _rows(roll("episodes", bag, "--spec", NAV2, "--spec", NAV2_TIME, "--experience", "nav2_navigation_time_exp",
                        "--experience", "nav2_navigation_time_abstract_exp", "--format", "json", cwd=cwd))
    assert len(ours) == len(theirs) >= 10
    for mine, nav2 in zip(ours, theirs, strict=True):
        assert "nav2_" + mine["experience"] == nav2["experience"]
        assert abs(mine["begin"] - nav2["begin"]) <= 1e-9 and abs(mine["end"] - nav2["end"]) <= 1e-9
        values = {k: v for k, v in mine.items() if k not in ("log", "run", "experience", "episode", "begin", "end")}
        assert values.keys() == {k for k in nav2 if k not in ("log", "run", "experience", "episode", "begin", "end")}
        for key, value in values.items():
            assert _flat(nav2[key]) == pytest.approx(_flat(value), abs=1e-9), key


def _flat(value: object) -> list[float]:
    if isinstance(value, dict):
        return _flat(value.get("args", []))
    if isinstance(value, list):
        return [x for v in value for x in _flat(v)]
    return [value] if isinstance(value, (int, float)) else []


def test_a_nav2_time_model_is_learned_from_a_bag(kitchen_and_bag) -> None:
    cwd, _, bag = kitchen_and_bag
    result = roll("observe", bag, "--spec", NAV2, "--spec", NAV2_TIME, "--out", "nav2_experiences", cwd=cwd)
    assert result.returncode == 0, result.stderr
    assert "nav2_navigation_time_exp: 10 episodes kept" in result.stdout or "episodes kept" in result.stdout
    learned = roll("learn", "navigate_to_pose_time_model", "--spec", NAV2_TIME, "--store", "nav2_experiences",
                   cwd=cwd)
    assert_clean(learned)
    assert "learned navigate_to_pose_time_model (regression_tree) from 8 experiences, 2 held out" in learned.stdout
    # ten episodes are few: the model is put in use only if it beats predicting the mean (exit 1 if not)
    in_use = "; now in use;" in learned.stdout
    assert learned.returncode == (0 if in_use else 1), learned.stdout + learned.stderr
    assert in_use or "no better than predicting the mean" in learned.stdout


def test_roll_query_and_convert_take_the_bag(kitchen_and_bag) -> None:
    cwd, _, bag = kitchen_and_bag
    asked = roll("query", bag, "--spec", NAV2, "--spec", NAV2_TIME,
                 "episode(nav2_navigation_time_exp, E), episode_duration(E, D)", "--format", "json", cwd=cwd)
    assert asked.returncode == 0, asked.stderr
    assert len(json.loads(asked.stdout)) >= 10
    converted = roll("convert", bag, "--spec", NAV2, "--out", "nav2.mcap", cwd=cwd)
    assert converted.returncode == 0, converted.stderr
    run, events = read_events(cwd / "nav2.mcap")
    assert run == "nav2bag" and sum(1 for e in events if e[0] == "task_begin") >= 10


def test_roll_report_draws_a_bag_s_paths_and_episodes(kitchen_and_bag) -> None:
    cwd, _, bag = kitchen_and_bag
    result = roll("report", bag, "--spec", NAV2, "--spec", NAV2_TIME, "--path-routine", "navigate_to_pose",
                  "--no-kitchen", "--out", "nav2_report", cwd=cwd)
    assert_clean(result)
    assert "paths: nav2_report/paths.png (paths: 10;" in result.stdout and "outcomes: succeeded 10" in result.stdout
    assert "nav2_navigation_time_exp (episodes 10, kept 10" in result.stdout
    assert (cwd / "nav2_report" / "paths.png").is_file()
