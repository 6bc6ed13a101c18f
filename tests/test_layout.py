"""The layout's rules (docs/development.md, "Layout"), checked on the source tree.

1. No module imports another module's private names: a name that starts with one underscore
   is its module's own. ``from arlkit.x import _helper`` and ``x._helper`` (``x`` an imported
   arlkit, plugin or viewer module) are refused everywhere under arlkit/, plugins/ and
   viewer/, with no exception for modules of the same package: what a second module needs
   is public (in its module's ``__all__``), or it lives in the one module that uses it. A
   private *module* (``arlkit/_numba_cache.py``) is its package's: modules inside that
   package may import it, no others.
2. The Layout table lists every module of arlkit/, plugins/ and viewer/ (a row for the module
   or for its folder's ``__init__``-less grouping is not enough: every file is named), so
   that the table cannot go stale when a module is added or moved.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: source folder -> the name its package is imported as
PACKAGES = {"arlkit": "arlkit", "plugins": "arlkit_plugins", "viewer": "arlkit_viewer"}
DEVELOPMENT = ROOT / "docs" / "development.md"


def _module_name(path: Path) -> str:
    folder = path.relative_to(ROOT).parts[0]
    rel = path.relative_to(ROOT / folder).with_suffix("")
    return ".".join([PACKAGES[folder], *(p for p in rel.parts if p != "__init__")])


def _source_files() -> list[Path]:
    return [p for folder in PACKAGES for p in sorted((ROOT / folder).rglob("*.py"))]


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _ours(module: str) -> bool:
    return module.split(".")[0] in PACKAGES.values()


def _module_names() -> set[str]:
    return {_module_name(p) for p in _source_files()}


def _allowed(target: str, own: str, modules: set[str]) -> bool:
    """Whether ``own`` may use ``target`` (``package._name``): only a private module, and only
    from inside its package."""
    package = target.rpartition(".")[0]
    return target in modules and (own == package or own.startswith(package + "."))


def private_imports(path: Path, source: str | None = None) -> list[str]:
    """Each place in ``path``'s source where it takes another module's private name, as
    ``file:line: what``."""
    own = _module_name(path)
    is_package = path.name == "__init__.py"
    tree = ast.parse(source if source is not None else path.read_text())
    rel = path.relative_to(ROOT)
    found = []
    known = _module_names()
    modules: dict[str, str] = {}  # local name -> the arlkit module it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if _ours(alias.name):
                    local = alias.asname or alias.name.split(".")[0]
                    modules[local] = alias.name if alias.asname else alias.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = own.split(".") if is_package else own.split(".")[:-1]
                package = package[:len(package) - (node.level - 1)]
                base = ".".join(package + ([node.module] if node.module else []))
            if not _ours(base):
                continue
            for alias in node.names:
                if _private(alias.name) and base != own and not _allowed(f"{base}.{alias.name}", own, known):
                    found.append(f"{rel}:{node.lineno}: from {base} import {alias.name}")
                elif not _private(alias.name):
                    modules[alias.asname or alias.name] = f"{base}.{alias.name}"
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            chain, value = [], node.value
            while isinstance(value, ast.Attribute):
                chain.append(value.attr)
                value = value.value
            if isinstance(value, ast.Name) and value.id in modules:
                target = ".".join([modules[value.id], *reversed(chain)])
                if target != own and not _allowed(f"{target}.{node.attr}", own, known):
                    found.append(f"{rel}:{node.lineno}: {target}.{node.attr}")
    return found


def test_no_module_imports_another_modules_private_names():
    found = [hit for path in _source_files() for hit in private_imports(path)]
    assert not found, "private names taken across modules (make them public or keep them in one module):\n" + \
        "\n".join(found)


@pytest.mark.parametrize("source, expected", [
    ("from arlkit.registry import _reason\n", ["from arlkit.registry import _reason"]),
    ("from arlkit import _numba_cache\n", []),  # a private module, used inside its package
    ("import arlkit\narlkit._numba_cache.install()\n", []),
    ("from ..tree import _FIELDS\n", ["from arlkit.search.tree import _FIELDS"]),
    ("from .interface import _x\n", ["from arlkit.search.parts.interface import _x"]),
    ("import arlkit.cli as cli\ncli._handle(1, 2)\n", ["arlkit.cli._handle"]),
    ("from arlkit.search import tree\ntree._EDGE\n", ["arlkit.search.tree._EDGE"]),
    ("from arlkit.cli import main\nimport numba\nnumba._x\nself._y\n", []),
    ("from arlkit.search.parts import _inline\n", []),  # the module's own name: allowed
])
def test_the_check_sees_each_form(source, expected):
    """The check itself, on small sources placed at arlkit/search/parts/__init__.py: each form of
    taking a private name is found, and what is not one passes."""
    hits = private_imports(ROOT / "arlkit" / "search" / "parts" / "__init__.py", source)
    assert [h.split(": ", 1)[1] for h in hits] == expected


def test_a_private_module_stays_inside_its_package():
    """arlkit/_numba_cache.py is arlkit's: a plugin module that imports it is refused."""
    hits = private_imports(ROOT / "plugins" / "search.py", "from arlkit import _numba_cache\n")
    assert [h.split(": ", 1)[1] for h in hits] == ["from arlkit import _numba_cache"]


def _layout_table() -> str:
    text = DEVELOPMENT.read_text()
    match = re.search(r"^## Layout\n(.*?)^## ", text, re.M | re.S)
    assert match, "docs/development.md has no '## Layout' section"
    return match.group(1)


def named_modules(table: str) -> set[str]:
    """The modules the table names: a row's first cell is a folder (`` `arlkit/cli/` ``) and
    each `` `name.py` `` in its second cell is a module of that folder."""
    named = set()
    for row in table.splitlines():
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        folder = re.match(r"`([\w/]+/)`", cells[0]) if len(cells) >= 2 else None
        if folder:
            named |= {folder.group(1) + name for name in re.findall(r"`([\w]+\.py)`", cells[1])}
    return named


def test_the_layout_table_names_every_module():
    named = named_modules(_layout_table())
    missing = [p.relative_to(ROOT).as_posix() for p in _source_files() if p.relative_to(ROOT).as_posix() not in named]
    assert not missing, f"modules the Layout table of docs/development.md does not name: {missing}"
    gone = sorted(n for n in named if not (ROOT / n).exists())
    assert not gone, f"the Layout table names modules that do not exist: {gone}"


def test_the_table_reader_joins_a_row_s_folder_and_its_modules():
    table = "| path | what |\n|---|---|\n| `arlkit/cli/` | `run.py` (run), `gone.py` |\n"
    assert named_modules(table) == {"arlkit/cli/run.py", "arlkit/cli/gone.py"}


def test_the_layout_table_states_the_rule():
    table = _layout_table()
    assert "**The rule.**" in table
    assert "docs/development.md#layout" in (ROOT / "README.md").read_text(), "the README links to the Layout table"


def _imported_modules(path: Path) -> list[tuple[int, str]]:
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            found.append((node.lineno, node.module))
    return found


def test_the_engine_imports_no_plugin_and_no_viewer():
    """arlkit/ reaches the built-in components through the registry only, and runs without the
    viewer; plugins/ does not need the viewer either (anywhere in a module, in functions too)."""
    refused = {"arlkit": ("arlkit_plugins", "arlkit_viewer"), "plugins": ("arlkit_viewer",)}
    found = [f"{path.relative_to(ROOT)}:{line}: imports {name}"
             for folder, names in refused.items() for path in sorted((ROOT / folder).rglob("*.py"))
             for line, name in _imported_modules(path) if name.split(".")[0] in names]
    assert not found, "\n".join(found)


def test_the_import_reader_sees_imports_inside_functions(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("import os\n\ndef f():\n    from arlkit_viewer.recorder import RerunRecorder\n    import arlkit_plugins.search as s\n")
    assert _imported_modules(module) == [(1, "os"), (4, "arlkit_viewer.recorder"), (5, "arlkit_plugins.search")]
