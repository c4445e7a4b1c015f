"""Built-in solvers plugin (see plugins/__init__.py)."""
