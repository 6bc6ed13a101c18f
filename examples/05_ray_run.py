# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     name: python3
# ---

# %% [markdown]
# # A small experiment on Ray
#
# `arlkit.experiments.reproduce` runs a declarative experiment (here the paper's Figure 3 at
# the `smoke` budget, a subset of its agents) on local worker processes or on Ray
# (`executor="ray"`; `pip install 'arlkit[ray]'`; a cluster through `RAY_ADDRESS`, else a
# local Ray started for the run). The records do not depend on the executor: every run's
# seed is a hash of the experiment, its group, grid point and repeat. Without Ray installed
# this example says so and runs the same experiment on local processes.

# %%
import importlib.util

from arlkit.experiments import reproduce
from arlkit.experiments.jsonl import read_records
from _budget import out_dir, pick

AGENTS = pick(["random", "optimal"], ["random", "optimal", "bamcp++"])
have_ray = importlib.util.find_spec("ray") is not None
executor = "ray" if have_ray else "local"
if not have_ray:
    print("ray is not installed (pip install 'arlkit[ray]'): running on local processes instead")

# %%
# Local worker processes start by re-importing a script's __main__, so a script without an
# `if __name__ == "__main__":` guard runs locally with one worker; Ray takes two.
out = out_dir() / "fig3"
summary = reproduce("fig3", budget="smoke", out=out, executor=executor, workers=2 if have_ray else 1, agents=AGENTS,
                    progress=False, plots=False, rerun=False)
print({k: summary[k] for k in ("experiment", "budget", "runs")})

# %% [markdown]
# One JSON record per run in `runs.jsonl`, and a Markdown report beside it.

# %%
records = list(read_records(out / "runs.jsonl").records.values())  # the first record of each key
for r in records[:4]:
    print(r["agent"], r["group"], r["point"], f"return {r['return']:.2f}", f"queries {r['queries']}")
print(f"... {len(records)} records; report: {out / 'report.md'}")
assert len(records) == summary["runs"]
