"""The agent interface and the belief-building helpers shared by agents."""

from arlkit.agents.base import Agent, Decision, BeliefAgentConfig, build_belief

__all__ = ["Agent", "Decision", "BeliefAgentConfig", "build_belief"]
