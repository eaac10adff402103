:- module(roll,
          [ % runs and experiences
            run/1,                      % ?Run (roll_events)
            experience/1,               % ?Experience
            raw_experience/1,           % ?Experience
            abstract_experience/2,      % ?Experience, ?Parent
            % episodes
            episode/2,                  % ?Experience, ?Episode
            episode_run/2,              % +Episode, -Run
            episode_experience/2,       % +Episode, -Experience
            episode_id/2,               % +Episode, -Id
            episode_begin/2,            % +Episode, -T
            episode_end/2,              % +Episode, -T
            episode_duration/2,         % +Episode, -Seconds
            episode_value/4,            % +Episode, ?Phase, ?Name, -Value
            episode_data/2,             % +Episode, -Data
            episode_outcome/2,          % +Episode, -Outcome
            episode_failure/3,          % +Episode, -Class, -Message
            episode_reaction/3,         % +Episode, -Reaction, -Why
            episode_kept/1,             % +Episode
            episode_task/2,             % +Episode, -Task
            sub_episode/2,              % +Episode, -SubEpisode
            sub_episode/3,              % +Episode, ?Name, -SubEpisode
            episode_counts/4,           % ?Run, +Experience, -Kept, -Discarded
            abstraction_failure/4,      % ?Run, ?Experience, ?Id, -Message
            % tasks
            task/1,                     % ?Task
            task_kind/2,                % +Task, -Kind
            task_name/2,                % +Task, -Name
            task_args/2,                % +Task, -Args
            task_arg/3,                 % +Task, ?Name, -Value
            task_parent/2,              % +Task, -Parent
            task_child/2,               % +Task, -Child
            task_begin/2,               % +Task, -T
            task_end/2,                 % +Task, -T
            task_outcome/2,             % +Task, -Outcome
            task_local/4,               % +Task, +Var, +T, -Value
            % time
            time_span/3,                % +Thing, -TBegin, -TEnd
            during/2,                   % ?Thing, +Thing
            overlaps/2,                 % ?Thing, +Thing
            before/2,                   % +Thing, +Thing
            after/2,                    % +Thing, +Thing
            meets/2,                    % +Thing, +Thing
            % fluents
            fluent/2,                   % ?Run, ?Fluent
            fluent_at/4,                % +Run, +Fluent, +T, -Value
            fluent_changes/3,           % +Run, +Fluent, -Changes (roll_events)
            fluent_during/3,            % +Thing, +Fluent, -Points
            % questions as text: what `roll query` and `roll shell` call
            question/3,                 % +Text, +Options, -Result
            sandbox_shell/0
          ]).
:- reexport(events, [run/1, fluent_changes/3]).   % as they are: one predicate, two names would clash
:- use_module(events, [task/6, task_begin/3, task_end/4, child_task/4, task_begun_between/4,
                       holds_at/4, local_at/5, fluent_window/5, run_batches/3]).
:- use_module(automata, []).
:- use_module(spec, [raw_automaton_def/3, experience_info/2, spec_file/2, derived_unit/2]).
:- use_module(text_scan, [unclosed_quote/3]).
:- use_module(intervals, [interval_meets_span/3, interval_covers_span/3, time_before/2]).
:- use_module(rows, [kept_episode/1, episode_row/2, unit_rows/4, rows_and_failures/3]).
:- use_module(messages, [message_text/2, nearest_name/3]).
:- use_module(library(sandbox), [safe_goal/1]).
:- use_module(question_bounds, [allowed_goal/1, term_within_bounds/2, text_within_bounds/2, question_bound/2]).
:- autoload(library(error), [must_be/2, type_error/2, existence_error/2, instantiation_error/1]).
:- autoload(library(lists), [member/2, memberchk/2, nth1/3, last/2]).
:- autoload(library(apply), [include/3, exclude/3, partition/4, maplist/3, foldl/4]).
:- autoload(library(option), [option/3]).
:- autoload(library(time), [call_with_time_limit/2]).
:- autoload(library(http/json), [json_write/3]).

/** <module> Questions about recorded runs: episodes, tasks, fluents

Load this one file to ask about the episodes of past runs, in SWI-Prolog terms (`roll shell
LOG...` opens a toplevel with it loaded and the logs read; `roll query LOG... 'GOAL'` asks one
question). Every predicate reads the event store (prolog/events.pl) and the loaded specs; none
changes them. docs/prolog-api.md is the reference, with examples.

    ?- episode(navigation_time_exp, E), episode_value(E, begin, goal_pose, Goal),
       episode_duration(E, D).
    E = episode(simrun, navigation_time_exp, 3),
    Goal = pose(-1.6572212237448651, 1.0265375351775712, 1.4147425266525917),
    D = 8.05 ;
    ...

## Handles

An episode is named by a small term, its *handle*, so answers print short and one episode can
be passed from predicate to predicate:

    episode(Run, Experience, Id)        an episode of a raw or an abstract experience; Id is its
                                        task's id (an environment activity's id for episodes
                                        anchored to the environment; for an abstract experience
                                        written for_each(Sub), the sub-episode's task)
    sub_episode(Parent, Name, Id)       a run of the sub-automaton Name inside the episode (or
                                        sub-episode) Parent; Id its task's id
    task(Run, Id)                       a task of the plan

What an episode holds is computed from the store when asked, by the rules that recognise
episodes while a robot runs (automata.pl for raw experiences, abstraction.pl for abstract
ones), so a question sees what an observer found. The store holds what the observer kept:
`roll query` and `roll shell` keep every event of their logs.

## Time

Episodes and tasks span [Begin, End): closed at the begin, open at the end, as intervals.pl
relates intervals to spans; a task still running ends at `inf`. during/2, overlaps/2,
before/2, after/2 and meets/2 relate any two of them (or plain spans `Begin-End`) by that one
rule.

## The sandbox

All predicates above question/3 are pure reads and declared safe for library(sandbox) at the
end of this file, so a goal from the command line may call them: question/3 refuses, before
running it, any goal that could reach files, processes, the network or the store's facts.
*/

                 /*******************************
                 *     RUNS AND EXPERIENCES     *
                 *******************************/

%!  run(?Run) is nondet.
%
%   Run is a run whose events are in the store (each log `roll query` reads is one):
%   roll_events:run/1, exported from here as it is.

%!  experience(?Experience) is nondet.
%!  raw_experience(?Experience) is nondet.
%!  abstract_experience(?Experience, ?Parent) is nondet.
%
%   The experiences of the loaded specs: raw ones recognised in the events, abstract ones
%   computed from the episodes of their Parent (a raw or an abstract experience).

experience(Exp) :-
    (   raw_experience(Exp)
    ;   abstract_experience(Exp, _)
    ).

raw_experience(Exp) :-
    raw_automaton_def(Exp, _, _).

abstract_experience(Exp, Parent) :-
    spec_file(Exp, _),
    \+ raw_automaton_def(Exp, _, _),
    catch(experience_info(Exp, abstract(Parent, _, _, _, _)), error(existence_error(_, _), _), fail).

                 /*******************************
                 *           EPISODES           *
                 *******************************/

%!  episode(?Experience, ?Episode) is nondet.
%
%   Episode, a handle episode(Run, Experience, Id), is an episode of Experience, in the
%   order of their begins within each run, runs in the order they were read. Kept and
%   discarded episodes of a raw experience both count (episode_reaction/3 tells them apart);
%   an abstract experience has a row for each kept episode its abstraction could compute
%   (abstraction_failure/4 gives the others). Bind Run or Id in Episode to ask about one run
%   or one episode. Throws an existence error for an Experience no loaded spec defines.

episode(Exp, Episode) :-
    Episode = episode(Run, Exp, Id),
    (   nonvar(Exp)
    ->  must_be(atom, Exp),
        (   experience(Exp) -> true ; existence_error(experience, Exp) )
    ;   experience(Exp)
    ),
    run(Run),
    (   raw_experience(Exp)
    ->  roll_automata:episode(Run, Exp, episode(Id, _, _, _, _, _))
    ;   abstract_row(Run, Exp, Id, _)
    ).

%!  episode_run(+Episode, -Run) is det.
%!  episode_experience(+Episode, -Experience) is det.
%!  episode_id(+Episode, -Id) is det.
%
%   The parts of an episode's handle; a sub-episode's run and experience are its parent's,
%   its experience the raw experience whose automaton it is a run of.

episode_run(Episode, Run) :-
    episode_root(Episode, episode(Run, _, _)).

episode_experience(Episode, Exp) :-
    episode_root(Episode, episode(_, Exp, _)).

episode_id(Episode, Id) :-
    handle(Episode),
    (   Episode = episode(_, _, Id) -> true ; Episode = sub_episode(_, _, Id) ).

episode_root(Episode, Root) :-
    handle(Episode),
    root_of(Episode, Root).

root_of(episode(R, E, I), episode(R, E, I)).
root_of(sub_episode(Parent, _, _), Root) :- root_of(Parent, Root).

%!  episode_begin(+Episode, -T) is semidet.
%!  episode_end(+Episode, -T) is semidet.
%!  episode_duration(+Episode, -Seconds) is semidet.
%
%   When Episode began and ended, in the run's seconds, and how long it took. Fail for a
%   handle that names no episode.

episode_begin(Episode, T) :-
    episode_info(Episode, info(_, T, _, _, _)).

episode_end(Episode, T) :-
    episode_info(Episode, info(_, _, T, _, _)).

episode_duration(Episode, D) :-
    episode_info(Episode, info(_, TB, TE, _, _)),
    D is TE - TB.

%!  episode_value(+Episode, ?Phase, ?Name, -Value) is nondet.
%
%   Value is the data point Name the spec records at Phase: `begin`, `end` or `during` (a
%   series, a list T-Value in time order). For an abstract experience, the begin and end
%   outputs of its abstraction. A point without value (a fluent never set, say) is absent,
%   as in the stored experiences.

episode_value(Episode, Phase, Name, Value) :-
    episode_data(Episode, Data),
    member(data(Phase, Name, Value), Data).

%!  episode_data(+Episode, -Data) is semidet.
%
%   Data is the list data(Phase, Name, Value) of Episode, in the spec's order.

episode_data(Episode, Data) :-
    episode_info(Episode, info(_, _, _, _, All)),
    include([D]>>(D = data(_, _, _)), All, Data).

%!  episode_outcome(+Episode, -Outcome) is semidet.
%
%   Outcome is how the episode's activity ended: `succeeded`, `aborted` or
%   failed(Class, Message), Class the failure's class, Message a string. An episode
%   anchored to the environment ends `succeeded` when its invariant stops holding.

episode_outcome(Episode, Outcome) :-
    episode_info(Episode, info(_, _, _, Outcome, _)),
    nonvar(Outcome).

%!  episode_failure(+Episode, -Class, -Message) is semidet.
%
%   Episode's activity failed with a failure of Class, saying Message. Fails otherwise.

episode_failure(Episode, Class, Message) :-
    episode_outcome(Episode, failed(Class, Message)).

%!  episode_reaction(+Episode, -Reaction, -Why) is semidet.
%
%   What the experience handling of the spec did with the episode: Reaction `discard`,
%   `keep` or keep(Edits); Why rule(Condition) for the rule that decided,
%   uninteresting(Name, Condition), order(Automaton, Names), or `none` when no rule
%   matched (roll_automata:episode_reaction/5). An episode of an abstract experience is
%   kept, Why none. A sub-episode has no reaction of its own.

episode_reaction(Episode, Reaction, Why) :-
    handle(Episode),
    Episode = episode(Run, Exp, Id),
    (   raw_experience(Exp)
    ->  roll_automata:episode_reaction(Run, Exp, Id, Reaction, Why)
    ;   episode_info(Episode, _),
        Reaction = keep, Why = none
    ).

%!  episode_kept(+Episode) is semidet.
%
%   The experience handling kept Episode (with or without edits).

episode_kept(Episode) :-
    episode_reaction(Episode, Reaction, _),
    Reaction \== discard.

%!  episode_task(+Episode, -Task) is semidet.
%
%   Task, task(Run, Id), is the task whose run Episode (or a sub-episode) is. Fails for an
%   episode anchored to the environment, which is no task.

episode_task(Episode, task(Run, Id)) :-
    episode_run(Episode, Run),
    episode_id(Episode, Id),
    task(Run, Id, _, _, _, _).

%!  sub_episode(+Episode, -SubEpisode) is nondet.
%!  sub_episode(+Episode, ?Name, -SubEpisode) is nondet.
%
%   SubEpisode, sub_episode(Episode, Name, Id), is a run of the sub-automaton Name directly
%   inside Episode (an episode of a raw experience, or a sub-episode), in begin order.
%   Recursion reaches deeper ones.

sub_episode(Episode, Sub) :-
    sub_episode(Episode, _, Sub).

sub_episode(Episode, Name, sub_episode(Episode, Name, Id)) :-
    episode_info(Episode, info(_, _, _, _, Data)),
    member(sub(Name, Id, _, _, _, _), Data).

%!  episode_counts(?Run, +Experience, -Kept, -Discarded) is nondet.
%
%   Kept and Discarded count the episodes of the raw Experience in Run by their reaction
%   (roll_automata:episode_summary/4), one answer per run.

episode_counts(Run, Exp, Kept, Discarded) :-
    must_be(atom, Exp),
    (   raw_experience(Exp) -> true ; existence_error(raw_experience, Exp) ),
    run(Run),
    roll_automata:episode_summary(Run, Exp, Kept, Discarded).

%!  abstraction_failure(?Run, ?Experience, ?Id, -Message) is nondet.
%
%   The abstraction of the abstract Experience threw or failed on the kept episode Id of
%   its parent (or the sub-episode Id, for for_each(Sub)); Message says why. Such an
%   episode has no row, as in the stored experiences.

abstraction_failure(Run, Exp, Id, Message) :-
    abstract_experience(Exp, _),
    run(Run),
    abstract_failure(Run, Exp, Id, Message).

%   handle(+Episode): Episode is bound to an episode handle, else an error says what to pass.

handle(Episode) :-
    (   var(Episode)
    ->  instantiation_error(Episode)
    ;   Episode = episode(_, _, _) -> true
    ;   Episode = sub_episode(_, _, _) -> true
    ;   type_error(roll_episode, Episode)
    ).

%   episode_info(+Episode, -Info): Info is info(Id, TBegin, TEnd, Outcome, Data) of the
%   episode the handle names, computed by the rules that recognised it; Data as in
%   roll_automata, sub-episodes included. Fails for a handle of no episode.

episode_info(Episode, Info) :-
    handle(Episode),
    (   ground(Episode)
    ->  once(info(Episode, Info))
    ;   info(Episode, Info)
    ).

info(episode(Run, Exp, Id), Info) :-
    run(Run),
    (   raw_experience(Exp)
    ->  roll_automata:episode(Run, Exp, episode(Id, TB, TE, O, _, Data)),
        Info = info(Id, TB, TE, O, Data)
    ;   abstract_row(Run, Exp, Id, row(Id, TB, TE, Data, _)),
        (   task_end(Run, Id, _, O) -> true ; true ),
        Info = info(Id, TB, TE, O, Data)
    ).
info(sub_episode(Parent, Name, Id), info(Id, TB, TE, O, Data)) :-
    info(Parent, info(_, _, _, _, ParentData)),
    member(sub(Name, Id, TB, TE, O, Data), ParentData).

%   abstract_row(+Run, +Exp, ?Id, -Row) and abstract_failure(+Run, +Exp, ?Id, -Message): the
%   rows of the abstract experience Exp in Run, row(Id, Begin, End, Data, Tasks) in the order
%   of their parent's, computed as the observer computes them (roll_rows:unit_rows/4, the
%   one implementation), and the episodes its abstraction failed on. They are computed once
%   and kept, a fact a row (so finding one by Id is an indexed lookup), until the store of
%   Run changes.

:- dynamic
    rows_computed/4,            % rows_computed(Run, Exp, Generation, LastBatch)
    row_of/4,                   % row_of(Run, Exp, Id, Row)
    failure_of/4.               % failure_of(Run, Exp, Id, Message)

abstract_row(Run, Exp, Id, Row) :-
    rows_up_to_date(Run, Exp),
    row_of(Run, Exp, Id, Row).

abstract_failure(Run, Exp, Id, Message) :-
    rows_up_to_date(Run, Exp),
    failure_of(Run, Exp, Id, Message).

rows_up_to_date(Run, Exp) :-
    run_batches(Run, Gen, Batch),
    (   rows_computed(Run, Exp, Gen, Batch)
    ->  true
    ;   fresh_rows(Run, Exp, Rows, Failures),
        retractall(rows_computed(Run, Exp, _, _)),
        retractall(row_of(Run, Exp, _, _)),
        retractall(failure_of(Run, Exp, _, _)),
        forall(member(Row, Rows), ( arg(1, Row, Id), assertz(row_of(Run, Exp, Id, Row)) )),
        forall(member(Id-Message, Failures), assertz(failure_of(Run, Exp, Id, Message))),
        assertz(rows_computed(Run, Exp, Gen, Batch))
    ).

abstract_rows(Run, Exp, Rows) :-
    findall(Row, abstract_row(Run, Exp, _, Row), Rows).

fresh_rows(Run, Exp, Rows, Failures) :-
    experience_info(Exp, abstract(Parent, _, _, _, _)),
    parent_rows(Run, Parent, ParentRows),
    derived_unit(Exp, Unit),
    unit_rows(Unit, Exp, ParentRows, All),
    rows_and_failures(All, Rows, Failures).

parent_rows(Run, Parent, Rows) :-
    (   raw_experience(Parent)
    ->  findall(Row, ( roll_automata:episode(Run, Parent, Episode),
                       kept_episode(Episode),
                       episode_row(Episode, Row) ),
                Rows)
    ;   abstract_rows(Run, Parent, Rows)
    ).

                 /*******************************
                 *             TASKS            *
                 *******************************/

%!  task(?Task) is nondet.
%
%   Task, task(Run, Id), is a task of the plan in the store, in begin order within each run.

task(task(Run, Id)) :-
    (   nonvar(Run) -> true ; run(Run) ),
    task(Run, Id, _, _, _, _).

%!  task_kind(+Task, -Kind) is semidet.
%!  task_name(+Task, -Name) is semidet.
%!  task_args(+Task, -Args) is semidet.
%!  task_arg(+Task, ?Name, -Value) is nondet.
%
%   Kind is `plan`, `routine`, `goal` or `tag`; Name the routine's, goal's or tag's name;
%   Args the list Name=Value the task began with.

task_kind(task(Run, Id), Kind) :- task(Run, Id, _, Kind, _, _).
task_name(task(Run, Id), Name) :- task(Run, Id, _, _, Name, _).
task_args(task(Run, Id), Args) :- task(Run, Id, _, _, _, Args).
task_arg(Task, Name, Value) :-
    task_args(Task, Args),
    member(Name=Value, Args).

%!  task_parent(+Task, -Parent) is semidet.
%!  task_child(+Task, -Child) is nondet.
%
%   The task tree: Parent the task that started Task (fails for a run's top task), Child
%   the tasks Task started, in begin order.

task_parent(task(Run, Id), task(Run, Parent)) :-
    task(Run, Id, Parent, _, _, _),
    Parent \== none.

task_child(task(Run, Id), task(Run, Child)) :-
    child_task(Run, Id, _, Child).

%!  task_begin(+Task, -T) is semidet.
%!  task_end(+Task, -T) is semidet.
%!  task_outcome(+Task, -Outcome) is semidet.
%
%   When Task began and ended, and how: `succeeded`, `aborted` or failed(Class, Message).
%   task_end/2 and task_outcome/2 fail for a task still running when the log ends.

task_begin(task(Run, Id), T) :- task_begin(Run, Id, T).
task_end(task(Run, Id), T) :- task_end(Run, Id, T, _).
task_outcome(task(Run, Id), Outcome) :- task_end(Run, Id, _, Outcome).

%!  task_local(+Task, +Var, +T, -Value) is semidet.
%
%   Value is the local variable Var of Task at time T (its argument Var before any change).

task_local(task(Run, Id), Var, T, Value) :-
    local_at(Run, Id, Var, T, Value).

                 /*******************************
                 *             TIME             *
                 *******************************/

%!  time_span(+Thing, -TBegin, -TEnd) is semidet.
%
%   The span [TBegin, TEnd) of an episode, a sub-episode or a task (TEnd `inf` for a task
%   still running), or of a plain span TBegin-TEnd.

time_span(Thing, TB, TE) :-
    (   var(Thing)
    ->  instantiation_error(Thing)
    ;   Thing = task(Run, Id)
    ->  task_begin(Run, Id, TB),
        (   task_end(Run, Id, TE0, _) -> TE = TE0 ; TE = inf )
    ;   Thing = T0-T1
    ->  TB = T0, TE = T1
    ;   episode_info(Thing, info(_, TB, TE, _, _))
    ).

%!  during(?A, +B) is nondet.
%
%   A lies within B: B holds at every instant of A's span (Allen's during, starts,
%   finishes or equals; roll_intervals:interval_covers_span/3). With A unbound, A is each
%   task of B's run, in begin order, that ran within B: the tasks an episode was made of,
%   and those beside it.

during(A, B) :-
    time_span(B, BB, BE),
    (   var(A)
    ->  thing_run(B, Run),
        task_begun_within(Run, BB, BE, Id),
        A = task(Run, Id)
    ;   true
    ),
    time_span(A, AB, AE),
    interval_covers_span(BB-BE, AB, AE).

%!  overlaps(?A, +B) is nondet.
%
%   A and B share an instant (roll_intervals:interval_meets_span/3): one began before the
%   other ended. With A unbound, A is each task of B's run that overlaps B.

overlaps(A, B) :-
    time_span(B, BB, BE),
    (   var(A)
    ->  thing_run(B, Run),
        A = task(Run, _),
        task(A)
    ;   true
    ),
    time_span(A, AB, AE),
    interval_meets_span(AB-AE, BB, BE).

%!  before(+A, +B) is semidet.
%!  after(+A, +B) is semidet.
%!  meets(+A, +B) is semidet.
%
%   A ended no later than B began (they share no instant), A began no earlier than B
%   ended, and A ended exactly when B began.

before(A, B) :-
    time_span(A, _, AE),
    time_span(B, BB, _),
    time_before(AE, BB).

after(A, B) :-
    before(B, A).

meets(A, B) :-
    time_span(A, _, AE),
    time_span(B, BB, _),
    AE \== inf,
    AE =:= BB.

thing_run(task(Run, _), Run) :- !.
thing_run(Thing, Run) :-
    (   Thing = _-_
    ->  type_error(roll_episode_or_task, Thing)     % a plain span names no run
    ;   episode_run(Thing, Run)
    ).

%   task_begun_within(+Run, +TBegin, +TEnd, -Id): the tasks that began in [TBegin, TEnd], by
%   the index of begins (roll_events:task_begun_between/4) when TEnd is a time.

task_begun_within(Run, TB, TE, Id) :-
    (   TE == inf
    ->  task(Run, Id, _, _, _, _),
        task_begin(Run, Id, T),
        T >= TB
    ;   task_begun_between(Run, TB, TE, Id)
    ).

end_time(inf, T) :- !, T = 1.0Inf.     % a number, as fluent_window/5 needs
end_time(T, T).

                 /*******************************
                 *            FLUENTS           *
                 *******************************/

%!  fluent(?Run, ?Fluent) is nondet.
%
%   Fluent changed at least once in Run.

fluent(Run, Fluent) :-
    roll_events:fluent_series(Run, Fluent, _).

%!  fluent_at(+Run, +Fluent, +T, -Value) is semidet.
%
%   Value is the value of Fluent holding at time T in Run: its latest change at or before T
%   (roll_events:holds_at/4). Fails before its first change.

fluent_at(Run, Fluent, T, Value) :-
    holds_at(Run, Fluent, T, Value).

%!  fluent_changes(+Run, +Fluent, -Changes) is det.
%
%   Changes, a list T-Value in time order, are every change of Fluent in Run:
%   roll_events:fluent_changes/3, exported from here as it is.

%!  fluent_during(+Thing, +Fluent, -Points) is det.
%
%   Points, a list T-Value in time order, are the course of Fluent over the span of Thing,
%   an episode or a task: the value holding at its begin, then every change up to its end
%   (roll_events:fluent_window/5).

fluent_during(Thing, Fluent, Points) :-
    time_span(Thing, TB, TE0),
    thing_run(Thing, Run),
    end_time(TE0, TE),
    fluent_window(Run, Fluent, TB, TE, Points).

                 /*******************************
                 *      QUESTIONS AS TEXT       *
                 *******************************/

%!  question(+Text, +Options, -Result) is det.
%
%   Reads the goal Text (one Prolog term, the final full stop optional), refuses it unless
%   library(sandbox) finds it safe (safe_goal/1), then prints every solution to the
%   current output, each as it is found: the bindings of its named variables (those not
%   starting with _), `Name = Value, ...` on a line, `true` when there are none, or with
%   format(json) a JSON array of objects, a compound {"functor": F, "args": [...]} as in
%   the MCAP log. Options: format(text|json), time_limit(Seconds) (default 60),
%   max_solutions(N), inference_limit(N) (default question_bound(inferences, N)). The goal runs in the module roll_question, which sees the
%   predicates of this file. Result is `-(Status, Solutions, Message)`: Status `ok`,
%   `syntax` or `unsafe` (nothing run), `error` (the goal threw, Message says what),
%   `time_limit` or `inference_limit`; Solutions how many were printed. The goal is checked
%   and bounded as prolog/question_bounds.pl says: an allow-list of what it may call,
%   guards on the built-ins that recurse in C, and bounds on inferences and nesting depth.

question(Text, Options, Result) :-
    option(format(Format), Options, text),
    option(time_limit(Limit), Options, 60),
    option(max_solutions(Max), Options, inf),
    question_bound(inferences, Inferences0),
    option(inference_limit(Inferences), Options, Inferences0),
    (   read_goal(Text, Goal, Bindings, Refusal)
    ->  (   var(Refusal)
        ->  answer(roll_question:Goal, Bindings, Format, Limit-Inferences, Max, Result)
        ;   Result = Refusal
        )
    ;   Result = -(syntax, 0, "the goal is empty: write a Prolog goal such as 'episode(Experience, E)'")
    ).

%   read_goal(+Text, -Goal, -Bindings, -Refusal): Goal is the one term of Text; Refusal,
%   unbound if all is well, is `-(syntax, 0, Message)` or `-(unsafe, 0, Message)`.

read_goal(Text0, Goal, Bindings, Refusal) :-
    catch(text_within_bounds(Text0, the_goal), TooBig, true),
    (   nonvar(TooBig)
    ->  message_text(TooBig, Why),
        format(string(Message), "the goal is refused: ~s", [Why]),
        Refusal = -(unsafe, 0, Message)
    ;   read_bounded_goal(Text0, Goal, Bindings, Refusal)
    ).

read_bounded_goal(Text0, Goal, Bindings, Refusal) :-
    with_full_stop(Text0, Text),
    setup_call_cleanup(
        open_string(Text, Stream),
        catch(read_terms(Stream, Goal, Bindings), Error, true),
        close(Stream)),
    (   nonvar(Error)
    ->  syntax_refusal(Text, Error, Refusal)
    ;   Goal == end_of_file
    ->  fail
    ;   catch(checked_goal(roll_question:Goal), Unsafe, true),
        (   nonvar(Unsafe) -> unsafe_refusal(Unsafe, Refusal) ; true )
    ).

%   checked_goal(:Goal): library(sandbox) finds Goal safe, and it calls only what the
%   allow-list of question_bounds.pl allows (library(sandbox) takes print_message/2 and
%   others as safe whatever they are given); else the first check's error is thrown.

checked_goal(Goal) :-
    safe_goal(Goal),
    allowed_goal(Goal).

with_full_stop(Text0, Text) :-
    split_string(Text0, "", " \t\n\r", [Stripped]),
    (   sub_string(Stripped, _, 1, 0, ".")
    ->  Text = Stripped
    ;   string_concat(Stripped, "\n.", Text)      % a new line: the goal may end in a % comment
    ).

read_terms(Stream, Goal, Bindings) :-
    read_term(Stream, Goal, [variable_names(Bindings), module(roll_question), syntax_errors(error)]),
    (   Goal == end_of_file
    ->  true
    ;   read_term(Stream, Rest, []),
        (   Rest == end_of_file
        ->  true
        ;   throw(roll_question(more_than_one_goal))
        )
    ).

syntax_refusal(_, roll_question(more_than_one_goal),
               -(syntax, 0, "the goal is more than one term: join the goals with a comma, as in 'episode(Exp, E), episode_begin(E, T)'")) :- !.
syntax_refusal(Text, error(syntax_error(What), Context), -(syntax, 0, Message)) :- !,
    message_text(error(syntax_error(What), _), Why0),
    (   string_concat("Syntax error: ", Why1, Why0) -> true ; Why1 = Why0 ),
    downcase_first(Why1, Why),
    (   error_offset(What, Context, Text, Offset0),
        string_length(Text, Length),
        Offset is min(Offset0, Length),
        Character is Offset + 1
    ->  sub_string(Text, 0, Offset, _, Before),
        format(string(Message), "syntax error: ~w, at character ~d of the goal, after: ~s", [Why, Character, Before])
    ;   format(string(Message), "syntax error: ~w", [Why])
    ).
syntax_refusal(_, Error, -(syntax, 0, Message)) :-
    message_text(Error, Message).

downcase_first(S0, S) :-
    (   sub_string(S0, 0, 1, _, First)
    ->  string_lower(First, Lower),
        sub_string(S0, 1, _, 0, Rest),
        string_concat(Lower, Rest, S)
    ;   S = S0
    ).

%   error_offset(+What, +Context, +Text, -Offset): where in Text the syntax error is; for a
%   quote left open, the quote (the reader names the start of the term).

error_offset(end_of_file_in_quoted(_), _, Text, Offset) :-
    string_codes(Text, Codes),
    unclosed_quote(Codes, Offset, _), !.
error_offset(_, Context, _, Offset) :-
    context_offset(Context, Offset).

context_offset(stream(_, _, _, Offset), Offset).
context_offset(string(_, Offset), Offset).

unsafe_refusal(error(permission_error(call, sandboxed, PI), roll_allow_list(_)), -(unsafe, 0, Message)) :- !,
    (   PI = _:_ -> Hint = " (a question runs in a module of its own: write the goal without Module:)" ; Hint = "" ),
    format(string(Message),
           "the goal is refused: it could call ~q~s, which is not on the list of what a question may call: the predicates of prolog/roll.pl (docs/prolog-api.md) and side-effect-free Prolog built-ins (docs/prolog-api.md, The sandbox)",
           [PI, Hint]).
unsafe_refusal(error(permission_error(call, sandboxed, Culprit), Context), -(unsafe, 0, Message)) :- !,
    indicator(Culprit, PI),
    (   Context = sandbox(_, Parents), last(Parents, Top), indicator(Top, TopPI), TopPI \== PI
    ->  format(string(Through), " (through ~q)", [TopPI])
    ;   Through = ""
    ),
    format(string(Message),
           "the goal is refused: it could call ~q~s, which is not a pure read (it may reach files, processes, the network or the store); a question may call the predicates of prolog/roll.pl (docs/prolog-api.md) and side-effect-free Prolog built-ins",
           [PI, Through]).
unsafe_refusal(error(existence_error(procedure, What), _), -(unsafe, 0, Message)) :-
    unqualified(What, Unqualified),
    (   Unqualified = Name/Arity -> true ; functor(Unqualified, Name, Arity) ),
    !,
    module_property(roll, exports(Exports)),
    (   nearest_name(Name, Exports, Near) -> format(string(Hint), " (did you mean ~q?)", [Near]) ; Hint = "" ),
    format(string(Message),
           "unknown predicate ~q/~d~s: the predicates of prolog/roll.pl are listed in docs/prolog-api.md (episode/2, episode_value/4, during/2, ...)",
           [Name, Arity, Hint]).
unsafe_refusal(error(instantiation_error, _), -(unsafe, 0, Message)) :- !,
    Message = "the goal calls a variable as a goal (call(G) with G unknown before it runs): the sandbox cannot check it, write the goal itself".
unsafe_refusal(Error, -(unsafe, 0, Message)) :-
    message_text(Error, Text),
    format(string(Message), "the goal is refused: ~s", [Text]).

unqualified(_:G, G) :- !.
unqualified(G, G).

indicator(Goal, Name/Arity) :-
    unqualified(Goal, G),
    (   G = Name/Arity -> true ; functor(G, Name, Arity) ).

%   answer(+Goal, +Bindings, +Format, +Seconds-Inferences, +Max, -Result): prints each solution; the
%   count is kept in a non-backtrackable counter so it survives the time limit's exception.

answer(Goal, Bindings, Format, Limit-Inferences, Max, -(Status, Count, Message)) :-
    visible_bindings(Bindings, Shown),
    Counter = count(0),
    start_answers(Format),
    catch(call_with_inference_limit(
              call_with_time_limit(Limit, solutions(Goal, Shown, Format, Max, Counter)),
              Inferences, Within),
          Error, true),
    end_answers(Format),
    arg(1, Counter, Count),
    (   var(Error), Within == inference_limit_exceeded
    ->  Status = inference_limit,
        format(string(Message), "the goal ran past the bound of ~D inferences of a question", [Inferences])
    ;   var(Error)
    ->  Status = ok, Message = ""
    ;   Error = time_limit_exceeded
    ->  Status = time_limit,
        format(string(Message), "no answer within the time limit of ~w s (--time-limit)", [Limit])
    ;   Status = error,
        error_text(Error, Text),
        format(string(Message), "the goal raised an error: ~s", [Text])
    ).

%   error_text(+Error, -Text): what Error says, at most 2000 characters of it.

error_text(Error, Text) :-
    showable_error(Error, Shown),
    message_text(Shown, Text0),
    shortened(Text0, Text).

%   showable_error(+Error, -Shown): Shown is Error, or an error saying it is too large to show
%   when it is: a question's own throw may carry a term of any size and depth, which printing
%   would follow (the writer recurses in C).

showable_error(Error, Shown) :-
    question_bound(error_cells, MaxCells),
    question_bound(depth, MaxDepth),
    (   catch(term_within_bounds(Error, error), _, fail),
        term_size(Error, Cells), Cells =< MaxCells
    ->  Shown = Error
    ;   format(string(Text), "an exception term too large or too deeply nested to show (more than ~D cells or ~D levels)",
               [MaxCells, MaxDepth]),
        Shown = error(roll_refused(Text), sandbox)
    ).

shortened(Text0, Text) :-
    (   string_length(Text0, Length), Length > 2000
    ->  sub_string(Text0, 0, 2000, _, Start),
        string_concat(Start, " ...", Text)
    ;   Text = Text0
    ).

solutions(Goal, Shown, Format, Max, Counter) :-
    forall(limited(Goal, Max),
           ( arg(1, Counter, N0),
             N is N0 + 1,
             print_solution(Format, N, Shown),     % first: an answer too deep to print is none
             nb_setarg(1, Counter, N) )).

limited(Goal, inf) :- !, call(Goal).
limited(Goal, Max) :- limit(Max, call(Goal)).

visible_bindings(Bindings, Shown) :-
    include([Name=_]>>( \+ sub_atom(Name, 0, _, _, '_') ), Bindings, Shown).

start_answers(text).
start_answers(json) :- write('[').

end_answers(text) :- flush_output.
end_answers(json) :- write(']'), nl, flush_output.

print_solution(text, _, Shown) :-
    term_within_bounds(Shown, answer),
    exclude_unbound(Shown, Bound),
    (   Bound == []
    ->  write(true)
    ;   include([_=V]>>var(V), Shown, Names),
        print_bindings(Bound, Names)
    ),
    nl,
    flush_output.
print_solution(json, N, Shown) :-
    term_within_bounds(Shown, answer),
    (   N > 1 -> write(',') ; true ),
    nl,
    \+ \+ ( bind_free_variables(Shown),
            maplist([Name=V, Name=J]>>json_value(V, J), Shown, Pairs),
            json_write(current_output, json(Pairs), [width(0)]) ),   % json/1 keeps the goal's order
    flush_output.

%   A variable still free after the solution is shown by its name, as the toplevel does:
%   X = Y, or left out when it is only itself.

exclude_unbound(Shown, Bound) :-
    exclude(only_itself(Shown), Shown, Bound).

only_itself(Shown, Name=V) :-
    var(V),
    first_name(Shown, V, First),
    First == Name.

first_name([N=X|Rest], V, Name) :-
    (   X == V -> Name = N ; first_name(Rest, V, Name) ).

print_bindings(Bound, Names) :-
    forall(nth1(I, Bound, Name=Value),
           ( (   I > 1 -> write(', ') ; true ),
             format('~w = ', [Name]),
             write_term(Value, [quoted(true), spacing(next_argument), variable_names(Names),
                                max_depth(0), portray(true)]) )).

bind_free_variables(Shown) :-
    term_variables(Shown, Free),
    foldl([V, K0, K]>>( format(string(V), "_G~d", [K0]), K is K0 + 1 ), Free, 1, _).

%   json_value(+Term, -Json): Json, written by json_write/3, is Term in the JSON form of
%   the MCAP log's values: numbers, strings (atoms and strings), true, false and null (the
%   atoms true, false and none), arrays (lists), and {"functor": F, "args": [...]} for
%   compounds; a float JSON cannot hold is null, and a cyclic term, which has no JSON form,
%   its Prolog text.

json_constant(true, true).              % as event values: None, True, False in Python
json_constant(false, false).
json_constant(none, null).

json_value(V, J) :-
    (   \+ acyclic_term(V) -> format(string(J), "~q", [V])
    ;   integer(V) -> J = V
    ;   float(V) -> ( V =:= V, abs(V) =\= inf -> J = V ; J = @(null) )
    ;   string(V) -> J = V
    ;   atom(V) -> ( json_constant(V, C) -> J = @(C) ; atom_string(V, J) )
    ;   is_list(V) -> maplist(json_value, V, J)
    ;   compound_name_arguments(V, F, Args),
        atom_string(F, FS),
        maplist(json_value, Args, JArgs),
        J = json([functor=FS, args=JArgs])
    ).

%!  sandbox_shell is det.
%
%   From now on every goal typed at the toplevel is first checked by library(sandbox), as
%   question/3 checks its goal, and runs in the module roll_question (the toplevel's typein
%   module from now on), which sees the predicates of this file. `halt.` still ends the
%   session.

:- dynamic shell_sandboxed/0.

sandbox_shell :-
    (   shell_sandboxed -> true ; assertz(shell_sandboxed) ),
    '$set_typein_module'(roll_question).

:- multifile user:expand_query/4.
:- dynamic user:expand_query/4.

user:expand_query(Goal, Expanded, Bindings, Bindings) :-
    shell_sandboxed,
    \+ toplevel_control(Goal),
    Expanded = roll:sandboxed(roll_question:Goal).

%   What ends the session is the toplevel's, not a question.

toplevel_control(Goal) :- var(Goal), !, fail.
toplevel_control(end_of_file).
toplevel_control(halt).
toplevel_control(halt(_)).
toplevel_control(roll:sandboxed(_)).

%   sandboxed(+Goal): calls Goal if library(sandbox) finds it safe; otherwise the toplevel
%   prints why not.

:- meta_predicate sandboxed(:).

sandboxed(Goal) :-
    (   catch(checked_goal(Goal), Error, true), nonvar(Error)
    ->  unsafe_refusal(Error, -(_, _, Message)),
        throw(error(roll_refused(Message), sandbox))
    ;   question_bound(inferences, Inferences),
        catch(call_with_inference_limit(Goal, Inferences, Within), Error, shown_error(Error)),
        (   Within == inference_limit_exceeded
        ->  format(string(Message), "the goal ran past the bound of ~D inferences of a question", [Inferences]),
            throw(error(roll_refused(Message), sandbox))
        ;   true
        )
    ).

%   shown_error(+Error): throws Error on to the toplevel, which prints it, unless it is too
%   large or deep to print (showable_error/2).

shown_error(Error) :-
    showable_error(Error, Shown),
    throw(Shown).

:- multifile prolog:error_message//1.

prolog:error_message(roll_refused(Message)) -->
    [ '~s'-[Message] ].

                 /*******************************
                 *           SANDBOX            *
                 *******************************/

% The pure reads above may be called by sandboxed goals. Declared here, after the
% definitions, since library(sandbox) checks that a declared predicate is visible.

:- multifile sandbox:safe_primitive/1.

sandbox:safe_primitive(roll_events:run(_)).
sandbox:safe_primitive(roll:experience(_)).
sandbox:safe_primitive(roll:raw_experience(_)).
sandbox:safe_primitive(roll:abstract_experience(_, _)).
sandbox:safe_primitive(roll:episode(_, _)).
sandbox:safe_primitive(roll:episode_run(_, _)).
sandbox:safe_primitive(roll:episode_experience(_, _)).
sandbox:safe_primitive(roll:episode_id(_, _)).
sandbox:safe_primitive(roll:episode_begin(_, _)).
sandbox:safe_primitive(roll:episode_end(_, _)).
sandbox:safe_primitive(roll:episode_duration(_, _)).
sandbox:safe_primitive(roll:episode_value(_, _, _, _)).
sandbox:safe_primitive(roll:episode_data(_, _)).
sandbox:safe_primitive(roll:episode_outcome(_, _)).
sandbox:safe_primitive(roll:episode_failure(_, _, _)).
sandbox:safe_primitive(roll:episode_reaction(_, _, _)).
sandbox:safe_primitive(roll:episode_kept(_)).
sandbox:safe_primitive(roll:episode_task(_, _)).
sandbox:safe_primitive(roll:sub_episode(_, _)).
sandbox:safe_primitive(roll:sub_episode(_, _, _)).
sandbox:safe_primitive(roll:episode_counts(_, _, _, _)).
sandbox:safe_primitive(roll:abstraction_failure(_, _, _, _)).
sandbox:safe_primitive(roll:task(_)).
sandbox:safe_primitive(roll:task_kind(_, _)).
sandbox:safe_primitive(roll:task_name(_, _)).
sandbox:safe_primitive(roll:task_args(_, _)).
sandbox:safe_primitive(roll:task_arg(_, _, _)).
sandbox:safe_primitive(roll:task_parent(_, _)).
sandbox:safe_primitive(roll:task_child(_, _)).
sandbox:safe_primitive(roll:task_begin(_, _)).
sandbox:safe_primitive(roll:task_end(_, _)).
sandbox:safe_primitive(roll:task_outcome(_, _)).
sandbox:safe_primitive(roll:task_local(_, _, _, _)).
sandbox:safe_primitive(roll:time_span(_, _, _)).
sandbox:safe_primitive(roll:during(_, _)).
sandbox:safe_primitive(roll:overlaps(_, _)).
sandbox:safe_primitive(roll:before(_, _)).
sandbox:safe_primitive(roll:after(_, _)).
sandbox:safe_primitive(roll:meets(_, _)).
sandbox:safe_primitive(roll:fluent(_, _)).
sandbox:safe_primitive(roll:fluent_at(_, _, _, _)).
sandbox:safe_primitive(roll_events:fluent_changes(_, _, _)).
sandbox:safe_primitive(roll:fluent_during(_, _, _)).

% The module questions run in, roll_question, sees this file's predicates (but question/3
% and sandbox_shell/0) and Prolog's built-ins and libraries; not what other modules put in
% `user`.

question_module :-
    module_property(roll, exports(PIs)),
    forall(( member(PI, PIs), \+ memberchk(PI, [question/3, sandbox_shell/0]) ),
           roll_question:import(roll:PI)),
    set_module(roll_question:base(system)).

:- initialization(question_module, now).
