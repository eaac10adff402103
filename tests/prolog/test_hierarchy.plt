% Tests of hierarchical automata, during data, abstraction over sub-automata and failure
% handling (prolog/automata.pl, anchoring.pl, abstraction.pl), and of the specs
% specs/arm_choice.pl and specs/pasta.pl. Run with
%   .deps/bin/swipl --on-error=status --on-warning=status -g run_tests -t halt tests/prolog/test_hierarchy.plt

:- use_module('../../prolog/events').
:- use_module('../../prolog/anchoring').
:- use_module('../../prolog/automata').
:- use_module('../../prolog/abstraction').
:- use_module('../../prolog/spec').
:- use_module('../../prolog/bridge').

load(Relative) :-
    prolog_load_context(directory, Dir),
    directory_file_path(Dir, Relative, File),
    load_spec_file(File, Result),
    (   Result = ok(_) -> true ; throw(spec_not_loaded(File, Result)) ).

:- load('fixtures/hierarchy_specs.pl').
:- load('../../specs/arm_choice.pl').
:- load('../../specs/pasta.pl').

ingest(Run, Log) :-
    clear_run(Run),
    call(Log, Events),
    ingest_batch(Run, Events),
    log_complete(Run).

close_to(X, Y) :- abs(X - Y) < 1.0e-9.

% Figure 4: entity_at_place (1) > pick_up (2) > grip (3 fails, 4 succeeds); put_down (5) >
% drop (6). Then an entity_at_place (7) whose put_down comes before its pick_up, and a grip
% (11) outside any entity_at_place.
arm_log([ -(fluent, 0.0, robot_pose, pose(0, 0, 0)),
          -(fluent, 0.0, arm_joints, [0, 0]),
          -(task_begin, 0.0, 1, none, goal, entity_at_place,
            [robot=r1, entity=cup, source=table, destination=shelf, arm=left]),
          -(task_begin, 1.0, 2, 1, routine, pick_up, [robot=r1, entity=cup, arm=left]),
          -(task_begin, 1.5, 3, 2, routine, grip, [robot=r1, entity=cup, arm=left]),
          -(local, 1.5, 3, object_pose, -("pose", 1, 1, 0)),
          -(fluent, 2.0, arm_joints, [0.5, 0.1]),
          -(task_end, 2.5, 3, -(failed, grip_failure, "slipped")),
          -(fluent, 3.0, robot_pose, pose(0.5, 0, 0)),
          -(task_begin, 3.0, 4, 2, routine, grip, [robot=r1, entity=cup, arm=left]),
          -(local, 3.2, 4, object_pose, -("pose", 1, 1.2, 0)),
          -(task_end, 4.0, 4, succeeded),
          -(task_end, 4.5, 2, succeeded),
          -(task_begin, 5.0, 5, 1, routine, put_down, [robot=r1, entity=cup, arm=left]),
          -(task_begin, 5.5, 6, 5, routine, drop, [robot=r1, entity=cup, arm=left]),
          -(fluent, 6.0, arm_joints, [0.2, 0.2]),
          -(task_end, 6.5, 6, succeeded),
          -(task_end, 7.0, 5, succeeded),
          -(task_end, 7.5, 1, succeeded),
          -(task_begin, 8.0, 7, none, goal, entity_at_place,
            [robot=r1, entity=cup, source=shelf, destination=table, arm=right]),
          -(task_begin, 8.5, 8, 7, routine, put_down, [robot=r1, entity=cup, arm=right]),
          -(task_end, 9.0, 8, succeeded),
          -(task_begin, 9.5, 9, 7, routine, pick_up, [robot=r1, entity=cup, arm=right]),
          -(task_begin, 10.0, 10, 9, routine, grip, [robot=r1, entity=cup, arm=right]),
          -(task_end, 11.0, 10, succeeded),
          -(task_end, 11.5, 9, succeeded),
          -(task_end, 12.0, 7, succeeded),
          -(task_begin, 13.0, 11, none, routine, grip, [robot=r1, entity=cup, arm=left]),
          -(task_end, 14.0, 11, succeeded)
        ]).

arm_episode_1(episode(1, 0.0, 7.5, succeeded, keep,
    [ data(begin, timestep, 0.0), data(begin, robot_pose, pose(0, 0, 0)),
      data(begin, entity, cup), data(begin, arm, left),
      data(end, timestep, 7.5), data(end, outcome, succeeded),
      data(during, joints, [0.0-[0, 0], 2.0-[0.5, 0.1], 6.0-[0.2, 0.2]]),
      sub(pick_up, 2, 1.0, 4.5, succeeded,
          [ data(begin, timestep, 1.0), data(end, timestep, 4.5), data(end, outcome, succeeded),
            sub(grip, 3, 1.5, 2.5, failed(grip_failure, "slipped"),
                [ data(begin, timestep, 1.5), data(begin, entity, cup),
                  data(begin, robot_pose, pose(0, 0, 0)), data(begin, arm, left),
                  data(end, timestep, 2.5), data(end, outcome, failed(grip_failure, "slipped")),
                  data(during, object_pose, [1.5-pose(1, 1, 0)]) ]),
            sub(grip, 4, 3.0, 4.0, succeeded,
                [ data(begin, timestep, 3.0), data(begin, entity, cup),
                  data(begin, robot_pose, pose(0.5, 0, 0)), data(begin, arm, left),
                  data(end, timestep, 4.0), data(end, outcome, succeeded),
                  data(during, object_pose, [3.2-pose(1, 1.2, 0)]) ]) ]),
      sub(put_down, 5, 5.0, 7.0, succeeded,
          [ data(begin, timestep, 5.0), data(end, timestep, 7.0), data(end, outcome, succeeded),
            sub(drop, 6, 5.5, 6.5, succeeded,
                [ data(begin, timestep, 5.5), data(begin, robot_pose, pose(0.5, 0, 0)),
                  data(end, timestep, 6.5) ]) ]) ])).

:- begin_tests(hierarchical_automata, [setup(ingest(arm, arm_log)), cleanup(clear_run(arm))]).

test(figure_4_episode, E == Expected) :-
    arm_episode_1(Expected),
    once(episode(arm, arm_choice_exp, E)).
test(sub_automaton_anchored_within_parent, Ids == [3, 4]) :-   % not grip 10 or 11
    findall(Id, sub_episode(arm, arm_choice_exp, 1, [pick_up, grip], sub(_, Id, _, _, _, _)), Ids).
test(sub_episodes_at_every_depth, Paths == [[pick_up]-2, [pick_up, grip]-3, [pick_up, grip]-4,
                                            [put_down]-5, [put_down, drop]-6]) :-
    findall(P-Id, sub_episode(arm, arm_choice_exp, 1, P, sub(_, Id, _, _, _, _)), Paths).
test(order_broken_is_discarded, R-Why == discard-order(arm_choice_exp, [pick_up, put_down])) :-
    episode_reaction(arm, arm_choice_exp, 7, R, Why).
test(order_kept, R-Why == keep-none) :-
    episode_reaction(arm, arm_choice_exp, 1, R, Why).
test(free_order_without_order_item, Subs == [put_down, pick_up]) :-
    episode(arm, pasta_like_exp, episode(7, _, _, _, keep, Data)),
    findall(N, member(sub(N, _, _, _, _, _), Data), Subs).
test(given_id_is_a_test, N == 1) :-
    aggregate_all(count, episode(arm, arm_choice_exp, episode(7, _, _, _, _, _)), N).
test(summary, K-D == 1-1) :-
    episode_summary(arm, arm_choice_exp, K, D).

:- end_tests(hierarchical_automata).

% An experience over the same log with free order (defined here, to test the default).
:- initialization(define_pasta_like).
define_pasta_like :-
    tmp_file_stream(text, File, S),
    format(S, "raw_experience(pasta_like_exp, anonymous_automaton([ rpl(goal_achievement(entity_at_place)),~n\c
               subautomaton(pick_up, named(pick_up), []), subautomaton(put_down, named(put_down), []) ]), []).~n", []),
    close(S),
    load_spec_file(File, ok(_)).

% a (1) > b (2) > c (3) > d (4, 5); b > c (6); a > b (7) > c (8) > d (9); a > e (10) > c (11).
tree_log([ -(task_begin, 0.0, 1, none, routine, a, []),
           -(task_begin, 1.0, 2, 1, routine, b, []),
           -(task_begin, 1.5, 3, 2, routine, c, [x=1]),
           -(task_begin, 1.6, 4, 3, routine, d, []),
           -(task_end, 1.8, 4, succeeded),
           -(task_begin, 1.9, 5, 3, routine, d, []),
           -(task_end, 2.0, 5, succeeded),
           -(task_end, 2.5, 3, succeeded),
           -(task_begin, 3.0, 6, 2, routine, c, [x=2]),
           -(local, 3.0, 6, x, 5),
           -(task_end, 3.5, 6, succeeded),
           -(task_end, 4.0, 2, succeeded),
           -(task_begin, 5.0, 7, 1, routine, b, []),
           -(task_begin, 5.5, 8, 7, routine, c, [x=10]),
           -(task_begin, 5.6, 9, 8, routine, d, []),
           -(task_end, 5.7, 9, succeeded),
           -(task_end, 6.5, 8, succeeded),
           -(task_end, 7.0, 7, succeeded),
           -(task_begin, 8.0, 10, 1, routine, e, []),
           -(task_begin, 8.5, 11, 10, routine, c, [x=100]),
           -(task_end, 9.0, 11, succeeded),
           -(task_end, 9.5, 10, succeeded),
           -(task_end, 10.0, 1, succeeded)
         ]).

:- begin_tests(abstraction_over_sub_automata, [setup(ingest(tree, tree_log)), cleanup(clear_run(tree))]).

tree_data(Data) :- once(episode(tree, tree_exp, episode(1, _, _, _, _, Data))).

test(deep_nesting, Ids == [[b]-2, [b, c]-3, [b, c, d]-4, [b, c, d]-5, [b, c]-6, [b]-7,
                           [b, c]-8, [b, c, d]-9, [e]-10, [e, c]-11]) :-
    findall(P-Id, sub_episode(tree, tree_exp, 1, P, sub(_, Id, _, _, _, _)), Ids).
test(stage_1, Pairs == [ first_x-1, last_x-10, second_x-5, sum_x-16, d_end-1.8,
                         bs-2, cs_in_b-3, cs_in_e-1, ds-3, b_time-3.0, mean_c_time-0.8333333333333334,
                         max_ds_per_b-2, first_b_of_late_c-(-1), min_ds_per_c-0, total-10.0 ]) :-
    tree_data(Data),
    abstract_data(tree_stage1_exp, Data, Out),
    maplist([data(_, V, X), V-X]>>true, Out, Pairs).
test(three_stages, Out3 == [data(begin, x_span2, 18), data(end, percent, 30), data(end, cs, 4)]) :-
    tree_data(Data),
    abstract_data(tree_stage1_exp, Data, Out1),
    abstract_data(tree_stage2_exp, Out1, Out2),
    abstract_data(tree_stage3_exp, Out2, Out3).
test(bridge_carries_all_stages, Names == [tree_stage1_exp, tree_stage2_exp, tree_stage3_exp]) :-
    py_new_experiences(tree, tree_exp, Derived, 1-0),
    findall(N, ( member(D, Derived), arg(1, D, N) ), Names).
% No run: first, last, nth, mean, minimum and maximum are missing; sum and count are 0.
test(missing_sub_run_leaves_output_out, Vars == [sum_x, bs, cs_in_b, cs_in_e, ds, total]) :-
    abstract_data(tree_stage1_exp, [data(begin, t, 0), data(end, t, 1)], Out),
    findall(V, member(data(_, V, _), Out), Vars).
test(exactly_once_in_batches, All == Once) :-
    tree_log(Log),
    clear_run(treeinc),
    findall(E, ( ( member(Ev, Log), ingest_batch(treeinc, [Ev]) ; log_complete(treeinc) ),
                 new_episodes(treeinc, tree_exp, New), member(E, New) ), Once),
    findall(E, episode(treeinc, tree_exp, E), All),
    assertion(length(All, 1)),
    new_episodes(treeinc, tree_exp, []),
    clear_run(treeinc).

:- end_tests(abstraction_over_sub_automata).

:- begin_tests(arm_choice, [setup(ingest(arm, arm_log)), cleanup(clear_run(arm))]).

test(figure_4_abstraction) :-
    arm_episode_1(episode(_, _, _, _, _, Data)),
    abstract_data(arm_choice_abstract_exp, Data, Out),
    assertion(Out = [data(begin, object_distance, _), data(begin, object_bearing, _),
                     data(begin, object_orientation, _), data(begin, arm, left),
                     data(end, time_difference, 5.5), data(end, grips, 2)]),
    memberchk(data(begin, object_distance, D), Out),
    memberchk(data(begin, object_bearing, B), Out),
    memberchk(data(begin, object_orientation, O), Out),
    assertion(close_to(D, sqrt(2))),
    assertion(close_to(B, pi / 4)),
    assertion(O =:= 0).
test(only_kept_episodes_are_stored,
     Rows = [-(1, 0.0, 7.5, [_, _, _, arm-left], [time_difference-5.5, grips-2], [1, 2, 3, 4, 5, 6])]) :-
    clear_run(arm2),
    arm_log(Log),
    ingest_batch(arm2, Log),
    py_new_experiences(arm2, arm_choice_exp, [Derived], 1-1),
    arg(1, Derived, arm_choice_abstract_exp),
    arg(2, Derived, Rows),
    clear_run(arm2).
test(experience_class, C-O == database_experience-[database-'arm_choice.sqlite']) :-
    py_experience_class(arm_choice_abstract_exp, -(C, O)).

:- end_tests(arm_choice).

% work (1) with a helper child (2) that changes its local progress; pos changes.
during_log([ -(fluent, 0.0, pos, 0),
             -(task_begin, 1.0, 1, none, routine, work, []),
             -(fluent, 1.5, pos, 2),
             -(task_begin, 2.0, 2, 1, routine, helper, [progress=0]),
             -(local, 2.5, 2, progress, 50),
             -(fluent, 3.0, pos, 4),
             -(local, 3.5, 2, progress, 100),
             -(task_end, 3.5, 2, succeeded),
             -(task_end, 4.0, 1, succeeded),
             -(fluent, 5.0, pos, 9),
             -(task_begin, 5.5, 3, none, routine, drive, []),
             -(fluent, 6.0, robot_pose, pose(0, 0, 0)),
             -(fluent, 7.0, robot_pose, pose(3, 4, 1.0)),
             -(fluent, 8.0, robot_pose, pose(3, 0, -1.0)),
             -(task_end, 9.0, 3, succeeded)
           ]).

:- begin_tests(during, [setup(ingest(dur, during_log)), cleanup(clear_run(dur))]).

during_data(Var, S) :-
    once(episode(dur, during_exp, episode(1, _, _, _, _, Data))),
    memberchk(data(during, Var, S), Data).

test(on_change_fluent, S == [1.0-0, 1.5-2, 3.0-4]) :- during_data(pos, S).
test(bare_source_is_on_change, S == [1.0-0, 1.5-2, 3.0-4]) :- during_data(bare, S).
test(every_period, S == [1.0-0, 2.0-2, 3.0-4, 4.0-4]) :- during_data(sampled, S).
test(local_of_another_task, S == [1.0-0, 2.5-50, 3.5-100]) :- during_data(progress, S).
test(status_of_another_task, S == [2.0-running, 3.5-succeeded]) :- during_data(helper, S).
test(own_status, S == [1.0-running, 4.0-succeeded]) :- during_data(me, S).
test(no_value_is_left_out, fail) :- during_data(never, _).
test(status_at_end, S == succeeded) :-
    once(episode(dur, during_exp, episode(1, _, _, _, _, Data))),
    memberchk(data(end, helper_status, S), Data).
test(series_functions, Pairs == [mean-2, max-4, min-0, n-3, first-0, last-4, span-2.0, samples-4]) :-
    once(episode(dur, during_exp, episode(1, _, _, _, _, Data))),
    abstract_data(during_stats_exp, Data, Out),
    maplist([data(_, V, X), V-X]>>true, Out, Pairs).
test(path_length_and_turn, L-T == 9.0-3.0) :-
    once(episode(dur, path_exp, episode(3, _, _, _, _, Data))),
    abstract_data(path_stats_exp, Data, [data(end, length, L), data(end, turned, T)]).

:- end_tests(during).

handling_log([ -(fluent, 0.0, person_in_path, false),
               -(fluent, 0.0, speed, 1.0),
               -(fluent, 0.0, robot_pose, pose(0, 0, 0)),
               -(task_begin, 1.0, 1, none, routine, go2pose, [goal=pose(1, 0, 0)]),
               -(fluent, 2.0, person_in_path, true),
               -(fluent, 2.5, person_in_path, false),
               -(task_end, 3.0, 1, succeeded),
               -(task_begin, 4.0, 2, none, routine, go2pose, [goal=pose(2, 0, 0)]),
               -(task_begin, 4.5, 3, 2, routine, step, []),
               -(task_end, 5.0, 3, succeeded),
               -(task_end, 6.0, 2, -(failed, navigation_failure, "blocked")),
               -(task_begin, 7.0, 4, none, routine, go2pose, [goal=pose(3, 0, 0)]),
               -(task_end, 8.0, 4, -(failed, navigation_failure, "blocked")),
               -(task_begin, 9.0, 5, none, routine, go2pose, [goal=pose(4, 0, 0)]),
               -(task_end, 10.0, 5, aborted),
               -(task_begin, 11.0, 6, none, routine, go2pose, [goal=pose(5, 0, 0)]),
               -(fluent, 11.5, speed, 0.05),
               -(fluent, 11.8, speed, 1.0),
               -(task_end, 12.0, 6, succeeded),
               -(task_begin, 13.0, 7, none, routine, go2pose, [goal=pose(6, 0, 0)]),
               -(task_end, 14.0, 7, succeeded),
               -(fluent, 14.5, person_in_path, true),
               -(task_begin, 15.0, 8, none, routine, go2pose, [goal=pose(7, 0, 0)]),
               -(task_begin, 15.2, 9, 8, routine, step, []),
               -(task_end, 15.4, 9, -(failed, slipped, "x")),
               -(task_end, 16.0, 8, succeeded),
               -(fluent, 17.0, person_in_path, false)
             ]).

:- begin_tests(failure_handling, [setup(ingest(fh, handling_log)), cleanup(clear_run(fh))]).

reaction(Id, R, Why) :- episode_reaction(fh, handling_exp, Id, R, Why).

test(uninteresting_during, R-Why == discard-uninteresting(person, fluent(person_in_path) == true)) :-
    reaction(1, R, Why).
test(uninteresting_at_begin, R == discard) :-       % person since 14.5, before the begin
    reaction(8, R, _).
test(uninteresting_after_end_is_not, R-Why == keep-none) :-
    reaction(7, R, Why).
test(conditional_on_recorded_data, Why == rule((event(fail), recorded(var(t, step, end))))) :-
    reaction(2, keep(_), Why).
test(edits, Data == [ data(begin, t, 4.0), data(begin, goal, pose(2, 0, 0)),
                      data(end, t, 6.0), data(end, outcome, failed), data(end, duration, 2.0),
                      sub(step, 3, 4.5, 5.0, succeeded, [data(end, t, 5.0), data(end, outcome, succeeded)]) ]) :-
    episode(fh, handling_exp, episode(2, _, _, _, keep, Data)).
test(fail_without_data, R-Why == discard-rule(event(fail))) :-
    reaction(4, R, Why).
test(abort, R-Why == discard-rule(event(abort))) :-
    reaction(5, R, Why).
test(rule_on_uninteresting_condition, Why-Slow == rule(uninteresting(slow))-1) :-
    reaction(6, keep([add(slow = 1)]), Why),
    episode(fh, handling_exp, episode(6, _, _, _, keep, Data)),
    memberchk(data(end, slow, Slow), Data).
test(every_episode_has_a_reason, N == 7) :-
    aggregate_all(count, reaction(_, _, _), N).
test(sub_automaton_events, Rs == [1-keep([add(steps = 0)]), 2-keep, 4-keep([add(steps = 0)]),
                                  5-keep([add(steps = 0)]), 6-keep([add(steps = 0)]),
                                  7-keep([add(steps = 0)]), 8-discard]) :-
    findall(Id-R, episode_reaction(fh, step_events_exp, Id, R, _), Rs).

:- end_tests(failure_handling).

% prepare_pasta (1) > go2pose (2), grip (3), go2pose (4), drop (5).
pasta_log([ -(fluent, 0.0, robot_pose, pose(0, 0, 0)),
            -(task_begin, 0.0, 1, none, tag, prepare_pasta, []),
            -(task_begin, 0.0, 2, 1, routine, go2pose, [goal=pose(3, 4, 0)]),
            -(fluent, 1.0, robot_pose, pose(3, 4, 0)),
            -(task_end, 1.0, 2, succeeded),
            -(task_begin, 1.0, 3, 1, routine, grip, [entity=pot, arm=right]),
            -(task_end, 2.0, 3, succeeded),
            -(task_begin, 2.0, 4, 1, routine, go2pose, [goal=pose(3, 0, 0)]),
            -(fluent, 3.0, robot_pose, pose(3, 0, 0)),
            -(task_end, 5.0, 4, -(failed, navigation_failure, "late")),
            -(task_begin, 5.0, 5, 1, routine, drop, [entity=pot, arm=right]),
            -(task_end, 5.5, 5, succeeded),
            -(task_end, 6.0, 1, succeeded)
          ]).

:- begin_tests(pasta, [setup(ingest(pasta, pasta_log)), cleanup(clear_run(pasta))]).

pasta_data(Data) :- once(episode(pasta, pasta_exp, episode(1, _, _, _, keep, Data))).

test(sub_plans, Subs == [navigation-2, gripping-3, navigation-4, putting_down-5]) :-
    pasta_data(Data),
    findall(N-Id, member(sub(N, Id, _, _, _, _), Data), Subs).
test(plan_statistics, Pairs == [ start_x-0, start_y-0, total_time-6.0, navigations-2, grips-1,
                                 put_downs-1, failed_subplans-1, distance_driven-9.0,
                                 turned-0.0 ]) :-
    pasta_data(Data),
    abstract_data(pasta_plan_statistics_exp, Data, Out),
    maplist([data(_, V, X), V-X]>>true, Out, Pairs).
test(subplan_durations, Pairs == [ mean_navigation_time-2.0, max_navigation_time-3.0,
                                   mean_navigation_distance-4.5, mean_grip_time-1.0,
                                   mean_put_down_time-0.5 ]) :-
    pasta_data(Data),
    abstract_data(pasta_subplan_durations_exp, Data, Out),
    maplist([data(_, V, X), V-X]>>true, Out, Pairs).
test(two_abstract_experiences, Names == [pasta_plan_statistics_exp, pasta_subplan_durations_exp]) :-
    abstract_experiences_of(pasta_exp, Names).

:- end_tests(pasta).

