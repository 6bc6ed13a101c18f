"""Monte-Carlo tree search for ARL: flat-array tree, compiled kernel, swappable parts."""

from arlkit.search.parts import BackupKernels, ExpansionKernels, RolloutKernels, SelectionKernels
from arlkit.search.planner import SearchPlanner, SearchPlannerConfig
from arlkit.search.tree import SearchTree

__all__ = ["SearchTree", "SearchPlanner", "SearchPlannerConfig", "ExpansionKernels", "SelectionKernels",
           "BackupKernels", "RolloutKernels"]
