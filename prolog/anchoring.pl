:- module(roll_anchoring,
          [ anchored_task/3,            % +Run, +Anchor, ?TaskId
            task_ref/4,                 % +Run, +This, +Ref, -TaskId
            anchor_form/2,              % +Anchor, -Form
            valid_anchor_value/2        % +Type, +Value
          ]).
:- autoload(library(lists), [nth1/3]).
:- autoload(library(solution_sequences), [distinct/2]).
:- use_module(events, [task/6, text_atom/2]).

/** <module> Anchoring experience automata in the task tree

An anchor names the tasks of a run whose activity is an episode (paper, section 4.1.1): an
entry point into the task tree, a routine execution, a goal achievement or a tagged task, and
from there navigation through the tree.

    ?- anchored_task(r1, child(routine_execution(go2pose), move), Id).

Users add anchors with clauses of the multifile roll_anchoring:user_anchor/3, for example

    roll_anchoring:user_anchor(Run, plan(Name), Id) :- roll_events:task(Run, Id, _, plan, Name, _).
*/

:- multifile user_anchor/3.
:- dynamic user_anchor/3.                % dynamic, so that spec.pl can look at its clauses

%!  anchored_task(+Run, +Anchor, ?TaskId) is nondet.
%
%   TaskId is a task of Run that Anchor designates. With TaskId unbound every such task is
%   given once, in begin order for entry anchors; with TaskId bound this is a test that
%   walks the tree from TaskId, never a pass over all tasks of a routine. Fails for an
%   unknown anchor.

anchored_task(Run0, Anchor, Id) :-
    text_atom(Run0, Run),
    (   nonvar(Id)
    ->  once(holds(Anchor, Run, Id))
    ;   distinct(Id, generate(Anchor, Run, Id))
    ).

%   generate(+Anchor, +Run, -Id): the tasks of Anchor, possibly more than once (nested
%   anchors reach a descendant through every anchored ancestor).

generate(routine_execution(R), Run, Id) :- task(Run, Id, _, routine, R, _).
generate(goal_achievement(G), Run, Id) :- task(Run, Id, _, goal, G, _).
generate(tagged(T), Run, Id) :- task(Run, Id, _, tag, T, _).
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

%   nth_child(+Run, +Parent, +N, -Id): the N-th child by begin order, which is the order of
%   the task/6 facts since events are ingested in time order.

nth_child(Run, P, N, Id) :-
    integer(N),
    findall(C, task(Run, C, P, _, _, _), Children),
    nth1(N, Children, Id).

descendant(Run, P, Id) :-
    task(Run, C, P, _, _, _),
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
%   task tree (routine_execution/1, goal_achievement/1, tagged/1), nav(AnchorArg, ValueArg,
%   Type) for a navigation term whose argument AnchorArg is again an anchor (ValueArg is
%   `none` for parent/1), user for an anchor of user_anchor/3. Type is `name` or
%   `position`, see valid_anchor_value/2. Fails for an unknown anchor. The arguments are
%   not checked: spec.pl checks them to point at the one that is wrong.

anchor_form(A, Form) :-
    nonvar(A),
    (   builtin_form(A, Form0)
    ->  Form = Form0
    ;   \+ \+ clause(user_anchor(_, A, _), _)
    ->  Form = user
    ).

builtin_form(routine_execution(_), entry(1, name)).
builtin_form(goal_achievement(_), entry(1, name)).
builtin_form(tagged(_), entry(1, name)).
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
