"""A starting mapping for a bag: the terms of specs/nav2.pl for the topics it recognises."""

from __future__ import annotations

from .bag import Topic

_STATUS = "/_action/status"
_POSES = {"geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped", "nav_msgs/msg/Odometry"}


def _name(topic: str) -> str:
    return topic.strip("/").replace("/", "_").lower() or "pose"


def starting_mapping(topics: dict[str, Topic]) -> str:
    """Spec text mapping the bag's actions (GoalStatusArray on ACTION/_action/status) to routines, its
    transforms (or odometry) to the fluent robot_pose, other pose topics to fluents and Nav2's
    behaviour tree log to tasks; a comment when none is recognised."""
    lines = ["% A starting mapping (docs/ros2.md): check the names, then roll observe BAG --spec THIS.pl --spec ..."]
    goal_topic = "/goal_pose" if "/goal_pose" in topics else None
    for topic in sorted(topics):
        if topic.endswith(_STATUS) and topics[topic].type == "action_msgs/msg/GoalStatusArray":
            action = topic[: -len(_STATUS)]
            options = [f"action('{action}')", "kind(routine)"]
            if "navigate" in action.lower() or goal_topic:
                options.append("args([ goal = pose(field(pose)) ])")
            if goal_topic:
                options.append(f"goal_topic('{goal_topic}')")
            options.append(f"failure_class({_name(action)}_aborted)")
            lines.append(f"ros2_action({_name(action)},\n    [ " + ",\n      ".join(options) + " ]).")
    sources = []
    if "/tf" in topics or "/tf_static" in topics:
        sources.append("tf_pose(map, base_link)")
    if topics.get("/odom") and topics["/odom"].type == "nav_msgs/msg/Odometry":
        sources.append("topic('/odom', pose(field(pose)))")
    if sources:
        lines.append("ros2_fluent(robot_pose,\n    first_of([ " + ",\n               ".join(sources) + " ])).")
    for topic in sorted(topics):
        if topics[topic].type in _POSES and topic not in ("/odom", goal_topic):
            lines.append(f"ros2_fluent({_name(topic)}, topic('{topic}', pose(field(pose)))).")
    if topics.get("/behavior_tree_log") and topics["/behavior_tree_log"].type == "nav2_msgs/msg/BehaviorTreeLog":
        lines.append("ros2_tasks('/behavior_tree_log',\n    [ each(field(event_log)), name(field(node_name)), "
                     "status(field(current_status)),\n      begin(['RUNNING']), succeeded(['SUCCESS']), "
                     "failed(['FAILURE']), aborted(['IDLE']),\n      kind(goal) ]).")
    if len(lines) == 1:
        lines.append("% no action, pose or behaviour tree topic recognised: this bag maps to no task as it is;\n"
                     "% write ros2_fluent(Name, topic(Topic, field(Path))) for the fields you need")
    return "\n".join(lines) + "\n"
