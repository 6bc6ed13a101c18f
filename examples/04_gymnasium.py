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
# # arlkit and Gymnasium: an arlkit agent in a Gymnasium loop, and `ActiveRewardWrapper`
#
# Needs the `gym` extra (`pip install -e ".[gym]"`). Two directions:
#
# 1. an arlkit environment as a Gymnasium one (`arlkit/Bandit-v0`), played by an arlkit
#    planner through `arlkit.gym.Policy`;
# 2. any Gymnasium environment made *active* (the agent pays `cost` to see a reward) with
#    `arlkit.gym.ActiveRewardWrapper`, played by a small hand-written agent.

# %%
import gymnasium as gym
import numpy as np

import arlkit
import arlkit.gym  # registers the arlkit/<Name>-v0 ids
from _budget import pick

SIMS = pick(200, 5000)
TRIALS = pick(5, 20)
EPISODES = pick(30, 500)

# %% [markdown]
# ## 1. An arlkit planner in a Gymnasium loop
#
# `arlkit.gym.Policy` builds the agent from the environment's task (what an agent may know:
# not the true reward means) and hands it each step's outcome: the reward only after a query
# (the env's `reward` is `r - c` after a query and `0` without one). With
# `episode_per_reset=True` one Gymnasium episode is one bandit trial, as
# `RecordEpisodeStatistics` and other tools expect, and the agent keeps its belief across the
# resets of a run; `render_mode="ansi"` shows each step as text.

# %%
env = gym.wrappers.RecordEpisodeStatistics(
    gym.make("arlkit/Bandit-v0", trials=TRIALS, episode_per_reset=True, render_mode="ansi"))
print("max_episode_steps:", env.spec.max_episode_steps)
policy = arlkit.gym.Policy(f"bamcp++:sims={SIMS}", env)
obs, info = env.reset(seed=0)
policy.reset(seed=0, info=info)
episode_returns = []
while True:
    action = policy.act(obs)
    obs, reward, terminated, truncated, info = env.step(action)
    policy.observe(obs, reward, terminated, truncated, info)
    if terminated or truncated:
        episode_returns.append(float(info["episode"]["r"]))  # what the agent was paid, net of queries
        if info["t"] == TRIALS:
            break
        obs, info = env.reset()
        policy.reset(info=info)  # the same run goes on: the same agent
print(env.render())
print(f"{len(episode_returns)} episodes, paid reward (queried trials, net of the cost): {sum(episode_returns):.2f}")
assert len(episode_returns) == TRIALS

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
