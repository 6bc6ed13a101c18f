"""Gymnasium in a live loop: :class:`arlkit.gym.Policy`, ``episode_per_reset``,
``max_episode_steps``, ``render_mode="ansi"``, regular RL without the query bit,
``check_env`` and ``gymnasium.make_vec``."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import arlkit  # noqa: E402
import arlkit.gym as ag  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from arlkit.errors import ConfigError  # noqa: E402
from arlkit.runner import derive_seeds  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _kwargs(env_id):
    return {"path": str(ROOT / "docs" / "example_problem.toml")} if env_id == "arlkit/File-v0" else {}


def test_every_id_passes_check_env_with_ansi_rendering_and_in_both_episode_modes():
    for env_id in ag.register_envs():
        for per_reset in (False, True):
            try:
                env = gym.make(env_id, render_mode="ansi", episode_per_reset=per_reset, **_kwargs(env_id))
            except ConfigError as err:  # a continuing task has no episodes to reset between
                assert per_reset and "continuing episode" in str(err), err
                continue
            problem = env.unwrapped.problem
            want = problem.steps_per_episode if per_reset else problem.horizon
            assert env.spec.max_episode_steps == want == env.unwrapped.max_episode_steps, env_id
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                check_env(env.unwrapped)  # the render check included
            env.reset(seed=0)
            assert isinstance(env.render(), str)


def _gym_loop(env, spec, seed):
    """Play ``spec`` on ``env`` through Policy with arlkit.run's seeds (its environment
    generator and its agent seed), episode after episode until the run is over."""
    env_rng, agent_seed = derive_seeds(seed)
    policy = ag.Policy(spec, env)
    obs, info = env.reset(seed=seed)
    env.unwrapped.np_random = env_rng
    policy.reset(seed=agent_seed, info=info)
    actions, queried, resets = [], [], 0
    while True:
        action = policy.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        policy.observe(obs, reward, terminated, truncated, info)
        actions.append(info["action"])
        queried.append(info["queried"])
        if info["t"] == env.unwrapped.problem.horizon:
            return np.array(actions), np.array(queried), resets
        if terminated or truncated:
            obs, info = env.reset()
            assert not info["new_run"]
            policy.reset(info=info)  # the same agent: the run goes on
            resets += 1


@pytest.mark.parametrize("per_reset", [False, True])
def test_policy_in_a_gymnasium_loop_plays_exactly_as_arlkit_run(per_reset):
    """The same seeds give the same run: the policy tells the agent what arlkit.run does
    (the reward only after a query), whichever way the episodes are cut."""
    spec = "bamcp++:sims=400"
    problem = arlkit.make_problem("late-fork:n=2", episodes=6)
    want = arlkit.run(problem, arlkit.make_agent_config(spec), seed=3)
    assert 0 < want.queries < want.steps  # a real test: the agent queries some steps
    env = gym.make("arlkit/LateFork-v0", n=2, episodes=6, episode_per_reset=per_reset)
    actions, queried, resets = _gym_loop(env, spec, 3)
    np.testing.assert_array_equal(actions, want.actions)
    np.testing.assert_array_equal(queried, want.queried)
    assert resets == (5 if per_reset else 0)


def test_policy_plays_regular_rl_without_the_query_bit():
    env = gym.make("arlkit/DoubleLoop-v0", l=2, steps=30)
    assert env.action_space == gym.spaces.Discrete(env.unwrapped.problem.max_actions)
    want = arlkit.run(arlkit.make_problem("double-loop:l=2", steps=30), arlkit.make_agent_config("bamcp:sims=300"),
                      seed=1)
    actions, queried, _ = _gym_loop(env, "bamcp:sims=300", 1)
    np.testing.assert_array_equal(actions, want.actions)
    assert not queried.any()
    env.unwrapped.reset(seed=0)
    with pytest.raises(ConfigError, match="no query bit"):
        env.unwrapped.step(np.array([1, 0]))


def test_episode_per_reset_gives_record_episode_statistics_the_problems_episodes():
    env = gym.wrappers.RecordEpisodeStatistics(gym.make("arlkit/LateFork-v0", n=2, episodes=4,
                                                        episode_per_reset=True))
    lengths, returns = [], []
    obs, info = env.reset(seed=0)
    assert info["new_run"]
    for episode in range(4):
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(np.array([0, 1]))
            done = terminated or truncated
        # terminated: the episode is over; the TimeLimit of max_episode_steps also says truncated
        # at that same step, as it does for any Gymnasium episode that ends at its limit
        assert terminated and info["episode_end"]
        lengths.append(int(info["episode"]["l"]))
        returns.append(float(info["episode"]["r"]))
        obs, info = env.reset()
        assert info["new_run"] == (episode == 3) and info["t"] == (0 if episode == 3 else 3 * (episode + 1))
    assert lengths == [3, 3, 3, 3] and returns == [0.0] * 4  # no query: nothing seen, nothing paid
    env.reset(options={"new_run": True})
    assert env.unwrapped._t == 0


def test_ansi_render_shows_the_state_the_decision_and_what_queries_showed():
    env = gym.make("arlkit/LateFork-v0", n=2, episodes=3, render_mode="ansi", cost=0.25)
    env.reset(seed=0)
    assert "t=0/9" in env.render() and "observed rewards: none yet" in env.render()
    for action in ([0, 0], [0, 0], [1, 1]):  # to the fork, then query its action 1 (which pays 1)
        env.step(np.array(action))
    text = env.render()
    assert text.startswith("late-fork:episodes=3  t=3/9  episode 2/3  state 0  return 0.75")
    assert "last: s=2 query, a=1 -> reward 1 seen (paid 0.25)" in text
    assert "observed rewards: s2 a1: 1 seen, mean 1" in text
    env.step(np.array([0, 0]))
    assert "last: s=0 no query, a=0 -> reward not seen" in env.render()


def test_make_vec_runs_arlkit_environments():
    for kwargs in ({}, {"episode_per_reset": True}):
        envs = gym.make_vec("arlkit/Bandit-v0", num_envs=3, vectorization_mode="sync", trials=4, **kwargs)
        obs, info = envs.reset(seed=0)
        assert obs.shape == (3,) and envs.action_space.shape == (3, 2)
        episodes, was_done = 0, np.zeros(3, dtype=bool)
        for _ in range(10):  # past the run's end: the vector env resets each by itself (next step)
            obs, reward, terminated, truncated, info = envs.step(np.array([[1, 0], [0, 1], [1, 1]]))
            stepped = ~was_done  # a sub-environment that was done takes this step as its reset
            assert np.all(reward[~stepped] == 0.0) and reward[1] == 0.0  # no query: nothing seen, nothing paid
            assert np.all(np.isin(reward[[0, 2]][stepped[[0, 2]]], (-0.5, 0.5)))  # a query: r - c, r in {0, 1}
            was_done = terminated | truncated
            episodes += int(np.sum(was_done))
        # a run of 4 trials, then a reset step: 2 runs in 10 steps; a 1-trial episode, then a reset: 5
        assert episodes == 3 * (5 if kwargs else 2)
        envs.close()


def test_bad_input_is_one_clear_error():
    with pytest.raises(ConfigError, match="render_mode must be None or 'ansi', got 'human'"):
        ag.ARLEnv(arlkit.make_problem("bandit"), render_mode="human")
    with pytest.raises(ConfigError, match="one continuing episode: episode_per_reset needs a task with episodes"):
        gym.make("arlkit/DoubleLoop-v0", episode_per_reset=True)
    with pytest.raises(ConfigError, match="episode_per_reset must be true or false"):
        ag.ARLEnv(arlkit.make_problem("bandit"), episode_per_reset="yes")
    with pytest.raises(ConfigError, match="Policy plays an arlkit environment"):
        ag.Policy("random", gym.make("FrozenLake-v1"))
    policy = ag.Policy("random", gym.make("arlkit/Bandit-v0"))
    with pytest.raises(ConfigError, match="Policy.act before Policy.reset"):
        policy.act(0)
    policy.reset(seed=0)
    with pytest.raises(ConfigError, match="observe without Policy.act"):
        policy.observe(0, 0.0, False, False, {})
    env = ag.ARLEnv(arlkit.make_problem("bandit", episodes=1))
    env.reset(seed=0)
    env.step(np.array([0, 0]))
    with pytest.raises(ConfigError, match="the run is over"):
        env.step(np.array([0, 0]))
