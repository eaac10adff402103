:- module(roll_expression,
          [ expression_form/2,          % +Expr, -Form
            condition_form/2,           % +Condition, -Form
            expression_signature/2,     % ?Template, ?Group
            function_templates/2,       % +Name, -Templates
            argument_check/2,           % ?Kind, ?Check
            data_phase/1,               % ?Phase
            constant_value/2,           % +Name, -Value
            compile_expression/3,       % +Expr, :SubPath, -Program
            function_value/3,           % +Name, +Values, -Value
            statistic/3,                % +Statistic, +Numbers, -Value
            compare_values/3            % +Op, +A, +B
          ]).
:- autoload(library(error), [type_error/2, domain_error/2, must_be/2]).
:- autoload(library(apply), [maplist/2, maplist/3]).
:- autoload(library(lists), [append/3, last/2, member/2, sum_list/2, max_list/2, min_list/2]).
:- autoload(library(pairs), [pairs_values/2]).
:- use_module(invariant, [comparison_op/1]).

:- meta_predicate compile_expression(+, 2, -).

/** <module> The expression language of abstractions: its grammar, and its pure functions

An abstraction expression (the right side of Name = Expression in with_binding, begin and
end of an abstract experience, and of add/replace edits of a raw one) is written in one
language, described here once: spec.pl checks expressions with expression_form/2 and the
argument kinds of expression_signature/2, abstraction.pl evaluates what
compile_expression/3 makes of them, and both learn from this module which functions
exist. The forms:

    Number, String (a symbol), Name          a name bound before, or a constant (pi, e, inf, nan)
    var(Var, Phase), var(Var, Sub, Phase)    data of the parent, of the first run of Sub
    count(Sub), first(Sub, E), ..., nth(N, Sub, E), first(var(Var, Sub, Phase)), ...
                                             aggregates over the runs of a sub-automaton
    if(Condition, Then, Else)                Condition: comparisons, ',', ';' and \+
    euclid_distance(Pose, Pose), ..., series_mean(Series), ...   built-in functions
    F(E, ...)                                a user's function, or arithmetic

    ?- expression_form(euclid_distance(p1, p2), F).
    F = call(euclid_distance(pose, pose), geometry).

Users add functions with the hooks roll_abstraction:user_function/1 and user_call/1
(abstraction.pl describes them); a user's function comes after the built-in ones and
before arithmetic.
*/

:- multifile roll_abstraction:user_function/1, roll_abstraction:user_call/1.

                 /*******************************
                 *           GRAMMAR            *
                 *******************************/

%!  expression_form(+Expr, -Form) is det.
%
%   Form says what Expr is:
%
%     number(N), symbol(String), name(Atom)
%     data(Var, Phase)            var(Var, Phase)
%     sub_data(Var, Sub, Phase)   var(Var, Sub, Phase)
%     call(Signature, Group)      a form of expression_signature/2, a user's function
%                                 (Group user) or arithmetic (Group arithmetic); the
%                                 arguments of Signature are the kinds of Expr's arguments
%     comparison(Op)              a comparison, which is a condition and has no value
%     unknown(Name/Arity)         no function of that name and arity
%     other                       anything else (a list, a variable)

expression_form(E, Form), number(E) => Form = number(E).
expression_form(E, Form), string(E) => Form = symbol(E).
expression_form(E, Form), atom(E) => Form = name(E).
expression_form(var(X, Phase), Form) => Form = data(X, Phase).
expression_form(var(X, Sub, Phase), Form) => Form = sub_data(X, Sub, Phase).
expression_form(E, Form), compound(E) =>
    compound_name_arity(E, Name, Arity),
    compound_form(Name, Arity, Form).
expression_form(_, Form) => Form = other.

%   The order is that of evaluation: the forms of the table first, then the users'
%   functions, then arithmetic.

compound_form(Name, Arity, Form) :-
    functor(Template, Name, Arity),
    (   expression_signature(Template, Group)
    ->  Form = call(Template, Group)
    ;   roll_abstraction:user_function(Name/Arity)
    ->  kinds_template(Name, Arity, expression, Template1),
        Form = call(Template1, user)
    ;   arithmetic_function(Name, Arity)
    ->  kinds_template(Name, Arity, number, Template1),
        Form = call(Template1, arithmetic)
    ;   Arity == 2, comparison_op(Name)
    ->  Form = comparison(Name)
    ;   Form = unknown(Name/Arity)
    ).

kinds_template(Name, Arity, Kind, Template) :-
    length(Kinds, Arity),
    maplist(=(Kind), Kinds),
    Template =.. [Name|Kinds].

arithmetic_function(Name, Arity) :-
    Arity > 0,
    functor(Head, Name, Arity),
    current_arithmetic_function(Head).

%!  condition_form(+Condition, -Form) is det.
%
%   Form is and(A, B), or(A, B), not(A), comparison(Op, A, B) (Op a comparison_op/1 of
%   roll_invariant, the one table of comparisons) or other.

condition_form((A, B), Form) => Form = and(A, B).
condition_form((A ; B), Form) => Form = or(A, B).
condition_form(\+ A, Form) => Form = not(A).
condition_form(C, Form), compound(C), compound_name_arity(C, Op, 2), once(comparison_op(Op)) =>
    C =.. [Op, A, B],
    Form = comparison(Op, A, B).
condition_form(_, Form) => Form = other.

%!  expression_signature(?Template, ?Group) is nondet.
%
%   The forms of the language that are written as a function, Template's arguments the
%   kinds of their arguments (argument_check/2). Group is data, aggregate, control,
%   geometry or series.

expression_signature(var(name, phase), data).
expression_signature(var(name, sub_automaton, phase), data).
expression_signature(count(sub_automaton), aggregate).
expression_signature(Template, aggregate) :-
    aggregate_function(Name),
    (   Template =.. [Name, sub_automaton, expression]
    ;   Template =.. [Name, sub_data]
    ).
expression_signature(nth(position, sub_automaton, expression), aggregate).
expression_signature(nth(position, sub_data), aggregate).
expression_signature(if(condition, then, else), control).
expression_signature(euclid_distance(pose, pose), geometry).
expression_signature(angle_towards_point(pose, pose), geometry).
expression_signature(difference_radian(angle, angle), geometry).
expression_signature(az(pose), geometry).
expression_signature(x(pose), geometry).
expression_signature(y(pose), geometry).
expression_signature(series_mean(series), series).
expression_signature(series_min(series), series).
expression_signature(series_max(series), series).
expression_signature(series_length(series), series).
expression_signature(series_first(series), series).
expression_signature(series_last(series), series).
expression_signature(series_path_length(series), series).
expression_signature(series_turn(series), series).
expression_signature(duration(series), series).

%   aggregate_function(?Name): the aggregates Name(Sub, E) and their shorthand Name(var(X,
%   Sub, Phase)); nth/3 and nth/2 have a position besides.

aggregate_function(first).
aggregate_function(last).
aggregate_function(sum).
aggregate_function(mean).
aggregate_function(minimum).
aggregate_function(maximum).

%!  function_templates(+Name, -Templates) is det.
%
%   Templates are the signatures of every function called Name, of any arity: the forms of
%   the table, the users' functions and arithmetic; [] if there is none.

function_templates(Name, Templates) :-
    findall(Arity-T, ( name_template(Name, T), compound_name_arity(T, _, Arity) ), Pairs0),
    sort(1, @<, Pairs0, Pairs),             % by arity, the first of each: the one evaluated
    pairs_values(Pairs, Templates).

name_template(Name, T) :-
    expression_signature(T, _),
    compound_name_arity(T, Name, _).
name_template(Name, T) :-
    roll_abstraction:user_function(Name/Arity),
    kinds_template(Name, Arity, expression, T).
name_template(Name, T) :-
    between(1, 3, Arity),
    arithmetic_function(Name, Arity),
    kinds_template(Name, Arity, number, T).

%!  argument_check(?Kind, ?Check) is nondet.
%
%   An argument of kind Kind is checked as Check: expression, condition, sub_automaton (a
%   name or a path of names), sub_data (a var(Var, Sub, Phase)), position (1, 2, ...), name
%   or phase.

argument_check(expression, expression).
argument_check(then, expression).
argument_check(else, expression).
argument_check(pose, expression).
argument_check(angle, expression).
argument_check(series, expression).
argument_check(number, expression).
argument_check(condition, condition).
argument_check(sub_automaton, sub_automaton).
argument_check(sub_data, sub_data).
argument_check(position, position).
argument_check(name, name).
argument_check(phase, phase).

%!  data_phase(?Phase) is nondet.
%
%   The phases of var(Var, Phase) and var(Var, Sub, Phase); during only for a raw parent.

data_phase(begin).
data_phase(end).
data_phase(during).

%!  constant_value(+Name, -Value) is semidet.
%
%   Name is a constant of expressions, unless a binding of that name hides it.

constant_value(Name, Value) :-
    memberchk(Name, [pi, e, inf, nan]),
    Value is Name.

                 /*******************************
                 *          COMPILING           *
                 *******************************/

%!  compile_expression(+Expr, :SubPath, -Program) is det.
%
%   Program is Expr in the form abstraction.pl evaluates, the function and aggregate of
%   every subterm decided once. call(SubPath, Sub, Path) gives the path of the
%   sub-automaton Sub, and fails if there is none (then evaluating Sub's data throws an
%   existence error, as it always did, only when it is needed). Program is one of
%
%     value(V)                            a number, or the atom of a string
%     name(Name)                          a binding, else a constant
%     data(Var, Phase)
%     sub_data(Var, Path, Phase, Expr)    Path path(Names, Sub) or unresolved(Sub)
%     count(Path, Expr)
%     aggregate(Aggregate, Path, Body, Expr)    Aggregate first, ..., nth(N)
%     if(Condition, Then, Else)           Condition and(A, B), or(A, B), not(A),
%                                         compare(Op, A, B) or invalid(C)
%     function(Name, Arguments)           function_value/3 of the arguments' values
%     invalid(Expr)
%
%   with Expr the term written, so that errors name it.

compile_expression(E, SubPath, Program) :-
    expression_form(E, Form),
    compile_form(Form, E, SubPath, Program).

compile_form(number(N), _, _, P) => P = value(N).
compile_form(symbol(S), _, _, P) => atom_string(A, S), P = value(A).
compile_form(name(N), _, _, P) => P = name(N).
compile_form(data(X, Phase), _, _, P) => P = data(X, Phase).
compile_form(sub_data(X, Sub, Phase), E, SP, P) =>
    sub_path(SP, Sub, Path),
    P = sub_data(X, Path, Phase, E).
compile_form(call(_, aggregate), E, SP, P) =>
    compile_aggregate(E, SP, P).
compile_form(call(_, control), if(C, A, B), SP, P) =>
    compile_condition(C, SP, CP),
    compile_expression(A, SP, AP),
    compile_expression(B, SP, BP),
    P = if(CP, AP, BP).
compile_form(other, E, _, P) => P = invalid(E).
compile_form(_, E, SP, P) =>       % a function; or none, and evaluation throws as `is` does
    compile_function(E, SP, P).

compile_function(E, SP, function(Name, Programs)) :-
    compound_name_arguments(E, Name, Args),
    compile_arguments(Args, SP, Programs).

compile_arguments([], _, []).
compile_arguments([A|As], SP, [P|Ps]) :-
    compile_expression(A, SP, P),
    compile_arguments(As, SP, Ps).

compile_aggregate(count(Sub), SP, P) :- !,
    sub_path(SP, Sub, Path),
    P = count(Path, count(Sub)).
compile_aggregate(E, SP, P) :-
    aggregate_parts(E, Aggregate, Sub, Body), !,
    sub_path(SP, Sub, Path),
    compile_expression(Body, SP, BodyP),
    P = aggregate(Aggregate, Path, BodyP, E).
compile_aggregate(E, SP, P) :-              % a shorthand of something else than var/3
    compile_function(E, SP, P).

aggregate_parts(nth(N, Sub, Body), nth(N), Sub, Body) :- !.
aggregate_parts(nth(N, Body), nth(N), Sub, Body) :- !,
    Body = var(_, Sub, _).
aggregate_parts(E, Name, Sub, Body) :-
    compound_name_arguments(E, Name, Args),
    (   Args = [Sub, Body]
    ->  true
    ;   Args = [Body], Body = var(_, Sub, _)
    ).

compile_condition(C, SP, P) :-
    condition_form(C, Form),
    compile_condition_form(Form, C, SP, P).

compile_condition_form(and(A, B), _, SP, P) =>
    compile_condition(A, SP, AP), compile_condition(B, SP, BP), P = and(AP, BP).
compile_condition_form(or(A, B), _, SP, P) =>
    compile_condition(A, SP, AP), compile_condition(B, SP, BP), P = or(AP, BP).
compile_condition_form(not(A), _, SP, P) =>
    compile_condition(A, SP, AP), P = not(AP).
compile_condition_form(comparison(Op, A, B), _, SP, P) =>
    compile_expression(A, SP, AP), compile_expression(B, SP, BP), P = compare(Op, AP, BP).
compile_condition_form(other, C, _, P) => P = invalid(C).

sub_path(SP, Sub, Path) :-
    (   call(SP, Sub, Names) -> Path = path(Names, Sub) ; Path = unresolved(Sub) ).

                 /*******************************
                 *          FUNCTIONS           *
                 *******************************/

%!  function_value(+Name, +Values, -Value) is det.
%
%   Value is the function Name of the arguments Values: a geometric or series function,
%   else a user's function (roll_abstraction:user_function/1), else arithmetic. Throws a
%   type error for values of the wrong kind (type_error(pose, P), type_error(series, S),
%   or arithmetic's), a domain error if a user's function fails.

function_value(Name, Values, Value) :-
    length(Values, Arity),
    functor(Template, Name, Arity),
    (   expression_signature(Template, Group), memberchk(Group, [geometry, series])
    ->  builtin(Group, Name, Values, Value)
    ;   roll_abstraction:user_function(Name/Arity)
    ->  user_value(Name, Values, Value)
    ;   Expr =.. [Name|Values],
        Value is Expr
    ).

user_value(Name, Values, Value) :-
    append(Values, [Value], CallArgs),
    Goal =.. [Name|CallArgs],
    (   roll_abstraction:user_call(Goal)
    ->  true
    ;   domain_error(user_function_arguments, Goal)
    ).

%   builtin(+Group, +Name, +Values, -Value): the geometric functions on poses pose(X, Y,
%   Theta) (any term whose first two arguments are numbers; az/1 the third), and the
%   functions of a during series [T-Value, ...].

builtin(geometry, Name, Values, Value) :-
    geometry(Name, Values, Value).
builtin(series, Name, [S], Value) :-
    must_be_series(S),
    series(Name, S, Value).

geometry(euclid_distance, [P1, P2], D) :-
    xy(P1, X1, Y1), xy(P2, X2, Y2),
    D is sqrt((X2 - X1)**2 + (Y2 - Y1)**2).
geometry(angle_towards_point, [P1, P2], A) :-
    xy(P1, X1, Y1), xy(P2, X2, Y2),
    A is atan2(Y2 - Y1, X2 - X1).
geometry(difference_radian, [A, B], D) :-
    D0 is A - B,
    D is D0 - 2 * pi * ceiling((D0 - pi) / (2 * pi)).     % into (-pi, pi]
geometry(az, [P], A) :-
    (   compound(P), compound_name_arity(P, _, 3), arg(3, P, A), number(A)
    ->  true
    ;   type_error(pose, P)
    ).
geometry(x, [P], X) :- xy(P, X, _).
geometry(y, [P], Y) :- xy(P, _, Y).

must_be_series(S) :-
    (   is_list(S), S = [_|_], forall(member(P, S), P = _-_)
    ->  true
    ;   type_error(series, S)
    ).

series(series_length, S, N) :- length(S, N).
series(series_first, [_-V|_], V).
series(series_last, S, V) :- last(S, _-V).
series(duration, [T0-_|S], D) :- ( last(S, T1-_) -> D is T1 - T0 ; D = 0 ).
series(series_mean, S, V) :- series_numbers(S, Vs), statistic(mean, Vs, V).
series(series_min, S, V) :- series_numbers(S, Vs), statistic(minimum, Vs, V).
series(series_max, S, V) :- series_numbers(S, Vs), statistic(maximum, Vs, V).
series(series_path_length, [_-P0|S], D) :- path_length(S, P0, 0, D).
series(series_turn, [_-P0|S], D) :- turn(S, P0, 0, D).

series_numbers(S, Vs) :-
    findall(V, member(_-V, S), Vs),
    maplist(must_be(number), Vs).

path_length([], _, D, D).
path_length([_-P|S], P0, D0, D) :-
    geometry(euclid_distance, [P0, P], Step),
    D1 is D0 + Step,
    path_length(S, P, D1, D).

turn([], _, D, D).
turn([_-P|S], P0, D0, D) :-
    geometry(az, [P0], A0), geometry(az, [P], A),
    geometry(difference_radian, [A, A0], Step),
    D1 is D0 + abs(Step),
    turn(S, P, D1, D).

xy(P, X, Y) :-
    (   compound(P), compound_name_arity(P, _, N), N >= 2,
        arg(1, P, X), arg(2, P, Y), number(X), number(Y)
    ->  true
    ;   type_error(pose, P)
    ).

%!  statistic(+Statistic, +Numbers, -Value) is semidet.
%
%   Value is the sum, mean, minimum or maximum of Numbers. Fails for the mean, minimum or
%   maximum of no number; the sum of none is 0.

statistic(sum, Vs, V) :- sum_list(Vs, V).
statistic(mean, Vs, V) :- Vs = [_|_], sum_list(Vs, Sum), length(Vs, N), V is Sum / N.
statistic(minimum, Vs, V) :- min_list(Vs, V).
statistic(maximum, Vs, V) :- max_list(Vs, V).

%!  compare_values(+Op, +A, +B) is semidet.
%
%   A Op B holds: == and \== compare terms, the other comparisons numbers (a type error
%   for what is no number).

compare_values(==, A, B) => A == B.
compare_values(\==, A, B) => A \== B.
compare_values(Op, A, B), once(comparison_op(Op)) =>
    Goal =.. [Op, A, B],
    call(Goal).
