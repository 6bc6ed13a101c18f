"""Experiments: files, plans and seeds, the resumable runner, executors, reports, the CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from arlkit.cli import main
from arlkit.errors import ArlkitError, ConfigError, SpecError
from arlkit.experiments import (ResultStore, execute_cells, load_experiment, plan, plan_size, reproduce, run_seed,
                                shipped_experiments, write_report)
from arlkit.experiments.spec import experiment_from_dict
from arlkit.registry import get_registry

PAPER_EXPERIMENTS = {"fig3", "fig4", "fig5", "fig7", "fig8", "fig9", "fig10", "table1", "tune", "tune-bandit"}

# A small experiment on the agents that need no planner; 2 groups x 3 agents x 3 runs.
TOY = """
name = "toy"
title = "toy"
report = ["table", "curve", "query-prob", "scatter"]
record = ["queried"]
x = "episodes"
cost = 0.5

[vars]
runs = 3
horizons = [3, 6]

[budgets.smoke]
runs = 2

[[groups]]
name = "bandit"
env = "bandit:p=0.2;0.8"
grid = { episodes = "{horizons}" }
runs = "{runs}"
paper = { optimal = "4.8[0.1]" }

[[groups]]
name = "fork"
env = "late-fork:n={n}"
grid = { n = [1, 2] }
episodes = 4
runs = "{runs}"

[[agents]]
name = "random"
spec = "random:query_prob={q}"
grid = { q = [0.0, 0.5] }

[[agents]]
name = "optimal"
spec = "optimal"

[[agents]]
name = "opt-1q"
spec = "optimal-minus-queries:k=1"

[[references]]
label = "0.8T"
slope = 0.8
"""


def has_agent(name):
    return name in get_registry().components("agent")


needs_planner = pytest.mark.skipif(not has_agent("bamcp++"), reason="the bamcp++ planner is not registered")


@pytest.fixture
def toy(tmp_path):
    p = tmp_path / "toy.toml"
    p.write_text(TOY)
    return p


def _records(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def _without_wall(recs):
    return {r["key"]: {k: v for k, v in r.items() if k != "wall_s"} for r in recs}


# --- files, plans, seeds --------------------------------------------------------------------
def test_every_paper_experiment_is_shipped_and_plans_at_every_budget():
    shipped = shipped_experiments()
    assert PAPER_EXPERIMENTS <= set(shipped)
    try:
        import gymnasium  # noqa: F401
        have_gym = True
    except ImportError:
        have_gym = False
    for name, path in shipped.items():
        exp = load_experiment(path)
        if name == "gym" and not have_gym:  # without the extra it cannot plan, and says how to get it
            with pytest.raises(ConfigError, match=r"needs Gymnasium, the optional extra: pip install 'arlkit\[gym\]'"):
                plan(exp, "smoke")
            continue
        sizes = {}
        for budget in ("smoke", "small", "paper"):
            cells = plan(exp, budget)
            keys = [c.key for c in cells]
            assert len(keys) == len(set(keys)), name
            assert plan_size(exp, budget) == len(cells), name  # the estimate made before expanding is exact
            sizes[budget] = len(cells)
        assert sizes["smoke"] <= sizes["small"] <= sizes["paper"], (name, sizes)


def test_table1_has_every_row_with_the_papers_numbers():
    exp = load_experiment("table1")
    rows = {g.name: g.paper for g in exp.groups}
    assert list(rows) == ["Rand-25", "Late4-30", "Late5-30", "Late4-50", "Late5-50",
                          "Early4-30", "Early5-30", "Early4-50", "Early5-50"]
    assert rows["Rand-25"] == {"BAMCP++": "60.2[8.8]", "MCCH": "48.5[17]", "First-N": "55.7[16]"}
    assert rows["Early5-50"]["First-N"] == "42.9[5.5]"
    cells = plan(exp, "paper")
    rand = {c.env_spec for c in cells if c.group == "Rand-25"}
    assert rand == {f"random-mdp:seed={k}" for k in range(25)}
    late = [c for c in cells if c.group == "Late4-50"]
    assert {c.episodes for c in late} == {50} and all(c.cost == 0.5 for c in cells)


def test_seeds_depend_on_experiment_group_point_and_run_but_not_agent(toy):
    cells = plan(load_experiment(toy), "paper")
    by = {}
    for c in cells:
        by.setdefault((c.group, json.dumps(c.group_point), c.rep), set()).add(c.seed)
    assert all(len(s) == 1 for s in by.values())  # every agent meets the same draws
    assert len({next(iter(s)) for s in by.values()}) == len(by)  # distinct across runs
    assert run_seed("toy", 0, "bandit", {"episodes": 3}, 0) == run_seed("toy", 0, "bandit", {"episodes": 3}, 0)
    assert run_seed("toy", 0, "bandit", {"episodes": 3}, 0) != run_seed("toy", 1, "bandit", {"episodes": 3}, 0)
    # A smaller budget's runs are a prefix of the larger one's: same keys, same seeds.
    small = {c.key: c.seed for c in plan(load_experiment(toy), "smoke")}
    full = {c.key: c.seed for c in cells}
    assert small and all(full[k] == s for k, s in small.items())


@pytest.mark.parametrize("change, needle", [
    ({"bogus": 1}, "unknown key 'bogus'"),
    ({"budgets": {"smoke": {"nope": 1}}}, "'nope' is not a variable"),
    ({"report": ["pie"]}, "report 'pie'"),
    ({"agents": [{"name": "a", "spec": "random:query_prob={missing}"}]}, "unknown variable {missing}"),
    ({"agents": [{"name": "a", "spec": "random", "bad": 1}]}, "unknown key 'bad'"),
])
def test_bad_experiment_files_fail_with_a_message_naming_the_problem(change, needle):
    base = {"name": "x", "groups": [{"name": "g", "env": "bandit"}], "agents": [{"name": "a", "spec": "random"}]}
    base.update(change)
    with pytest.raises(ConfigError, match=None) as err:
        plan(experiment_from_dict(base, "x.toml"), "smoke" if "budgets" in change else "paper")
    assert needle in str(err.value)


def test_unknown_budget_and_unregistered_agent_are_clear_errors(toy):
    exp = load_experiment(toy)
    with pytest.raises(ConfigError, match="no budget 'huge'; budgets: paper, smoke"):
        plan(exp, "huge")
    bad = experiment_from_dict({"name": "x", "groups": [{"name": "g", "env": "bandit"}],
                                "agents": [{"name": "Planner", "spec": "no-such-planner:sims=5"}]})
    with pytest.raises(SpecError, match="names agent 'no-such-planner', which is not registered"):
        plan(bad, "paper")


def test_cli_bad_input_exits_2_with_one_line(toy, tmp_path, capsys):
    assert main(["reproduce", str(toy), "--budget", "huge", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "budget 'huge'" in err
    assert main(["reproduce", "no-such-experiment"]) == 2
    assert "unknown experiment 'no-such-experiment'" in capsys.readouterr().err
    assert main(["reproduce", str(toy), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert main(["reproduce", str(toy), "--set", "oops"]) == 2
    capsys.readouterr()


# --- the runner -----------------------------------------------------------------------------
def test_reproduce_writes_jsonl_markdown_png_and_rerun(toy, tmp_path):
    out = tmp_path / "toy"
    s = reproduce(toy, budget="smoke", out=out, progress=False)
    assert s["ran"] == s["runs"] == 2 * 2 * (2 + 1 + 1) * 2
    recs = _records(out / "runs.jsonl")
    assert len(recs) == s["runs"] and len({r["key"] for r in recs}) == len(recs)
    r = next(r for r in recs if r["agent"] == "opt-1q" and r["group"] == "bandit")
    assert r["queries"] == 1 and len(r["queried"]) == r["horizon"] == r["episodes"]
    md = (out / "report.md").read_text()
    assert "| bandit |" in md and "4.8[0.1]" in md and "optimal (paper)" in md
    assert "probability of querying" in md and "0.8T" in md
    for kind in ("table", "curve", "query-prob", "scatter"):
        assert (out / f"toy-{kind}.png").stat().st_size > 1000
    assert (out / "toy.rrd").stat().st_size > 100
    meta = json.loads((out / "experiment.json").read_text())
    assert meta["budget"] == "smoke" and meta["vars"]["runs"] == 2


def test_resume_skips_finished_runs_and_never_duplicates_a_key(toy, tmp_path):
    out = tmp_path / "r"
    cells = plan(load_experiment(toy), "smoke")
    store = ResultStore(out / "runs.jsonl").open()
    seen = []

    def stop_after_five(rec):
        store.append(rec)
        seen.append(rec["key"])
        if len(seen) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        execute_cells(cells, on_result=stop_after_five)
    store.close()
    first = (out / "runs.jsonl").read_text()
    assert len(first.splitlines()) == 5
    # A crash mid-write leaves a cut-off line: it is dropped, not glued to the next record.
    with open(out / "runs.jsonl", "a") as fh:
        fh.write('{"key": "bandit|random|epis')
    s = reproduce(toy, budget="smoke", out=out, progress=False, report=False)
    assert s["skipped"] == 5 and s["ran"] == len(cells) - 5
    text = (out / "runs.jsonl").read_text()
    assert text.startswith(first)  # finished runs untouched
    keys = [r["key"] for r in _records(out / "runs.jsonl")]
    assert len(keys) == len(set(keys)) == len(cells)
    s = reproduce(toy, budget="smoke", out=out, progress=False, report=False)
    assert s["ran"] == 0 and (out / "runs.jsonl").read_text() == text


def test_a_changed_experiment_does_not_silently_reuse_old_runs(toy, tmp_path):
    out = tmp_path / "m"
    reproduce(toy, budget="smoke", out=out, progress=False, report=False, agents=["optimal"])
    changed = tmp_path / "changed.toml"
    changed.write_text(TOY.replace("episodes = 4", "episodes = 5"))
    with pytest.raises(ConfigError, match="was recorded with episodes=4 but the experiment now gives episodes=5"):
        reproduce(changed, budget="smoke", out=out, progress=False, report=False, agents=["optimal"])
    s = reproduce(changed, budget="smoke", out=out, progress=False, report=False, agents=["optimal"], fresh=True)
    assert s["skipped"] == 0 and list(out.glob("runs.*.jsonl.old"))


def test_store_refuses_a_second_writer(tmp_path):
    with ResultStore(tmp_path / "runs.jsonl"):
        with pytest.raises(ArlkitError, match="being written by another process"):
            ResultStore(tmp_path / "runs.jsonl").open()


def test_results_do_not_depend_on_the_number_of_workers(toy, tmp_path):
    a = reproduce(toy, budget="smoke", out=tmp_path / "w1", progress=False, report=False, workers=1)
    b = reproduce(toy, budget="smoke", out=tmp_path / "w2", progress=False, report=False, workers=2)
    assert a["ran"] == b["ran"] > 0
    assert _without_wall(_records(tmp_path / "w1" / "runs.jsonl")) == \
        _without_wall(_records(tmp_path / "w2" / "runs.jsonl"))


def test_ray_executor_gives_the_same_results(toy, tmp_path, monkeypatch):
    pytest.importorskip("ray")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    reproduce(toy, budget="smoke", out=tmp_path / "local", progress=False, report=False)
    reproduce(toy, budget="smoke", out=tmp_path / "ray", progress=False, report=False, executor="ray", workers=2)
    assert _without_wall(_records(tmp_path / "local" / "runs.jsonl")) == \
        _without_wall(_records(tmp_path / "ray" / "runs.jsonl"))


def test_ctrl_c_keeps_finished_runs_and_a_rerun_completes(tmp_path):
    # Many runs of a few hundred milliseconds each, interrupted like Ctrl-C in a terminal.
    agent = "bamcp:sims=3000" if has_agent("bamcp") else "optimal"
    exp = tmp_path / "slow.toml"
    exp.write_text(f"""
name = "slow"
[[groups]]
name = "bandit"
env = "bandit:p=0.2;0.8"
episodes = 20
runs = 40
[[agents]]
name = "a"
spec = "{agent}"
""")
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from arlkit.cli import main; sys.exit(main())", "reproduce", str(exp),
           "--out", str(out), "--workers", "2", "--quiet", "--no-report"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    jsonl = out / "runs.jsonl"
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None:
        if jsonl.exists() and len(jsonl.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    if proc.poll() is not None:
        _, err = proc.communicate()
        assert proc.returncode == 0, err
        pytest.skip("the runs finished before they could be interrupted")
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    done = len(_records(jsonl))
    assert done >= 2
    s = reproduce(exp, out=out, budget="paper", progress=False, report=False)
    assert s["skipped"] == done and s["ran"] == 40 - done
    keys = [r["key"] for r in _records(jsonl)]
    assert len(keys) == len(set(keys)) == 40


# --- reports --------------------------------------------------------------------------------
def test_report_command_rebuilds_the_report(toy, tmp_path, capsys):
    out = tmp_path / "t"
    reproduce(toy, budget="smoke", out=out, progress=False, report=False)
    (out / "report.md").unlink(missing_ok=True)
    assert main(["report", str(out / "runs.jsonl"), "--no-rerun"]) == 0
    printed = capsys.readouterr().out
    assert "report.md" in printed and "toy-table.png" in printed
    md = (out / "report.md").read_text()
    # mean[SD] as in Table 1: optimal on bandit averages over both horizons' runs.
    assert "| fork |" in md and "[" in md
    assert main(["report", str(tmp_path / "nothing-here")]) == 2
    capsys.readouterr()


def test_write_report_without_experiment_json_falls_back_to_a_table(toy, tmp_path):
    out = tmp_path / "t"
    reproduce(toy, budget="smoke", out=out, progress=False, report=False)
    (out / "experiment.json").unlink()
    rep = write_report(out, plots=False, rerun=False)
    assert "| bandit |" in Path(rep["markdown"]).read_text()


# --- the shipped experiments at the smoke budget --------------------------------------------
@needs_planner
@pytest.mark.parametrize("name", ["fig3", "table1"])
def test_reproduce_smoke_via_the_cli(name, tmp_path, capsys):
    out = tmp_path / name
    started = time.perf_counter()
    assert main(["reproduce", name, "--budget", "smoke", "--out", str(out), "--quiet"]) == 0
    assert time.perf_counter() - started < 60
    printed = capsys.readouterr().out
    assert "runs (0 already done" in printed
    assert _records(out / "runs.jsonl")
    assert (out / "report.md").is_file() and list(out.glob("*.png")) and list(out.glob("*.rrd"))
    if name == "table1":
        md = (out / "report.md").read_text()
        assert "| Rand-25 |" in md and "60.2[8.8]" in md and "| Early5-50 |" in md


@needs_planner
def test_fig5_records_root_q_against_simulations(tmp_path):
    out = tmp_path / "fig5"
    reproduce("fig5", budget="smoke", out=out, progress=False, rerun=False, agents=["BAMCP++"])
    recs = _records(out / "runs.jsonl")
    assert recs and all(r["mode"] == "first-decision" for r in recs)
    sims = [e["sims"] for e in recs[0]["trace"]]
    assert sims == sorted(sims) and sims[-1] == 200 and len(sims) == 4  # chunks of 50
    assert len(recs[0]["trace"][-1]["root_q"]) == 2
    assert "| 200 |" in (out / "report.md").read_text()


@pytest.mark.skipif(not (has_agent("first-n") and has_agent("mcch")), reason="model-free agents not registered")
def test_tune_writes_tuned_json_and_table1_reads_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # default output layout: results/<experiment>/<budget>
    s = reproduce("tune", budget="smoke", agents=["First-N", "MCCH"], progress=False, rerun=False, plots=False)
    tuned = json.loads(Path(s["report"]["tuned"]).read_text())
    assert Path(s["report"]["tuned"]) == Path("results/tune/smoke/tuned.json")
    n = tuned["params"]["First-N.n"]
    assert n in (1, 3) and set(tuned["per_group"]) == {g.name for g in load_experiment("table1").groups[1:]}
    s = reproduce("table1", budget="smoke", agents=["First-N", "MCCH"], groups=["Rand-25", "Late4-30"],
                  progress=False, report=False)
    assert "results/tune/smoke/tuned.json" in s["tuned_source"]
    recs = _records("results/table1/smoke/runs.jsonl")
    assert {r["agent_spec"] for r in recs if r["agent"] == "First-N"} == {f"first-n:n={n},epsilon=0.1"}
    late_mu = tuned["per_group"]["Late4-30"]["MCCH.mu"]
    assert {r["agent_spec"] for r in recs if r["agent"] == "MCCH" and r["group"] == "Late4-30"} == \
        {f"mcch:mu={late_mu!r},epsilon=0.1"}
    # A custom --out (not beside results/tune) still finds the file where tune wrote it.
    s = reproduce("table1", budget="smoke", agents=["First-N"], groups=["Rand-25"], out=tmp_path / "elsewhere" / "t1",
                  progress=False, report=False)
    assert "results/tune/smoke/tuned.json" in s["tuned_source"]
    assert {r["agent_spec"] for r in _records(tmp_path / "elsewhere" / "t1" / "runs.jsonl")} == \
        {f"first-n:n={n},epsilon=0.1"}


# --- hardening (issue 14) and provenance (issue 13) -----------------------------------------
def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_report_mean_sd_and_bold_best_match_hand_computed_values(tmp_path):
    """Table cells against numbers worked out by hand: A on g1 has returns 1, 2, 3, 4 (mean
    2.5, sample SD sqrt(5/3) = 1.29 -> "2.5[1.3]"), B has 10 and 30 (mean 20, SD sqrt(200) =
    14.1 -> "20.0[14]", the best, in bold); on g2 A has one run of 5 (no SD: "5.0[-]") and B
    has 4 and 6 (mean 5, SD sqrt(2) = 1.41 -> "5.0[1.4]"): a tie, so both are bold."""
    exp = experiment_from_dict({"name": "hand", "groups": [{"name": "g1", "env": "bandit",
                                                           "paper": {"A": "2.0[0.5]"}},
                                                          {"name": "g2", "env": "bandit"}],
                                "agents": [{"name": "A", "spec": "random"}, {"name": "B", "spec": "optimal"}]})
    (tmp_path / "experiment.json").write_text(json.dumps({"experiment": exp.to_dict()}))
    returns = {("g1", "A"): [1, 2, 3, 4], ("g1", "B"): [10, 30], ("g2", "A"): [5], ("g2", "B"): [6, 4]}
    lines = []
    for (g, a), values in returns.items():
        for rep, v in enumerate(values):
            lines.append(json.dumps({"key": f"{g}|{a}||{rep}", "group": g, "agent": a, "point": {}, "group_point": {},
                                     "rep": rep, "return": float(v), "queries": 0}))
    (tmp_path / "runs.jsonl").write_text("\n".join(reversed(lines)) + "\n")  # order must not matter
    write_report(tmp_path, plots=False, rerun=False)
    md = (tmp_path / "report.md").read_text().splitlines()
    # the paper reports A (on g1), not B: only A gets a paper column
    assert "| task | A (ours) | A (paper) | B |" in md
    assert "| g1 | 2.5[1.3] (n=4) | 2.0[0.5] | **20.0[14]** (n=2) |" in md
    assert "| g2 | **5.0[-]** (n=1) |  | **5.0[1.4]** (n=2) |" in md
    cells = json.loads((tmp_path / "report.json").read_text())["table"]["cells"]
    assert cells["g1|A"]["sd"] == pytest.approx((5 / 3) ** 0.5) and cells["g1|B"]["se"] == pytest.approx(10.0)
    assert cells["g2|A"]["sd"] is None  # NaN is written as null: report.json is standard JSON



def test_a_report_does_not_depend_on_the_order_runs_finished_in(toy, tmp_path):
    """Workers finish runs in any order; the report (columns per hyperparameter setting,
    panels per grid point, means) must not follow it."""
    out = tmp_path / "a"
    reproduce(toy, budget="smoke", out=out, progress=False, plots=False, rerun=False)
    lines = (out / "runs.jsonl").read_text().splitlines()
    for i, order in enumerate((lines[::-1], lines[1::2] + lines[::2])):
        other = tmp_path / f"b{i}"
        other.mkdir()
        (other / "experiment.json").write_text((out / "experiment.json").read_text())
        (other / "runs.jsonl").write_text("\n".join(order) + "\n")
        write_report(other, plots=False, rerun=False)
        for name in ("report.md", "report.json"):
            assert (other / name).read_text() == (out / name).read_text(), (i, name)


def test_experiment_json_records_provenance_and_a_code_change_stops_resume(toy, tmp_path, monkeypatch, capsys):
    import numba
    import numpy
    from importlib import metadata

    import arlkit.experiments as ex

    out = tmp_path / "p"
    reproduce(toy, budget="smoke", out=out, progress=False, report=False, agents=["optimal"])
    prov = json.loads((out / "experiment.json").read_text())["provenance"]
    assert prov["arlkit"] == metadata.version("arlkit") and prov["numpy"] == numpy.__version__
    assert prov["numba"] == numba.__version__ and prov["python"] == sys.version.split()[0]
    assert prov["plugins"]["arlkit"]["version"] == metadata.version("arlkit")
    assert {"environments", "search", "viewer"} <= set(prov["plugins"]["arlkit"]["entry_points"])
    if prov["git"] is not None:  # a git checkout: the commit and whether the tree was dirty
        assert len(prov["git"]["commit"]) == 40 and isinstance(prov["git"]["dirty"], bool)
    # The same code resumes; another arlkit version is refused, unless explicitly allowed.
    assert reproduce(toy, budget="smoke", out=out, progress=False, report=False, agents=["optimal"])["ran"] == 0
    changed = {**prov, "arlkit": "99.0"}
    monkeypatch.setattr(ex, "current_provenance", lambda: changed)
    with pytest.raises(ConfigError, match=r"came from other code \(arlkit .* then, 99.0 now\).*--allow-code-change"):
        reproduce(toy, budget="smoke", out=out, progress=False, report=False)
    assert main(["reproduce", str(toy), "--budget", "smoke", "--out", str(out), "--quiet", "--no-report"]) == 2
    assert "--allow-code-change" in _one_line(capsys)
    s = reproduce(toy, budget="smoke", out=out, progress=False, report=False, allow_code_change=True)
    assert s["ran"] > 0
    meta = json.loads((out / "experiment.json").read_text())
    assert meta["provenance"]["arlkit"] == "99.0" and meta["earlier_provenance"] == [prov]
    monkeypatch.setattr(ex, "current_provenance", lambda: {**changed, "plugins": {}})  # a plugin went away
    with pytest.raises(ConfigError, match="plugin arlkit 0.1.0 then, absent now"):
        reproduce(toy, budget="smoke", out=out, progress=False, report=False)
    assert reproduce(toy, budget="smoke", out=out, progress=False, report=False, fresh=True)["skipped"] == 0


def test_set_of_an_unknown_variable_names_the_known_ones(capsys):
    assert main(["reproduce", "fig3", "--budget", "smoke", "--set", "nosuchvar=1", "--dry-run"]) == 2
    err = _one_line(capsys)
    assert "no variable 'nosuchvar'; variables: BAMCP++.k, BAMCP++.u, BAMCP.u, horizons, runs, sims" in err


@pytest.mark.parametrize("args, grid", [(["--set", "runs=1000000000"], None), ([], "range(1000000000)"),
                                        (["--set", "runs=100000", "--set", "horizons=[2, 5, 10]"], None)])
def test_a_huge_plan_is_refused_before_anything_is_allocated(args, grid, tmp_path, capsys):
    import tracemalloc

    exp = "fig3"
    if grid:
        exp = tmp_path / "huge.toml"
        exp.write_text(TOY.replace('grid = { n = [1, 2] }', f'grid = {{ n = "{grid}" }}'))
    tracemalloc.start()
    started = time.perf_counter()
    try:
        assert main(["reproduce", str(exp), "--budget", "smoke", "--dry-run", *args]) == 2
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    err = _one_line(capsys)
    assert "the plan has" in err and "more than the limit of 100,000" in err and ",000" in err
    assert time.perf_counter() - started < 10 and peak < 50e6


@pytest.mark.parametrize("name, text, needle", [
    ("binary", b"\x00\x01\x02name", "is a binary file"),
    ("latin-1", "name = 'caf\xe9'".encode("latin-1"), "not UTF-8"),
    ("malformed", b"name = \n[[groups]", "not valid TOML"),
    ("report=5", TOY.replace('report = ["table", "curve", "query-prob", "scatter"]', "report = 5").encode(), None),
    ("[[vars]]", TOY.replace("[vars]", "[[vars]]").encode(), "vars must be a table"),
    ("self-reference", TOY.replace("runs = 3", 'runs = "{runs}"').encode(), "refers to itself (runs -> runs)"),
    ("cycle", TOY.replace("runs = 3", 'runs = "{horizons}"').replace("horizons = [3, 6]", 'horizons = "{runs}"')
     .encode(), "refers to itself"),
    ("deep", b"a = " + b"[" * 2000 + b"]" * 2000, "nested too deeply"),
    ("5000 digits", b"seed = " + b"9" * 5000 + b"\n" + TOY.encode(), "more digits than any valid value"),
    ("huge int", b"seed = 99999999999999999999\n" + TOY.encode(), "does not fit in 64 bits"),
    ("nan", b"cost = nan\n" + TOY.replace("cost = 0.5", "").encode(), "is not a finite number"),
    ("runs list", TOY.replace('runs = "{runs}"', "runs = [1]", 1).encode(), "runs must be an integer"),
    ("groups table", b'name = "x"\n[groups]\nname = "g"\n', "needs at least one [[groups]]"),
    ("name with /", TOY.replace('name = "toy"', 'name = "../../x"').encode(), "name must be a non-empty string"),
])
def test_bad_experiment_files_give_one_line(name, text, needle, tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_bytes(text)
    assert main(["reproduce", str(p), "--out", str(tmp_path / "out"), "--dry-run"]) == 2
    err = _one_line(capsys)
    assert needle is None or needle in err
    if name == "report=5":
        assert "report must be a list of table, curve" in err and "got 5" in err


@pytest.mark.parametrize("content, needle", [
    (b"\x89PNG\x00\x00", "is a binary file"),
    (b"[1, 2]", "must hold"),
    (b'{"params": [1]}', "params must be a table"),
    (b'{"params": {}, "per_group": {"Late4-30": 3}}', "per_group must be a table"),
    (b'{"params": {"a": {"b": 1}}}', "params must be a table"),
    (b'{"params": {}, "params": {}}', "duplicate key 'params'"),
    (b'{"params": {"BAMCP++.u": NaN}}', "params.BAMCP++.u = nan is not a finite number"),
    (b'{"nonsense": 1}', "unknown key 'nonsense'"),
    (b'{"note": 5}', "note"),
    (b'{"params": ', "not valid JSON"),
])
def test_malformed_tuned_files_give_one_line(content, needle, tmp_path, capsys):
    p = tmp_path / "tuned.json"
    p.write_bytes(content)
    assert main(["reproduce", "table1", "--budget", "smoke", "--tuned", str(p), "--dry-run",
                 "--out", str(tmp_path / "o")]) == 2
    assert needle in _one_line(capsys)
    assert main(["reproduce", "table1", "--budget", "smoke", "--tuned", str(tmp_path), "--dry-run"]) == 2
    assert "is a directory" in _one_line(capsys)


def test_the_committed_tuned_file_with_its_note_is_read(tmp_path, capsys):
    # docs/results/table1-paper/tuned-used.json says in "note" where its values came from
    path = Path(__file__).resolve().parents[1] / "docs" / "results" / "table1-paper" / "tuned-used.json"
    assert "note" in json.loads(path.read_text())
    assert main(["reproduce", "table1", "--budget", "paper", "--tuned", str(path), "--dry-run",
                 "--out", str(tmp_path / "o")]) == 0
    assert "BAMCP++.u=3.0" in capsys.readouterr().out


def _results(tmp_path, toy) -> Path:
    out = tmp_path / "res"
    reproduce(toy, budget="smoke", out=out, progress=False, report=False, agents=["optimal"])
    return out


@pytest.mark.parametrize("damage, needle", [
    (lambda j: j.write_bytes(j.read_bytes() + b"[1, 2, 3]\n"), "is not a JSON object"),
    (lambda j: j.write_bytes(j.read_bytes() + b"\xff\xfe\x00garbage\n"), "not UTF-8"),
    (lambda j: j.write_bytes(j.read_bytes() + b'{"key": 5}\n'), "has no string 'key'"),
    (lambda j: j.write_bytes(b'{"key": "a", "return": Infinity}\n' + j.read_bytes()), "Infinity is not a finite"),
    (lambda j: j.write_bytes(b'{"key": "a", "x": ' + b"[" * 5000 + b"]" * 5000 + b"}\n"), "nested too deeply"),
])
def test_damaged_results_files_give_one_line_in_every_command(damage, needle, toy, tmp_path, capsys):
    out = _results(tmp_path, toy)
    damage(out / "runs.jsonl")
    for argv in (["reproduce", str(toy), "--budget", "smoke", "--out", str(out), "--quiet"],
                 ["reproduce", str(toy), "--budget", "smoke", "--out", str(out), "--dry-run"],
                 ["report", str(out)]):
        assert main(argv) == 2, argv
        assert needle in _one_line(capsys)


@pytest.mark.parametrize("record, needle", [
    ({"key": "k", "agent": "a"}, "missing key 'group'"),
    ({"key": "k", "group": "g", "agent": "a", "return": "high"}, "return must be a number"),
    ({"key": "k", "group": "g", "agent": "a", "point": [1]}, "point must be a table"),
    ({"key": "k", "group": "g", "agent": "a", "queried": [0, 7]}, "queried must be a list of 0/1"),
    ({"key": "k", "group": "g", "agent": "a", "trace": [{"sims": "x"}]}, "trace must be"),
    ({"key": "k", "group": "g", "agent": "a", "return": 10 ** 400}, "return must be a number"),
])
def test_report_on_incomplete_or_corrupt_records_gives_one_line(record, needle, tmp_path, capsys):
    (tmp_path / "runs.jsonl").write_text(json.dumps(record) + "\n")
    assert main(["report", str(tmp_path)]) == 2
    assert needle in _one_line(capsys)


@pytest.mark.parametrize("content, needle", [
    (b"\x00\x01", "is a binary file"), (b"[]", "must hold a JSON object"), (b"{", "not valid JSON"),
    (b'{"experiment": 5}', "must be a table"), (b'{"experiment": {"name": "x"}}', "needs at least one"),
    (b'{"experiment": {"name": "../../x", "groups": [{"name": "g", "env": "e"}], '
     b'"agents": [{"name": "a", "spec": "s"}]}}', "name must be a non-empty string without '|', '/'"),
    (b'{"budget": 3, "experiment": {}}', "budget must be a string"),
])
def test_report_on_a_corrupt_experiment_json_gives_one_line(content, needle, toy, tmp_path, capsys):
    out = _results(tmp_path, toy)
    (out / "experiment.json").write_bytes(content)
    assert main(["report", str(out)]) == 2
    assert needle in _one_line(capsys)
    assert not list(tmp_path.rglob("*.md"))


def test_report_files_stay_in_the_output_folder_whatever_the_name(tmp_path):
    """A name taken from the records (no experiment.json) cannot lead outside the folder."""
    res = tmp_path / "a" / "b" / "res"
    res.mkdir(parents=True)
    rec = {"key": "k", "experiment": "../../escape", "group": "g", "agent": "x", "return": 1.0}
    (res / "runs.jsonl").write_text(json.dumps(rec) + "\n")
    before = {p for p in tmp_path.rglob("*")}
    rep = write_report(res)
    after = {p for p in tmp_path.rglob("*")}
    assert all(p.parent == res for p in after - before), sorted(after - before)
    assert Path(rep["pngs"][0]).name == "_.._escape-table.png"


def test_out_that_is_a_file_gives_one_line(toy, tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    for argv in (["reproduce", str(toy), "--out", str(f)], ["reproduce", str(toy), "--out", str(f), "--dry-run"],
                 ["reproduce", str(toy), "--out", str(f / "sub")]):
        assert main(argv) == 2
        assert "is a file" in _one_line(capsys)
    (tmp_path / "d" / "runs.jsonl").mkdir(parents=True)
    for argv in (["reproduce", str(toy), "--out", str(tmp_path / "d"), "--quiet"], ["report", str(tmp_path / "d")]):
        assert main(argv) == 2
        assert "is a directory" in _one_line(capsys)


def test_non_finite_results_are_refused_naming_the_run(toy, tmp_path, monkeypatch, capsys):
    import arlkit.runner
    from arlkit.experiments.execute import execute_cell

    with ResultStore(tmp_path / "s" / "runs.jsonl") as store:
        with pytest.raises(ArlkitError, match=r"run 'k': return is not a finite number"):
            store.append({"key": "k", "return": float("inf")})
    assert (tmp_path / "s" / "runs.jsonl").read_bytes() == b""

    class Huge:
        total_return = earned = float("inf")
        queries, wall_s, extra = 0, 0.0, {}

    monkeypatch.setattr(arlkit.runner, "run", lambda *a, **k: Huge())
    cell = plan(load_experiment(toy), "smoke", agents=["optimal"])[0]
    with pytest.raises(ArlkitError, match=rf"run {cell.key!r}: its return is inf, not a finite number"):
        execute_cell(cell.to_dict())
    out = tmp_path / "r"
    assert main(["reproduce", str(toy), "--budget", "smoke", "--out", str(out), "--quiet", "--agents", "optimal"]) == 2
    assert "its return is inf, not a finite number" in _one_line(capsys)
    assert (out / "runs.jsonl").read_bytes() == b""


def test_fresh_takes_the_lock_first_and_never_overwrites_a_backup(toy, tmp_path):
    out = tmp_path / "f"
    reproduce(toy, budget="smoke", out=out, progress=False, report=False, agents=["optimal"])
    first = (out / "runs.jsonl").read_bytes()
    with ResultStore(out / "runs.jsonl"):  # another process is writing this folder
        with pytest.raises(ArlkitError, match="being written by another process"):
            reproduce(toy, budget="smoke", out=out, progress=False, report=False, fresh=True)
        assert (out / "runs.jsonl").read_bytes() == first and not list(out.glob("*.old"))
    # Two --fresh starts within one second keep both earlier files under distinct names.
    for _ in range(2):
        reproduce(toy, budget="smoke", out=out, progress=False, report=False, agents=["optimal"], fresh=True)
    backups = sorted(out.glob("runs.*.jsonl.old"))
    assert len(backups) == 2 and len(set(backups)) == 2
    assert all(_without_wall(_records(b)) == _without_wall(_records(out / "runs.jsonl")) for b in backups)
    assert first in [b.read_bytes() for b in backups]  # the original file, untouched
    assert len(list(out.glob("experiment.*.json.old"))) == 2


_BLOCK_VIEWER = """
import sys

class BlockViewer:  # as if the viewer plugin (arlkit_viewer) were not installed
    def find_spec(self, name, path=None, target=None):
        if name == "arlkit_viewer" or name.startswith("arlkit_viewer."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)

sys.meta_path.insert(0, BlockViewer())
from arlkit.cli import main
code = main(sys.argv[1:])
assert not [m for m in sys.modules if m.startswith("arlkit_viewer")]
sys.exit(code)
"""


def test_the_core_reports_without_the_viewer_plugin(toy, tmp_path):
    out = tmp_path / "nov"
    done = subprocess.run([sys.executable, "-c", _BLOCK_VIEWER, "reproduce", str(toy), "--budget", "smoke", "--out",
                           str(out), "--quiet", "--agents", "optimal"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "note: no recording: no report recorder is registered" in done.stdout
    assert (out / "report.md").is_file() and (out / "toy-table.png").is_file() and not list(out.glob("*.rrd"))
    # Nothing under arlkit/experiments imports the viewer.
    import ast

    root = Path(__file__).resolve().parents[1] / "arlkit" / "experiments"
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n.startswith("arlkit_viewer") for n in names), path


def test_the_viewer_records_the_reports_numbers(toy, tmp_path):
    pytest.importorskip("arlkit_viewer")
    import rerun as rr
    from arlkit_viewer.readback import read_recording

    def entity(*parts):
        return "/" + "/".join(rr.escape_entity_path_part(p) for p in parts)

    out = tmp_path / "rec"
    rep = reproduce(toy, budget="smoke", out=out, progress=False, plots=False)["report"]
    assert rep["rerun"] == str(out / "toy.rrd") and rep["recordings"] == {"rerun": str(out / "toy.rrd")}
    data = json.loads((out / "report.json").read_text())
    rows = read_recording(out / "toy.rrd")
    table = data["table"]
    for j, col in enumerate(table["columns"]):
        logged = [r["Scalars:scalars"][0] for r in rows[entity("toy", "table", col, "ours")]]
        want = [table["cells"][f"{row}|{col}"]["mean"] for row in table["rows"] if table["cells"][f"{row}|{col}"]["n"]]
        assert logged == pytest.approx(want)
    curve = data["curve"]["panels"]["bandit"]["curves"]["optimal"]
    assert [(r["index"], r["Scalars:scalars"][0]) for r in rows[entity("toy", "curve", "bandit", "optimal")]] == \
        [(x, pytest.approx(m)) for x, m, _, _ in curve]
    assert len(rows[entity("toy", "scatter", "bandit", "random")][0]["Points2D:positions"]) == 2  # q = 0.0, 0.5


def test_only_a_change_of_the_code_stops_a_resume():
    from arlkit.experiments.provenance import code_change, current_provenance

    now = current_provenance()
    if now["git"] is None or not now["git"].get("code_sha256"):
        pytest.skip("not a git checkout: provenance has no code hash")
    # A commit (or an edit) that leaves arlkit, plugins, viewer and pyproject.toml alone is not a code change.
    docs_only = {**now, "git": {**now["git"], "commit": "0" * 40, "dirty": True, "diff_sha256": "f" * 64}}
    assert code_change(docs_only, now) is None
    other_code = {**now, "git": {**now["git"], "code_sha256": "e" * 64}}
    assert "the code under arlkit, plugins, viewer, pyproject.toml differs" in code_change(other_code, now)
    # A record from before code hashes compares commits, as before.
    old = {**now, "git": {k: v for k, v in now["git"].items() if k != "code_sha256"} | {"commit": "1" * 40}}
    assert "commit 111111111111" in code_change(old, now)
