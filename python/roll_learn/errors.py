"""Errors raised by roll_learn; every one is a `RollError`."""


class RollError(Exception):
    """Base class of the errors of roll."""


class ConfigError(RollError):
    """A spec names something that does not exist or cannot be used (a class, option, path)."""


class NotEnoughExperiences(RollError):
    """A learning problem has fewer experiences than it needs to learn."""


class UninformativeExperiences(NotEnoughExperiences):
    """A learning problem's experiences leave nothing to learn (every target is the same)."""


class ModelFileError(ConfigError):
    """A model file that cannot be used: corrupt, not a model, or made for another problem or
    another version of its spec. `path` is the file, `reason` what is wrong with it."""

    def __init__(self, path: object, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class DamagedModelFile(ModelFileError):
    """A model file whose content is not what roll saved: unreadable, of a type roll does not
    trust, a damaged record, or an estimator that fails roll's checks. `damage` says what is
    wrong, `remedy` how to make the file anew (learning its problem again)."""

    def __init__(self, path: object, damage: str, remedy: str) -> None:
        self.damage, self.remedy = damage, remedy
        super().__init__(path, f"{damage}; {remedy}")


class DamagedModel(ValueError):
    """A model whose content cannot be what roll saved: the message says what is wrong."""
