% Tests of the forward walk that samples a series (roll_events:fluent_samples/4 and
% local_samples/5): each sample is what holds_at/4 or local_at/5 answers at its time. Run with
%   .venv/bin/swipl -g run_tests -t halt tests/prolog/test_samples.plt

:- use_module('../../prolog/events').

% A pose changing every 0.1 s from 1.0 to 20.9, in batches of 7 changes, so the series has
% many chunks (a batch starts one) and a walk crosses them one by one and far ahead; and a
% local of task 1 changing from 5.0 on, its argument before.
pose_batches(Batches) :-
    numlist(10, 209, Ticks),
    findall(-("fluent", T, "pose", -("pose", X, 0, 0)),
            ( member(K, Ticks), T is K / 10, X is K * 2 ), Changes),
    chunked(Changes, 7, Batches).

chunked([], _, []) :- !.
chunked(List, N, [Chunk|Chunks]) :-
    length(Chunk, N), append(Chunk, Rest, List), !,
    chunked(Rest, N, Chunks).
chunked(List, _, [List]).

store_samples_run :-
    clear_run(s),
    ingest_batch(s, [-("task_begin", 0.0, 1, @(none), "routine", "go2pose", ["left"-99])]),
    pose_batches(Batches),
    forall(member(B, Batches), ingest_batch(s, B)),
    ingest_batch(s, [-("local", 21.0, 1, "left", 3), -("local", 22.0, 1, "left", 2)]).

expected_fluent(Times, Samples) :-
    findall(T-V, ( member(T, Times), holds_at(s, pose, T, V) ), Samples).

expected_local(Times, Samples) :-
    findall(T-V, ( member(T, Times), local_at(s, 1, left, T, V) ), Samples).

sample_times(T0, Dt, N, Times) :-
    N1 is N - 1,
    findall(T, ( between(0, N1, K), T is T0 + K * Dt ), Times).

:- begin_tests(samples, [setup(store_samples_run), cleanup(clear_run(s))]).

test(dense_samples_equal_holds_at, Samples == Expected) :-
    sample_times(0.0, 0.05, 460, Times),            % before the first change, then every 0.05 s
    expected_fluent(Times, Expected),
    fluent_samples(s, pose, Times, Samples).
test(sparse_samples_cross_many_chunks, Samples == Expected) :-
    sample_times(1.0, 7.3, 4, Times),               % 73 changes (more than 8 chunks) a step
    expected_fluent(Times, Expected),
    length(Expected, 4),                            % after the last change: its value still
    fluent_samples(s, pose, Times, Samples).
test(samples_at_the_change_times, Samples == Expected) :-
    findall(T, ( between(10, 30, K), T is K / 10 ), Times),
    expected_fluent(Times, Expected),
    fluent_samples(s, pose, Times, Samples).
test(no_series_no_samples, Samples == []) :-
    fluent_samples(s, nothing, [1.0, 2.0], Samples).
test(local_samples_take_the_argument_before_the_first_change, Samples == Expected) :-
    sample_times(19.0, 0.5, 10, Times),
    expected_local(Times, Expected),
    Expected = [19.0-99|_],
    fluent_samples(s, pose, [19.0], [_]),
    local_samples(s, 1, left, Times, Samples).
test(samples_after_forgetting_equal_holds_at, Samples == Expected) :-
    forget_before(s, 10.0),
    sample_times(2.0, 0.3, 50, Times),              % begins in what was forgotten
    expected_fluent(Times, Expected),
    fluent_samples(s, pose, Times, Samples).

:- end_tests(samples).
