:- module(roll_automata,
          [ episode/3,                  % +Run, +Experience, -Episode
            new_episodes/3,             % +Run, +Experience, -Episodes
            episode_summary/4           % +Run, +Experience, -Kept, -Discarded
          ]).
:- autoload(library(error), [existence_error/2]).
:- autoload(library(apply), [foldl/4]).
:- autoload(library(aggregate), [aggregate_all/3]).
:- use_module(events, [task/6, task_begin/3, task_end/4, holds_at/4, local_at/5,
                       run_batches/3, task_ended_in_batch/3, text_atom/2]).
:- use_module(anchoring, [anchored_task/3, task_ref/4]).
:- use_module(spec, [raw_experience_def/5]).

/** <module> Raw experiences: the episodes of a run

An episode of a raw experience is one activity of a task its anchor designates (paper,
section 4.1), with the data its spec records at the task's begin and end and the reaction
its experience handling chooses:

    ?- episode(r1, navigation_time_exp, E).
    E = episode(1, 0.0, 7.5, succeeded, keep,
                [ data(begin, timestep, 0.0), data(begin, start_pose, pose(0, 0, 0)),
                  data(begin, goal_pose, pose(3, 4, 0)), data(end, timestep, 7.5) ]).

Each anchored task is its own episode, so nested (recursive) and overlapping (parallel)
runs of a routine give separate episodes. Terms reach Python through
roll_events:py_value/2.
*/

:- dynamic reported/4.                  % reported(Run, Experience, Generation, LastBatch)

%!  episode(+Run, +Experience, -Episode) is nondet.
%
%   Episode is episode(TaskId, TBegin, TEnd, Outcome, Reaction, Data) for each task of Run
%   anchored by raw experience Experience that has ended. Data is a list data(Phase, Var,
%   Value) in spec order, without the data points whose source has no value. Throws an
%   existence error if Experience is not a raw experience.

episode(Run0, Exp0, Episode) :-
    text_atom(Run0, Run), text_atom(Exp0, Exp),
    raw_spec(Exp, Anchor, Spec),
    Episode = episode(Id, _, _, _, _, _),   % a given Id makes the anchor a test
    anchored_task(Run, Anchor, Id),
    episode_of(Run, Spec, Id, Episode).

raw_spec(Exp, Anchor, spec(Begin, End, Rules)) :-
    (   raw_experience_def(Exp, Anchor, Begin, End, Rules)
    ->  true
    ;   existence_error(raw_experience, Exp)
    ).

episode_of(Run, spec(Begin, End, Rules), Id,
           episode(Id, TBegin, TEnd, Outcome, Reaction, Data)) :-
    task_end(Run, Id, TEnd, Outcome),
    task_begin(Run, Id, TBegin),
    At = at(Run, Id, Outcome),
    foldl(data_point(At, begin, TBegin), Begin, Data, EndData),
    foldl(data_point(At, end, TEnd), End, EndData, []),
    reaction(Rules, Outcome, Data, Reaction).

data_point(At, Phase, T, Var = Source, Data0, Data) :-
    (   source_value(Source, At, T, Value)
    ->  Data0 = [data(Phase, Var, Value)|Data]
    ;   Data0 = Data                    % no value (yet): leave the point out
    ).

source_value(time, _, T, T).
source_value(status, at(_, _, Outcome), _, Outcome).
source_value(fluent(F), at(Run, _, _), T, V) :-
    holds_at(Run, F, T, V).
source_value(local(Ref, Var), at(Run, Id, _), T, V) :-
    task_ref(Run, Id, Ref, TaskId),
    local_at(Run, TaskId, Var, T, V).
source_value(arg(Ref, Var), at(Run, Id, _), _, V) :-
    task_ref(Run, Id, Ref, TaskId),
    task(Run, TaskId, _, _, _, Args),
    memberchk(Var = V, Args).

%   reaction(+Rules, +Outcome, +Data, -Reaction): the reaction of the first rule whose
%   condition holds; keep if none does.

reaction([], _, _, keep).
reaction([(Condition -> R)|Rules], Outcome, Data, Reaction) :-
    (   condition(Condition, Outcome, Data)
    ->  Reaction = R
    ;   reaction(Rules, Outcome, Data, Reaction)
    ).

condition(event(abort), aborted, _).
condition(event(fail), failed(_, _), _).
condition(event(fail(Class)), failed(Class, _), _).
condition(missing(Var), _, Data) :- \+ memberchk(data(_, Var, _), Data).
condition((A ; B), O, D) :- ( condition(A, O, D) -> true ; condition(B, O, D) ).
condition((A , B), O, D) :- condition(A, O, D), condition(B, O, D).
condition(\+ A, O, D) :- \+ condition(A, O, D).

%!  new_episodes(+Run, +Experience, -Episodes) is det.
%
%   Episodes are the episodes of Experience whose task ended in a batch of Run not yet
%   reported for (Run, Experience); those batches count as reported afterwards. Called
%   after every batch it gives each episode once, at a cost that depends on the new
%   batches only. Clearing and re-ingesting Run starts again from its first batch.

new_episodes(Run0, Exp0, Episodes) :-
    text_atom(Run0, Run), text_atom(Exp0, Exp),
    raw_spec(Exp, Anchor, Spec),
    (   run_batches(Run, Gen, Last)
    ->  (   reported(Run, Exp, Gen, Done) -> true ; Done = 0 ),
        First is Done + 1,
        findall(E, ( between(First, Last, Batch),
                     task_ended_in_batch(Run, Batch, Id),
                     anchored_task(Run, Anchor, Id),
                     episode_of(Run, Spec, Id, E) ),
                Episodes),
        retractall(reported(Run, Exp, _, _)),
        assertz(reported(Run, Exp, Gen, Last))
    ;   Episodes = []
    ).

%!  episode_summary(+Run, +Experience, -Kept, -Discarded) is det.
%
%   Kept and Discarded count the episodes of Experience in Run by their reaction.

episode_summary(Run, Exp, Kept, Discarded) :-
    aggregate_all(count, episode(Run, Exp, episode(_, _, _, _, keep, _)), Kept),
    aggregate_all(count, episode(Run, Exp, episode(_, _, _, _, discard, _)), Discarded).
