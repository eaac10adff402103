"""Checks of specs against what Python knows, before anything runs: `check_specs(paths)`.

Prolog refuses a spec whose terms are wrong (roll_exec.specs.load_spec); what it cannot know
is Python's: the learning systems (roll_learn.learners.LEARNING_SYSTEMS, users' too), the
learning problem classes (roll_learn.problem_classes.PROBLEM_CLASSES), the experience classes
and their options (roll_learn.experience_classes.EXPERIENCE_CLASSES), and whether a learning
system can learn from the experience structure a problem states. Each mistake is a line
`FILE:LINE: what is wrong; write ... instead`, LINE the line where the spec term begins.

What a spec states of a problem's structure: inputs are its experience's begin data, outputs
its output conversion's; a decision and a success probability have a symbol as output; a
`weka_experience` class states each variable's kind in `attribute_types`. A kind the spec does
not state is learned from the experiences and checked when `learn` fits them.

`learn` asks `problem_mistakes` and an `Observer` asks `experience_mistakes` before they start,
so they refuse with the same lines.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from roll_exec.prolog import bridge
from roll_exec.specs import SpecError, load_spec

from .errors import ConfigError
from .experience_classes import EXPERIENCE_CLASSES
from .learners import (CLASSIFIER, LEARNING_SYSTEMS, NOMINAL, NUMERIC, ExperienceStructure, StructureMismatch,
                       check_structure, systems_instead)
from .problem_classes import PROBLEM_CLASSES, SUCCESS, is_decision_rule


def check_specs(paths: list[Path]) -> list[str]:
    """Every mistake of the spec files, in order, as `FILE:LINE: what is wrong; write ...
    instead`; [] when all are right.

    The files are loaded in the order given (as `load_spec` does, so a file may use what an
    earlier one defines, and each stays loaded); a file Prolog refuses gives its own mistakes
    and is not checked further. Experience classes are opened in a temporary folder, an
    option naming a file taken by its file name there, so checking writes nothing where the
    spec points.
    """
    mistakes: list[str] = []
    rules = []
    for path in paths:
        try:
            names = load_spec(path)
        except SpecError as error:
            mistakes.extend(str(mistake) for mistake in error.mistakes)
            continue
        for name in names:
            if is_decision_rule(name):
                rules.append(name)  # its model may come in a later file
            else:
                mistakes.extend(spec_mistakes(name))
    for rule in rules:
        mistakes.extend(rule_mistakes(rule))
    return mistakes


def spec_mistakes(name: str, *, probe: bool = True) -> list[str]:
    """The mistakes of the loaded spec `name`: a learning problem, an abstract experience or a
    decision rule ([] for a raw experience)."""
    if bridge("py_learning_problem", name, fail=None) is not None:
        return problem_mistakes(name, probe=probe)
    if is_decision_rule(name):
        return rule_mistakes(name)
    if bridge("py_is_raw_experience", name):
        return []
    return experience_mistakes(name, probe=probe)


def refuse(mistakes: list[str]) -> None:
    """Raises a ConfigError of the mistakes, one a line, if there are any."""
    if mistakes:
        raise ConfigError("\n".join(mistakes))


# -- learning problems ------------------------------------------------------------------------

def problem_mistakes(problem_id: str, *, probe: bool = True) -> list[str]:
    """The mistakes of the loaded learning problem `problem_id` ([] for no such problem).

    `probe` False leaves the experience class's options to whoever opens it next."""
    info = bridge("py_learning_problem", problem_id, fail=None)
    if info is None:
        return []
    (signature, _, arguments, _, inputs, outputs, system, system_options, class_name, class_options,
     _, _) = info
    where = f"{_where(problem_id)}: learning problem {problem_id}"
    mistakes = _class_mistakes(where, signature, len(arguments) + 1)
    chosen = LEARNING_SYSTEMS.get(system)
    if chosen is None:
        mistakes.append(f"{where}: no learning system {system} is registered; write learning_system(System, "
                        f"Options) with System one of {', '.join(sorted(LEARNING_SYSTEMS))} instead "
                        "(roll_learn.register_learning_system adds one)")
    else:
        mistakes.extend(_option_mistakes(where, system, dict(system_options)))
        kinds = _stated_kinds(dict(class_options)) if class_name == "weka_experience" else {}
        fixed_output = _class_output(signature, arguments)
        if fixed_output is not None and chosen.kind != CLASSIFIER:
            mistakes.append(_needs_classifier(where, fixed_output, system))
        else:
            structure = ExperienceStructure({name: kinds.get(name) for name in inputs},
                                            {name: NOMINAL if fixed_output else kinds.get(name) for name in outputs})
            mistakes.extend(_structure_mistakes(where, system, structure))
    mistakes.extend(_experience_class_mistakes(where, problem_id, class_name, dict(class_options), probe))
    return mistakes


def _where(name: str) -> str:
    file, line = bridge("py_spec_source", name)
    return f"{file}:{line}"


def _class_mistakes(where: str, signature: str, arity: int) -> list[str]:
    chosen = PROBLEM_CLASSES.get(signature)
    known = ", ".join(f"{name}/{c.arity}" for name, c in PROBLEM_CLASSES.items())
    if chosen is None:
        return [f"{where}: its class {signature} is not registered in Python; write function(Signature) with one "
                f"of the classes {known} instead (roll_learn.register_problem_class adds one)"]
    if chosen.arity != arity:
        return [f"{where}: its class {signature} takes {chosen.arity} arguments in Python, the spec gives {arity}; "
                f"write function({signature}(Routine{', Arg' * (chosen.arity - 1)})) instead"]
    return []


def _option_mistakes(where: str, system: str, options: Mapping[str, Any]) -> list[str]:
    chosen = LEARNING_SYSTEMS[system]
    known = chosen.option_names()  # the stated names where the system has them: no estimator built
    unknown = sorted(set(options) - set(known))
    if not unknown:
        return []
    instead = (f"write options among {', '.join(known)} instead" if known
               else f"write learning_system({system}, []) instead: it takes none")
    return [f"{where}: learning system {system} has no option {', '.join(unknown)}; {instead}"]


def _class_output(signature: str, arguments: list[Any]) -> str | None:
    """The output a class fixes: a decision's alternative, a success probability's true or false."""
    if signature == "decision":
        return "a decision"
    if signature == "model" and arguments == [SUCCESS]:
        return "a success probability"
    return None


def _needs_classifier(where: str, what: str, system: str) -> str:
    classifiers = [name for name, s in LEARNING_SYSTEMS.items() if s.kind == CLASSIFIER]
    return (f"{where}: {what} has a symbol as output, which learning system {system} (a regressor) cannot "
            f"learn; write {systems_instead(classifiers)}")


def _stated_kinds(class_options: Mapping[str, Any]) -> dict[str, str]:
    """The kinds weka_experience's attribute_types states: numeric, or a list of symbols."""
    stated = class_options.get("attribute_types")
    if not isinstance(stated, list):
        return {}
    return {pair[0]: NUMERIC if pair[1] == "numeric" else NOMINAL for pair in stated
            if isinstance(pair, tuple | list) and len(pair) == 2}


def _structure_mistakes(where: str, system: str, structure: ExperienceStructure) -> list[str]:
    try:
        check_structure(system, structure)
    except StructureMismatch as mismatch:
        return [f"{where}: {mismatch}"]
    return []


def rule_mistakes(rule_id: str) -> list[str]:
    """A decision rule compares the values of a prediction model: a loaded problem must learn it."""
    _, _, _, goal, routine, kind = bridge("py_decision_rule", rule_id)
    model = f"{routine}_{kind}_model"
    if bridge("py_learning_problem", model, fail=None) is not None:
        return []
    return [f"{_where(rule_id)}: decision rule {rule_id}: no loaded learning problem learns model({routine}, {kind}), "
            f"whose values it would {goal}; write learning_problem(function(model({routine}, {kind})), ...) "
            "in a spec checked with it, or the model its rule compares, instead"]


# -- experience classes -----------------------------------------------------------------------

def experience_mistakes(name: str, *, probe: bool = True) -> list[str]:
    """The mistakes of the experience class of the loaded abstract experience `name` ([] for a
    raw experience)."""
    if bridge("py_is_raw_experience", name):
        return []
    class_name, options = bridge("py_experience_class", name)
    return _experience_class_mistakes(f"{_where(name)}: abstract experience {name}", name, class_name,
                                      dict(options), probe)


def _experience_class_mistakes(where: str, name: str, class_name: str, options: dict[str, Any],
                               probe: bool) -> list[str]:
    if class_name not in EXPERIENCE_CLASSES:
        return [f"{where}: no experience class {class_name} is registered; write experience_class(Class, Options) "
                f"with Class one of {', '.join(sorted(EXPERIENCE_CLASSES))} instead "
                "(roll_learn.EXPERIENCE_CLASSES adds one)"]
    if not probe:
        return []
    error = _opening_error(class_name, options, name)
    return [] if error is None else [class_error(where, class_name, error)]


def class_error(where: str, class_name: str, error: Exception) -> str:
    """The line for an experience class that refused its options (or its storage)."""
    return f"{where}: {error}; write experience_class({class_name}, Options) with options it takes instead"


def _opening_error(class_name: str, options: Mapping[str, Any], name: str) -> ConfigError | None:
    """The class's own refusal of its options, opened in a temporary folder."""
    with tempfile.TemporaryDirectory(prefix="roll-check-") as folder:
        try:
            EXPERIENCE_CLASSES[class_name](_in_folder(options), name, Path(folder)).close()
        except ConfigError as error:
            return error
    return None


def _in_folder(options: Mapping[str, Any]) -> dict[str, Any]:
    """The options with each value that names a file in a folder taken by its file name."""
    return {key: Path(value).name if isinstance(value, str) and os.sep in value else value
            for key, value in options.items()}
