"""Every public name of the package has a docstring."""

from __future__ import annotations

import inspect
from types import ModuleType

import templar
from templar import _core, agents, env, errors, grid, pipeline, stats, sweeps, vector


def public(module: ModuleType) -> list[tuple[str, object]]:
    names = getattr(module, "__all__", None) or [n for n in dir(module) if not n.startswith("_")]
    return [(f"{module.__name__}.{n}", getattr(module, n)) for n in names if n != "__version__"]


def test_every_public_name_is_documented() -> None:
    missing = []
    for module in (templar, _core, agents, env, errors, grid, pipeline, stats, sweeps, vector):
        if not (module.__doc__ or "").strip():
            missing.append(module.__name__)
        for name, obj in public(module):
            if isinstance(obj, ModuleType):
                continue
            if not (inspect.getdoc(obj) or "").strip():
                missing.append(name)
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_") or not callable(member) and not isinstance(member, property) and type(member).__name__ != "getset_descriptor":
                        continue
                    if not (inspect.getdoc(member) or "").strip():
                        missing.append(f"{name}.{attr}")
    assert not missing, missing
