"""Abstraction functions written in Python, called from the Prolog abstraction rules.

    @abstraction_function
    def path_length(poses): ...

registers `path_length/1` for specs; register before loading the specs that use it, since a
spec naming an unknown function is refused. An exception inside the function fails the
episode it was computing (the observer records why), never the observer or the plan.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from roll_exec.prolog import bridge
from roll_exec.values import encode

_functions: dict[str, Callable[..., Any]] = {}


def abstraction_function(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Registers `fn` under its name, with the arity of its positional parameters."""
    arity = len(inspect.signature(fn).parameters)
    _functions[fn.__name__] = fn
    bridge("py_register_python_function", fn.__name__, arity)
    return fn


def call_function(name: str, args: list[Any]) -> Any:
    """What the Prolog rules call: the function's result as an event value."""
    return encode(_functions[name](*args))
