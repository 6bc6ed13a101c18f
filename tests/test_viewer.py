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

from arlkit.cli import load_problem_from_args, main as cli_main
from arlkit.errors import ArlkitError
from arlkit.observers import Observer
from arlkit.registry import get_registry
from arlkit.runner import run
from arlkit_viewer.layout import select_nodes, tidy_layout
from arlkit_viewer.readback import complete_prefix_length, read_recording, scalar_series, tree_at
from arlkit_viewer.recorder import RerunRecorder, explain_decision, log_query_probability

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
        self.infos[t] = {"root_q": info["root_q"].copy(), "root_visits": info["root_visits"].copy(),
                         "sims": info["sims"], "tree": info["tree"].copy(), "decision": decision}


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


def test_sigkilled_run_reads_back_up_to_its_last_completed_step(tmp_path):
    path = tmp_path / "killed.rrd"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(ARLKIT + ["run", "--env", "bandit:trials=200", "--agent", "bamcp++:sims=20000",
                                      "--record", str(path), "--quiet"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    done = 0
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.3)
            if path.exists() and path.stat().st_size > 0:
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
