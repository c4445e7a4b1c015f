"""The plugin registry: built-ins, entry points in isolation, broken and duplicate plugins, the example plugin."""

from __future__ import annotations

import importlib.metadata as md
import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest

import polypat
from polypat import PatternDescriptor, PluginError, hookimpl
from polypat.registry import Registry

ROOT = Path(__file__).resolve().parents[1]


class Op:
    def apply(self, base, **options):
        return base


def pattern_plugin(*names, aliases=()):
    class Plugin:
        @hookimpl
        def polypat_register_patterns(self):
            return [
                PatternDescriptor(
                    name=n, description=f"pattern {n}", factory=Op, aliases=tuple(aliases)
                )
                for n in names
            ]

    return Plugin()


def test_builtin_formats_registered():
    reg = Registry(autoload=False)
    assert {"usd", "obj", "off", "ply", "stl", "gltf"} <= set(reg.names("format"))
    core = next(p for p in reg.plugins if p.name == "polypat.core")
    assert core.distribution == "polypat" and core.version == polypat.__version__
    assert reg.owner("format", "usd") == "polypat.core" and not reg.broken


def test_register_find_get_and_aliases():
    reg = Registry(autoload=False, builtins=False)
    reg.register(pattern_plugin("My_Pattern", aliases=("mine",)), name="local")
    assert reg.find("pattern", "my-pattern").name == "My_Pattern"  # case / underscore insensitive
    assert reg.get("pattern", "MINE").name == "My_Pattern"
    with pytest.raises(PluginError, match="unknown pattern 'nope'; known: My_Pattern"):
        reg.get("pattern", "nope")
    assert reg.plugins[0].provides == {"pattern": ["My_Pattern"]}


def test_duplicate_component_rejected_clearly():
    reg = Registry(autoload=False, builtins=False)
    reg.register(pattern_plugin("ambo"), name="first")
    with pytest.raises(PluginError, match="pattern 'Ambo' is already provided by plugin 'first'"):
        reg.register(pattern_plugin("Ambo"), name="second")
    with pytest.raises(PluginError, match="provides pattern 'X' twice"):
        reg.register(pattern_plugin("x", "X"), name="third")
    assert reg.names("pattern") == ["ambo"] and [b.name for b in reg.broken] == ["second", "third"]
    # the rejected plugins are not half-registered
    assert not reg.pm.has_plugin("second")


def test_invalid_plugins_are_reported():
    class Misspelt:
        @hookimpl
        def polypat_register_pattern(self):  # no such hook
            return []

    class WrongType:
        @hookimpl
        def polypat_register_energy_terms(self):
            return [PatternDescriptor(name="p", description="", factory=Op)]

    class Raises:
        @hookimpl
        def polypat_register_solvers(self):
            raise RuntimeError("solver backend missing")

    reg = Registry(autoload=False, builtins=False)
    for name, plugin in (("misspelt", Misspelt()), ("wrong", WrongType()), ("raises", Raises())):
        with pytest.raises(PluginError):
            reg.register(plugin, name=name)
    errors = {b.name: b.error for b in reg.broken}
    assert "polypat_register_pattern" in errors["misspelt"]
    assert (
        "returned a list holding PatternDescriptor, expected EnergyTermDescriptor"
        in errors["wrong"]
    )
    assert "solver backend missing" in errors["raises"]


def test_a_failing_registration_hook_is_named():
    # before: "RuntimeError: hook exploded" and "'PatternDescriptor' object is not iterable", naming no hook
    class Raises:
        @hookimpl
        def polypat_register_surfaces(self):
            raise RuntimeError("hook exploded")

    class Bare:
        @hookimpl
        def polypat_register_patterns(self):
            return PatternDescriptor(name="p", description="", factory=Op)

    reg = Registry(autoload=False, builtins=False)
    with pytest.raises(
        PluginError,
        match=r"^plugin 'raises' \(dist 1\.0\) not loaded: hook "
        r"polypat_register_surfaces\(\) raised RuntimeError: hook exploded$",
    ):
        reg.register(Raises(), name="raises", distribution="dist", version="1.0")
    with pytest.raises(
        PluginError,
        match=r"^plugin 'bare' \(dist\) not loaded: hook polypat_register_patterns\(\) "
        r"returned PatternDescriptor, expected a list of PatternDescriptor$",
    ):
        reg.register(Bare(), name="bare", distribution="dist")
    assert [(b.name, b.error) for b in reg.broken] == [
        ("raises", "hook polypat_register_surfaces() raised RuntimeError: hook exploded"),
        (
            "bare",
            "hook polypat_register_patterns() returned PatternDescriptor, expected a list of PatternDescriptor",
        ),
    ]
    assert not reg.plugins and not reg.pm.get_plugins()


def write_dist(
    site: Path, dist: str, version: str, entry_points: dict[str, str], modules: dict[str, str]
):
    """A minimal installed distribution: *.dist-info with METADATA and entry_points.txt, plus modules."""
    info = site / f"{dist.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n")
    eps = "\n".join(f"{k} = {v}" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[polypat]\n{eps}\n")
    for name, code in modules.items():
        (site / f"{name}.py").write_text(textwrap.dedent(code))


GOOD = """
from polypat import hookimpl, PatternDescriptor

class Op:
    def apply(self, base, **options):
        return base

@hookimpl
def polypat_register_patterns():
    return [PatternDescriptor(name="{name}", description="from {dist}", factory=Op)]
"""


@pytest.fixture
def fake_site(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    write_dist(
        site,
        "good-dist",
        "1.2.3",
        {"goodplug": "pp_good"},
        {"pp_good": GOOD.format(name="good", dist="a")},
    )
    write_dist(
        site,
        "broken-dist",
        "0.1",
        {"brokenplug": "pp_broken"},
        {"pp_broken": "import polypat_no_such_dependency_xyz\n"},
    )
    write_dist(
        site,
        "dup-one",
        "1.0",
        {"dupplug": "pp_dup1"},
        {"pp_dup1": GOOD.format(name="dup-a", dist="one")},
    )
    write_dist(
        site,
        "dup-two",
        "2.0",
        {"dupplug": "pp_dup2"},
        {"pp_dup2": GOOD.format(name="dup-b", dist="two")},
    )
    write_dist(
        site,
        "clash-dist",
        "3.0",
        {"zclashplug": "pp_clash"},
        {"pp_clash": GOOD.format(name="good", dist="clash")},
    )
    monkeypatch.syspath_prepend(str(site))
    yield site
    for mod in ("pp_good", "pp_broken", "pp_dup1", "pp_dup2", "pp_clash"):
        sys.modules.pop(mod, None)


def test_entry_points_loaded_in_isolation(fake_site):
    reg = Registry(autoload=True)
    plugins = {p.name: p for p in reg.plugins}
    broken = {b.name: b for b in reg.broken}
    # the good plugin loads with its distribution and version, despite the broken ones
    assert (
        plugins["goodplug"].distribution == "good-dist" and plugins["goodplug"].version == "1.2.3"
    )
    assert reg.get("pattern", "good").description == "from a"
    # an import error is reported, not fatal
    assert broken["brokenplug"].distribution == "broken-dist"
    assert "import failed: ModuleNotFoundError" in broken["brokenplug"].error
    # two distributions claiming the same plugin name: the second is reported
    assert "dupplug" in plugins and "already taken by dup-" in broken["dupplug"].error
    # a component name clash between plugins is reported with the owner
    assert broken["zclashplug"].error == "pattern 'good' is already provided by plugin 'goodplug'"
    # built-ins still there
    assert "usd" in reg.names("format")


def test_autoload_disabled_and_blocking(fake_site, monkeypatch):
    reg = Registry(autoload=False)
    assert "goodplug" not in {p.name for p in reg.plugins} and not reg.broken
    monkeypatch.setenv("POLYPAT_DISABLE_PLUGIN_AUTOLOAD", "1")
    assert "goodplug" not in {p.name for p in Registry().plugins}
    monkeypatch.setenv("POLYPAT_DISABLE_PLUGIN_AUTOLOAD", "0")
    monkeypatch.setenv("POLYPAT_BLOCK_PLUGINS", "brokenplug, zclashplug")
    reg = Registry()
    assert "goodplug" in {p.name for p in reg.plugins}
    assert {b.name for b in reg.broken} == {"dupplug"}


def test_explicit_entry_points():
    eps = [
        md.EntryPoint("bad", "polypat_missing_module_abc", "polypat"),
        md.EntryPoint("attr", "polypat.mesh:NoSuchThing", "polypat"),
    ]
    reg = Registry(autoload=True, builtins=False, entry_points=eps)
    assert {b.name for b in reg.broken} == {"bad", "attr"}
    assert all(b.distribution == "<unknown>" for b in reg.broken)


# ------------------------------------------------------------- example plugin
@pytest.fixture(scope="module")
def example_site(tmp_path_factory):
    """plugins/example_plugin installed for real with pip into a private target folder."""
    work = tmp_path_factory.mktemp("example")
    src = work / "src"
    shutil.copytree(
        ROOT / "plugins" / "example_plugin",
        src,
        ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"),
    )
    target = work / "site"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-q",
            "--target",
            str(target),
            str(src),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return target


def _child_env(site: Path, **extra) -> dict:
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("POLYPAT_DISABLE_PLUGIN_AUTOLOAD", "PYTHONPATH")
    }
    env["PYTHONPATH"] = str(site)
    env.update(extra)
    return env


def test_example_plugin_found_through_its_entry_point(example_site):
    assert (example_site / "polypat_example_plugin-0.1.0.dist-info" / "entry_points.txt").exists()
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "plugins", "--json"],
        env=_child_env(example_site),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    plugin = next(p for p in report["plugins"] if p["name"] == "example")
    assert plugin == {
        "name": "example",
        "distribution": "polypat-example-plugin",
        "version": "0.1.0",
        "provides": {"pattern": ["example-centroid-subdivision"]},
    }
    pattern = next(
        d for d in report["components"]["pattern"] if d["name"] == "example-centroid-subdivision"
    )
    assert pattern["plugin"] == "example" and pattern["produces"]["hex"] == "3.3.3.3.3.3"
    # with autoloading disabled, the third-party plugin is not loaded
    off = subprocess.run(
        [sys.executable, "-m", "polypat", "plugins", "--json"],
        env=_child_env(example_site, POLYPAT_DISABLE_PLUGIN_AUTOLOAD="1"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "example" not in {p["name"] for p in json.loads(off.stdout)["plugins"]}


def test_example_plugin_operator_works(example_site, monkeypatch, plugin_autoload):
    monkeypatch.syspath_prepend(str(example_site))
    try:
        reg = polypat.get_registry()
        op = reg.get("pattern", "example-centroid-subdivision").factory()
        base = polypat.load(ROOT / "samples" / "meshes" / "hex_patch.usda", "hex_patch")
        out = op.apply(base)
        assert (out.n_vertices, out.n_faces) == (base.n_vertices + base.n_faces, base.n_corners)
        assert out.degree_histogram() == {3: 6 * base.n_faces}
        assert out.validate().ok and out.metadata["pattern"] == "3.3.3.3.3.3"
        # every interior original vertex of a hex mesh has degree 3 -> 6 triangles around it
        interior = ~base.boundary_vertex_mask
        assert np.all(out.vertex_face_count[: base.n_vertices][interior] == 6)
        assert np.all(out.vertex_face_count[base.n_vertices :] == 6)
        assert np.allclose(out.vertices[base.n_vertices :], base.face_centroids)
    finally:
        sys.modules.pop("polypat_example_plugin", None)
        sys.modules.pop("polypat_example_plugin.centroid", None)


BAD_OP = """
from polypat import hookimpl, PatternDescriptor

class Op:
    def apply(self, base, **options):
        raise ValueError("boom in plugin operator")

@hookimpl
def polypat_register_patterns():
    return [PatternDescriptor(name="my-badop", description="raises", factory=Op)]
"""


def test_a_failing_third_party_operator_is_named(tmp_path, monkeypatch, plugin_autoload):
    from polypat.errors import PluginError
    from polypat.registry import reset_registry

    site = tmp_path / "site"
    site.mkdir()
    write_dist(site, "bad-op-dist", "0.3", {"badop": "pp_badop"}, {"pp_badop": BAD_OP})
    monkeypatch.syspath_prepend(str(site))
    reset_registry()
    try:
        base = polypat.load(ROOT / "samples" / "meshes" / "hex_patch.usda", "hex_patch")
        with pytest.raises(
            PluginError,
            match=r"pattern operator 'my-badop' of plugin 'badop' \(bad-op-dist 0\.3\) "
            r"failed: ValueError: boom in plugin operator",
        ):
            polypat.generate(base, "my-badop")
        assert polypat.generate(base, "3.4.6.4").n_faces > base.n_faces  # the built-ins still work
    finally:
        sys.modules.pop("pp_badop", None)


def test_blocking_a_builtin_plugin_is_reported(monkeypatch, capsys, fresh_registry, caplog):
    # before: POLYPAT_BLOCK_PLUGINS=patterns silently removed every built-in pattern operator
    from polypat.cli import main

    monkeypatch.setenv("POLYPAT_BLOCK_PLUGINS", "patterns, no-such-plugin")
    with caplog.at_level("WARNING", logger="polypat.registry"):
        reg = Registry()  # the installed entry points
    assert reg.blocked_builtins == ["patterns"] and reg.names("pattern") == []
    assert "strips" in {p.name for p in reg.plugins}  # the other built-ins load
    assert "blocks 1 of polypat's built-in plugins (patterns)" in caplog.text
    assert main(["info", str(ROOT / "samples" / "meshes" / "quad_patch.obj")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "polypat: warning: POLYPAT_BLOCK_PLUGINS blocks 1 of polypat's built-in plugins (patterns): "
        "what they provide is missing"
    ]
    assert main(["plugins", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["blocked"] == [
        {"name": "patterns", "distribution": "polypat", "builtin": True}
    ]
    monkeypatch.setenv("POLYPAT_BLOCK_PLUGINS", "no-such-plugin")  # a third-party name: no warning
    polypat.registry.reset_registry()
    assert main(["info", str(ROOT / "samples" / "meshes" / "quad_patch.obj")]) == 0
    assert capsys.readouterr().err == "" and not polypat.registry.get_registry().blocked_builtins
    # but 'polypat plugins' says that the name blocks nothing (a typo would leave the plugin loaded)
    assert polypat.registry.get_registry().blocked_unknown == ["no-such-plugin"]
    assert main(["plugins"]) == 0
    assert (
        "POLYPAT_BLOCK_PLUGINS names no installed plugin (so blocks nothing): no-such-plugin"
        in capsys.readouterr().out
    )


def providing(*descriptors):
    """A plugin object whose registration hooks return ``descriptors`` (by their kinds)."""
    from polypat.descriptors import KINDS

    hooks = {}
    for d in descriptors:
        hooks.setdefault(KINDS[d.kind][1], []).append(d)
    return types.SimpleNamespace(**{h: hookimpl(lambda ds=ds: list(ds)) for h, ds in hooks.items()})


@pytest.fixture
def local_plugin(fresh_registry):
    """``local_plugin(obj)``: the process-wide registry with polypat's plugins and ``obj`` registered
    as the third-party plugin 'local' (distribution local-dist 1.0), as an entry point would."""
    from polypat.registry import reset_registry

    def install(obj):
        reg = Registry(autoload=False)
        reg.register(obj, name="local", distribution="local-dist", version="1.0")
        reset_registry(reg)
        return reg

    return install


@pytest.mark.parametrize(
    "result,problem",
    [
        (lambda base: None, "returned NoneType, not a PolyMesh"),
        (
            lambda base: polypat.PolyMesh(base.vertices, [[0, 1, 10**6]]),
            "returned an invalid mesh: face refers to a vertex index that does not exist (face 0)",
        ),
        (
            lambda base: base.with_vertices(np.full_like(base.vertices, np.nan)),
            "returned an invalid mesh: vertex coordinate is NaN or infinite",
        ),
    ],
)
def test_garbage_from_a_pattern_operator_is_refused_naming_it(
    local_plugin, tmp_path, capsys, result, problem
):
    # before: None / a list gave an internal error (AttributeError), an out-of-range index was written
    from polypat.cli import main

    class Garbage:
        def apply(self, base, **options):
            return result(base)

    local_plugin(providing(PatternDescriptor(name="garbage", description="", factory=Garbage)))
    base = polypat.load(ROOT / "samples" / "meshes" / "hex_patch.usda", "hex_patch")
    with pytest.raises(
        PluginError,
        match=r"^pattern operator 'garbage' of plugin 'local' \(local-dist 1\.0\) "
        + re.escape(problem),
    ):
        polypat.generate(base, "garbage")
    out = tmp_path / "out.usda"
    assert (
        main(
            [
                "pattern",
                str(ROOT / "samples" / "meshes" / "hex_patch.usda"),
                "--name",
                "hex_patch",
                "--pattern",
                "garbage",
                "-o",
                str(out),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        err[-1].startswith("polypat: error: pattern operator 'garbage' of plugin 'local'")
        and not out.exists()
    )


def _garbage_term_plugin(mode):
    from polypat import EnergyTermDescriptor
    from polypat.optimization import EnergyTerm, ResidualGroup

    class Garbage(EnergyTerm):
        name = "garbage"

        def __init__(self, problem):
            self.problem = problem

        def groups(self, problem):
            return [
                ResidualGroup(problem.vertex_cols(np.arange(problem.mesh.n_vertices)), name="z")
            ]

        def update(self, problem, x):
            if mode == "update raises":
                raise ZeroDivisionError("update exploded")

        def residuals(self, x):
            V = self.problem.vertices_of(x)
            J = np.tile([0.0, 0.0, 1.0], (len(V), 1))
            if mode == "residuals raises":
                raise ZeroDivisionError("residuals exploded")
            return {
                "J shape": [(V[:, 2], J[:, :2])],
                "J dtype": [(V[:, 2], J.astype(str))],
                "pairs": [(V[:, 2], J)] * 2,
            }.get(mode, [(V[:, 2], J)])

    factory = (lambda problem: None) if mode == "factory" else Garbage
    return providing(EnergyTermDescriptor(name="garbage", description="", factory=factory))


@pytest.mark.parametrize(
    "mode,problem",
    [
        (
            "J shape",
            ": group 'z': J has shape (16, 2) and dtype float64, expected (16, 3) real numbers",
        ),
        (
            "J dtype",
            ": group 'z': J has shape (16, 3) and dtype <U32, expected (16, 3) real numbers",
        ),
        ("pairs", ": residuals() returned 2 (r, J) pairs, expected 1 (one per group of groups())"),
        ("residuals raises", " failed: ZeroDivisionError: residuals exploded"),
        ("update raises", " failed: ZeroDivisionError: update exploded"),
        (
            "factory",
            ": the factory returned NoneType, which has no groups(), update(), residuals(), defects(), info() "
            "(subclass polypat.optimization.EnergyTerm)",
        ),
    ],
)
def test_an_energy_term_breaking_the_contract_is_named(local_plugin, mode, problem):
    # before: a wrong J shape ended the run as "non-finite step" (the reshape's ValueError was taken
    # for a failed linear solve), a string J was parsed, an exception was an internal error
    from polypat import lattice

    local_plugin(_garbage_term_plugin(mode))
    with pytest.raises(
        PluginError,
        match="^energy term 'garbage' of plugin 'local' \\(local-dist 1\\.0\\)"
        + re.escape(problem)
        + "$",
    ):
        polypat.optimize(
            lattice.planar("quad", 3, 3),
            terms=["planarity", "garbage"],
            boundary="free",
            iterations=3,
        )


@pytest.mark.parametrize(
    "solve,problem",
    [
        (
            lambda problem: None,
            "solver 'garbage' of plugin 'local' (local-dist 1.0) returned NoneType, not a SolverOutcome",
        ),
        (
            lambda problem: 1 / 0,
            "solver 'garbage' of plugin 'local' (local-dist 1.0) failed: ZeroDivisionError: "
            "division by zero",
        ),
    ],
)
def test_a_solver_breaking_the_contract_is_named(local_plugin, solve, problem):
    # before: an internal error (AttributeError on None, the ZeroDivisionError itself)
    from polypat import SolverDescriptor, lattice

    class Solver:
        def solve(self, problem, **kwargs):
            return solve(problem)

    local_plugin(providing(SolverDescriptor(name="garbage", description="", factory=Solver)))
    with pytest.raises(PluginError, match="^" + re.escape(problem) + "$"):
        polypat.optimize(
            lattice.planar("quad", 3, 3), terms=["planarity"], boundary="free", solver="garbage"
        )


def refused(message, calls, argv, out, capsys):
    """Each of ``calls`` and ``polypat *argv`` fail with the one-line PluginError ``message`` (exit 2),
    and ``out`` is not written."""
    from polypat.cli import main

    for call in calls:
        with pytest.raises(PluginError, match="^" + re.escape(message) + "$"):
            call()
    assert main([str(a) for a in argv]) == 2
    assert (
        capsys.readouterr().err.strip().splitlines()[-1] == "polypat: error: " + message
        and not out.exists()
    )


class _Generator:
    """A symmetry generator: one axial pair per face, as :func:`_garbage_symmetry_plugin` breaks it."""

    element, energy = "face", "symmetry-axial"

    def centers(self, mesh, **options):
        return np.arange(mesh.n_faces)

    def pairs(self, mesh, centers, *, ring=True):
        corners = mesh.face_offsets[centers]
        return np.stack([mesh.face_indices[corners], mesh.face_indices[corners + 2]], 1), np.arange(
            len(centers)
        )


def _garbage_symmetry_plugin(mode):
    from polypat import SymmetryDescriptor

    class Garbage(_Generator):
        element = "corner" if mode == "element" else "face"

        def pairs(self, mesh, centers, *, ring=True):
            pairs, local = super().pairs(mesh, centers, ring=ring)
            return {
                "shape": (pairs.reshape(-1)[:15].reshape(-1, 3), local),
                "range": (pairs + mesh.n_vertices, local),
                "nan": (np.where(pairs == pairs[0, 0], np.nan, pairs), local),
                "local": (pairs, local + len(centers)),
            }.get(mode, (pairs, local))

    class NoPairs:
        element, energy = "face", "symmetry-axial"

    factory = {"missing": NoPairs, "factory": lambda: 1 / 0}.get(mode, Garbage)
    return providing(SymmetryDescriptor(name="garbage", description="", factory=factory))


@pytest.mark.parametrize(
    "mode,problem",
    [
        ("missing", ": the factory returned NoPairs, which has no centers(); no pairs()"),
        (
            "element",
            ": the factory returned Garbage, which has element 'corner', not one of vertex, edge, face",
        ),
        ("factory", " failed: ZeroDivisionError: division by zero"),
        (
            "shape",
            ": the pairs of pairs() has shape (5, 3) and dtype int64, expected (P, 2) integers",
        ),
        ("range", ": the pairs of pairs() contains 16, not a vertex index (0 .. 15)"),
        (
            "nan",
            ": the pairs of pairs() contains NaN, infinite or fractional values, expected integers",
        ),
        ("local", ": the local_center of pairs() contains 9, not a position in centers (0 .. 8)"),
    ],
)
def test_a_symmetry_generator_breaking_the_contract_is_named(
    local_plugin, tmp_path, capsys, mode, problem
):
    # before: missing attributes were an AttributeError, wrong shapes / NaN were reshaped or cast and
    # out-of-range pairs were stored (and written)
    from polypat import lattice

    local_plugin(_garbage_symmetry_plugin(mode))
    mesh = lattice.planar("quad", 3, 3)
    src, out = tmp_path / "quad.obj", tmp_path / "configured.usda"
    polypat.save(src, mesh)
    refused(
        "symmetry generator 'garbage' of plugin 'local' (local-dist 1.0)" + problem,
        [
            lambda: polypat.symmetry.configure(mesh, "garbage"),
            lambda: polypat.symmetry.suggest(mesh),
        ],
        ["symmetry", "configure", src, "--kind", "garbage", "-o", out],
        out,
        capsys,
    )


def _garbage_strips_plugin(mode):
    from polypat import StripDescriptor
    from polypat.strips import StripDecomposition

    class Garbage:
        def decompose(self, mesh, **options):
            rows = np.arange(mesh.n_faces).reshape(
                3, 3
            )  # the 3 x 3 quad lattice's rows: valid strips
            strips = {
                "overlap": [rows[0], np.r_[rows[1], 0]],
                "range": [np.r_[rows[0], mesh.n_faces]],
                "no edge": [rows[0], rows[1][[0, 2, 1]]],
                "not a dual path": [[0, 1, 4, 3]],
            }.get(mode, list(rows))
            return (
                None
                if mode == "none"
                else StripDecomposition(strips, [False] * len(strips), mesh.n_faces)
            )

    return providing(StripDescriptor(name="garbage", description="", factory=Garbage))


@pytest.mark.parametrize(
    "mode,problem",
    [
        ("none", "returned NoneType, not a StripDecomposition"),
        (
            "overlap",
            "returned an invalid decomposition: 1 faces are in more than one strip (e.g. face 0)",
        ),
        ("range", "returned an invalid decomposition: face index out of range"),
        (
            "no edge",
            "returned an invalid decomposition: strip 1: faces 3 and 5 are consecutive but share no edge",
        ),
        (
            "not a dual path",
            "returned an invalid decomposition: strip 0 is not a dual path: faces 0 and 3 share an edge "
            "but are not consecutive",
        ),
    ],
)
def test_a_strip_generator_breaking_the_contract_is_named(
    local_plugin, tmp_path, capsys, mode, problem
):
    # before: an internal RuntimeError (exit 3), or an AttributeError on None
    from polypat import lattice

    local_plugin(_garbage_strips_plugin(mode))
    mesh = lattice.planar("quad", 3, 3)
    src, out = tmp_path / "quad.obj", tmp_path / "strips.usda"
    polypat.save(src, mesh)
    refused(
        "strip generator 'garbage' of plugin 'local' (local-dist 1.0) " + problem,
        [lambda: polypat.strips.decompose(mesh, "garbage")],
        ["strips", src, "--method", "garbage", "-o", out],
        out,
        capsys,
    )


def test_a_valid_third_party_strip_generator_passes(local_plugin):
    from polypat import lattice

    local_plugin(_garbage_strips_plugin("valid"))
    assert polypat.strips.decompose(lattice.planar("quad", 3, 3), "garbage").complete


def _garbage_surface_plugin(mode):
    from polypat import SurfaceDescriptor
    from polypat.surfaces import ParametricSurface

    class Plane(ParametricSurface):
        name = "garbage"
        domain = ((0.0, 1.0), (0.0, 1.0))

        def _map(self, u, v):
            z = {"nan": np.where(u > 0.5, np.nan, 0 * u), "shape": np.zeros(2)}.get(mode, 0 * u)
            return (u, v) if mode == "pair" else (u, v, z)

    factory = {"none": lambda **params: None}.get(mode, Plane)
    return providing(SurfaceDescriptor(name="garbage", description="", factory=factory))


@pytest.mark.parametrize(
    "mode,problem",
    [
        (
            "none",
            ": the factory returned NoneType, not a ParametricSurface "
            "(subclass polypat.surfaces.ParametricSurface)",
        ),
        ("pair", ": _map(u, v) returned tuple of 2, expected (x, y, z)"),
        ("shape", ": _map(u, v) returned arrays of shapes [(2,), (3, 3)] for u, v of shape (3, 3)"),
        ("nan", ": _map(u, v) gives NaN or infinite points on its domain"),
    ],
)
def test_a_surface_breaking_the_contract_is_named(local_plugin, tmp_path, capsys, mode, problem):
    # before: AttributeError ('NoneType' object has no attribute 'mesh'), a broadcasting ValueError,
    # or a reference mesh with NaN vertices
    local_plugin(_garbage_surface_plugin(mode))
    out = tmp_path / "surface.obj"
    refused(
        "surface 'garbage' of plugin 'local' (local-dist 1.0)" + problem,
        [lambda: polypat.surfaces.get("garbage")],
        ["surface", "garbage", "-o", out],
        out,
        capsys,
    )


# ------------------------------------------------------------- plugins that misbehave at import
HOSTILE = {
    # name: (distribution, module code)
    "hangplug": ("hang-dist", "import time\nwhile True:\n    time.sleep(0.05)\n"),
    "exitplug": ("exit-dist", "raise SystemExit(3)\n"),
    "baseplug": (
        "base-dist",
        "class Boom(BaseException):\n    pass\n\nraise Boom('not an Exception')\n",
    ),
    "printplug": (
        "print-dist",
        "import os\nprint('hello from a plugin')\nos.write(1, b'and from fd 1\\n')\n"
        + GOOD.format(name="printed", dist="print"),
    ),
}


@pytest.fixture
def hostile_site(tmp_path):
    site = tmp_path / "hostile"
    site.mkdir()
    for ep, (dist, code) in HOSTILE.items():
        write_dist(site, dist, "0.1", {ep: f"pp_{ep}"}, {f"pp_{ep}": code})
    return site


def test_plugins_that_hang_exit_raise_or_print_at_import_are_isolated(hostile_site):
    # before: a plugin hanging at import hung every command, SystemExit / a BaseException subclass
    # ended every command, and a print at import broke --json
    import time

    env = _child_env(hostile_site, POLYPAT_PLUGIN_TIMEOUT="1.5")
    t0 = time.monotonic()
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "plugins", "--json"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    elapsed = time.monotonic() - t0
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)  # stdout holds the JSON alone
    broken = {b["name"]: b for b in report["broken"]}
    assert broken["hangplug"]["distribution"] == "hang-dist"
    assert broken["hangplug"]["error"].startswith("import did not finish within 1.5 s")
    assert broken["exitplug"]["error"] == "import failed: SystemExit(3)"
    assert broken["baseplug"]["error"] == "import failed: Boom: not an Exception"
    assert "printplug" not in broken
    printed = next(p for p in report["plugins"] if p["name"] == "printplug")
    assert printed["provides"] == {"pattern": ["printed"]}
    assert "hello from a plugin" in out.stderr and "and from fd 1" in out.stderr
    assert (
        elapsed < 1.5 + 30
    )  # the hanging import was given up (the rest is start-up on a loaded machine)
    # the text listing names each with its error; the hanging import is not waited for again
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "plugins"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    for name in ("exitplug", "baseplug"):
        assert f"  {name} ({HOSTILE[name][0]}): {broken[name]['error']}" in out.stdout
    assert re.search(
        r"  hangplug \(hang-dist\): import did not finish within 1\.5 s on an earlier run \(.+\); "
        r"not tried again until its files change",
        out.stdout,
    ), out.stdout
    assert "3 plugin(s) not loaded (baseplug, exitplug, hangplug)" in out.stderr
    # ... until its files change
    (hostile_site / "pp_hangplug.py").write_text(HOSTILE["hangplug"][1] + "# edited\n")
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "plugins", "--json"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    error = next(b["error"] for b in json.loads(out.stdout)["broken"] if b["name"] == "hangplug")
    assert error.startswith("import did not finish within 1.5 s (hangs?)")


def test_a_registration_hook_raising_systemexit_breaks_only_its_plugin():
    class Exits:
        @hookimpl
        def polypat_register_patterns(self):
            raise SystemExit("bye")

    reg = Registry(autoload=False, builtins=False)
    with pytest.raises(
        PluginError, match=r"hook polypat_register_patterns\(\) raised SystemExit\('bye'\)"
    ):
        reg.register(Exits(), name="exits")
    reg.register(pattern_plugin("fine"), name="fine")
    assert reg.names("pattern") == ["fine"]


def test_the_import_deadline_costs_little(fake_site):
    # every third-party import runs in a thread joined with a deadline: measured beside the direct import
    import time

    ep = next(e for e in md.entry_points(group="polypat") if e.name == "goodplug")
    from polypat.registry import _import_with_deadline

    sys.modules.pop("pp_good", None)
    t0 = time.perf_counter()
    obj, error = _import_with_deadline(ep, 10.0)
    threaded = time.perf_counter() - t0
    assert error is None and obj.__name__ == "pp_good"
    sys.modules.pop("pp_good", None)
    t0 = time.perf_counter()
    ep.load()
    direct = time.perf_counter() - t0
    assert threaded < direct + 0.05, (threaded, direct)


def test_the_hung_imports_record_is_read_once_per_process(tmp_path, monkeypatch):
    # every third-party entry point asks whether its import timed out before: the record is read once
    # per process, and a new record is merged with what other processes wrote meanwhile
    from polypat import registry

    monkeypatch.setenv("POLYPAT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(registry, "_HUNG", {})
    record = tmp_path / registry._HUNG_FILE
    record.write_text(json.dumps({"k1": {"name": "a"}}))
    assert set(registry._hung_imports()) == {"k1"}
    record.write_text("{}")
    assert set(registry._hung_imports()) == {"k1"}  # not read again
    record.write_text(json.dumps({"k1": {"name": "a"}, "k2": {"name": "b"}}))  # another process
    registry._remember_hung("k3", types.SimpleNamespace(name="c", dist=None))
    assert set(json.loads(record.read_text())) == {"k1", "k2", "k3"}
    assert set(registry._hung_imports()) == {"k1", "k2", "k3"}
    assert json.loads(record.read_text())["k3"]["distribution"] == "<unknown>"


@pytest.mark.parametrize("scale,outcome", [(0.01, "collapsed"), (0.5, "shrunk"), (0.95, "kept")])
def test_a_collapsed_result_is_never_converged(local_plugin, tmp_path, capsys, scale, outcome):
    # before: a symmetry term pulling the tiles into one point reported "converged" at planarity 0
    # (closeness 406 mean edges), and --strict passed it; whatever the solver says, the framework checks
    from polypat import SolverDescriptor, lattice
    from polypat.optimization import SolverOutcome

    class Shrinks:
        def solve(self, problem, **kwargs):
            x = problem.initial_x()
            sl = problem.blocks["vertices"].slice
            V = x[sl].reshape(-1, 3)
            x[sl] = (V.mean(0) + scale * (V - V.mean(0))).ravel()
            return SolverOutcome(x=x, converged=True, message="converged: it says so", iterations=1)

    local_plugin(providing(SolverDescriptor(name="shrinks", description="", factory=Shrinks)))
    res = polypat.optimize(
        lattice.planar("quad", 4, 4), terms=["planarity"], boundary="free", solver="shrinks"
    )
    assert res.metrics.summary["planarity_max"] < 1e-9
    assert res.converged is (outcome == "kept")
    if outcome == "collapsed":
        assert res.message == (
            "not converged: the pattern collapsed to 0.0% of its area (below 10%, a planar "
            "result of no use) (the solver: converged: it says so)"
        )
        assert any(w.startswith("the pattern shrank to 0%") for w in res.warnings)
    elif (
        outcome == "shrunk"
    ):  # a quarter of its area and of its extent: the health check's "shrunk"
        assert res.message.startswith(
            "not converged: the pattern shrank to 25% of its area (25% of its extent)"
        )
    else:
        assert res.message == "converged: it says so"
    # --strict stops a script on it (exit 4), the output still written
    from polypat.cli import main

    polypat.save(tmp_path / "p.obj", lattice.planar("quad", 4, 4))
    polypat.save(tmp_path / "ref.obj", lattice.planar("tri", 12, 12, edge_length=1.5))
    argv = [
        "optimize",
        tmp_path / "p.obj",
        "--reference",
        tmp_path / "ref.obj",
        "--solver",
        "shrinks",
        "--strict",
        "-o",
        tmp_path / "o.obj",
        "-q",
    ]
    assert main([str(a) for a in argv]) == (0 if outcome == "kept" else 4), capsys.readouterr().err
    assert (tmp_path / "o.obj").exists()
