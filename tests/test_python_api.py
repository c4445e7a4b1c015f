"""The public Python API as a designer scripting polypat uses it: names, types and argument errors."""

from __future__ import annotations

import subprocess
import sys

_IMPORT_ORDER = """
import inspect, polypat
from polypat.optimize import DEFAULT_TERMS   # imports the subpackage before polypat.optimize is read
import polypat.batch
assert callable(polypat.optimize) and callable(polypat.batch), (polypat.optimize, polypat.batch)
assert polypat.optimize.EnergyTerm.__name__ == "EnergyTerm"
assert polypat.batch.BatchResult.__name__ == "BatchResult"
assert "iterations" in inspect.signature(polypat.optimize).parameters
assert "jobs" in inspect.signature(polypat.batch).parameters
assert polypat.metrics.__name__ == "polypat.metrics" and polypat.render.__name__ == "polypat.render"
print("ok")
"""


def test_optimize_and_batch_are_the_same_callables_whatever_the_import_order():
    out = subprocess.run([sys.executable, "-c", _IMPORT_ORDER], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
