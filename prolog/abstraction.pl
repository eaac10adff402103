:- module(roll_abstraction,
          [ abstract_data/3,            % +SpecName, +ParentData, -Data
            abstract_rows/3,            % +SpecName, +ListOfParentData, -ListOfData
            model_input_sources/2,      % +ProblemId, -Sources
            model_input/3,              % +ProblemId, +SourceValues, -Inputs
            expression_value/4          % +Expr, +RawExperience, +Data, -Value
          ]).
:- autoload(library(error), [existence_error/2, domain_error/2, type_error/2, must_be/2]).
:- autoload(library(apply), [maplist/2, maplist/3, foldl/4]).
:- autoload(library(lists), [member/2, append/3, reverse/2, last/2, nth1/3, sum_list/2,
                              max_list/2, min_list/2]).
:- use_module(events, [event_value/2, text_atom/2]).
:- use_module(spec, [derived_def/5, raw_experience_def/5, problem_input/3,
                     sub_automaton_path/3]).
:- use_module(messages, [message_text/2]).

/** <module> Experience abstraction

Computes the data of an abstract experience (or of a learning problem) from the data of its
parent, following the sequential bindings of its spec (paper, section 4.2 and Listing 6.2):

    ?- abstract_data(navigation_time_abstract_exp,
                     [ data(begin, timestep, 0.0), data(begin, start_pose, pose(0, 0, 0)),
                       data(begin, goal_pose, pose(3, 4, 0)), data(end, timestep, 7.5) ], D).
    D = [data(begin, dist, 5.0), data(begin, start_phi, -0.927...), ...].

Evaluation is lazy: a spec is turned into a chain of entries e(Phase, Name, Expr, Before,
Slot), Before being the entries bound before it (its scope, as in let*) and Slot a variable
that memoises the value once it is needed. Only the requested outputs are computed, so a
model's inputs can be computed from begin data alone. A parent data point that is missing
leaves out the outputs that need it, as automata.pl leaves out data points without a value.

The data of a hierarchical raw experience (automata.pl) is addressed by phase and
sub-automaton:

    var(X, Phase)                   the root's data, Phase begin, end or during
    var(X, Sub, Phase)              Sub a name (grip) or a path ([pick_up, grip]): its first run
    count(Sub)                      how many times Sub ran
    first(Sub, E), last(Sub, E), nth(N, Sub, E)
    sum(Sub, E), mean(Sub, E), minimum(Sub, E), maximum(Sub, E)
    first(var(X, Sub, Phase)), ..., nth(N, var(X, Sub, Phase))     E is the var itself

An aggregate computes E once per run of Sub, and in E var(_, Sub, _) (and the data of
the automata around that run, e.g. the pick_up a grip ran in) means that run; a plain
var(X, Sub, Phase) outside an aggregate means the first run (in begin order, the runs of
outer automata first). Runs of Sub inside an outer run being aggregated are those of that
outer run only, so count(grip) inside mean(pick_up, ...) counts the grips of one pick_up.
Names bound with with_binding are computed once, for the whole episode. An aggregate
over no run is missing data (sum and count give 0).

During series [T-Value, ...] have functions of their own: series_mean/1, series_min/1,
series_max/1 (numbers), series_length/1, series_first/1, series_last/1, duration/1 (last
time minus first), series_path_length/1 (poses: the distance travelled) and series_turn/1
(poses: the sum of absolute turns).

Users add functions with two multifile hooks:

    roll_abstraction:user_function(speed/2).
    roll_abstraction:user_call(speed(Dist, Time, V)) :- V is Dist / Time.
*/

:- multifile user_function/1, user_call/1.

%!  abstract_data(+SpecName, +ParentData, -Data) is det.
%
%   Data, a list data(Phase, Var, Value) in spec order, are the begin and end outputs of
%   the abstract experience or learning problem SpecName computed from ParentData, the data
%   of its parent (data/3 terms, or their tuple form from Python). Throws an existence
%   error for an unknown spec; an error of the computation (a type error, say) is thrown.

abstract_data(Spec0, ParentData0, Data) :-
    text_atom(Spec0, Spec),
    must_be_derived(Spec),
    maplist(event_value, ParentData0, ParentData),
    derived_def(Spec, Parent, _, _, _),
    raw_name(Parent, Raw),
    spec_view(Spec, data(ParentData, Raw), View),
    view_outputs(View, [begin, end], Data).

%   raw_name(+Parent, -Raw): Raw is Parent if it is a raw experience, else none: the data
%   of an abstract parent has no sub-automata to resolve.

raw_name(Parent, Raw) :-
    (   raw_experience_def(Parent, _, _, _, _) -> Raw = Parent ; Raw = none ).

%!  expression_value(+Expr, +RawExperience, +Data, -Value) is semidet.
%
%   Value is the abstraction expression Expr over Data, the data of an episode of
%   RawExperience (automata.pl computes the edits of keep(Edits) with it). Fails if Expr
%   needs a data point Data does not have.

expression_value(Expr, Raw, Data, Value) :-
    catch(eval(Expr, [], data(Data, Raw), [], Value),
          error(existence_error(data, _), _), fail).

%!  abstract_rows(+SpecName, +ListOfParentData, -ListOfData) is det.
%
%   abstract_data/3 of many rows in one call. A row whose computation throws gets
%   error(Message) in its place, Message a string. Throws an existence error for an
%   unknown spec.

abstract_rows(Spec0, Rows, Out) :-
    text_atom(Spec0, Spec),
    must_be_derived(Spec),
    maplist(abstract_row(Spec), Rows, Out).

abstract_row(Spec, Row, Out) :-
    catch(abstract_data(Spec, Row, Out), E, (message_text(E, M), Out = error(M))).

must_be_derived(Spec) :-
    (   derived_def(Spec, _, _, _, _)
    ->  true
    ;   existence_error(abstract_experience, Spec)
    ).

                 /*******************************
                 *          EVALUATION          *
                 *******************************/

%   spec_view(+Spec, +ParentView, -View): View is view(Entries, ParentView), Entries the
%   spec's bindings, begin and end outputs, latest first. A view of given data is
%   data(List, Raw), Raw the raw experience it is an episode of (or none).

spec_view(Spec, ParentView, view(Entries, ParentView)) :-
    derived_def(Spec, _, Bindings, Begin, End),
    foldl(entry(bind), Bindings, [], Es1),
    foldl(entry(begin), Begin, Es1, Es2),
    foldl(entry(end), End, Es2, Entries).

entry(Phase, Name = Expr, Before, [e(Phase, Name, Expr, Before, _Slot)|Before]).

%   view_outputs(+View, +Phases, -Data): the outputs of Phases in spec order, leaving out
%   those that need a missing data point.

view_outputs(view(Entries, PV), Phases, Data) :-
    reverse(Entries, InOrder),
    foldl(output(PV, Phases), InOrder, Data, []).

output(PV, Phases, E, Data0, Data) :-
    E = e(Phase, Name, _, _, _),
    (   memberchk(Phase, Phases),
        catch(force(E, PV, V), error(existence_error(data, _), _), fail)
    ->  Data0 = [data(Phase, Name, V)|Data]
    ;   Data0 = Data
    ).

force(e(_, _, Expr, Before, Slot), PV, V) :-
    (   nonvar(Slot)
    ->  true
    ;   eval(Expr, Before, PV, [], Slot)
    ),
    V = Slot.

%   eval(+Expr, +Scope, +ParentView, +Focus, -Value): Focus, a list Path-Run, holds the
%   runs of sub-automata an aggregate is computing for (innermost first); names of the
%   scope are computed without focus, once (force/3).

eval(E, _, _, _, V), number(E) => V = E.
eval(E, _, _, _, V), string(E) => atom_string(V, E).     % a string is a symbol: "succeeded"
eval(E, Scope, PV, _, V), atom(E) => name_value(E, Scope, PV, V).
eval(var(X, Phase), _, PV, _, V) => parent_value(PV, Phase, X, V).
eval(var(X, Sub, Phase), _, PV, F, V) => sub_value(PV, F, Sub, Phase, X, V).
eval(count(Sub), _, PV, F, V) =>
    sub_chains(PV, F, Sub, Chains),
    length(Chains, V).
eval(E, Scope, PV, F, V), aggregate(E, Agg, Sub, Body) =>
    sub_chains(PV, F, Sub, Chains),
    aggregate_value(Agg, Chains, Body, Scope, PV, F, E, V).
eval(if(C, A, B), Scope, PV, F, V) =>
    (   test(C, Scope, PV, F)
    ->  eval(A, Scope, PV, F, V)
    ;   eval(B, Scope, PV, F, V)
    ).
eval(E, Scope, PV, F, V), compound(E) =>
    compound_name_arguments(E, Fn, Args),
    eval_list(Args, Scope, PV, F, Vs),
    function(Fn, Vs, V).
eval(E, _, _, _, _) => type_error(abstraction_expression, E).

%   No yall lambda here or below: it would copy Scope and PV, losing the memo slots.

eval_list([], _, _, _, []).
eval_list([E|Es], Scope, PV, F, [V|Vs]) :-
    eval(E, Scope, PV, F, V),
    eval_list(Es, Scope, PV, F, Vs).

                 /*******************************
                 *        SUB-AUTOMATA          *
                 *******************************/

%   aggregate(+Expr, -Aggregate, -Sub, -Body): Expr aggregates Body over the runs of Sub.

aggregate(E, Agg, Sub, Body) :-
    compound(E),
    (   E = nth(N, Sub0, Body0)
    ->  Agg = nth(N), Sub = Sub0, Body = Body0
    ;   E = nth(N, Body0), Body0 = var(_, Sub0, _)
    ->  Agg = nth(N), Sub = Sub0, Body = Body0
    ;   E =.. [Agg, Sub0, Body0], aggregate_name(Agg)
    ->  Sub = Sub0, Body = Body0
    ;   E =.. [Agg, Body0], aggregate_name(Agg), Body0 = var(_, Sub0, _)
    ->  Sub = Sub0, Body = Body0
    ).

aggregate_name(first).
aggregate_name(last).
aggregate_name(sum).
aggregate_name(mean).
aggregate_name(minimum).
aggregate_name(maximum).

aggregate_value(first, [C|_], Body, S, PV, F, _, V) :- !, focused(Body, C, S, PV, F, V).
aggregate_value(last, Cs, Body, S, PV, F, _, V) :- last(Cs, C), !, focused(Body, C, S, PV, F, V).
aggregate_value(nth(N), Cs, Body, S, PV, F, _, V) :- nth1(N, Cs, C), !, focused(Body, C, S, PV, F, V).
aggregate_value(sum, Cs, Body, S, PV, F, _, V) :- !,
    focused_numbers(Cs, Body, S, PV, F, Vs),
    sum_list(Vs, V).
aggregate_value(Agg, Cs, Body, S, PV, F, _, V) :-
    Cs \== [],
    memberchk(Agg, [mean, minimum, maximum]), !,
    focused_numbers(Cs, Body, S, PV, F, Vs),
    statistic(Agg, Vs, V).
aggregate_value(_, _, _, _, _, _, E, _) :-
    existence_error(data, E).           % no run to aggregate

statistic(mean, Vs, V) :- sum_list(Vs, Sum), length(Vs, N), V is Sum / N.
statistic(minimum, Vs, V) :- min_list(Vs, V).
statistic(maximum, Vs, V) :- max_list(Vs, V).

focused(Body, Chain, Scope, PV, F, V) :-
    append(Chain, F, F1),
    eval(Body, Scope, PV, F1, V).

focused_numbers([], _, _, _, _, []).
focused_numbers([C|Cs], Body, Scope, PV, F, [V|Vs]) :-
    focused(Body, C, Scope, PV, F, V),
    must_be(number, V),
    focused_numbers(Cs, Body, Scope, PV, F, Vs).

%   sub_value(+PV, +Focus, +Sub, +Phase, +X, -V): X at Phase of the first run of Sub.

sub_value(PV, F, Sub, Phase, X, V) :-
    sub_chains(PV, F, Sub, Chains),
    (   Chains = [Chain|_],
        last(Chain, _-sub(_, _, _, _, _, Data)),
        memberchk(data(Phase, X, V0), Data)
    ->  V = V0
    ;   existence_error(data, var(X, Sub, Phase))
    ).

%   sub_chains(+PV, +Focus, +Sub, -Chains): a chain for each run of Sub, the list
%   Path-Run from the root's sub-automaton down to it; a focused path keeps its run.

sub_chains(data(Data, Raw), F, Sub, Chains) :- !,
    (   sub_automaton_path(Raw, Sub, Path)
    ->  findall(Chain, chain(Data, [], Path, F, Chain), Chains)
    ;   existence_error(sub_automaton, Sub)
    ).
sub_chains(_, _, Sub, _) :-
    existence_error(sub_automaton, Sub).

chain(Data, Prefix, [Name|Rest], F, [Path-Run|Chain]) :-
    append(Prefix, [Name], Path),
    (   memberchk(Path-Run0, F)
    ->  Run = Run0
    ;   member(Run, Data),
        Run = sub(Name, _, _, _, _, _)
    ),
    (   Rest == []
    ->  Chain = []
    ;   arg(6, Run, SubData),
        chain(SubData, Path, Rest, F, Chain)
    ).

name_value(Name, Scope, PV, V) :-
    (   member(E, Scope), arg(2, E, Name)
    ->  force(E, PV, V)
    ;   memberchk(Name, [pi, e, inf, nan])
    ->  V is Name
    ;   existence_error(variable, Name)
    ).

parent_value(data(List, _), Phase, X, V) :-
    (   memberchk(data(Phase, X, V0), List)
    ->  V = V0
    ;   existence_error(data, var(X, Phase))
    ).
parent_value(view(Entries, PV), Phase, X, V) :-
    (   member(E, Entries), E = e(Phase, X, _, _, _)
    ->  force(E, PV, V)
    ;   existence_error(data, var(X, Phase))
    ).

test((A, B), S, PV, F) => test(A, S, PV, F), test(B, S, PV, F).
test((A ; B), S, PV, F) => ( test(A, S, PV, F) -> true ; test(B, S, PV, F) ).
test(\+ A, S, PV, F) => \+ test(A, S, PV, F).
test(C, S, PV, F), compound(C), compound_name_arguments(C, Op, [A, B]) =>
    eval(A, S, PV, F, VA),
    eval(B, S, PV, F, VB),
    compare_values(Op, VA, VB).
test(C, _, _, _) => domain_error(abstraction_condition, C).

compare_values(==, A, B) :- !, A == B.
compare_values(\==, A, B) :- !, A \== B.
compare_values(Op, A, B) :-
    memberchk(Op, [<, >, =<, >=, =:=, =\=]),
    G =.. [Op, A, B],
    call(G).

%   function(+Name, +Values, -Value): the geometric functions on poses pose(X, Y, Theta),
%   the users' functions, then arithmetic.

function(euclid_distance, [P1, P2], D) :- !,
    xy(P1, X1, Y1), xy(P2, X2, Y2),
    D is sqrt((X2 - X1)**2 + (Y2 - Y1)**2).
function(angle_towards_point, [P1, P2], A) :- !,
    xy(P1, X1, Y1), xy(P2, X2, Y2),
    A is atan2(Y2 - Y1, X2 - X1).
function(difference_radian, [A, B], D) :- !,
    D0 is A - B,
    D is D0 - 2 * pi * ceiling((D0 - pi) / (2 * pi)).     % into (-pi, pi]
function(az, [P], A) :- !,
    (   compound(P), compound_name_arity(P, _, 3), arg(3, P, A), number(A)
    ->  true
    ;   type_error(pose, P)
    ).
function(x, [P], X) :- !, xy(P, X, _).
function(y, [P], Y) :- !, xy(P, _, Y).
function(F, [S], V) :- series_function(F), !,
    must_be_series(S),
    series(F, S, V).
function(F, Args, V) :-
    length(Args, N),
    user_function(F/N), !,
    append(Args, [V], CallArgs),
    Goal =.. [F|CallArgs],
    (   user_call(Goal)
    ->  true
    ;   domain_error(user_function_arguments, Goal)
    ).
function(F, Args, V) :-
    E =.. [F|Args],
    V is E.

%   The functions of a during series [T-Value, ...].

series_function(series_mean).
series_function(series_min).
series_function(series_max).
series_function(series_length).
series_function(series_first).
series_function(series_last).
series_function(series_path_length).
series_function(series_turn).
series_function(duration).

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
series(series_min, S, V) :- series_numbers(S, Vs), min_list(Vs, V).
series(series_max, S, V) :- series_numbers(S, Vs), max_list(Vs, V).
series(series_path_length, [_-P0|S], D) :- path_length(S, P0, 0, D).
series(series_turn, [_-P0|S], D) :- turn(S, P0, 0, D).

series_numbers(S, Vs) :-
    findall(V, member(_-V, S), Vs),
    maplist(must_be(number), Vs).

path_length([], _, D, D).
path_length([_-P|S], P0, D0, D) :-
    function(euclid_distance, [P0, P], Step),
    D1 is D0 + Step,
    path_length(S, P, D1, D).

turn([], _, D, D).
turn([_-P|S], P0, D0, D) :-
    function(az, [P0], A0), function(az, [P], A),
    function(difference_radian, [A, A0], Step),
    D1 is D0 + abs(Step),
    turn(S, P, D1, D).

xy(P, X, Y) :-
    (   compound(P), compound_name_arity(P, _, N), N >= 2,
        arg(1, P, X), arg(2, P, Y), number(X), number(Y)
    ->  true
    ;   type_error(pose, P)
    ).

                 /*******************************
                 *         MODEL INPUTS         *
                 *******************************/

%!  model_input_sources(+ProblemId, -Sources) is det.
%
%   Sources, a list Var-Source in the order of the raw experience, are the begin variables
%   of the raw experience of learning problem ProblemId that its inputs depend on, with
%   where a call of the model finds them: arg(A) for the variables of the input conversion
%   and for locals and arguments of the anchored task, time, fluent(F), or the raw source
%   itself for anything else. Throws an existence error for an unknown problem and a domain
%   error if an input depends on end data.

model_input_sources(Id0, Sources) :-
    text_atom(Id0, Id),
    problem_raw(Id, Raw, SetVars),
    derived_def(Id, _, _, Begin, _),
    findall(Need, ( member(Name = _, Begin),
                    output_needs(Id, begin, Name, Raw, Need) ), Needs),
    (   memberchk(end-X, Needs)
    ->  domain_error(model_input_from_begin_data, var(X, end))
    ;   memberchk(during-X, Needs)
    ->  domain_error(model_input_from_begin_data, var(X, during))
    ;   memberchk(sub-Ref, Needs)
    ->  domain_error(model_input_from_begin_data, Ref)
    ;   true
    ),
    raw_experience_def(Raw, _, RawBegin, _, _),
    findall(V-Source, ( member(V = S, RawBegin),
                        memberchk(begin-V, Needs),
                        call_source(V, S, SetVars, Source) ), Sources).

problem_raw(Id, Raw, SetVars) :-
    (   problem_input(Id, Raw, SetVars)
    ->  true
    ;   existence_error(learning_problem, Id)
    ).

call_source(V, _, SetVars, arg(A)) :- memberchk(V-A, SetVars), !.
call_source(_, local(this, Var), _, arg(Var)) :- !.
call_source(_, arg(this, Var), _, arg(Var)) :- !.
call_source(_, Source, _, Source).

%   output_needs(+Spec, +Phase, +Name, +Raw, -Need): Need is Phase-Var, a data point of the
%   raw experience Raw that output Name of Spec depends on (nondet).

output_needs(Spec, Phase, Name, Raw, Need) :-
    spec_view(Spec, _, view(Entries, _)),
    once(( member(E, Entries), E = e(Phase, Name, _, _, _) )),
    E = e(_, _, Expr, Before, _),
    expr_needs(Expr, Before, Spec, Raw, Need).

expr_needs(E, Scope, Spec, Raw, Need) :-
    atom(E), !,
    once(( member(B, Scope), arg(2, B, E) )),
    B = e(_, _, Expr, Before, _),
    expr_needs(Expr, Before, Spec, Raw, Need).
expr_needs(var(X, Sub, Phase), _, _, _, sub-var(X, Sub, Phase)) :- !.
expr_needs(count(Sub), _, _, _, sub-count(Sub)) :- !.
expr_needs(var(X, Phase), _, Spec, Raw, Need) :- !,
    derived_def(Spec, Parent, _, _, _),
    (   Parent == Raw
    ->  Need = Phase-X
    ;   output_needs(Parent, Phase, X, Raw, Need)
    ).
expr_needs(E, Scope, Spec, Raw, Need) :-
    compound(E),
    compound_name_arguments(E, _, Args),
    member(A, Args),
    expr_needs(A, Scope, Spec, Raw, Need).

%!  model_input(+ProblemId, +SourceValues, -Inputs) is det.
%
%   Inputs are the values of the input variables of learning problem ProblemId, in order,
%   computed through its chain of abstractions from SourceValues, a list Var-Value of begin
%   values of its raw experience (values as from Python, tuples allowed). Throws an
%   existence error if a needed value is missing.

model_input(Id0, SourceValues, Inputs) :-
    text_atom(Id0, Id),
    problem_raw(Id, Raw, _),
    maplist(begin_data, SourceValues, RawData),
    chain_view(Id, Raw, data(RawData, Raw), view(Entries, PV)),
    reverse(Entries, InOrder),
    force_begin(InOrder, PV, Inputs).

force_begin([], _, []).
force_begin([E|Es], PV, Vs) :-
    (   arg(1, E, begin)
    ->  force(E, PV, V),
        Vs = [V|Vs1]
    ;   Vs = Vs1
    ),
    force_begin(Es, PV, Vs1).

begin_data(Pair, data(begin, Var, Value)) :-
    (   Pair = (Var0 - Value0) -> true
    ;   Pair = (Var0 = Value0) -> true
    ;   type_error(pair, Pair)
    ),
    text_atom(Var0, Var),
    event_value(Value0, Value).

chain_view(Spec, Raw, RawView, View) :-
    derived_def(Spec, Parent, _, _, _),
    (   Parent == Raw
    ->  PV = RawView
    ;   chain_view(Parent, Raw, RawView, PV)
    ),
    spec_view(Spec, PV, View).
