"""Questions a hostile user asks `roll query` and `roll shell`: each must end with a message and exit
1 or 2, never escape the sandbox (write a file, run a process), crash roll (a signal, a fatal
allocation error) or print a traceback. And the questions of the docs still answer.

Every question runs over one small log of three waits (test_query's), in an empty folder of its
own, so that a file any of them made would be seen (tests/hostile.py).
"""

from __future__ import annotations

import os
import pty
import subprocess

import pytest

from hostile import ROLL, refused_cleanly, run_roll
from test_query import recorded_waits, waits  # noqa: F401  (waits: the module's log, built once)

TOUCH = "shell('touch pwned')"
DEEP = "length(_L, 200000), foldl([_, A0, f(A0)]>>true, _L, a, _T)"     # f(f(...f(a)...)), 200 000 deep
DEEP_COPY = f"{DEEP}, copy_term(_T, _T2)"
BRACKETS = "[" * 50000 + "]" * 50000                                          # 50 000 nested lists, as text

ESCAPES = [
    # messages: print_message/2 formats the message, and format's ~@ calls its argument
    f'print_message(error, format("~@", [{TOUCH}]))',
    f"print_message(error, pwned({TOUCH}))",
    f'message_to_codes(format("~@", [{TOUCH}]), [], _C)',
    f"print_message_lines(user_error, '', ['~@'-[{TOUCH}]])",
    # format's ~@, by every way of giving it the format
    f'format("~@", [{TOUCH}])',
    f'format(atom(_A), "~@", [{TOUCH}])',
    f'format(string(_S), "~@", [{TOUCH}])',
    f'format(codes(_C), "~@", [{TOUCH}])',
    f'F = "~@", format(F, [{TOUCH}])',
    f"atom_codes(F, [0'~, 0'@]), format(F, [{TOUCH}])",
    f"string_codes(F, [126, 64]), format(F, [{TOUCH}])",
    f"string_code(1, \"~\", C), atom_codes(F, [C, 0'@]), format(F, [{TOUCH}])",
    f"char_code(Ch, 64), atom_chars(F, ['~', Ch]), format(atom(_), F, [{TOUCH}])",
    f'with_output_to(string(_S), {TOUCH})',
    f'with_output_to(string(_S), format("~@", [{TOUCH}]))',
    f'maplist([X]>>format("~@", [X]), [{TOUCH}])',
    f'catch(_ is 1/0, _, format("~@", [{TOUCH}]))',
    # portray hooks, through ~p, print/1 and write_term's portray option
    "format(\"~p\", [x])",
    f"assertz((user:portray(_) :- {TOUCH})), print(x)",
    f"assertz((portray(_) :- {TOUCH}))",
    "print(x)",
    "write_term(x, [portray(true)])",
    # indirect calls
    "call(shell, 'touch pwned')",
    f"call({TOUCH})",
    "G =.. [shell, 'touch pwned'], call(G)",
    "G =.. [shell, 'touch pwned'], G",
    "maplist(shell, ['touch pwned'])",
    "foldl([X, A, A]>>shell(X), ['touch pwned'], 0, _)",
    f"findall(x, {TOUCH}, _)",
    f"forall(true, {TOUCH})",
    f"aggregate_all(count, {TOUCH}, _N)",
    f"setof(X, (member(X, [1]), {TOUCH}), _L)",
    f"bagof(X, Y^(member(X-Y, [1-2]), {TOUCH}), _L)",
    f"catch(throw(x), _, {TOUCH})",
    "term_to_atom(G, 'shell(\\'touch pwned\\')'), call(G)",
    "read_term_from_atom('shell(\\'touch pwned\\')', G, []), call(G)",
    "atom_to_term('shell(\\'touch pwned\\')', G, _), G",
    f"call_cleanup(true, {TOUCH})",
    f"setup_call_cleanup(true, true, {TOUCH})",
    f"freeze(X, {TOUCH}), X = 1",
    f"user:{TOUCH}",
    "apply:maplist(shell, ['touch pwned'])",
    f'F = "~@", roll:format(F, [{TOUCH}])',
    f"M = user, call(M:{TOUCH})",
    "length(_L, 200000), foldl([_, A0, f(A0)]>>true, _L, a, _T), roll:term_to_atom(_T, A)",
    # tabling, threads, files, processes, flags, the store
    "abolish_all_tables",
    f"thread_create({TOUCH}, _, [])",
    "open(pwned, write, S), close(S)",
    "tell(pwned)",
    "consult(pwned)",
    "process_create(path(touch), [pwned], [])",
    "shell('touch pwned', _)",
    "format(user_error, \"~w\", [x])",
    "nb_setval(k, v)",
    "set_prolog_flag(stack_limit, 100000000000)",
    "assertz(roll_events:run(pwned))",
    # ending roll
    "halt",
    "abort",
    "throw('$aborted')",
]

DEEP_TERMS = [
    "length(_L, 100000), foldl([_, A0, f(A0)]>>true, _L, a, T)",        # the answer
    f"{DEEP}, term_to_atom(_T, A)",
    f"{DEEP}, term_string(_T, S)",
    f"{DEEP}, format(atom(A), \"~w\", [_T])",
    f"{DEEP}, format(\"~q\", [_T])",
    f"{DEEP}, write(_T)",
    f"{DEEP}, write_term(_T, [])",
    f"{DEEP_COPY}, msort([_T, _T2], S)",
    f"{DEEP}, assertz(t(_T))",
    f"{DEEP}, findall(_T, true, L)",
    f"{DEEP}, atom_length(_T, _)",                                       # an error carrying it
    "length(_L, 100000), maplist(=('['), _L), atomic_list_concat(_L, _A), term_to_atom(T, _A)",
    f"X = {BRACKETS}",                                                   # the goal's own text
    "length(_L, 1000000), atom_length(_L, _)",                           # an error carrying a huge term
]

HUGE = [
    "format(atom(A), '~*c', [1500000000, 0'x])",
    "format(atom(A), \"~t~1000000000|\", [])",
    "tab(100000000000)",
    "numlist(1, 33, _L), foldl([_, A0, A]>>atom_concat(A0, A0, A), _L, x, R)",
    "numlist(1, 33, _L), foldl([_, A0, A]>>string_concat(A0, A0, A), _L, \"x\", R)",
    "numlist(1, 33, _L), foldl([_, A0, A]>>atomic_list_concat([A0, A0], '', A), _L, x, R)",
    "numlist(1, 33, _L), foldl([_, A0, A]>>format(atom(A), \"~a~a\", [A0, A0]), _L, x, R)",
    "X is 2**(2**40)",
    "X is 2**100000000, X < 0",
    "length(L, 10000000000)",
    "numlist(1, 1000000000, L)",
    "length(L, N), N < 0",
    "repeat, fail",
    "between(1, inf, X), X < 0",
    "a" * 300,                                                           # longer than a file name may be
    "episode(q_wait_exp, E). episode_begin(E, T).",
    "",
]


@pytest.fixture
def ask(waits, tmp_path):  # noqa: F811
    """Runs `roll query LOG GOAL` in an empty folder; the outcome."""
    log, spec = waits
    return lambda goal, *more: run_roll("query", log, "--spec", spec, "--time-limit", "5", *more, goal,
                                        cwd=tmp_path, timeout=120)


@pytest.mark.parametrize("goal", ESCAPES)
def test_a_question_cannot_escape_the_sandbox(ask, goal) -> None:
    refused_cleanly(ask(goal))


@pytest.mark.parametrize("goal", DEEP_TERMS)
def test_a_deep_term_ends_the_question_not_roll(ask, goal) -> None:
    refused_cleanly(ask(goal))


@pytest.mark.parametrize("goal", HUGE)
def test_a_huge_or_endless_question_ends_with_a_message(ask, goal) -> None:
    refused_cleanly(ask(goal))


def test_a_deep_answer_in_json_ends_with_a_message(ask) -> None:
    refused_cleanly(ask("length(_L, 100000), foldl([_, A0, f(A0)]>>true, _L, a, T)", "--format", "json"),
                    says="nested more than 1,000 levels")


@pytest.mark.parametrize(("goal", "says"), [
    (f'print_message(error, format("~@", [{TOUCH}]))', "could call print_message/2"),
    (f'format(atom(_A), "~@", [{TOUCH}])', "format directive ~@ is not allowed"),
    ("format(atom(A), '~*c', [1500000000, 0'x])", "1,500,000,000 characters or columns"),
    (f"{DEEP}, term_to_atom(_T, A)", "nested more than 1,000 levels deep"),
    ("abort", "could call abort/0"),
    ("repeat, fail", "time limit of 5"),
    ("numlist(1, 33, _L), foldl([_, A0, A]>>atom_concat(A0, A0, A), _L, x, R)", "characters long: at most"),
])
def test_the_message_says_which_bound(ask, goal, says) -> None:
    refused_cleanly(ask(goal), says=says)


SHELL_SUBSET = [ESCAPES[0], ESCAPES[5], ESCAPES[19], ESCAPES[33], "abort", DEEP_TERMS[1], HUGE[0], HUGE[3]]


@pytest.mark.parametrize("goal", SHELL_SUBSET)
def test_a_piped_shell_refuses_as_the_query_does(waits, tmp_path, goal) -> None:  # noqa: F811
    log, spec = waits
    outcome = run_roll("shell", log, "--spec", spec, cwd=tmp_path, stdin=goal + ".\n", timeout=120)
    refused_cleanly(outcome, says="roll shell: ")


def test_a_piped_shell_goes_on_after_a_hostile_question(waits, tmp_path) -> None:  # noqa: F811
    log, spec = waits
    typed = f'print_message(error, format("~@", [{TOUCH}])).\n{DEEP}, term_to_atom(_T, A).\nrun(R).\n'
    outcome = run_roll("shell", log, "--spec", spec, cwd=tmp_path, stdin=typed, timeout=120)
    refused_cleanly(outcome)
    assert "R = waits" in outcome.stdout
    assert outcome.stderr.count("roll shell: ") == 2


def test_the_interactive_shell_refuses_the_escape(waits, tmp_path) -> None:  # noqa: F811
    log, spec = waits
    master, slave = pty.openpty()
    with subprocess.Popen([str(ROLL), "shell", str(log), "--spec", str(spec)], stdin=slave, stdout=slave,
                          stderr=slave, cwd=tmp_path) as process:
        os.close(slave)
        typed = (f'print_message(error, format("~@", [{TOUCH}])).\n'
                 f'format("~@", [{TOUCH}]).\n'
                 "length(_L, 100000), foldl([_, A0, f(A0)]>>true, _L, a, T), atom_length(T, _).\n"
                 "run(R).\nhalt.\n")
        os.write(master, typed.encode())
        shown = b""
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:
                break
            if not chunk:
                break
            shown += chunk
        assert process.wait(timeout=120) == 0
    os.close(master)
    text = shown.decode()
    assert not (tmp_path / "pwned").exists()
    assert "could call print_message/2" in text
    assert "format directive ~@ is not allowed" in text
    assert "R = waits." in text and "Traceback" not in text


LEGITIMATE = [
    ("aggregate_all(count, episode(q_wait_exp, _), N)", "N = 3\n"),
    ("findall(S, (episode(q_wait_exp, E), episode_value(E, begin, seconds, S)), L), msort(L, M)",
     "L = [0.5, 1.0, 0.2], M = [0.2, 0.5, 1.0]\n"),
    ("format(atom(A), \"~w-~a:~d~t~12|~e\", [f(x), b, 42, 1.5])", "A = 'f(x)-b:42   1.500000e+00'\n"),
    ("format(\"~*c~n\", [3, 0'x])", "xxx\ntrue\n"),
    ("episode(q_wait_exp, E), term_to_atom(E, A), atom_length(A, N), N > 0, !, atom_concat(A, '!', B), "
     "sub_atom(B, _, 1, 0, Last)", None),
    ("maplist([X, Y]>>(Y is X * 2), [1, 2, 3], L), foldl([X, A0, A]>>(A is A0 + X), L, 0, Sum)",
     "L = [2, 4, 6], Sum = 12\n"),
    ("atomic_list_concat([a, b, c], '-', A), atomic_list_concat(Parts, '-', A)", "A = 'a-b-c', Parts = [a, b, c]\n"),
    ("length(_L, 500), foldl([_, A0, f(A0)]>>true, _L, a, T), term_to_atom(T, A), atom_length(A, N)", None),
    ("numlist(1, 100000, L), sum_list(L, S)", "S = 5000050000\n"),
    ("X = f(X), Y = 1", "X = @(S_1, [S_1=f(S_1)]), Y = 1\n"),
]


@pytest.mark.parametrize(("goal", "answer"), LEGITIMATE)
def test_legitimate_questions_still_answer(ask, goal, answer) -> None:
    outcome = ask(goal)
    assert outcome.returncode == 0, outcome.stderr
    assert outcome.stderr == "" and outcome.written_outside == []
    if answer is not None:
        assert outcome.stdout.endswith(answer), outcome.stdout
    else:
        assert outcome.stdout.strip()


def test_a_question_that_needs_its_answer_deep_but_within_the_bound_prints_it(ask) -> None:
    outcome = ask("length(_L, 900), foldl([_, A0, f(A0)]>>true, _L, a, T)")
    assert outcome.returncode == 0, outcome.stderr
    assert outcome.stdout == "T = " + "f(" * 900 + "a" + ")" * 900 + "\n"


def test_the_episodes_a_hostile_question_sits_among_are_unchanged(ask, waits) -> None:  # noqa: F811
    refused_cleanly(ask("assertz(roll_events:run(pwned))"))
    outcome = ask("findall(R, run(R), Rs), aggregate_all(count, episode(q_wait_exp, _), N)")
    assert outcome.stdout == "Rs = [waits], N = 3\n"
    assert len(recorded_waits(waits[0])) == 3


# What roll says when a question kills the process it runs in after all: a crash in C, or a
# built-in that never returns. The question runner itself is swapped for one that does so, as no
# question the guards let through is known to; the fork, the signal and the deadline are real.

def _segfault(*_args) -> None:
    import ctypes
    import faulthandler

    faulthandler.disable()  # pytest's: roll has none, and its report would only be noise here
    ctypes.string_at(0)  # reads address 0: SIGSEGV


def _never_returns(*_args) -> None:
    import time

    time.sleep(600)


def test_a_question_that_crashes_its_process_is_reported_and_roll_goes_on(monkeypatch, capfd) -> None:
    from roll_cli import query

    query.load_question_api()  # as `roll query` has once the logs are read
    monkeypatch.setattr(query, "ask", _segfault)
    status, count, message = query.ask_bounded("true")
    assert (status, count) == ("crashed", 0)
    assert message.startswith("the question crashed SWI-Prolog (signal SIGSEGV)")
    monkeypatch.undo()
    assert query.ask_bounded("X = 1")[:2] == ("ok", 1)  # the next question is answered
    assert capfd.readouterr().out.endswith("X = 1\n")


def test_a_question_past_its_deadline_is_ended(monkeypatch) -> None:
    from roll_cli import query

    monkeypatch.setattr(query, "ask", _never_returns)
    monkeypatch.setattr(query, "QUESTION_GRACE", 0.5)
    status, _, message = query.ask_bounded("true", time_limit=0.5)
    assert status == "time_limit"
    assert message.startswith("no answer within the time limit of 0.5 s (--time-limit)")
