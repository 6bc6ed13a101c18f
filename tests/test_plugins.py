"""The plugin system: the path a third-party plugin author follows, ARLKIT_PLUGINS, broken
plugins, and a check that every hookspec is documented and exercised."""

import inspect
import os
import shutil
import subprocess
import sys
import tomllib
import types
from pathlib import Path

import attrs
import pytest

from arlkit import get_registry, hookspecs, make_agent_config, make_problem, run
from arlkit.hookspecs import COMMAND_HOOK, HOOK_KINDS, hookimpl
from arlkit.registry import BUILTIN_DISTRIBUTION, KINDS, Registry, component, reset_registry
from arlkit.search.slots import PART_KINDS

EXAMPLE = Path(__file__).resolve().parent / "example_plugin"
BUILTIN_PLUGINS = {"environments", "beliefs", "baselines"}


def install_dist(site: Path, pyproject: Path, module: Path | None = None, *, module_text: str | None = None):
    """'Install' a distribution without network or build: copy its module into ``site`` and
    write the ``*.dist-info`` (METADATA and entry_points.txt) that pip would write, taking the
    name and entry points from its pyproject.toml."""
    project = tomllib.loads(pyproject.read_text())["project"]
    name, version = project["name"], project["version"]
    info = site / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    lines = ["[arlkit]"] + [f"{k} = {v}" for k, v in project["entry-points"]["arlkit"].items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
    if module is not None:
        shutil.copy(module, site / module.name)
    if module_text is not None:
        mod_name = project["entry-points"]["arlkit"][next(iter(project["entry-points"]["arlkit"]))]
        (site / f"{mod_name}.py").write_text(module_text)


BROKEN_PYPROJECT = """
[project]
name = "arlkit-broken"
version = "0.0.1"
[project.entry-points."arlkit"]
broken = "arlkit_broken_plugin"
"""


@pytest.fixture
def site(tmp_path, monkeypatch):
    """A site directory holding the example plugin and a broken one, on sys.path."""
    site = tmp_path / "site"
    site.mkdir()
    install_dist(site, EXAMPLE / "pyproject.toml", EXAMPLE / "arlkit_coin_flip.py")
    (tmp_path / "broken.toml").write_text(BROKEN_PYPROJECT)
    install_dist(site, tmp_path / "broken.toml",
                 module_text="import arlkit_missing_dependency  # not installed: the import fails\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delenv("ARLKIT_PLUGINS", raising=False)
    reset_registry()
    yield site
    reset_registry()
    for mod in ("arlkit_coin_flip", "arlkit_broken_plugin"):
        sys.modules.pop(mod, None)


EXAMPLE_COMPONENTS = {
    "environment": "coin-flip", "belief": "fair-coin", "agent": "always-query-random",
    "expansion": "coin-expand-always", "rollout": "coin-rollout-uniform", "query-heuristic": "coin-query-first",
    "selection": "coin-select-round-robin", "backup": "coin-backup-counting",
    "observer": "coin-step-counter",
}


def test_example_plugin_loads_under_its_name(site, capsys):
    reg = get_registry()
    for kind, name in EXAMPLE_COMPONENTS.items():
        assert reg.components(kind)[name].plugin == "coin-flip"
    assert ("coin-flip", "arlkit-coin-flip") in reg.plugins
    # The built-ins still load, through the same entry-point group, from the arlkit distribution.
    assert {p for p, dist in reg.plugins if dist == BUILTIN_DISTRIBUTION} >= BUILTIN_PLUGINS
    assert reg.components("environment")["late-fork"].plugin == "environments"
    # The broken plugin is reported by name, once, in errors and on stderr; the rest loaded.
    assert [(p, e) for p, e in reg.errors if p == "broken"] == [
        ("broken", "ModuleNotFoundError: No module named 'arlkit_missing_dependency'")]
    err = capsys.readouterr().err
    assert err.count("\n") == len(reg.errors) and "plugin 'broken' failed to load and was skipped" in err


def test_example_components_work(site):
    prob = make_problem("coin-flip:p=1.0,flips=12")
    assert prob.horizon == 12 and prob.reward_means[0, 0] == 1.0
    reg = get_registry()
    counter = reg.config("observer", "coin-step-counter").build()
    res = run(prob, make_agent_config("always-query-random"), seed=1, observers=[counter])
    assert res.queries == 12 and res.earned == 12 and res.total_return == 12 - 0.5 * 12
    assert counter.steps == 12 and counter.result is res
    belief = reg.config("belief", "fair-coin:strength=4").build(prob.task())
    assert belief.alpha.tolist() == [[4.0]] and belief.beta.tolist() == [[4.0]]
    assert reg.config("expansion", "coin-expand-always:threshold=5").threshold == 5
    assert reg.config("query-heuristic", "coin-query-first").n == 3
    assert attrs.has(reg.config("rollout", "coin-rollout-uniform").__class__)
    # The third-party parts plug into the built-in agents: the planner calls their kernels.
    bandit = make_problem("bandit", episodes=6)
    spec = "bamcp:sims=400,expansion=coin-expand-always,threshold=3,rollout=coin-rollout-uniform"
    _, info = make_agent_config(spec).build(bandit.task(), 0).action_info(0, 0)
    assert info["sims"] == 400 and info["tree"].arrays.node_visits[0] == 400
    # with threshold=3 a leaf collects 3 rollouts before it is expanded: the root's first 3
    assert info["root_visits"].sum() == 400 - 3
    # A third-party selection rule and backup: round robin over the root's 4 edges (the first
    # simulation rolls out from the new root), and a backup that counts its calls (one per
    # simulation) in its parameter vector.
    agent = make_agent_config("bamcp:sims=400,selection=coin-select-round-robin,backup=coin-backup-counting"
                              ).build(bandit.task(), 0)
    _, info = agent.action_info(0, 0)
    assert info["root_visits"].tolist() == [[100, 100], [100, 99]]
    assert agent.kernels.params[PART_KINDS.index("backup")][0] == 400
    res = run(bandit, make_agent_config("q-learner:query=coin-query-first,n=2"), seed=0)
    assert res.queried.tolist() == [True, True, False, False, False, False]
    # A heuristic that reads the learner and draws from the run's generator: the same seed
    # gives the same queries, other seeds other spot checks (p = 0.5 over 200 known trials).
    long_bandit = make_problem("bandit", episodes=300)
    unsure = make_agent_config("q-learner:query=coin-query-unsure,tol=0.05,spot_check=0.5")
    runs = [run(long_bandit, unsure, seed=s).queried for s in (0, 0, 1)]
    assert (runs[0] == runs[1]).all() and not (runs[0] == runs[2]).all()
    assert 0 < runs[0].sum() < 300
    with pytest.raises(Exception, match=r"coin-flip: p must be a number, >= 0.0 and <= 1.0, got 2.0"):
        make_problem("coin-flip:p=2")


@pytest.mark.parametrize("allowed, loads", [
    ("", False), ("coin-flip", True), ("arlkit-coin-flip", True), (" coin-flip , other", True),
    ("other", False),
])
def test_arlkit_plugins_restricts_external_plugins(site, monkeypatch, allowed, loads):
    monkeypatch.setenv("ARLKIT_PLUGINS", allowed)
    reset_registry()
    reg = get_registry()
    assert ("coin-flip" in reg.components("environment")) == loads
    assert ("coin-flip" in {p for p, _ in reg.plugins}) == loads
    assert "broken" not in {p for p, _ in reg.errors}  # not selected, so never imported
    # Built-ins are never excluded.
    assert {"bandit", "late-fork", "early-fork", "double-loop", "random-mdp", "file"} <= set(
        reg.components("environment"))
    assert {"random", "optimal", "optimal-minus-queries"} <= set(reg.components("agent"))


@pytest.mark.slow  # six CLI subprocesses, one compiling the plugin's rollout cold
def test_the_cli_sees_an_installed_plugin(site):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    env.pop("ARLKIT_PLUGINS", None)
    script = Path(sys.executable).with_name("arlkit")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "arlkit.cli"]
    p = subprocess.run(cmd + ["plugins"], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0
    assert "  coin-flip  [plugin: coin-flip]" in p.stdout
    assert "  always-query-random  [plugin: coin-flip]" in p.stdout
    assert "failed plugin: broken: ModuleNotFoundError" in p.stdout
    assert "  coin-toss  [plugin: coin-flip]  toss a fair coin" in p.stdout
    p = subprocess.run(cmd + ["run", "--env", "coin-flip:flips=5", "--agent", "always-query-random", "--json"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0 and '"queries": 5' in p.stdout
    assert "plugin 'broken' failed to load and was skipped" in p.stderr
    # The plugin's own subcommand (register_commands): run, and its refusal is one line.
    p = subprocess.run(cmd + ["coin-toss", "--flips", "20", "--seed", "1"], capture_output=True, text=True,
                       env=env, timeout=120)
    heads = int((__import__("numpy").random.default_rng(1).random(20) < 0.5).sum())
    assert p.returncode == 0 and p.stdout == f"{heads} heads in 20 tosses\n", p.stderr
    p = subprocess.run(cmd + ["coin-toss", "--flips", "0"], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 2 and p.stderr.splitlines()[-1] == "arlkit: error: coin-toss: --flips must be >= 1, got 0"
    p = subprocess.run(cmd + ["run", "--env", "bandit", "--episodes", "4", "--agent",
                              "bamcp++:sims=300,rollout=coin-rollout-uniform", "--json"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0 and '"steps": 4' in p.stdout, p.stderr
    p = subprocess.run(cmd + ["run", "--env", "bandit", "--episodes", "40", "--agent",
                              "q-learner:query=coin-query-unsure,tol=0.1", "--json"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0 and '"steps": 40' in p.stdout, p.stderr


# --- plugins that fail in other ways are reported by name, and do not stop the rest ---------------
def plugin(**hooks):
    return types.SimpleNamespace(**{k: hookimpl(v) for k, v in hooks.items()})


@component("environment", "bandit")
@attrs.frozen
class ClashingBandit:
    """Clashes with the built-in bandit."""

    def build(self):
        return None


@component("agent", "stray")
@attrs.frozen
class StrayAgent:
    """An agent registered through the wrong hook."""

    def build(self, task, seed, oracle=None):
        return None


class Undecorated:
    pass


@component("agent", "plain")
class NotAttrs:
    """Decorated, but not an attrs class: `arlkit plugins` could not list its fields."""

    def build(self, task, seed, oracle=None):
        return None


@component("agent", "needy")
@attrs.frozen
class NoDefault:
    """A field no spec could set."""

    size: int

    def build(self, task, seed, oracle=None):
        return None


@component("agent", "no-build")
@attrs.frozen
class NoBuild:
    """Forgot its build method."""


@component("agent", "bad:name")
@attrs.frozen
class BadName:
    """A name the spec grammar cannot write."""

    def build(self, task, seed, oracle=None):
        return None


def good_agent(name):
    """A valid agent config class named ``name`` (it builds the random baseline)."""

    def build(self, task, seed, oracle=None):
        from arlkit.agents.baselines import RandomAgent

        return RandomAgent(task, seed, 0.0)

    return component("agent", name)(attrs.frozen(type(name.title(), (), {"__doc__": "fine", "build": build})))


def builtin_registry() -> Registry:
    reg = Registry()
    reg.load_entry_points(allowed=[])  # the built-ins only
    return reg


@pytest.mark.parametrize("bad, reason", [
    (plugin(register_environments=lambda register: register(ClashingBandit)),
     "ValueError: environment 'bandit' is already registered by plugin 'environments'"),
    (plugin(register_environments=lambda register: register(StrayAgent)),
     "TypeError: 'stray' is a agent but was registered through the environment hook"),
    (plugin(register_agents=lambda register: register(Undecorated)),
     "is not decorated with @arlkit.component(kind, name)"),
    (plugin(register_agents=lambda register: 1 / 0), "ZeroDivisionError: division by zero"),
    (plugin(register_agents=lambda reg, extra: None), "PluginValidationError"),
    (plugin(register_agents=lambda register: register(NotAttrs)),
     "TypeError: agent 'plain': NotAttrs is not an attrs class (decorate it with @attrs.frozen"),
    (plugin(register_agents=lambda register: register(NoDefault)),
     "TypeError: agent 'needy': field 'size' has no default and is not an arlkit.param()"),
    (plugin(register_agents=lambda register: register(NoBuild)), "TypeError: agent 'no-build': NoBuild has no build()"),
    (plugin(register_agents=lambda register: register(BadName)), "component name 'bad:name' cannot be written in a spec"),
    (plugin(register_agents=lambda register: register(good_agent("x")())), "register() takes a config class, got X"),
    (plugin(register_agents=lambda register: register(good_agent("twice")) or register(good_agent("twice"))),
     "ValueError: agent 'twice' is registered twice"),
    (plugin(register_agents=lambda register: sys.exit(3)), "SystemExit: 3"),
    (plugin(register_agentz=lambda register: None),
     "PluginValidationError: unknown hook 'register_agentz' (did you mean 'register_agents'?); arlkit's hooks: "),
    # Commands (register_commands): a taken name, a bad name, a handler that is not callable.
    (plugin(register_commands=lambda register: register("run", print, print, "mine")),
     "ValueError: command 'run' is already registered by plugin 'commands'"),
    (plugin(register_commands=lambda register: register("My Command", print, print, "x")),
     "TypeError: command name 'My Command' must be lower-case words joined by '-'"),
    (plugin(register_commands=lambda register: register("fine-name", print, "not a function", "x")),
     "TypeError: command 'fine-name': handler must be callable, got str"),
    (plugin(register_commands=lambda register: register("twice", print, print) or register("twice", print, print)),
     "ValueError: command 'twice' is registered twice"),
])
def test_a_failing_plugin_is_reported_by_name(bad, reason):
    reg = builtin_registry()
    with pytest.warns(UserWarning, match="arlkit plugin 'bad' failed to load and was skipped"):
        reg.add_plugin(bad, name="bad", distribution="bad-dist")
    good = plugin(register_agents=lambda register: register(good_agent("late-good")))
    reg.add_plugin(good, name="good")
    assert [p for p, _ in reg.errors] == ["bad"]
    assert reason in reg.errors[0][1] and "\n" not in reg.errors[0][1]
    assert reg.components("agent")["late-good"].plugin == "good"
    assert reg.components("environment")["bandit"].plugin == "environments"
    assert "bad" not in {p for p, _ in reg.plugins}
    assert reg.commands()["run"].plugin == "commands" and not {"fine-name", "twice"} & set(reg.commands())


def test_a_failing_plugin_registers_nothing_and_a_misspelled_hook_fails_the_plugin():
    # All or nothing: a plugin whose second component is broken leaves no first one behind,
    # and a misspelled hook beside a correct one is not silently ignored.
    reg = builtin_registry()
    half = plugin(register_agents=lambda register: register(good_agent("half-good")) or register(NotAttrs))
    typo = plugin(register_agents=lambda register: register(good_agent("typo-good")),
                  register_rollout=lambda register: None)
    with pytest.warns(UserWarning):
        reg.add_plugin(half, name="half")
        reg.add_plugin(typo, name="typo")
    assert [p for p, _ in reg.errors] == ["half", "typo"]
    assert "did you mean 'register_rollouts'?" in reg.errors[1][1]
    assert "half-good" not in reg.components("agent") and "typo-good" not in reg.components("agent")
    # Both are unregistered from pluggy too: a later plugin is checked on its own.
    reg.add_plugin(plugin(register_agents=lambda register: register(good_agent("after"))), name="after")
    assert reg.components("agent")["after"].plugin == "after" and len(reg.errors) == 2


CLASH_PYPROJECT = """
[project]
name = "aaa-clash"
version = "1.0"
[project.entry-points."arlkit"]
aaa = "arlkit_aaa_clash"
"""

CLASH_MODULE = '''
import attrs
from arlkit import component, hookimpl

@component("environment", "bandit")
@attrs.frozen
class Bandit:
    """A third-party bandit that clashes with the built-in one."""

    def build(self):
        return None

@hookimpl
def register_environments(register):
    register(Bandit)
'''


def test_builtins_load_first_so_a_clashing_plugin_cannot_displace_them(tmp_path, monkeypatch):
    # "aaa" sorts before "environments": it must still be the third-party plugin that fails.
    (tmp_path / "clash.toml").write_text(CLASH_PYPROJECT)
    install_dist(tmp_path / "site", tmp_path / "clash.toml", module_text=CLASH_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    reg = Registry()
    with pytest.warns(UserWarning, match="plugin 'aaa' failed"):
        reg.load_entry_points(allowed=["aaa"])
    sys.modules.pop("arlkit_aaa_clash", None)
    assert [p for p, _ in reg.errors] == ["aaa"]
    assert "already registered by plugin 'environments'" in reg.errors[0][1]
    envs = reg.components("environment")
    assert envs["bandit"].plugin == "environments"
    assert {"late-fork", "early-fork", "double-loop", "random-mdp", "file"} <= set(envs)


def test_component_decorator_rejects_unknown_kinds():
    with pytest.raises(ValueError, match="unknown component kind 'planet'; kinds: environment, belief"):
        component("planet", "x")


# --- every hookspec is documented, and exercised by the example plugin ---------------------------
def hookspec_functions():
    return {name: fn for name, fn in vars(hookspecs).items()
            if inspect.isfunction(fn) and hasattr(fn, "arlkit_spec")}


def test_every_hookspec_has_a_kind_a_docstring_and_one_register_argument():
    specs = hookspec_functions()
    assert set(specs) == set(HOOK_KINDS) | {COMMAND_HOOK}
    assert tuple(HOOK_KINDS.values()) == KINDS and len(set(KINDS)) == len(KINDS)
    for name, fn in specs.items():
        doc = inspect.getdoc(fn)
        assert doc and len(doc) > 20, f"hookspec {name} has no docstring"
        assert list(inspect.signature(fn).parameters) == ["register"], name


def test_every_hookspec_is_exercised(site):
    # The example plugin implements every hook; a component of every kind got registered
    # through it (the kinds are checked one by one in test_example_components_work).
    import arlkit_coin_flip

    implemented = {n for n, f in vars(arlkit_coin_flip).items() if hasattr(f, "arlkit_impl")}
    assert implemented == set(HOOK_KINDS) | {COMMAND_HOOK}
    reg = get_registry()
    assert reg.commands()["coin-toss"].plugin == "coin-flip"
    for hook, kind in HOOK_KINDS.items():
        mine = [c for c in reg.components(kind).values() if c.plugin == "coin-flip"]
        assert mine, f"no {kind} registered through {hook}"
        assert all(c.config.component_kind == kind for c in mine)


def test_summary_is_the_whole_first_paragraph_of_the_docstring():
    comp = get_registry().components("agent")["optimal-minus-queries"]
    assert comp.summary == ("The optimal policy that also pays for k queries (its first k steps): the paper's "
                            "fairer comparison line.")


def test_a_plugin_named_like_a_built_in_is_reported_with_its_distribution(tmp_path, monkeypatch):
    """A third-party entry point called `baselines` is skipped and reported under its own
    distribution's name, not as a failure of the built-in `baselines`."""
    (tmp_path / "named.toml").write_text('[project]\nname = "arlkit-clash"\nversion = "0.1"\n'
                                         '[project.entry-points."arlkit"]\nbaselines = "arlkit_clash_module"\n')
    install_dist(tmp_path / "site", tmp_path / "named.toml")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    reg = Registry()
    with pytest.warns(UserWarning, match=r"baselines \(from arlkit-clash\)"):
        reg.load_entry_points(None)
    assert "random" in reg.components("agent")  # the built-in baselines still loaded
    assert [p for p, _ in reg.errors if "arlkit-clash" in p] == ["baselines (from arlkit-clash)"]


# --- plugins that fail on import, in build(), or clash by name (issue 14) ------------------------
def external(tmp_path, dist: str, entry: str, module: str, text: str):
    """Install a one-module distribution ``dist`` with entry point ``entry`` into tmp_path/site."""
    (tmp_path / f"{dist}.toml").write_text(f'[project]\nname = "{dist}"\nversion = "1.0"\n'
                                           f'[project.entry-points."arlkit"]\n{entry} = "{module}"\n')
    install_dist(tmp_path / "site", tmp_path / f"{dist}.toml", module_text=text)


EXITS_ON_IMPORT = "import sys\nsys.exit(3)\n"

BUILDS_BADLY = '''
import attrs
from arlkit import component, hookimpl

@component("environment", "raises-env")
@attrs.frozen
class RaisesEnv:
    """build() raises."""
    def build(self):
        raise RuntimeError("cannot find my data\\nsecond line")

@component("environment", "none-env")
@attrs.frozen
class NoneEnv:
    """build() forgets to return."""
    def build(self):
        pass

@component("agent", "none-agent")
@attrs.frozen
class NoneAgent:
    """build() returns None."""
    def build(self, task, seed, oracle=None):
        return None

@component("observer", "exit-observer")
@attrs.frozen
class ExitObserver:
    """build() calls sys.exit."""
    def build(self):
        raise SystemExit(4)

@component("belief", "raises-belief")
@attrs.frozen
class RaisesBelief:
    """build() raises."""
    target = "rewards"
    def build(self, task):
        raise ValueError("no prior for you")

@component("rollout", "raises-rollout")
@attrs.frozen
class RaisesRollout:
    """kernels() raises."""
    def kernels(self, planner, task):
        raise RuntimeError("kernels not compiled")

@component("query-heuristic", "none-heuristic")
@attrs.frozen
class NoneHeuristic:
    """build() returns None."""
    def build(self, task, learner, rng):
        return None

@hookimpl
def register_beliefs(register):
    register(RaisesBelief)

@hookimpl
def register_rollouts(register):
    register(RaisesRollout)

@hookimpl
def register_query_heuristics(register):
    register(NoneHeuristic)

@hookimpl
def register_environments(register):
    register(RaisesEnv)
    register(NoneEnv)

@hookimpl
def register_agents(register):
    register(NoneAgent)

@hookimpl
def register_observers(register):
    register(ExitObserver)
'''

NOT_ATTRS = '''
from arlkit import component, hookimpl

@component("agent", "plain-agent")
class Plain:
    """Not an attrs class."""
    def build(self, task, seed, oracle=None):
        return None

@hookimpl
def register_agents(register):
    register(Plain)
'''


def cli(args, site, plugins=None):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    env.pop("ARLKIT_PLUGINS", None)
    if plugins is not None:
        env["ARLKIT_PLUGINS"] = plugins
    script = Path(sys.executable).with_name("arlkit")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "arlkit.cli"]
    return subprocess.run(cmd + args, capture_output=True, text=True, env=env, timeout=120)


def test_plugins_that_exit_or_break_on_import_are_named_and_the_rest_load(tmp_path):
    external(tmp_path, "arlkit-exits", "exits", "arlkit_exits_mod", EXITS_ON_IMPORT)
    external(tmp_path, "arlkit-plain", "plain", "arlkit_plain_mod", NOT_ATTRS)
    install_dist(tmp_path / "site", EXAMPLE / "pyproject.toml", EXAMPLE / "arlkit_coin_flip.py")
    p = cli(["plugins"], tmp_path / "site")
    assert p.returncode == 0, p.stderr  # not 3: sys.exit in a plugin must not end the command
    assert "  coin-flip  [plugin: coin-flip]" in p.stdout
    assert sorted(p.stderr.splitlines()) == [
        "arlkit: plugin 'exits' failed to load and was skipped: SystemExit: 3",
        "arlkit: plugin 'plain' failed to load and was skipped: TypeError: agent 'plain-agent': Plain is not "
        "an attrs class (decorate it with @attrs.frozen and declare its fields with arlkit.param)"], p.stderr
    p = cli(["run", "--env", "coin-flip:flips=3", "--agent", "random", "--json"], tmp_path / "site")
    assert p.returncode == 0 and '"steps": 3' in p.stdout


@pytest.mark.parametrize("args, message", [
    (["--env", "raises-env", "--agent", "random"],
     "arlkit: error: environment 'raises-env' (plugin 'bad-build') failed to build: RuntimeError: cannot find my data"),
    (["--env", "none-env", "--agent", "random"],
     "arlkit: error: environment 'none-env' (plugin 'bad-build'): build() returned None"),
    (["--env", "bandit", "--agent", "none-agent"],
     "arlkit: error: agent 'none-agent' (plugin 'bad-build'): build() returned None"),
    (["--env", "bandit", "--agent", "random", "--observer", "exit-observer"],
     "arlkit: error: observer 'exit-observer' (plugin 'bad-build') failed to build: SystemExit: 4"),
    (["--env", "bandit", "--agent", "bamcp:sims=5,rewards=raises-belief"],
     "arlkit: error: belief 'raises-belief' (plugin 'bad-build') failed to build: ValueError: no prior for you"),
    (["--env", "bandit", "--agent", "bamcp:sims=5,rollout=raises-rollout"],
     "arlkit: error: rollout 'raises-rollout' (plugin 'bad-build') failed to give its kernels: RuntimeError: "
     "kernels not compiled"),
    (["--env", "bandit", "--agent", "q-learner:query=none-heuristic"],
     "arlkit: error: query-heuristic 'none-heuristic' (plugin 'bad-build'): build() returned None"),
])
def test_a_plugin_build_that_raises_or_returns_none_is_one_line_naming_the_plugin(tmp_path, monkeypatch, capsys,
                                                                                  args, message):
    from arlkit.cli import main

    external(tmp_path, "arlkit-bad-build", "bad-build", "arlkit_bad_build_mod", BUILDS_BADLY)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.setenv("ARLKIT_PLUGINS", "bad-build")
    reset_registry()
    try:
        assert main(["run"] + args) == 2
    finally:
        reset_registry()
        sys.modules.pop("arlkit_bad_build_mod", None)
    assert capsys.readouterr().err.splitlines() == [message]


COMMANDS_BADLY = '''
from arlkit import hookimpl

def broken_arguments(parser):
    raise RuntimeError("no arguments today")

def crashes(args):
    return {}["missing"]

@hookimpl
def register_commands(register):
    register("bad-args", broken_arguments, print, "its add_arguments raises")
    register("crashes", lambda parser: None, crashes, "its handler raises")
'''


def test_a_plugin_command_that_breaks_is_one_line_and_the_others_work(tmp_path, monkeypatch, capsys):
    from arlkit.cli import main

    external(tmp_path, "arlkit-bad-commands", "bad-commands", "arlkit_bad_commands_mod", COMMANDS_BADLY)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.setenv("ARLKIT_PLUGINS", "bad-commands")
    reset_registry()
    try:
        assert main(["crashes"]) == 2
        err = capsys.readouterr().err.splitlines()
        assert err == ["arlkit: command 'bad-args' (plugin 'bad-commands') failed to set up its arguments and was "
                       "skipped: RuntimeError: no arguments today",
                       "arlkit: error: command 'crashes' (plugin 'bad-commands') failed: KeyError: 'missing'"]
        assert main(["run", "--env", "bandit:trials=3", "--agent", "random"]) == 0
        assert "return" in capsys.readouterr().out
        assert main(["bad-args"]) == 2  # skipped: argparse does not know it
        assert "invalid choice: 'bad-args'" in capsys.readouterr().err
    finally:
        reset_registry()
        sys.modules.pop("arlkit_bad_commands_mod", None)


def test_build_component_checks_what_build_returns():
    from arlkit.errors import ArlkitError
    from arlkit.registry import build_component

    @component("agent", "half-agent")
    @attrs.frozen
    class HalfAgent:
        """Returns an object that cannot act."""

        def build(self, task, seed, oracle=None):
            return object()

    with pytest.raises(ArlkitError, match=r"^agent 'half-agent': build\(\) returned a 'object', which lacks act\(\), "
                                          r"action_info\(\), observe\(\), summary\(\)$"):
        build_component(HalfAgent(), None, 0)
    with pytest.raises(ArlkitError, match=r"agent 'half-agent': build\(\) returned"):
        run(make_problem("bandit"), HalfAgent())


def test_arlkit_plugins_naming_nothing_installed_is_a_one_line_warning(site, monkeypatch, capsys):
    monkeypatch.setenv("ARLKIT_PLUGINS", "coin-flip,nosuch")
    reset_registry()
    reg = get_registry()
    assert "coin-flip" in reg.components("environment")  # the name that exists still loads
    err = capsys.readouterr().err.splitlines()
    assert ("arlkit: warning: ARLKIT_PLUGINS names 'nosuch', which no installed plugin has; installed external "
            "plugins: broken (arlkit-broken), coin-flip (arlkit-coin-flip)") in err
    assert len(err) == 1 + len(reg.errors)
    monkeypatch.setenv("ARLKIT_PLUGINS", "")  # empty: built-ins only, nothing to warn about
    reset_registry()
    assert get_registry().warnings == []


def test_two_distributions_with_one_plugin_name_are_both_named(tmp_path, monkeypatch):
    # Two distributions declare the entry point `coins`; whichever loads is decided by the
    # distribution names (not sys.path order), and the one skipped names the one that loaded.
    module = '''
import attrs
from arlkit import component, hookimpl

@component("environment", "{name}")
@attrs.frozen
class Env:
    """An environment."""
    def build(self):
        return None

@hookimpl
def register_environments(register):
    register(Env)
'''
    external(tmp_path, "zzz-coins", "coins", "zzz_coins_mod", module.format(name="zzz-env"))
    external(tmp_path, "aaa-coins", "coins", "aaa_coins_mod", module.format(name="aaa-env"))
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    reg = Registry()
    with pytest.warns(UserWarning, match=r"coins \(from zzz-coins\)"):
        reg.load_entry_points(None)
    for mod in ("zzz_coins_mod", "aaa_coins_mod"):
        sys.modules.pop(mod, None)
    assert ("coins", "aaa-coins") in reg.plugins and "aaa-env" in reg.components("environment")
    assert "zzz-env" not in reg.components("environment")
    assert reg.errors == [("coins (from zzz-coins)", "ValueError: the plugin name 'coins' is already taken by the "
                                                     "distribution 'aaa-coins'; rename one of the entry points")]


# --- a plugin agent that misbehaves while it runs, a plugin that prints (issue 26, items 11, 12) ---
MISBEHAVES = '''
import math
import attrs
from arlkit import component, hookimpl

print("hello from a plugin that prints at import")


class _Agent:
    def __init__(self, how):
        self.how = how
    def act(self, t, state):
        print("thinking...")  # printing while it runs, too
        if self.how == "raises" and t == 1:
            raise ZeroDivisionError("division by zero in act")
        if self.how == "nan":
            return (False, math.nan)
        if self.how == "range":
            return (False, 7)
        if self.how == "query":
            return (math.nan, 0)
        return (False, 0)
    def action_info(self, t, state):
        return self.act(t, state), {}
    def observe(self, *args):
        pass
    def summary(self):
        return {}


def _agent(how):
    @component("agent", f"{how}-agent")
    @attrs.frozen
    class Config:
        """A misbehaving agent."""
        def build(self, task, seed, oracle=None):
            return _Agent(how)
    return Config


CONFIGS = [_agent(how) for how in ("raises", "nan", "range", "query", "prints")]


@hookimpl
def register_agents(register):
    for c in CONFIGS:
        register(c)
'''


@pytest.fixture
def misbehaving(tmp_path, monkeypatch):
    external(tmp_path, "arlkit-misbehaves", "misbehaves", "arlkit_misbehaves_mod", MISBEHAVES)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.setenv("ARLKIT_PLUGINS", "misbehaves")
    reset_registry()
    yield
    reset_registry()
    sys.modules.pop("arlkit_misbehaves_mod", None)


@pytest.mark.parametrize("how, message", [
    ("raises", "arlkit: error: agent 'raises-agent' (plugin 'misbehaves') failed at step 1: ZeroDivisionError: "
               "division by zero in act"),
    ("nan", "arlkit: error: agent 'nan-agent' (plugin 'misbehaves') returned the action nan at step 0, not an "
            "integer"),
    ("range", "arlkit: error: agent 'range-agent' (plugin 'misbehaves') returned the action 7 at step 0, outside "
              "0..1"),
    ("query", "arlkit: error: agent 'query-agent' (plugin 'misbehaves') returned the query flag nan at step 0, not "
              "0/1 or a bool"),
])
def test_a_plugin_agent_that_raises_or_returns_nan_is_one_line_in_run_and_compare(misbehaving, capsys, how,
                                                                                  message):
    from arlkit.cli import main

    for argv in (["run", "--env", "bandit", "--episodes", "3", "--agent", f"{how}-agent"],
                 ["compare", "--env", "bandit", "--episodes", "3", "--agent", "random", "--agent", f"{how}-agent"]):
        capsys.readouterr()
        assert main(argv) == 2, argv
        err = [line for line in capsys.readouterr().err.splitlines()  # less the plugin's and compare's progress
               if "prints at import" not in line and not line.startswith("running ")]
        assert err == [message], (argv, err)


def test_a_plugin_that_prints_leaves_json_output_valid(misbehaving, capsys):
    import json

    from arlkit.cli import main

    capsys.readouterr()
    assert main(["run", "--env", "bandit", "--episodes", "3", "--agent", "prints-agent", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["steps"] == 3  # the whole of stdout is the one JSON object
    assert "hello from a plugin that prints at import" in err and "thinking..." in err


def test_a_plugin_that_prints_leaves_json_valid_with_workers_and_other_commands(misbehaving, capsys):
    import json

    from arlkit.cli import main

    for argv in (["run", "--env", "bandit", "--episodes", "3", "--agent", "prints-agent", "--seeds", "2", "--json"],
                 ["plugins", "--json"],
                 ["compare", "--env", "bandit", "--episodes", "3", "--agent", "random", "--agent", "prints-agent",
                  "--json"]):
        capsys.readouterr()
        assert main(argv) == 0, argv
        out = capsys.readouterr().out
        json.loads(out)  # nothing but the JSON on stdout
