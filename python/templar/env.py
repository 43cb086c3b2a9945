"""``templar/Navigation-v0``: one agent in one templar world, as a Gymnasium environment.

Each step runs templar-nav's own simulation in Rust: the obstacles do one step of their random
walk, then the agent's noisy move is applied against their new positions (collisions block the
move and are counted), and the 32-ray ring is scanned. It is the episode loop of
``templar episode`` cut open at the controller's call.

Observation
    ``Box(0, 1, (32,), float32)``: the normalised ranges; ray ``i`` points at ``2 pi i / 32``
    counter-clockwise from East (1 = nothing within the sensor range). With
    ``observation="dict"``: ``{"ranges", "goal_direction", "goal_distance"}``, the direction
    (unit vector) and length of the shortest path to the goal on the static map (walls only),
    the guidance a global planner gives a local planner; the straight line where none exists.

Action
    ``Discrete(17)``: heading ``2 pi a / 16`` at full speed for ``a < 16``, ``16`` waits.
    With ``action="continuous"``: ``Box([-2 pi, 0], [2 pi, 1], float32)``, a heading in radians
    (counter-clockwise from East) and a speed as a fraction of the full step.

Reward (``reward={...}`` sets any part; the defaults below)
    ``progress * (d_before - d_after) - collision * collided + goal * reached - step``, where
    ``d`` is the static shortest-path distance to the goal: ``progress=1.0`` per metre,
    ``collision=1.0`` per collision step, ``goal=10.0`` once, ``step=0.0`` per step.

Episode end
    ``terminated`` when the agent's centre is within ``episode.goal_radius`` of the goal;
    ``truncated`` at the step cap ``ceil(cap_factor * L* / step_length) + cap_extra`` (or
    ``max_steps``).

Info
    ``optimal_length`` (``L*``, the shortest path in the stationary snapshot), ``path_length``
    (``L``), ``collisions``, ``blocked_steps``, ``struck_steps``, ``world_seed``, ``step``,
    ``step_cap``, ``success``, ``position``, ``goal``, ``guidance``, ``static_distance``; with
    ``privileged=True`` also ``obstacles`` (k x 3: x, y, radius) and ``velocities`` (k x 2).
    ``reset`` adds ``world``: the ``templar.World`` (what the agents of ``templar.agents`` read;
    ``world.geojson()`` gives it as GeoJSON).

Worlds
    ``reset(seed=s)`` plays world ``episode_world_seed(s, 0)``, and each later ``reset()`` the
    next world drawn from ``s``. ``options={"world": n}`` plays world ``n`` of
    ``templar world --seed n``; ``options={"world": geojson_dict}`` a world read from GeoJSON
    (as ``templar world --geojson`` writes) or a ``templar.World``; ``options={"spec": {...}}`` replaces the spec.
"""

from __future__ import annotations

import math
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _core

__all__ = ["NavigationEnv", "observation_space", "action_space"]

def observation_space(rays: int, observation: str) -> spaces.Space[Any]:
    """The observation space for ``rays`` sensors, ``observation`` "ranges" or "dict"."""
    ranges = spaces.Box(0.0, 1.0, (rays,), dtype=np.float32)
    if observation == "ranges":
        return ranges
    if observation == "dict":
        return spaces.Dict(
            {
                "ranges": ranges,
                "goal_direction": spaces.Box(-1.0, 1.0, (2,), dtype=np.float32),
                "goal_distance": spaces.Box(0.0, np.inf, (1,), dtype=np.float32),
            }
        )
    raise _core_error("SpecError", f'observation must be "ranges" or "dict", not {observation!r}', "observation")


def action_space(action: str) -> spaces.Space[Any]:
    """The action space, ``action`` "discrete" or "continuous"."""
    if action == "discrete":
        return spaces.Discrete(17)
    if action == "continuous":
        return spaces.Box(
            np.array([-2 * math.pi, 0.0], dtype=np.float32),
            np.array([2 * math.pi, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
    raise _core_error("SpecError", f'action must be "discrete" or "continuous", not {action!r}', "action")


def init_args(spec: Any, render_mode: str | None, **kwargs: Any) -> dict[str, Any]:
    """An env's constructor arguments as plain data, kept to rebuild it when unpickled: ``spec``
    as a dict, ``render_mode`` checked."""
    if render_mode not in (None, "rgb_array"):
        raise _core_error("SpecError", f'render_mode must be None or "rgb_array", not {render_mode!r}', "render_mode")
    spec = spec.to_dict() if isinstance(spec, _core.Spec) else spec
    return dict(spec=spec, render_mode=render_mode, **kwargs)


def _core_error(name: str, message: str, field: str) -> Exception:
    from . import errors

    error: type[errors.TemplarError] = getattr(errors, name)
    return error(message, field)


class NavigationEnv(gymnasium.Env[Any, Any]):
    """One agent in one templar world; see the module documentation for the spaces and reward.

    Args:
        spec: the experiment spec (a dict of the TOML file's schema, or ``templar.Spec``); its
            domain part (``world``, ``agent``, ``sensors``, ``episode``) is used.
        reward: any of ``progress``, ``collision``, ``goal``, ``step`` (see the module doc).
        observation: ``"ranges"`` (Box) or ``"dict"`` (ranges, goal direction and distance).
        action: ``"discrete"`` (17 actions) or ``"continuous"`` (heading, speed).
        max_steps: replaces the step cap.
        privileged: put the true obstacle states in ``info`` (for ``orca`` and ``replan``).
        render_mode: ``None`` or ``"rgb_array"``.
        render_size: the frame's side in pixels.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        spec: Any = None,
        reward: dict[str, float] | None = None,
        observation: str = "ranges",
        action: str = "discrete",
        max_steps: int | None = None,
        privileged: bool = False,
        render_mode: str | None = None,
        render_size: int = 400,
    ) -> None:
        self._kwargs = init_args(
            spec, render_mode, reward=reward, observation=observation, action=action, max_steps=max_steps,
            privileged=privileged, render_size=render_size,
        )
        self._core = _core.NavCore(spec, reward, max_steps, privileged)
        self._reward = reward
        self._max_steps = max_steps
        self._privileged = privileged
        self._dict_obs = observation == "dict"
        self._continuous = action == "continuous"
        self.observation_space = observation_space(self._core.rays, observation)
        self.action_space = action_space(action)
        self.render_mode = render_mode
        self.render_size = render_size
        self._base: int | None = None
        self._k = 0

    @property
    def templar_spec(self) -> _core.Spec:
        """The experiment spec in force."""
        return self._core.spec

    def _observation(self, ranges: np.ndarray[Any, Any], info: dict[str, Any]) -> Any:
        if not self._dict_obs:
            return ranges
        distance = info["static_distance"]
        direction = info["guidance"]
        if not math.isfinite(distance):
            offset = info["goal"] - info["position"]
            distance = float(np.hypot(*offset))
            direction = offset / distance if distance > 0 else np.zeros(2, np.float32)
        return {
            "ranges": ranges,
            "goal_direction": np.asarray(direction, dtype=np.float32),
            "goal_distance": np.array([distance], dtype=np.float32),
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Starts an episode: ``seed`` reseeds the sequence of worlds; ``options`` may give
        ``world`` (a seed, or a GeoJSON dict) and ``spec`` (a new spec dict)."""
        super().reset(seed=seed)
        options = options or {}
        if "spec" in options:
            self._core = _core.NavCore(options["spec"], self._reward, self._max_steps, self._privileged)
            self._kwargs["spec"] = options["spec"]
            self.observation_space = observation_space(self._core.rays, "dict" if self._dict_obs else "ranges")
        if seed is not None:
            self._base, self._k = seed, 0
        elif self._base is None:
            self._base, self._k = int(self.np_random.integers(2**63)), 0
        world = options.get("world")
        if world is None:
            world = _core.episode_world_seed(self._base, self._k)
        self._k += 1
        ranges, info = self._core.reset(world, _core.episode_world_seed(self._base, self._k - 1))
        return self._observation(ranges, info), info

    def world_geojson(self) -> dict[str, Any]:
        """The current world as GeoJSON, as ``templar world --geojson`` writes it."""
        return self._core.world_geojson()

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """One step of ``action``: ``(observation, reward, terminated, truncated, info)``."""
        if self._continuous:
            heading, speed = np.asarray(action, dtype=np.float32).reshape(2)
            out = self._core.step_continuous(float(heading), float(speed))
        else:
            out = self._core.step_discrete(int(action))
        ranges, reward, terminated, truncated, info = out
        if self._dict_obs:
            return self._observation(ranges, info), reward, terminated, truncated, info
        return ranges, reward, terminated, truncated, info

    def render(self) -> np.ndarray[Any, Any] | None:
        """The frame (``render_mode="rgb_array"``): walls, obstacles now, the trajectory."""
        if self.render_mode != "rgb_array":
            return None
        return self._core.render(self.render_size)

    def __getstate__(self) -> dict[str, Any]:
        return {
            "kwargs": self._kwargs,
            "core": self._core.state(),
            "np_random": self.np_random.bit_generator.state if self._np_random is not None else None,
            "base": self._base,
            "k": self._k,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["kwargs"])  # type: ignore[misc]
        self._core = _core.NavCore.from_state(state["core"])
        if state["np_random"] is not None:
            self.np_random = np.random.Generator(np.random.PCG64())
            self.np_random.bit_generator.state = state["np_random"]
        self._base, self._k = state["base"], state["k"]
