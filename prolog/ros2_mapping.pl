:- module(roll_ros2_mapping,
          [ mapping_key/2,              % +Term, -Key
            check_mapping//2,           % +Term, +Pos
            ros2_mistake//1,            % +Mistake
            mapping_terms/1             % -Terms
          ]).
:- autoload(library(lists), [member/2, subtract/3]).

/** <module> How a ROS 2 bag's messages become roll's events: the mapping's spec terms

A mapping is written in a spec file beside experiences, and checked as they are: a mistake
is named with its file, line and what to write instead (docs/ros2.md has an example of each):

    ros2_action(Name, [action(ActionName), Option, ...])
        each goal of the action is one task Name: it begins when the goal is accepted or
        starts executing, ends at its terminal status. Options: kind(routine|goal|tag|plan),
        args([Arg = Expr, ...]) over the goal message, goal_topic(Topic) (where the bag has
        no send_goal service events: its last message before the begin), failure_class(C).
    ros2_fluent(Name, Source)
        Source: topic(Topic, Expr), tf_pose(ParentFrame, ChildFrame), or
        first_of([Source, ...]) (the first that has given a value).
    ros2_tasks(Topic, [name(Expr), status(Expr), begin([V, ...]), succeeded([V, ...]),
                       failed([V, ...]), aborted([V, ...]), Option, ...])
        each message (or each element of each(Expr)) changes the status of the task its
        name names: a begin value begins it, the others end it. Options: each(Expr),
        kind(K), failure_class(C).

Expr, over a message: field(Path) (Path 'pose.position.x' or [pose, position, x]), pose(Expr)
(a Pose, PoseStamped, PoseWithCovariance(Stamped), Transform(Stamped) or Odometry as the
roll value pose(X, Y, Yaw)), yaw(Expr) (of a quaternion), numbers, and + - * / of these.

Python (roll_ros2.mapping) reads the stored terms with mapping_terms/1 and applies them.
*/

%!  mapping_key(+Term, -Key) is semidet.
%
%   Term is a mapping term; Key the name under which it is stored, unique among the specs.

mapping_key(ros2_action(Name, _), ros2(action, Name)).
mapping_key(ros2_fluent(Name, _), ros2(fluent, Name)).
mapping_key(ros2_tasks(Topic, _), ros2(tasks, Topic)).

%!  mapping_terms(-Terms) is det.
%
%   The mapping terms of the loaded specs, in definition order.

mapping_terms(Terms) :-
    findall(T, roll_spec:spec(ros2(_, _), mapping(T), _), Terms).

%!  check_mapping(+Term, +Pos)// is det.
%
%   The mistakes of a mapping term, as roll_spec's at(Pos, roll_spec(ros2(Mistake))) notes.

check_mapping(ros2_action(Name, Options), P) -->
    { roll_spec:args_pos(P, [NP, OP]) },
    check_name(Name, NP),
    options(Options, OP, action, Found),
    (   { memberchk(action(_), Found) }
    ->  []
    ;   err(OP, missing_option(action, 'action(\'/navigate_to_pose\')'))
    ).
check_mapping(ros2_fluent(Name, Source), P) -->
    { roll_spec:args_pos(P, [NP, SP]) },
    check_name(Name, NP),
    fluent_source(Source, SP).
check_mapping(ros2_tasks(Topic, Options), P) -->
    { roll_spec:args_pos(P, [TP, OP]) },
    topic(Topic, TP),
    options(Options, OP, tasks, Found),
    required(OP, Found, [name(_)-'name(field(node_name))', status(_)-'status(field(current_status))',
                         begin(_)-'begin([\'RUNNING\'])']).

required(_, _, []) --> [].
required(P, Found, [O-Example|Os]) -->
    (   { memberchk(O, Found) }
    ->  []
    ;   { functor(O, F, _) }, err(P, missing_option(F, Example))
    ),
    required(P, Found, Os).

err(P, Mistake) --> roll_spec:err(P, ros2(Mistake)).

check_name(Name, _) --> { atom(Name) }, !.
check_name(Name, P) --> err(P, name_not_atom(Name)).

topic(Topic, _) --> { atom(Topic), sub_atom(Topic, 0, 1, _, '/') }, !.
topic(Topic, P) --> err(P, not_topic(Topic)).

frame(Frame, _) --> { atom(Frame), Frame \== '' }, !.
frame(Frame, P) --> err(P, not_frame(Frame)).

%   options(+Options, +Pos, +Term, -Found)// : each option checked; Found the well-formed ones.

options(Options, P, Term, Found) -->
    roll_spec:list_items(Options, P, options, Pairs),
    option_items(Pairs, Term, Found).

option_items([], _, []) --> [].
option_items([O-P|Os], Term, Found) -->
    (   { compound(O), functor(O, F, 1), allowed_option(Term, F) }
    ->  option(O, P), { Found = [O|Found1] }
    ;   { findall(F, allowed_option(Term, F), Allowed) },
        err(P, unknown_option(Term, O, Allowed)), { Found = Found1 }
    ),
    option_items(Os, Term, Found1).

allowed_option(action, F) :- member(F, [action, kind, args, goal_topic, failure_class]).
allowed_option(tasks, F) :- member(F, [name, status, begin, succeeded, failed, aborted, each, kind, failure_class]).

option(O, P) -->
    { roll_spec:args_pos(P, [AP]), arg(1, O, A), functor(O, F, 1) },
    option_value(F, A, AP).

option_value(action, A, P) --> !, topic(A, P).
option_value(goal_topic, A, P) --> !, topic(A, P).
option_value(kind, K, _) --> { memberchk(K, [routine, goal, tag, plan]) }, !.
option_value(kind, K, P) --> !, err(P, unknown_kind(K)).
option_value(failure_class, C, _) --> { atom(C) }, !.
option_value(failure_class, C, P) --> !, err(P, name_not_atom(C)).
option_value(args, Args, P) --> !,
    roll_spec:list_items(Args, P, args, Pairs),
    arg_items(Pairs).
option_value(F, Values, P) --> { memberchk(F, [begin, succeeded, failed, aborted]) }, !,
    (   { is_list(Values), maplist(atomic, Values) }
    ->  []
    ;   err(P, not_values(F, Values))
    ).
option_value(_, Expr, P) -->            % name, status, each
    expr(Expr, P).

arg_items([]) --> [].
arg_items([(Name = Expr)-P|As]) --> { atom(Name) }, !,
    { roll_spec:args_pos(P, [_, EP]) },
    expr(Expr, EP),
    arg_items(As).
arg_items([A-P|As]) -->
    err(P, not_arg(A)),
    arg_items(As).

fluent_source(topic(Topic, Expr), P) --> !,
    { roll_spec:args_pos(P, [TP, EP]) },
    topic(Topic, TP),
    expr(Expr, EP).
fluent_source(tf_pose(Parent, Child), P) --> !,
    { roll_spec:args_pos(P, [PP, CP]) },
    frame(Parent, PP),
    frame(Child, CP).
fluent_source(first_of(Sources), P) --> !,
    roll_spec:list_items(Sources, P, sources, Pairs),
    (   { Pairs == [], is_list(Sources) } -> err(P, no_sources) ; [] ),
    sources(Pairs).
fluent_source(Source, P) -->
    err(P, unknown_source(Source)).

sources([]) --> [].
sources([S-P|Ss]) --> fluent_source(S, P), sources(Ss).

%   expr(+Expr, +Pos)// : Expr is an expression over a message.

expr(N, _) --> { number(N) }, !.
expr(field(Path), P) --> !,
    (   { field_path(Path) } -> [] ; { roll_spec:args_pos(P, [FP]) }, err(FP, not_field_path(Path)) ).
expr(pose(E), P) --> !, { roll_spec:args_pos(P, [EP]) }, expr(E, EP).
expr(yaw(E), P) --> !, { roll_spec:args_pos(P, [EP]) }, expr(E, EP).
expr(E, P) --> { compound(E), E =.. [Op, A, B], memberchk(Op, [+, -, *, /]) }, !,
    { roll_spec:args_pos(P, [AP, BP]) },
    expr(A, AP), expr(B, BP).
expr(E, P) --> err(P, unknown_expr(E)).

field_path(Path) :- atom(Path), Path \== '', !.
field_path(Path) :- is_list(Path), Path \== [], maplist(atom, Path).

                 /*******************************
                 *           MESSAGES           *
                 *******************************/

%   ros2_mistake(+Mistake)// : the text of roll_spec(ros2(Mistake)) (prolog/messages.pl).

ros2_mistake(name_not_atom(Name)) -->
    [ "the name ~q is not an atom: write a lower-case name such as navigate_to_pose"-[Name] ].
ros2_mistake(not_topic(Topic)) -->
    [ "~q is not a ROS 2 topic or action name: write one that starts with /, quoted, such as '/odom'"-[Topic] ].
ros2_mistake(not_frame(Frame)) -->
    [ "~q is not a frame name: write the frame's name as /tf gives it, such as map or base_link"-[Frame] ].
ros2_mistake(missing_option(Name, Example)) -->
    [ "the option ~w is missing: add it to the options, e.g. ~w"-[Name, Example] ].
ros2_mistake(unknown_option(Term, Option, Allowed)) -->
    { atomic_list_concat(Allowed, ', ', Listed) },
    [ "unknown option ~q of ~w: write one of ~w, each with one argument"-[Option, Term, Listed] ].
ros2_mistake(unknown_kind(Kind)) -->
    [ "unknown task kind ~q: write kind(routine), kind(goal), kind(tag) or kind(plan)"-[Kind] ].
ros2_mistake(not_values(Option, Values)) -->
    [ "~q is not a list of status values for ~w: write e.g. ~w(['SUCCESS']) or ~w([4])"-[Values, Option, Option, Option] ].
ros2_mistake(not_arg(Arg)) -->
    [ "~q is not an argument: write Name = Expression, e.g. goal = pose(field(pose))"-[Arg] ].
ros2_mistake(no_sources) -->
    [ "first_of([]) has no source: write first_of([tf_pose(map, base_link), topic('/odom', pose(field(pose)))])"-[] ].
ros2_mistake(unknown_source(Source)) -->
    [ "unknown fluent source ~q: write topic(Topic, Expression), tf_pose(ParentFrame, ChildFrame) or first_of([Source, ...])"-[Source] ].
ros2_mistake(not_field_path(Path)) -->
    [ "~q is not a field path: write a message field as 'pose.position.x' or [pose, position, x]"-[Path] ].
ros2_mistake(unknown_expr(Expr)) -->
    [ "unknown message expression ~q: write field(Path), pose(Expression), yaw(Expression), a number, or + - * / of these"-[Expr] ].
ros2_mistake(defined_twice(ros2(Kind, Name))) -->
    [ "ros2_~w ~q is mapped twice in this file: keep one of them"-[Kind, Name] ].
ros2_mistake(defined_elsewhere(ros2(Kind, Name), File)) -->
    [ "ros2_~w ~q is already mapped in ~w: keep one of them"-[Kind, Name, File] ].

:- use_module(library(apply), [maplist/2]).
