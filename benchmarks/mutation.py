"""Mutation testing of polypat with mutmut: the share of planted bugs the tests catch, per module.

Not part of CI (it runs the selected tests once per mutant: minutes to hours). Each target is a
group of modules with the test files that are meant to pin them. For every group the script
makes a fresh copy of the tracked files of this checkout in a temporary folder, writes a
``[tool.mutmut]`` section there and runs ``mutmut run``; then it prints, per module, how many
mutants were killed, survived, had no test running the mutated function, or timed out, and the
score: (killed + timed out) / all mutants, a mutant no selected test runs counted as surviving; it lists
the survivors (``--survivors``) with mutmut's name, so ``mutmut show NAME`` in the kept copy
(``--keep``) prints the diff.

polypat's plugins install as ``polypat_plugins`` from the ``plugins/`` folder (a package-dir
mapping); mutmut imports the mutated copy by package name from its ``mutants/`` folder, so the copy
gets a ``polypat_plugins -> plugins`` link and mutmut mutates through that name.

    python benchmarks/mutation.py                      # every target
    python benchmarks/mutation.py energies patterns    # some
    python benchmarks/mutation.py energies --survivors --keep
    python benchmarks/mutation.py batch --sample 150  # a random sample: an estimate with its 95 % interval

Every selected test runs under a wall-clock limit (``--test-timeout``, pytest-timeout): mutmut's
own limit counts CPU seconds, which a mutant that leaves a worker pool waiting never spends, so
such a mutant would hang the run. A test stopped by the limit fails, and the mutant counts as
killed (a hang is a failure the suite shows). No target selects the Dask-cluster tests: a
scheduler such a test leaves behind is adopted by mutmut, which waits for it (``DESELECT``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: target -> (files to mutate, as mutmut sees them; test files that pin them)
TARGETS: dict[str, tuple[list[str], list[str]]] = {
    "energies": (
        ["polypat_plugins/energies/"],
        ["tests/test_energies.py", "tests/test_energy_known_answers.py"],
    ),
    # the property file's equivariance tests only: its format round trip does not run pattern code
    "patterns": (
        ["polypat_plugins/patterns/"],
        [
            "tests/test_patterns.py",
            "tests/test_pattern_placement.py",
            "tests/test_properties.py::test_patterns_commute_with_similarities",
            "tests/test_properties.py::test_barycentric_patterns_commute_with_affine_maps",
        ],
    ),
    "usd": (
        ["polypat/io/usd.py"],
        [
            "tests/test_io_usd.py",
            "tests/test_usd_types.py",
            "tests/test_usd_reading.py",
            "tests/test_history_far.py",
            # composition confinement, the output guard and the one-line error text
            "tests/test_inputs_safety.py",
            "tests/test_user_inputs.py",
            "tests/test_fuzz_inputs.py",
        ],
    ),
    "batch": (
        ["polypat/batching.py"],
        [
            "tests/test_batch.py",
            "tests/test_batch_safety.py",
            "tests/test_process_gaps.py",
            # a batch with a [gate]: the gate's figures in the jobs' metrics
            "tests/test_gate.py::test_config_gate_and_batch_marks_the_failing_job",
        ],
    ),
    "step-control": (
        ["polypat_plugins/solvers/guided_projection.py"],
        [
            "tests/test_optimize.py",
            "tests/test_step_control.py",
            "tests/test_process_gaps.py",
            # the band's weight and the regularizers' fade in runs, and the planar inputs
            "tests/test_band.py",
            "tests/test_symmetry.py",
        ],
    ),
}

#: Ctrl-C to a ``polypat optimize`` child: mutmut's fork server ignores SIGINT, the child inherits
#: that, and polypat leaves an ignored Ctrl-C ignored (as it should), so the test cannot pass there
_CTRL_C = "tests/test_process_gaps.py::test_ctrl_c_exits_130_and_leaves_no_output"

#: the Dask-cluster tests (see DESELECT's batch entry)
_DASK = [
    "tests/test_batch.py::test_dask_cluster_equals_serial",
    "tests/test_process_gaps.py::test_dask_local_worker_processes_equal_serial",
    "tests/test_process_gaps.py::test_dask_local_worker_killed_mid_run_the_batch_still_finishes",
]

#: tests a target leaves out
DESELECT: dict[str, list[str]] = {
    "batch": [
        _CTRL_C,
        # Dask clusters: a test stopped by the time limit leaves its scheduler to mutmut, which
        # then waits for it; killing it made mutmut 3.10 lose track of its workers (KeyError,
        # mutants marked "segfault")
        *_DASK,
        # twenty kill -9 runs of a batch (about 63 s a mutant); the other kill tests stay
        "tests/test_batch_safety.py::test_twenty_kill_9_at_random_points_lose_nothing",
    ],
    "step-control": [_CTRL_C, *_DASK],
    # the peak memory of a `polypat info` child: it imports mutmut's copy of usd.py, every mutant
    # of it in one module (582 MB against the test's 400). A test that only runs children covers
    # no function in mutmut's eyes, so it would be run for no mutant anyway
    "usd": ["tests/test_inputs_safety.py::test_sparse_files_are_refused_before_they_are_read"],
}

STATUS = {
    "killed",
    "survived",
    "no tests",
    "timeout",
    "suspicious",
    "skipped",
    "segfault",
    "not checked",
    "check was interrupted by user",
    "caught by type check",
}


def _copy_tree(dest: Path) -> None:
    files = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    for rel in filter(None, files.decode().split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    (dest / "polypat_plugins").symlink_to("plugins", target_is_directory=True)


def _config(
    paths: list[str], tests: list[str], test_timeout: float, deselect: list[str] = ()
) -> str:
    top = sorted({p.split("/")[0] + "/" for p in paths})
    q = lambda xs: "[" + ", ".join(json.dumps(x) for x in xs) + "]"  # noqa: E731
    return (
        "\n[tool.mutmut]\n"
        f"source_paths = {q(top)}\n"
        f"only_mutate = {q([p + '*' if p.endswith('/') else p for p in paths])}\n"
        f"also_copy = {q(['polypat', 'polypat_plugins', 'schemas', 'tests', 'samples'])}\n"
        f"pytest_add_cli_args_test_selection = {q(tests)}\n"
        "pytest_add_cli_args = "
        + q(
            ["-p", "no:cacheprovider", "-q", "-x"]
            + ["--timeout", f"{test_timeout:g}", "--timeout-method", "thread"]
            + [a for t in deselect for a in ("--deselect", t)]
        )
        + "\n"
    )


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion ``k / n`` (a sampled mutation score)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def _results(work: Path) -> list[tuple[str, str]]:
    out = subprocess.run(
        [sys.executable, "-m", "mutmut", "results", "--all", "true"],
        cwd=work,
        capture_output=True,
        text=True,
    ).stdout
    rows = []
    for line in out.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if name and status in STATUS:
            rows.append((name, status))
    return rows


def _module(name: str) -> str:
    """``polypat_plugins.energies.planarity.xǁPlanarityǁ__init____mutmut_1`` -> the module."""
    head = re.split(r"\.x[ǁ_]|\.x_|__mutmut_", name)[0]
    return head


def _mutmut(work: Path, env: dict, args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mutmut", *args], cwd=work, env=env, capture_output=True, text=True
    )


def run_target(
    target: str,
    *,
    keep: bool,
    survivors: bool,
    max_children: int | None,
    sample: int | None = None,
    seed: int = 0,
    test_timeout: float = 120.0,
    budget: float | None = None,
    chunk: int = 25,
    progress: bool = True,
) -> dict:
    paths, tests = TARGETS[target]
    work = Path(tempfile.mkdtemp(prefix=f"polypat-mutation-{target}-"))
    t0 = time.perf_counter()
    try:
        _copy_tree(work)
        with open(work / "pyproject.toml", "a") as f:
            f.write(_config(paths, tests, test_timeout, DESELECT.get(target, [])))
        env = {**os.environ, "POLYPAT_CACHE_DIR": str(work / ".cache")}
        cmd = ["run"] + (["--max-children", str(max_children)] if max_children else [])
        names: list[str] = []
        population = 0
        if sample:
            # mutmut generates every mutant (and maps tests to functions) before it filters by
            # name; a name that matches nothing stops it right there, with the names on disk
            _mutmut(work, env, cmd + ["polypat-mutation-list-only"])
            every = sorted(n for n, _ in _results(work))
            if not every:
                raise SystemExit(f"mutation.py: mutmut found no mutants for {target}")
            population = len(every)
            names = random.Random(seed).sample(every, min(sample, population))
        if not names:
            run = _mutmut(work, env, cmd)
            rows = _results(work)
        else:
            # in random chunks, so that a run stopped by the time budget is still a random sample
            done: list[str] = []
            for at in range(0, len(names), chunk):
                if budget and done and time.perf_counter() - t0 > budget * 60:
                    break
                run = _mutmut(work, env, cmd + names[at : at + chunk])
                if run.returncode != 0:
                    break
                done += names[at : at + chunk]
                if progress:
                    print(
                        f"  {target}: {len(done)} of {len(names)} sampled mutants checked, "
                        f"{(time.perf_counter() - t0) / 60:.0f} min",
                        file=sys.stderr,
                        flush=True,
                    )
            chosen = set(done)
            rows = [(n, s) for n, s in _results(work) if n in chosen]
        if run.returncode != 0 or not any(s != "not checked" for _, s in rows):
            # e.g. "Failed to run clean test": a selected test fails without any mutant
            tail = (run.stdout + run.stderr).strip().splitlines()[-8:]
            raise SystemExit(
                f"mutation.py: mutmut run failed for {target} (exit {run.returncode}): "
                + " | ".join(line.strip() for line in tail)
            )
        if not rows:
            tail = (run.stdout + run.stderr).strip().splitlines()[-5:]
            raise SystemExit(
                f"mutation.py: mutmut found no mutants for {target}: " + " | ".join(tail)
            )
        per: dict[str, dict[str, int]] = {}
        for name, status in rows:
            per.setdefault(_module(name), {}).setdefault(status, 0)
            per[_module(name)][status] += 1
        report: dict = {
            "target": target,
            "seconds": round(time.perf_counter() - t0, 1),
            "modules": {},
        }
        caught = 0  # killed, timed out or caught by the type check, over all modules
        for mod, counts in sorted(per.items()):
            total = sum(counts.values())
            killed = (
                counts.get("killed", 0)
                + counts.get("timeout", 0)
                + counts.get("caught by type check", 0)
            )
            caught += killed
            report["modules"][mod] = {
                **counts,
                "total": total,
                "score": round(killed / total, 3) if total else None,
            }
        if sample:
            n = len(rows)
            lo, hi = wilson(caught, n)
            report["sample"] = {
                "mutants": n,
                "of": population,
                "planned": len(names),
                "seed": seed,
                "score": round(caught / n, 3) if n else None,
                "interval95": [round(lo, 3), round(hi, 3)],
            }
        if survivors:
            report["survivors"] = [n for n, s in rows if s in ("survived", "no tests")]
        if keep:
            report["kept"] = str(work)
        return report
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "targets", nargs="*", metavar="TARGET", help=f"default: all of {', '.join(TARGETS)}"
    )
    ap.add_argument("--survivors", action="store_true", help="list the surviving mutants")
    ap.add_argument(
        "--keep", action="store_true", help="keep the mutated copy (for mutmut show NAME)"
    )
    ap.add_argument(
        "--max-children", type=int, help="parallel mutants (mutmut's default: the cores)"
    )
    ap.add_argument(
        "--sample",
        type=int,
        metavar="N",
        help="test a random sample of N mutants per target; the score is then an estimate",
    )
    ap.add_argument("--seed", type=int, default=0, help="the sample's random seed (default 0)")
    ap.add_argument(
        "--budget",
        type=float,
        metavar="MIN",
        help="with --sample: start no further chunk of 25 mutants after MIN minutes per target; "
        "the mutants checked by then are the (smaller) random sample",
    )
    ap.add_argument(
        "--test-timeout",
        type=float,
        default=120.0,
        metavar="S",
        help="wall-clock limit of each selected test, in seconds (default 120)",
    )
    ap.add_argument(
        "--json", action="store_true", help="one JSON object per target instead of the table"
    )
    args = ap.parse_args(argv)
    unknown = [t for t in args.targets if t not in TARGETS]
    if unknown:
        ap.error(f"unknown target(s) {', '.join(unknown)}; choose from {', '.join(TARGETS)}")
    try:
        import mutmut  # noqa: F401
        import pytest_timeout  # noqa: F401
    except ImportError:
        print(
            "mutation.py: needs mutmut and pytest-timeout (pip install mutmut pytest-timeout)",
            file=sys.stderr,
        )
        return 2
    if args.sample is not None and args.sample < 1:
        ap.error("--sample needs a positive number of mutants")
    for target in args.targets or list(TARGETS):
        rep = run_target(
            target,
            keep=args.keep,
            survivors=args.survivors,
            max_children=args.max_children,
            sample=args.sample,
            seed=args.seed,
            test_timeout=args.test_timeout,
            budget=args.budget,
        )
        if args.json:
            print(json.dumps(rep), flush=True)
            continue
        print(f"\n{target} ({rep['seconds']} s)")
        print(
            f"  {'module':58s} {'killed':>7s} {'survived':>8s} {'no tests':>8s} {'timeout':>7s} {'score':>6s}"
        )
        for mod, c in rep["modules"].items():
            print(
                f"  {mod:58s} {c.get('killed', 0):7d} {c.get('survived', 0):8d} {c.get('no tests', 0):8d} "
                f"{c.get('timeout', 0):7d} {c['score']:6.1%}"
            )
        if "sample" in rep:
            sm = rep["sample"]
            lo, hi = sm["interval95"]
            print(
                f"  sample: {sm['mutants']} of {sm['of']} mutants (seed {sm['seed']}): "
                f"score {sm['score']:.1%}, 95 % interval {lo:.1%} - {hi:.1%}"
            )
        for name in rep.get("survivors", []):
            print(f"    survived: {name}")
        if "kept" in rep:
            print(f"  mutated copy kept in {rep['kept']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
