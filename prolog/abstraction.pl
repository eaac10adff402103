:- module(roll_abstraction,
          [ abstract_data/3,            % +SpecName, +ParentData, -Data
            abstract_rows/3,            % +SpecName, +ListOfParentData, -ListOfData
            model_input_sources/2,      % +ProblemId, -Sources
            model_input/3               % +ProblemId, +SourceValues, -Inputs
          ]).
:- autoload(library(error), [existence_error/2, domain_error/2, type_error/2]).
:- autoload(library(apply), [maplist/3, foldl/4]).
:- autoload(library(lists), [member/2, append/3, reverse/2]).
:- use_module(events, [event_value/2, text_atom/2]).
:- use_module(spec, [derived_def/5, raw_experience_def/5, problem_input/3]).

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
    spec_view(Spec, data(ParentData), View),
    view_outputs(View, [begin, end], Data).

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
    catch(abstract_data(Spec, Row, Out), E, (error_message(E, M), Out = error(M))).

error_message(E, M) :-
    (   catch('$messages':translate_message(E, Lines, []), _, fail)
    ->  with_output_to(string(S), print_message_lines(current_output, '', Lines)),
        split_string(S, "", "\n", [M])
    ;   format(string(M), "~q", [E])
    ).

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
%   data(List).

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
    ;   eval(Expr, Before, PV, Slot)
    ),
    V = Slot.

%   eval(+Expr, +Scope, +ParentView, -Value)

eval(E, _, _, V), number(E) => V = E.
eval(E, _, _, V), string(E) => atom_string(V, E).     % a string is a symbol: "succeeded"
eval(E, Scope, PV, V), atom(E) => name_value(E, Scope, PV, V).
eval(var(X, Phase), _, PV, V) => parent_value(PV, Phase, X, V).
eval(if(C, A, B), Scope, PV, V) =>
    (   test(C, Scope, PV)
    ->  eval(A, Scope, PV, V)
    ;   eval(B, Scope, PV, V)
    ).
eval(E, Scope, PV, V), compound(E) =>
    compound_name_arguments(E, F, Args),
    eval_list(Args, Scope, PV, Vs),
    function(F, Vs, V).
eval(E, _, _, _) => type_error(abstraction_expression, E).

%   No yall lambda here or below: it would copy Scope and PV, losing the memo slots.

eval_list([], _, _, []).
eval_list([E|Es], Scope, PV, [V|Vs]) :-
    eval(E, Scope, PV, V),
    eval_list(Es, Scope, PV, Vs).

name_value(Name, Scope, PV, V) :-
    (   member(E, Scope), arg(2, E, Name)
    ->  force(E, PV, V)
    ;   memberchk(Name, [pi, e, inf, nan])
    ->  V is Name
    ;   existence_error(variable, Name)
    ).

parent_value(data(List), Phase, X, V) :-
    (   memberchk(data(Phase, X, V0), List)
    ->  V = V0
    ;   existence_error(data, var(X, Phase))
    ).
parent_value(view(Entries, PV), Phase, X, V) :-
    (   member(E, Entries), E = e(Phase, X, _, _, _)
    ->  force(E, PV, V)
    ;   existence_error(data, var(X, Phase))
    ).

test((A, B), S, PV) => test(A, S, PV), test(B, S, PV).
test((A ; B), S, PV) => ( test(A, S, PV) -> true ; test(B, S, PV) ).
test(\+ A, S, PV) => \+ test(A, S, PV).
test(C, S, PV), compound(C), compound_name_arguments(C, Op, [A, B]) =>
    eval(A, S, PV, VA),
    eval(B, S, PV, VB),
    compare_values(Op, VA, VB).
test(C, _, _) => domain_error(abstraction_condition, C).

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
    chain_view(Id, Raw, data(RawData), view(Entries, PV)),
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
