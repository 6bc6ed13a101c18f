"""The package list in pyproject.toml covers every package folder (it is explicit because
plugins/ and viewer/ are mapped to the import names arlkit_plugins and arlkit_viewer)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_listed():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(conf["packages"])
    dirs = {name: Path(folder) for name, folder in conf["package-dir"].items()}
    found = set()
    for top, folder in dirs.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            found.add(".".join((top, *rel.parts)) if rel.parts else top)
    assert found == listed, (sorted(found - listed), sorted(listed - found))


def test_no_top_level_plugins_or_viewer_module():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert not {"plugins", "viewer"} & {p.split(".")[0] for p in conf["packages"]}
