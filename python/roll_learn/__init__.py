"""roll_learn: experience classes, learning systems and their evaluation (RoLL paper, 4.2 and 5)."""

from roll_learn.errors import ConfigError, NotEnoughExperiences, RollError
from roll_learn.evaluation import compare_to_mean
from roll_learn.experience import Experience, Provenance
from roll_learn.experience_classes import (
    EXPERIENCE_CLASSES,
    ArffExperience,
    CsvExperience,
    DatabaseExperience,
    ExperienceClass,
    McapExperience,
    MemoryExperience,
    open_experience_class,
)
from roll_learn.learners import (
    LEARNING_SYSTEMS,
    TRUSTED_TYPES,
    ExperienceStructure,
    LearningSystem,
    Needs,
    StructureMismatch,
    check_structure,
    class_probability,
    fit_learner,
    fitting_systems,
    load_model,
    make_learner,
    register_learning_system,
    save_model,
    structure_of,
)
from roll_learn.model_tree import ModelTreeRegressor
from roll_learn.model_files import ModelHistory, ModelRecord
from roll_learn.problems import learn, learning_problem, load_models
from roll_learn.problem_classes import register_problem_class, use_decision_rule
from roll_learn.continual import learn_continually, learn_in_plan, relearn_every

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
