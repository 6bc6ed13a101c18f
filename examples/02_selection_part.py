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
# # Write a selection part here and register it in-process
#
# A selection part is an attrs config (its fields are its spec keys) whose `kernels()`
# returns a compiled `select` function and a parameter vector. Registered with
# `get_registry().add_plugin`, it is a part like the built-in ones: no package, no entry
# point. (A kernel defined in a notebook or a script is compiled afresh in every process;
# one in an importable module is cached on disk. Details: docs/plugins.md.)

# %%
import math
import sys

import attrs
import numpy as np

import arlkit
from arlkit import component, get_registry, hookimpl, param
from arlkit.search.parts import SelectionKernels, kernel_jit
from _budget import pick

SIMS = pick(200, 5000)
DRAWS = pick(4, 100)
EPISODES = pick(5, 20)


# %% [markdown]
# UCB whose exploration term is scaled by each edge's own standard deviation of returns, so
# the constant `u_sd` does not depend on the scale of the rewards. Every edge first gets two
# visits (a spread needs two returns).

# %%
@kernel_jit
def ucb_sd_select(tree, node, depth, max_depth, num_actions_s, i_lo, i_hi, stats, params):
    first_i, first_a, fewest = i_lo, 0, 2
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            if tree.edge_visits[node, i, a] < fewest:
                first_i, first_a, fewest = i, a, tree.edge_visits[node, i, a]
    if fewest < 2:
        return first_i, first_a
    log_n = math.log(tree.node_visits[node])
    best, best_i, best_a = -np.inf, i_lo, 0
    for i in range(i_lo, i_hi):
        for a in range(num_actions_s):
            n = tree.edge_visits[node, i, a]
            sd = math.sqrt(tree.edge_m2[node, i, a] / n)
            score = tree.edge_q[node, i, a] + params[0] * sd * math.sqrt(log_n / n)
            if score > best:
                best, best_i, best_a = score, i, a
    return best_i, best_a


@component("selection", "ucb-sd")
@attrs.frozen
class UCBSDSelection:
    """UCB with the exploration term in standard deviations of each edge's returns."""

    u_sd: float = param(1.0, "exploration constant, in standard deviations of the edge's returns", ge=0.0)

    def kernels(self, planner, task):
        return SelectionKernels(ucb_sd_select, np.array([self.u_sd]))


@hookimpl
def register_selections(register):
    register(UCBSDSelection)


# %% [markdown]
# This module is the plugin: its `register_selections` hook registers the part. (Guarded, so
# that running the cell again does not register it twice.)

# %%
registry = get_registry()
if "ucb-sd" not in registry.components("selection"):
    assert registry.add_plugin(sys.modules[__name__], name="notebook-parts"), registry.errors
print(sorted(registry.components("selection")))

# %% [markdown]
# The new part composes with the built-in ones, and its key `u_sd` is routed to it.

# %%
mine = f"bamcp++:sims={SIMS},selection=ucb-sd,u_sd=2"
comparison = arlkit.evaluate_agents("bandit", [f"bamcp++:sims={SIMS}", mine], labels=["ucb", "ucb-sd"],
                                    episodes=EPISODES, draws=DRAWS, seed=0)
for res, label in zip(comparison.results, comparison.labels):
    print(f"{label:>6}: return {res.mean_return:.3f}  ratio to Bayes-optimal {res.ratio:.3f}  "
          f"queries {res.queries.mean():.2f}")
d = comparison.paired(1)
print(f"ucb-sd - ucb: {d.mean:+.3f}  SE {d.se:.3f}  95% [{d.low:+.3f}, {d.high:+.3f}]")
