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
    "make_learner",
    "open_experience_class",
    "register_learning_system",
    "save_model",
    "structure_of",
]
