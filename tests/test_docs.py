"""Docs that cannot go stale (issue 13, item 8; issue 24): every marked example in README.md
and in every docs/*.md page (docs/gym.md with the gym extra) is run, and its output must be
the one shown (``scripts/docs_examples.py``; times are masked). The checker itself is tested:
it fails when an example's output changes. The Python blocks the README and docs/running.md
show are run, and the numbers the pages state from the committed records are recomputed."""

import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import docs_examples  # noqa: E402

README = ROOT / "README.md"
PAGES = sorted((ROOT / "docs").glob("*.md"))
try:  # the Gymnasium bridge's examples need the gym extra
    import gymnasium  # noqa: F401
    _HAVE_GYM = True
except ImportError:
    _HAVE_GYM = False
DOCS = [p for p in [README, *PAGES] if docs_examples.parse(p)[1] and (_HAVE_GYM or p.name != "gym.md")]
#: The pages whose every shown command must be a checked example: the README and the pages its
#: sections moved to (issue 24), and the viewer's page.
FULLY_CHECKED = [README] + [ROOT / "docs" / f"{name}.md" for name in (
    "running", "planners", "speed", "quality", "paper", "beyond-bernoulli", "guarantees", "development", "viewer")]


def _docs_text() -> str:
    """README.md and every docs page, whitespace collapsed (for sentences that wrap)."""
    return " ".join(" ".join(p.read_text().split()) for p in [README, *PAGES])


def test_the_pages_hold_examples():
    # A page whose markers stopped parsing would silently drop out of DOCS.
    assert {p.name for p in DOCS} >= {"README.md", "running.md", "viewer.md", "foundation.md"}


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_every_marked_example_prints_what_the_docs_show(path):
    problems = docs_examples.process(path, write=False, slow=False, screenshots=False, log=lambda *a: None)
    assert not problems, "\n\n".join(problems) + "\n\nrun: python scripts/docs_examples.py --write " + str(path)


def test_a_changed_output_fails_the_check(tmp_path):
    doc = tmp_path / "doc.md"
    good = ("<!-- docs-example -->\n```console\n$ arlkit run --env late-fork:n=4 --agent optimal --episodes 30\n"
            "env late-fork:n=4  agent optimal  seed 0\n"
            "return 30  (earned 30, 0 queries at c=0.5)  steps 150  wall 0.002s\n```\n")
    doc.write_text(good)
    assert docs_examples.process(doc, write=False, slow=False, screenshots=False, log=lambda *a: None) == []
    doc.write_text(good.replace("return 30  (earned 30", "return 29  (earned 30"))
    problems = docs_examples.process(doc, write=False, slow=False, screenshots=False, log=lambda *a: None)
    assert len(problems) == 1 and "-return 29" in problems[0] and "+return 30" in problems[0]
    assert docs_examples.main(["--check", "--quiet", str(doc)]) == 1
    # --write puts today's output back, and then the check passes.
    assert docs_examples.main(["--write", "--quiet", str(doc)]) == 0
    assert "return 30  (earned 30" in doc.read_text()
    assert docs_examples.main(["--check", "--quiet", str(doc)]) == 0


def test_only_times_are_masked():
    a = 'return 30  wall 0.002s  "wall_s": 0.0123, in 17 s (0.4 s)'
    b = 'return 30  wall 1.234s  "wall_s": 2.5, in 3 s (12.0 s)'
    assert docs_examples.normalize(a) == docs_examples.normalize(b)
    assert docs_examples.normalize("return 30 wall 0.1s") != docs_examples.normalize("return 31 wall 0.1s")
    assert docs_examples.normalize("n=4830 vs 15113") != docs_examples.normalize("n=4831 vs 15113")


def test_no_command_with_output_is_left_unchecked():
    """In the sections this covers, every fenced block that shows a '$ command' is a marked
    example (an unmarked one could go stale unnoticed)."""
    for path in FULLY_CHECKED:
        where, text = path.relative_to(ROOT), path.read_text()
        lines = text.splitlines()
        i = 0
        while i < len(lines):
            if lines[i].startswith("```") and lines[i].strip() != "```":
                j = i + 1
                while j < len(lines) and lines[j].strip() != "```":
                    j += 1
                if any(ln.startswith("$ ") for ln in lines[i + 1:j]):
                    assert lines[i].strip() == "```console" and docs_examples.MARKER.match(lines[i - 1]), (
                        f"{where}: the block at line {i + 1} shows a command but is not a marked example")
                i = j
            i += 1


def test_the_running_page_python_example_runs(capsys):
    block = re.search(r"```python\n(.*?)```", (ROOT / "docs" / "running.md").read_text(), re.S)
    exec(compile(block.group(1), "docs/running.md", "exec"), {})
    out = capsys.readouterr().out.split()
    assert float(out[0]) <= 30 and int(out[1]) >= 0


def test_the_api_page_python_example_runs():
    block = re.search(r"```python\n(.*?)```", (ROOT / "docs" / "api" / "index.md").read_text(), re.S)
    names = {}
    exec(compile(block.group(1), "docs/api/index.md", "exec"), names)
    assert names["result"].steps == 150 and 0 <= names["result"].total_return <= 30
    assert names["paired"].draws == 20 and 0.0 < names["paired"].ratio < 1.5


def test_the_readme_plugin_part_registers_and_runs(tmp_path):
    """The README's own part, run as a script in a fresh interpreter (so the part it
    registers does not leak into this process's registry): it must be used by the planner
    (the spec names it and its key k) and give a return a Late Fork run can give."""
    import subprocess

    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    block = next(b for b in blocks if "add_plugin" in b)
    script = tmp_path / "my_part.py"  # a file, as a user runs it (numba caches kernels by file)
    script.write_text(block + "\nprint(agent.parts['expansion'].config(arlkit.get_registry()))\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split("\n")
    total, queries = lines[0].split()
    assert 0 <= float(total) <= 30 and int(queries) >= 0
    assert lines[1] == "DeepeningExpansion(k=3)", out.stdout


def test_the_readme_bayes_gap_rows_are_the_quality_pages():
    """The README's Bayes-gap summary repeats cells of docs/quality.md's full table (one
    `arlkit evaluate` run each): every cell must be the full table's."""
    full = {}
    for line in (ROOT / "docs" / "quality.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 8 and cells[1].isdigit():
            full[(cells[0], int(cells[1]))] = cells
    summary = [line for line in README.read_text().splitlines() if line.startswith("| `")]
    assert len(summary) == 5
    for line in summary:
        agent, r10, r20, r30, diff30, q30 = [c.strip() for c in line.strip().strip("|").split("|")]
        assert [full[(agent, T)][5] for T in (10, 20, 30)] == [r10, r20, r30], line
        assert full[(agent, 30)][4] == diff30 and full[(agent, 30)][6].split(" / ")[0] == q30, line
        assert full[(agent, 30)][6].split(" / ")[1] == "2.38"


def test_the_readme_paper_budget_tables_are_what_the_committed_records_give(capsys):
    import paper_tables

    assert paper_tables.main(["--check"]) == 0, capsys.readouterr().out
    block = paper_tables.block()
    # Rand-25 is complete for the paper's three agents (the defaults column may still be running)
    table = block.split("### Table 1")[1]
    header = next(line for line in table.splitlines() if line.startswith("| task |")).split(" | ")
    rand_row = next(line for line in table.splitlines() if line.startswith("| Rand-25 |")).split(" | ")
    ours = [i for i, name in enumerate(header) if name.endswith("(ours)")]
    assert len(ours) == 3 and all(rand_row[i] != "not run yet" for i in ours), rand_row
    # Each table's cells come from the records: Rand-25's BAMCP++ mean is the mean of its returns.
    recs = [json.loads(x) for x in (ROOT / "docs/results/table1-paper/runs.jsonl").read_text().splitlines()]
    rand = [r["return"] for r in recs if r["agent"] == "BAMCP++" and r["group"] == "Rand-25"]
    assert f"| Rand-25 | {sum(rand) / len(rand):.1f}[" in block and f"(n={len(rand)})" in block


def test_early_fork_value_of_knowing_the_better_chain():
    """The Table 1 account (docs/paper.md) says that under the generating prior, knowing which of
    Early Fork(4)'s two paths pays more is worth 0.10 an episode (the better path's mean
    episode return 0.60 against 0.50). Each path is the fork action and N - 1 chain steps,
    each with its own Beta(0.5, 0.5) mean, rewards scaled by 1 / N. Recomputed here over
    1,000,000 prior draws (SE of the gain about 0.0001, so the two decimals are safe)."""
    import numpy as np

    rng = np.random.default_rng(0)
    n, N = 1_000_000, 4
    a = rng.beta(0.5, 0.5, (n, N)).sum(1) / N
    b = rng.beta(0.5, 0.5, (n, N)).sum(1) / N
    best, one = np.maximum(a, b).mean(), a.mean()
    readme = _docs_text()
    claim = (f"worth {best - one:.2f} an episode on Early Fork(4) (the mean of the better of two chains' "
             f"episode returns, {best:.2f}, against {one:.2f}")
    assert claim in readme, claim


def test_rand25_paired_differences_are_what_the_docs_say():
    """docs/paper.md explains Table 1's Rand-25 ordering (MCCH above First-N, the paper has them the
    other way) and compares arlkit's defaults with the paper's BAMCP++ by the paired differences
    over the 25 MDPs; they are recomputed here from the committed paper-budget records."""
    import statistics

    from arlkit.experiments.jsonl import read_records

    by, queries = {}, {}
    for r in read_records(ROOT / "docs/results/table1-paper/runs.jsonl").records.values():
        if r["group"] == "Rand-25":
            by.setdefault(r["agent"], {})[json.dumps(r["point"], sort_keys=True)] = r["return"]
            queries.setdefault(r["agent"], []).append(r["queries"])

    def paired(a, b):
        d = [by[a][k] - by[b][k] for k in by[a]]
        assert len(d) == 25 and set(by[a]) == set(by[b])
        return f"{statistics.mean(d):.1f}, SE {statistics.stdev(d) / len(d) ** 0.5:.1f}"

    readme = _docs_text()
    claim = (f"paired over the MDPs: MCCH minus First-N {paired('MCCH', 'First-N')}; "
             f"BAMCP++ minus MCCH {paired('BAMCP++', 'MCCH')})")
    assert claim in readme, claim
    per_run = {a: statistics.mean(q) for a, q in queries.items()}
    claim = (f"({per_run['BAMCP++ defaults']:.1f} a run against {per_run['BAMCP++']:.1f}; paired over the MDPs: "
             f"defaults minus BAMCP++ {paired('BAMCP++ defaults', 'BAMCP++')})")
    assert claim in readme, claim


def test_the_kernel_signatures_in_the_docs_are_the_code_s(capsys):
    """docs/plugins.md and docs/api/kernels.md show the part kernels' signatures rendered from
    arlkit.search.validate.SIGNATURES (scripts/kernel_reference.py): committed as rendered,
    every signature the planner checks against is shown, and a changed one is caught."""
    import kernel_reference
    from arlkit.search.validate import BELIEF_SIGNATURES, SIGNATURES

    assert kernel_reference.main(["--check"]) == 0, capsys.readouterr().out
    plugins = kernel_reference.PAGES["plugins"]
    text = plugins.read_text()
    for args, _ in [*SIGNATURES.values(), *BELIEF_SIGNATURES.values()]:
        assert args in text and args in kernel_reference.PAGES["kernels"].read_text(), args
    stale = text.replace("\nready(node_visits: int64", "\nready(node_visits: int32", 1)  # inside the block
    assert stale != text
    fixed, diffs = kernel_reference.replace_blocks(stale, plugins)
    assert len(diffs) == 1 and "-ready(" in diffs[0] and fixed == text


def test_the_site_start_page_is_the_readme_with_links_into_docs():
    sys.path.insert(0, str(ROOT / "scripts"))
    pytest.importorskip("mkdocs")
    import mkdocs_hooks

    index = mkdocs_hooks.readme_as_index(README.read_text())
    links = re.findall(r"\]\(([^)#\s]+)", index)
    local = [link for link in links if not link.startswith(("http://", "https://"))]
    assert local and all((ROOT / "docs" / link).is_file() for link in local), local
