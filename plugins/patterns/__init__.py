"""Built-in patterns plugin (see plugins/__init__.py)."""
