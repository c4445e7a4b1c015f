"""``polypat render``: draw a mesh as a PNG with a heat map or category colours."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import PolypatError
from ..io.guard import check_outputs
from ..render import COLOR_MODES, UP_AXES, VIEWS, render
from . import (
    add_json_flag,
    add_name_option,
    add_reference_options,
    load_input,
    load_reference_input,
    print_json,
)

HELP = "render a mesh to a PNG (planarity/closeness heat map, tile types, strips, ...)"

DESCRIPTION = """\
Render MESH with Embree rays (shadows, flat panels, edges drawn) and write a PNG with a
colour bar and the figure of merit (e.g. "max planarity 3.2e-04"). Planarity is the
paper's measure: max vertex distance to the face's PCA plane / mean edge length; its
colour bar spans at least 0..1e-2 (the paper's tolerance). The same input always gives
the same PNG bytes."""

EPILOG = """\
examples:
  polypat render planar.usda -o planar.png
  polypat render planar.usda -o closeness.png --color closeness --reference surface.obj --view top --size 1200x900"""


def parse_size(text: str) -> tuple[int, int]:
    """Parse ``WxH`` (e.g. ``800x600``)."""
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT like 800x600, got {text!r}"
        ) from None


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "render",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mesh", metavar="MESH", help="mesh file (USD, OBJ, OFF, PLY, ...)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png", help="PNG file to write")
    p.add_argument(
        "--color",
        default="planarity",
        choices=COLOR_MODES,
        help="what the face colours show (default: planarity)",
    )
    p.add_argument(
        "--view", default="iso", choices=list(VIEWS), help="camera direction (default: iso)"
    )
    p.add_argument(
        "--up",
        default="z",
        choices=list(UP_AXES),
        help="up axis of the input files that carry none (default z; Y-up USD and glTF are turned to "
        "Z-up when read, but OBJ, PLY, OFF and STL carry none: give y for a Y-up model or "
        "reference from those; as --up-axis y of the other commands)",
    )
    p.add_argument(
        "--size",
        default=(800, 600),
        type=parse_size,
        metavar="WxH",
        help="image size in pixels (default: 800x600)",
    )
    add_reference_options(p, "reference surface mesh (needed for --color closeness)")
    p.add_argument("--title", help="text written at the top left (default: the mesh file name)")
    add_name_option(p, "MESH")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    if Path(args.output).suffix.lower() != ".png":
        raise PolypatError("renders are written as PNG: give a .png file name", path=args.output)
    check_outputs([("-o", args.output)], [("MESH", args.mesh), ("--reference", args.reference)])
    args.up_axis = (
        args.up if args.up == "y" else None
    )  # every axis-less input read as Y-up, then Z-up
    mesh = load_input(args.mesh, args)
    reference = load_reference_input(args)
    if args.color == "closeness" and reference is None:
        raise PolypatError("--color closeness needs --reference REF")
    title = args.title if args.title is not None else Path(args.mesh).name
    img = render(
        mesh,
        args.output,
        color=args.color,
        view=args.view,
        size=args.size,
        reference=reference,
        title=title,
        up="z",
    )
    scale = img.info["polypat:scale"]
    info = {
        "output": str(args.output),
        "size": list(args.size),
        "color": args.color,
        "view": args.view,
        "up": args.up,
        "merit": scale.merit,
        "vmin": scale.vmin,
        "vmax": scale.vmax,
    }
    if args.json:
        print_json(info)
    else:
        merit = f", {scale.merit}" if scale.merit else ""
        print(f"wrote {args.output} ({args.size[0]}x{args.size[1]}{merit})")
    return 0
