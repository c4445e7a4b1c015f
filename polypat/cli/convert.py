"""``polypat convert``: between every supported mesh format."""

from __future__ import annotations

import argparse

from ..errors import FormatError, PolypatError
from ..io import assume_up_axis, format_for, load_all, save, select
from ..io._panels import COLOR_BY
from ..io.guard import check_outputs
from . import add_reference_options, add_up_axis_option

HELP = "convert a mesh file to another format (USD, OBJ, OFF, PLY, STL, GLB, Rhino 3DM, ...)"

DESCRIPTION = """\
Read IN, check it, write OUT (atomically: a failed conversion leaves no file).
The formats follow from the file endings. Attributes (per-vertex, per-face,
per-corner data, metadata) are kept where both formats can hold them; a
warning names those the output format cannot hold. A file with several meshes
(USD, OBJ objects) converts to a format that holds one mesh per file only with
--name PRIM (also spelled --mesh).

Rhino .3dm and glTF / GLB outputs are panel files: every face a panel with its ID,
tile type and fields, coloured by --color-by (see docs/guide/rhino-and-gltf.md)."""

EPILOG = """\
examples:
  polypat convert pattern.usda pattern.obj
  polypat convert scene.usda panels.ply --name /World/pattern --ascii
  polypat convert maya_export.obj panels.usda --up-axis y    # a Y-up stage, the same coordinates
  polypat convert result.usda panels.glb --color-by planarity
  polypat convert result.usda panels.3dm --color-by closeness --reference surface.obj"""

#: output formats that take the panel options, as the messages name them
_PANEL_FORMATS = {"3dm": "3DM", "gltf": "glTF"}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "convert",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", metavar="IN", help="mesh file to read")
    p.add_argument("output", metavar="OUT", help="mesh file to write")
    p.add_argument(
        "--name",
        "--mesh",
        dest="name",
        metavar="PRIM",
        help="convert only the mesh with this name or prim path",
    )
    p.add_argument(
        "--repair",
        action="store_true",
        help="fix what is safe to fix (repeated corners, collapsed and duplicate faces, unused vertices, orientation) before writing",
    )
    p.add_argument(
        "--no-validate",
        dest="validate",
        action="store_false",
        help="write even meshes that fail validation",
    )
    p.add_argument("--ascii", action="store_true", help="PLY: write ascii instead of binary")
    p.add_argument(
        "--meters-per-unit",
        type=float,
        metavar="M",
        help="USD: the unit written to the stage (default: the input's, else 1.0); 3DM: the model unit "
        "(the input converted into it, or taken to be in it if it records none); glTF: the "
        "input's unit if it records none (glTF is always written in metres)",
    )
    p.add_argument(
        "--color-by",
        choices=COLOR_BY,
        metavar="MODE",
        help="3DM, glTF: panel colours, the renderer's maps: "
        + ", ".join(COLOR_BY)
        + " (default planarity; closeness needs --reference)",
    )
    add_reference_options(p, "3DM, glTF: the reference surface for --color-by closeness")
    p.add_argument(
        "--display-mesh",
        action="store_true",
        help="3DM: also write the triangulated, coloured panels as one mesh (layer 'display mesh')",
    )
    p.add_argument(
        "--no-surfaces",
        dest="surfaces",
        action="store_false",
        help="3DM: write the panels' outlines only, no planar surfaces",
    )
    p.add_argument(
        "--no-edges", dest="edges", action="store_false", help="glTF: leave out the edge lines"
    )
    add_up_axis_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    out_fmt = format_for(args.output, mode="write")  # fail before reading if OUT is not writable
    _panel_options(args, out_fmt, check=True)
    check_outputs(
        [("OUT", args.output)],
        [("IN", args.input)],
        in_place={("OUT", "IN")},
        name=args.name,
        every=True,
    )
    meshes = [
        assume_up_axis(m, args.up_axis, args.input)
        for m in select(load_all(args.input), args.name, args.input)
    ]
    if len(meshes) > 1 and not out_fmt.multiple:
        names = ", ".join(str(m.name) for m in meshes)
        raise FormatError(
            f"holds {len(meshes)} meshes ({names}) but {out_fmt.name} holds one; "
            "choose one with --name PRIM",
            path=args.input,
        )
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
        if out_fmt.name != "usd" and out_fmt.name not in _PANEL_FORMATS:
            raise FormatError(
                "--meters-per-unit applies to USD, 3DM and glTF output only", path=args.output
            )
        options["meters_per_unit"] = args.meters_per_unit
    options.update(_panel_options(args, out_fmt))
    path = save(args.output, checked, **options)
    print(f"wrote {path} ({len(checked)} mesh{'es' if len(checked) != 1 else ''}, {out_fmt.name})")
    return 0


def _panel_options(args, out_fmt, *, check: bool = False) -> dict:
    """The writer options of a panel format (3DM, glTF) from the flags; ``check``: only refuse, before any
    reading, flags the output format does not take."""
    from ..errors import FormatError
    from . import load_reference_input

    given = [
        ("--color-by", args.color_by is not None, tuple(_PANEL_FORMATS)),
        ("--reference", bool(args.reference), tuple(_PANEL_FORMATS)),
        ("--display-mesh", args.display_mesh, ("3dm",)),
        ("--no-surfaces", not args.surfaces, ("3dm",)),
        ("--no-edges", not args.edges, ("gltf",)),
    ]
    for flag, on, formats in given:
        if on and out_fmt.name not in formats:
            names = " and ".join(_PANEL_FORMATS[f] for f in formats)
            raise FormatError(f"{flag} applies to {names} output only", path=args.output)
    if args.color_by == "closeness" and not args.reference:
        raise FormatError("--color-by closeness needs --reference REF", path=args.output)
    if check or out_fmt.name not in _PANEL_FORMATS:
        return {}
    options = {"color_by": args.color_by or "planarity", "reference": load_reference_input(args)}
    if out_fmt.name == "3dm":
        options.update(display_mesh=args.display_mesh, surfaces=args.surfaces)
    else:
        options["edges"] = args.edges
    return options
