:- module(roll_question_bounds,
          [ allowed_goal/1,             % :Goal
            term_within_bounds/2,       % +Term, +What
            text_within_bounds/2,       % +Text, +What
            question_bound/2            % ?Name, ?Value
          ]).
:- autoload(library(lists), [member/2, memberchk/2, append/3]).
:- autoload(library(apply), [maplist/2, foldl/4, include/3]).
:- autoload(library(prolog_format), [format_spec/2]).
:- autoload(library(error), [must_be/2]).

/** <module> What a question may call, and how big what it makes may grow

library(sandbox) refuses a goal that could reach files, processes or the store, but it takes
some built-ins as safe without looking at what they are given: print_message/2 runs the
message's format, and format's `~@` calls its argument, so a message term could run any goal.
A question (roll:question/3, `roll shell`) is therefore also checked against the allow-list
below: the predicates of prolog/roll.pl and a vetted list of side-effect-free built-ins,
every goal a meta-predicate calls checked the same way (allowed_goal/1).

Some vetted built-ins recurse in C over the terms they are given (writing a term, reading
one from text): a term nested deep enough overflows the C stack, which kills the process. In
the module questions run in, roll_question, those built-ins are replaced by guards that check
the nesting depth first (term_within_bounds/2), and format's directives are checked: no
`~@` (it calls a goal), no `~p` (it calls portray hooks), and no column or count beyond
question_bound(format_count, N) (`~*c` with a count of 10^9 would make a gigabyte atom).
*/

%!  question_bound(?Name, ?Value) is nondet.
%
%   The bounds on what a question makes: nesting depth of a term handed to a built-in that
%   recurses in C (writing, reading from text, an answer printed), characters of a text read
%   as a term, counts and columns of a format directive, cells of an error term shown.

question_bound(depth, 1000).
question_bound(text, 100000).
question_bound(atom_length, 10000000).
question_bound(format_count, 10000).
question_bound(error_cells, 100000).
question_bound(inferences, 1000000000).

                 /*******************************
                 *          ALLOW-LIST          *
                 *******************************/

%!  allowed_goal(:Goal) is det.
%
%   Goal calls only allowed predicates, itself and through every meta-argument; throws
%   error(permission_error(call, sandboxed, PI), sandbox(Goal, [])) naming the first that is
%   not, or an instantiation error for a goal not known before it runs.

allowed_goal(_:Goal0) :-
    copy_term(Goal0, Goal),             % checking binds no variable of the goal
    allowed(Goal, 0).

allowed(Goal, _) :-
    var(Goal), !,
    throw(error(instantiation_error, sandbox(Goal, []))).
allowed(M:Goal, Extra) :- !,
    (   var(M)
    ->  throw(error(instantiation_error, sandbox(M:Goal, [])))
    ;   M == roll_question
    ->  allowed(Goal, Extra)
    ;   M == roll, callable(Goal), extended(Goal, Extra, Called), functor(Called, Name, Arity),
        roll_predicate(Name/Arity)
    ->  true                            % roll's own, not a built-in roll sees unguarded
    ;   refuse(M:Goal, Extra)
    ).
allowed(Free/Lambda, Extra) :-
    nonvar(Lambda), Lambda = (_>>_), !,
    must_be(callable, Free),
    allowed(Lambda, Extra).
allowed(Params>>Body, Extra) :- !,
    (   is_list(Params)
    ->  length(Params, N),
        Left is max(0, Extra - N)
    ;   Left = 0
    ),
    allowed(Body, Left).
allowed(Goal, Extra) :-
    callable(Goal), !,
    extended(Goal, Extra, Called),
    functor(Called, Name, Arity),
    (   allowed_predicate(Name/Arity)
    ->  meta_arguments(Called)
    ;   refuse(Goal, Extra)
    ).
allowed(Goal, _) :-
    throw(error(type_error(callable, Goal), sandbox(Goal, []))).

refuse(Goal, Extra) :-
    extended(Goal, Extra, Called),
    indicator(Called, PI),
    throw(error(permission_error(call, sandboxed, PI), roll_allow_list(Called))).

indicator(M:G, M:PI) :- !, indicator(G, PI).
indicator(G, Name/Arity) :- functor(G, Name, Arity).

%   extended(+Closure, +Extra, -Goal): Goal is Closure called with Extra more arguments.

extended(M:Closure, Extra, M:Goal) :- !,
    extended(Closure, Extra, Goal).
extended(Closure, 0, Closure) :- !.
extended(Closure, Extra, Goal) :-
    length(More, Extra),
    Closure =.. List0,
    append_args(List0, More, List),
    Goal =.. List.

append_args([], L, L).
append_args([H|T], L, [H|R]) :- append_args(T, L, R).

%   meta_arguments(+Goal): every argument that Goal calls is allowed, by the meta-predicate
%   declaration of the predicate a question would call.

meta_arguments(Goal) :-
    catch('$define_predicate'(roll_question:Goal), _, true),   % an autoloaded one is loaded first
    (   predicate_property(roll_question:Goal, meta_predicate(Spec))
    ->  forall(arg(I, Spec, S), meta_argument(S, I, Goal))
    ;   true
    ).

meta_argument(S, I, Goal) :-
    (   integer(S)
    ->  arg(I, Goal, A), allowed(A, S)
    ;   S == (^)
    ->  arg(I, Goal, A0), strip_carets(A0, A), allowed(A, 0)
    ;   S == (//)
    ->  arg(I, Goal, A), refuse(A, 2)
    ;   true
    ).

strip_carets(G0, G) :-
    (   nonvar(G0), G0 = _^G1 -> strip_carets(G1, G) ; G = G0 ).

%   allowed_predicate(?PI): what a question may call. The predicates of prolog/roll.pl, and
%   built-ins that read or build terms without side effects; those in guarded/1 run through
%   the guards at the end of this file.

allowed_predicate(Name/Arity) :-
    roll_predicate(Name/Arity), !.
allowed_predicate(PI) :-
    builtin(PI), !.
allowed_predicate(PI) :-
    guarded(PI).

roll_predicate(PI) :-
    module_property(roll, exports(PIs)),
    memberchk(PI, PIs),
    \+ memberchk(PI, [question/3, sandbox_shell/0]).

builtin(PI) :-
    builtins(PIs),
    memberchk(PI, PIs).

builtins([ % control
           (',')/2, (;)/2, (->)/2, (*->)/2, (\+)/1, (^)/2, (!)/0, true/0, fail/0, false/0, not/1,
           call/1, call/2, call/3, call/4, call/5, call/6, call/7, call/8, once/1, ignore/1,
           forall/2, findall/3, findall/4, aggregate_all/3, aggregate_all/4, setof/3, bagof/3,
           catch/3, between/3, succ/2, plus/3, repeat/0,
           limit/2, offset/2, call_nth/2, distinct/1, distinct/2, order_by/2,
           % comparison and unification
           (=)/2, (\=)/2, (==)/2, (\==)/2, (@<)/2, (@>)/2, (@=<)/2, (@>=)/2, compare/3,
           (=@=)/2, (\=@=)/2, unify_with_occurs_check/2, subsumes_term/2,
           % types
           var/1, nonvar/1, atom/1, number/1, integer/1, float/1, atomic/1, compound/1,
           callable/1, is_list/1, string/1, ground/1, acyclic_term/1, cyclic_term/1,
           % arithmetic
           (is)/2, (=:=)/2, (=\=)/2, (<)/2, (>)/2, (=<)/2, (>=)/2,
           % terms
           functor/3, arg/3, (=..)/2, copy_term/2, term_variables/2, compound_name_arity/3,
           compound_name_arguments/3,
           % text
           atom_codes/2, atom_chars/2, char_code/2, atom_length/2, sub_atom/5,
           atom_number/2, number_codes/2, number_chars/2, atom_string/2, number_string/2,
           string_length/2, string_chars/2, string_codes/2, string_code/3,
           sub_string/5, split_string/4, string_lower/2, string_upper/2, upcase_atom/2,
           downcase_atom/2, string_to_atom/2, char_type/2, code_type/2, term_variables/3,
           % lists, pairs, sorting
           length/2, member/2, memberchk/2, append/2, append/3, nth0/3, nth1/3, last/2,
           reverse/2, msort/2, sort/2, sort/4, predsort/3, keysort/2, sum_list/2, sumlist/2,
           max_list/2, min_list/2, max_member/2, min_member/2, list_to_set/2, numlist/3,
           include/3, exclude/3, partition/4, maplist/2, maplist/3, maplist/4,
           maplist/5, maplist/6, foldl/4, foldl/5, foldl/6, delete/3, subtract/3,
           intersection/3, union/3, select/3, selectchk/3, nextto/3, flatten/2,
           permutation/2, pairs_keys_values/3, pairs_keys/2, pairs_values/2, partition/5,
           max_member/3, min_member/3, nl/0,
           % yall lambdas, called with up to seven more arguments
           (>>)/2, (>>)/3, (>>)/4, (>>)/5, (>>)/6, (>>)/7, (>>)/8, (>>)/9
         ]).

%   guarded(?PI): built-ins a question calls through the guards below, which bound what they
%   are given.

guarded(format/1).
guarded(format/2).
guarded(format/3).
guarded(write/1).
guarded(writeln/1).
guarded(writeq/1).
guarded(write_canonical/1).
guarded(write_term/2).
guarded(tab/1).
guarded(term_to_atom/2).
guarded(term_string/2).
guarded(atom_to_term/3).
guarded(read_term_from_atom/3).
guarded(atom_concat/3).
guarded(string_concat/3).
guarded(text_concat/3).
guarded(atomic_list_concat/2).
guarded(atomic_list_concat/3).

                 /*******************************
                 *      DEPTH AND SIZE          *
                 *******************************/

%!  term_within_bounds(+Term, +What) is det.
%
%   Term is nested at most question_bound(depth, D) deep (the elements of a list count as
%   one level, as the writer walks a list's tail in a loop); else a resource error names
%   What. A cyclic term is measured in its factorised form, as it is written.

term_within_bounds(Term, What) :-
    question_bound(depth, Max),
    (   acyclic_term(Term)
    ->  Measured = Term
    ;   copy_term(Term, Copy),             % factorising binds the term's own variables
        '$factorize_term'(Copy, Skeleton, Substitutions),
        Measured = Skeleton-Substitutions
    ),
    (   nested_within(Measured, 0, Max)
    ->  true
    ;   throw(error(resource_error(roll_term_depth(What, Max)), _))
    ).

nested_within(T, D, Max) :-
    (   compound(T)
    ->  D < Max,
        D1 is D + 1,
        (   T = [H|Tail]
        ->  nested_within(H, D1, Max),
            nested_within(Tail, D, Max)
        ;   compound_name_arity(T, _, N),
            args_within(1, N, T, D1, Max)
        )
    ;   true
    ).

args_within(I, N, T, D, Max) :-
    (   I > N
    ->  true
    ;   arg(I, T, A),
        nested_within(A, D, Max),
        I1 is I + 1,
        args_within(I1, N, T, D, Max)
    ).

%!  text_within_bounds(+Text, +What) is det.
%
%   Text, read as a term, makes a term within the depth bound: it has at most
%   question_bound(text, N) characters, and its brackets nest at most the depth bound deep
%   (the reader recurses in C into each bracket). Else a resource error names What.

text_within_bounds(Text, What) :-
    question_bound(text, MaxLength),
    question_bound(depth, MaxDepth),
    (   \+ atomic(Text)
    ->  true                          % a code or char list: the built-in says what it needs
    ;   string_length(Text, Length), Length > MaxLength
    ->  throw(error(resource_error(roll_text_length(What, MaxLength)), _))
    ;   string_codes(Text, Codes),
        bracket_depth(Codes, 0, 0, Depth),
        Depth > MaxDepth
    ->  throw(error(resource_error(roll_term_depth(What, MaxDepth)), _))
    ;   true
    ).

%   bracket_depth(+Codes, +Open, +Deepest0, -Deepest): how deep ( [ { nest; quoted text
%   counts too, which can only overstate the depth.

bracket_depth([], _, D, D).
bracket_depth([C|Cs], Open0, D0, D) :-
    (   memberchk(C, `([{`)
    ->  Open is Open0 + 1, D1 is max(D0, Open)
    ;   memberchk(C, `)]}`)
    ->  Open is max(0, Open0 - 1), D1 = D0
    ;   Open = Open0, D1 = D0
    ),
    bracket_depth(Cs, Open, D1, D).

%   joined_within(+Parts): the text joining Parts (atomic, or unbound when a built-in splits
%   rather than joins) is at most question_bound(atom_length, N) characters long. An atom
%   doubled thirty times over would be gigabytes.

joined_within(Parts) :-
    question_bound(atom_length, Max),
    (   is_list(Parts), maplist(atomic, Parts)
    ->  foldl([P, L0, L]>>(atom_length(P, N), L is L0 + N), Parts, 0, Length),
        (   Length > Max
        ->  throw(error(resource_error(roll_atom_length(Length, Max)), _))
        ;   true
        )
    ;   true
    ).

                 /*******************************
                 *            FORMAT            *
                 *******************************/

%   checked_format(+Format, +Args): Format's directives are allowed and their counts
%   bounded; Args nested within the depth bound.

checked_format(Format, Args0) :-
    (   is_list(Args0) -> Args = Args0 ; Args = [Args0] ),
    term_within_bounds(Args, format_arguments),
    include(atomic, Args, Texts),       % "~a~a" of an atom and itself doubles it, as atom_concat/3 would
    joined_within(Texts),
    (   catch(format_spec(Format, Spec), _, fail)
    ->  directives_allowed(Spec, Args)
    ;   true                        % format/2 itself says what is wrong with it
    ).

directives_allowed([], _).
directives_allowed([text(_)|Spec], Args) :-
    directives_allowed(Spec, Args).
directives_allowed([escape(Numeric, _, Action)|Spec], Args0) :-
    (   memberchk(Action, [@, p])
    ->  throw(error(permission_error(format, roll_question, Action), _))
    ;   true
    ),
    (   Numeric == star
    ->  (   Args0 = [Count|Args1] -> count_bounded(Count) ; Args1 = Args0 )
    ;   Numeric = number(Count)
    ->  count_bounded(Count), Args1 = Args0
    ;   Args1 = Args0
    ),
    (   consumes_argument(Action), Args1 = [_|Args] -> true ; Args = Args1 ),
    directives_allowed(Spec, Args).

consumes_argument(Action) :-
    \+ memberchk(Action, [t, '|', +, n, '~', i]).   % ~i skips its argument: it consumes one too
consumes_argument(i).

count_bounded(Count) :-
    question_bound(format_count, Max),
    (   integer(Count), Count > Max
    ->  throw(error(resource_error(roll_format_count(Count, Max)), _))
    ;   true
    ).

%   The sinks format/3 may write to: text in memory, never a stream a question could name.

format_sink(Sink) :-
    (   nonvar(Sink),
        (   Sink = atom(_) ; Sink = string(_) ; Sink = codes(_) ; Sink = codes(_, _)
        ;   Sink = chars(_) ; Sink = chars(_, _)
        )
    ->  true
    ;   throw(error(permission_error(output, stream, Sink), _))
    ).

                 /*******************************
                 *            GUARDS            *
                 *******************************/

% The guarded built-ins, as a question's module sees them.

:- redefine_system_predicate(roll_question:format(_)).
:- redefine_system_predicate(roll_question:format(_, _)).
:- redefine_system_predicate(roll_question:format(_, _, _)).
:- redefine_system_predicate(roll_question:write(_)).
:- redefine_system_predicate(roll_question:writeln(_)).
:- redefine_system_predicate(roll_question:writeq(_)).
:- redefine_system_predicate(roll_question:write_canonical(_)).
:- redefine_system_predicate(roll_question:write_term(_, _)).
:- redefine_system_predicate(roll_question:tab(_)).
:- redefine_system_predicate(roll_question:term_to_atom(_, _)).
:- redefine_system_predicate(roll_question:term_string(_, _)).
:- redefine_system_predicate(roll_question:atom_to_term(_, _, _)).
:- redefine_system_predicate(roll_question:read_term_from_atom(_, _, _)).
:- redefine_system_predicate(roll_question:atom_concat(_, _, _)).
:- redefine_system_predicate(roll_question:string_concat(_, _, _)).
:- redefine_system_predicate(roll_question:text_concat(_, _, _)).
:- redefine_system_predicate(roll_question:atomic_list_concat(_, _)).
:- redefine_system_predicate(roll_question:atomic_list_concat(_, _, _)).

roll_question:format(Format) :-
    roll_question_bounds:checked_format(Format, []),
    system:format(Format).
roll_question:format(Format, Args) :-
    roll_question_bounds:checked_format(Format, Args),
    system:format(Format, Args).
roll_question:format(Sink, Format, Args) :-
    roll_question_bounds:format_sink(Sink),
    roll_question_bounds:checked_format(Format, Args),
    system:format(Sink, Format, Args).
roll_question:write(Term) :-
    term_within_bounds(Term, write),
    system:write(Term).
roll_question:writeln(Term) :-
    term_within_bounds(Term, writeln),
    system:writeln(Term).
roll_question:writeq(Term) :-
    term_within_bounds(Term, writeq),
    system:writeq(Term).
roll_question:write_canonical(Term) :-
    term_within_bounds(Term, write_canonical),
    system:write_canonical(Term).
roll_question:write_term(Term, Options) :-
    term_within_bounds(Term, write_term),
    must_be(list, Options),
    (   member(Option, Options), nonvar(Option), functor(Option, Name, _),
        memberchk(Name, [portray, portray_goal, portrayed, blobs])
    ->  throw(error(permission_error(write_term_option, roll_question, Option), _))
    ;   true
    ),
    system:write_term(Term, Options).
roll_question:tab(N) :-
    count_bounded(N),
    system:tab(N).
roll_question:term_to_atom(Term, Atom) :-
    (   var(Atom)
    ->  term_within_bounds(Term, term_to_atom)
    ;   text_within_bounds(Atom, term_to_atom)
    ),
    system:term_to_atom(Term, Atom).
roll_question:term_string(Term, String) :-
    (   var(String)
    ->  term_within_bounds(Term, term_string)
    ;   text_within_bounds(String, term_string)
    ),
    system:term_string(Term, String).
roll_question:atom_to_term(Atom, Term, Bindings) :-
    text_within_bounds(Atom, atom_to_term),
    system:atom_to_term(Atom, Term, Bindings).
roll_question:read_term_from_atom(Atom, Term, Options) :-
    text_within_bounds(Atom, read_term_from_atom),
    system:read_term_from_atom(Atom, Term, Options).

roll_question:atom_concat(A, B, C) :-
    joined_within([A, B]),
    system:atom_concat(A, B, C).
roll_question:string_concat(A, B, C) :-
    joined_within([A, B]),
    system:string_concat(A, B, C).
roll_question:text_concat(A, B, C) :-
    joined_within([A, B]),
    system:text_concat(A, B, C).
roll_question:atomic_list_concat(List, Atom) :-
    joined_within(List),
    system:atomic_list_concat(List, Atom).
roll_question:atomic_list_concat(List, Separator, Atom) :-
    (   is_list(List), length(List, N), N > 1, atomic(Separator)
    ->  Gaps is N - 1,
        length(Separators, Gaps), maplist(=(Separator), Separators),
        append(List, Separators, Parts)
    ;   Parts = List
    ),
    joined_within(Parts),
    system:atomic_list_concat(List, Separator, Atom).

% library(sandbox) takes the guards as they are: they check what they are given when called.

:- multifile sandbox:safe_primitive/1.

sandbox:safe_primitive(roll_question:format(_)).
sandbox:safe_primitive(roll_question:format(_, _)).
sandbox:safe_primitive(roll_question:format(_, _, _)).
sandbox:safe_primitive(roll_question:write(_)).
sandbox:safe_primitive(roll_question:writeln(_)).
sandbox:safe_primitive(roll_question:writeq(_)).
sandbox:safe_primitive(roll_question:write_canonical(_)).
sandbox:safe_primitive(roll_question:write_term(_, _)).
sandbox:safe_primitive(roll_question:tab(_)).
sandbox:safe_primitive(roll_question:term_to_atom(_, _)).
sandbox:safe_primitive(roll_question:term_string(_, _)).
sandbox:safe_primitive(roll_question:atom_to_term(_, _, _)).
sandbox:safe_primitive(roll_question:read_term_from_atom(_, _, _)).
sandbox:safe_primitive(roll_question:atom_concat(_, _, _)).
sandbox:safe_primitive(roll_question:string_concat(_, _, _)).
sandbox:safe_primitive(roll_question:text_concat(_, _, _)).
sandbox:safe_primitive(roll_question:atomic_list_concat(_, _)).
sandbox:safe_primitive(roll_question:atomic_list_concat(_, _, _)).

:- multifile prolog:error_message//1.

prolog:error_message(resource_error(roll_term_depth(answer, Max))) --> !,
    [ 'an answer is nested more than ~D levels deep (the bound of a question): ask for a part of it, with arg/3'-[Max] ].
prolog:error_message(resource_error(roll_term_depth(the_goal, Max))) --> !,
    [ 'its brackets nest more than ~D levels deep (the bound of a question)'-[Max] ].
prolog:error_message(resource_error(roll_text_length(the_goal, Max))) --> !,
    [ 'it is longer than ~D characters (the bound of a question)'-[Max] ].
prolog:error_message(resource_error(roll_term_depth(What, Max))) -->
    [ 'a term given to ~w is nested more than ~D levels deep (the bound of a question): ask for a part of it, with arg/3'-[What, Max] ].
prolog:error_message(resource_error(roll_text_length(What, Max))) -->
    [ 'the text given to ~w is longer than ~D characters (the bound of a question)'-[What, Max] ].
prolog:error_message(resource_error(roll_atom_length(Length, Max))) -->
    [ 'the text would be ~D characters long: at most ~D in a question'-[Length, Max] ].
prolog:error_message(resource_error(roll_format_count(Count, Max))) -->
    [ 'a format directive asks for ~D characters or columns: at most ~D in a question'-[Count, Max] ].
prolog:error_message(permission_error(format, roll_question, Action)) -->
    [ 'format directive ~~~w is not allowed in a question (~~@ calls a goal, ~~p calls portray hooks): write ~~w or ~~q'-[Action] ].
prolog:error_message(permission_error(write_term_option, roll_question, Option)) -->
    [ 'write_term option ~q is not allowed in a question'-[Option] ].
