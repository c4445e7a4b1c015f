"""Registering polypat's codeless USD schema (``PolypatPatternAPI``, ``PolypatSymmetryAPI``).

The schema files (``schema.usda`` and the generated ``generatedSchema.usda`` +
``plugInfo.json``) ship in :mod:`polypat.schemas`. USD only sees a schema
plugin registered *before* its schema registry is first built (by
``Usd.SchemaRegistry()``, ``UsdGeom.Mesh.Define`` and the like); registering
later fails silently. So :func:`register` runs at ``import polypat``:

* if no ``pxr`` module is loaded yet, it only prepends the schema folder to the
  ``PXR_PLUGINPATH_NAME`` environment variable, which USD reads when its
  libraries load (no ``pxr`` import, so ``import polypat`` stays fast; USD
  tools started from this process see the schema too);
* otherwise it calls ``Plug.Registry().RegisterPlugins``.

:func:`verify` (called by the USD reader/writer) checks that the schema is
known. If it is not (``pxr`` had already built its schema registry, or
``POLYPAT_NO_USD_SCHEMA=1`` disabled registration), the writers fall back to
``prim.AddAppliedSchema`` plus explicitly typed attributes, which writes the
same scene description.
"""

from __future__ import annotations

import os
import sys
from functools import lru_cache
from importlib.resources import files

__all__ = ["register", "verify", "status", "schema_dir", "DISABLE_ENV", "API_SCHEMAS"]

#: set to 1 to skip registering the schema (files are still written, untyped by the schema)
DISABLE_ENV = "POLYPAT_NO_USD_SCHEMA"
_PLUGINPATH_ENV = "PXR_PLUGINPATH_NAME"

#: the applied API schemas the plugin defines
API_SCHEMAS = ("PolypatPatternAPI", "PolypatSymmetryAPI")

_state = {"method": None}


def disabled() -> bool:
    """True if ``POLYPAT_NO_USD_SCHEMA`` asks not to register the schema."""
    return os.environ.get(DISABLE_ENV, "") not in ("", "0")


def schema_dir() -> str:
    """The folder holding ``plugInfo.json`` (the installed ``polypat.schemas`` package)."""
    return str(files("polypat.schemas"))


def register() -> str | None:
    """Make the schema known to USD; call before USD builds its schema registry.

    Returns
    -------
    str or None
        ``"environment"`` or ``"plug"`` (how it was registered), or None if disabled.
    """
    if disabled():
        _state["method"] = None
        return None
    if _state["method"] is not None:
        return _state["method"]
    path = schema_dir()
    if not any(m == "pxr" or m.startswith("pxr.") for m in sys.modules):
        current = os.environ.get(_PLUGINPATH_ENV, "")
        parts = current.split(os.pathsep) if current else []
        if path not in parts:
            os.environ[_PLUGINPATH_ENV] = os.pathsep.join([path, *parts])
        _state["method"] = "environment"
    else:
        from pxr import Plug  # lazy: pxr is slow to import

        Plug.Registry().RegisterPlugins(path)
        _state["method"] = "plug"
    return _state["method"]


@lru_cache(maxsize=1)
def verify() -> bool:
    """True if USD's schema registry knows every polypat API schema.

    Builds USD's schema registry (if not built yet): call only when USD is about
    to be used anyway.
    """
    if disabled():
        return False
    from pxr import Plug, Usd  # lazy: pxr is slow to import

    Plug.Registry().RegisterPlugins(
        schema_dir()
    )  # no-op if already registered; too late is harmless
    reg = Usd.SchemaRegistry()
    return all(reg.FindAppliedAPIPrimDefinition(name) is not None for name in API_SCHEMAS)


def status() -> str:
    """``"registered"``, ``"disabled"`` or ``"unregistered"`` (too late: fallback writing)."""
    if disabled():
        return "disabled"
    return "registered" if verify() else "unregistered"
