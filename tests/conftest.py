"""Test-wide settings.

polypat's on-disk cache goes to a temporary folder of the test run (``POLYPAT_CACHE_DIR``).
Third-party plugins installed in the environment are not loaded in tests
(``POLYPAT_DISABLE_PLUGIN_AUTOLOAD=1``, pytest's and datasette's habit), so a
stray installed plugin cannot change results. polypat's own built-in plugins
still load. A test that wants autoloading uses the ``plugin_autoload`` fixture.
"""

from __future__ import annotations

import os

# must be set before the first polypat.get_registry() call
os.environ.setdefault("POLYPAT_DISABLE_PLUGIN_AUTOLOAD", "1")
# the on-disk cache (polypat._disk_cache) in a folder of this run, shared with the CLI subprocesses:
# tests neither read a user's cache nor write into it
if "POLYPAT_CACHE_DIR" not in os.environ:
    import tempfile

    os.environ["POLYPAT_CACHE_DIR"] = tempfile.mkdtemp(prefix="polypat-test-cache-")

import pytest  # noqa: E402


@pytest.fixture
def plugin_autoload(monkeypatch):
    """Enable third-party plugin autoloading for one test (the registry is rebuilt around it)."""
    from polypat.registry import reset_registry

    monkeypatch.setenv("POLYPAT_DISABLE_PLUGIN_AUTOLOAD", "0")
    reset_registry()
    yield
    reset_registry()


@pytest.fixture
def fresh_registry():
    """Drop the process-wide registry before and after the test."""
    from polypat.registry import reset_registry

    reset_registry()
    yield
    reset_registry()
