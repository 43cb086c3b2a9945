"""The capability pipeline from Python, as the CLI runs it (each stage is the Rust function the
``templar`` subcommand calls).

    obs = templar.explore(spec, seed=0)                 # (N, 32) float32, like `templar explore`
    contexts = templar.fit_contexts(obs, spec)          # like `templar contexts`
    library = templar.train(contexts, spec)             # like `templar train`
    summary = templar.evaluate(library, agents=["complex", "dwa"], worlds=20, seed=1)

``spec`` is a dict of the TOML file's schema or a ``templar.Spec``;
``templar.Spec().quick()`` is the small pipeline of ``reproduce --quick``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._core import Contexts, Library

__all__ = ["explore", "fit_contexts", "train", "evaluate", "merge"]


def explore(spec: Any = None, seed: int | None = None) -> np.ndarray[Any, np.dtype[np.float32]]:
    """Random exploration of the spec's training worlds: one row of ranges per step,
    ``(explore.worlds * explore.steps, sensors.rays)``; ``seed`` replaces the spec's."""
    return _core.explore(spec, seed)


def fit_contexts(observations: Any, params: Any = None, seed: int | None = None) -> Contexts:
    """Landmark contexts from observations (GNG, skeleton, landmarks, symmetry reduction,
    ``tau``) under the ``gng`` and ``contexts`` parts of ``params`` (a spec)."""
    return _core.fit_contexts(np.ascontiguousarray(observations, dtype=np.float32), params, seed)


def train(contexts: Contexts, spec: Any = None, seed: int | None = None) -> Library:
    """The capability library for ``contexts``: policies learned in the spec's training worlds,
    robustness ``delta`` from fresh worlds, and the complex."""
    return _core.train(contexts, spec, seed)


def evaluate(
    library: Library | None = None,
    agents: list[str] | None = None,
    worlds: int | None = None,
    seed: int | None = None,
    spec: Any = None,
    shard: tuple[int, int] | None = None,
) -> dict[str, Any]:
    """Runs ``agents`` (default: the spec's ``eval.agents``) side by side on ``worlds`` fresh
    test worlds; returns what ``summary.json`` holds plus ``episodes`` (one record per world and
    agent, as in ``episodes.jsonl``) and ``timings``. The spec defaults to the library's.

    ``shard=(k, n)`` evaluates only the k-th (1-based) of n contiguous slices of the test
    worlds, as ``templar eval --shard K/N``; ``merge`` joins the n results into the unsharded
    one."""
    return _core.evaluate(library, agents, worlds, seed, spec, shard)


def merge(shards: list[dict[str, Any]]) -> dict[str, Any]:
    """The results of ``evaluate(..., shard=(k, n))`` for k = 1..n (in any order) as the
    unsharded result: the episodes in world order, every figure recomputed from them (as
    ``templar merge``); refuses shards of different specs or agents, or a missing one."""
    return _core.merge(shards)
