"""``polypat info``: what a mesh file holds and whether it is valid."""

from __future__ import annotations

import argparse
import json

from ..errors import PolypatError
from ..io import load_all, select
from . import add_json_flag, print_json

HELP = "counts, face degrees, boundary, topology and validation findings of a mesh file"
DESCRIPTION = """\
Describe every mesh in a file (or the one chosen with --name): vertex, edge,
face and corner counts, the face-degree histogram, boundary loops, Euler
characteristic, connected components, bounds, mean edge length, attributes,
metadata and every validation finding with element indices.

Exit status: 0 if every mesh is valid, 1 if a mesh has validation errors
(warnings such as unused vertices do not count), 2 if the file cannot be read."""

EPILOG = """\
examples:
  polypat info pattern.usda
  polypat info scan.obj --repair --json"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "info",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "mesh",
        metavar="MESH",
        help="mesh file (.usda/.usdc/.usd, .obj, .off, .ply, .stl, .glb, ...)",
    )
    p.add_argument(
        "--name",
        "--mesh",
        dest="name",
        metavar="PRIM",
        help="only the mesh with this name or USD prim path",
    )
    p.add_argument(
        "--repair",
        action="store_true",
        help="first fix what is safe to fix (repeated corners, collapsed and duplicate faces, unused vertices, orientation) and describe the result",
    )
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    meshes = select(load_all(args.mesh), args.name, args.mesh)
    if args.repair:
        try:
            meshes = [m.repaired() for m in meshes]
        except PolypatError as exc:
            raise type(exc)(exc.reason, path=args.mesh) from exc
    summaries = [m.summary() for m in meshes]
    if args.json:
        print_json({"file": str(args.mesh), "meshes": summaries})
    else:
        print(f"{args.mesh}: {len(summaries)} mesh{'es' if len(summaries) != 1 else ''}")
        for s in summaries:
            print(_text(s))
    return 0 if all(s["valid"] for s in summaries) else 1


def _text(s: dict) -> str:
    md = s["metadata"]
    title = s["name"] or "(unnamed)"
    if md.get("prim_path"):
        title += f" [{md['prim_path']}]"
    lines = [f"\nmesh {title}"]
    counts = f"  {s['vertices']} vertices, {s.get('edges', '?')} edges, {s['faces']} faces, {s['corners']} corners"
    lines.append(counts)
    lines.append("  face degrees: " + ", ".join(f"{k}: {v}" for k, v in s["face_degrees"].items()))
    if "boundary_loops" in s:
        bl = s["boundary_loops"]
        lens = ", ".join(map(str, bl["lengths"][:8])) + (", ..." if len(bl["lengths"]) > 8 else "")
        lines.append(
            f"  boundary loops: {bl['count']}" + (f" (lengths {lens})" if bl["count"] else "")
        )
        unused = (
            f" (and {s['unused_vertices']} unused vertices)" if s.get("unused_vertices") else ""
        )
        lines.append(
            f"  Euler characteristic: {s['euler_characteristic']}, components: {s['components']}{unused}"
        )
        if s["mean_edge_length"] is not None:
            lines.append(f"  mean edge length: {s['mean_edge_length']:.6g}")
    if s["bounds"]:
        lo, hi = s["bounds"]["min"], s["bounds"]["max"]
        lines.append(
            "  bounds: ["
            + ", ".join(f"{v:.6g}" for v in lo)
            + "] .. ["
            + ", ".join(f"{v:.6g}" for v in hi)
            + "]"
        )
    for kind, attrs in s["attributes"].items():
        if attrs:
            lines.append(
                f"  {kind} attributes: "
                + ", ".join(
                    f"{k} ({a['dtype']}{'x'.join([''] + [str(d) for d in a['shape'][1:]])})"
                    for k, a in attrs.items()
                )
            )
    shown = {k: v for k, v in md.items() if k != "prim_path"}
    if shown:
        text = json.dumps(shown, default=str, sort_keys=True)
        lines.append("  metadata: " + (text if len(text) <= 200 else text[:197] + "..."))
    if s["findings"]:
        lines.append("  validation: " + ("ok (warnings only)" if s["valid"] else "INVALID"))
        for f in s["findings"]:
            idx = ", ".join(map(str, f["indices"][:8])) + (", ..." if f["count"] > 8 else "")
            where = f" ({f['element']} {idx})" if f["count"] else ""
            lines.append(f"    {f['severity']}: {f['code']}: {f['message']}{where}")
    else:
        lines.append("  validation: ok")
    return "\n".join(lines)
