% Tests of prolog/events.pl. Run with
%   .deps/bin/swipl --on-error=status --on-warning=status -g run_tests -t halt tests/prolog/test_events.plt

:- use_module('../../prolog/events').

% Events as janus-swi delivers the tuples of docs/design.md.
log([ -("task_begin", 0.0, 1, @(none), "plan", "set_table", []),
      -("fluent", 0.0, "robot_pose", -("pose", 0, 0, 0)),
      -("task_begin", 0.5, 2, 1, "routine", "go2pose",
        ["goal"-(-("pose", 3, 4, 1.5)), "speed"-0.5, "flags"-["fast", @(true)],
         "mode"-(-("slow"))]),
      -("fluent", 1.0, "robot_pose", -("pose", 1, 0, 0)),
      -("fluent", 1.0, "door_open", @(false)),
      -("local", 1.5, 2, "goal", -("pose", 5, 5, 0)),
      -("local", 1.5, 2, "path", [-("point", 1, 2), -("point", 3, 4)]),
      -("fluent", 2.0, "holding", @(none)),
      -("fluent", 2.0, "target", "cup"-3),
      -("task_end", 3.0, 2, -("failed", "navigation_failure", "blocked by a chair")),
      -("task_end", 4.0, 1, "aborted")
    ]).

:- begin_tests(ingestion, [setup((clear_run(r), log(L), ingest_batch(r, L))),
                           cleanup(clear_run(r))]).

test(task_facts, Tasks == [task(r, 1, none, plan, set_table, []),
                           task(r, 2, 1, routine, go2pose,
                                [goal=pose(3, 4, 1.5), speed=0.5, flags=[fast, true],
                                 mode=slow])]) :-
    findall(task(R, I, P, K, N, A), task(R, I, P, K, N, A), Tasks).
test(begin_end, Ends == [2-3.0-failed(navigation_failure, "blocked by a chair"),
                         1-4.0-aborted]) :-
    task_begin(r, 2, 0.5),
    findall(I-T-O, task_end(r, I, T, O), Ends).
test(failure_message_stays_string) :-
    task_end(r, 2, _, failed(Class, Message)),
    assertion(atom(Class)), assertion(string(Message)).
test(fluent_values, Vs == [pose(1, 0, 0), false, none, cup(3)]) :-
    maplist([F, V]>>holds_at(r, F, 2.5, V), [robot_pose, door_open, holding, target], Vs).
test(local_list_of_compounds, V == [point(1, 2), point(3, 4)]) :-
    local_at(r, 2, path, 2.0, V).
test(names_are_atoms_inside_the_store, fail) :-   % the bridge turns strings into atoms
    holds_at("r", "robot_pose", 1.0, _).
test(runs, Runs == [r]) :-
    findall(R, run(R), Runs).
test(batches, [G-B == G-1]) :-
    run_batches(r, G, B).
test(ended_in_batch, Ids == [2]) :-          % task 1 ends at the last instant so far
    findall(Id, task_ended_in_batch(r, 1, Id), Ids).

:- end_tests(ingestion).

:- begin_tests(complete_tasks).

%   A batch may end inside an instant: a task counts as ended once the log has passed its
%   end, when every event at its end instant is in.
test(a_task_counts_as_ended_once_the_log_has_passed_its_end, Batches == [[], [1, 2], [3], []]) :-
    clear_run(c),
    ingest_batch(c, [ -("task_begin", 0.0, 1, @(none), "routine", "r", []),
                      -("task_end", 1.0, 1, "succeeded") ]),
    ingest_batch(c, [ -("fluent", 1.0, "f", 1),
                      -("task_begin", 1.0, 2, @(none), "routine", "r", []),
                      -("task_end", 2.0, 2, "succeeded"),
                      -("task_begin", 3.0, 3, @(none), "routine", "r", []),
                      -("task_end", 4.0, 3, "succeeded") ]),
    complete_before(c, 4.5),
    log_complete(c),
    findall(Ids, ( between(1, 4, B), findall(Id, task_ended_in_batch(c, B, Id), Ids) ), Batches),
    clear_run(c).

:- end_tests(complete_tasks).

:- begin_tests(values).

test(string_atom, V == cup) :- event_value("cup", V).
test(constants, Vs == [none, true, false]) :- maplist(event_value, [@(none), @(true), @(false)], Vs).
test(tuple_compound, V == pose(1, 2.5, 0)) :- event_value(-("pose", 1, 2.5, 0), V).
test(atom_functor_tuple, V == pose(1, 2, 3)) :- event_value(-(pose, 1, 2, 3), V).
test(two_tuple, V == f(x)) :- event_value("f"-"x", V).
test(one_tuple, V == stop) :- event_value(-("stop"), V).
test(number_tuple_stays_pair, V == (1-b)) :- event_value(1-"b", V).
test(nested, V == [a, g(h(1), [b])]) :- event_value(["a", -("g", -("h", 1), ["b"])], V).
test(idempotent, V == pose(1, 2, 3)) :- event_value(pose(1, 2, 3), V).
test(json_compound, V == [pose(1, 2, q), stop]) :-
    event_value([py{functor: "pose", args: [1, 2, py{functor: q, args: []}]}, py{functor: stop, args: []}], V).
test(json_not_a_compound, error(type_error(roll_value, _))) :-
    event_value(py{x: 1}, _).
test(unbound, error(instantiation_error)) :- event_value(_, _).
test(bad_event, error(domain_error(roll_event, _))) :-
    ingest_batch(bad, [-("fluent", 0.0, "x", 1), -("telemetry", 1.0)]).
test(bad_event_stores_nothing, fail) :-
    catch(ingest_batch(bad, [-("fluent", 0.0, "x", 1), -("fluent", "t", "x", 2)]), _, true),
    run(bad).
test(py_compound, P == -(pose, 1, 2, 0)) :- py_value(pose(1, 2, 0), P).
test(py_constants, P == [@(true), @(false), @(none), cup]) :- py_value([true, false, none, cup], P).
test(py_pairs_stay, P == [a-(f-1), "msg"]) :- py_value([a-f(1), "msg"], P).
test(py_nested, P == -(failed, navigation_failure, "blocked")) :-
    py_value(failed(navigation_failure, "blocked"), P).

:- end_tests(values).

:- begin_tests(holds_at, [setup(fluent_log), cleanup(clear_run(h))]).

fluent_log :-
    clear_run(h),
    ingest_batch(h, [ -("fluent", 1.0, "f", 1), -("fluent", 2.0, "f", 2),
                      -("fluent", 2.0, "f", 3), -("fluent", 5.0, "f", 4) ]),
    ingest_batch(h, [ -("fluent", 7.5, "f", 5) ]).

test(before_first, fail) :- holds_at(h, f, 0.999, _).
test(at_first, V == 1) :- holds_at(h, f, 1.0, V).
test(between, V == 1) :- holds_at(h, f, 1.5, V).
test(same_time_latest_wins, V == 3) :- holds_at(h, f, 2.0, V).
test(just_before_change, V == 3) :- holds_at(h, f, 4.9999, V).
test(integer_time, V == 4) :- holds_at(h, f, 5, V).
test(across_batches, V == 5) :- holds_at(h, f, 7.5, V).
test(after_last, V == 5) :- holds_at(h, f, 1.0e9, V).
test(unknown_fluent, fail) :- holds_at(h, g, 3.0, _).
test(unknown_run, fail) :- holds_at(nobody, f, 3.0, _).

:- end_tests(holds_at).

:- begin_tests(big_fluent, [setup(pose_log), cleanup(clear_run(big))]).

% The pose every 0.05 s for 2500 s: 50,000 changes in batches of 1,000.
pose_log :-
    clear_run(big),
    forall(between(0, 49, B),
           ( Lo is B * 1000, Hi is Lo + 999,
             findall(-("fluent", T, "robot_pose", -("pose", I, 0, 0)),
                     ( between(Lo, Hi, I), T is I * 0.05 ), Events),
             ingest_batch(big, Events) )).

test(values, Vs == [0, 0, 1, 20, 24680, 49999]) :-
    maplist([T, X]>>holds_at(big, robot_pose, T, pose(X, 0, 0)),
            [0.0, 0.04, 0.05, 1.0, 1234.0, 1.0e6], Vs).
test(fast) :-
    statistics(cputime, T0),
    forall(between(1, 5000, K), ( T is K * 0.4999, holds_at(big, robot_pose, T, _) )),
    statistics(cputime, T1),
    Time is T1 - T0,
    assertion(Time < 1.0).      % a scan of the 50,000 changes would take minutes

:- end_tests(big_fluent).

:- begin_tests(local_at, [setup(local_log), cleanup(clear_run(l))]).

local_log :-
    clear_run(l),
    ingest_batch(l, [ -("task_begin", 1.0, 7, @(none), "routine", "go2pose", ["goal"-1]),
                      -("local", 2.0, 7, "goal", 2),
                      -("local", 3.0, 7, "step", 1),
                      -("task_end", 4.0, 7, "succeeded") ]).

test(argument_before_change, V == 1) :- local_at(l, 7, goal, 1.5, V).
test(change_at_its_time, V == 2) :- local_at(l, 7, goal, 2.0, V).
test(later, V == 2) :- local_at(l, 7, goal, 10.0, V).
test(local_without_argument, fail) :- local_at(l, 7, step, 2.0, _).
test(local_without_argument_later, V == 1) :- local_at(l, 7, step, 3.0, V).
test(unknown_task, fail) :- local_at(l, 8, goal, 3.0, _).

:- end_tests(local_at).

:- begin_tests(clear_run).

test(clear_and_reingest, true(G1 \== G2)) :-
    ingest_batch(c, [-("fluent", 1.0, "f", 1)]),
    ingest_batch(c, [-("fluent", 2.0, "f", 2)]),
    run_batches(c, G1, 2),
    clear_run(c),
    assertion(\+ run(c)),
    assertion(\+ holds_at(c, f, 3.0, _)),
    ingest_batch(c, [-("fluent", 5.0, "f", 3)]),
    run_batches(c, G2, 1),
    assertion(\+ holds_at(c, f, 3.0, _)),
    assertion(holds_at(c, f, 6.0, 3)),
    clear_run(c).
test(empty_batch_is_nothing, fail) :-
    ingest_batch(e, []),
    run(e).

:- end_tests(clear_run).

:- begin_tests(time_order).

test(an_earlier_event_is_reported_and_not_stored,
     [ Problems-Values == [out_of_order(-("fluent", 1.0, "f", 9), 2.0)]-[0.5-1, 2.0-2] ]) :-
    clear_run(o),
    ingest_batch(o, [ -("fluent", 0.5, "f", 1), -("fluent", 2.0, "f", 2),
                      -("fluent", 1.0, "f", 9) ], Problems),
    fluent_changes(o, f, Values),
    clear_run(o).

test(order_is_checked_across_batches, [ Problems = [out_of_order(_, 3.0)] ]) :-
    clear_run(o),
    ingest_batch(o, [ -("fluent", 3.0, "f", 1) ], []),
    ingest_batch(o, [ -("fluent", 2.0, "f", 2) ], Problems),
    clear_run(o).

test(a_repeated_change_is_reported_once_stored,
     [ Problems-Values == [duplicate(-(fluent, 1.0, f, 2))]-[0.5-1, 1.0-2] ]) :-
    clear_run(o),
    ingest_batch(o, [ -("fluent", 0.5, "f", 1), -("fluent", 1.0, "f", 2) ], []),
    ingest_batch(o, [ -("fluent", 1.0, "f", 2) ], Problems),
    fluent_changes(o, f, Values),
    clear_run(o).

test(a_task_that_begins_twice_or_ends_twice_is_reported,
     [ Kinds-Ends == [duplicate, duplicate, unknown_task]-[1-2.0] ]) :-
    clear_run(o),
    ingest_batch(o, [ -("task_begin", 1.0, 1, @(none), "routine", "r", []),
                      -("task_begin", 1.0, 1, @(none), "routine", "r", []),
                      -("task_end", 2.0, 1, "succeeded"),
                      -("task_end", 2.0, 1, "succeeded"),
                      -("task_end", 2.0, 7, "succeeded") ], Problems),
    findall(K, ( member(P, Problems), functor(P, K, _) ), Kinds),
    findall(I-T, task_end(o, I, T, _), Ends),
    clear_run(o).

:- end_tests(time_order).

:- begin_tests(main_fluent).

%   Events as janus delivers them (names as atoms): the batch's first fluent, robot_pose, is
%   put aside during the pass and cut into chunks of its own; the checks are that this
%   changes nothing of what is stored or reported.

%   A day in small: robot_pose every 0.1 s (each tenth change repeated, every 25th named by
%   a string), a local of a task every 0.5 s, `a_flag` and `z_count` now and then.
pose_log(Events) :-
    findall(Es, ( between(0, 199, I), pose_tick(I, Es) ), Ticks),
    append(Ticks, Events0),
    append([ [-(task_begin, 0.0, 1, @(none), routine, go, [])], Events0,
             [-(task_end, 20.0, 1, succeeded)] ], Events).

pose_tick(I, Es) :-
    T is I / 10,
    X is I mod 13,
    (   I mod 25 =:= 0 -> Name = "robot_pose" ; Name = robot_pose ),
    Pose = -(fluent, T, Name, -(pose, X, 0, 0)),
    (   I mod 10 =:= 3 -> Poses = [Pose, -(fluent, T, robot_pose, -(pose, X, 0, 0))]
    ;   Poses = [Pose]
    ),
    (   I mod 5 =:= 0 -> Local = [-(local, T, 1, left, I)] ; Local = [] ),
    (   I mod 40 =:= 7 -> Others = [-(fluent, T, a_flag, I), -(fluent, T, z_count, I)]
    ;   Others = []
    ),
    append([Poses, Local, Others], Es).

%   The batches of Events, Size events each.
batches_of(_, [], []) :- !.
batches_of(Size, Events, [Batch|Batches]) :-
    length(Batch, Size), append(Batch, Rest, Events), !,
    batches_of(Size, Rest, Batches).
batches_of(_, Events, [Events]).

ingested_in(Size, Run, Problems, Stored) :-
    clear_run(Run),
    pose_log(Events),
    batches_of(Size, Events, Batches),
    foldl([B, P0, P]>>( ingest_batch(Run, B, Ps), append(P0, Ps, P) ), Batches, [], Problems),
    fluent_changes(Run, robot_pose, Poses),
    fluent_changes(Run, a_flag, Flags),
    local_window(Run, 1, left, 0.0, 20.0, Lefts),
    findall(T-V, ( between(0, 40, J), T is J / 2, holds_at(Run, robot_pose, T, V) ), Samples),
    Stored = stored(Poses, Flags, Lefts, Samples),
    clear_run(Run).

test(the_pose_is_stored_once_a_change_whatever_its_name) :-
    ingested_in(5000, m, Problems, stored(Poses, _, _, _)),
    findall(T-pose(X, 0, 0), ( between(0, 199, I), T is I / 10, X is I mod 13 ), Expected),
    assertion(Poses == Expected),
    findall(duplicate(-(fluent, T, robot_pose, -(pose, X, 0, 0))),
            ( between(0, 199, I), I mod 10 =:= 3, T is I / 10, X is I mod 13 ), Repeats),
    assertion(Problems == Repeats).

test(where_the_batches_are_cut_does_not_matter) :-
    ingested_in(5000, m, Problems, Stored),
    forall(member(Size, [1, 7, 33, 64]),
           ( ingested_in(Size, m, Problems1, Stored1),
             assertion(Problems1 == Problems),
             assertion(Stored1 == Stored) )).

test(problems_come_in_the_order_of_the_names,
     Problems == [ duplicate(-(fluent, 2.0, a_flag, 1)),
                   duplicate(-(fluent, 2.0, robot_pose, -(pose, 2, 0, 0))),
                   duplicate(-(fluent, 2.0, robot_pose, -(pose, 2, 0, 0))),
                   duplicate(-(fluent, 2.0, z_count, 1)) ]) :-
    clear_run(p),
    ingest_batch(p, [ -(fluent, 1.0, robot_pose, -(pose, 1, 0, 0)), -(fluent, 1.0, a_flag, 0),
                      -(fluent, 1.0, z_count, 0) ], []),
    ingest_batch(p, [ -(fluent, 2.0, robot_pose, -(pose, 2, 0, 0)),
                      -(fluent, 2.0, z_count, 1), -(fluent, 2.0, z_count, 1),
                      -(fluent, 2.0, robot_pose, -(pose, 2, 0, 0)),
                      -(fluent, 2.0, a_flag, 1), -(fluent, 2.0, a_flag, 1),
                      -(fluent, 2.0, "robot_pose", -(pose, 2, 0, 0)) ], Problems),
    clear_run(p).

test(a_malformed_event_refuses_the_batch_whole,
     [ error(domain_error(roll_event, -(fluent, later, robot_pose, 3))) ]) :-
    clear_run(b),
    call_cleanup(
        ingest_batch(b, [ -(fluent, 1.0, robot_pose, 1), -(fluent, 2.0, robot_pose, 2),
                          -(fluent, later, robot_pose, 3) ]),
        ( assertion(\+ holds_at(b, robot_pose, 5.0, _)), clear_run(b) )).

%   An error while a batch is stored (here a value that cannot be stored, a cyclic term; in
%   a robot's run, a resource error) leaves what it stored counted: the next batch's chunks
%   are numbered after it, not over it. Fluent f comes first in each batch (the main one,
%   stored apart), g begins in the failing batch. What the failing batch stored before the
%   error is not asked: the batch is in the log, to be read again.
test(a_batch_that_fails_while_its_main_fluent_is_stored_leaves_its_chunks_counted,
     [ setup(clear_run(c)), cleanup(clear_run(c)) ]) :-
    batch_failing_at(c, f).
test(a_batch_that_fails_while_a_new_series_is_stored_leaves_its_chunks_counted,
     [ setup(clear_run(c)), cleanup(clear_run(c)) ]) :-
    batch_failing_at(c, g).

batch_failing_at(Run, Fluent) :-
    changes([f], 0, 39, none, First),
    ingest_batch(Run, First),
    Bad = cyclic(Bad),
    changes([f, g], 40, 79, Fluent-(75-Bad), Failing),
    catch(ingest_batch(Run, Failing), Error, true),
    assertion(nonvar(Error)),
    changes([f, g], 80, 85, none, Next),
    ingest_batch(Run, Next),
    forall(member(F-T, [f-10, f-39, f-80, f-85, g-80, g-85]),
           ( holds_at(Run, F, T, V), assertion(V =:= T) )).

%   A task whose end a failing batch stored still completes, as the log passes its end.
test(a_task_ended_in_a_batch_that_fails_while_it_is_stored_completes,
     [ setup(clear_run(e)), cleanup(clear_run(e)), Batches = [_] ]) :-
    ingest_batch(e, [ -(task_begin, 0.0, 1, @(none), routine, go, []) ]),
    Bad = cyclic(Bad),
    catch(ingest_batch(e, [ -(task_end, 1.0, 1, succeeded), -(fluent, 1.5, f, Bad) ]), Error, true),
    assertion(nonvar(Error)),
    ingest_batch(e, [ -(fluent, 2.0, f, 2) ]),
    log_complete(e),
    findall(B, task_ended_in_batch(e, B, 1), Batches).

%   changes(+Fluents, +From, +To, +Replaced, -Events): a change of each of Fluents at every
%   whole second From..To, its value the time, but for Replaced, Fluent-(T-Value).
changes(Fluents, From, To, Replaced, Events) :-
    findall(-(fluent, T, F, V),
            ( between(From, To, T), member(F, Fluents),
              ( Replaced = F-(T-V0) -> V = V0 ; V = T ) ),
            Events).

:- end_tests(main_fluent).

:- begin_tests(forgetting).

%   A routine every 10 s for 1000 s, the pose every 0.1 s; a plan runs throughout.
long_log :-
    clear_run(long),
    ingest_batch(long, [ -("task_begin", 0.0, 1, @(none), "plan", "p", []) ]),
    forall(between(0, 99, R),
           ( T0 is R * 10.0, Id is R + 2,
             findall(-("fluent", T, "robot_pose", -("pose", I, 0, 0)),
                     ( between(1, 99, I), T is T0 + I * 0.1 ), Poses),
             T1 is T0 + 9.95,
             append([ [ -("task_begin", T0, Id, 1, "routine", "go", ["n"-R]) ], Poses,
                      [ -("local", T1, Id, "done", @(true)), -("task_end", T1, Id, "succeeded") ] ],
                    Events),
             ingest_batch(long, Events) )).

test(what_lies_before_is_gone_and_what_holds_then_stays,
     [ setup(long_log), cleanup(clear_run(long)) ]) :-
    store_size(long, counts(Tasks0, _, Changes0)),
    forget_before(long, 950.0),
    store_size(long, counts(Tasks, _, Changes)),
    assertion(Tasks0 =:= 101), assertion(Tasks =:= 6),          % the plan and the last five
    assertion(Changes < Changes0 / 10),
    assertion(holds_at(long, robot_pose, 950.0, pose(99, 0, 0))),  % the value holding at 950
    assertion(holds_at(long, robot_pose, 955.0, pose(50, 0, 0))),
    assertion(\+ holds_at(long, robot_pose, 100.0, _)),
    assertion(child_task(long, 1, 100, 101)),                     % positions stay
    assertion(\+ task(long, 50, _, _, _, _)).

:- end_tests(forgetting).
