"""``polypat check RESULT [--reference REF] [limits] [--json]``: the quality gate in real units."""

from __future__ import annotations

import argparse

HELP = "quality gate in real units: flatness, distance to the reference, edge length, stretch, convexity"

DESCRIPTION = """\
Check every panel of a pattern against limits in real units (model units from the file's
metersPerUnit; files without units are metres) and list the panels that fail, by panel ID
(the IDs 'polypat panels' gives) and by how much. Exit status 0: every panel passes; 1: some
fail; 2: bad input. Lengths take a unit (1mm, 2cm, 0.02m; a bare number is mm); 'off' turns a
limit off.
  --max-flatness   largest corner distance to the panel's best-fit plane   (default 1mm)
  --max-deviation  largest distance of corners and centre to the reference (default 20mm, with --reference)
  --min-edge       shortest panel edge                                     (default 100mm)
  --max-stretch    sqrt of the ratio of the corners' principal moments: 1 for a regular polygon,
                   s for one stretched s times                             (default 3)
  --convex         every corner angle below 180 degrees"""

EPILOG = """\
examples:
  polypat check planar.usda --reference surface.obj
  polypat check planar.usda --reference surface.obj --max-flatness 1mm --max-deviation 20mm --min-edge 100mm
  polypat check planar.usda --reference surface.obj --max-stretch 4 --convex --json"""


def add_gate_options(
    p: argparse.ArgumentParser, *, defaults: bool = True, deviation: bool = True
) -> None:
    """The gate's limit options (shared by ``check`` and ``optimize``; ``deviation=False``: no
    ``--max-deviation``, which ``optimize`` has for its deviation band: its gate keeps 20 mm)."""
    d = (lambda v: v) if defaults else (lambda v: None)
    p.add_argument(
        "--max-flatness", default=d("1mm"), metavar="L", help="flatness limit (default 1mm)"
    )
    if deviation:
        p.add_argument(
            "--max-deviation",
            default=d("20mm"),
            metavar="L",
            help="limit of the distance to the reference (default 20mm)",
        )
    p.add_argument(
        "--min-edge", default=d("100mm"), metavar="L", help="shortest edge allowed (default 100mm)"
    )
    p.add_argument("--max-stretch", default=d("3"), metavar="S", help="stretch limit (default 3)")
    p.add_argument(
        "--convex",
        action="store_true",
        help="fail panels with a corner angle of 180 degrees or more",
    )


def gate_from_args(args, *, deviation: bool = True):
    """A :class:`polypat.quality_gate.Gate` from the options of :func:`add_gate_options` (None: the default;
    ``deviation=False``: the default deviation limit, ``args.max_deviation`` being another option's)."""
    from ..errors import ConfigError
    from ..quality_gate import DEFAULT_GATE, Gate
    from ..fabrication import parse_length

    def length(text, name, default):
        if text is None:
            return default
        if str(text).strip().lower() == "off":
            return None
        return parse_length(text, "mm", name) / 1000

    stretch = DEFAULT_GATE.max_stretch
    if args.max_stretch is not None:
        if str(args.max_stretch).strip().lower() == "off":
            stretch = None
        else:
            try:
                stretch = float(args.max_stretch)
            except ValueError:
                raise ConfigError(f"--max-stretch: {args.max_stretch!r} is not a number") from None
    return Gate(
        max_flatness=length(args.max_flatness, "--max-flatness", DEFAULT_GATE.max_flatness),
        max_deviation=length(
            args.max_deviation if deviation else None, "--max-deviation", DEFAULT_GATE.max_deviation
        ),
        min_edge=length(args.min_edge, "--min-edge", DEFAULT_GATE.min_edge),
        max_stretch=stretch,
        convex=bool(args.convex),
    )


def register(subparsers) -> None:
    from . import add_json_flag, add_name_option, add_reference_options, add_up_axis_option

    p = subparsers.add_parser(
        "check",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("result", metavar="RESULT", help="pattern to check (USD, OBJ, OFF, PLY, ...)")
    add_reference_options(p, "reference surface (needed for --max-deviation)")
    add_gate_options(p)
    p.add_argument(
        "--list",
        type=int,
        default=20,
        metavar="N",
        help="failing panels listed per limit (default 20)",
    )
    add_name_option(p, "RESULT")
    add_up_axis_option(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import ConfigError
    from ..quality_gate import check
    from . import load_input, load_reference_input, print_json

    gate = gate_from_args(args)
    if gate.max_deviation is not None and "--max-deviation" in _argv() and not args.reference:
        raise ConfigError(
            "--max-deviation needs --reference (the surface to measure the distance to)"
        )
    mesh = load_input(args.result, args)
    reference = load_reference_input(args)
    rep = check(mesh, reference, gate)
    if args.json:
        print_json({"result": str(args.result), **rep.to_dict()})
        return 0 if rep.passed else 1
    print(format_report(rep, args.list))
    return 0 if rep.passed else 1


def _argv():
    import sys

    from . import _Parser

    return _Parser.argv if _Parser.argv is not None else sys.argv[1:]


def format_report(rep, n_list: int = 20) -> str:
    """Human-readable lines of a gate report."""
    f = rep.figures
    lines = [
        f"flatness max {f['flatness_max_mm']:.3g} mm ({f['flatness_max_ratio']:.2e} mean edges); shortest edge "
        f"{f['shortest_edge_mm']:.4g} mm (mean {f['mean_edge_mm']:.4g} mm); stretch max {f['stretch_max']:.3g}"
        + (
            f"; distance to the reference max {f['deviation_max_mm']:.3g} mm "
            f"({f['deviation_max_ratio']:.2e} mean edges)"
            if "deviation_max_mm" in f
            else ""
        )
    ]
    for s in rep.skipped:
        lines.append(f"not checked: {s}")
    if rep.passed:
        lines.append(f"PASS: every panel within {rep.gate.describe()}")
        return "\n".join(lines)
    lines.append(f"FAIL: {len(rep.failing_panels)} panel(s) outside {rep.gate.describe()}")
    by: dict[str, list] = {}
    for x in rep.failures:
        by.setdefault(x.criterion, []).append(x)
    for crit, items in by.items():
        lines.append(f"  {crit}: {len(items)} panel(s)")
        for x in items[:n_list]:
            lines.append(f"    {x.describe()}")
        if len(items) > n_list:
            lines.append(f"    ... {len(items) - n_list} more (--json lists all)")
    return "\n".join(lines)
