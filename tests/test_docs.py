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


#: Pages whose examples start CLI processes that compile several kernels (17-27 s each on a
#: cold cache): slow, so the quick command stays quick; CI runs them.
_SUBPROCESS_HEAVY = {"README.md", "workflow.md"}


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.name in _SUBPROCESS_HEAVY else p
                                  for p in DOCS], ids=lambda p: p.name)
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
    script.write_text(block + "\nprint(agent.parts['expansion'])\n")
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


def _signed(x: float, digits: int = 1) -> str:
    """A difference as the pages write it: a sign, except for a zero."""
    text = f"{x:+.{digits}f}"
    return text[1:] if float(text) == 0 else text


def test_the_compared_numbers_are_paired_differences_from_the_records():
    """Issue 21, item 6: every comparison the pages state is a difference with its SE, recomputed
    here from docs/results by scripts/claims.py; a changed record or a retouched sentence fails."""
    import claims

    text = _docs_text()

    def has(claim):
        assert claim in text, claim

    # the defaults' bandit claim: point estimates, and the lower ends of their 95 % intervals
    bounds = claims.bandit_lower_bounds()
    has("the lower ends of their 95 % intervals are "
        + ", ".join(f"{low:.1f}" for T, (_, _, low) in bounds.items() if T != 50)
        + f" and {bounds[50][2]:.1f} % at T = 5, 10, 15, 20, 30, 40 and 50")
    assert min(low for _, _, low in bounds.values()) < 97 < min(r for r, _, _ in bounds.values())

    def study(kind, row, new, old, digits=2):
        d, se, _ = claims.study_pair(kind, row, new, old)
        return d, se, f"{_signed(d, digits)}, SE {se:.{digits}f}"

    late = study("late-fork", "late-fork:sims=200000,seeds=10", "ud-est", "paper")
    rand = study("rand-25", "rand-25:sims=5000", "ud-est", "paper")
    has(f"Late Fork {late[2]}; Rand-25 at 5,000 simulations {rand[2]})")
    has(f"(paired with the paper's parts' 27.75: {late[2]}, within noise)")
    has(f"same 25 MDPs; paired {rand[2]}, within noise)")
    assert claims.verdict(*late[:2]) == claims.verdict(*rand[:2]) == "within noise"
    dl = study("double-loop", "double-loop:sims=10000,seeds=4", "ud-est", "paper")
    has(f"scored {-dl[0]:.2f} lower over 4 seeds, SE {dl[1]:.2f}: within noise")
    has(f"paired over the 4 seeds {dl[2]}: within noise")
    mm_dl = study("double-loop", "double-loop:sims=10000,seeds=4", "mm0.5", "paper")
    has(f"over the same 4 seeds: {mm_dl[2]}, within noise)")
    mm_late = study("late-fork", "late-fork:sims=20000,seeds=10", "mm0.5", "paper")
    has(f"(25.95 against 27.15: paired {mm_late[2]}, {claims.verdict(*mm_late[:2])})")
    est = study("late-fork", "late-fork:sims=200000,seeds=10", "est", "paper")
    has(f"same 10 seeds: paired {est[2]}, {claims.verdict(*est[:2])})")

    # Table 1: the Late rows against the paper, the Early rows against the coin flip
    late_rows = [claims.against_paper("table1-paper", g) for g in ("Late4-30", "Late5-30", "Late4-50", "Late5-50")]
    cells = [f"{_signed(m - p)} (SE {se:.1f}" + (", within noise)" if claims.verdict(m - p, se) == "within noise" else ")")
             for m, se, _, p in late_rows]
    has(f"{cells[0]}, {cells[1]}, {cells[2]} and {cells[3]} on Late4-30, Late5-30, Late4-50 and Late5-50, over "
        f"{', '.join(str(n) for *_, n, _ in late_rows[:3])} and {late_rows[3][2]} runs")
    early = claims.early_coin_flip()
    e = [(m - flip, se) for m, se, _, flip in early.values()]
    assert [claims.verdict(*x) == "within noise" for x in e] == [True, True, True, False]
    # -0.0 is how the difference of the first row prints: 24.4 against 24.4 rounds to it
    has(f"differ from that by {e[0][0]:+.1f} (SE {e[0][1]:.1f}), {e[1][0]:+.1f} (SE {e[1][1]:.1f}) and "
        f"{e[2][0]:+.1f} (SE {e[2][1]:.1f}), within noise, on the first three rows, and by {e[3][0]:+.1f} "
        f"(SE {e[3][1]:.1f}) on Early5-50: {claims.verdict(*e[3])} below the coin flip")
    small = claims.table1_pair("table1", "Rand-25", "BAMCP++ defaults", "BAMCP++")
    has(f"62.0 on the same MDPs; paired {_signed(small[0])}, SE {small[1]:.1f}: {claims.verdict(*small[:2])})")
    mf = claims.table1_pair("table1-paper", "Rand-25", "MCCH", "First-N")
    has(f"paired over the 25 MDPs {_signed(mf[0])}, SE {mf[1]:.1f}: {claims.verdict(*mf[:2])})")
    m, se, n, _ = claims.against_paper("table1", "Early5-50")
    has(f"our BAMCP++ ({m:.1f}, SE {se:.1f} over {n} runs, on the scaled Early Fork build)")
    has(f"and {m:.1f} is that coin flip ({_signed(m - 40.0)}, SE {se:.1f}: {claims.verdict(m - 40.0, se)})")

    # Figures 3 and 5 at the paper's budget: what reproduces, and under which condition
    gaps = claims.fig3_gaps()

    def gap(T, other):
        d, s = gaps[T][other]
        return f"{_signed(d)}, SE {s:.1f}"

    has(f"at T = 20 BAMCP++ earns what random earns ({gap(20, 'random')}: within noise)")
    has("BAMCP++ minus the Bayes policy is " + ", ".join(
        f"{_signed(gaps[T]['Bayes-optimal'][0])} (SE {gaps[T]['Bayes-optimal'][1]:.1f})" for T in (25, 30))
        + f" and {_signed(gaps[35]['Bayes-optimal'][0])} (SE {gaps[35]['Bayes-optimal'][1]:.1f}) at T = 25, 30 and 35")
    has(f"within noise of random ({gap(15, 'random')}; {gap(20, 'random')}) and "
        f"{-gaps[15]['optimal-3q'][0]:.1f} (SE {gaps[15]['optimal-3q'][1]:.1f}) and "
        f"{-gaps[20]['optimal-3q'][0]:.1f} (SE {gaps[20]['optimal-3q'][1]:.1f}) below optimal-minus-three-queries")
    has(f"at T = 35 it is {-gaps[35]['optimal-3q'][0]:.1f} (SE {gaps[35]['optimal-3q'][1]:.1f}) below that line")
    for T in (15, 20):
        assert claims.verdict(*gaps[T]["random"]) == "within noise"
    u20 = claims.planner_study("rootq", "paper-u20", "rootq:T=15,sims=200000,runs=20")
    u3 = claims.planner_study("rootq", "paper", "rootq:T=15,sims=200000,runs=20")
    has(f"Q(query) - Q(no query) = {u20['gap']:+.3f} (SE {u20['gap_se']:.3f}) and a first-step query in "
        f"{round(u20['query_first'] * 20)} of 20 runs at `u=20`, {u3['gap']:+.3f} (SE {u3['gap_se']:.3f}) and a "
        f"first-step query in {round(u3['query_first'] * 20)} of 20 at `u=3`")
    assert u20["gap"] < 0 < u3["gap"]

    # BAMCP++'s cost per transition: the Speed page's first table (the bold column), not older runs
    speed = (ROOT / "docs" / "speed.md").read_text()
    first = speed[speed.index("| task | BAMCP after / before"):].split("\n\n")[0]
    medians = [float(x) for x in re.findall(r"\*\*([0-9.]+)\*\* \[", first)]
    ranges = [float(x) for x in re.findall(r"\*\*[0-9.]+\*\* \[([0-9.]+), ([0-9.]+)\]", first) for x in x]
    assert len(medians) == 4
    has(f"it costs {min(medians):.2f}-{max(medians):.2f} times (medians over 8 paired rounds, whose ranges span "
        f"{min(ranges):.2f}-{max(ranges):.2f}")
    assert "1.06-1.19" not in text and "0.90-1.02" not in text


def test_the_defaults_late_fork_lead_is_stated_with_its_se():
    """docs/paper.md: `bamcp++`'s defaults on the Late Fork rows at the paper's budget, against the
    paper's mean and paired with `bamcp++-paper` on the same seeds (scripts/claims.py)."""
    import claims

    rows = ("Late4-30", "Late5-30", "Late4-50", "Late5-50")
    vs_paper = [claims.against_paper("table1-paper", g, "BAMCP++ defaults") for g in rows]
    pairs = [claims.table1_pair("table1-paper", g, "BAMCP++ defaults", "BAMCP++") for g in rows]
    a = [f"{m - p:+.1f} (SE {se:.1f})" for m, se, _, p in vs_paper]
    b = [f"{d:+.1f} (SE {se:.1f})" for d, se, _ in pairs]
    assert {n for *_, n, _ in vs_paper} == {n for *_, n in pairs} == {5}
    within = [g for g, (d, se, _) in zip(rows, pairs) if claims.verdict(d, se) == "within noise"]
    outside = [claims.verdict(d, se) for g, (d, se, _) in zip(rows, pairs) if g not in within]
    claim = (f"minus the paper's mean that is {a[0]}, {a[1]}, {a[2]} and {a[3]} (our SE only), and paired with "
             f"`bamcp++-paper` on the same 5 seeds {b[0]}, {b[1]}, {b[2]} and {b[3]}: within noise on "
             f"{' and '.join(within)}, {' and '.join(v.split()[0] for v in outside)} SE on "
             f"{' and '.join(g for g in rows if g not in within)}.")
    assert claim in _docs_text(), claim


def test_the_experiments_page_states_the_tune_grid_and_runs_the_specs_plan():
    """Issue 21, item 6's stale lines: docs/experiments.md gives MCCH's mu grid and Table 1's runs
    per Fork row as the shipped specs have them (no longer "the scale of steps, grid 10..400")."""
    import tomllib

    specs = ROOT / "arlkit" / "experiments" / "specs"
    tune = tomllib.loads((specs / "tune.toml").read_text())
    table1 = tomllib.loads((specs / "table1.toml").read_text())
    paper, small = tune["vars"]["mu_grid"], tune["budgets"]["small"]["mu_grid"]
    text = " ".join((ROOT / "docs" / "experiments.md").read_text().split())
    claim = (f"the `tune` grid spans {min(paper):g}..{max(paper):g} at the paper budget "
             f"({min(small):g}..{max(small):g} small)")
    assert claim in text, claim
    assert f"the spec plans {table1['vars']['fork_runs']} at the paper budget (`fork_runs`)" in text
    assert "scale of steps" not in text and "10..400" not in text


def test_the_defaults_bandit_claim_on_fresh_draws():
    """Issue 21, item 6: the defaults' bandit claim is also stated on a draw set that chose
    nothing (seed 3), as 95 % lower bounds, from the planner study's records."""
    import claims

    fresh = claims.fresh_bandit()
    assert sorted(fresh) == [5, 10, 15]
    r = [f"{ratio:.1f}" for ratio, _, _ in fresh.values()]
    se = [f"{s:.1f}" for _, s, _ in fresh.values()]
    low = [f"{x:.1f}" for _, _, x in fresh.values()]
    claim = (f"they reach {r[0]}, {r[1]} and {r[2]} % (SE {se[0]}, {se[1]} and {se[2]}), 95 % lower bounds "
             f"{low[0]}, {low[1]} and {low[2]} %: consistent with 97 % and with 100 %")
    assert claim in _docs_text(), claim
    assert all(x < 97 for _, _, x in fresh.values()) and all(ratio + 1.96 * s > 100 for ratio, s, _ in fresh.values())


def test_the_small_budget_defaults_lead_is_stated_with_its_se():
    """docs/paper.md's small-budget account: `bamcp++`'s defaults minus `bamcp++-paper`, paired on
    the same seeds, for Rand-25 and the Late rows (docs/results/table1, scripts/claims.py)."""
    import claims

    rows = ("Rand-25", "Late4-30", "Late5-30", "Late4-50", "Late5-50")
    d = {g: claims.table1_pair("table1", g, "BAMCP++ defaults", "BAMCP++") for g in rows}
    cell = {g: f"{x:+.1f} (SE {se:.1f})" for g, (x, se, _) in d.items()}
    assert [claims.verdict(*d[g][:2]) == "within noise" for g in rows] == [True, True, False, False, False]
    claim = (f"it is {cell['Rand-25']} on Rand-25 and {cell['Late4-30']} on Late4-30, within noise, and "
             f"{cell['Late5-30']}, {cell['Late4-50']} and {cell['Late5-50']} on Late5-30, Late4-50 and Late5-50")
    assert claim in _docs_text(), claim


def test_the_taxi_comparison_with_random_is_paired():
    """docs/beyond-bernoulli.md: on Taxi, BAMCP++ with the sparse prior minus random, and the
    other agents' (within noise), paired over the gym records' seeds (scripts/claims.py)."""
    import claims

    sparse = claims.gym_pair("Taxi", "BAMCP++, sparse prior")
    others = [claims.gym_pair("Taxi", a) for a in ("BAMCP++", "First-N", "MCCH")]
    assert claims.verdict(*sparse[:2]) != "within noise"
    assert all(claims.verdict(d, se) == "within noise" for d, se, _ in others)
    ses = [se for _, se, _ in others]
    claim = (f"paired over the 5 seeds {sparse[0]:+.0f}, SE {sparse[1]:.0f}); the other three are within noise of "
             f"random there ({others[0][0]:.0f}, {others[1][0]:.0f} and {others[2][0]:.0f}, SE "
             f"{min(ses):.0f}-{max(ses):.0f}")
    assert claim in _docs_text(), claim


def test_the_small_figure5_gaps_are_paired_and_say_which_u():
    """docs/paper.md's small-budget Figure 5: the root gaps paired within each run, from
    docs/results/fig5, and the condition (`u=20`) under which it reproduces."""
    import claims

    gaps = claims.fig5_gaps("fig5")
    pp, bp = gaps["BAMCP++"], gaps["BAMCP"]
    assert pp[0] < 0 and bp[0] < 0 and pp[2] == bp[2] == 10
    u3 = claims.planner_study("rootq", "paper", "rootq:T=15,sims=200000,runs=20")
    claim = (f"Q(query) - Q(no query) = {pp[0]:+.3f}, SE {pp[1]:.3f}) and more clearly for BAMCP (6.129 against "
             f"5.857; {bp[0]:+.3f}, SE {bp[1]:.3f}). Both run with the bandit tuning's `u=20`; with Table 1's `u=3` "
             f"BAMCP++ rates the query higher ({u3['gap']:+.3f}, SE {u3['gap_se']:.3f}")
    assert claim in _docs_text(), claim


def test_the_small_figure3_gaps_are_what_the_records_give():
    """docs/paper.md's small-budget Figure 3 account: BAMCP++ minus optimal-minus-three-queries
    and minus random, from docs/results/fig3 (scripts/claims.py), and the T = 40 comparison with
    the Bayes-optimal agent at both budgets."""
    import claims

    small, paper = claims.fig3_gaps("fig3"), claims.fig3_gaps("fig3-paper")
    line = [small[T]["optimal-3q"] for T in (20, 25, 30, 40)]
    cells = [f"{d:+.1f} (SE {se:.1f})" for d, se in line]
    text = _docs_text()
    claim = (f"BAMCP++ minus that line is {cells[0]}, {cells[1]}, {cells[2]} and {cells[3]} "
             f"at T = 20, 25, 30 and 40")
    assert claim in text, claim
    r20 = small[20]["random"]
    assert f"at T = 20 it is {r20[0]:.1f} (SE {r20[1]:.1f}) above random" in text
    b_small, b_paper = small[40]["Bayes-optimal"], paper[40]["Bayes-optimal"]
    assert claims.verdict(*b_small) == "within noise" != claims.verdict(*b_paper)
    assert (f"(by {b_small[0]:.1f}, SE {b_small[1]:.1f}: within noise here; {b_paper[0]:.1f}, SE {b_paper[1]:.1f} "
            f"at the paper's budget, above)") in text
    assert f"earns more than the Bayes-optimal agent ({b_paper[0]:+.1f}, SE {b_paper[1]:.1f})" in text
    cells = [f"{paper[T]['optimal-3q'][0]:+.1f} (SE {paper[T]['optimal-3q'][1]:.1f})" for T in (25, 30, 35, 40)]
    claim = (f"at the paper's budget BAMCP++ minus that line is {cells[0]}, {cells[1]}, {cells[2]} and {cells[3]} "
             f"at T = 25, 30, 35 and 40")
    assert claim in text, claim
