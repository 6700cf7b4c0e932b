"""Agents that act step by step (roblm.env): expert, random, llm, or any agent from outside (`module:Class`, or a
name an installed package registers in the entry-point group `roblm.agents`), named by path as planners are."""
from __future__ import annotations

AGENTS = {
    "expert": "roblm.planners.agents.expert:ExpertAgent",
    "random": "roblm.planners.agents.random_agent:RandomAgent",
    "llm": "roblm.planners.agents.llm:LLMAgent",
}
ENTRY_POINTS = "roblm.agents"


class AgentNotFound(ValueError):
    """An agent name or `module:Class` that names no agent class (an option error: checked before work)."""


def agent_class(name: str):
    """The class an agent name, an entry point or `module:Class` names; AgentNotFound says why not."""
    from roblm.planners import named_class
    from roblm.planners.agents.base import Agent
    return named_class(name, AGENTS, ENTRY_POINTS, Agent, "agent", AgentNotFound)


def make_agent(cfg, world=None):
    return agent_class(cfg.planner)(cfg, world)
