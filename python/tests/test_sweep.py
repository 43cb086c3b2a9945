"""templar.sweep: the local backend always, Ray when installed; failures, retries, resume, and
the statistics across seeds."""

from __future__ import annotations

import importlib.util
import json
import math
import re
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import templar
from templar import stats
from templar.sweeps import run_task

from conftest import TINY

AGENTS = ["optimal", "complex", "dwa"]


def failing_midway(task: Mapping[str, Any], folder: str) -> Mapping[str, Any]:
    """Seed 2 writes part of its results, then fails; the others run normally."""
    if task["seed"] == 2:
        Path(folder).mkdir(parents=True, exist_ok=True)
        (Path(folder) / "library.json").write_text("{}")
        raise RuntimeError("made to fail midway")
    return run_task(task, folder)


def failing_once(task: Mapping[str, Any], folder: str) -> Mapping[str, Any]:
    """Fails the first attempt of every task (a marker file remembers it), then runs."""
    marker = Path(folder) / "attempted"
    if not marker.exists():
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text("")
        raise RuntimeError("transient")
    return run_task(task, folder)


def without_times(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A summary without what depends on the machine's speed."""
    plain = {k: v for k, v in summary.items() if k != "stage_seconds"}
    plain["agents"] = {
        a: {k: v for k, v in m.items() if k != "mean_decision_us"} for a, m in summary["agents"].items()
    }
    return plain


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory: pytest.TempPathFactory) -> templar.sweeps.SweepResult:
    """Two seeds of the tiny spec, seed 2 failing midway (one retry)."""
    out = tmp_path_factory.mktemp("sweep")
    with pytest.warns(RuntimeWarning, match="tiny seed 2"):
        return templar.sweep({"tiny": TINY}, [1, 2], out=out, agents=AGENTS, workers=2, runner=failing_midway)


def test_a_failed_task_is_reported_and_the_others_kept(local_sweep: templar.sweeps.SweepResult) -> None:
    (failure,) = local_sweep.failures
    assert (failure.name, failure.seed, failure.attempts) == ("tiny", 2, 2)
    assert failure.spec["seed"] == 2 and failure.spec["explore"].items() >= TINY["explore"].items()
    assert "made to fail midway" in failure.error
    out = local_sweep.out
    on_file = json.loads((out / "failures.json").read_text())
    assert [(f["seed"], f["key"]) for f in on_file] == [(2, failure.key)]
    assert list(local_sweep.summaries["tiny"]) == [1]
    statuses = {t["seed"]: t["status"] for t in json.loads((out / "sweep.json").read_text())["tasks"]}
    assert statuses == {1: "ran", 2: "failed"}
    seed1 = local_sweep.ran[0].folder(out)
    assert {p.name for p in seed1.iterdir()} >= {"library.json", "episodes.jsonl", "summary.json"}
    summary = json.loads((seed1 / "summary.json").read_text())
    assert summary["agent_order"] == AGENTS and summary["seed"] == 1
    assert len((seed1 / "episodes.jsonl").read_text().splitlines()) == TINY["eval"]["worlds"] * len(AGENTS)


def test_a_rerun_resumes_without_redoing_finished_tasks(local_sweep: templar.sweeps.SweepResult) -> None:
    out = local_sweep.out
    finished = local_sweep.ran[0].folder(out) / "summary.json"
    before = finished.stat().st_mtime_ns
    again = templar.sweep({"tiny": TINY}, [1, 2], out=out, agents=AGENTS, workers=2)
    assert [t.seed for t in again.resumed] == [1] and [t.seed for t in again.ran] == [2]
    assert not again.failures and json.loads((out / "failures.json").read_text()) == []
    assert finished.stat().st_mtime_ns == before
    assert sorted(again.summaries["tiny"]) == [1, 2]
    rows = (out / "tiny" / "seeds.csv").read_text().splitlines()
    assert rows[0] == "seed,agent,success_rate,median_path_error,collision_free_rate"
    assert len(rows) == 1 + 2 * len(AGENTS)
    optimal = again.stats["tiny"]["optimal"]["success_rate"]
    assert optimal.values == [1.0, 1.0] and optimal.ci95 == (1.0, 1.0)
    assert "| dwa |" in (out / "tiny" / "stats.md").read_text()
    assert (out / "tiny" / "seeds.svg").read_text().count("<circle") >= 2 * len(AGENTS)


def test_a_transient_failure_is_retried(tmp_path: Path) -> None:
    result = templar.sweep({"tiny": TINY}, [3], out=tmp_path, agents=AGENTS, workers=1, runner=failing_once)
    assert not result.failures and [t.seed for t in result.ran] == [3]


def test_the_same_task_gives_the_same_summary_in_process(local_sweep: templar.sweeps.SweepResult, tmp_path: Path) -> None:
    task = local_sweep.ran[0]
    direct = run_task(task.record(), str(tmp_path))
    assert without_times(direct) == without_times(local_sweep.summaries["tiny"][1])


def test_a_sharded_task_equals_the_unsharded_one(local_sweep: templar.sweeps.SweepResult, tmp_path: Path) -> None:
    sharded = templar.sweep({"tiny": TINY}, [1], out=tmp_path, agents=AGENTS, shards=2, workers=2)
    (task,) = sharded.ran
    unsharded = local_sweep.ran[0]
    assert task.key == unsharded.key and not sharded.failures
    folder = task.folder(tmp_path)
    assert sorted(p.name for p in (folder / "shards").iterdir()) == ["1-of-2.json", "2-of-2.json"]
    assert (folder / "episodes.jsonl").read_bytes() == (unsharded.folder(local_sweep.out) / "episodes.jsonl").read_bytes()
    assert without_times(sharded.summaries["tiny"][1]) == without_times(local_sweep.summaries["tiny"][1])
    # A rerun after a lost shard evaluates that shard only: no training, the other shard kept.
    kept = [(folder / name).stat().st_mtime_ns for name in ("library.json", "shards/1-of-2.json")]
    (folder / "summary.json").unlink()
    (folder / "shards" / "2-of-2.json").unlink()
    again = templar.sweep({"tiny": TINY}, [1], out=tmp_path, agents=AGENTS, shards=2, workers=1)
    assert [t.seed for t in again.ran] == [1] and not again.failures
    assert [(folder / name).stat().st_mtime_ns for name in ("library.json", "shards/1-of-2.json")] == kept
    assert without_times(again.summaries["tiny"][1]) == without_times(local_sweep.summaries["tiny"][1])


def test_bad_sweeps_are_refused_before_any_task(tmp_path: Path) -> None:
    with pytest.raises(templar.errors.SpecError, match="explore.worlds"):
        templar.sweep({"bad": {"explore": {"worlds": 0}}}, [1], out=tmp_path)
    with pytest.raises(ValueError, match="each seed at most once"):
        templar.sweep({"tiny": TINY}, [1, 1], out=tmp_path)
    with pytest.raises(ValueError, match="folder name"):
        templar.sweep({"a/b": TINY}, [1], out=tmp_path)
    with pytest.raises(ValueError, match="backend"):
        templar.sweep({"tiny": TINY}, [1], out=tmp_path, backend="slurm")
    with pytest.raises(ValueError, match="shards: 3 shards for 2 test worlds"):
        templar.sweep({"tiny": TINY}, [1], out=tmp_path, shards=3)
    with pytest.raises(ValueError, match="shards must be an int"):
        templar.sweep({"tiny": TINY}, [1], out=tmp_path, shards=0)
    assert not any(tmp_path.iterdir())


def test_statistics_across_seeds() -> None:
    values = [0.2, 0.4, 0.6, 0.8, 1.0]
    assert stats.interquartile_mean(values) == pytest.approx(0.6)  # the middle three
    assert stats.interquartile_mean([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 100.0]) == pytest.approx(3.5)
    lo, hi = stats.bootstrap_interval(values)
    assert 0.2 < lo < 0.6 < hi < 1.0
    assert stats.bootstrap_interval(values) == (lo, hi)  # a fixed generator
    assert stats.bootstrap_interval([0.5]) == (0.5, 0.5)
    summaries = {
        s: {"agent_order": ["a"], "agents": {"a": {"success_rate": v, "median_path_error": math.nan}}}
        for s, v in zip(range(5), values)
    }
    across = stats.across_seeds(summaries)["a"]
    assert across["success_rate"].mean == pytest.approx(np.mean(values))
    assert "median_path_error" not in across and "collision_free_rate" not in across
    table = stats.table({"a": across}, summaries)
    assert "Across 5 training seeds (0 1 2 3 4)" in table
    assert re.search(r"^\| a \| 60\.0 \[\d+\.\d, \d+\.\d\] \(60\.0\) \| - \| - \| 20\.0 / - / - \|$", table, re.M)


@pytest.fixture(scope="session")
def ray_instance() -> Iterator[Any]:
    """One local Ray instance for the session (starting Ray takes seconds)."""
    if importlib.util.find_spec("ray") is None:
        pytest.skip('Ray is not installed (pip install "./python[ray]")')
    import ray

    # Ray's workers import this module to unpickle the failing runners.
    here = {"env_vars": {"PYTHONPATH": str(Path(__file__).parent)}}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=here)
    yield ray
    ray.shutdown()


def test_a_sharded_ray_sweep_equals_the_local_one(
    ray_instance: Any, local_sweep: templar.sweeps.SweepResult, tmp_path: Path
) -> None:
    result = templar.sweep({"tiny": TINY}, [1, 4], out=tmp_path, backend="ray", agents=AGENTS, shards=2)
    assert ray_instance.is_initialized()  # joined, not shut down
    assert [t.seed for t in result.ran] == [1, 4] and not result.failures
    assert result.ran[0].key == local_sweep.ran[0].key
    assert without_times(result.summaries["tiny"][1]) == without_times(local_sweep.summaries["tiny"][1])


def test_a_failed_ray_task_is_reported(ray_instance: Any, tmp_path: Path) -> None:
    with pytest.warns(RuntimeWarning):
        result = templar.sweep(
            {"tiny": TINY}, [2], out=tmp_path, backend="ray", agents=AGENTS, retries=0, runner=failing_midway
        )
    (failure,) = result.failures
    assert failure.seed == 2 and failure.attempts == 1 and "made to fail midway" in failure.error
