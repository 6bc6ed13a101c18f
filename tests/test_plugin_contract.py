"""The plugin contract (issue 22), through installed third-party distributions: every part
that breaks it is one line naming the part and its plugin (exit 2), never silently wrong
numbers, a crash or a traceback.

``tests/contract_plugin`` is a distribution whose parts each break the contract one way;
the plugins without ``@hookimpl`` and with a key that shadows a planner key are their own
distributions here, since the registry refuses or skips a plugin as a whole.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from arlkit import get_registry, make_agent_config, make_problem
from arlkit.errors import ArlkitError, ConfigError
from arlkit.registry import reset_registry
from test_plugins import install_dist

CONTRACT = Path(__file__).resolve().parent / "contract_plugin"

NOHOOK_PYPROJECT = """
[project]
name = "arlkit-nohook"
version = "1.2.3"
[project.entry-points."arlkit"]
nohook = "arlkit_nohook"
"""

#: A plugin whose hook is a plain function: pluggy ignores it, so it registers nothing.
NOHOOK_MODULE = '''
import attrs
import numpy as np
from arlkit import component
from arlkit.search.parts import SelectionKernels, kernel_jit


@kernel_jit
def select_first(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    return i_lo, 0


@component("selection", "nohook-sel")
@attrs.frozen
class NoHookSelection:
    """The first open edge."""

    def kernels(self, planner, task):
        return SelectionKernels(select_first, np.zeros(1))


def register_selections(register):  # @hookimpl forgotten
    register(NoHookSelection)
'''


@pytest.fixture(scope="module")
def installed_site(tmp_path_factory):
    """The two distributions installed once for the module: their files keep one path, so
    numba's caches of their kernels (keyed by the file) are compiled once, not per test."""
    root = tmp_path_factory.mktemp("contract")
    site = root / "site"
    site.mkdir()
    install_dist(site, CONTRACT / "pyproject.toml", CONTRACT / "arlkit_contract_breakers.py")
    (root / "nohook.toml").write_text(NOHOOK_PYPROJECT)
    install_dist(site, root / "nohook.toml", module_text=NOHOOK_MODULE)
    return site


@pytest.fixture
def contract_site(installed_site, monkeypatch):
    site = installed_site
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delenv("ARLKIT_PLUGINS", raising=False)
    reset_registry()
    yield site
    reset_registry()
    for mod in ("arlkit_contract_breakers", "arlkit_nohook"):
        sys.modules.pop(mod, None)


def cli(site, *args, cwd=None, plugins=None):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    env.pop("ARLKIT_PLUGINS", None)
    if plugins is not None:
        env["ARLKIT_PLUGINS"] = plugins
    script = Path(sys.executable).with_name("arlkit")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "arlkit.cli"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, env=env, timeout=600, cwd=cwd)


#: Messages docs/plugins.md quotes (test_the_messages_the_docs_quote_are_the_ones_tested checks that).
EDGE_SEVEN_MESSAGE = (
    "selection 'edge-seven' (plugin 'contract-breakers') returned edge (i=0, a=7) at a node (state 0) with 2 "
    "actions and query and non-query edges open; select must return 0 <= i < 2 (i_lo <= i < i_hi) and "
    "0 <= a < 2 (num_actions_s)")
NO_COUNTS_MESSAGE = (
    "backup 'no-counts' (plugin 'contract-breakers') broke what debug=true checks: node 0 at depth 0 had 0 "
    "visits before a simulation through it and 0 after its backup, not 1; a backup must count one visit of "
    "every node and edge on the path (node_visits, edge_visits)")
TEMPERATURE_MESSAGE = (
    "bamcp: key 'temperature' is a key of selection=hot-least-tried and of rollout=q-learner; write "
    "selection.temperature or rollout.temperature")


def test_the_messages_the_docs_quote_are_the_ones_tested():
    import re

    text = (Path(__file__).resolve().parent.parent / "docs" / "plugins.md").read_text()
    quoted = {ln.strip()[len("arlkit: error: "):] for block in re.findall(r"```text\n(.*?)```", text, flags=re.S)
              for ln in block.splitlines() if ln.strip().startswith("arlkit: error: ")}
    ours = {EDGE_SEVEN_MESSAGE, NO_COUNTS_MESSAGE, TEMPERATURE_MESSAGE}
    assert ours <= quoted


#: The contract-keeping twins of the breakers (the same kernel functions, fault off): a test
#: breaks one slot and keeps these in the other three, so that every test composes the same
#: search kernel, one per build, instead of one per breaker and build.
KEPT = {"selection": "ucb-kept", "expansion": "immediate-kept", "rollout": "random-kept", "backup": "mean-kept"}


def breaking(part: str) -> str:
    """The part keys of a planner spec that break the slot of ``part`` (``slot=name``) and
    keep the other three."""
    slot, name = part.split("=")
    assert slot in KEPT, slot
    return ",".join(f"{s}={name if s == slot else kept}" for s, kept in KEPT.items())


def one_line_error(p) -> str:
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    assert p.stderr.startswith("arlkit: error: ")
    return p.stderr[len("arlkit: error: "):].rstrip("\n")


# --- always-on checks of what the parts return ---------------------------------------------------
def test_an_out_of_range_selection_is_one_line_not_a_crash(contract_site):
    # Before the checks this indexed edge_child[node, 0, 7] with 2 actions: bogus queries and a
    # wrong return, or a segfault.
    p = cli(contract_site, "run", "--env", "bandit", "--episodes", "2", "--quiet",
            "--agent", f"bamcp:sims=100,{breaking('selection=edge-seven')}", plugins="contract-breakers")
    assert one_line_error(p) == EDGE_SEVEN_MESSAGE


@pytest.mark.parametrize("debug", ["off", "key", "env"])
@pytest.mark.parametrize("part, message", [
    ("expansion=ready-seven",
     "expansion 'ready-seven' (plugin 'contract-breakers') returned 7 from ready at a node with 1 visit at depth 0; "
     "ready must return ROLLOUT (0), EXPAND_WITHOUT_QUERIES (1) or EXPAND (2)"),
    ("rollout=past-the-end",
     "rollout 'past-the-end' (plugin 'contract-breakers') returned action 2 from choose in state 0, which has 2 "
     "actions; choose must return 0 <= a < 2 (num_actions_s)"),
])
def test_a_bad_ready_code_or_rollout_action_stops_the_search_in_every_build(contract_site, part, message, debug,
                                                                             monkeypatch):
    # debug=true in the spec and ARLKIT_DEBUG=1 in the environment are the same build
    if debug == "env":
        monkeypatch.setenv("ARLKIT_DEBUG", "1")
    task = make_problem("bandit", episodes=2).task()
    agent = make_agent_config(f"bamcp:sims=100,{breaking(part)}" + (",debug=true" if debug == "key" else "")).build(task, 0)
    with pytest.raises(ArlkitError) as err:
        agent.action_info(0, 0)
    assert str(err.value) == message


def test_a_backup_that_counts_no_visits_fails_under_debug(contract_site):
    task = make_problem("bandit", episodes=2).task()
    # Without debug it runs (only values are written): the invariant costs a pass over the path.
    _, info = make_agent_config(f"bamcp:sims=50,{breaking('backup=no-counts')}").build(task, 0).action_info(0, 0)
    assert info["sims"] == 50 and info["root_visits"].sum() == 0
    agent = make_agent_config(f"bamcp:sims=50,{breaking('backup=no-counts')},debug=true").build(task, 0)
    with pytest.raises(ArlkitError) as err:
        agent.action_info(0, 0)
    assert str(err.value) == NO_COUNTS_MESSAGE


def test_a_backup_that_leaves_nan_fails_under_debug(contract_site):
    task = make_problem("bandit", episodes=2).task()
    agent = make_agent_config(f"bamcp:sims=50,{breaking('backup=nan-after-three')},debug=true").build(task, 0)
    with pytest.raises(ArlkitError, match=r"^backup 'nan-after-three' \(plugin 'contract-breakers'\) broke what "
                                          r"debug=true checks: node \d+'s node_value at depth 1 is not finite after "
                                          r"its backup; values must stay finite$"):
        agent.action_info(0, 0)


#: Searches with debug=true for every built-in part, printing the simulations each made.
DEBUG_INVARIANTS_SCRIPT = """
import json
from arlkit import make_agent_config, make_problem
task = make_problem("late-fork:n=2,transitions=unknown", episodes=3).task()
sims = []
for spec in ("bamcp:sims=300,debug=true", "bamcp++:sims=300,k=3,debug=true",
             "bamcp:sims=300,selection=minmax,backup=bellman,min_visits=2,rollout=random,debug=true"):
    _, info = make_agent_config(spec).build(task, 1).action_info(0, task.start_state)
    sims.append(info["sims"])
print(json.dumps(sims))
"""


@pytest.mark.slow  # a subprocess searching in pure Python
def test_the_built_in_parts_keep_the_debug_invariants():
    """Every built-in part passes the debug checks (the checks are not too strict). The
    checks are the kernel's own code, so they run in pure Python (``NUMBA_DISABLE_JIT=1``,
    the same searches: tests/test_search.py::test_jit_and_no_jit_agree) rather than in three
    debug builds that no other test needs (about 10 s of compiling each); the debug build
    itself is compiled, and its checks seen to fire, by the breakers' tests above."""
    p = subprocess.run([sys.executable, "-c", DEBUG_INVARIANTS_SCRIPT], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, NUMBA_DISABLE_JIT="1"))
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads(p.stdout.strip().splitlines()[-1]) == [300, 300, 300]


# --- kernels() checked at composition, naming the part's own plugin --------------------------------
def test_kernels_returning_another_kinds_tuple_names_the_part_and_its_plugin(contract_site):
    task = make_problem("bandit", episodes=2).task()
    with pytest.raises(ConfigError) as err:
        make_agent_config("bamcp:rollout=wrong-tuple").build(task, 0)
    assert str(err.value) == (
        "rollout 'wrong-tuple' (plugin 'contract-breakers'): kernels() returned a 'SelectionKernels'; a rollout "
        "part returns arlkit.search.parts.RolloutKernels(prepare, begin, choose, learn, params, planes, "
        "learn_unobserved=False, wants_belief=False)")


# --- silent plugins, and the plugin list with versions ---------------------------------------------
def test_a_plugin_without_hookimpl_warns_once_and_plugins_lists_versions(contract_site):
    p = cli(contract_site, "plugins")
    assert p.returncode == 0, p.stderr
    warning = "plugin 'nohook' registered no components: are its hooks decorated with @hookimpl?"
    assert p.stderr.splitlines() == [f"arlkit: warning: {warning}"]
    assert "  contract-breakers  [distribution: arlkit-contract-breakers 0.3.0]" in p.stdout.splitlines()
    assert "  nohook  [distribution: arlkit-nohook 1.2.3]" in p.stdout.splitlines()
    assert "  search  [distribution: arlkit " in p.stdout
    reg = get_registry()
    assert warning in reg.warnings
    assert ("contract-breakers", "arlkit-contract-breakers", "0.3.0") in reg.plugin_versions()


# --- observers isolated -----------------------------------------------------------------------------
def test_an_observer_that_raises_stops_the_run_and_the_others_keep_their_output(contract_site, tmp_path):
    log = tmp_path / "steps.log"
    args = ["run", "--env", "bandit", "--episodes", "5", "--agent", "random", "--json",
            "--observer", "fails-on-step:at=2", "--observer", f"step-log:path={log}"]
    p = cli(contract_site, *args, plugins="contract-breakers")
    assert one_line_error(p) == (
        "observer 'fails-on-step' (plugin 'contract-breakers') failed in on_step: RuntimeError: cannot record step 2; "
        "the run stopped after 3 of 5 steps, and the other observers ended with those (--observer-errors=warn runs "
        "on without it)")
    assert p.stdout == ""
    # The logging observer saw every step done, then its on_run_end with those three steps.
    assert log.read_text().splitlines() == ["start", "step 0", "step 1", "step 2", "end 3"]
    p = cli(contract_site, *args, "--observer-errors=warn", plugins="contract-breakers")
    assert p.returncode == 0, p.stderr
    assert p.stderr.splitlines() == [
        "arlkit: warning: observer 'fails-on-step' (plugin 'contract-breakers') failed in on_step: RuntimeError: "
        "cannot record step 2; the run goes on without it"]
    assert log.read_text().splitlines() == ["start"] + [f"step {t}" for t in range(5)] + ["end 5"]
    assert '"steps": 5' in p.stdout


def test_an_observer_that_raises_between_search_chunks_is_isolated_too(contract_site):
    from arlkit import Observer, run
    from arlkit.observers import ObserverError

    class ChunkFails(Observer):
        chunk_sims = 20

        def on_search_chunk(self, t, sims_done, tree, root):
            raise ValueError("no room for the tree")

    class Counts(Observer):
        chunk_sims = 20

        def __init__(self):
            self.chunks, self.ended = 0, None

        def on_search_chunk(self, t, sims_done, tree, root):
            self.chunks += 1

        def on_run_end(self, result):
            self.ended = result.steps

    problem = make_problem("bandit", episodes=2)
    config = make_agent_config("bamcp:sims=100")
    counts = Counts()
    with pytest.raises(ObserverError, match=r"^observer 'ChunkFails' failed in on_search_chunk: ValueError: no room "
                                            r"for the tree; the run stopped after 0 of 2 steps"):
        run(problem, config, observers=[ChunkFails(), counts])
    assert counts.chunks == 1 and counts.ended == 0
    counts = Counts()
    result = run(problem, config, observers=[ChunkFails(), counts], observer_errors="warn")
    assert result.steps == 2 and counts.ended == 2 and counts.chunks == 2 * 5  # every chunk of both searches


# --- tree field widths: every narrow field bounded where the problem or planner is built --------------
def _levels_problem(K: int):
    from arlkit import ARLProblem

    return ARLProblem(num_actions=[1], transitions=[[[1.0]]], reward_levels=np.linspace(0.0, 1.0, K),
                      reward_probs=[[np.full(K, 1.0 / K)]], episode_length=1, horizon=3, name=f"levels-{K}")


def test_reward_levels_are_bounded_by_what_node_reward_holds():
    from arlkit.limits import MAX_REWARD_LEVELS
    from arlkit.search.tree import SearchTree

    assert MAX_REWARD_LEVELS == np.iinfo(SearchTree(1, capacity=2).arrays.node_reward.dtype).max + 1
    with pytest.raises(ConfigError) as err:
        _levels_problem(MAX_REWARD_LEVELS + 1)
    assert str(err.value) == (
        "reward_levels has K = 129 levels, more than the 128 a search tree tells apart (arlkit.limits."
        "MAX_REWARD_LEVELS: a query's child is keyed by the level's index in an int8)")
    # At the bound every observation keys its own child: as many children as distinct keys, up
    # to the last level's index (127, the int8's largest).
    task = _levels_problem(MAX_REWARD_LEVELS).task()
    _, info = make_agent_config("bamcp:sims=3000").build(task, 0).action_info(0, 0)
    tree, ar = info["tree"], info["tree"].arrays
    kids = list(tree.children(0, 1, 0))
    keys = {(int(ar.node_state[c]), int(ar.node_reward[c])) for c in kids}
    assert len(kids) == len(keys) > 50
    assert max(level for _, level in keys) == MAX_REWARD_LEVELS - 1


def test_visits_with_reuse_are_bounded_by_what_node_visits_holds():
    from arlkit.limits import MAX_NODE_VISITS
    from arlkit.search.planner import MAX_SIMS
    from arlkit.search.tree import SearchTree

    assert MAX_NODE_VISITS == np.iinfo(SearchTree(1, capacity=2).arrays.node_visits.dtype).max
    assert MAX_SIMS <= MAX_NODE_VISITS  # one search never overflows; only reused visits add up
    task = make_problem("bandit:trials=21").task()  # 21 steps: 21 * 10^8 < 2^31 - 1 < 22 * 10^8
    make_agent_config(f"bamcp:sims={MAX_SIMS},reuse=true").build(task, 0)  # at the bound: accepted
    task = make_problem("bandit:trials=22").task()
    with pytest.raises(ConfigError) as err:
        make_agent_config(f"bamcp:sims={MAX_SIMS},reuse=true").build(task, 0)
    assert str(err.value) == (
        "bamcp: with reuse=true, sims * horizon = 100,000,000 * 22 could count more than the 2,147,483,647 visits a "
        "tree node holds (arlkit.limits.MAX_NODE_VISITS: a reused subtree keeps its visits); lower sims or set "
        "reuse=false")
    make_agent_config(f"bamcp:sims={MAX_SIMS}").build(task, 0)  # without reuse every search starts at 0


# --- scripts that use workers ---------------------------------------------------------------------------
UNGUARDED_SCRIPT = """\
import arlkit

result = arlkit.evaluate("bandit", "random", episodes=2, draws=2, workers=2)
print("unreachable", result)
"""

GUARDED_SCRIPT = """\
import arlkit


def main():
    result = arlkit.evaluate("bandit", "random", episodes=2, draws=2, workers=2)
    print("evaluated", type(result).__name__)


if __name__ == "__main__":
    main()
"""


def test_workers_from_a_script_without_a_main_guard_is_one_line_saying_what_to_add(tmp_path):
    for name, text in (("unguarded.py", UNGUARDED_SCRIPT), ("guarded.py", GUARDED_SCRIPT)):
        (tmp_path / name).write_text(text)
    p = subprocess.run([sys.executable, "unguarded.py"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 1 and p.stdout == ""
    assert p.stderr.splitlines()[-1] == (
        "arlkit.errors.ArlkitError: workers=2 starts worker processes, which import unguarded.py again and would rerun "
        'its top-level code (line 3 starts the workers): put that code under `if __name__ == "__main__":`, or use '
        "workers=1")
    assert "BrokenProcessPool" not in p.stderr and "bootstrapping" not in p.stderr
    p = subprocess.run([sys.executable, "guarded.py"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout == "evaluated EvaluateResult\n"


# --- namespaced keys -----------------------------------------------------------------------------------
SHADOW_PYPROJECT = """
[project]
name = "arlkit-shadow"
version = "0.0.1"
[project.entry-points."arlkit"]
shadow = "arlkit_shadow"
"""

SHADOW_MODULE = '''
import attrs
import numpy as np
from arlkit import component, hookimpl, param
from arlkit.search.parts import SelectionKernels
from arlkit_contract_breakers import select_least_tried


@component("selection", "sims-sel")
@attrs.frozen
class SimsSelection:
    """A selection with a key named like the planner's."""

    sims: int = param(5, "a key the planner has too", ge=1)

    def kernels(self, planner, task):
        return SelectionKernels(select_least_tried, np.zeros(2))


@hookimpl
def register_selections(register):
    register(SimsSelection)
'''


@pytest.mark.parametrize("spec, message", [
    ("bamcp:selection=hot-least-tried,temperature=2", TEMPERATURE_MESSAGE),
    ("bamcp++:selection=hot-least-tried,k=4",
     "bamcp++: key 'k' is a key of expansion=delayed and of selection=hot-least-tried; write expansion.k or "
     "selection.k"),
    ("bamcp:selection.temperature=2,selection=hot-least-tried,temperature=1",
     "bamcp: key 'temperature' given twice, as temperature and as selection.temperature"),
    ("bamcp:selection.tempo=2,selection=hot-least-tried",
     "bamcp: unknown key 'selection.tempo': selection=hot-least-tried has no key 'tempo'; its keys: k, temperature"),
    ("bamcp:planner.sims=2",
     "bamcp: unknown key 'planner.sims': a qualified key is PART.KEY with PART one of expansion, selection, backup, "
     "rollout, rewards, transitions"),
])
def test_a_key_two_chosen_parts_own_is_one_line_naming_owners_and_qualified_forms(contract_site, spec, message):
    p = cli(contract_site, "run", "--env", "bandit", "--episodes", "1", "--agent", spec, plugins="contract-breakers")
    assert one_line_error(p) == message


def test_qualified_keys_set_each_part_and_show_in_listings_and_configs(contract_site):
    from arlkit.resolved import resolved_config
    from arlkit.spec import format_spec

    spec = "bamcp++:selection=hot-least-tried,selection.temperature=2,rollout.temperature=0.4,expansion.k=4,selection.k=7"
    config = make_agent_config(spec)
    parts = resolved_config(config)["parts"]
    assert parts["selection"] == {"name": "hot-least-tried", "temperature": 2.0, "k": 7}
    assert parts["rollout"]["temperature"] == 0.4 and parts["expansion"]["k"] == 4
    # The canonical spec keeps the qualified forms, so it parses back to the same config.
    text = format_spec("bamcp++", config)
    assert "selection.temperature=2" in text and "expansion.k=4" in text
    assert resolved_config(make_agent_config(text)) == resolved_config(config)
    # An unambiguous flat key still goes to its one owner.
    assert resolved_config(make_agent_config("bamcp++:k=4"))["parts"]["expansion"]["k"] == 4
    p = cli(contract_site, "plugins", "--json", plugins="contract-breakers")
    import json

    listing = json.loads(p.stdout)
    params = {q["key"]: q["qualified"] for q in listing["selection"]["hot-least-tried"]["parameters"]}
    assert params == {"temperature": ["selection.temperature"], "k": ["selection.k"]}
    p = cli(contract_site, "plugins", plugins="contract-breakers")
    assert any(ln.startswith("      temperature=1.0  (a number, >= 0.0)") and ln.endswith("  [selection.temperature]")
               for ln in p.stdout.splitlines())


def test_a_part_key_that_shadows_a_planner_key_is_refused_at_load(contract_site, tmp_path):
    shadow_site = tmp_path / "shadow-site"  # its own folder: the module's shared site stays as installed
    shadow_site.mkdir()
    (tmp_path / "shadow.toml").write_text(SHADOW_PYPROJECT)
    install_dist(shadow_site, tmp_path / "shadow.toml", module_text=SHADOW_MODULE)
    p = cli(os.pathsep.join([str(shadow_site), str(contract_site)]), "plugins", plugins="contract-breakers,shadow")
    assert p.returncode == 0
    assert p.stderr.splitlines() == [
        "arlkit: plugin 'shadow' failed to load and was skipped: TypeError: selection 'sims-sel': its key 'sims' is "
        "also a key of agent 'bamcp' (plugin 'search'), which takes selection parts: rename it (a part's keys must "
        "not shadow its planner's)"]
    assert "  sims-sel  [plugin" not in p.stdout


def _documented_agent_specs() -> list[str]:
    import re

    root = Path(__file__).resolve().parent.parent
    agents = sorted(get_registry().components("agent"), key=len, reverse=True)
    pattern = re.compile(r"(?<![\w-])(" + "|".join(re.escape(a) for a in agents) + r"):([A-Za-z0-9_.;=,+\-]+)")
    files = [*root.glob("docs/*.md"), root / "README.md", *root.glob("arlkit/experiments/specs/*.toml")]
    specs = {m.group(0).rstrip(",.;") for f in files for m in pattern.finditer(f.read_text())}
    return sorted(s for s in specs if "{" not in s)


def test_no_documented_spec_is_ambiguous():
    # With only the built-ins every spec the docs and experiments write keeps its meaning: none
    # sets a key two chosen parts own (they were compared, config for config, against the code
    # before namespaced keys when those came in).
    reset_registry()
    specs = _documented_agent_specs()
    assert len(specs) > 50
    for spec in specs:
        try:
            get_registry().config("agent", spec)
        except ArlkitError as err:
            assert " is a key of " not in str(err) and "qualified key" not in str(err), (spec, str(err))


# --- the RNG contract --------------------------------------------------------------------------------
RNG_SCRIPT = """\
import json, sys
from arlkit import make_agent_config, make_problem

task = make_problem("late-fork:n=2,transitions=unknown", episodes=3).task()
out = []
for seed in (int(sys.argv[1]), int(sys.argv[1]), int(sys.argv[1]) + 1):
    agent = make_agent_config("bamcp:sims=300,rollout=kernel-rng").build(task, seed)
    _, info = agent.action_info(0, task.start_state)
    ar = info["tree"].arrays
    n = info["num_nodes"]
    out.append([n, ar.node_visits[:n].tolist(), [repr(v) for v in ar.node_value[:n]]])
print(json.dumps(out))
"""


def test_a_part_drawing_from_the_kernel_rng_is_deterministic_with_and_without_the_jit(contract_site, tmp_path):
    import json

    (tmp_path / "rng.py").write_text(RNG_SCRIPT)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(contract_site), os.environ.get("PYTHONPATH", "")]),
               ARLKIT_PLUGINS="contract-breakers")
    trees = {}
    for jit in ("0", "1"):
        p = subprocess.run([sys.executable, "rng.py", "5"], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                           env=dict(env, NUMBA_DISABLE_JIT=jit))
        assert p.returncode == 0, p.stderr
        trees[jit] = json.loads(p.stdout)
    same, again, other = trees["0"]
    assert same == again  # the planner seeds the kernel RNG from its own seed at every real step
    assert other != same  # and the part's draws do depend on it
    assert trees["1"] == trees["0"]  # numba's np.random and NumPy's are the same generator, seeded alike


def test_a_belief_offered_to_both_auto_slots_is_one_owner_of_its_keys():
    # A belief that names no target is a candidate of both rewards=auto and transitions=auto:
    # its flat key is not ambiguous (one component owns it), as before namespaced keys.
    import attrs

    from arlkit import component, param
    from test_plugins import builtin_registry, plugin

    @component("belief", "untargeted-prior")
    @attrs.frozen
    class UntargetedPrior:
        """A belief without a target."""

        prior_strength: float = param(1.0, "a key only it has", gt=0.0)

        def build(self, task):
            raise NotImplementedError

    reg = builtin_registry()
    assert reg.add_plugin(plugin(register_beliefs=lambda register: register(UntargetedPrior)), name="untargeted")
    parts = reg.config("agent", "bamcp:prior_strength=2").parts
    assert parts["rewards"].values == parts["transitions"].values == (("prior_strength", 2.0),)
    assert reg.config("agent", "bamcp:rewards.prior_strength=2").parts["transitions"].values == ()
