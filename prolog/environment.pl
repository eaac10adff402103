:- module(roll_environment, []).
:- autoload(library(lists), [member/2]).
:- use_module(events, [task_begin/3, task_end/4]).
:- use_module(invariant, [invariant_intervals/3, invariant_closed_in_batch/4,
                          invariant_held_throughout/4]).
:- use_module(intervals, [interval_intersection/3]).

/** <module> Environment anchors: experiences anchored to invariants over fluents

An environment automaton is active exactly as long as its invariant holds (paper, section
4.1.1): "someone is in the kitchen" is the invariant fluent(person_in_kitchen). Its runs are
the invariant's maximal intervals, which roll_invariant finds; this module plugs them into
anchoring.pl's hooks as two anchors:

  - `environment(Invariant)`: an activity is a maximal interval, once it has ended; inside a
    parent activity (a sub-automaton), the intervals clipped to the parent's span. Its id is
    the atom `'interval@T0'`.
  - `while(Anchor, Invariant)`: the tasks of Anchor throughout which Invariant held, e.g.
    navigations while a person is in the kitchen.

What has been reported is not remembered here: an interval carries the batch in which it
was found closed, and roll_automata remembers, per run and experience, which batches it has
reported.
*/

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

%   Online, an activity is reported in the batch in which its interval was found closed:
%   the first after which the log had passed its end, so every event at its end is in.

roll_anchoring:environment_ended_in_batch(Run, environment(Invariant), Batch, Activity) :-
    invariant_closed_in_batch(Run, Invariant, Batch, T0-T1),
    interval_activity(T0-T1, Activity).

%   The closed intervals are the ended activities: an interval ending in `inf` still holds.

ended_activity(Run, Invariant, Within, Activity) :-
    invariant_intervals(Run, Invariant, Intervals),
    clipped(Within, Intervals, Clipped),
    member(T0-T1, Clipped),
    T1 \== inf,
    interval_activity(T0-T1, Activity).

interval_activity(T0-T1, activity(Id, T0, T1, succeeded)) :-
    format(atom(Id), "interval@~w", [T0]).

clipped(top, Intervals, Intervals).
clipped(activity(_, B, E, _), Intervals, Clipped) :-
    interval_intersection(Intervals, [B-E], Clipped).

roll_anchoring:user_anchor(Run, while(Anchor, Invariant), Id) :-
    roll_anchoring:anchored_task(Run, Anchor, Id),
    task_begin(Run, Id, B),
    task_end(Run, Id, E, _),
    invariant_held_throughout(Run, Invariant, B, E).
