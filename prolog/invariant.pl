:- module(roll_invariant,
          [ valid_invariant/1,          % @Invariant
            invariant_fluents/2,        % +Invariant, -Fluents
            comparison_op/1,            % ?Op
            invariant_intervals/3,      % +Run, +Invariant, -Intervals
            invariant_closed_in_batch/4, % +Run, +Invariant, +Batch, -Interval
            invariant_held_during/4,    % +Run, +Invariant, +TBegin, +TEnd
            invariant_held_throughout/4, % +Run, +Invariant, +TBegin, +TEnd
            invariant_earliest_needed/2, % +Run, -T
            invariant_bring_all_up_to_date/1, % +Run
            forget_invariant_intervals/2 % +Run, +T
          ]).
:- autoload(library(lists), [list_to_set/2, member/2, reverse/2, append/3]).
:- autoload(library(apply), [foldl/4]).
:- autoload(library(aggregate), [aggregate_all/3]).
:- autoload(library(error), [must_be/2]).
:- use_module(events, [fluent_changes_between/5, holds_at/4, run_batches/3, run_horizon/2]).
:- use_module(intervals, [interval_meets_span/3, interval_covers_span/3]).

/** <module> The invariant language: conditions over fluents, evaluated as maximal intervals

An invariant is a condition over the fluents of a run (paper, section 4.1.1): "someone is in
the kitchen" is fluent(person_in_kitchen). Invariants are

    fluent(F)                   F is true
    fluent(F) Op Value          Op one of ==, \==, <, =<, >, >=, =:=, =\=
    (A, B)   (A ; B)   \+ A

Before a fluent's first change its value is unknown, and no comparison holds on an unknown
value (so \+ fluent(F) holds). This module is the only one that knows the language: spec.pl
checks specs with valid_invariant/1 and invariant_fluents/2; environment anchors, while/2
anchors and uninteresting/2 options all read the invariant's maximal intervals from here.

    ?- invariant_intervals(r1, (fluent(person_in_kitchen), fluent(speed) > 0.5), Is).
    Is = [3.0-7.5, 12.0-inf].

## One evaluator, incremental

The maximal intervals of an invariant are found in one pass over the changes of its
fluents, in time order: at each instant where one of them changes, the invariant is
evaluated on the values holding after every change of that instant, and an interval opens
or closes where its truth flips. The pass keeps its state per run and invariant (the time
up to which it has gone, the truth there, where the current interval began), so each call
costs only the changes that arrived since the last one, as RTEC's windows do; intervals
never are recomputed from the start of the log. The pass goes only up to the run's horizon
(roll_events:run_horizon/2), exclusive: more events at the horizon's instant may still come,
so an interval counts as closed once the log has passed its end. Each closed interval keeps
the number of the batch in which it was found closed, so "the activities that ended in
batch B" is a lookup, the same for every experience that asks.

Relating intervals to an episode's span [TBegin, TEnd) follows one boundary rule,
roll_intervals:interval_meets_span/3 and interval_covers_span/3: an invariant *held during*
an episode when one of its intervals meets the span (uninteresting/2), and *held
throughout* it when one covers the span (while/2).
*/

:- dynamic
    pass/6,          % pass(Run, Invariant, Generation, Done, Truth, Since)
    brought/4,       % brought(Run, Invariant, Generation, Batch): the pass has seen Batch
    closed/5.        % closed(Run, Invariant, T0, T1, Batch), latest first

                 /*******************************
                 *           LANGUAGE           *
                 *******************************/

%!  valid_invariant(@Invariant) is semidet.
%
%   Invariant is a well-formed invariant: fluent names are atoms, compared values ground.

valid_invariant(I) :- var(I), !, fail.
valid_invariant((A, B)) :- !, valid_invariant(A), valid_invariant(B).
valid_invariant((A ; B)) :- !, valid_invariant(A), valid_invariant(B).
valid_invariant(\+ A) :- !, valid_invariant(A).
valid_invariant(fluent(F)) :- !, atom(F).
valid_invariant(C) :-
    compound(C),
    C =.. [Op, fluent(F), V],
    once(comparison_op(Op)),
    atom(F),
    ground(V).

%!  comparison_op(?Op) is nondet.
%
%   Op compares a fluent's value in an invariant.

comparison_op(Op) :- member(Op, [==, \==, <, =<, >, >=, =:=, =\=]).

%!  invariant_fluents(+Invariant, -Fluents) is det.
%
%   The fluents Invariant is about, each once, in order of appearance.

invariant_fluents(Invariant, Fluents) :-
    phrase(fluents_of(Invariant), Fluents0),
    list_to_set(Fluents0, Fluents).

fluents_of((A, B)) --> !, fluents_of(A), fluents_of(B).
fluents_of((A ; B)) --> !, fluents_of(A), fluents_of(B).
fluents_of(\+ A) --> !, fluents_of(A).
fluents_of(fluent(F)) --> !, [F].
fluents_of(Condition) --> { arg(1, Condition, fluent(F)) }, [F].

%   holds(+Invariant, +Values): Invariant holds where the fluents have Values, a list F=V
%   of the fluents that have a value (the others are unknown).

holds((A, B), Vs) :- !, holds(A, Vs), holds(B, Vs).
holds((A ; B), Vs) :- !, ( holds(A, Vs) -> true ; holds(B, Vs) ).
holds(\+ A, Vs) :- !, \+ holds(A, Vs).
holds(fluent(F), Vs) :- !, memberchk(F=V, Vs), V == true.
holds(C, Vs) :-
    C =.. [Op, fluent(F), X],
    memberchk(F=V, Vs),
    compares(Op, V, X).

compares(==, V, X) :- !, V == X.
compares(\==, V, X) :- !, V \== X.
compares(Op, V, X) :- number(V), number(X), compare_numbers(Op, V, X).

compare_numbers(<, V, X) :- V < X.
compare_numbers(=<, V, X) :- V =< X.
compare_numbers(>, V, X) :- V > X.
compare_numbers(>=, V, X) :- V >= X.
compare_numbers(=:=, V, X) :- V =:= X.
compare_numbers(=\=, V, X) :- V =\= X.

                 /*******************************
                 *          INTERVALS           *
                 *******************************/

%!  invariant_intervals(+Run, +Invariant, -Intervals) is det.
%
%   Intervals, sorted and disjoint, T0-T1 closed at T0 and open at T1, are the maximal
%   intervals in which Invariant holds in Run, over every event ingested so far; the last
%   one ends in `inf` if it still holds at the end. [] for a run without events. The
%   changes at the horizon's instant are taken into account here without being committed
%   to the pass, since more may follow at that instant.

invariant_intervals(Run, Invariant, Intervals) :-
    (   bring_up_to_date(Run, Invariant)
    ->  findall(T0-T1, closed(Run, Invariant, T0, T1, _), Latest),
        reverse(Latest, Closed),
        pass(Run, Invariant, _, Done, Truth0, Since0),
        horizon_instant(Run, Invariant, Done, Tail),
        values_at(Run, Invariant, Done, Values),
        foldl(tail_step(Invariant), Tail, s(Values, Truth0, Since0, Ts), s(_, Truth, Since, [])),
        (   Truth == true
        ->  append(Closed, Ts, Finished),
            append(Finished, [Since-inf], Intervals)
        ;   append(Closed, Ts, Intervals)
        )
    ;   Intervals = []
    ).

%   horizon_instant(+Run, +Invariant, +Done, -Instants): the changes the pass has not
%   committed, all at the horizon's instant.

horizon_instant(Run, Invariant, Done, Instants) :-
    changes_of(Run, Invariant, Done, inf, Instants).

tail_step(Invariant, T-Changes, s(Vs0, Truth0, Since0, Ts0), s(Vs, Truth, Since, Ts)) :-
    foldl(set_value, Changes, Vs0, Vs),
    ( holds(Invariant, Vs) -> Truth = true ; Truth = false ),
    (   Truth0 == true, Truth == false, Since0 < T
    ->  Ts0 = [Since0-T|Ts], Since = none
    ;   Truth0 == Truth
    ->  Ts0 = Ts, Since = Since0
    ;   Truth == true
    ->  Ts0 = Ts, Since = T
    ;   Ts0 = Ts, Since = none
    ).

%!  invariant_closed_in_batch(+Run, +Invariant, +Batch, -Interval) is nondet.
%
%   Interval T0-T1 of Invariant was found closed in batch Batch of Run (the first batch
%   after which the log had passed T1), in time order.

invariant_closed_in_batch(Run, Invariant, Batch, Interval) :-
    must_be(integer, Batch),
    bring_up_to_date(Run, Invariant),
    findall(T0-T1, closed(Run, Invariant, T0, T1, Batch), Latest),
    reverse(Latest, Intervals),
    member(Interval, Intervals).

%!  invariant_held_during(+Run, +Invariant, +TBegin, +TEnd) is semidet.
%
%   Invariant held at some instant of the span [TBegin, TEnd): one of its intervals meets
%   it. Only the intervals since TBegin are looked at.

invariant_held_during(Run, Invariant, TB, TE) :-
    some_interval(Run, Invariant, TB, TE, interval_meets_span).

%!  invariant_held_throughout(+Run, +Invariant, +TBegin, +TEnd) is semidet.
%
%   Invariant held at every instant of the span [TBegin, TEnd): one interval covers it.

invariant_held_throughout(Run, Invariant, TB, TE) :-
    some_interval(Run, Invariant, TB, TE, interval_covers_span).

%   some_interval(+Run, +Invariant, +TB, +TE, +Relation): an interval of Invariant, the
%   open one or a closed one ending after TB, stands in Relation to the span.

some_interval(Run, Invariant, TB, TE, Relation) :-
    bring_up_to_date(Run, Invariant),
    (   pass(Run, Invariant, _, _, true, Since),
        call(Relation, Since-inf, TB, TE)
    ->  true
    ;   closed_since(Run, Invariant, TB, I),
        call(Relation, I, TB, TE)
    ->  true
    ).

%   closed_since(+Run, +Invariant, +T, -Interval): the closed intervals that end after T,
%   latest first; the scan stops at the first that ends before, as all others do.

closed_since(Run, Invariant, T, T0-T1) :-
    closed(Run, Invariant, T0, T1, _),
    (   T1 =< T
    ->  !, fail
    ;   true
    ).

%!  invariant_earliest_needed(+Run, -T) is semidet.
%
%   T is the earliest begin of an interval still open in Run: the store must keep what
%   happened since then for the activities that will end with it. Fails if none is open.

invariant_earliest_needed(Run, T) :-
    aggregate_all(min(Since), pass(Run, _, _, _, true, Since), T),
    number(T).

%!  invariant_bring_all_up_to_date(+Run) is det.
%
%   Every invariant asked about in Run has its pass brought up to the horizon, so that
%   forgetting the changes before a time loses none the pass still has to see.

invariant_bring_all_up_to_date(Run) :-
    findall(I, pass(Run, I, _, _, _, _), Invariants),
    forall(member(I, Invariants), ignore(bring_up_to_date(Run, I))).

%!  forget_invariant_intervals(+Run, +T) is det.
%
%   Forgets the closed intervals of Run that ended before T.

forget_invariant_intervals(Run, T) :-
    forall(( closed(Run, Inv, T0, T1, B), T1 < T ),
           retract(closed(Run, Inv, T0, T1, B))).

                 /*******************************
                 *         THE ONE PASS         *
                 *******************************/

%   bring_up_to_date(+Run, +Invariant): the pass over Invariant in Run has gone through
%   every change before the horizon. Fails for a run without events.

bring_up_to_date(Run, Invariant) :-
    run_batches(Run, Generation, Batch),
    (   brought(Run, Invariant, Generation, Batch0), Batch0 == Batch
    ->  true                                % no batch since: every episode of it asks
    ;   bring_to_batch(Run, Invariant, Generation, Batch),
        retractall(brought(Run, Invariant, _, _)),
        assertz(brought(Run, Invariant, Generation, Batch))
    ).

bring_to_batch(Run, Invariant, Generation, Batch) :-
    run_horizon(Run, Horizon),
    current_pass(Run, Invariant, Generation, Done, Truth0, Since0),
    changes_of(Run, Invariant, Done, Horizon, Instants),
    (   Instants == []
    ->  true
    ;   values_at(Run, Invariant, Done, Values0),
        foldl(step(Run, Invariant, Batch), Instants,
              s(Values0, Truth0, Since0), s(_, Truth, Since)),
        last_instant(Instants, Last),
        retract(pass(Run, Invariant, Generation, _, _, _)),
        assertz(pass(Run, Invariant, Generation, Last, Truth, Since))
    ).

%   changes_of(+Run, +Invariant, +After, +Before, -Instants): the changes of the fluents of
%   Invariant with After < T < Before, grouped by instant in time order, T-[F=V, ...].

changes_of(Run, Invariant, After, Before, Instants) :-
    invariant_fluents(Invariant, Fluents),
    findall(T-(F=V), ( member(F, Fluents),
                       fluent_changes_between(Run, F, After, Before, Changes),
                       member(T-V, Changes) ),
            Pairs0),
    keysort(Pairs0, Pairs),                 % stable: a fluent's changes keep their order
    instants(Pairs, Instants).

%   current_pass(+Run, +Invariant, +Generation, -Done, -Truth, -Since): the state of the
%   pass, started afresh (before any change, every fluent unknown, from time 0) for a new
%   run, or a run cleared and ingested again.

current_pass(Run, Invariant, Generation, Done, Truth, Since) :-
    (   pass(Run, Invariant, Generation, Done, Truth, Since)
    ->  true
    ;   retractall(pass(Run, Invariant, _, _, _, _)),
        retractall(closed(Run, Invariant, _, _, _)),
        Done = none,
        ( holds(Invariant, []) -> Truth = true, Since = 0 ; Truth = false, Since = none ),
        assertz(pass(Run, Invariant, Generation, Done, Truth, Since))
    ).

%   values_at(+Run, +Invariant, +T, -Values): the values of its fluents at T, F=V.

values_at(_, _, none, []) :- !.
values_at(Run, Invariant, T, Values) :-
    invariant_fluents(Invariant, Fluents),
    findall(F=V, ( member(F, Fluents), holds_at(Run, F, T, V) ), Values).

%   instants(+Pairs, -Instants): the changes grouped by instant, T-[F=V, ...].

instants([], []).
instants([T-C|Pairs], [T-[C|Cs]|Instants]) :-
    same_instant(Pairs, T, Cs, Rest),
    instants(Rest, Instants).

same_instant([T1-C|Pairs], T, [C|Cs], Rest) :- T1 =:= T, !,
    same_instant(Pairs, T, Cs, Rest).
same_instant(Rest, _, [], Rest).

last_instant(Instants, T) :- last_(Instants, T-_).
last_([X], X) :- !.
last_([_|Xs], X) :- last_(Xs, X).

step(Run, Invariant, Batch, T-Changes, s(Values0, Truth0, Since0), s(Values, Truth, Since)) :-
    foldl(set_value, Changes, Values0, Values),
    ( holds(Invariant, Values) -> Truth = true ; Truth = false ),
    flip(Truth0, Truth, Since0, T, Since, Run, Invariant, Batch).

set_value(F=V, Values0, [F=V|Values]) :-
    (   selectchk_(F, Values0, Values) -> true ; Values = Values0 ).

selectchk_(F, [F=_|Vs], Vs) :- !.
selectchk_(F, [X|Vs0], [X|Vs]) :- selectchk_(F, Vs0, Vs).

flip(false, false, Since, _, Since, _, _, _).
flip(true, true, Since, _, Since, _, _, _).
flip(false, true, _, T, T, _, _, _).
flip(true, false, Since, T, none, Run, Invariant, Batch) :-
    (   Since < T                           % an instant of no length is no interval
    ->  asserta(closed(Run, Invariant, Since, T, Batch))
    ;   true
    ).
