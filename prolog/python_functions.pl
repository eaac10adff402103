:- module(roll_python_functions,
          [ python_function/2           % ?Name, ?Arity
          ]).
:- use_module(library(janus), [py_call/2]).
:- autoload(library(apply), [maplist/3]).
:- autoload(library(lists), [append/3]).
:- use_module(events, [py_value/2, event_value/2]).

/** <module> Abstraction functions written in Python

Python registers a function with roll_learn.functions.abstraction_function; from then on specs
may call it in abstractions like the built-in ones, e.g. `speed = path_length(var(path, during))`.
Values cross as event values: poses as ("pose", X, Y, Th) tuples, lists as lists.
*/

:- dynamic python_function/2.           % python_function(Name, Arity)

:- multifile roll_abstraction:user_function/1, roll_abstraction:user_call/1.

roll_abstraction:user_function(Name/Arity) :-
    python_function(Name, Arity).

roll_abstraction:user_call(Goal) :-
    Goal =.. [Name|ArgsAndResult],
    append(Args, [Result], ArgsAndResult),
    length(Args, Arity),
    python_function(Name, Arity), !,
    maplist(py_value, Args, PyArgs),
    py_call('roll_learn.functions':call_function(Name, PyArgs), PyResult),
    event_value(PyResult, Result).
