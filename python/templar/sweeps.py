"""Sweeps over training seeds: one task per (spec, seed) trains a library and evaluates it, on
a local process pool or on Ray; results keyed by a hash of the spec and seed, so a rerun
resumes; failed tasks retried, then reported; statistics across seeds at the end.

    result = templar.sweep({"quick": templar.Spec().quick()}, seeds=range(5), out="runs/sweep")
    result.stats["quick"]["capability"]["success_rate"].ci95

or from the shell, ``python -m templar sweep --quick --seeds 0 1 2 3 4 --out runs/sweep``.

With ``shards=K`` each task trains once, then its evaluation runs as K tasks over disjoint
slices of the test worlds (``templar.evaluate(..., shard=(k, K))``, each written to
``shards/<k>-of-<K>.json``), merged (``templar.merge``) into the same episodes.jsonl and
summary as the unsharded task's: a task's results do not depend on K.

The sweep folder holds, per spec name: one folder per seed (``seed-<S>-<key>/``: library.json,
episodes.jsonl, summary.json, the last written so its presence marks a finished task), the
table per seed (``seeds.csv``), the statistics across seeds (``stats.json``, ``stats.md``) and
the figure with one point per seed (``seeds.svg``); and ``sweep.json`` (every task, its status)
with ``failures.json`` (each failed task's seed, spec and error).

Tasks receive only plain specs (dicts) and paths. On a Ray cluster the sweep folder must be on
a filesystem every node sees.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import importlib
import io
import json
import multiprocessing
import os
import re
import traceback
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import _core, pipeline, stats
from ._core import Library

__all__ = ["Failure", "SweepResult", "Task", "evaluate_shard", "finish_shards", "run_task", "sweep", "train_task"]

Runner = Callable[[Mapping[str, Any], str], Mapping[str, Any]]
"""Runs one task (its plain record, its folder) and returns its summary."""

_NAME = re.compile(r"[A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class Task:
    """One (spec, training seed): ``spec`` is the validated spec as a dict with ``seed`` set,
    ``key`` the hash that names its results."""

    name: str
    seed: int
    spec: dict[str, Any]
    agents: list[str] | None
    key: str

    def record(self) -> dict[str, Any]:
        """What a worker receives: plain data only."""
        return {"name": self.name, "seed": self.seed, "spec": self.spec, "agents": self.agents, "key": self.key}

    def folder(self, out: Path) -> Path:
        """Where its results go."""
        return out / self.name / f"seed-{self.seed}-{self.key}"


@dataclass(frozen=True)
class Failure:
    """A task that failed every attempt: its seed and spec, and the last error."""

    name: str
    seed: int
    key: str
    spec: dict[str, Any]
    attempts: int
    error: str


@dataclass
class SweepResult:
    """What a sweep produced: ``summaries[name][seed]`` (summary.json of each finished task),
    ``stats[name][agent][metric]`` across seeds, the tasks run now and those resumed from an
    earlier run, and the failures."""

    out: Path
    summaries: dict[str, dict[int, dict[str, Any]]] = field(default_factory=dict)
    stats: dict[str, dict[str, dict[str, stats.Across]]] = field(default_factory=dict)
    ran: list[Task] = field(default_factory=list)
    resumed: list[Task] = field(default_factory=list)
    failures: list[Failure] = field(default_factory=list)


def _write_atomic(path: Path, text: str) -> None:
    """Writes ``text`` to ``path`` through a temporary file in the same folder, so a reader (or
    a resumed sweep) sees the old file or the new one, never half of one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def train_task(task: Mapping[str, Any], folder: str) -> str:
    """A task's first stage: explore, fit the contexts and train under the task's spec (its
    ``seed`` is the master seed, as ``templar reproduce --seed``); saves library.json into
    ``folder`` (atomically, so a library found there is whole and is not trained again) and
    returns its path."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "library.json"
    if not path.is_file():
        _trained(task).save(path, force=True)
    return str(path)


def _trained(task: Mapping[str, Any]) -> Library:
    spec = task["spec"]
    return pipeline.train(pipeline.fit_contexts(pipeline.explore(spec), spec), spec)


def _shard_path(folder: str, k: int, n: int) -> Path:
    return Path(folder) / "shards" / f"{k}-of-{n}.json"


def evaluate_shard(task: Mapping[str, Any], folder: str, k: int, n: int) -> str:
    """Shard ``k`` of ``n`` of a trained task's evaluation (its library.json); writes the result
    (summary with episodes) to ``shards/<k>-of-<n>.json`` and returns that path."""
    library = Library.load(str(Path(folder) / "library.json"))
    result = pipeline.evaluate(library, agents=task["agents"], spec=task["spec"], shard=(k, n))
    path = _shard_path(folder, k, n)
    _write_atomic(path, json.dumps(result) + "\n")
    return str(path)


def finish_shards(task: Mapping[str, Any], folder: str, n: int) -> dict[str, Any]:
    """Merges a task's ``n`` shard results into its episodes.jsonl and summary.json (the
    unsharded task's); returns the summary."""
    shards = [json.loads(_shard_path(folder, k, n).read_text(encoding="utf-8")) for k in range(1, n + 1)]
    return _write_results(Path(folder), pipeline.merge(shards))


def run_task(task: Mapping[str, Any], folder: str) -> dict[str, Any]:
    """One task unsharded: trains (as ``train_task``, saving library.json) and evaluates under
    the task's spec; writes episodes.jsonl and, last, summary.json into ``folder``; returns the
    summary."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    library = _trained(task)
    library.save(out / "library.json", force=True)
    return _write_results(out, pipeline.evaluate(library, agents=task["agents"], spec=task["spec"]))


def _write_results(out: Path, result: dict[str, Any]) -> dict[str, Any]:
    """An evaluation's episodes.jsonl, then its summary.json (whose presence marks the task
    finished); the summary without episodes and timings."""
    summary = dict(result)
    episodes = summary.pop("episodes")
    summary.pop("timings", None)
    summary.pop("shard", None)
    _write_atomic(out / "episodes.jsonl", "".join(json.dumps(e) + "\n" for e in episodes))
    _write_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _in_worker(fn: Callable[..., Any], threads: int, *args: Any) -> Any:
    """Runs ``fn(*args)`` with rayon limited to the worker's share of the cores (a process's
    pool is sized at its first use, so this holds for a fresh worker; results do not depend
    on it)."""
    os.environ.setdefault("RAYON_NUM_THREADS", str(threads))
    return fn(*args)


Job = tuple[Any, ...]
"""The arguments of one call of a stage's function."""
Outcome = Any
"""What a call returned, or the exception it raised."""


class _Local:
    """A process pool on this machine (spawned, not forked: a fork would inherit rayon's pool
    without its threads)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers

    def run(self, fn: Callable[..., Any], jobs: list[Job]) -> list[Outcome]:
        threads = max(1, (os.cpu_count() or 1) // self.workers)
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=self.workers, mp_context=context) as pool:
            futures = [pool.submit(_in_worker, fn, threads, *job) for job in jobs]
            return [_outcome(f) for f in futures]


def _outcome(future: Future[Any]) -> Outcome:
    error = future.exception()
    return future.result() if error is None else error


class _Ray:
    """Ray tasks, one CPU each (``cpus_per_task``) on the instance ``ray.init`` joined."""

    def __init__(self, ray: Any, cpus_per_task: int) -> None:
        self.ray = ray
        self.cpus = cpus_per_task

    def run(self, fn: Callable[..., Any], jobs: list[Job]) -> list[Outcome]:
        # Retries are the sweep's (so they are counted and reported), not Ray's.
        remote = self.ray.remote(num_cpus=self.cpus, max_retries=0)(_in_worker)
        refs = [remote.remote(fn, self.cpus, *job) for job in jobs]
        outcomes: list[Outcome] = []
        for ref in refs:
            try:
                outcomes.append(self.ray.get(ref))
            except Exception as error:  # a task's own error, or its worker's death
                outcomes.append(error)
        return outcomes


@contextmanager
def _backend(name: str, workers: int | None, address: str | None) -> Iterator[_Local | _Ray]:
    if name == "local":
        yield _Local(workers or os.cpu_count() or 1)
        return
    if name != "ray":
        raise ValueError(f'backend must be "local" or "ray", not {name!r}')
    try:
        ray = importlib.import_module("ray")
    except ImportError as error:
        raise ImportError('backend="ray" needs Ray: pip install "./python[ray]"') from error
    started = not ray.is_initialized()
    if started:
        ray.init(address=address)
    try:
        yield _Ray(ray, 1)
    finally:
        if started:
            ray.shutdown()


def _named(specs: Any) -> dict[str, Any]:
    if isinstance(specs, Mapping) and all(isinstance(v, (Mapping, _core.Spec)) for v in specs.values()) and not _is_spec(specs):
        named = dict(specs)
    elif isinstance(specs, (list, tuple)):
        named = {f"spec{i}": s for i, s in enumerate(specs)}
    else:
        named = {"main": specs}
    for name in named:
        if not _NAME.fullmatch(name):
            raise ValueError(f"spec name {name!r} must be a folder name: letters, digits, '_', '.', '-'")
    return named


def _is_spec(value: Mapping[str, Any]) -> bool:
    """A dict of the TOML schema (top-level sections such as ``explore``), not ``{name: spec}``."""
    return any(k in value for k in ("seed", "explore", "gng", "training", "eval", "domain", "world", "agent"))


def _tasks(specs: Any, seeds: Iterable[int], agents: Sequence[str] | None, shards: int = 1) -> list[Task]:
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds: at least one training seed is needed")
    if len(set(seeds)) != len(seeds):
        raise ValueError("seeds: each seed at most once")
    tasks = []
    for name, spec in _named(specs).items():
        base = _core.Spec(spec).to_dict()  # validated here, before any task starts
        if shards > base["eval"]["worlds"]:
            raise ValueError(f"shards: {shards} shards for {base['eval']['worlds']} test worlds (spec {name!r})")
        for seed in seeds:
            if not 0 <= seed < 2**64:
                raise ValueError(f"seed {seed} is outside 0..2^64-1")
            seeded = {**base, "seed": seed}
            plain = json.dumps(
                {"spec": seeded, "agents": list(agents) if agents else None, "templar": _core.__version__},
                sort_keys=True,
                separators=(",", ":"),
            )
            key = hashlib.sha256(plain.encode()).hexdigest()[:16]
            tasks.append(Task(name, seed, seeded, list(agents) if agents else None, key))
    return tasks


def _finished(task: Task, out: Path) -> dict[str, Any] | None:
    path = task.folder(out) / "summary.json"
    if not path.is_file():
        return None
    summary: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return summary


def sweep(
    specs: Any,
    seeds: Iterable[int],
    *,
    out: str | os.PathLike[str],
    backend: str = "local",
    agents: Sequence[str] | None = None,
    shards: int = 1,
    workers: int | None = None,
    retries: int = 1,
    address: str | None = None,
    runner: Runner = run_task,
) -> SweepResult:
    """Trains and evaluates every spec at every training seed and compares across seeds.

    ``specs``: one spec (a dict of the TOML schema or a ``templar.Spec``), a list, or
    ``{name: spec}``. ``seeds``: the training seeds (each the master seed of its task).
    ``backend``: ``"local"`` (a pool of ``workers`` processes, default one per core) or
    ``"ray"`` (the running Ray instance, else ``ray.init(address=address)``: None starts a
    local one, ``"auto"`` or ``"ray://host:10001"`` joins a cluster). ``agents``: default the
    spec's ``eval.agents``. ``shards``: each task's evaluation as that many tasks over slices
    of the test worlds, merged to the unsharded result (so the results and their keys do not
    depend on it). A task that fails is tried ``retries`` more times (a sharded task: the
    stage that failed, training or a shard), then reported in ``failures`` and
    ``failures.json`` (and warned about); the others' results are kept. A task whose
    summary.json exists is not run again. ``runner`` runs one unsharded task (a module-level
    function, so it pickles): ``run_task`` unless testing.
    """
    out = Path(out)
    if isinstance(shards, bool) or not isinstance(shards, int) or shards < 1:
        raise ValueError(f"shards must be an int >= 1, not {shards!r}")
    if shards > 1 and runner is not run_task:
        raise ValueError("runner= is for unsharded sweeps (shards=1)")
    tasks = _tasks(specs, seeds, agents, shards)
    result = SweepResult(out=out)
    summaries: dict[str, dict[int, dict[str, Any]]] = {t.name: {} for t in tasks}
    pending: list[Task] = []
    for task in tasks:
        if (done := _finished(task, out)) is not None:
            summaries[task.name][task.seed] = done
            result.resumed.append(task)
        else:
            pending.append(task)
    failed: dict[str, tuple[int, str]] = {}
    if pending:
        with _backend(backend, workers, address) as engine:
            stages = _Stages(engine, retries, failed)
            if shards == 1:
                finished = stages.run(runner, {t.key: (t.record(), str(t.folder(out))) for t in pending})
            else:
                finished = _sharded(stages, pending, out, shards)
        for task in pending:
            if task.key in finished:
                summaries[task.name][task.seed] = dict(finished[task.key])
                result.ran.append(task)
    result.failures = [Failure(t.name, t.seed, t.key, t.spec, *failed[t.key]) for t in pending if t.key in failed]
    result.summaries = {name: dict(sorted(s.items())) for name, s in summaries.items()}
    _write_outputs(result, tasks)
    if result.failures:
        seeds_failed = ", ".join(f"{f.name} seed {f.seed}" for f in result.failures)
        warnings.warn(f"sweep: {len(result.failures)} task(s) failed ({seeds_failed}); see {out / 'failures.json'}", RuntimeWarning, stacklevel=2)
    return result


@dataclass
class _Stages:
    """Runs a stage's calls on the backend, each failed one tried ``retries`` more times;
    records in ``failed[task key]`` (attempts, error) each task whose call failed every try."""

    engine: _Local | _Ray
    retries: int
    failed: dict[str, tuple[int, str]]

    def run(self, fn: Callable[..., Any], jobs: Mapping[Any, Job]) -> dict[Any, Any]:
        """``fn(*job)`` for each job, by its id (a task key, or a (key, shard) pair); returns
        what the calls that succeeded returned."""
        done: dict[Any, Any] = {}
        errors: dict[Any, str] = {}
        pending = dict(jobs)
        attempts = 0
        while pending and attempts <= self.retries:
            attempts += 1
            ids = list(pending)
            for id_, outcome in zip(ids, self.engine.run(fn, [pending[i] for i in ids])):
                if isinstance(outcome, BaseException):
                    errors[id_] = _traceback(outcome)
                else:
                    done[id_] = outcome
                    del pending[id_]
        for id_ in pending:
            self.failed.setdefault(id_[0] if isinstance(id_, tuple) else id_, (attempts, errors[id_]))
        return done


def _traceback(error: BaseException) -> str:
    return "".join(traceback.format_exception(error)).strip()


def _sharded(stages: _Stages, tasks: list[Task], out: Path, shards: int) -> dict[str, dict[str, Any]]:
    """Sharded tasks: train each (skipping a library already trained), evaluate every shard not
    already written, then merge here; the summaries of the tasks that finished, by key."""
    folders = {t.key: str(t.folder(out)) for t in tasks}
    records = {t.key: t.record() for t in tasks}
    trained = stages.run(train_task, {k: (records[k], folders[k]) for k in folders})
    jobs = {
        (key, k): (records[key], folders[key], k, shards)
        for key in trained
        for k in range(1, shards + 1)
        if not _shard_path(folders[key], k, shards).is_file()
    }
    stages.run(evaluate_shard, jobs)
    finished = {}
    for key in trained:
        if key in stages.failed:
            continue
        try:
            finished[key] = finish_shards(records[key], folders[key], shards)
        except Exception as error:  # a shard result that does not merge
            stages.failed[key] = (1, _traceback(error))
    return finished


def _write_outputs(result: SweepResult, tasks: list[Task]) -> None:
    out = result.out
    failed = {f.key for f in result.failures}
    resumed = {t.key for t in result.resumed}
    listing = [
        {
            "name": t.name,
            "seed": t.seed,
            "key": t.key,
            "folder": str(t.folder(out).relative_to(out)),
            "status": "failed" if t.key in failed else "resumed" if t.key in resumed else "ran",
        }
        for t in tasks
    ]
    _write_atomic(out / "sweep.json", json.dumps({"tasks": listing}, indent=2) + "\n")
    _write_atomic(out / "failures.json", json.dumps([vars(f) for f in result.failures], indent=2) + "\n")
    for name, summaries in result.summaries.items():
        if not summaries:
            continue
        across = stats.across_seeds(summaries)
        result.stats[name] = across
        folder = out / name
        rows = io.StringIO()
        writer = csv.writer(rows, lineterminator="\n")
        writer.writerow(["seed", "agent", *stats.METRICS])
        writer.writerows(stats.per_seed_rows(summaries))
        _write_atomic(folder / "seeds.csv", rows.getvalue())
        plain = {
            "seeds": sorted(summaries),
            "agents": {a: {m: v.to_dict() for m, v in ms.items()} for a, ms in across.items()},
        }
        _write_atomic(folder / "stats.json", json.dumps(plain, indent=2) + "\n")
        _write_atomic(folder / "stats.md", stats.table(across, summaries))
        _write_atomic(folder / "seeds.svg", stats.figure_svg(across))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m templar sweep``: the sweep of one spec (the paper's, ``--quick``, or a TOML
    file) over ``--seeds``; prints the table; exit code 1 when a task failed."""
    parser = argparse.ArgumentParser(prog="python -m templar sweep", description=main.__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", required=True, help="training seeds")
    parser.add_argument("--out", required=True, help="the sweep folder (a rerun resumes it)")
    parser.add_argument("--config", help="a spec TOML file (default: the paper's spec)")
    parser.add_argument("--quick", action="store_true", help="the spec of reproduce --quick")
    parser.add_argument("--agents", help="comma-separated agents (default: the spec's eval.agents)")
    parser.add_argument("--backend", choices=["local", "ray"], default="local")
    parser.add_argument("--shards", type=int, default=1, help="each task's evaluation as this many tasks")
    parser.add_argument("--workers", type=int, help="local processes (default: one per core)")
    parser.add_argument("--address", help="a Ray cluster to join (ray.init(address=...))")
    parser.add_argument("--retries", type=int, default=1)
    args = parser.parse_args(argv)
    spec = _core.Spec.from_toml(Path(args.config).read_text(encoding="utf-8")) if args.config else _core.Spec()
    if args.quick:
        spec = spec.quick()
    result = sweep(
        {"quick" if args.quick else "main": spec},
        args.seeds,
        out=args.out,
        backend=args.backend,
        agents=args.agents.split(",") if args.agents else None,
        shards=args.shards,
        workers=args.workers,
        retries=args.retries,
        address=args.address,
    )
    for name in result.stats:
        print((result.out / name / "stats.md").read_text(encoding="utf-8"))
    for failure in result.failures:
        print(f"FAILED {failure.name} seed {failure.seed}: {failure.error.splitlines()[-1]}")
    return 1 if result.failures else 0

