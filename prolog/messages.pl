:- module(roll_messages,
          [ message_text/2,             % +Message, -Text
            nearest_name/3              % +Name, +Candidates, -Near
          ]).
:- autoload(library(apply), [maplist/3]).
:- autoload(library(lists), [append/3, member/2, nth1/3, numlist/3, reverse/2, max_member/2]).
:- autoload(library(aggregate), [aggregate_all/3]).
:- autoload(library(isub), [isub/4]).
:- use_module(expression, [expression_signature/2, function_templates/2]).
:- use_module(invariant, [comparison_op/1]).

/** <module> What roll says: message terms and their English text

The mistakes that spec loading finds are message terms roll_spec(Mistake), whose English
text is written once, in the prolog:message//1 clauses below; the errors that evaluation
throws are library(error) terms, with SWI-Prolog's texts. Either is turned into a string in
one place, message_text/2, so that the text of a term is the same whether it is printed,
returned to Python or put in a refused row:

    ?- message_text(roll_spec(unknown_anchor(routine_exec(go))), S).
    S = "unknown anchor routine_exec(go): write rpl(routine_execution(Name)), ...".

Every text says what is wrong and what to write instead.
*/

%!  message_text(+Message, -Text) is det.
%
%   Text, a string, is what print_message/2 would print for Message (any message or error
%   term: roll's, SWI-Prolog's, a user's), without the prefix of its kind; the term itself
%   when its text cannot be made (a message hook that throws).

message_text(Message, Text) :-
    catch(message_to_string(Message, Text), _, fail), !.
message_text(Message, Text) :-       % a message hook that fails or throws must not lose the error
    format(string(Text), "~q", [Message]).

:- multifile prolog:message//1.

prolog:message(roll_spec(Mistake)) -->
    mistake(Mistake).

:- multifile prolog:error_message//1.

prolog:error_message(roll_evaluation_limit(Kind, Limit, Spec)) -->
    { limit_text(Kind, Limit, Text) },
    [ "computing ~q went beyond its limit of ~w: simplify the abstraction, or raise the bound with roll_abstraction:set_evaluation_limit(~w, Limit)"-[Spec, Text, Kind] ].

prolog:error_message(existence_error(Kind, Name)) -->
    { memberchk(Kind-Words, [experience-"experience", raw_experience-"raw experience"]), atom(Name),
      findall(E, known_experience(Kind, E), Known), Known \== [],
      atomic_list_concat(Known, ', ', Listed) },
    (   { Kind == raw_experience, known_experience(experience, Name) }
    ->  [ "~q is an abstract experience, not a raw one: the raw experiences are ~w"-[Name, Listed] ]
    ;   [ "no ~w ~q in the specs loaded"-[Words, Name] ],
        (   { nearest_name(Name, Known, Near) } -> [ " (did you mean ~q?)"-[Near] ] ; [] ),
        [ ": they define ~w"-[Listed] ]
    ).

%   known_experience(+Kind, -Experience): an experience of the loaded specs, of Kind
%   experience (raw or abstract) or raw_experience.

known_experience(experience, E) :-
    catch(roll_spec:experience_name(_, E), _, fail).
known_experience(raw_experience, E) :-
    catch(roll_spec:experience_name(raw, E), _, fail).

prolog:error_message(roll_output_error(Phase, Name, Error)) -->
    [ "computing ~w (~w data): "-[Name, Phase] ],
    output_error_text(Error).

%   Arithmetic errors in words, what else SWI-Prolog says of the error.

output_error_text(error(evaluation_error(What), _)) -->
    { evaluation_error_text(What, Text) }, !,
    [ "~w"-[Text] ].
output_error_text(Error) -->
    '$messages':translate_message(Error).

evaluation_error_text(zero_divisor, "a division by zero").
evaluation_error_text(undefined, "an undefined result (such as 0/0, or the logarithm of 0)").
evaluation_error_text(float_overflow, "a number too large for a float").
evaluation_error_text(float_underflow, "a number too small for a float").
evaluation_error_text(float_undefined, "an undefined float result").

limit_text(seconds, S, T) :- format(string(T), "~w s", [S]).
limit_text(inferences, N, T) :- format(string(T), "~D inferences", [N]).
limit_text(stack_bytes, B, T) :- MB is B // 1 048 576, format(string(T), "~D MB of stack (a number too big, or a term too large)", [MB]).

                 /*******************************
                 *     READING A SPEC FILE      *
                 *******************************/

mistake(no_spec_file(File)) -->
    [ "cannot read ~w: give the path of an existing spec file"-[File] ].
mistake(unreadable(Error)) -->
    [ "cannot read the file: "-[] ],
    '$messages':translate_message(Error).
mistake(syntax_error(What)) -->
    { syntax_name(What, Name),
      (   syntax_hint(Name, Hint) -> true ; Hint = "check the term near this place" ) },
    [ "syntax error (~w): ~w"-[Name, Hint] ].
mistake(anonymous_variable) -->
    [ "_ is an anonymous Prolog variable: write a name (an atom) or a value here"-[] ].
mistake(prolog_variable(Name)) -->
    { downcase_atom(Name, Lower) },
    [ "~w is a Prolog variable (it starts with a capital or _): names in specs are atoms, write ~q or '~w'"-
      [Name, Lower, Name] ].
mistake(directive) -->
    [ "directives are not allowed in spec files: write only raw_experience/3, abstract_experience/4, learning_problem/5, decision_function/2 and fluent/1 terms"-[] ].
mistake(ros2(Mistake)) -->
    roll_ros2_mapping:ros2_mistake(Mistake).
mistake(unknown_term(Name/Arity)) -->
    [ "unknown spec term ~q/~w: write raw_experience(Name, anonymous_automaton(Items), Options), abstract_experience(Name, parent_experience(Parent), Spec, Options) or learning_problem(function(model(Routine, Kind)), use_experience(...), learning_system(System, Options), input_conversion(...), output_conversion(Var)) or decision_function(function(decision(Routine, Parameter, [Alternative, ...])), minimise(model(Routine, Kind)))"-
      [Name, Arity] ].
mistake(name_not_atom(Name)) -->
    [ "the name ~q is not an atom: write a lower-case name such as my_experience"-[Name] ].
mistake(defined_twice(Name)) -->
    [ "~q is defined twice in this file: rename one of them"-[Name] ].
mistake(defined_elsewhere(Name, File)) -->
    [ "~q is already defined in ~w: rename it here or there"-[Name, File] ].
mistake(not_list(What, Found)) -->
    list_of(What),
    [ " must be a list [...], found ~q"-[Found] ].
mistake(given_twice(Item)) -->
    [ "~w(...) is given twice: merge them into one"-[Item] ].

                 /*******************************
                 *       RAW EXPERIENCES        *
                 *******************************/

mistake(no_anchor) -->
    [ "anonymous_automaton has no anchor: add rpl(routine_execution(Name)), rpl(goal_achievement(Goal)), rpl(tagged(Tag)) or environment(Invariant)"-[] ].
mistake(unknown_raw_specification(Spec)) -->
    [ "unknown specification ~q: write anonymous_automaton([rpl(Anchor), begin([Var = Source, ...]), end([Var = Source, ...])])"-
      [Spec] ].
mistake(two_anchors) -->
    [ "an automaton has one anchor: keep either rpl(...) or environment(...)"-[] ].
mistake(rpl_in_sub_automaton) -->
    [ "a sub-automaton is anchored by its second argument: remove rpl(...) and write subautomaton(Name, Anchor, [Item, ...])"-[] ].
mistake(unknown_raw_item(Item)) -->
    [ "unknown item ~q in anonymous_automaton: write rpl(Anchor), environment(Invariant), begin([Var = Source, ...]), end([Var = Source, ...]), during([Var = on_change(Source), ...]), subautomaton(Name, Anchor, [Item, ...]) or order([SubName, ...])"-
      [Item] ].
mistake(sub_name_not_atom(Name)) -->
    [ "the name ~q of a sub-automaton is not an atom: write e.g. subautomaton(grip, routine_execution(grip), [...])"-[Name] ].
mistake(sub_name_twice(Name)) -->
    [ "two sub-automata of one automaton are named ~q: rename one of them, e.g. ~w_2"-[Name, Name] ].
mistake(order_unknown(Names, Unknown, Subs)) -->
    [ "order(~q) names ~q, which is no sub-automaton of this automaton: write names of its subautomaton(Name, ...) items, some of ~q"-
      [Names, Unknown, Subs] ].
mistake(order_not_list(Names)) -->
    [ "order(~q) must list sub-automaton names: write e.g. order([pick_up, put_down])"-[Names] ].
mistake(unknown_anchor(Anchor)) -->
    [ "unknown anchor ~q: write rpl(routine_execution(Name)), rpl(goal_achievement(Goal)) or rpl(tagged(Tag)), or navigate from one with child(Anchor, Name), subtask(Anchor, N), descendant(Anchor, Name) or parent(Anchor)"-
      [Anchor] ].
mistake(anchor_value(Name/Arity, Type, Arg, Value)) -->
    { anchor_value_text(Type, What, Example) },
    [ "~q/~w takes ~w as argument ~w, found ~q: write e.g. ~w"-[Name, Arity, What, Arg, Value, Example] ].
mistake(recorded_twice(Var, Phase)) -->
    [ "~q is recorded twice at ~w: give one of them another name"-[Var, Phase] ].
mistake(not_data_binding(Found)) -->
    [ "~q is not a data binding: write Var = Source, e.g. start_pose = fluent(robot_pose)"-[Found] ].
mistake(status_at_begin(Var)) -->
    [ "status is only known when the task ends: move ~q = status into end([...])"-[Var] ].
mistake(unknown_source(Source, Var)) -->
    [ "unknown data source ~q for ~q: write time, fluent(Name), local(this, Var), arg(this, Var), status (end only) or status(Ref)"-
      [Source, Var] ].
mistake(recorded_twice_during(Var)) -->
    [ "~q is recorded twice during the automaton: give one of them another name"-[Var] ].
mistake(not_during_binding(Found)) -->
    [ "~q is not a data binding: write Var = on_change(Source) or Var = every(Seconds, Source), e.g. joints = on_change(fluent(arm_joints))"-
      [Found] ].
mistake(period_not_positive(Period)) -->
    [ "the period of every(~q, ...) is not a positive number of seconds: write e.g. every(0.5, fluent(robot_pose))"-[Period] ].
mistake(time_during(Var)) -->
    [ "time is the stamp of every point of a series, not a source: write ~q = on_change(fluent(Name)) or record time in begin([...]) or end([...])"-
      [Var] ].
mistake(argument_during(Var, Ref, Name)) -->
    [ "arguments do not change while a task runs: record ~q = arg(~q, ~q) in begin([...]), or local(~q, ~q) if the plan changes it"-
      [Var, Ref, Name, Ref, Name] ].
mistake(not_during_source(Source, Var)) -->
    [ "~q is not a fluent or a local variable: during([...]) records ~q = on_change(fluent(Name)), local(Ref, Var), status or status(Ref), or every(Seconds, Source)"-
      [Source, Var] ].
mistake(unknown_task(Ref)) -->
    [ "unknown task ~q: write this (the anchored task) or navigate from it, e.g. parent(this) or child(this, Name)"-[Ref] ].
mistake(ambiguous_sub_automaton(Sub, [Path|Paths])) -->
    [ "~q names several sub-automata, at ~q: write the path of the one you mean, e.g. ~q"-[Sub, [Path|Paths], Path] ].
mistake(unknown_sub_automaton(Sub, [])) --> !,
    [ "unknown sub-automaton ~q: the automaton has no sub-automata, add subautomaton(~q, Anchor, [...]) to it"-[Sub, Sub] ].
mistake(unknown_sub_automaton(Sub, Names)) -->
    [ "unknown sub-automaton ~q: write one of ~q, or a path such as [Parent, Name]"-[Sub, Names] ].

                 /*******************************
                 *      EXPERIENCE HANDLING     *
                 *******************************/

mistake(uninteresting_name_not_atom(Name)) -->
    [ "the name ~q of an uninteresting condition is not an atom: write e.g. uninteresting(person_in_path, fluent(person_in_path) == true)"-
      [Name] ].
mistake(uninteresting_twice(Name)) -->
    [ "uninteresting(~q, ...) is given twice: give one of them another name"-[Name] ].
mistake(unknown_raw_option(Option)) -->
    [ "unknown option ~q of raw_experience: write experience_handling([Condition -> discard, ...]) or uninteresting(Name, Condition)"-
      [Option] ].
mistake(not_invariant(Found)) -->
    { comparisons(', ', ', ', Ops) },
    [ "~q is no condition over fluents: write fluent(Name), fluent(Name) Op Value with Op one of ~w, and combine them with ',', ';' and \\+, e.g. fluent(person_in_path) == true"-
      [Found, Ops] ].
mistake(undeclared_fluent(Fluent, [])) --> !,
    [ "the invariant uses fluent ~q, which no spec declares: declare it with fluent(~q)."-[Fluent, Fluent] ].
mistake(undeclared_fluent(Fluent, Declared)) -->
    { atomic_list_concat(Declared, ', ', Known) },
    [ "the invariant uses fluent ~q, which no spec declares: declare it with fluent(~q). or write one of the declared fluents: ~w"-
      [Fluent, Fluent, Known] ].
mistake(not_rule(Found)) -->
    [ "~q is not a rule: write Condition -> discard or Condition -> keep, with parentheses around a rule whose condition has a comma: ((A, B) -> discard)"-
      [Found] ].
mistake(unknown_reaction(Reaction)) -->
    [ "unknown reaction ~q: write discard or keep, or keep([add(Var = Expression), delete(Var), replace(Var = Expression)]) to keep edited data"-
      [Reaction] ].
mistake(added_var_recorded(Var)) -->
    [ "~q is recorded at end already: write replace(~q = ...) to change it"-[Var, Var] ].
mistake(edited_var_not_recorded(Edit, Var, [])) --> !,
    [ "~w(~q) names no recorded variable, and the automaton records nothing at its root: remove the edit, or write add(~q = Expression)"-
      [Edit, Var, Var] ].
mistake(edited_var_not_recorded(Edit, Var, Recorded)) -->
    [ "~w(~q) names no recorded variable: write add(~q = Expression) to add it, or use one of ~q"-
      [Edit, Var, Var, Recorded] ].
mistake(not_edit(Found)) -->
    [ "~q is no edit of the data: write add(Var = Expression), delete(Var) or replace(Var = Expression)"-[Found] ].
mistake(unknown_uninteresting(Name, Names)) -->
    [ "uninteresting(~q) names no condition: add uninteresting(~q, Condition) to the options, or use one of ~q"-
      [Name, Name, Names] ].
mistake(unknown_handling_condition(Condition)) -->
    [ "unknown condition ~q: write event(abort), event(fail), event(fail(Class)), event(Event, SubAutomaton), missing(Var), recorded(Var), ran(SubAutomaton), uninteresting(Name), or combine them with ;, , and \\+"-
      [Condition] ].
mistake(unknown_event(Event)) -->
    [ "unknown event ~q: write event(abort), event(fail) or event(fail(FailureClass))"-[Event] ].
mistake(data_ref_not_recorded(Test, Var)) -->
    [ "~w(~q) names no recorded variable: use a variable of begin([...]) or end([...])"-[Test, Var] ].
mistake(not_data_ref(Test, Ref)) -->
    [ "~w(~q): write ~w(Var), ~w(var(Var, Phase)) or ~w(var(Var, SubAutomaton, Phase))"-[Test, Ref, Test, Test, Test] ].
mistake(not_recorded_at(Where, Automaton, Var, Phase, [])) --> !,
    [ "~w: ~q records nothing at ~q: record ~q in its ~w([...]), or address a phase it records (begin, end or during)"-
      [Where, Automaton, Phase, Var, Phase] ].
mistake(not_recorded_at(Where, Automaton, Var, Phase, Recorded)) -->
    [ "~w: ~q records no ~q at ~q: use one of ~q (phases are begin, end and during)"-
      [Where, Automaton, Var, Phase, Recorded] ].

                 /*******************************
                 *    ABSTRACT EXPERIENCES      *
                 *******************************/

mistake(unknown_parent(Name)) -->
    [ "unknown parent experience ~q: define it before this term, or load the file that defines it first"-[Name] ].
mistake(not_parent(Found)) -->
    [ "~q does not name the parent: write parent_experience(Name), or parent_experience(Name, for_each(Sub)) for a row per run of a sub-automaton"-[Found] ].
mistake(not_for_each(Found, Parent)) -->
    [ "~q in parent_experience(~q, ~q) does not say what a row is: write for_each(Sub), Sub a sub-automaton of ~q (a name such as grip or a path such as [pick_up, grip]), or parent_experience(~q) for a row per episode"-
      [Found, Parent, Found, Parent, Parent] ].
mistake(for_each_of_abstract(Sub, Parent, Raw)) -->
    [ "for_each(~q): "-[Sub] ],
    abstract_parent(Parent),
    [ ": write parent_experience(~q, for_each(~q)) over the raw experience, and derive later stages from that"-
      [Raw, Sub] ].
mistake(for_each_in_problem(Name, ForEach)) -->
    [ "parent_experience(~q, ~q): a learning problem learns from the stored rows of its parent, one row each: define abstract_experience(Name, parent_experience(~q, ~q), ...) and write parent_experience(Name) here"-
      [Name, ForEach, Name, ForEach] ].
mistake(unknown_derived_specification(Spec)) -->
    [ "unknown specification ~q: write anonymous_automaton([begin([Name = Expression, ...]), end([...])]) or with_binding([Name = Expression, ...], anonymous_automaton([...]))"-
      [Spec] ].
mistake(rpl_in_abstract) -->
    [ "an abstract experience is anchored through its parent: remove rpl(...)"-[] ].
mistake(unknown_derived_item(Item)) -->
    [ "unknown item ~q: write begin([Name = Expression, ...]) or end([Name = Expression, ...])"-[Item] ].
mistake(not_binding(Found)) -->
    [ "~q is not a binding: write Name = Expression, e.g. dist = euclid_distance(p1, p2)"-[Found] ].
mistake(cyclic_binding(Name)) -->
    [ "~q is defined in terms of itself (a cyclic binding): use an earlier binding of ~q, or var(~q, begin) or var(~q, end) for the data of the parent experience"-
      [Name, Name, Name, Name] ].
mistake(cyclic_bindings(Defining, Name)) -->
    [ "~q and ~q are defined in terms of each other (a cyclic binding): bindings are sequential (like let*), so define one of them without the other"-
      [Defining, Name] ].
mistake(bound_later(Name, Defining)) -->
    [ "~q is used in the definition of ~q before it is bound: bindings are sequential (like let*), move the binding of ~q before ~q"-
      [Name, Defining, Name, Defining] ].
mistake(undefined_variable(Name, Defining)) -->
    [ "undefined variable ~q in the definition of ~q: bind it before ~q, or write var(~q, begin) or var(~q, end) for the data of the parent experience"-
      [Name, Defining, Defining, Name, Name] ].
mistake(unknown_phase(var(Var, Phase))) -->
    [ "unknown phase ~q in var(~q, ~q): write begin or end (or during for a raw parent)"-[Phase, Var, Phase] ].
mistake(unknown_phase(var(Var, Sub, Phase))) -->
    [ "unknown phase ~q in var(~q, ~q, ~q): write begin, end or during"-[Phase, Var, Sub, Phase] ].
mistake(during_of_abstract(Var, Parent)) -->
    [ "var(~q, during): the parent experience ~q is abstract and records nothing during: write var(~q, begin) or var(~q, end)"-
      [Var, Parent, Var, Var] ].
mistake(parent_does_not_record(Parent, Var, Phase, [])) --> !,
    [ "the parent experience ~q does not record ~q at ~w, it records nothing at ~w: record ~q in its ~w([...]) or use the other phase"-
      [Parent, Var, Phase, Phase, Var, Phase] ].
mistake(parent_does_not_record(Parent, Var, Phase, Recorded)) -->
    [ "the parent experience ~q does not record ~q at ~w: write var(Name, ~w) with Name one of ~q"-
      [Parent, Var, Phase, Phase, Recorded] ].
mistake(sub_automaton_of_abstract(var(Var, Sub, Phase), Parent)) --> !,
    [ "var(~q, ~q, ~q) addresses a sub-automaton, but "-[Var, Sub, Phase] ],
    abstract_parent(Parent),
    [ ": write var(~q, begin) or var(~q, end)"-[Var, Var] ].
mistake(sub_automaton_of_abstract(Expr, Parent)) -->
    [ "~q ranges over the runs of a sub-automaton, but "-[Expr] ],
    abstract_parent(Parent).
mistake(not_sub_data(Expr)) -->
    { compound_name_arity(Expr, Name, _),
      function_templates(Name, Templates),
      reverse(Templates, LongFirst),
      maplist(template_text, LongFirst, Texts),
      atomic_list_concat(Texts, ' or ', Write) },
    [ "~q: write ~w"-[Expr, Write] ].
mistake(not_position(N)) -->
    [ "nth(~q, ...) needs a position 1, 2, ...: write e.g. nth(2, grip, var(t, grip, begin))"-[N] ].
mistake(comparison_as_value(Expr, Defining)) -->
    [ "comparison ~q as the value of ~q: write if(~q, Then, Else)"-[Expr, Defining, Expr] ].
mistake(unknown_function(Name/Arity, Defining)) -->
    { functions_of(geometry, Geometry),
      functions_of(series, Series),
      aggregates(Aggregates),
      expression_signature(If, control),
      template_text(If, IfText) },
    { nearest_function(Name, Near) -> format(string(Hint), " (did you mean ~w?)", [Near]) ; Hint = "" },
    [ "unknown function ~q/~w in the definition of ~q~w: write arithmetic (+, -, *, /, sqrt, atan2, min, ...), ~w, ~w, series functions (~w), aggregates over sub-automata (~w), or a function of your own, registered before the spec is loaded: in Python with the decorator roll_learn.functions.abstraction_function (in a plan module of roll run, say), in Prolog with clauses of roll_abstraction:user_function(~q/~w) and roll_abstraction:user_call/1"-
      [Name, Arity, Defining, Hint, IfText, Geometry, Series, Aggregates, Name, Arity] ].
mistake(wrong_arity(Name/Arity, Defining, Templates)) -->
    { maplist(template_text, Templates, Texts),
      atomic_list_concat(Texts, ' or ', Write) },
    [ "~q/~w in the definition of ~q has the wrong number of arguments: write ~w"-
      [Name, Arity, Defining, Write] ].
mistake(not_computable(Expr, Defining)) -->
    [ "~q cannot be computed in the definition of ~q: write a number, a name bound before, var(Var, Phase) or a function"-
      [Expr, Defining] ].
mistake(unknown_test(Condition)) -->
    { comparisons(', ', ' or ', Ops) },
    [ "unknown condition ~q: compare with ~w and combine with ',', ';' and \\+"-[Condition, Ops] ].
mistake(no_experience_class) -->
    [ "no experience class: add experience_class(ClassName, [Option, ...]) to the options"-[] ].
mistake(unknown_class_option(Option)) -->
    [ "unknown option ~q: write experience_class(ClassName, [Option, ...]) with ClassName an atom"-[Option] ].
mistake(too_deep(Max)) -->
    [ "a term nested more than ~d deep: write it flat, e.g. bind the parts of a long expression to names in with_binding([...])"-[Max] ].
mistake(file_outside(Option, Why)) -->
    { file_why(Why, Text) },
    [ "~q ~w; files stay inside the output folder: write a relative name such as 'navigation.sqlite' or 'experiences/navigation.csv'"-[Option, Text] ].
mistake(name_file_outside(Name, Class, Option, Why)) -->
    { file_why(Why, Text) },
    { Option == none -> How = "" ; format(string(How), ", or name its file with ~w('navigation.sqlite')", [Option]) },
    [ "the name ~q makes the file of ~w, which ~w; files stay inside the output folder: name the experience without / and .. (e.g. navigation_exp)~w"-[Name, Class, Text, How] ].
mistake(too_many_columns(N, Max)) -->
    [ "~D variables, more than the ~D an SQLite table of database_experience holds (one column each): split it into several abstract experiences of one parent, or store it with csv_experience"-[N, Max] ].
mistake(kept_file(Option, kept(Name, What))) -->
    { kept_what(What, Text) },
    [ "~q names ~w, ~w, which roll keeps in the output folder itself: write a name of a file of its own such as 'navigation.sqlite' or 'experiences/navigation.csv'"-[Option, Name, Text] ].
mistake(name_file_kept(Name, Class, Option, File, kept(Kept, What))) -->
    { kept_what(What, Text) },
    { Option == none -> How = "" ; format(string(How), ", or name its file with ~w('navigation.sqlite')", [Option]) },
    [ "the name ~q makes the file ~w of ~w, and ~w is ~w, which roll keeps in the output folder itself: name the experience otherwise (e.g. navigation_exp)~w"-[Name, File, Class, Kept, Text, How] ].


                 /*******************************
                 *      LEARNING PROBLEMS       *
                 *******************************/

mistake(unknown_problem_function(Found)) -->
    [ "unknown function ~q: write function(Signature), e.g. function(model(go2pose, time)), function(decision(pick_up, arm, [left, right])), function(parameterisation(Routine)) or function(control(Routine))"-[Found] ].
mistake(unknown_problem_class(Found, Classes)) -->
    { maplist(class_template, Classes, Ts),
      atomic_list_concat(Ts, ', ', Text) },
    [ "~q is no learning problem class: write one of ~w"-[Found, Text] ].
mistake(routine_not_atom(Found)) -->
    [ "the routine of ~q is not an atom: write the routine's name first, e.g. model(go2pose, time)"-[Found] ].
mistake(signature_arg_not_atom(Signature, Arg)) -->
    [ "~q in ~q is not an atom: write a name, e.g. model(go2pose, time) or decision(pick_up, arm, [left, right])"-
      [Arg, Signature] ].
mistake(not_alternatives(Signature, Found)) -->
    [ "the alternatives of ~q are ~q: write a list of at least two different names or numbers, e.g. decision(pick_up, arm, [left, right])"-
      [Signature, Found] ].
mistake(one_output(What, Outputs)) -->
    { one_output_what(What, Text) },
    [ "~w gives one answer, but the output conversion names ~q: write output_conversion(Var) with one variable"-
      [Text, Outputs] ].
mistake(not_decision_signature(Found)) -->
    [ "~q is not a decision: write decision_function(function(decision(Routine, Parameter, [Alternative, ...])), minimise(model(Routine, Kind)))"-
      [Found] ].
mistake(not_criterion(Found)) -->
    [ "~q is not how to choose: write minimise(model(Routine, Kind)) or maximise(model(Routine, Kind)), the prediction model compared for each alternative"-
      [Found] ].
mistake(unknown_output_name(Name, Defining, Outputs)) -->
    [ "~q in the output ~q is not an end variable of the learning problem: write one of ~q"-
      [Name, Defining, Outputs] ].
mistake(data_in_output(Expr, Defining)) -->
    [ "~q in the output ~q: the output conversion computes from the model's outputs, write their names (the end variables) instead"-
      [Expr, Defining] ].
mistake(not_output_item(Found)) -->
    [ "~q is not an output: write a variable the learning problem computes at end, or Name = Expression over them, e.g. output_conversion([speed = sqrt(vx * vx + vy * vy), heading = atan2(vy, vx)])"-
      [Found] ].
mistake(not_use_experience(Found)) -->
    [ "~q does not name the experience: write use_experience(parent_experience(Name), anonymous_automaton([...]), [experience_class(Class, Options)])"-
      [Found] ].
mistake(not_learning_system(Found)) -->
    [ "~q does not name the learner: write learning_system(System, [Option, ...]), e.g. learning_system(regression_tree, [])"-
      [Found] ].
mistake(not_input_conversion(Found)) -->
    [ "~q is not an input conversion: write input_conversion(generate(in_experience(RawExperience), set_var(Var), to(arg(Arg))))"-
      [Found] ].
mistake(not_root_experience(Raw, Parent, Root)) -->
    [ "~q is not the raw experience that ~q abstracts: write in_experience(~q)"-[Raw, Parent, Root] ].
mistake(not_raw_experience(Name)) -->
    [ "~q is not a raw experience: write in_experience(Name) with the raw experience of the parent chain"-[Name] ].
mistake(not_in_experience(Found)) -->
    [ "~q does not name the raw experience: write in_experience(Name)"-[Found] ].
mistake(not_set_var_pair(Found)) -->
    [ "~q: write set_var(Var)-to(arg(Arg))"-[Found] ].
mistake(set_var_not_recorded(Raw, Var, Recorded)) -->
    [ "the raw experience ~q records no ~q at begin: set_var one of ~q"-[Raw, Var, Recorded] ].
mistake(not_set_var(SetVar, To)) -->
    [ "~q, ~q: write set_var(Var), to(arg(Arg)) with Var a begin variable of the raw experience and Arg an argument of the routine"-
      [SetVar, To] ].
mistake(no_output_var) -->
    [ "write output_conversion(Var) or output_conversion([Var, ...]) with end variables of the learning problem"-[] ].
mistake(unknown_output(Unknown, [])) --> !,
    [ "output_conversion names ~q, but the learning problem computes nothing at end: add end([Var = Expression]) to its anonymous_automaton and name Var here"-
      [Unknown] ].
mistake(unknown_output(Unknown, Computed)) -->
    [ "output_conversion names ~q, which the learning problem does not compute at end: write one of ~q"-
      [Unknown, Computed] ].
mistake(not_output_conversion(Found)) -->
    [ "~q is not an output conversion: write output_conversion(Var), output_conversion([Var, ...]) or output_conversion([Name = Expression, ...])"-[Found] ].

                 /*******************************
                 *            PHRASES           *
                 *******************************/

one_output_what(decision, "a decision").
one_output_what(success, "a success probability").

%   class_template(+Name/Arity, -Text): how to write a learning problem class.

class_template(model/2, "model(Routine, Kind)") :- !.
class_template(decision/3, "decision(Routine, Parameter, [Alternative, ...])") :- !.
class_template(parameterisation/1, "parameterisation(Routine)") :- !.
class_template(control/1, "control(Routine)") :- !.
class_template(Name/Arity, Text) :-
    Others is Arity - 1,
    length(Args, Others),
    maplist(=('Arg'), Args),
    atomic_list_concat(['Routine'|Args], ', ', Inside),
    format(string(Text), "~w(~w)", [Name, Inside]).

%   syntax_name(+What, -Name): the name of a syntax error, whose term may carry the
%   character in question, as end_of_file_in_quoted('\'').

syntax_name(What, Name) :-
    (   compound(What) -> compound_name_arity(What, Name, _) ; Name = What ).

syntax_hint(operator_expected,
            "a comma or an operator is missing between two terms, or a term is not ended by a full stop").
syntax_hint(cannot_start_term,
            "a bracket is not closed or a comma stands before a closing bracket").
syntax_hint(end_of_clause_expected,
            "end each spec term with a full stop followed by a new line").
syntax_hint(end_of_file,
            "the last term is not complete: close its brackets and end it with a full stop").
syntax_hint(operator_clash,
            "two operators of the same priority meet, as in x = a > b: add parentheses").
syntax_hint(Name, "close the quote that starts here") :-
    sub_atom(Name, _, _, _, quoted).

%   list_of(+What)// : the list that must be a list.

list_of(items(anonymous_automaton)) --> [ "the items of anonymous_automaton"-[] ].
list_of(items(subautomaton(Name))) --> [ "the items of subautomaton ~q"-[Name] ].
list_of(argument(Item)) --> [ "the argument of ~w(...)"-[Item] ].
list_of(options(raw_experience)) --> [ "the options of raw_experience"-[] ].
list_of(options) --> [ "the options"-[] ].
list_of(experience_handling) --> [ "experience_handling"-[] ].
list_of(edits) --> [ "the edits of keep(...)"-[] ].
list_of(with_binding) --> [ "with_binding"-[] ].
list_of(set_vars) --> [ "the variables to set"-[] ].

anchor_value_text(name, "the name of a task (an atom)", "child(routine_execution(fetch), go2pose)").
anchor_value_text(position, "the position of a child (1, 2, ...)", "subtask(routine_execution(fetch), 1)").

abstract_parent(Parent) -->
    [ "the parent experience ~q is abstract, and abstract experiences have no sub-automata"-[Parent] ].

%   comparisons(+Separator, +LastSeparator, -Text): the comparisons of conditions and
%   invariants (roll_invariant:comparison_op/1), as a list to read.

comparisons(Sep, Last, Text) :-
    findall(Op, comparison_op(Op), Ops),
    enumeration(Ops, Sep, Last, Text).

enumeration(Items, Sep, Last, Text) :-
    (   append(Init, [Final], Items), Init \== []
    ->  atomic_list_concat(Init, Sep, Front),
        atomic_list_concat([Front, Last, Final], Text)
    ;   atomic_list_concat(Items, Sep, Text)
    ).

%   functions_of(+Group, -Text): the built-in functions of Group as Name/Arity, read from
%   the grammar (expression.pl), so that the list is that of the evaluator.

functions_of(Group, Text) :-
    findall(F/N, ( expression_signature(T, Group), compound_name_arity(T, F, N) ), Fs),
    name_arities(Fs, Text).

%!  nearest_name(+Name, +Candidates, -Near) is semidet.
%
%   Near is the one of Candidates (atoms, or F/N whose F is compared) whose name is nearest
%   the atom Name, if it is near enough to be a slip of the keyboard.

nearest_name(Name, Candidates, Near) :-
    findall(Similarity-C,
            ( member(C, Candidates),
              ( C = F/_ -> true ; F = C ),
              atom(F), F \== Name,
              isub(Name, F, Similarity, [normalize(true)]), Similarity >= 0.8 ),
            Scored),
    max_member(_-Near, Scored).

%   nearest_function(+Name, -Near): the function F/N, built in or a user's, nearest Name.

nearest_function(Name, Near) :-
    findall(F/N, known_function(F, N), Known),
    nearest_name(Name, Known, Near).

known_function(F, N) :-
    expression_signature(T, _),
    compound_name_arity(T, F, N).
known_function(F, N) :-
    catch(roll_abstraction:user_function(F/N), _, fail).

%   aggregates(-Text): the aggregates over sub-automata, each in its long form.

aggregates(Text) :-
    findall(F/N, ( expression_signature(T, aggregate), compound_name_arguments(T, F, Kinds),
                   memberchk(sub_automaton, Kinds), length(Kinds, N) ), Fs),
    name_arities(Fs, Text).

name_arities(Fs, Text) :-
    maplist(name_arity_text, Fs, As),
    atomic_list_concat(As, ', ', Text).

name_arity_text(F/N, Text) :-
    format(atom(Text), "~w/~w", [F, N]).

%   template_text(+Template, -Text): a call of Template with a placeholder for each
%   argument kind, numbered when a kind occurs more than once: euclid_distance(Pose1, Pose2).

template_text(Template, Text) :-
    compound_name_arguments(Template, Name, Kinds),
    length(Kinds, N),
    numlist(1, N, Is),
    maplist(placeholder(Kinds), Is, Holders),
    atomic_list_concat(Holders, ', ', Args),
    format(atom(Text), "~w(~w)", [Name, Args]).

placeholder(Kinds, I, Holder) :-
    nth1(I, Kinds, Kind),
    kind_placeholder(Kind, Base),
    (   occurrences(Kinds, Kind, Count), Count > 1
    ->  length(Upto, I),
        append(Upto, _, Kinds),
        occurrences(Upto, Kind, Nth),
        format(atom(Holder), "~w~w", [Base, Nth])
    ;   Holder = Base
    ).

occurrences(List, X, N) :-
    aggregate_all(count, member(X, List), N).

kind_placeholder(name, 'Var').
kind_placeholder(phase, 'Phase').
kind_placeholder(sub_automaton, 'SubAutomaton').
kind_placeholder(sub_data, 'var(Var, SubAutomaton, Phase)').
kind_placeholder(position, 'N').
kind_placeholder(condition, 'Condition').
kind_placeholder(then, 'Then').
kind_placeholder(else, 'Else').
kind_placeholder(expression, 'Expression').
kind_placeholder(pose, 'Pose').
kind_placeholder(angle, 'Angle').
kind_placeholder(series, 'Series').
kind_placeholder(number, 'X').

%   file_why(+Why, -Text): why a file a spec names would not stay inside the output folder.

file_why(not_text, "is not a file name (write it quoted, 'name.sqlite')").
file_why(empty, "names no file").
file_why(absolute, "names an absolute path").
file_why(up, "goes up with ..").
file_why(control, "holds a control character (a NUL byte, a line break, ...)").
file_why(too_long, "is too long for a file name (at most 255 characters a part and 1024 in all)").

%   kept_what(+What, -Text): what a file roll keeps in its output folder is.

kept_what(run_log, "the run's MCAP log").
kept_what(run_summary, "the run's summary").
kept_what(runs_list, "the folder's list of runs and the logs they came from").
kept_what(models, "the folder of learned models and their history").
kept_what(history, "the history of learned models").
kept_what(report, "the folder of roll report's pictures").
kept_what(roll_own_file, "a lock or temporary file").
