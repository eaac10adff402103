% Tests of how prolog/abstraction.pl treats a missing data point inside conditions and
% aggregates: an output that needs it is left out of the row, whatever the condition's
% connectives (\+ of a missing comparison is no truth either), and an output that does not
% need it (a disjunction true by its first half, a conjunction false by its first half) is
% computed. Run with
%   .venv/bin/swipl -g run_tests -t halt tests/prolog/test_missing_data.plt

:- use_module('../../prolog/abstraction').
:- use_module('../../prolog/spec').

load(Relative) :-
    prolog_load_context(directory, Dir),
    directory_file_path(Dir, Relative, File),
    load_spec_file(File, Result),
    (   Result = ok(_) -> true ; throw(spec_not_loaded(File, Result)) ).

:- load('fixtures/missing_data_specs.pl').
:- load('../../specs/navigation_time.pl').

step(T0, T1, Left, sub(step, 7, T0, T1, succeeded, Data)) :-
    (   Left == none
    ->  Data = [data(begin, t, T0), data(end, t, T1)]
    ;   Data = [data(begin, t, T0), data(begin, left, Left), data(end, t, T1)]
    ).

names(Data, Names) :- findall(N, member(data(_, N, _), Data), Names).

:- begin_tests(missing_data).

test(every_value_there, Data == [ data(begin, negated, 0), data(begin, either, 1),
                                  data(begin, neither, 1), data(begin, both, 0),
                                  data(begin, copied, 1.0), data(end, steps, 1),
                                  data(end, first_left, 4.0), data(end, left_sum, 4.0),
                                  data(end, t_sum, 1.0) ]) :-
    step(2.0, 3.0, 4.0, Step),
    abstract_data(missing_conditions_exp,
                  [data(begin, t, 1.0), data(begin, left, 5.0), data(end, t, 9.0), Step], [], Data).
test(missing_in_conditions, Names == [either, both, copied, steps, first_left, left_sum, t_sum]) :-
    step(2.0, 3.0, 4.0, Step),
    abstract_data(missing_conditions_exp, [data(begin, t, 1.0), data(end, t, 9.0), Step], [], Data),
    names(Data, Names).
test(missing_in_a_run_leaves_the_aggregate_out, Names == [copied, steps, t_sum]) :-
    step(2.0, 3.0, 4.0, Step1),
    step(4.0, 6.0, none, Step2),
    abstract_data(missing_conditions_exp,
                  [data(begin, t, -1.0), data(end, t, 9.0), Step2, Step1], [], Data0),
    names(Data0, Names0),
    subtract(Names0, [negated, either, neither, both], Names).
test(no_run_counts_and_sums_nothing, Data == [ data(end, steps, 0), data(end, left_sum, 0),
                                               data(end, t_sum, 0) ]) :-
    abstract_data(missing_conditions_exp, [data(end, t, 9.0)], [], Data).
test(model_input_names_the_missing_point,
     error(existence_error(data, var(goal_pose, begin)))) :-
    model_input(go2pose_time_model, [start_pose-pose(0, 0, 0)], _).
test(expression_value_fails_on_a_missing_point, fail) :-
    expression_value(var(left, begin) + 1, missing_nav_exp, [data(begin, t, 1.0)], _).

:- end_tests(missing_data).
