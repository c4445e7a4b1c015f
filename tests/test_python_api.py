"""The public Python API as a designer scripting polypat uses it: names, types and argument errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import polypat
from polypat.errors import ConfigError, OptimizationError, PatternError, PluginError

_IMPORT_ORDER = """
import inspect, polypat
from polypat.optimization import DEFAULT_TERMS   # the package, imported before polypat.optimize is read
import polypat.batching
assert callable(polypat.optimize) and callable(polypat.batch), (polypat.optimize, polypat.batch)
assert polypat.optimization.EnergyTerm.__name__ == "EnergyTerm"
assert polypat.optimize is polypat.optimization.optimize  # a plain function
assert polypat.batching.BatchResult.__name__ == "BatchResult"
assert "iterations" in inspect.signature(polypat.optimize).parameters
assert "jobs" in inspect.signature(polypat.batch).parameters
assert polypat.metrics.__name__ == "polypat.metrics" and polypat.render.__name__ == "polypat.render"
print("ok")
"""


def test_optimize_and_batch_are_the_same_callables_whatever_the_import_order():
    out = subprocess.run(
        [sys.executable, "-c", _IMPORT_ORDER], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


_PATCH = Path(__file__).resolve().parents[1] / "samples" / "meshes"


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"iterations": 2.5}, "iterations must be an integer, got 2.5"),
        ({"iterations": "5"}, "iterations must be an integer, got '5'"),
        ({"tolerance": "a"}, "tolerance must be a positive number, got 'a'"),
        ({"beta": -1.0}, "beta must be >= 0, got -1.0"),
        ({"weights": {"planarity": "a"}}, "weights['planarity'] must be a finite number, got 'a'"),
        ({"weights": {"closeness": -1}}, "weights['closeness'] must be >= 0, got -1"),
        ({"weights": [1.0]}, "weights must be a mapping of term names to numbers, got list"),
        ({"fixed_vertices": [10**6]}, "fixed_vertices: vertex index 1000000 out of range"),
        (
            {"fixed_vertices": [True, False]},
            "fixed_vertices: a bool mask must have one entry per vertex",
        ),
        (
            {"fixed_vertices": [0.5]},
            "fixed_vertices must be vertex indices (integers) or a bool mask",
        ),
        ({"solver_options": {"zz": 1}}, "solver 'guided-projection': "),
        ({"callback": 3}, "callback must be callable or None, got int"),
    ],
)
def test_optimize_argument_errors_name_the_argument(kwargs, needle):
    pattern = polypat.load(_PATCH / "quad_patch.obj")
    with pytest.raises(OptimizationError) as err:
        polypat.optimize(pattern, _PATCH / "reference.obj", **kwargs)
    assert needle in str(err.value)


@pytest.mark.parametrize(
    "reference, kwargs, needle",
    [
        (
            "torus",
            {"face": 300},
            "make_base on a parametric surface takes no option 'face'; options: edge_length, faces,",
        ),
        ("torus", {"method": "isotropic"}, "takes no option 'method'"),
        ("torus", {"faces": "a"}, "faces must be an integer, got 'a'"),
        ("torus", {"faces": 0}, "faces must be >= 1, got 0"),
        ("torus", {"edge_length": "1"}, "edge_length must be a positive number, got '1'"),
        (
            42,
            {},
            "reference must be a ParametricSurface, a surface name, a mesh file's path, a PolyMesh or a "
            "trimesh.Trimesh, got int",
        ),
    ],
)
def test_make_base_refuses_what_it_would_ignore_or_trip_over(reference, kwargs, needle):
    with pytest.raises(ConfigError) as err:
        polypat.make_base(reference, "hex", **kwargs)
    assert needle in str(err.value)


def test_make_base_on_a_mesh_refuses_lattice_options():
    mesh = polypat.load_reference(_PATCH / "reference.obj")
    with pytest.raises(ConfigError, match="make_base on a mesh takes no option 'reparametrize'"):
        polypat.make_base(mesh, "hex", reparametrize=False)


def test_names_that_are_no_str_are_one_error():
    base = polypat.lattice.planar("hex", 3, 3)
    with pytest.raises(
        PatternError, match="pattern must be a name such as '3.4.6.4' .a str., got int 3464"
    ):
        polypat.generate(base, 3464)
    with pytest.raises(PluginError, match="unknown surface 3; known: "):
        polypat.surface(3)


def test_load_save_and_generate_argument_errors_name_what_is_wrong(tmp_path):
    from polypat import lattice
    from polypat.errors import FormatError

    with pytest.raises(FormatError, match="a file path .* got int 42"):
        polypat.load(42)
    with pytest.raises(
        FormatError, match="meshes must be a PolyMesh or a sequence of them, got str"
    ):
        polypat.save(tmp_path / "x.usda", "notamesh")
    with pytest.raises(FormatError, match="meshes must be PolyMesh objects, got int"):
        polypat.save(tmp_path / "x.usda", [1])
    assert not (tmp_path / "x.usda").exists()
    base = lattice.planar("hex", 3, 3)
    with pytest.raises(PatternError, match="option ratio must be a number .* got 'a'"):
        polypat.generate(base, "3.4.6.4", ratio="a")


def test_meshes_validate_and_batch_refuse_what_they_cannot_read():
    from polypat import MeshError, PolyMesh

    with pytest.raises(MeshError, match="vertices must be numbers of shape"):
        PolyMesh("a", [[0, 1, 2]])
    with pytest.raises(MeshError, match="faces must be sequences of vertex indices"):
        PolyMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, "b", 2]])
    with pytest.raises(MeshError, match="validate needs a PolyMesh, got str"):
        polypat.validate("a")
    for configs in (42, [42]):
        with pytest.raises(ConfigError, match="configs must be config files"):
            polypat.batch(configs)


def _calls():
    """(call, error class, message part): public functions given what a script gets wrong. Before, each
    raised a raw IndexError / AttributeError / TypeError / ValueError from inside polypat."""
    import numpy as np

    from polypat import PolyMesh, lattice, strips, symmetry
    from polypat.errors import MeshError

    quad = lattice.lift(lattice.planar("quad", 4, 4), lambda x, y: 0.05 * x * y)
    ref = lattice.lift(lattice.planar("tri", 20, 20, edge_length=0.4), lambda x, y: 0.05 * x * y)
    bad = PolyMesh(quad.vertices, np.r_[quad.face_indices[:-1], 100000].reshape(-1, 4))
    rep = PolyMesh(quad.vertices, [[0, 1, 1, 6]])
    cfg = symmetry.configure(quad, "face")
    return [
        (
            lambda: polypat.optimize(bad, ref),
            OptimizationError,
            "refers to vertex 100000, which does not exist",
        ),
        (lambda: polypat.optimize(rep, ref), OptimizationError, "face 0 repeats vertex 1"),
        (
            lambda: polypat.optimize(quad, (ref.vertices, None)),
            MeshError,
            "needs a float array V (n, 3)",
        ),
        (
            lambda: polypat.optimize(quad, ref, terms="planarity"),
            OptimizationError,
            "not the string 'planarity'",
        ),
        (
            lambda: cfg.attach(lattice.planar("quad", 2, 2)),
            ConfigError,
            "it was made for another mesh",
        ),
        (
            lambda: symmetry.configure(quad, "face", strips=3),
            ConfigError,
            "strips must be a StripDecomposition",
        ),
        (
            lambda: polypat.run(42),
            ConfigError,
            "config must be a TOML file path, a dict or a PipelineConfig, got int",
        ),
        (lambda: polypat.run(["a.toml"]), ConfigError, "(polypat.batch runs several)"),
        (
            lambda: polypat.batch("x.toml", jobs="two"),
            ConfigError,
            "jobs must be an integer, got 'two'",
        ),
        (
            lambda: polypat.batch("x.toml", jobs=2.7),
            ConfigError,
            "jobs must be an integer, got 2.7",
        ),
        (lambda: polypat.metrics.compute(object()), MeshError, "mesh must be a PolyMesh"),
        (lambda: strips.decompose(quad, 3), ConfigError, "method must be a strip generator name"),
    ]


@pytest.mark.parametrize("i", range(12))
def test_public_functions_refuse_wrong_arguments_with_polypat_errors(i):
    call, cls, needle = _calls()[i]
    with pytest.raises(cls) as err:
        call()
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_paths_and_strip_names_are_taken_where_the_cli_takes_them(tmp_path):
    from polypat import lattice, strips, symmetry

    quad = lattice.lift(lattice.planar("quad", 4, 4), lambda x, y: 0.05 * x * y)
    quad.metadata["pattern"] = "4.4.4.4"
    ref = lattice.lift(lattice.planar("tri", 20, 20, edge_length=0.4), lambda x, y: 0.05 * x * y)
    polypat.save(tmp_path / "ref.obj", ref)
    by_path = polypat.metrics.compute(quad, tmp_path / "ref.obj").summary["closeness_max"]
    assert by_path == pytest.approx(polypat.metrics.compute(quad, ref).summary["closeness_max"])
    assert (
        strips.decompose(quad, "straight", reference=str(tmp_path / "ref.obj")).n_strips
        == strips.decompose(quad, "straight", reference=ref).n_strips
    )
    named = symmetry.configure(quad, "face", strips="canonical")
    given = symmetry.configure(quad, "face", strips=strips.decompose(quad, "canonical"))
    assert named.n_pairs == given.n_pairs > 0 and list(named.strip_ids) == list(given.strip_ids)
