"""Built-in energies plugin (see plugins/__init__.py)."""
