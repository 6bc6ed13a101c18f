"""Golden trees: fixed-seed searches whose every node and edge is stored under tests/golden/.

The files are regenerated only on purpose: ``ARLKIT_REGEN_GOLDEN=1 python -m pytest
tests/test_golden.py`` rewrites them (and skips the comparison); a missing file fails. The
default ``bamcp`` and ``bamcp++`` trees were first written by the code before planner v2
(commit 7bd9008), so these tests prove that the named-argument kernel, the parts and the
chunked search left the default search bit-for-bit unchanged; the fields planner v2 added
(``node_net``, ``node_children``, ``edge_m2``) and the case of the new parts were written
later, on purpose, after checking that every earlier field was unchanged.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from arlkit import make_agent_config, make_problem

GOLDEN = Path(__file__).resolve().parent / "golden"

#: name -> (environment spec, problem keywords, agent spec, seed). Every default part of both
#: presets, the paper's pinned presets, a Dirichlet-transition case and a three-action case.
CASES = {
    # arlkit's defaults (the paper's parts: the planner study kept them):
    "bamcp-bandit": ("bandit", {"episodes": 4}, "bamcp:sims=300", 7),
    "bamcp++-bandit": ("bandit", {"episodes": 4}, "bamcp++:sims=300,k=3", 7),
    "bamcp++-late-fork-unknown": ("late-fork:n=2,transitions=unknown", {"episodes": 3}, "bamcp++:sims=400,k=3", 5),
    "bamcp-random-mdp": ("random-mdp:seed=3,steps=6", {}, "bamcp:sims=300", 11),
    # The paper's parts (UCB, mean backup), pinned: the same trees as the defaults' today, and
    # they stay these whatever the defaults become.
    "bamcp-paper-bandit": ("bandit", {"episodes": 4}, "bamcp-paper:sims=300", 7),
    "bamcp++-paper-bandit": ("bandit", {"episodes": 4}, "bamcp++-paper:sims=300,k=3", 7),
    "bamcp++-paper-late-fork-unknown": ("late-fork:n=2,transitions=unknown", {"episodes": 3},
                                        "bamcp++-paper:sims=400,k=3", 5),
    "bamcp-paper-random-mdp": ("random-mdp:seed=3,steps=6", {}, "bamcp-paper:sims=300", 11),
    "bamcp-minmax-bellman-late-fork": ("late-fork:n=2,transitions=unknown", {"episodes": 3},
                                       "bamcp:sims=400,selection=minmax,u_norm=1,backup=bellman,power=2,min_visits=2",
                                       5),
}


def golden_record(env, kwargs, agent, seed) -> dict:
    """Everything a search at the first real step produced, as JSON-ready values (floats
    are written with ``repr`` precision by ``json``, so the comparison below is exact)."""
    problem = make_problem(env, **kwargs)
    task = problem.task()
    decision, info = make_agent_config(agent).build(task, seed).action_info(0, task.start_state)
    tree = info["tree"]
    n = tree.num_nodes
    arrays = {name: getattr(tree.arrays, name)[:n].tolist() for name in tree.arrays._fields if name != "num_nodes"}
    return {"env": env, "problem": kwargs, "agent": agent, "seed": seed, "decision": [bool(decision.query),
            int(decision.action)], "sims": int(info["sims"]), "transitions": int(info["transitions"]),
            "num_nodes": n, "arrays": arrays}


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_tree(name):
    path = GOLDEN / f"{name}.json"
    got = golden_record(*CASES[name])
    if os.environ.get("ARLKIT_REGEN_GOLDEN") == "1":
        GOLDEN.mkdir(exist_ok=True)
        path.write_text(json.dumps(got, indent=None, separators=(",", ":")) + "\n")
        pytest.skip(f"regenerated {path.name} (ARLKIT_REGEN_GOLDEN=1)")
    assert path.exists(), f"{path} is missing: generate it on purpose with ARLKIT_REGEN_GOLDEN=1"
    want = json.loads(path.read_text())
    for key in ("decision", "sims", "transitions", "num_nodes"):
        assert got[key] == want[key], key
    # Every array the golden file holds must match exactly; a field added since is checked by
    # the other tests until the file is regenerated on purpose.
    for field, values in want["arrays"].items():
        assert field in got["arrays"], f"the tree lost its field {field}"
        np.testing.assert_array_equal(np.asarray(got["arrays"][field]), np.asarray(values), err_msg=field)
