"""Every agent of templar (the baselines and the capability agents) inside any Python loop.

    env = gymnasium.make("templar/Navigation-v0", action="continuous")
    agent = templar.agents.make("complex", library)
    obs, info = env.reset(seed=0)
    while True:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
        if terminated or truncated:
            break

``act`` reads the observation and the env's ``info`` (position, goal, guidance; the world on
reset) and returns ``[heading, speed]``, or an index of ``Discrete(17)`` for
``make(..., discrete=True)`` (the nearest of the 17 actions).
"""

from __future__ import annotations

from typing import Any

from . import _core
from ._core import Agent

__all__ = ["Agent", "make", "names"]


def names() -> list[str]:
    """The names ``make`` knows."""
    return list(_core.agent_names())


def make(name: str, library: _core.Library | None = None, spec: Any = None, discrete: bool = False) -> Agent:
    """The agent ``name`` (see ``names()``); the capability agents act from ``library``, and
    ``orca`` and ``replan`` need ``NavigationEnv(privileged=True)``."""
    return Agent(name, library, spec, discrete)
