"""Built-in surfaces plugin (see plugins/__init__.py)."""
