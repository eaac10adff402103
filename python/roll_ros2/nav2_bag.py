"""Writes a run's navigations as a Nav2 robot's bag would record them, with the rosbags writer.

For the tests and bench/bench_ros2.py: a kitchen run's events become what Nav2 publishes, so
that observing the bag through specs/nav2.pl can be compared with observing roll's own log of
the same run. Each run of `routine` (go2pose) is a NavigateToPose goal: its goal pose on
/goal_pose just before the goal is accepted, its status changes on
/navigate_to_pose/_action/status (ACCEPTED and EXECUTING at the begin, then SUCCEEDED, CANCELED
for an aborted run or ABORTED for a failed one, earlier goals kept in the list as Nav2 keeps
them); each change of the pose fluent is odom -> base_link on /tf and the pose on /odom, with
map -> odom (identity, as a localisation that agrees with odometry) on /tf once a second.
Times are the events' in ns.
"""

from __future__ import annotations

import math
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from roll_exec.events import Event

STATUS_TOPIC = "/navigate_to_pose/_action/status"


def _ns(t: float) -> int:
    return round(t * 1e9)


class Nav2BagWriter:
    """A rosbag2 bag (MCAP storage) of Nav2's topics; use it in a `with` block, `write(events)`."""

    def __init__(self, path: str | Path, routine: str = "go2pose", pose_fluent: str = "robot_pose",
                 goal_arg: str = "goal", map_every: float = 1.0) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.routine, self.pose_fluent, self.goal_arg, self.map_every = routine, pose_fluent, goal_arg, map_every
        self.store = get_typestore(Stores.ROS2_JAZZY)
        self.types = self.store.types
        self._writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        add = self._writer.add_connection
        self._status = add(STATUS_TOPIC, "action_msgs/msg/GoalStatusArray", typestore=self.store)
        self._goal = add("/goal_pose", "geometry_msgs/msg/PoseStamped", typestore=self.store)
        self._tf = add("/tf", "tf2_msgs/msg/TFMessage", typestore=self.store)
        self._odom = add("/odom", "nav_msgs/msg/Odometry", typestore=self.store)
        self._goals: dict[int, bytes] = {}  # task → goal id
        self._statuses: list[tuple[bytes, int, int]] = []  # goal id, status, accepted at (ns)
        self._last_map: float | None = None
        self.messages = 0

    def __enter__(self) -> Nav2BagWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        self._writer.close()

    def write(self, events: Iterable[Event]) -> None:
        for event in events:
            if event[0] == "task_begin" and event[5] == self.routine:
                self._begin(event)
            elif event[0] == "task_end" and event[2] in self._goals:
                self._end(event)
            elif event[0] == "fluent" and event[2] == self.pose_fluent:
                self._pose(event[1], event[3])

    def _put(self, connection: Any, ns: int, message: Any) -> None:
        self._writer.write(connection, ns, self.store.serialize_cdr(message, connection.msgtype))
        self.messages += 1

    # -- messages --------------------------------------------------------------------------

    def _time(self, ns: int) -> Any:
        return self.types["builtin_interfaces/msg/Time"](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)

    def _header(self, ns: int, frame: str) -> Any:
        return self.types["std_msgs/msg/Header"](stamp=self._time(ns), frame_id=frame)

    def _pose_msg(self, pose: tuple) -> Any:
        _, x, y, theta = pose
        t = self.types
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)))

    def _transform(self, ns: int, parent: str, child: str, pose: tuple) -> Any:
        t = self.types
        p = self._pose_msg(pose)
        return t["geometry_msgs/msg/TransformStamped"](
            header=self._header(ns, parent), child_frame_id=child,
            transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=p.position.x, y=p.position.y, z=0.0),
                rotation=p.orientation))

    def _status_array(self, ns: int) -> Any:
        t = self.types
        import numpy as np

        statuses = [t["action_msgs/msg/GoalStatus"](
            goal_info=t["action_msgs/msg/GoalInfo"](
                goal_id=t["unique_identifier_msgs/msg/UUID"](uuid=np.frombuffer(goal, dtype=np.uint8)),
                stamp=self._time(accepted)),
            status=status) for goal, status, accepted in self._statuses]
        return t["action_msgs/msg/GoalStatusArray"](status_list=statuses)

    def _set_status(self, goal: bytes, status: int, ns: int) -> None:
        self._statuses = [(g, status if g == goal else s, a) for g, s, a in self._statuses]
        self._put(self._status, ns, self._status_array(ns))

    def _begin(self, event: Event) -> None:
        _, t, task, _, _, _, args = event
        ns = _ns(t)
        goal_pose = dict(args).get(self.goal_arg)
        if goal_pose is not None:
            stamped = self.types["geometry_msgs/msg/PoseStamped"](header=self._header(ns, "map"),
                                                                  pose=self._pose_msg(tuple(goal_pose)))
            self._put(self._goal, max(ns - 1000, 0), stamped)  # RViz's goal comes just before bt_navigator accepts it
        goal = uuid.uuid4().bytes
        self._goals[task] = goal
        self._statuses.append((goal, 1, ns))
        self._put(self._status, ns, self._status_array(ns))  # ACCEPTED
        self._set_status(goal, 2, ns)  # EXECUTING

    def _end(self, event: Event) -> None:
        _, t, task, outcome = event
        status = 4 if outcome == "succeeded" else 5 if outcome == "aborted" else 6
        self._set_status(self._goals.pop(task), status, _ns(t))

    def _pose(self, t: float, pose: Any) -> None:
        ns = _ns(t)
        pose = tuple(pose)
        tf = self.types["tf2_msgs/msg/TFMessage"]
        if self._last_map is None or t - self._last_map >= self.map_every:
            self._last_map = t
            self._put(self._tf, ns, tf(transforms=[self._transform(ns, "map", "odom", ("pose", 0.0, 0.0, 0.0))]))
        self._put(self._tf, ns, tf(transforms=[self._transform(ns, "odom", "base_link", pose)]))
        t_ = self.types
        odometry = t_["nav_msgs/msg/Odometry"](
            header=self._header(ns, "odom"), child_frame_id="base_link",
            pose=t_["geometry_msgs/msg/PoseWithCovariance"](pose=self._pose_msg(pose), covariance=_zeros(36)),
            twist=t_["geometry_msgs/msg/TwistWithCovariance"](
                twist=t_["geometry_msgs/msg/Twist"](linear=t_["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                                    angular=t_["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                covariance=_zeros(36)))
        self._put(self._odom, ns, odometry)


def _zeros(n: int) -> Any:
    import numpy as np

    return np.zeros(n, dtype=np.float64)


def write_nav2_bag(events: Iterable[Event], path: str | Path, **options: Any) -> int:
    """Writes the events as a Nav2 bag at `path` (a folder, made); the number of messages."""
    with Nav2BagWriter(path, **options) as writer:
        writer.write(events)
        return writer.messages
