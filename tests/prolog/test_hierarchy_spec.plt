% Tests of spec checks for hierarchical automata, during data, abstraction over
% sub-automata and failure handling (prolog/spec.pl). Run with
%   .deps/bin/swipl --on-error=status --on-warning=status -g run_tests -t halt tests/prolog/test_hierarchy_spec.plt

:- use_module('../../prolog/spec').

:- prolog_load_context(directory, Dir),
   asserta(test_dir(Dir)).

load(Relative, Result) :-
    test_dir(Dir),
    directory_file_path(Dir, Relative, File),
    load_spec_file(File, Result).

message_on(Line, Errors, M) :-
    once(member(error(_, Line, M), Errors)).

says(M, Text) :- sub_string(M, _, _, _, Text).

:- begin_tests(hierarchy_spec_errors).

expected(5, ["time is the stamp of every point of a series", "on_change(fluent(Name))"]).
expected(6, ["arguments do not change", "in begin([...])"]).
expected(7, ["foo(bar) is not a fluent or a local variable"]).
expected(8, ["every(0, ...) is not a positive number", "every(0.5, fluent(robot_pose))"]).
expected(10, ["remove rpl(...)", "subautomaton(Name, Anchor, [Item, ...])"]).
expected(15, ["two sub-automata of one automaton are named e", "e_2"]).
expected(16, ["order([b,x]) names [x]", "some of [b,e]"]).
expected(18, ["speed>1 is no condition over fluents", "fluent(person_in_path) == true"]).
expected(19, ["add(x) is no edit", "add(Var = Expression), delete(Var) or replace(Var = Expression)"]).
expected(20, ["delete(nope) names no recorded variable", "records nothing at its root"]).
expected(21, ["uninteresting(nobody) names no condition", "add uninteresting(nobody, Condition)"]).
expected(22, ["unknown sub-automaton zz", "one of [b,c,e]"]).
expected(26, ["a and b are defined in terms of each other", "cyclic"]).
expected(28, ["s is defined in terms of itself", "cyclic"]).
expected(30, ["unknown sub-automaton gripp", "one of [b,c,e]"]).
expected(31, ["c names several sub-automata", "[b,c]"]).
expected(32, ["b records nothing at during", "record t in its during([...])"]).
expected(33, ["unknown sub-automaton nosuch"]).
expected(34, ["unknown phase weird"]).
expected(39, ["var(x, b, begin) addresses a sub-automaton", "abstract", "write var(x, begin)"]).
expected(40, ["var(x, during)", "records nothing during"]).

test(every_mistake_with_line_and_hint) :-
    load('fixtures/hierarchy_errors.pl', errors(Errors)),
    findall(L, member(error(_, L, _), Errors), Lines),
    findall(L, expected(L, _), Expected),
    assertion(Lines == Expected),
    forall(expected(Line, Texts),
           ( message_on(Line, Errors, M),
             forall(member(T, Texts), assertion(says(M, T))) )).
test(nothing_stored, fail) :-
    load('fixtures/hierarchy_errors.pl', errors(_)),
    spec_file(h_exp, _).

:- end_tests(hierarchy_spec_errors).

:- begin_tests(hierarchy_spec_defs, [setup(load('../../specs/arm_choice.pl', ok(_)))]).

test(arm_choice_names, R == ok([arm_choice_exp, arm_choice_abstract_exp])) :-
    load('../../specs/arm_choice.pl', R).
test(pasta_names, R == ok([pasta_exp, pasta_plan_statistics_exp, pasta_subplan_durations_exp, pasta_plan_pace_exp])) :-
    load('../../specs/pasta.pl', R).
test(tree, Names == [pick_up-[grip], put_down-[drop]]) :-
    raw_automaton_def(arm_choice_exp, node(arm_choice_exp, goal_achievement(entity_at_place), _, _,
                                           [joints = on_change(fluent(arm_joints))], Subs,
                                           [pick_up, put_down]), _),
    findall(N-SubNames, ( member(node(N, _, _, _, _, S, _), Subs),
                          findall(SN, member(node(SN, _, _, _, _, _, _), S), SubNames) ), Names).
test(flat_view_of_the_root, Anchor-Rules == goal_achievement(entity_at_place)-
                                            [ (event(abort) ; event(fail)) -> discard,
                                              \+ ran(grip) -> discard ]) :-
    raw_experience_def(arm_choice_exp, Anchor, _, _, Rules).
test(paths, Ps == [[pick_up, grip], [pick_up, grip], [put_down]]) :-
    maplist([S, P]>>sub_automaton_path(arm_choice_exp, S, P), [grip, [pick_up, grip], put_down], Ps).
test(unknown_path, fail) :-
    sub_automaton_path(arm_choice_exp, [put_down, grip], _).
test(raw_info, I == raw(goal_achievement(entity_at_place))) :-
    experience_info(arm_choice_exp, I).
test(bare_during_source_is_on_change, S == on_change(fluent(pos))) :-
    load('fixtures/hierarchy_specs.pl', ok(_)),
    raw_automaton_def(during_exp, node(_, _, _, _, During, _, _), _),
    memberchk(bare = S, During).

:- end_tests(hierarchy_spec_defs).
