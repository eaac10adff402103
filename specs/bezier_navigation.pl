% Bezier curve parameters: the curve from the robot's pose to a goal that gets there fastest
% (Table 1, "parameters of Bezier curve"), the learned waypoint follower driving along it.
%
% The plan (roll_sim.learned_navigation): compare_curves(robot, goal, candidates) drives from
% where the robot stands to the goal along curves of several parameters, follow_bezier(robot,
% goal, a, b), going back to the start with go2pose after each. follow_bezier sets its local
% arrived to 1 when the base stopped within the tolerances of the goal, without touching
% anything, before its time limit, and to 0 otherwise; a and b are the distances of the
% curve's inner control points from the start and the goal, as fractions of the distance
% between them (roll_sim.bezier).
raw_experience(curve_trial_exp,
    anonymous_automaton(
        [ rpl(routine_execution(compare_curves)),
          begin([ start_pose = fluent(robot_pose),
                  goal_pose  = arg(this, goal) ]),
          end([]),
          subautomaton(curve, routine_execution(follow_bezier),
              [ begin([ timestep = time, start_pose = fluent(robot_pose),
                        a = arg(this, a), b = arg(this, b) ]),
                end([ timestep = time, arrived = local(this, arrived) ]) ])
        ]),
    [ experience_handling([ (event(abort) ; event(fail)) -> discard,
                            \+ ran(curve) -> discard ]) ]).

% Every curve driven, as Table 1 lists the experience: start and goal (as the features of
% Figure 8), the parameters, the duration and whether it arrived.
abstract_experience(curve_run_exp,
    parent_experience(curve_trial_exp, for_each(curve)),
    with_binding([ p1 = var(start_pose, curve, begin),
                   p2 = var(goal_pose, begin),
                   offset_angle = angle_towards_point(p1, p2) ],
        anonymous_automaton(
            [ begin([ dist      = euclid_distance(p1, p2),
                      start_phi = difference_radian(az(p1), offset_angle),
                      end_phi   = difference_radian(az(p2), offset_angle),
                      a = var(a, curve, begin),
                      b = var(b, curve, begin) ]),
              end([ duration = var(timestep, curve, end) - var(timestep, curve, begin),
                    arrived  = var(arrived, curve, end) ])
            ])),
    [ experience_class(database_experience, [database('curves.sqlite')]) ]).

% A row a trial: the situation and the parameters of its fastest curve that arrived (their
% mean, should two tie); a curve that did not arrive counts as taking 1e9 s, and when none
% arrived the parameters are NaN and the row is not learned from.
abstract_experience(curve_trial_abstract_exp,
    parent_experience(curve_trial_exp),
    with_binding([ p1 = var(start_pose, begin),
                   p2 = var(goal_pose, begin),
                   offset_angle = angle_towards_point(p1, p2),
                   fastest = minimum(curve, if(var(arrived, curve, end) =:= 1,
                                               var(timestep, curve, end) - var(timestep, curve, begin),
                                               1.0e9)),
                   ties = sum(curve, if(var(timestep, curve, end) - var(timestep, curve, begin) =:= fastest,
                                        1, 0)) ],
        anonymous_automaton(
            [ begin([ dist      = euclid_distance(p1, p2),
                      start_phi = difference_radian(az(p1), offset_angle),
                      end_phi   = difference_radian(az(p2), offset_angle) ]),
              end([ best_a = if(fastest < 1.0e9,
                                sum(curve, if(var(timestep, curve, end) - var(timestep, curve, begin) =:= fastest,
                                              var(a, curve, begin), 0)) / ties,
                                nan),
                    best_b = if(fastest < 1.0e9,
                                sum(curve, if(var(timestep, curve, end) - var(timestep, curve, begin) =:= fastest,
                                              var(b, curve, begin), 0)) / ties,
                                nan),
                    fastest_time = if(fastest < 1.0e9, fastest, nan) ])
            ])),
    [ experience_class(database_experience, [database('curve_trials.sqlite')]) ]).

% The parameterisation of follow_bezier: called with the goal, the robot's pose read from the
% fluent; the network's parameters kept within the bounds the trials drew them from.
learning_problem(function(parameterisation(follow_bezier)),
    use_experience(parent_experience(curve_trial_abstract_exp),
        anonymous_automaton(
            [ begin([ dist      = var(dist, begin),
                      start_phi = var(start_phi, begin),
                      end_phi   = var(end_phi, begin) ]),
              end([ best_a = var(best_a, end),
                    best_b = var(best_b, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(neural_network, [hidden_layer_sizes([8]), solver(lbfgs), alpha(1.0)]),
    input_conversion(generate(in_experience(curve_trial_exp), set_var(goal_pose), to(arg(goal)))),
    output_conversion([ a = min(max(best_a, 0.05), 0.8),
                        b = min(max(best_b, 0.05), 0.8) ])).
