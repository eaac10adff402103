% Tests of prolog/automata.pl and prolog/anchoring.pl. Run with
%   .deps/bin/swipl --on-error=status --on-warning=status -g run_tests -t halt tests/prolog/test_automata.plt

:- use_module('../../prolog/events').
:- use_module('../../prolog/anchoring').
:- use_module('../../prolog/automata').
:- use_module('../../prolog/spec').
:- use_module('../../prolog/bridge').

% An anchor of the user's own, used by plan_exp of the fixture.
:- multifile roll_anchoring:user_anchor/3.
roll_anchoring:user_anchor(Run, plan(Name), Id) :-
    roll_events:task(Run, Id, _, plan, Name, _).

:- prolog_load_context(directory, Dir),
   directory_file_path(Dir, 'fixtures/automata_specs.pl', File),
   load_spec_file(File, Result),
   (   Result = ok(_) -> true ; throw(fixture_not_loaded(Result)) ).

% Four runs of go2pose: succeeded, failed, aborted, failed with another class.
nav_log([ -("task_begin", 0.0, 1, @(none), "plan", "top", []),
          -("fluent", 0.0, "robot_pose", -("pose", 0, 0, 0)),
          -("task_begin", 1.0, 2, 1, "routine", "go2pose", ["goal"-(-("pose", 3, 4, 0))]),
          -("fluent", 2.0, "robot_pose", -("pose", 1, 1, 0)),
          -("fluent", 5.0, "robot_pose", -("pose", 3, 4, 0)),
          -("task_end", 5.0, 2, "succeeded"),
          -("task_begin", 6.0, 3, 1, "routine", "go2pose", ["goal"-(-("pose", 0, 0, 0))]),
          -("local", 6.5, 3, "goal", -("pose", 1, 0, 0)),
          -("task_end", 8.0, 3, -("failed", "navigation_failure", "blocked")),
          -("task_begin", 9.0, 4, 1, "routine", "go2pose", ["goal"-(-("pose", 2, 0, 0))]),
          -("task_end", 10.0, 4, "aborted"),
          -("task_begin", 11.0, 5, 1, "routine", "go2pose", ["goal"-(-("pose", 5, 5, 0))]),
          -("task_end", 12.0, 5, -("failed", "low_battery", "empty")),
          -("task_end", 13.0, 1, "succeeded")
        ]).

% go2pose calling itself (tasks 1 and 2), then two go2pose in parallel (tasks 4 and 5).
rec_log([ -("fluent", 0.0, "robot_pose", -("pose", 0, 0, 0)),
          -("task_begin", 0.0, 1, @(none), "routine", "go2pose", ["goal"-(-("pose", 10, 0, 0))]),
          -("task_begin", 1.0, 2, 1, "routine", "go2pose", ["goal"-(-("pose", 5, 0, 0))]),
          -("fluent", 3.0, "robot_pose", -("pose", 5, 0, 0)),
          -("task_end", 3.0, 2, "succeeded"),
          -("fluent", 6.0, "robot_pose", -("pose", 10, 0, 0)),
          -("task_end", 6.0, 1, "succeeded"),
          -("task_begin", 7.0, 3, @(none), "plan", "par", []),
          -("task_begin", 7.0, 4, 3, "routine", "go2pose", ["goal"-(-("pose", 1, 1, 0))]),
          -("task_begin", 7.5, 5, 3, "routine", "go2pose", ["goal"-(-("pose", 2, 2, 0))]),
          -("fluent", 9.0, "robot_pose", -("pose", 1, 1, 0)),
          -("task_end", 9.0, 5, "succeeded"),
          -("task_end", 10.0, 4, "succeeded"),
          -("task_end", 10.0, 3, "succeeded")
        ]).

% set_table > fetch > (go2pose, approach > grasp, object_in_hand); set_table > go2pose (twice,
% the second not ended).
tree_log([ -("task_begin", 0.0, 1, @(none), "plan", "set_table", []),
           -("task_begin", 0.0, 2, 1, "routine", "fetch", ["object"-"cup"]),
           -("task_begin", 1.0, 3, 2, "routine", "go2pose", ["goal"-(-("pose", 1, 0, 0))]),
           -("local", 2.0, 2, "object", "mug"),
           -("task_end", 3.0, 3, "succeeded"),
           -("task_begin", 3.0, 4, 2, "tag", "approach", []),
           -("task_begin", 3.5, 5, 4, "routine", "grasp", ["arm"-"left"]),
           -("task_end", 5.5, 5, "succeeded"),
           -("task_end", 6.0, 4, "succeeded"),
           -("task_begin", 6.0, 6, 2, "goal", "object_in_hand", []),
           -("task_end", 9.0, 6, "succeeded"),
           -("task_end", 10.0, 2, "succeeded"),
           -("fluent", 10.0, "door_open", @(true)),
           -("task_begin", 10.5, 7, 1, "routine", "go2pose", ["goal"-(-("pose", 0, 0, 0))]),
           -("task_end", 15.0, 7, "succeeded"),
           -("task_begin", 16.0, 8, 1, "routine", "go2pose", ["goal"-(-("pose", 2, 0, 0))]),
           -("task_end", 20.0, 1, "succeeded")
         ]).

ingest(Run, Log) :-
    clear_run(Run),
    call(Log, Events),
    ingest_batch(Run, Events).

episodes(Run, Exp, Es) :- findall(E, episode(Run, Exp, E), Es).
episode_ids(Run, Exp, Ids) :- findall(Id, episode(Run, Exp, episode(Id, _, _, _, _, _)), Ids).
reactions(Run, Exp, Rs) :- findall(Id-R, episode(Run, Exp, episode(Id, _, _, _, R, _)), Rs).

:- begin_tests(episodes, [setup(ingest(nav, nav_log)), cleanup(clear_run(nav))]).

test(begin_and_end_data, E == episode(2, 1.0, 5.0, succeeded, keep,
                                      [ data(begin, t, 1.0),
                                        data(begin, start, pose(0, 0, 0)),
                                        data(begin, goal, pose(3, 4, 0)),
                                        data(end, t, 5.0),
                                        data(end, pose, pose(3, 4, 0)),
                                        data(end, outcome, succeeded) ])) :-
    once(episode(nav, nav_exp, E)).
test(local_read_at_begin, Goal == pose(0, 0, 0)) :-      % changed at 6.5, after the begin
    once(episode(nav, nav_exp, episode(3, _, _, _, _, Data))),
    memberchk(data(begin, goal, Goal), Data).
test(status_of_failure, O == failed(navigation_failure, "blocked")) :-
    once(episode(nav, nav_exp, episode(3, _, _, _, _, Data))),
    memberchk(data(end, outcome, O), Data).
test(discard_on_fail_and_abort, Rs == [2-keep, 3-discard, 4-discard, 5-discard]) :-
    reactions(nav, nav_exp, Rs).
test(keep_by_default, Rs == [2-keep, 3-keep, 4-keep, 5-keep]) :-
    reactions(nav, nav_keep_exp, Rs).
test(first_rule_decides, Rs == [2-keep, 3-discard, 4-discard, 5-keep]) :-
    reactions(nav, nav_fail_class_exp, Rs).
test(missing_data_point_left_out, Ds == [[], [], [], []]) :-
    findall(D, episode(nav, door_exp, episode(_, _, _, _, _, D)), Ds).
test(discard_on_missing, Rs == [2-discard, 3-discard, 4-discard, 5-discard]) :-
    reactions(nav, door_exp, Rs).
test(summary, K-D == 1-3) :-
    episode_summary(nav, nav_exp, K, D).
test(names_as_strings_are_taken_at_the_bridge, K-D == 1-3) :-
    roll_bridge:py_clear_run("nav_strings", _),
    nav_log(Events),
    roll_bridge:py_ingest("nav_strings", Events, []),
    roll_bridge:py_log_complete("nav_strings", _),
    roll_bridge:py_new_experiences("nav_strings", "nav_exp", _, K-D),
    clear_run(nav_strings).
test(unknown_experience, error(existence_error(raw_experience, no_such_exp))) :-
    episode(nav, no_such_exp, _).

:- end_tests(episodes).

:- begin_tests(recursion_and_parallel, [setup(ingest(rec, rec_log)), cleanup(clear_run(rec))]).

test(nested_runs_are_separate, Es == [ episode(1, 0.0, 6.0, succeeded, keep,
                                               [ data(begin, t, 0.0),
                                                 data(begin, start, pose(0, 0, 0)),
                                                 data(begin, goal, pose(10, 0, 0)),
                                                 data(end, t, 6.0),
                                                 data(end, pose, pose(10, 0, 0)),
                                                 data(end, outcome, succeeded) ]),
                                       episode(2, 1.0, 3.0, succeeded, keep,
                                               [ data(begin, t, 1.0),
                                                 data(begin, start, pose(0, 0, 0)),
                                                 data(begin, goal, pose(5, 0, 0)),
                                                 data(end, t, 3.0),
                                                 data(end, pose, pose(5, 0, 0)),
                                                 data(end, outcome, succeeded) ]) ]) :-
    findall(E, ( episode(rec, nav_exp, E), arg(1, E, Id), Id =< 2 ), Es).
test(parallel_runs_are_separate, Es == [ 4-7.0-10.0-pose(1, 1, 0), 5-7.5-9.0-pose(2, 2, 0) ]) :-
    findall(Id-B-E-G, ( episode(rec, nav_exp, episode(Id, B, E, _, _, D)), Id >= 4,
                        memberchk(data(begin, goal, G), D) ), Es).

:- end_tests(recursion_and_parallel).

:- begin_tests(anchors, [setup(ingest(tree, tree_log)), cleanup(clear_run(tree))]).

test(goal, Ids == [6]) :- episode_ids(tree, hold_goal_exp, Ids).
test(tag, Ids == [4]) :- episode_ids(tree, approach_exp, Ids).
test(routine_not_ended_is_no_episode, Ids == [3, 7]) :- episode_ids(tree, nav_keep_exp, Ids).
test(subtask, Ids == [3]) :- episode_ids(tree, first_step_exp, Ids).
test(child, Ids == [3]) :- episode_ids(tree, fetch_nav_exp, Ids).
test(descendant_of_tag, Ids == [5]) :- episode_ids(tree, grasp_in_approach_exp, Ids).
test(descendant_of_routine, Ids == [5]) :- episode_ids(tree, grasp_in_fetch_exp, Ids).
test(parent, Ids == [4]) :- episode_ids(tree, around_grasp_exp, Ids).
test(user_anchor, Ids == [1]) :- episode_ids(tree, plan_exp, Ids).
test(argument_of_parent, D == [data(begin, object, cup)]) :-
    once(episode(tree, fetch_nav_exp, episode(_, _, _, _, _, D))).
test(local_and_argument_through_the_tree, D == [data(begin, arm, left), data(begin, object, mug)]) :-
    once(episode(tree, grasp_in_approach_exp, episode(_, _, _, _, _, D))).
test(fluent_set_later, Rs == [3-discard, 7-keep]) :-
    reactions(tree, door_exp, Rs).
test(nested_anchor_no_duplicates, Ids == [3, 7, 8]) :-
    findall(Id, anchored_task(tree, descendant(plan(set_table), go2pose), Id), Ids).
% Testing a given task agrees with enumerating the tasks of an anchor.
test(test_agrees_with_generate, forall(member(A, [ routine_execution(go2pose), tagged(approach),
                                                   goal_achievement(object_in_hand),
                                                   child(routine_execution(fetch), go2pose),
                                                   subtask(routine_execution(fetch), 2),
                                                   descendant(routine_execution(fetch), grasp),
                                                   parent(routine_execution(grasp)),
                                                   parent(parent(tagged(approach))),
                                                   plan(set_table) ]))) :-
    findall(Id, anchored_task(tree, A, Id), Generated),
    findall(Id, ( between(1, 8, Id), anchored_task(tree, A, Id) ), Tested),
    assertion(Generated == Tested),
    assertion(Generated \== []).
test(task_ref, Ids == [2, 1, 5]) :-
    maplist([Ref, Id]>>task_ref(tree, 4, Ref, Id),
            [parent(this), parent(parent(this)), child(this, grasp)], Ids).

:- end_tests(anchors).

:- begin_tests(new_episodes, [cleanup(clear_run(inc))]).

% The log in batches of 3, 1, 4, 2 and the rest events; after each the new episodes.
incremental(Exp, All) :-
    clear_run(inc),
    nav_log(Log),
    split([3, 1, 4, 2], Log, Batches),
    foldl([B, E0, E]>>( ingest_batch(inc, B), new_episodes(inc, Exp, New),
                        append(E0, New, E) ), Batches, [], Some),
    log_complete(inc),                  % the last task ends at the last instant of the log
    new_episodes(inc, Exp, Last),
    append(Some, Last, All).

split([], L, [L]).
split([N|Ns], L, [B|Bs]) :- length(B, N), append(B, Rest, L), !, split(Ns, Rest, Bs).

test(exactly_once, forall(member(Exp, [nav_exp, nav_keep_exp, door_exp]))) :-
    incremental(Exp, Incremental),
    findall(E, episode(inc, Exp, E), All),
    assertion(Incremental == All),
    assertion(length(All, 4)),
    new_episodes(inc, Exp, Again),
    assertion(Again == []).
test(only_new_batches, N == 1) :-
    clear_run(inc),
    nav_log(Log),
    length(B1, 7), append(B1, B2, Log),     % B1 passes the end of task 2
    ingest_batch(inc, B1),
    new_episodes(inc, nav_exp, [episode(2, _, _, _, _, _)]),
    ingest_batch(inc, B2),
    new_episodes(inc, nav_exp, New),
    length(New, 3),
    % cleared and ingested again: the run starts afresh, its old marks are forgotten
    clear_run(inc),
    ingest_batch(inc, B1),
    new_episodes(inc, nav_exp, Again),
    length(Again, N).
test(unknown_run, Es == []) :-
    new_episodes(nobody, nav_exp, Es).

:- end_tests(new_episodes).
