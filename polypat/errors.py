"""Exception hierarchy.

Every error a user can cause derives from :class:`PolypatError`. The CLI prints
such errors as one line and exits non-zero; anything else is a bug and shows a
traceback only with ``--verbose``.
"""

from __future__ import annotations

from contextlib import contextmanager

from ._spelling import cli_text

__all__ = [
    "PolypatError",
    "MeshError",
    "FormatError",
    "PluginError",
    "ConfigError",
    "InputError",
    "PatternError",
    "OptimizationError",
    "naming",
]


class PolypatError(Exception):
    """Base class of all user-facing polypat errors.

    Parameters
    ----------
    message : str
        What went wrong, in one line.
    path : str or os.PathLike, optional
        The file the problem is about; prefixed to the message.

    Notes
    -----
    ``str(exc)`` names options in the Python API's spelling; :attr:`cli` is the same message
    with the command line's flags (``message`` a :class:`polypat._spelling.Message`).
    """

    def __init__(self, message: str, path=None):
        self.path = None if path is None else str(path)
        self.reason = message
        super().__init__(f"{self.path}: {message}" if self.path else message)

    @property
    def cli(self) -> str:
        """The message as the command line prints it (options as its flags)."""
        text = cli_text(self.reason)
        return f"{self.path}: {text}" if self.path else text


class MeshError(PolypatError):
    """A mesh is invalid (bad indices, non-manifold, non-finite, ...)."""


class FormatError(PolypatError):
    """A file cannot be read or written in the requested format."""


class PluginError(PolypatError):
    """A plugin failed to load, or two plugins claim the same name."""


class ConfigError(PolypatError):
    """A configuration value is missing, unknown or of the wrong type."""


class InputError(ConfigError):
    """A config is well formed but one of its input files cannot be read as a mesh.

    Raised while validating a config (the base mesh is read to check the pattern
    against its kind). :func:`polypat.batch` records it as that job's failure and
    runs the other jobs; elsewhere it is a :class:`ConfigError` like any other.
    """


class PatternError(PolypatError):
    """A pattern cannot be generated from the given base mesh."""


class OptimizationError(PolypatError):
    """The optimizer was given inputs it cannot work with."""


@contextmanager
def naming(path, about: str | None = None, section: str | None = None):
    """Within the block, a :class:`PolypatError` that names no file and whose message mentions
    ``about`` (e.g. ``"reference surface"``; None: any message) is re-raised as one about the file
    ``path``, so the user's one-line error says which input it is about; ``section`` (e.g. a
    config's ``"optimize"``) is put before the message."""
    try:
        yield
    except PolypatError as exc:
        if path is not None and exc.path is None and (about is None or about in exc.reason):
            reason = f"{section}: {exc.reason}" if section else exc.reason
            raise type(exc)(reason, path=path) from exc
        raise
