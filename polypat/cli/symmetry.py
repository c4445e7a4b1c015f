"""``polypat symmetry suggest|configure ...``: symmetry suggestions and configurations."""

from __future__ import annotations

import argparse
import sys

from .. import strips, symmetry
from ..errors import ConfigError
from ..io import check_keeps, save
from ..io.guard import check_outputs
from ..symmetry import no_pairs_reason
from . import (
    add_json_flag,
    add_name_option,
    add_reference_options,
    add_up_axis_option,
    load_input,
    load_reference_input,
    print_json,
)

_PLURAL = {"vertex": "vertices", "edge": "edges", "face": "faces"}

HELP = "suggest feasible symmetries of a pattern, or store a symmetry configuration with it"

DESCRIPTION = """\
suggest    list the symmetry kinds that apply to PATTERN (and its strip decomposition):
           how many centers and symmetric vertex pairs each kind finds.
configure  assign a symmetry kind (to every element, one element, or a tile type;
           the assignment is propagated along the strips) and write the pattern with
           its configuration (USD: PolypatSymmetryAPI attributes), ready for
           'polypat optimize --symmetry file'."""

EPILOG = """\
examples:
  polypat symmetry suggest pattern.usda --json
  polypat symmetry configure pattern.usda --kind face --strips canonical --reference s.obj -o configured.usda
  polypat symmetry configure pattern.usda --kind vertex --element 17 -o configured.usda
Run 'polypat symmetry ACTION --help' for an action's options."""


_STRIPS_HELP = (
    "strip decomposition: none (default), canonical, seed:<face>:<dir>, a family number N or "
    "tiles, as 'polypat strips --method' (see 'polypat strips --help'); canonical follows --reference, "
    "else the pattern itself"
)

SUGGEST_DESCRIPTION = """\
List the symmetry kinds that apply to PATTERN (with a strip decomposition: also the strip
kinds), each with how many centers it finds (and their share of the vertices, edges or faces)
and how many symmetric vertex pairs, and the energy term that would enforce it."""

SUGGEST_EPILOG = """\
examples:
  polypat symmetry suggest pattern.usda
  polypat symmetry suggest pattern.usda --strips canonical --reference surface.obj --json"""

CONFIGURE_DESCRIPTION = """\
Assign symmetry KIND(s) to the elements of PATTERN -- all of them, one element (--element,
an index of the kind's element: vertex, edge or face) or the faces of one tile type -- the
assignment propagated along the strips, and write the pattern with its configuration (USD:
PolypatSymmetryAPI attributes) to OUT, for 'polypat optimize OUT --symmetry file'. OUT must
be USD: OBJ, PLY, OFF and the like cannot hold the pairs and are refused. Kinds:
'polypat symmetry suggest PATTERN' lists those that find pairs, 'polypat plugins --long' all."""

CONFIGURE_EPILOG = """\
examples:
  polypat symmetry configure pattern.usda --kind face --strips canonical --reference surface.obj -o configured.usda
  polypat symmetry configure pattern.usda --kind vertex --element 17 -o configured.usda
  polypat optimize configured.usda --reference surface.obj -o planar.usda --symmetry file"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "symmetry",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="action", metavar="ACTION")
    s = sub.add_parser(
        "suggest",
        help="feasible symmetry kinds of a pattern",
        description=SUGGEST_DESCRIPTION,
        epilog=SUGGEST_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument("pattern", metavar="PATTERN", help="pattern mesh (USD, OBJ, OFF, PLY, ...)")
    add_reference_options(s, "reference surface (for canonical strips)")
    s.add_argument("--strips", default="none", metavar="M", help=_STRIPS_HELP)
    add_name_option(s, "PATTERN")
    add_json_flag(s)
    s.set_defaults(func=run_suggest)
    c = sub.add_parser(
        "configure",
        help="store a symmetry configuration with a pattern",
        description=CONFIGURE_DESCRIPTION,
        epilog=CONFIGURE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    c.add_argument("pattern", metavar="PATTERN", help="pattern mesh (USD, OBJ, OFF, PLY, ...)")
    c.add_argument(
        "--kind",
        required=True,
        action="append",
        metavar="KIND",
        help="symmetry kind: face, vertex, edge-midpoint, edge, tangential-..., a plugin's "
        "(repeat for several)",
    )
    c.add_argument(
        "--element",
        type=int,
        metavar="I",
        help="assign to element I only (a vertex, edge or face index, by the kind), propagated",
    )
    c.add_argument(
        "--tile-type",
        metavar="T",
        help="assign to the faces of tile type T (as 'polypat pattern' lists them, e.g. face-hexagon)",
    )
    c.add_argument("--strips", default="none", metavar="M", help=_STRIPS_HELP)
    add_reference_options(c, "reference surface (for canonical strips)")
    c.add_argument(
        "--euclidean", action="store_true", help="Euclidean instead of affine symmetries"
    )
    c.add_argument(
        "--no-ring", action="store_true", help="only each center's own face(s), not the ring around"
    )
    c.add_argument(
        "--anchor",
        action="store_true",
        help="store the open-pattern anchor with the configuration (face centers held within half a mean "
        "edge along the surface when optimized)",
    )
    c.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="the configured pattern to write (.usda keeps the configuration)",
    )
    add_name_option(c, "PATTERN")
    add_up_axis_option(c)
    add_json_flag(c)
    c.set_defaults(func=run_configure)
    p.set_defaults(func=lambda args: (p.print_help(), 1)[1])


def _strips(mesh, spec, args):
    if spec in (None, "", "none"):
        return None

    reference = load_reference_input(args)
    return strips.decompose(mesh, spec, reference=reference)


def run_suggest(args) -> int:
    mesh = load_input(args.pattern, args)
    dec = _strips(mesh, args.strips, args)
    out = symmetry.suggest(mesh, strips=dec)
    if args.json:
        print_json(
            {
                "pattern": mesh.metadata.get("pattern"),
                "strips": None if dec is None else dec.summary(),
                "suggestions": out,
            }
        )
        return 0
    if not out:
        print("no symmetry kind finds symmetric pairs on this mesh")
        return 0
    for s in out:
        print(
            f"{s['kind']:26s} {s['centers']:6d} centers ({100 * s['coverage']:5.1f} % of the {_PLURAL.get(s['element'], s['element'])})  "
            f"{s['pairs']:7d} pairs  -> {s['energy']}"
        )
    return 0


def _no_pairs(kind, args) -> str:
    """Why ``kind`` made no pairs: where it was assigned and the generator's rule (its description)."""
    where = (
        f" at element {args.element} and its propagation"
        if args.element is not None
        else f" on the faces of tile type {args.tile_type!r}"
        if args.tile_type
        else " on this pattern"
    )
    return no_pairs_reason(kind, where)


def run_configure(args) -> int:
    check_outputs(
        [("-o", args.output)],
        [("PATTERN", args.pattern), ("--reference", args.reference)],
        in_place={("-o", "PATTERN")},
        name=args.name,
    )
    check_keeps(
        args.output,
        "a symmetry configuration (its vertex pairs, centres and strips)",
        metadata=True,
        for_=" for 'polypat optimize OUT --symmetry file'",
    )
    mesh = load_input(args.pattern, args)
    dec = _strips(mesh, args.strips, args)
    cfgs = [
        symmetry.configure(
            mesh,
            k,
            strips=dec,
            element=args.element,
            tile_type=args.tile_type,
            ring=False if args.no_ring else None,
            euclidean=True if args.euclidean else None,
        )
        for k in args.kind
    ]
    empty = [_no_pairs(k, args) for k, c in zip(args.kind, cfgs) if not c.n_pairs]
    if len(empty) == len(cfgs):
        raise ConfigError(
            f"{'; '.join(empty)}: nothing to configure, {args.output} not written "
            "('polypat symmetry suggest PATTERN' lists the kinds that apply)"
        )
    for msg in empty:
        print(f"polypat: warning: {msg}: the configuration has none for it", file=sys.stderr)
    cfg = symmetry.combine(cfgs)
    if args.anchor:
        cfg.anchor = dict(symmetry.OPEN_ANCHOR)
    out = cfg.attach(dec.attach(mesh) if dec is not None else mesh)
    save(args.output, out)
    summary = cfg.summary()
    if empty:
        summary["warnings"] = [f"{m}: the configuration has none for it" for m in empty]
    if args.json:
        print_json(summary)
    else:
        print(
            f"{summary['centers']} centers, {summary['pairs']} pairs ({', '.join(cfg.kinds)}) -> {args.output}"
        )
    return 0
