# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     name: python3
# ---

# %% [markdown]
# # arlkit and Gymnasium: an arlkit agent in a Gymnasium loop, and `ActiveRewardWrapper`
#
# Needs the `gym` extra (`pip install -e ".[gym]"`). Two directions:
#
# 1. an arlkit environment as a Gymnasium one (`arlkit/Bandit-v0`), played by an arlkit
#    planner through its `act` / `observe` interface;
# 2. any Gymnasium environment made *active* (the agent pays `cost` to see a reward) with
#    `arlkit.gym.ActiveRewardWrapper`, played by a small hand-written agent.

# %%
import gymnasium as gym
import numpy as np

import arlkit
import arlkit.gym  # registers the arlkit/<Name>-v0 ids
from arlkit import Decision
from _budget import pick

SIMS = pick(200, 5000)
TRIALS = pick(5, 20)
EPISODES = pick(30, 500)

# %% [markdown]
# ## 1. An arlkit planner in a Gymnasium loop
#
# One Gymnasium episode is the arlkit run (the problem's whole horizon). The agent is built
# from the environment's `problem.task()`: what an agent may know (no true reward means).
# The action is `(query, a)`; the reward is `r - c` after a query and `0` without one, so the
# agent sees `r` only when it paid for it.

# %%
env = gym.make("arlkit/Bandit-v0", trials=TRIALS)
problem = env.unwrapped.problem
agent = arlkit.make_agent_config(f"bamcp++:sims={SIMS}").build(problem.task(), 0)
state, info = env.reset(seed=0)
total, cost, t, done = 0.0, problem.query_cost, 0, False
while not done:
    query, action = agent.act(t, state)
    state_next, reward, terminated, truncated, info = env.step([int(query), action])
    observed = reward + cost if info["queried"] else None  # the reward it paid to see
    agent.observe(t, state, Decision(query, action), observed, state_next, info["episode_end"])
    total += reward + (0.0 if info["queried"] else info["reward"])  # earned, for the score only
    state, t, done = state_next, t + 1, terminated or truncated
print(f"{t} trials: return {total:.2f} (earned minus {cost:g} per query)")
assert t == TRIALS

# %% [markdown]
# ## 2. FrozenLake made active
#
# The agent below queries a (state, action) pair's reward the first `n` times it takes it and
# learns Q from the rewards it saw; afterwards it acts on what it learned, for free.

# %%
lake = arlkit.gym.ActiveRewardWrapper(gym.make("FrozenLake-v1", is_slippery=False), cost=0.01)
print(lake.action_space)  # MultiDiscrete([2 4]): (query, move)
n_queries, rng = 3, np.random.default_rng(0)
S, A = lake.observation_space.n, 4
Q, seen = np.zeros((S, A)), np.zeros((S, A), dtype=int)
goals = 0
for episode in range(EPISODES):
    s, _ = lake.reset(seed=episode)
    done = False
    epsilon = max(0.05, 1.0 - episode / (0.6 * EPISODES))
    while not done:
        a = int(rng.integers(A)) if rng.random() < epsilon else int(np.argmax(Q[s] + 1e-6 * rng.random(A)))
        query = seen[s, a] < n_queries
        s2, reward, terminated, truncated, info = lake.step([int(query), a])
        if query:  # learn only from what was paid for
            seen[s, a] += 1
            r = reward + 0.01
            Q[s, a] += 0.5 * (r + 0.95 * (0.0 if terminated else Q[s2].max()) - Q[s, a])
        goals += info["reward"] > 0
        s, done = s2, terminated or truncated
print(f"{EPISODES} episodes: reached the goal {goals} times, {int(seen.sum())} queries")
