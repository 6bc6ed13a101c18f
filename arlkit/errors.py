"""Errors a user can cause. Each carries one readable line naming the problem."""

__all__ = ["ArlkitError", "SpecError", "ConfigError"]


class ArlkitError(Exception):
    """Base class for every error arlkit raises on purpose (the CLI prints it as one line)."""


class SpecError(ArlkitError, ValueError):
    """A component spec (``NAME[:key=value,...]``) names an unknown component, key or bad value."""


class ConfigError(ArlkitError, ValueError):
    """A configuration or problem field holds a value outside its allowed range."""
