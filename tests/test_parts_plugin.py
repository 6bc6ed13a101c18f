"""docs/plugins.md's worked example, installed as a third-party distribution and used from
the command line, and the one-line errors a badly written part gets."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from arlkit import get_registry, make_agent_config, make_problem
from arlkit.errors import ConfigError
from arlkit.registry import reset_registry
from test_plugins import install_dist

DOCS = Path(__file__).resolve().parent.parent / "docs" / "plugins.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOCS.read_text(), flags=re.S)


def docs_module() -> str:
    (module,) = [b for b in _blocks("python") if b.startswith("# my_parts.py")]
    return module


def docs_pyproject() -> str:
    (toml,) = [b for b in _blocks("toml") if 'name = "arlkit-my-parts"' in b]
    return toml


def docs_commands() -> list[str]:
    return [ln for b in _blocks("sh") for ln in b.splitlines() if ln.startswith("arlkit run")]


BAD_PYPROJECT = """
[project]
name = "arlkit-bad-parts"
version = "0.1.0"
[project.entry-points."arlkit"]
bad-parts = "arlkit_bad_parts"
"""

#: Parts written against the old interface or without the decorator.
BAD_MODULE = '''
import attrs
import numpy as np
from arlkit import component, hookimpl
from arlkit.search.parts import ExpansionKernels, SelectionKernels, kernel_jit


@kernel_jit
def old_ready(node_visits, params):  # the interface before expansion got its context
    return node_visits >= 1


def plain_select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    return i_lo, 0  # not compiled: @kernel_jit is missing


@component("expansion", "old-style")
@attrs.frozen
class OldStyle:
    """An expansion with the old two-argument ready."""

    def kernels(self, planner, task):
        return ExpansionKernels(old_ready, np.zeros(1))


@component("selection", "uncompiled")
@attrs.frozen
class Uncompiled:
    """A selection kernel without @kernel_jit."""

    def kernels(self, planner, task):
        return SelectionKernels(plain_select, np.zeros(1))


@hookimpl
def register_expansions(register):
    register(OldStyle)


@hookimpl
def register_selections(register):
    register(Uncompiled)
'''


@pytest.fixture
def parts_site(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    (tmp_path / "my.toml").write_text(docs_pyproject())
    install_dist(site, tmp_path / "my.toml", module_text=docs_module())
    (tmp_path / "bad.toml").write_text(BAD_PYPROJECT)
    install_dist(site, tmp_path / "bad.toml", module_text=BAD_MODULE)
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delenv("ARLKIT_PLUGINS", raising=False)
    reset_registry()
    yield site
    reset_registry()
    for mod in ("my_parts", "arlkit_bad_parts"):
        sys.modules.pop(mod, None)


def _cli(site, *args, timeout=300):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    env.pop("ARLKIT_PLUGINS", None)
    script = Path(sys.executable).with_name("arlkit")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "arlkit.cli"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, env=env, timeout=timeout)


@pytest.mark.slow  # CLI subprocesses compiling the documented parts cold
def test_the_documented_parts_run_from_the_cli(parts_site):
    p = _cli(parts_site, "plugins")
    assert p.returncode == 0, p.stderr
    for name in ("deepening", "ucb-sd", "epsilon-greedy"):
        assert f"  {name}  [plugin: my-parts]" in p.stdout
    commands = docs_commands()
    assert commands and any("selection=ucb-sd" in c for c in commands)
    for command in commands:
        args = command.split()[1:]
        p = _cli(parts_site, *args)
        assert p.returncode == 0, (command, p.stderr)
        out = json.loads(p.stdout)
        assert out["steps"] == 30  # late-fork:n=2, 10 episodes of 3 steps


def test_the_documented_parts_do_what_they_say(parts_site):
    task = make_problem("late-fork:n=2", episodes=6).task()
    spec = "bamcp:sims=3000,expansion=deepening,k=2,k_per_depth=3,selection=ucb-sd,rollout=epsilon-greedy"
    agent = make_agent_config(spec).build(task, 0)
    _, info = agent.action_info(0, 0)
    tree = info["tree"]
    ar = tree.arrays
    n = tree.num_nodes
    # A node is expanded (gets children) only once it has collected k + k_per_depth * depth rollouts.
    expanded = ar.node_children[:n] > 0
    need = 2 + 3 * ar.node_depth[:n]
    assert expanded.sum() > 10 and np.all(ar.node_visits[:n][expanded] > need[expanded])
    assert info["root_visits"].sum() == 3000 - 2
    # ucb-sd gives every open root edge two visits before any exploitation.
    assert info["root_visits"][:, 0].min() >= 2  # state 0 has one action: (0, 0) and (1, 0)
    assert get_registry().components("selection")["ucb-sd"].plugin == "my-parts"


def test_a_wrong_signature_is_one_line_naming_plugin_part_and_signature(parts_site):
    p = _cli(parts_site, "run", "--env", "bandit", "--episodes", "2", "--agent", "bamcp:expansion=old-style")
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert p.stderr.startswith("arlkit: error: expansion 'old-style' (plugin 'bad-parts'): its ready kernel takes "
                               "2 arguments, not 5; expected ready(node_visits: int64, depth: int64, remaining: "
                               "int64, num_children: int64, params: float64[:]) -> int"), p.stderr
    task = make_problem("bandit", episodes=2).task()
    with pytest.raises(ConfigError, match=r"^selection 'uncompiled' \(plugin 'bad-parts'\): its select kernel is "
                                          r"not compiled: decorate it with @arlkit.search.parts.kernel_jit; "
                                          r"expected select\(tree: TreeArrays"):
        make_agent_config("bamcp:selection=uncompiled").build(task, 0)
