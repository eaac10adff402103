:- module(roll_bridge,
          [ py_clear_run/2,           % +Run, -Ok
            py_ingest/3,              % +Run, +Events, -Problems
            py_log_complete/2,        % +Run, -Ok
            py_complete_before/3,     % +Run, +T, -Ok
            py_forget/4,              % +Run, +Experiences, +Keep, -Ok
            py_store_size/2,          % +Run, -StoreSize
            py_load_spec/2,           % +File, -Result
            py_is_raw_experience/2,   % +Name, -Bool
            py_register_python_function/3, % +Name, +Arity, -Ok
            py_new_experiences_of/3,  % +Run, +RawExps, -Results
            py_new_experiences/4,     % +Run, +RawExp, -Derived, -Counts
            py_new_experiences/5,     % +Run, +RawExp, -Derived, -Counts, -Episodes
            py_new_rows_of/3,         % +Run, +RawExps, -Results
            py_experience_class/2,    % +Name, -ClassAndOptions
            py_problem_info/2,        % +ProblemId, -Info
            py_problem_rows/3,        % +ProblemId, +Rows, -Converted
            py_model_input_sources/2, % +ProblemId, -Sources
            py_model_input/3,         % +ProblemId, +SourceValues, -Inputs
            py_learning_problem/2,    % +ProblemId, -Info
            py_model_output/3,        % +ProblemId, +OutputValues, -Results
            py_decision_rule/2,       % +Id, -Rule
            py_register_problem_class/3, % +Name, +Arity, -Ok
            py_experience_chain/2,    % +Name, -Chain
            py_derived_experiences/2, % +Experience, -Names
            py_spec_source/2,         % +Name, -FileLine
            py_no_clause_reads/2,     % +File, -LineText
            py_too_deep_line/3        % +Text, +MaxDepth, -Line
          ]).
:- use_module(events, [py_value/2, event_value/2, text_atom/2, clear_run/1, ingest_batch/3,
                       log_complete/1, complete_before/2, store_size/2]).
:- use_module(automata, [new_episodes/3]).
:- use_module(retention, [forget_unneeded/3]).
:- use_module(messages, [message_text/2]).
:- use_module(text_scan, [text_scan/3]).
:- use_module(rows, [kept_episode/1, episode_row/2, unit_rows/4, rows_and_failures/3]).
:- use_module(abstraction, [abstract_rows/3, with_row_clock/1,
                            model_input_sources/2, model_input/3, model_output/3]).
:- use_module(spec, [experience_info/2, abstract_experiences_of/2, learning_problem_info/2,
                     learning_problem_function/3, spec_file/2, spec_source/3, derived_unit/2,
                     load_spec_file/2, raw_automaton_def/3, learning_problem_class/2,
                     learning_problem_results/2, decision_rule/2, add_problem_class/2,
                     no_clause_reads/3]).
:- autoload(library(apply), [maplist/3, partition/4, foldl/4]).
:- autoload(library(error), [must_be/2]).
:- autoload(library(lists), [member/2, append/3]).

/** <module> What the Python side calls

This is the one module Python calls (janus `apply_once(roll_bridge, Name, Inputs...)`, the
last argument its result). Names arrive from Python as atoms or strings and become atoms
here, once; the terms janus-swi cannot carry to Python (compounds other than pairs and
`-/N` tuples) are turned into tuples and pairs here, so the rest of the Prolog code keeps
its natural terms. Errors stay Prolog error terms; their text comes from
roll_messages:message_text/2.
*/

%!  py_clear_run(+Run, -Ok) is det.
%
%   Removes every event of Run from the store; Ok is `true`.

py_clear_run(Run0, true) :-
    text_atom(Run0, Run),
    clear_run(Run).

%!  py_ingest(+Run, +Events, -Problems) is det.
%
%   Stores a batch of events (roll_events:ingest_batch/3); Problems are the texts of the
%   events that were not stored and why.

py_ingest(Run0, Events, Texts) :-
    text_atom(Run0, Run),
    ingest_batch(Run, Events, Problems),
    maplist([P, T]>>message_text(roll_event_problem(Run, P), T), Problems, Texts).

%!  py_log_complete(+Run, -Ok) is det.

py_log_complete(Run0, true) :-
    text_atom(Run0, Run),
    log_complete(Run).

%!  py_complete_before(+Run, +T, -Ok) is det.
%
%   Every event of Run before T is in (roll_events:complete_before/2).

py_complete_before(Run0, T, true) :-
    text_atom(Run0, Run),
    complete_before(Run, T).

%!  py_forget(+Run, +Experiences, +Keep, -Ok) is det.
%
%   Forgets what no open episode of Experiences, nor the last Keep seconds, can need
%   (roll_retention).

py_forget(Run0, Experiences0, Keep, true) :-
    text_atom(Run0, Run),
    maplist(text_atom, Experiences0, Experiences),
    forget_unneeded(Run, Experiences, Keep).

%!  py_store_size(+Run, -StoreSize) is det.
%
%   StoreSize is `-(Tasks, Chunks, Changes)`: what the store holds of Run.

py_store_size(Run0, -(Tasks, Chunks, Changes)) :-
    text_atom(Run0, Run),
    store_size(Run, counts(Tasks, Chunks, Changes)).

%!  py_load_spec(+File, -Result) is det.
%
%   Loads a spec file; Result is `-(Names, [])` or `-([], Mistakes)` with each mistake
%   `-(File, Line, Text)`.

py_load_spec(File0, -(Names, Mistakes)) :-
    text_atom(File0, File),
    load_spec_file(File, Result),
    (   Result = ok(Names)
    ->  Mistakes = []
    ;   Result = errors(Errors),
        Names = [],
        findall(-(F, L, M), member(error(F, L, M), Errors), Mistakes)
    ).

%!  py_is_raw_experience(+Name, -Bool) is det.

py_is_raw_experience(Name0, Bool) :-
    text_atom(Name0, Name),
    (   raw_automaton_def(Name, _, _) -> Bool = @(true) ; Bool = @(false) ).

%!  py_register_python_function(+Name, +Arity, -Ok) is det.
%
%   Specs may call the Python function Name of Arity arguments from now on.

py_register_python_function(Name0, Arity, true) :-
    text_atom(Name0, Name),
    must_be(nonneg, Arity),
    retractall(roll_python_functions:python_function(Name, _)),
    assertz(roll_python_functions:python_function(Name, Arity)).

%!  py_new_experiences_of(+Run, +RawExps, -Results) is det.
%
%   py_new_experiences/5 of each of RawExps, for Python: each result is `[Derived, [Kept,
%   Discarded], Episodes]`, or `-(error, Text)` for an experience whose recognition threw,
%   so that the others' rows are not lost with it. The rows of all of them are computed
%   under one row clock (with_row_clock/1): an alarm set and removed for each experience of
%   each batch cost about a tenth of what the rows did.

py_new_experiences_of(Run, Exps, Results) :-
    with_row_clock(maplist(py_new_experiences_result(Run), Exps, Results)).

py_new_experiences_result(Run, Exp, Result) :-
    experience_result(py_new_experiences(Run, Exp, Derived, Kept-Discarded, Episodes),
                      [Derived, [Kept, Discarded], Episodes], Result).

%   experience_result(:Goal, +Template, -Result): Template once Goal is done, or -(error,
%   Text) if it throws (a time limit passes, as with_row_clock/1 needs).

experience_result(Goal, Template, Result) :-
    catch(Goal, Error, true),
    (   var(Error)
    ->  Result = Template
    ;   Error == time_limit_exceeded
    ->  throw(Error)
    ;   message_text(Error, Text),
        Result = -(error, Text)
    ).

%!  py_new_experiences(+Run, +RawExp, -Derived, -Counts) is det.
%
%   The episodes of RawExp that ended since the last call, carried through every abstract
%   experience derived from RawExp (stage after stage). Derived is a list of
%   `-(Name, Rows, Failures)`, each row `-(Id, Begin, End, BeginPairs, EndPairs, Tasks)` (Tasks
%   the activities it was built from: the episode's and its sub-episodes'), each
%   failure `TaskId-Message` for an episode whose abstraction threw or failed (it is left out,
%   and the reason kept); Counts is `Kept-Discarded` for the new episodes. A row of an
%   experience written for_each(Sub) is one run of Sub: Id, Begin, End and Tasks are that
%   sub-episode's, so the row is keyed by its own task, and a failure names that task.

py_new_experiences(Run, Exp, Derived, Counts) :-
    new_rows(Run, Exp, Derived, Counts, _).

%!  py_new_rows_of(+Run, +RawExps, -Results) is det.
%
%   py_new_experiences_of/3 without the episodes, each result `[Derived, [Kept, Discarded]]`:
%   for an observer that logs no episodes, so that they are not turned into Python values for
%   nothing.

py_new_rows_of(Run, Exps, Results) :-
    with_row_clock(maplist(py_new_rows_result(Run), Exps, Results)).

py_new_rows_result(Run, Exp, Result) :-
    experience_result(new_rows(Run, Exp, Derived, Kept-Discarded, _), [Derived, [Kept, Discarded]], Result).

%!  py_new_experiences(+Run, +RawExp, -Derived, -Counts, -Episodes) is det.
%
%   py_new_experiences/4, and the new episodes themselves, kept and discarded, for the
%   run's log: each `-(Id, Begin, End, Outcome, Reaction, Subs)`, Subs its sub-episodes
%   `-(Name, Id, Begin, End, Outcome, Subs)` in begin order.

py_new_experiences(Run, Exp, Derived, Counts, Summaries) :-
    new_rows(Run, Exp, Derived, Counts, Episodes),
    maplist(py_episode, Episodes, Summaries).

new_rows(Run0, Exp0, Derived, Kept-Discarded, Episodes) :-
    text_atom(Run0, Run),
    text_atom(Exp0, Exp),
    new_episodes(Run, Exp, Episodes),
    partition(kept_episode, Episodes, KeptEpisodes, DiscardedEpisodes),
    length(KeptEpisodes, Kept),
    length(DiscardedEpisodes, Discarded),
    maplist(episode_row, KeptEpisodes, RawRows),
    derived_rows(Exp, RawRows, Derived).

py_episode(episode(Id, Begin, End, Outcome, Reaction, Data), -(Id, Begin, End, PyOutcome, Reaction, Subs)) :-
    py_value(Outcome, PyOutcome),
    py_sub_episodes(Data, Subs).

py_sub_episodes(Data, Subs) :-
    findall(-(Name, Id, Begin, End, PyOutcome, Below),
            ( member(sub(Name, Id, Begin, End, Outcome, SubData), Data),
              py_value(Outcome, PyOutcome),
              py_sub_episodes(SubData, Below) ),
            Subs).

derived_rows(Parent, Rows, Derived) :-
    abstract_experiences_of(Parent, Children),
    foldl(derive(Rows), Children, Derived, []).

derive(ParentRows, Name, [-(Name, PyRows, Failures)|Rest0], Rest) :-
    derived_unit(Name, Unit),
    unit_rows(Unit, Name, ParentRows, Rows0),
    rows_and_failures(Rows0, Rows, Failures),
    maplist(py_row, Rows, PyRows),
    derived_rows(Name, Rows, Further),
    append(Further, Rest, Rest0).

py_row(row(Id, Begin, End, Data, Tasks), -(Id, Begin, End, BeginPairs, EndPairs, Tasks)) :-
    phase_pairs(Data, BeginPairs, EndPairs).

%   phase_pairs(+Data, -BeginPairs, -EndPairs): the begin and end data as Var-PyValue, in
%   one pass (every row of every experience goes through here).

phase_pairs([], [], []).
phase_pairs([D|Data], Begin, End) :-
    (   D = data(begin, Var, Value)
    ->  py_value(Value, Py), Begin = [Var-Py|Begin1], phase_pairs(Data, Begin1, End)
    ;   D = data(end, Var, Value)
    ->  py_value(Value, Py), End = [Var-Py|End1], phase_pairs(Data, Begin, End1)
    ;   phase_pairs(Data, Begin, End)
    ).

%!  py_experience_class(+Name, -ClassAndOptions) is semidet.
%
%   ClassAndOptions is `-(Class, Options)`: the experience class an abstract experience is
%   stored through, with its options as `Key-Value` pairs. Fails for raw experiences.

py_experience_class(Name0, -(Class, Options)) :-
    text_atom(Name0, Name),
    experience_info(Name, abstract(_, Class, Options0, _, _)),
    maplist(py_option, Options0, Options).

py_option(Option, Key-Value) :-
    Option =.. [Key, Value0],
    py_value(Value0, Value).

%!  py_problem_info(+ProblemId, -Info) is semidet.
%
%   Info is `-(Routine, Kind, Parent, Inputs, Outputs, System, SystemOptions, Class,
%   ClassOptions)`: the problem learns the Kind model of Routine.

py_problem_info(Id0, -(Routine, Kind, Parent, Inputs, Outputs, System, SystemOptions, Class, ClassOptions)) :-
    text_atom(Id0, Id),
    learning_problem_function(Id, Routine, Kind),
    learning_problem_info(Id, problem(Parent, Inputs, Outputs, System, SystemOptions0,
                                      Class, ClassOptions0)),
    maplist(py_option, SystemOptions0, SystemOptions),
    maplist(py_option, ClassOptions0, ClassOptions).

%!  py_learning_problem(+ProblemId, -Info) is semidet.
%
%   Info is `-(Class, Routine, Arguments, Parent, Inputs, Outputs, System, SystemOptions,
%   ExperienceClass, ClassOptions, Results, Converted)` for a problem of any class: the
%   signature function(Class(Routine, Argument, ...)), Results the names the function
%   returns, Converted `@(true)` when output_conversion computes them from the Outputs
%   the model learns (py_model_output/3), else `@(false)`. Fails for an unknown problem.

py_learning_problem(Id0, -(Class, Routine, Arguments, Parent, Inputs, Outputs, System, SystemOptions,
                           ExperienceClass, ClassOptions, Results, Converted)) :-
    text_atom(Id0, Id),
    learning_problem_class(Id, Signature),
    Signature =.. [Class, Routine|Arguments0],
    maplist(py_value, Arguments0, Arguments),
    learning_problem_info(Id, problem(Parent, Inputs, Outputs, System, SystemOptions0,
                                      ExperienceClass, ClassOptions0)),
    maplist(py_option, SystemOptions0, SystemOptions),
    maplist(py_option, ClassOptions0, ClassOptions),
    learning_problem_results(Id, Conversions),
    maplist([N-_, N]>>true, Conversions, Results),
    (   maplist([N-E]>>(N == E), Conversions), Results == Outputs
    ->  Converted = @(false)
    ;   Converted = @(true)
    ).

%!  py_model_output(+ProblemId, +OutputValues, -Results) is det.
%
%   Results, a list `Name-Value`, are the function's results for the model's predicted
%   outputs OutputValues, a list `Var-Value` (roll_abstraction:model_output/3).

py_model_output(Id0, OutputValues0, Results) :-
    text_atom(Id0, Id),
    maplist([V0-P, V-P]>>text_atom(V0, V), OutputValues0, OutputValues),
    model_output(Id, OutputValues, Results0),
    maplist([N-V, N-P]>>py_value(V, P), Results0, Results).

%!  py_decision_rule(+Id, -Rule) is semidet.
%
%   Rule is `-(Routine, Parameter, Alternatives, Goal, ModelRoutine, Kind)` for the
%   decision_function Id: Goal `minimise` or `maximise`. Fails if there is none.

py_decision_rule(Id0, -(Routine, Parameter, Alternatives, Goal, ModelRoutine, Kind)) :-
    text_atom(Id0, Id),
    decision_rule(Id, rule(decision(Routine, Parameter, Alternatives0), Goal, model(ModelRoutine, Kind))),
    maplist(py_value, Alternatives0, Alternatives).

%!  py_register_problem_class(+Name, +Arity, -Ok) is det.
%
%   Specs may write function(Name(Routine, ...)) of Arity arguments from now on.

py_register_problem_class(Name0, Arity, true) :-
    text_atom(Name0, Name),
    add_problem_class(Name, Arity).

%!  py_problem_rows(+ProblemId, +Rows, -Converted) is det.
%
%   Rows are stored parent experiences, each `BeginPairs-EndPairs`; Converted the learning
%   problem's rows `BeginPairs-EndPairs`, or `error(Message)` where the abstraction threw.

py_problem_rows(Id0, Rows, Converted) :-
    text_atom(Id0, Id),
    maplist(pairs_data, Rows, ParentData),
    abstract_rows(Id, ParentData, Abstract),
    maplist(py_converted, Abstract, Converted).

pairs_data(BeginPairs-EndPairs, Data) :-
    findall(data(begin, Var, Value), (member(V-P, BeginPairs), pair_data(V, P, Var, Value)), Begin),
    findall(data(end, Var, Value), (member(V-P, EndPairs), pair_data(V, P, Var, Value)), End),
    append(Begin, End, Data).

pair_data(Var0, Py, Var, Value) :-
    text_atom(Var0, Var),
    event_value(Py, Value).

py_converted(error(Message), error-Message) :- !.
py_converted(Data, [BeginPairs, EndPairs]) :-
    phase_pairs(Data, BeginPairs, EndPairs).

%!  py_model_input_sources(+ProblemId, -Sources) is det.
%
%   Sources is a list of `Var-Source`, Source one of `time`, `fluent-Name` or `arg-Name`.

py_model_input_sources(Id0, Sources) :-
    text_atom(Id0, Id),
    model_input_sources(Id, Sources0),
    maplist(py_source, Sources0, Sources).

py_source(Var-time, Var-time) :- !.
py_source(Var-Source, Var-(Kind-Name)) :- Source =.. [Kind, Name].

%!  py_model_input(+ProblemId, +SourceValues, -Inputs) is det.

py_model_input(Id0, SourceValues0, Inputs) :-
    text_atom(Id0, Id),
    maplist([V0-P, V-P]>>text_atom(V0, V), SourceValues0, SourceValues),
    model_input(Id, SourceValues, Inputs).

%!  py_experience_chain(+Name, -Chain) is det.
%
%   Chain is the list of experiences from the raw one to Name, each `Name-File`: the spec
%   file that defined it.

py_experience_chain(Name0, Chain) :-
    text_atom(Name0, Name),
    chain(Name, [], Chain).

chain(Name, Above, Chain) :-
    spec_file(Name, File),
    (   experience_info(Name, abstract(Parent, _, _, _, _))
    ->  chain(Parent, [Name-File|Above], Chain)
    ;   Chain = [Name-File|Above]
    ).

%!  py_derived_experiences(+Experience, -Names) is det.
%
%   Names are the abstract experiences derived from Experience, stage after stage, each
%   `-(Name, File, Line)` with where the spec defines it.

py_derived_experiences(Exp0, Names) :-
    text_atom(Exp0, Exp),
    findall(-(Name, File, Line), (derived_from(Exp, Name), spec_source(Name, File, Line)), Names).

derived_from(Exp, Name) :-
    abstract_experiences_of(Exp, Children),
    member(Child, Children),
    (   Name = Child
    ;   derived_from(Child, Name)
    ).

%!  py_spec_source(+Name, -FileLine) is semidet.
%
%   FileLine is `File-Line`: where the spec of Name (an experience or a learning problem)
%   begins. Fails when no loaded spec defines Name.

py_spec_source(Name0, File-Line) :-
    text_atom(Name0, Name),
    spec_source(Name, File, Line).

%!  py_no_clause_reads(+File, -LineText) is semidet.
%
%   LineText is `-(Line, Text)`, the first syntax error of File when not one clause of it reads
%   (roll_spec:no_clause_reads/3). Fails for any other file.

py_no_clause_reads(File0, -(Line, Text)) :-
    text_atom(File0, File),
    no_clause_reads(File, Line, Mistake),
    message_text(roll_spec(Mistake), Text).

%!  py_too_deep_line(+Text, +MaxDepth, -Line) is semidet.
%
%   Line (from 1) is where the brackets of Text, a spec's text, first nest deeper than
%   MaxDepth (roll_text_scan:text_scan/3), before Prolog's reader is given it. Fails when
%   they never do.

py_too_deep_line(Text, Max, Line) :-
    string_codes(Text, Codes),
    text_scan(Codes, Max, too_deep(Line0)),
    Line is Line0 + 1.
