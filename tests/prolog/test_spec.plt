% Tests of prolog/spec.pl. Run with
%   .deps/bin/swipl --on-error=status --on-warning=status -g run_tests -t halt tests/prolog/test_spec.plt

:- use_module('../../prolog/spec').
:- use_module('../../prolog/abstraction').

:- prolog_load_context(directory, Dir),
   asserta(test_dir(Dir)).

path(Relative, File) :-
    test_dir(Dir),
    directory_file_path(Dir, Relative, File0),
    absolute_file_name(File0, File).

load(Relative, Result) :-
    path(Relative, File),
    load_spec_file(File, Result).

% lines(+Errors, -Lines): the line of each error, checking each names the file it is in.
lines(Errors, Lines) :-
    maplist([error(F, L, M), L]>>( assertion(atom(F)), assertion(string(M)) ), Errors, Lines).

message_on(Line, Errors, M) :-
    once(member(error(_, Line, M), Errors)).

says(M, Text) :- sub_string(M, _, _, _, Text).

:- begin_tests(loading, [setup(load('../../specs/navigation_time.pl', _))]).

test(names, R == ok([navigation_time_exp, navigation_time_abstract_exp, go2pose_time_model])) :-
    load('../../specs/navigation_time.pl', R).
test(reload_is_idempotent, Names == [navigation_time_exp, navigation_time_abstract_exp,
                                     go2pose_time_model]) :-
    load('../../specs/navigation_time.pl', _),
    spec_names(Names).
test(raw_info, I == raw(routine_execution(go2pose))) :-
    experience_info(navigation_time_exp, I).
test(abstract_info, I == abstract(navigation_time_exp, database_experience,
                                  [database('navigation.sqlite')],
                                  [dist, start_phi, end_phi], [navigation_time])) :-
    experience_info(navigation_time_abstract_exp, I).
test(problem_info, I == problem(navigation_time_abstract_exp, [dist, start_phi, end_phi],
                                [navigation_time], regression_tree, [min_samples_leaf(3)],
                                weka_experience,
                                [attribute_types([dist-numeric, start_phi-numeric,
                                                  end_phi-numeric, navigation_time-numeric])])) :-
    learning_problem_info(go2pose_time_model, I).
test(abstract_experiences_of, Ns == [navigation_time_abstract_exp]) :-
    abstract_experiences_of(navigation_time_exp, Ns).
test(no_abstract_experiences, Ns == []) :-
    abstract_experiences_of(navigation_time_abstract_exp, Ns).
test(raw_def, [Anchor, Begin, End, Rules] ==
              [ routine_execution(go2pose),
                [timestep = time, start_pose = fluent(robot_pose), goal_pose = local(this, goal)],
                [timestep = time],
                [(event(abort) ; event(fail)) -> discard] ]) :-
    raw_experience_def(navigation_time_exp, Anchor, Begin, End, Rules).
test(input_conversion, Raw-Set == navigation_time_exp-[goal_pose-goal]) :-
    problem_input(go2pose_time_model, Raw, Set).
test(source_file) :-
    path('../../specs/navigation_time.pl', F),
    spec_file(go2pose_time_model, F).
test(unknown_experience, error(existence_error(experience, nope))) :-
    experience_info(nope, _).
test(problem_is_no_experience, error(existence_error(experience, go2pose_time_model))) :-
    experience_info(go2pose_time_model, _).
test(unknown_problem, error(existence_error(learning_problem, nope))) :-
    learning_problem_info(nope, _).

:- end_tests(loading).

:- begin_tests(added_data).

%   A reaction's add/replace edits are end data of the raw experience: an abstraction may
%   read them, and an episode without them leaves that output out.
test(an_abstraction_reads_what_a_reaction_adds, Rows == [[data(end, failed, 1), data(end, t, 0)],
                                                         [data(end, t, 2)]]) :-
    load('fixtures/added_data.pl', ok(_)),
    maplist(added_row,
            [ [data(begin, t, 0), data(end, t, 0), data(end, failed, 1)],
              [data(begin, t, 0), data(end, t, 2)] ],
            Rows).

added_row(Data, Row) :- roll_abstraction:abstract_data(added_grip_row, Data, Row).

:- end_tests(added_data).

:- begin_tests(errors).

test(syntax_error, Lines == [8]) :-
    load('fixtures/syntax_error.pl', errors(Errors)),
    lines(Errors, Lines),
    message_on(8, Errors, M),
    assertion(says(M, "syntax error")),
    assertion(says(M, "comma")).
test(nothing_stored_on_error, fail) :-
    load('fixtures/syntax_error.pl', errors(_)),
    spec_file(before_exp, _).
test(unknown_anchor, Lines == [4, 10]) :-
    load('fixtures/unknown_anchor.pl', errors(Errors)),
    lines(Errors, Lines),
    message_on(4, Errors, M),
    assertion(says(M, "unknown anchor routine_exec(go2pose)")),
    assertion(says(M, "write rpl(routine_execution(Name)), rpl(goal_achievement(Goal)) or rpl(tagged(Tag))")),
    message_on(10, Errors, M2),
    assertion(says(M2, "goal(object_in_hand)")).
test(undefined_variable, Lines == [12, 13]) :-
    load('fixtures/undefined_variable.pl', errors(Errors)),
    lines(Errors, Lines),
    message_on(12, Errors, M),
    assertion(says(M, "undefined variable p3")),
    assertion(says(M, "var(p3, begin)")),
    message_on(13, Errors, M2),
    assertion(says(M2, "before it is bound")),
    assertion(says(M2, "move the binding of offset before phi")).
test(many_errors, Lines == [5, 6, 7, 9, 13, 19, 20, 21, 23]) :-
    load('fixtures/many_errors.pl', errors(Errors)),
    lines(Errors, Lines),
    forall(member(Line-Text,
                  [ 5-"unknown data source fluent_value(robot_pose)",
                    6-"move outcome = status into end",
                    7-"unknown reaction ignore: write discard or keep",
                    9-"Options_exp is a Prolog variable",
                    13-"unknown parent experience no_such_exp",
                    19-"does not record t at end",
                    20-"unknown function norm/1",
                    21-"write experience_class(ClassName, [Option, ...])",
                    23-"unknown spec term experience/1" ]),
           ( message_on(Line, Errors, M), assertion(says(M, Text)) )).
test(missing_file, R = errors([error(_, 0, _)])) :-
    load_spec_file('no/such/file.pl', R).
test(expression_mistakes, Lines == [10, 11, 12, 13, 14, 15, 16]) :-
    load('fixtures/expression_errors.pl', errors(Errors)),
    lines(Errors, Lines),
    forall(member(Line-Text,
                  [ 10-"euclid_distance/1 in the definition of a has the wrong number of arguments: write euclid_distance(Pose1, Pose2)",
                    11-"nth(0, ...) needs a position 1, 2, ...",
                    12-"nth(2,grip_time): write nth(N, SubAutomaton, Expression) or nth(N, var(Var, SubAutomaton, Phase))",
                    13-"write if(Condition, Then, Else)",
                    14-"unknown condition var(t,begin)>>1: compare with ==, \\==, <, =<, >, >=, =:= or =\\=",
                    15-"write series_mean(Series)",
                    16-"unknown function euclid_distanc/2 in the definition of g (did you mean euclid_distance/2?)" ]),
           ( message_on(Line, Errors, M), assertion(says(M, Text)) )),
    message_on(16, Errors, M16),     % what a spec cannot do is not what it is told to write
    assertion(\+ says(M16, "declare ")),
    assertion(says(M16, "in Python with the decorator roll_learn.functions.abstraction_function")).
test(unclosed_quote, Lines == [1]) :-
    load('fixtures/unclosed_quote.pl', errors(Errors)),
    lines(Errors, Lines),
    message_on(1, Errors, M),
    assertion(says(M, "syntax error (end_of_file_in_quoted): close the quote")).

%   The reader says where the term begins; the message says where the quote left open is,
%   past a quote in a comment, a character code, a doubled quote and an escaped one.
test(unclosed_quote_lines_below_the_start_of_its_term, Lines == [5]) :-
    load('fixtures/unclosed_quote_below.pl', errors(Errors)),
    lines(Errors, Lines).

%   A file of which not one clause reads is no spec, unless its text names a spec term: a
%   spec whose one term has a syntax error is a spec with a mistake.
test(notes_are_no_spec, Line == 1) :-
    path('fixtures/notes.md', File),
    no_clause_reads(File, Line, syntax_error(_)).
test(a_spec_whose_one_term_is_broken_is_a_spec, fail) :-
    path('fixtures/unclosed_quote_below.pl', File),
    no_clause_reads(File, _, _).

:- end_tests(errors).

% A mistake is a message term roll_spec(Mistake), its text written once in messages.pl.
:- begin_tests(messages).

:- use_module('../../prolog/messages').

test(text_of_a_mistake, S == "unknown anchor routine_exec(go): write rpl(routine_execution(Name)), rpl(goal_achievement(Goal)) or rpl(tagged(Tag)), or navigate from one with child(Anchor, Name), subtask(Anchor, N), descendant(Anchor, Name) or parent(Anchor)") :-
    message_text(roll_spec(unknown_anchor(routine_exec(go))), S).
test(variants_by_argument, [S1, S2] == ["unknown sub-automaton k: the automaton has no sub-automata, add subautomaton(k, Anchor, [...]) to it",
                                        "unknown sub-automaton k: write one of [a,b], or a path such as [Parent, Name]"]) :-
    message_text(roll_spec(unknown_sub_automaton(k, [])), S1),
    message_text(roll_spec(unknown_sub_automaton(k, [a, b])), S2).
test(library_errors, S == "Type error: `pose' expected, found `here' (an atom)") :-
    catch(type_error(pose, here), E, true),
    message_text(E, S).
:- end_tests(messages).

:- begin_tests(reloading, [cleanup(cleanup_tmp)]).

:- dynamic tmp/1.

write_tmp(Text, File) :-
    (   tmp(File) -> true ; tmp_file_stream(text, File, S0), close(S0), assertz(tmp(File)) ),
    setup_call_cleanup(open(File, write, S), write(S, Text), close(S)).

cleanup_tmp :-
    forall(retract(tmp(F)), ( unload_spec_file(F), delete_file(F) )).

test(reload_replaces, Names-Exps == [b_exp, b_abstract_exp]-[b_abstract_exp]) :-
    write_tmp("raw_experience(a_exp, anonymous_automaton([rpl(tagged(a))]), []).\n\c
               abstract_experience(a_abstract_exp, parent_experience(a_exp),\n\c
                   anonymous_automaton([begin([x = 1])]), [experience_class(c, [])]).\n", File),
    load_spec_file(File, ok([a_exp, a_abstract_exp])),
    write_tmp("raw_experience(b_exp, anonymous_automaton([rpl(tagged(b))]), []).\n\c
               abstract_experience(b_abstract_exp, parent_experience(b_exp),\n\c
                   anonymous_automaton([begin([x = 1])]), [experience_class(c, [])]).\n", File),
    load_spec_file(File, ok(Names)),
    findall(N, ( member(N, [a_exp, a_abstract_exp, b_exp, b_abstract_exp]), spec_file(N, File) ),
            All),
    assertion(All == [b_exp, b_abstract_exp]),
    abstract_experiences_of(b_exp, Exps).
test(failed_reload_keeps_old, Names == [b_exp, b_abstract_exp]) :-
    tmp(File),
    write_tmp("raw_experience(c_exp, anonymous_automaton([rpl(tagged(c))]), [oops]).\n", File),
    load_spec_file(File, errors([error(_, 1, _)])),
    findall(N, spec_file(N, File), Names).
test(parent_from_another_file, R == ok([other_abstract_exp])) :-
    load('fixtures/good_a.pl', ok([a_exp])),
    write_tmp("abstract_experience(other_abstract_exp, parent_experience(a_exp),\n\c
                   anonymous_automaton([begin([t = var(t, begin)])]), [experience_class(c, [])]).\n",
              File),
    load_spec_file(File, R),
    path('fixtures/good_a.pl', A),
    unload_spec_file(A).
test(defined_in_another_file, true(says(M, "already defined in"))) :-
    load('fixtures/good_a.pl', ok(_)),
    tmp(File),
    write_tmp("raw_experience(a_exp, anonymous_automaton([rpl(tagged(a))]), []).\n", File),
    load_spec_file(File, errors([error(_, 1, M)])),
    path('fixtures/good_a.pl', A),
    unload_spec_file(A).

:- end_tests(reloading).

:- begin_tests(problem_classes).

test(class_mistakes, Lines == [8, 13, 14, 20, 20, 21, 22]) :-
    load('fixtures/problem_class_errors.pl', errors(Errors)),
    lines(Errors, Lines),
    forall(member(Line-Text,
                  [ 8-"the alternatives of decision(pick_up,arm,left) are left: write a list of at least two",
                    13-"a decision gives one answer, but the output conversion names [vx,vy]: write output_conversion(Var)",
                    14-"guess(pick_up) is no learning problem class: write one of model(Routine, Kind), decision(Routine, Parameter, [Alternative, ...]), parameterisation(Routine), control(Routine)",
                    21-"least(model(pick_up,time)) is not how to choose: write minimise(model(Routine, Kind)) or maximise(model(Routine, Kind))",
                    22-"function(model(pick_up,time)) is not a decision: write decision_function(function(decision(" ]),
           ( message_on(Line, Errors, M), assertion(says(M, Text)) )),
    findall(M, member(error(_, 20, M), Errors), [M1, M2]),
    assertion(says(M1, "vz in the output speed is not an end variable of the learning problem: write one of [vx,vy]")),
    assertion(says(M2, "var(vy,end) in the output heading: the output conversion computes from the model's outputs, write their names")).

test(ids_and_signatures, [Ids, Sigs, Rule] ==
        [ [pc2_exp, pc2_abstract_exp, pick_up_hand_decision, approach_parameterisation, pick_up_arm_decision],
          [decision(pick_up, hand, [left, right]), parameterisation(approach)],
          rule(decision(pick_up, arm, [left, right]), minimise, model(pick_up, time)) ]) :-
    path('fixtures/problem_classes.pl', File),
    load_spec_file(File, ok(Ids)),
    findall(S, ( member(Id, Ids), learning_problem_class(Id, S) ), Sigs),
    decision_rule(pick_up_arm_decision, Rule).

test(several_outputs, [Info, Results] ==
        [ problem(pc2_abstract_exp, [b], [vx, vy], regression_tree, [], memory_experience, []),
          [vx-vx, vy-vy] ]) :-
    learning_problem_info(approach_parameterisation, Info),
    learning_problem_results(approach_parameterisation, Results).

test(user_class) :-
    add_problem_class(timeout, 2),
    problem_class(timeout, 2),
    catch(add_problem_class(model, 2), error(permission_error(redefine, problem_class, model), _), true).

:- end_tests(problem_classes).
