% Tests of prolog/text_scan.pl. Run with
%   .deps/bin/swipl --on-error=status --on-warning=status -g run_tests -t halt tests/prolog/test_text_scan.plt

:- use_module('../../prolog/text_scan').

%   open_at(+Text, -Char, -Line): where the quote Text leaves open begins.
open_at(Text, Char, Line) :-
    string_codes(Text, Codes),
    unclosed_quote(Codes, Char, Line).

%   last_quote(+Text, -Char): the position of the last ' of Text, the quote each text of
%   these tests leaves open.
last_quote(Text, Char) :-
    findall(C, sub_atom(Text, C, 1, _, ''''), Cs),
    max_list(Cs, Char).

:- begin_tests(unclosed_quote).

test(past_quotes_closed, Char == Expected) :-
    Text = "A = 'it''s', B = \"a\\\"b\", C = 'abc",
    last_quote(Text, Expected),
    open_at(Text, Char, _).
test(past_escapes_that_end_in_a_backslash) :-
    forall(member(Text, ["X = \"\\x41\\\", Y = 'abc", "X = '\\101\\', Y = 'abc"]),
           ( last_quote(Text, Expected), open_at(Text, Char, _), assertion(Char == Expected) )).
test(past_a_number_in_a_radix, Char == Expected) :-
    Text = "X = 16'FF, Y = 'abc",
    last_quote(Text, Expected),
    open_at(Text, Char, _).
test(past_character_codes_and_comments, Char-Line == Expected-2) :-
    Text = "X = 0'a, Y = 0''', % it's\n/* it's */\nZ = 'abc",
    last_quote(Text, Expected),
    open_at(Text, Char, Line).
test(none_open, fail) :-
    open_at("X = 'a', Y = \"b\", Z = `c`, W = 0'd", _, _).
test(a_file_ending_in_a_comment, fail) :-
    open_at("X = 1. /* never closed", _, _).

:- end_tests(unclosed_quote).

:- begin_tests(depth).

test(too_deep, Found == too_deep(1)) :-
    string_codes("a.\nf(g([h({x})])).", Codes),
    text_scan(Codes, 3, Found).
test(brackets_in_quotes_and_codes_do_not_count, Found == none) :-
    string_codes("f('((((', \"[[[[\", 0'(, 0'[, /* {{{{ */ x).", Codes),
    text_scan(Codes, 1, Found).

:- end_tests(depth).
