"""benchmarks/threads_contention.py (docs/speed.md, "Every core for one decision")."""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


def test_a_pair_is_quiet_when_two_threads_cost_no_more_cpu_than_one_call():
    from threads_contention import _summary

    # one call: 10 ms of wall and CPU; pairs: 5.5 ms with 10.5 ms of CPU (quiet), 8 ms with 15 (not)
    out = _summary([0.010] * 3, [0.010] * 3, [0.0055, 0.008, 0.0055], [0.0105, 0.015, 0.0105])
    assert out["pairs"] == 3 and out["quiet_fraction"] == round(2 / 3, 3)
    assert out["wall_ratio_quiet"] == 0.55 and out["wall_ratio_contended"] == 0.8 and out["wall_ratio"] == 0.55
    assert _summary([0.01], [0.01], [0.008], [0.015])["wall_ratio_quiet"] is None


def test_the_script_times_the_search_and_both_controls(capsys):
    from threads_contention import main

    assert main(["--env", "late-fork:n=2", "--episodes", "3", "--sims", "300", "--seconds", "0.3",
                 "--work", "20000"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("search", "arithmetic_loop", "memory_loop"):
        assert out[key]["pairs"] >= 1 and out[key]["wall_ratio"] > 0 and 0 <= out[key]["quiet_fraction"] <= 1
    assert out["search"]["env"] == "late-fork:n=2"
