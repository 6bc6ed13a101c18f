"""Preloaded by the forkserver of :mod:`arlkit.workers` pools (never imported
elsewhere): importing it makes the forkserver die with the process that started it (see
:mod:`arlkit.workers.parentwatch`)."""

from arlkit.workers.parentwatch import die_with_parent

__all__: list[str] = []

die_with_parent()
