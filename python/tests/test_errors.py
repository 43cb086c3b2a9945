"""Bad input: ValueError subclasses naming the field, with the CLI's messages."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium
import pytest

import templar
from templar.env import NavigationEnv
from templar.errors import ActionError, AgentError, LibraryError, SpecError, WorldError


def test_an_unknown_field_is_named() -> None:
    with pytest.raises(SpecError) as caught:
        templar.Spec({"explore": {"wrolds": 3}})
    assert caught.value.field == "explore.wrolds"
    assert "unknown field `wrolds`" in str(caught.value)
    assert isinstance(caught.value, ValueError)


def test_out_of_range_values_have_the_toml_messages() -> None:
    for table, field, value in [("sensors", "rays", 30), ("goals", "cone_degrees", 120.0), ("world", "sides_min", 2)]:
        with pytest.raises(SpecError) as from_dict:
            templar.Spec({table: {field: value}})
        with pytest.raises(SpecError) as from_toml:
            templar.Spec.from_toml(f"[{table}]\n{field} = {value}\n")
        assert from_dict.value.field == f"{table}.{field}"
        assert str(from_dict.value) == str(from_toml.value)


def test_env_arguments_are_checked() -> None:
    with pytest.raises(SpecError) as caught:
        NavigationEnv(spec={"agent": {"radius": -1.0}})
    assert caught.value.field == "agent.radius"
    with pytest.raises(SpecError) as caught:
        NavigationEnv(reward={"bonus": 1.0})
    assert caught.value.field == "reward.bonus"
    with pytest.raises(SpecError):
        NavigationEnv(observation="pixels")


def test_bad_actions_and_steps_without_reset() -> None:
    env = NavigationEnv()
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ActionError) as caught:
        env.step(17)
    assert "0..=16" in str(caught.value)


def test_bad_worlds_name_the_feature() -> None:
    env = NavigationEnv()
    bad = {"type": "FeatureCollection", "features": [{"properties": {"kind": "rock"}}]}
    with pytest.raises(WorldError) as caught:
        env.reset(options={"world": bad})
    assert caught.value.field == "features[0].properties.kind"
    _, info = env.reset(options={"world": 3})
    crossed = info["world"].geojson()
    ring = crossed["features"][0]["geometry"]["coordinates"][0]
    ring[1], ring[2] = ring[2], ring[1]
    with pytest.raises(WorldError):
        env.reset(options={"world": crossed})
    with pytest.raises(WorldError):
        env.reset(options={"world": "not json"})


def test_agents_and_libraries(tmp_path: Path) -> None:
    with pytest.raises(AgentError) as caught:
        templar.agents.make("teleport")
    assert "known agents" in str(caught.value)
    with pytest.raises(AgentError, match="needs a capability library"):
        templar.agents.make("complex")
    path = tmp_path / "library.json"
    path.write_text(json.dumps({"schema_version": 999}))
    with pytest.raises(LibraryError):
        templar.Library.load(path)
