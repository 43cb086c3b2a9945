"""``NavigationVectorEnv``: N templar worlds stepped together in Rust.

The worlds step in parallel (rayon, with the GIL released) and their observations are written
into one ``(N, 32)`` float32 array: no Python object per world. Autoreset is gymnasium's
``NEXT_STEP``: the step after a world's episode ended resets that world, ignores its action,
and returns its first observation with reward 0 and both flags false.

World ``i`` after ``reset(seed=s)`` plays the worlds of a single ``NavigationEnv`` reset with
seed ``s + i``, so the vector env equals N single envs step for step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from .env import action_space, observation_space

__all__ = ["NavigationVectorEnv"]


class NavigationVectorEnv(VectorEnv[Any, Any, Any]):
    """``num_envs`` navigation worlds; the arguments are those of ``templar.NavigationEnv``
    (ranges observations only).

    ``infos`` holds arrays of length N: ``world_seed``, ``step``, ``collisions``,
    ``path_length``, ``optimal_length`` (``L*``) and ``success``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        spec: Any = None,
        reward: dict[str, float] | None = None,
        action: str = "discrete",
        max_steps: int | None = None,
    ) -> None:
        self._kwargs = dict(
            num_envs=num_envs,
            spec=spec.to_dict() if isinstance(spec, _core.Spec) else spec,
            reward=reward,
            action=action,
            max_steps=max_steps,
        )
        self._core = _core.VectorCore(num_envs, spec, reward, max_steps)
        self.num_envs = num_envs
        self._continuous = action == "continuous"
        self.single_observation_space = observation_space(_core.NavCore(spec).rays, "ranges")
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
        return self._core.reset(seeds, world)

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """One step of every world: ``(observations, rewards, terminations, truncations,
        infos)`` as arrays of length N."""
        if self._continuous:
            return self._core.step_continuous(np.ascontiguousarray(actions, dtype=np.float32))
        return self._core.step_discrete(np.ascontiguousarray(actions, dtype=np.int64))

    def __getstate__(self) -> dict[str, Any]:
        return {"kwargs": self._kwargs}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])  # type: ignore[misc]
