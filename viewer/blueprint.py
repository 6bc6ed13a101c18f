"""The viewer layouts: one run (:func:`default_blueprint`), several runs side by side
(:func:`compare_blueprint`), and the query probability across runs."""

from __future__ import annotations

__all__ = ["default_blueprint", "compare_blueprint", "query_probability_blueprint", "TREE_HALF_WIDTH",
           "TREE_HEIGHT"]

# Every logged tree is drawn inside x in [-TREE_HALF_WIDTH, TREE_HALF_WIDTH], y in [0, TREE_HEIGHT]
# (scene units), so the tree view's fixed visual bounds always frame it.
TREE_HALF_WIDTH = 800.0
TREE_HEIGHT = 1000.0


def _prefix(prefix: str) -> str:
    prefix = (prefix or "").strip("/")
    return f"{prefix}/" if prefix else ""


def _windows(sims_per_step):
    """(visible time range, x axis) of a plot that shows the search ending at the cursor."""
    import rerun.blueprint as rrb

    if not sims_per_step:
        return None, None
    start = rrb.TimeRangeBoundary.cursor_relative(seq=-int(sims_per_step))
    end = rrb.TimeRangeBoundary.cursor_relative(seq=0)
    return (rrb.VisibleTimeRange("sim", start=start, end=end),
            rrb.archetypes.TimeAxis(view_range=rrb.TimeRange(start=start, end=end)))


def _tree_view(p: str, name: str):
    import rerun.blueprint as rrb

    ba = rrb.archetypes
    return rrb.GraphView(
        origin=f"{p}search/tree", name=name,
        force_link=ba.ForceLink(enabled=False), force_many_body=ba.ForceManyBody(enabled=False),
        force_position=ba.ForcePosition(enabled=False),
        force_collision_radius=ba.ForceCollisionRadius(enabled=False), force_center=ba.ForceCenter(enabled=False),
        visual_bounds=rrb.VisualBounds2D(x_range=(-TREE_HALF_WIDTH - 60, TREE_HALF_WIDTH + 60),
                                         y_range=(-60, TREE_HEIGHT + 60)))


def _step_plot_view(entity: str, name: str):
    import rerun.blueprint as rrb

    from arlkit_viewer.step_plot import PLOT_HEIGHT, PLOT_WIDTH

    return rrb.Spatial2DView(origin=entity, name=name,
                             visual_bounds=rrb.VisualBounds2D(x_range=(-90, PLOT_WIDTH + 260),
                                                              y_range=(-40, PLOT_HEIGHT + 70)))


def _log_view(p: str, name: str):
    import rerun.blueprint as rrb

    ba, be = rrb.archetypes, rrb.encodings
    return rrb.TextLogView(
        origin=f"{p}decisions", name=name,
        columns=ba.TextLogColumns(
            timeline_columns=[be.TimelineColumn("step"), be.TimelineColumn("sim", visible=False)],
            text_log_columns=[be.TextLogColumn("LogLevel"), be.TextLogColumn("Body"),
                              be.TextLogColumn("EntityPath", visible=False)]))


def default_blueprint(prefix: str = "", sims_per_step: int | None = None, collapse_side_panels: bool = False,
                      timeline: str = "sim"):
    """The default layout: the tree (left; the chosen path in green); the root Q traces over
    the current step's search, with the exact Bayes-optimal Q* where it was computed (right,
    top); per-step plots in tabs (right, bottom: final root Q per step and the value of a
    query per step on step-indexed axes, the posterior, state/action/queried/reward/return,
    root visits, the run); the decision log, with what a query would change, along the bottom.

    With ``sims_per_step``, the Q and visit plots show the window of ``sims_per_step``
    simulations ending at the time cursor (the current step's search, when the cursor sits
    at the end of a step); without it they show the whole run. The time panel follows the
    newest data (a finished file opens at its end, a file being written updates live).
    ``collapse_side_panels`` folds the blueprint, selection and time panels (for screenshots).
    ``timeline`` is the one the time panel starts on (``"step"`` for agents that do not search)."""
    import rerun.blueprint as rrb

    p = _prefix(prefix)
    window, axis = _windows(sims_per_step)
    ba = rrb.archetypes
    whole = ba.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                 end=rrb.TimeRangeBoundary.cursor_relative(seq=0)))
    tree_view = _tree_view(p, "search tree (edge into node: orange = query, blue = no query; green = chosen path)")
    q_view = rrb.TimeSeriesView(origin=f"{p}search/q",
                                name="root Q(i,a) vs simulations (this step's search; Q*: the exact Bayes-optimal value)",
                                time_ranges=window, axis_x=axis, plot_legend=rrb.Corner2D.RightBottom)
    visits_view = rrb.TimeSeriesView(origin=f"{p}search/visits", name="root visits N(i,a) vs simulations",
                                     time_ranges=window, axis_x=axis, plot_legend=rrb.Corner2D.LeftTop)
    per_step = rrb.Tabs(
        _step_plot_view(f"{p}plots/root_q", "final root Q per step (x: step)"),
        _step_plot_view(f"{p}plots/voi", "value of a query per step, ± 2 SE (x: step)"),
        rrb.TimeSeriesView(origin=f"{p}step/posterior", name="posterior per step", axis_x=whole),
        rrb.TimeSeriesView(origin=f"{p}step", name="state, action, queried, reward, return", axis_x=whole,
                           contents=[f"+ {p}step/{k}" for k in ("state", "action", "queried", "reward",
                                                                 "observed_reward", "return")]),
        visits_view,
        rrb.TextDocumentView(origin=f"{p}run", name="run"),
        name="per step",
    )
    log_view = _log_view(p, "decision log (Q(1,a) includes the query cost c)")
    side = "collapsed" if collapse_side_panels else "expanded"
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(tree_view, rrb.Vertical(q_view, per_step, row_shares=[1, 1]), column_shares=[3, 2]),
            log_view,
            row_shares=[4, 1],
        ),
        rrb.TimePanel(timeline=timeline, state=side, play_state="following"),
        rrb.BlueprintPanel(state=side),
        rrb.SelectionPanel(state=side),
    )


def compare_blueprint(prefixes: list[str], labels: list[str], sims_per_step: int | None = None,
                      collapse_side_panels: bool = False):
    """Runs side by side, one column each (labelled by ``labels``): its tree, its root-Q race
    and its decision log; below them, the return so far of every run on one plot."""
    import rerun.blueprint as rrb

    window, axis = _windows(sims_per_step)
    columns = []
    for prefix, label in zip(prefixes, labels):
        p = _prefix(prefix)
        columns.append(rrb.Vertical(
            _tree_view(p, f"{label}: search tree"),
            rrb.TimeSeriesView(origin=f"{p}search/q", name=f"{label}: root Q(i,a) vs simulations",
                               time_ranges=window, axis_x=axis, plot_legend=rrb.Corner2D.RightBottom),
            _log_view(p, f"{label}: decision log"),
            row_shares=[3, 2, 2], name=label))
    whole = rrb.archetypes.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                             end=rrb.TimeRangeBoundary.cursor_relative(seq=0)))
    returns = rrb.TimeSeriesView(origin="/", name="return so far, every run", axis_x=whole,
                                 contents=[f"+ /{_prefix(p)}step/return" for p in prefixes])
    side = "collapsed" if collapse_side_panels else "expanded"
    return rrb.Blueprint(
        rrb.Vertical(rrb.Horizontal(*columns), returns, row_shares=[5, 1]),
        rrb.TimePanel(timeline="sim", state=side, play_state="following"),
        rrb.BlueprintPanel(state=side),
        rrb.SelectionPanel(state=side),
    )


def query_probability_blueprint(entity: str = "experiment/query_probability"):
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.TimeSeriesView(origin=entity, name="probability of querying per timestep",
                           axis_y=rrb.ScalarAxis(range=(0.0, 1.0))),
        rrb.TimePanel(timeline="timestep"),
    )
