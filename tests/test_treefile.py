"""Trees as data: ``arlkit run --save-tree DIR``, :func:`arlkit.search.treefile.load_tree`
(bit for bit), networkx, and ``arlkit view-tree`` (every node, or a depth/visits filter)."""

import json

import networkx as nx
import numpy as np
import pytest

import arlkit
from arlkit.cli import main
from arlkit.errors import ArlkitError
from arlkit.observers import Observer
from arlkit.search.tree import TreeArrays
from arlkit.search.treefile import TreeSaver, load_tree, save_tree, saved_trees


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


class _Keep(Observer):
    """Each step's tree as the planner handed it to the observers (trimmed copies)."""

    def __init__(self):
        self.trees = []

    def on_decision(self, t, state, decision, info):
        self.trees.append(info["tree"].copy())


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("trees") / "run"
    keep = _Keep()
    saver = TreeSaver(folder, {"env": "bandit", "agent": "bamcp++:sims=3000", "seed": 4})
    result = arlkit.run(arlkit.make_problem("bandit", episodes=6), arlkit.make_agent_config("bamcp++:sims=3000"),
                        seed=4, observers=[saver, keep])
    return folder, keep.trees, result


def test_every_step_is_saved_and_loads_back_bit_for_bit(saved):
    folder, trees, result = saved
    files = saved_trees(folder)
    assert [p.name for p in files] == [f"step-{t:06d}.npz" for t in range(result.steps)]
    for t, (path, want) in enumerate(zip(files, trees)):
        tree, header = load_tree(path)
        assert tree.num_nodes == want.num_nodes > 1 and tree.num_actions == want.num_actions
        for name in TreeArrays._fields:
            assert _same_bits(getattr(tree.arrays, name), getattr(want.arrays, name)), (t, name)
        assert header["step"] == t and header["agent"] == "bamcp++:sims=3000" and header["seed"] == 4
        assert header["decision"] == {"query": bool(result.queried[t]), "action": int(result.actions[t])}
        assert header["num_nodes"] == want.num_nodes and header["sims"] == 3000
        assert header["regular_rl"] is False and header["decision_rule"] == "max-q"
        assert header["arrays"]["edge_q"] == {"dtype": "<f8", "shape": [want.num_nodes, 2, want.num_actions]}
    # the root Q the decision used is the loaded tree's
    tree, _ = load_tree(files[0].with_suffix(".json"))
    np.testing.assert_array_equal(tree.root_visits(), trees[0].root_visits())


def test_a_loaded_tree_opens_as_networkx(saved):
    folder, trees, _ = saved
    g = load_tree(saved_trees(folder)[0]).tree.to_networkx()
    want = trees[0].to_networkx()
    assert isinstance(g, nx.DiGraph) and nx.is_tree(g) and g.number_of_nodes() == trees[0].num_nodes
    assert dict(g.nodes(data=True)) == dict(want.nodes(data=True))
    assert list(g.edges(data=True)) == list(want.edges(data=True))


def test_save_tree_round_trips_a_hand_made_tree(tmp_path):
    from arlkit.search.tree import SearchTree

    tree = SearchTree(num_actions=3, capacity=8)
    rng = np.random.default_rng(0)
    n = 5
    for name, a in zip(TreeArrays._fields[:-1], tree.arrays[:-1]):
        a[:n] = rng.integers(-1, 100, size=a[:n].shape) if a.dtype.kind == "i" else rng.normal(size=a[:n].shape)
    tree.arrays.num_nodes[0] = n
    tree.arrays.edge_q[1, 0, 2] = np.nan  # odd floats survive too
    tree.arrays.node_value[2] = -0.0
    save_tree(tmp_path / "t", tree, {"note": "hand-made"})
    back, header = load_tree(tmp_path / "t")
    assert header["note"] == "hand-made" and back.capacity == n
    for name in TreeArrays._fields[:-1]:
        assert _same_bits(getattr(back.arrays, name), getattr(tree.arrays, name)[:n]), name


def test_bad_saved_trees_are_one_line(tmp_path, saved):
    folder, _, _ = saved
    with pytest.raises(ArlkitError, match="no such file"):
        load_tree(tmp_path / "nothing.npz")
    (tmp_path / "x.json").write_text("{}")
    (tmp_path / "x.npz").write_bytes(b"")
    with pytest.raises(ArlkitError, match="format is not 'arlkit-tree'"):
        load_tree(tmp_path / "x.npz")
    header = json.loads((folder / "step-000000.json").read_text())
    header["num_actions"] += 1
    (tmp_path / "y.json").write_text(json.dumps(header))
    (tmp_path / "y.npz").write_bytes((folder / "step-000000.npz").read_bytes())
    with pytest.raises(ArlkitError, match="the header says"):
        load_tree(tmp_path / "y.json")
    (tmp_path / "x.npz").write_bytes(b"not a zip")
    (tmp_path / "x.json").write_text(json.dumps({**header, "num_actions": header["num_actions"] - 1}))
    with pytest.raises(ArlkitError, match="not a saved tree's arrays"):
        load_tree(tmp_path / "x")
    with pytest.raises(ArlkitError, match="already holds saved trees"):
        TreeSaver(folder)


def test_cli_save_tree(tmp_path, capsys):
    out = tmp_path / "trees"
    assert main(["run", "--env", "bandit", "--episodes", "3", "--agent", "bamcp++:sims=300", "--save-tree", str(out),
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["saved_trees"] == {"dir": str(out), "count": 3} and len(saved_trees(out)) == 3
    again = ["run", "--env", "bandit", "--episodes", "3", "--agent", "bamcp++:sims=300", "--save-tree", str(out)]
    for args, needle in [(again, "already holds saved trees"),
                         (["run", "--env", "bandit", "--agent", "random", "--save-tree", str(tmp_path / "r")],
                          "agent 'random' builds none"),
                         (again[:-1] + [str(tmp_path / "s"), "--seeds", "2"], "--save-tree saves one run's trees"),
                         (again[:-1] + [str(out / "step-000000.npz")], "is a file, not a folder")]:
        assert main(args) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, err


def test_view_tree_logs_every_node_beyond_the_recording_cap(saved, tmp_path, capsys):
    from arlkit_viewer.readback import read_recording, tree_at
    from arlkit_viewer.saved_tree import filter_nodes

    folder, trees, _ = saved
    assert trees[0].num_nodes > 300  # more than a live recording draws
    rrd = tmp_path / "all.rrd"
    assert main(["view-tree", str(folder), "--out", str(rrd), "--step", "0", "--step", "1"]) == 0
    out = capsys.readouterr().out
    assert f"step 0: {trees[0].num_nodes:,} of {trees[0].num_nodes:,} nodes" in out
    rows = read_recording(rrd)["/search/tree"]
    for t in (0, 1):
        drawn = tree_at(rows, t)
        assert sorted(map(int, drawn["node_ids"])) == list(range(trees[t].num_nodes))
        assert len(drawn["edges"]) == trees[t].num_nodes - 1
    # a filter keeps nodes down to a depth, with enough visits, and their ancestors
    ar = trees[0].arrays
    kept = filter_nodes(ar, max_depth=2, min_visits=20)
    want = [v for v in range(trees[0].num_nodes) if ar.node_depth[v] <= 2 and ar.node_visits[v] >= 20]
    assert set(want) <= set(kept.tolist()) and 0 < len(kept) < trees[0].num_nodes
    assert all(ar.node_parent[v] in set(kept.tolist()) for v in kept if v)
    rrd = tmp_path / "some.rrd"
    assert main(["view-tree", str(folder / "step-000000.npz"), "--out", str(rrd), "--max-depth", "2",
                 "--min-visits", "20"]) == 0
    assert sorted(map(int, tree_at(read_recording(rrd)["/search/tree"], 0)["node_ids"])) == kept.tolist()
    capsys.readouterr()
    assert main(["view-tree", str(tmp_path), "--out", str(tmp_path / "n.rrd")]) == 2
    assert "no saved trees here" in capsys.readouterr().err
