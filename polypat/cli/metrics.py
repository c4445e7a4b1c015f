"""``polypat metrics MESH [--reference REF] [--json]``: quality figures of a pattern."""

from __future__ import annotations

import argparse
import sys

from .._spelling import cli_text
from ..metrics import compute
from . import (
    add_json_flag,
    add_name_option,
    add_reference_options,
    add_up_axis_option,
    load_input,
    load_reference_input,
    print_json,
)

HELP = "planarity, closeness, edge lengths, flips, self-intersections, symmetry of a mesh"

DESCRIPTION = """\
Measure a polygon mesh the way the paper does (all lengths / mean edge length):
  planarity      max vertex distance to the face's PCA plane
  closeness      vertex distance to the reference surface (with --reference)
  min edge       shortest edge (collapse indicator)
  flipped        faces whose normal opposes the reference normal (with --reference)
  self-intersecting  faces two of whose edges cross (exact test)
  not star-shaped    simple faces with a folded barycenter-corner triangle (Eq. 9's test;
                 non-convex panels, counted apart)
  symmetry       central-symmetry defect of even faces"""

EPILOG = """\
examples:
  polypat metrics planar.usda --reference surface.obj
  polypat metrics planar.usda --reference surface.obj --json --per-element"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "metrics",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mesh", metavar="MESH", help="polygon mesh (USD, OBJ, OFF, PLY, ...)")
    add_reference_options(p, "reference surface (triangle mesh)")
    add_name_option(p, "MESH")
    add_up_axis_option(p)
    p.add_argument(
        "--intersections",
        action="store_true",
        help="also test for crossings between vertex-disjoint faces (slower)",
    )
    p.add_argument(
        "--per-element",
        action="store_true",
        help="with --json: include per-face / per-edge / per-vertex arrays",
    )
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    mesh = load_input(args.mesh, args)
    ref = load_reference_input(args)
    m = compute(mesh, ref, face_intersections=args.intersections, face_closeness=True)
    for w in m.warnings:
        print(f"polypat: warning: {args.reference}: {cli_text(w)}", file=sys.stderr)
    if args.json:
        print_json(m.to_dict(arrays=args.per_element))
        return 0
    print(format_summary(m.summary))
    return 0


def format_summary(s: dict) -> str:
    """Human-readable lines of a metrics summary."""
    lines = [
        f"vertices {s['n_vertices']}, faces {s['n_faces']}, mean edge {s['mean_edge_length']:.6g}"
        + _mm(s, "mean_edge_length", model=True),
        f"planarity      max {s['planarity_max']:.3e}  mean {s['planarity_mean']:.3e}  (mean edges; max"
        f"{_mm(s, 'planarity_max')})",
    ]
    if "closeness_max" in s:
        lines.append(
            f"closeness      max {s['closeness_max']:.3e}  mean {s['closeness_mean']:.3e}  (mean edges; max"
            f"{_mm(s, 'closeness_max')})"
        )
    if "closeness_face_max" in s:
        lines.append(
            f"  of centers   max {s['closeness_face_max']:.3e}  mean {s['closeness_face_mean']:.3e}  "
            f"(max{_mm(s, 'closeness_face_max')})"
        )
    lines.append(f"edge / mean    min {s['min_edge_ratio']:.3f}  max {s['max_edge_ratio']:.3f}")
    lines.append(f"flipped faces  {s['n_flipped']}")
    lines.append(
        f"self-intersecting faces {s['n_self_intersecting']}"
        + (
            f" ({s['n_crossing_other_faces']} crossing another face)"
            if "n_crossing_other_faces" in s
            else ""
        )
    )
    if "n_not_star_shaped" in s:
        lines.append(f"not star-shaped faces {s['n_not_star_shaped']} (about their barycenter)")
    if "area_change_cv" in s:
        lines.append(
            f"face areas     x{s['area_change_p10']:.2f} .. x{s['area_change_p90']:.2f} of the input "
            f"(10-90 %), CV {s['area_change_cv']:.2f}"
        )
    if s.get("n_stretched") is not None:
        top = "" if s.get("stretch_p90") is None else f" (90 % within {s['stretch_p90']:.2f}:1)"
        lines.append(
            f"tile shapes    {s['n_stretched']} stretched > 3:1{top}; {s['n_distorted']} changed by > 25 % "
            f"of their size beyond an affine map (90 % within {s['shape_residual_p90']:.2f})"
        )
    if s.get("symmetry_max") is not None:
        lines.append(f"symmetry       max {s['symmetry_max']:.3e}  mean {s['symmetry_mean']:.3e}")
    return "\n".join(lines)


def _mm(s: dict, key: str, model: bool = False) -> str:
    """`` = 1.23 mm`` for a summary figure (``<key>_model`` in model units, ``key`` itself with ``model``)."""
    value = s.get(key if model else f"{key}_model")
    if value is None:
        return ""
    mm = float(value) * float(s.get("meters_per_unit", 1.0)) * 1000
    return f" = {mm:.4g} mm" if not model else f" ({mm:.4g} mm)"
