"""templar: reusable local policy templates (Rosman & Ramamoorthy 2012) from Python.

* ``templar/Navigation-v0``: the paper's navigation domain as a Gymnasium environment
  (``templar.NavigationEnv``), registered on import; ``templar.vector.NavigationVectorEnv``
  steps N worlds in Rust. ``templar/Grid-v0`` (``templar.grid.GridEnv``): the grid domain.
* The pipeline: ``explore`` -> ``fit_contexts`` -> ``train`` -> ``evaluate``, with ``Library``
  (the CLI's ``library.json``) and the agents of ``templar.agents``.
* ``sweep``: train and evaluate over many training seeds (a process pool or Ray), resumable,
  with statistics across seeds (``templar.sweeps``, ``templar.stats``).
* Specs are dicts of the TOML file's schema (or ``templar.Spec``); bad fields raise
  ``templar.errors.SpecError`` naming the field.
"""

from __future__ import annotations

import gymnasium

from . import agents, errors, grid, stats, sweeps, vector
from ._core import Contexts, Library, Spec, World, __version__, episode_world_seed
from .env import NavigationEnv
from .pipeline import evaluate, explore, fit_contexts, merge, train
from .sweeps import sweep

__all__ = [
    "Contexts",
    "Library",
    "NavigationEnv",
    "Spec",
    "World",
    "__version__",
    "agents",
    "episode_world_seed",
    "errors",
    "evaluate",
    "explore",
    "fit_contexts",
    "grid",
    "merge",
    "stats",
    "sweep",
    "sweeps",
    "train",
    "vector",
]

ENV_ID = "templar/Navigation-v0"
"""The id of the navigation environment in gymnasium's registry."""

GRID_ENV_ID = "templar/Grid-v0"
"""The id of the grid domain's environment in gymnasium's registry."""


def _register() -> None:
    """Registers ``templar/Navigation-v0`` and ``templar/Grid-v0`` (once)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="templar.env:NavigationEnv",
            vector_entry_point="templar.vector:NavigationVectorEnv",
        )
    if GRID_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GRID_ENV_ID, entry_point="templar.grid:GridEnv")


_register()
