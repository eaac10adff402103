:- module(roll_intervals,
          [ interval_union/3,           % +Intervals1, +Intervals2, -Intervals
            interval_intersection/3,    % +Intervals1, +Intervals2, -Intervals
            interval_complement/2,      % +Intervals, -Complement
            interval_meets_span/3,      % +Interval, +TBegin, +TEnd
            interval_covers_span/3,     % +Interval, +TBegin, +TEnd
            time_before/2               % +T1, +T2
          ]).

/** <module> Sets of time intervals

An interval is `T0-T1`, closed at T0 and open at T1; T1 may be `inf` (still holding). A set
of intervals is a sorted list of disjoint intervals, as RTEC keeps the maximal intervals of
its fluents:

    ?- interval_union([0-2, 6-8], [2-5, 7-inf], Is).
    Is = [0-5, 6-inf].

One boundary rule relates intervals to the span [TBegin, TEnd) of an activity (an episode is
closed at its begin and open at its end, like an interval): an interval *meets* the span when
they share an instant, and *covers* it when it holds at every instant of it. A span of no
length, TBegin = TEnd, is the instant TBegin.
*/

%!  interval_union(+Is1, +Is2, -Is) is det.
%!  interval_intersection(+Is1, +Is2, -Is) is det.
%!  interval_complement(+Is, -Complement) is det.
%
%   Operations on interval sets; the complement is taken within 0-inf.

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
    (   time_before(B0, A1)             % overlapping or touching: one interval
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
    (   time_before(E, S)               % empty or a single instant: no interval
    ->  Is = Is1
    ;   Is = [S-E|Is1]
    ),
    (   time_before(A1, B1)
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

%!  interval_meets_span(+Interval, +TBegin, +TEnd) is semidet.
%
%   Interval and the span [TBegin, TEnd) share an instant.

interval_meets_span(T0-T1, TB, TE) :-
    (   TB =:= TE
    ->  T0 =< TB, strictly_before(TB, T1)
    ;   T0 < TE, strictly_before(TB, T1)
    ).

%!  interval_covers_span(+Interval, +TBegin, +TEnd) is semidet.
%
%   Interval holds at every instant of the span [TBegin, TEnd).

interval_covers_span(T0-T1, TB, TE) :-
    T0 =< TB,
    (   TB =:= TE -> strictly_before(TB, T1) ; time_before(TE, T1) ).

%!  time_before(+T1, +T2) is semidet.
%
%   T1 =< T2, where `inf` is later than every number.

time_before(_, inf) :- !.
time_before(inf, _) :- !, fail.
time_before(A, B) :- A =< B.

strictly_before(_, inf) :- !.
strictly_before(inf, _) :- !, fail.
strictly_before(A, B) :- A < B.

later(A, B, L) :- ( time_before(A, B) -> L = B ; L = A ).
earlier(A, B, E) :- ( time_before(A, B) -> E = A ; E = B ).
