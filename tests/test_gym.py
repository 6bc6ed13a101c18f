"""The Gymnasium bridge, both ways: arlkit environments as Gymnasium ones (passing
``check_env``), ActiveRewardWrapper, and Gymnasium's tabular toy-text environments as ARL
problems (``--env gym:id=...``), checked against the real environments."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import arlkit.gym as ag  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from arlkit import make_problem  # noqa: E402
from arlkit.cli import main  # noqa: E402
from arlkit.errors import ConfigError, SpecError  # noqa: E402
from arlkit.value_iteration import finite_horizon_q, optimal_expected_return, random_expected_return  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("arlkit: error: "), err
    return err


# --- arlkit -> Gymnasium -------------------------------------------------------------------------
def test_every_arlkit_environment_is_a_gymnasium_id_that_passes_check_env():
    ids = ag.register_envs()
    assert {"arlkit/LateFork-v0", "arlkit/Bandit-v0", "arlkit/RandomMDP-v0", "arlkit/CategoricalBandit-v0",
            "arlkit/DoubleLoop-v0", "arlkit/EarlyFork-v0", "arlkit/File-v0"} <= set(ids)
    assert not any("Gym" in i for i in ids)  # the gym environment wraps Gymnasium already
    for env_id in ids:
        kwargs = {"path": str(ROOT / "docs" / "example_problem.toml")} if env_id == "arlkit/File-v0" else {}
        env = gym.make(env_id, **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # check_env's warnings are failures here
            check_env(env.unwrapped, skip_render_check=True)
        problem = env.unwrapped.problem
        if problem.regular_rl:  # every reward observed: no query bit
            assert env.action_space == gym.spaces.Discrete(problem.max_actions)
        else:
            assert env.action_space == gym.spaces.MultiDiscrete([2, problem.max_actions])
        assert env.observation_space == gym.spaces.Discrete(problem.num_states)


def test_keyword_arguments_are_the_spec_keys():
    env = gym.make("arlkit/LateFork-v0", n=4, episodes=3, cost=0.25).unwrapped
    assert env.problem.num_states == 5 and env.problem.horizon == 15 and env.problem.query_cost == 0.25
    assert env.spec_text == "late-fork:n=4,episodes=3"
    env = gym.make("arlkit/Bandit-v0", p=[0.1, 0.9], trials=5).unwrapped
    np.testing.assert_array_equal(env.problem.reward_means, [[0.1, 0.9]])
    with pytest.raises(SpecError, match=r"late-fork: unknown key 'm'; accepted keys: n=2, episodes=30"):
        gym.make("arlkit/LateFork-v0", m=3)
    with pytest.raises(SpecError, match=r"late-fork: n must be an integer, >= 1, got 0"):
        gym.make("arlkit/LateFork-v0", n=0)


def test_rewards_are_observed_rewards_minus_the_cost_and_info_has_the_truth():
    # Late Fork(2), 4 episodes: the unavoidable steps pay 0, fork action 1 pays 1.0 surely.
    env = gym.make("arlkit/LateFork-v0", n=2, episodes=4).unwrapped
    obs, info = env.reset(seed=0)
    assert obs == 0 and info["action_mask"].tolist() == [1, 0]
    total, true_total, ends, steps = 0.0, 0.0, [], 0
    truncated = False
    while not truncated:
        query = obs == 2 and steps < 6  # query the fork in the first two episodes only
        obs, reward, terminated, truncated, info = env.step(np.array([int(query), 1]))
        assert not terminated
        assert reward == (1.0 - 0.5 if query else 0.0) and info["reward"] == (1.0 if info["action"] == 1 else 0.0)
        assert info["queried"] == bool(query) and info["cost"] == (0.5 if query else 0.0)
        total += reward
        true_total += info["reward"]
        ends.append(info["episode_end"])
        steps += 1
    # Action 1 at states 0, 1 (one action) is taken as action 0 (1 mod 1); the run is 12 steps.
    assert steps == 12 and ends == [False, False, True] * 4
    assert true_total == 4.0 and total == 2 * 0.5


def test_regular_rl_rewards_are_free():
    env = gym.make("arlkit/DoubleLoop-v0", l=2, steps=20).unwrapped
    env.reset(seed=0)
    rewards = [env.step(0)[1:5:3] for _ in range(20)]
    assert all(r == info["reward"] and not info["queried"] for r, info in rewards)
    assert sum(r for r, _ in rewards) > 0  # loop A pays 1 every lap of 3 steps


def test_active_reward_wrapper():
    raw = gym.make("FrozenLake-v1", is_slippery=False)
    env = ag.ActiveRewardWrapper(raw, cost=0.1)
    assert env.action_space == gym.spaces.MultiDiscrete([2, 4])
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is different from the unwrapped")  # any wrapper
        warnings.filterwarnings("ignore", message=".*Box observation space m")  # CartPole's own infinite bounds
        check_env(env, skip_render_check=True)
        check_env(ag.ActiveRewardWrapper(gym.make("CartPole-v1").unwrapped, 0.2), skip_render_check=True)
    env.reset(seed=0)
    # The shortest path on the 4x4 map: down, down, right, right, down, right (actions 1, 1, 2, 2, 1, 2).
    path = [1, 1, 2, 2, 1, 2]
    out = [env.step(np.array([int(i == 5), a])) for i, a in enumerate(path)]
    assert [o[1] for o in out] == [0.0] * 5 + [pytest.approx(0.9)]
    assert out[-1][2] and out[-1][4]["reward"] == 1.0 and out[-1][4]["queried"]
    with pytest.raises(ConfigError, match=r"ActiveRewardWrapper: cost must be a number >= 0"):
        ag.ActiveRewardWrapper(raw, cost=-1)
    with pytest.raises(ConfigError, match=r"an action is \(query in 0..1, action in 0..3\)"):
        env.step(np.array([2, 0]))


# --- Gymnasium -> arlkit -------------------------------------------------------------------------
def _play_in_gym(env_id, problem, episodes, seed, offset, **make_kwargs):
    """Mean and SD of the return of ``problem``'s optimal policy (value iteration over its first
    episode) played in the real Gymnasium environment. ``offset``: steps of the arlkit episode
    before the Gymnasium one starts (the extra start state)."""
    Q = finite_horizon_q(problem)
    env = gym.make(env_id, **make_kwargs)
    returns = []
    for e in range(episodes):
        s, _ = env.reset(seed=seed + e)
        total, t, done = 0.0, offset, False
        while not done:
            s, r, terminated, truncated, _ = env.step(int(np.argmax(Q[t, s])))
            total += r
            t += 1
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns)), float(np.std(returns))


def test_frozen_lake_is_exact_in_expectation():
    # FrozenLake 4x4, slippery: 16 states plus the absorbing state 16; Bernoulli rewards (the goal
    # pays 1). The optimal policy of the arlkit problem, played in Gymnasium over 1,500 episodes,
    # earns the exact expected return within 4 SEs (SE = SD / sqrt(1500), SD about 0.44).
    problem = make_problem("gym:id=FrozenLake-v1,episodes=1")
    assert problem.num_states == 17 and problem.episode_length == 100 and not problem.categorical
    assert problem.transitions[16, 0, 16] == 1.0 and problem.num_actions[16] == 1
    exact = optimal_expected_return(problem)
    mean, sd = _play_in_gym("FrozenLake-v1", problem, 1500, 0, 0)
    assert abs(mean - exact) < 4 * sd / math.sqrt(1500)
    assert 0.70 < exact < 0.78 and random_expected_return(problem) < 0.05


def test_taxi_is_categorical_with_a_start_state():
    problem = make_problem("gym:id=Taxi-v4,episodes=1")
    # 500 states, the absorbing state 500 and the start state 501 drawing Taxi's 300 starts.
    assert problem.num_states == 502 and problem.start_state == 501 and problem.episode_length == 201
    assert problem.categorical and problem.reward_levels[0, 0].tolist() == [-10.0, -1.0, 20.0]
    assert (problem.transitions[501, 0, :500] > 0).sum() == 300
    exact = optimal_expected_return(problem)
    # Deterministic moves: the SD over start states is about 2.6; 300 episodes, 4 SEs.
    mean, sd = _play_in_gym("Taxi-v4", problem, 300, 0, 1)
    assert abs(mean - exact) < 4 * sd / math.sqrt(300)
    assert 7.0 < exact < 9.0


def test_cliff_walking_needs_an_episode_length():
    with pytest.raises(ConfigError, match=r"gym: CliffWalking-v1 has no time limit .*give the episode length: "
                                          r"gym:id=CliffWalking-v1,episode_length=N"):
        make_problem("gym:id=CliffWalking-v1")
    problem = make_problem("gym:id=CliffWalking-v1,episode_length=50,episodes=1")
    assert problem.categorical and problem.reward_levels[0, 0].tolist() == [-100.0, -1.0]
    assert optimal_expected_return(problem) == pytest.approx(-13.0)  # the 13-step path along the cliff


def test_unknown_transitions_and_known_rewards():
    problem = make_problem("gym:id=FrozenLake-v1,transitions=unknown,rewards=known")
    task = problem.task()
    assert task.known_transitions is None and task.known_reward_probs is not None
    assert task.suggested_transition_alpha == pytest.approx(1 / 17)
    problem = make_problem("gym:id=FrozenLake-v1,transition_alpha=0.3,make=is_slippery=false;map_name=8x8")
    assert problem.num_states == 65 and problem.suggested_transition_alpha == 0.3
    assert optimal_expected_return(problem.with_horizon(episodes=1)) == 1.0


def test_a_frozen_lake_run_from_the_cli(capsys):
    argv = ["run", "--env", "gym:id=FrozenLake-v1,episodes=30", "--agent", "first-n", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"] == 3000 and out["queries"] > 0 and out["env"] == "gym:id=FrozenLake-v1,episodes=30"
    assert main(["run", "--env", "gym:id=FrozenLake-v1", "--agent", "bamcp++:sims=50", "--episodes", "2",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["steps"] == 200


class _NoModel(gym.Env):
    """Discrete spaces but no unwrapped.P."""

    observation_space = gym.spaces.Discrete(3)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {}

    def step(self, action):
        return 0, 0.0, False, False, {}


@pytest.mark.parametrize("env_id, match", [
    ("CartPole-v1", r"gym: CartPole-v1 has the observation space Box of shape \(4,\) \(float32, continuous\), "
                    r"not a Discrete one"),
    ("Blackjack-v1", r"gym: Blackjack-v1 has the observation space Tuple\(Discrete\(32\), .*not a Discrete one"),
    ("arlkit-test/NoModel-v0", r"gym: arlkit-test/NoModel-v0 exposes no tabular model: arlkit reads "
                               r"unwrapped.P\[s\]\[a\]"),
    ("NoSuchEnv-v0", r"gym: cannot make 'NoSuchEnv-v0': NameNotFound"),
])
def test_environments_arlkit_cannot_read_are_one_line_exit_2(capsys, env_id, match):
    if "arlkit-test/NoModel-v0" not in gym.registry:
        gym.register("arlkit-test/NoModel-v0", entry_point=_NoModel, max_episode_steps=5)
    err = one_line_error(capsys, ["run", "--env", f"gym:id={env_id}", "--agent", "random"])
    assert __import__("re").search(match, err), err
    err = one_line_error(capsys, ["run", "--env", "gym:id=FrozenLake-v1,make=colour", "--agent", "random"])
    assert "make must be key=value pairs" in err


def test_plugins_lists_the_new_belief_and_environment(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "gym  [plugin: gym]" in out and "id=(required)" in out and "episode_length=auto" in out
    assert "categorical  [plugin: beliefs]" in out and "reward_prior=auto" in out
    assert "categorical-bandit  [plugin: environments]" in out
