"""``polypat surface NAME -o REF.obj``: mesh a parametric reference surface."""

from __future__ import annotations

import argparse

from .. import surfaces
from ..errors import ConfigError
from ..io import save
from . import add_json_flag, print_json

HELP = "write a parametric reference surface (cyclide, knot, roof, ...) as a fine triangle mesh"
DESCRIPTION = """\
Mesh a registered parametric surface to a fine reference triangle mesh
(watertight where the surface is closed: periodic seams are welded, poles
collapsed). Lengths are metres; --param overrides a parameter (--list shows
them with their defaults).

examples:
  polypat surface --list
  polypat surface cyclide -o cyclide.obj --resolution 160
  polypat surface torus-knot --param p=3 --param q=5 -o knot.obj"""


def add_param_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="K=V",
        help="surface parameter (repeatable), e.g. --param R=8",
    )


def parse_params(items) -> dict:
    """``['a=1', 'frame=rmf']`` -> ``{'a': '1', 'frame': 'rmf'}`` (the surface converts types)."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--param expects KEY=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "surface",
        help=HELP,
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("name", metavar="NAME", nargs="?", help="surface name (see --list)")
    p.add_argument(
        "-o", "--output", metavar="REF", help="mesh file to write (.obj, .usda, .ply, ...)"
    )
    p.add_argument(
        "--resolution",
        type=int,
        default=128,
        metavar="N",
        help="about N*N grid cells, 2*N*N triangles (default 128)",
    )
    add_param_option(p)
    p.add_argument("--list", action="store_true", help="list the surfaces and their parameters")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    if args.list:
        items = surfaces.list_surfaces()
        if args.json:
            print_json(items)
            return 0
        for s in items:
            params = " ".join(f"{k}={v}" for k, v in s["params"].items())
            print(f"{s['name']:22s} {s['description']}\n{'':22s} {params}")
        return 0
    if not args.name:
        raise ConfigError("give a surface NAME (or --list)")
    if not args.output:
        raise ConfigError("give the output file with -o REF.obj")
    surf = surfaces.get(args.name, **parse_params(args.param))
    mesh = surf.mesh(args.resolution)
    if not str(args.output).lower().endswith((".usd", ".usda", ".usdc", ".usdz")):
        mesh = mesh.copy(vertex_data={})  # (u, v) per vertex: kept in USD only
    path = save(args.output, mesh)
    info = {
        **surf.info(),
        "output": str(path),
        "vertices": mesh.n_vertices,
        "triangles": mesh.n_faces,
        "area": float(mesh.face_areas.sum()),
    }
    if args.json:
        print_json(info)
    else:
        print(
            f"wrote {path} ({surf.name}, {mesh.n_faces} triangles, {'closed' if surf.closed else 'open'})"
        )
    return 0
