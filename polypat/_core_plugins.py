"""The core's own plugin: the built-in file formats.

Registered by the registry like any other plugin (pytest's habit: built-ins
use the same hooks a third party does).
"""

from __future__ import annotations

from .hookspecs import hookimpl
from .io.formats import builtin_formats


@hookimpl
def polypat_register_formats():
    return builtin_formats()
