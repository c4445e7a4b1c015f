"""``polypat strips PATTERN [--reference REF] [--method M] -o OUT [--png P]``: strip decomposition."""

from __future__ import annotations

import argparse
import sys

from .. import strips
from ..errors import ConfigError
from ..io import check_keeps, save
from ..io.guard import check_outputs
from ..render import render
from . import (
    add_json_flag,
    add_name_option,
    add_reference_options,
    add_up_axis_option,
    load_input,
    load_reference_input,
    print_json,
)

HELP = "decompose a pattern into strips of faces (dual paths) and store them with the mesh"

DESCRIPTION = """\
A strip is a string of faces, each sharing an edge with the next (a dual path);
a decomposition is a set of disjoint strips (paper section 3.3). The strip id of
every face is written as face attribute 'polypat:strip' (USD: primvar and the
PolypatSymmetryAPI stripIds), so 'polypat optimize --symmetry ...' and other
tools can use it. Patterns without a decomposition ((3,6,3,6), (3,12,12) and
their duals) are reported as an error with the reason.

methods:
  canonical              along the reference surface's rulings (min-curvature directions)
  seed:<face>:<dir>      from face <face> along <dir> (x, y, z, -x, ..., dx,dy,dz, or e<k>:
                         through the face's k-th edge), parallel strips filled in
  <N>                    straight family N through the edges of a central face
  tiles                  from the provenance tags: rings of corner tiles ((3,4,6,4)*, (4,6,12)*),
                         rows of face tiles ((4,6,12), (3^4,6)), forced axes (all-even patterns)
  feasible               only report whether the pattern admits a decomposition"""

EPILOG = """\
examples:
  polypat strips pattern.usda --reference surface.obj -o strips.usda --png strips.png
  polypat strips pattern.usda --method seed:12:e0 -o strips.usda --json"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "strips",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("pattern", metavar="PATTERN", help="pattern mesh (USD, OBJ, OFF, PLY, ...)")
    add_reference_options(p, "reference surface (triangle mesh); default: the pattern")
    p.add_argument(
        "--method",
        default="canonical",
        metavar="M",
        help="canonical (default), seed:<face>:<dir>, a family number, tiles, or feasible",
    )
    p.add_argument(
        "-o", "--output", metavar="OUT", help="mesh with the strip ids to write (any format)"
    )
    p.add_argument("--png", metavar="P", help="also render the strips to this PNG")
    p.add_argument("--complete", action="store_true", help="fail unless every face is in a strip")
    add_name_option(p, "PATTERN")
    add_up_axis_option(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    if args.method != "feasible" and not args.output and not args.png and not args.json:
        raise ConfigError("nothing to do: give -o OUT, --png P or --json")
    check_outputs(
        [("-o", args.output), ("--png", args.png)],
        [("PATTERN", args.pattern), ("--reference", args.reference)],
        in_place={("-o", "PATTERN")},
        name=args.name,
    )
    if args.output:
        check_keeps(
            args.output, "the strip ids (per-face attribute polypat:strip)", attributes=True
        )  # before the work
    mesh = load_input(args.pattern, args)
    if args.method == "feasible":
        ok, reason = strips.feasible(mesh)
        if args.json:
            print_json({"feasible": ok, "reason": reason})
        else:
            print(f"{'decomposable' if ok else 'not decomposable'}: {reason}")
        return 0 if ok else 1
    reference = load_reference_input(args)
    dec = strips.decompose(mesh, args.method, reference=reference, require_complete=args.complete)
    report = strips.check(mesh, dec)
    tagged = dec.attach(mesh)
    if args.output:
        save(args.output, tagged)
    if args.png:
        render(tagged, args.png, color="strips", title=f"strips ({dec.method})")
    summary = {**dec.summary(), "check": report.to_dict(), "output": args.output, "png": args.png}
    if args.json:
        print_json(summary)
    else:
        print(
            f"{dec.n_strips} strips ({dec.method}) covering {report.covered} of {report.n_faces} faces, "
            f"lengths {summary['length_min']}-{summary['length_max']} (mean {summary['length_mean']:.1f}), "
            f"{summary['closed']} closed"
        )
        if dec.info.get("reason"):
            print(f"note: {dec.info['reason']}", file=sys.stderr)
    return 0
