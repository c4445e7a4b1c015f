"""The public Python API as a designer scripting polypat uses it: names, types and argument errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import polypat
from polypat.errors import OptimizationError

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


_PATCH = Path(__file__).resolve().parents[1] / "samples" / "meshes"


@pytest.mark.parametrize("kwargs, needle", [
    ({"iterations": 2.5}, "iterations must be an integer, got 2.5"),
    ({"iterations": "5"}, "iterations must be an integer, got '5'"),
    ({"tolerance": "a"}, "tolerance must be a positive number, got 'a'"),
    ({"beta": -1.0}, "beta must be >= 0, got -1.0"),
    ({"weights": {"planarity": "a"}}, "weights['planarity'] must be a finite number, got 'a'"),
    ({"weights": {"closeness": -1}}, "weights['closeness'] must be >= 0, got -1"),
    ({"weights": [1.0]}, "weights must be a mapping of term names to numbers, got list"),
    ({"fixed_vertices": [10**6]}, "fixed_vertices: vertex index 1000000 out of range"),
    ({"fixed_vertices": [True, False]}, "fixed_vertices: a bool mask must have one entry per vertex"),
    ({"fixed_vertices": [0.5]}, "fixed_vertices must be vertex indices (integers) or a bool mask"),
    ({"solver_options": {"zz": 1}}, "solver 'guided-projection': "),
    ({"callback": 3}, "callback must be callable or None, got int"),
])
def test_optimize_argument_errors_name_the_argument(kwargs, needle):
    pattern = polypat.load(_PATCH / "quad_patch.obj")
    with pytest.raises(OptimizationError) as err:
        polypat.optimize(pattern, _PATCH / "reference.obj", **kwargs)
    assert needle in str(err.value)
