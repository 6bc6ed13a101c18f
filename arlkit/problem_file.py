"""Problem files: a tabular ARL problem written as TOML or JSON (format in
docs/foundation.md#problem-files-toml-or-json), its fields validated like every config
(:class:`ProblemFile`) and read without blocking or reading past
:data:`arlkit.limits.MAX_PROBLEM_FILE_BYTES` (:func:`load_problem`)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import attrs
import numpy as np

from arlkit.errors import ConfigError
from arlkit.inputs import open_input
from arlkit.limits import (MAX_MAGNITUDE, MAX_PROBLEM_FILE_BYTES, MAX_PSEUDO_COUNT, MAX_STEPS, check_array,
                           check_steps, episodes_text)
from arlkit.params import REQUIRED, param
from arlkit.problem import ARLProblem
from arlkit.spec import config_from_data

__all__ = ["ProblemFile", "load_problem"]

_TABLE = "the transition table [S, A, S]"


def _pad(rows, num_actions, fill, field):
    """Pad each state's per-action list to ``A`` entries; a state must list one entry per
    available action (``num_actions[s]``), or ``A`` entries (the extra ones are ignored)."""
    if len(rows) != len(num_actions):
        raise ConfigError(f"file: {field} must be a list with one entry per state ({len(num_actions)} states), "
                          f"got {len(rows)}")
    width = max(num_actions)
    out = []
    for s, row in enumerate(rows):
        if len(row) not in (num_actions[s], width):
            raise ConfigError(f"file: {field}[{s}] must list one entry per action of state {s} "
                              f"(num_actions[{s}] = {num_actions[s]}), got {len(row)}")
        out.append(list(row) + [fill] * (width - len(row)))
    return out


def _file_param(*args, **kwargs):
    return param(*args, written_in="file", **kwargs)


@attrs.frozen
class ProblemFile:
    """The fields of a problem file (TOML or JSON), validated like every config, by
    :func:`arlkit.param` (format in docs/foundation.md#problem-files-toml-or-json).

    Fields (default):
        num_actions: one integer >= 1 per state (required).
        transitions: ``transitions[s][a]`` lists the ``S`` probabilities ``P(. | s, a)`` (required).
        reward_means: ``reward_means[s][a]``, the Bernoulli mean, in [0, 1] (required for
            Bernoulli rewards).
        reward_scale: ``reward_scale[s][a]`` in [0, ``MAX_MAGNITUDE``] (1 everywhere).
        reward_levels: categorical rewards instead: the ``K`` values any pair's reward can take
            (distinct, at most ``MAX_MAGNITUDE`` in size), with
        reward_probs: ``reward_probs[s][a]`` lists the ``K`` probabilities of the levels.
        reward_prior: ``reward_prior[s][a]`` lists the ``K`` Dirichlet concentrations an agent
            uses by default (categorical rewards; 0.5 where not given).
        start_state: the state every episode starts in (0).
        episode_length: steps per episode (none: one continuing episode).
        episodes, steps: the number of episodes (needs ``episode_length``) or of steps; at
            most one (one episode, or 1 step).
        discount: the planning discount, in (0, 1] (1.0).
        query_cost: ``c``, in [0, ``MAX_MAGNITUDE``] (0.5).
        regular_rl, transitions_known, rewards_known: (false).
        transition_prior_alpha: the symmetric Dirichlet prior an agent uses by default for
            unknown transitions (0.5).
        reward_prior_alpha, reward_prior_beta: ``[s][a]``, the Beta prior an agent uses by
            default for each pair's reward mean (pseudo-counts of successes and failures,
            each > 0; 0.5 where not given).
        transition_prior: ``[s][a]`` lists the ``S`` Dirichlet pseudo-counts of the row
            ``(s, a)``, the prior an agent uses by default (instead of
            ``transition_prior_alpha``; give one or the other).
        name: the problem's name (the file's stem).

    Per-state lists list one entry per available action of the state (``num_actions[s]``),
    or ``A`` entries of which the extra ones are ignored.
    """

    component_name = "file"  # names the fields in error messages; not a registered component

    num_actions: tuple = _file_param(REQUIRED, "one integer >= 1 per state", kind="ints", ge=1)
    transitions: tuple = _file_param(REQUIRED, "transitions[s][a] = the S probabilities P(. | s, a)",
                                     kind="floats3")
    reward_means: tuple | None = _file_param(None, "reward_means[s][a] in [0, 1] (Bernoulli rewards)", kind="floats2",
                                             optional=True)
    reward_scale: tuple | None = _file_param(None, "reward_scale[s][a] (1 everywhere)", kind="floats2", ge=0.0,
                                             le=MAX_MAGNITUDE, optional=True)
    start_state: int = _file_param(0, "the state every episode starts in", ge=0)
    episode_length: int | None = _file_param(None, "steps per episode (none: one continuing episode)", kind=int,
                                             ge=1, le=MAX_STEPS, optional=True)
    episodes: int | None = _file_param(None, "number of episodes", kind=int, ge=1, le=MAX_STEPS, optional=True)
    steps: int | None = _file_param(None, "number of steps", kind=int, ge=1, le=MAX_STEPS, optional=True)
    discount: float = _file_param(1.0, "the planning discount", gt=0.0, le=1.0)
    query_cost: float = _file_param(0.5, "the query cost c", ge=0.0, le=MAX_MAGNITUDE)
    regular_rl: bool = _file_param(False, "rewards always observed, no query decision")
    transitions_known: bool = _file_param(False, "the agent is told the transitions")
    rewards_known: bool = _file_param(False, "the agent is told the reward means")
    transition_prior_alpha: float | None = _file_param(None, "the symmetric Dirichlet prior an agent uses for "
                                                             "unknown transitions (0.5)", kind=float, gt=0.0,
                                                       le=MAX_PSEUDO_COUNT, optional=True)
    reward_prior_alpha: tuple | None = _file_param(None, "reward_prior_alpha[s][a]: the Beta prior's successes "
                                                         "(0.5)", kind="floats2", gt=0.0, le=MAX_PSEUDO_COUNT,
                                                   optional=True)
    reward_prior_beta: tuple | None = _file_param(None, "reward_prior_beta[s][a]: the Beta prior's failures (0.5)",
                                                  kind="floats2", gt=0.0, le=MAX_PSEUDO_COUNT, optional=True)
    transition_prior: tuple | None = _file_param(None, "transition_prior[s][a] = the S Dirichlet pseudo-counts "
                                                       "of row (s, a)", kind="floats3", gt=0.0,
                                                 le=MAX_PSEUDO_COUNT, optional=True)
    name: str | None = _file_param(None, "the problem's name (the file's stem)", kind=str, optional=True)
    reward_levels: tuple | None = _file_param(None, "categorical rewards: the K values a reward can take",
                                              kind="floats", optional=True)
    reward_probs: tuple | None = _file_param(None, "reward_probs[s][a] = the K probabilities of the levels",
                                             kind="floats3", optional=True)
    reward_prior: tuple | None = _file_param(None, "reward_prior[s][a] = the K Dirichlet concentrations (0.5)",
                                             kind="floats3", gt=0.0, le=MAX_PSEUDO_COUNT, optional=True)

    def __attrs_post_init__(self):
        # Before anything is padded or copied: a 90-byte file may ask for a huge table.
        check_array("file", _TABLE, (len(self.num_actions), max(self.num_actions), len(self.num_actions)))
        if self.episodes is not None and self.steps is not None:
            raise ConfigError("file: give episodes or steps, not both")
        if self.episodes is not None and self.episode_length is None:
            raise ConfigError("file: episodes needs episode_length")
        if self.episodes is not None:
            check_steps("file", self.horizon, episodes_text(self.episodes, self.episode_length))
        categorical = self.reward_levels is not None or self.reward_probs is not None
        if categorical:
            if self.reward_levels is None or self.reward_probs is None:
                raise ConfigError("file: categorical rewards need both reward_levels and reward_probs")
            check_array("file", "the reward levels [S, A, K]",
                        (len(self.num_actions), max(self.num_actions), len(self.reward_levels)))
            extra = [k for k in ("reward_means", "reward_scale", "reward_prior_alpha", "reward_prior_beta")
                     if getattr(self, k) is not None]
            if extra:
                raise ConfigError(f"file: {extra[0]} is for Bernoulli rewards; with reward_levels give reward_probs "
                                  f"(and reward_prior)")
        else:
            if self.reward_means is None:
                raise ConfigError("file: give reward_means (Bernoulli rewards) or reward_levels and reward_probs "
                                  "(categorical rewards)")
            if self.reward_prior is not None:
                raise ConfigError("file: reward_prior is for categorical rewards (reward_levels); for Bernoulli "
                                  "rewards give reward_prior_alpha and reward_prior_beta")
        if self.transition_prior is not None and self.transition_prior_alpha is not None:
            raise ConfigError("file: give transition_prior (per row) or transition_prior_alpha (every row), not both")

    @property
    def horizon(self) -> int:
        if self.episodes is not None:
            return self.episodes * self.episode_length
        return self.steps if self.steps is not None else (self.episode_length or 1)

    def _per_level(self, table, key: str, fill: list) -> list:
        """``table[s][a]`` (a list of ``K`` numbers per pair) padded to ``[S, A, K]``."""
        K = len(self.reward_levels)
        for s, per_action in enumerate(table):
            for a, row in enumerate(per_action):
                if len(row) != K:
                    raise ConfigError(f"file: {key}[{s}][{a}] must list K = {K} values, one per reward level, "
                                      f"got {len(row)}")
        return _pad(table, list(self.num_actions), fill, key)

    def problem(self, default_name: str = "file") -> ARLProblem:
        na = list(self.num_actions)
        S = len(na)
        for s, per_action in enumerate(self.transitions):
            for a, row in enumerate(per_action):
                if len(row) != S:
                    raise ConfigError(f"file: transitions[{s}][{a}] must list S = {S} probabilities, got {len(row)}")
        means = scale = levels = probs = reward_prior = None
        if self.reward_levels is not None:
            K = len(self.reward_levels)
            levels = np.array(self.reward_levels, dtype=np.float64)
            probs = np.array(self._per_level(self.reward_probs, "reward_probs", [1.0] + [0.0] * (K - 1)),
                             dtype=np.float64)
            if self.reward_prior is not None:
                reward_prior = np.array(self._per_level(self.reward_prior, "reward_prior", [1.0] * K),
                                        dtype=np.float64)
        else:
            means = np.array(_pad(self.reward_means, na, 0.0, "reward_means"), dtype=np.float64)
        if self.reward_scale is not None:
            scale = np.array(_pad(self.reward_scale, na, 1.0, "reward_scale"), dtype=np.float64)
        trans = np.array(_pad(self.transitions, na, [1.0] + [0.0] * (S - 1), "transitions"), dtype=np.float64)
        if self.reward_prior_alpha is not None or self.reward_prior_beta is not None:
            tables = [np.full(means.shape, 0.5) if t is None else np.array(_pad(t, na, 1.0, key), dtype=np.float64)
                      for key, t in (("reward_prior_beta", self.reward_prior_beta),
                                     ("reward_prior_alpha", self.reward_prior_alpha))]
            reward_prior = np.stack(tables, axis=-1)  # the levels (0, scale): (failures, successes)
        transition_prior = None
        if self.transition_prior is not None:
            for s, per_action in enumerate(self.transition_prior):
                for a, row in enumerate(per_action):
                    if len(row) != S:
                        raise ConfigError(f"file: transition_prior[{s}][{a}] must list S = {S} pseudo-counts, "
                                          f"got {len(row)}")
            transition_prior = np.array(_pad(self.transition_prior, na, [1.0] * S, "transition_prior"),
                                        dtype=np.float64)
        alpha = 0.5 if self.transition_prior_alpha is None else self.transition_prior_alpha
        return ARLProblem(num_actions=na, transitions=trans, reward_means=means, reward_scale=scale,
                          start_state=self.start_state, episode_length=self.episode_length, horizon=self.horizon,
                          discount=self.discount, query_cost=self.query_cost, regular_rl=self.regular_rl,
                          transitions_known=self.transitions_known, rewards_known=self.rewards_known,
                          suggested_transition_alpha=alpha, reward_prior=reward_prior,
                          transition_prior=transition_prior, reward_levels=levels, reward_probs=probs,
                          name=default_name if self.name is None else self.name)


def _unique_keys(pairs):
    """A JSON object, refusing a key given twice (``json`` would keep the last silently)."""
    out = {}
    for key, value in pairs:
        if key in out:
            raise ConfigError(f"key {key!r} is given twice in one object")
        out[key] = value
    return out


def _read_text(path: Path) -> str:
    name = path.name if path.name.isprintable() else repr(path.name)
    try:
        if not path.exists():
            raise ConfigError(f"file: no such file {str(path)!r}")
        if not path.is_file():
            raise ConfigError(f"file: {str(path)!r} is not a regular file")
        with open_input(path, "file:") as f:  # also when it became a FIFO since the check
            raw = f.read(MAX_PROBLEM_FILE_BYTES + 1)
    except (OSError, ValueError) as err:
        if isinstance(err, ConfigError):
            raise
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise ConfigError(f"file: cannot read {str(path)!r}: {reason}") from None
    if len(raw) > MAX_PROBLEM_FILE_BYTES:
        raise ConfigError(f"file: {name} is larger than {MAX_PROBLEM_FILE_BYTES // 2**20} MiB, the most arlkit "
                          f"reads (arlkit.limits.MAX_PROBLEM_FILE_BYTES; parsing takes up to 20 times a file's size)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"file: {name} is not UTF-8 text (byte {err.start} is {raw[err.start]:#04x})") from None


def load_problem(path: str | Path) -> ARLProblem:
    """Load a tabular ARL problem from a TOML or JSON file (format: :class:`ProblemFile`)."""
    if not str(path):
        raise ConfigError("file: give the problem file's path: file:path=PROBLEM.toml")
    path = Path(path)
    text = _read_text(path)
    kind = "TOML" if path.suffix.lower() == ".toml" else "JSON"
    name = path.name if path.name.isprintable() else repr(path.name)  # the error stays one line
    try:
        data = tomllib.loads(text) if kind == "TOML" else json.loads(text, object_pairs_hook=_unique_keys)
    except ConfigError as err:
        raise ConfigError(f"file: {name} is not valid {kind}: {err}") from None
    except RecursionError:
        raise ConfigError(f"file: {name} is nested too deeply to read as {kind}") from None
    except ValueError as err:  # the decoders' errors, and Python's limit on digits in an integer
        reason = ("a number has more than 4300 digits" if "integer string conversion" in str(err)
                  else str(err).splitlines()[0] if str(err) else type(err).__name__)
        raise ConfigError(f"file: {name} is not valid {kind}: {reason}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"file: {name} must hold one object (a table of fields)")
    try:
        return config_from_data(ProblemFile, data, owner="file").problem(default_name=path.stem)
    except ConfigError as err:
        raise ConfigError(f"file: {name}: {str(err).removeprefix('file: ')}") from None
