"""``polypat batch``: many pipelines or a parameter sweep, resumable, local or on Dask."""

from __future__ import annotations

import argparse
import logging
import sys

from .._spelling import cli_text
from ..batching import batch
from . import add_json_flag, print_json

HELP = "run many pipeline configs or a [sweep] grid (resumable; processes or Dask)"

DESCRIPTION = """\
Run every CONFIG (a .toml file, or a folder: all *.toml in it). A config with a [sweep]
section expands to the grid of its lists:

  [sweep]
  pattern = ["3.6.3.6", "3.4.6.4", "4.6.12"]     # replaces pattern.name
  symmetry = ["none", "vertex"]                  # replaces symmetry.kind
  weights = [{closeness = 0.1}, {closeness = 1}] # merged into optimize.weights
  iterations = [10, 40]                          # replaces optimize.iterations

All jobs are validated before any starts (an unreadable base mesh fails only its own jobs).
A failing job does not stop the others; with --jobs N each job runs in its own worker process,
and a worker that dies (killed, out of memory) costs only its job, which is run once more.
Job names come from the config files' paths (a/foo.toml -> a__foo; clashes get a short hash). Each
job writes OUT/<job>/ and OUT/<job>/job.json (with the sha256 of its outputs); re-running skips jobs
that finished with the same config, input files and polypat and plugin versions and whose outputs
are unchanged, so an interrupted batch resumes. OUT/summary.csv, summary.json and index.html (with
thumbnails) summarize all jobs. One batch at a time per OUT (OUT/.polypat.lock). Exit code 1 if any
job failed, else 4 with --strict if a job's optimizer did not converge or its result failed the config's
[gate] (marked 'failed gate' in the summary)."""

EPILOG = """\
examples:
  polypat batch fig17 -o fig17-batch --jobs 2        # every config of a sample folder
  polypat batch sweep.toml --scheduler local:4 --strict"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "batch",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "configs", nargs="+", metavar="CONFIG_OR_DIR", help="config files or folders of them"
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        help="output folder (default: <config folder>/<name>-batch for one config, "
        "else ./polypat-batch)",
    )
    p.add_argument(
        "-j",
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="worker processes on this machine (default: 1, in this process)",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT|local:N",
        help="run on Dask: an existing scheduler, or local:N for a local cluster of N workers",
    )
    p.add_argument(
        "--no-resume", action="store_true", help="re-run jobs even if an identical run finished"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit with status 4 when a job's result (run or reused) did not converge or failed its "
        "config's [gate], and none failed, as 'polypat optimize --strict'",
    )
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    if args.scheduler and not args.verbose:  # Dask logs every worker start/stop at INFO
        try:
            import distributed  # noqa: F401  (its import sets its loggers' levels)
        except ImportError:
            pass
        for name in list(logging.root.manager.loggerDict):
            if name.split(".")[0] in ("distributed", "dask"):
                logging.getLogger(name).setLevel(logging.WARNING)
    res = batch(
        args.configs,
        args.output,
        jobs=args.jobs,
        scheduler=args.scheduler,
        resume=not args.no_resume,
        progress=not args.quiet,
    )
    if args.json:
        print_json(res.to_dict())
    else:
        print(
            f"batch: {len(res.results)} jobs ({res.counts_line()}) in {res.elapsed:.1f} s; "
            f"summary: {res.summary['html']}"
        )
    for r in res.results:
        if r.status == "failed":
            print(f"polypat: job {r.id} failed: {r.error}", file=sys.stderr)
        elif (
            r.status == "ok"
        ):  # what 'polypat optimize' would have said (reused jobs: in their job.json)
            for w in r.warnings:
                print(f"polypat: warning: job {r.id}: {cli_text(w)}", file=sys.stderr)
    for r in res.results:
        if r.ok and r.metrics.get("gate_passed") is False:
            print(
                f"polypat: job {r.id} failed the quality gate ([gate]): {r.metrics.get('gate_failing_panels')} "
                f"panel(s); see {r.id}/ its report's gate section",
                file=sys.stderr,
            )
    return (
        1
        if res.n_failed
        else 4
        if args.strict and (res.n_not_converged or res.n_failed_gate)
        else 0
    )
