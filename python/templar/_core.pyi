"""Type stubs of ``templar._core``, the compiled core (crates/templar-py)."""

from os import PathLike
from typing import Any, final

from typing_extensions import Self

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "Agent",
    "Contexts",
    "GridCore",
    "Library",
    "NavCore",
    "Spec",
    "VectorCore",
    "World",
    "agent_names",
    "episode_world_seed",
    "evaluate",
    "explore",
    "fit_contexts",
    "merge",
    "rust_step_seconds",
    "train",
]

__version__: str

_Float32Array = npt.NDArray[np.float32]

def episode_world_seed(base: int, k: int) -> int:
    """The world seed of the ``k``-th episode after ``reset(seed=base)``."""

def rust_step_seconds(world: int, steps: int, spec: dict[str, Any] | Spec | None = None) -> float:
    """Seconds ``steps`` steps of ``NavigationEnv.step`` take inside Rust (the benchmark's
    reference)."""

def agent_names() -> list[str]:
    """The agent names ``templar.agents.make`` knows."""

@final
class Spec:
    """An experiment spec: every parameter of a run, the paper's values as defaults; built from
    a dict of the TOML file's schema (bad fields raise ``SpecError`` naming the field)."""

    def __new__(cls, spec: dict[str, Any] | Spec | str | None = None) -> Self: ...
    @staticmethod
    def from_toml(text: str) -> Spec:
        """The spec of a TOML file's text."""
    def quick(self) -> Spec:
        """The small pipeline of ``reproduce --quick`` with this spec's other fields."""
    @property
    def seed(self) -> int:
        """The master seed."""
    def to_dict(self) -> dict[str, Any]:
        """Every field, of the TOML file's schema."""
    def to_json(self) -> str:
        """Every field as JSON text."""

@final
class NavCore:
    """One navigation episode at a time, stepped by the caller (``templar.NavigationEnv``)."""

    def __new__(
        cls,
        spec: dict[str, Any] | Spec | None = None,
        reward: dict[str, float] | None = None,
        max_steps: int | None = None,
        privileged: bool = False,
    ) -> Self: ...
    @property
    def spec(self) -> Spec:
        """The spec."""
    @property
    def rays(self) -> int:
        """Number of range sensors."""
    def reset(
        self, world: int | World | dict[str, Any] | str, default_seed: int = 0
    ) -> tuple[_Float32Array, dict[str, Any]]:
        """Starts an episode in ``world`` (a seed, a World or GeoJSON)."""
    def step_discrete(self, a: int) -> tuple[_Float32Array, float, bool, bool, dict[str, Any]]:
        """One step of discrete action ``a``."""
    def step_continuous(self, heading: float, speed: float) -> tuple[_Float32Array, float, bool, bool, dict[str, Any]]:
        """One step toward ``heading`` at ``speed``."""
    def world_geojson(self) -> dict[str, Any]:
        """The current world as GeoJSON."""
    def render(self, size: int = 400) -> npt.NDArray[np.uint8]:
        """A ``size x size x 3`` RGB frame."""
    def state(self) -> str:
        """The settings and the episode's history, as JSON."""
    @staticmethod
    def from_state(state: str) -> NavCore:
        """The environment a ``state`` describes, its episode replayed."""

@final
class World:
    """One world: walls, obstacles at t = 0, start, goal, seed."""

    @staticmethod
    def from_geojson(geojson: dict[str, Any] | str) -> World:
        """A world from GeoJSON."""
    @property
    def seed(self) -> int:
        """The world's seed."""
    @property
    def boundary(self) -> _Float32Array:
        """The boundary polygon."""
    @property
    def obstacles(self) -> _Float32Array:
        """The obstacles at t = 0 (x, y, radius)."""
    @property
    def start(self) -> _Float32Array:
        """Where the agent starts."""
    @property
    def goal(self) -> _Float32Array:
        """Where it must go."""
    def geojson(self) -> dict[str, Any]:
        """The world as GeoJSON."""

@final
class GridCore:
    """One grid environment (``templar.grid.GridEnv``)."""

    def __new__(
        cls,
        spec: dict[str, Any] | None = None,
        reward: dict[str, float] | None = None,
        max_steps: int | None = None,
    ) -> Self: ...
    def spec(self) -> dict[str, Any]:
        """The spec as a dict."""
    def reset(self, world_seed: int) -> tuple[_Float32Array, dict[str, Any]]:
        """Starts an episode in world ``world_seed``."""
    def step(self, a: int) -> tuple[_Float32Array, float, bool, bool, dict[str, Any]]:
        """One step of action ``a``."""
    def render(self, cell: int) -> npt.NDArray[np.uint8] | None:
        """The frame, ``cell`` pixels per cell."""

@final
class VectorCore:
    """N navigation worlds stepped together in Rust (``templar.vector.NavigationVectorEnv``)."""

    def __new__(
        cls,
        num_envs: int,
        spec: dict[str, Any] | Spec | None = None,
        reward: dict[str, float] | None = None,
        max_steps: int | None = None,
    ) -> Self: ...
    @property
    def num_envs(self) -> int:
        """Number of worlds."""
    @property
    def spec(self) -> Spec:
        """The spec."""
    def reset(
        self, seeds: list[int] | None = None, world: int | World | dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Resets every world."""
    def step_discrete(
        self, actions: npt.NDArray[np.int64]
    ) -> tuple[_Float32Array, _Float32Array, npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]]:
        """One step of discrete actions."""
    def step_continuous(
        self, actions: npt.NDArray[np.float32]
    ) -> tuple[_Float32Array, _Float32Array, npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]]:
        """One step of (heading, speed) actions."""
    def render(self, size: int = 400) -> npt.NDArray[np.uint8]:
        """Every world's frame, ``N x size x size x 3``."""

@final
class Contexts:
    """Landmark contexts learned from observations."""

    def __len__(self) -> int: ...
    @property
    def tau(self) -> float | None:
        """The unfamiliarity threshold."""
    @property
    def prototypes(self) -> _Float32Array:
        """The landmark prototypes, one row per landmark."""
    @property
    def stats(self) -> dict[str, Any] | None:
        """The perception measurements."""
    def to_json(self) -> str:
        """The contexts as JSON text."""
    @staticmethod
    def from_json(text: str) -> Contexts:
        """Contexts from JSON text (or a CLI contexts file's)."""

@final
class Library:
    """A capability library (the CLI's ``library.json``)."""

    @staticmethod
    def load(path: str | PathLike[str]) -> Library:
        """Reads a library file."""
    def save(self, path: str | PathLike[str], force: bool = False) -> None:
        """Writes the library atomically."""
    def to_bytes(self) -> bytes:
        """The library file's bytes."""
    @staticmethod
    def from_bytes(data: bytes) -> Library:
        """A library from a file's bytes."""
    @property
    def capabilities(self) -> list[dict[str, Any]]:
        """The capabilities as plain records."""
    @property
    def contexts(self) -> Contexts:
        """The landmark contexts."""
    @property
    def provenance(self) -> dict[str, Any]:
        """What produced the library."""
    @property
    def spec(self) -> Spec | None:
        """The spec the library was trained under."""
    def __len__(self) -> int: ...

@final
class Agent:
    """A navigation controller of the registry."""

    def __new__(
        cls,
        name: str,
        library: Library | None = None,
        spec: dict[str, Any] | Spec | None = None,
        discrete: bool = False,
    ) -> Self: ...
    @property
    def name(self) -> str:
        """The agent's name."""
    @property
    def privileged(self) -> bool:
        """Whether it needs the true obstacle states."""
    def reset(self, world: World | dict[str, Any]) -> None:
        """Prepares the agent for an episode in ``world``."""
    def act(self, obs: Any, info: dict[str, Any]) -> Any:
        """The next action."""

def explore(spec: dict[str, Any] | Spec | None = None, seed: int | None = None) -> _Float32Array:
    """Random exploration of the training worlds."""

def fit_contexts(
    observations: _Float32Array, params: dict[str, Any] | Spec | None = None, seed: int | None = None
) -> Contexts:
    """Landmark contexts from observations."""

def train(contexts: Contexts, spec: dict[str, Any] | Spec | None = None, seed: int | None = None) -> Library:
    """The capability library for ``contexts``."""

def evaluate(
    library: Library | None = None,
    agents: list[str] | None = None,
    worlds: int | None = None,
    seed: int | None = None,
    spec: dict[str, Any] | Spec | None = None,
    shard: tuple[int, int] | None = None,
) -> dict[str, Any]:
    """The evaluation summary with episodes (of one shard with ``shard``)."""

def merge(shards: list[dict[str, Any]]) -> dict[str, Any]:
    """The shards' evaluation results as the unsharded one."""
