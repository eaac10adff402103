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
    LearningSystem,
    MeanRegressor,
    fit_learner,
    load_model,
    make_learner,
    save_model,
)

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
    "LearningSystem",
    "McapExperience",
    "MeanRegressor",
    "MemoryExperience",
    "NotEnoughExperiences",
    "Provenance",
    "RollError",
    "compare_to_mean",
    "fit_learner",
    "load_model",
    "make_learner",
    "open_experience_class",
    "save_model",
]
