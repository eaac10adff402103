:- module(roll_retention,
          [ needed_since/4,             % +Run, +Experiences, +Keep, -T
            forget_unneeded/3           % +Run, +Experiences, +Keep
          ]).
:- autoload(library(lists), [member/2, min_list/2]).
:- autoload(library(error), [must_be/2, domain_error/2]).
:- use_module(events, [run_horizon/2, unfinished_task/2, task_begin/3, forget_before/2]).
:- use_module(anchoring, [anchored_task/3, anchor_form/2]).
:- use_module(invariant, [invariant_earliest_needed/2, invariant_bring_all_up_to_date/1,
                          forget_invariant_intervals/2]).
:- use_module(spec, [raw_automaton_def/3]).

/** <module> What the store of a run must keep

An observer that has taken the new episodes of its experiences asks forget_unneeded/3 to drop
what none of them can still need, so that a run of hours holds a bounded amount (as RTEC
forgets what falls out of its window):

  - an episode still open needs everything since its activity began: its begin data, its
    during series, its sub-episodes and the invariants over its span. The open activities
    are the unfinished tasks its anchor designates (running, or ended at the last instant
    so far), and the intervals of invariants that still hold (an environment activity that
    has not ended);
  - a declared retention of Keep seconds keeps at least the last Keep seconds.

Whether a running task is an activity of an anchor is known when it begins for the anchors
that walk the tree from the task up (routine_execution/1, child/2, descendant/2, ...). For
parent/1 and users' own anchors it is known only later, so every running task counts as
open for them: such experiences keep everything since the oldest running task.
*/

%!  needed_since(+Run, +Experiences, +Keep, -T) is semidet.
%
%   T is the earliest time an open episode of Experiences in Run, or the retention of Keep
%   seconds, still needs. Fails when nothing can be forgotten (no events, or a log read to
%   its end).

needed_since(Run, Experiences, Keep, T) :-
    must_be(list, Experiences),
    must_be(number, Keep),
    (   Keep >= 0 -> true ; domain_error(non_negative_seconds, Keep) ),
    run_horizon(Run, Horizon),
    number(Horizon),
    invariant_bring_all_up_to_date(Run),
    Kept is Horizon - Keep,
    findall(B, open_activity_begin(Run, Experiences, B), Begins),
    min_list([Kept|Begins], T).

open_activity_begin(Run, _, T) :-
    invariant_earliest_needed(Run, T).
open_activity_begin(Run, Experiences, T) :-
    findall(Anchor, ( member(Exp, Experiences), root_anchor(Exp, Anchor) ), Anchors),
    unfinished_task(Run, Id),
    once(( member(Anchor, Anchors), may_designate(Anchor, Run, Id) )),
    task_begin(Run, Id, T).

root_anchor(Exp, Anchor) :-
    raw_automaton_def(Exp, Root, _),
    arg(2, Root, Anchor).

%   may_designate(+Anchor, +Run, +Id): the running task Id is, or may turn out to be, an
%   activity of Anchor.

may_designate(while(Anchor, _), Run, Id) :- !,
    may_designate(Anchor, Run, Id).
may_designate(environment(_), _, _) :- !,
    fail.                                   % its open activities are the invariant's
may_designate(Anchor, Run, Id) :-
    (   known_at_begin(Anchor)
    ->  anchored_task(Run, Anchor, Id)
    ;   true
    ).

known_at_begin(Anchor) :-
    anchor_form(Anchor, Form),
    (   Form = entry(_, _)
    ->  true
    ;   Form = nav(Sub, _, _),
        Sub \== none,
        \+ Anchor = parent(_),
        arg(Sub, Anchor, Inner),
        known_at_begin(Inner)
    ).

%!  forget_unneeded(+Run, +Experiences, +Keep) is det.
%
%   Forgets from the store of Run, and from the intervals of its invariants, what lies
%   wholly before needed_since/4.

forget_unneeded(Run, Experiences, Keep) :-
    (   needed_since(Run, Experiences, Keep, T)
    ->  forget_before(Run, T),
        forget_invariant_intervals(Run, T)
    ;   true
    ).
