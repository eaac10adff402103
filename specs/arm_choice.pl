% Which arm to grip with: the experience of the paper's Figure 4.
%
% Hierarchical automata. An automaton item
%     subautomaton(Name, Anchor, [Item, ...])
% is a sub-automaton: its Anchor is resolved *within* the activity of the automaton around
% it (routine_execution(grip) below means the grip tasks under that pick_up task), its
% items are those of anonymous_automaton except rpl (begin, end, during, further
% subautomaton items, order), and each of its runs is a sub-episode with data of its own.
% The order of sub-automata is free; order([pick_up, put_down]) makes it part of the
% automaton: an episode whose pick_up runs begin after a put_down run is discarded.
%
% during([Var = on_change(Source)]) records a series [T-Value, ...] while the automaton is
% active: the value at its begin, then every change (every(Seconds, Source) samples
% instead). Sources are fluents, local(Ref, Var) of tasks reached from this one, and
% status/status(Ref).
%
% The plan: goal entity_at_place(robot, entity, source, destination, arm) runs
% pick_up(robot, entity, arm), which runs the routine grip(robot, entity, arm) (it sets its
% local object_pose to the pose of the object), then put_down(robot, entity, arm), which
% runs drop(robot, entity, arm). named(N) anchors a task called N of any kind (routine or
% goal); grip is a routine.
raw_experience(arm_choice_exp,
    anonymous_automaton(
        [ rpl(goal_achievement(entity_at_place)),
          begin([ timestep = time, robot_pose = fluent(robot_pose),
                  entity = arg(this, entity), arm = arg(this, arm) ]),
          end([ timestep = time, outcome = status ]),
          % the angles of the arm's joints while the goal is achieved (a list of numbers)
          during([ joints = on_change(fluent(arm_joints)) ]),
          subautomaton(pick_up, named(pick_up),
              [ begin([ timestep = time ]),
                end([ timestep = time, outcome = status ]),
                % at each grip: the object and its pose, the robot's pose, the arm, the time
                subautomaton(grip, routine_execution(grip),
                    [ begin([ timestep = time, entity = arg(this, entity),
                              robot_pose = fluent(robot_pose), arm = arg(this, arm) ]),
                      end([ timestep = time, outcome = status ]),
                      % object_pose is set inside grip: its first value is the pose gripped at
                      during([ object_pose = on_change(local(this, object_pose)) ]) ]) ]),
          subautomaton(put_down, named(put_down),
              [ begin([ timestep = time ]),
                end([ timestep = time, outcome = status ]),
                subautomaton(drop, named(drop),
                    [ begin([ timestep = time, robot_pose = fluent(robot_pose) ]),
                      end([ timestep = time ]) ]) ]),
          order([pick_up, put_down])
        ]),
    [ experience_handling([ (event(abort) ; event(fail)) -> discard,
                            \+ ran(grip) -> discard ]) ]).

% The abstraction of Figure 4 (lower part): a flat function from the initial situation (the
% object seen from the robot when it grips) and the arm to the time needed,
%     time_difference@end = timestep@put_down_end - timestep@grip_begin.
% var(X, Sub, Phase) is X at Phase of the first run of sub-automaton Sub (a name, or a path
% such as [pick_up, grip]); count(Sub) counts its runs.
abstract_experience(arm_choice_abstract_exp,
    parent_experience(arm_choice_exp),
    with_binding([ robot_pose = var(robot_pose, grip, begin),
                   object_pose = series_first(var(object_pose, grip, during)),
                   towards_object = angle_towards_point(robot_pose, object_pose) ],
        anonymous_automaton(
            [ begin([ object_distance = euclid_distance(robot_pose, object_pose),
                      object_bearing = difference_radian(towards_object, az(robot_pose)),
                      object_orientation = difference_radian(az(object_pose), az(robot_pose)),
                      arm = var(arm, grip, begin) ]),
              end([ time_difference = var(timestep, put_down, end) - var(timestep, grip, begin),
                    grips = count(grip) ])
            ])),
    [ experience_class(database_experience, [database('arm_choice.sqlite')]) ]).
