"""Preloaded by the forkserver of ``arlkit reproduce --workers N`` (never imported
elsewhere): importing it makes the forkserver die with the process that started it (see
:mod:`arlkit.experiments.parentwatch`)."""

from arlkit.experiments.parentwatch import die_with_parent

__all__: list[str] = []

die_with_parent()
