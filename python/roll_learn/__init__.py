"""roll_learn: experience classes, learning systems and their evaluation (RoLL paper, 4.2 and 5)."""

from roll_learn.errors import ConfigError, NotEnoughExperiences, RollError
from roll_learn.evaluation import compare_to_mean
from roll_learn.experience import Experience
from roll_learn.experience_classes import (
    EXPERIENCE_CLASSES,
    ArffExperience,
    DatabaseExperience,
    ExperienceClass,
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
    "DatabaseExperience",
    "Experience",
    "ExperienceClass",
    "LearningSystem",
    "MeanRegressor",
    "MemoryExperience",
    "NotEnoughExperiences",
    "RollError",
    "compare_to_mean",
    "fit_learner",
    "load_model",
    "make_learner",
    "open_experience_class",
    "save_model",
]
