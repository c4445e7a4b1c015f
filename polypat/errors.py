"""Exception hierarchy.

Every error a user can cause derives from :class:`PolypatError`. The CLI prints
such errors as one line and exits non-zero; anything else is a bug and shows a
traceback only with ``--verbose``.
"""

from __future__ import annotations

__all__ = [
    "PolypatError",
    "MeshError",
    "FormatError",
    "PluginError",
    "ConfigError",
    "PatternError",
    "OptimizationError",
]


class PolypatError(Exception):
    """Base class of all user-facing polypat errors.

    Parameters
    ----------
    message : str
        What went wrong, in one line.
    path : str or os.PathLike, optional
        The file the problem is about; prefixed to the message.
    """

    def __init__(self, message: str, path=None):
        self.path = None if path is None else str(path)
        self.reason = message
        super().__init__(f"{self.path}: {message}" if self.path else message)


class MeshError(PolypatError):
    """A mesh is invalid (bad indices, non-manifold, non-finite, ...)."""


class FormatError(PolypatError):
    """A file cannot be read or written in the requested format."""


class PluginError(PolypatError):
    """A plugin failed to load, or two plugins claim the same name."""


class ConfigError(PolypatError):
    """A configuration value is missing, unknown or of the wrong type."""


class PatternError(PolypatError):
    """A pattern cannot be generated from the given base mesh."""


class OptimizationError(PolypatError):
    """The optimizer was given inputs it cannot work with."""
