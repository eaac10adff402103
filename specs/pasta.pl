% Monitoring a plan that prepares pasta (paper, section 4.3, Figure 7): one broad raw
% experience over the whole plan, tagged prepare_pasta, with sub-automata for the plans used
% most, navigation (go2pose), gripping (grip) and putting down (drop); from it two abstract
% experiences: statistics of the whole plan and the mean durations of its sub-plans.
%
% Sub-automata (subautomaton(Name, Anchor, Items)) are anchored inside the plan's activity
% and may run any number of times; every run is a sub-episode with its own data.
raw_experience(pasta_exp,
    anonymous_automaton(
        [ rpl(tagged(prepare_pasta)),
          begin([ t = time, robot_pose = fluent(robot_pose) ]),
          end([ t = time, robot_pose = fluent(robot_pose), outcome = status ]),
          % the robot's way, sampled twice a second (the pose fluent changes 20 times)
          during([ path = every(0.5, fluent(robot_pose)) ]),
          subautomaton(navigation, routine_execution(go2pose),
              [ begin([ t = time, start = fluent(robot_pose), goal = arg(this, goal) ]),
                end([ t = time, pose = fluent(robot_pose), outcome = status ]) ]),
          subautomaton(gripping, routine_execution(grip),
              [ begin([ t = time, robot_pose = fluent(robot_pose), entity = arg(this, entity),
                        arm = arg(this, arm) ]),
                end([ t = time, outcome = status ]) ]),
          subautomaton(putting_down, named(drop),
              [ begin([ t = time, robot_pose = fluent(robot_pose), arm = arg(this, arm) ]),
                end([ t = time, outcome = status ]) ])
        ]),
    % An aborted plan tells nothing; a failed one is kept, marked, as a failure to assess.
    [ experience_handling([ event(abort) -> discard,
                            event(fail) -> keep([ add(completed = 0) ]) ]) ]).

% Statistics of the whole plan: time, how often each sub-plan ran and failed, the distance
% driven and how far the robot turned (sum over the sampled path).
abstract_experience(pasta_plan_statistics_exp,
    parent_experience(pasta_exp),
    anonymous_automaton(
        [ begin([ start_x = x(var(robot_pose, begin)), start_y = y(var(robot_pose, begin)) ]),
          end([ total_time = var(t, end) - var(t, begin),
                navigations = count(navigation),
                grips = count(gripping),
                put_downs = count(putting_down),
                failed_subplans =
                    sum(navigation, if(var(outcome, navigation, end) == "succeeded", 0, 1))
                  + sum(gripping, if(var(outcome, gripping, end) == "succeeded", 0, 1))
                  + sum(putting_down, if(var(outcome, putting_down, end) == "succeeded", 0, 1)),
                distance_driven = series_path_length(var(path, during)),
                turned = series_turn(var(path, during)) ])
        ]),
    [ experience_class(database_experience, [database('pasta.sqlite')]) ]).

% The duration of each sub-plan, averaged over its runs in one plan: the data for models
% of sub-plan durations. A sub-plan that did not run leaves its mean out.
abstract_experience(pasta_subplan_durations_exp,
    parent_experience(pasta_exp),
    anonymous_automaton(
        [ end([ mean_navigation_time = mean(navigation, var(t, navigation, end) - var(t, navigation, begin)),
                max_navigation_time = maximum(navigation, var(t, navigation, end) - var(t, navigation, begin)),
                mean_navigation_distance =
                    mean(navigation, euclid_distance(var(start, navigation, begin), var(pose, navigation, end))),
                mean_grip_time = mean(gripping, var(t, gripping, end) - var(t, gripping, begin)),
                mean_put_down_time = mean(putting_down, var(t, putting_down, end) - var(t, putting_down, begin)) ])
        ]),
    [ experience_class(database_experience, [database('pasta.sqlite')]) ]).

% A third stage, from the stored statistics rather than from the raw plan: how fast the robot
% moved and how much of the plan's time went into each grip, for comparing plans.
abstract_experience(pasta_plan_pace_exp,
    parent_experience(pasta_plan_statistics_exp),
    anonymous_automaton(
        [ end([ mean_speed = var(distance_driven, end) / var(total_time, end),
                time_per_grip = if(var(grips, end) > 0, var(total_time, end) / var(grips, end), 0) ]) ]),
    [ experience_class(mcap_experience, []) ]).
