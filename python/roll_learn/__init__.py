"""roll_learn: experience classes, learning systems and their evaluation (RoLL paper, 4.2 and 5).

Every name below is imported from its module when first used (PEP 562): `import roll_learn`,
or a command that only observes logs, does not wait for scikit-learn.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from roll_learn.errors import ConfigError, NotEnoughExperiences, RollError

# name -> the module of roll_learn that defines it
_HOMES = {
    "compare_to_mean": "evaluation",
    **dict.fromkeys(("Experience", "Provenance"), "experience"),
    **dict.fromkeys(("EXPERIENCE_CLASSES", "ArffExperience", "CsvExperience", "DatabaseExperience", "ExperienceClass",
                     "McapExperience", "MemoryExperience", "open_experience_class"), "experience_classes"),
    **dict.fromkeys(("LEARNING_SYSTEMS", "TRUSTED_TYPES", "ExperienceStructure", "LearningSystem", "Needs",
                     "StructureMismatch", "check_structure", "class_probability", "fit_learner", "fitting_systems",
                     "load_model", "make_learner", "register_learning_system", "save_model", "structure_of"),
                    "learners"),
    "ModelTreeRegressor": "model_tree",
    **dict.fromkeys(("ModelHistory", "ModelRecord"), "model_files"),
    **dict.fromkeys(("learn", "learning_problem", "load_models"), "problems"),
    **dict.fromkeys(("register_problem_class", "use_decision_rule"), "problem_classes"),
    **dict.fromkeys(("learn_continually", "learn_in_plan", "relearn_every"), "continual"),
}


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'roll_learn' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"roll_learn.{home}"), name)
    globals()[name] = value  # found directly from now on
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOMES})


if TYPE_CHECKING:  # for type checkers and editors, which do not run __getattr__
    from roll_learn.continual import learn_continually, learn_in_plan, relearn_every
    from roll_learn.evaluation import compare_to_mean
    from roll_learn.experience import Experience, Provenance
    from roll_learn.experience_classes import (EXPERIENCE_CLASSES, ArffExperience, CsvExperience, DatabaseExperience,
                                               ExperienceClass, McapExperience, MemoryExperience,
                                               open_experience_class)
    from roll_learn.learners import (LEARNING_SYSTEMS, TRUSTED_TYPES, ExperienceStructure, LearningSystem, Needs,
                                     StructureMismatch, check_structure, class_probability, fit_learner,
                                     fitting_systems, load_model, make_learner, register_learning_system, save_model,
                                     structure_of)
    from roll_learn.model_files import ModelHistory, ModelRecord
    from roll_learn.model_tree import ModelTreeRegressor
    from roll_learn.problem_classes import register_problem_class, use_decision_rule
    from roll_learn.problems import learn, learning_problem, load_models

__all__ = [
    "EXPERIENCE_CLASSES",
    "LEARNING_SYSTEMS",
    "TRUSTED_TYPES",
    "ArffExperience",
    "ConfigError",
    "CsvExperience",
    "DatabaseExperience",
    "Experience",
    "ExperienceClass",
    "ExperienceStructure",
    "LearningSystem",
    "McapExperience",
    "MemoryExperience",
    "ModelHistory",
    "ModelRecord",
    "ModelTreeRegressor",
    "Needs",
    "NotEnoughExperiences",
    "Provenance",
    "RollError",
    "StructureMismatch",
    "check_structure",
    "class_probability",
    "compare_to_mean",
    "fit_learner",
    "fitting_systems",
    "load_model",
    "learn",
    "learn_continually",
    "learn_in_plan",
    "learning_problem",
    "load_models",
    "make_learner",
    "open_experience_class",
    "register_learning_system",
    "register_problem_class",
    "relearn_every",
    "save_model",
    "structure_of",
    "use_decision_rule",
]
