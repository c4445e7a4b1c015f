"""Imported once by the process-pool fork server of :func:`polypat.batching.batch`.

Pays the one-time costs (plugin registry, USD, Embree, the pipeline modules) in
the server, so every worker forked from it starts warm instead of repeating them.
Importing this module has exactly these side effects and nothing else.
"""

from . import batching, metrics, pipeline, render  # noqa: F401
from .registry import get_registry

get_registry()

import embreex.rtcore_scene  # noqa: E402,F401
import pxr.Usd  # noqa: E402,F401
import pxr.UsdGeom  # noqa: E402,F401
