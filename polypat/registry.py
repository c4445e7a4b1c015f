"""The plugin registry.

:func:`get_registry` returns the process-wide :class:`Registry`, built on first
use. It registers the core's own built-in plugins (file formats), then every
entry point of the ``polypat`` group, each in isolation: a plugin that fails to
import or to register (an exception, ``SystemExit`` or another ``BaseException``, an
import that does not finish within a time limit) is recorded in :attr:`Registry.broken`
and reported, the others load; what a plugin prints while it loads goes to stderr.
Duplicate names within a kind are rejected with a clear message.

Environment variables
---------------------
``POLYPAT_DISABLE_PLUGIN_AUTOLOAD=1``
    Load only the entry points of the ``polypat`` distribution itself (the
    built-in plugins), no third-party ones. Tests use this.
``POLYPAT_PLUGIN_TIMEOUT=SECONDS``
    How long a third-party plugin's import may take (default 10): one that takes longer (hangs) is
    listed as broken and the command goes on without it; later commands skip it at once (recorded in
    polypat's disk cache, see :mod:`polypat._disk_cache`) until its files or the limit change.
``POLYPAT_BLOCK_PLUGINS=a,b``
    Entry-point names never to load (of any distribution). Blocking one of
    polypat's own built-in plugins (``patterns``, ``energies``, ...) is allowed,
    e.g. to replace them, but reported: :attr:`Registry.blocked` lists every
    skipped entry point, a warning is logged and every CLI command prints one
    line naming the blocked built-ins.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.metadata as md
import json
import logging
import os
import sys
import threading
import time
from contextlib import contextmanager, redirect_stdout
from dataclasses import dataclass
from importlib.machinery import PathFinder
from typing import Any, Iterable

import pluggy

from . import _core_plugins, hookspecs
from ._disk_cache import cache_dir
from .descriptors import KINDS, Descriptor
from .errors import PluginError, PolypatError
from .io.atomic import atomic_write_text

__all__ = [
    "Registry",
    "PluginInfo",
    "BrokenPlugin",
    "BlockedPlugin",
    "get_registry",
    "reset_registry",
    "blame_plugin",
    "blaming",
]

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "polypat"
CORE_DISTRIBUTION = "polypat"


class _Record:
    """``to_dict()`` for the registry's small records (JSON-friendly, field order kept)."""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class PluginInfo(_Record):
    """A loaded plugin: its registration name, distribution, version and what it provides."""

    name: str
    distribution: str
    version: str
    provides: dict[str, list[str]]


@dataclass(frozen=True)
class BrokenPlugin(_Record):
    """A plugin that could not be loaded, and why."""

    name: str
    distribution: str
    error: str


@dataclass(frozen=True)
class BlockedPlugin(_Record):
    """An entry point ``POLYPAT_BLOCK_PLUGINS`` kept from loading."""

    name: str
    distribution: str
    builtin: bool


def _normalize(name: str) -> str:
    return name.strip().lower().replace("_", "-")


class Registry:
    """All plugin-provided components, indexed by kind and name.

    Parameters
    ----------
    autoload : bool or None
        Load third-party entry points. ``None`` reads ``POLYPAT_DISABLE_PLUGIN_AUTOLOAD``.
    builtins : bool
        Load the ``polypat`` distribution's own entry points and the core plugins.
    entry_points : iterable of importlib.metadata.EntryPoint, optional
        Use these instead of the installed ones (tests).
    """

    def __init__(
        self,
        *,
        autoload: bool | None = None,
        builtins: bool = True,
        entry_points: Iterable[Any] | None = None,
    ):
        if autoload is None:
            autoload = os.environ.get("POLYPAT_DISABLE_PLUGIN_AUTOLOAD", "") in ("", "0")
        blocked = {
            b.strip() for b in os.environ.get("POLYPAT_BLOCK_PLUGINS", "").split(",") if b.strip()
        }
        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        self._components: dict[str, dict[str, Descriptor]] = {k: {} for k in KINDS}
        self._aliases: dict[str, dict[str, str]] = {k: {} for k in KINDS}
        self._owner: dict[tuple[str, str], str] = {}
        self.plugins: list[PluginInfo] = []
        self.broken: list[BrokenPlugin] = []
        #: entry points skipped because ``POLYPAT_BLOCK_PLUGINS`` names them
        self.blocked: list[BlockedPlugin] = []
        if builtins:
            self._add_plugin(
                _core_plugins, "polypat.core", CORE_DISTRIBUTION, _version(CORE_DISTRIBUTION)
            )
        eps = (
            list(md.entry_points(group=ENTRY_POINT_GROUP))
            if entry_points is None
            else list(entry_points)
        )
        for ep in sorted(eps, key=lambda e: (_dist_name(e) != CORE_DISTRIBUTION, e.name)):
            dist = _dist_name(ep)
            is_core = dist == CORE_DISTRIBUTION
            if (is_core and not builtins) or (not is_core and not autoload):
                continue
            if ep.name in blocked:
                self.blocked.append(BlockedPlugin(ep.name, dist, is_core))
                continue
            if self.pm.has_plugin(ep.name):
                taken = next(
                    (p.distribution for p in self.plugins if p.name == ep.name), "another plugin"
                )
                self._broken(ep.name, dist, f"plugin name {ep.name!r} is already taken by {taken}")
                continue
            self.load_entry_point(ep)
        #: names in ``POLYPAT_BLOCK_PLUGINS`` that no installed entry point has (a typo blocks nothing)
        self.blocked_unknown: list[str] = sorted(blocked - {ep.name for ep in eps})
        if self.blocked_builtins:
            log.warning("%s", self.blocked_builtins_message())

    @property
    def blocked_builtins(self) -> list[str]:
        """Names of polypat's own plugins that ``POLYPAT_BLOCK_PLUGINS`` kept from loading."""
        return [b.name for b in self.blocked if b.builtin]

    def blocked_builtins_message(self) -> str:
        """One line naming the blocked built-in plugins (empty if none is blocked)."""
        names = self.blocked_builtins
        if not names:
            return ""
        return (
            f"POLYPAT_BLOCK_PLUGINS blocks {len(names)} of polypat's built-in plugins "
            f"({', '.join(names)}): what they provide is missing"
        )

    # ------------------------------------------------------------ loading
    def load_entry_point(self, ep, *, timeout: float | None = None) -> bool:
        """Load and register one entry point; on failure record it in :attr:`broken`.

        The import runs in a thread given ``timeout`` seconds (default: ``POLYPAT_PLUGIN_TIMEOUT``,
        else :data:`IMPORT_TIMEOUT`; polypat's own plugins are imported directly): one that does not
        finish by then is recorded as broken and left behind (its thread runs on, the command does
        not wait for it). Whatever the import raises -- ``SystemExit`` and other ``BaseException``
        subclasses included, Ctrl-C excepted -- only breaks that plugin, and what it prints goes to
        stderr (stdout is kept for ``--json``).
        """
        dist = _dist_name(ep)
        core = dist == CORE_DISTRIBUTION
        with _stdout_to_stderr():
            if core:
                try:
                    obj, error = ep.load(), None
                except Exception as exc:
                    obj, error = None, f"import failed: {type(exc).__name__}: {exc}"
            else:
                obj, error = _import_with_deadline(
                    ep, import_timeout() if timeout is None else timeout
                )
            if error is not None:  # a broken plugin must not take the others down
                self._broken(ep.name, dist, error)
                return False
            return self._add_plugin(obj, ep.name, dist, _version(dist))

    def register(
        self, plugin: Any, name: str, distribution: str = "<local>", version: str = ""
    ) -> bool:
        """Register a plugin object (module, instance) directly, e.g. from a script or a test.

        Raises
        ------
        PluginError
            If the plugin is invalid or provides a name that is already taken.
        """
        ok = self._add_plugin(plugin, name, distribution, version)
        if not ok:
            raise PluginError(
                f"plugin {name!r} ({f'{distribution} {version}'.strip()}) not loaded: "
                f"{self.broken[-1].error}"
            )
        return ok

    def _broken(self, name: str, dist: str, error: str) -> None:
        log.warning("plugin %s (%s) not loaded: %s", name, dist, error)
        self.broken.append(BrokenPlugin(name, dist, error))

    def _add_plugin(self, obj: Any, name: str, dist: str, version: str) -> bool:
        try:
            self.pm.register(obj, name=name)
        except BaseException as exc:
            if isinstance(exc, KeyboardInterrupt):
                raise
            self._broken(name, dist, f"registration failed: {_describe(exc)}")
            return False
        provided: dict[str, list[Descriptor]] = {}
        try:
            self.pm.check_pending()
            for kind, (cls, hook) in KINDS.items():
                impls = [i for i in getattr(self.pm.hook, hook).get_hookimpls() if i.plugin is obj]
                items: list[Descriptor] = []
                for impl in impls:
                    try:
                        result = impl.function()
                    except BaseException as exc:
                        if isinstance(exc, KeyboardInterrupt):
                            raise
                        raise PluginError(f"hook {hook}() raised {_describe(exc)}") from exc
                    if result is None:
                        continue
                    if not isinstance(result, (list, tuple)):
                        raise PluginError(
                            f"hook {hook}() returned {type(result).__name__}, expected a list of "
                            f"{cls.__name__}"
                        )
                    for d in result:
                        if not isinstance(d, cls):
                            raise PluginError(
                                f"hook {hook}() returned a list holding {type(d).__name__}, "
                                f"expected {cls.__name__}"
                            )
                        items.append(d)
                if items:
                    provided[kind] = items
            for kind, items in provided.items():
                seen = set()
                for d in items:
                    for key in (d.name, *d.aliases):
                        k = _normalize(key)
                        if k in seen:
                            raise PluginError(f"provides {kind} {key!r} twice")
                        seen.add(k)
                        owner = self._owner.get((kind, k))
                        if owner is not None:
                            raise PluginError(
                                f"{kind} {key!r} is already provided by plugin {owner!r}"
                            )
        except Exception as exc:
            self.pm.unregister(obj)
            reason = exc.reason if isinstance(exc, PluginError) else f"{type(exc).__name__}: {exc}"
            self._broken(name, dist, reason)
            return False
        for kind, items in provided.items():
            for d in items:
                self._components[kind][d.name] = d
                for key in (d.name, *d.aliases):
                    self._aliases[kind][_normalize(key)] = d.name
                    self._owner[(kind, _normalize(key))] = name
        self.plugins.append(
            PluginInfo(name, dist, version, {k: [d.name for d in v] for k, v in provided.items()})
        )
        return True

    # ------------------------------------------------------------ queries
    def names(self, kind: str) -> list[str]:
        """Sorted names of the components of ``kind``."""
        return sorted(self._components[kind])

    def all(self, kind: str) -> list[Descriptor]:
        """The descriptors of ``kind``, sorted by name."""
        return [self._components[kind][n] for n in self.names(kind)]

    def find(self, kind: str, name: str) -> Descriptor | None:
        """The descriptor called ``name`` (or an alias of it), or None (also for a ``name`` that is no str)."""
        if not isinstance(name, str):
            return None
        canon = self._aliases[kind].get(_normalize(name))
        return None if canon is None else self._components[kind][canon]

    def get(self, kind: str, name: str) -> Descriptor:
        """Like :meth:`find`, but raise :class:`PluginError` listing the known names."""
        d = self.find(kind, name)
        if d is None:
            known = ", ".join(self.names(kind)) or "none installed"
            raise PluginError(f"unknown {kind} {name!r}; known: {known}")
        return d

    def owner(self, kind: str, name: str) -> str | None:
        """The plugin that registered ``name``."""
        return self._owner.get((kind, _normalize(name)))

    def plugin_of(self, kind: str, name: str) -> PluginInfo | None:
        """The loaded plugin that registered the component ``name`` of ``kind``, or None."""
        owner = self.owner(kind, name)
        return next((p for p in self.plugins if p.name == owner), None)

    def third_party(self, kind: str, name: str) -> PluginInfo | None:
        """The plugin that registered ``name`` if it comes from another distribution than polypat."""
        info = self.plugin_of(kind, name)
        return info if info is not None and info.distribution != CORE_DISTRIBUTION else None

    def describe_owner(self, kind: str, name: str) -> str:
        """``" of plugin 'p' (dist 1.0)"``: who provides ``name``, for error messages ("" if unknown)."""
        info = self.plugin_of(kind, name)
        if info is None:
            return ""
        return f" of plugin {info.name!r} ({f'{info.distribution} {info.version}'.strip()})"


#: seconds a third-party plugin's import may take before it is given up (``POLYPAT_PLUGIN_TIMEOUT``)
IMPORT_TIMEOUT = 10.0


def import_timeout() -> float:
    """``POLYPAT_PLUGIN_TIMEOUT`` (seconds) if set to a positive number, else :data:`IMPORT_TIMEOUT`."""
    try:
        value = float(os.environ.get("POLYPAT_PLUGIN_TIMEOUT", ""))
    except ValueError:
        return IMPORT_TIMEOUT
    return value if value > 0 else IMPORT_TIMEOUT


def _describe(exc: BaseException) -> str:
    """``SystemExit(3)`` / ``RuntimeError: text``: what a plugin raised, in one line."""
    name = type(exc).__name__
    if isinstance(exc, SystemExit):
        return f"{name}({exc.code!r})"
    text = str(exc).strip().splitlines()
    return f"{name}: {text[0]}" if text else name


def _import_with_deadline(ep, timeout: float) -> tuple[Any, str | None]:
    """``(ep.load(), None)``, or ``(None, why it failed)``: the import runs in a daemon thread
    joined for ``timeout`` seconds (a hanging plugin is left behind). An import that timed out
    before, with the same fingerprint, is not tried again."""
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["obj"] = ep.load()
        except BaseException as exc:  # SystemExit, a BaseException subclass: only this plugin fails
            box["exc"] = exc

    key = _fingerprint(ep, timeout)
    earlier = _hung_imports().get(key) if key else None
    if isinstance(earlier, dict):
        return None, (
            f"import did not finish within {timeout:g} s on an earlier run ({earlier.get('when', '?')}); "
            "not tried again until its files change (POLYPAT_PLUGIN_TIMEOUT sets the limit)"
        )
    thread = threading.Thread(target=target, name=f"polypat-plugin-import-{ep.name}", daemon=True)
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        if key:
            _remember_hung(key, ep)
        return None, (
            f"import did not finish within {timeout:g} s (hangs?); skipped "
            "(POLYPAT_PLUGIN_TIMEOUT sets the limit)"
        )
    if "exc" in box:
        return None, f"import failed: {_describe(box['exc'])}"
    return box["obj"], None


_HUNG_FILE = "plugin-import-timeouts.json"


def _fingerprint(ep, timeout: float) -> str | None:
    """A hash of what decides whether a plugin's import hangs again: its distribution, version and
    entry point, the time limit, and the size and time of its RECORD, entry_points.txt and
    top-level module file (found without importing anything). None if nothing can be found."""
    dist = getattr(ep, "dist", None)
    parts = [_dist_name(ep), str(getattr(dist, "version", "")), ep.name, ep.value, f"{timeout:g}"]
    paths = []
    root = getattr(dist, "_path", None)
    if root is not None:
        paths += [os.path.join(str(root), "RECORD"), os.path.join(str(root), "entry_points.txt")]
    try:
        spec = PathFinder.find_spec(ep.value.split(":")[0].split(".")[0].strip())
        if spec is not None and spec.origin:
            paths.append(spec.origin)
    except (ImportError, ValueError, AttributeError):
        pass
    found = False
    for p in paths:
        try:
            st = os.stat(p)
        except OSError:
            continue
        found = True
        parts.append(f"{p}:{st.st_mtime_ns}:{st.st_size}")
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:20] if found else None


_HUNG: dict[str, dict] = {}  # cache folder -> its records, read once per process


def _hung_imports() -> dict:
    """Fingerprint -> record of the plugin imports that timed out (in polypat's disk cache)."""
    folder = cache_dir()
    if folder is None:
        return {}
    if str(folder) not in _HUNG:
        try:
            data = json.loads((folder / _HUNG_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            data = {}
        _HUNG[str(folder)] = data if isinstance(data, dict) else {}
    return _HUNG[str(folder)]


def _remember_hung(key: str, ep) -> None:
    """Record a timed-out import, so that later commands do not wait for it again."""
    folder = cache_dir()
    if folder is None:
        return
    _HUNG.pop(str(folder), None)  # (another process may have added records meanwhile)
    entries = dict(_hung_imports())
    _HUNG[str(folder)] = entries
    entries[key] = {
        "name": ep.name,
        "distribution": _dist_name(ep),
        "when": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime()),
    }
    try:
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(folder / _HUNG_FILE, json.dumps(entries, indent=1, sort_keys=True))
    except OSError:
        pass  # no cache: the next command waits again


@contextmanager
def _stdout_to_stderr():
    """Within the block, what is written to stdout (``print``, and C code writing to fd 1) goes to
    stderr: a plugin printing while it loads must not break a command's ``--json`` output."""
    saved = None
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
    except (
        OSError,
        ValueError,
        AttributeError,
    ):  # no fd 1 / 2 (closed, embedded): Python level only
        if saved is not None:
            os.close(saved)
        saved = None
    try:
        with redirect_stdout(sys.stderr):
            yield
    finally:
        if saved is not None:
            try:
                sys.stderr.flush()
            except (OSError, ValueError):
                pass
            os.dup2(saved, 1)
            os.close(saved)


_DIST_NAMES: dict[str, str] = {}


def _dist_name(ep) -> str:
    """Distribution that provides ``ep`` (cached per distribution: reading the name parses its
    METADATA file, ~2 ms per call, and every entry point of a distribution asks)."""
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "<unknown>"
    key = str(getattr(dist, "_path", id(dist)))
    name = _DIST_NAMES.get(key)
    if name is None:
        name = _DIST_NAMES[key] = dist.name
    return name


@functools.lru_cache(maxsize=None)
def _version(dist: str) -> str:
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return ""


def blame_plugin(kind: str, name: str, what: str, exc: Exception) -> None:
    """Raise a one-line :class:`~polypat.errors.PluginError` naming the third-party plugin whose
    component ``name`` of ``kind`` raised ``exc``.

    Returns without raising if ``exc`` is a :class:`~polypat.errors.PolypatError` (a user error,
    already one line) or ``name`` belongs to polypat's own plugins (a bug in polypat stays an
    internal error, with its traceback under ``--verbose``).

    Parameters
    ----------
    kind : str
        Registry kind (``"pattern"``, ``"energy"``, ``"solver"``, ...).
    name : str
        The component's registry name.
    what : str
        How the message calls the component (``"pattern operator"``, ``"energy term"``).
    exc : Exception
        What the plugin raised (chained as the cause).
    """
    if isinstance(exc, PolypatError):
        return
    info = get_registry().third_party(kind, name)
    if info is not None:
        raise PluginError(
            f"{what} {name!r} of plugin {info.name!r} ({info.distribution} {info.version}) "
            f"failed: {type(exc).__name__}: {exc}"
        ) from exc


@contextmanager
def blaming(kind: str, name: str, what: str):
    """Within the block, an exception raised by a third-party component becomes the one-line
    :class:`~polypat.errors.PluginError` of :func:`blame_plugin`; anything else passes unchanged."""
    try:
        yield
    except Exception as exc:
        blame_plugin(kind, name, what, exc)
        raise


_REGISTRY: Registry | None = None
_LOCK = threading.Lock()


def get_registry() -> Registry:
    """The process-wide registry (built on first call)."""
    global _REGISTRY
    with _LOCK:
        if _REGISTRY is None:
            _REGISTRY = Registry()
        return _REGISTRY


def reset_registry(registry: Registry | None = None) -> None:
    """Drop (or replace) the process-wide registry; the next :func:`get_registry` rebuilds it."""
    global _REGISTRY
    with _LOCK:
        _REGISTRY = registry
