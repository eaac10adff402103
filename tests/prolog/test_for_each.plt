% Tests of abstract experiences with a row for each run of a sub-automaton,
% parent_experience(Raw, for_each(Sub)): the spec checks (prolog/spec.pl), the rows
% (abstraction.pl) and what Python receives (bridge.pl). Run with
%   ../../.venv/bin/swipl --on-warning=status -g run_tests -t halt test_for_each.plt

:- use_module('../../prolog/events').
:- use_module('../../prolog/automata').
:- use_module('../../prolog/abstraction').
:- use_module('../../prolog/spec').
:- use_module('../../prolog/bridge').

:- prolog_load_context(directory, Dir),
   asserta(test_dir(Dir)).

load(Relative, Result) :-
    test_dir(Dir),
    directory_file_path(Dir, Relative, File),
    load_spec_file(File, Result).

:- load('../../specs/arm_choice.pl', ok(_)).
:- load('fixtures/grasp_duration.pl', ok(_)).

close_to(X, Y) :- abs(X - Y) < 1.0e-9.

% entity_at_place (1) > pick_up (2) > grip (3 slips, 4 holds); put_down (5) > drop (6).
% entity_at_place (7) > pick_up (8) > grip (9, no object_pose); put_down (10) > drop (11).
grip_log([ -(fluent, 0.0, robot_pose, pose(0, 0, 0)),
           -(fluent, 0.0, arm_joints, [0, 0]),
           -(task_begin, 0.0, 1, none, goal, entity_at_place,
             [robot=r1, entity=cup, source=table, destination=shelf, arm=left]),
           -(task_begin, 1.0, 2, 1, routine, pick_up, [robot=r1, entity=cup, arm=left]),
           -(task_begin, 1.5, 3, 2, routine, grip, [robot=r1, entity=cup, arm=left]),
           -(local, 1.5, 3, object_pose, -("pose", 1, 1, 0)),
           -(task_end, 2.5, 3, -(failed, grip_failure, "slipped")),
           -(fluent, 3.0, robot_pose, pose(0.5, 0, 0)),
           -(task_begin, 3.0, 4, 2, routine, grip, [robot=r1, entity=cup, arm=left]),
           -(local, 3.2, 4, object_pose, -("pose", 1, 1.2, 0)),
           -(task_end, 4.0, 4, succeeded),
           -(task_end, 4.5, 2, succeeded),
           -(task_begin, 5.0, 5, 1, routine, put_down, [robot=r1, entity=cup, arm=left]),
           -(task_begin, 5.5, 6, 5, routine, drop, [robot=r1, entity=cup, arm=left]),
           -(task_end, 6.5, 6, succeeded),
           -(task_end, 7.0, 5, succeeded),
           -(task_end, 7.5, 1, succeeded),
           -(task_begin, 8.0, 7, none, goal, entity_at_place,
             [robot=r1, entity=plate, source=shelf, destination=table, arm=right]),
           -(task_begin, 8.5, 8, 7, routine, pick_up, [robot=r1, entity=plate, arm=right]),
           -(task_begin, 9.0, 9, 8, routine, grip, [robot=r1, entity=plate, arm=right]),
           -(task_end, 10.5, 9, succeeded),
           -(task_end, 11.0, 8, succeeded),
           -(task_begin, 11.5, 10, 7, routine, put_down, [robot=r1, entity=plate, arm=right]),
           -(task_begin, 11.6, 11, 10, routine, drop, [robot=r1, entity=plate, arm=right]),
           -(task_end, 11.8, 11, succeeded),
           -(task_end, 12.0, 10, succeeded),
           -(task_end, 12.5, 7, succeeded)
         ]).

ingest_grips :-
    clear_run(grips),
    grip_log(Events),
    ingest_batch(grips, Events),
    log_complete(grips).

derived_rows(Derived, Name, Rows) :-
    memberchk(-(Name, Rows, _), Derived).

:- begin_tests(for_each_rows, [setup(ingest_grips), cleanup(clear_run(grips))]).

test(unit_of_each_experience, Units == [for_each([pick_up, grip]), episode, for_each([pick_up]),
                                        episode]) :-
    maplist(derived_unit, [grasp_duration_exp, grasp_duration_ms_exp, pick_up_grips_exp,
                           arm_choice_abstract_exp], Units).
test(runs_in_begin_order, Ids == [3, 4]) :-
    once(episode(grips, arm_choice_exp, episode(1, _, _, _, _, Data))),
    for_each_runs(grasp_duration_exp, Data, Runs),
    findall(Id, member(run(sub(grip, Id, _, _, _, _), _), Runs), Ids).
test(one_row_per_grip, Keys == [3-(1.5-2.5)-[3], 4-(3.0-4.0)-[4], 9-(9.0-10.5)-[9]]) :-
    py_new_experiences(grips, arm_choice_exp, Derived, 2-0),
    derived_rows(Derived, grasp_duration_exp, Rows),
    findall(Id-(B-E)-Tasks, member(-(Id, B, E, _, _, Tasks), Rows), Keys).
test(values_of_each_grip) :-
    ingest_grips,
    py_new_experiences(grips, arm_choice_exp, Derived, _),
    derived_rows(Derived, grasp_duration_exp, [R3, R4, R9]),
    R3 = -(3, _, _, B3, E3, _),
    B3 = [object_distance-D3|Rest3],
    assertion(Rest3 == [arm-left, entity-cup, since_pick_up-0.5]),
    assertion(close_to(D3, sqrt(2))),
    assertion(E3 == [grasp_duration-1.0, grips_here-1]),
    R4 = -(4, _, _, B4, E4, _),
    B4 = [object_distance-D4|Rest4],
    assertion(Rest4 == [arm-left, entity-cup, since_pick_up-2.0]),
    assertion(close_to(D4, 1.3)),
    assertion(E4 == [grasp_duration-1.0, grips_here-1]),
    R9 = -(9, _, _, B9, E9, _),         % no object_pose: its distance is left out
    assertion(B9 == [arm-right, entity-plate, since_pick_up-0.5]),
    assertion(E9 == [grasp_duration-1.5, grips_here-1]).
test(later_stage_derives_from_grip_rows, Rows == [3-[grasp_ms-1000.0], 4-[grasp_ms-1000.0],
                                                  9-[grasp_ms-1500.0]]) :-
    ingest_grips,
    py_new_experiences(grips, arm_choice_exp, Derived, _),
    derived_rows(Derived, grasp_duration_ms_exp, Rows0),
    findall(Id-End, member(-(Id, _, _, _, End, _), Rows0), Rows).
test(row_per_pick_up_aggregates_its_grips, Rows == [2-(1.0-4.5)-[2, 3, 4]-[grips-2, last_grip-4.0, goal_time-7.5],
                                                   8-(8.5-11.0)-[8, 9]-[grips-1, last_grip-10.5, goal_time-4.5]]) :-
    ingest_grips,
    py_new_experiences(grips, arm_choice_exp, Derived, _),
    derived_rows(Derived, pick_up_grips_exp, Rows0),
    findall(Id-(B-E)-T-End, member(-(Id, B, E, _, End, T), Rows0), Rows).
test(episode_rows_unchanged, Ids == [1, 7]) :-
    ingest_grips,
    py_new_experiences(grips, arm_choice_exp, Derived, _),
    derived_rows(Derived, arm_choice_abstract_exp, Rows),
    findall(Id, member(-(Id, _, _, _, _, _), Rows), Ids).
test(failure_names_the_grip, Ids-Rows == [3, 4, 9]-[]) :-
    ingest_grips,
    py_new_experiences(grips, arm_choice_exp, Derived, _),
    memberchk(-(grip_arm_sum_exp, Rows, Failures), Derived),
    findall(Id, member(Id-_, Failures), Ids).
test(focus_of_one_run, Data == [data(end, grasp_duration, 1.0), data(end, grips_here, 1)]) :-
    Episode = [ data(begin, entity, cup),
                sub(pick_up, 2, 1.0, 4.0, succeeded,
                    [ data(begin, timestep, 1.0),
                      sub(grip, 3, 1.5, 2.5, succeeded, [data(begin, timestep, 1.5), data(end, timestep, 2.5)]),
                      sub(grip, 4, 3.0, 4.0, succeeded, [data(begin, timestep, 3.0), data(end, timestep, 4.0)]) ]) ],
    for_each_runs(grasp_duration_exp, Episode, [_, run(_, Focus)]),
    abstract_data(grasp_duration_exp, Episode, Focus, Out),
    findall(data(end, V, X), member(data(end, V, X), Out), Data).
test(episode_experience_has_no_runs, error(domain_error(for_each_experience, arm_choice_abstract_exp))) :-
    for_each_runs(arm_choice_abstract_exp, [], _).

:- end_tests(for_each_rows).

:- begin_tests(for_each_spec_errors).

expected(2, ["unknown sub-automaton grap", "one of [drop,grip,pick_up,put_down]"]).
expected(4, ["for_each(grip)", "arm_choice_abstract_exp is abstract",
             "parent_experience(arm_choice_exp, for_each(grip))"]).
expected(6, ["each(grip)", "write for_each(Sub)", "parent_experience(arm_choice_exp) for a row per episode"]).
expected(9, ["a learning problem learns from the stored rows", "abstract_experience(Name, parent_experience(arm_choice_exp, for_each(grip)), ...)"]).
expected(14, ["unknown sub-automaton [put_down,grip]"]).

test(every_mistake_with_line_and_hint) :-
    load('fixtures/for_each_errors.pl', errors(Errors)),
    findall(L, member(error(_, L, _), Errors), Lines),
    findall(L, expected(L, _), Expected),
    assertion(Lines == Expected),
    forall(expected(Line, Texts),
           ( once(member(error(_, Line, M), Errors)),
             forall(member(T, Texts), assertion(sub_string(M, _, _, _, T))) )).

:- end_tests(for_each_spec_errors).
