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
from arlkit.experiments import (ResultStore, execute_cells, load_experiment, plan, reproduce, run_seed,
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
    for name, path in shipped.items():
        exp = load_experiment(path)
        sizes = {}
        for budget in ("smoke", "small", "paper"):
            cells = plan(exp, budget)
            keys = [c.key for c in cells]
            assert len(keys) == len(set(keys)), name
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
