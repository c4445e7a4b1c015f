"""polypat's version, in a module of its own so that any module can read it without importing
the package (whose ``__init__`` imports most of polypat)."""

__version__ = "0.1.0"
