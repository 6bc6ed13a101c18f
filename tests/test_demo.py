"""``arlkit demo`` explains itself (issue 13, item 7): its summary numbers are checked against
separate runs, the exact solver and its own recording."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from arlkit import make_agent_config, make_problem, run

ROOT = Path(__file__).resolve().parents[1]
_SCRIPT = Path(sys.executable).with_name("arlkit")
ARLKIT = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "arlkit.cli"]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    p = subprocess.run(ARLKIT + ["demo", "--sims", "300", "--seeds", "3", "--seed", "1", "--runs", "2",
                                 "--workers", "1", "--out", str(out), "--json"],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout), out


def test_the_demo_numbers_are_what_separate_runs_give(demo):
    doc, out = demo
    spec = doc["agent"]
    assert spec == "bamcp++:sims=300"
    problem = make_problem("bandit", episodes=30)
    runs = {s: run(problem, make_agent_config(spec), seed=s) for s in range(3)}
    rec = doc["recorded"]
    assert (rec["return"], rec["queries"]) == (runs[1].total_return, runs[1].queries)
    assert rec["queried_trials"] == [int(t) + 1 for t in runs[1].queried.nonzero()[0]]
    assert [r["seed"] for r in doc["seeds"]] == [0, 1, 2]
    assert [r["return"] for r in doc["seeds"]] == [runs[s].total_return for s in range(3)]
    ret = np.array([runs[s].total_return for s in range(3)])
    summary = doc["summary"]
    assert summary["mean"] == pytest.approx(ret.mean()) and summary["sd"] == pytest.approx(ret.std(ddof=1))
    assert summary["se"] == pytest.approx(ret.std(ddof=1) / np.sqrt(3))
    # The Bayes-optimal expectation on p = (0.2, 0.8), T = 30 (docs/quality.md's table: 20.315, 2.320).
    assert doc["bayes_optimal"]["expected_return"] == pytest.approx(20.3152, abs=1e-3)
    assert doc["bayes_optimal"]["expected_queries"] == pytest.approx(2.32, abs=1e-3)
    assert (doc["optimal"], doc["random"]) == (24.0, 15.0)
    # fig4 has three agents (BAMCP, BAMCP++, Bayes-optimal) and the demo asks for 2 runs each.
    assert doc["figure"]["runs"] == 3 * 2 and Path(doc["figure"]["report"]).is_file()


def test_the_demo_says_why_from_its_own_decision_log(demo):
    from arlkit_viewer.readback import read_recording

    doc, out = demo
    story = doc["story"]
    r = run(make_problem("bandit", episodes=30), make_agent_config(doc["agent"]), seed=1)
    queried = [int(t) for t in r.queried.nonzero()[0]]
    if queried:
        trials = [t + 1 for t in queried]
        assert story.startswith(f"It queried at trial{'s' if len(trials) > 1 else ''} ")
        assert all(re.search(rf"\b{t}\b", story.split(" and saw ")[0]) for t in trials)
        after = r.actions[queried[-1] + 1:]
        arm = int(np.bincount(after if after.size else r.actions).argmax())
        assert f"committed to arm {arm}, the {'better' if arm == 1 else 'worse'} arm" in story
    else:
        assert story.startswith("It never queried")
    rows = read_recording(doc["recording"])
    assert len([x for x in rows["/decisions"] if "step" in x]) == 30
    # The sentence's value of a query is the decision log's, at the first step after the last query.
    m = re.search(r"at trial (\d+) a query was worth ([+-]\d+\.\d+( ± \d+\.\d+)?)", story)
    if m:
        t = int(m.group(1)) - 1
        line = [x["TextLog:text"][0] for x in rows["/decisions"] if x.get("step") == t][0]
        assert f"= {m.group(2)}" in line  # the same value (and SE) as the log line
