% The navigation time model of specs/navigation_time.pl (the paper's section 6) for a Nav2
% robot: the same spec, term for term, over the routine navigate_to_pose that specs/nav2.pl
% maps a bag's NavigateToPose goals into; only the names differ.

% Listing 6.1: each run of the routine go2pose is an episode; at its begin the time, the
% robot's pose (a fluent) and the goal pose (the routine's local variable goal); at its end the
% time. Runs that were aborted or failed are discarded.
raw_experience(nav2_navigation_time_exp,
    anonymous_automaton(
        [ rpl(routine_execution(navigate_to_pose)),
          begin([ timestep   = time,
                  start_pose = fluent(robot_pose),
                  goal_pose  = local(this, goal) ]),
          end([ timestep = time ])
        ]),
    [ experience_handling([ (event(abort) ; event(fail)) -> discard ]) ]).

% Listing 6.2: the abstraction into distance and angles relative to the line between start
% and goal, stored in a SQLite database.
abstract_experience(nav2_navigation_time_abstract_exp,
    parent_experience(nav2_navigation_time_exp),
    with_binding([ p1 = var(start_pose, begin),
                   p2 = var(goal_pose, begin),
                   timediff = var(timestep, end) - var(timestep, begin),
                   offset_angle = angle_towards_point(p1, p2) ],
        anonymous_automaton(
            [ begin([ dist      = euclid_distance(p1, p2),
                      start_phi = difference_radian(az(p1), offset_angle),
                      end_phi   = difference_radian(az(p2), offset_angle) ]),
              end([ navigation_time = timediff ])
            ])),
    [ experience_class(database_experience, [database('nav2_navigation.sqlite')]) ]).

% Listing 6.3: the time model of go2pose, a regression tree; called with a goal pose, whose
% features are computed by the abstraction above with goal_pose set from the routine's argument.
learning_problem(
    function(model(navigate_to_pose, time)),
    use_experience(
        parent_experience(nav2_navigation_time_abstract_exp),
        anonymous_automaton(
            [ begin([ dist      = var(dist, begin),
                      start_phi = var(start_phi, begin),
                      end_phi   = var(end_phi, begin) ]),
              end([ navigation_time = var(navigation_time, end) ])
            ]),
        [ experience_class(weka_experience,
              [ attribute_types([ dist-numeric, start_phi-numeric,
                                  end_phi-numeric, navigation_time-numeric ]) ]) ]),
    learning_system(regression_tree, [min_samples_leaf(3)]),
    input_conversion(generate(in_experience(nav2_navigation_time_exp),
                              set_var(goal_pose), to(arg(goal)))),
    output_conversion(navigation_time)).
