"""Built-in symmetry plugin (see plugins/__init__.py)."""
