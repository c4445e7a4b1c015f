"""``polypat pattern BASE --pattern P -o OUT``: turn a base mesh into a semi-regular pattern."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ..errors import PatternError, naming
from ..io import format_for, save
from ..io.guard import check_outputs
from ..patterns import generate, list_patterns
from ..provenance import TILE_TYPE
from . import (
    add_json_flag,
    add_name_option,
    add_reference_options,
    add_units_option,
    load_input,
    load_reference_input,
    print_json,
)

HELP = "turn a tri / quad / hex base mesh into a pattern (3.4.6.4, 4.8.8*, ...)"

DESCRIPTION = """\
Apply the pattern operator that turns BASE into the requested pattern. The
operator is chosen from the base mesh kind (tri / quad / hex(-dominant)):
  hex  -> 3.6.3.6, 3.12.12, 3.4.6.4, 4.6.12, 3.3.3.3.6 and their duals (*)
  quad -> 4.8.8, 3.3.4.3.4 (snub square), 4.8.8*, 3.3.4.3.4* (Cairo)
  tri  -> 3.12.12* and most hex patterns
Patterns may be given as vertex configurations ("(3,4,6,4)", "3^4.6", "V4.8.8"),
readable names (rhombitrihexagonal, cairo, floret, ...) or Conway letters (a, t, e, ...).
Every output vertex and face is tagged with its base element (provenance) and a
tile type; USD output carries them as primvars and UsdGeom.Subsets.

examples:
  polypat pattern --list
  polypat pattern hex.usda --pattern 3.4.6.4 -o pattern.usda
  polypat pattern quad.obj --pattern cairo --hand left -o cairo.ply
  polypat pattern hex.usda --pattern 3.12.12 --boundary close --reference surface.obj -o p.usda"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "pattern",
        help=HELP,
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("base", metavar="BASE", nargs="?", help="base mesh (USD, OBJ, OFF, PLY, ...)")
    p.add_argument(
        "--pattern", "-p", metavar="P", help="target pattern, e.g. 3.4.6.4, 4.8.8*, cairo"
    )
    p.add_argument(
        "-o", "--output", metavar="OUT", help="output mesh (.usda, .usdc, .obj, .ply, .off)"
    )
    add_reference_options(
        p, "reference surface: move the new vertices to their closest points on it"
    )
    add_name_option(p, "BASE")
    add_units_option(p, "BASE")
    p.add_argument(
        "--boundary",
        choices=("complete", "close"),
        default="complete",
        help="open bases: keep complete tiles only (default) or close partial boundary tiles",
    )
    p.add_argument(
        "--hand",
        choices=("right", "left"),
        default=None,
        help="chirality of snub / gyro patterns (default right)",
    )
    p.add_argument(
        "--option",
        metavar="NAME=VALUE",
        action="append",
        default=[],
        help="operator option, VALUE as JSON (e.g. ratio=0.3, weights=[0.3,0.5,0.2]); repeatable",
    )
    p.add_argument(
        "--carry",
        metavar="ATTR",
        action="append",
        default=[],
        help="carry a float vertex attribute of BASE (e.g. polypat:uv) into the pattern, "
        "placed by the same rules; repeatable",
    )
    p.add_argument("--list", action="store_true", help="list the available patterns and exit")
    add_json_flag(p)
    p.set_defaults(func=run, _parser=p)


def _options(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise PatternError(f"--option expects NAME=VALUE, got {item!r}")
        try:
            val = json.loads(value)
        except json.JSONDecodeError:
            raise PatternError(f"--option {name}: value {value!r} is not valid JSON") from None
        if isinstance(val, dict):
            val = {int(k) if str(k).isdigit() else k: v for k, v in val.items()}
        out[name.strip()] = val
    return out


def run(args) -> int:
    if args.list:
        rows = list_patterns()
        if args.json:
            print_json(rows)
            return 0
        width = max([7, *(len(r["pattern"]) for r in rows)])
        opw = max([8, *(len(r["operator"]) for r in rows)])
        print(f"{'pattern':<{width}}  {'bases':<13} {'operator':<{opw}} description")
        for r in rows:
            name = f"{r['name']}: " if r["name"] else ""
            how = "" if r["select"] == r["pattern"] else f" (--pattern {r['select']})"
            print(
                f"{r['pattern']:<{width}}  {','.join(r['bases']):<13} {r['operator']:<{opw}} "
                f"{name}{r['description']}{how}"
            )
        if any(r["select"] != r["pattern"] for r in rows):
            print(
                "--pattern PATTERN picks the first operator listed for it; the others are picked by "
                "the name shown in parentheses"
            )
        return 0
    if not args.base or not args.pattern or not args.output:
        args._parser.print_usage(sys.stderr)
        raise PatternError("BASE, --pattern and -o OUT are required (or use --list)")

    format_for(args.output, mode="write")  # fail before the work if OUT is not writable
    check_outputs([("-o", args.output)], [("BASE", args.base), ("--reference", args.reference)])
    base = load_input(args.base, args)
    reference = load_reference_input(args)
    print(f"polypat: generating {args.pattern} from {args.base} ...", file=sys.stderr)
    with naming(args.base, "base mesh"), naming(args.reference, "reference surface"):
        mesh = generate(
            base,
            args.pattern,
            reference=reference,
            boundary=args.boundary,
            hand=args.hand or "right",
            attributes=args.carry,
            **_options(args.option),
        )
    left = (
        sorted(set(base.vertex_data) | set(base.face_data) | set(base.corner_data))
        if base.n_faces
        else []
    )
    left = [
        k for k in left if k not in args.carry and not k.startswith("polypat:")
    ]  # (its own: uv, tags)
    if left:  # a pattern has other vertices and faces: nothing is carried unless asked
        print(
            f"polypat: note: the base's attributes {', '.join(left)} are not carried into the pattern "
            "(--carry NAME places a float vertex attribute by the pattern's rules)",
            file=sys.stderr,
        )
    if args.hand and "hand" not in mesh.metadata:
        print(
            f"polypat: warning: --hand applies to chiral patterns (snub, gyro and their duals); "
            f"{args.pattern} is not chiral, so --hand {args.hand} changed nothing",
            file=sys.stderr,
        )
    path = save(args.output, mesh)
    summary = summarize(mesh)
    summary["output"] = str(path)
    if args.json:
        print_json(summary)
    else:
        tiles = ", ".join(f"{n} {t}" for t, n in summary["tiles"].items())
        print(
            f"{summary['pattern']} ({summary['operator']} on a {summary['base_kind']} base): "
            f"{summary['n_vertices']} vertices, {summary['n_faces']} faces -> {path}"
        )
        if tiles:  # (a third-party operator may tag no tile types)
            print(f"tiles: {tiles}")
        omitted = summary.get("omitted_partial_tiles")
        if omitted:
            parts = ", ".join(f"{n} {k}" for k, n in omitted.items())
            print(f"left out partial boundary tiles: {parts} (--boundary close keeps them)")
    return 0


def summarize(mesh) -> dict:
    """JSON-friendly summary of a generated pattern."""
    tiles = {}
    if TILE_TYPE in mesh.face_data:
        names, counts = np.unique(mesh.face_data[TILE_TYPE], return_counts=True)
        tiles = {str(n): int(c) for n, c in zip(names, counts)}
    meta = mesh.metadata
    keys = (
        "pattern",
        "operator",
        "base_kind",
        "boundary",
        "hand",
        "options",
        "omitted_partial_tiles",
        "projected",
        "uncovered_fraction",
    )
    return {
        **{k: meta[k] for k in keys if k in meta},
        "n_vertices": mesh.n_vertices,
        "n_edges": mesh.n_edges,
        "n_faces": mesh.n_faces,
        "tiles": tiles,
    }
