"""Pickle round trips: envs (mid-episode), vector envs, specs, contexts and libraries."""

from __future__ import annotations

import pickle

import numpy as np

import templar
from templar.env import NavigationEnv
from templar.vector import NavigationVectorEnv


def test_an_env_mid_episode_continues_identically() -> None:
    env = NavigationEnv(observation="dict", max_steps=200)
    env.reset(seed=4)
    for a in range(25):
        env.step(a % 17)
    copy = pickle.loads(pickle.dumps(env))
    for a in range(30):
        x, y = env.step(a % 5), copy.step(a % 5)
        assert np.array_equal(x[0]["ranges"], y[0]["ranges"])
        assert x[1:4] == y[1:4] and x[4]["path_length"] == y[4]["path_length"]
    assert env.reset()[1]["world_seed"] == copy.reset()[1]["world_seed"]


def test_a_vector_env_pickles_with_its_settings() -> None:
    vector = pickle.loads(pickle.dumps(NavigationVectorEnv(2, max_steps=9, action="continuous")))
    obs, _ = vector.reset(seed=1)
    assert obs.shape == (2, 32) and vector.single_action_space.shape == (2,)


def test_specs_round_trip() -> None:
    spec = templar.Spec({"seed": 5, "world": {"sides_max": 8}})
    copy = pickle.loads(pickle.dumps(spec))
    assert copy == spec and copy.to_dict()["world"]["sides_max"] == 8
    assert templar.Spec(spec.to_dict()) == spec


def test_libraries_and_contexts_round_trip(library: templar.Library, contexts: templar.Contexts) -> None:
    copy = pickle.loads(pickle.dumps(library))
    assert copy.to_bytes() == library.to_bytes() and len(copy) == len(library)
    again = pickle.loads(pickle.dumps(contexts))
    assert len(again) == len(contexts) and np.array_equal(again.prototypes, contexts.prototypes)


def test_worlds_round_trip() -> None:
    _, info = NavigationEnv().reset(options={"world": 6})
    world = pickle.loads(pickle.dumps(info["world"]))
    assert world == info["world"] and world.seed == 6
    assert np.array_equal(world.boundary, info["world"].boundary)


def test_errors_round_trip() -> None:
    error = pickle.loads(pickle.dumps(templar.errors.SpecError("bad", "world.sides_min")))
    assert error.field == "world.sides_min" and str(error) == "bad"
