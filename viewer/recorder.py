"""Stream a run's search trees, root Q-values and decisions to a Rerun recording (``.rrd``).

:class:`RerunRecorder` is an :class:`arlkit.observers.Observer`: the search planner hands it
the flat tree arrays between chunks of simulations and the runner hands it every decision
and step. Nothing here runs inside the compiled kernel (DESIGN.md, principle 5).

Entities and timelines (``{p}`` is the recorder's ``prefix``, empty by default):

``sim`` timeline: the cumulative simulation count over the run (step ``t``'s search covers
``(sims before t, sims before t + sims of t]``). ``step`` timeline: the real step ``t``.

* ``{p}search/tree``: ``GraphNodes`` + directed ``GraphEdges``: the tree after each real
  step's search (``step`` and ``sim``), and every ``tree_every`` simulations (``sim``).
  Node ids are the flat-array node indices as strings (``"0"`` is the root).
* ``{p}search/q/query_a{a}``, ``{p}search/q/no_query_a{a}``: the root's ``Q(i, a)`` every
  ``q_every`` simulations (``sim`` only; an untried edge is not logged).
* ``{p}search/visits/query_a{a}``, ``.../no_query_a{a}``: the root's visit counts, likewise.
* ``{p}step/...``: per real step (``step`` and ``sim``): ``state``, ``action``, ``queried``
  (0/1), ``reward`` (earned), ``observed_reward`` (only when queried), ``return`` (so far),
  ``root_q/{query,no_query}_a{a}`` (the final root Q of the search), ``posterior/mean_s{s}_a{a}``
  (posterior mean of each uncertain Bernoulli reward after the step's observation) and
  ``posterior/sd_s{s}_a{a}``.
* ``{p}decisions``: one ``TextLog`` line per step explaining the decision.
* ``{p}run``: a ``TextDocument`` with the run's environment, agent and seed (static).

The file is flushed after every real step, so a run that is killed leaves a recording that
reads back up to its last completed step.
"""

from __future__ import annotations

import math
import os
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from arlkit.errors import ArlkitError
from arlkit.observers import Observer

from arlkit_viewer.layout import DEFAULT_NODE_LIMIT, select_nodes, tidy_layout

__all__ = ["RerunRecorder", "default_blueprint", "explain_decision", "log_query_probability",
           "query_probability_blueprint", "APPLICATION_ID"]

APPLICATION_ID = "arlkit"

# Colours (RGB): the edge into a node was a query / not a query / the root.
QUERY_COLOR = (230, 120, 30)
NO_QUERY_COLOR = (50, 110, 220)
ROOT_COLOR = (120, 120, 120)
# Every logged tree is drawn inside x in [-TREE_HALF_WIDTH, TREE_HALF_WIDTH], y in [0, TREE_HEIGHT]
# (scene units), so the tree view's fixed visual bounds always frame it.
TREE_HALF_WIDTH = 800.0
TREE_HEIGHT = 1000.0
_QUERY_SERIES = [(230, 120, 30), (200, 40, 40), (170, 90, 0), (240, 170, 60), (150, 30, 90)]
_NO_QUERY_SERIES = [(50, 110, 220), (30, 170, 160), (20, 60, 140), (110, 160, 240), (80, 80, 200)]


def _rr():
    import rerun as rr

    return rr


def _edge_name(i: int, a: int) -> str:
    return f"{'query' if i else 'no_query'}_a{a}"


def _fmt(x: float) -> str:
    return "untried" if x is None or not math.isfinite(x) else f"{x:.3f}"


def explain_decision(t: int, state: int, query: bool, action: int, info: dict[str, Any],
                     regular_rl: bool = False) -> str:
    """A one-line account of the decision from the root statistics in ``info``, e.g.
    ``"t=4 s=0: no query, a=1: Q(1,1)=0.412 < Q(0,1)=0.441 after 20000 sims ..."``."""
    head = f"t={t} s={state}: "
    q = info.get("root_q")
    n = info.get("root_visits")
    if q is None or n is None:
        return head + (f"a={action}" if regular_rl else f"{'query' if query else 'no query'}, a={action}")
    q = np.asarray(q, dtype=float)
    n = np.asarray(n)
    sims = int(info.get("sims", int(n.sum())))
    i, a = int(bool(query)), int(action)
    chosen = q[i, a]
    # Best alternative action under the same query choice.
    others = [(q[i, b], b) for b in range(q.shape[1]) if b != a and n[i, b] > 0]
    alt = max(others) if others else None
    if regular_rl:
        line = f"{head}a={action}: Q({a})={_fmt(chosen)} [n={int(n[i, a])}]"
        if alt is not None:
            line += f" vs best other Q({alt[1]})={_fmt(alt[0])} [n={int(n[i, alt[1]])}]"
        return line + f" after {sims} sims"
    q1, q0 = q[1, a], q[0, a]
    if not math.isfinite(q1) or not math.isfinite(q0):
        cmp = "vs"
    elif q1 > q0:
        cmp = ">"
    elif q1 < q0:
        cmp = "<"
    else:
        cmp = "="
    line = (f"{head}{'query' if query else 'no query'}, a={action}: Q(1,{a})={_fmt(q1)} {cmp} "
            f"Q(0,{a})={_fmt(q0)} [n={int(n[1, a])} vs {int(n[0, a])}] after {sims} sims")
    if cmp == "=":
        line += " (tie broken by visits)"
    if alt is not None:
        line += f"; best other action Q({i},{alt[1]})={_fmt(alt[0])}"
    if info.get("stopped_early"):
        line += "; search stopped early at the node bound"
    return line


def _edge_array(first: list[str], second: list[str]):
    """Edges as an Arrow struct array (20x faster for rr.GraphEdges than a list of pairs)."""
    import pyarrow as pa

    fields = [pa.field("first", pa.utf8(), nullable=False), pa.field("second", pa.utf8(), nullable=False)]
    return pa.StructArray.from_arrays([pa.array(first, pa.utf8()), pa.array(second, pa.utf8())], fields=fields)


def _series_style(rr, i: int, a: int):
    palette = _QUERY_SERIES if i else _NO_QUERY_SERIES
    return rr.SeriesLines(names=f"Q({i},a{a})", colors=[palette[a % len(palette)]])


def default_blueprint(prefix: str = "", sims_per_step: int | None = None, collapse_side_panels: bool = False,
                      timeline: str = "sim"):
    """The default layout: the tree (left); the root Q traces over the current step's search
    (right, top); per-step plots in tabs (right, bottom: final root Q per step, posterior,
    state/action/queried/reward/return, root visits); the decision log along the bottom.

    With ``sims_per_step``, the Q and visit plots show the window of ``sims_per_step``
    simulations ending at the time cursor (the current step's search, when the cursor sits
    at the end of a step); without it they show the whole run. The time panel follows the
    newest data (a finished file opens at its end, a file being written updates live).
    ``collapse_side_panels`` folds the blueprint, selection and time panels (for screenshots).
    ``timeline`` is the one the time panel starts on (``"step"`` for agents that do not search)."""
    import rerun.blueprint as rrb

    p = _prefix(prefix)
    window = axis = None
    if sims_per_step:
        start = rrb.TimeRangeBoundary.cursor_relative(seq=-int(sims_per_step))
        end = rrb.TimeRangeBoundary.cursor_relative(seq=0)
        window = rrb.VisibleTimeRange("sim", start=start, end=end)
        axis = rrb.archetypes.TimeAxis(view_range=rrb.TimeRange(start=start, end=end))
    ba = rrb.archetypes
    # Per-step plots: from the start of the run up to the time cursor.
    whole = ba.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                 end=rrb.TimeRangeBoundary.cursor_relative(seq=0)))
    tree_view = rrb.GraphView(
        origin=f"{p}search/tree", name="search tree (edge into node: orange = query, blue = no query)",
        force_link=ba.ForceLink(enabled=False), force_many_body=ba.ForceManyBody(enabled=False),
        force_position=ba.ForcePosition(enabled=False),
        force_collision_radius=ba.ForceCollisionRadius(enabled=False), force_center=ba.ForceCenter(enabled=False),
        visual_bounds=rrb.VisualBounds2D(x_range=(-TREE_HALF_WIDTH - 60, TREE_HALF_WIDTH + 60),
                                         y_range=(-60, TREE_HEIGHT + 60)))
    q_view = rrb.TimeSeriesView(origin=f"{p}search/q", name="root Q(i,a) vs simulations (this step's search)",
                                time_ranges=window, axis_x=axis, plot_legend=rrb.Corner2D.RightBottom)
    visits_view = rrb.TimeSeriesView(origin=f"{p}search/visits", name="root visits N(i,a) vs simulations",
                                     time_ranges=window, axis_x=axis, plot_legend=rrb.Corner2D.LeftTop)
    per_step = rrb.Tabs(
        rrb.TimeSeriesView(origin=f"{p}step/root_q", name="final root Q per step", axis_x=whole),
        rrb.TimeSeriesView(origin=f"{p}step/posterior", name="posterior per step", axis_x=whole),
        rrb.TimeSeriesView(origin=f"{p}step", name="state, action, queried, reward, return", axis_x=whole,
                           contents=[f"+ {p}step/{k}" for k in ("state", "action", "queried", "reward",
                                                                 "observed_reward", "return")]),
        visits_view,
        rrb.TextDocumentView(origin=f"{p}run", name="run"),
        name="per step",
    )
    be = rrb.encodings
    log_view = rrb.TextLogView(
        origin=f"{p}decisions", name="decision log (Q(1,a) includes the query cost c)",
        columns=ba.TextLogColumns(
            timeline_columns=[be.TimelineColumn("step"), be.TimelineColumn("sim", visible=False)],
            text_log_columns=[be.TextLogColumn("LogLevel"), be.TextLogColumn("Body"),
                              be.TextLogColumn("EntityPath", visible=False)]))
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


def _prefix(prefix: str) -> str:
    prefix = (prefix or "").strip("/")
    return f"{prefix}/" if prefix else ""


def _open_stream(path, application_id: str, blueprint=None, recording_id=None):
    rr = _rr()
    if not str(path).strip():
        raise ArlkitError("cannot write a recording to an empty path; give a file name such as run.rrd")
    path = Path(path)
    try:  # fail here, with one readable line, rather than in Rerun's writer thread
        with open(path, "wb") as probe:
            probe.write(b"\0")  # a device that takes no data (/dev/full) fails here, not in Rerun
            probe.flush()
            if os.path.isfile(path):  # leave a regular file empty again (/dev/null cannot be truncated)
                probe.truncate(0)
    except (OSError, ValueError) as err:  # ValueError: a NUL byte in the path
        raise ArlkitError(f"cannot write recording {str(path)!r}: {getattr(err, 'strerror', None) or err}") from None
    rec = rr.RecordingStream(application_id, recording_id=recording_id or uuid.uuid4())
    try:
        rec.save(os.fspath(path), default_blueprint=blueprint)
    except RuntimeError as err:  # Rerun's writer: e.g. /dev/full, "No space left on device"
        raise ArlkitError(f"cannot write recording {str(path)!r}: {_rerun_reason(err)}") from None
    return rec


def _rerun_reason(err: BaseException) -> str:
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    return text.rsplit("Failed to write: ", 1)[-1]


class RerunRecorder(Observer):
    """Record a run to ``path`` (an ``.rrd`` file; no display needed).

    Parameters:
        path: the file to write, or ``None`` together with ``stream``.
        tree_every: also log the tree every this many simulations (0: once per real step).
        q_every: log the root Q-values and visits every this many simulations (0: only at
            the end of each search).
        max_tree_nodes: bound on the nodes logged per tree (most-visited first, connected
            to the root).
        label_limit: draw node labels when a tree has at most this many nodes (bigger trees
            draw circles; hovering a node in the viewer shows its label).
        stream: an existing ``rerun.RecordingStream`` to log into instead of a new file.
        prefix: an entity-path prefix (to put several runs in one stream).
        send_blueprint: send :func:`default_blueprint` with the recording.
    """

    def __init__(self, path=None, *, tree_every: int = 0, q_every: int = 500,
                 max_tree_nodes: int = DEFAULT_NODE_LIMIT, label_limit: int = 40, stream=None, prefix: str = "",
                 send_blueprint: bool = True, application_id: str = APPLICATION_ID):
        if (path is None) == (stream is None):
            raise ArlkitError("RerunRecorder: give exactly one of path and stream")
        for name, v in (("tree_every", tree_every), ("q_every", q_every)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise ArlkitError(f"RerunRecorder: {name} must be an integer >= 0, got {v!r}")
        if isinstance(max_tree_nodes, bool) or not isinstance(max_tree_nodes, (int, np.integer)) \
                or max_tree_nodes < 1:
            raise ArlkitError(f"RerunRecorder: max_tree_nodes must be an integer >= 1, got {max_tree_nodes!r}")
        self.path = None if path is None else Path(path)
        self.tree_every = int(tree_every)
        self.q_every = int(q_every)
        self.max_tree_nodes = int(max_tree_nodes)
        self.label_limit = int(label_limit)
        self.prefix = _prefix(prefix)
        self._send_blueprint = bool(send_blueprint)
        self._blueprint_sized = False
        steps = [k for k in (self.tree_every, self.q_every) if k > 0]
        #: Read by the planner: simulations between on_search_chunk calls.
        self.chunk_sims = math.gcd(*steps) if steps else 0
        self._own_stream = stream is None
        if stream is None:
            bp = default_blueprint(prefix) if send_blueprint else None
            stream = _open_stream(self.path, application_id, bp)
        self.rec = stream
        self._task = None
        self._sim_base = 0
        self._reset_search()
        self._styled: set[str] = set()
        self.steps_logged = 0

    # --- bookkeeping -------------------------------------------------------------------------
    def _reset_search(self):
        self._trace_sims: list[int] = []
        self._trace_q: list[np.ndarray] = []
        self._trace_n: list[np.ndarray] = []
        self._next_q = self.q_every
        self._next_tree = self.tree_every
        self._tree_logged_at = -1

    def _times(self, t: int | None, sims: int):
        self.rec.reset_time()
        if t is not None:
            self.rec.set_time("step", sequence=int(t))
        if self._sim_base + sims > 0:  # an agent that does not search has no sim timeline
            self.rec.set_time("sim", sequence=int(self._sim_base + sims))

    def _style_once(self, entity: str, make_archetype):
        if entity not in self._styled:
            self.rec.log(entity, make_archetype(), static=True)
            self._styled.add(entity)

    # --- observer hooks ----------------------------------------------------------------------
    def on_run_start(self, info):
        rr = _rr()
        self._task = info.get("task")
        self._sim_base = 0
        self._reset_search()
        name = f"{info.get('env', '?')}  {info.get('agent', '?')}  seed {info.get('seed', '?')}"
        if self._own_stream:
            self.rec.send_recording_name(name)
        task = self._task
        lines = [f"# {name}", "", f"* environment: `{info.get('env')}`", f"* agent: `{info.get('agent')}`",
                 f"* seed: {info.get('seed')}", f"* horizon: {info.get('horizon')} steps"]
        if task is not None:
            lines += [f"* states: {task.num_states}, actions: {list(map(int, task.num_actions))}",
                      f"* query cost c = {task.query_cost:g}" + (" (regular RL: no queries)" if task.regular_rl else ""),
                      f"* episode length: {task.episode_length}", f"* discount: {task.discount:g}"]
        lines += ["", "Timelines: `sim` = cumulative simulations over the run, `step` = real step.",
                  "Tree colours: orange = the edge into the node was a query, blue = no query, grey = root.",
                  "Node size grows with visits; labels: edge (q = query, r = observed reward), state, visits n, value v."]
        self.rec.log(f"{self.prefix}run", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN),
                     static=True)
        self.rec.flush()

    def on_search_chunk(self, t, sims_done, tree, root):
        rq, rn = root.get("root_q"), root.get("root_visits")
        if rq is not None and rn is not None:
            # Every q_every sims (q_every=0: none here; on_decision adds the search's end).
            if self.q_every and sims_done >= self._next_q:
                if not self._trace_sims or self._trace_sims[-1] != sims_done:
                    self._trace_sims.append(int(sims_done))
                    self._trace_q.append(np.asarray(rq, dtype=float).copy())
                    self._trace_n.append(np.asarray(rn).copy())
                while self._next_q <= sims_done:
                    self._next_q += self.q_every
        if self.tree_every and sims_done >= self._next_tree:
            self._times(t, sims_done)
            self._log_tree(tree)
            self._tree_logged_at = int(sims_done)
            while self._next_tree <= sims_done:
                self._next_tree += self.tree_every

    def on_decision(self, t, state, decision, info):
        rr = _rr()
        p = self.prefix
        query, action = bool(decision[0]), int(decision[1])
        task = self._task
        regular = bool(getattr(task, "regular_rl", False))
        sims = int(info.get("sims", 0) or 0)
        rq, rn = info.get("root_q"), info.get("root_visits")
        if rq is not None and rn is not None and (not self._trace_sims or self._trace_sims[-1] != sims):
            self._trace_sims.append(sims)
            self._trace_q.append(np.asarray(rq, dtype=float).copy())
            self._trace_n.append(np.asarray(rn).copy())
        if self._send_blueprint and not self._blueprint_sized and self._own_stream:
            # Now the search size is known: plot each step's search in its own window. An
            # agent that does not search gets the step timeline.
            self.rec.send_blueprint(default_blueprint(self.prefix, sims_per_step=sims or None,
                                                      timeline="sim" if sims > 0 else "step"))
            self._blueprint_sized = True
        self._send_traces(state)
        self._times(t, sims)
        tree = info.get("tree")
        if tree is not None and self._tree_logged_at != sims:
            self._log_tree(tree)
        if rq is not None:
            nA = self._num_actions(state, np.asarray(rq).shape[1])
            for i in (0, 1):
                if regular and i == 0:
                    continue
                for a in range(nA):
                    v = float(rq[i, a])
                    if math.isfinite(v):
                        ent = f"{p}step/root_q/{_edge_name(i, a)}"
                        self._style_once(ent, lambda: _series_style(rr, i, a))
                        self.rec.log(ent, rr.Scalars(v))
        text = explain_decision(t, state, query, action, info, regular)
        self.rec.log(f"{p}decisions", rr.TextLog(text, level="QUERY" if query else "NO_QUERY",
                                                 color=QUERY_COLOR if query else NO_QUERY_COLOR))
        self._last_reward_means = info.get("reward_means")
        self._last_sims = sims

    def on_step(self, record, agent):
        rr = _rr()
        p = self.prefix
        sims = getattr(self, "_last_sims", 0)
        self._times(record.t, sims)
        log = self.rec.log
        log(f"{p}step/state", rr.Scalars(float(record.state)))
        log(f"{p}step/action", rr.Scalars(float(record.action)))
        log(f"{p}step/queried", rr.Scalars(1.0 if record.query else 0.0))
        log(f"{p}step/reward", rr.Scalars(float(record.reward)))
        if record.observed_reward is not None:
            log(f"{p}step/observed_reward", rr.Scalars(float(record.observed_reward)))
        log(f"{p}step/return", rr.Scalars(float(record.return_so_far)))
        self._log_posterior(agent)
        self._sim_base += sims
        self._last_sims = 0
        self._reset_search()
        self.steps_logged += 1
        self.rec.flush()

    def on_run_end(self, result):
        rr = _rr()
        self.rec.reset_time()
        self.rec.log(f"{self.prefix}run/result", rr.TextDocument(
            f"return {result.total_return:.4g} (earned {result.earned:.4g}, {result.queries} queries at "
            f"c={result.query_cost:g}), {result.steps} steps, {result.wall_s:.3f}s"), static=True)
        self.close()

    def close(self):
        """Flush, and (for a recorder that opened its own file) close the file."""
        if self.rec is None:
            return
        self.rec.flush()
        if self._own_stream:
            self.rec.disconnect()  # finishes the file (writes its footer)
            self.rec = None

    # --- pieces ------------------------------------------------------------------------------
    def _num_actions(self, state, default):
        task = self._task
        if task is None:
            return default
        return int(task.num_actions[state])

    def _send_traces(self, state):
        if not self._trace_sims:
            return
        rr = _rr()
        p = self.prefix
        sims = np.asarray(self._trace_sims, dtype=np.int64) + self._sim_base
        q = np.stack(self._trace_q)
        n = np.stack(self._trace_n)
        regular = bool(getattr(self._task, "regular_rl", False))
        nA = self._num_actions(state, q.shape[2])
        for i in (0, 1):
            if regular and i == 0:
                continue
            for a in range(nA):
                name = _edge_name(i, a)
                ok = np.isfinite(q[:, i, a]) & (n[:, i, a] > 0)
                if not ok.any():
                    continue
                for kind, values in (("q", q[ok, i, a]), ("visits", n[ok, i, a].astype(np.float64))):
                    ent = f"{p}search/{kind}/{name}"
                    self._style_once(ent, lambda: _series_style(rr, i, a) if kind == "q" else rr.SeriesLines(
                        names=f"N({i},a{a})", colors=[(_QUERY_SERIES if i else _NO_QUERY_SERIES)[a % 5]]))
                    self.rec.send_columns(ent, indexes=[rr.TimeColumn("sim", sequence=sims[ok])],
                                          columns=rr.Scalars.columns(scalars=values))
        self._trace_sims, self._trace_q, self._trace_n = [], [], []

    def _log_tree(self, tree):
        rr = _rr()
        ar = tree.arrays
        nodes = select_nodes(ar, self.max_tree_nodes)
        if nodes.size == 0:
            return
        A = tree.num_actions
        pos = tidy_layout(ar, nodes)
        # Fit the layout into the fixed frame: x spread over the width, 250 units a level
        # until the height is used up.
        lo, hi = float(pos[:, 0].min()), float(pos[:, 0].max())
        if hi > lo:
            pos[:, 0] = (pos[:, 0] - 0.5 * (lo + hi)) * (2.0 * TREE_HALF_WIDTH / (hi - lo))
        else:
            pos[:, 0] = 0.0
        levels = float(pos[:, 1].max())
        if levels > 0:
            pos[:, 1] *= min(250.0, TREE_HEIGHT / levels)
        visits = ar.node_visits[nodes].astype(np.float64)
        vmax = max(1.0, float(visits.max()))
        radii = 4.0 + 20.0 * np.sqrt(visits / vmax)
        parent = ar.node_parent[nodes]
        edge = ar.node_edge[nodes]
        qi = np.where(edge >= 0, edge // A, -1)
        colors = np.empty((nodes.size, 3), dtype=np.uint8)
        colors[:] = NO_QUERY_COLOR
        colors[qi == 1] = QUERY_COLOR
        colors[parent < 0] = ROOT_COLOR
        state = ar.node_state[nodes]
        value = ar.node_value[nodes]
        reward = ar.node_reward[nodes]
        labels = []
        for k in range(nodes.size):
            if parent[k] < 0:
                head = "root"
            else:
                i, a = divmod(int(edge[k]), A)
                head = f"q a{a} r{int(reward[k])}" if i else f"a{a}"
            labels.append(f"{head} s{int(state[k])}\nn={int(visits[k])} v={float(value[k]):.2f}")
        ids = [str(int(v)) for v in nodes]
        has_parent = parent >= 0
        edges = _edge_array([str(int(pv)) for pv in parent[has_parent]], [str(int(v)) for v in nodes[has_parent]])
        self.rec.log(f"{self.prefix}search/tree",
                     rr.GraphNodes(ids, positions=pos, colors=colors, labels=labels, radii=radii,
                                   show_labels=bool(nodes.size <= self.label_limit)),
                     rr.GraphEdges(edges, graph_type=rr.GraphType.Directed))

    def _log_posterior(self, agent):
        rr = _rr()
        p = self.prefix
        belief = getattr(getattr(agent, "belief", None), "rewards", None)
        task = self._task
        if belief is not None and hasattr(belief, "counts"):  # categorical: the expected reward's mean and SD
            probs, levels = np.asarray(belief.probs(), float), np.asarray(belief.levels, float)
            mean = (probs * levels).sum(axis=-1)
            spread = (probs * levels ** 2).sum(axis=-1) - mean ** 2
            sd = np.sqrt(np.maximum(spread, 0.0) / (np.asarray(belief.counts, float).sum(axis=-1) + 1.0))
            uncertain = ~np.asarray(belief.known) & (levels.max(axis=-1) > levels.min(axis=-1))
        elif belief is not None:
            al, be = np.asarray(belief.alpha, float), np.asarray(belief.beta, float)
            mean = np.asarray(belief.mean(), float)
            sd = np.sqrt(al * be / ((al + be) ** 2 * (al + be + 1.0)))
            uncertain = ~np.asarray(belief.known) & (np.asarray(belief.scale) > 0)
        else:
            mean = getattr(self, "_last_reward_means", None)
            if mean is None:
                return
            mean = np.asarray(mean, float)
            sd = None
            uncertain = np.ones(mean.shape, dtype=bool)
        if task is not None:
            avail = np.arange(mean.shape[1])[None, :] < np.asarray(task.num_actions)[:, None]
            uncertain &= avail
        pairs = np.argwhere(uncertain)[:64]
        for s, a in pairs:
            log = self.rec.log
            log(f"{p}step/posterior/mean_s{s}_a{a}", rr.Scalars(float(mean[s, a])))
            if sd is not None:
                log(f"{p}step/posterior/sd_s{s}_a{a}", rr.Scalars(float(sd[s, a])))


# --- across runs: query probability per timestep (Figs. 4 and 9) ----------------------------------
def query_probability_blueprint(entity: str = "experiment/query_probability"):
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.TimeSeriesView(origin=entity, name="probability of querying per timestep",
                           axis_y=rrb.ScalarAxis(range=(0.0, 1.0))),
        rrb.TimePanel(timeline="timestep"),
    )


def log_query_probability(target, queried, label: str, *, entity: str = "experiment/query_probability",
                          application_id: str = APPLICATION_ID, color=None):
    """Log, for one agent/setting ``label``, the fraction of runs that queried at each
    timestep (the paper's Figs. 4 and 9) on a ``timestep`` timeline.

    ``queried`` is ``[runs, T]`` (bool or 0/1). ``target`` is a path (a new ``.rrd`` file
    is written, with a blueprint showing the plot) or a ``rerun.RecordingStream`` (several
    labels can then share one plot). Entities: ``{entity}/{label}`` (the mean) and
    ``{entity}/{label}/runs`` is not logged; the number of runs is in the series name.
    Returns the stream (flushed; a stream it opened on a path is closed)."""
    rr = _rr()
    q = np.asarray(queried)
    if q.ndim != 2 or q.shape[0] < 1 or q.shape[1] < 1:
        raise ArlkitError(f"log_query_probability: queried must have shape [runs, T], got {q.shape}")
    if not np.isin(q, (0, 1)).all():
        raise ArlkitError("log_query_probability: queried must hold 0/1 (or bool) values")
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in str(label)) or "series"
    own = not hasattr(target, "log")
    rec = _open_stream(target, application_id, query_probability_blueprint(entity)) if own else target
    prob = q.astype(np.float64).mean(axis=0)
    ent = f"{entity.strip('/')}/{safe}"
    style = rr.SeriesLines(names=f"{label} ({q.shape[0]} runs)", **({"colors": [color]} if color else {}))
    rec.log(ent, style, static=True)
    rec.send_columns(ent, indexes=[rr.TimeColumn("timestep", sequence=np.arange(q.shape[1]))],
                     columns=rr.Scalars.columns(scalars=prob))
    rec.flush()
    if own:
        rec.disconnect()
    return rec
