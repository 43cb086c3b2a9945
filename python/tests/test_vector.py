"""The native vector env equals N single envs step for step, autoreset included."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode

from templar.env import NavigationEnv
from templar.vector import NavigationVectorEnv


def test_equals_single_envs_step_for_step() -> None:
    n, steps, seed = 4, 60, 10
    vector = NavigationVectorEnv(n, max_steps=15)
    singles = [NavigationEnv(max_steps=15) for _ in range(n)]
    obs, infos = vector.reset(seed=seed)
    for i, env in enumerate(singles):
        o, info = env.reset(seed=seed + i)
        assert np.array_equal(obs[i], o)
        assert infos["world_seed"][i] == info["world_seed"]
    rng = np.random.default_rng(0)
    done = [False] * n
    resets = 0
    for _ in range(steps):
        actions = rng.integers(17, size=n)
        obs, rewards, terminated, truncated, infos = vector.step(actions)
        for i, env in enumerate(singles):
            if done[i]:  # NEXT_STEP: this step resets world i and ignores its action
                o, info = env.reset()
                r, te, tr = 0.0, False, False
                resets += 1
            else:
                o, reward, te, tr, info = env.step(int(actions[i]))
                r = float(reward)
            assert np.array_equal(obs[i], o)
            assert rewards[i] == np.float32(r) and terminated[i] == te and truncated[i] == tr
            assert infos["path_length"][i] == np.float32(info["path_length"])
            assert infos["world_seed"][i] == info["world_seed"]
            done[i] = te or tr
    assert resets >= n, "every world was autoreset at least once"


def test_declares_next_step_autoreset_and_batched_spaces() -> None:
    vector = NavigationVectorEnv(3, action="continuous", max_steps=5)
    assert vector.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert vector.observation_space.shape == (3, 32)
    obs, _ = vector.reset(seed=0)
    assert obs.shape == (3, 32) and obs.dtype == np.float32
    obs, rewards, terminated, truncated, _ = vector.step(vector.action_space.sample())
    assert obs.shape == (3, 32) and rewards.shape == (3,) and terminated.dtype == np.bool_


def test_a_fixed_world_is_played_everywhere() -> None:
    vector = NavigationVectorEnv(2)
    obs, infos = vector.reset(seed=0, options={"world": 8})
    assert list(infos["world_seed"]) == [8, 8]
    assert np.array_equal(obs[0], obs[1])


def test_sync_vector_env_gathers_the_single_envs_infos() -> None:
    # World seeds use all 64 bits; gymnasium gathers them into arrays of the value's type.
    sync = gymnasium.vector.SyncVectorEnv([lambda: NavigationEnv(max_steps=3) for _ in range(8)])
    _, infos = sync.reset(seed=0)
    native = NavigationVectorEnv(8, max_steps=3)
    _, native_infos = native.reset(seed=0)
    assert infos["world_seed"].dtype == np.uint64
    assert infos["world_seed"].max() > 2**63, "the case that overflowed is exercised"
    assert np.array_equal(infos["world_seed"], native_infos["world_seed"])


def test_async_vector_env_runs_the_single_envs_in_processes() -> None:
    async_env = gymnasium.vector.AsyncVectorEnv([lambda: NavigationEnv(max_steps=4) for _ in range(2)])
    try:
        obs, infos = async_env.reset(seed=3)
        native = NavigationVectorEnv(2, max_steps=4)
        native_obs, native_infos = native.reset(seed=3)
        assert np.array_equal(obs, native_obs)
        for _ in range(6):
            actions = np.array([1, 9])
            a = async_env.step(actions)
            b = native.step(actions)
            assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    finally:
        async_env.close()



def test_dict_observations_masks_and_frames_equal_the_single_envs() -> None:
    n, seed = 3, 4
    kwargs = dict(observation="dict", max_steps=5, render_mode="rgb_array", render_size=64)
    vector = NavigationVectorEnv(n, **kwargs)  # type: ignore[arg-type]
    singles = [NavigationEnv(**kwargs) for _ in range(n)]  # type: ignore[arg-type]
    assert vector.single_observation_space == singles[0].observation_space
    obs, infos = vector.reset(seed=seed)
    expected = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    rng = np.random.default_rng(1)
    done = [False] * n
    resets = 0
    for step in range(12):
        assert obs in vector.observation_space
        for i, o in enumerate(expected):
            for key in ("ranges", "goal_direction", "goal_distance"):
                assert np.array_equal(obs[key][i], o[key]), (step, i, key)
        for key in ("world_seed", "path_length", "position", "guidance"):
            assert infos[f"_{key}"].dtype == np.bool_ and infos[f"_{key}"].all()
        frames = vector.render()
        assert frames is not None and len(frames) == n
        for frame, env in zip(frames, singles):
            assert np.array_equal(frame, np.asarray(env.render()))
        actions = rng.integers(17, size=n)
        obs, _, terminated, truncated, infos = vector.step(actions)
        for i, env in enumerate(singles):
            if done[i]:  # NEXT_STEP: this step resets world i
                expected[i], _ = env.reset()
                resets += 1
            else:
                expected[i], _, _, _, _ = env.step(int(actions[i]))
            done[i] = bool(terminated[i] or truncated[i])
    assert resets >= n, "every world was autoreset (max_steps=5)"
