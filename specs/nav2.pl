% The mapping of a Nav2 robot's bag (ROS 2 Iron, Jazzy) into roll's events: each
% NavigateToPose goal a run of the routine navigate_to_pose, its goal pose its argument goal,
% and the robot's pose the fluent robot_pose. Observe a bag with it beside an experience spec:
%
%     roll observe BAG --spec specs/nav2.pl --spec specs/nav2_navigation_time.pl
%
% docs/ros2.md describes every term.

% A goal begins when accepted or executing and ends at its terminal status: SUCCEEDED
% succeeded, CANCELED aborted, ABORTED failed(navigation_aborted, ...). Its goal pose comes
% from the send_goal service event where the bag records service events (Jazzy does), and
% otherwise from the last /goal_pose before the goal began (RViz's "Nav2 Goal" publishes it).
ros2_action(navigate_to_pose,
    [ action('/navigate_to_pose'),
      kind(routine),
      args([ goal = pose(field(pose)) ]),
      goal_topic('/goal_pose'),
      failure_class(navigation_aborted) ]).

% The robot's pose: base_link in map, chained through /tf and /tf_static; in a bag with no
% map frame (odometry only), the pose /odom gives.
ros2_fluent(robot_pose,
    first_of([ tf_pose(map, base_link),
               topic('/odom', pose(field(pose))) ])).

% The behaviour tree's nodes as tasks, nested in the order they run: Nav2's
% /behavior_tree_log gives each node's status changes.
ros2_tasks('/behavior_tree_log',
    [ each(field(event_log)),
      name(field(node_name)),
      status(field(current_status)),
      begin(['RUNNING']),
      succeeded(['SUCCESS']),
      failed(['FAILURE']),
      aborted(['IDLE']),
      kind(goal),
      failure_class(behavior_tree_node_failed) ]).
