:- module(roll_automata,
          [ episode/3,                  % +Run, +Experience, -Episode
            new_episodes/3,             % +Run, +Experience, -Episodes
            episode_summary/4,          % +Run, +Experience, -Kept, -Discarded
            episode_reaction/5,         % +Run, +Experience, ?Id, -Reaction, -Why
            sub_episode/5               % +Run, +Experience, ?Id, ?Path, -SubEpisode
          ]).
:- autoload(library(error), [existence_error/2]).
:- autoload(library(apply), [foldl/4, partition/4, exclude/3]).
:- autoload(library(aggregate), [aggregate_all/3]).
:- autoload(library(lists), [member/2, append/3, max_list/2, min_list/2]).
:- autoload(library(pairs), [pairs_values/2]).
:- use_module(events, [task/6, task_begin/3, task_end/4, holds_at/4, local_at/5,
                       fluent_window/5, local_window/6, fluent_samples/4, local_samples/5,
                       run_batches/3]).
:- use_module(anchoring, [anchored_activity/3, activity_within/4, activity_ended_in_batch/4,
                          task_ref/4]).
:- use_module(spec, [raw_automaton_def/3, sub_automaton_path/3]).
:- use_module(abstraction, [expression_value/4]).
:- use_module(invariant, [invariant_held_during/4]).

/** <module> Raw experiences: the episodes of a run

An episode of a raw experience is one activity of its anchor (paper, section 4.1): for a
task anchor, one run of an anchored task. It carries the data its spec records at the
activity's begin and end and during it, the runs of its sub-automata, and the reaction its
experience handling chooses:

    ?- episode(r1, navigation_time_exp, E).
    E = episode(1, 0.0, 7.5, succeeded, keep,
                [ data(begin, timestep, 0.0), data(begin, start_pose, pose(0, 0, 0)),
                  data(begin, goal_pose, pose(3, 4, 0)), data(end, timestep, 7.5) ]).

Data is, in this order: data(begin, Var, Value) and data(end, Var, Value) as the spec
lists them, data(during, Var, Series) with Series a list T-Value in time order, and the
sub-episodes sub(Name, Id, TBegin, TEnd, Outcome, SubData) in begin order, SubData of the
same form. A flat automaton without during([...]) has only data/3 terms, as before.

Hierarchical automata (paper, Figure 4): the item subautomaton(Name, Anchor, Items) of an
automaton is anchored *within* its parent's activity, so

    subautomaton(pick_up, routine_execution(pick_up),
                 [ subautomaton(grip, routine_execution(grip), [begin([t = time])]) ])

finds every grip task below each pick_up task below the episode's task; each run is a
sub-episode with its own data, and a sub-automaton may run any number of times. Their
order is free unless the automaton has order([A, B, ...]): then every run of A must begin
no later than the first run of B (and so on for every pair); an episode that breaks the
order is discarded (its Why is order(Automaton, Names)).

Failure handling (paper, section 4.1.3): the first rule Condition -> Reaction of
experience_handling([...]) whose condition holds decides; else an uninteresting(Name,
Condition) condition that holds at any time during the episode discards it; else it is
kept. Reactions are discard, keep, and keep(Edits) with edits add(Var = Expr) (an end data
point), delete(Var) and replace(Var = Expr), in order, Expr an abstraction expression over
the episode's data (an edit whose expression needs missing data is left out). The episode
term shows keep or discard; episode_reaction/5 gives the full reaction and why.

Each anchored activity is its own episode, so nested (recursive) and overlapping
(parallel) runs give separate episodes. Terms reach Python through roll_events:py_value/2.
*/

:- dynamic reported/4.                  % reported(Run, Experience, Generation, LastBatch)

%!  episode(+Run, +Experience, -Episode) is nondet.
%
%   Episode is episode(Id, TBegin, TEnd, Outcome, Reaction, Data) for each ended activity
%   of Run anchored by raw experience Experience, Reaction keep or discard, Data as in the
%   module doc, without the data points whose source has no value. Throws an existence
%   error if Experience is not a raw experience.

episode(Run, Exp, Episode) :-
    judged_episode(Run, Exp, Episode, _, _).

%!  episode_reaction(+Run, +Experience, ?Id, -Reaction, -Why) is nondet.
%
%   Reaction is what the experience handling did with episode Id: discard, keep or
%   keep(Edits). Why is rule(Condition) for the rule that decided, uninteresting(Name,
%   Condition), order(Automaton, Names) for a broken order, or none when nothing matched.

episode_reaction(Run, Exp, Id, Reaction, Why) :-
    judged_episode(Run, Exp, episode(Id, _, _, _, _, _), Reaction, Why).

judged_episode(Run, Exp, Episode, Reaction, Why) :-
    raw_spec(Exp, Root, Handling),
    arg(2, Root, Anchor),
    Episode = episode(Id, _, _, _, _, _),
    Activity = activity(Id, _, _, _),       % a given Id makes the anchor a test
    anchored_activity(Run, Anchor, Activity),
    episode_of(Run, Exp, Root, Handling, Activity, Episode, Reaction, Why).

raw_spec(Exp, Root, Handling) :-
    (   raw_automaton_def(Exp, Root, Handling)
    ->  true
    ;   existence_error(raw_experience, Exp)
    ).

episode_of(Run, Exp, Root, Handling, Activity, Episode, Reaction, Why) :-
    Activity = activity(Id, TBegin, TEnd, Outcome),
    node_data(Run, Root, Activity, Data0),
    judge(j(Run, Exp, Activity, Data0), Root, Handling, Reaction, Why),
    react(Reaction, Exp, Data0, Data, Short),
    Episode = episode(Id, TBegin, TEnd, Outcome, Short, Data).

%!  sub_episode(+Run, +Experience, ?Id, ?Path, -SubEpisode) is nondet.
%
%   SubEpisode, sub(Name, SubId, TBegin, TEnd, Outcome, Data), is a run of the
%   sub-automaton at Path (a list of names from the root's sub-automata down) inside
%   episode Id: the way to the sub-episodes, and their task ids, of an episode.

sub_episode(Run, Exp, Id, Path, Sub) :-
    episode(Run, Exp, episode(Id, _, _, _, _, Data)),
    sub_in(Data, Path, Sub).

sub_in(Data, [Name|Rest], Sub) :-
    member(S, Data),
    S = sub(Name, _, _, _, _, SubData),
    (   Rest = [], Sub = S
    ;   sub_in(SubData, Rest, Sub)
    ).

                 /*******************************
                 *             DATA             *
                 *******************************/

%   node_data(+Run, +Node, +Activity, -Data): the data of one run of an automaton node.

node_data(Run, node(_, _, Begin, End, During, Subs, _), Activity, Data) :-
    Activity = activity(Id, TBegin, TEnd, Outcome),
    At = at(Run, Id, Outcome),
    data_points(Begin, At, begin, TBegin, Data, Data1),
    data_points(End, At, end, TEnd, Data1, Data2),
    series_points(During, At, TBegin, TEnd, Data2, SubEpisodes),
    sub_episodes(Run, Subs, Activity, SubEpisodes).

sub_episodes(_, [], _, []) :- !.
sub_episodes(Run, Subs, Parent, SubEpisodes) :-
    findall(TB-sub(Name, Id, TB, TE, O, D),
            ( member(Sub, Subs),
              Sub = node(Name, Anchor, _, _, _, _, _),
              activity_within(Run, Anchor, Parent, A),
              A = activity(Id, TB, TE, O),
              node_data(Run, Sub, A, D) ),
            Pairs),
    keysort(Pairs, Sorted),                 % stable: at equal begins, spec order
    pairs_values(Sorted, SubEpisodes).

%   data_points(+Bindings, +At, +Phase, +T, -Data0, ?Data): the data points of Phase at T,
%   a binding Var = Source each; a point without value (yet) is left out. (A plain
%   recursion, not foldl with a closure: this runs for every point of every episode.)

data_points([], _, _, _, Data, Data).
data_points([Var = Source|Bindings], At, Phase, T, Data0, Data) :-
    (   source_value(Source, At, T, Value)
    ->  Data0 = [data(Phase, Var, Value)|Data1]
    ;   Data0 = Data1
    ),
    data_points(Bindings, At, Phase, T, Data1, Data).

source_value(time, _, T, T).
source_value(status, at(_, _, Outcome), _, Outcome).
source_value(status(Ref), at(Run, Id, _), T, V) :-
    task_ref(Run, Id, Ref, TaskId),
    status_at(Run, TaskId, T, V).
source_value(fluent(F), at(Run, _, _), T, V) :-
    holds_at(Run, F, T, V).
source_value(local(Ref, Var), at(Run, Id, _), T, V) :-
    task_ref(Run, Id, Ref, TaskId),
    local_at(Run, TaskId, Var, T, V).
source_value(arg(Ref, Var), at(Run, Id, _), _, V) :-
    task_ref(Run, Id, Ref, TaskId),
    task(Run, TaskId, _, _, _, Args),
    memberchk(Var = V, Args).

%   status_at(+Run, +Task, +T, -Status): running from its begin, its outcome from its end;
%   fails before its begin.

status_at(Run, Task, T, Status) :-
    task_begin(Run, Task, TB),
    TB =< T,
    (   task_end(Run, Task, TE, Outcome), TE =< T
    ->  Status = Outcome
    ;   Status = running
    ).

%   series_points(+Bindings, +At, +TBegin, +TEnd, -Data0, ?Data): the series of the
%   during([...]) bindings Var = Sampling; an empty series is left out, as a data point
%   without value.

series_points([], _, _, _, Data, Data).
series_points([Var = Sampling|Bindings], At, TB, TE, Data0, Data) :-
    series(Sampling, At, TB, TE, Series),
    (   Series == []
    ->  Data0 = Data1
    ;   Data0 = [data(during, Var, Series)|Data1]
    ),
    series_points(Bindings, At, TB, TE, Data1, Data).

series(on_change(fluent(F)), at(Run, _, _), TB, TE, S) :-
    fluent_window(Run, F, TB, TE, S).
series(on_change(local(Ref, Var)), at(Run, Id, _), TB, TE, S) :-
    (   task_ref(Run, Id, Ref, TaskId)
    ->  local_window(Run, TaskId, Var, TB, TE, S)
    ;   S = []
    ).
series(on_change(status), at(_, _, Outcome), TB, TE, [TB-running, TE-Outcome]).
series(on_change(status(Ref)), at(Run, Id, _), TB, TE, S) :-
    (   task_ref(Run, Id, Ref, TaskId)
    ->  status_series(Run, TaskId, TB, TE, S)
    ;   S = []
    ).
series(every(Dt, Source), At, TB, TE, S) :-
    sample_times(TB, TE, Dt, 0, Ts),
    samples(Source, At, Ts, TE, S).

%   samples(+Source, +At, +Times, +TEnd, -Samples): T-Value for each time of Times at which
%   Source has a value. A fluent's or a local's series is walked forward once
%   (roll_events:fluent_samples/4), not searched at every sample.

samples(fluent(F), at(Run, _, _), Ts, _, S) :- !,
    fluent_samples(Run, F, Ts, S).
samples(local(Ref, Var), at(Run, Id, _), Ts, _, S) :- !,
    (   task_ref(Run, Id, Ref, TaskId)
    ->  local_samples(Run, TaskId, Var, Ts, S)
    ;   S = []
    ).
samples(status, at(_, _, Outcome), Ts, TE, S) :- !,
    status_samples(Ts, TE, Outcome, S).
samples(Source, At, Ts, _, S) :-
    findall(T-V, ( member(T, Ts), source_value(Source, At, T, V) ), S).

status_samples([], _, _, []).
status_samples([T|Ts], TE, Outcome, [T-V|S]) :-
    (   T >= TE -> V = Outcome ; V = running ),
    status_samples(Ts, TE, Outcome, S).

%   The K-th sample is at TB + K*Dt (not summed, so rounding does not accumulate).

sample_times(TB, TE, Dt, K, Ts) :-
    T is TB + K * Dt,
    (   T =< TE
    ->  Ts = [T|Ts1],
        K1 is K + 1,
        sample_times(TB, TE, Dt, K1, Ts1)
    ;   Ts = []
    ).

status_series(Run, Task, TB, TE, S) :-
    (   status_at(Run, Task, TB, S0) -> S = [TB-S0|S1] ; S = S1 ),
    findall(T-V, ( status_change(Run, Task, T, V), T > TB, T =< TE ), S1).

status_change(Run, Task, T, running) :- task_begin(Run, Task, T).
status_change(Run, Task, T, Outcome) :- task_end(Run, Task, T, Outcome).

                 /*******************************
                 *          REACTIONS           *
                 *******************************/

%   judge(+J, +Root, +Handling, -Reaction, -Why): J is j(Run, Experience, Activity, Data).

judge(J, Root, handling(Rules, Uninteresting), Reaction, Why) :-
    J = j(_, _, _, Data),
    (   order_broken(Root, Data, Broken)
    ->  Reaction = discard, Why = Broken
    ;   member((C -> R), Rules), condition(C, J, Uninteresting)
    ->  Reaction = R, Why = rule(C)
    ;   member(Name-C, Uninteresting), uninteresting(C, J)
    ->  Reaction = discard, Why = uninteresting(Name, C)
    ;   Reaction = keep, Why = none
    ).

%   order_broken(+Node, +Data, -Why): a run of Node (data Data), or of a sub-automaton
%   inside it, has runs of its sub-automata out of the order it names.

order_broken(node(Name, _, _, _, _, Subs, Order), Data, Why) :-
    (   Order \== none,
        append(_, [A|Later], Order),
        member(B, Later),
        last_begin(A, Data, TA),
        first_begin(B, Data, TB),
        TA > TB
    ->  Why = order(Name, Order)
    ;   member(Sub, Subs),
        arg(1, Sub, SubName),
        member(sub(SubName, _, _, _, _, SubData), Data),
        order_broken(Sub, SubData, Why)
    ->  true
    ).

last_begin(Name, Data, T) :-
    findall(TB, member(sub(Name, _, TB, _, _, _), Data), Ts),
    max_list(Ts, T).
first_begin(Name, Data, T) :-
    findall(TB, member(sub(Name, _, TB, _, _, _), Data), Ts),
    min_list(Ts, T).

condition(event(E), j(_, _, activity(_, _, _, Outcome), _), _) :- !,
    event(E, Outcome).
condition(event(E, Sub), J, _) :- !,
    sub_run(J, Sub, sub(_, _, _, _, Outcome, _)),
    event(E, Outcome), !.
condition(ran(Sub), J, _) :- !,
    once(sub_run(J, Sub, _)).
condition(missing(Ref), J, _) :- !,
    \+ recorded(Ref, J).
condition(recorded(Ref), J, _) :- !,
    recorded(Ref, J).
condition(uninteresting(Name), J, Uninteresting) :- !,
    memberchk(Name-C, Uninteresting),
    uninteresting(C, J).
condition((A ; B), J, U) :- !, ( condition(A, J, U) -> true ; condition(B, J, U) ).
condition((A , B), J, U) :- !, condition(A, J, U), condition(B, J, U).
condition(\+ A, J, U) :- \+ condition(A, J, U).

event(abort, aborted).
event(fail, failed(_, _)).
event(fail(Class), failed(Class, _)).

%   recorded(+Ref, +J): Var at any phase of the root, var(Var, Phase), or var(Var, Sub,
%   Phase) in some run of Sub.

recorded(var(X, Sub, Phase), J) :- !,
    sub_run(J, Sub, sub(_, _, _, _, _, Data)),
    memberchk(data(Phase, X, _), Data), !.
recorded(var(X, Phase), j(_, _, _, Data)) :- !,
    memberchk(data(Phase, X, _), Data).
recorded(X, j(_, _, _, Data)) :-
    memberchk(data(_, X, _), Data).

%   sub_run(+J, +Sub, -Run): a run of the sub-automaton Sub (a name or a path) anywhere
%   in the episode.

sub_run(j(_, Exp, _, Data), Sub, Run) :-
    sub_automaton_path(Exp, Sub, Path),
    sub_in(Data, Path, Run).

%   uninteresting(+Invariant, +J): Invariant held at some instant of the episode's span
%   [TBegin, TEnd), by the one evaluator of invariants (their maximal intervals).

uninteresting(Invariant, j(Run, _, activity(_, TB, TE, _), _)) :-
    invariant_held_during(Run, Invariant, TB, TE).

%   react(+Reaction, +Experience, +Data0, -Data, -Short): the data kept, and keep or
%   discard for the episode term.

react(discard, _, Data, Data, discard).
react(keep, _, Data, Data, keep).
react(keep(Edits), Exp, Data0, Data, keep) :-
    foldl(edit(Exp), Edits, Data0, Data).

edit(Exp, Edit, Data0, Data) :-         % the edit first: indexed, no choice point
    edit_(Edit, Exp, Data0, Data).

edit_(delete(Var), _, Data0, Data) :-
    exclude(data_named(Var), Data0, Data).
edit_(add(Var = Expr), Exp, Data0, Data) :-
    (   expression_value(Expr, Exp, Data0, Value)
    ->  partition(is_data, Data0, Points, Subs),
        append(Points, [data(end, Var, Value)|Subs], Data)
    ;   Data = Data0
    ).
edit_(replace(Var = Expr), Exp, Data0, Data) :-
    (   expression_value(Expr, Exp, Data0, Value)
    ->  (   memberchk(data(_, Var, _), Data0)
        ->  foldl(replace_value(Var, Value), Data0, Data, [])
        ;   edit_(add(Var = Value), Exp, Data0, Data)
        )
    ;   Data = Data0
    ).

data_named(Var, data(_, Var, _)).
is_data(data(_, _, _)).

replace_value(Var, Value, D0, [D|Ds], Ds) :-
    (   D0 = data(Phase, Var, _) -> D = data(Phase, Var, Value) ; D = D0 ).

                 /*******************************
                 *        NEW EPISODES          *
                 *******************************/

%!  new_episodes(+Run, +Experience, -Episodes) is det.
%
%   Episodes are the episodes of Experience whose activity ended in a batch of Run not yet
%   reported for (Run, Experience); those batches count as reported afterwards. Called
%   after every batch it gives each episode once, at a cost that depends on the new
%   batches only. A hierarchical episode is reported when its root activity ends, with all
%   its sub-episodes (they end before it). Clearing and re-ingesting Run starts again from
%   its first batch.

new_episodes(Run, Exp, Episodes) :-
    raw_spec(Exp, Root, Handling),
    arg(2, Root, Anchor),
    (   run_batches(Run, Gen, Last)
    ->  (   reported(Run, Exp, Gen, Done) -> true ; Done = 0 ),
        First is Done + 1,
        findall(E, ( between(First, Last, Batch),
                     activity_ended_in_batch(Run, Anchor, Batch, Activity),
                     episode_of(Run, Exp, Root, Handling, Activity, E, _, _) ),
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
