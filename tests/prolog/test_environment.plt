:- module(test_environment, []).
:- use_module(library(plunit)).
:- prolog_load_context(directory, Dir),
   atom_concat(Dir, '/../../prolog/environment', Environment),
   atom_concat(Dir, '/../../prolog/events', Events),
   use_module(Environment),
   use_module(Events).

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

test(good, P == ok) :-
    valid_invariant((fluent(a), \+ fluent(b) >= 2), P).

test(bad_operator, true(sub_string(P, _, _, _, "write fluent(Name)"))) :-
    valid_invariant(fluent(a) =:= 2, P).

:- end_tests(invariant_checks).
