:- module(roll_spec,
          [ load_spec_file/2,           % +File, -Result
            unload_spec_file/1,         % +File
            spec_names/1,               % -Names
            experience_info/2,          % +Name, -Info
            abstract_experiences_of/2,  % +Parent, -Names
            learning_problem_info/2,    % +Id, -Info
            learning_problem_function/3, % ?Id, ?Routine, ?Kind
            learning_problem_class/2,   % ?Id, ?Signature
            learning_problem_results/2, % +Id, -Results
            decision_rule/2,            % ?Id, ?Rule
            problem_class/2,            % ?Name, ?Arity
            add_problem_class/2,        % +Name, +Arity
            raw_experience_def/5,       % ?Name, ?Anchor, ?Begin, ?End, ?Rules
            raw_automaton_def/3,        % ?Name, ?Root, ?Handling
            sub_automaton_path/3,       % +RawExperience, +Sub, -Path
            derived_def/5,              % ?Name, ?Parent, ?Bindings, ?Begin, ?End
            derived_program/2,          % ?Name, ?Steps
            derived_unit/2,             % +Name, -Unit
            problem_input/3,            % +Id, -RawExperience, -SetVars
            spec_file/2,                % ?Name, ?File
            spec_source/3,              % ?Name, ?File, ?Line
            no_clause_reads/3,          % +File, -Line, -Mistake
            experience_name/2           % ?Kind, ?Name
          ]).
:- autoload(library(error), [existence_error/2, must_be/2, permission_error/3]).
:- autoload(library(apply), [maplist/3, maplist/4, include/3, partition/4]).
:- autoload(library(lists), [member/2, append/2, append/3, nth1/3, numlist/3, reverse/2,
                              list_to_set/2, same_length/2]).
:- autoload(library(pairs), [pairs_keys/2]).
:- autoload(library(readutil), [read_file_to_string/3, read_file_to_codes/3]).
:- use_module(anchoring, [anchor_form/2, valid_anchor_value/2]).
:- use_module(invariant, [valid_invariant/1, invariant_fluents/2]).
:- use_module(messages, [message_text/2]).
:- use_module(text_scan, [unclosed_quote/3]).
:- use_module(ros2_mapping, [mapping_key/2, check_mapping//2]).
:- use_module(expression, [expression_form/2, condition_form/2, function_templates/2,
                           argument_check/2, data_phase/1, constant_value/2,
                           compile_expression/3]).

/** <module> Experience and learning-problem specs

A spec file holds raw_experience/3, abstract_experience/4 and learning_problem/5 terms (see
specs/navigation_time.pl). load_spec_file/2 reads the file with positions, checks every
term and stores the specs only if all are right; otherwise it names each mistake with its
line and what to write instead:

    ?- load_spec_file('specs/navigation_time.pl', R).
    R = ok([navigation_time_exp, navigation_time_abstract_exp, go2pose_time_model]).

This module owns the syntax of specs; abstraction.pl evaluates their expressions and
automata.pl finds the episodes. Every mistake is a message term roll_spec(Mistake), whose
text prolog/messages.pl writes.

## Raw experiences

    raw_experience(Name, anonymous_automaton([Item, ...]), [Option, ...]).

Items of an automaton (each at most once, except subautomaton):

    rpl(Anchor)                            the root's anchor (anchoring.pl)
    begin([Var = Source, ...])             data at the begin of each run
    end([Var = Source, ...])               data at the end
    during([Var = on_change(Source), Var = every(Seconds, Source), Var = Source, ...])
                                           a series [T-Value, ...] while it is active
    subautomaton(Name, Anchor, [Item, ...])   a sub-automaton: Anchor is resolved within
                                           the parent's activity (descendant tasks), its
                                           items are these without rpl, to any depth
    order([SubName, ...])                  its sub-automata must run in this order (else
                                           the episode is discarded); free without it

Sources: time, fluent(F), local(Ref, Var), arg(Ref, Var), status (end only), status(Ref),
Ref being this or a navigation from it (parent(this), child(this, Name), ...). during
takes fluents, locals and status only. Example (specs/arm_choice.pl, the paper's Figure 4):

    subautomaton(pick_up, named(pick_up),
        [ subautomaton(grip, routine_execution(grip),
              [ begin([ t = time, arm = arg(this, arm) ]),
                during([ object_pose = on_change(local(this, object_pose)) ]) ]) ])

Options:

    experience_handling([Condition -> Reaction, ...])    the first that holds decides
    uninteresting(Name, Invariant)         Invariant over fluents (fluent(F), fluent(F) Op
                                           Value, ',', ';', \+): holding at any time of an
                                           episode, it discards it unless a rule decides

Conditions: event(abort), event(fail), event(fail(Class)), event(Event, Sub) (in some run
of Sub), ran(Sub), missing(Ref), recorded(Ref) with Ref a Var, var(Var, Phase) or var(Var,
Sub, Phase), uninteresting(Name), and ',', ';', \+. Reactions: discard, keep,
keep([add(Var = Expr), delete(Var), replace(Var = Expr)]), e.g.

    ( event(fail), recorded(var(t, step, end)) ) -> keep([ add(duration = var(t, end) - var(t, begin)) ])

Sub is a sub-automaton's name, unique in the tree, or its path [pick_up, grip].

## Abstract experiences

Expressions: numbers, strings (symbols), names bound before (with_binding is let*),
var(Var, Phase) (Phase begin, end, or during for a raw parent), var(Var, Sub, Phase) (the
first run of Sub), count(Sub), first/last/sum/mean/minimum/maximum(Sub, Expr) and
nth(N, Sub, Expr) (Expr once a run of Sub; also written first(var(Var, Sub, Phase)), ...),
if(Condition, Then, Else), arithmetic, the geometric and series functions and the users'
functions. expression.pl describes this language once: an expression is checked here by
its form and the kinds of its arguments, and compiled at loading into the program that
abstraction.pl evaluates (derived_program/2). For example

    time_difference = var(timestep, put_down, end) - var(timestep, grip, begin)
    mean_grip_time  = mean(grip, var(t, grip, end) - var(t, grip, begin))

An abstract experience has a row for each episode of its parent, or, written
parent_experience(Raw, for_each(Sub)), for each run of Sub in each episode of the raw
experience Raw; var(_, Sub, _) then means that run, as in the body of an aggregate
(derived_unit/2 says which).

## Learning problems

    learning_problem(function(Signature), use_experience(...), learning_system(System, Options),
                     input_conversion(...), output_conversion(Outputs)).
    decision_function(function(decision(Routine, Parameter, [Alt, ...])), minimise(model(Routine, Kind))).

Signature names the learning problem class (paper, 5.1): model(Routine, Kind),
decision(Routine, Parameter, [Alt, ...]), parameterisation(Routine), control(Routine), or a
class added with add_problem_class/2 (from Python, roll_learn.problem_classes). Outputs is an
end variable, a list of them, or a list of Name = Expression over them (the back
transformation of the paper's 5.3). What each class's function returns and where the plan
finds it is Python's (roll_learn.problem_classes); here are its signature and its checks.
*/

:- dynamic spec/3.                      % spec(Name, Def, File), in definition order
:- dynamic spec_line/3.                 % spec_line(Name, File, Line): where Name is defined
:- dynamic program/2.                   % program(Name, Steps): a derived spec, compiled

%   A stored Def is one of
%     raw(Root, Handling)       (see RAW EXPERIENCES below)
%     abstract(Parent, Bindings, Begin, End, class(Class, Options), Unit)   Unit `episode`,
%               or for_each(Path): a row for each run of the sub-automaton at Path
%     problem(Parent, Bindings, Begin, End, class(Class, Options), system(System, Options),
%             input(RawExperience, SetVars), outs(Learned, Results), function(Signature))
%     rule(decision(Routine, Parameter, Alternatives), Criterion)   (a decision_function/2)
%   with Begin, End and Bindings lists Name = Source or Name = Expression, Rules a list
%   Condition -> Reaction, SetVars a list Var-Arg.

                 /*******************************
                 *           LOADING            *
                 *******************************/

%!  load_spec_file(+File, -Result) is det.
%
%   Reads, checks and stores the specs of File, replacing those File defined before. Result
%   is ok(Names), the names defined in file order, or errors(Errors) with elements
%   error(File, Line, Message); then nothing is stored. Message is the text of the message
%   term roll_spec(Mistake) (prolog/messages.pl). Mistakes in the file never throw.

load_spec_file(File0, Result) :-
    (   spec_path(File0, File)
    ->  read_file_to_string(File, Text, []),
        newline_offsets(Text, Newlines),
        read_spec_terms(File, Terms),
        phrase(check_terms(Terms, env([], File), Defs), Notes),
        declared_fluent_errors(Notes, Defs, File, Errors0),
        term_lines(Terms, Newlines, Lines),
        load_result(Errors0, Defs-Lines, File, Newlines, Result)
    ;   message_text(roll_spec(no_spec_file(File0)), M),
        Result = errors([error(File0, 0, M)])
    ).

load_result([], Defs-Lines, File, _, ok(Names)) :- !,
    forget_file(File),
    forall(member(Name-Def, Defs), assertz(spec(Name, Def, File))),
    forall(member(Name-Line, Lines), assertz(spec_line(Name, File, Line))),
    compile_programs,
    findall(Name, (member(Name-_, Defs), atom(Name)), Names).

load_result(Errors0, _, File, Newlines, errors(Errors)) :-
    maplist(error_line(File, Newlines), Errors0, Errors).

%   declared_fluent_errors(+Notes, +Defs, +File, -Errors): the mistakes among Notes, with a
%   mistake for every fluent an invariant uses that neither this file nor a loaded spec
%   declares with fluent(Name).

declared_fluent_errors(Notes, Defs, File, Errors) :-
    partition([N]>>(N = fluent_use(_, _)), Notes, Uses, Errors0),
    findall(F, ( member(fluent(F)-_, Defs) ; spec(fluent(F), _, Other), Other \== File ), Declared0),
    sort(Declared0, Declared),
    findall(at(P, undeclared_fluent(F, Declared)),
            ( member(fluent_use(F, P), Uses), \+ memberchk(F, Declared) ),
            Undeclared),
    append(Errors0, Undeclared, Errors).

%   error_line(+File, +Newlines, +Note, -Error): Error is error(File, Line, Message) for the
%   mistake of Note, its message term turned into text.

error_line(File, _, line(Line, Mistake), E) =>
    E = error(File, Line, M),
    message_text(roll_spec(Mistake), M).
error_line(File, Newlines, at(Pos, Mistake), E) =>
    E = error(File, Line, M),
    pos_line(Newlines, Pos, Line),
    message_text(roll_spec(Mistake), M).

%   newline_offsets(+Text, -Newlines): the offset of every newline of Text, in order, as the
%   arguments of one term, so that the line of a position is found by halving
%   (newlines_before/5) rather than by reading the text up to it: a file of thousands of
%   mistakes is answered in time linear in its size.

newline_offsets(Text, Newlines) :-
    findall(Offset, sub_string(Text, Offset, 1, _, "\n"), Offsets),
    compound_name_arguments(Newlines, newlines, Offsets).

pos_line(Newlines, Pos, Line) :-
    pos_from(Pos, From),
    compound_name_arity(Newlines, _, N),
    newlines_before(Newlines, From, 0, N, Before),
    Line is Before + 1.

%   newlines_before(+Newlines, +From, +Lo, +Hi, -Count): Count newlines lie before offset From,
%   knowing the first Lo do and those after the first Hi do not.

newlines_before(_, _, Lo, Lo, Count) => Count = Lo.
newlines_before(Newlines, From, Lo, Hi, Count) =>
    Mid is (Lo + Hi + 1) // 2,
    arg(Mid, Newlines, Offset),
    (   Offset < From
    ->  newlines_before(Newlines, From, Mid, Hi, Count)
    ;   Mid1 is Mid - 1,
        newlines_before(Newlines, From, Lo, Mid1, Count)
    ).

%   term_lines(+Terms, +Newlines, -Lines): Name-Line for every term that defines a name (its
%   first argument, or the id of a learning problem), where the term begins.

term_lines(Terms, Newlines, Lines) :-
    findall(Name-Line, ( member(term(T, P, _), Terms),
                         defined_name(T, Name),
                         pos_line(Newlines, P, Line) ), Lines).

defined_name(learning_problem(function(S), _, _, _, _), Id) :- !,
    signature_id(S, Id).
defined_name(decision_function(function(S), _), Id) :- !,
    signature_id(S, Id).
defined_name(T, Name) :-
    compound(T), arg(1, T, Name), atom(Name).

%!  unload_spec_file(+File) is det.
%
%   Removes the specs that File defined.

unload_spec_file(File0) :-
    (   spec_path(File0, File)
    ->  true
    ;   absolute_file_name(File0, File)     % the file may be gone
    ),
    forget_file(File),
    compile_programs.

forget_file(File) :-
    retractall(spec(_, _, File)),
    retractall(spec_line(_, File, _)).

%   compile_programs: every derived spec compiled (roll_expression:compile_expression/3)
%   into the program abstraction.pl evaluates, its sub-automata resolved in its raw
%   parent. All are compiled again whenever a file is loaded or unloaded, as a derived
%   spec's parent may come from another file.

compile_programs :-
    retractall(program(_, _)),
    forall(( spec(Name, Def, _), derived(Def, Parent, Bindings, Begin, End) ),
           ( derived_steps(Parent, Bindings, Begin, End, Steps),
             assertz(program(Name, Steps)) )).

derived_steps(Parent, Bindings, Begin, End, Steps) :-
    (   spec(Parent, raw(_, _), _)
    ->  SubPath = sub_automaton_path(Parent)
    ;   SubPath = no_sub_automaton
    ),
    maplist(step(SubPath, bind), Bindings, S1),
    maplist(step(SubPath, begin), Begin, S2),
    maplist(step(SubPath, end), End, S3),
    append([S1, S2, S3], Steps).

step(SubPath, Phase, Name = Expr, step(Phase, Name, Program)) :-
    compile_expression(Expr, SubPath, Program).

no_sub_automaton(_, _) :- fail.         % the data of an abstract parent has none

%   spec_path(+File0, -File): the absolute path of an existing regular file File0, or of
%   File0.pl; the key under which the specs of a file are stored.

spec_path(File0, File) :-
    catch(absolute_file_name(File0, File, [access(read), file_type(prolog), file_errors(fail)]),
          _, fail).

%!  no_clause_reads(+File, -Line, -Mistake) is semidet.
%
%   File, read as a spec is, gives syntax errors and not one clause (a callable term), and
%   its text names no spec term: it is Markdown, JSON or such, no spec at all. Line and
%   Mistake are those of its first syntax error. Fails for any other file, an empty one too,
%   and a spec whose only term has a syntax error: loading it says what is wrong.

no_clause_reads(File, Line, Mistake) :-
    read_spec_terms(File, Terms),
    \+ ( member(term(Clause, _, _), Terms), callable(Clause) ),
    member(syntax(Line, Mistake), Terms), Mistake = syntax_error(_), !,
    read_file_to_string(File, Text, []),
    \+ ( spec_term_name(Name), sub_atom(Text, _, _, _, Name) ).

spec_term_name('raw_experience(').
spec_term_name('abstract_experience(').
spec_term_name('learning_problem(').
spec_term_name('decision_function(').
spec_term_name('fluent(').
spec_term_name('ros2_').

%   read_spec_terms(+File, -Terms): every term as term(Term, Pos, VarNames), every syntax
%   error as syntax(Line, Mistake); the reader resumes after the clause in error.

read_spec_terms(File, Terms) :-
    setup_call_cleanup(open(File, read, In),
                       read_all(In, Terms),
                       close(In)).

read_all(In, Terms) :-
    skip_white(In),                     % so Start is the line where the next term begins
    stream_property(In, position(Start)),
    catch(read_term(In, T, [subterm_positions(P), variable_names(Vs), term_position(TP)]), E, true),
    (   nonvar(E)
    ->  read_mistake(E, Start, Line0, Mistake),
        (   E = error(syntax_error(end_of_file_in_quoted(_)), _),
            unclosed_quote_line(In, Start, Line1)
        ->  Line = Line1
        ;   Line = Line0
        ),
        Terms = [syntax(Line, Mistake)|Rest],
        (   E = error(syntax_error(_), _)
        ->  read_all(In, Rest)
        ;   Rest = []                   % an I/O error would repeat: stop reading
        )
    ;   T == end_of_file
    ->  Terms = []
    ;   max_term_depth(Max), nested_deeper(T, Max)
    ->  stream_position_data(line_count, TP, Line),
        Terms = [syntax(Line, too_deep(Max))|Rest],
        read_all(In, Rest)
    ;   Terms = [term(T, P, Vs)|Rest],
        read_all(In, Rest)
    ).

%   A term nested deeper than max_term_depth/1 is refused as it is read, before anything
%   else sees it: writing a term and parts of checking it recurse in C, and a term nested
%   thousands deep overflows the C stack. The elements of a list count as one level below
%   it, however long the list. Reading itself recurses in C for each bracket: swipl raises
%   a resource error then (refused as too deep, with the line the term begins), but in a
%   process embedding Prolog (Python's, under janus) it cannot, so roll_exec.specs counts
%   the brackets of the text before Prolog reads it.

max_term_depth(256).

%   nested_deeper(+Term, +Max): Term has a subterm nested more than Max deep. It walks the
%   term a level at a time, so it recurses on Prolog's stacks only, never in C.

nested_deeper(Term, Max) :-
    nested_deeper([Term], 1, Max).

nested_deeper(Level, Depth, Max) :-
    Level \== [],
    (   Depth > Max
    ->  true
    ;   next_level(Level, Next),
        Depth1 is Depth + 1,
        nested_deeper(Next, Depth1, Max)
    ).

next_level([], []).
next_level([T|Ts], Next) :-
    (   is_list(T)
    ->  append(T, Rest, Next)
    ;   compound(T)
    ->  compound_name_arguments(T, _, Args),
        append(Args, Rest, Next)
    ;   Next = Rest
    ),
    next_level(Ts, Rest).

%   unclosed_quote_line(+In, +Start, -Line): the line of the quote that a term beginning at
%   Start opens and never closes (roll_text_scan:unclosed_quote/3). Fails if none is left
%   open, or the text cannot be read again.

unclosed_quote_line(In, Start, Line) :-
    stream_property(In, file_name(File)),
    stream_position_data(char_count, Start, Offset),
    stream_position_data(line_count, Start, Line0),
    catch(read_file_to_codes(File, Codes, []), _, fail),
    length(Skipped, Offset),
    append(Skipped, Text, Codes), !,
    unclosed_quote(Text, _, Lines),
    Line is Line0 + Lines.

read_mistake(error(syntax_error(What), Where), _, Line, syntax_error(What)) :- !,
    (   (Where = file(_, Line, _, _) ; Where = stream(_, Line, _, _))
    ->  true
    ;   Line = 0
    ).
read_mistake(error(resource_error(c_stack), _), Start, Line, too_deep(Max)) :- !,
    max_term_depth(Max),                % the line where the term too deep to read begins
    stream_position_data(line_count, Start, Line).
read_mistake(E, _, 0, unreadable(E)).

skip_white(In) :-
    peek_char(In, C),
    (   C \== end_of_file, char_type(C, space)
    ->  get_char(In, _),
        skip_white(In)
    ;   true
    ).

                 /*******************************
                 *           CHECKING           *
                 *******************************/

%   check_terms(+Terms, +Env, -Defs)// : Defs the Name-Def of the terms as understood
%   (stored only if there is no mistake at all); the list of the DCG collects at(Pos,
%   Mistake) and line(Line, Mistake), Mistake the argument of a roll_spec(Mistake) message
%   term (messages.pl writes its text). Env is env(Defined, File):
%   Defined the Name-Def already checked in this file, so a term can use earlier ones.
%   Terms with mistakes still enter Env as far as they were understood, so one mistake
%   does not cause a cascade of "unknown experience" errors.

check_terms([], _, []) --> [].
check_terms([T|Ts], Env0, Defs) -->
    check_read(T, Env0, Def),
    { add_def(Def, Env0, Env, Defs, Defs1) },
    check_terms(Ts, Env, Defs1).

check_read(syntax(Line, Mistake), _, none) -->
    [ line(Line, Mistake) ].
check_read(term(T, P, Vs), Env, Def) -->
    check_term_vars(T, P, Vs, Ok),
    (   { Ok == true }
    ->  check_term(T, P, Env, Def)
    ;   { Def = none }
    ).

add_def(none, Env, Env, Defs, Defs).
add_def(Name-Def, env(D, F), env([Name-Def|D], F), [Name-Def|Defs], Defs).

%   Names in specs are atoms; an unquoted capital letter makes a Prolog variable.

check_term_vars(T, _, _, Ok) --> { ground(T) }, !, { Ok = true }.
check_term_vars(T, P, Vs, false) -->
    { findall(N-VP, ( sub_pos(T, P, V, VP), var(V), var_name(V, Vs, N) ), Vars) },
    var_errors(Vars).

var_name(V, Vs, N) :-
    (   member(N0 = V0, Vs), V0 == V -> N = N0 ; N = '_' ).

var_errors([]) --> [].
var_errors(['_'-P|T]) --> !,
    err(P, anonymous_variable),
    var_errors(T).
var_errors([N-P|T]) -->
    err(P, prolog_variable(N)),
    var_errors(T).

check_term(raw_experience(Name, Spec, Options), P, env(D, F), Name-Def) --> !,
    { Def = raw(Root, Handling),
      args_pos(P, [NP, SP, OP]) },
    check_new_name(Name, NP, env(D, F)),
    check_raw_automaton(Spec, SP, Name, Root),
    check_raw_options(Options, OP, env([Name-Def|D], F), Name, Root, Handling).
check_term(abstract_experience(Name, ParentTerm, Spec, Options), P, Env, Name-Def) --> !,
    { Def = abstract(Parent, Bindings, Begin, End, Class, Unit),
      args_pos(P, [NP, PP, SP, OP]) },
    check_new_name(Name, NP, Env),
    check_abstract_parent(ParentTerm, PP, Env, Parent, Unit),
    check_derived_automaton(Spec, SP, Env, Parent, Bindings, Begin, End),
    check_class_options(Options, OP, Class),
    check_name_file(Name, NP, Class),
    check_table_columns(Begin, End, Class, SP).
check_term(learning_problem(Function, Use, System, Input, Output), P, Env, Id-Def) --> !,
    { Def = problem(Parent, Bindings, Begin, End, Class, Sys, In, Outs, Function),
      args_pos(P, [FP, UP, SP, IP, OP]) },
    check_function(Function, FP, Env, Id),
    check_use_experience(Use, UP, Env, Parent, Bindings, Begin, End, Class),
    check_system(System, SP, Sys),
    check_input(Input, IP, Env, Parent, In),
    check_output(Output, OP, Env, End, Outs),
    check_class_outputs(Function, Outs, OP),
    check_name_file(Id, FP, Class).
check_term(decision_function(Function, Criterion), P, Env, Id-rule(Signature, Crit)) --> !,
    { args_pos(P, [FP, CP]) },
    check_rule_function(Function, FP, Env, Id, Signature),
    check_criterion(Criterion, CP, Crit).
check_term(fluent(Name), _, _, fluent(Name)-declared) --> { atom(Name) }, !.
check_term(T, P, env(D, F), Key-mapping(T)) --> { mapping_key(T, Key) }, !,    % prolog/ros2_mapping.pl
    (   { memberchk(Key-_, D) } -> err(P, ros2(defined_twice(Key)))
    ;   { spec(Key, _, Other), Other \== F } -> err(P, ros2(defined_elsewhere(Key, Other)))
    ;   []
    ),
    check_mapping(T, P).
check_term((:- _), P, _, none) --> !,
    err(P, directive).
check_term(T, P, _, none) -->
    { functor(T, F, N) },
    err(P, unknown_term(F/N)).

check_new_name(Name, P, _) --> { \+ atom(Name) }, !,
    err(P, name_not_atom(Name)).
check_new_name(Name, P, env(Defined, _)) --> { memberchk(Name-_, Defined) }, !,
    err(P, defined_twice(Name)).
check_new_name(Name, P, env(_, File)) --> { spec(Name, _, Other), Other \== File }, !,
    err(P, defined_elsewhere(Name, Other)).
check_new_name(_, _, _) --> [].

%   lookup(+Env, +Name, -Def): Def of Name, defined before in this file or in another one.

lookup(env(Defined, _), Name, Def) :- memberchk(Name-Def, Defined), !.
lookup(env(_, File), Name, Def) :- spec(Name, Def, F), F \== File, !.

experience_def(Env, Name, Def) :-
    lookup(Env, Name, Def),
    experience_form(Def).

%   The stored forms that are experiences (not learning problems nor decision rules).
experience_form(raw(_, _)).
experience_form(abstract(_, _, _, _, _, _)).

                 /*******************************
                 *       RAW EXPERIENCES        *
                 *******************************/

%   A raw experience is stored as raw(Root, Handling):
%     Root = node(Name, Anchor, Begin, End, During, Subs, Order): Name the experience's name
%       at the root, the sub-automaton's name below; Begin and End lists Var = Source;
%       During a list Var = on_change(Source) or Var = every(Seconds, Source); Subs the
%       sub-automata as nodes, in spec order; Order `none` or a list of names of Subs.
%     Handling = handling(Rules, Uninteresting): Rules a list Condition -> Reaction,
%       Uninteresting a list Name-Condition.

check_raw_automaton(anonymous_automaton(Items), P, Name, Node) --> !,
    { arg_pos(P, 1, IP) },
    automaton_items(Items, IP, items(anonymous_automaton), root, Found),
    (   { memberchk(rpl-Anchor, Found) }
    ->  []
    ;   { Anchor = none },
        err(P, no_anchor)
    ),
    { found_node(Name, Anchor, Found, Node) }.
check_raw_automaton(Spec, P, Name, node(Name, none, [], [], [], [], none)) -->
    err(P, unknown_raw_specification(Spec)).

%   automaton_items(+Items, +Pos, +What, +Level, -Found)// : Found, in spec order, holds
%   rpl-Anchor, begin-Sources, end-Sources, during-Samplings, sub-Node (one a
%   sub-automaton) and order-o(Names, Pos). Level is root or sub: only the root has rpl.

automaton_items(Items, P, What, Level, Found) -->
    list_items(Items, P, What, Pairs),
    raw_items(Pairs, Level, [], Found0),
    { reverse(Found0, Found) },
    check_order(Found).

found_node(Name, Anchor, Found, node(Name, Anchor, Begin, End, During, Subs, Order)) :-
    phase_list(begin, Found, Begin),
    phase_list(end, Found, End),
    phase_list(during, Found, During),
    findall(S, member(sub-S, Found), Subs),
    (   memberchk(order-o(Names, _), Found), valid_order(Names, Subs)
    ->  Order = Names
    ;   Order = none
    ).

phase_list(Phase, Found, List) :-
    (   memberchk(Phase-List0, Found) -> List = List0 ; List = [] ).

raw_items([], _, Found, Found) --> [].
raw_items([Item-P|T], Level, Found0, Found) -->
    raw_item(Item, P, Level, Found0, Found1),
    raw_items(T, Level, Found1, Found).

raw_item(Item, P, _, Found, Found) -->
    { functor(Item, F, 1), memberchk(F, [rpl, begin, end, during, order]), memberchk(F-_, Found) }, !,
    err(P, given_twice(F)).
raw_item(environment(_), P, _, Found, Found) --> { memberchk(rpl-_, Found) }, !,
    err(P, two_anchors).
raw_item(environment(Invariant), P, root, Found, [rpl-environment(Invariant)|Found]) --> !,
    check_anchor(environment(Invariant), P).
raw_item(rpl(Anchor), P, root, Found, [rpl-Anchor|Found]) --> !,
    { arg_pos(P, 1, AP) },
    check_anchor(Anchor, AP).
raw_item(rpl(_), P, sub, Found, Found) --> !,
    err(P, rpl_in_sub_automaton).
raw_item(Item, P, _, Found, [Phase-Sources|Found]) -->
    { Item =.. [Phase, Bindings], memberchk(Phase, [begin, end]) }, !,
    { arg_pos(P, 1, BP) },
    check_sources(Bindings, BP, Phase, Sources).
raw_item(during(Bindings), P, _, Found, [during-Samplings|Found]) --> !,
    { arg_pos(P, 1, BP) },
    check_during(Bindings, BP, Samplings).
raw_item(order(Names), P, _, Found, [order-o(Names, P)|Found]) --> !.
raw_item(subautomaton(Name, Anchor, Items), P, _, Found, [sub-Node|Found]) --> !,
    { args_pos(P, [NP, AP, IP]) },
    check_sub_name(Name, NP, Found),
    check_anchor(Anchor, AP),
    automaton_items(Items, IP, items(subautomaton(Name)), sub, SubFound),
    { found_node(Name, Anchor, SubFound, Node) }.
raw_item(Item, P, _, Found, Found) -->
    err(P, unknown_raw_item(Item)).

check_sub_name(Name, P, _) --> { \+ atom(Name) }, !,
    err(P, sub_name_not_atom(Name)).
check_sub_name(Name, P, Found) --> { member(sub-S, Found), arg(1, S, Name) }, !,
    err(P, sub_name_twice(Name)).
check_sub_name(_, _, _) --> [].

%   order([A, B, ...]): the sub-automata must run in this order (automata.pl discards an
%   episode that breaks it); every name must be one of this automaton's sub-automata.

check_order(Found) --> { memberchk(order-o(Names, P), Found) }, !,
    { findall(N, ( member(sub-S, Found), arg(1, S, N) ), Subs0), sort(Subs0, Subs) },
    (   { is_list(Names), include([N]>>( \+ memberchk(N, Subs) ), Names, Unknown) }
    ->  (   { Unknown == [] }
        ->  []
        ;   err(P, order_unknown(Names, Unknown, Subs))
        )
    ;   err(P, order_not_list(Names))
    ).
check_order(_) --> [].

valid_order(Names, Subs) :-
    is_list(Names),
    forall(member(N, Names), ( member(S, Subs), arg(1, S, N) )).

check_anchor(environment(Invariant), P) --> !,
    { arg_pos(P, 1, IP) },
    check_invariant(Invariant, IP, _).
check_anchor(while(Anchor, Invariant), P) --> !,
    { args_pos(P, [AP, IP]) },
    check_anchor(Anchor, AP),
    check_invariant(Invariant, IP, _).
check_anchor(A, P) -->
    (   { anchor_form(A, Form) }
    ->  check_anchor_form(Form, A, P, check_anchor)
    ;   err(P, unknown_anchor(A))
    ).

%   check_anchor_form(+Form, +Term, +Pos, :Inner)// : the value argument of an anchor or
%   task reference, then with Inner the anchor (or reference) navigated from.

check_anchor_form(user, _, _, _) --> [].
check_anchor_form(entry(J, Type), A, P, _) -->
    check_anchor_value(A, J, Type, P).
check_anchor_form(nav(I, J, Type), A, P, Inner) -->
    check_anchor_value(A, J, Type, P),
    { arg(I, A, Sub), arg_pos(P, I, SP) },
    call(Inner, Sub, SP).

check_anchor_value(_, none, _, _) --> !.
check_anchor_value(A, J, Type, _) --> { arg(J, A, V), valid_anchor_value(Type, V) }, !.
check_anchor_value(A, J, Type, P) -->
    { arg(J, A, V), arg_pos(P, J, VP), functor(A, F, N) },
    err(VP, anchor_value(F/N, Type, J, V)).

check_sources(Bindings, P, Phase, Sources) -->
    list_items(Bindings, P, argument(Phase), Pairs),
    sources(Pairs, Phase, [], Sources).

sources([], _, _, []) --> [].
sources([(Var = Source)-P|T], Phase, Seen, Out) --> { atom(Var) }, !,
    { args_pos(P, [VP, SP]) },
    (   { memberchk(Var, Seen) }
    ->  err(VP, recorded_twice(Var, Phase)),
        { Out = Out1 }
    ;   check_source(Source, SP, Var, Phase, Ok),
        { Ok == true -> Out = [Var = Source|Out1] ; Out = Out1 }
    ),
    sources(T, Phase, [Var|Seen], Out1).
sources([B-P|T], Phase, Seen, Out) -->
    err(P, not_data_binding(B)),
    sources(T, Phase, Seen, Out).

check_source(status, P, Var, begin, false) --> !,
    err(P, status_at_begin(Var)).
check_source(S, P, _, _, Ok) --> { source_shape(S, RefArg) }, !,
    check_ref_arg(RefArg, P, Ok).
check_source(S, P, Var, _, false) -->
    err(P, unknown_source(S, Var)).

check_ref_arg(none, _, true) --> [].
check_ref_arg(ref(I, Ref), P, Ok) -->
    { arg_pos(P, I, RP) },
    check_ref(Ref, RP, Ok).

source_shape(time, none).
source_shape(status, none).
source_shape(fluent(F), none) :- atom(F).
source_shape(local(Ref, V), ref(1, Ref)) :- atom(V).
source_shape(arg(Ref, V), ref(1, Ref)) :- atom(V).
source_shape(status(Ref), ref(1, Ref)).

%   during([Var = on_change(Source), Var = every(Seconds, Source), Var = Source]): series
%   [T-Value, ...] of a fluent, a local variable or a task's status while the automaton is
%   active; a bare Source is on_change(Source).

check_during(Bindings, P, Samplings) -->
    list_items(Bindings, P, argument(during), Pairs),
    during_bindings(Pairs, [], Samplings).

during_bindings([], _, []) --> [].
during_bindings([(Var = S)-P|T], Seen, Out) --> { atom(Var) }, !,
    { args_pos(P, [VP, SP]) },
    (   { memberchk(Var, Seen) }
    ->  err(VP, recorded_twice_during(Var)),
        { Out = Out1 }
    ;   check_sampling(S, SP, Var, Sampling),
        { Sampling == none -> Out = Out1 ; Out = [Var = Sampling|Out1] }
    ),
    during_bindings(T, [Var|Seen], Out1).
during_bindings([B-P|T], Seen, Out) -->
    err(P, not_during_binding(B)),
    during_bindings(T, Seen, Out).

check_sampling(on_change(S), P, Var, Sampling) --> !,
    { arg_pos(P, 1, SP) },
    check_during_source(S, SP, Var, Ok),
    { Ok == true -> Sampling = on_change(S) ; Sampling = none }.
check_sampling(every(Dt, S), P, Var, Sampling) --> !,
    { args_pos(P, [DP, SP]) },
    (   { number(Dt), Dt > 0 }
    ->  check_during_source(S, SP, Var, Ok)
    ;   err(DP, period_not_positive(Dt)),
        { Ok = false }
    ),
    { Ok == true -> Sampling = every(Dt, S) ; Sampling = none }.
check_sampling(S, P, Var, Sampling) -->
    check_during_source(S, P, Var, Ok),
    { Ok == true -> Sampling = on_change(S) ; Sampling = none }.

check_during_source(fluent(F), _, _, true) --> { atom(F) }, !.
check_during_source(local(Ref, V), P, _, Ok) --> { atom(V) }, !, check_ref_arg(ref(1, Ref), P, Ok).
check_during_source(status, _, _, true) --> !.
check_during_source(status(Ref), P, _, Ok) --> !, check_ref_arg(ref(1, Ref), P, Ok).
check_during_source(time, P, Var, false) --> !,
    err(P, time_during(Var)).
check_during_source(arg(Ref, V), P, Var, false) --> !,
    err(P, argument_during(Var, Ref, V)).
check_during_source(S, P, Var, false) -->
    err(P, not_during_source(S, Var)).

%   A task reference is this, the anchored task, or a navigation from it.

check_ref(this, _, true) --> !.
check_ref(Ref, P, Ok) --> { anchor_form(Ref, Form), Form = nav(_, _, _) }, !,
    { Ok = true },                      % a wrong value is reported, the source kept
    check_anchor_form(Form, Ref, P, check_ref_).
check_ref(Ref, P, false) -->
    err(P, unknown_task(Ref)).

check_ref_(Ref, P) --> check_ref(Ref, P, _).

%   Sub-automata are addressed by name from anywhere in the tree, or by the path of
%   names from the root's sub-automata down, as [pick_up, grip]; a name used by two
%   sub-automata (in different branches) needs its path.

resolve_sub(Root, Sub, Result) :-
    (   is_list(Sub), Sub \== []
    ->  (   node_path(Root, Sub, Node) -> Result = path(Sub, Node) ; Result = none )
    ;   atom(Sub)
    ->  findall(Path-Node, ( node_path(Root, Path, Node), arg(1, Node, Sub) ), Found),
        (   Found = [Path-Node] -> Result = path(Path, Node)
        ;   Found == [] -> Result = none
        ;   pairs_keys(Found, Paths), Result = ambiguous(Paths)
        )
    ;   Result = none
    ).

%   node_path(+Node, ?Path, ?Sub): Sub is the descendant node of Node at Path.

node_path(node(_, _, _, _, _, Subs, _), [Name|Rest], Node) :-
    member(S, Subs),
    arg(1, S, Name),
    (   Rest = [], Node = S
    ;   node_path(S, Rest, Node)
    ).

sub_names(Root, Names) :-
    findall(N, ( node_path(Root, _, S), arg(1, S, N) ), Names0),
    sort(Names0, Names).

%   check_sub(+Sub, +Pos, +Root, -Node)// : Node the sub-automaton Sub addresses, else
%   none after an error.

check_sub(Sub, P, Root, Node) -->
    { resolve_sub(Root, Sub, R) },
    (   { R = path(_, Node0) }
    ->  { Node = Node0 }
    ;   { Node = none },
        (   { R = ambiguous(Paths) }
        ->  err(P, ambiguous_sub_automaton(Sub, Paths))
        ;   { sub_names(Root, Names) },
            err(P, unknown_sub_automaton(Sub, Names))
        )
    ).

node_records(node(_, _, Begin, _, _, _, _), begin, Var) :- memberchk(Var = _, Begin).
node_records(node(_, _, _, End, _, _, _), end, Var) :- memberchk(Var = _, End).
node_records(node(_, _, _, _, During, _, _), during, Var) :- memberchk(Var = _, During).

node_var(node(_, _, Begin, _, _, _, _), begin, V) :- member(V = _, Begin).
node_var(node(_, _, _, End, _, _, _), end, V) :- member(V = _, End).
node_var(node(_, _, _, _, During, _, _), during, V) :- member(V = _, During).

                 /*******************************
                 *      EXPERIENCE HANDLING     *
                 *******************************/

%   check_raw_options(+Options, +Pos, +Ctx, -Handling)// : Ctx is hctx(Env, Self, Root,
%   Uninteresting) with Env holding the experience itself, so that the expressions of
%   data edits are checked against its own data.

check_raw_options(Options, P, Env, Self, Root, handling(Rules, Unint)) -->
    list_items(Options, P, options(raw_experience), Pairs),
    { findall(N, member(uninteresting(N, _)-_, Pairs), UNames),
      H = hctx(Env, Self, Root, UNames) },
    raw_options(Pairs, H, [], Rules0, Unint),
    { append(Rules0, Rules) }.

raw_options([], _, _, [], []) --> [].
raw_options([experience_handling(Rules)-P|T], H, Seen, [Checked|Out], U) --> !,
    { arg_pos(P, 1, RP) },
    list_items(Rules, RP, experience_handling, Pairs),
    handling_rules(Pairs, H, Checked),
    raw_options(T, H, Seen, Out, U).
raw_options([uninteresting(N, C)-P|T], H, Seen, Out, U) --> !,
    { args_pos(P, [NP, CP]) },
    (   { \+ atom(N) }
    ->  err(NP, uninteresting_name_not_atom(N)),
        { U = U1 }
    ;   { memberchk(N, Seen) }
    ->  err(NP, uninteresting_twice(N)),
        { U = U1 }
    ;   check_invariant(C, CP, Ok),
        { Ok == true -> U = [N-C|U1] ; U = U1 }
    ),
    raw_options(T, H, [N|Seen], Out, U1).
raw_options([O-P|T], H, Seen, Out, U) -->
    err(P, unknown_raw_option(O)),
    raw_options(T, H, Seen, Out, U).

%   An uninteresting condition is an invariant over fluents, as environment anchors use:
%   fluent(F) (F is true), fluent(F) Op Value, combined with ',', ';' and \+; it makes
%   an episode uninteresting if it holds at any time during it.

check_invariant(C, P, Ok) --> { valid_invariant(C) }, !,
    { Ok = true, invariant_fluents(C, Fluents) },
    uses_fluents(Fluents, P).
check_invariant(C, P, false) -->
    err(P, not_invariant(C)).

%   uses_fluents(+Fluents, +Pos)// : notes that the spec uses Fluents at Pos; load_spec_file/2
%   checks them against the declared fluents once every term is read.

uses_fluents([], _) --> [].
uses_fluents([F|Fs], P) --> [fluent_use(F, P)], uses_fluents(Fs, P).

handling_rules([], _, []) --> [].
handling_rules([(C -> R)-P|T], H, [(C -> R)|Out]) --> !,
    { args_pos(P, [CP, RP]) },
    check_condition(C, CP, H),
    check_reaction(R, RP, H),
    handling_rules(T, H, Out).
handling_rules([X-P|T], H, Out) -->
    err(P, not_rule(X)),
    handling_rules(T, H, Out).

check_reaction(R, _, _) --> { memberchk(R, [discard, keep]) }, !.
check_reaction(keep(Edits), P, H) --> !,
    { arg_pos(P, 1, EP) },
    list_items(Edits, EP, edits, Pairs),
    edits(Pairs, H).
check_reaction(R, P, _) -->
    err(P, unknown_reaction(R)).

edits([], _) --> [].
edits([E-P|T], H) --> check_edit(E, P, H), edits(T, H).

check_edit(add(V = E), P, H) --> { atom(V) }, !,
    { H = hctx(_, _, Root, _), arg_pos(P, 1, BP), arg_pos(BP, 2, EP) },
    (   { node_records(Root, end, V) }
    ->  err(P, added_var_recorded(V))
    ;   []
    ),
    check_edit_expr(E, EP, H, V).
check_edit(replace(V = E), P, H) --> { atom(V) }, !,
    { arg_pos(P, 1, BP), arg_pos(BP, 2, EP) },
    check_recorded_var(V, P, H, replace),
    check_edit_expr(E, EP, H, V).
check_edit(delete(V), P, H) --> { atom(V) }, !,
    check_recorded_var(V, P, H, delete).
check_edit(E, P, _) -->
    err(P, not_edit(E)).

check_recorded_var(V, P, hctx(_, _, Root, _), What) -->
    (   { node_records(Root, _, V) }
    ->  []
    ;   { findall(X, node_var(Root, _, X), Xs0), sort(Xs0, Xs) },
        err(P, edited_var_not_recorded(What, V, Xs))
    ).

check_edit_expr(E, P, hctx(Env, Self, _, _), V) -->
    check_expr(E, P, ctx(Env, Self, []), [], V).

check_condition(event(E), P, _) --> !,
    check_event(event(E), P).
check_condition(event(E, Sub), P, hctx(_, _, Root, _)) --> !,
    { args_pos(P, [_, SP]) },
    check_event(event(E), P),
    check_sub(Sub, SP, Root, _).
check_condition(ran(Sub), P, hctx(_, _, Root, _)) --> !,
    { arg_pos(P, 1, SP) },
    check_sub(Sub, SP, Root, _).
check_condition(C, P, H) --> { C =.. [F, Ref], memberchk(F, [missing, recorded]) }, !,
    check_data_ref(Ref, P, F, H).
check_condition(uninteresting(N), P, hctx(_, _, _, UNames)) --> !,
    (   { memberchk(N, UNames) }
    ->  []
    ;   err(P, unknown_uninteresting(N, UNames))
    ).
check_condition(C, P, H) --> { condition_op(C, Args) }, !,
    { length(Args, N), numlist(1, N, Is), maplist(arg_pos(P), Is, Ps) },
    conditions(Args, Ps, H).
check_condition(C, P, _) -->
    err(P, unknown_handling_condition(C)).

check_event(event(E), P) -->
    (   { E == abort ; E == fail ; E = fail(C), atom(C) }
    ->  []
    ;   err(P, unknown_event(event(E)))
    ).

%   missing(Ref), recorded(Ref): Ref is Var (a root variable of any phase), var(Var,
%   Phase) or var(Var, SubAutomaton, Phase).

check_data_ref(V, P, F, hctx(_, _, Root, _)) --> { atom(V) }, !,
    (   { node_records(Root, _, V) }
    ->  []
    ;   err(P, data_ref_not_recorded(F, V))
    ).
check_data_ref(var(V, Phase), P, F, hctx(_, _, Root, _)) --> !,
    check_node_var(Root, V, Phase, P, F).
check_data_ref(var(V, Sub, Phase), P, F, hctx(_, _, Root, _)) --> !,
    { arg_pos(P, 1, RP), arg_pos(RP, 2, SP) },
    check_sub(Sub, SP, Root, Node),
    (   { Node == none } -> [] ; check_node_var(Node, V, Phase, P, F) ).
check_data_ref(Ref, P, F, _) -->
    err(P, not_data_ref(F, Ref)).

check_node_var(Node, V, Phase, P, What) -->
    (   { node_records(Node, Phase, V) }
    ->  []
    ;   { arg(1, Node, Name), findall(X, node_var(Node, Phase, X), Xs) },
        err(P, not_recorded_at(What, Name, V, Phase, Xs))
    ).

condition_op((A ; B), [A, B]).
condition_op((A , B), [A, B]).
condition_op(\+ A, [A]).

conditions([], [], _) --> [].
conditions([C|Cs], [P|Ps], R) --> check_condition(C, P, R), conditions(Cs, Ps, R).

                 /*******************************
                 *    ABSTRACT EXPERIENCES      *
                 *******************************/

check_parent(parent_experience(Name), P, Env, Name) --> !,
    check_parent_name(Name, P, Env).
check_parent(parent_experience(Name, ForEach), P, _, Name) --> !,
    err(P, for_each_in_problem(Name, ForEach)).
check_parent(T, P, _, none) -->
    err(P, not_parent(T)).

check_parent_name(Name, P, Env) -->
    (   { experience_def(Env, Name, _) }
    ->  []
    ;   { arg_pos(P, 1, NP) },
        err(NP, unknown_parent(Name))
    ).

%   check_abstract_parent(+Term, +Pos, +Env, -Parent, -Unit)// : an abstract experience
%   has a row for each episode of its parent (Unit episode), or, with
%   parent_experience(Parent, for_each(Sub)), for each run of the sub-automaton Sub in
%   each episode of its raw parent (Unit for_each(Path)). A learning problem learns from
%   stored rows, which have no sub-automata: only abstract experiences take for_each.

check_abstract_parent(parent_experience(Name, ForEach), P, Env, Name, Unit) --> !,
    check_parent_name(Name, P, Env),
    { arg_pos(P, 2, FP) },
    check_for_each(ForEach, FP, Env, Name, Unit).
check_abstract_parent(T, P, Env, Name, episode) -->
    check_parent(T, P, Env, Name).

check_for_each(for_each(Sub), P, Env, Parent, Unit) --> !,
    (   { experience_def(Env, Parent, Def) }
    ->  for_each_sub(Def, Sub, P, Env, Parent, Unit)
    ;   { Unit = episode }                  % the unknown parent is reported already
    ).
check_for_each(T, P, _, Parent, episode) -->
    err(P, not_for_each(T, Parent)).

for_each_sub(raw(Root, _), Sub, P, _, _, Unit) --> !,
    { arg_pos(P, 1, SP) },
    check_sub(Sub, SP, Root, Node),
    {   Node \== none, resolve_sub(Root, Sub, path(Path, _))
    ->  Unit = for_each(Path)
    ;   Unit = episode
    }.
for_each_sub(_, Sub, P, Env, Parent, episode) -->
    { root_experience(Env, Parent, Raw) },
    err(P, for_each_of_abstract(Sub, Parent, Raw)).

%   check_derived_automaton(+Spec, +Pos, +Env, +Parent, -Bindings, -Begin, -End)//
%   Bindings, begin and end outputs form one sequential scope (let*): a name may use the
%   names bound before it, and var(Var, Phase) the data the parent records.

check_derived_automaton(with_binding(Bindings, Automaton), P, Env, Parent, Bs, Begin, End) --> !,
    { args_pos(P, [BP, AP]) },
    { scope_names(Bindings, Automaton, All) },
    list_items(Bindings, BP, with_binding, Pairs),
    expressions(Pairs, ctx(Env, Parent, All), [], Scope, Bs),
    derived_items(Automaton, AP, ctx(Env, Parent, All), Scope, Begin, End).
check_derived_automaton(Automaton, P, Env, Parent, [], Begin, End) -->
    { scope_names([], Automaton, All) },
    derived_items(Automaton, P, ctx(Env, Parent, All), [], Begin, End).

%   All the bindings Name = Expression of a scope, to tell "bound later" (or a cycle)
%   from "not bound at all".

scope_names(Bindings, Automaton, Defs) :-
    findall(N = E, ( member(N = E, Bindings)
                   ; Automaton = anonymous_automaton(Items), member(I, Items),
                     I =.. [_, L], is_list(L), member(N = E, L)
                   ), Defs).

derived_items(anonymous_automaton(Items), P, Ctx, Scope0, Begin, End) --> !,
    { arg_pos(P, 1, IP) },
    list_items(Items, IP, items(anonymous_automaton), Pairs),
    derived_item_list(Pairs, Ctx, Scope0, [], Found),
    { phase_list(begin, Found, Begin), phase_list(end, Found, End) }.
derived_items(Spec, P, _, _, [], []) -->
    err(P, unknown_derived_specification(Spec)).

derived_item_list([], _, _, Found, Found) --> [].
derived_item_list([Item-P|T], Ctx, Scope0, Found0, Found) -->
    derived_item(Item, P, Ctx, Scope0, Scope, Found0, Found1),
    derived_item_list(T, Ctx, Scope, Found1, Found).

derived_item(Item, P, _, Scope, Scope, Found, Found) -->
    { functor(Item, F, 1), memberchk(F-_, Found) }, !,
    err(P, given_twice(F)).
derived_item(rpl(_), P, _, Scope, Scope, Found, Found) --> !,
    err(P, rpl_in_abstract).
derived_item(Item, P, Ctx, Scope0, Scope, Found, [Phase-Bs|Found]) -->
    { Item =.. [Phase, Bindings], memberchk(Phase, [begin, end]) }, !,
    { arg_pos(P, 1, BP) },
    list_items(Bindings, BP, argument(Phase), Pairs),
    expressions(Pairs, Ctx, Scope0, Scope, Bs).
derived_item(Item, P, _, Scope, Scope, Found, Found) -->
    err(P, unknown_derived_item(Item)).

expressions([], _, Scope, Scope, []) --> [].
expressions([(Name = E)-P|T], Ctx, Scope0, Scope, [Name = E|Bs]) --> { atom(Name) }, !,
    { arg_pos(P, 2, EP) },
    check_expr(E, EP, Ctx, Scope0, Name),
    expressions(T, Ctx, [Name|Scope0], Scope, Bs).
expressions([B-P|T], Ctx, Scope0, Scope, Bs) -->
    err(P, not_binding(B)),
    expressions(T, Ctx, Scope0, Scope, Bs).

%   check_expr(+Expr, +Pos, +Ctx, +Scope, +Defining)// : Expr read by the one grammar of
%   expressions (expression.pl); the arguments of a function, an aggregate or if/3 are
%   checked by their kinds.

check_expr(E, P, Ctx, Scope, Defining) -->
    { expression_form(E, Form) },
    check_form(Form, E, P, Ctx, Scope, Defining).

check_form(name(E), _, P, ctx(_, outputs, _), Scope, Defining) -->
    { \+ memberchk(E, Scope), \+ constant_value(E, _) }, !,
    err(P, unknown_output_name(E, Defining, Scope)).
check_form(Form, E, P, ctx(_, outputs, _), _, Defining) -->
    { functor(Form, F, _), memberchk(F, [data, sub_data]) }, !,
    err(P, data_in_output(E, Defining)).
check_form(number(_), _, _, _, _, _) --> [].
check_form(symbol(_), _, _, _, _, _) --> [].
check_form(name(E), _, P, ctx(_, _, All), Scope, Defining) -->
    (   { memberchk(E, Scope) ; constant_value(E, _) }
    ->  []
    ;   { E == Defining }
    ->  err(P, cyclic_binding(E))
    ;   { member(E = Later, All), mentions(Later, Defining) }
    ->  err(P, cyclic_bindings(Defining, E))
    ;   { memberchk(E = _, All) }
    ->  err(P, bound_later(E, Defining))
    ;   err(P, undefined_variable(E, Defining))
    ).
check_form(data(Var, Phase), _, P, ctx(Env, Parent, _), _, _) -->
    (   { \+ data_phase(Phase) }
    ->  { arg_pos(P, 2, PP) },
        err(PP, unknown_phase(var(Var, Phase)))
    ;   { Phase == during, experience_def(Env, Parent, Def), Def \= raw(_, _) }
    ->  { arg_pos(P, 2, PP) },
        err(PP, during_of_abstract(Var, Parent))
    ;   { \+ experience_def(Env, Parent, _) }
    ->  []                                  % the unknown parent is reported already
    ;   { experience_def(Env, Parent, Def), def_records(Def, Phase, Var) }
    ->  []
    ;   { experience_def(Env, Parent, Def),
          findall(V, def_records(Def, Phase, V), Vs) },
        err(P, parent_does_not_record(Parent, Var, Phase, Vs))
    ).
check_form(sub_data(Var, Sub, Phase), _, P, Ctx, _, _) -->
    { args_pos(P, [_, SP, PP]) },
    { parent_root(Ctx, R) },
    (   { R = root(Root) }
    ->  check_sub(Sub, SP, Root, Node),
        (   { Node == none }
        ->  []
        ;   { \+ data_phase(Phase) }
        ->  err(PP, unknown_phase(var(Var, Sub, Phase)))
        ;   check_node_var(Node, Var, Phase, P, var(Var, Sub, Phase))
        )
    ;   { R = abstract(Parent) }
    ->  err(P, sub_automaton_of_abstract(var(Var, Sub, Phase), Parent))
    ;   []                                  % the unknown parent is reported already
    ).
check_form(call(Signature, _), E, P, Ctx, Scope, D) -->
    { functor(Signature, _, N) },
    check_arguments(1, N, Signature, E, P, Ctx, Scope, D).
check_form(comparison(_), E, P, _, _, D) -->
    err(P, comparison_as_value(E, D)).
check_form(unknown(F/N), _, P, _, _, D) -->
    { function_templates(F, Templates) },
    (   { Templates == [] }
    ->  err(P, unknown_function(F/N, D))
    ;   err(P, wrong_arity(F/N, D, Templates))
    ).
check_form(other, E, P, _, _, D) -->
    err(P, not_computable(E, D)).

check_arguments(I, N, _, _, _, _, _, _) --> { I > N }, !.
check_arguments(I, N, Signature, E, P, Ctx, Scope, D) -->
    { arg(I, Signature, Kind), argument_check(Kind, Check),
      arg(I, E, A), arg_pos(P, I, AP) },
    check_argument(Check, A, AP, E, Ctx, Scope, D),
    { I1 is I + 1 },
    check_arguments(I1, N, Signature, E, P, Ctx, Scope, D).

%   check_argument(+Check, +Arg, +Pos, +Expr, +Ctx, +Scope, +Defining)// : Arg of Expr is
%   of the kind Check (argument_check/2).

check_argument(expression, A, P, _, Ctx, Scope, D) -->
    check_expr(A, P, Ctx, Scope, D).
check_argument(condition, C, P, _, Ctx, Scope, D) -->
    check_test(C, P, Ctx, Scope, D).
check_argument(sub_automaton, Sub, P, E, Ctx, _, _) -->
    check_aggregate_sub(Sub, P, Ctx, E).
check_argument(sub_data, A, P, E, Ctx, Scope, D) -->
    (   { A = var(_, _, _) }
    ->  check_expr(A, P, Ctx, Scope, D)
    ;   err(P, not_sub_data(E))
    ).
check_argument(position, N, P, _, _, _, _) -->
    (   { integer(N), N >= 1 }
    ->  []
    ;   err(P, not_position(N))
    ).

%   check_test(+Condition, +Pos, +Ctx, +Scope, +Defining)// : the condition of if/3.

check_test(C, P, Ctx, Scope, D) -->
    { condition_form(C, Form) },
    check_test_form(Form, C, P, Ctx, Scope, D).

check_test_form(and(A, B), _, P, Ctx, Scope, D) -->
    check_test_args([A, B], P, Ctx, Scope, D).
check_test_form(or(A, B), _, P, Ctx, Scope, D) -->
    check_test_args([A, B], P, Ctx, Scope, D).
check_test_form(not(A), _, P, Ctx, Scope, D) -->
    check_test_args([A], P, Ctx, Scope, D).
check_test_form(comparison(_, A, B), _, P, Ctx, Scope, D) -->
    { args_pos(P, [AP, BP]) },
    check_expr(A, AP, Ctx, Scope, D),
    check_expr(B, BP, Ctx, Scope, D).
check_test_form(other, C, P, _, _, _) -->
    err(P, unknown_test(C)).

check_test_args(Cs, P, Ctx, Scope, D) -->
    { length(Cs, N), numlist(1, N, Is), maplist(arg_pos(P), Is, Ps) },
    check_tests(Cs, Ps, Ctx, Scope, D).

check_tests([], [], _, _, _) --> [].
check_tests([C|Cs], [P|Ps], Ctx, Scope, D) -->
    check_test(C, P, Ctx, Scope, D),
    check_tests(Cs, Ps, Ctx, Scope, D).

%   check_aggregate_sub(+Sub, +Pos, +Ctx, +Expr)// : the sub-automaton whose runs Expr
%   ranges over; abstraction.pl computes the body once per run, its var(_, Sub, _) then
%   meaning that run.

check_aggregate_sub(Sub, P, Ctx, E) -->
    { parent_root(Ctx, R) },
    (   { R = root(Root) }
    ->  check_sub(Sub, P, Root, _)
    ;   { R = abstract(Parent) }
    ->  err(P, sub_automaton_of_abstract(E, Parent))
    ;   []
    ).

%   parent_root(+Ctx, -Result): Result is root(Root), the automaton of the raw parent,
%   abstract(Parent) when the parent is abstract and so has no sub-automata, or none for
%   an unknown parent (reported already).

parent_root(ctx(Env, Parent, _), R) :-
    (   experience_def(Env, Parent, Def)
    ->  (   Def = raw(Root, _)
        ->  R = root(Root)
        ;   R = abstract(Parent)
        )
    ;   R = none
    ).

%   mentions(+Expr, +Name): Name occurs in Expr as a name.

mentions(E, Name) :- E == Name, !.
mentions(E, Name) :- compound(E), E =.. [_|Args], member(A, Args), mentions(A, Name), !.

%   def_records(+Def, ?Phase, ?Var): the data an experience records.

def_records(Def, Phase, Var) :-
    def_phase(Def, Phase, List),
    member(Var = _, List).
def_records(raw(_, handling(Rules, _)), end, Var) :-    % end data a reaction adds
    member((_ -> keep(Edits)), Rules),
    member(Edit, Edits),
    ( Edit = add(Var = _) ; Edit = replace(Var = _) ).

def_phase(raw(node(_, _, Begin, _, _, _, _), _), begin, Begin).
def_phase(raw(node(_, _, _, End, _, _, _), _), end, End).
def_phase(raw(node(_, _, _, _, During, _, _), _), during, During).
def_phase(abstract(_, _, Begin, _, _, _), begin, Begin).
def_phase(abstract(_, _, _, End, _, _), end, End).
def_phase(problem(_, _, Begin, _, _, _, _, _, _), begin, Begin).
def_phase(problem(_, _, _, End, _, _, _, _, _), end, End).

check_class_options(Options, P, Class) -->
    list_items(Options, P, options, Pairs),
    class_options(Pairs, Classes),
    (   { Classes = [Class|_] }
    ->  []
    ;   { Class = class(none, []) },
        (   { member(O-_, Pairs), functor(O, experience_class, _) }
        ->  []                              % a malformed one is reported already
        ;   err(P, no_experience_class)
        )
    ).

class_options([], []) --> [].
class_options([experience_class(C, Os)-P|T], [class(C, Os)|Cs]) --> { atom(C), is_list(Os) }, !,
    check_class_files(Os, P),
    class_options(T, Cs).
class_options([O-P|T], Cs) -->
    err(P, unknown_class_option(O)),
    class_options(T, Cs).

%   Files a spec names stay inside the output folder: the file options of a class
%   (database(File), file(File)) and the file an experience's name makes for the classes
%   that store in a file named after it are relative names without `..`. Python's
%   experience classes refuse the same when they open a file.

check_class_files([], _) --> [].
check_class_files([O|Os], P) -->
    (   { compound(O), O =.. [Key, File], memberchk(Key, [database, file]) }
    ->  (   { outside_file(File, Why) }
        ->  err(P, file_outside(O, Why))
        ;   { kept_target(File, Kept) }
        ->  err(P, kept_file(O, Kept))
        ;   []
        )
    ;   []
    ),
    check_class_files(Os, P).

check_name_file(Name, P, class(Class, Options)) -->
    (   { named_file_class(Class, Option, Suffix), \+ ( member(O, Options), functor(O, Option, 1) ) }
    ->  (   { outside_file(Name, Why) }
        ->  err(P, name_file_outside(Name, Class, Option, Why))
        ;   { atom(Name), atom_concat(Name, Suffix, File), kept_target(File, Kept) }
        ->  err(P, name_file_kept(Name, Class, Option, File, Kept))
        ;   []
        )
    ;   []
    ).

%   An SQLite table takes at most 2000 columns (SQLITE_MAX_COLUMN as SQLite is built by
%   default); a database_experience table has one a variable besides run, task,
%   episode_begin, episode_end and provenance.

check_table_columns(Begin, End, class(database_experience, _), P) -->
    { is_list(Begin), is_list(End), length(Begin, NB), length(End, NE), N is NB + NE,
      max_table_variables(Max), N > Max }, !,
    err(P, too_many_columns(N, Max)).
check_table_columns(_, _, _, _) --> [].

max_table_variables(1995).

%   named_file_class(?Class, ?Option, ?Suffix): the class, its option that names the file, and
%   the suffix of the file the experience's name makes without it (as Python's classes do).

named_file_class(database_experience, database, '.sqlite').
named_file_class(weka_experience, none, '.arff').
named_file_class(csv_experience, file, '.csv').
named_file_class(mcap_experience, file, '.mcap').
named_file_class(parquet_experience, file, '.parquet').

%   kept_target(+File, -Kept): File, a name inside the output folder, is or lies inside one
%   roll keeps there itself (kept_file/2), or is one of its lock and temporary files (.NAME.lock,
%   .NAME.partial, .NAME.XXXX.tmp); Kept names it. An experience class storing there would
%   destroy it, or be destroyed by it.

kept_target(File, Kept) :-
    atom_string(File, S),
    split_string(S, "/\\", "", Parts0),
    exclude([Part]>>memberchk(Part, ["", "."]), Parts0, [First|_]),
    (   kept_file(Name, What), atom_string(Name, First)
    ->  Kept = kept(Name, What)
    ;   sub_string(First, 0, 1, _, "."),
        member(End, [".lock", ".partial", ".tmp"]), string_concat(_, End, First)
    ->  Kept = kept(First, roll_own_file)
    ).

%   kept_file(?Name, ?What): the files and folders roll keeps in a run folder (roll run) or a
%   store folder (roll observe --out, roll learn).

kept_file('events.mcap', run_log).
kept_file('summary.json', run_summary).
kept_file('runs.json', runs_list).
kept_file('runs.json.partial', runs_list).
kept_file(models, models).
kept_file('history.jsonl', history).
kept_file(report, report).

%   outside_file(+File, -Why): File, a file name, would not stay inside the output folder.

outside_file(File, Why) :-
    (   \+ ( atom(File) ; string(File) )
    ->  Why = not_text
    ;   atom_string(File, S),
        split_string(S, "/\\", "", Parts),
        (   S == ""
        ->  Why = empty
        ;   ( sub_string(S, 0, 1, _, First), memberchk(First, ["/", "\\", "~"])
            ; sub_string(S, 1, 1, _, ":") )
        ->  Why = absolute
        ;   memberchk("..", Parts)
        ->  Why = up
        ;   string_code(_, S, C), ( C < 32 ; C == 127 )
        ->  Why = control
        ;   ( string_length(S, L), L > 1024 ; member(Part, Parts), string_length(Part, PL), PL > 255 )
        ->  Why = too_long
        )
    ).

                 /*******************************
                 *      LEARNING PROBLEMS       *
                 *******************************/

%   The learning problem classes (paper, 5.1): function(Signature), Signature one of
%     model(Routine, Kind)                      a prediction model (Kind success: a probability)
%     decision(Routine, Parameter, [Alt, ...])  which alternative Routine's Parameter takes
%     parameterisation(Routine)                 the parameters Routine is called with
%     control(Routine)                          the commands of a control loop, every tick
%     Name(Routine, Arg, ...)                   a class a user added (add_problem_class/2)
%   The problem's id joins the signature's atoms and its name: go2pose_time_model,
%   pick_up_arm_decision, bezier_parameterisation, drive_control.

:- dynamic user_problem_class/2.        % user_problem_class(Name, Arity)

%!  problem_class(?Name, ?Arity) is nondet.
%
%   Name/Arity is a learning problem class: built in, or added by add_problem_class/2.

problem_class(model, 2).
problem_class(decision, 3).
problem_class(parameterisation, 1).
problem_class(control, 1).
problem_class(Name, Arity) :-
    user_problem_class(Name, Arity),
    \+ builtin_problem_class(Name).

builtin_problem_class(Name) :- memberchk(Name, [model, decision, parameterisation, control]).

%!  add_problem_class(+Name, +Arity) is det.
%
%   Specs may write function(Name(Routine, Arg, ...)) with Arity arguments from now on
%   (roll_learn.problem_classes.register_problem_class says how its result is used).

add_problem_class(Name, Arity) :-
    must_be(atom, Name),
    must_be(positive_integer, Arity),
    (   builtin_problem_class(Name)
    ->  permission_error(redefine, problem_class, Name)
    ;   retractall(user_problem_class(Name, _)),
        assertz(user_problem_class(Name, Arity))
    ).

%   signature_id(+Signature, -Id): the id of the problem learning Signature, its atoms
%   before its name (lists of alternatives left out).

signature_id(S, Id) :-
    compound(S),
    compound_name_arguments(S, Name, Args),
    include(atom, Args, Atoms),
    Atoms \== [],
    append(Atoms, [Name], Parts),
    atomic_list_concat(Parts, '_', Id).

check_function(function(S), P, Env, Id) --> !,
    check_signature_name(S, P, Env, Id).
check_function(F, P, _, none) -->
    err(P, unknown_problem_function(F)).

%   check_signature_name(+Signature, +Pos, +Env, -Id)// : the signature of function(S) at
%   Pos, and the name it gives (none when it is wrong), new in Env.

check_signature_name(S, P, Env, Id) -->
    { arg_pos(P, 1, SP) },
    check_signature(S, SP),
    (   { signature_id(S, Id0) }
    ->  { Id = Id0 },
        check_new_name(Id, P, Env)
    ;   { Id = none }
    ).

check_signature(S, P) --> { compound(S), compound_name_arity(S, Name, N), problem_class(Name, N) }, !,
    { S =.. [_, Routine|Args] },
    (   { atom(Routine) }
    ->  check_signature_args(Name, Args, S, P)
    ;   err(P, routine_not_atom(S))
    ).
check_signature(S, P) -->
    { findall(N/A, problem_class(N, A), Classes) },
    err(P, unknown_problem_class(S, Classes)).

check_signature_args(model, [Kind], S, P) --> !,
    (   { atom(Kind) } -> [] ; err(P, signature_arg_not_atom(S, Kind)) ).
check_signature_args(decision, [Parameter, Alts], S, P) --> !,
    (   { \+ atom(Parameter) }
    ->  err(P, signature_arg_not_atom(S, Parameter))
    ;   check_alternatives(Alts, S, P)
    ).
check_signature_args(_, Args, S, P) -->
    (   { member(A, Args), \+ atomic(A) }
    ->  err(P, signature_arg_not_atom(S, A))
    ;   []
    ).

check_alternatives(Alts, S, P) -->
    (   { is_list(Alts), Alts = [_, _|_], maplist(atomic, Alts), sort(Alts, Sorted), same_length(Sorted, Alts) }
    ->  []
    ;   err(P, not_alternatives(S, Alts))
    ).

%   check_class_outputs(+Function, +Outs, +Pos)// : a decision and a success probability
%   give one answer, so their model learns one output.

check_class_outputs(function(S), outs(Learned, _), P) -->
    { one_output_class(S, What), Learned = [_, _|_] }, !,
    err(P, one_output(What, Learned)).
check_class_outputs(_, _, _) --> [].

one_output_class(decision(_, _, _), decision).
one_output_class(model(_, success), success).

%   A decision_function chooses among alternatives with a prediction model learned apart:
%       decision_function(function(decision(pick_up, arm, [left, right])),
%                         minimise(model(pick_up, time))).

check_rule_function(function(S), P, Env, Id, S) --> { S = decision(_, _, _) }, !,
    check_signature_name(S, P, Env, Id).
check_rule_function(F, P, _, none, none) -->
    err(P, not_decision_signature(F)).

check_criterion(C, _, criterion(Goal, model(R, K))) -->
    { C =.. [Goal, model(R, K)], memberchk(Goal, [minimise, maximise]), atom(R), atom(K) }, !.
check_criterion(C, P, none) -->
    err(P, not_criterion(C)).

check_use_experience(use_experience(ParentTerm, Spec, Options), P, Env, Parent, Bs, Begin, End, Class) --> !,
    { args_pos(P, [PP, SP, OP]) },
    check_parent(ParentTerm, PP, Env, Parent),
    check_derived_automaton(Spec, SP, Env, Parent, Bs, Begin, End),
    check_class_options(Options, OP, Class),
    check_table_columns(Begin, End, Class, SP).
check_use_experience(U, P, _, none, [], [], [], class(none, [])) -->
    err(P, not_use_experience(U)).

check_system(learning_system(S, Os), _, system(S, Os)) --> { atom(S), is_list(Os) }, !.
check_system(T, P, system(none, [])) -->
    err(P, not_learning_system(T)).

%   The input conversion names the raw experience at the root of the parent chain, and
%   which of its begin variables a call of the model sets from the routine's arguments.

check_input(input_conversion(generate(In)), P, Env, Parent, Input) --> !,
    { args_pos(P, [GP]), args_pos(GP, [InP]) },
    check_in_experience(In, InP, Env, Parent, Raw),
    { Input = input(Raw, []) }.
check_input(input_conversion(generate(In, set_var(V), to(To))), P, Env, Parent, Input) --> !,
    { args_pos(P, [GP]), args_pos(GP, [InP, VP, ToP]) },
    check_in_experience(In, InP, Env, Parent, Raw),
    check_set_var(set_var(V)-to(To), VP, ToP, Env, Raw, SetVar),
    { Input = input(Raw, SetVar) }.
check_input(input_conversion(generate(In, Sets)), P, Env, Parent, Input) --> { is_list(Sets) }, !,
    { args_pos(P, [GP]), args_pos(GP, [InP, SP]) },
    check_in_experience(In, InP, Env, Parent, Raw),
    list_items(Sets, SP, set_vars, Pairs),
    set_vars(Pairs, Env, Raw, SetVars),
    { Input = input(Raw, SetVars) }.
check_input(T, P, _, _, input(none, [])) -->
    err(P, not_input_conversion(T)).

check_in_experience(in_experience(Raw), P, Env, Parent, Raw) --> !,
    (   { lookup(Env, Raw, raw(_, _)) }
    ->  (   { \+ root_experience(Env, Parent, _) ; root_experience(Env, Parent, Raw) }
        ->  []
        ;   { root_experience(Env, Parent, Root) },
            err(P, not_root_experience(Raw, Parent, Root))
        )
    ;   err(P, not_raw_experience(Raw))
    ).
check_in_experience(T, P, _, _, none) -->
    err(P, not_in_experience(T)).

root_experience(Env, Name, Root) :-
    experience_def(Env, Name, Def),
    (   Def = raw(_, _)
    ->  Root = Name
    ;   Def = abstract(Parent, _, _, _, _, _),
        root_experience(Env, Parent, Root)
    ).

set_vars([], _, _, []) --> [].
set_vars([(SV-To)-P|T], Env, Raw, Out) --> !,
    { args_pos(P, [VP, ToP]) },
    check_set_var(SV-To, VP, ToP, Env, Raw, One),
    { append(One, Out1, Out) },
    set_vars(T, Env, Raw, Out1).
set_vars([X-P|T], Env, Raw, Out) -->
    err(P, not_set_var_pair(X)),
    set_vars(T, Env, Raw, Out).

check_set_var(set_var(V)-to(arg(A)), VP, _, Env, Raw, [V-A]) --> { atom(V), atom(A) }, !,
    (   { lookup(Env, Raw, Def), \+ def_records(Def, begin, V) }
    ->  { findall(B, def_records(Def, begin, B), Bs) },
        err(VP, set_var_not_recorded(Raw, V, Bs))
    ;   []
    ).
check_set_var(SV-To, VP, _, _, _, []) -->
    err(VP, not_set_var(SV, To)).

%   check_output(+Output, +Pos, +Env, +End, -Outs)// : Outs is outs(Learned, Results):
%   Learned the end variables the model learns, in end order; Results [] when the function
%   returns them as they are, else the list Name-Expression of output_conversion([Name =
%   Expression, ...]) (the paper's back transformation, 5.3), each Expression over them.

check_output(output_conversion(Out), P, _, End, outs(Outs, [])) --> { atom(Out) }, !,
    check_output_names([Out], P, End, Outs).
check_output(output_conversion(Out), P, Env, End, Outs) --> { is_list(Out), Out \== [] }, !,
    { arg_pos(P, 1, LP) },
    list_items(Out, LP, outputs, Pairs),
    (   { maplist([V-_]>>atom(V), Pairs) }
    ->  { Outs = outs(Learned, []) },
        check_output_names(Out, P, End, Learned)
    ;   output_results(Pairs, Env, End, Results),
        { findall(V, ( member(V = _, End), member(_-E, Results), mentions(E, V) ), Vs0),
          list_to_set(Vs0, Learned),
          Outs = outs(Learned, Results) }
    ).
check_output(output_conversion(_), P, _, _, outs([], [])) --> !,
    err(P, no_output_var).
check_output(T, P, _, _, outs([], [])) -->
    err(P, not_output_conversion(T)).

check_output_names(Names, P, End, Outs) -->
    { include([V]>>(\+ memberchk(V = _, End)), Names, Unknown) },
    (   { Unknown == [] }
    ->  { Outs = Names }
    ;   { findall(V, member(V = _, End), Vs), Outs = [] },
        err(P, unknown_output(Unknown, Vs))
    ).

output_results([], _, _, []) --> [].
output_results([V-VP|T], Env, End, [V-V|Rs]) --> { atom(V) }, !,
    (   { memberchk(V = _, End) }
    ->  []
    ;   { findall(X, member(X = _, End), Xs) },
        err(VP, unknown_output([V], Xs))
    ),
    output_results(T, Env, End, Rs).
output_results([(N = E)-RP|T], Env, End, [N-E|Rs]) --> { atom(N) }, !,
    { arg_pos(RP, 2, EP), findall(X, member(X = _, End), Xs) },
    check_expr(E, EP, ctx(Env, outputs, []), Xs, N),
    output_results(T, Env, End, Rs).
output_results([X-XP|T], Env, End, Rs) -->
    err(XP, not_output_item(X)),
    output_results(T, Env, End, Rs).

                 /*******************************
                 *          POSITIONS           *
                 *******************************/

%   err(+Pos, +Mistake)// : notes the mistake at Pos.

err(Pos, Mistake) -->
    [ at(Pos, Mistake) ].

pos_from(Pos, From) :- arg(1, Pos, From).

%   arg_pos(+Pos, +N, -ArgPos): the position of the N-th argument, or the whole term's
%   position when positions are not known (never fails, so messages always get a line).

arg_pos(parentheses_term_position(_, _, P), N, AP) :- !, arg_pos(P, N, AP).
arg_pos(term_position(_, _, _, _, Args), N, AP) :- nth1(N, Args, AP0), !, AP = AP0.
arg_pos(P, _, P).

args_pos(P, Ps) :-
    length(Ps, N), numlist(1, N, Is),
    maplist(arg_pos(P), Is, Ps).

%   list_items(+List, +Pos, +What, -Pairs)// : the elements of List paired with their
%   positions; an error if List is not a proper list.

list_items(List, P, _, Pairs) --> { is_list(List) }, !,
    { list_positions(P, List, Ps), maplist([X, XP, X-XP]>>true, List, Ps, Pairs) }.
list_items(X, P, What, []) -->
    err(P, not_list(What, X)).

list_positions(parentheses_term_position(_, _, P), L, Ps) :- !, list_positions(P, L, Ps).
list_positions(list_position(_, _, Ps0, _), L, Ps) :- length(L, N), length(Ps0, N), !, Ps = Ps0.
list_positions(P, L, Ps) :- maplist([_, P]>>true, L, Ps).

%   sub_pos(+Term, +Pos, -Sub, -SubPos): every subterm with its position.

sub_pos(T, P, T, P).
sub_pos(T, P0, S, SP) :-
    compound(T),
    unparen(P0, P),
    (   P = list_position(_, _, Ps, TailP)
    ->  list_elems(T, Ps, TailP, Pairs)
    ;   P = brace_term_position(_, _, AP)
    ->  arg(1, T, A), Pairs = [A-AP]
    ;   P = term_position(_, _, _, _, APs)
    ->  T =.. [_|Args], maplist([A, AP, A-AP]>>true, Args, APs, Pairs)
    ;   Pairs = []
    ),
    member(A-AP, Pairs),
    sub_pos(A, AP, S, SP).

unparen(parentheses_term_position(_, _, P0), P) :- !, unparen(P0, P).
unparen(P, P).

list_elems(T, [], TailP, Pairs) :- !,
    (   TailP == none -> Pairs = [] ; Pairs = [T-TailP] ).
list_elems([H|T], [HP|TP], TailP, [H-HP|Pairs]) :-
    list_elems(T, TP, TailP, Pairs).

                 /*******************************
                 *           QUERIES            *
                 *******************************/

%!  experience_name(?Kind, ?Name) is nondet.
%
%   Name is an experience of the loaded specs, Kind raw or abstract, in definition order.

experience_name(Kind, Name) :-
    spec(Name, Def, _),
    experience_form(Def),
    functor(Def, Kind, _).

%!  spec_names(-Names) is det.
%
%   Names of all experiences and learning problems, in definition order.

spec_names(Names) :-
    findall(N, ( spec(N, _, _), atom(N) ), Names).   % not the fluent(F) declarations

%!  spec_source(?Name, ?File, ?Line) is nondet.
%
%   Spec Name is defined in File by the term that begins on Line.

spec_source(Name, File, Line) :-
    spec_line(Name, File, Line).

%!  spec_file(?Name, ?File) is nondet.
%
%   Spec Name was loaded from File.

spec_file(Name, File) :-
    spec(Name, _, File).

%!  experience_info(+Name, -Info) is det.
%
%   Info describes experience Name: raw(Anchor) or abstract(Parent, ClassName,
%   ClassOptions, BeginVars, EndVars). Throws an existence error if there is no experience
%   Name. Apply py_value/2 to send Info to Python.

experience_info(Name, Info) :-
    (   spec(Name, Def, _), experience_form(Def)
    ->  info(Def, Info)
    ;   existence_error(experience, Name)
    ).

info(raw(node(_, Anchor, _, _, _, _, _), _), raw(Anchor)).
info(abstract(Parent, _, Begin, End, class(C, Os), _), abstract(Parent, C, Os, Bs, Es)) :-
    names(Begin, Bs),
    names(End, Es).

names(Bindings, Names) :- maplist([N = _, N]>>true, Bindings, Names).

%!  abstract_experiences_of(+Parent, -Names) is det.
%
%   Names are the abstract experiences whose parent is Parent, in definition order.

abstract_experiences_of(Parent, Names) :-
    findall(N, spec(N, abstract(Parent, _, _, _, _, _), _), Names).

%!  learning_problem_info(+Id, -Info) is det.
%
%   Info is problem(ParentExperience, InputVars, OutputVars, System, SystemOptions,
%   ClassName, ClassOptions): InputVars the begin variables of the learning problem,
%   OutputVars those of its output conversion (else its end variables). Throws an
%   existence error for an unknown Id. Apply py_value/2 to send Info to Python.

learning_problem_info(Id, Info) :-
    (   spec(Id, problem(Parent, _, Begin, End, class(C, COs), system(S, SOs), _, outs(Outs, _), _), _)
    ->  names(Begin, Inputs),
        (   Outs == [] -> names(End, Outputs) ; Outputs = Outs ),
        Info = problem(Parent, Inputs, Outputs, S, SOs, C, COs)
    ;   existence_error(learning_problem, Id)
    ).

%!  raw_experience_def(?Name, ?Anchor, ?Begin, ?End, ?Rules) is nondet.
%
%   Raw experience Name: its anchor, begin and end data (lists Var = Source) and its
%   experience handling rules (Condition -> Reaction).

raw_experience_def(Name, Anchor, Begin, End, Rules) :-
    spec(Name, raw(node(_, Anchor, Begin, End, _, _, _), handling(Rules, _)), _).

%!  raw_automaton_def(?Name, ?Root, ?Handling) is nondet.
%
%   The whole automaton of raw experience Name: Root is node(Name, Anchor, Begin, End,
%   During, Subs, Order) with Subs the sub-automata as nodes of the same shape, Order
%   `none` or the list of sub-automaton names whose runs must come in that order;
%   Handling is handling(Rules, Uninteresting), Uninteresting a list Name-Condition.

raw_automaton_def(Name, Root, Handling) :-
    spec(Name, raw(Root, Handling), _).

%!  sub_automaton_path(+RawExperience, +Sub, -Path) is semidet.
%
%   Path, a list of names from the root's sub-automata down, is the sub-automaton of
%   RawExperience that Sub (a name or a path) addresses. Fails for an unknown or
%   ambiguous Sub, which spec loading refuses.

sub_automaton_path(Raw, Sub, Path) :-
    raw_automaton_def(Raw, Root, _),
    resolve_sub(Root, Sub, path(Path, _)).

%!  learning_problem_function(?Id, ?Routine, ?Kind) is nondet.
%
%   Learning problem Id learns the Kind model of Routine (function(model(Routine, Kind))).

learning_problem_function(Id, Routine, Kind) :-
    spec(Id, problem(_, _, _, _, _, _, _, _, function(model(Routine, Kind))), _).

%!  learning_problem_class(?Id, ?Signature) is nondet.
%
%   Learning problem Id learns a function of the class Signature names (model(Routine,
%   Kind), decision(Routine, Parameter, Alternatives), parameterisation(Routine),
%   control(Routine) or a class added with add_problem_class/2), the routine first.

learning_problem_class(Id, Signature) :-
    spec(Id, problem(_, _, _, _, _, _, _, _, function(Signature)), _).

%!  learning_problem_results(+Id, -Results) is semidet.
%
%   Results, a list Name-Expression in the order of the output conversion, are what the
%   function of learning problem Id returns, computed from the outputs its model learns;
%   Name-Name for an output returned as it is learned.

learning_problem_results(Id, Results) :-
    spec(Id, problem(_, _, _, End, _, _, _, outs(Outs, Results0), _), _),
    (   Results0 == []
    ->  (   Outs == [] -> names(End, Names) ; Names = Outs ),
        maplist([N, N-N]>>true, Names, Results)
    ;   Results = Results0
    ).

%!  decision_rule(?Id, ?Rule) is nondet.
%
%   The decision_function/2 Id: Rule is rule(decision(Routine, Parameter, Alternatives),
%   Goal, model(ModelRoutine, Kind)), Goal minimise or maximise: the alternative for which
%   the prediction model gives the least or the most.

decision_rule(Id, rule(Signature, Goal, Model)) :-
    spec(Id, rule(Signature, criterion(Goal, Model)), _).

%!  derived_def(?Name, ?Parent, ?Bindings, ?Begin, ?End) is nondet.
%
%   Name is an abstract experience or a learning problem computed from the data of
%   experience Parent, by the sequential bindings Bindings, Begin and End (lists Name =
%   Expression).

derived_def(Name, Parent, Bindings, Begin, End) :-
    spec(Name, Def, _),
    derived(Def, Parent, Bindings, Begin, End).

%!  derived_program(?Name, ?Steps) is nondet.
%
%   The derived spec Name (derived_def/5) compiled: Steps, in order, are step(Phase, Var,
%   Program), Phase bind (with_binding), begin or end, Program the expression of Var as
%   roll_expression:compile_expression/3 gives it.

derived_program(Name, Steps) :-
    program(Name, Steps).

derived(abstract(P, Bs, B, E, _, _), P, Bs, B, E).
derived(problem(P, Bs, B, E, _, _, _, _, _), P, Bs, B, E).

%!  derived_unit(+Name, -Unit) is semidet.
%
%   What a row of the derived spec Name stands for: `episode`, one episode of its parent,
%   or for_each(Path), one run of the sub-automaton at Path (a list of names from the
%   root's sub-automata down) in an episode of its raw parent. Fails for an unknown Name.

derived_unit(Name, Unit) :-
    spec(Name, Def, _),
    (   Def = abstract(_, _, _, _, _, Unit0)
    ->  Unit = Unit0
    ;   derived(Def, _, _, _, _)
    ->  Unit = episode
    ).

%!  problem_input(+Id, -RawExperience, -SetVars) is semidet.
%
%   The input conversion of learning problem Id: the raw experience at the root of its
%   chain and the list Var-Arg of its begin variables set from the routine's arguments.

problem_input(Id, Raw, SetVars) :-
    spec(Id, problem(_, _, _, _, _, _, input(Raw, SetVars), _, _), _).
