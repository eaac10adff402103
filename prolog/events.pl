:- module(roll_events,
          [ ingest_batch/2,             % +Run, +Events
            clear_run/1,                % +Run
            run/1,                      % ?Run
            task/6,                     % ?Run, ?Id, ?Parent, ?Kind, ?Name, ?Args
            task_begin/3,               % ?Run, ?Id, ?T
            task_end/4,                 % ?Run, ?Id, ?T, ?Outcome
            holds_at/4,                 % +Run, +Fluent, +T, -Value
            fluent_changes/3,           % +Run, +Fluent, -Changes
            local_at/5,                 % +Run, +Id, +Var, +T, -Value
            fluent_window/5,            % +Run, +Fluent, +T0, +T1, -Points
            fluent_changes_between/5,   % +Run, +Fluent, +After, +Before, -Changes
            local_window/6,             % +Run, +Id, +Var, +T0, +T1, -Points
            run_batches/3,              % +Run, -Generation, -LastBatch
            run_horizon/2,              % +Run, -T
            log_complete/1,             % +Run
            task_ended_in_batch/3,      % +Run, ?Batch, ?Id
            event_value/2,              % +PyValue, -Value
            py_value/2,                 % +Term, -PyTerm
            text_atom/2                 % +Text, -Atom
          ]).
:- autoload(library(error),
            [must_be/2, domain_error/2, type_error/2, instantiation_error/1]).
:- autoload(library(apply), [maplist/2, maplist/3]).
:- autoload(library(lists), [last/2]).

/** <module> The event store of a robot run

Events come from Python (janus-swi) in batches, as the tuples of docs/design.md: a Python
tuple arrives as a `-` term, a str as a Prolog string, None/True/False as @(none)/@(true)/
@(false). They are stored as facts keyed by the run:

    ?- ingest_batch(r1, [-("task_begin", 0.0, 1, @(none), "routine", "go2pose",
                           ["goal"-(-("pose", 1, 2, 0))]),
                         -("fluent", 0.0, "robot_pose", -("pose", 0, 0, 0)),
                         -("task_end", 4.5, 1, "succeeded")]),
       holds_at(r1, robot_pose, 1.0, P).
    P = pose(0, 0, 0).

Fluent and local variable changes are kept as *series*: the changes of one fluent (or of one
local of one task) numbered 0, 1, ... in time order, so holds_at/4 is a binary search over the
numbers (a few indexed lookups) instead of a scan. This relies on events being ingested in time
order, as the executor produces them.
*/

%!  task(?Run, ?Id, ?Parent, ?Kind, ?Name, ?Args) is nondet.
%!  task_begin(?Run, ?Id, ?T) is nondet.
%!  task_end(?Run, ?Id, ?T, ?Outcome) is nondet.
%
%   The task tree of a run, as facts: Parent is `none` or a task id, Kind and Name atoms,
%   Args a list Name=Value; Outcome is succeeded, aborted or failed(Class, Message) with
%   Message a string. task/6 facts are in begin order.

:- dynamic
    task/6,                 % task(Run, Id, Parent, Kind, Name, Args)
    task_begin/3,           % task_begin(Run, Id, T)
    task_end/4,             % task_end(Run, Id, T, Outcome)
    ended_in/3,             % ended_in(Run, Batch, Id)
    run_state/3,            % run_state(Run, Generation, LastBatch)
    horizon/2,              % horizon(Run, T): the time of the last event ingested
    fluent_series/3,        % fluent_series(Run, Fluent, Series)
    local_series/4,         % local_series(Run, Id, Var, Series)
    change/4.               % change(Series, I, T, Value): the I-th change (0-based)

%!  ingest_batch(+Run, +Events) is det.
%
%   Stores a batch of events of Run (an atom or a string). The batch is converted first and
%   stored afterwards, so a malformed event (a domain or type error) stores nothing.

ingest_batch(_, []) :- !.
ingest_batch(Run0, Events) :-
    text_atom(Run0, Run),
    must_be(list, Events),
    maplist(convert_event, Events, Converted),
    next_batch(Run, Batch),
    store_all(Converted, Run, Batch),
    last(Converted, LastEvent),
    arg(1, LastEvent, T),
    retractall(horizon(Run, _)),
    assertz(horizon(Run, T)).

store_all([], _, _).
store_all([E|Es], Run, Batch) :-
    store(E, Run, Batch),
    store_all(Es, Run, Batch).

next_batch(Run, Batch) :-
    (   retract(run_state(Run, Gen, Last))
    ->  Batch is Last + 1
    ;   flag(roll_run_generation, Gen, Gen + 1),
        Batch = 1
    ),
    assertz(run_state(Run, Gen, Batch)).

%   convert_event(+PyEvent, -Event): the tuple as a term with atoms and converted values.
%   Written with plain tests rather than must_be/2: this runs once an event, and a bad
%   event is reported whole, which says more than the type of one of its elements.

convert_event(E, Event) :-
    (   compound(E),
        compound_name_arguments(E, -, [Type0|Args]),
        text(Type0),
        atom_string(Type, Type0),
        event_args(Type, Args, Event0)
    ->  Event = Event0
    ;   domain_error(roll_event, E)
    ).

event_args(task_begin, [T, Id, Parent0, Kind0, Name0, Args0],
           task_begin(T, Id, Parent, Kind, Name, Args)) :-
    number(T), integer(Id),
    parent_id(Parent0, Parent),
    text_atom(Kind0, Kind), text_atom(Name0, Name),
    is_list(Args0), maplist(task_arg, Args0, Args).
event_args(task_end, [T, Id, Outcome0], task_end(T, Id, Outcome)) :-
    number(T), integer(Id),
    outcome(Outcome0, Outcome).
event_args(fluent, [T, Name0, Value0], fluent(T, Name, Value)) :-
    number(T), text(Name0), atom_string(Name, Name0),
    event_value(Value0, Value).
event_args(local, [T, Id, Name0, Value0], local(T, Id, Name, Value)) :-
    number(T), integer(Id), text(Name0), atom_string(Name, Name0),
    event_value(Value0, Value).

parent_id(P0, P) :- ( P0 == @(none) ; P0 == none ), !, P = none.
parent_id(P, P) :- integer(P).

task_arg(Name0-Value0, Name=Value) :- text(Name0), atom_string(Name, Name0), event_value(Value0, Value).
task_arg(Name0=Value0, Name=Value) :- text(Name0), atom_string(Name, Name0), event_value(Value0, Value).

outcome(-(Failed, Class0, Message0), failed(Class, Message)) :-
    text(Failed), atom_string(failed, Failed),
    text(Class0), atom_string(Class, Class0),
    text(Message0), atom_string(Message0, Message1), string(Message1), !,
    Message = Message1.
outcome(O0, O) :-
    text(O0), atom_string(O, O0),
    memberchk(O, [succeeded, aborted]).

text(X) :- ( string(X) -> true ; atom(X) ).

%!  event_value(+PyValue, -Value) is det.
%
%   Converts a value as janus-swi delivers it: strings become atoms, @(none)/@(true)/@(false)
%   the atoms none/true/false, a tuple `-(Functor, Arg, ...)` whose first element is text
%   the compound Functor(Arg, ...) (a 1-tuple the atom), lists element by element. A tuple
%   whose first element is not text stays a `-` term with converted elements; other compounds
%   are taken as converted already, so the conversion is idempotent. Throws an
%   instantiation error on an unbound value.

event_value(V0, V) :-                   % if-then-else: twice as fast as guards here
    (   number(V0) -> V = V0
    ;   string(V0) -> atom_string(V, V0)
    ;   atom(V0) -> V = V0
    ;   var(V0) -> instantiation_error(V0)
    ;   is_list(V0) -> maplist(event_value, V0, V)
    ;   compound_value(V0, V)
    ).

compound_value(@(C), V) :- memberchk(C, [none, true, false]), !, V = C.
compound_value(V0, V) :-
    compound_name_arguments(V0, Name, Args0),
    (   Name == (-), Args0 = [F0|FArgs0], text(F0)
    ->  atom_string(F, F0),
        maplist(event_value, FArgs0, FArgs),
        compound_or_atom(V, F, FArgs)
    ;   Name == (-)
    ->  maplist(event_value, Args0, Args),
        compound_name_arguments(V, -, Args)
    ;   V = V0
    ).

compound_or_atom(F, F, []) :- !.
compound_or_atom(V, F, Args) :- compound_name_arguments(V, F, Args).

%   store(+Event, +Run, +Batch): asserts one event. A series is named by an atom of its
%   own, roll_series_N, and the number of its next change is kept in the flag of that name,
%   so a change costs one indexed lookup, one flag update and one assertz.

store(task_begin(T, Id, Parent, Kind, Name, Args), Run, _) :-
    assertz(task(Run, Id, Parent, Kind, Name, Args)),
    assertz(task_begin(Run, Id, T)).
store(task_end(T, Id, Outcome), Run, Batch) :-
    assertz(task_end(Run, Id, T, Outcome)),
    assertz(ended_in(Run, Batch, Id)).
store(fluent(T, Name, Value), Run, _) :-
    (   fluent_series(Run, Name, Series)
    ->  true
    ;   new_series(Series),
        assertz(fluent_series(Run, Name, Series))
    ),
    add_change(Series, T, Value).
store(local(T, Id, Name, Value), Run, _) :-
    (   local_series(Run, Id, Name, Series)
    ->  true
    ;   new_series(Series),
        assertz(local_series(Run, Id, Name, Series))
    ),
    add_change(Series, T, Value).

new_series(Series) :-
    flag(roll_series, N, N + 1),
    format(atom(Series), 'roll_series_~d', [N]),
    set_flag(Series, 0).

add_change(Series, T, Value) :-        % get/set_flag: flag/3 takes a mutex, 4 times slower
    get_flag(Series, N),
    assertz(change(Series, N, T, Value)),
    N1 is N + 1,
    set_flag(Series, N1).

%!  holds_at(+Run, +Fluent, +T, -Value) is semidet.
%
%   Value is the value of the latest change of Fluent at or before T. Fails if Fluent did not
%   change at or before T.

holds_at(Run0, Fluent0, T, Value) :-
    text_atom(Run0, Run), text_atom(Fluent0, Fluent), must_be(number, T),
    (   fluent_series(Run, Fluent, Series)
    ->  latest(Series, T, Value)
    ).

%!  fluent_changes(+Run, +Fluent, -Changes) is det.
%
%   Changes is the list T-Value of every change of Fluent in Run, in time order; [] for a
%   fluent that never changed.

fluent_changes(Run0, Fluent0, Changes) :-
    text_atom(Run0, Run), text_atom(Fluent0, Fluent),
    (   fluent_series(Run, Fluent, Series)
    ->  findall(T-Value, change(Series, _, T, Value), Changes)
    ;   Changes = []
    ).

%!  fluent_changes_between(+Run, +Fluent, +After, +Before, -Changes) is det.
%
%   Changes, a list T-Value in time order, are the changes of Fluent with After < T < Before.
%   After `none` is before every change, Before `inf` after every change. A binary search
%   finds the first, so the cost is that of the changes returned.

fluent_changes_between(Run0, Fluent0, After, Before, Changes) :-
    text_atom(Run0, Run), text_atom(Fluent0, Fluent),
    (   fluent_series(Run, Fluent, Series),
        first_after(Series, After, First)
    ->  get_flag(Series, N),
        Hi is N - 1,
        changes_before(Series, First, Hi, Before, Changes)
    ;   Changes = []
    ).

%   first_after(+Series, +T, -I): I is the number of the first change later than T; fails
%   if there is none.

first_after(Series, none, 0) :- !,
    get_flag(Series, N), N > 0.
first_after(Series, T, I) :-
    get_flag(Series, N),
    N > 0,
    Hi is N - 1,
    change_at(Series, Hi, TLast, _),
    TLast > T,
    (   change_at(Series, 0, T0, _), T0 > T
    ->  I = 0
    ;   last_at_or_before(Series, T, 0, Hi, J),
        I is J + 1
    ).

changes_before(Series, I, Hi, Before, Changes) :-
    (   I =< Hi,
        change_at(Series, I, T, V),
        ( Before == inf -> true ; T < Before )
    ->  Changes = [T-V|Rest],
        I1 is I + 1,
        changes_before(Series, I1, Hi, Before, Rest)
    ;   Changes = []
    ).

%!  local_at(+Run, +Id, +Var, +T, -Value) is semidet.
%
%   Value is the latest change of the local variable Var of task Id at or before T, else the
%   task's argument Var. Fails if there is neither.

local_at(Run0, Id, Var0, T, Value) :-
    text_atom(Run0, Run), text_atom(Var0, Var), must_be(number, T),
    (   local_series(Run, Id, Var, Series),
        latest(Series, T, Value0)
    ->  Value = Value0
    ;   task(Run, Id, _, _, _, Args),
        memberchk(Var=Value, Args)
    ).

%!  fluent_window(+Run, +Fluent, +T0, +T1, -Points) is det.
%
%   Points, a list T-Value in time order, is the course of Fluent over [T0, T1]: the value
%   holding at T0 (stamped T0) if there is one, then every change with T0 < T =< T1. A
%   binary search finds the start, so the cost is that of the changes in the window.

fluent_window(Run0, Fluent0, T0, T1, Points) :-
    text_atom(Run0, Run), text_atom(Fluent0, Fluent),
    must_be(number, T0), must_be(number, T1),
    (   fluent_series(Run, Fluent, Series)
    ->  series_between(Series, T0, T1, Points)
    ;   Points = []
    ).

%!  local_window(+Run, +Id, +Var, +T0, +T1, -Points) is det.
%
%   As fluent_window/5 for the local variable Var of task Id; before its first change the
%   task's argument Var (if any) is its value.

local_window(Run0, Id, Var0, T0, T1, Points) :-
    text_atom(Run0, Run), text_atom(Var0, Var),
    must_be(number, T0), must_be(number, T1),
    (   local_series(Run, Id, Var, Series)
    ->  series_between(Series, T0, T1, Points0)
    ;   Points0 = []
    ),
    (   Points0 \= [T0-_|_],
        task(Run, Id, _, _, _, Args),
        memberchk(Var=Arg, Args)
    ->  Points = [T0-Arg|Points0]
    ;   Points = Points0
    ).

series_between(Series, T0, T1, Points) :-
    get_flag(Series, N),
    Hi is N - 1,
    (   N > 0, change_at(Series, 0, TFirst, _), TFirst =< T0
    ->  last_at_or_before(Series, T0, 0, Hi, I),
        change_at(Series, I, _, V),
        Points = [T0-V|Rest],
        Next is I + 1
    ;   Points = Rest,
        Next = 0
    ),
    changes_up_to(Series, Next, Hi, T1, Rest).

changes_up_to(Series, I, Hi, T1, Points) :-
    (   I =< Hi,
        change_at(Series, I, T, V),
        T =< T1
    ->  Points = [T-V|Rest],
        I1 is I + 1,
        changes_up_to(Series, I1, Hi, T1, Rest)
    ;   Points = []
    ).

%   latest(+Series, +T, -Value): the last change with time =< T, by binary search over the
%   change numbers (times increase with the numbers; equal times keep their order).

latest(Series, T, Value) :-
    get_flag(Series, N),
    change_at(Series, 0, T0, _),
    T0 =< T,
    Hi is N - 1,
    last_at_or_before(Series, T, 0, Hi, I),
    change_at(Series, I, _, Value).

change_at(Series, I, T, Value) :-       % (Series, I) is a key: no choice point
    change(Series, I, T, Value), !.

last_at_or_before(_, _, Lo, Lo, I) :- !, I = Lo.
last_at_or_before(Series, T, Lo, Hi, I) :-          % invariant: time(Lo) =< T
    Mid is (Lo + Hi + 1) // 2,
    change_at(Series, Mid, TMid, _),
    (   TMid =< T
    ->  last_at_or_before(Series, T, Mid, Hi, I)
    ;   Hi1 is Mid - 1,
        last_at_or_before(Series, T, Lo, Hi1, I)
    ).

%!  run_horizon(+Run, -T) is semidet.
%
%   T is the time of the last event of Run ingested so far: whatever ends before T is
%   complete, since events arrive in time order; `inf` after log_complete/1.

run_horizon(Run0, T) :-
    text_atom(Run0, Run),
    horizon(Run, T).

%!  log_complete(+Run) is det.
%
%   Says that no more events of Run are coming for now (the plan ended, the log was read to
%   its end): everything that ended is complete. The next batch sets the horizon again.

log_complete(Run0) :-
    text_atom(Run0, Run),
    (   run_state(Run, _, _)
    ->  next_batch(Run, _)              % an empty batch, so new episodes are looked for
    ;   true
    ),
    retractall(horizon(Run, _)),
    assertz(horizon(Run, inf)).

%!  run(?Run) is nondet.
%
%   Run has ingested at least one non-empty batch.

run(Run) :-
    run_state(Run, _, _).

%!  run_batches(+Run, -Generation, -LastBatch) is semidet.
%
%   LastBatch is the number of the last batch of Run (batches count from 1). Generation is
%   unique to this life of Run: it changes when Run is cleared and ingested again, so those
%   who remember batch numbers know when to forget them. Fails for an unknown run.

run_batches(Run0, Generation, LastBatch) :-
    text_atom(Run0, Run),
    run_state(Run, Generation, LastBatch).

%!  task_ended_in_batch(+Run, ?Batch, ?Id) is nondet.
%
%   Task Id of Run ended in batch number Batch.

task_ended_in_batch(Run0, Batch, Id) :-
    text_atom(Run0, Run),
    ended_in(Run, Batch, Id).

%!  clear_run(+Run) is det.
%
%   Removes every event of Run.

clear_run(Run0) :-
    text_atom(Run0, Run),
    forall(retract(fluent_series(Run, _, S)), clear_series(S)),
    forall(retract(local_series(Run, _, _, S)), clear_series(S)),
    retractall(task(Run, _, _, _, _, _)),
    retractall(task_begin(Run, _, _)),
    retractall(task_end(Run, _, _, _)),
    retractall(ended_in(Run, _, _)),
    retractall(run_state(Run, _, _)),
    retractall(horizon(Run, _)).

clear_series(S) :-
    retractall(change(S, _, _, _)),
    set_flag(S, 0).

%!  py_value(+Term, -PyTerm) is det.
%
%   Converts a term into the shape janus-swi turns into Python values: a compound
%   f(A, ...) becomes the tuple term `-(f, A, ...)`, so pose(1, 2, 0) reaches Python as
%   ('pose', 1, 2, 0); the atoms none, true and false become @(none), @(true) and @(false)
%   (None, True, False) so booleans survive the round trip; other atoms, numbers, strings
%   and lists (element by element) stay. A `-` term is a tuple already: only its elements
%   are converted, so pairs Name-Value stay pairs, and @(none) etc. stay. Throws an
%   instantiation error on an unbound (part of) Term.

py_value(V, _), var(V) => instantiation_error(V).
py_value(V, P), atom(V), memberchk(V, [none, true, false]) => P = @(V).
py_value(@(C), P), atom(C) => P = @(C).
py_value(V, P), atomic(V) => P = V.
py_value(V, P), is_list(V) => maplist(py_value, V, P).
py_value(V, P), compound_name_arguments(V, -, Args) =>
    maplist(py_value, Args, PArgs),
    compound_name_arguments(P, -, PArgs).
py_value(V, P) =>
    compound_name_arguments(V, F, Args),
    maplist(py_value, Args, PArgs),
    compound_name_arguments(P, -, [F|PArgs]).

%!  text_atom(+Text, -Atom) is det.
%
%   Atom is Text (an atom or a string, as names arrive from Python). Throws a type error
%   for anything else.

text_atom(A0, A), atom(A0) => A = A0.
text_atom(S, A), string(S) => atom_string(A, S).
text_atom(X, _) => must_be(nonvar, X), type_error(text, X).
