"""The pipeline from Python, and one episode checked against `templar episode`."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import templar
from templar.env import NavigationEnv

REPO = Path(__file__).resolve().parents[2]


def test_explore_fit_train_evaluate(
    observations: np.ndarray, contexts: templar.Contexts, library: templar.Library, tiny_spec: templar.Spec
) -> None:
    spec = tiny_spec.to_dict()
    assert observations.shape == (spec["explore"]["worlds"] * spec["explore"]["steps"], 32)
    assert observations.dtype == np.float32 and 0.0 <= observations.min() and observations.max() <= 1.0
    assert len(contexts) >= 1 and contexts.prototypes.shape == (len(contexts), 32)
    assert contexts.tau is not None and contexts.tau > 0
    assert len(library) >= 1 and len(library.contexts) == len(contexts)
    record = library.capabilities[0]
    assert {"id", "context", "predicate", "predicate_name", "delta", "robustness"} <= record.keys()
    assert "policy" not in record and 0.0 <= record["delta"] <= 1.0

    summary = templar.evaluate(library, agents=["optimal", "complex", "dwa"], worlds=2, seed=3)
    assert summary["agent_order"] == ["optimal", "complex", "dwa"]
    assert len(summary["episodes"]) == 6 and summary["test_worlds"] == 2
    assert summary["capabilities"] == len(library)
    assert all(e["path_length"] == e["optimal_length"] for e in summary["episodes"] if e["agent"] == "optimal")


def test_library_files_are_the_clis(library: templar.Library, tmp_path: Path) -> None:
    path = tmp_path / "library.json"
    library.save(path)
    assert path.read_bytes() == library.to_bytes()
    assert templar.Library.load(path).to_bytes() == library.to_bytes()
    with pytest.raises(templar.errors.LibraryError, match="exists"):
        library.save(path)
    library.save(path, force=True)


def test_the_complex_agent_drives_from_python(library: templar.Library) -> None:
    env = NavigationEnv(action="continuous", spec=library.spec)
    agent = templar.agents.make("complex", library)
    obs, info = env.reset(seed=0)
    for _ in range(info["step_cap"]):
        obs, _, terminated, truncated, info = env.step(agent.act(obs, info))
        if terminated or truncated:
            break
    assert terminated or truncated
    assert info["path_length"] > 0
    discrete = templar.agents.make("complex", library, discrete=True)
    obs, info = env.reset(seed=0)
    assert 0 <= discrete.act(obs, info) < 17


def test_shards_merge_to_the_unsharded_evaluation(library: templar.Library) -> None:
    agents = ["optimal", "complex", "dwa"]
    whole = templar.evaluate(library, agents=agents, worlds=3, seed=3)
    shards = [templar.evaluate(library, agents=agents, worlds=3, seed=3, shard=(k, 2)) for k in (2, 1)]
    assert [s["shard"] for s in shards] == [{"k": 2, "n": 2, "worlds": [1, 3]}, {"k": 1, "n": 2, "worlds": [0, 1]}]
    assert sorted(e["world_index"] for e in shards[0]["episodes"]) == [1, 1, 1, 2, 2, 2]
    merged = templar.merge(shards)
    assert json.dumps(merged["episodes"]) == json.dumps(whole["episodes"])
    assert untimed(merged) == untimed(whole)
    assert merged["timings"]["agents"]["dwa"]["calls"] == whole["timings"]["agents"]["dwa"]["calls"]


def test_bad_shards_are_refused(library: templar.Library) -> None:
    for shard in [(0, 2), (3, 2), (1, 4)]:
        with pytest.raises(templar.errors.SpecError, match="shard") as caught:
            templar.evaluate(library, agents=["optimal"], worlds=3, shard=shard)
        assert caught.value.field == "shard"
    one = templar.evaluate(library, agents=["optimal"], worlds=3, shard=(1, 2))
    with pytest.raises(templar.errors.PipelineError, match=r"not each of 1..=2 once"):
        templar.merge([one])
    other_seed = templar.evaluate(library, agents=["optimal"], worlds=3, seed=9, shard=(2, 2))
    with pytest.raises(templar.errors.PipelineError, match="different specs"):
        templar.merge([one, other_seed])
    with pytest.raises(templar.errors.PipelineError, match="not a result of evaluate"):
        templar.merge([whole_without_shard(one)])


def untimed(result: dict[str, Any]) -> dict[str, Any]:
    """An evaluation result without what depends on the machine's speed."""
    plain = {k: v for k, v in result.items() if k not in ("stage_seconds", "timings")}
    plain["agents"] = {a: {k: v for k, v in row.items() if k != "mean_decision_us"} for a, row in result["agents"].items()}
    return plain


def whole_without_shard(result: dict[str, Any]) -> dict[str, Any]:
    """A result without its shard record."""
    return {k: v for k, v in result.items() if k != "shard"}


def templar_binary() -> Path | None:
    """The CLI: `TEMPLAR_BIN`, or the workspace's release build."""
    given = os.environ.get("TEMPLAR_BIN")
    if given:
        return Path(given)
    built = REPO / "target" / "release" / "templar"
    return built if built.exists() else None


@pytest.mark.parametrize("agent, world", [("dwa", 5), ("potential-field", 12)])
def test_an_episode_equals_templar_episode(agent: str, world: int) -> None:
    binary = templar_binary()
    if binary is None:
        pytest.skip("no templar binary: set TEMPLAR_BIN or cargo build --release -p templar-cli")
    out = subprocess.run(
        [str(binary), "episode", "--seed", str(world), "--agent", agent, "--json"],
        check=True, capture_output=True, text=True,
    )
    cli = json.loads(out.stdout)
    env = NavigationEnv(action="continuous")
    controller = templar.agents.make(agent)
    obs, info = env.reset(options={"world": world})
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(controller.act(obs, info))
    assert abs(info["path_length"] - cli["length"]) <= 1e-6
    assert (info["step"], info["collisions"], info["success"]) == (cli["steps"], cli["collisions"], cli["success"])
    assert info["optimal_length"] == pytest.approx(cli["optimal_length"], abs=1e-6)
