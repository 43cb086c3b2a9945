"""templar/Navigation-v0: the checker, determinism, episode end, reward, worlds, frames."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import templar
from templar.env import NavigationEnv


def rollout(env: NavigationEnv, seed: int, steps: int) -> list[Any]:
    """Observations, rewards, flags and infos of `steps` seeded random steps (resets included)."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    trace: list[Any] = [obs.copy(), info["world_seed"]]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(17)))
        trace += [obs.copy(), reward, terminated, truncated, info["path_length"], info["collisions"]]
        if terminated or truncated:
            obs, info = env.reset()
            trace += [obs.copy(), info["world_seed"]]
    return trace


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"observation": "dict", "action": "continuous", "render_mode": "rgb_array"}],
)
def test_passes_the_gymnasium_checker(kwargs: dict[str, Any]) -> None:
    env = NavigationEnv(**kwargs)
    with warnings.catch_warnings():
        # The checker's advice on unbounded or non-normalised Boxes (goal distance, heading in
        # radians) is a recommendation, not a failure.
        warnings.simplefilter("ignore", UserWarning)
        check_env(env, skip_render_check=False)


def test_is_registered_under_both_ids() -> None:
    for env_id in ("templar/Navigation-v0", "templar:templar/Navigation-v0"):
        env = gymnasium.make(env_id, max_steps=7)
        obs, _ = env.reset(seed=0)
        assert obs.shape == (32,) and obs.dtype == np.float32
        assert isinstance(env.unwrapped, NavigationEnv)


def test_a_seed_gives_the_same_episodes_and_another_seed_others() -> None:
    a = rollout(NavigationEnv(max_steps=40), 3, 120)
    b = rollout(NavigationEnv(max_steps=40), 3, 120)
    c = rollout(NavigationEnv(max_steps=40), 4, 120)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    assert a[1] != c[1], "another seed, another world"


def test_truncated_at_the_cap_and_terminated_at_the_goal() -> None:
    env = NavigationEnv(max_steps=5)
    env.reset(seed=1)
    flags = [env.step(16)[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(0)

    env = NavigationEnv(action="continuous")
    agent = templar.agents.make("dwa")
    obs, info = env.reset(options={"world": 5})
    for _ in range(info["step_cap"]):
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
        if terminated or truncated:
            break
    assert terminated and not truncated and info["success"]
    distance = np.hypot(*(info["position"] - info["goal"]))
    assert distance <= templar.Spec().to_dict()["episode"]["goal_radius"]
    assert float(reward) >= 10.0 - 1.0, "the goal bonus (10) is in the last step's reward"


def test_the_progress_reward_sums_to_the_static_distance_covered() -> None:
    env = NavigationEnv(reward={"collision": 0.0, "goal": 0.0}, max_steps=60)
    obs, info = env.reset(seed=2)
    start, total = info["static_distance"], 0.0
    for _ in range(60):
        heading = np.arctan2(info["guidance"][1], info["guidance"][0])
        action = int(round(heading / (2 * np.pi / 16))) % 16
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        if terminated or truncated:
            break
    assert total == pytest.approx(start - info["static_distance"], abs=1e-3)
    assert total > 1.0, "following the guidance makes progress"


def test_info_holds_the_episode_numbers() -> None:
    env = NavigationEnv(privileged=True)
    _, info = env.reset(options={"world": 11})
    assert info["world_seed"] == 11 and info["step"] == 0 and info["path_length"] == 0.0
    assert info["optimal_length"] > 0 and info["world"].seed == 11
    assert env.world_geojson()["type"] == "FeatureCollection"
    assert info["obstacles"].shape[1] == 3 and info["velocities"].shape[1] == 2
    _, _, _, _, info = env.step(0)
    assert info["step"] == 1 and 0.0 <= info["path_length"] <= 0.3
    assert "world" not in info


def test_a_geojson_world_plays_like_its_seed() -> None:
    env = NavigationEnv()
    obs, info = env.reset(options={"world": 21})
    for world in (info["world"].geojson(), info["world"]):
        again, info2 = NavigationEnv().reset(options={"world": world})
        assert np.array_equal(obs, again)
        assert info2["world_seed"] == 21 and info2["optimal_length"] == info["optimal_length"]
        assert info2["world"] == info["world"]


def test_the_spec_option_replaces_the_domain() -> None:
    env = NavigationEnv()
    obs, _ = env.reset(seed=0, options={"spec": {"sensors": {"rays": 16}}})
    assert obs.shape == (16,) and env.observation_space.shape == (16,)


def test_the_frame_shows_the_world() -> None:
    env = NavigationEnv(render_mode="rgb_array", render_size=200, action="continuous")
    agent = templar.agents.make("dwa")
    obs, info = env.reset(options={"world": 5})
    for _ in range(30):
        obs, _, _, _, info = env.step(agent.act(obs, info))
    frame = env.render()
    assert frame is not None and frame.shape == (200, 200, 3) and frame.dtype == np.uint8
    colours = {tuple(px) for px in frame.reshape(-1, 3)}
    assert (200, 60, 50) in colours, "obstacles"
    assert (30, 60, 160) in colours, "the agent"
    assert (40, 90, 200) in colours, "the trajectory"
