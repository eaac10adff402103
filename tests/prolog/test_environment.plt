:- module(test_environment, []).
:- use_module(library(plunit)).
:- prolog_load_context(directory, Dir),
   forall(member(M, [environment, events, invariant, intervals]),
          ( atomic_list_concat([Dir, '/../../prolog/', M], Path), use_module(Path) )).

%   A kitchen where a person comes and goes and the robot speeds up and slows down.
kitchen_log :-
    clear_run(env),
    ingest_batch(env, [ -("fluent", 1.0, "person_in_kitchen", @(false)),
                        -("fluent", 2.0, "speed", 0.2),
                        -("fluent", 3.0, "person_in_kitchen", @(true)),
                        -("fluent", 4.0, "speed", 0.8),
                        -("fluent", 5.0, "person_in_kitchen", @(true)),
                        -("fluent", 7.5, "person_in_kitchen", @(false)),
                        -("fluent", 9.0, "speed", 0.6),
                        -("fluent", 10.0, "speed", 0.1),
                        -("fluent", 12.0, "person_in_kitchen", @(true)) ]).

:- begin_tests(invariants, [setup(kitchen_log), cleanup(clear_run(env))]).

test(boolean_fluent, Is == [3.0-7.5, 12.0-inf]) :-
    invariant_intervals(env, fluent(person_in_kitchen), Is).

test(repeated_true_value_is_one_interval, Is == [3.0-7.5, 12.0-inf]) :-
    invariant_intervals(env, fluent(person_in_kitchen) == true, Is).

test(comparison, Is == [4.0-10.0]) :-
    invariant_intervals(env, fluent(speed) > 0.5, Is).

test(conjunction, Is == [4.0-7.5]) :-
    invariant_intervals(env, (fluent(person_in_kitchen), fluent(speed) > 0.5), Is).

test(disjunction, Is == [3.0-10.0, 12.0-inf]) :-
    invariant_intervals(env, (fluent(person_in_kitchen) ; fluent(speed) > 0.5), Is).

test(negation_includes_the_unknown_start, Is == [0-3.0, 7.5-12.0]) :-
    invariant_intervals(env, \+ fluent(person_in_kitchen), Is).

test(unknown_fluent_never_holds, Is == []) :-
    invariant_intervals(env, fluent(door_open), Is).

test(fluents_of_an_invariant, Fs == [person_in_kitchen, speed]) :-
    invariant_fluents((fluent(person_in_kitchen), \+ fluent(speed) > 1 ; fluent(person_in_kitchen)), Fs).

:- end_tests(invariants).

:- begin_tests(interval_algebra).

test(union_merges_touching_and_overlapping, Is == [0-5, 6-inf]) :-
    interval_union([0-2, 6-8], [2-5, 7-inf], Is).

test(intersection_drops_single_instants, Is == [3-4]) :-
    interval_intersection([0-2, 3-6], [2-4], Is).

test(complement_of_empty, Is == [0-inf]) :-
    interval_complement([], Is).

test(complement_round_trip, Is == [1-2, 5-inf]) :-
    interval_complement([1-2, 5-inf], C),
    interval_complement(C, Is).

:- end_tests(interval_algebra).

:- begin_tests(invariant_checks).

test(good) :-
    valid_invariant((fluent(a), \+ fluent(b) >= 2)).

test(bad_operator, fail) :-
    valid_invariant(fluent(a) @< 2).

test(unbound_value, fail) :-
    valid_invariant(fluent(a) == _).

:- end_tests(invariant_checks).

:- prolog_load_context(directory, Dir),
   forall(member(M, [automata, spec]),
          ( atomic_list_concat([Dir, '/../../prolog/', M], Path), use_module(Path) )).

fixture(Name, Path) :-
    module_property(test_environment, file(F)),
    file_directory_name(F, Dir),
    atomic_list_concat([Dir, '/fixtures/', Name], Path).

%   A person enters at 2 and leaves at 9; navigations at 1-3, 4-6 and 8-10; the person comes
%   back at 12 and is still there when the log ends.
watched_log :-
    clear_run(watch),
    fixture('environment_specs.pl', Spec),
    load_spec_file(Spec, ok(_)),
    ingest_batch(watch, [ -("fluent", 0.0, "robot_pose", -("pose", 0.0, 0.0, 0.0)),
                          -("fluent", 0.0, "person_in_kitchen", @(false)),
                          -("task_begin", 1.0, 1, @(none), "routine", "go2pose", []),
                          -("fluent", 2.0, "person_in_kitchen", @(true)),
                          -("task_end", 3.0, 1, "succeeded"),
                          -("fluent", 3.5, "robot_pose", -("pose", 1.0, 0.0, 0.0)),
                          -("task_begin", 4.0, 2, @(none), "routine", "go2pose", []),
                          -("task_end", 6.0, 2, "succeeded") ]),
    ingest_batch(watch, [ -("task_begin", 8.0, 3, @(none), "routine", "go2pose", []),
                          -("fluent", 9.0, "person_in_kitchen", @(false)),
                          -("task_end", 10.0, 3, "succeeded"),
                          -("fluent", 12.0, "person_in_kitchen", @(true)) ]).

:- begin_tests(environment_anchors, [setup(watched_log), cleanup(clear_run(watch))]).

test(an_episode_is_a_maximal_interval_with_its_data,
     [ Id-B-E-Data == 'interval@2.0'-2.0-9.0-[ data(begin, t, 2.0), data(begin, pose, pose(0.0, 0.0, 0.0)),
                                             data(end, t, 9.0),
                                             sub(nav, 2, 4.0, 6.0, succeeded, [data(begin, t, 4.0)]) ] ]) :-
    findall(X, roll_automata:episode(watch, presence_exp, X), [episode(Id, B, E, _, keep, Data)]).

test(tasks_wholly_inside_the_interval_are_its_sub_episodes, Ids == [2]) :-   % 3 outlasts it
    once(roll_automata:episode(watch, presence_exp, episode(_, _, _, _, _, Data))),
    findall(Id, member(sub(nav, Id, _, _, _, _), Data), Ids).

test(while_takes_the_tasks_throughout_which_the_invariant_held, Ids == [2]) :-
    findall(Id, roll_automata:episode(watch, watched_nav_exp, episode(Id, _, _, _, _, _)), Ids).

test(online_the_interval_is_reported_once_the_log_has_passed_its_end,
     [Batches == [[], [], ['interval@2.0'], []]]) :-
    clear_run(watch2),
    ingest_batch(watch2, [ -("fluent", 0.0, "person_in_kitchen", @(false)),
                           -("fluent", 2.0, "person_in_kitchen", @(true)) ]),
    roll_automata:new_episodes(watch2, presence_exp, First),
    % the interval closes at 9.0, but more events at 9.0 may follow in the next batch
    ingest_batch(watch2, [ -("fluent", 9.0, "person_in_kitchen", @(false)) ]),
    roll_automata:new_episodes(watch2, presence_exp, Second),
    ingest_batch(watch2, [ -("fluent", 9.5, "robot_pose", -("pose", 0.0, 0.0, 0.0)) ]),
    roll_automata:new_episodes(watch2, presence_exp, Third),
    ingest_batch(watch2, [ -("fluent", 10.0, "robot_pose", -("pose", 1.0, 0.0, 0.0)) ]),
    roll_automata:new_episodes(watch2, presence_exp, Fourth),
    maplist([Es, Ids]>>findall(I, member(episode(I, _, _, _, _, _), Es), Ids),
            [First, Second, Third, Fourth], Batches),
    clear_run(watch2).

%   Two experiences on the same invariant: each finds every interval, live as afterwards.
test(two_experiences_on_one_invariant_both_find_its_intervals,
     [ Live-Later == [['interval@2.0'], ['interval@2.0']]-[['interval@2.0'], ['interval@2.0']] ]) :-
    clear_run(twice),
    ingest_batch(twice, [ -("fluent", 0.0, "person_in_kitchen", @(false)),
                          -("fluent", 2.0, "person_in_kitchen", @(true)),
                          -("fluent", 9.0, "person_in_kitchen", @(false)),
                          -("fluent", 9.5, "robot_pose", -("pose", 0.0, 0.0, 0.0)) ]),
    maplist([Exp, Ids]>>( roll_automata:new_episodes(twice, Exp, Es),
                          findall(I, member(episode(I, _, _, _, _, _), Es), Ids) ),
            [presence_exp, presence_again_exp], Live),
    maplist([Exp, Ids]>>findall(I, roll_automata:episode(twice, Exp, episode(I, _, _, _, _, _)), Ids),
            [presence_exp, presence_again_exp], Later),
    clear_run(twice).

%   A task over [0, 2) and a fluent that turns true at 2.0: the invariant's interval [2, inf)
%   does not meet the task's span, for uninteresting/2 as for the interval code.
test(an_invariant_that_begins_as_the_episode_ends_did_not_hold_during_it,
     [ Reaction-Intervals == keep-[2.0-inf] ]) :-
    clear_run(late),
    ingest_batch(late, [ -("fluent", 0.0, "person_in_kitchen", @(false)),
                         -("task_begin", 0.0, 1, @(none), "routine", "go2pose", []),
                         -("fluent", 2.0, "person_in_kitchen", @(true)),
                         -("task_end", 2.0, 1, "succeeded"),
                         -("fluent", 3.0, "robot_pose", -("pose", 0.0, 0.0, 0.0)) ]),
    roll_automata:episode(late, unwatched_nav_exp, episode(1, _, _, _, Reaction, _)),
    invariant_intervals(late, fluent(person_in_kitchen), Intervals),
    clear_run(late).

test(an_invariant_that_held_inside_the_episode_discards_it, [ Why == uninteresting(watched, fluent(person_in_kitchen)) ]) :-
    clear_run(early),
    ingest_batch(early, [ -("fluent", 0.0, "person_in_kitchen", @(false)),
                          -("task_begin", 0.0, 1, @(none), "routine", "go2pose", []),
                          -("fluent", 1.999, "person_in_kitchen", @(true)),
                          -("task_end", 2.0, 1, "succeeded"),
                          -("fluent", 3.0, "robot_pose", -("pose", 0.0, 0.0, 0.0)) ]),
    roll_automata:episode_reaction(early, unwatched_nav_exp, 1, discard, Why),
    clear_run(early).

:- end_tests(environment_anchors).

:- begin_tests(environment_spec_checks).

test(undeclared_fluent_is_refused_with_line_and_the_declared_ones, Line == 4) :-
    fixture('undeclared_fluent.pl', Spec),
    load_spec_file(Spec, errors([error(_, Line, Message)])),
    sub_string(Message, 0, _, _, "the invariant uses fluent person_in_kitchn, which no spec declares: declare it with fluent(person_in_kitchn). or write one of the declared fluents: "),
    once(sub_string(Message, _, _, _, "person_in_kitchen")).

:- end_tests(environment_spec_checks).
