"""``polypat base REF --kind hex -o BASE.usda``: a coarse tri / quad / hex base mesh."""

from __future__ import annotations

import argparse
import sys

from .._spelling import cli_text
from pathlib import Path

from .. import basemesh, surfaces
from ..basemesh.remesh import SHORT_EDGE
from ..errors import ConfigError, naming
from ..io import save
from ..io.guard import check_outputs
from ..registry import get_registry
from . import add_json_flag, add_name_option, add_units_option, load_input, print_json
from .surface import add_param_option, parse_params

HELP = "make a tri / quad / hex base mesh on a parametric surface or a triangle mesh"
DESCRIPTION = """\
REF is a surface name (see 'polypat surface --list') or a mesh file.

On a parametric surface a regular lattice is laid out in the parameter domain
(closed without singularities across periodic seams), sized so the cells are
near isotropic in 3D, reparametrized by arc length where the chart is far from
isometric, optionally turned to follow the principal curvature directions
(--align curvature), and lifted onto the surface.

On a triangle mesh (a scan, a CAD export): tri by isotropic remeshing, hex as
the centroid dual of that, or field-aligned (Instant Meshes) quad / hex with
few singularities; --kind quad --align curvature also tries Instant Meshes'
extrinsic field, which follows the principal curvature directions where they
are distinct, and keeps the version closest to them (within 2 degrees of it,
the one with fewer singularities; the report gives each version's median
angle and singularities).

The report (stdout, or --json) gives the edge-length coefficient of variation
and the singularity count.

examples:
  polypat base cyclide --kind hex --faces 400 -o base.usda
  polypat base roof --kind quad --edge-length 1.5 --align curvature -o base.usda
  polypat base torus-knot --kind quad --faces 650 --align diagonal -o base.usda   # for (4,8,8)
  polypat base scan.ply --kind hex --edge-length 0.5 -o base.usda
  polypat base vault.obj --kind quad --faces 300 --align curvature -o base.usda"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "base",
        help=HELP,
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("reference", metavar="REF", help="surface name or triangle mesh file")
    add_name_option(p, "REF")
    add_units_option(p, "REF")
    p.add_argument(
        "--kind", choices=("hex", "quad", "tri"), default="hex", help="base mesh kind (default hex)"
    )
    size = p.add_mutually_exclusive_group()
    size.add_argument(
        "--edge-length",
        type=float,
        metavar="L",
        help="target edge length, in the units of REF (metres for the built-in surfaces)",
    )
    size.add_argument(
        "--faces",
        type=int,
        metavar="N",
        help="target face count (default: about 200 on a parametric surface, 500 on a mesh)",
    )
    p.add_argument(
        "--align",
        choices=("curvature", "diagonal", "none"),
        default="none",
        help="'curvature' lays the lattice along the principal curvature directions (mesh files: "
        "quad only, as far as Instant Meshes' fields follow them); 'diagonal' (quad only) "
        "turns it 45 degrees so the squares' diagonals follow them (the base (4,8,8) needs: "
        "its square-octagon edges stay conjugate on negative curvature; on a mesh file the "
        "curvature-aligned base's ambo)",
    )
    p.add_argument(
        "--method",
        choices=("auto", "isotropic", "field-aligned"),
        default="auto",
        help="triangle-mesh route (default auto: isotropic for tri on closed meshes, "
        "field-aligned otherwise)",
    )
    p.add_argument(
        "--boundary-align",
        choices=("auto", "yes", "no"),
        default="auto",
        help="field-aligned route on an open mesh: align the field with the boundary, or not; "
        "auto (default) tries both and keeps the base with fewer singularities and uncovered "
        "cells (a field aligned with a boundary it cannot follow piles singularities along it), "
        f"unless it has an edge below {SHORT_EDGE:g} mean edges and the other has none",
    )
    p.add_argument(
        "--no-reparametrize",
        action="store_true",
        help="parametric surfaces: keep the natural chart (no arc-length reparametrization)",
    )
    add_param_option(p)
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="BASE",
        help="mesh file to write (.usda, .obj, ...)",
    )
    add_json_flag(p)
    p.set_defaults(func=run)


def build(args):
    """The base mesh for parsed arguments (shared with ``polypat sample``)."""
    ref = args.reference
    params = parse_params(args.param)
    is_surface = get_registry().find("surface", ref) is not None and not Path(ref).is_file()
    if is_surface:
        if getattr(args, "units", None):
            raise ConfigError(
                f"--units applies to mesh files; the built-in surface {ref!r} is in metres"
            )
        if getattr(args, "up_axis", None):
            raise ConfigError(
                f"--up-axis applies to mesh files; the built-in surface {ref!r} is Z-up"
            )
        if getattr(args, "boundary_align", "auto") != "auto":
            raise ConfigError(
                "--boundary-align applies to the field-aligned remeshing of a mesh file, "
                f"not to the parametric surface {ref!r}"
            )
        surf = surfaces.get(ref, **params)
        return basemesh.parametric_base(
            surf,
            args.kind,
            edge_length=args.edge_length,
            faces=args.faces,
            align=None if args.align == "none" else args.align,
            reparametrize=False if args.no_reparametrize else "auto",
        )
    if not Path(ref).exists():
        known = ", ".join(get_registry().names("surface"))
        if Path(ref).suffix or "/" in ref or "\\" in ref:  # meant as a file
            raise ConfigError(f"no such file (nor a surface name; surfaces: {known})", path=ref)
        raise ConfigError(f"{ref!r} is neither a mesh file nor a surface name (surfaces: {known})")
    if params:
        raise ConfigError("--param applies to surface names, not to mesh files", path=ref)
    boundary = {"auto": None, "yes": True, "no": False}[getattr(args, "boundary_align", "auto")]

    check_outputs([("-o", args.output)], [("REF", ref)])
    mesh = load_input(ref, args, repair=True)
    with naming(ref):  # a remeshing failure is about this input
        return basemesh.mesh_base(
            mesh,
            args.kind,
            edge_length=args.edge_length,
            faces=args.faces,
            method=args.method,
            boundary_aligned=boundary,
            align=args.align,
        )


def summary_line(report: dict) -> str:
    s = report["singularities"]
    asked = report.get("requested_faces")
    off = (
        f" (asked for {asked}: the lattice's complete cells)"
        if asked and abs(report["faces"] - asked) > 0.15 * asked
        else ""
    )
    cover = report.get("uncovered_fraction")
    cover = f", {100 * cover:.0f} % of the surface uncovered" if cover and cover >= 0.01 else ""
    return (
        f"{report['kind']} base: {report['faces']} faces{off}{cover}, {report['vertices']} vertices, "
        f"edge length mean {report['edge_length_mean']:.4g} CV {report['edge_length_cv']:.3f}, "
        f"singularities {s['total']} ({s['faces']} faces, {s['vertices']} vertices)"
        + _boundary_note(report)
        + _fold_note(report)
        + _principal_note(report)
    )


def _principal_note(report: dict) -> str:
    """How far a curvature-aligned mesh base's edges are from the principal directions."""
    inner = report.get("diagonal_of")
    if inner is not None:  # the turned base: about its source
        kept = (inner.get("principal_alignment") or {}).get("kept")
        return (
            "; turned 45 degrees from a curvature-aligned base of "
            f"{inner.get('faces')} faces"
            + (
                f" whose edges are {kept:.1f} degrees (median) off the principal directions"
                if kept is not None
                else ""
            )
        )
    p = report.get("principal_alignment")
    if not p:
        return ""
    if p.get("kept") is None:
        return "; no distinct principal directions to follow (umbilic or flat surface)"
    note = f"; edges {p['kept']:.1f} degrees (median) off the principal directions ({p['field']} field)"
    tried = [t for t in (p.get("tried") or {}).values() if t.get("angle") is not None]
    fewest = min(tried, key=lambda t: (t["singularities"], t["angle"]), default=None)
    if fewest is not None and fewest["singularities"] < report["singularities"]["total"]:
        note += (
            f" -- the trade-off: the version with fewest singularities had {fewest['singularities']}, "
            f"{fewest['angle']:.1f} degrees off"
        )
    return note


def _fold_note(report: dict) -> str:
    """Folded faces of the remesher's output that were repaired (see :func:`polypat.basemesh.unfold`)."""
    done = [
        f"{n} folded {what}{'s' if n > 1 else ''} {how}"
        for n, what, how in (
            (report.get("dropped_faces", 0), "boundary face", "dropped"),
            (report.get("unfolded_faces", 0), "face", "smoothed out"),
        )
        if n
    ]
    darts = report.get("not_star_shaped_faces", 0)
    if darts:
        done.append(
            f"{darts} face{'s' if darts > 1 else ''} not star-shaped about {'their' if darts > 1 else 'its'} "
            "barycenter (non-convex)"
        )
    return f"; {', '.join(done)}" if done else ""


def _boundary_note(report: dict) -> str:
    """Which field-aligned version was kept on an open mesh, and what the other one had."""
    if "boundary_aligned" not in report:
        return ""
    kept = "aligned with" if report["boundary_aligned"] else "not aligned with"
    tried = report.get("boundary_alignment_singularities") or {}
    key = "not_aligned" if report["boundary_aligned"] else "aligned"
    other = tried.get(key)
    short = (report.get("boundary_alignment_shortest_edge") or {}).get(key)
    sliver = (
        f", an edge of {short:.2f} mean edges" if short is not None and short < SHORT_EDGE else ""
    )
    return f"; field {kept} the boundary" + (
        f" (the other version: {other} singularities{sliver})" if other is not None else ""
    )


def run(args) -> int:
    mesh = build(args)
    path = save(args.output, mesh)
    report = mesh.metadata["base"]
    if args.json:
        print_json({**report, "output": str(path)})
    else:
        print(f"wrote {path}: {summary_line(report)}")
    for w in report.get("warnings", []):
        print(f"polypat: warning: {cli_text(w)}", file=sys.stderr)
    return 0
