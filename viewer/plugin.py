"""The viewer's plugin: registers the Rerun recorder as the ``rerun`` observer component,
so that ``arlkit run --observer rerun:path=run.rrd,tree_every=2000`` composes it by spec
(``--record run.rrd`` is the short form), the ``rerun`` report recorder, which writes an
experiment report's numbers as a Rerun recording (``arlkit report``), and the ``view`` and
``compare`` commands."""

from __future__ import annotations

import attrs

from arlkit.hookspecs import hookimpl
from arlkit.params import param
from arlkit.registry import component

__all__ = ["RerunRecorderConfig", "register_observers", "RerunReportConfig",
    "register_report_recorders", "register_commands"]


@component("observer", "rerun")
@attrs.frozen
class RerunRecorderConfig:
    """Write a Rerun recording: search trees, root Q traces, the decision log (see docs/viewer.md)."""

    path: str = param("run.rrd", "the .rrd file to write")
    tree_every: int = param(0, "also log the tree every K simulations (0: once per real step)", ge=0)
    q_every: int = param(500, "log root Q and visits every K simulations (0: only at the search's end)", ge=0)
    max_tree_nodes: int = param(300, "most tree nodes logged per snapshot (most visited first)", ge=1)

    def build(self):
        from arlkit_viewer.recorder import RerunRecorder

        return RerunRecorder(self.path, tree_every=self.tree_every, q_every=self.q_every,
                             max_tree_nodes=self.max_tree_nodes)


@hookimpl
def register_observers(register):
    register(RerunRecorderConfig)


@component("report-recorder", "rerun")
@attrs.frozen
class RerunReportConfig:
    """Write an experiment report's tables and curves as a Rerun recording (NAME.rrd beside report.md)."""

    file_suffix = ".rrd"

    def build(self):
        from arlkit_viewer.report_recording import ReportRecorder

        return ReportRecorder()


@hookimpl
def register_report_recorders(register):
    register(RerunReportConfig)


@hookimpl
def register_commands(register):
    from arlkit_viewer import cli, compare, saved_tree

    register("view", cli.add_view, cli.cmd_view, "open a recording (arlkit run --record) in the Rerun viewer")
    register("view-tree", saved_tree.add_view_tree, saved_tree.cmd_view_tree,
             "log saved search trees (arlkit run --save-tree DIR) to a Rerun recording, every node or a filter")
    register("compare", compare.add_compare, compare.cmd_compare,
             "several agents on one environment and seed, side by side (one recording with --record)")
