"""The ARL problem model: a tabular episodic MDP plus a query cost.

An ARL problem is ``(S, A, P, R, tau, c)``. Each step the agent picks ``(query, action)``;
it always earns the reward but observes it only when it queries, paying ``c``.

Shapes (``S`` states, ``A`` = the largest number of actions in any state):

* ``num_actions``  ``[S]`` int: actions ``0..num_actions[s]-1`` are available in ``s``.
* ``transitions``  ``[S, A, S]`` float: ``P(s' | s, a)``; rows of unavailable actions are ignored.

Rewards are one of two kinds:

* **Bernoulli**: ``reward_means`` ``[S, A]`` float in [0, 1] and ``reward_scale`` ``[S, A]``
  float >= 0: a step pays ``reward_scale * Bernoulli(mean)``;
* **categorical**: ``reward_levels`` ``[S, A, K]`` (or ``[K]``, the same for every pair) the
  values a pair's reward can take (any finite numbers, distinct within a pair) and
  ``reward_probs`` ``[S, A, K]`` their probabilities. ``reward_scale`` is then the largest
  level of each pair and ``reward_means`` is ``None``. Bernoulli is the two-level case
  ``(0, scale)`` with probabilities ``(1 - mean, mean)``; :meth:`ARLProblem.reward_distribution`
  gives either kind in that form.

* ``reward_prior`` ``[S, A, K]`` float > 0, optional: the prior an agent uses by default,
  Dirichlet concentrations per reward level (Bernoulli: the levels ``(0, scale)``, so
  ``(beta, alpha)`` of a Beta prior on the mean).
* ``transition_prior`` ``[S, A, S]`` float > 0, optional: the agent's default Dirichlet prior
  per transition row (else the symmetric ``suggested_transition_alpha``).

Time runs ``t = 0 .. horizon-1``. With ``episode_length = L`` the state resets to
``start_state`` after every ``L`` steps; ``None`` means one continuing episode. The
transition of an episode's last step is not observed (the reset replaces it).
"""

from __future__ import annotations

from typing import NamedTuple

import attrs
import numpy as np

from arlkit.errors import ConfigError
from arlkit.limits import MAX_MAGNITUDE, MAX_PSEUDO_COUNT, MAX_REWARD_LEVELS, MAX_STEPS, check_array, check_steps, episodes_text
from arlkit.params import param, shown

__all__ = ["ARLProblem", "TaskSpec", "StepOutcome"]

_TOL = 1e-6


def _as_float_array(x, field="array"):
    try:
        return np.array(x, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{field} must be a rectangular array of numbers: {err}") from None


def _as_int_array(x, field="num_actions"):
    arr = np.array(x, dtype=object)
    if arr.size and not all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
                            for v in arr.ravel()):
        raise ConfigError(f"{field} must be a list of integers >= 1, one per state, got {shown(x)}")
    try:
        return arr.astype(np.int64)
    except OverflowError:
        raise ConfigError(f"{field} must be a list of integers >= 1, one per state, got {shown(x)}") from None


def _float_array_field(field):
    return lambda x: _as_float_array(x, field)


def _optional_float_array_field(field):
    return lambda x: None if x is None else _as_float_array(x, field)


def _check_prior(field: str, prior: np.ndarray, shape: tuple, avail: np.ndarray) -> np.ndarray:
    """A per-pair prior table of ``shape`` (first two axes ``[S, A]``): every entry of an
    available pair finite, > 0 and <= MAX_PSEUDO_COUNT. Unavailable pairs get inert 1s."""
    if prior.shape != shape:
        dims = ", ".join(map(str, shape))
        raise ConfigError(f"{field} must have shape [{dims}], got {list(prior.shape)}")
    with np.errstate(invalid="ignore"):
        ok = (prior > 0) & (prior <= MAX_PSEUDO_COUNT)  # NaN fails both
    ok |= ~avail.reshape(avail.shape + (1,) * (prior.ndim - 2))
    if not ok.all():
        where = [int(x) for x in np.argwhere(~ok)[0]]
        raise ConfigError(f"{field} must be > 0 and <= {MAX_PSEUDO_COUNT:,.0f} (arlkit.limits.MAX_PSEUDO_COUNT) "
                          f"for every available pair; {field}{where} is {shown(float(prior[tuple(where)]))}")
    out = prior.copy()
    out[~avail] = 1.0
    return out


def _bernoulli_levels(scale: np.ndarray) -> np.ndarray:
    """``[S, A, 2]`` the levels ``(0, scale)`` of Bernoulli rewards."""
    return np.stack([np.zeros_like(scale), scale], axis=-1)


def _bernoulli_probs(means: np.ndarray) -> np.ndarray:
    """``[S, A, 2]`` the probabilities ``(1 - mean, mean)`` of Bernoulli rewards."""
    return np.stack([1.0 - means, means], axis=-1)


class StepOutcome(NamedTuple):
    next_state: int
    reward: float
    observed_reward: float | None  # ``None`` is the null reward: no query was made
    episode_end: bool


@attrs.frozen(eq=False)
class TaskSpec:
    """What an agent is told about a problem: its structure, never the unknown parameters.

    Fields:
        num_states: ``S``.
        num_actions: ``[S]`` available actions per state.
        start_state: where every episode starts.
        episode_length: steps per episode, or ``None`` for one continuing episode.
        horizon: total number of real steps.
        discount: discount used for planning (returns are reported undiscounted).
        query_cost: ``c``.
        reward_scale: ``[S, A]`` the largest reward of each pair (Bernoulli: the value of a
            success).
        regular_rl: rewards are always observed and queries cost nothing (plain RL).
        known_transitions: ``[S, A, S]`` if the transitions are given to the agent, else ``None``.
        known_reward_means: ``[S, A]`` if the reward means are given to the agent, else ``None``.
        name: the environment spec.
        suggested_transition_alpha: the symmetric Dirichlet prior for unknown transitions.
        reward_prior: ``[S, A, K]`` the environment's per-pair reward prior (Dirichlet
            concentrations of the levels; Bernoulli: ``(beta, alpha)``), or ``None``.
        transition_prior: ``[S, A, S]`` the environment's per-pair Dirichlet prior, or ``None``
            (use ``suggested_transition_alpha`` everywhere).
        reward_levels: ``[S, A, K]`` the values each pair's reward can take (structure, always
            told; Bernoulli: ``(0, scale)``). ``None`` when built by hand: derived from
            ``reward_scale``.
        categorical_rewards: whether the problem's rewards are categorical (not Bernoulli).
        known_reward_probs: ``[S, A, K]`` the level probabilities if the rewards are given to
            the agent, else ``None``.
    """

    num_states: int
    num_actions: np.ndarray
    start_state: int
    episode_length: int | None
    horizon: int
    discount: float
    query_cost: float
    reward_scale: np.ndarray
    regular_rl: bool
    known_transitions: np.ndarray | None
    known_reward_means: np.ndarray | None
    name: str = ""
    suggested_transition_alpha: float = 0.5
    reward_prior: np.ndarray | None = None
    transition_prior: np.ndarray | None = None
    reward_levels: np.ndarray | None = None
    categorical_rewards: bool = False
    known_reward_probs: np.ndarray | None = None

    def __attrs_post_init__(self):
        if self.reward_levels is None:
            object.__setattr__(self, "reward_levels", _bernoulli_levels(self.reward_scale))
        if self.known_reward_probs is None and self.known_reward_means is not None:
            object.__setattr__(self, "known_reward_probs", _bernoulli_probs(self.known_reward_means))

    @property
    def max_actions(self) -> int:
        return int(self.reward_scale.shape[1])

    @property
    def num_reward_levels(self) -> int:
        """``K``: the number of reward levels of every pair (2 for Bernoulli rewards)."""
        return int(self.reward_levels.shape[2])

    def known_expected_rewards(self) -> np.ndarray | None:
        """``[S, A]`` the expected reward of each pair if the task reveals the rewards, else ``None``."""
        if self.known_reward_probs is None:
            return None
        return (self.known_reward_probs * self.reward_levels).sum(axis=-1)

    @property
    def num_episodes(self) -> int:
        L = self.episode_length or self.horizon
        return -(-self.horizon // L)

    @property
    def steps_per_episode(self) -> int:
        return self.episode_length or self.horizon

    def episode_end_at(self, t: int) -> bool:
        """Whether real step ``t`` is the last step of its episode."""
        return (t + 1) % self.steps_per_episode == 0 or t + 1 == self.horizon

    def max_episode_return(self) -> float:
        """An upper bound on one episode's earned reward: the largest scale, every step."""
        return float(self.reward_scale.max()) * self.steps_per_episode


@attrs.frozen(eq=False)
class ARLProblem:
    """A tabular ARL problem: the true environment. See the module docstring for shapes.

    Fields:
        num_actions: ``[S]`` int >= 1.
        transitions: ``[S, A, S]`` probability rows summing to 1 for available actions.
        reward_means: ``[S, A]`` Bernoulli means in [0, 1] (``None`` for categorical rewards).
        reward_scale: ``[S, A]`` >= 0 (default all 1); for categorical rewards derived, the
            largest level of each pair (if given, it must be that).
        reward_levels: ``[S, A, K]`` or ``[K]``: categorical rewards' values, finite, at most
            ``MAX_MAGNITUDE`` in size, distinct within each pair, ``K <= MAX_REWARD_LEVELS``
            (``None``: Bernoulli).
        reward_probs: ``[S, A, K]`` the probability of each level; rows sum to 1.
        start_state: in ``0..S-1`` (default 0).
        episode_length: steps per episode >= 1, or ``None`` (continuing).
        horizon: total real steps, 1..``MAX_STEPS`` (default 1).
        discount: in (0, 1] (default 1).
        query_cost: ``c`` in [0, ``MAX_MAGNITUDE``] (default 0.5).
        regular_rl: rewards always observed, no query decision (default False).
        transitions_known / rewards_known: which parts the agent is told.
        suggested_transition_alpha: the symmetric Dirichlet prior the paper used for this
            environment when transitions are unknown (agents may override it).
        reward_prior: ``[S, A, K]`` or ``None``: the per-pair reward prior an agent uses by
            default (Dirichlet concentrations of the levels; Bernoulli: ``(beta, alpha)``).
        transition_prior: ``[S, A, S]`` or ``None``: the per-pair Dirichlet prior an agent
            uses by default for unknown transitions (overrides ``suggested_transition_alpha``).
        name: the spec that built it.
    """

    num_actions: np.ndarray = attrs.field(converter=_as_int_array)
    transitions: np.ndarray = attrs.field(converter=_float_array_field("transitions"))
    reward_means: np.ndarray | None = attrs.field(default=None, converter=_optional_float_array_field("reward_means"))
    reward_scale: np.ndarray | None = attrs.field(default=None)
    start_state: int = param(0, "where every episode starts", ge=0)
    episode_length: int | None = param(None, "steps per episode (auto: one continuing episode)", kind=int, ge=1,
                                       le=MAX_STEPS, optional=True)
    horizon: int = param(1, "total real steps (arlkit.limits.MAX_STEPS at most)", ge=1, le=MAX_STEPS)
    discount: float = param(1.0, "planning discount", gt=0.0, le=1.0)
    query_cost: float = param(0.5, "the query cost c (arlkit.limits.MAX_MAGNITUDE at most)", ge=0.0,
                              le=MAX_MAGNITUDE)
    regular_rl: bool = param(False, "rewards are always observed and there is no query decision")
    transitions_known: bool = param(False, "the agent is told the transitions")
    rewards_known: bool = param(False, "the agent is told the reward means")
    suggested_transition_alpha: float = param(0.5, "the Dirichlet prior an agent uses for unknown transitions",
                                              gt=0.0, le=MAX_PSEUDO_COUNT)
    name: str = param("custom", "the spec that built it")
    reward_prior: np.ndarray | None = attrs.field(default=None, converter=_optional_float_array_field("reward_prior"))
    transition_prior: np.ndarray | None = attrs.field(default=None,
                                                      converter=_optional_float_array_field("transition_prior"))
    reward_levels: np.ndarray | None = attrs.field(default=None,
                                                   converter=_optional_float_array_field("reward_levels"))
    reward_probs: np.ndarray | None = attrs.field(default=None, converter=_optional_float_array_field("reward_probs"))

    def __attrs_post_init__(self):
        S = self.num_actions.shape[0] if self.num_actions.ndim == 1 else -1
        if self.num_actions.ndim != 1 or S < 1:
            raise ConfigError("num_actions must be a non-empty list of integers, one per state")
        if self.num_actions.min() < 1:
            raise ConfigError(f"num_actions must be >= 1 in every state, got {shown(self.num_actions.tolist())}")
        A = int(self.num_actions.max())
        # Every run copies the [S, A, S] table several times (task view, belief, model).
        check_array(self.name, "the transition table [S, A, S]", (S, A, S))
        if self.transitions.shape != (S, A, S):
            raise ConfigError(
                f"transitions must have shape [S, A, S] = [{S}, {A}, {S}], got {list(self.transitions.shape)}")
        avail = self.available_mask()
        if self.reward_levels is not None or self.reward_probs is not None:
            self._check_categorical(S, A, avail)
        else:
            self._check_bernoulli(S, A, avail)
        rows = self.transitions[avail]
        if not np.all(np.isfinite(rows)) or rows.min() < 0 or rows.max() > 1:
            raise ConfigError("transitions must be probabilities in [0, 1]")
        sums = rows.sum(axis=-1)
        if np.abs(sums - 1).max() > _TOL:
            bad = np.argwhere(np.abs(self.transitions.sum(-1) - 1) > _TOL)
            bad = [tuple(map(int, x)) for x in bad if avail[tuple(x)]]
            raise ConfigError(f"transitions: each row P(.|s,a) must sum to 1; rows (s, a) = {bad[:4]} do not")
        if self.start_state >= S:
            raise ConfigError(f"start_state must be an integer in 0..{S - 1}, got {self.start_state!r}")
        # Unavailable actions get inert entries so that kernels may index them safely.
        trans = self.transitions.copy()
        trans[~avail] = 0.0
        trans[~avail, 0] = 1.0
        object.__setattr__(self, "transitions", trans)
        if self.reward_prior is not None:
            K = self.num_reward_levels
            object.__setattr__(self, "reward_prior",
                               _check_prior("reward_prior", self.reward_prior, (S, A, K), avail))
        if self.transition_prior is not None:
            object.__setattr__(self, "transition_prior",
                               _check_prior("transition_prior", self.transition_prior, (S, A, S), avail))

    def _check_bernoulli(self, S: int, A: int, avail: np.ndarray) -> None:
        if self.reward_means is None:
            raise ConfigError("give reward_means (Bernoulli rewards) or reward_levels and reward_probs (categorical)")
        if self.reward_means.shape != (S, A):
            raise ConfigError(f"reward_means must have shape [S, A] = [{S}, {A}], got {list(self.reward_means.shape)}")
        scale = np.ones((S, A)) if self.reward_scale is None else _as_float_array(self.reward_scale, "reward_scale")
        if scale.shape != (S, A):
            raise ConfigError(f"reward_scale must have shape [{S}, {A}], got {list(scale.shape)}")
        means = self.reward_means[avail]
        if not np.all(np.isfinite(means)) or means.min() < 0 or means.max() > 1:
            raise ConfigError("reward_means must be probabilities in [0, 1]")
        if not np.all(np.isfinite(scale[avail])) or scale[avail].min() < 0 or scale[avail].max() > MAX_MAGNITUDE:
            raise ConfigError(f"reward_scale must be finite, >= 0 and <= {MAX_MAGNITUDE:,.0f} "
                              "(arlkit.limits.MAX_MAGNITUDE, so that no return overflows)")
        # Unavailable actions get inert entries so that kernels may index them safely.
        rm = self.reward_means.copy()
        rm[~avail] = 0.0
        object.__setattr__(self, "reward_means", rm)
        scale = scale.copy()
        scale[~avail] = 0.0  # so that bounds such as max_episode_return ignore absent actions
        object.__setattr__(self, "reward_scale", scale)

    def _check_categorical(self, S: int, A: int, avail: np.ndarray) -> None:
        if self.reward_levels is None or self.reward_probs is None:
            raise ConfigError("categorical rewards need both reward_levels and reward_probs")
        if self.reward_means is not None:
            raise ConfigError("give reward_means (Bernoulli rewards) or reward_levels and reward_probs "
                              "(categorical), not both")
        levels = self.reward_levels
        if levels.ndim == 1:
            check_array(self.name, "the reward levels [S, A, K]", (S, A, levels.shape[0]))
            levels = np.broadcast_to(levels, (S, A, levels.shape[0]))
        if levels.ndim != 3 or levels.shape[:2] != (S, A) or levels.shape[2] < 1:
            raise ConfigError(f"reward_levels must have shape [K] or [S, A, K] = [{S}, {A}, K] with K >= 1, "
                              f"got {list(self.reward_levels.shape)}")
        K = levels.shape[2]
        if K > MAX_REWARD_LEVELS:
            raise ConfigError(f"reward_levels has K = {K:,} levels, more than the {MAX_REWARD_LEVELS} a search tree "
                              "tells apart (arlkit.limits.MAX_REWARD_LEVELS: a query's child is keyed by the level's "
                              "index in an int8)")
        check_array(self.name, "the reward levels [S, A, K]", (S, A, K))
        on = levels[avail]
        if not np.all(np.isfinite(on)) or np.abs(on).max() > MAX_MAGNITUDE:
            raise ConfigError(f"reward_levels must be finite and at most {MAX_MAGNITUDE:,.0f} in size "
                              "(arlkit.limits.MAX_MAGNITUDE, so that no return overflows)")
        # Distinct within a pair, so that an observed reward names its level; or all equal, a
        # pair that always pays the same (nothing to learn, as a Bernoulli pair of scale 0).
        gaps = np.diff(np.sort(on, axis=-1), axis=-1)
        bad = (gaps <= 0).any(axis=-1) & ~(gaps == 0).all(axis=-1)
        if K > 1 and bad.any():
            s, a = (int(x) for x in np.argwhere(avail)[np.flatnonzero(bad)[0]])
            raise ConfigError(f"reward_levels[{s}][{a}] must be distinct values (or all the same), got "
                              f"{shown(levels[s, a].tolist())}")
        probs = self.reward_probs
        if probs.shape != (S, A, K):
            raise ConfigError(f"reward_probs must have shape [S, A, K] = [{S}, {A}, {K}], got {list(probs.shape)}")
        on = probs[avail]
        if not np.all(np.isfinite(on)) or on.min() < 0 or on.max() > 1:
            raise ConfigError("reward_probs must be probabilities in [0, 1]")
        if np.abs(on.sum(axis=-1) - 1).max() > _TOL:
            bad = [tuple(map(int, x)) for x in np.argwhere(np.abs(probs.sum(-1) - 1) > _TOL) if avail[tuple(x)]]
            raise ConfigError(f"reward_probs: each row P(level | s, a) must sum to 1; rows (s, a) = {bad[:4]} do not")
        top = np.where(avail, levels.max(axis=-1), 0.0)
        if self.reward_scale is not None:
            given = _as_float_array(self.reward_scale, "reward_scale")
            if given.shape != (S, A) or not np.array_equal(np.where(avail, given, 0.0), top):
                raise ConfigError("reward_scale is derived for categorical rewards (the largest level of each "
                                  "pair); leave it out")
        levels = levels.copy()
        levels[~avail] = 0.0
        probs = probs.copy()
        probs[~avail] = 0.0
        probs[~avail, 0] = 1.0
        object.__setattr__(self, "reward_levels", levels)
        object.__setattr__(self, "reward_probs", probs)
        object.__setattr__(self, "reward_scale", top)

    # --- structure -------------------------------------------------------------------------
    @property
    def categorical(self) -> bool:
        """Whether the rewards are categorical (given as levels), not Bernoulli."""
        return self.reward_levels is not None

    @property
    def num_reward_levels(self) -> int:
        """``K``: reward levels per pair (2 for Bernoulli rewards: ``0`` and the scale)."""
        return int(self.reward_levels.shape[2]) if self.categorical else 2

    def reward_distribution(self) -> tuple[np.ndarray, np.ndarray]:
        """``(levels [S, A, K], probs [S, A, K])`` of either kind of reward (Bernoulli: the
        levels ``(0, scale)`` with probabilities ``(1 - mean, mean)``)."""
        if self.categorical:
            return self.reward_levels.copy(), self.reward_probs.copy()
        return _bernoulli_levels(self.reward_scale), _bernoulli_probs(self.reward_means)

    def expected_rewards(self) -> np.ndarray:
        """``[S, A]`` the expected reward of each pair (0 for unavailable actions)."""
        if self.categorical:
            return (self.reward_levels * self.reward_probs).sum(axis=-1)
        return self.reward_means * self.reward_scale

    @property
    def num_states(self) -> int:
        return int(self.num_actions.shape[0])

    @property
    def max_actions(self) -> int:
        return int(self.num_actions.max())

    @property
    def steps_per_episode(self) -> int:
        return self.episode_length or self.horizon

    def available_mask(self) -> np.ndarray:
        """``[S, A]`` bool: which (state, action) pairs exist."""
        return np.arange(int(self.num_actions.max()))[None, :] < self.num_actions[:, None]

    def with_horizon(self, *, episodes: int | None = None, steps: int | None = None,
                     query_cost: float | None = None) -> "ARLProblem":
        """A copy with another number of episodes (or total steps) or query cost."""
        changes = {}
        if episodes is not None and steps is not None:
            raise ConfigError("give either episodes or steps, not both")
        if episodes is not None:
            if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
                raise ConfigError(f"episodes must be an integer >= 1, got {shown(episodes)}")
            if self.episode_length is None:
                raise ConfigError(f"{self.name} is a continuing task: give steps, not episodes")
            check_steps(self.name, int(episodes) * self.episode_length, episodes_text(episodes, self.episode_length))
            changes["horizon"] = int(episodes) * self.episode_length
        if steps is not None:
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
                raise ConfigError(f"steps must be an integer >= 1, got {shown(steps)}")
            check_steps(self.name, int(steps))
            changes["horizon"] = int(steps)
        if query_cost is not None:
            if isinstance(query_cost, bool) or not isinstance(query_cost, (int, float, np.integer, np.floating)) \
                    or not (np.isfinite(query_cost) and 0 <= query_cost <= MAX_MAGNITUDE):
                raise ConfigError(f"cost must be a number >= 0 and <= {MAX_MAGNITUDE:,.0f} (arlkit.limits.MAX_MAGNITUDE, "
                                  f"so that no return overflows), got {shown(query_cost)}")
            changes["query_cost"] = float(query_cost)
        return attrs.evolve(self, **changes)

    def task(self) -> TaskSpec:
        """The agent's view: structure and the parts it is told, never hidden parameters."""
        return TaskSpec(
            num_states=self.num_states,
            num_actions=self.num_actions.copy(),
            start_state=int(self.start_state),
            episode_length=self.episode_length,
            horizon=int(self.horizon),
            discount=float(self.discount),
            query_cost=0.0 if self.regular_rl else float(self.query_cost),
            reward_scale=self.reward_scale.copy(),
            regular_rl=bool(self.regular_rl),
            known_transitions=self.transitions.copy() if self.transitions_known else None,
            known_reward_means=self.reward_means.copy() if self.rewards_known and not self.categorical else None,
            name=self.name,
            suggested_transition_alpha=float(self.suggested_transition_alpha),
            reward_prior=None if self.reward_prior is None else self.reward_prior.copy(),
            transition_prior=None if self.transition_prior is None else self.transition_prior.copy(),
            reward_levels=self.reward_distribution()[0],
            categorical_rewards=self.categorical,
            known_reward_probs=self.reward_distribution()[1] if self.rewards_known else None,
        )

    # --- dynamics --------------------------------------------------------------------------
    def step(self, t: int, state: int, query: bool, action: int, rng: np.random.Generator) -> StepOutcome:
        """One real step at time ``t``. ``rng`` is the environment's own generator."""
        if not 0 <= action < self.num_actions[state]:
            raise ConfigError(
                f"action {action} is not available in state {state} (allowed 0..{self.num_actions[state] - 1})")
        if self.categorical:  # one uniform draw, as for a Bernoulli reward
            probs = self.reward_probs[state, action]
            level = int(np.searchsorted(np.cumsum(probs), rng.random() * probs.sum(), side="right"))
            reward = float(self.reward_levels[state, action, min(level, probs.shape[0] - 1)])
        else:
            reward = float(self.reward_scale[state, action]) * float(rng.random() < self.reward_means[state, action])
        episode_end = (t + 1) % self.steps_per_episode == 0 or t + 1 == self.horizon  # as TaskSpec.episode_end_at
        row = self.transitions[state, action]
        drawn = int(np.searchsorted(np.cumsum(row), rng.random() * row.sum(), side="right"))
        drawn = min(drawn, self.num_states - 1)
        next_state = int(self.start_state) if episode_end else drawn
        observed = reward if (query or self.regular_rl) else None
        return StepOutcome(next_state, reward, observed, bool(episode_end))
