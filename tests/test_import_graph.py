"""No import circles among polypat's own modules (polypat/ and plugins/).

The graph is built from the source (AST): every ``import`` / ``from ... import`` of one of the
project's modules, at module level or inside a function, is an edge; imports under
``if TYPE_CHECKING:`` are not (they never run). ``from package import name`` is an edge to the
submodule ``package.name`` when there is one, else to the package. The separate distribution
``plugins/example_plugin`` is left out.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"polypat": "polypat", "plugins": "polypat_plugins"}  # folder -> import name


def _modules() -> dict[str, Path]:
    mods = {}
    for folder, name in PACKAGES.items():
        for path in (ROOT / folder).rglob("*.py"):
            if "example_plugin" in path.parts:
                continue
            parts = [name, *path.relative_to(ROOT / folder).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts.pop()
            mods[".".join(parts)] = path
    return mods


def _is_type_checking(node: ast.AST) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST):
    """Every Import / ImportFrom node, skipping the bodies of ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        children = list(ast.iter_child_nodes(node))
        if _is_type_checking(node):
            children = [c for c in children if c not in node.body]
        stack.extend(children)


def import_graph() -> dict[str, set[str]]:
    """module -> the project's modules it imports."""
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        package = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = node.module or ""
                if node.level:
                    up = package[: len(package) - (node.level - 1)]
                    base = ".".join([*up, *([node.module] if node.module else [])])
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names
                ]
            for target in targets:
                while (
                    target and target not in mods
                ):  # polypat.io.usd.frame_metadata -> polypat.io.usd
                    target = target.rpartition(".")[0]
                if target and target != mod:
                    graph[mod].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    found.append(sorted(comp))
    return sorted(found)


def test_cycle_finder_on_a_small_graph():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a", "e"}, "e": {"d"}, "f": set()}
    assert cycles(g) == [["a", "b", "c"], ["d", "e"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_graph_sees_module_and_function_level_imports():
    g = import_graph()
    assert "polypat.errors" in g["polypat.mesh"]  # module level, relative
    assert "polypat.patterns" in g["polypat.basemesh.build"]  # inside a function
    assert "polypat.optimization" in g["polypat_plugins.energies.planarity"]  # absolute


#: Cycles accepted for now (none): any cycle fails the test.
KNOWN: list[list[str]] = []


def test_no_import_cycles():
    found = cycles(import_graph())
    assert found == KNOWN, f"import cycles: {found}"


def test_io_writers_and_symmetry_layers_do_not_import_upwards():
    """The cuts that removed the last cycles stay: the format writers read the version from a
    leaf module, the atomic writer knows no format, the section-3 table uses the generator
    registry's own module."""
    g = import_graph()
    for writer in ("polypat.io.obj", "polypat.io.off", "polypat.io.ply", "polypat.io.usd"):
        assert "polypat" not in g[writer] and "polypat._version" in g[writer]
    assert not {m for m in g["polypat.io.atomic"] if m.startswith("polypat.io")}
    assert "polypat.symmetry" not in g["polypat.analysis.survival"]
    assert "polypat.symmetry_generators" in g["polypat.analysis.survival"]


#: the modules above polypat.io: they read their inputs (meshes, reference surfaces) through it
_ABOVE_IO = (
    "polypat.render",
    "polypat.metrics",
    "polypat.fabrication",
    "polypat.viewer",
    "polypat.pipeline",
)


def _reaches(g: dict[str, set[str]], start: str) -> set[str]:
    """Every module ``start`` imports, directly or through others."""
    seen, todo = set(), [start]
    while todo:
        for m in g[todo.pop()] - seen:
            seen.add(m)
            todo.append(m)
    return seen


def test_panel_formats_stay_below_the_modules_that_read_through_io():
    """The cut of the last cycle stays: the panel formats colour, measure and name panels with the
    leaf modules (colormaps, planes, flat_panels, reference), which import no polypat.io; the
    renderer, metrics and fabrication re-export those pieces and stay above io."""
    g = import_graph()
    leaves = ("polypat.colormaps", "polypat.planes", "polypat.flat_panels", "polypat.reference")
    for leaf in leaves:
        assert not {
            m for m in _reaches(g, leaf) if m == "polypat.io" or m.startswith("polypat.io.")
        }, leaf
        assert not set(_ABOVE_IO) & _reaches(g, leaf), leaf
    for fmt in (
        "polypat.io._panels",
        "polypat.io.rhino",
        "polypat.io.gltf",
        "polypat.io.trimesh_formats",
        "polypat.io.formats",
    ):
        assert not set(_ABOVE_IO) & _reaches(g, fmt), fmt
        assert "polypat.io" not in g[fmt], (
            fmt
        )  # no reading back through the package that registers it
    assert {"polypat.colormaps", "polypat.flat_panels", "polypat.planes", "polypat.reference"} <= g[
        "polypat.io._panels"
    ]
    # the pieces moved down are re-exported where they were
    assert "polypat.colormaps" in g["polypat.render"] and "polypat.planes" in g["polypat.metrics"]
    assert "polypat.flat_panels" in g["polypat.fabrication"]
    for above in _ABOVE_IO:
        assert above not in _reaches(g, "polypat.io"), above
