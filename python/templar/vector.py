"""``NavigationVectorEnv``: N templar worlds stepped together in Rust.

The worlds step in parallel (rayon, with the GIL released) and their observations are written
into one ``(N, 32)`` float32 array: no Python object per world. Autoreset is gymnasium's
``NEXT_STEP``: the step after a world's episode ended resets that world, ignores its action,
and returns its first observation with reward 0 and both flags false.

World ``i`` after ``reset(seed=s)`` plays the worlds of a single ``NavigationEnv`` reset with
seed ``s + i``, so the vector env equals N single envs step for step. ``observation="dict"``
gives the single env's Dict observation batched (``ranges`` (N, 32), ``goal_direction``
(N, 2), ``goal_distance`` (N, 1)), computed on the batch; ``render_mode="rgb_array"`` renders
every world.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from .env import action_space, init_args, observation_space

__all__ = ["NavigationVectorEnv"]


class NavigationVectorEnv(VectorEnv[Any, Any, Any]):
    """``num_envs`` navigation worlds; the arguments are those of ``templar.NavigationEnv``
    (ranges observations only).

    ``infos`` holds arrays of length N: ``world_seed``, ``step``, ``collisions``,
    ``path_length``, ``optimal_length`` (``L*``), ``success``, ``static_distance``, and
    ``position``, ``goal``, ``guidance`` (N x 2); each key ``k`` with its mask ``_k`` (which
    worlds have it: all of them, at every step), as gymnasium's vector envs lay infos out.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        num_envs: int,
        spec: Any = None,
        reward: dict[str, float] | None = None,
        observation: str = "ranges",
        action: str = "discrete",
        max_steps: int | None = None,
        render_mode: str | None = None,
        render_size: int = 400,
    ) -> None:
        self._kwargs = init_args(
            spec, render_mode, num_envs=num_envs, reward=reward, observation=observation, action=action,
            max_steps=max_steps, render_size=render_size,
        )
        self._core = _core.VectorCore(num_envs, spec, reward, max_steps)
        self.num_envs = num_envs
        self._continuous = action == "continuous"
        self._dict_obs = observation == "dict"
        self.render_mode = render_mode
        self.render_size = render_size
        self.single_observation_space = observation_space(_core.NavCore(spec).rays, observation)
        self.single_action_space = action_space(action)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._seeded = False

    def reset(
        self,
        *,
        seed: int | list[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Resets every world: ``seed`` (int: world ``i`` gets ``seed + i``; or one per world)
        restarts the sequences of worlds, None goes on to each world's next one;
        ``options={"world": ...}`` plays one world (a seed or GeoJSON dict) everywhere."""
        if seed is None and not self._seeded:
            seed = int(np.random.SeedSequence().generate_state(1, np.uint64)[0] >> np.uint64(1))
        seeds: list[int] | None
        if seed is None:
            seeds = None
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
        self._seeded = True
        world = (options or {}).get("world")
        ranges, infos = self._core.reset(seeds, world)
        return self._observation(ranges, infos), self._masked(infos)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """One step of every world: ``(observations, rewards, terminations, truncations,
        infos)`` as arrays of length N."""
        if self._continuous:
            out = self._core.step_continuous(np.ascontiguousarray(actions, dtype=np.float32))
        else:
            out = self._core.step_discrete(np.ascontiguousarray(actions, dtype=np.int64))
        ranges, rewards, terminated, truncated, infos = out
        return self._observation(ranges, infos), rewards, terminated, truncated, self._masked(infos)

    def render(self) -> tuple[Any, ...] | None:
        """Every world's frame (``render_mode="rgb_array"``), as ``NavigationEnv.render``."""
        if self.render_mode != "rgb_array":
            return None
        return tuple(self._core.render(self.render_size))

    def _observation(self, ranges: Any, infos: dict[str, Any]) -> Any:
        """The batch of observations: the ranges, or the Dict of ``NavigationEnv`` (the straight
        line to the goal where the static map has no path)."""
        if not self._dict_obs:
            return ranges
        distance = infos["static_distance"].astype(np.float32)
        direction = infos["guidance"].astype(np.float32)
        lost = ~np.isfinite(distance)
        if lost.any():
            offset = (infos["goal"] - infos["position"])[lost]
            straight = np.hypot(offset[:, 0], offset[:, 1])
            distance[lost] = straight
            safe = np.where(straight > 0, straight, 1.0)[:, None]
            direction[lost] = np.where(straight[:, None] > 0, offset / safe, 0.0)
        return {"ranges": ranges, "goal_direction": direction, "goal_distance": distance[:, None]}

    def _masked(self, infos: dict[str, Any]) -> dict[str, Any]:
        """``infos`` with gymnasium's ``_key`` masks: every world has every key."""
        present = np.ones(self.num_envs, dtype=np.bool_)
        present.flags.writeable = False
        infos.update({f"_{key}": present for key in list(infos)})
        return infos

    def __getstate__(self) -> dict[str, Any]:
        return {"kwargs": self._kwargs}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])  # type: ignore[misc]
