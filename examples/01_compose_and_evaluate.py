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
# # Compose a planner from parts and evaluate it against the exact policy
#
# A search planner is four parts (expansion, selection, backup, rollout) plus its beliefs;
# a spec names each part by its kind and sets the parts' keys flat. `arlkit.evaluate_agents`
# runs several agents on the same problems drawn from the prior, with the same run seed on
# each draw, and pairs each with the exact Bayes-optimal return on that draw.

# %%
import arlkit
from _budget import pick

SIMS = pick(200, 5000)
DRAWS = pick(6, 100)
EPISODES = pick(6, 20)

# %% [markdown]
# The built-in `bamcp++`, and the same planner with the scale-free `minmax` selection and a
# `random` rollout. `make_agent_config` checks the spec (a bad key is one line naming it) and
# returns the typed tree: each part slot holds its part's config, with every key where it went.

# %%
mine = f"bamcp++:sims={SIMS},selection=minmax,u_norm=0.5,rollout=random"
config = arlkit.make_agent_config(mine)
print(config.parts)

# %%
comparison = arlkit.evaluate_agents("bandit", [f"bamcp++:sims={SIMS}", mine], labels=["built-in", "mine"],
                                    episodes=EPISODES, draws=DRAWS, seed=0)
bayes = comparison.results[0].mean_bayes
print(f"Bayes-optimal {bayes:.3f} (exact, on the same {DRAWS} draws)")
for res, label in zip(comparison.results, comparison.labels):
    print(f"{label:>9}: return {res.mean_return:.3f}  ratio {res.ratio:.3f}  queries {res.queries.mean():.2f}")

# %% [markdown]
# The paired difference uses the per-draw differences, so the noise the two agents share
# (the draw and the environment's random stream) cancels.

# %%
d = comparison.paired(1)
print(f"mine - built-in: {d.mean:+.3f}  SE {d.se:.3f}  95% [{d.low:+.3f}, {d.high:+.3f}] over {d.draws} draws")
assert d.draws == DRAWS

# %% [markdown]
# Which of my two parts makes the difference? `ablate` swaps each part of the spec back to
# the preset's default part, one at a time, on the same draws (the command line:
# `arlkit evaluate --env bandit --ablate SPEC`).

# %%
from arlkit.evaluation import ablate

abl = ablate("bandit", mine, episodes=EPISODES, draws=DRAWS, seed=0)
for k, (key, was, default) in enumerate(abl.swaps):
    d_ratio, d_queries = abl.moved(k)
    print(f"{key}: {was} -> {default}: ratio {d_ratio:+.3f}, queries {d_queries:+.2f}")
print("moves the ratio most:", abl.swaps[abl.most("ratio")][0])
