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
# # Explain one query decision from a recording
#
# The Rerun recorder (`arlkit run ... --record run.rrd`, or the `rerun` observer from Python)
# logs, for every real step, a decision line: the root Q of querying and of not querying the
# chosen action with their visits, the value of a query with its standard error, and the
# exact Bayes-optimal answer where the belief is small enough to solve. Here a run is
# recorded, read back with `arlkit_viewer.readback`, and its first query decision explained.
# (`arlkit view run.rrd` opens the same file in the viewer.)

# %%
import arlkit
from arlkit_viewer.readback import read_recording, scalar_series
from arlkit_viewer.recorder import RerunRecorder
from _budget import out_dir, pick

SIMS = pick(300, 20000)
TRIALS = pick(6, 15)

# %%
path = out_dir() / "run.rrd"
problem = arlkit.make_problem("bandit", episodes=TRIALS)
config = arlkit.make_agent_config(f"bamcp++:sims={SIMS}")
recorder = RerunRecorder(str(path))
result = arlkit.run(problem, config, seed=0, observers=[recorder])
recorder.close()
print(f"return {result.total_return:.3f}, {result.queries} queries, recording {path.stat().st_size:,} bytes")

# %% [markdown]
# The decision log: one line per step (`/decisions`), the kind (QUERY or NO_QUERY) as its level.

# %%
rows = read_recording(path)
decisions = [r for r in rows["/decisions"] if "step" in r]
assert len(decisions) == result.steps
queried_steps = [int(t) for t in result.queried.nonzero()[0]]
t = queried_steps[0] if queried_steps else 0
print(decisions[t]["TextLog:text"][0])

# %% [markdown]
# The value of a query `Q(1,a) - Q(0,a)` at each step, as the viewer plots it (`/step/voi/estimate`),
# and, where the exact solver could answer, the Bayes-optimal one (`/step/voi/exact`).

# %%
steps, estimate = scalar_series(rows["/step/voi/estimate"], timeline="step")
exact = dict(zip(*scalar_series(rows.get("/step/voi/exact", []), timeline="step")))
for step, value in zip(steps, estimate):
    star = f"  exact {exact[step]:+.3f}" if step in exact else ""
    print(f"t={step:>2}  {'query' if result.queried[step] else '     '}  estimate {value:+.3f}{star}")
