% Which arm to pick and place with: the arm of the least predicted time (Table 1, arm_choice).
%
% The plan (roll_sim.arm_tasks): the routine pick_and_place(robot, entity, seen, arm,
% destination, places) runs with the robot standing where it grips from, `seen` the pose of
% the object as the robot sees it then; it picks the object up with `arm` (with the other arm
% if that one cannot reach it), drives to `destination` and puts it down. A grip that fails
% first costs the time it took: that is the price of the arm chosen.
%
% The object's pose is an argument rather than the local grip sets, so that a call of the
% model, before the arm is chosen, can give it.
raw_experience(pick_and_place_time_exp,
    anonymous_automaton(
        [ rpl(routine_execution(pick_and_place)),
          begin([ timestep = time, standing = fluent(robot_pose),
                  seen = arg(this, seen), arm = arg(this, arm), destination = arg(this, destination) ]),
          end([ timestep = time ]),
          subautomaton(grip, routine_execution(grip),
              [ begin([ timestep = time ]), end([ timestep = time ]) ])
        ]),
    [ experience_handling([ (event(abort) ; event(fail)) -> discard,
                            \+ ran(grip) -> discard ]) ]).

% The object seen from where the robot stands, how far it is carried, the arm as a number
% (problems take numeric inputs), and the two durations: of the first grip and of the whole pick-and-place.
abstract_experience(pick_and_place_time_abstract_exp,
    parent_experience(pick_and_place_time_exp),
    with_binding([ standing = var(standing, begin), seen = var(seen, begin),
                   towards_object = angle_towards_point(standing, seen) ],
        anonymous_automaton(
            [ begin([ object_distance = euclid_distance(standing, seen),
                      object_bearing = difference_radian(towards_object, az(standing)),
                      carried = euclid_distance(standing, var(destination, begin)),
                      right_arm = if(var(arm, begin) == "right", 1, 0) ]),
              end([ grasp_time = var(timestep, grip, end) - var(timestep, grip, begin),
                    pick_and_place_time = var(timestep, end) - var(timestep, begin) ])
            ])),
    [ experience_class(memory_experience, []) ]).

% The whole pick-and-place's duration, by arm.
learning_problem(function(model(pick_and_place, time)),
    use_experience(parent_experience(pick_and_place_time_abstract_exp),
        anonymous_automaton(
            [ begin([ object_distance = var(object_distance, begin),
                      object_bearing = var(object_bearing, begin),
                      carried = var(carried, begin),
                      right_arm = var(right_arm, begin) ]),
              end([ pick_and_place_time = var(pick_and_place_time, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(neural_network, [hidden_layer_sizes([16, 16]), solver(lbfgs), alpha(0.01)]),
    input_conversion(generate(in_experience(pick_and_place_time_exp),
                              [ set_var(standing)-to(arg(standing)), set_var(seen)-to(arg(seen)),
                                set_var(arm)-to(arg(arm)), set_var(destination)-to(arg(destination)) ])),
    output_conversion(pick_and_place_time)).

% The first grip's duration, by arm: how much of the difference the grasp makes.
learning_problem(function(model(pick_and_place, grasp)),
    use_experience(parent_experience(pick_and_place_time_abstract_exp),
        anonymous_automaton(
            [ begin([ object_distance = var(object_distance, begin),
                      object_bearing = var(object_bearing, begin),
                      right_arm = var(right_arm, begin) ]),
              end([ grasp_time = var(grasp_time, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(neural_network, [hidden_layer_sizes([16, 16]), solver(lbfgs), alpha(0.01)]),
    input_conversion(generate(in_experience(pick_and_place_time_exp),
                              [ set_var(standing)-to(arg(standing)), set_var(seen)-to(arg(seen)),
                                set_var(arm)-to(arg(arm)) ])),
    output_conversion(grasp_time)).

% The arm: the one for which the time model predicts the shorter pick-and-place.
decision_function(function(decision(pick_and_place, arm, [left, right])),
                  minimise(model(pick_and_place, time))).
