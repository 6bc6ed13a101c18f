"""Errors a user can cause. Each carries one readable line naming the problem."""

__all__ = ["ArlkitError", "SpecError", "ConfigError", "exception_line"]


class ArlkitError(Exception):
    """Base class for every error arlkit raises on purpose (the CLI prints it as one line)."""


class SpecError(ArlkitError, ValueError):
    """A component spec (``NAME[:key=value,...]``) names an unknown component, key or bad value."""


class ConfigError(ArlkitError, ValueError):
    """A configuration or problem field holds a value outside its allowed range."""


def exception_line(err: BaseException) -> str:
    """An exception as one short line (its text may be long, multi-line, or fail to render)."""
    try:
        text = str(err)
    except Exception:  # an exception whose __str__ raises
        text = ""
    lines = text.strip().splitlines()
    line = f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__
    return line if len(line) <= 300 else line[:297] + "..."
