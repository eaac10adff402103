:- module(roll_abstraction,
          [ abstract_data/3,            % +SpecName, +ParentData, -Data
            abstract_data/4,            % +SpecName, +ParentData, +Focus, -Data
            for_each_runs/3,            % +SpecName, +ParentData, -Runs
            abstract_rows/3,            % +SpecName, +ListOfParentData, -ListOfData
            model_input_sources/2,      % +ProblemId, -Sources
            model_input/3,              % +ProblemId, +SourceValues, -Inputs
            model_output/3,             % +ProblemId, +OutputValues, -Results
            expression_value/4,         % +Expr, +RawExperience, +Data, -Value
            evaluation_limit/2,         % ?Kind, ?Limit
            with_row_clock/1,           % :Goal
            set_evaluation_limit/2      % +Kind, +Limit
          ]).
:- autoload(library(error), [existence_error/2, domain_error/2, type_error/2, must_be/2]).
:- autoload(library(apply), [maplist/3, foldl/4]).
:- use_module(library(lists), [member/2, append/3, reverse/2, last/2, nth1/3]).   % loaded now: an
                                        % autoload inside a bounded row could exceed its bound
:- use_module(events, [event_value/2]).
:- use_module(spec, [derived_def/5, derived_program/2, derived_unit/2, raw_experience_def/5,
                     problem_input/3, sub_automaton_path/3, learning_problem_results/2]).
:- use_module(expression, [compile_expression/3, function_value/3, statistic/3,
                           compare_values/3, constant_value/2]).
:- use_module(messages, [message_text/2]).
:- autoload(library(time), [alarm/4, remove_alarm/1]).

/** <module> Experience abstraction

Computes the data of an abstract experience (or of a learning problem) from the data of its
parent, following the sequential bindings of its spec (paper, section 4.2 and Listing 6.2):

    ?- abstract_data(navigation_time_abstract_exp,
                     [ data(begin, timestep, 0.0), data(begin, start_pose, pose(0, 0, 0)),
                       data(begin, goal_pose, pose(3, 4, 0)), data(end, timestep, 7.5) ], D).
    D = [data(begin, dist, 5.0), data(begin, start_phi, -0.927...), ...].

The expressions are those of expression.pl, which spec.pl checks and compiles once, at
loading, into programs (roll_expression:compile_expression/3) whose functions and
sub-automata are decided; this module evaluates the programs. Evaluation is lazy: a spec
is turned into a chain of entries e(Phase, Name, Program, Before, Slot), Before being the
entries bound before it (its scope, as in let*) and Slot a variable that memoises the
value once it is needed. Only the requested outputs are computed, so a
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

An abstract experience written parent_experience(Raw, for_each(Sub)) has a row for each
run of Sub in each episode (for_each_runs/3, abstract_data/4): the whole spec is then
evaluated with that run in focus, as the body of an aggregate is, so var(_, Sub, _) means
that run, the automata around it mean the runs it ran in, and var(X, Phase) the episode's.

During series [T-Value, ...] have functions of their own, and poses geometric ones
(expression.pl has the list and computes them). Users add functions with two multifile
hooks:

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

abstract_data(Spec, ParentData0, Data) :-
    must_be_derived(Spec),
    maplist(event_value, ParentData0, ParentData),
    spec_view(Spec, data(ParentData), View),
    bounded(Spec, view_outputs(View, [begin, end], Data)).

%!  for_each_runs(+SpecName, +ParentData, -Runs) is det.
%
%   Runs, in begin order (the runs of outer automata first), are run(Sub, Focus) for each
%   run of the sub-automaton that SpecName, an abstract experience of unit for_each(Path)
%   (roll_spec:derived_unit/2), has a row for: Sub the run as automata.pl gives it,
%   sub(Name, TaskId, Begin, End, Status, Data), and Focus what abstract_data/4 computes
%   that row with. ParentData is an episode's data. Throws an existence error for an
%   unknown spec and a domain error for one of a row per episode.

for_each_runs(Spec, ParentData, Runs) :-
    must_be_derived(Spec),
    (   derived_unit(Spec, for_each(Path))
    ->  last(Path, Name),
        sub_chains(data(ParentData), [], path(Path, Name), Chains),
        findall(run(Sub, Chain), ( member(Chain, Chains), last(Chain, _-Sub) ), Runs)
    ;   domain_error(for_each_experience, Spec)
    ).

%!  abstract_data(+SpecName, +ParentData, +Focus, -Data) is det.
%
%   As abstract_data/3, for the row of one run of a sub-automaton: Focus is that of
%   for_each_runs/3, and every name and output of SpecName is computed with the run in
%   focus. ParentData is the episode's data in Prolog terms, as automata.pl gives it.

abstract_data(Spec, ParentData, Focus, Data) :-
    spec_view(Spec, focused(Focus, data(ParentData)), View),    % throws for an unknown Spec
    bounded(Spec, view_outputs(View, [begin, end], Data)).

%!  evaluation_limit(?Kind, ?Limit) is nondet.
%!  set_evaluation_limit(+Kind, +Limit) is det.
%
%   The bounds of computing one row (abstract_data/3,4), so that a spec such as
%   `dist = 7 ^ (10 ^ 9)` fails that row instead of holding the plan's thread: Kind
%   `seconds` (wall-clock time), `inferences` (Prolog's steps) or `stack_bytes` (the
%   Prolog stacks the computation may grow by, big numbers included: SWI-Prolog refuses
%   an integer that would not fit before computing it). A row over a bound throws
%   error(roll_evaluation_limit(Kind, Limit, Spec), _), whose text says which bound and
%   what to do; the observer records it as the reason the row is left out.

:- dynamic limit/2.
limit(seconds, 2.0).
limit(inferences, 20 000 000).
limit(stack_bytes, 268 435 456).

evaluation_limit(Kind, Limit) :-
    limit(Kind, Limit).

set_evaluation_limit(Kind, Limit) :-
    must_be(oneof([seconds, inferences, stack_bytes]), Kind),
    must_be(number, Limit),
    (   Limit > 0 -> true ; domain_error(positive_number, Limit) ),
    retractall(limit(Kind, _)),
    assertz(limit(Kind, Limit)).

%   bounded(+Spec, :Goal): Goal, once, within the limits. The stack limit is a flag of the
%   calling thread only, lowered for the call and restored after it; the time limit is the
%   row clock below. No setup_call_cleanup/3: Goal runs once, and every way out of it
%   (success, failure, an exception caught here) ends the row (end_row/2), at less cost.

bounded(Spec, Goal) :-
    limits(Seconds, Inferences, Bytes),
    current_prolog_flag(stack_limit, Old),
    statistics(stack, Used),
    Bounded is min(Old, Used + Bytes),
    row_deadline(Outer),
    sig_atomic(start_row_clock(Seconds, Outer, Deadline)),
    set_prolog_flag(stack_limit, Bounded),
    catch(( call_with_inference_limit(Goal, Inferences, Result0)
          ->  sig_atomic(end_row(Outer, Old)), Result = Result0
          ;   sig_atomic(end_row(Outer, Old)), Result = failed
          ),
          Error, sig_atomic(end_row(Outer, Old))),
    (   nonvar(Error)
    ->  row_over(Error, Spec, Seconds, Bytes, Deadline)
    ;   Result == inference_limit_exceeded
    ->  throw(error(roll_evaluation_limit(inferences, Inferences, Spec), _))
    ;   Result \== failed
    ).

limits(Seconds, Inferences, Bytes) :-
    limit(seconds, Seconds), limit(inferences, Inferences), limit(stack_bytes, Bytes), !.

%   end_row(+Outer, +StackLimit): the row is over, its clock and stack limit given back.
%   Run with signals held (sig_atomic/1) and inside the row's catch/3, so that the clock
%   ringing at any moment up to here is the row's, caught there.

end_row(Outer, StackLimit) :-
    nb_setval(roll_row_deadline, Outer),
    set_prolog_flag(stack_limit, StackLimit),
    (   number(Outer) -> keep_row_alarm(Outer)
    ;   nb_current(roll_row_clock_kept, true) -> true
    ;   stop_row_clock
    ).

%   row_over(+Error, +Spec, +Seconds, +Bytes, +Deadline): a row stopped by the clock is over
%   its own limit, or inside an outer row over that one's (an inner row's deadline is never
%   later than its outer row's): then the outer row is stopped too, and says so itself.

row_over(time_limit_exceeded, Spec, Seconds, Bytes, own(_)) :- !,
    over_limit(time_limit_exceeded, Spec, Seconds, Bytes).
row_over(time_limit_exceeded, _, _, _, outer(_)) :- !,
    throw(time_limit_exceeded).
row_over(Error, Spec, Seconds, Bytes, _) :-
    over_limit(Error, Spec, Seconds, Bytes).

%   The row clock. Installing and removing an alarm for every row cost more processor time
%   than computing a plain row (each wakes the alarm scheduler's thread), so each thread
%   keeps one alarm while rows are computed one after another (with_row_clock/1); a row
%   computed alone removes it when it ends (a process that halts with an alarm still set
%   may hang in SWI-Prolog 9.2). A row sets its deadline, a global variable
%   (which is the thread's own): its own limit from now, or the outer row's deadline if that
%   comes first (an inner row is one a user's function computes inside another); it gives
%   the outer deadline back when it ends. Both are done with signals held (sig_atomic/1):
%   the alarm ringing while the clock is changed would set a new alarm that the change then
%   overwrites, and no one removes. The alarm, when it rings, throws
%   time_limit_exceeded if the row running is past its deadline, sets a new alarm for that
%   deadline if it is not, and does nothing between rows. An alarm is replaced only when a
%   row's deadline comes before the time it is set for; otherwise it rings first and checks.
%   The alarm of the thread is clock(Alarm, At), or clock(none, none) once it rang (an
%   alarm cannot set itself again from its own handler: a new one is made).

row_deadline(Deadline) :-
    (   nb_current(roll_row_deadline, D) -> Deadline = D ; Deadline = none ).

%   start_row_clock(+Seconds, +Outer, -Deadline): the row's deadline set, own(T) or outer(T).

start_row_clock(Seconds, Outer, Deadline) :-
    get_time(Now),
    Own is Now + Seconds,
    (   number(Outer), Outer < Own
    ->  Deadline = outer(Outer), At = Outer
    ;   Deadline = own(Own), At = Own
    ),
    nb_setval(roll_row_deadline, At),
    keep_row_alarm(At, Now).

%   keep_row_alarm(+At): the alarm rings at At or before it.

keep_row_alarm(At) :-
    get_time(Now),
    keep_row_alarm(At, Now).

keep_row_alarm(At, Now) :-
    (   nb_current(roll_row_alarm, clock(Alarm, Set))
    ->  (   Set \== none, Set =< At
        ->  true
        ;   (   Alarm == none -> true ; catch(remove_alarm(Alarm), _, true) ),  % it may have just rung
            set_row_alarm(At, Now)
        )
    ;   set_row_alarm(At, Now)
    ).

set_row_alarm(At, Now) :-
    Delay is max(0.0, At - Now),
    alarm(Delay, roll_abstraction:row_alarm_rang, Alarm, [remove(true)]),
    nb_setval(roll_row_alarm, clock(Alarm, At)).

%!  with_row_clock(:Goal) is semidet.
%
%   Goal, which computes rows one after another (abstract_data/3,4), with one alarm of the
%   thread for all of them, removed when Goal ends. Rows computed outside it set and remove
%   an alarm each. Inside a row (a user's function computing rows), Goal is just called: the
%   alarm is that row's, which removes it when it ends.

:- meta_predicate with_row_clock(0).

with_row_clock(Goal) :-
    (   (   nb_current(roll_row_clock_kept, true)
        ;   row_deadline(Deadline), number(Deadline)    % inside a row
        )
    ->  once(Goal)
    ;   setup_call_cleanup(b_setval(roll_row_clock_kept, true), once(Goal),
                           ( b_setval(roll_row_clock_kept, false), sig_atomic(stop_row_clock) ))
    ).

stop_row_clock :-
    (   nb_current(roll_row_alarm, clock(Alarm, _)), Alarm \== none
    ->  catch(remove_alarm(Alarm), _, true),
        nb_setval(roll_row_alarm, clock(none, none))
    ;   true
    ).

:- public row_alarm_rang/0.

row_alarm_rang :-
    nb_setval(roll_row_alarm, clock(none, none)),
    (   nb_current(roll_row_deadline, Deadline), number(Deadline)
    ->  get_time(Now),
        (   Now >= Deadline
        ->  throw(time_limit_exceeded)
        ;   set_row_alarm(Deadline, Now)
        )
    ;   true
    ).

over_limit(time_limit_exceeded, Spec, Seconds, _) :- !,
    throw(error(roll_evaluation_limit(seconds, Seconds, Spec), _)).
over_limit(error(resource_error(_), _), Spec, _, Bytes) :- !,
    throw(error(roll_evaluation_limit(stack_bytes, Bytes, Spec), _)).
over_limit(Error, _, _, _) :-
    throw(Error).

%!  expression_value(+Expr, +RawExperience, +Data, -Value) is semidet.
%
%   Value is the abstraction expression Expr over Data, the data of an episode of
%   RawExperience (automata.pl computes the edits of keep(Edits) with it). Fails if Expr
%   needs a data point Data does not have.

expression_value(Expr, Raw, Data, Value) :-
    compile_expression(Expr, sub_automaton_path(Raw), Program),
    eval(Program, [], data(Data), [], Value).

%!  abstract_rows(+SpecName, +ListOfParentData, -ListOfData) is det.
%
%   abstract_data/3 of many rows in one call. A row whose computation throws gets
%   error(Message) in its place, Message a string. Throws an existence error for an
%   unknown spec.

abstract_rows(Spec, Rows, Out) :-
    must_be_derived(Spec),
    with_row_clock(maplist(abstract_row(Spec), Rows, Out)).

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
%   spec's bindings, begin and end outputs, latest first, each with the program spec.pl
%   compiled it to (its sub-automata resolved in the raw parent). A view of given data is
%   data(List).

spec_view(Spec, ParentView, view(Entries, ParentView)) :-
    (   derived_program(Spec, Steps)
    ->  foldl(entry, Steps, [], Entries)
    ;   existence_error(abstract_experience, Spec)
    ).

entry(step(Phase, Name, Program), Before, [e(Phase, Name, Program, Before, _Slot)|Before]).

%   view_outputs(+View, +Phases, -Data): the outputs of Phases in spec order, leaving out
%   those that need a missing data point.

view_outputs(view(Entries, PV), Phases, Data) :-
    reverse(Entries, InOrder),
    outputs(InOrder, PV, Phases, Data).

outputs([], _, _, []).
outputs([E|Es], PV, Phases, Data0) :-
    E = e(Phase, Name, _, _, _),
    (   memberchk(Phase, Phases),
        catch(force(E, PV, V), Error, output_error(Error, Phase, Name))
    ->  Data0 = [data(Phase, Name, V)|Data]
    ;   Data0 = Data
    ),
    outputs(Es, PV, Phases, Data).

%   output_error(+Error, +Phase, +Name): an error computing output Name says which output it
%   was, so that its text names the variable to look at (roll_output_error). The row's
%   limits pass as they are: bounded/2 and call_with_inference_limit/3 tell them apart.

output_error(Error, _, _) :-
    (   Error == time_limit_exceeded
    ;   Error == inference_limit_exceeded
    ;   Error = error(resource_error(_), _)
    ;   Error = error(roll_evaluation_limit(_, _, _), _)
    ;   Error = error(roll_output_error(_, _, _), _)
    ), !,
    throw(Error).
output_error(Error, Phase, Name) :-
    throw(error(roll_output_error(Phase, Name, Error), _)).

force(e(_, _, Program, Before, Slot), PV, V) :-
    (   nonvar(Slot)
    ->  true
    ;   eval(Program, Before, PV, [], Slot)
    ),
    V = Slot.

%   eval(+Program, +Scope, +ParentView, +Focus, -Value): Program one of
%   roll_expression:compile_expression/3. Focus, a list Path-Run, holds the runs of
%   sub-automata an aggregate is computing for (innermost first); names of the scope are
%   computed without focus, once (force/3). Fails if and only if Program needs a data
%   point there is none of (missing/1); every other problem throws.

eval(value(V0), _, _, _, V) => V = V0.
eval(name(N), Scope, PV, _, V) => name_value(N, Scope, PV, V).
eval(data(X, Phase), _, PV, _, V) => parent_value(PV, Phase, X, V).
eval(sub_data(X, Path, Phase, E), _, PV, F, V) => sub_value(PV, F, Path, Phase, X, E, V).
eval(count(Path, _), _, PV, F, V) =>
    sub_chains(PV, F, Path, Chains),
    length(Chains, V).
eval(aggregate(Agg, Path, Body, E), Scope, PV, F, V) =>
    sub_chains(PV, F, Path, Chains),
    aggregate_value(Agg, Chains, Body, Scope, PV, F, E, V).
eval(if(C, A, B), Scope, PV, F, V) =>
    truth(C, Scope, PV, F, Truth),
    (   Truth == true
    ->  eval(A, Scope, PV, F, V)
    ;   eval(B, Scope, PV, F, V)
    ).
eval(function(Fn, Args), Scope, PV, F, V) =>
    eval_list(Args, Scope, PV, F, Vs),
    function_value(Fn, Vs, V).
eval(invalid(E), _, _, _, _) => type_error(abstraction_expression, E).

%   No yall lambda here or below: it would copy Scope and PV, losing the memo slots.

eval_list([], _, _, _, []).
eval_list([E|Es], Scope, PV, F, [V|Vs]) :-
    eval(E, Scope, PV, F, V),
    eval_list(Es, Scope, PV, F, Vs).

%   truth(+Condition, +Scope, +PV, +Focus, -Truth): Truth is true or false; fails, as eval/5
%   does, where the condition needs a missing data point (so \+ of it is no truth either).

truth(and(A, B), S, PV, F, T) =>
    truth(A, S, PV, F, TA),
    ( TA == true -> truth(B, S, PV, F, T) ; T = false ).
truth(or(A, B), S, PV, F, T) =>
    truth(A, S, PV, F, TA),
    ( TA == true -> T = true ; truth(B, S, PV, F, T) ).
truth(not(A), S, PV, F, T) =>
    truth(A, S, PV, F, TA),
    ( TA == true -> T = false ; T = true ).
truth(compare(Op, A, B), S, PV, F, T) =>
    eval(A, S, PV, F, VA),
    eval(B, S, PV, F, VB),
    ( compare_values(Op, VA, VB) -> T = true ; T = false ).
truth(invalid(C), _, _, _, _) => domain_error(abstraction_condition, C).

name_value(Name, Scope, PV, V) :-
    (   member(E, Scope), arg(2, E, Name)
    ->  force(E, PV, V)
    ;   constant_value(Name, V0)
    ->  V = V0
    ;   existence_error(variable, Name)
    ).

parent_value(focused(_, PV), Phase, X, V) :-
    parent_value(PV, Phase, X, V).
parent_value(data(List), Phase, X, V) :-
    (   memberchk(data(Phase, X, V0), List)
    ->  V = V0
    ;   missing(var(X, Phase))
    ).
parent_value(view(Entries, PV), Phase, X, V) :-
    (   member(E, Entries), E = e(Phase, X, _, _, _)
    ->  force(E, PV, V)
    ;   missing(var(X, Phase))
    ).

%   missing(+Expr): Expr needs a data point there is none of: the evaluation fails, and
%   Expr is kept for the error of missing_as_error/1. Not an exception: throwing one cost
%   more than computing the row, and a missing point is common (a begin value not set
%   yet), so a row leaves out the outputs that need it by failing them.

missing(E) :-
    nb_setval(roll_missing_data, E),
    fail.

%   missing_as_error(:Goal): Goal, whose failure (a missing data point) is the existence
%   error error(existence_error(data, Expr), _) for those who need every value.

:- meta_predicate missing_as_error(0).

missing_as_error(Goal) :-
    (   call(Goal)
    ->  true
    ;   nb_getval(roll_missing_data, E),
        existence_error(data, E)
    ).

                 /*******************************
                 *        SUB-AUTOMATA          *
                 *******************************/

%   aggregate_value(+Aggregate, +Chains, +Body, +Scope, +PV, +Focus, +Expr, -Value): Body
%   over the runs of Chains; an aggregate over no run is missing data (the sum is 0).

aggregate_value(first, Cs, Body, S, PV, F, E, V) =>
    (   Cs = [C|_] -> focused(Body, C, S, PV, F, V) ; no_run(E) ).
aggregate_value(last, Cs, Body, S, PV, F, E, V) =>
    (   last(Cs, C) -> focused(Body, C, S, PV, F, V) ; no_run(E) ).
aggregate_value(nth(N), Cs, Body, S, PV, F, E, V) =>
    (   nth1(N, Cs, C) -> focused(Body, C, S, PV, F, V) ; no_run(E) ).
aggregate_value(Statistic, Cs, Body, S, PV, F, E, V) =>
    focused_numbers(Cs, Body, S, PV, F, Vs),
    (   statistic(Statistic, Vs, V0) -> V = V0 ; no_run(E) ).

no_run(E) :-
    missing(E).

focused(Body, Chain, Scope, PV, F, V) :-
    append(Chain, F, F1),
    eval(Body, Scope, PV, F1, V).

focused_numbers([], _, _, _, _, []).
focused_numbers([C|Cs], Body, Scope, PV, F, [V|Vs]) :-
    focused(Body, C, Scope, PV, F, V),
    must_be(number, V),
    focused_numbers(Cs, Body, Scope, PV, F, Vs).

%   sub_value(+PV, +Focus, +Path, +Phase, +X, +Expr, -V): X at Phase of the first run of
%   the sub-automaton at Path.

sub_value(PV, F, Path, Phase, X, E, V) :-
    sub_chains(PV, F, Path, Chains),
    (   Chains = [Chain|_],
        last(Chain, _-sub(_, _, _, _, _, Data)),
        memberchk(data(Phase, X, V0), Data)
    ->  V = V0
    ;   missing(E)
    ).

%   sub_chains(+PV, +Focus, +Path, -Chains): a chain for each run of the sub-automaton at
%   Path, the list Path-Run from the root's sub-automaton down to it; a focused path keeps
%   its run. The data of an abstract parent has no sub-automata; the view of a row of a
%   for_each experience (focused(Row, View)) keeps the runs of Row in focus.

sub_chains(data(Data), F, path(Path, _), Chains) :- !,
    chains(Data, [], Path, F, Chains, []).
sub_chains(focused(Row, PV), F, Path, Chains) :- !,   % the run a row is for, below F
    append(F, Row, F1),
    sub_chains(PV, F1, Path, Chains).
sub_chains(_, _, path(_, Sub), _) :- !,
    existence_error(sub_automaton, Sub).
sub_chains(_, _, unresolved(Sub), _) :-
    existence_error(sub_automaton, Sub).

%   chains(+Data, +Prefix, +Names, +Focus, -Chains, ?Tail): the chains of the runs of the
%   sub-automaton Names below Prefix, depth first in the order of Data. A plain recursion,
%   not findall/3: the runs are shared, not copied for every expression that names them.

chains(Data, Prefix, [Name|Rest], F, Chains, Tail) :-
    append(Prefix, [Name], Path),
    (   memberchk(Path-Run, F)
    ->  run_chains(Rest, Path, Run, F, Chains, Tail)
    ;   runs_chains(Data, Name, Rest, Path, F, Chains, Tail)
    ).

runs_chains([], _, _, _, _, Chains, Chains).
runs_chains([D|Data], Name, Rest, Path, F, Chains, Tail) :-
    (   D = sub(Name, _, _, _, _, _)
    ->  run_chains(Rest, Path, D, F, Chains, Chains1)
    ;   Chains = Chains1
    ),
    runs_chains(Data, Name, Rest, Path, F, Chains1, Tail).

run_chains([], Path, Run, _, [[Path-Run]|Tail], Tail) :- !.
run_chains(Rest, Path, Run, F, Chains, Tail) :-
    arg(6, Run, SubData),
    chains(SubData, Path, Rest, F, Below, []),
    prefixed(Below, Path-Run, Chains, Tail).

prefixed([], _, Chains, Chains).
prefixed([Chain|Chains], Link, [[Link|Chain]|Chains1], Tail) :-
    prefixed(Chains, Link, Chains1, Tail).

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

model_input_sources(Id, Sources) :-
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
    E = e(_, _, Program, Before, _),
    program_needs(Program, Before, Spec, Raw, Need).

%   program_needs(+Program, +Scope, +Spec, +Raw, -Need): as output_needs/5, for a compiled
%   expression; the data of sub-automata is sub-Expr, Expr as written.

program_needs(name(N), Scope, Spec, Raw, Need) :- !,
    once(( member(B, Scope), arg(2, B, N) )),
    B = e(_, _, Program, Before, _),
    program_needs(Program, Before, Spec, Raw, Need).
program_needs(data(X, Phase), _, Spec, Raw, Need) :- !,
    derived_def(Spec, Parent, _, _, _),
    (   Parent == Raw
    ->  Need = Phase-X
    ;   output_needs(Parent, Phase, X, Raw, Need)
    ).
program_needs(sub_data(_, _, _, E), _, _, _, sub-E) :- !.
program_needs(count(_, E), _, _, _, sub-E) :- !.
program_needs(aggregate(_, _, _, E), _, _, _, sub-E) :- !.
program_needs(if(C, A, B), Scope, Spec, Raw, Need) :- !,
    (   condition_needs(C, Scope, Spec, Raw, Need)
    ;   program_needs(A, Scope, Spec, Raw, Need)
    ;   program_needs(B, Scope, Spec, Raw, Need)
    ).
program_needs(function(_, Args), Scope, Spec, Raw, Need) :-
    member(A, Args),
    program_needs(A, Scope, Spec, Raw, Need).

condition_needs(C, Scope, Spec, Raw, Need) :-
    (   C = compare(_, A, B)
    ->  (   program_needs(A, Scope, Spec, Raw, Need)
        ;   program_needs(B, Scope, Spec, Raw, Need)
        )
    ;   C =.. [Op|Cs],
        memberchk(Op, [and, or, not]),
        member(C1, Cs),
        condition_needs(C1, Scope, Spec, Raw, Need)
    ).

%!  model_input(+ProblemId, +SourceValues, -Inputs) is det.
%
%   Inputs are the values of the input variables of learning problem ProblemId, in order,
%   computed through its chain of abstractions from SourceValues, a list Var-Value of begin
%   values of its raw experience (values as from Python, tuples allowed). Throws an
%   existence error if a needed value is missing.

model_input(Id, SourceValues, Inputs) :-
    problem_raw(Id, Raw, _),
    maplist(begin_data, SourceValues, RawData),
    chain_view(Id, Raw, data(RawData), view(Entries, PV)),
    reverse(Entries, InOrder),
    missing_as_error(force_begin(InOrder, PV, Inputs)).

force_begin([], _, []).
force_begin([E|Es], PV, Vs) :-
    (   arg(1, E, begin)
    ->  force(E, PV, V),
        Vs = [V|Vs1]
    ;   Vs = Vs1
    ),
    force_begin(Es, PV, Vs1).

begin_data(Pair, data(begin, Var, Value)) :-
    (   Pair = (Var - Value0) -> true
    ;   Pair = (Var = Value0) -> true
    ;   type_error(pair, Pair)
    ),
    event_value(Value0, Value).

chain_view(Spec, Raw, RawView, View) :-
    derived_def(Spec, Parent, _, _, _),
    (   Parent == Raw
    ->  PV = RawView
    ;   chain_view(Parent, Raw, RawView, PV)
    ),
    spec_view(Spec, PV, View).

                 /*******************************
                 *        MODEL OUTPUTS         *
                 *******************************/

%!  model_output(+ProblemId, +OutputValues, -Results) is det.
%
%   Results, a list Name-Value in the order of the output conversion of learning problem
%   ProblemId, are what its function returns for OutputValues, the list Var-Value of the
%   outputs its model predicted: output_conversion([speed = sqrt(vx * vx + vy * vy), ...])
%   is the back transformation of the paper's section 5.3, written in the spec because
%   abstractions cannot be inverted in general. Throws an existence error for an unknown
%   problem or a missing output.

model_output(Id, OutputValues, Results) :-
    (   learning_problem_results(Id, Conversions)
    ->  true
    ;   existence_error(learning_problem, Id)
    ),
    maplist(output_entry, OutputValues, Scope),
    missing_as_error(maplist(converted(Scope), Conversions, Results)).

output_entry(Pair, e(end, Var, value(Value), [], Value)) :-
    begin_data(Pair, data(begin, Var, Value)).

converted(Scope, Name-Expr, Name-Value) :-
    compile_expression(Expr, no_sub_automaton, Program),
    eval(Program, Scope, data([]), [], Value).

no_sub_automaton(_, _) :- fail.         % outputs have no sub-automata
