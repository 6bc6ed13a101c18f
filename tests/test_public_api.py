"""The public API is what each module's ``__all__`` lists (issue 24): every module of the
core, the built-in plugins and the viewer declares one, every name it lists exists, and the
API reference pages of the documentation site (docs/api/*.md) document the names a newcomer
uses first."""

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: package folder -> the name it is imported as
PACKAGES = {"arlkit": "arlkit", "plugins": "arlkit_plugins", "viewer": "arlkit_viewer"}


def _modules():
    for folder, package in PACKAGES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            if any(p.startswith("_") for p in parts):
                continue  # private modules (arlkit/_numba_cache.py)
            yield path, ".".join([package, *parts])


def test_every_public_module_declares_all():
    missing = [str(path.relative_to(ROOT)) for path, _ in _modules()
               if not any(isinstance(node, (ast.Assign, ast.AnnAssign)) and "__all__" in ast.unparse(
                   node.targets[0] if isinstance(node, ast.Assign) else node.target)
                   for node in ast.parse(path.read_text()).body)]
    assert not missing, f"modules without __all__: {missing}"


@pytest.mark.parametrize("name", [name for _, name in _modules()])
def test_every_name_in_all_exists(name):
    if name.startswith(("arlkit.gym", "arlkit_plugins.gym")):
        pytest.importorskip("gymnasium")
    if name.startswith("arlkit.experiments.executors") or "ray" in name.split("."):
        pytest.importorskip("ray")
    module = importlib.import_module(name)
    listed = list(module.__all__)
    assert len(listed) == len(set(listed)), f"{name}.__all__ lists a name twice"
    absent = [n for n in listed if not hasattr(module, n)]
    assert not absent, f"{name}.__all__ lists names it does not define: {absent}"


def test_the_api_reference_documents_the_first_calls():
    """The names the README and docs/api/index.md start a newcomer with each have an entry
    (a ``::: module.name`` directive, or their module's) on an API page."""
    directives = set()
    for page in (ROOT / "docs" / "api").glob("*.md"):
        directives |= set(re.findall(r"^::: ([\w.]+)", page.read_text(), re.M))
    wanted = {"arlkit.make_problem", "arlkit.make_agent_config", "arlkit.runner.run", "arlkit.evaluation.evaluate",
              "arlkit.registry.Registry.add_plugin", "arlkit.registry.get_registry", "arlkit.search.parts.kernel_jit",
              "arlkit_plugins.search.BAMCPConfig", "arlkit_plugins.search.UCBSelection",
              "arlkit.search.planner.SearchPlannerConfig", "arlkit.search.tree.TreeArrays"}
    undocumented = [w for w in wanted if not any(w == d or w.startswith(d + ".") for d in directives)]
    assert not undocumented, undocumented
    for name in wanted:  # and each of them exists under that path
        module, _, attr = name.rpartition(".")
        while module and not _importable(module):
            module, _, outer = module.rpartition(".")
            attr = f"{outer}.{attr}"
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)


def _importable(name: str) -> bool:
    try:
        importlib.import_module(name)
        return True
    except ImportError:
        return False
