:- module(roll_anchoring,
          [ anchored_task/3,            % +Run, +Anchor, ?TaskId
            anchored_activity/3,        % +Run, +Anchor, ?Activity
            activity_within/4,          % +Run, +Anchor, +Parent, -Activity
            activity_ended_in_batch/4,  % +Run, +Anchor, +Batch, -Activity
            task_ref/4,                 % +Run, +This, +Ref, -TaskId
            anchor_form/2,              % +Anchor, -Form
            valid_anchor_value/2        % +Type, +Value
          ]).
:- autoload(library(lists), [nth1/3]).
:- autoload(library(solution_sequences), [distinct/2]).
:- autoload(library(pairs), [pairs_values/2]).
:- use_module(events, [task/6, task_begin/3, task_end/4, task_ended_in_batch/3, child_task/4,
                       task_begun_between/4]).

/** <module> Anchoring experience automata in the task tree

An anchor names the tasks of a run whose activity is an episode (paper, section 4.1.1): an
entry point into the task tree, a routine execution, a goal achievement or a tagged task
(or named(Name), a task of any kind called Name, for specs that should not depend on
whether a plan step is a routine or a goal), and from there navigation through the tree.

    ?- anchored_task(r1, child(routine_execution(go2pose), move), Id).

Users add anchors with clauses of the multifile roll_anchoring:user_anchor/3, for example

    roll_anchoring:user_anchor(Run, plan(Name), Id) :- roll_events:task(Run, Id, _, plan, Name, _).

## Activities: the seam between anchors and episodes

automata.pl never asks for tasks directly: an anchor yields *activities*,
`activity(Id, TBegin, TEnd, Outcome)`, each a run of the experience automaton that has
ended. A task anchor gives task activities (Id the task id, Outcome that of task_end/4).
Environment anchors (anchors over fluent invariants, paper section 4.1.1) plug in through
three multifile hooks, without automata.pl changing:

    roll_anchoring:environment_anchor(Anchor)             % Anchor is answered by the hooks below
    roll_anchoring:environment_activity(Run, Anchor, Within, Activity)
    roll_anchoring:environment_ended_in_batch(Run, Anchor, Batch, Activity)

Within is `top` (episodes of a raw experience) or the parent's activity (a sub-automaton):
an environment activity inside a task, say. The ids of environment activities are theirs
to choose (they key stored experiences with the run); a task reference such as
local(this, V) finds nothing in an activity that is no task, so such data is left out.
A task anchor inside an environment activity takes the tasks that run wholly within it, so
the sub-episodes are known when the activity ends, online as afterwards.
*/

:- multifile user_anchor/3.
:- dynamic user_anchor/3.                % dynamic, so that spec.pl can look at its clauses
:- multifile environment_anchor/1, environment_activity/4, environment_ended_in_batch/4.
:- dynamic environment_anchor/1, environment_activity/4, environment_ended_in_batch/4.

%!  anchored_task(+Run, +Anchor, ?TaskId) is nondet.
%
%   TaskId is a task of Run that Anchor designates. With TaskId unbound every such task is
%   given once, in begin order for entry anchors; with TaskId bound this is a test that
%   walks the tree from TaskId, never a pass over all tasks of a routine. Fails for an
%   unknown anchor.

anchored_task(Run, Anchor, Id) :-
    (   nonvar(Id)
    ->  once(holds(Anchor, Run, Id))
    ;   distinct(Id, generate(Anchor, Run, Id))
    ).

%!  anchored_activity(+Run, +Anchor, ?Activity) is nondet.
%
%   Activity, activity(Id, TBegin, TEnd, Outcome), is an ended activity of Anchor in Run.
%   With the Id of Activity bound this is a test of that one activity.

anchored_activity(Run, Anchor, Activity) :-
    (   environment_anchor(Anchor)
    ->  environment_activity(Run, Anchor, top, Activity)
    ;   Activity = activity(Id, _, _, _),
        anchored_task(Run, Anchor, Id),
        task_activity(Run, Id, Activity)
    ).

%!  activity_within(+Run, +Anchor, +Parent, -Activity) is nondet.
%
%   Activity is an ended activity of Anchor inside the activity Parent, in begin order:
%   for a task anchor inside a task, the descendant tasks of Parent's task that Anchor
%   designates (so routine_execution(grip) inside a pick_up activity is every grip below
%   that pick_up); the walk costs the size of Parent's subtree, never a pass over all
%   tasks of a routine.

activity_within(Run, Anchor, Parent, Activity) :-
    (   environment_anchor(Anchor)
    ->  environment_activity(Run, Anchor, Parent, Activity)
    ;   findall(TB-A, task_activity_within(Run, Anchor, Parent, TB, A), Pairs),
        keysort(Pairs, Sorted),                 % stable: equal begins keep tree order
        pairs_values(Sorted, Activities),
        member(Activity, Activities)
    ).

task_activity_within(Run, Anchor, activity(PId, PB, PE, _), TB, A) :-
    A = activity(Id, TB, _, _),
    (   task(Run, PId, _, _, _, _)
    ->  descendant(Run, PId, Id),
        once(holds(Anchor, Run, Id)),
        task_activity(Run, Id, A)
    ;   task_begun_between(Run, PB, PE, Id),   % inside an environment activity: by time
        once(holds(Anchor, Run, Id)),
        task_activity(Run, Id, A),
        A = activity(_, _, TE, _),
        TE =< PE                                % wholly inside, so known when the parent ends
    ).

%!  activity_ended_in_batch(+Run, +Anchor, +Batch, -Activity) is nondet.
%
%   Activity is an activity of Anchor that ended in batch number Batch of Run: the index
%   new_episodes/3 works from, so its cost is that of the batch.

activity_ended_in_batch(Run, Anchor, Batch, Activity) :-
    (   environment_anchor(Anchor)
    ->  environment_ended_in_batch(Run, Anchor, Batch, Activity)
    ;   task_ended_in_batch(Run, Batch, Id),
        anchored_task(Run, Anchor, Id),
        task_activity(Run, Id, Activity)
    ).

task_activity(Run, Id, activity(Id, TBegin, TEnd, Outcome)) :-
    task_end(Run, Id, TEnd, Outcome),
    task_begin(Run, Id, TBegin).

%   generate(+Anchor, +Run, -Id): the tasks of Anchor, possibly more than once (nested
%   anchors reach a descendant through every anchored ancestor).

generate(routine_execution(R), Run, Id) :- task(Run, Id, _, routine, R, _).
generate(goal_achievement(G), Run, Id) :- task(Run, Id, _, goal, G, _).
generate(tagged(T), Run, Id) :- task(Run, Id, _, tag, T, _).
generate(named(N), Run, Id) :- task(Run, Id, _, _, N, _).
generate(child(A, Name), Run, Id) :-
    generate(A, Run, P),
    task(Run, Id, P, _, Name, _).
generate(subtask(A, N), Run, Id) :-
    generate(A, Run, P),
    nth_child(Run, P, N, Id).
generate(descendant(A, Name), Run, Id) :-
    generate(A, Run, P),
    descendant(Run, P, Id),
    task(Run, Id, _, _, Name, _).
generate(parent(A), Run, Id) :-
    generate(A, Run, C),
    task(Run, C, Id, _, _, _),
    Id \== none.
generate('$task'(Id), _, Id).
generate(A, Run, Id) :-
    user_anchor(Run, A, Id).

%   holds(+Anchor, +Run, +Id): Id is a task of Anchor; walks from Id up or down the tree,
%   so the test never enumerates all tasks of a routine.

holds(routine_execution(R), Run, Id) :- task(Run, Id, _, routine, R, _).
holds(goal_achievement(G), Run, Id) :- task(Run, Id, _, goal, G, _).
holds(tagged(T), Run, Id) :- task(Run, Id, _, tag, T, _).
holds(named(N), Run, Id) :- task(Run, Id, _, _, N, _).
holds(child(A, Name), Run, Id) :-
    task(Run, Id, P, _, Name, _),
    P \== none,
    holds(A, Run, P).
holds(subtask(A, N), Run, Id) :-
    task(Run, Id, P, _, _, _),
    P \== none,
    nth_child(Run, P, N, Id0),
    Id0 == Id,
    holds(A, Run, P).
holds(descendant(A, Name), Run, Id) :-
    task(Run, Id, _, _, Name, _),
    ancestor(Run, Id, P),
    holds(A, Run, P).
holds(parent(A), Run, Id) :-
    task(Run, C, Id, _, _, _),
    holds(A, Run, C).
holds('$task'(Id), _, Id).
holds(A, Run, Id) :-
    user_anchor(Run, A, Id).

%   nth_child(+Run, +Parent, +N, -Id): the N-th child by begin order, as numbered when it
%   began (so forgetting earlier children does not renumber it).

nth_child(Run, P, N, Id) :-
    integer(N),
    child_task(Run, P, N, Id).

descendant(Run, P, Id) :-              % by child_task/4: indexed on the parent
    child_task(Run, P, _, C),
    (   Id = C
    ;   descendant(Run, C, Id)
    ).

ancestor(Run, Id, A) :-
    task(Run, Id, P, _, _, _),
    P \== none,
    (   A = P
    ;   ancestor(Run, P, A)
    ).

%!  task_ref(+Run, +This, +Ref, -TaskId) is semidet.
%
%   TaskId is the task that Ref designates relative to the task This: Ref is `this` or a
%   navigation term around it, as in `local(parent(this), Var)`. The first such task if
%   there are several; fails if there is none.

task_ref(_, This, this, Id) :- !,
    Id = This.
task_ref(Run, This, Ref, Id) :-
    this_task(Ref, This, Anchor),
    once(anchored_task(Run, Anchor, Id)).

this_task(this, This, '$task'(This)) :- !.
this_task(Ref, This, Anchor) :-
    navigation_arg(Ref, I), !,
    Ref =.. [F|Args0],
    nth1(I, Args0, Sub),
    this_task(Sub, This, SubAnchor),
    replace_nth1(I, Args0, SubAnchor, Args),
    Anchor =.. [F|Args].

replace_nth1(1, [_|T], X, [X|T]) :- !.
replace_nth1(N, [H|T0], X, [H|T]) :- N1 is N - 1, replace_nth1(N1, T0, X, T).

%!  anchor_form(+Anchor, -Form) is semidet.
%
%   Form describes the shape of Anchor: entry(ValueArg, Type) for an entry point into the
%   task tree (routine_execution/1, goal_achievement/1, tagged/1, named/1), nav(AnchorArg, ValueArg,
%   Type) for a navigation term whose argument AnchorArg is again an anchor (ValueArg is
%   `none` for parent/1), user for an anchor of user_anchor/3 or an environment anchor. Type is `name` or
%   `position`, see valid_anchor_value/2. Fails for an unknown anchor. The arguments are
%   not checked: spec.pl checks them to point at the one that is wrong.

anchor_form(A, Form) :-
    nonvar(A),
    (   builtin_form(A, Form0)
    ->  Form = Form0
    ;   \+ \+ clause(user_anchor(_, A, _), _)
    ->  Form = user
    ;   environment_anchor(A)
    ->  Form = user
    ).

builtin_form(routine_execution(_), entry(1, name)).
builtin_form(goal_achievement(_), entry(1, name)).
builtin_form(tagged(_), entry(1, name)).
builtin_form(named(_), entry(1, name)).
builtin_form(child(_, _), nav(1, 2, name)).
builtin_form(subtask(_, _), nav(1, 2, position)).
builtin_form(descendant(_, _), nav(1, 2, name)).
builtin_form(parent(_), nav(1, none, none)).

%!  valid_anchor_value(+Type, +Value) is semidet.
%
%   Value is right for the argument Type of anchor_form/2: a `name` is an atom, a
%   `position` an integer from 1.

valid_anchor_value(name, V) :- atom(V).
valid_anchor_value(position, V) :- integer(V), V >= 1.
valid_anchor_value(none, _).

%   The I-th argument of Ref is where navigation continues, when Ref is a valid
%   navigation term.

navigation_arg(Ref, I) :-
    anchor_form(Ref, nav(I, J, Type)),
    (   J == none -> true ; arg(J, Ref, V), valid_anchor_value(Type, V) ).
