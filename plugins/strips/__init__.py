"""Built-in strips plugin (see plugins/__init__.py)."""
