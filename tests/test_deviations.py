"""docs/deviations.md lists every planner and heuristic key whose default the paper does not fix
(issue 21, item 5). The keys come from the registry, so a key added to a planner, a part or a
preset fails here until the table says what it is and why."""

import re
from pathlib import Path

import pytest

from arlkit import make_problem
from arlkit.registry import get_registry
from arlkit.resolved import run_config

ROOT = Path(__file__).resolve().parents[1]
DEVIATIONS = ROOT / "docs" / "deviations.md"
AGENTS = ["bamcp", "bamcp-paper", "bamcp++", "bamcp++-paper", "mcch", "first-n"]
#: The keys whose value the paper fixes, with the words that fix it (docs/deviations.md repeats
#: them above its table). The part slots name the algorithm's parts; ``transitions`` follows the
#: problem; ``query`` is the heuristic itself.
FROM_THE_PAPER = {
    "selection": "UCB: argmax Q + u sqrt(log N / n) (Section 3)",
    "backup": "A simple average over all trajectories is computed",
    "expansion": "exactly one child node is added per simulation (BAMCP); Delayed Tree Expansion (BAMCP++)",
    "rollout": "a rollout policy, trained by running Q-learning ... SoftMax; Episodic Rollouts (BAMCP++)",
    "rewards": "Beta(0.5,0.5) priors over arm parameters",
    "reward_alpha": "Beta(0.5,0.5) (auto = 0.5)",
    "reward_beta": "Beta(0.5,0.5) (auto = 0.5)",
    "transitions": "the prior the problem states (Dirichlet(0.5) on Late Fork, the generating prior's 0.2)",
    "query": "the heuristic: First-N or MCCH (Section 3.5)",
}


def _flat(config: dict, prefix=""):
    for key, value in config.items():
        if isinstance(value, dict):
            yield from _flat(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def spec_keys(agent: str, env: str = "late-fork:n=2") -> dict[str, object]:
    """The keys of ``agent`` as a spec writes them (``u``, ``k``, ``temperature``; a part's own
    slot by its name: ``selection``), with their resolved defaults, from the registry."""
    reg = get_registry()
    resolved = run_config(reg.config("environment", env), reg.config("agent", agent), make_problem(env), reg)
    keys = {}
    for path, value in _flat(resolved["agent"]):
        parts = path.split(".")
        if parts == ["name"]:
            continue
        if parts[0] == "parts":
            key = parts[1] if parts[-1] == "name" else parts[-1]
        else:
            key = parts[-1]
        keys[key] = value
    return keys


def listed_keys(text: str | None = None) -> set[str]:
    """The keys in the first column of docs/deviations.md's key table (or of ``text``)."""
    text = DEVIATIONS.read_text() if text is None else text
    table = text.split("## Planner and heuristic keys", 1)[1].split("\n## ", 1)[0]
    return set(re.findall(r"^\| `([a-z_]+)` \|", table, re.M))


@pytest.mark.parametrize("agent", AGENTS)
def test_every_key_the_paper_does_not_fix_is_in_the_deviations_table(agent):
    keys = spec_keys(agent)
    assert len(keys) >= 8, keys  # the registry answered with real keys
    missing = sorted(k for k in keys if k not in FROM_THE_PAPER and k not in listed_keys())
    assert not missing, f"{agent}: docs/deviations.md does not list {missing}"


def test_the_table_lists_no_key_that_does_not_exist():
    """A key renamed or removed must leave the table too (else the table misleads)."""
    known = set().union(*(spec_keys(a) for a in AGENTS))
    stale = sorted(listed_keys() - known)
    assert not stale, f"docs/deviations.md lists keys no planner has: {stale}"


def test_the_check_can_fail():
    """Drop a row and its key is no longer listed."""
    text = DEVIATIONS.read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `temperature` |"))
    assert "temperature" in spec_keys("bamcp++") and "temperature" in listed_keys(text)
    assert "temperature" not in listed_keys(text.replace(row + "\n", ""))


def test_foundation_links_the_deviations_page():
    assert "(deviations.md)" in (ROOT / "docs" / "foundation.md").read_text()
