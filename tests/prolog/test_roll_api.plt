% Tests of prolog/roll.pl, the questions API over the event store. Run with
%   .venv/bin/swipl --on-error=status --on-warning=status -g run_tests -t halt tests/prolog/test_roll_api.plt

:- use_module('../../prolog/events').
:- use_module('../../prolog/environment').
:- use_module('../../prolog/spec').
:- use_module('../../prolog/roll').
:- use_module(library(sandbox), [safe_goal/1]).
:- use_module(library(http/json), [atom_json_dict/3]).

:- prolog_load_context(directory, Dir),
   directory_file_path(Dir, 'fixtures/roll_api_specs.pl', File),
   load_spec_file(File, Result),
   (   Result = ok(_) -> true ; throw(fixture_not_loaded(Result)) ).

% A plan top (1) that navigates (2), picks up a cup with two grips (3: 4, 5) and fails,
% navigates again aborted (6) and failed (7); the door is open over [3, 6).
log([ -("task_begin", 0.0, 1, @(none), "plan", "top", []),
      -("fluent", 0.0, "robot_pose", -("pose", 0, 0, 0)),
      -("task_begin", 1.0, 2, 1, "routine", "go2pose", ["goal"-(-("pose", 3, 4, 0))]),
      -("fluent", 2.0, "robot_pose", -("pose", 1, 1, 0)),
      -("fluent", 3.0, "door_open", @(true)),
      -("fluent", 5.0, "robot_pose", -("pose", 3, 4, 0)),
      -("task_end", 5.0, 2, "succeeded"),
      -("task_begin", 5.0, 3, 1, "routine", "pick_up", ["arm"-"left"]),
      -("task_begin", 6.0, 4, 3, "routine", "grip", []),
      -("fluent", 6.0, "door_open", @(false)),
      -("task_end", 7.0, 4, "succeeded"),
      -("task_begin", 7.5, 5, 3, "routine", "grip", []),
      -("task_end", 8.5, 5, -("failed", "grip_failure", "slipped")),
      -("task_end", 9.0, 3, -("failed", "manipulation_failure", "cup slipped")),
      -("task_begin", 9.0, 6, 1, "routine", "go2pose", ["goal"-(-("pose", 0, 0, 0))]),
      -("task_end", 10.0, 6, "aborted"),
      -("task_begin", 12.0, 7, 1, "routine", "go2pose", ["goal"-(-("pose", 5, 5, 0))]),
      -("fluent", 13.0, "robot_pose", -("pose", 4, 4, 0)),
      -("task_end", 15.0, 7, -("failed", "navigation_failure", "blocked")),
      -("task_end", 20.0, 1, "succeeded")
    ]).

load_log :-
    clear_run(r),
    log(Events),
    ingest_batch(r, Events),
    log_complete(r).

nav(Id, episode(r, api_nav_exp, Id)).

:- begin_tests(roll_episodes, [setup(load_log), cleanup(clear_run(r))]).

test(all_episodes_on_backtracking, Es == [episode(r, api_nav_exp, 2), episode(r, api_nav_exp, 6),
                                          episode(r, api_nav_exp, 7)]) :-
    findall(E, episode(api_nav_exp, E), Es).
test(experiences_enumerated, Names == [api_door_exp, api_grip_exp, api_nav_abstract_exp,
                                       api_nav_exp, api_pick_exp, api_ratio_exp]) :-
    setof(X, experience(X), Names).
test(one_episode_by_its_id, Es == [episode(r, api_nav_exp, 7)]) :-
    findall(E, ( E = episode(_, _, 7), episode(api_nav_exp, E) ), Es).
test(begin_end_duration, [TB, TE, D] == [1.0, 5.0, 4.0]) :-
    nav(2, E),
    episode_begin(E, TB), episode_end(E, TE), episode_duration(E, D).
test(data_by_name_and_phase) :-
    nav(2, E),
    assertion(episode_value(E, begin, start, pose(0, 0, 0))),
    assertion(episode_value(E, begin, goal, pose(3, 4, 0))),
    assertion(episode_value(E, end, t, 5.0)),
    assertion(\+ episode_value(E, end, start, _)).
test(during_series, Path == [1.0-pose(0, 0, 0), 2.0-pose(1, 1, 0), 5.0-pose(3, 4, 0)]) :-
    nav(2, E),
    episode_value(E, during, path, Path).
test(names_of_a_phase, Names == [t, start, goal]) :-
    nav(2, E),
    findall(N, episode_value(E, begin, N, _), Names).
test(outcomes, Os == [succeeded, aborted, failed(navigation_failure, "blocked")]) :-
    findall(O, ( episode(api_nav_exp, E), episode_outcome(E, O) ), Os).
test(failure_reason, Why == navigation_failure-"blocked") :-
    nav(7, E),
    episode_failure(E, Class, Message),
    Why = Class-Message.
test(no_failure_for_a_success, fail) :-
    nav(2, E),
    episode_failure(E, _, _).
test(reaction_and_why) :-
    nav(6, E6), nav(2, E2),
    assertion(episode_reaction(E6, discard, rule(event(abort)))),
    assertion(\+ episode_kept(E6)),
    assertion(episode_kept(E2)).
test(counts, Kept-Discarded == 2-1) :-
    episode_counts(r, api_nav_exp, Kept, Discarded).
test(run_and_task_of_an_episode, [Run, Exp, Id, T, Name] == [r, api_nav_exp, 2, task(r, 2), go2pose]) :-
    nav(2, E),
    episode_run(E, Run), episode_experience(E, Exp), episode_id(E, Id),
    episode_task(E, T), task_name(T, Name).
test(handle_of_no_episode_fails, fail) :-
    episode_begin(episode(r, api_nav_exp, 3), _).
test(unknown_experience, error(existence_error(experience, api_typo_exp))) :-
    episode(api_typo_exp, _).
test(unbound_handle, error(instantiation_error)) :-
    episode_begin(_, _).
test(not_a_handle, error(type_error(roll_episode, 42))) :-
    episode_begin(42, _).

:- end_tests(roll_episodes).

:- begin_tests(roll_sub_episodes, [setup(load_log), cleanup(clear_run(r))]).

test(sub_episodes_in_begin_order, [nondet, Subs == [sub_episode(episode(r, api_pick_exp, 3), grip, 4),
                                           sub_episode(episode(r, api_pick_exp, 3), grip, 5)]]) :-
    episode(api_pick_exp, E),
    findall(S, sub_episode(E, grip, S), Subs).
test(sub_episode_accessors) :-
    S = sub_episode(episode(r, api_pick_exp, 3), grip, 5),
    assertion(episode_begin(S, 7.5)),
    assertion(episode_value(S, end, t, 8.5)),
    assertion(episode_failure(S, grip_failure, "slipped")),
    assertion(episode_run(S, r)),
    assertion(episode_experience(S, api_pick_exp)),
    assertion(episode_task(S, task(r, 5))).
test(parent_failed_too) :-
    episode_failure(episode(r, api_pick_exp, 3), manipulation_failure, "cup slipped").
test(episode_data_has_no_sub_episodes, Data == [data(begin, arm, left)]) :-
    episode_data(episode(r, api_pick_exp, 3), Data).

:- end_tests(roll_sub_episodes).

:- begin_tests(roll_abstract, [setup(load_log), cleanup(clear_run(r))]).

test(rows_of_kept_episodes_only, Rows == [2-5.0-4.0, 7-D7-3.0]) :-
    D7 is sqrt(5),
    findall(Id-Dist-Dur, ( episode(api_nav_abstract_exp, E), episode_id(E, Id),
                           episode_value(E, begin, dist, Dist),
                           episode_value(E, end, duration, Dur) ), Rows).
test(abstract_outcome_and_span, [O, TB, TE] == [failed(navigation_failure, "blocked"), 12.0, 15.0]) :-
    E = episode(r, api_nav_abstract_exp, 7),
    episode_outcome(E, O), episode_begin(E, TB), episode_end(E, TE).
test(a_row_per_sub_episode, Rows == [4-1.0, 5-1.0]) :-
    findall(Id-G, ( episode(api_grip_exp, E), episode_id(E, Id),
                    episode_value(E, end, grip_time, G) ), Rows).
test(an_abstraction_that_fails_leaves_the_row_out, [Ids, Failed] == [[7], [2]]) :-
    findall(Id, ( episode(api_ratio_exp, E), episode_id(E, Id) ), Ids),
    findall(Id, abstraction_failure(r, api_ratio_exp, Id, _), Failed),
    abstraction_failure(r, api_ratio_exp, 2, Message),
    assertion(sub_string(Message, _, _, _, "zero")).
test(abstract_of_a_parent) :-
    abstract_experience(api_nav_abstract_exp, api_nav_exp).

:- end_tests(roll_abstract).

:- begin_tests(roll_environment, [setup(load_log), cleanup(clear_run(r))]).

test(environment_episode_span, Span == 3.0-6.0) :-
    episode(api_door_exp, E),
    episode_begin(E, TB), episode_end(E, TE),
    Span = TB-TE.
test(environment_episode_is_no_task, fail) :-
    episode(api_door_exp, E),
    episode_task(E, _).

:- end_tests(roll_environment).

:- begin_tests(roll_relations, [setup(load_log), cleanup(clear_run(r))]).

test(sub_episode_during_episode) :-
    during(sub_episode(episode(r, api_pick_exp, 3), grip, 4), episode(r, api_pick_exp, 3)).
test(episode_during_top_task) :-
    during(episode(r, api_nav_exp, 2), task(r, 1)).
test(not_during, fail) :-
    during(episode(r, api_nav_exp, 2), episode(r, api_pick_exp, 3)).
test(tasks_during_an_episode, Ts == [task(r, 3), task(r, 4), task(r, 5)]) :-
    findall(T, during(T, episode(r, api_pick_exp, 3)), Ts).
test(named_tasks_during, Ts == [4, 5]) :-
    findall(Id, ( during(T, episode(r, api_pick_exp, 3)), task_name(T, grip), T = task(_, Id) ), Ts).
test(one_after_the_other) :-
    nav(2, E2),
    E3 = episode(r, api_pick_exp, 3),
    assertion(before(E2, E3)),
    assertion(meets(E2, E3)),
    assertion(after(E3, E2)),
    assertion(\+ overlaps(E2, E3)),
    assertion(\+ before(E3, E2)).
test(door_open_overlaps_both) :-
    episode(api_door_exp, Door),
    assertion(overlaps(Door, episode(r, api_nav_exp, 2))),
    assertion(overlaps(Door, episode(r, api_pick_exp, 3))),
    assertion(\+ overlaps(Door, episode(r, api_nav_exp, 7))),
    assertion(before(Door, episode(r, api_nav_exp, 7))),
    assertion(\+ meets(Door, episode(r, api_nav_exp, 7))).
test(tasks_overlapping_the_door, Ids == [1, 2, 3]) :-     % grip 4 begins as the door closes
    episode(api_door_exp, Door),
    findall(Id, overlaps(task(r, Id), Door), Ids).
test(plain_spans) :-
    assertion(during(2.0-3.0, episode(r, api_nav_exp, 2))),
    assertion(\+ during(0.0-3.0, episode(r, api_nav_exp, 2))).

:- end_tests(roll_relations).

:- begin_tests(roll_tasks_and_fluents, [setup(load_log), cleanup(clear_run(r))]).

test(task_tree) :-
    assertion(task_parent(task(r, 4), task(r, 3))),
    assertion(\+ task_parent(task(r, 1), _)),
    findall(C, task_child(task(r, 3), C), Cs),
    assertion(Cs == [task(r, 4), task(r, 5)]).
test(task_facts, [K, N, A, TB, TE, O] == [routine, pick_up, left, 5.0, 9.0,
                                         failed(manipulation_failure, "cup slipped")]) :-
    T = task(r, 3),
    task_kind(T, K), task_name(T, N), task_arg(T, arm, A),
    task_begin(T, TB), task_end(T, TE), task_outcome(T, O).
test(tasks_in_begin_order, Ids == [1, 2, 3, 4, 5, 6, 7]) :-
    findall(Id, task(task(r, Id)), Ids).
test(task_local_is_its_argument, G == pose(3, 4, 0)) :-
    task_local(task(r, 2), goal, 2.0, G).
test(fluent_at_a_time, P == pose(1, 1, 0)) :-
    fluent_at(r, robot_pose, 3.0, P).
test(fluent_during_an_episode, Ps == [12.0-pose(3, 4, 0), 13.0-pose(4, 4, 0)]) :-
    fluent_during(episode(r, api_nav_exp, 7), robot_pose, Ps).
test(fluents_recorded, Fs == [door_open, robot_pose]) :-
    setof(F, fluent(r, F), Fs).
test(fluent_changes, N == 4) :-
    fluent_changes(r, robot_pose, Cs),
    length(Cs, N).

:- end_tests(roll_tasks_and_fluents).

:- begin_tests(roll_sandbox, [setup(load_log), cleanup(clear_run(r))]).

test(every_read_is_safe) :-
    forall(( module_property(roll, exports(PIs)), member(Name/Arity, PIs),
             \+ memberchk(Name/Arity, [question/3, sandbox_shell/0]) ),
           ( functor(Head, Name, Arity),
             assertion(safe_goal(roll_question:Head)) )).
test(the_runner_is_not_safe, error(permission_error(call, sandboxed, _))) :-
    safe_goal(roll_question:roll:question("true", [], _)).
test(writing_the_store_is_refused, error(permission_error(call, sandboxed, _))) :-
    safe_goal(roll_question:retractall(roll_events:task(_, _, _, _, _, _))).

question_output(Text, Options, Result, Output) :-
    with_output_to(string(Output), question(Text, Options, Result)).

test(question_prints_every_solution, [R, Out] == [-(ok, 3, ""),
        "E = episode(r, api_nav_exp, 2), D = 4.0\nE = episode(r, api_nav_exp, 6), D = 1.0\nE = episode(r, api_nav_exp, 7), D = 3.0\n"]) :-
    question_output("episode(api_nav_exp, E), episode_duration(E, D)", [], R, Out).
test(question_without_variables, [R, Out] == [-(ok, 1, ""), "true\n"]) :-
    question_output("episode(api_pick_exp, _).", [], R, Out).
test(question_without_solutions, [R, Out] == [-(ok, 0, ""), ""]) :-
    question_output("episode(api_nav_exp, E), episode_duration(E, 99.0)", [], R, Out).
test(question_limited_hides_underscore_names, R-Out == -(ok, 1, "")-"I = 2\n") :-
    question_output("episode(api_nav_exp, _E), episode_id(_E, I)", [max_solutions(1)], R, Out).
test(question_as_json, true([R, Answers] =@= [-(ok, 2, ""),
        [ _{'E': _{functor: "episode", args: ["r", "api_nav_exp", 2]}, 'Start': _{functor: "pose", args: [0, 0, 0]}},
          _{'E': _{functor: "episode", args: ["r", "api_nav_exp", 6]}, 'Start': _{functor: "pose", args: [3, 4, 0]}} ]])) :-
    question_output("episode(api_nav_exp, E), episode_value(E, begin, start, Start), \\+ episode_failure(E, _, _)",
                    [format(json), max_solutions(2)], R, Out),
    atom_json_dict(Out, Answers, [value_string_as(string)]).
test(json_values, true(Answers =@= [_{'X': "@(S_1,[S_1=f(S_1)])", 'L': [1, 2.5, "s", "a", true, false, null],
                                      'Z': null, 'V': "_G1"}])) :-
    question_output("X = f(X), L = [1, 2.5, \"s\", a, true, false, none], Z is nan, V = _",
                    [format(json)], -(ok, 1, ""), Out),
    atom_json_dict(Out, Answers, [value_string_as(string), null(null), true(true), false(false)]).
test(unsafe_question_is_refused_unrun, [Status, Out] == [unsafe, ""]) :-
    question_output("open('/tmp/roll_api_test', write, S)", [], -(Status, 0, Message), Out),
    assertion(sub_string(Message, _, _, _, "open/3")).
test(unknown_predicate_is_named, Status == unsafe) :-
    question_output("epsiode(api_nav_exp, E)", [], -(Status, 0, Message), _),
    assertion(sub_string(Message, _, _, _, "unknown predicate epsiode/2")).
test(syntax_error_says_where, Status == syntax) :-
    question_output("episode(api_nav_exp, E", [], -(Status, 0, Message), _),
    assertion(sub_string(Message, _, _, _, "syntax error")),
    assertion(sub_string(Message, _, _, _, "episode(api_nav_exp, E")).
test(a_goal_may_end_in_a_comment, [R, Out] == [-(ok, 1, ""), "N = 3\n"]) :-
    question_output("aggregate_all(count, episode(api_nav_exp, _), N) % how many", [], R, Out).
test(two_terms_are_refused, Status == syntax) :-
    question_output("episode(api_nav_exp, E). episode(api_pick_exp, F).", [], -(Status, 0, _), _).
test(error_of_the_goal_is_reported, [Status, N] == [error, 0]) :-
    question_output("X is foo + 1", [], -(Status, N, Message), _),
    assertion(Message \== "").
test(library_predicates_are_there, [R, Out] == [-(ok, 1, ""), "N = 3, Ids = [2, 6, 7]\n"]) :-
    question_output("aggregate_all(count, episode(api_nav_exp, _), N), findall(I, (episode(api_nav_exp, E), episode_id(E, I)), Ids)",
                    [], R, Out).
test(what_user_imports_is_not_seen, Status == unsafe) :-
    question_output("clear_run(r)", [], -(Status, 0, Message), _),      % the test file imports it into user
    assertion(sub_string(Message, _, _, _, "unknown predicate clear_run/1")),
    assertion(run(r)).
test(time_limit, Status == time_limit) :-
    question_output("repeat, fail", [time_limit(0.2)], -(Status, 0, _), _).

test(a_message_cannot_run_a_goal, Status-Out == unsafe-"") :-
    question_output("print_message(error, format(\"~@\", [shell('touch /tmp/roll_api_pwned')]))", [],
                    -(Status, 0, Message), Out),
    assertion(sub_string(Message, _, _, _, "print_message/2")),
    assertion(\+ exists_file('/tmp/roll_api_pwned')).
test(format_may_not_call_a_goal, Status == error) :-
    question_output("F = \"~@\", format(atom(_), F, [true])", [], -(Status, 0, Message), _),
    assertion(sub_string(Message, _, _, _, "~@ is not allowed")).
test(inferences_are_bounded, Status == inference_limit) :-
    question_output("repeat, fail", [inference_limit(100000)], -(Status, 0, Message), _),
    assertion(sub_string(Message, _, _, _, "100,000 inferences")).
test(a_deep_answer_is_not_printed, [Status, Out] == [error, ""]) :-
    question_output("length(_L, 5000), foldl([_, A0, f(A0)]>>true, _L, a, T)", [], -(Status, 0, Message), Out),
    assertion(sub_string(Message, _, _, _, "nested more than 1,000 levels")).
test(a_goal_nested_too_deep_is_refused_unread, Status == unsafe) :-
    length(L, 2000), maplist(=(0'[), L), length(R, 2000), maplist(=(0']), R),
    append(L, R, Codes), string_codes(Text, Codes),
    question_output(Text, [], -(Status, 0, _), _).

:- end_tests(roll_sandbox).
