:- module(roll_events,
          [ ingest_batch/2,             % +Run, +Events
            ingest_batch/3,             % +Run, +Events, -Problems
            clear_run/1,                % +Run
            forget_before/2,            % +Run, +T
            run/1,                      % ?Run
            task/6,                     % ?Run, ?Id, ?Parent, ?Kind, ?Name, ?Args
            task_begin/3,               % ?Run, ?Id, ?T
            task_end/4,                 % ?Run, ?Id, ?T, ?Outcome
            child_task/4,               % ?Run, ?Parent, ?N, ?Id
            running_task/2,             % ?Run, ?Id
            task_begun_between/4,       % +Run, +T0, +T1, -Id
            unfinished_task/2,          % ?Run, ?Id
            holds_at/4,                 % +Run, +Fluent, +T, -Value
            fluent_changes/3,           % +Run, +Fluent, -Changes
            fluent_changes_between/5,   % +Run, +Fluent, +After, +Before, -Changes
            local_at/5,                 % +Run, +Id, +Var, +T, -Value
            fluent_window/5,            % +Run, +Fluent, +T0, +T1, -Points
            local_window/6,             % +Run, +Id, +Var, +T0, +T1, -Points
            fluent_samples/4,           % +Run, +Fluent, +Times, -Samples
            local_samples/5,            % +Run, +Id, +Var, +Times, -Samples
            run_batches/3,              % +Run, -Generation, -LastBatch
            run_horizon/2,              % +Run, -T
            log_complete/1,             % +Run
            complete_before/2,          % +Run, +T
            task_ended_in_batch/3,      % +Run, ?Batch, ?Id
            store_size/2,               % +Run, -Counts
            event_value/2,              % +PyValue, -Value
            py_value/2,                 % +Term, -PyTerm
            text_atom/2                 % +Text, -Atom
          ]).
:- autoload(library(error),
            [must_be/2, domain_error/2, type_error/2, instantiation_error/1]).
:- autoload(library(apply), [maplist/2, maplist/3, foldl/4]).
:- autoload(library(lists), [member/2, append/3]).
:- autoload(library(pairs), [pairs_keys_values/3]).
:- autoload(library(aggregate), [aggregate_all/3]).

/** <module> The event store of a robot run

Events come from Python (janus-swi) in batches, as the tuples of docs/design.md: a Python
tuple arrives as a `-` term, a str as an atom (or a string), None/True/False as
@(none)/@(true)/@(false). They are stored keyed by the run:

    ?- ingest_batch(r1, [-("task_begin", 0.0, 1, @(none), "routine", "go2pose",
                           ["goal"-(-("pose", 1, 2, 0))]),
                         -("fluent", 0.0, "robot_pose", -("pose", 0, 0, 0)),
                         -("task_end", 4.5, 1, "succeeded")]),
       holds_at(r1, robot_pose, 1.0, P).
    P = pose(0, 0, 0).

## Storage

Fluent and local variable changes are kept as *series*: the changes of one fluent (or of one
local of one task) in time order. A batch adds *chunks* of at most 32 changes to each series
it changes, facts holding their times and values as two compound terms, so ingesting costs
one pass over the batch, a sort of the changes by series and two assertz a chunk, not one a
change. The changes of the batch's first fluent (in a robot's log the pose, nine events in
ten) are put aside during the pass, in order, so they are not sorted, and a full chunk of
them is cut off by one head unification. Chunks are numbered, so holds_at/4 is a search over
the chunks and then inside one (arg/3), a few indexed lookups.

Values are stored as janus delivers them and decoded by event_value/2 when read: decoding
every pose at ingest costs as much as storing it, and most changes are never read.

## Time order

Events must come in time order, as the executor produces them: each batch is checked. An
event earlier than the one before it, a task that begins twice, ends twice or ends without
having begun, and a change repeated with the same time and value are not stored, and come
back as Problems (ingest_batch/3), so nothing is recognised from them silently. An event
that is not an event at all (a malformed tuple) refuses the batch whole. An error while a
batch is stored (a resource error) leaves the store consistent: what was stored of the
batch stays, counted, and the next batch is stored after it (recount_chunks/1); a task end
it stored completes as any other (pend_unfinished_ends/1).

## Forgetting

forget_before/2 drops what lies wholly before a time: chunks of series (keeping the one that
gives the value holding then), and the tasks that ended before it with their locals. The
observer calls it with the earliest time an open episode can still need (roll_retention),
so a run of hours holds a bounded amount.
*/

%!  task(?Run, ?Id, ?Parent, ?Kind, ?Name, ?Args) is nondet.
%!  task_begin(?Run, ?Id, ?T) is nondet.
%!  task_end(?Run, ?Id, ?T, ?Outcome) is nondet.
%
%   The task tree of a run, as facts: Parent is `none` or a task id, Kind and Name atoms,
%   Args a list Name=Value; Outcome is succeeded, aborted or failed(Class, Message) with
%   Message a string. task/6 facts are in begin order.

%!  child_task(?Run, ?Parent, ?N, ?Id) is nondet.
%
%   Id is the N-th child (from 1, in begin order) of task Parent; the positions are given
%   when the tasks begin, so they stay right when earlier children are forgotten.

%!  running_task(?Run, ?Id) is nondet.
%
%   Task Id has begun and not ended.

%!  unfinished_task(?Run, ?Id) is nondet.
%
%   Task Id is running, or ended at the horizon's instant: its episode is still to come.

unfinished_task(Run, Id) :- running_task(Run, Id).
unfinished_task(Run, Id) :- pending_end(Run, Id, _).

:- dynamic
    task/6,                 % task(Run, Id, Parent, Kind, Name, Args)
    task_begin/3,           % task_begin(Run, Id, T)
    task_end/4,             % task_end(Run, Id, T, Outcome)
    child_task/4,           % child_task(Run, Parent, N, Id)
    children/3,             % children(Run, Parent, Count)
    running_task/2,         % running_task(Run, Id)
    begun_in_bucket/3,      % begun_in_bucket(Run, Bucket, Id): see task_begun_between/4
    ended_in/3,             % ended_in(Run, Batch, Id): complete, see set_horizon/3
    pending_end/3,          % pending_end(Run, Id, T): ended at the horizon's instant
    run_state/3,            % run_state(Run, Generation, LastBatch)
    horizon/2,              % horizon(Run, T): the time of the last event ingested
    fluent_series/3,        % fluent_series(Run, Fluent, Series)
    local_series/4,         % local_series(Run, Id, Var, Series)
    first_chunk/2,          % first_chunk(Series, K): chunks before K are forgotten
    chunk_span/4,           % chunk_span(Series, K, T0, T1): the times of chunk K
    chunk/4,                % chunk(Series, K, Times, Values)
    chunk_count/2.          % chunk_count(Series, N): chunks 0..N-1 have been added

%   Arithmetic from here on is compiled inline (flag optimise, which stays within this
%   file): storing a batch compares the time of every event, and a lookup computes its
%   way through the chunks.

:- set_prolog_flag(optimise, true).

%!  ingest_batch(+Run, +Events) is det.
%!  ingest_batch(+Run, +Events, -Problems) is det.
%
%   Stores a batch of events of Run (an atom or a string). Problems lists the events not
%   stored and why: out_of_order(Event, After), duplicate(Event) and
%   unknown_task(Event); ingest_batch/2 prints them as warnings. Throws a domain error for
%   a malformed event, storing nothing of the batch.

ingest_batch(Run, Events) :-
    ingest_batch(Run, Events, Problems),
    forall(member(P, Problems), print_message(warning, roll_event_problem(Run, P))).

ingest_batch(_, [], []) :- !.
ingest_batch(Run, Events, Problems) :-
    must_be(list, Events),
    start_time(Run, Start),
    main_fluent(Events, Main),
    series_last_change(Run, Main, Previous),
    split_events(Events, Start, Last, Main, Previous, Mains, Duplicates,
                 Changes, TaskEvents, Problems, Problems1),
    next_batch(Run, Batch),
    catch(( store_task_events(TaskEvents, Run, Ends, Problems1, Problems2),
            keysort(Changes, Sorted),
            store_series(Sorted, main(Main, Mains, Duplicates), Run, Problems2, [])
          ),
          Error,
          ( recount_chunks(Run), pend_unfinished_ends(Run), throw(Error) )),
    set_horizon(Run, Last, Batch, Ends).

%   set_horizon(+Run, +T, +Batch): everything before T is in. A task that ended before T
%   is complete: it counts as ended in Batch (task_ended_in_batch/3). Until then more
%   events at its end instant may come (a batch may end inside an instant), so its
%   episode waits, as an interval of an invariant does. set_horizon/4 is given the ends
%   stored by Batch too, Id-T in order: those before T are complete at once, with no
%   pending_end/3 fact asserted and retracted, in the order they would have had.

set_horizon(Run, T, Batch) :-
    set_horizon(Run, T, Batch, []).

set_horizon(Run, T, Batch, Ends) :-
    retractall(horizon(Run, _)),
    assertz(horizon(Run, T)),
    forall(( pending_end(Run, Id, TE), before_horizon(TE, T) ),
           ( retract(pending_end(Run, Id, TE)),
             assertz(ended_in(Run, Batch, Id)) )),
    batch_ends(Ends, Run, T, Batch).

batch_ends([], _, _, _).
batch_ends([Id-TE|Ends], Run, T, Batch) :-
    (   before_horizon(TE, T)
    ->  assertz(ended_in(Run, Batch, Id))
    ;   assertz(pending_end(Run, Id, TE))
    ),
    batch_ends(Ends, Run, T, Batch).

before_horizon(TE, T) :- ( T == inf -> true ; TE < T ).

%   start_time(+Run, -T): no event of the next batch may be earlier than T.

start_time(Run, T) :-
    (   horizon(Run, H), H \== inf -> T = H
    ;   completed_at(Run, H) -> T = H
    ;   T = -1.0Inf
    ).

%   main_fluent(+Events, -Main): the fluent of the batch's first fluent change. In a robot's
%   log one fluent (the pose) makes nine changes in ten and comes first at its instants:
%   split_events/11 puts its changes aside in their order, so they need no key and no sort.
%   Which fluent is chosen changes only the speed, never what is stored or reported; with no
%   fluent change Main is a term no name equals.

main_fluent([], none()).
main_fluent([E|Es], Main) :-
    (   E = -(fluent, _, F, _), atom(F)
    ->  Main = F
    ;   main_fluent(Es, Main)
    ).

%   series_last_change(+Run, +Fluent, -Previous): the last change stored of Fluent, T-Value,
%   or none.

series_last_change(Run, Fluent, Previous) :-
    (   atom(Fluent), fluent_series(Run, Fluent, Series)
    ->  last_change(Series, Previous)
    ;   Previous = none
    ).

%   split_events(+Events, +Prev, -Last, +Main, +MainPrev, -Mains, -Duplicates, -Changes,
%   -TaskEvents, -Problems, ?Tail): one pass that checks the order and takes each event
%   apart. The changes of the main fluent become Mains, T-Value in order (MainPrev, T-Value
%   or none, is the last one kept: a change repeating it is one of Duplicates); the other
%   changes become Key-(T-Value) with Key the fluent's name or l(Task, Var); task events
%   stay in order. The first two branches are the events as janus delivers them (names as
%   atoms), nine in ten of a robot's log, taken apart without a call; split_event/4 takes
%   the rest.

split_events([], Prev, Prev, _, _, [], [], [], [], Ps, Ps).
split_events([E|Es], Prev, Last, Main, MainPrev, Ms, Ds, Cs, Ts, Ps, Tail) :-
    (   E = -(fluent, T, F, V), F == Main, number(T), T >= Prev,
        \+ MainPrev = T-_                     % not at the instant of the last one kept
    ->  Change = T-V,
        Ms = [Change|Ms1],
        split_events(Es, T, Last, Main, Change, Ms1, Ds, Cs, Ts, Ps, Tail)
    ;   E = -(local, T, Id, Var, V), atom(Var), integer(Id), number(T), T >= Prev
    ->  Cs = [l(Id, Var)-(T-V)|Cs1],
        split_events(Es, T, Last, Main, MainPrev, Ms, Ds, Cs1, Ts, Ps, Tail)
    ;   split_event(E, Prev, Now, Part),
        (   Part = change(Key-(T-V)), Key == Main
        ->  main_change(MainPrev, T, V, Main, MainPrev1, Ms, Ms1, Ds, Ds1),
            split_events(Es, Now, Last, Main, MainPrev1, Ms1, Ds1, Cs, Ts, Ps, Tail)
        ;   add_part(Part, Cs, Cs1, Ts, Ts1, Ps, Ps1),
            split_events(Es, Now, Last, Main, MainPrev, Ms, Ds, Cs1, Ts1, Ps1, Tail)
        )
    ).

%   main_change(+MainPrev, +T, +V, +Main, -MainPrev1, ...): a change of the main fluent at
%   the instant of the last one kept: a repeated event if its value is that one's too.

main_change(MainPrev, T, V, Main, MainPrev1, Ms, Ms1, Ds, Ds1) :-
    (   MainPrev = T0-V0, T0 == T, V0 == V
    ->  MainPrev1 = MainPrev, Ms = Ms1,
        Ds = [duplicate(-(fluent, T, Main, V))|Ds1]
    ;   MainPrev1 = T-V, Ms = [T-V|Ms1], Ds = Ds1
    ).

%   split_event(+Event, +Prev, -Now, -Part): Part is change(Key-(T-Value)), task(TaskEvent)
%   or, for an event earlier than Prev, problem(out_of_order(Event, Prev)). Throws a domain
%   error for a malformed event.

split_event(E, Prev, Now, Part) :-
    (   event_parts(E, T, Part0)
    ->  true
    ;   domain_error(roll_event, E)
    ),
    (   T >= Prev
    ->  Now = T, Part = Part0
    ;   Now = Prev, Part = problem(out_of_order(E, Prev))
    ).

event_parts(-(fluent, T, F, V), T, change(F-(T-V))) :-
    atom(F), number(T), !.
event_parts(-(local, T, Id, Var, V), T, change(l(Id, Var)-(T-V))) :-
    atom(Var), integer(Id), number(T), !.
event_parts(E, T, Part) :-
    take_apart(E, T, Part).

add_part(change(C), [C|Cs], Cs, Ts, Ts, Ps, Ps).
add_part(task(E), Cs, Cs, [E|Ts], Ts, Ps, Ps).
add_part(problem(P), Cs, Cs, Ts, Ts, [P|Ps], Ps).

take_apart(E, T, Part) :-
    compound(E),
    compound_name_arguments(E, -, [Type0, T|Args]),
    number(T),
    text_atom_or_fail(Type0, Type),
    event_part(Type, [T|Args], Part).

event_part(fluent, [T, Name, V], change(F-(T-V))) :- !,
    text_atom_or_fail(Name, F).
event_part(local, [T, Id, Name, V], change(l(Id, Var)-(T-V))) :- !,
    integer(Id),
    text_atom_or_fail(Name, Var).
event_part(Type, Args, task(Event)) :-
    task_event(Type, Args, Event).

task_event(task_begin, [T, Id, Parent0, Kind0, Name0, Args0],
           task_begin(T, Id, Parent, Kind, Name, Args)) :-
    integer(Id),
    parent_id(Parent0, Parent),
    text_atom_or_fail(Kind0, Kind), text_atom_or_fail(Name0, Name),
    is_list(Args0), maplist(task_arg, Args0, Args).
task_event(task_end, [T, Id, Outcome0], task_end(T, Id, Outcome)) :-
    integer(Id),
    outcome(Outcome0, Outcome).

parent_id(P0, P) :- ( P0 == @(none) ; P0 == none ), !, P = none.
parent_id(P, P) :- integer(P).

task_arg(Name0-Value0, Name=Value) :- text_atom_or_fail(Name0, Name), event_value(Value0, Value).
task_arg(Name0=Value0, Name=Value) :- text_atom_or_fail(Name0, Name), event_value(Value0, Value).

outcome(-(Failed, Class0, Message0), failed(Class, Message)) :-
    text_atom_or_fail(Failed, failed),
    text_atom_or_fail(Class0, Class),
    text(Message0), !,
    atom_string(Message0, Message).
outcome(O0, O) :-
    text_atom_or_fail(O0, O),
    memberchk(O, [succeeded, aborted]).

text(X) :- ( atom(X) -> true ; string(X) ).

text_atom_or_fail(X, A) :- ( atom(X) -> A = X ; string(X) -> atom_string(A, X) ).

next_batch(Run, Batch) :-
    (   retract(run_state(Run, Gen, Last))
    ->  Batch is Last + 1
    ;   flag(roll_run_generation, Gen, Gen + 1),
        Batch = 1
    ),
    assertz(run_state(Run, Gen, Batch)).

                 /*******************************
                 *            TASKS             *
                 *******************************/

%   store_task_events(+TaskEvents, +Run, -Ends, -Problems, ?Tail): Ends, Id-T, are the
%   tasks that ended, for set_horizon/4.

store_task_events([], _, [], Ps, Ps).
store_task_events([E|Es], Run, Ends, Ps0, Ps) :-
    (   task_problem(E, Run, Problem)
    ->  Ps0 = [Problem|Ps1], Ends = Ends1
    ;   store_task_event(E, Run, Ends, Ends1),
        Ps0 = Ps1
    ),
    store_task_events(Es, Run, Ends1, Ps1, Ps).

task_problem(task_begin(T, Id, P, K, N, A), Run, duplicate(E)) :-
    task(Run, Id, _, _, _, _), !,
    E = task_begin(T, Id, P, K, N, A).
task_problem(task_end(T, Id, O), Run, Problem) :-
    (   task_end(Run, Id, _, _)
    ->  Problem = duplicate(task_end(T, Id, O))
    ;   \+ task_begin(Run, Id, _)
    ->  Problem = unknown_task(task_end(T, Id, O))
    ).

store_task_event(task_begin(T, Id, Parent, Kind, Name, Args), Run, Ends, Ends) :-
    assertz(task(Run, Id, Parent, Kind, Name, Args)),
    assertz(task_begin(Run, Id, T)),
    bucket(T, Bucket),
    assertz(begun_in_bucket(Run, Bucket, Id)),
    assertz(running_task(Run, Id)),
    (   Parent == none
    ->  true
    ;   next_child(Run, Parent, N),
        assertz(child_task(Run, Parent, N, Id))
    ).
store_task_event(task_end(T, Id, Outcome), Run, [Id-T|Ends], Ends) :-
    assertz(task_end(Run, Id, T, Outcome)),
    retractall(running_task(Run, Id)).

%!  task_begun_between(+Run, +T0, +T1, -Id) is nondet.
%
%   Id is a task of Run that began in [T0, T1], in begin order. Tasks are indexed by the
%   bucket of 10 s their begin falls in, so the cost is that of the tasks near the span,
%   not of the run.

task_begun_between(Run, T0, T1, Id) :-
    bucket(T0, B0),
    bucket(T1, B1),
    between(B0, B1, B),
    begun_in_bucket(Run, B, Id),
    task_begin(Run, Id, T),
    T >= T0, T =< T1.

bucket(T, B) :- B is floor(T / 10).

next_child(Run, Parent, N) :-
    (   retract(children(Run, Parent, N0)) -> N is N0 + 1 ; N = 1 ),
    assertz(children(Run, Parent, N)).

                 /*******************************
                 *            SERIES            *
                 *******************************/

%   store_series(+SortedChanges, +Main, +Run, -Problems, ?Tail): the changes of each series
%   in chunks, in one pass over the sorted changes. Main is main(Fluent, Changes,
%   Duplicates), what split_events/11 put aside, stored in its place in the order of the
%   keys so that the problems come in the same order whichever fluent is the main one; then
%   `done`.

store_series([], Main, Run, Ps0, Ps) :-
    store_main(Main, Run, Ps0, Ps).
store_series([Key-Change|Cs], Main, Run, Ps0, Ps) :-
    (   Main = main(Fluent, _, _), Fluent @< Key
    ->  store_main(Main, Run, Ps0, Ps1),
        store_series([Key-Change|Cs], done, Run, Ps1, Ps)
    ;   series_of(Key, Run, Series, K0, Previous),
        chunk_size(Size),
        series_chunks([Key-Change|Cs], Key, Series, Previous, Size, K0, K, Rest, Ps0, Ps1),
        set_chunk_count(Series, K0, K),
        store_series(Rest, Main, Run, Ps1, Ps)
    ).

store_main(done, _, Ps, Ps).
store_main(main(Fluent, Changes, Duplicates), Run, Ps0, Ps) :-
    append(Duplicates, Ps, Ps0),
    (   Changes == []
    ->  true
    ;   series_of(Fluent, Run, Series, K0, _),
        main_chunks(Changes, Series, K0, K),
        set_chunk_count(Series, K0, K)
    ).

%   series_of(+Key, +Run, -Series, -Count, -Previous): the series of Key, made if new, the
%   number of its chunks and its last change (T-Value, or none).

series_of(l(Id, Var), Run, Series, Count, Previous) :- !,
    (   local_series(Run, Id, Var, S)
    ->  Series = S, series_end(Series, Count, Previous)
    ;   new_series(Series), Count = 0, Previous = none,
        assertz(local_series(Run, Id, Var, Series))
    ).
series_of(F, Run, Series, Count, Previous) :-
    (   fluent_series(Run, F, S)
    ->  Series = S, series_end(Series, Count, Previous)
    ;   new_series(Series), Count = 0, Previous = none,
        assertz(fluent_series(Run, F, Series))
    ).

series_end(Series, Count, Previous) :-
    chunks_of(Series, Count),
    last_change(Series, Previous).

%   A series is named by a number of its own; chunk_count/2 counts its chunks, set once a
%   batch (set_chunk_count/3), a series made by the batch having none before. (Not an atom
%   and a flag: flags are never freed, and a run makes a series for every local of every
%   task.)

new_series(Series) :-
    flag(roll_series, Series, Series + 1).

set_chunk_count(Series, K0, K) :-
    (   K == K0
    ->  true
    ;   retractall(chunk_count(Series, _)),
        assertz(chunk_count(Series, K))
    ).

%   recount_chunks(+Run): every series of Run counts the chunks it holds. Chunk counts are
%   set once a series' chunks of a batch are added: when storing a batch stops with an error
%   (a resource error, say) after adding some, the next batch would otherwise number its
%   chunks over them, or find no count at all for a series the batch made. The chunk being
%   added when it stopped may have its span and not its changes (add_chunk/4): it goes.

%   pend_unfinished_ends(+Run): a task whose end a failing batch stored, but whose end the
%   batch did not get to complete (set_horizon/4), waits for the horizon as any end does, so
%   its episode is still found.

pend_unfinished_ends(Run) :-
    forall(( task_end(Run, Id, TE, _), \+ ended_in(Run, _, Id), \+ pending_end(Run, Id, _) ),
           assertz(pending_end(Run, Id, TE))).

recount_chunks(Run) :-
    forall(( fluent_series(Run, _, Series) ; local_series(Run, _, _, Series) ),
           recount_series(Series)).

recount_series(Series) :-
    (   aggregate_all(max(K), chunk_span(Series, K, _, _), Last), integer(Last)
    ->  (   chunk(Series, Last, _, _)
        ->  N is Last + 1
        ;   retractall(chunk_span(Series, Last, _, _)),
            N = Last
        )
    ;   chunk_count(Series, N)
    ->  true
    ;   N = 0
    ),
    retractall(chunk_count(Series, _)),
    assertz(chunk_count(Series, N)).

chunks_of(Series, N) :-
    chunk_count(Series, N0), !,
    N = N0.

last_change(Series, T-V) :-
    chunks_of(Series, N),
    N > 0, !,
    K is N - 1,
    chunk_span(Series, K, _, T),
    chunk(Series, K, _, Vs),
    functor(Vs, _, A),
    arg(A, Vs, V).
last_change(_, none).

%   series_chunks(+Changes, +Key, +Series, +Previous, +Size, +K0, -K, -Rest, -Problems,
%   ?Tail): the changes of Key at the front of Changes as chunks K0..K-1 of at most Size;
%   Rest the others. A change with the time and value of the one before it is a repeated
%   event: left out. Reading a fact copies its terms, so small chunks keep a lookup cheap,
%   and the times that a binary search over chunks reads are a fact of their own.

series_chunks(Changes, Key, Series, Previous, Size, K0, K, Rest, Ps0, Ps) :-
    chunk_changes(Changes, Key, Previous, Size, Ts, Vs, Last, Rest1, Ps0, Ps1),
    (   Ts == []
    ->  K = K0, Rest = Rest1, Ps = Ps1
    ;   Times =.. [t|Ts],
        Values =.. [v|Vs],
        add_chunk(Series, K0, Times, Values),
        K1 is K0 + 1,
        (   Rest1 = [Key1-_|_], Key1 == Key
        ->  series_chunks(Rest1, Key, Series, Last, Size, K1, K, Rest, Ps1, Ps)
        ;   K = K1, Rest = Rest1, Ps = Ps1
        )
    ).

chunk_changes([K-(T-V)|Cs], Key, Previous, Size, Ts, Vs, Last, Rest, Ps0, Ps) :-
    K == Key, Size > 0, !,
    (   Previous = T0-V0, T0 == T, V0 == V
    ->  change_event(Key, T, V, E),
        Ps0 = [duplicate(E)|Ps1],
        chunk_changes(Cs, Key, Previous, Size, Ts, Vs, Last, Rest, Ps1, Ps)
    ;   Ts = [T|Ts1], Vs = [V|Vs1],
        Size1 is Size - 1,
        chunk_changes(Cs, Key, T-V, Size1, Ts1, Vs1, Last, Rest, Ps0, Ps)
    ).
chunk_changes(Rest, _, Last, _, [], [], Last, Rest, Ps, Ps).

chunk_size(32).

change_event(l(Id, Var), T, V, E) :- !, E = -(local, T, Id, Var, V).
change_event(F, T, V, -(fluent, T, F, V)).

%   main_chunks(+Changes, +Series, +K0, -K): the changes of the main fluent (T-Value, no
%   repeats) as chunks K0..K-1: a full chunk is cut off the list by one head unification
%   (full_chunk/4), only the last one is counted out.

main_chunks([], _, K, K).
main_chunks([C|Cs], Series, K0, K) :-
    (   full_chunk([C|Cs], Times, Values, Rest)
    ->  true
    ;   pairs_keys_values([C|Cs], Ts, Vs),
        Times =.. [t|Ts],
        Values =.. [v|Vs],
        Rest = []
    ),
    add_chunk(Series, K0, Times, Values),
    K1 is K0 + 1,
    main_chunks(Rest, Series, K1, K).

%   full_chunk(+Changes, -Times, -Values, -Rest): Changes begin with chunk_size/1 of them,
%   T-Value, whose times and values are Times and Values. The clause is made at load time,
%   its head spelling out every change.

term_expansion(full_chunk, (full_chunk(Changes, Times, Values, Rest) :- true)) :-
    chunk_size(Size),
    length(Pairs, Size),
    pairs_keys_values(Pairs, Ts, Vs),
    Times =.. [t|Ts],
    Values =.. [v|Vs],
    append(Pairs, Rest, Changes).

full_chunk.

add_chunk(Series, K, Times, Values) :-
    arg(1, Times, T0),
    functor(Times, _, A),
    arg(A, Times, T1),
    assertz(chunk_span(Series, K, T0, T1)),
    assertz(chunk(Series, K, Times, Values)).

                 /*******************************
                 *           READING            *
                 *******************************/

%   A position in a series is K/I: the I-th change (from 1) of chunk K.

%   latest_position(+Series, +T, -Pos): the last change at or before T; fails if the
%   series begins after T (or all of it before T is forgotten).

latest_position(Series, T, Pos) :-
    latest_position(Series, T, Pos, _).

%   latest_position(+Series, +T, -Pos, -Value): and the value there, the chunk read once.

latest_position(Series, T, K/I, Value) :-
    first_chunk_of(Series, Lo),
    chunks_of(Series, N),
    Hi is N - 1,
    Lo =< Hi,
    span_at(Series, Lo, T0, _),
    T0 =< T,
    last_chunk_from(Series, T, Lo, T0, Hi, K),
    chunk_at(Series, K, Times, Values),
    functor(Times, _, A),
    last_index_at_or_before(Times, T, 1, A, I),
    arg(I, Values, V0),
    event_value(V0, Value).

first_chunk_of(Series, K) :- ( first_chunk(Series, K0) -> K = K0 ; K = 0 ).

span_at(Series, K, T0, T1) :-                   % (Series, K) is a key: no choice point
    chunk_span(Series, K, T0, T1), !.

chunk_at(Series, K, Times, Values) :-
    chunk(Series, K, Times, Values), !.

%   last_chunk_from(+Series, +T, +Lo, +T0Lo, +Hi, -K): K in Lo..Hi is the last chunk that
%   begins at or before T, given that chunk Lo (beginning at T0Lo) does. Changes come at a
%   steady pace, so interpolation guesses a chunk near K; from the guess the search gallops
%   (steps 1, 2, 4, ...) until it passes K, then halves the range: a few probes where a
%   binary search over all chunks would take log2 of their number.

last_chunk_from(_, _, Lo, _, Lo, K) :- !, K = Lo.
last_chunk_from(Series, T, Lo, T0Lo, Hi, K) :-
    span_at(Series, Hi, T0Hi, _),
    (   T0Hi =< T
    ->  K = Hi
    ;   Guess is max(Lo, min(Hi - 1, Lo + truncate((T - T0Lo) / (T0Hi - T0Lo) * (Hi - Lo)))),
        span_at(Series, Guess, T0Guess, _),
        (   T0Guess =< T
        ->  gallop_up(Series, T, Guess, Hi, 1, K)
        ;   gallop_down(Series, T, Guess, Lo, 1, K)
        )
    ).

%   gallop_up(+Series, +T, +From, +Hi, +Step, -K): chunk From begins at or before T, Hi
%   after it.

gallop_up(Series, T, From, Hi, Step, K) :-
    Next is From + Step,
    (   Next >= Hi
    ->  Last is Hi - 1,
        bisect(Series, T, From, Last, K)
    ;   span_at(Series, Next, T0, _),
        T0 =< T
    ->  Step2 is Step * 2,
        gallop_up(Series, T, Next, Hi, Step2, K)
    ;   Last is Next - 1,
        bisect(Series, T, From, Last, K)
    ).

%   gallop_down(+Series, +T, +From, +Lo, +Step, -K): chunk From begins after T, Lo at or
%   before it.

gallop_down(Series, T, From, Lo, Step, K) :-
    Next is From - Step,
    Last is From - 1,
    (   Next =< Lo
    ->  bisect(Series, T, Lo, Last, K)
    ;   span_at(Series, Next, T0, _),
        T0 =< T
    ->  bisect(Series, T, Next, Last, K)
    ;   Step2 is Step * 2,
        gallop_down(Series, T, Next, Lo, Step2, K)
    ).

bisect(_, _, Lo, Lo, K) :- !, K = Lo.
bisect(Series, T, Lo, Hi, K) :-                     % invariant: chunk Lo begins =< T
    Mid is (Lo + Hi + 1) // 2,
    span_at(Series, Mid, T0, _),
    (   T0 =< T
    ->  bisect(Series, T, Mid, Hi, K)
    ;   Hi1 is Mid - 1,
        bisect(Series, T, Lo, Hi1, K)
    ).

last_index_at_or_before(_, _, Lo, Lo, I) :- !, I = Lo.
last_index_at_or_before(Times, T, Lo, Hi, I) :-    % invariant: time Lo =< T
    Mid is (Lo + Hi + 1) // 2,
    arg(Mid, Times, TMid),
    (   TMid =< T
    ->  last_index_at_or_before(Times, T, Mid, Hi, I)
    ;   Hi1 is Mid - 1,
        last_index_at_or_before(Times, T, Lo, Hi1, I)
    ).

%   changes_from(+Series, +Pos, +Stop, -Changes): the changes from Pos on (T-Value, values
%   decoded) while Stop, before(T1) or up_to(T1), allows their time.

changes_from(Series, K/I, Stop, Changes) :-
    chunks_of(Series, N),
    changes_from(Series, K, I, N, Stop, Changes).

changes_from(Series, K, I, N, Stop, Changes) :-
    (   K < N, chunk_at(Series, K, Times, Values)
    ->  functor(Times, _, A),
        chunk_changes_from(I, A, Times, Values, Stop, Changes, Rest, Stopped),
        (   Stopped == true
        ->  Rest = []
        ;   K1 is K + 1,
            changes_from(Series, K1, 1, N, Stop, Rest)
        )
    ;   Changes = []
    ).

%   chunk_changes_from(+I, +A, +Times, +Values, +Stop, -Changes, ?Rest, -Stopped): the
%   changes I..A of one chunk (read once) while Stop allows them; Stopped is true where
%   Stop ended them.

chunk_changes_from(I, A, Times, Values, Stop, Changes, Rest, Stopped) :-
    (   I =< A
    ->  arg(I, Times, T),
        (   allows(Stop, T)
        ->  arg(I, Values, V0),
            event_value(V0, V),
            Changes = [T-V|Changes1],
            I1 is I + 1,
            chunk_changes_from(I1, A, Times, Values, Stop, Changes1, Rest, Stopped)
        ;   Changes = Rest, Stopped = true
        )
    ;   Changes = Rest, Stopped = false
    ).

allows(all, _).
allows(before(Limit), T) :- ( Limit == inf -> true ; T < Limit ).
allows(up_to(Limit), T) :- T =< Limit.

%   first_position_after(+Series, +T, -Pos): the first change later than T (none: the
%   first retained change); fails if there is none.

first_position_after(Series, none, K/1) :- !,
    first_chunk_of(Series, K),
    chunks_of(Series, N),
    K < N.
first_position_after(Series, T, Pos) :-
    chunks_of(Series, N),
    N > 0,
    Last is N - 1,
    span_at(Series, Last, _, TLast),
    TLast > T,
    (   latest_position(Series, T, K/I)
    ->  Pos = K/I1, I1 is I + 1                 % changes_from/4 steps into the next chunk
    ;   first_chunk_of(Series, K0),
        Pos = K0/1
    ).

%!  holds_at(+Run, +Fluent, +T, -Value) is semidet.
%
%   Value is the value of the latest change of Fluent at or before T. Fails if Fluent did not
%   change at or before T.

holds_at(Run, Fluent, T, Value) :-
    must_be(number, T),
    fluent_series(Run, Fluent, Series),
    latest_position(Series, T, _, Value).

%!  fluent_changes(+Run, +Fluent, -Changes) is det.
%
%   Changes is the list T-Value of every (retained) change of Fluent in Run, in time order;
%   [] for a fluent that never changed.

fluent_changes(Run, Fluent, Changes) :-
    fluent_changes_between(Run, Fluent, none, inf, Changes).

%!  fluent_changes_between(+Run, +Fluent, +After, +Before, -Changes) is det.
%
%   Changes, a list T-Value in time order, are the changes of Fluent with After < T < Before.
%   After `none` is before every change, Before `inf` after every change. A binary search
%   finds the first, so the cost is that of the changes returned.

fluent_changes_between(Run, Fluent, After, Before, Changes) :-
    (   fluent_series(Run, Fluent, Series),
        first_position_after(Series, After, Pos)
    ->  changes_from(Series, Pos, before(Before), Changes)
    ;   Changes = []
    ).

%!  local_at(+Run, +Id, +Var, +T, -Value) is semidet.
%
%   Value is the latest change of the local variable Var of task Id at or before T, else the
%   task's argument Var. Fails if there is neither.

local_at(Run, Id, Var, T, Value) :-
    must_be(number, T),
    (   local_series(Run, Id, Var, Series),
        latest_position(Series, T, _, Value0)
    ->  Value = Value0
    ;   task(Run, Id, _, _, _, Args),
        memberchk(Var=Value, Args)
    ).

%!  fluent_window(+Run, +Fluent, +T0, +T1, -Points) is det.
%
%   Points, a list T-Value in time order, is the course of Fluent over [T0, T1]: the value
%   holding at T0 (stamped T0) if there is one, then every change with T0 < T =< T1. A
%   binary search finds the start, so the cost is that of the changes in the window.

fluent_window(Run, Fluent, T0, T1, Points) :-
    must_be(number, T0), must_be(number, T1),
    (   fluent_series(Run, Fluent, Series)
    ->  series_between(Series, T0, T1, Points)
    ;   Points = []
    ).

%!  local_window(+Run, +Id, +Var, +T0, +T1, -Points) is det.
%
%   As fluent_window/5 for the local variable Var of task Id; before its first change the
%   task's argument Var (if any) is its value.

local_window(Run, Id, Var, T0, T1, Points) :-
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
    (   latest_position(Series, T0, K/I, V)
    ->  Points = [T0-V|Rest],
        I1 is I + 1,
        changes_from(Series, K/I1, up_to(T1), Rest)
    ;   first_chunk_of(Series, K),
        changes_from(Series, K/1, up_to(T1), Points)
    ).

%!  fluent_samples(+Run, +Fluent, +Times, -Samples) is det.
%
%   Samples, a list T-Value, is the value of Fluent at each time T of Times (ascending) at
%   which it has one, as holds_at/4 gives it: the series is walked forward once from the
%   first time, so a sample costs a step or two, not a search, and only sampled values are
%   decoded.

fluent_samples(Run, Fluent, Times, Samples) :-
    (   fluent_series(Run, Fluent, Series)
    ->  series_samples(Times, Series, none, Samples)
    ;   Samples = []
    ).

%!  local_samples(+Run, +Id, +Var, +Times, -Samples) is det.
%
%   As fluent_samples/4 for the local variable Var of task Id, as local_at/5 gives it:
%   before its first change the task's argument Var (if any) is its value.

local_samples(Run, Id, Var, Times, Samples) :-
    (   local_series(Run, Id, Var, Series)
    ->  series_samples(Times, Series, none, Samples0)
    ;   Samples0 = []
    ),
    (   Times = [T0|_], Samples0 \= [T0-_|_],
        task(Run, Id, _, _, _, Args),
        memberchk(Var=Arg, Args)
    ->  argument_samples(Times, Samples0, Arg, Samples)
    ;   Samples = Samples0
    ).

%   argument_samples(+Times, +Samples0, +Arg, -Samples): Arg at the times before the
%   series' first sample.

argument_samples([], _, _, []).
argument_samples([T|Ts], Samples0, Arg, Samples) :-
    (   Samples0 = [T1-_|_], T1 == T
    ->  Samples = Samples0
    ;   Samples = [T-Arg|Samples1],
        argument_samples(Ts, Samples0, Arg, Samples1)
    ).

%   series_samples(+Times, +Series, +At, -Samples): At is none before the first change
%   found, else at(K, I, Value, Chunk), the latest change at or before the previous time
%   and Chunk its chunk c(Times, Values) once read (reading a chunk copies it: samples in
%   the same chunk read it once).

series_samples([], _, _, []).
series_samples([T|Ts], Series, At0, Samples) :-
    (   sample_at(At0, Series, T, At)
    ->  arg(3, At, V),
        Samples = [T-V|Samples1],
        series_samples(Ts, Series, At, Samples1)
    ;   series_samples(Ts, Series, At0, Samples)
    ).

sample_at(none, Series, T, at(K, I, V, none)) :-
    latest_position(Series, T, K/I, V).
sample_at(at(K0, I0, V0, C0), Series, T, At) :-
    chunks_of(Series, N),
    K1 is K0 + 1,
    (   K1 < N, span_at(Series, K1, T1, _), T1 =< T
    ->  K8 is K0 + 8,                           % far ahead: a search is cheaper
        (   K8 < N, span_at(Series, K8, T8, _), T8 =< T
        ->  latest_position(Series, T, K/I, V), At = at(K, I, V, none)
        ;   next_chunk_at(Series, T, K1, N, K),
            chunk_at(Series, K, Times, Values),
            step_in_chunk(Times, 1, T, I),
            decoded(I, Values, V),
            At = at(K, I, V, c(Times, Values))
        )
    ;   (   C0 = c(Times, Values)
        ->  true
        ;   chunk_at(Series, K0, Times, Values)
        ),
        step_in_chunk(Times, I0, T, I),
        (   I == I0
        ->  At = at(K0, I0, V0, c(Times, Values))
        ;   decoded(I, Values, V),
            At = at(K0, I, V, c(Times, Values))
        )
    ).

decoded(I, Values, V) :-
    arg(I, Values, V0),
    event_value(V0, V).

%   next_chunk_at(+Series, +T, +K0, +N, -K): the last chunk from K0 on that begins at or
%   before T, chunk K0 doing so.

next_chunk_at(Series, T, K0, N, K) :-
    K1 is K0 + 1,
    (   K1 < N, span_at(Series, K1, T1, _), T1 =< T
    ->  next_chunk_at(Series, T, K1, N, K)
    ;   K = K0
    ).

%   step_in_chunk(+Times, +I0, +T, -I): the last change of a chunk from I0 on at or before
%   T, change I0 being so.

step_in_chunk(Times, I0, T, I) :-
    functor(Times, _, A),
    last_index_at_or_before(Times, T, I0, A, I).

%!  run_horizon(+Run, -T) is semidet.
%
%   Every event of Run before T is in: T is the time of the last event ingested so far
%   (events arrive in time order), or later if complete_before/2 said so; `inf` after
%   log_complete/1.

run_horizon(Run, T) :-
    horizon(Run, T).

%!  log_complete(+Run) is det.
%
%   Says that no more events of Run are coming for now (the plan ended, the log was read to
%   its end): everything that ended is complete. The next batch sets the horizon again.

log_complete(Run) :-
    (   horizon(Run, H), H \== inf
    ->  next_batch(Run, Batch),         % an empty batch, so new episodes are looked for
        retractall(completed_at(Run, _)),
        assertz(completed_at(Run, H)),
        set_horizon(Run, inf, Batch)
    ;   true
    ).

%!  complete_before(+Run, +T) is det.
%
%   Says that every event of Run before T is in, though the last was earlier: a live
%   observer knows that every instant before the clock's is complete. Tasks that ended
%   before T count as ended in a new, empty batch.

complete_before(Run, T) :-
    must_be(number, T),
    (   horizon(Run, H), H \== inf, T > H
    ->  next_batch(Run, Batch),
        set_horizon(Run, T, Batch)
    ;   true
    ).

:- dynamic completed_at/2.              % completed_at(Run, T): the horizon before inf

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

run_batches(Run, Generation, LastBatch) :-
    run_state(Run, Generation, LastBatch).

%!  task_ended_in_batch(+Run, ?Batch, ?Id) is nondet.
%
%   Task Id of Run ended, and the log had passed its end, in batch number Batch.

task_ended_in_batch(Run, Batch, Id) :-
    ended_in(Run, Batch, Id).

                 /*******************************
                 *          FORGETTING          *
                 *******************************/

%!  forget_before(+Run, +T) is det.
%
%   Forgets what no question at T or later can need: the changes of every series before the
%   one holding at T, and the tasks that ended before T, with their locals and children
%   counts. Tasks still running and everything from T on stay.

forget_before(Run, T) :-
    must_be(number, T),
    forall(fluent_series(Run, _, S), forget_chunks(S, T)),
    forall(( running_task(Run, Id), local_series(Run, Id, _, S) ), forget_chunks(S, T)),
    forall(( task_end(Run, Id, TE, _), TE < T ), forget_task(Run, Id)).

forget_chunks(Series, T) :-
    (   latest_position(Series, T, K/_)
    ->  first_chunk_of(Series, Lo),
        forall(between(Lo, K, J),
               (   J < K
               ->  retractall(chunk_span(Series, J, _, _)), retractall(chunk(Series, J, _, _))
               ;   true
               )),
        retractall(first_chunk(Series, _)),
        assertz(first_chunk(Series, K))
    ;   true
    ).

forget_task(Run, Id) :-
    forall(retract(local_series(Run, Id, _, S)), clear_series(S)),
    retractall(task(Run, Id, _, _, _, _)),
    retractall(task_begin(Run, Id, _)),
    retractall(begun_in_bucket(Run, _, Id)),
    retractall(task_end(Run, Id, _, _)),
    retractall(ended_in(Run, _, Id)),
    retractall(child_task(Run, _, _, Id)),
    retractall(children(Run, Id, _)).

%!  store_size(+Run, -Counts) is det.
%
%   Counts is counts(Tasks, Chunks, Changes): what the store holds of Run.

store_size(Run, counts(Tasks, Chunks, Changes)) :-
    aggregate_all(count, task(Run, _, _, _, _, _), Tasks),
    aggregate_all(count-sum(A),
                  ( series_of_run(Run, S), chunk(S, _, Times, _), functor(Times, _, A) ),
                  Chunks-Changes0),
    ( Chunks =:= 0 -> Changes = 0 ; Changes = Changes0 ).

series_of_run(Run, S) :- fluent_series(Run, _, S).
series_of_run(Run, S) :- local_series(Run, _, _, S).

%!  clear_run(+Run) is det.
%
%   Removes every event of Run.

clear_run(Run) :-
    forall(retract(fluent_series(Run, _, S)), clear_series(S)),
    forall(retract(local_series(Run, _, _, S)), clear_series(S)),
    retractall(task(Run, _, _, _, _, _)),
    retractall(task_begin(Run, _, _)),
    retractall(begun_in_bucket(Run, _, _)),
    retractall(task_end(Run, _, _, _)),
    retractall(child_task(Run, _, _, _)),
    retractall(children(Run, _, _)),
    retractall(running_task(Run, _)),
    retractall(ended_in(Run, _, _)),
    retractall(pending_end(Run, _, _)),
    retractall(run_state(Run, _, _)),
    retractall(horizon(Run, _)),
    retractall(completed_at(Run, _)).

clear_series(S) :-
    retractall(chunk_span(S, _, _, _)),
    retractall(chunk(S, _, _, _)),
    retractall(first_chunk(S, _)),
    retractall(chunk_count(S, _)).

%!  event_value(+PyValue, -Value) is det.
%
%   Converts a value as janus-swi delivers it: strings become atoms, @(none)/@(true)/@(false)
%   the atoms none/true/false, a tuple `-(Functor, Arg, ...)` whose first element is text
%   the compound Functor(Arg, ...) (a 1-tuple the atom), lists element by element. A tuple
%   whose first element is not text stays a `-` term with converted elements; other compounds
%   are taken as converted already, so the conversion is idempotent. A value in the JSON
%   form of the MCAP log, a Python dict {"functor": F, "args": [...]} (a `py` dict here), is
%   the compound too: a log read back reaches the store without being decoded in Python.
%   Throws an instantiation error on an unbound value.

event_value(V0, V) :-                   % if-then-else: twice as fast as guards here
    (   number(V0) -> V = V0
    ;   string(V0) -> atom_string(V, V0)
    ;   atom(V0) -> V = V0
    ;   var(V0) -> instantiation_error(V0)
    ;   is_list(V0) -> event_values(V0, V)
    ;   is_dict(V0) -> json_compound(V0, V)
    ;   compound_value(V0, V)
    ).

event_values([], []).                   % not maplist/3: every value read comes here
event_values([V0|Vs0], [V|Vs]) :-
    event_value(V0, V),
    event_values(Vs0, Vs).

json_compound(Dict, V) :-
    (   get_dict(functor, Dict, F0), get_dict(args, Dict, Args0), text(F0), is_list(Args0)
    ->  text_atom(F0, F),
        event_values(Args0, Args),
        compound_or_atom(V, F, Args)
    ;   type_error(roll_value, Dict)
    ).

compound_value(@(C), V) :- memberchk(C, [none, true, false]), !, V = C.
compound_value(V0, V) :-
    compound_name_arguments(V0, Name, Args0),
    (   Name == (-), Args0 = [F0|FArgs0], text(F0)
    ->  text_atom_or_fail(F0, F),
        event_values(FArgs0, FArgs),
        compound_or_atom(V, F, FArgs)
    ;   Name == (-)
    ->  event_values(Args0, Args),
        compound_name_arguments(V, -, Args)
    ;   V = V0
    ).

compound_or_atom(F, F, []) :- !.
compound_or_atom(V, F, Args) :- compound_name_arguments(V, F, Args).

%!  py_value(+Term, -PyTerm) is det.
%
%   Converts a term into the shape janus-swi turns into Python values: a compound
%   f(A, ...) becomes the tuple term `-(f, A, ...)`, so pose(1, 2, 0) reaches Python as
%   ('pose', 1, 2, 0); the atoms none, true and false become @(none), @(true) and @(false)
%   (None, True, False) so booleans survive the round trip; other atoms, numbers, strings
%   and lists (element by element) stay. A `-` term is a tuple already: only its elements
%   are converted, so pairs Name-Value stay pairs, and @(none) etc. stay. Throws an
%   instantiation error on an unbound (part of) Term.

py_value(V, P), number(V) => P = V.     % the commonest first: numbers and pairs
py_value(A-B, P) => P = PA-PB, py_value(A, PA), py_value(B, PB).
py_value(V, _), var(V) => instantiation_error(V).
py_value(V, P), atom(V), memberchk(V, [none, true, false]) => P = @(V).
py_value(@(C), P), atom(C) => P = @(C).
py_value(V, P), atomic(V) => P = V.
py_value(V, P), is_list(V) => py_values(V, P).
py_value(V, P), compound_name_arguments(V, -, Args) =>
    maplist(py_value, Args, PArgs),
    compound_name_arguments(P, -, PArgs).
py_value(V, P) =>
    compound_name_arguments(V, F, Args),
    maplist(py_value, Args, PArgs),
    compound_name_arguments(P, -, [F|PArgs]).

py_values([], []).
py_values([V|Vs], [P|Ps]) :- py_value(V, P), py_values(Vs, Ps).

%!  text_atom(+Text, -Atom) is det.
%
%   Atom is Text (an atom or a string, as names arrive from Python). Throws a type error
%   for anything else.

text_atom(A0, A), atom(A0) => A = A0.
text_atom(S, A), string(S) => atom_string(A, S).
text_atom(X, _) => must_be(nonvar, X), type_error(text, X).

                 /*******************************
                 *           MESSAGES           *
                 *******************************/

:- multifile prolog:message//1.

prolog:message(roll_event_problem(Run, Problem)) -->
    [ 'run ~w: '-[Run] ],
    event_problem(Problem).

event_problem(out_of_order(E, After)) -->
    [ 'event ~q is earlier than the one before it (~w): not stored'-[E, After] ].
event_problem(duplicate(E)) -->
    [ 'event ~q repeats one already stored: not stored again'-[E] ].
event_problem(unknown_task(E)) -->
    [ 'event ~q ends a task that never began: not stored'-[E] ].
