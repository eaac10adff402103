% Tests of prolog/expression.pl, the one grammar of abstraction expressions. Run with
%   .deps/bin/swipl --on-error=status --on-warning=status -g run_tests -t halt tests/prolog/test_expression.plt

:- use_module('../../prolog/expression').

:- multifile roll_abstraction:user_function/1, roll_abstraction:user_call/1.
roll_abstraction:user_function(halve/1).
roll_abstraction:user_call(halve(X, Y)) :- Y is X / 2.

close_to(X, Y) :- abs(X - Y) < 1.0e-9.

:- begin_tests(forms).

test(number, F == number(2.5)) :- expression_form(2.5, F).
test(symbol, F == symbol("left")) :- expression_form("left", F).
test(name, F == name(p1)) :- expression_form(p1, F).
test(data, F == data(t, begin)) :- expression_form(var(t, begin), F).
test(sub_data, F == sub_data(t, [pick_up, grip], end)) :- expression_form(var(t, [pick_up, grip], end), F).
test(aggregate, F == call(mean(sub_automaton, expression), aggregate)) :-
    expression_form(mean(grip, var(t, grip, end)), F).
test(aggregate_shorthand, F == call(first(sub_data), aggregate)) :-
    expression_form(first(var(t, grip, end)), F).
test(nth, F == call(nth(position, sub_automaton, expression), aggregate)) :-
    expression_form(nth(2, grip, 1), F).
test(if, F == call(if(condition, then, else), control)) :-
    expression_form(if(a > 1, 1, 0), F).
test(geometry, F == call(euclid_distance(pose, pose), geometry)) :-
    expression_form(euclid_distance(p1, p2), F).
test(series, F == call(series_turn(series), series)) :-
    expression_form(series_turn(var(path, during)), F).
test(user_function, F == call(halve(expression), user)) :-
    expression_form(halve(3), F).
test(arithmetic, F == call(atan2(number, number), arithmetic)) :-
    expression_form(atan2(1, 2), F).
test(comparison_has_no_value, F == comparison(>)) :-
    expression_form(a > 1, F).
test(unknown, F == unknown(norm/1)) :-
    expression_form(norm(p), F).
test(list_is_unknown, F == unknown('[|]'/2)) :-
    expression_form([1, 2], F).
test(variable, F == other) :-
    expression_form(_, F).
test(conditions, Fs == [and(a > 1, b), or(a, b), not(a), comparison(==, a, "x"), other]) :-
    maplist(condition_form, [(a > 1, b), (a ; b), \+ a, a == "x", foo(a)], Fs).
test(templates_of_a_name, Ts == [nth(position, sub_data), nth(position, sub_automaton, expression)]) :-
    function_templates(nth, Ts).
test(templates_of_arithmetic, Ts == [atan(number), atan(number, number)]) :-
    function_templates(atan, Ts).
test(no_templates, Ts == []) :-
    function_templates(norm, Ts).
test(every_kind_is_checked) :-
    forall(( expression_signature(T, _), arg(_, T, Kind) ),
           assertion(argument_check(Kind, _))).

:- end_tests(forms).

:- begin_tests(compiling).

sub_path(grip, [pick_up, grip]).

test(aggregate, P == aggregate(mean, path([pick_up, grip], grip),
                               function(-, [ sub_data(t, path([pick_up, grip], grip), end, var(t, grip, end)),
                                             sub_data(t, path([pick_up, grip], grip), begin, var(t, grip, begin)) ]),
                               mean(grip, var(t, grip, end) - var(t, grip, begin)))) :-
    compile_expression(mean(grip, var(t, grip, end) - var(t, grip, begin)), sub_path, P).
test(shorthand_body_is_the_var, P == aggregate(nth(2), path([pick_up, grip], grip),
                                               sub_data(t, path([pick_up, grip], grip), begin, var(t, grip, begin)),
                                               nth(2, var(t, grip, begin)))) :-
    compile_expression(nth(2, var(t, grip, begin)), sub_path, P).
test(unknown_sub_automaton_stays_unresolved, P == count(unresolved(nope), count(nope))) :-
    compile_expression(count(nope), sub_path, P).
test(if_and_symbols, P == if(and(compare(==, data(arm, begin), value(left)), not(compare(>, name(r), value(10)))),
                             value(1), value(0))) :-
    compile_expression(if((var(arm, begin) == "left", \+ r > 10), 1, 0), sub_path, P).
test(functions, P == function(halve, [function(euclid_distance, [name(p1), name(p2)])])) :-
    compile_expression(halve(euclid_distance(p1, p2)), sub_path, P).
test(invalid, P == invalid([])) :-
    compile_expression([], sub_path, P).

:- end_tests(compiling).

:- begin_tests(functions).

test(euclid_distance, D =:= 5.0) :-
    function_value(euclid_distance, [pose(0, 0, 0), pose(3, 4, 1)], D).
test(angle_towards_point, true(close_to(A, atan2(4, 3)))) :-
    function_value(angle_towards_point, [pose(0, 0, 0), pose(3, 4, 0)], A).
test(difference_radian_wraps, true(close_to(D, 0.5))) :-
    A is 0.5 + 6 * pi,
    function_value(difference_radian, [A, 0], D).
test(difference_radian_half_turn, true(close_to(D, pi))) :-
    function_value(difference_radian, [-3.141592653589793, 0], D).
test(coordinates, [X, Y, Z] == [1, 2, 3]) :-
    maplist([F, V]>>function_value(F, [pose(1, 2, 3)], V), [x, y, az], [X, Y, Z]).
test(not_a_pose, error(type_error(pose, here))) :-
    function_value(x, [here], _).
test(series, Vs == [3, 1.0, 3.0, 2.0, 1.0, 3.0, 1.0]) :-
    S = [0-1.0, 0.5-2.0, 1.0-3.0],
    maplist([F, V]>>function_value(F, [S], V),
            [series_length, series_first, series_last, series_mean, series_min, series_max, duration],
            Vs).
test(path_length, D =:= 7.0) :-
    function_value(series_path_length, [[0-pose(0, 0, 0), 1-pose(3, 4, 0), 2-pose(3, 6, 0)]], D).
test(turn, true(close_to(D, 2.0))) :-
    function_value(series_turn, [[0-pose(0, 0, 0), 1-pose(0, 0, 1.5), 2-pose(0, 0, 1.0)]], D).
test(not_a_series, error(type_error(series, []))) :-
    function_value(series_mean, [[]], _).
test(user_function, V =:= 1.5) :-
    function_value(halve, [3], V).
test(arithmetic, V =:= 3) :-
    function_value(max, [1, 3], V).
test(statistics, Vs == [6, 2, 1, 3]) :-
    maplist([S, V]>>statistic(S, [1, 2, 3], V), [sum, mean, minimum, maximum], Vs).
test(statistics_of_nothing, Vs == [sum-0]) :-
    findall(S-V, ( member(S, [sum, mean, minimum, maximum]), statistic(S, [], V) ), Vs).
test(compare_terms) :-
    compare_values(==, left, left),
    \+ compare_values(\==, left, left),
    compare_values(=:=, 1, 1.0).
test(compare_numbers_only, error(type_error(evaluable, left/0))) :-
    compare_values(<, left, 1).
test(constants, [P, E] == [3.141592653589793, 2.718281828459045]) :-
    constant_value(pi, P),
    constant_value(e, E).

:- end_tests(functions).
