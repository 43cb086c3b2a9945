"""Shared fixtures: one tiny trained library for the whole session (a few seconds)."""

from __future__ import annotations

from typing import Any

import pytest

import templar

TINY: dict[str, Any] = {
    "seed": 7,
    "explore": {"worlds": 3, "steps": 150},
    "gng": {"max_nodes": 40, "max_epochs": 2},
    "training": {
        "starts_per_world": 30,
        "model_based": {"episodes": 80},
        "robustness_worlds": 2,
        "robustness_rollouts": 10,
        "joint_rollouts": 10,
    },
    "eval": {"worlds": 2, "bootstrap": 10},
}
"""A pipeline small enough for a unit test, of the TOML file's schema."""


@pytest.fixture(scope="session")
def tiny_spec() -> templar.Spec:
    """The tiny pipeline's spec."""
    return templar.Spec(TINY)


@pytest.fixture(scope="session")
def observations(tiny_spec: templar.Spec) -> Any:
    """The tiny pipeline's exploration."""
    return templar.explore(tiny_spec)


@pytest.fixture(scope="session")
def contexts(observations: Any, tiny_spec: templar.Spec) -> templar.Contexts:
    """The tiny pipeline's contexts."""
    return templar.fit_contexts(observations, tiny_spec)


@pytest.fixture(scope="session")
def library(contexts: templar.Contexts, tiny_spec: templar.Spec) -> templar.Library:
    """The tiny pipeline's library."""
    return templar.train(contexts, tiny_spec)
