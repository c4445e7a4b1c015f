"""``polypat optimize PATTERN --reference REF -o OUT``: planarize a pattern on its reference surface."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .._spelling import cli_text
from .. import strips as strips_mod
from .. import symmetry
from ..errors import ConfigError, naming
from ..io import atomic, format_for, save
from ..io.guard import check_outputs
from ..optimization import DEFAULT_TERMS, optimize, progress_line
from ..registry import get_registry
from ..render import heat_colors
from ..viewer.live import Watch
from . import (
    add_json_flag,
    add_name_option,
    add_reference_options,
    add_units_option,
    load_input,
    load_reference_input,
    print_json,
)
from .metrics import format_summary

HELP = "make the faces of a pattern planar, close to the reference surface and regular"

DESCRIPTION = """\
Guided projection (regularized Gauss-Newton with step control) of PATTERN:
planar faces (Eq. 2), vertices on the tangent planes of REF (Eq. 3), no folded
corners (Eq. 9), neighbouring edge ratios within 0.8 (Eq. 10), no short edges
(Eq. 11), triangles in proportion to their neighbour tiles (edge-proportion),
plus symmetry regularizers with --symmetry. Weights are in a frame
where the mean edge is 1, so they mean the same at any model scale.
Progress (iteration, energy, max planarity) goes to stderr. A run that does not
converge writes its least non-planar iterate, not its last (the message names it);
a pattern that collapsed to under 10 % of its area never counts as converged.
With --report, OUT and the
report are written as one set beside OUT.manifest.json (files, sha256, run id). USD output stores
the per-face planarity as primvar 'polypat:planarity' and a displayColor heat
map (0 .. 1e-2, the paper's tolerance)."""

EPILOG = """\
examples:
  polypat optimize hex.usda --reference surface.obj -o planar.usda --report report.json
  polypat optimize p.obj --reference s.obj -o out.obj --weight planarity=5,closeness=0.1
  polypat optimize p.usda --reference s.obj -o out.usda --symmetry face
  polypat optimize p.usda --reference s.obj -o out.usda --symmetry edge-midpoint --strips canonical
  polypat optimize p.usda --reference s.obj -o out.usda --regularizer fairness --weight fairness=0.1"""


def parse_weights(text: str) -> dict[str, float]:
    """``"planarity=1,closeness=0.1"`` -> dict (argparse type)."""
    out: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, sep, value = part.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {part!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"weight {name.strip()!r}: not a number: {value!r}"
            ) from None
    return out


def regularizer_names() -> list[str]:
    """The energy terms ``--regularizer`` takes: every installed term of role ``regularizer``
    except those of the symmetry plugins (they need a configuration: ``--symmetry``)."""
    reg = get_registry()
    symmetry_plugins = {reg.owner("symmetry", d.name) for d in reg.all("symmetry")}
    return [
        d.name
        for d in reg.all("energy")
        if d.role == "regularizer" and reg.owner("energy", d.name) not in symmetry_plugins
    ]


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Fills ``{regularizers}`` in with the installed regularizers, only when the help is shown
    (building the registry costs ~0.15 s, which the other uses of the parser do not pay)."""

    def _get_help_string(self, action):
        text = super()._get_help_string(action)
        if "{regularizers}" in text:
            text = text.replace("{regularizers}", ", ".join(regularizer_names()))
        if "{solvers}" in text:
            text = text.replace("{solvers}", ", ".join(get_registry().names("solver")))
        return text


#: the built-in solver, whose options --backend, --no-settle and --no-fade set
DEFAULT_SOLVER = "guided-projection"
#: those options' values when their flags are not given
_SOLVER_FLAG_DEFAULTS = {"backend": "auto", "settle": True, "fade_regularizers": True}


def solver_options(args) -> dict:
    """The solver options the flags give: all of them for the built-in solver; for another solver
    only the flags given (it may not take them: the error then names the option)."""
    values = {"backend": args.backend, "settle": args.settle, "fade_regularizers": args.fade}
    if args.solver == DEFAULT_SOLVER:
        return values
    return {k: v for k, v in values.items() if v != _SOLVER_FLAG_DEFAULTS[k]}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "optimize",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=_HelpFormatter,
    )
    p.add_argument("pattern", metavar="PATTERN", help="pattern mesh (USD, OBJ, OFF, PLY, ...)")
    add_reference_options(p, "reference surface (triangle mesh)", required=True)
    p.add_argument(
        "-o", "--output", required=True, metavar="OUT", help="optimized mesh to write (any format)"
    )
    p.add_argument(
        "--report", metavar="R.json", help="write the JSON report (history, metrics, warnings)"
    )
    p.add_argument(
        "--iterations", type=int, default=100, metavar="N", help="maximum iterations (default 100)"
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=1e-3,
        help="stop when max planarity (/ mean edge) is below this (default 1e-3)",
    )
    p.add_argument(
        "--weight",
        type=parse_weights,
        default={},
        metavar="NAME=W,...",
        help="term weights, e.g. planarity=1,closeness=0.1,edge-ratio=0.01",
    )
    p.add_argument(
        "--symmetry",
        default="none",
        metavar="KIND",
        help="symmetry regularizer: none (default), 'file' (the configuration stored in "
        "PATTERN) or a symmetry kind (see 'polypat plugins')",
    )
    p.add_argument(
        "--euclidean",
        action="store_true",
        help="Euclidean instead of affine symmetries (n* = a in Eq. 5, r = n_bar in Eq. 6)",
    )
    p.add_argument(
        "--strips",
        default="none",
        metavar="M",
        help="strip decomposition the --symmetry assignment follows: none (default), canonical, "
        "tiles, seed:<face>:<direction> or a family number N (see 'polypat strips')",
    )
    p.add_argument(
        "--anchor",
        action="store_true",
        help="with --symmetry on an open pattern: hold face centers within half a mean edge of their "
        "input position along the surface (the tangential-anchor term; symmetric patterns on open "
        "surfaces otherwise slide into flat regions and squash)",
    )
    p.add_argument(
        "--regularizer",
        action="append",
        default=[],
        metavar="NAME",
        help="add a regularizer energy term, one of those installed: {regularizers} (repeatable; "
        "weight with --weight NAME=W; symmetry terms come with --symmetry)",
    )
    p.add_argument(
        "--boundary",
        default="edge",
        choices=("edge", "free", "fixed", "guided"),
        help="boundary vertices: edge (default) holds those that start on REF's boundary on it, "
        "holds a pattern whose boundary runs along REF's edge (within 1.5 tiles) as guided "
        "does, and leaves a pattern well inside REF free; free; fixed; guided (as edge, the "
        "others slide along the pattern's own boundary line). With edge and guided, boundary "
        "vertices near REF's edge may not cross it outward",
    )
    p.add_argument(
        "--solver",
        default=DEFAULT_SOLVER,
        metavar="NAME",
        help="optimization solver, one of those installed: {solvers} (default %(default)s; "
        "--backend, --no-settle and --no-fade are its options)",
    )
    p.add_argument(
        "--backend",
        default=_SOLVER_FLAG_DEFAULTS["backend"],
        choices=("auto", "cholmod", "qdldl", "superlu", "cholespy"),
        help="sparse solver of the linear systems (default auto: cholmod, i.e. CHOLMOD through cvxopt)",
    )
    p.add_argument(
        "--no-settle",
        dest="settle",
        action="store_false",
        help="stop at the first iterate below the tolerance without folded corners (default: "
        "settle, i.e. keep iterating until the steps get small, the energy stalls or 15 "
        "iterations have passed, and return the best planar iterate)",
    )
    p.add_argument(
        "--no-fade",
        dest="fade",
        action="store_false",
        help="keep the regularizers' weights (symmetries, --regularizer) when planarity stalls "
        "with the core weights at their limit (default: weaken them up to 100x until the "
        "faces get planar, and say so in the warnings)",
    )
    p.add_argument(
        "--max-deviation",
        default=None,
        metavar="D",
        help="deviation band: every vertex stays within D of REF, a hard limit (an inequality with "
        "slacks): model units (0.02), a length with a unit (20mm; the pattern's units must be "
        "known: --units) or mean edges (0.05e, the default); none: no band. Where planarity "
        "cannot be reached inside it, the run says so and names the faces and regions",
    )
    p.add_argument(
        "--band",
        default="vertices",
        choices=("vertices", "centres", "centers"),
        help="what the band bounds: vertices (default), or centres: the panel centres too",
    )
    add_name_option(p, "PATTERN")
    add_units_option(p, "PATTERN")
    p.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="no progress on stderr (the result still goes to stdout, warnings to stderr)",
    )
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit with status 4 when the run did not converge or its result fails the quality "
        "gate (polypat check; limits below, default 1mm flatness, 20mm deviation, 100mm "
        "edges, stretch 3); outputs are still written; for scripts that stop on a bad result",
    )
    from .check import add_gate_options

    add_gate_options(p, defaults=False, deviation=False)  # --max-deviation: the deviation band
    add_watch_options(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def add_watch_options(p) -> None:
    """``--watch``, ``--watch-port``, ``--watch-wait``: the live viewer of a run (optimize, run)."""
    p.add_argument(
        "--watch",
        action="store_true",
        help="serve the viewer on a loopback port while optimizing (the URL goes to stderr): the "
        "page shows every iterate as it arrives and keeps the result after the run",
    )
    p.add_argument(
        "--watch-port",
        type=int,
        default=0,
        metavar="PORT",
        help="port of --watch (default 0: a free one)",
    )
    p.add_argument(
        "--watch-wait",
        type=float,
        default=0.0,
        metavar="S",
        help="with --watch: wait up to S seconds for a page to connect before optimizing (default 0)",
    )


def watching(args):
    """The :class:`~polypat.viewer.live.Watch` of ``--watch`` (it prints its URL), or None."""
    if not getattr(args, "watch", False):
        return None

    return Watch(
        port=args.watch_port,
        wait=args.watch_wait,
        announce=lambda url: print(
            f"polypat: watch the optimization at {url}", file=sys.stderr, flush=True
        ),
    )


def _symmetry_terms(
    mesh,
    kind: str,
    *,
    euclidean: bool = False,
    strips: str = "none",
    reference=None,
    anchor: bool = False,
    pattern=None,
):
    if kind == "none":
        for flag, given in (
            ("--anchor", anchor),
            ("--euclidean", euclidean),
            ("--strips", strips not in (None, "", "none")),
        ):
            if given:
                raise ConfigError(f"{flag} configures a symmetry: give --symmetry too")
        return []

    if kind == "file":
        cfg = symmetry.from_mesh(mesh)
        if cfg is None:
            raise ConfigError("--symmetry file: the pattern holds no symmetry configuration")
        cfg.euclidean = cfg.euclidean or euclidean
        if anchor and cfg.anchor is None:
            cfg.anchor = dict(symmetry.OPEN_ANCHOR)
    else:
        dec = None
        if strips not in (None, "", "none"):
            dec = strips_mod.decompose(mesh, strips, reference=reference)
        cfg = symmetry.configure(
            mesh,
            kind,
            strips=dec,
            euclidean=True if euclidean else None,
            anchor=True if anchor else None,
        )  # None: the kind's defaults
        if (
            not cfg.n_pairs
        ):  # as 'polypat symmetry configure': a symmetry run that keeps none is a mistake
            raise ConfigError(
                f"--symmetry {kind}: {symmetry.no_pairs_reason(kind)}; nothing for it to keep "
                "('polypat symmetry suggest PATTERN' lists the kinds that apply)",
                path=pattern,
            )
    if anchor and not cfg.n_pairs:
        print(
            f"polypat: warning: --symmetry {kind} finds no symmetric pairs in this pattern, so --anchor "
            "has nothing to hold and is left out",
            file=sys.stderr,
        )
    return cfg.energy_terms()


def heat_map(values):
    """(m, 3) float32 displayColor in 0..1 for per-face planarity (range 0 .. 1e-2)."""
    return heat_colors(values, 0.0, 1e-2).astype(np.float32) / 255.0


def manifest_path(output) -> Path:
    """The manifest of ``optimize -o OUT --report R``: ``OUT.manifest.json`` beside OUT."""
    p = Path(output)
    return p.with_name(p.name + ".manifest.json")


def run(args) -> int:
    out_fmt = format_for(args.output, mode="write")  # fail before the work if OUT is not writable
    atomic.check_writable(args.output)
    if args.report:
        atomic.check_writable(args.report)
    manifest = manifest_path(args.output) if args.report else None
    check_outputs(
        [("-o", args.output), ("--report", args.report), ("the manifest", manifest)],
        [("PATTERN", args.pattern), ("--reference", args.reference)],
        in_place={("-o", "PATTERN")},
        name=args.name,
    )
    for folder in {Path(p).parent for p in (args.output, args.report) if p}:
        atomic.prepare_folder(folder)  # an interrupted earlier output set, stale temporaries
    mesh = load_input(args.pattern, args)
    reference = load_reference_input(args)
    terms = [(t, {}) for t in DEFAULT_TERMS]  # optimize() adds the boundary term of the mode
    terms += _symmetry_terms(
        mesh,
        args.symmetry,
        euclidean=args.euclidean,
        strips=args.strips,
        reference=reference,
        anchor=args.anchor,
        pattern=args.pattern,
    )
    terms += [(name, {}) for name in args.regularizer]

    live = watching(args)
    if live is not None:
        live.start(mesh, reference)

    def progress(e):
        if not args.quiet:
            print(progress_line(e), file=sys.stderr, flush=True)
        if live is not None:
            live.callback(e)

    band = {} if args.max_deviation is None else {"max_deviation": args.max_deviation}
    try:
        with naming(
            args.reference, "reference surface"
        ):  # the pattern and the reference do not fit
            res = optimize(
                mesh,
                reference,
                weights=args.weight,
                iterations=args.iterations,
                tolerance=args.tolerance,
                terms=terms,
                boundary=args.boundary,
                band=args.band,
                **band,
                solver=args.solver,
                solver_options=solver_options(args),
                callback=progress,
            )
        if live is not None:
            live.finish(res)
    finally:
        if live is not None:
            live.close()
    out = res.mesh
    if "usd" in out_fmt.name.lower():
        out.face_data["displayColor"] = heat_map(res.metrics.planarity)
    report = res.to_dict()
    report["warnings"] = [cli_text(w) for w in res.warnings]  # the flags, as printed
    report["input"] = {"pattern": str(args.pattern), "reference": str(args.reference)}
    report["output"] = str(args.output)
    from ..quality_gate import DEFAULT_GATE, check
    from .check import gate_from_args

    gate = gate_from_args(args, deviation=False)
    gate_rep = check(out, reference, gate)
    report["gate"] = gate_rep.to_dict()
    if gate != DEFAULT_GATE:
        default_rep = check(out, reference, DEFAULT_GATE)
        report["default_gate_passed"] = default_rep.passed
    else:
        default_rep = gate_rep
    if args.report:  # OUT and the report are one set, written under OUT's manifest
        with atomic.OutputSet(manifest) as outputs:
            report["run_id"] = outputs.run_id
            report["manifest"] = str(manifest)
            save(outputs.path(args.output, "mesh"), out)
            outputs.path(args.report, "report").write_text(
                json.dumps(report, indent=2), encoding="utf-8"
            )
            outputs.commit()
    else:
        save(args.output, out)
    for w in res.warnings:
        if not args.json and res.message in w:
            continue  # "not converged: MESSAGE": the message itself is the result line on stdout
        print(f"polypat: warning: {cli_text(w)}", file=sys.stderr)
    if res.converged and not default_rep.passed:
        print(
            f"polypat: warning: converged in mean edges, but the default quality gate rejects the result: "
            f"{default_rep.message(3)}",
            file=sys.stderr,
        )
    elif args.strict and not gate_rep.passed:
        print(f"polypat: warning: {gate_rep.message(3)}", file=sys.stderr)
    if args.json:
        print_json(report)
    else:
        print(res.message)
        print(format_summary(res.metrics.summary))
        # the verdict only: the failing panels are in the warning above (stderr) and the report
        print(
            f"quality gate ({gate_rep.gate.describe()}): "
            + ("passed" if gate_rep.passed else f"{len(gate_rep.failing_panels)} panel(s) fail")
        )
    return 4 if args.strict and not (res.converged and gate_rep.passed) else 0
