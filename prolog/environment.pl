:- module(roll_environment,
          [ invariant_intervals/3,      % +Run, +Invariant, -Intervals
            invariant_fluents/2,        % +Invariant, -Fluents
            valid_invariant/2,          % +Invariant, -Problem
            interval_union/3,           % +Intervals1, +Intervals2, -Intervals
            interval_intersection/3,    % +Intervals1, +Intervals2, -Intervals
            interval_complement/2       % +Intervals, -Complement
          ]).
:- autoload(library(lists), [list_to_set/2, member/2]).
:- use_module(events, [fluent_changes/3, run_batches/3, run_horizon/2, task_begin/3, task_end/4]).

/** <module> Environment automata: maximal intervals of invariants over fluents

An environment automaton is active exactly as long as its invariant holds (paper, section
4.1.1): "someone is in the kitchen" is the invariant fluent(person_in_kitchen). Its runs are
the maximal intervals of the invariant, computed from the fluents' changes and combined with
union, intersection and complement, as RTEC's holdsFor does:

    ?- invariant_intervals(r1, (fluent(person_in_kitchen), fluent(speed) > 0.5), Is).
    Is = [3.0-7.5, 12.0-inf].

Intervals are lists T0-T1, sorted and disjoint, closed at T0 and open at T1; `inf` ends an
interval that still holds at the end of the log. Before a fluent's first change its value is
unknown, and no comparison holds on an unknown value.

Invariants: `fluent(F)` (F is true), `fluent(F) Op Value` with Op one of `==`, `\==`, `<`,
`=<`, `>`, `>=`, `=:=`, `=\=`, and `(A, B)`, `(A ; B)`, `\+ A`.

Two anchors use them (anchoring.pl's hooks):

  - `environment(Invariant)`: an activity a maximal interval, once it has ended; inside a
    parent activity (a sub-automaton), the intervals clipped to the parent's span. Its id is
    the atom `'interval@T0'`.
  - `while(Anchor, Invariant)`: the tasks of Anchor throughout which Invariant held, e.g.
    navigations while a person is in the kitchen.
*/

%!  invariant_intervals(+Run, +Invariant, -Intervals) is det.
%
%   Intervals are the maximal intervals in which Invariant holds in Run.

invariant_intervals(Run, (A, B), Is) :- !,
    invariant_intervals(Run, A, IA),
    invariant_intervals(Run, B, IB),
    interval_intersection(IA, IB, Is).
invariant_intervals(Run, (A ; B), Is) :- !,
    invariant_intervals(Run, A, IA),
    invariant_intervals(Run, B, IB),
    interval_union(IA, IB, Is).
invariant_intervals(Run, \+ A, Is) :- !,
    invariant_intervals(Run, A, IA),
    interval_complement(IA, Is).
invariant_intervals(Run, fluent(F), Is) :- !,
    invariant_intervals(Run, fluent(F) == true, Is).
invariant_intervals(Run, Condition, Is) :-
    Condition =.. [Op, fluent(F), Value],
    fluent_changes(Run, F, Changes),
    satisfied_spans(Changes, Op, Value, Is).

%   satisfied_spans(+Changes, +Op, +Value, -Intervals): where a change's value satisfies the
%   comparison, from that change to the next one; adjacent spans merge into one interval.

satisfied_spans([], _, _, []).
satisfied_spans([T-V|Changes], Op, Value, Is) :-
    next_time(Changes, Next),
    (   compares(Op, V, Value)
    ->  Is = [T-End|Rest],
        skip_satisfied(Changes, Op, Value, Next, End, Remaining),
        satisfied_spans(Remaining, Op, Value, Rest)
    ;   satisfied_spans(Changes, Op, Value, Is)
    ).

skip_satisfied([_-V|Changes], Op, Value, _, End, Remaining) :-
    compares(Op, V, Value), !,
    next_time(Changes, Next),
    skip_satisfied(Changes, Op, Value, Next, End, Remaining).
skip_satisfied(Changes, _, _, End, End, Changes).

next_time([], inf).
next_time([T-_|_], T).

compares(==, V, Value) :- V == Value.
compares(\==, V, Value) :- V \== Value.
compares(<, V, Value) :- number(V), V < Value.
compares(=<, V, Value) :- number(V), V =< Value.
compares(>, V, Value) :- number(V), V > Value.
compares(>=, V, Value) :- number(V), V >= Value.
compares(=:=, V, Value) :- number(V), V =:= Value.
compares(=\=, V, Value) :- number(V), V =\= Value.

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
fluents_of(Condition) --> { Condition =.. [_, fluent(F), _] }, [F].

%!  valid_invariant(+Invariant, -Problem) is det.
%
%   Problem is `ok`, or a string saying what is wrong with Invariant and what to write.

valid_invariant(Invariant, Problem) :-
    (   invariant_problem(Invariant, Problem0)
    ->  Problem = Problem0
    ;   Problem = ok
    ).

invariant_problem(Var, P) :- var(Var), !,
    P = "an invariant may not be a Prolog variable: write fluent(Name) or fluent(Name) == Value".
invariant_problem((A, B), P) :- !, ( invariant_problem(A, P) -> true ; invariant_problem(B, P) ).
invariant_problem((A ; B), P) :- !, ( invariant_problem(A, P) -> true ; invariant_problem(B, P) ).
invariant_problem(\+ A, P) :- !, invariant_problem(A, P).
invariant_problem(fluent(F), P) :- !, \+ atom(F),
    format(string(P), "fluent(~q): the name of a fluent is an atom", [F]).
invariant_problem(Condition, P) :-
    (   compound(Condition),
        Condition =.. [Op, fluent(F), _],
        memberchk(Op, [==, \==, <, =<, >, >=, =:=, =\=]),
        atom(F)
    ->  fail
    ;   format(string(P), "~q is no invariant: write fluent(Name), fluent(Name) Op Value with Op one of \c
                          ==, \\==, <, =<, >, >=, and combine them with ',', ';' and \\+", [Condition])
    ).

                 /*******************************
                 *           ANCHORS            *
                 *******************************/

:- multifile roll_anchoring:environment_anchor/1,
             roll_anchoring:environment_activity/4,
             roll_anchoring:environment_ended_in_batch/4,
             roll_anchoring:user_anchor/3.

roll_anchoring:environment_anchor(environment(_)).

roll_anchoring:environment_activity(Run, environment(Invariant), Within, Activity) :-
    ended_activity(Run, Invariant, Within, Activity).

%   Online, an activity is reported in the first batch after which it has ended: intervals
%   close when a later change arrives, so "ended in batch B" is "ended now and not reported
%   before" (remembered per life of the run, see run_batches/3).

roll_anchoring:environment_ended_in_batch(Run, environment(Invariant), _Batch, Activity) :-
    run_batches(Run, Generation, _),
    findall(A, ended_activity(Run, Invariant, top, A), Ended),
    member(Activity, Ended),
    Activity = activity(Id, _, _, _),
    \+ reported(Run, Generation, Invariant, Id),
    assertz(reported(Run, Generation, Invariant, Id)).

:- dynamic reported/4.                  % reported(Run, Generation, Invariant, ActivityId)

%   An interval has ended once the log has passed its end (or is complete): events come in
%   time order, so then every event at its end time is in, online as afterwards.

ended_activity(Run, Invariant, Within, activity(Id, T0, T1, succeeded)) :-
    run_horizon(Run, Horizon),
    invariant_intervals(Run, Invariant, Intervals),
    clipped(Within, Intervals, Clipped),
    member(T0-T1, Clipped),
    T1 \== inf,
    ( Horizon == inf -> true ; T1 < Horizon ),
    format(atom(Id), "interval@~w", [T0]).

clipped(top, Intervals, Intervals).
clipped(activity(_, B, E, _), Intervals, Clipped) :-
    interval_intersection(Intervals, [B-E], Clipped).

roll_anchoring:user_anchor(Run, while(Anchor, Invariant), Id) :-
    invariant_intervals(Run, Invariant, Intervals),
    roll_anchoring:anchored_task(Run, Anchor, Id),
    task_begin(Run, Id, B),
    task_end(Run, Id, E, _),
    once(( member(T0-T1, Intervals), T0 =< B, before(E, T1) )).

                 /*******************************
                 *      INTERVAL ALGEBRA        *
                 *******************************/

%!  interval_union(+Is1, +Is2, -Is) is det.
%!  interval_intersection(+Is1, +Is2, -Is) is det.
%!  interval_complement(+Is, -Complement) is det.
%
%   Operations on sorted lists of disjoint intervals T0-T1 (open at T1, T1 may be `inf`);
%   the complement is taken within 0-inf.

interval_union(Is1, Is2, Is) :-
    merge_by_start(Is1, Is2, Sorted),
    coalesce(Sorted, Is).

merge_by_start([], Is, Is) :- !.
merge_by_start(Is, [], Is) :- !.
merge_by_start([A0-A1|As], [B0-B1|Bs], [I|Is]) :-
    (   A0 =< B0
    ->  I = A0-A1, merge_by_start(As, [B0-B1|Bs], Is)
    ;   I = B0-B1, merge_by_start([A0-A1|As], Bs, Is)
    ).

coalesce([], []).
coalesce([I], [I]) :- !.
coalesce([A0-A1, B0-B1|Is], Out) :-
    (   before(B0, A1)                  % overlapping or touching: one interval
    ->  later(A1, B1, E),
        coalesce([A0-E|Is], Out)
    ;   Out = [A0-A1|Out1],
        coalesce([B0-B1|Is], Out1)
    ).

interval_intersection([], _, []) :- !.
interval_intersection(_, [], []) :- !.
interval_intersection([A0-A1|As], [B0-B1|Bs], Is) :-
    later(A0, B0, S),
    earlier(A1, B1, E),
    (   before(E, S)                    % empty or a single instant: no interval
    ->  Is = Is1
    ;   Is = [S-E|Is1]
    ),
    (   before(A1, B1)
    ->  interval_intersection(As, [B0-B1|Bs], Is1)
    ;   interval_intersection([A0-A1|As], Bs, Is1)
    ).

interval_complement(Is, Complement) :-
    gaps_from(Is, 0, Complement).

gaps_from([], From, Gaps) :-
    (   From == inf
    ->  Gaps = []
    ;   Gaps = [From-inf]
    ).
gaps_from([T0-T1|Is], From, Gaps) :-
    (   From < T0
    ->  Gaps = [From-T0|Gaps1]
    ;   Gaps = Gaps1
    ),
    gaps_from(Is, T1, Gaps1).

%   Comparisons where `inf` is larger than every number.

before(_, inf) :- !.
before(inf, _) :- !, fail.
before(A, B) :- A =< B.

later(A, B, L) :- ( before(A, B) -> L = B ; L = A ).
earlier(A, B, E) :- ( before(A, B) -> E = A ; E = B ).
