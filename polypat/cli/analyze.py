"""``polypat analyze``: section 3 of the paper -- deform a planar pattern so it lifts to a paraboloid."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from ..analysis import (
    AnalysisError,
    Paraboloid,
    candidate_strip_directions,
    deform,
    strip_decomposability,
)
from ..analysis.figure import figure
from ..analysis.survival import _planar_patch, survival
from ..errors import PolypatError
from ..io import save
from ..io.guard import check_outputs
from . import add_json_flag, add_name_option, load_input, print_json

HELP = "lift a planar pattern to a paraboloid: consistency, strip deformation, symmetries (paper section 3)"

DESCRIPTION = """\
Build a planar PATTERN (a pattern name, generated on a regular lattice, or a planar
tiling file in z = 0), deform it for the paraboloid z = k1 x'^2 + k2 y'^2 so that every
tile lifts to a planar polygon (fixed dual centers, vertices moving conjugate to the
strip direction; paper sections 3.2-3.3), and write the lifted pattern to OUT, the
deformed planar tiling next to it (<OUT stem>.planar<suffix>) and a top + lifted view
PNG (<OUT stem>.png). --json prints the per-edge conjugacy/bisection table and the
symmetries that survive.

When the paper's construction has no exact solution (or with --exact always), a pattern
name is solved directly on one period of the tiling (--exact): plan positions, lattice
vectors and one plane per face, every lifted vertex on its face's plane, followed from
the rotational paraboloid to the target; the result is checked for crossing edges. The
verdicts say what is impossible and why, e.g. "no convex exact solution: the
signed-area identity forbids it for k1 k2 < 0" for 3-valent patterns on saddles, or
which symmetry had to go. Exit code 2 (and nothing written) when neither gives an
exact lift, unless --allow-inconsistent.

Note: z = k1 x^2 + k2 y^2 is the Appendix's form; the principal curvatures at the apex
are 2 k1 and 2 k2. Only the ratio k1 : k2 changes the tiling."""

EPILOG = """\
examples:
  polypat analyze 6.6.6 --curvature 0,1 -o cyl.usda            # hexagons on a cylinder (Fig. 8)
  polypat analyze 4.8.8 --curvature -0.5,1 -o hyp.obj --json   # octagons turn non-convex
  polypat analyze 6.6.6 --curvature 1,0 --strips 0 --axes 30 -o mismatch.usda --allow-inconsistent
      # strips across the ruling: no exact solution (exit 2 without --allow-inconsistent)
  polypat analyze 4.6.12 --curvature 1,0.4 --objective affine -o ell.obj   # the affine exact lift
  polypat analyze 4.6.12 --curvature 1,-0.6 -o hyp.obj   # exact, embedded; says why not convex"""


def _pair(text: str) -> tuple[float, float]:
    try:
        a, b = (float(t) for t in text.split(","))
        return a, b
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected K1,K2 like 0.5,1 or -1,1, got {text!r}"
        ) from None


def _ipair(text: str) -> tuple[int, int]:
    try:
        a, b = (int(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected M1,M2 like 1,1 or 2,1, got {text!r}") from None
    if a < 1 or b < 1 or a * b > 16:
        raise argparse.ArgumentTypeError(f"M1, M2 must be positive with M1 M2 <= 16, got {text!r}")
    return a, b


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "analyze",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "pattern",
        metavar="PATTERN",
        help="pattern name (6.6.6, 3.4.6.4, 4.8.8, ...; see 'polypat pattern --list') or a planar tiling file",
    )
    add_name_option(p, "PATTERN")
    p.add_argument(
        "--curvature",
        required=True,
        type=_pair,
        metavar="K1,K2",
        help="paraboloid coefficients along the first and second principal axis "
        "(negative values: --curvature -1,1 or --curvature=-1,1)",
    )
    # let "-1,1" / "-0.5,1" be an option value, not an option (argparse only knows plain negative numbers)
    p._negative_number_matcher = re.compile(r"^-\d*\.?\d+(e-?\d+)?(,-?\d*\.?\d+(e-?\d+)?)?$")
    p.add_argument(
        "--strips",
        default="canonical",
        metavar="ANGLE_DEG|canonical",
        help="strip direction in degrees in the tiling's frame; canonical (default): "
        "the flatter principal direction (the ruling of a cylinder)",
    )
    p.add_argument(
        "--axes",
        default="auto",
        metavar="ANGLE_DEG|auto",
        help="angle of the first principal axis in the tiling's frame; auto (default): put the "
        "flatter principal direction along the strips (with canonical strips: along the "
        "first dual-edge direction that deforms consistently)",
    )
    p.add_argument(
        "--free",
        default="auto",
        metavar="auto|none|CLASS[,CLASS]",
        help="tile classes whose centers may move too (paper Fig. 9); default auto",
    )
    p.add_argument(
        "--size",
        type=int,
        default=4,
        metavar="N",
        help="lattice cells per side for a pattern name (default 4); for an exact periodic "
        "lift: periods per side of the patch written (2-12)",
    )
    p.add_argument(
        "-o", "--output", required=True, metavar="OUT", help="lifted pattern (.usda/.usd/.obj/...)"
    )
    p.add_argument("--no-png", action="store_true", help="do not write the PNG")
    p.add_argument(
        "--exact",
        choices=("auto", "always", "never"),
        default="auto",
        help="periodic exact solver (pattern names only): auto (default) when the paper's "
        "construction falls short, always, or never",
    )
    p.add_argument(
        "--convex",
        choices=("prefer", "require", "ignore"),
        default="prefer",
        help="exact solver: prefer (default) convex tiles if they exist, require them, or ignore",
    )
    p.add_argument(
        "--symmetric",
        action="store_true",
        help="exact solver: keep even tiles centrally symmetric if an exact lift allows it "
        "(the verdict says when the symmetry had to go)",
    )
    p.add_argument(
        "--objective",
        choices=("nearest", "affine", "fair"),
        default="nearest",
        help="exact solver, where the solutions form a family: nearest (default) follows the "
        "regular tiling continuously; affine takes the closest to an affine image of the "
        "regular tiling (closest to regular); fair moves the lift found towards even edges",
    )
    p.add_argument(
        "--follow-from",
        type=_pair,
        default=None,
        metavar="K1,K2",
        help="exact solver: find a lift at K1,K2 first and follow it continuously to "
        "--curvature in --follow-steps steps (e.g. from a saddle through the cylinder "
        "to a bowl); implies --exact always",
    )
    p.add_argument(
        "--follow-steps",
        type=int,
        default=20,
        metavar="N",
        help="steps of --follow-from (default 20)",
    )
    p.add_argument(
        "--period",
        type=_ipair,
        default=(1, 1),
        metavar="M1,M2",
        help="exact solver: solve on an M1 x M2 supercell of the pattern's period (default 1,1)",
    )
    p.add_argument(
        "--allow-inconsistent",
        action="store_true",
        help="write the best attempt even if it is not exactly consistent",
    )
    add_json_flag(p)
    p.set_defaults(func=run)


def _planar_input(args):
    if Path(args.pattern).exists():
        return load_input(args.pattern, args)
    if args.size < 1 or args.size > 40:
        raise PolypatError(f"--size must be between 1 and 40, got {args.size}")
    return _planar_patch(args.pattern, args.size)


def _run_exact(args, out, construction) -> int:
    """The periodic exact solver (polypat.analysis.exact) for a pattern name; writes like run()."""
    from types import SimpleNamespace

    import numpy as np

    from ..analysis import AnalysisError, Paraboloid
    from ..analysis.exact import exact_lift
    from ..errors import PolypatError
    from ..io import save
    from ..metrics import planarity
    from . import print_json

    k1, k2 = args.curvature
    angle = 0.0 if args.axes == "auto" else float(args.axes)
    par = Paraboloid(k1, k2, np.radians(angle))
    if construction is None:
        print("polypat: solving one period exactly", file=sys.stderr)
    else:
        print(
            f"polypat: the paper's construction falls short ({'; '.join(construction.problems)}); "
            "solving one period exactly",
            file=sys.stderr,
        )
    if args.follow_from is None:
        res = exact_lift(
            args.pattern,
            par,
            convex=args.convex,
            symmetric=args.symmetric,
            objective=args.objective,
            period=args.period,
        )
    else:
        from ..analysis.exact import follow

        if not 1 <= args.follow_steps <= 1000:
            raise PolypatError(
                f"--follow-steps must be between 1 and 1000, got {args.follow_steps}"
            )
        a1, a2 = args.follow_from
        start = exact_lift(
            args.pattern,
            Paraboloid(a1, a2, np.radians(angle)),
            convex=args.convex,
            symmetric=args.symmetric,
            objective=args.objective,
            period=args.period,
        )
        if not start.ok:
            raise AnalysisError(
                f"no exact lift at --follow-from {a1:g},{a2:g} to follow: "
                + "; ".join(start.verdicts + start.problems)
            )
        t = np.linspace(0.0, 1.0, args.follow_steps + 1)[1:]
        path = [
            Paraboloid((1 - s) * a1 + s * k1, (1 - s) * a2 + s * k2, np.radians(angle)) for s in t
        ]
        trail = follow(start, path, symmetric=args.symmetric, convex=args.convex == "require")
        res = trail[-1]
        if len(trail) < len(path) or not res.ok:
            res.problems.append(
                f"the path from {a1:g},{a2:g} broke off at k = ({res.paraboloid.k1:.4g}, "
                f"{res.paraboloid.k2:.4g})"
            )
        else:
            res.verdicts = []  # the start's verdicts were about its curvature, not the target's
            from ..analysis.identity import convexity_verdict

            why = convexity_verdict(res.period, 2 * par.Q)
            if why:
                res.verdicts.append("no convex exact solution: " + why)
        res.options["followed_from"] = [a1, a2]
    summary = res.summary()
    summary["construction"] = (
        None
        if construction is None
        else {"consistent": construction.consistent, "problems": list(construction.problems)}
    )
    if not res.ok and not args.allow_inconsistent:
        raise AnalysisError("; ".join(res.verdicts + res.problems))
    m = max(2, min(int(args.size), 12))
    planar_mesh = res.planar_patch(m).copy(name="planar")
    lifted = res.lifted_patch(m).copy(name="lifted")
    lifted.metadata["exact_lift"] = {k: v for k, v in summary.items() if k != "construction"}
    planar_path = out.with_name(out.stem + ".planar" + out.suffix)
    pl = float(planarity(lifted).max(initial=0.0))
    mel = float(lifted.mean_edge_length)
    summary["max_lifted_planarity"] = pl
    summary["mean_edge_model_units"] = mel
    save(out, lifted)
    save(planar_path, planar_mesh)
    png = None
    if not args.no_png:
        from ..analysis.figure import figure

        png = out.with_suffix(".png")
        figure(
            SimpleNamespace(
                mesh=planar_mesh,
                lifted=lifted,
                paraboloid=par,
                strip_direction=None,
                consistent=res.ok,
                info={"max_lifted_planarity": pl},
            ),
            png,
        )
    summary["outputs"] = {
        "lifted": str(out),
        "planar": str(planar_path),
        "png": None if png is None else str(png),
    }
    if args.json:
        print_json({"summary": summary})
    else:
        st = summary
        state = "exact" if res.ok else "NOT exact"
        print(
            f"{state} periodic lift: planarity {st['residual']:.1e} (patch of {m} x {m} periods: {pl:.1e} "
            f"mean edges = {pl * mel:.1e} model units, mean edge {mel:.3g}), "
            f"{'convex' if res.convex else 'not convex'} (corners {st['min_corner_deg']:.1f}-"
            f"{st['max_corner_deg']:.1f} deg, {st['reflex_corners']} reflex of {st['corners']} per period), "
            f"{'embedded' if res.embedded else 'NOT embedded'}, edge ratio {st['edge_ratio']:.2f}, "
            f"affine distance {st['affine_distance']:.2e} edge lengths"
        )
        for v in res.verdicts:
            print(v)
        print(f"wrote {out}, {planar_path}" + (f", {png}" if png else ""))
    return 0


def run(args) -> int:
    out = Path(args.output)
    if not out.parent.exists():
        raise PolypatError("the folder does not exist", path=out)

    check_outputs(
        [
            ("-o", out),
            ("the planar pattern", out.with_name(out.stem + ".planar" + out.suffix)),
            ("the PNG", None if args.no_png else out.with_suffix(".png")),
        ],
        [("PATTERN", args.pattern)],
    )
    mesh = _planar_input(args)
    k1, k2 = args.curvature
    free = (
        None if args.free == "none" else ("auto" if args.free == "auto" else args.free.split(","))
    )
    decomposable, why = strip_decomposability(mesh)

    def flat_axes(angle_deg: float) -> float:
        return angle_deg if abs(k1) <= abs(k2) else angle_deg - 90.0

    if args.axes != "auto":
        try:
            axes_list = [float(args.axes)]
        except ValueError:
            raise PolypatError(
                f"--axes must be an angle in degrees or auto, got {args.axes!r}"
            ) from None
    elif args.strips != "canonical":
        try:
            axes_list = [flat_axes(float(args.strips))]
        except ValueError:
            raise PolypatError(
                f"--strips must be an angle in degrees or canonical, got {args.strips!r}"
            ) from None
    else:
        axes_list = [flat_axes(a) for a in candidate_strip_directions(mesh)] or [0.0]
    is_file = Path(args.pattern).exists()
    if args.follow_from is not None:
        args.exact = "always"
    if args.exact == "always" and is_file:
        raise PolypatError(
            "--exact always needs a pattern name: a tiling file has no period to solve on",
            path=args.pattern,
        )
    result = None
    errors: list[str] = []
    for ax in [] if args.exact == "always" else axes_list:
        par = Paraboloid(k1, k2, np.radians(ax))
        print(
            f"polypat: deforming for {par.kind} k=({k1:g}, {k2:g}), axes {ax:g} deg",
            file=sys.stderr,
        )
        try:
            D = deform(mesh, par, args.strips, free=free)
        except AnalysisError as exc:
            if len(axes_list) == 1 and args.exact == "never":
                raise
            errors.append(str(exc.reason if hasattr(exc, "reason") else exc))
            continue
        if result is None or (D.consistent and not result.consistent):
            result = D
        if D.consistent:
            break
    if (result is None or not result.consistent) and args.exact != "never" and not is_file:
        return _run_exact(args, out, result)
    if result is None:
        reasons = sorted(set(errors))
        raise AnalysisError(
            "no strip direction could be tried: " + "; ".join(reasons)
            if len(reasons) == 1
            else "no strip direction could be tried (" + "; ".join(reasons) + ")"
        )
    if not result.consistent and not args.allow_inconsistent:
        note = "" if decomposable else f" (not strip-decomposable: {why})"
        raise AnalysisError("; ".join(result.problems) + note)
    planar_path = out.with_name(out.stem + ".planar" + out.suffix)
    lifted = result.lifted.copy(name="lifted")
    save(out, lifted)
    save(planar_path, result.mesh.copy(name="planar"))
    png = None
    if not args.no_png:
        png = out.with_suffix(".png")
        figure(result, png)
    summary = result.summary()
    summary.pop("attempts", None)
    summary.update(
        {
            "strip_decomposable": decomposable,
            "strip_decomposability": why,
            "outputs": {
                "lifted": str(out),
                "planar": str(planar_path),
                "png": None if png is None else str(png),
            },
        }
    )
    if args.json:
        print_json(
            {
                "summary": summary,
                "consistency": result.report.to_dict(rows=True),
                "symmetry": survival(result).rows,
            }
        )
    else:
        state = "consistent" if result.consistent else "NOT consistent"
        print(
            f"{state}: residual {result.residual:.1e}, max lifted planarity "
            f"{summary['max_lifted_planarity']:.1e} (before: {summary['max_lifted_planarity_before']:.1e}), "
            f"free centers: {', '.join(result.free_classes) or 'none'}"
        )
        if not decomposable:
            print(f"note: {why}", file=sys.stderr)
        print(f"wrote {out}, {planar_path}" + (f", {png}" if png else ""))
    return 0
