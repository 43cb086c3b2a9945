"""templar/Grid-v0: the checker, determinism, the reward and episode end, pickling, errors."""

from __future__ import annotations

import pickle

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import templar
from templar.grid import GridEnv


def rollout(env: gymnasium.Env, seed: int, steps: int) -> list[tuple[bytes, float, bool, bool]]:
    obs, _ = env.reset(seed=seed)
    out = [(obs.tobytes(), 0.0, False, False)]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(int(rng.integers(5)))
        out.append((obs.tobytes(), float(reward), terminated, truncated))
        if terminated or truncated:
            obs, _ = env.reset()
            out.append((obs.tobytes(), 0.0, False, False))
    return out


def test_passes_the_checker_under_both_ids() -> None:
    check_env(GridEnv(), skip_render_check=True)
    check_env(gymnasium.make("templar/Grid-v0").unwrapped, skip_render_check=True)
    env = gymnasium.make("templar:templar/Grid-v0")
    obs, info = env.reset(seed=0)
    assert obs.shape == (25,) and obs.dtype == np.float32 and info["step"] == 0


def test_one_seed_gives_the_same_episodes() -> None:
    assert rollout(GridEnv(max_steps=30), 3, 100) == rollout(GridEnv(max_steps=30), 3, 100)
    assert rollout(GridEnv(max_steps=30), 3, 100) != rollout(GridEnv(max_steps=30), 4, 100)


def test_a_greedy_walk_reaches_the_goal_with_the_documented_reward() -> None:
    env = GridEnv(reward={"goal": 5.0})
    _, info = env.reset(seed=1)
    start = info["static_distance"]
    total = 0.0
    terminated = truncated = False
    while not (terminated or truncated):
        # The move that gets closest on a pickled copy (same slip draws), so no dead ends.
        best = min(range(4), key=lambda a: pickle.loads(pickle.dumps(env)).step(a)[4]["static_distance"])
        _, reward, terminated, truncated, info = env.step(best)
        total += float(reward)
    assert terminated and info["success"] and info["static_distance"] == 0
    # Progress sums to the start's distance, minus 1 per collision, plus the goal bonus.
    assert total == pytest.approx(start - info["collisions"] + 5.0)
    assert info["step"] <= info["step_cap"]


def test_truncated_at_the_cap_and_then_refused() -> None:
    env = GridEnv(max_steps=3)
    env.reset(seed=2, options={"world": 11})
    flags = [env.step(4)[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    with pytest.raises(templar.errors.ActionError, match="reset"):
        env.step(4)
    fresh = GridEnv()
    fresh.reset(seed=0)
    with pytest.raises(templar.errors.ActionError, match="0..=4"):
        fresh.step(5)


def test_a_pickled_env_resumes_mid_episode() -> None:
    env = GridEnv(max_steps=200)
    env.reset(seed=5)
    for a in [0, 1, 1, 2, 4, 3]:
        env.step(a)
    copy = pickle.loads(pickle.dumps(env))
    for a in [0, 0, 1, 3, 2]:
        assert np.array_equal(env.step(a)[0], copy.step(a)[0])
    assert rollout(env, 9, 20) == rollout(copy, 9, 20)


def test_bad_specs_name_the_field() -> None:
    with pytest.raises(templar.errors.SpecError) as bad:
        GridEnv(spec={"map": {"room_side_min": 0}})
    assert bad.value.field == "map.room_side_min"
    with pytest.raises(templar.errors.SpecError) as unknown:
        GridEnv(spec={"map": {"rooms": 3}})
    assert "rooms" in str(unknown.value)
    with pytest.raises(templar.errors.SpecError, match="max_steps"):
        GridEnv(max_steps=0)


def test_the_frame_shows_the_grid() -> None:
    env = gymnasium.make("templar/Grid-v0", render_mode="rgb_array", render_cell=4).unwrapped
    assert isinstance(env, GridEnv)
    check_env(env, skip_render_check=False)
    _, info = env.reset(seed=2)
    rng = np.random.default_rng(0)
    visited = [tuple(info["position"])]
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(int(rng.integers(4)))
        visited.append(tuple(info["position"]))
        if terminated or truncated:
            break
    frame = env.render()
    assert frame is not None and frame.dtype == np.uint8 and frame.shape[2] == 3
    height = frame.shape[0] // 4

    def pixel(cell: tuple[int, int]) -> tuple[int, ...]:
        x, y = cell
        return tuple(int(v) for v in frame[(height - 1 - y) * 4 + 1, x * 4 + 1])

    assert pixel(tuple(info["position"])) == (30, 60, 160), "the agent"
    assert pixel(tuple(info["goal"])) == (40, 160, 70), "the goal"
    assert (60, 60, 60) in {tuple(int(v) for v in px) for px in frame.reshape(-1, 3)}, "walls"
    earlier = [c for c in visited[:-1] if c != visited[-1]]
    assert earlier and any(pixel(c) == (40, 90, 200) for c in earlier), "the cells visited"
    assert np.array_equal(pickle.loads(pickle.dumps(env)).render(), frame)
    assert GridEnv().render() is None
    with pytest.raises(templar.errors.SpecError, match="render_mode"):
        GridEnv(render_mode="human")
