"""``templar/Grid-v0``: one agent in one world of the grid domain (crates/templar-grid), as a
Gymnasium environment; each step is templar-grid's own simulation in Rust.

Worlds are rooms, corridors and doors (16x16 to 64x64 cells) with obstacles that random-walk on
the free cells. The agent moves with slip (perpendicular or not at all, hidden from it): the
domain whose local structure has known classes, the ground truth for perception.

Observation
    ``Box(0, 1, (25,), float32)``: the world-aligned occupancy of the 5x5 cells around the
    agent (row by row, 1 = wall or obstacle).

Action
    ``Discrete(5)``: East, North, West, South, wait.

Reward (``reward={...}`` sets any part; the defaults below)
    ``progress * (d_before - d_after) - collision * collided + goal * reached - step``, where
    ``d`` is the BFS distance to the goal on the static map in cells: ``progress=1.0``,
    ``collision=1.0``, ``goal=10.0``, ``step=0.0``.

Episode end
    ``terminated`` on the goal cell; ``truncated`` at ``eval.step_factor * L*`` steps (or
    ``max_steps``).

Info
    ``world_seed``, ``step``, ``step_cap``, ``optimal_length`` (``L*``, BFS in the snapshot),
    ``collisions``, ``success``, ``position``, ``goal`` (cells), ``static_distance``.

Rendering
    ``render_mode="rgb_array"``: ``render()`` gives ``(height * render_cell, width * render_cell,
    3)`` uint8, North up: walls dark, the cells visited blue, the goal green, the obstacles red,
    the agent dark blue.

Worlds
    ``reset(seed=s)`` plays world ``episode_world_seed(s, 0)`` and each later ``reset()`` the
    next one drawn from ``s``; ``options={"world": n}`` plays world ``n``.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _core, errors

__all__ = ["GridEnv"]


class GridEnv(gymnasium.Env[Any, Any]):
    """One agent in one grid world; see the module documentation for spaces and reward.

    Args:
        spec: a dict of templar-grid's ``GridSpec`` schema (``map``, ``agent``, ``eval``...).
        reward: any of ``progress``, ``collision``, ``goal``, ``step``.
        max_steps: replaces the step cap.
        render_mode: ``None`` or ``"rgb_array"``.
        render_cell: pixels per cell side in a frame (1 to 64).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        spec: dict[str, Any] | None = None,
        reward: dict[str, float] | None = None,
        max_steps: int | None = None,
        render_mode: str | None = None,
        render_cell: int = 8,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            message = f'render_mode must be None or "rgb_array", not {render_mode!r}'
            raise errors.SpecError(message, "render_mode")
        self._kwargs = dict(spec=spec, reward=reward, max_steps=max_steps, render_mode=render_mode, render_cell=render_cell)
        self._core = _core.GridCore(spec, reward, max_steps)
        self.render_mode = render_mode
        self.render_cell = render_cell
        self.observation_space = spaces.Box(0.0, 1.0, (25,), dtype=np.float32)
        self.action_space = spaces.Discrete(5)
        self._base: int | None = None
        self._k = 0
        self._world = 0
        self._actions: list[int] = []

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Starts an episode: ``seed`` reseeds the sequence of worlds; ``options={"world": n}``
        plays world ``n``."""
        super().reset(seed=seed)
        if seed is not None:
            self._base, self._k = seed, 0
        elif self._base is None:
            self._base, self._k = int(self.np_random.integers(2**63)), 0
        world = (options or {}).get("world")
        self._world = int(world) if world is not None else _core.episode_world_seed(self._base, self._k)
        self._k += 1
        self._actions = []
        return self._core.reset(self._world)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """One step: ``(observation, reward, terminated, truncated, info)``."""
        out = self._core.step(int(action))
        self._actions.append(int(action))
        return out

    def render(self) -> np.ndarray[Any, Any] | None:
        """The frame (``render_mode="rgb_array"``): walls, the cells visited, the goal, the
        obstacles now and the agent."""
        if self.render_mode != "rgb_array":
            return None
        return self._core.render(self.render_cell)

    def __getstate__(self) -> dict[str, Any]:
        # The world follows from its seed and the slip from the world: replaying the actions
        # restores the episode exactly.
        return {
            "kwargs": self._kwargs,
            "np_random": self.np_random.bit_generator.state if self._np_random is not None else None,
            "base": self._base,
            "k": self._k,
            "world": self._world,
            "actions": self._actions if self._base is not None else None,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])  # type: ignore[misc]
        if state["np_random"] is not None:
            self.np_random = np.random.Generator(np.random.PCG64())
            self.np_random.bit_generator.state = state["np_random"]
        self._base, self._k, self._world = state["base"], state["k"], state["world"]
        if state["actions"] is not None:
            self._core.reset(self._world)
            for a in state["actions"]:
                self.step(a)
