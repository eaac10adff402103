% Ten raw experiences over the day of bench/robot_log.py, each using other parts of the
% language, for the benchmarks of recognition. Each raw experience has one abstract
% experience, NAME_row, that copies what its episodes recorded (the data points, the during
% series, the sub-episodes through aggregates), so that roll's stored rows can be checked
% against bench/extractor.py, which finds the same episodes in plain Python. The rows are
% stored on disk, in one SQLite file of the output folder (a table each), so that the memory
% the benchmarks measure is the engine's, not that of the rows it found. The
% data that experience handling adds cannot be named in an abstract experience (the spec
% checker refuses it), so bench_offline.py also compares the raw episodes themselves.

fluent(person_in_kitchen).
fluent(battery).

% 1. Navigations: a routine anchor, begin and end data from every kind of source. The
% distance left is set after the first control step: at the begin it has no value yet.
raw_experience(bench_navigation_exp,
    anonymous_automaton(
        [ rpl(routine_execution(go2pose)),
          begin([ t = time, start = fluent(robot_pose), goal = arg(this, goal),
                  left = local(this, distance_left) ]),
          end([ t = time, pose = fluent(robot_pose), left = local(this, distance_left),
                outcome = status ]) ]),
    [ experience_handling([ (event(abort) ; event(fail)) -> discard ]) ]).

abstract_experience(bench_navigation_row,
    parent_experience(bench_navigation_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), start = var(start, begin), goal = var(goal, begin),
                  left0 = var(left, begin) ]),
          end([ t1 = var(t, end), pose = var(pose, end), left1 = var(left, end),
                outcome = var(outcome, end) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 2. Grips of a pick_up: child navigation, an argument of the parent task, series of a local
% and of the status; a slipped grip is kept and marked.
raw_experience(bench_grip_exp,
    anonymous_automaton(
        [ rpl(child(routine_execution(pick_up), grip)),
          begin([ t = time, entity = arg(this, entity), arm = arg(parent(this), arm),
                  robot = fluent(robot_pose) ]),
          end([ t = time, object = local(this, object_pose), outcome = status ]),
          during([ seen = on_change(local(this, object_pose)), state = on_change(status) ]) ]),
    [ experience_handling([ event(fail('GripFailure')) -> keep([ add(failed = 1) ]),
                            event(abort) -> discard ]) ]).

abstract_experience(bench_grip_row,
    parent_experience(bench_grip_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), entity = var(entity, begin), arm = var(arm, begin),
                  robot = var(robot, begin) ]),
          end([ t1 = var(t, end), object = var(object, end), outcome = var(outcome, end),
                seen = var(seen, during), state = var(state, during) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 3. Fetching: a goal anchor, a hierarchical automaton two levels deep, an order of its
% sub-automata; aborted fetches and fetches without a grip are discarded, failed ones kept
% with the number of grips added.
raw_experience(bench_fetch_exp,
    anonymous_automaton(
        [ rpl(goal_achievement(entity_at_place)),
          begin([ t = time, entity = arg(this, entity), arm = arg(this, arm) ]),
          end([ t = time, outcome = status ]),
          subautomaton(pick_up, routine_execution(pick_up),
              [ begin([ t = time ]), end([ t = time, outcome = status ]),
                subautomaton(grip, routine_execution(grip),
                    [ begin([ t = time ]), end([ t = time, outcome = status ]) ]) ]),
          subautomaton(put_down, named(put_down),
              [ begin([ t = time, pose = fluent(robot_pose) ]), end([ t = time ]),
                subautomaton(drop, named(drop), [ end([ t = time ]) ]) ]),
          order([pick_up, put_down]) ]),
    [ experience_handling([ event(abort) -> discard,
                            \+ ran(grip) -> discard,
                            event(fail) -> keep([ add(failed = 1), add(grips = count(grip)) ]) ]) ]).

abstract_experience(bench_fetch_row,
    parent_experience(bench_fetch_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), entity = var(entity, begin), arm = var(arm, begin) ]),
          end([ t1 = var(t, end), outcome = var(outcome, end),
                pick_ups = count(pick_up), grip_runs = count(grip),
                first_grip = var(t, grip, begin), last_grip_outcome = last(grip, var(outcome, grip, end)),
                grip_time = sum(grip, var(t, grip, end) - var(t, grip, begin)),
                put_down_pose = var(pose, put_down, begin), drop_end = var(t, drop, end),
                drops = count(drop) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 4. Rounds: a tagged anchor, a sampled series of the pose and a series of changes of a
% boolean fluent, navigations as sub-episodes; a failed round is kept, marked.
raw_experience(bench_round_exp,
    anonymous_automaton(
        [ rpl(tagged(round)),
          begin([ t = time, battery = fluent(battery) ]),
          end([ t = time, battery = fluent(battery), outcome = status ]),
          during([ path = every(2.0, fluent(robot_pose)), people = on_change(fluent(person_in_kitchen)) ]),
          subautomaton(navigation, routine_execution(go2pose),
              [ begin([ t = time, goal = arg(this, goal) ]), end([ t = time, outcome = status ]) ]) ]),
    [ experience_handling([ event(abort) -> discard,
                            event(fail) -> keep([ add(completed = 0), add(span = var(t, end) - var(t, begin)) ]) ]) ]).

abstract_experience(bench_round_row,
    parent_experience(bench_round_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), battery0 = var(battery, begin) ]),
          end([ t1 = var(t, end), battery1 = var(battery, end), outcome = var(outcome, end),
                path = var(path, during), people = var(people, during),
                navigations = count(navigation),
                last_goal = last(navigation, var(goal, navigation, begin)),
                navigation_time = sum(navigation, var(t, navigation, end) - var(t, navigation, begin)) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 5. Someone in the kitchen: an environment anchor over a declared boolean fluent; the
% navigations wholly within are its sub-episodes.
raw_experience(bench_presence_exp,
    anonymous_automaton(
        [ environment(fluent(person_in_kitchen)),
          begin([ t = time, pose = fluent(robot_pose), battery = fluent(battery) ]),
          end([ t = time, pose = fluent(robot_pose) ]),
          subautomaton(navigation, routine_execution(go2pose),
              [ begin([ t = time ]), end([ t = time, outcome = status ]) ]) ]),
    []).

abstract_experience(bench_presence_row,
    parent_experience(bench_presence_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), pose0 = var(pose, begin), battery = var(battery, begin) ]),
          end([ t1 = var(t, end), pose1 = var(pose, end), navigations = count(navigation),
                first_navigation = var(t, navigation, begin),
                longest_navigation = maximum(navigation, var(t, navigation, end) - var(t, navigation, begin)) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 6. Low battery with nobody around: an environment anchor over a comparison and a negation;
% before its first change a fluent is unknown, and \+ holds on it.
raw_experience(bench_low_battery_exp,
    anonymous_automaton(
        [ environment((fluent(battery) < 40, \+ fluent(person_in_kitchen))),
          begin([ t = time, battery = fluent(battery) ]),
          end([ t = time, battery = fluent(battery) ]),
          during([ level = on_change(fluent(battery)) ]),
          subautomaton(grip, routine_execution(grip), [ end([ t = time, outcome = status ]) ]) ]),
    []).

abstract_experience(bench_low_battery_row,
    parent_experience(bench_low_battery_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), battery0 = var(battery, begin) ]),
          end([ t1 = var(t, end), battery1 = var(battery, end), level = var(level, during),
                grips = count(grip), last_grip = last(grip, var(t, grip, end)) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 7. Watched navigations: a while anchor, the navigations throughout which someone was in
% the kitchen; the goal read as a local, which is the argument until the routine sets it.
raw_experience(bench_watched_navigation_exp,
    anonymous_automaton(
        [ rpl(while(routine_execution(go2pose), fluent(person_in_kitchen))),
          begin([ t = time, goal = local(this, goal) ]),
          end([ t = time, outcome = status ]) ]),
    [ experience_handling([ event(fail) -> discard ]) ]).

abstract_experience(bench_watched_navigation_row,
    parent_experience(bench_watched_navigation_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), goal = var(goal, begin) ]),
          end([ t1 = var(t, end), outcome = var(outcome, end) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 8. Undisturbed navigations: uninteresting when someone was in the kitchen at any time of
% it, unless a rule decides first: a disturbed failure is kept, marked.
raw_experience(bench_undisturbed_navigation_exp,
    anonymous_automaton(
        [ rpl(routine_execution(go2pose)),
          begin([ t = time, start = fluent(robot_pose) ]),
          end([ t = time ]),
          during([ progress = on_change(local(this, distance_left)) ]) ]),
    [ uninteresting(person_around, fluent(person_in_kitchen)),
      experience_handling([ (uninteresting(person_around), event(fail)) -> keep([ add(disturbed = 1) ]),
                            (event(abort) ; event(fail)) -> discard ]) ]).

abstract_experience(bench_undisturbed_navigation_row,
    parent_experience(bench_undisturbed_navigation_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), start = var(start, begin) ]),
          end([ t1 = var(t, end), progress = var(progress, during) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 9. Drops in a fetch: descendant navigation, a local and the status of another task (the
% put_down around the drop), the status sampled; a drop whose holder is unknown is marked.
raw_experience(bench_drop_exp,
    anonymous_automaton(
        [ rpl(descendant(goal_achievement(entity_at_place), drop)),
          begin([ t = time, arm = arg(this, arm), entity = arg(parent(this), entity),
                  holder = local(parent(this), held) ]),
          end([ t = time, outcome = status, put_down = status(parent(this)) ]),
          during([ sampled = every(0.5, status) ]) ]),
    [ experience_handling([ missing(var(holder, begin)) -> keep([ add(unknown_holder = 1) ]) ]) ]).

abstract_experience(bench_drop_row,
    parent_experience(bench_drop_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), arm = var(arm, begin), entity = var(entity, begin),
                  holder = var(holder, begin) ]),
          end([ t1 = var(t, end), outcome = var(outcome, end), put_down = var(put_down, end),
                sampled = var(sampled, during) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).

% 10. The first step of every round: subtask navigation, the status of the round as a series
% of changes and at the end, the pose sampled every second.
raw_experience(bench_first_step_exp,
    anonymous_automaton(
        [ rpl(subtask(tagged(round), 1)),
          begin([ t = time, goal = arg(this, goal), battery = fluent(battery) ]),
          end([ t = time, outcome = status, round = status(parent(this)) ]),
          during([ round_state = on_change(status(parent(this))), pose = every(1.0, fluent(robot_pose)) ]) ]),
    [ experience_handling([ event(abort) -> discard,
                            event(fail('NavigationFailure')) -> keep([ add(blocked = 1) ]) ]) ]).

abstract_experience(bench_first_step_row,
    parent_experience(bench_first_step_exp),
    anonymous_automaton(
        [ begin([ t0 = var(t, begin), goal = var(goal, begin), battery = var(battery, begin) ]),
          end([ t1 = var(t, end), outcome = var(outcome, end), round = var(round, end),
                round_state = var(round_state, during),
                pose = var(pose, during) ]) ]),
    [ experience_class(database_experience, [database('bench_rows.sqlite')]) ]).
