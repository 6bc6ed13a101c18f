"""Stream a run's search trees, root Q-values, the value of a query and the decisions to a
Rerun recording (``.rrd``).

:class:`RerunRecorder` is an :class:`arlkit.observers.Observer`: the search planner hands it
the flat tree arrays between chunks of simulations and the runner hands it every decision
(with the agent's evidence) and step. Nothing here runs inside the compiled kernel, and the
recorder reads only the evidence (``action_info``'s dict), never the agent's internals.

Entities and timelines (``{p}`` is the recorder's ``prefix``, empty by default):

``sim`` timeline: the cumulative simulation count over the run (step ``t``'s search covers
``(sims before t, sims before t + sims of t]``; with ``sim_stride`` it covers
``(t * sim_stride, t * sim_stride + sims of t]``, so that runs with different budgets line
up step by step). ``step`` timeline: the real step ``t``.

* ``{p}search/tree`` and ``{p}search/tree/labels``: the tree after each real step's search
  (``step`` and ``sim``), and every ``tree_every`` simulations (``sim``), with the chosen path
  (the decision's edge, then at each node the most visited child and the planner's best edge)
  in green: :mod:`arlkit_viewer.tree_entities` says how it is drawn.
* ``{p}search/q/query_a{a}``, ``{p}search/q/no_query_a{a}``: the root's ``Q(i, a)`` every
  ``q_every`` simulations (``sim`` only; an untried edge is not logged).
  ``{p}search/q/exact_query_a{a}``, ``.../exact_no_query_a{a}``: the exact Bayes-optimal
  ``Q*(i, a)`` at the current belief, as a flat segment over the step's search window, where
  the exact solver applies (known transitions, Beta-Bernoulli rewards, within ``exact_max_states``).
* ``{p}search/visits/query_a{a}``, ``.../no_query_a{a}``: the root's visit counts, likewise.
* ``{p}step/...``: per real step (``step`` and ``sim``): ``state``, ``action``, ``queried``
  (0/1), ``reward`` (earned), ``observed_reward`` (only when queried), ``return`` (so far),
  ``root_q/{query,no_query}_a{a}`` (the final root Q of the search) and
  ``root_q/exact_{query,no_query}_a{a}``, ``voi/estimate`` (``Q(1,a) - Q(0,a)`` for the
  chosen action), ``voi/minus_2se``, ``voi/plus_2se`` (when the planner reports
  ``root_q_se``), ``voi/exact``, ``query_changes_next`` (1: the tree's children say the
  observed reward would change the next decision, 0: it would not), and
  ``posterior/mean_s{s}_a{a}``, ``posterior/sd_s{s}_a{a}`` (the belief the decision used,
  from the evidence's ``reward_means`` and ``reward_sd``).
* ``{p}plots/root_q``, ``{p}plots/voi``: the same per-step values drawn on a step-indexed
  axis (:class:`arlkit_viewer.step_plot.StepPlot`: ``frame``, ``ticks``, ``series``),
  whatever timeline the viewer is on.
* ``{p}decisions``: one ``TextLog`` line per step explaining the decision;
  ``{p}decisions/if_queried``: one line per step saying what a query would change.
* ``{p}run``: a ``TextDocument`` with the run's environment, agent and seed (static).

The file is flushed after every real step. It is written under a temporary name beside the
target and renamed into place when the run ends
(:class:`arlkit_viewer.recording_file.PendingFile`): a run that fails or is interrupted
leaves the file that was at the target untouched, and one killed outright
(``kill -9``) leaves ``.NAME.PID.N.tmp``, which reads back up to its last completed step.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from arlkit.errors import ArlkitError
from arlkit.explain import consequences_text, explain_decision, query_consequences, value_of_information
from arlkit.observers import Observer

from arlkit_viewer.blueprint import default_blueprint
from arlkit_viewer.layout import DEFAULT_NODE_LIMIT, select_nodes
from arlkit_viewer.recording_file import APPLICATION_ID, import_rerun, open_stream
from arlkit_viewer.step_plot import StepPlot
# chosen_path and the colours are the tree's (tree_entities); named here too, where they always were
from arlkit_viewer.tree_entities import (NO_QUERY_COLOR, PATH_COLOR, QUERY_COLOR, ROOT_COLOR, chosen_path,
                                         log_search_tree)

__all__ = ["RerunRecorder", "chosen_path", "EXACT_MAX_STATES", "QUERY_COLOR", "NO_QUERY_COLOR", "ROOT_COLOR",
           "PATH_COLOR"]

#: The exact solver's own default budget of belief states (``bayes-optimal:max_states``).
EXACT_MAX_STATES = 5_000_000

_QUERY_SERIES = [(230, 120, 30), (200, 40, 40), (170, 90, 0), (240, 170, 60), (150, 30, 90)]
_NO_QUERY_SERIES = [(50, 110, 220), (30, 170, 160), (20, 60, 140), (110, 160, 240), (80, 80, 200)]
_EXACT_SERIES = [(250, 220, 120), (255, 150, 150), (230, 200, 90), (255, 230, 170), (220, 150, 200)]
_EXACT_NO_QUERY_SERIES = [(170, 210, 255), (150, 240, 220), (140, 180, 230), (200, 225, 255), (190, 190, 255)]
_VOI_COLOR = (235, 235, 235)
_VOI_BAND_COLOR = (140, 140, 140)
_VOI_EXACT_COLOR = (250, 220, 120)

def _edge_name(i: int, a: int) -> str:
    return f"{'query' if i else 'no_query'}_a{a}"


def _color(i: int, a: int, exact: bool = False):
    if exact:
        return (_EXACT_SERIES if i else _EXACT_NO_QUERY_SERIES)[a % 5]
    return (_QUERY_SERIES if i else _NO_QUERY_SERIES)[a % 5]


def _series_style(rr, i: int, a: int, exact: bool = False):
    name = f"Q*({i},a{a}) exact" if exact else f"Q({i},a{a})"
    return rr.SeriesLines(names=name, colors=[_color(i, a, exact)], widths=[1.0 if exact else 2.0])


def _prefix(prefix: str) -> str:
    prefix = (prefix or "").strip("/")
    return f"{prefix}/" if prefix else ""


class RerunRecorder(Observer):
    """Record a run to ``path`` (an ``.rrd`` file; no display needed).

    Parameters:
        path: the file to write, or ``None`` together with ``stream``.
        tree_every: also log the tree every this many simulations (0: once per real step).
        q_every: log the root Q-values and visits every this many simulations (0: only at
            the end of each search).
        max_tree_nodes: bound on the nodes logged per tree (most-visited first, connected
            to the root; the chosen path is always included).
        label_limit: the number of most-visited nodes (and the chosen path) drawn with their
            labels; every node's label also shows on hover.
        stream: an existing ``rerun.RecordingStream`` to log into instead of a new file.
        prefix: an entity-path prefix (to put several runs in one stream).
        send_blueprint: send :func:`default_blueprint` with the recording.
        application_id: Rerun's application id (made acceptable by
            :func:`arlkit_viewer.recording_file.safe_application_id`).
        exact: also log the exact Bayes-optimal Q at each step's belief where the exact solver
            applies (solved once per run, within ``exact_max_states`` belief states; otherwise
            a note in the decision log says why not).
        exact_max_states: the exact solver's budget (default: the solver's own, 5,000,000).
        sim_stride: put step ``t``'s search at ``sim`` in ``(t * sim_stride, ...]`` instead of
            after the previous steps' simulations (``arlkit compare`` lines runs up this way).
    """

    def __init__(self, path=None, *, tree_every: int = 0, q_every: int = 500,
                 max_tree_nodes: int = DEFAULT_NODE_LIMIT, label_limit: int = 40, stream=None, prefix: str = "",
                 send_blueprint: bool = True, application_id: str = APPLICATION_ID, exact: bool = True,
                 exact_max_states: int = EXACT_MAX_STATES, sim_stride: int | None = None):
        if (path is None) == (stream is None):
            raise ArlkitError("RerunRecorder: give exactly one of path and stream")
        for name, v, low in (("tree_every", tree_every, 0), ("q_every", q_every, 0), ("label_limit", label_limit, 0),
                             ("max_tree_nodes", max_tree_nodes, 1), ("exact_max_states", exact_max_states, 1)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ArlkitError(f"RerunRecorder: {name} must be an integer >= {low}, got {v!r}")
        if sim_stride is not None and (isinstance(sim_stride, bool) or not isinstance(sim_stride, (int, np.integer))
                                       or sim_stride < 1):
            raise ArlkitError(f"RerunRecorder: sim_stride must be an integer >= 1 or None, got {sim_stride!r}")
        self.path = None if path is None else Path(path)
        self.tree_every = int(tree_every)
        self.q_every = int(q_every)
        self.max_tree_nodes = int(max_tree_nodes)
        self.label_limit = int(label_limit)
        self.prefix = _prefix(prefix)
        self.exact = bool(exact)
        self.exact_max_states = int(exact_max_states)
        self.sim_stride = None if sim_stride is None else int(sim_stride)
        self._send_blueprint = bool(send_blueprint)
        self._blueprint_sized = False
        steps = [k for k in (self.tree_every, self.q_every) if k > 0]
        #: Read by the planner: simulations between on_search_chunk calls.
        self.chunk_sims = math.gcd(*steps) if steps else 0
        self._own_stream = stream is None
        self._pending = None
        if stream is None:
            bp = default_blueprint(prefix) if send_blueprint else None
            stream, self._pending = open_stream(self.path, application_id, bp)
        self.rec = stream
        self._task = None
        self._sim_base = 0
        self._reset_search()
        self._styled: set[str] = set()
        self.steps_logged = 0
        #: Why the exact answer is or is not in the recording (one line; set at run start).
        self.exact_note = ""
        self._shadow = None

    # --- bookkeeping -------------------------------------------------------------------------
    def _reset_search(self):
        self._trace_sims: list[int] = []
        self._trace_q: list[np.ndarray] = []
        self._trace_n: list[np.ndarray] = []
        self._next_q = self.q_every
        self._next_tree = self.tree_every

    def _base(self, t: int) -> int:
        return int(t) * self.sim_stride if self.sim_stride is not None else self._sim_base

    def _times(self, t: int | None, sims: int):
        self.rec.reset_time()
        if t is not None:
            self.rec.set_time("step", sequence=int(t))
            base = self._base(t)
            if base + sims > 0 or self.sim_stride is not None:  # an agent that does not search has no sims
                self.rec.set_time("sim", sequence=int(base + sims))

    def _style_once(self, entity: str, make_archetype):
        if entity not in self._styled:
            self.rec.log(entity, make_archetype(), static=True)
            self._styled.add(entity)

    def _regular(self) -> bool:
        return bool(getattr(self._task, "regular_rl", False))

    def _rule(self) -> tuple[str, float]:
        """The planner's decision rule (its ``decision`` and ``lcb_z`` keys; ``max-q`` for
        agents that have none), so that the tree's next decisions are read as it decides."""
        config = getattr(self, "_agent_config", None)
        return str(getattr(config, "decision", "max-q")), float(getattr(config, "lcb_z", 1.0))

    # --- observer hooks ----------------------------------------------------------------------
    def on_run_start(self, info):
        rr = import_rerun()
        self._task = info.get("task")
        self._agent_config = info.get("agent_config")
        self._expected_sims = getattr(self._agent_config, "sims", None)
        self._sim_base = 0
        self._reset_search()
        self._plot_q = StepPlot(f"{self.prefix}plots/root_q", y_label="root Q at the end of each step's search")
        self._plot_voi = StepPlot(f"{self.prefix}plots/voi", y_label="Q(1,a) - Q(0,a) of the chosen action",
                                  zero_line=True)
        name = f"{info.get('env', '?')}  {info.get('agent', '?')}  seed {info.get('seed', '?')}"
        if self._own_stream:
            self.rec.send_recording_name(name)
        self._setup_exact()
        task = self._task
        lines = [f"# {name}", "", f"* environment: `{info.get('env')}`", f"* agent: `{info.get('agent')}`",
                 f"* seed: {info.get('seed')}", f"* horizon: {info.get('horizon')} steps"]
        if task is not None:
            lines += [f"* states: {task.num_states}, actions: {list(map(int, task.num_actions))}",
                      f"* query cost c = {task.query_cost:g}" + (" (regular RL: no queries)" if task.regular_rl else ""),
                      f"* episode length: {task.episode_length}", f"* discount: {task.discount:g}"]
        lines += [f"* {self.exact_note}", "",
                  "Timelines: `sim` = cumulative simulations over the run, `step` = real step.",
                  "Tree colours: orange = the edge into the node was a query, blue = no query, grey = root, "
                  "green = the chosen path.",
                  "Node size grows with visits; labels: edge (q = query, r = observed reward), state, visits n, value v."]
        self.rec.log(f"{self.prefix}run", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN),
                     static=True)
        self.rec.log(f"{self.prefix}decisions/notes", rr.TextLog(self.exact_note, level="NOTE"), static=True)
        self.rec.flush()

    def _setup_exact(self):
        """Solve the Bayes-adaptive problem once (where the exact solver applies) and keep a
        shadow Bayes-optimal agent that sees the run's observations, for Q* at each belief."""
        import time

        self._shadow = None
        if not self.exact:
            self.exact_note = "exact Bayes-optimal Q: off (exact=False)"
            return
        task, config = self._task, self._agent_config
        if task is None:
            self.exact_note = "exact Bayes-optimal Q: not computed (the runner gave no task)"
            return
        try:
            from arlkit.agents.base import build_belief
            from arlkit.exact import solve_cached
            from arlkit.exact.agent import BayesOptimalAgent
            from arlkit.registry import get_registry

            reg = get_registry()
            slots = {s.key for s in getattr(type(config), "part_slots", ())}
            if {"rewards", "transitions"} <= slots:
                belief, prior = build_belief(reg, config, task), "the agent's prior"
            else:
                belief, prior = build_belief(reg, reg.config("agent", "bayes-optimal"), task), "the default prior"
            started = time.perf_counter()
            solution = solve_cached(task, belief.rewards, belief.transitions, max_states=self.exact_max_states)
            self._shadow = BayesOptimalAgent(task, solution, belief)
            self.exact_note = (f"exact Bayes-optimal Q: solved once for this run under {prior} "
                               f"({solution.num_states:,} belief states, {time.perf_counter() - started:.1f} s)")
        except (ArlkitError, MemoryError) as err:
            self.exact_note = f"exact Bayes-optimal Q: not computed: {str(err) or type(err).__name__}"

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
        final = self._expected_sims is not None and sims_done >= self._expected_sims
        if self.tree_every and sims_done >= self._next_tree:
            if not final:  # the decision logs the search's last tree, with its chosen path
                self._times(t, sims_done)
                self.log_tree(tree)
            while self._next_tree <= sims_done:
                self._next_tree += self.tree_every

    def on_decision(self, t, state, decision, info):
        rr = import_rerun()
        p = self.prefix
        query, action = bool(decision[0]), int(decision[1])
        regular = self._regular()
        sims = int(info.get("sims", 0) or 0)
        rq, rn = info.get("root_q"), info.get("root_visits")
        if rq is not None and rn is not None and (not self._trace_sims or self._trace_sims[-1] != sims):
            self._trace_sims.append(sims)
            self._trace_q.append(np.asarray(rq, dtype=float).copy())
            self._trace_n.append(np.asarray(rn).copy())
        if self._send_blueprint and not self._blueprint_sized and self._own_stream:
            # Now the search size is known: plot each step's search in its own window. An
            # agent that does not search gets the step timeline.
            self.rec.send_blueprint(default_blueprint(self.prefix, sims_per_step=(self.sim_stride or sims) or None,
                                                      timeline="sim" if sims > 0 else "step"))
            self._blueprint_sized = True
        exact_q = None
        if self._shadow is not None:
            exact_q = np.asarray(self._shadow.action_info(t, state)[1]["q_exact"], dtype=float)
        self._send_traces(t, state, sims, exact_q)
        self._times(t, sims)
        tree = info.get("tree")
        if tree is not None:
            self.log_tree(tree, decision)
        nA = self._num_actions(state, np.asarray(rq).shape[1] if rq is not None else
                               (exact_q.shape[1] if exact_q is not None else 0))
        rows = (1,) if regular else (0, 1)
        for i in rows:
            for a in range(nA):
                for kind, values, exact in (("", rq, False), ("exact_", exact_q, True)):
                    if values is None:
                        continue
                    v = float(values[i, a])
                    if not math.isfinite(v):
                        continue
                    ent = f"{p}step/root_q/{kind}{_edge_name(i, a)}"
                    self._style_once(ent, lambda: _series_style(rr, i, a, exact))
                    self.rec.log(ent, rr.Scalars(v))
                    self._plot_q.add(f"{kind}{_edge_name(i, a)}", f"{'Q*' if exact else 'Q'}({i},a{a})", t, v,
                                     _color(i, a, exact))
        if not regular:
            self._log_voi(t, action, info, exact_q)
            if tree is not None:
                cons = query_consequences(tree, action, False, *self._rule())
                self.rec.log(f"{p}decisions/if_queried", rr.TextLog(consequences_text(t, action, cons),
                                                                    level="IF_QUERIED"))
                if cons["changes"] is not None:
                    self.rec.log(f"{p}step/query_changes_next", rr.Scalars(1.0 if cons["changes"] else 0.0))
        text = explain_decision(t, state, query, action, info, regular, exact_q=exact_q, rule=self._rule()[0])
        self.rec.log(f"{p}decisions", rr.TextLog(text, level="QUERY" if query else "NO_QUERY",
                                                 color=QUERY_COLOR if query else NO_QUERY_COLOR))
        self._log_posterior(info)
        self._plot_q.log(self.rec)
        self._plot_voi.log(self.rec)
        self._last_sims = sims
        self._last_state = state

    def _log_voi(self, t, action, info, exact_q):
        rr = import_rerun()
        p = self.prefix
        voi = value_of_information(info, action)
        if voi is not None:
            self._style_once(f"{p}step/voi/estimate", lambda: rr.SeriesLines(names="Q(1,a)-Q(0,a)",
                                                                            colors=[_VOI_COLOR], widths=[2.0]))
            self.rec.log(f"{p}step/voi/estimate", rr.Scalars(voi.diff))
            self._plot_voi.add("estimate", "Q(1,a)-Q(0,a)", t, voi.diff, _VOI_COLOR)
            if math.isfinite(voi.se):
                for name, v in (("minus_2se", voi.diff - 2 * voi.se), ("plus_2se", voi.diff + 2 * voi.se)):
                    self._style_once(f"{p}step/voi/{name}", lambda: rr.SeriesLines(
                        names=name.replace("_", " ").replace("2se", "2 SE"), colors=[_VOI_BAND_COLOR]))
                    self.rec.log(f"{p}step/voi/{name}", rr.Scalars(v))
                    self._plot_voi.add(name, name.replace("_", " ").replace("2se", "2 SE"), t, v, _VOI_BAND_COLOR)
        if exact_q is not None:
            d = float(exact_q[1, action] - exact_q[0, action])
            if math.isfinite(d):
                self._style_once(f"{p}step/voi/exact", lambda: rr.SeriesLines(names="Q*(1,a)-Q*(0,a) exact",
                                                                             colors=[_VOI_EXACT_COLOR]))
                self.rec.log(f"{p}step/voi/exact", rr.Scalars(d))
                self._plot_voi.add("exact", "Q*(1,a)-Q*(0,a)", t, d, _VOI_EXACT_COLOR)

    def on_step(self, record, agent):
        rr = import_rerun()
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
        self._style_once(f"{p}step/return", lambda: rr.SeriesLines(
            names="return" + (f" ({p.rstrip('/').rsplit('/', 1)[-1]})" if p else "")))
        log(f"{p}step/return", rr.Scalars(float(record.return_so_far)))
        if self._shadow is not None:
            from arlkit.agents.base import Decision

            self._shadow.observe(record.t, record.state, Decision(record.query, record.action),
                                 record.observed_reward, record.next_state, record.episode_end)
        self._sim_base += sims
        self._last_sims = 0
        self._reset_search()
        self.steps_logged += 1
        self.rec.flush()

    def on_run_end(self, result):
        rr = import_rerun()
        self.rec.reset_time()
        self.rec.log(f"{self.prefix}run/result", rr.TextDocument(
            f"return {result.total_return:.4g} (earned {result.earned:.4g}, {result.queries} queries at "
            f"c={result.query_cost:g}), {result.steps} steps, {result.wall_s:.3f}s"), static=True)
        self.close()

    def on_run_abort(self):
        """The run failed or was interrupted: a recording of its own file is discarded (the
        file at ``path`` is left as it was)."""
        self.close(keep=False)

    def close(self, keep: bool = True):
        """Flush, and (for a recorder that opened its own file) close the file: renamed into
        place at ``path`` when ``keep``, else deleted."""
        if self.rec is None:
            return
        self.rec.flush()
        if self._own_stream:
            self.rec.disconnect()  # finishes the file (writes its footer)
            self.rec = None
            if self._pending is not None:
                self._pending.commit() if keep else self._pending.discard()

    # --- pieces ------------------------------------------------------------------------------
    def _num_actions(self, state, default):
        task = self._task
        if task is None:
            return default
        return int(task.num_actions[state])

    def _send_traces(self, t, state, sims, exact_q):
        rr = import_rerun()
        p = self.prefix
        base = self._base(t)
        regular = self._regular()
        if exact_q is not None and sims > 0:
            window = np.array([base + 1, base + sims], dtype=np.int64)
            for i in ((1,) if regular else (0, 1)):
                for a in range(self._num_actions(state, exact_q.shape[1])):
                    v = float(exact_q[i, a])
                    if not math.isfinite(v):
                        continue
                    ent = f"{p}search/q/exact_{_edge_name(i, a)}"
                    self._style_once(ent, lambda: _series_style(rr, i, a, exact=True))
                    self.rec.send_columns(ent, indexes=[rr.TimeColumn("sim", sequence=window)],
                                          columns=rr.Scalars.columns(scalars=np.array([v, v])))
        if not self._trace_sims:
            return
        sims_t = np.asarray(self._trace_sims, dtype=np.int64) + base
        q = np.stack(self._trace_q)
        n = np.stack(self._trace_n)
        nA = self._num_actions(state, q.shape[2])
        for i in ((1,) if regular else (0, 1)):
            for a in range(nA):
                name = _edge_name(i, a)
                ok = np.isfinite(q[:, i, a]) & (n[:, i, a] > 0)
                if not ok.any():
                    continue
                for kind, values in (("q", q[ok, i, a]), ("visits", n[ok, i, a].astype(np.float64))):
                    ent = f"{p}search/{kind}/{name}"
                    self._style_once(ent, lambda: _series_style(rr, i, a) if kind == "q" else rr.SeriesLines(
                        names=f"N({i},a{a})", colors=[_color(i, a)]))
                    self.rec.send_columns(ent, indexes=[rr.TimeColumn("sim", sequence=sims_t[ok])],
                                          columns=rr.Scalars.columns(scalars=values))
        self._trace_sims, self._trace_q, self._trace_n = [], [], []

    def log_tree(self, tree, decision=None, nodes=None, path=None):
        """Log ``tree`` (``nodes``: the ids to draw, closed under parents; default the
        ``max_tree_nodes`` most visited) with ``path`` (default: the decision's chosen path) in
        green (:func:`arlkit_viewer.tree_entities.log_search_tree`)."""
        if nodes is None:
            nodes = select_nodes(tree.arrays, self.max_tree_nodes)
        if nodes.size == 0:
            return
        if path is None:
            path = chosen_path(tree, decision, self._regular(), *self._rule()) if decision is not None else []
        log_search_tree(self.rec, f"{self.prefix}search/tree", tree, nodes, path, self.label_limit)

    def _log_posterior(self, info):
        """The belief the decision used, from the evidence (``reward_means``, ``reward_sd``)."""
        rr = import_rerun()
        p = self.prefix
        mean = info.get("reward_means")
        if mean is None:
            return
        mean = np.asarray(mean, float)
        sd = info.get("reward_sd")
        sd = None if sd is None else np.asarray(sd, float)
        uncertain = (sd > 0) if sd is not None else np.ones(mean.shape, dtype=bool)
        task = self._task
        if task is not None:
            uncertain &= np.arange(mean.shape[1])[None, :] < np.asarray(task.num_actions)[:, None]
        for s, a in np.argwhere(uncertain)[:64]:
            self.rec.log(f"{p}step/posterior/mean_s{s}_a{a}", rr.Scalars(float(mean[s, a])))
            if sd is not None:
                self.rec.log(f"{p}step/posterior/sd_s{s}_a{a}", rr.Scalars(float(sd[s, a])))
