"""The errors templar raises: ``ValueError`` subclasses that carry the field at fault."""

from __future__ import annotations

__all__ = [
    "TemplarError",
    "SpecError",
    "WorldError",
    "ActionError",
    "AgentError",
    "LibraryError",
    "PipelineError",
]


class TemplarError(ValueError):
    """Bad input to templar; ``field`` is the dotted path of the value at fault ("" if none)."""

    def __init__(self, message: str, field: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.field = field

    def __reduce__(self) -> tuple[type[TemplarError], tuple[str, str]]:
        return (type(self), (self.message, self.field))


class SpecError(TemplarError):
    """A spec field that does not parse or is out of range (``field``: ``world.sides_min``)."""


class WorldError(TemplarError):
    """A world that cannot be generated, read from GeoJSON or planned."""


class ActionError(TemplarError):
    """An action outside the action space."""


class AgentError(TemplarError):
    """An unknown agent, a missing library, or an info dict lacking what the agent reads."""


class LibraryError(TemplarError):
    """A library or contexts file that is corrupt, truncated or of another version."""


class PipelineError(TemplarError):
    """A pipeline stage (explore, contexts, train, evaluate) that failed on its input."""
