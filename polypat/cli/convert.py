"""``polypat convert``: between every supported mesh format."""

from __future__ import annotations

import argparse

from ..errors import FormatError, PolypatError
from ..io import assume_up_axis, format_for, load_all, save, select
from ..io.guard import check_outputs
from . import add_up_axis_option

HELP = "convert a mesh file to another format (USD, OBJ, OFF, PLY, STL, GLB, ...)"
DESCRIPTION = """\
Read IN, check it, write OUT (atomically: a failed conversion leaves no file).
The formats follow from the file endings. Attributes (per-vertex, per-face,
per-corner data, metadata) are kept where both formats can hold them; a
warning names those the output format cannot hold. A file with several meshes
(USD, OBJ objects) converts to a format that holds one mesh per file only with
--name PRIM (also spelled --mesh)."""

EPILOG = """\
examples:
  polypat convert pattern.usda pattern.obj
  polypat convert scene.usda panels.ply --name /World/pattern --ascii
  polypat convert maya_export.obj panels.usda --up-axis y    # a Y-up stage, the same coordinates"""


def register(subparsers) -> None:
    p = subparsers.add_parser("convert", help=HELP, description=DESCRIPTION, epilog=EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="IN", help="mesh file to read")
    p.add_argument("output", metavar="OUT", help="mesh file to write")
    p.add_argument("--name", "--mesh", dest="name", metavar="PRIM", help="convert only the mesh with this name or prim path")
    p.add_argument("--repair", action="store_true",
                   help="fix what is safe to fix (repeated corners, collapsed and duplicate faces, unused vertices, orientation) before writing")
    p.add_argument("--no-validate", dest="validate", action="store_false",
                   help="write even meshes that fail validation")
    p.add_argument("--ascii", action="store_true", help="PLY: write ascii instead of binary")
    p.add_argument("--meters-per-unit", type=float, metavar="M",
                   help="USD: the unit written to the stage (default: the input's, else 1.0)")

    add_up_axis_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    out_fmt = format_for(args.output, mode="write")  # fail before reading if OUT is not writable
    check_outputs([("OUT", args.output)], [("IN", args.input)], in_place={("OUT", "IN")}, name=args.name,
                  every=True)
    meshes = [assume_up_axis(m, args.up_axis, args.input) for m in select(load_all(args.input), args.name, args.input)]
    if len(meshes) > 1 and not out_fmt.multiple:
        names = ", ".join(str(m.name) for m in meshes)
        raise FormatError(f"holds {len(meshes)} meshes ({names}) but {out_fmt.name} holds one; "
                          "choose one with --name PRIM", path=args.input)
    checked = []
    for m in meshes:
        try:
            if args.repair:
                m = m.repaired()
            if args.validate:
                m.validate().raise_if_invalid()
        except PolypatError as exc:
            where = f" (mesh {m.name})" if len(meshes) > 1 else ""
            raise type(exc)(exc.reason + where, path=args.input) from exc
        checked.append(m)
    options = {}
    if args.ascii:
        if out_fmt.name != "ply":
            raise FormatError("--ascii applies to PLY output only", path=args.output)
        options["binary"] = False
    if args.meters_per_unit is not None:
        if out_fmt.name != "usd":
            raise FormatError("--meters-per-unit applies to USD output only", path=args.output)
        options["meters_per_unit"] = args.meters_per_unit
    path = save(args.output, checked, **options)
    print(f"wrote {path} ({len(checked)} mesh{'es' if len(checked) != 1 else ''}, {out_fmt.name})")
    return 0
