:- module(roll_text_scan,
          [ text_scan/3,                % +Codes, +MaxDepth, -Found
            unclosed_quote/3            % +Codes, -Char, -Line
          ]).

/** <module> Prolog text walked as the reader tokenises it, without reading it

Two questions about a spec or a question are asked of its text, not of the terms Prolog
reads from it: where its brackets nest too deep for the reader (which recurses in C for each
bracket, and under janus a term nested thousands deep would crash the process), and where a
quote left open begins (the reader names only the start of the term). Both walk the text
the same way: past `%` and `/* */` comments, quoted items ('...', "...", `...`, with their
escapes and doubled quotes) and character codes (0'c, 0'\n, 0'''), counting the brackets
( [ { outside them. Here is that walk, once; it is a loop over codes, so it never recurses
in C however the text nests.
*/

%!  text_scan(+Codes, +MaxDepth, -Found) is det.
%
%   Found is too_deep(Line) where brackets of the text first nest deeper than MaxDepth,
%   else unclosed_quote(Char, Line) for a quote the text opens and never closes, else none.
%   Char and Line count from 0.

text_scan(Codes, Max, Found) :-
    scan(Codes, 0, 0, normal(0'\s), 0, Max, Found).

%!  unclosed_quote(+Codes, -Char, -Line) is semidet.
%
%   The text opens a quote it never closes, at character Char of line Line (from 0).

unclosed_quote(Codes, Char, Line) :-
    text_scan(Codes, inf, unclosed_quote(Char, Line)).

%   scan(+Codes, +Char, +Line, +State, +Depth, +Max, -Found): State is normal(Previous),
%   line_comment, block_comment, code (after 0') or quoted(Quote, Char, Line).

scan([], _, _, State, _, _, Found) :-
    (   State = quoted(_, QC, QL) -> Found = unclosed_quote(QC, QL) ; Found = none ).
scan([C|Cs], N, L, State, D, Max, Found) :-
    N1 is N + 1,
    (   C == 0'\n -> L1 is L + 1 ; L1 = L ),
    step(State, C, Cs, N, N1, L, L1, D, Max, Found).

step(normal(P), C, Cs, N, N1, L, L1, D, Max, Found) :-
    (   C == 0'% -> scan(Cs, N1, L1, line_comment, D, Max, Found)
    ;   C == 0'/, Cs = [0'*|Cs1] -> N2 is N1 + 1, scan(Cs1, N2, L1, block_comment, D, Max, Found)
    ;   C == 0'0, Cs = [0''|Cs1], \+ code_type(P, csym)          % 0'c, not the end of a name
    ->  N2 is N1 + 1, scan(Cs1, N2, L1, code, D, Max, Found)
    ;   C == 0'', code_type(P, digit) -> scan(Cs, N1, L1, normal(C), D, Max, Found)   % 16'FF: a radix
    ;   memberchk(C, [0'', 0'", 0'`]) -> scan(Cs, N1, L1, quoted(C, N, L), D, Max, Found)
    ;   memberchk(C, [0'(, 0'[, 0'{])
    ->  D1 is D + 1,
        (   D1 > Max -> Found = too_deep(L) ; scan(Cs, N1, L1, normal(C), D1, Max, Found) )
    ;   memberchk(C, [0'), 0'], 0'}]) -> D1 is max(0, D - 1), scan(Cs, N1, L1, normal(C), D1, Max, Found)
    ;   scan(Cs, N1, L1, normal(C), D, Max, Found)
    ).
step(line_comment, C, Cs, _, N1, _, L1, D, Max, Found) :-
    (   C == 0'\n -> scan(Cs, N1, L1, normal(C), D, Max, Found) ; scan(Cs, N1, L1, line_comment, D, Max, Found) ).
step(block_comment, C, Cs, _, N1, _, L1, D, Max, Found) :-
    (   C == 0'*, Cs = [0'/|Cs1] -> N2 is N1 + 1, scan(Cs1, N2, L1, normal(0'/), D, Max, Found)
    ;   scan(Cs, N1, L1, block_comment, D, Max, Found)
    ).
step(code, C, Cs, _, N1, _, L1, D, Max, Found) :-          % one character, maybe escaped
    (   C == 0'\\, Cs = [E|Cs1]
    ->  N2 is N1 + 1, ( E == 0'\n -> L2 is L1 + 1 ; L2 = L1 ), scan(Cs1, N2, L2, normal(0'a), D, Max, Found)
    ;   C == 0'', Cs = [0''|Cs1] -> N2 is N1 + 1, scan(Cs1, N2, L1, normal(0'a), D, Max, Found)
    ;   scan(Cs, N1, L1, normal(0'a), D, Max, Found)
    ).
step(quoted(Q, QN, QL), C, Cs, _, N1, _, L1, D, Max, Found) :-
    (   C == 0'\\, Cs = [E|Cs1]
    ->  N2 is N1 + 1, ( E == 0'\n -> L2 is L1 + 1 ; L2 = L1 ),
        numeric_escape(E, Cs1, Cs2, N2, N3),
        scan(Cs2, N3, L2, quoted(Q, QN, QL), D, Max, Found)
    ;   C == Q, Cs = [Q|Cs1] -> N2 is N1 + 1, scan(Cs1, N2, L1, quoted(Q, QN, QL), D, Max, Found)
    ;   C == Q -> scan(Cs, N1, L1, normal(C), D, Max, Found)
    ;   scan(Cs, N1, L1, quoted(Q, QN, QL), D, Max, Found)
    ).

%   numeric_escape(+E, +Cs, -Rest, +N, -N1): after a backslash and E, an escape \xHH..\ or
%   \OOO\ runs over its digits and the backslash that may close it; any other is E alone.

numeric_escape(E, Cs, Rest, N, N1) :-
    (   E == 0'x -> digits(Cs, xdigit, Rest0, N, N0)
    ;   code_type(E, digit(W)), W < 8 -> digits(Cs, digit, Rest0, N, N0)
    ;   Rest0 = none
    ),
    (   Rest0 == none -> Rest = Cs, N1 = N
    ;   Rest0 = [0'\\|Rest1] -> Rest = Rest1, N1 is N0 + 1
    ;   Rest = Rest0, N1 = N0
    ).

digits([C|Cs], Type, Rest, N, N1) :-
    (   Type == xdigit -> code_type(C, xdigit(_)) ; code_type(C, digit) ), !,
    N0 is N + 1,
    digits(Cs, Type, Rest, N0, N1).
digits(Cs, _, Cs, N, N).
