"""The Rerun tree inspector (issue 5): what is recorded is what the planner computed.

Recordings are read back from the .rrd file with rerun.chunk.RrdReader (through
arlkit_viewer.readback) and compared with values captured from the planner by a second
observer in the same run.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

pytest.importorskip("rerun")

from arlkit.cli import main as cli_main
from arlkit.cli.common import load_problem_from_args
from arlkit.errors import ArlkitError
from arlkit.observers import Observer
from arlkit.registry import get_registry
from arlkit.runner import run
from arlkit_viewer.layout import select_nodes, tidy_layout
from arlkit_viewer.readback import complete_prefix_length, read_recording, scalar_series, tree_at
from arlkit.explain import explain_decision
from arlkit_viewer.query_probability import log_query_probability
from arlkit_viewer.recorder import PATH_COLOR, RerunRecorder, chosen_path
from arlkit_viewer.recording_file import safe_application_id

ROOT = Path(__file__).resolve().parents[1]
_SCRIPT = Path(sys.executable).with_name("arlkit")
ARLKIT = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "arlkit.cli"]

T, SIMS, CHUNK = 5, 2000, 250


class Capture(Observer):
    """Keeps copies of what the planner hands its observers."""

    chunk_sims = 0  # the recorder's q_every sets the chunk size

    def __init__(self):
        self.chunks = {}  # t -> [(sims_done, root_q, root_visits)]
        self.infos = {}  # t -> dict(root_q, root_visits, sims, tree copy, decision)

    def on_search_chunk(self, t, sims_done, tree, root):
        self.chunks.setdefault(t, []).append((sims_done, root["root_q"].copy(), root["root_visits"].copy()))

    def on_decision(self, t, state, decision, info):
        if "root_q" not in info:  # an agent that does not search
            return
        self.infos[t] = {"root_q": info["root_q"].copy(), "root_visits": info["root_visits"].copy(),
                         "sims": info["sims"], "tree": info["tree"].copy(), "decision": decision, "state": state,
                         "reward_means": info["reward_means"].copy(), "reward_sd": info["reward_sd"].copy(),
                         "root_q_se": None if info.get("root_q_se") is None else info["root_q_se"].copy()}

    def on_step(self, record, agent):
        self.steps = getattr(self, "steps", []) + [record]


def _problem(trials=T):
    return load_problem_from_args(f"bandit:trials={trials}")


def _agent(sims=SIMS):
    return get_registry().config("agent", f"bamcp++:sims={sims}")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    cap = Capture()
    rec = RerunRecorder(path, q_every=CHUNK, max_tree_nodes=10**6)
    result = run(_problem(), _agent(), seed=3, observers=[rec, cap])
    return path, cap, result, read_recording(path)


def _name(i, a):
    return f"{'query' if i else 'no_query'}_a{a}"


def test_recording_does_not_change_the_run(recorded):
    _, _, result, _ = recorded
    plain = run(_problem(), _agent(), seed=3)
    assert plain.total_return == result.total_return
    assert np.array_equal(plain.actions, result.actions) and np.array_equal(plain.queried, result.queried)


def test_root_q_and_visits_equal_the_planners_own_values(recorded):
    _, cap, result, rows = recorded
    assert sorted(cap.infos) == list(range(T))
    base = 0
    for t in range(T):
        info = cap.infos[t]
        chunks = cap.chunks[t]
        assert [c[0] for c in chunks] == list(range(CHUNK, SIMS + 1, CHUNK))  # every q_every sims, then the end
        assert chunks[-1][0] == info["sims"] == SIMS
        assert np.array_equal(chunks[-1][2], info["root_visits"])
        for i in (0, 1):
            for a in range(2):
                times_q, q = scalar_series(rows[f"/search/q/{_name(i, a)}"])
                times_n, n = scalar_series(rows[f"/search/visits/{_name(i, a)}"])
                want = [(base + s, rq[i, a], rn[i, a]) for s, rq, rn in chunks if rn[i, a] > 0]
                got_q = [(s, v) for s, v in zip(times_q, q) if base < s <= base + SIMS]
                got_n = [(s, v) for s, v in zip(times_n, n) if base < s <= base + SIMS]
                assert [s for s, _ in got_q] == [s for s, _, _ in want]
                assert [v for _, v in got_q] == [w for _, w, _ in want]  # exact: same float64
                assert [int(v) for _, v in got_n] == [int(w) for _, _, w in want]
                # The final value on the step timeline is the returned root_q.
                final = [r for r in rows[f"/step/root_q/{_name(i, a)}"] if r.get("step") == t]
                if info["root_visits"][i, a] > 0:
                    assert final[-1]["Scalars:scalars"][0] == info["root_q"][i, a]
                    assert final[-1]["sim"] == base + SIMS
                else:
                    assert not final and math.isnan(info["root_q"][i, a])
        base += info["sims"]


def test_tree_entity_holds_the_node_ids_and_directed_edges(recorded):
    _, cap, _, rows = recorded
    tree_rows = rows["/search/tree"]
    for t in range(T):
        tree = cap.infos[t]["tree"]
        ar = tree.arrays
        n = tree.num_nodes
        got = tree_at(tree_rows, t)
        assert sorted(got["node_ids"], key=int) == [str(v) for v in range(n)]
        want_edges = {(str(int(ar.node_parent[v])), str(v)) for v in range(1, n)}
        assert len(got["edges"]) == n - 1 and set(got["edges"]) == want_edges
        assert got["directed"] == 2  # rerun GraphType.Directed
        ids = [int(v) for v in got["node_ids"]]
        labels = dict(zip(ids, got["labels"]))
        assert labels[0].startswith("root")
        for v in ids:
            assert f"s{int(ar.node_state[v])}" in labels[v] and f"n={int(ar.node_visits[v])}" in labels[v]
        pos = dict(zip(ids, map(tuple, got["positions"])))
        for p, c in want_edges:
            assert pos[int(p)][1] < pos[int(c)][1]  # children are drawn below their parent


def test_per_step_log_matches_the_run(recorded):
    _, cap, result, rows = recorded
    steps = lambda ent: [r for r in rows[ent] if "step" in r]  # noqa: E731
    assert [r["step"] for r in steps("/step/return")] == list(range(T))
    assert [r["Scalars:scalars"][0] for r in steps("/step/queried")] == [float(q) for q in result.queried]
    assert [r["Scalars:scalars"][0] for r in steps("/step/action")] == [float(a) for a in result.actions]
    assert steps("/step/return")[-1]["Scalars:scalars"][0] == pytest.approx(result.total_return)
    texts = [r["TextLog:text"][0] for r in steps("/decisions")]
    assert len(texts) == T
    for t, text in enumerate(texts):
        d = cap.infos[t]["decision"]
        assert text.startswith(f"t={t} s=0: {'query' if d.query else 'no query'}, a={d.action}: ")
        assert f"after {SIMS} sims" in text
    # Posterior means: Beta(0.5, 0.5) prior, updated only by queried rewards.
    means = steps("/step/posterior/mean_s0_a0")
    assert len(means) == T and all(0.0 < r["Scalars:scalars"][0] < 1.0 for r in means)
    # A finished recording has a footer (RrdReader.store() only works on such files).
    import rerun.chunk as rc

    assert rc.RrdReader(str(recorded[0])).store() is not None


def test_explanation_reads_as_the_issue_asks():
    info = {"root_q": np.array([[0.2, 0.44], [0.1, 0.41]]), "root_visits": np.array([[10, 15000], [5, 4985]]),
            "sims": 20000}
    text = explain_decision(7, 4, False, 1, info)
    assert text.startswith("t=7 s=4: no query, a=1: Q(1,1)=0.410 < Q(0,1)=0.440 [n=4985 vs 15000] after 20000 sims")
    info["root_q"][0, 0] = np.nan
    info["root_visits"][0, 0] = 0
    assert "best other action" not in explain_decision(7, 4, False, 1, info)
    assert explain_decision(0, 0, True, 0, {}) == "t=0 s=0: query, a=0"


def test_tree_bound_keeps_the_most_visited_nodes_connected_to_the_root(recorded):
    _, cap, _, _ = recorded
    tree = cap.infos[0]["tree"]
    ar = tree.arrays
    n = tree.num_nodes
    assert n > 60
    for limit in (1, 7, 40):
        sel = select_nodes(ar, limit)
        assert len(sel) == limit and sel[0] == 0
        keep = set(sel.tolist())
        assert all(int(ar.node_parent[v]) in keep for v in sel if v != 0)  # connected to the root
        rest = np.setdiff1d(np.arange(n), sel)
        assert ar.node_visits[sel].min() >= ar.node_visits[rest].max()  # most-visited first
    assert len(select_nodes(ar, 10**6)) == n


def test_tidy_layout_is_layered_and_non_overlapping(recorded):
    _, cap, _, _ = recorded
    tree = cap.infos[0]["tree"]
    ar = tree.arrays
    sel = select_nodes(ar, 100)
    pos = tidy_layout(ar, sel)
    at = {int(v): pos[k] for k, v in enumerate(sel)}
    assert np.array_equal(pos[:, 1], ar.node_depth[sel] - ar.node_depth[sel].min())
    for depth in np.unique(pos[:, 1]):
        xs = pos[pos[:, 1] == depth, 0]
        assert len(np.unique(xs)) == len(xs)  # no two nodes of a level on top of each other
    kids = {}
    for v in sel[1:]:
        kids.setdefault(int(ar.node_parent[v]), []).append(int(v))
    for p, cs in kids.items():
        xs = [at[c][0] for c in cs]
        assert min(xs) <= at[p][0] <= max(xs)  # a parent sits over its children
    assert at[0][0] == 0.0


def test_tree_to_networkx_has_the_node_and_edge_attributes(recorded):
    _, cap, _, _ = recorded
    tree = cap.infos[0]["tree"]
    ar = tree.arrays
    A = tree.num_actions
    g = tree.to_networkx()
    assert isinstance(g, nx.DiGraph) and g.number_of_nodes() == tree.num_nodes
    assert nx.is_arborescence(g) and g.in_degree(0) == 0
    for v, d in g.nodes(data=True):
        assert d == {"state": int(ar.node_state[v]), "depth": int(ar.node_depth[v]),
                     "visits": int(ar.node_visits[v]), "value": float(ar.node_value[v]),
                     "reward": int(ar.node_reward[v])}
    for p, c, d in g.edges(data=True):
        i, a = divmod(int(ar.node_edge[c]), A)
        assert d == {"query": bool(i), "action": a, "edge_visits": int(ar.edge_visits[p, i, a]),
                     "edge_q": float(ar.edge_q[p, i, a])}
        assert g.nodes[c]["depth"] == g.nodes[p]["depth"] + 1
        assert (g.nodes[c]["reward"] == -1) == (not d["query"])  # a query edge observes a reward
        assert c in tree.children(p, i, a)
    assert g.nodes[0]["visits"] == SIMS


def test_tree_every_logs_snapshots_on_the_sim_timeline(tmp_path):
    path = tmp_path / "snap.rrd"
    run(_problem(2), _agent(1000), seed=1, observers=[RerunRecorder(path, tree_every=400, q_every=0)])
    rows = read_recording(path)
    sims = [r["sim"] for r in rows["/search/tree"] if "sim" in r]
    assert sims == [400, 800, 1000, 1400, 1800, 2000]
    # q_every=0: the root values once per search, at its end.
    assert scalar_series(rows["/search/q/no_query_a0"])[0] == [1000, 2000]


def test_query_probability_across_runs(tmp_path):
    q = np.array([[1, 0, 0, 1], [1, 1, 0, 0], [1, 0, 0, 0]], dtype=bool)
    path = tmp_path / "qp.rrd"
    log_query_probability(path, q, "bamcp++ T=4")
    rows = read_recording(path)
    ent = rows["/experiment/query_probability/bamcp___T_4"]
    assert scalar_series(ent, "timestep") == ([0, 1, 2, 3], [1.0, 1 / 3, 0.0, 1 / 3])
    assert ent[0]["SeriesLines:names"] == ["bamcp++ T=4 (3 runs)"]
    with pytest.raises(ArlkitError, match=r"shape \[runs, T\]"):
        log_query_probability(tmp_path / "bad.rrd", np.zeros(3), "x")


def test_recorder_rejects_bad_arguments(tmp_path):
    with pytest.raises(ArlkitError, match="cannot write recording"):
        RerunRecorder(tmp_path / "missing-dir" / "x.rrd")
    with pytest.raises(ArlkitError, match="tree_every must be an integer >= 0"):
        RerunRecorder(tmp_path / "x.rrd", tree_every=-1)


def test_view_command_errors_are_one_line(tmp_path, capsys):
    assert cli_main(["view", str(tmp_path / "nope.rrd")]) == 2
    assert capsys.readouterr().err.strip() == f"arlkit: error: no such recording: {tmp_path / 'nope.rrd'}"
    bad = tmp_path / "bad.rrd"
    bad.write_text("hello")
    assert cli_main(["view", str(bad)]) == 2
    assert "is not a Rerun recording" in capsys.readouterr().err
    good = tmp_path / "good.rrd"
    good.write_bytes(b"RRF2" + bytes(8))
    assert cli_main(["view", str(good), "--web", "--port", "9191", "--print-command"]) == 0
    out = capsys.readouterr().out.split()
    assert out[0].endswith("rerun") and os.path.exists(out[0])
    assert out[1:] == ["--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", "9191", "--port", "9876",
                       str(good)]


def test_torn_last_message_is_dropped(recorded, tmp_path):
    data = recorded[0].read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2 + 7])
    assert complete_prefix_length(cut.read_bytes()) < len(data) // 2 + 7
    rows = read_recording(cut)
    steps = [r["step"] for r in rows.get("/step/return", []) if "step" in r]
    assert steps == list(range(len(steps)))


def test_a_message_completed_between_two_reads_is_read_not_raised(recorded, tmp_path, monkeypatch):
    """A live writer can finish its torn last message after Rerun's reader failed on it and
    before the bytes are read again; the read must use that snapshot, not raise (seen in
    test_sigkilled_run_reads_back_up_to_its_last_completed_step under load)."""
    import arlkit_viewer.readback as readback
    whole = read_recording(recorded[0])
    real, calls = readback._read_chunks, []

    def torn_on_first_read(path):
        calls.append(path)
        if len(calls) == 1:
            raise RuntimeError("Failed to decode frame: Message payload exceeds file size")
        return real(path)

    monkeypatch.setattr(readback, "_read_chunks", torn_on_first_read)
    assert read_recording(recorded[0]) == whole and len(calls) == 2


def test_sigkilled_run_reads_back_up_to_its_last_completed_step(tmp_path):
    """The recording is written under a temporary name and renamed at the run's end (issue
    26, item 5): a killed run leaves that temporary file, readable up to its last step, and
    nothing at the target."""
    target = tmp_path / "killed.rrd"
    path = None
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(ARLKIT + ["run", "--env", "bandit:trials=200", "--agent", "bamcp++:sims=20000",
                                      "--record", str(target), "--quiet"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    done = 0
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.3)
            path = next(tmp_path.glob(".killed.rrd.*.tmp"), None)
            if path is not None and path.exists() and path.stat().st_size > 0:
                done = len([r for r in read_recording(path).get("/step/return", []) if "step" in r])
                if done >= 3:
                    break
        assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read()!r}"
        assert done >= 3, "no three steps recorded in time"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not target.exists()
    rows = read_recording(path)
    ret = [r for r in rows["/step/return"] if "step" in r]
    last = len(ret) - 1
    assert last >= 2 and [r["step"] for r in ret] == list(range(last + 1))
    # Every completed step is whole: its decision, its tree, its state/action/queried.
    for ent in ("/decisions", "/step/state", "/step/action", "/step/queried"):
        assert [r["step"] for r in rows[ent] if "step" in r][: last + 1] == list(range(last + 1))
    for t in range(last + 1):
        tree = tree_at(rows["/search/tree"], t)
        assert "0" in tree["node_ids"] and len(tree["edges"]) == len(tree["node_ids"]) - 1
    # The return adds up step by step: reward minus c for each query.
    q = [r["Scalars:scalars"][0] for r in rows["/step/queried"] if "step" in r]
    rew = [r["Scalars:scalars"][0] for r in rows["/step/reward"] if "step" in r]
    total = 0.0
    for t in range(last + 1):
        total += rew[t] - 0.5 * q[t]
        assert ret[t]["Scalars:scalars"][0] == pytest.approx(total)


def test_the_recorder_is_an_observer_component(tmp_path):
    """`--observer rerun:...` composes the recorder by spec, like any other component."""
    from arlkit import make_agent_config, make_problem

    reg = get_registry()
    comp = reg.get("observer", "rerun")
    assert comp.plugin == "viewer"
    path = tmp_path / "spec.rrd"
    recorder = reg.config("observer", f"rerun:path={path},q_every=100,max_tree_nodes=20").build()
    run(make_problem("bandit", episodes=2), make_agent_config("bamcp++:sims=300"), seed=0, observers=[recorder])
    assert path.stat().st_size > 0


# --- issue 13: the inspector answers "why" --------------------------------------------------------
def _at(rows, ent, t):
    """The value logged on entity ``ent`` at real step ``t`` (the last row of that step)."""
    hits = [r for r in rows.get(ent, []) if r.get("step") == t]
    return hits[-1]["Scalars:scalars"][0] if hits else None


def test_value_of_a_query_is_the_planners_q1_minus_q0_of_the_chosen_action(recorded):
    _, cap, _, rows = recorded
    assert all(cap.infos[t]["root_q_se"] is not None for t in range(T))  # the planner reports its SE
    for t in range(T):
        info = cap.infos[t]
        a = info["decision"].action
        want = info["root_q"][1, a] - info["root_q"][0, a]
        assert _at(rows, "/step/voi/estimate", t) == want  # exact: the same float64 subtraction
        text = [r["TextLog:text"][0] for r in rows["/decisions"] if r.get("step") == t][-1]
        assert f"value of a query Q(1,{a})-Q(0,{a}) = {want:+.3f}" in text
        if info["root_q_se"] is None:  # a planner that keeps no second moments: said, not invented
            assert "SE unknown" in text and "/step/voi/plus_2se" not in rows
            continue
        se = math.sqrt(info["root_q_se"][1, a] ** 2 + info["root_q_se"][0, a] ** 2)  # independent edges
        assert _at(rows, "/step/voi/minus_2se", t) == pytest.approx(want - 2 * se, rel=1e-12)
        assert _at(rows, "/step/voi/plus_2se", t) == pytest.approx(want + 2 * se, rel=1e-12)
        verdict = "within noise" if abs(want) < 2 * se else ("querying" if want > 0 else "not querying")
        assert f"{want:+.3f} ± {se:.3f} (SE): {verdict}" in text


class _EvidenceAgent:
    """An agent whose evidence is fixed by the test: root Q, its SE, the posterior."""

    def __init__(self, task, q, se):
        self.task, self.q, self.se = task, np.asarray(q, float), np.asarray(se, float)

    def act(self, t, state):
        return self.action_info(t, state)[0]

    def action_info(self, t, state):
        from arlkit.agents.base import Decision

        info = {"root_q": self.q + t, "root_visits": np.array([[10, 900], [10, 400]]), "root_q_se": self.se,
                "sims": 1320, "reward_means": np.array([[0.25 + 0.1 * t, 0.5]]),
                "reward_sd": np.array([[0.2, 0.0]])}
        return Decision(False, 1), info

    def observe(self, *args):
        pass

    def summary(self):
        return {}

    @property
    def belief(self):  # the recorder must read the posterior from the evidence, never from here
        raise AssertionError("the recorder reached into agent.belief")


def _evidence_agent_config(q, se):
    import attrs

    from arlkit.registry import component

    @component("agent", "evidence-test")
    @attrs.frozen
    class Config:
        """Fixed evidence."""

        def build(self, task, seed, oracle=None):
            return _EvidenceAgent(task, q, se)

    return Config()


def test_the_voi_band_and_verdict_follow_the_evidence_and_the_posterior_comes_from_it(tmp_path):
    path = tmp_path / "ev.rrd"
    q = [[5.0, 5.15], [4.0, 5.00]]
    se = [[0.5, 0.03], [0.5, 0.04]]  # diff -0.15, SE sqrt(0.03^2 + 0.04^2) = 0.05: 3 SE, not within noise
    run(_problem(3), _evidence_agent_config(q, se), seed=0, observers=[RerunRecorder(path, exact=False)])
    rows = read_recording(path)
    for t in range(3):
        assert _at(rows, "/step/voi/estimate", t) == pytest.approx(-0.15)
        assert _at(rows, "/step/voi/minus_2se", t) == pytest.approx(-0.25)
        assert _at(rows, "/step/voi/plus_2se", t) == pytest.approx(-0.05)
        assert _at(rows, "/step/posterior/mean_s0_a0", t) == pytest.approx(0.25 + 0.1 * t)
        assert _at(rows, "/step/posterior/sd_s0_a0", t) == pytest.approx(0.2)
    assert "/step/posterior/mean_s0_a1" not in rows  # its SD is 0: nothing uncertain to plot
    text = [r["TextLog:text"][0] for r in rows["/decisions"] if "step" in r][0]
    assert "value of a query Q(1,1)-Q(0,1) = -0.150 ± 0.050 (SE): not querying is better by 3.0 SE" in text
    from arlkit.explain import VOI

    assert VOI(1, 0.06, 0.05).text().endswith("within noise (|z| = 1.2 < 2)")


def _next_decision(ar, node):
    """The planner's rule at ``node``, by brute force: the (i, a) with the highest (Q, visits),
    the first in (i, a) order on a tie (as SearchPlanner._choose)."""
    cands = [(ar.edge_q[node, i, a], ar.edge_visits[node, i, a], -i, -a)
             for i in (0, 1) for a in range(ar.edge_q.shape[2]) if ar.edge_visits[node, i, a] > 0]
    return None if not cands else (-max(cands)[2], -max(cands)[3])


def test_what_a_query_would_change_is_read_from_the_trees_children(recorded):
    from arlkit.explain import consequences_text, query_consequences

    _, cap, _, rows = recorded
    lines = {r["step"]: r["TextLog:text"][0] for r in rows["/decisions/if_queried"] if "step" in r}
    assert sorted(lines) == list(range(T))
    for t in range(T):
        info = cap.infos[t]
        tree, a = info["tree"], info["decision"].action
        ar = tree.arrays
        kids = [c for c in range(1, tree.num_nodes) if ar.node_parent[c] == 0 and ar.node_edge[c] == tree.num_actions + a]
        cons = query_consequences(tree, a)
        assert sorted((o.reward, o.next_state) for o in cons["query"]) == sorted(
            (int(ar.node_reward[c]), int(ar.node_state[c])) for c in kids)
        for o in cons["query"]:
            c = next(c for c in kids if (ar.node_reward[c], ar.node_state[c]) == (o.reward, o.next_state))
            mine = None if o.next_action is None else (int(o.next_query), o.next_action)
            assert (o.visits, mine) == (int(ar.node_visits[c]), _next_decision(ar, c))
        decided = [(o.next_query, o.next_action) for o in cons["query"] if o.next_action is not None]
        if len(decided) == 2:  # the bandit: one next state, rewards 0 and 1
            assert cons["changes"] == (decided[0] != decided[1])
            assert _at(rows, "/step/query_changes_next", t) == float(cons["changes"])
        assert lines[t] == consequences_text(t, a, cons)
        assert lines[t].startswith(f"t={t} if it queried a={a}: r=0 -> ")


def _exact_qs(records, trials):
    """Q* at each real step's belief, from a Bayes-optimal agent fed the run's observations."""
    from arlkit.agents.base import Decision, build_belief
    from arlkit.exact import solve_cached
    from arlkit.exact.agent import BayesOptimalAgent

    task = _problem(trials).task()
    belief = build_belief(get_registry(), _agent(), task)
    shadow = BayesOptimalAgent(task, solve_cached(task, belief.rewards, belief.transitions), belief)
    out = []
    for rec in records:
        out.append(shadow.action_info(rec.t, rec.state)[1]["q_exact"])
        shadow.observe(rec.t, rec.state, Decision(rec.query, rec.action), rec.observed_reward, rec.next_state,
                       rec.episode_end)
    return out


def test_the_exact_bayes_optimal_q_is_beside_the_planners_on_the_same_plots(recorded, tmp_path):
    _, cap, result, rows = recorded
    want = _exact_qs(cap.steps, T)  # what the runner handed the observers
    notes = rows["/decisions/notes"][0]["TextLog:text"][0]
    assert notes.startswith("exact Bayes-optimal Q: solved once for this run under the agent's prior (70 belief")
    base = 0
    for t in range(T):
        for i in (0, 1):
            for a in range(2):
                assert _at(rows, f"/step/root_q/exact_{_name(i, a)}", t) == want[t][i, a]
                # On the race plot: a flat segment over the step's search window.
                times, values = scalar_series(rows[f"/search/q/exact_{_name(i, a)}"])
                seg = [(s, v) for s, v in zip(times, values) if base < s <= base + SIMS]
                assert seg == [(base + 1, want[t][i, a]), (base + SIMS, want[t][i, a])]
        a = cap.infos[t]["decision"].action
        assert _at(rows, "/step/voi/exact", t) == want[t][1, a] - want[t][0, a]
        base += SIMS
    # At the prior (step 0) of the paper's bandit at T = 5 no query pays: V* = 0.5 T.
    assert max(want[0][0]) == pytest.approx(2.5) and "Bayes-optimal: no query" in [
        r["TextLog:text"][0] for r in rows["/decisions"] if r.get("step") == 0][0]
    # An agent that queries moves the belief: Q* follows the observed rewards step by step
    # (an agent without a belief of its own gets the default prior, Beta(0.5, 0.5)).
    path, cap2 = tmp_path / "fn.rrd", Capture()
    run(_problem(T), get_registry().config("agent", "first-n:n=2"), seed=1, observers=[RerunRecorder(path), cap2])
    rows2 = read_recording(path)
    want2 = _exact_qs(cap2.steps, T)
    assert sum(r.query for r in cap2.steps) >= 2 and not np.allclose(want2[0], want2[T - 1] + (T - 1) * 0.5)
    for t in range(T):
        for i in (0, 1):
            for a in range(2):
                assert _at(rows2, f"/step/root_q/exact_{_name(i, a)}", t) == want2[t][i, a]


def test_the_exact_answer_is_skipped_with_a_note_when_it_does_not_apply(tmp_path):
    for env, recorder_args, fragment in [
            ("bandit:trials=5", {"exact_max_states": 10}, "over the budget max_states=10"),
            ("late-fork:n=2,transitions=unknown,episodes=2", {}, "are not known to the agent")]:
        path = tmp_path / "skip.rrd"
        run(load_problem_from_args(env), _agent(300), seed=0,
            observers=[RerunRecorder(path, **recorder_args)])
        rows = read_recording(path)
        note = rows["/decisions/notes"][0]["TextLog:text"][0]
        assert note.startswith("exact Bayes-optimal Q: not computed: ") and fragment in note, note
        assert not [e for e in rows if "exact" in e]


def test_the_chosen_path_is_green_and_labelled(recorded):
    _, cap, _, rows = recorded
    for t in range(T):
        info = cap.infos[t]
        tree = info["tree"]
        ar = tree.arrays
        # The path by hand: the decision's edge, then the most visited child and the best edge.
        want, node, edge = [0], 0, (int(info["decision"].query), info["decision"].action)
        while True:
            kids = tree.children(node, *edge)
            if not kids:
                break
            node = max(kids, key=lambda c: (ar.node_visits[c], -c))
            want.append(node)
            edge = _next_decision(ar, node)
            if edge is None:
                break
        assert chosen_path(tree, info["decision"]) == want
        row = [r for r in rows["/search/tree"] if r.get("step") == t][-1]
        colors = dict(zip(map(int, row["GraphNodes:node_ids"]), row["GraphNodes:colors"]))
        green = (PATH_COLOR[0] << 24) | (PATH_COLOR[1] << 16) | (PATH_COLOR[2] << 8) | 0xFF
        assert {v for v, c in colors.items() if c == green} == set(want[1:])
        labelled = [r for r in rows["/search/tree/labels"] if r.get("step") == t][-1]
        ids = set(map(int, labelled["GraphNodes:node_ids"]))
        top = set(np.argsort(-ar.node_visits[: tree.num_nodes], kind="stable")[:40].tolist())
        assert ids == top | set(want) and labelled["GraphNodes:show_labels"] == [True]


def test_the_per_step_plot_has_a_step_indexed_axis(recorded):
    from arlkit_viewer.step_plot import StepPlot

    _, cap, _, rows = recorded
    last = [r for r in rows["/plots/root_q/series"] if r.get("step") == T - 1][-1]
    k = [lab.split(" ")[0] for lab in last["Points2D:labels"]].index("Q(1,a1)")
    strip = np.asarray(last["LineStrips2D:strips"][k])
    plot = StepPlot("x")
    for t in range(T):  # everything plotted at the last step, planner's and exact values
        for key in [k for k in rows if k.startswith("/step/root_q/")]:
            v = _at(rows, key, t)
            if v is not None:
                plot.add(key, key, t, v, (0, 0, 0))
    assert float(last["Points2D:labels"][k].split(" ")[1]) == pytest.approx(cap.infos[T - 1]["root_q"][1, 1],
                                                                            abs=5e-4)
    t_max, lo, hi = plot.bounds()
    x, y = StepPlot.transform(np.arange(T), [cap.infos[t]["root_q"][1, 1] for t in range(T)], t_max, lo, hi)
    assert np.allclose(strip[:, 0], x) and np.allclose(strip[:, 1], y)
    assert t_max == T - 1 and np.allclose(np.diff(strip[:, 0]), strip[1, 0])  # one step = one x unit


def test_application_ids_are_accepted_by_rerun_as_they_are(tmp_path):
    for text, want in [("arlkit", "arlkit"), ("arlkit-compare", "arlkit-compare"), ("fig4 T=30", "fig4 T-30"),
                       ("bamcp++", "bamcp--"), ("a.b", "a-b"), ("", "arlkit"), ("x" * 300, "x" * 180)]:
        assert safe_application_id(text) == want
    code = ("import sys; from arlkit_viewer.recorder import RerunRecorder\n"
            "from arlkit_viewer.query_probability import log_query_probability\n"
            "import numpy as np\n"
            f"RerunRecorder({str(tmp_path / 'a.rrd')!r}, application_id='bamcp++ T=30 v0.1').close()\n"
            f"log_query_probability({str(tmp_path / 'b.rrd')!r}, np.ones((2, 3)), 'x', application_id='a.b')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "migration" not in p.stderr and "WARN" not in p.stderr, p.stderr


def test_compare_records_both_agents_side_by_side_on_the_same_seed(tmp_path):
    from arlkit_viewer.compare import agent_labels, compare_runs

    path = tmp_path / "cmp.rrd"
    agents = ["bamcp:sims=600", "bamcp++:sims=1000"]
    runs = compare_runs("bandit:trials=4", agents, seed=2, record=str(path))
    assert agent_labels(agents) == ["bamcp", "bamcp-pp"] and agent_labels(["x:a=1", "x:a=2"]) == ["x-1", "x-2"]
    rows = read_recording(path)
    for spec, r in zip(agents, runs):
        alone = run(_problem(4), get_registry().config("agent", spec), seed=2)
        assert np.array_equal(alone.actions, r["result"].actions) and alone.total_return == r["result"].total_return
        p = f"/agents/{r['label']}"
        texts = [x["TextLog:text"][0] for x in rows[f"{p}/decisions"] if "step" in x]
        assert len(texts) == 4 and all(tx.startswith(f"t={t} s=0: ") for t, tx in enumerate(texts))
        assert [x["Scalars:scalars"][0] for x in rows[f"{p}/step/queried"] if "step" in x] == [
            float(q) for q in alone.queried]
        assert len([x for x in rows[f"{p}/search/tree"] if "step" in x]) == 4
        # Step t's search sits in (t * 1000, t * 1000 + sims] for both: they line up step by step.
        sims = int(spec.split("=")[1])
        assert [x["sim"] for x in rows[f"{p}/decisions"] if "step" in x] == [t * 1000 + sims for t in range(4)]
