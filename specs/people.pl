% Experiences anchored to the environment (paper, section 4.1.1): while someone is in the
% kitchen, navigations meanwhile, and navigations that a person walking by made uninteresting.

fluent(person_in_kitchen).      % true while a person is in the kitchen
fluent(person_in_path).         % true while a person is within a metre of the robot

% An environment automaton: active exactly as long as someone is in the kitchen; the robot's
% navigations meanwhile are its sub-episodes.
raw_experience(presence_exp,
    anonymous_automaton(
        [ environment(fluent(person_in_kitchen)),
          begin([ t = time, robot_pose = fluent(robot_pose) ]),
          end([ t = time, robot_pose = fluent(robot_pose) ]),
          subautomaton(navigation, routine_execution(go2pose), [ begin([ t = time ]), end([ t = time ]) ])
        ]),
    []).

abstract_experience(presence_abstract_exp,
    parent_experience(presence_exp),
    anonymous_automaton(
        [ end([ presence_time = var(t, end) - var(t, begin),
                navigations = count(navigation) ]) ]),
    [ experience_class(csv_experience, []) ]).

% Both anchorings combined: navigations throughout which someone was in the kitchen.
raw_experience(watched_navigation_exp,
    anonymous_automaton(
        [ rpl(while(routine_execution(go2pose), fluent(person_in_kitchen))),
          begin([ t = time ]), end([ t = time ]) ]),
    [ experience_handling([ (event(abort) ; event(fail)) -> discard ]) ]).

% A navigation during which a person came within a metre of the robot says little about how
% long navigating takes: such an episode is uninteresting and discarded.
raw_experience(undisturbed_navigation_exp,
    anonymous_automaton(
        [ rpl(routine_execution(go2pose)),
          begin([ t = time, start = fluent(robot_pose), goal = local(this, goal) ]),
          end([ t = time ]) ]),
    [ uninteresting(person_crossed, fluent(person_in_path)),
      experience_handling([ (event(abort) ; event(fail)) -> discard ]) ]).
