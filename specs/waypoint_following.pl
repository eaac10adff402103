% Following waypoints: the velocity command that brings the base from its pose to a near
% waypoint, learned from the base driven with varied commands (paper, section 5.3 and
% Figure 8; Table 1, "following waypoints").
%
% The plan (roll_sim.learned_navigation): the routine drive_command(robot, rot, trans) gives
% the base the rotational and translational velocity rot (rad/s) and trans (m/s), sets its
% local start_pose to where the base stood, and after the command period (0.5 s) calls
% command_outcome(robot): at the begin of that routine the base is where the command brought
% it. A drive_command that touches furniture or a wall fails before command_outcome runs.
%
% Each run of command_outcome is an episode: the pose before the command (the local of its
% parent), the pose after it (the robot's pose now), and the command.
raw_experience(waypoint_exp,
    anonymous_automaton(
        [ rpl(routine_execution(command_outcome)),
          begin([ start_pose = local(parent(this), start_pose),
                  next_pose  = fluent(robot_pose),
                  rot        = arg(parent(this), rot),
                  trans      = arg(parent(this), trans) ]),
          end([])
        ]),
    [ experience_handling([ (event(abort) ; event(fail)) -> discard ]) ]).

% Figure 8: the poses <x0, y0, phi0, x1, y1, phi1> become <distance, phi'0, phi'1>, the
% distance between the positions and both headings relative to the line from the first to
% the second: the same for every shift and rotation of the pair in the plane.
abstract_experience(waypoint_abstract_exp,
    parent_experience(waypoint_exp),
    with_binding([ p0 = var(start_pose, begin),
                   p1 = var(next_pose, begin),
                   offset_angle = angle_towards_point(p0, p1) ],
        anonymous_automaton(
            [ begin([ distance  = euclid_distance(p0, p1),
                      start_phi = difference_radian(az(p0), offset_angle),
                      end_phi   = difference_radian(az(p1), offset_angle) ]),
              end([ rot   = var(rot, begin),
                    trans = var(trans, begin) ])
            ])),
    [ experience_class(database_experience, [database('waypoints.sqlite')]) ]).

% The control routine of follow_waypoint: called every tick with the robot's pose and the
% waypoint, whose features the abstraction above computes (the waypoint stands for the pose
% the command led to); the network's command <rot, trans>, kept within the ranges the base
% was driven with (-1.5 to 1.5 rad/s, -0.3 to 1 m/s), is turned into the speeds of the left
% and the right wheels (rad/s) by the output conversion: the skid-steer drive of
% roll_sim.world, wheel radius 0.17775 m, half track 0.5 * 0.5708 m times the slip
% multiplier 1.6.
learning_problem(function(control(follow_waypoint)),
    use_experience(parent_experience(waypoint_abstract_exp),
        anonymous_automaton(
            [ begin([ distance  = var(distance, begin),
                      start_phi = var(start_phi, begin),
                      end_phi   = var(end_phi, begin) ]),
              end([ rot   = var(rot, end),
                    trans = var(trans, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(neural_network, [hidden_layer_sizes([24, 24]), solver(lbfgs), alpha(0.01)]),
    input_conversion(generate(in_experience(waypoint_exp),
                              [ set_var(start_pose)-to(arg(pose)),
                                set_var(next_pose)-to(arg(waypoint)) ])),
    output_conversion([ left_wheel  = (min(max(trans, -0.3), 1.0) - min(max(rot, -1.5), 1.5) * 0.45664) / 0.17775,
                        right_wheel = (min(max(trans, -0.3), 1.0) + min(max(rot, -1.5), 1.5) * 0.45664) / 0.17775 ])).
