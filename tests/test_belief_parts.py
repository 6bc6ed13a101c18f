"""Parts that read the belief (issue 22, item 6), through an installed third-party
distribution, tests/belief_plugin: a part whose kernels tuple sets ``wants_belief=True`` gets
a read-only ``BeliefView`` (the root posterior's mean rewards and counts, and the query cost)
as its kernel's last argument; a part that does not is called exactly as before (the golden
trees of tests/test_golden.py are the check of that for the built-in parts).

The bandit here has a strong prior that disagrees with its index order: arm 0's reward mean
is Beta(1, 20) (posterior mean 1/21), arm 1's Beta(20, 1) (20/21), so a part that acts on the
posterior means prefers arm 1, and a part that takes the first of equals prefers arm 0.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from arlkit import make_agent_config, make_problem
from arlkit.errors import ConfigError
from arlkit.registry import reset_registry
from test_plugins import install_dist

BELIEF = Path(__file__).resolve().parent / "belief_plugin"
PRIOR = "rewards=beta-bernoulli,reward_alpha=1;20,reward_beta=20;1"
GREEDY_MEAN = 20.0 / 21.0  # the posterior mean of arm 1, the larger one


@pytest.fixture(scope="module")
def installed_site(tmp_path_factory):
    """The distribution installed once for the module: its file keeps one path, so numba's
    caches of its kernels (keyed by the file) are compiled once, not per test."""
    site = tmp_path_factory.mktemp("belief") / "site"
    site.mkdir()
    install_dist(site, BELIEF / "pyproject.toml", BELIEF / "arlkit_belief_parts.py")
    return site


@pytest.fixture
def belief_site(installed_site, monkeypatch):
    site = installed_site
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delenv("ARLKIT_PLUGINS", raising=False)
    reset_registry()
    yield site
    reset_registry()
    sys.modules.pop("arlkit_belief_parts", None)


def bandit_task(cost=None):
    return make_problem("bandit:p=0.2;0.8", episodes=5, cost=cost).task()


def root_after(spec: str, seed: int, task=None):
    task = task or bandit_task()
    agent = make_agent_config(spec).build(task, seed)
    _decision, info = agent.action_info(0, task.start_state)
    return agent, info


def test_the_greedy_rollout_takes_the_larger_posterior_mean_every_step(belief_site):
    """Every simulation rolls out from the root (no node collects a million rollouts): with
    the greedy rollout each return is the discounted sum of arm 1's posterior mean over the
    search depth, so their mean, the root's value, is that sum; the default rollout (softmax
    on a Q_M of zeros: either arm) returns less."""
    spec = f"bamcp:sims=300,expansion=delayed,expansion.k=1000000,{PRIOR}"
    agent, greedy = root_after(f"{spec},rollout=belief-greedy", 0)
    depth = agent._max_depth(0)
    want, disc = 0.0, 1.0
    for _ in range(depth):  # in the kernel's order of operations
        want += disc * GREEDY_MEAN
        disc *= agent.task.discount
    tree = greedy["tree"].arrays
    assert tree.node_visits[0] == 300 and tree.num_nodes[0] == 1
    assert tree.node_value[0] == pytest.approx(want, rel=1e-12)
    _, default = root_after(spec, 0)
    # the default rollout picks arm 0 (mean 1/21) on about half its steps
    assert default["tree"].arrays.node_value[0] < want - 0.2 * depth


def test_puct_with_the_greedy_prior_follows_the_larger_posterior_mean_first(belief_site):
    """The second simulation is the first to select at the root: PUCT's prior sends it to arm 1
    (the greedy action is the last index, so a first-of-equals tie break cannot pass this);
    UCB tries an untried edge uniformly, so over ten seeds it also tries arm 0."""
    puct_arms = set()
    for seed in range(5):
        _, info = root_after(f"bamcp:sims=2,selection=belief-puct,{PRIOR}", seed)
        visits = np.asarray(info["root_visits"])
        assert visits.sum() == 1
        puct_arms.add(int(np.argwhere(visits)[0][1]))
    assert puct_arms == {1}
    ucb_arms = set()
    for seed in range(10):
        _, info = root_after(f"bamcp:sims=2,{PRIOR}", seed)
        ucb_arms.add(int(np.argwhere(np.asarray(info["root_visits"]))[0][1]))
    assert ucb_arms == {0, 1}


def test_puct_spends_more_of_a_search_on_the_greedy_arm_than_ucb(belief_site):
    """Over a whole search PUCT with all the prior on arm 1 gives it more of the root's
    visits than UCB does (same seed, same belief)."""
    _, puct = root_after(f"bamcp:sims=400,selection=belief-puct,selection.prior_weight=1,{PRIOR}", 0)
    _, ucb = root_after(f"bamcp:sims=400,{PRIOR}", 0)
    share = [np.asarray(i["root_visits"])[:, 1].sum() / np.asarray(i["root_visits"]).sum() for i in (puct, ucb)]
    assert share[0] > share[1]


def test_a_belief_part_composes_with_parts_that_did_not_opt_in(belief_site):
    """bamcp++ with the greedy rollout and its own delayed expansion, UCB selection and mean
    backup (none of which asked for the belief): it composes, runs, and is deterministic."""
    spec = f"bamcp++:sims=200,rollout=belief-greedy,{PRIOR}"
    a = root_after(spec, 3)[1]
    b = root_after(spec, 3)[1]
    assert np.array_equal(a["root_visits"], b["root_visits"]) and a["sims"] == 200


def test_the_view_is_read_only(belief_site):
    with pytest.raises(ConfigError) as err:
        make_agent_config(f"bamcp:sims=10,selection=belief-writer,{PRIOR}").build(bandit_task(), 0)
    text = str(err.value)
    assert "selection 'belief-writer' (plugin 'belief-parts')" in text and "\n" not in text
    assert "wants_belief=True" in text and "writes into the belief it is shown" in text and "\x1b" not in text


def test_a_part_that_opts_in_with_the_old_signature_is_one_line(belief_site):
    """wants_belief=True with a kernel that takes the arguments of a part that did not opt in
    (and the reverse) is refused at composition, naming the part and the flag."""
    from arlkit.search import parts as P
    from arlkit.search.validate import validate_kernel

    with pytest.raises(ConfigError, match=r"takes 9 arguments, not 10;.*belief: BeliefView.*wants_belief=True"):
        validate_kernel(P.ucb_select, "select", kind="selection", part="x", plugin="y", belief=True)
    import arlkit_belief_parts as B  # the installed copy (belief_site)
    with pytest.raises(ConfigError, match="takes 5 arguments, not 4"):
        validate_kernel(B.greedy_choose, "choose", kind="rollout", part="x", plugin="y")
    validate_kernel(B.greedy_choose, "choose", kind="rollout", part="x", plugin="y", belief=True)


def test_the_view_holds_the_root_posterior_and_the_query_cost():
    """What the kernel hands a part: read-only views of the arrays it searches with."""
    from arlkit.search import kernel as K

    task = bandit_task(cost=0.25)
    agent = make_agent_config(f"bamcp:sims=1,{PRIOR}").build(task, 0)
    belief = agent._belief_arrays()
    view = K.belief_view(belief, agent._cost)
    assert view.query_cost == 0.25
    np.testing.assert_array_equal(view.mean_reward, [[1 / 21, 20 / 21]])
    np.testing.assert_array_equal(view.reward_alpha, [[1.0, 20.0]])
    np.testing.assert_array_equal(view.reward_beta, [[20.0, 1.0]])
    for field in K.BeliefView._fields[:-1]:
        assert not getattr(view, field).flags.writeable, field


def test_composed_source_passes_the_view_only_to_the_parts_that_asked():
    from arlkit.search.composed import composed_source

    plain = composed_source(None)
    mixed = composed_source(None, wants_belief=frozenset({"choose"}))
    assert "_READY_BELIEF = False" in plain and "_CHOOSE_BELIEF = False" in plain
    assert "_CHOOSE_BELIEF = True" in mixed and "_SELECT_BELIEF = False" in mixed and "_READY_BELIEF = False" in mixed
    with pytest.raises(ValueError, match="backup"):
        composed_source(None, wants_belief=frozenset({"backup"}))


def test_the_code_docs_plugins_md_shows_is_the_plugin_s():
    """Every excerpt of arlkit_belief_parts.py in docs/plugins.md is in the tested module, verbatim."""
    import re

    docs = (Path(__file__).resolve().parent.parent / "docs" / "plugins.md").read_text()
    module = (BELIEF / "arlkit_belief_parts.py").read_text()
    excerpts = [b for b in re.findall(r"```python\n(.*?)```", docs, flags=re.S)
                if b.startswith("# arlkit_belief_parts.py (excerpt)")]
    assert len(excerpts) == 3
    for block in excerpts:
        body = block.split("\n", 1)[1]
        assert body in module, body[:80]


BOTH_SCRIPT = """\
import json
from arlkit import make_agent_config, make_problem

task = make_problem("bandit:p=0.2;0.8", episodes=5).task()
agent = make_agent_config("bamcp:sims=300,selection=belief-puct,rollout=belief-greedy,"
                          "rewards=beta-bernoulli,reward_alpha=1;20,reward_beta=20;1").build(task, 7)
_, info = agent.action_info(0, task.start_state)
ar = info["tree"].arrays
n = info["num_nodes"]
print(json.dumps([n, ar.node_visits[:n].tolist(), [repr(v) for v in ar.node_value[:n]]]))
"""


def test_the_belief_parts_give_the_same_tree_with_and_without_the_jit(belief_site, tmp_path):
    """The opt-in path is the same code compiled or not: the generated kernel passes the view
    in Python too, and the parts' numbers and draws agree."""
    import json
    import os
    import subprocess

    (tmp_path / "both.py").write_text(BOTH_SCRIPT)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(belief_site), os.environ.get("PYTHONPATH", "")]),
               ARLKIT_PLUGINS="belief-parts")
    trees = {}
    for jit in ("0", "1"):
        p = subprocess.run([sys.executable, "both.py"], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                           env=dict(env, NUMBA_DISABLE_JIT=jit))
        assert p.returncode == 0, p.stderr
        trees[jit] = json.loads(p.stdout)
    assert trees["0"][0] > 1 and trees["1"] == trees["0"]


def test_wants_belief_that_is_not_a_bool_and_a_belief_kernel_without_the_flag_are_one_line(belief_site):
    """Composition refuses, naming the part and its plugin: a ``wants_belief`` that is not
    True or False (a string is truthy and would compile the wrong call), and a kernel with
    the belief argument whose part did not set the flag."""
    import attrs

    from arlkit import component
    from arlkit.search import parts as P
    from test_plugins import builtin_registry, plugin

    import arlkit_belief_parts as B  # the installed copy (belief_site)

    @component("selection", "flag-string")
    @attrs.frozen
    class FlagString:
        """wants_belief given as a string."""

        def kernels(self, planner, task):
            return P.SelectionKernels(B.puct_select, np.array([1.0, 0.5]), wants_belief="yes")

    @component("selection", "flag-forgotten")
    @attrs.frozen
    class FlagForgotten:
        """A belief kernel without the flag."""

        def kernels(self, planner, task):
            return P.SelectionKernels(B.puct_select, np.array([1.0, 0.5]))

    reg = builtin_registry()
    reg.add_plugin(plugin(register_selections=lambda register: register(FlagString) or register(FlagForgotten)),
                   name="flags")
    task = bandit_task()
    with pytest.raises(ConfigError) as err:
        reg.config("agent", "bamcp:sims=5,selection=flag-string").build(task, 0, registry=reg)
    assert str(err.value) == ("selection 'flag-string' (plugin 'flags'): kernels() returned wants_belief='yes'; "
                              "wants_belief must be True or False")
    with pytest.raises(ConfigError) as err:
        reg.config("agent", "bamcp:sims=5,selection=flag-forgotten").build(task, 0, registry=reg)
    text = str(err.value)
    assert text.startswith("selection 'flag-forgotten' (plugin 'flags'): its select kernel takes 10 arguments, "
                           "not 9; expected select(tree: TreeArrays")
    assert text.endswith("(a kernel that takes the belief needs wants_belief=True in its part's kernels tuple)")


def test_an_expansion_reads_the_state_s_belief_and_the_query_cost(belief_site):
    """belief-query-gate answers as immediate expansion does while a query may pay (every arm's
    reward is unknown, the cost 0.5 is at most max_cost): the same tree, number for number; with
    max_cost below the cost no query edge is ever opened, where immediate expansion queries."""
    spec = f"bamcp:sims=300,{PRIOR}"
    _, immediate = root_after(f"{spec},expansion=immediate", 4)
    _, gate = root_after(f"{spec},expansion=belief-query-gate,max_cost=1", 4)
    a, b = immediate["tree"].arrays, gate["tree"].arrays
    n = immediate["num_nodes"]
    assert n == gate["num_nodes"] and n > 1
    assert np.array_equal(a.node_visits[:n], b.node_visits[:n]) and np.array_equal(a.node_value[:n], b.node_value[:n])
    assert a.edge_visits[:n, 1].sum() > 0
    _, closed = root_after(f"{spec},expansion=belief-query-gate,max_cost=0.1", 4)
    assert closed["tree"].arrays.edge_visits[:closed["num_nodes"], 1].sum() == 0
    assert closed["sims"] == 300


def test_the_greedy_rollout_reads_a_categorical_posterior_too(belief_site):
    """With a categorical reward belief (Dirichlet over the levels 0, 0.5, 1: arm 0 mostly 0,
    arm 1 mostly 1) the view's mean_reward is the Dirichlet mean, and the greedy rollout
    takes arm 1 on every step."""
    task = make_problem("categorical-bandit:reward_prior=20;1;1;1;1;20", episodes=5).task()
    spec = "bamcp:sims=100,expansion=delayed,expansion.k=1000000,rollout=belief-greedy"
    agent, info = root_after(spec, 0, task)
    arm1 = (1 * 0.5 + 20 * 1.0) / 22
    want, disc = 0.0, 1.0
    for _ in range(agent._max_depth(0)):
        want += disc * arm1
        disc *= task.discount
    assert agent._categorical
    assert info["tree"].arrays.node_value[0] == pytest.approx(want, rel=1e-12)
