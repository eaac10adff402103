"""A Nav2 robot's bag observed through specs/nav2.pl, against just decoding its messages.

    python bench/bench_ros2.py [--messages N] [--out FOLDER]

A robot driving to goal after goal for hours is written once as a rosbag2 bag (MCAP storage,
rosbags' writer) of N messages (default 1M): odom -> base_link on /tf and /odom at 50 Hz each,
map -> odom once a second, NavigateToPose goals on /goal_pose and their status changes. It is
kept in the temp folder (or --out) for the next run. Then, each in a fresh process whose peak
memory is its own, timed in processor time (all threads; the clock beside):

- rosbags: the bag's messages on the topics the mapping reads, decoded with rosbags' own reader
  and typestore, nothing else done with them;
- mcap-ros2-support: the same messages decoded with `mcap_ros2.reader.read_ros2_messages`;
- roll: `roll observe` of the bag with specs/nav2.pl and specs/nav2_navigation_time.pl, from the
  file to the rows in SQLite (roll_learn.observe.observe, without the process's start).

Targets: roll within 1.5x the decoding time of the library it uses (rosbags), under 400 MB.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from targets import figure, target

HERE = Path(__file__).parent
ROOT = HERE.parent
RATE = 50.0  # Hz of /tf and /odom each


def write_bag(path: Path, messages: int) -> int:
    """The bag: the robot drives at 0.5 m/s towards each goal, turning on the spot first."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t_ = store.types
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    tf = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=store)
    odom = writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=store)
    goal_topic = writer.add_connection("/goal_pose", "geometry_msgs/msg/PoseStamped", typestore=store)
    status_topic = writer.add_connection("/navigate_to_pose/_action/status", "action_msgs/msg/GoalStatusArray",
                                         typestore=store)
    vec = t_["geometry_msgs/msg/Vector3"]
    zero_twist = t_["geometry_msgs/msg/TwistWithCovariance"](
        twist=t_["geometry_msgs/msg/Twist"](linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)),
        covariance=np.zeros(36))

    def stamp(ns: int) -> object:
        return t_["builtin_interfaces/msg/Time"](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)

    def header(ns: int, frame: str) -> object:
        return t_["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame)

    def quaternion(theta: float) -> object:
        return t_["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))

    def transform(ns: int, parent: str, child: str, x: float, y: float, theta: float) -> object:
        return t_["geometry_msgs/msg/TransformStamped"](
            header=header(ns, parent), child_frame_id=child,
            transform=t_["geometry_msgs/msg/Transform"](translation=vec(x=x, y=y, z=0.0), rotation=quaternion(theta)))

    def pose(x: float, y: float, theta: float) -> object:
        return t_["geometry_msgs/msg/Pose"](position=t_["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                            orientation=quaternion(theta))

    def put(connection: object, ns: int, message: object) -> None:
        writer.write(connection, ns, store.serialize_cdr(message, connection.msgtype))

    def status_array(ns: int, goal: bytes, status: int) -> object:
        return t_["action_msgs/msg/GoalStatusArray"](status_list=[t_["action_msgs/msg/GoalStatus"](
            goal_info=t_["action_msgs/msg/GoalInfo"](
                goal_id=t_["unique_identifier_msgs/msg/UUID"](uuid=np.frombuffer(goal, dtype=np.uint8)),
                stamp=stamp(ns)), status=status)])

    rng = np.random.default_rng(7)
    x = y = theta = 0.0
    written, step, n_goal = 0, 0, 0
    dt = 1.0 / RATE
    while written < messages:
        n_goal += 1
        gx, gy = (float(v) for v in rng.uniform(-10, 10, 2))
        goal = n_goal.to_bytes(16, "little")
        ns = round(step * dt * 1e9)
        put(goal_topic, ns, t_["geometry_msgs/msg/PoseStamped"](header=header(ns, "map"), pose=pose(gx, gy, 0.0)))
        put(status_topic, ns, status_array(ns, goal, 1))
        put(status_topic, ns, status_array(ns, goal, 2))
        written += 3
        while written < messages:
            step += 1
            ns = round(step * dt * 1e9)
            heading = math.atan2(gy - y, gx - x)
            turn = math.remainder(heading - theta, math.tau)
            if abs(turn) > 0.05:
                theta += math.copysign(min(abs(turn), 1.0 * dt), turn)
            elif math.hypot(gx - x, gy - y) > 0.05:
                x += 0.5 * dt * math.cos(theta)
                y += 0.5 * dt * math.sin(theta)
            else:
                break
            messages_now = [t_["tf2_msgs/msg/TFMessage"](transforms=[transform(ns, "odom", "base_link", x, y, theta)])]
            if step % int(RATE) == 0:
                messages_now.append(t_["tf2_msgs/msg/TFMessage"](
                    transforms=[transform(ns, "map", "odom", 0.0, 0.0, 0.0)]))
            for message in messages_now:
                put(tf, ns, message)
            put(odom, ns, t_["nav_msgs/msg/Odometry"](header=header(ns, "odom"), child_frame_id="base_link",
                                                      pose=t_["geometry_msgs/msg/PoseWithCovariance"](
                                                          pose=pose(x, y, theta), covariance=np.zeros(36)),
                                                      twist=zero_twist))
            written += 1 + len(messages_now)
        put(status_topic, ns, status_array(ns, goal, 4))
        written += 1
    writer.close()
    return written


TOPICS = ["/tf", "/tf_static", "/odom", "/goal_pose", "/navigate_to_pose/_action/status",
          "/navigate_to_pose/_action/send_goal/_service_event", "/behavior_tree_log"]

DECODE_ROSBAGS = """
import sys, time
from pathlib import Path
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
start, clock = time.process_time(), time.perf_counter()
store = get_typestore(Stores.EMPTY)
n = 0
with Reader(Path(sys.argv[1])) as reader:
    for c in reader.connections:
        store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
    chosen = [c for c in reader.connections if c.topic in TOPICS]
    decode = store.deserialize_cdr
    for connection, _, data in reader.messages(connections=chosen):
        decode(data, connection.msgtype)
        n += 1
print(n, time.process_time() - start, time.perf_counter() - clock)
"""

DECODE_MCAP_ROS2 = """
import sys, time
from mcap_ros2.reader import read_ros2_messages
start, clock = time.process_time(), time.perf_counter()
n = 0
for message in read_ros2_messages(sys.argv[1], topics=TOPICS):
    message.ros_msg
    n += 1
print(n, time.process_time() - start, time.perf_counter() - clock)
"""

OBSERVE = """
import sys, time
from pathlib import Path
from roll_learn.observe import observe
start, clock = time.process_time(), time.perf_counter()
done = observe([Path(sys.argv[1])], [Path(sys.argv[2]), Path(sys.argv[3])], [], Path(sys.argv[4]), replace=True)
rows = done.rows_stored
print(rows, time.process_time() - start, time.perf_counter() - clock)
"""

PEAK = "\nfrom pathlib import Path as _P\nprint(next(int(l.split()[1]) / 1024 for l in " \
       "_P('/proc/self/status').read_text().splitlines() if l.startswith('VmHWM:')))\n"


def measure(script: str, *args: object) -> tuple[int, float, float, float]:
    """(count, processor s, clock s, peak MB) of a script run in a fresh process."""
    source = f"TOPICS = {TOPICS!r}\n" + script + PEAK
    done = subprocess.run([sys.executable, "-c", source, *map(str, args)], capture_output=True, text=True,
                          check=False, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"bench_ros2: a measurement failed:\n{done.stderr}")
    counted, peak = done.stdout.strip().splitlines()[-2:]
    n, cpu, clock = counted.split()
    return int(n), float(cpu), float(clock), float(peak)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=1_000_000)
    parser.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "roll_bench_ros2")
    args = parser.parse_args()
    bag = args.out / f"nav2_{args.messages}"
    if not (bag / "metadata.yaml").is_file():
        args.out.mkdir(parents=True, exist_ok=True)
        began = time.perf_counter()
        written = write_bag(bag, args.messages)
        print(f"wrote {bag}: {written} messages in {time.perf_counter() - began:.1f} s")
    n_rosbags, cpu_rosbags, clock_rosbags, peak_rosbags = measure(DECODE_ROSBAGS, bag)
    n_mcap, cpu_mcap, clock_mcap, peak_mcap = measure(DECODE_MCAP_ROS2, bag / f"{bag.name}.mcap")
    rows, cpu_roll, clock_roll, peak_roll = measure(
        OBSERVE, bag, ROOT / "specs" / "nav2.pl", ROOT / "specs" / "nav2_navigation_time.pl", args.out / "experiences")
    figure("decoding with rosbags", f"{n_rosbags} messages, {cpu_rosbags:.1f} s processor ({clock_rosbags:.1f} s clock), "
           f"{n_rosbags / cpu_rosbags / 1000:.0f}k messages/s, peak {peak_rosbags:.0f} MB")
    figure("decoding with mcap-ros2-support", f"{n_mcap} messages, {cpu_mcap:.1f} s processor ({clock_mcap:.1f} s "
           f"clock), {n_mcap / cpu_mcap / 1000:.0f}k messages/s, peak {peak_mcap:.0f} MB")
    figure("roll observe through specs/nav2.pl", f"{rows} rows, {cpu_roll:.1f} s processor ({clock_roll:.1f} s clock), "
           f"peak {peak_roll:.0f} MB", f"{cpu_roll / cpu_rosbags:.2f}x rosbags' decoding")
    ok = target("roll observe against rosbags' decoding (processor time)", cpu_roll / cpu_rosbags, 1.5, "x")
    ok &= target("roll observe's peak memory", peak_roll, 400, " MB")
    print(json.dumps({"messages": n_rosbags, "rosbags_s": cpu_rosbags, "mcap_ros2_s": cpu_mcap, "roll_s": cpu_roll,
                      "roll_peak_mb": peak_roll, "rows": rows}))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
