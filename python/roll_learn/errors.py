"""Errors raised by roll_learn; every one is a `RollError`."""


class RollError(Exception):
    """Base class of the errors of roll."""


class ConfigError(RollError):
    """A spec names something that does not exist or cannot be used (a class, option, path)."""


class NotEnoughExperiences(RollError):
    """A learning problem has fewer experiences than it needs to learn."""
