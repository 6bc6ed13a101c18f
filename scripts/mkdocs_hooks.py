"""MkDocs hooks of the documentation site (``hooks:`` in mkdocs.yml).

* The start page is README.md itself: added as ``index.md`` with its ``docs/`` link prefixes
  dropped (README.md links the pages from the repository's root), so the two never differ.
* The kernel blocks of docs/plugins.md and docs/api/kernels.md are rendered from the code
  (``scripts/kernel_reference.py``): the site shows what the code declares, and a committed
  block that differs is a warning, so ``mkdocs build --strict`` fails on a stale one.
* mkdocstrings shows the docstrings' reST roles (``:class:`X```, ``:attr:`~a.B.c```) as text:
  the role and the tilde are dropped and the name kept as code.
"""

from __future__ import annotations

import logging
import re
import sys
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import kernel_reference  # noqa: E402

log = logging.getLogger("mkdocs.hooks.arlkit")
_ROLE = re.compile(r":(?:class|func|meth|attr|data|mod|exc|obj):(?=<code>)")
_TILDE = re.compile(r"<code>~(?=[A-Za-z_])")  # reST's ``:class:`~a.b.C``` (show C): keep the full name


def readme_as_index(text: str) -> str:
    """README.md as the site's start page: links into ``docs/`` made relative to it."""
    return re.sub(r"\]\(docs/", "](", text)


def on_files(files, config):
    if files.get_file_from_path("index.md") is None:
        files.append(File.generated(config, "index.md", content=readme_as_index((ROOT / "README.md").read_text())))
    return files


def on_page_markdown(markdown, page, config, files):
    src = page.file.abs_src_path
    for path in kernel_reference.PAGES.values():
        if src and Path(src).resolve() == path.resolve():
            markdown, stale = kernel_reference.replace_blocks(markdown, path)
            for diff in stale:
                log.warning("%s: a kernel block differs from the code; run python scripts/kernel_reference.py "
                            "--write\n%s", path.relative_to(ROOT), diff)
    return markdown


def on_page_content(html, page, config, files):
    return _TILDE.sub("<code>", _ROLE.sub("", html))
