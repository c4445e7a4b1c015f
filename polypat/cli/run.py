"""``polypat run``: run one pipeline described by a TOML config."""

from __future__ import annotations

import argparse
import sys

from .._spelling import cli_text
from ..pipeline import EXAMPLE_CONFIG, main_progress
from ..pipeline import run as run_pipeline
from . import add_json_flag, print_json
from .optimize import add_watch_options, watching

HELP = "run a pipeline from a TOML config (inputs -> pattern -> optimize -> USD/OBJ/PNG/report)"

DESCRIPTION = """\
Run the pipeline described by CONFIG.toml. The whole config is validated before any work:
unknown keys, wrong types, missing input files and unknown pattern / symmetry / energy /
solver names are errors naming the key and the allowed values. Paths in the config are
relative to the config file, and the output folder ([output].dir) must lie inside the config's
folder unless given with -o. The outputs are written as one set under NAME.manifest.json (the files,
their sha256, the run id, complete = true once all are in place). Progress goes to stderr, the result to stdout; --json prints the report to stdout.

Example config:

{example}
The schema (every key, its type and meaning) is schemas/config.schema.json."""

EPILOG = """\
examples:
  polypat sample fig17_cyclide_patterns -o fig17 --coarse && polypat run fig17/3464_face.toml
  polypat run fig17/3464_face.toml -o out --strict --json"""


def register(subparsers) -> None:
    example = "\n".join("  " + line for line in EXAMPLE_CONFIG.splitlines())
    p = subparsers.add_parser(
        "run",
        help=HELP,
        description=DESCRIPTION.format(example=example),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("config", metavar="CONFIG.toml", help="pipeline config")
    p.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        help="output folder, anywhere (default: [output].dir, which must lie inside the config's folder, "
        "else <config folder>/<name>-out)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit with status 4 when the optimization did not converge or the result fails the "
        "config's [gate] (outputs are still written)",
    )

    add_watch_options(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    progress = None if args.quiet else main_progress()
    result = run_pipeline(args.config, args.output, progress=progress, observer=watching(args))
    for w in (result.report.get("optimization") or {}).get(
        "warnings", []
    ):  # as 'polypat optimize' prints them
        print(f"polypat: warning: {cli_text(w)}", file=sys.stderr)
    if result.report.get("gate_warning"):
        print(f"polypat: warning: {result.report['gate_warning']}", file=sys.stderr)
    if args.json:
        print_json(result.to_dict())
    else:
        m = result.metrics
        mm = 1000.0 * float(m.get("meters_per_unit", 1.0))

        def real(key):  # the figure in mm beside the mean-edge ratio
            return (
                f" ({m[key + '_model'] * mm:.3g} mm)" if m.get(key + "_model") is not None else ""
            )

        parts = [f"planarity max {m.get('planarity_max', float('nan')):.2e}{real('planarity_max')}"]
        if "closeness_max" in m:
            parts.append(f"closeness max {m['closeness_max']:.2e}{real('closeness_max')}")
        opt = result.report.get("optimization")
        if opt:
            parts.append(
                f"{opt.get('iterations')} iterations"
                + ("" if opt.get("converged", True) else " (not converged)")
            )
        print(f"{result.name}: {', '.join(parts)} ({result.elapsed:.1f} s)")
        for kind, path in result.outputs.items():
            print(f"wrote {kind}: {path}")
        if result.manifest:
            print(f"wrote manifest: {result.manifest}")
    gate = result.gate
    if gate is not None and not args.json:
        print(_gate_line(gate))
    opt = result.report.get("optimization") or {}
    if gate is not None and not gate["passed"] and opt.get("converged"):
        print(
            "polypat: warning: converged in mean edges, but the [gate] rejects the result",
            file=sys.stderr,
        )
    failed = (opt and not opt.get("converged", True)) or (gate is not None and not gate["passed"])
    return 4 if args.strict and failed else 0


def _gate_line(gate: dict) -> str:
    """One line of a [gate] report dict: passed, or the failing panels by ID and by how much."""
    if gate["passed"]:
        return "gate passed"
    worst = ", ".join(
        f"{f['panel']} {f['criterion']} {f['value']:.4g} (limit {f['limit']:.4g})"
        for f in gate["failures"][:5]
    )
    more = len(gate["failures"]) - 5
    return f"gate FAILED: {gate['n_failing_panels']} panel(s): {worst}" + (
        f" ... and {more} more (report: gate.failures)" if more > 0 else ""
    )
