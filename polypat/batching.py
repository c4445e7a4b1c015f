"""Batches: many pipelines, parameter sweeps, resumable, serial / processes / Dask.

:func:`batch` takes config files and folders of config files. A config with a
``[sweep]`` section expands to the grid of its lists::

    [sweep]
    pattern = ["3.6.3.6", "3.4.6.4", "4.6.12"]   # -> pattern.name
    symmetry = ["none", "vertex"]                # -> symmetry.kind
    weights = [{closeness = 0.1}, {closeness = 1.0}]  # merged into optimize.weights
    iterations = [10, 40]                        # -> optimize.iterations

Every job is validated before any job starts (a malformed config fails the
batch at once). A base mesh that cannot be read (an empty or broken model file)
is that job's failure, not the batch's. While running, one failing job does not
stop the others: its error is recorded and the batch goes on.

Job ids: a config file's path relative to the folder all given config files share, without
``.toml`` and with ``__`` between folders (``a/foo.toml`` -> ``a__foo``; the configs of one
folder: their file stems), plus ``__`` and the sweep values for a sweep's jobs; a config
given twice runs once; ids that would still clash (also by case) get ``-`` and 8 hex digits
of a hash of their config file and sweep values. Each job writes into ``OUT/<job id>/``
(never through a symbolic link planted there: that job fails) and finishes by writing
``job.json`` with the sha256 of every output; a re-run skips every job whose ``job.json``
says it succeeded with the same *input hash* (config values + input file contents +
polypat and plugin versions), whose outputs still have those sha256 and whose run
manifest says complete, so an interrupted batch resumes where it stopped.
``OUT/summary.csv``, ``summary.json`` and ``index.html`` (a table with thumbnails)
summarize all jobs, reused ones included.

One batch at a time per output folder: ``OUT/.polypat.lock`` (an ``fcntl`` lock holding the
owner's PID) makes a second one fail with one line; the lock of a killed batch is taken over
with a warning. Temporary files killed writers left in OUT and its job folders are removed.

Execution: in this process (``jobs=1``), in ``jobs`` worker processes at a time, one per
job (a worker that dies costs only its job, which is run once more; workers end when the
batch's process dies), or on a Dask cluster (``scheduler="tcp://host:port"``
or ``"local:N"`` for a local ``dask.distributed`` cluster with N workers; needs
the ``distributed`` extra).
"""

from __future__ import annotations

import csv
import hashlib
import html
import io
import itertools
import json
import logging
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass, field
from multiprocessing import forkserver
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from . import _args, pipeline
from ._args import brief
from ._spelling import Option, message
from .errors import ConfigError, InputError, PolypatError
from .io.atomic import (
    FolderLock,
    atomic_write_text,
    check_manifest,
    file_sha256,
    process_alive,
    sweep_temporaries,
)
from .pipeline import PipelineConfig, load_config
from .render import render

__all__ = ["Job", "JobResult", "BatchResult", "expand", "batch", "SWEEP_KEYS"]

#: [sweep] key -> the config key each value replaces
SWEEP_KEYS = {
    "pattern": "pattern.name",
    "symmetry": "symmetry.kind",
    "weights": "optimize.weights",
    "iterations": "optimize.iterations",
}

log = logging.getLogger(__name__)

JOB_FILE = "job.json"
THUMBNAIL = "thumbnail.png"
THUMBNAIL_SIZE = (240, 180)

#: summary columns: metric keys of :func:`polypat.metrics.compute` shown in CSV/HTML
SUMMARY_METRICS = (
    "planarity_max",
    "planarity_mean",
    "closeness_max",
    "closeness_mean",
    "min_edge_ratio",
    "n_flipped",
    "n_self_intersecting",
)


@dataclass
class Job:
    """One pipeline run of a batch.

    Attributes
    ----------
    id : str
        Unique, file-name-safe job name (also its output folder name; see the module docs).
    config : PipelineConfig
        The validated config of this run (sweep values applied).
    params : dict
        The sweep values of this job (``{"pattern": "3.4.6.4", ...}``); empty without a sweep.
    input_hash : str
        See :meth:`PipelineConfig.input_hash`.
    """

    id: str
    config: PipelineConfig
    params: dict = field(default_factory=dict)
    input_hash: str = ""


@dataclass
class JobResult:
    """The outcome of one job.

    Attributes
    ----------
    id : str
    status : str
        ``"ok"``, ``"failed"``, ``"skipped"`` (an earlier identical run reused) or
        ``"not run"`` (the batch was interrupted before it).
    params : dict
    metrics : dict
    outputs : dict of str to str
        File names inside the job folder by kind.
    error : str or None
    elapsed : float
        Seconds the run took (for a skipped job: the original run's time).
    input_hash : str
    warnings : list of str
        The optimizer's warnings (far-off vertices, stretched tiles, ...; as ``polypat optimize``
        prints them).
    files : dict of str to str
        The sha256 of every output file by name (what a rerun checks before reusing the job).
    attempts : int
        Processes the job was started in (2: its first worker process died and it was run again).
    """

    id: str
    status: str
    params: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    error: str | None = None
    elapsed: float = 0.0
    input_hash: str = ""
    warnings: list = field(default_factory=list)
    files: dict = field(default_factory=dict)
    attempts: int = 1

    @property
    def ok(self) -> bool:
        return self.status in ("ok", "skipped")

    def to_dict(self) -> dict:
        return {
            "id": self.id,
            "status": self.status,
            "params": self.params,
            "metrics": self.metrics,
            "outputs": self.outputs,
            "error": self.error,
            "elapsed": self.elapsed,
            "input_hash": self.input_hash,
            "warnings": list(self.warnings),
            "files": dict(self.files),
            "attempts": self.attempts,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "JobResult":
        return cls(
            **{
                k: d.get(k, v)
                for k, v in (
                    ("id", ""),
                    ("status", "failed"),
                    ("params", {}),
                    ("metrics", {}),
                    ("outputs", {}),
                    ("error", None),
                    ("elapsed", 0.0),
                    ("input_hash", ""),
                    ("warnings", []),
                    ("files", {}),
                    ("attempts", 1),
                )
            }
        )


@dataclass
class BatchResult:
    """All job results of a batch, in job order, and the summary files."""

    results: list[JobResult]
    out_dir: Path
    summary: dict[str, Path] = field(default_factory=dict)
    elapsed: float = 0.0

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.results)

    @property
    def n_failed(self) -> int:
        return self.count("failed")

    @property
    def n_not_converged(self) -> int:
        """Jobs run or reused (status ``"ok"`` / ``"skipped"``) whose optimizer did not converge."""
        return sum(_not_converged(r) for r in self.results)

    @property
    def n_failed_gate(self) -> int:
        """Jobs run or reused whose result fails the config's ``[gate]`` (their status stays ``"ok"``)."""
        return sum(_failed_gate(r) for r in self.results)

    def counts(self) -> dict[str, int]:
        """Jobs per outcome for summaries: ``ok`` (run, and converged or not optimized), ``not converged``
        (run, the optimizer did not converge; their status stays ``"ok"``), ``skipped`` (reused),
        ``failed``, ``not run`` (every key always, so scripts can rely on them); :attr:`n_not_converged`
        counts the reused ones too."""
        fresh = sum(r.status == "ok" and _not_converged(r) for r in self.results)
        return {
            "ok": self.count("ok") - fresh,
            "not converged": fresh,
            "skipped": self.count("skipped"),
            "failed": self.n_failed,
            "not run": self.count("not run"),
        }

    def counts_line(self) -> str:
        """The counts for people: ``3 ok, 1 not converged, 2 skipped (1 not converged), 0 failed``
        (``not converged`` and ``not run`` only when not zero)."""
        c = self.counts()
        reused = self.n_not_converged - c["not converged"]
        parts = []
        for s, n in c.items():
            if n or s not in ("not converged", "not run"):
                parts.append(
                    f"{n} {s}" + (f" ({reused} not converged)" if s == "skipped" and reused else "")
                )
        if self.n_failed_gate:
            parts.append(f"{self.n_failed_gate} failed gate")
        return ", ".join(parts)

    def __getitem__(self, job_id: str) -> JobResult:
        for r in self.results:
            if r.id == job_id:
                return r
        raise KeyError(job_id)

    def to_dict(self) -> dict:
        return {
            "out_dir": str(self.out_dir),
            "elapsed": round(self.elapsed, 3),
            "counts": self.counts(),
            "not_converged": self.n_not_converged,
            "failed_gate": self.n_failed_gate,
            "summary": {k: str(v) for k, v in self.summary.items()},
            "jobs": [r.to_dict() for r in self.results],
        }


def _not_converged(r: JobResult) -> bool:
    return r.ok and r.metrics.get("converged") is False


def _failed_gate(r: JobResult) -> bool:
    return r.ok and r.metrics.get("gate_passed") is False


def _gate_text(r: JobResult) -> str:
    """The summary's gate column: empty without a [gate], ``pass``, or ``failed gate (n panels)``."""
    if "gate_passed" not in r.metrics:
        return ""
    return (
        "pass"
        if r.metrics["gate_passed"]
        else f"failed gate ({r.metrics.get('gate_failing_panels', '?')} panels)"
    )


# --------------------------------------------------------------------------- expansion
def _safe(text: str) -> str:
    out = "".join(c if c.isalnum() or c in "._-" else "_" for c in str(text))
    return out.strip("._") or "job"


def _config_files(items: Iterable) -> list:
    """Config files (folders expanded) and config objects, each once (a file given twice, or as a
    file and through its folder, and equal dicts are one config)."""
    files: list = []
    seen: set = set()

    def add(item, key) -> None:
        if key not in seen:
            seen.add(key)
            files.append(item)

    for item in items:
        if isinstance(item, (dict, PipelineConfig)):
            data = item.data if isinstance(item, PipelineConfig) else item
            src = item.source if isinstance(item, PipelineConfig) else None
            add(
                item,
                ("file", str(src.resolve()))
                if src
                else (
                    "data",
                    json.dumps(data, sort_keys=True, default=str),
                    str(getattr(item, "base_dir", "")),
                ),
            )
            continue
        p = Path(item)
        if p.is_dir():
            found = sorted(p.glob("*.toml"))
            if not found:
                raise ConfigError("folder holds no *.toml config", path=p)
            for f in found:
                add(f, ("file", str(f.resolve())))
        elif p.exists():
            add(p, ("file", str(p.resolve())))
        else:
            raise ConfigError("no such config file or folder", path=p)
    if not files:
        raise ConfigError("no configs given")
    return files


def _source_of(item) -> Path | None:
    if isinstance(item, PipelineConfig):
        return item.source
    return None if isinstance(item, dict) else Path(item)


def _id_bases(items: list) -> list[str]:
    """Each config's job name: its file's path relative to the folder all config files share, without
    ``.toml``, folders joined by ``__`` (``a/foo.toml`` -> ``a__foo``; a folder's configs: their
    stems); a config without a file: its ``name`` (else ``run``)."""
    sources = [_source_of(i) for i in items]
    resolved = [s.resolve() for s in sources if s is not None]
    root = Path(os.path.commonpath([str(p.parent) for p in resolved])) if resolved else None
    out = []
    for item, src in zip(items, sources):
        if src is None:
            out.append(
                _safe(item.get("name") or "run") if isinstance(item, dict) else _safe(item.name)
            )
            continue
        rel = src.resolve().relative_to(root)
        out.append("__".join(_safe(part) for part in rel.with_suffix("").parts))
    return out


def _identity(job: "Job", item) -> str:
    """What tells a job apart from every other (its config file, or its config data, and its sweep
    values): hashed into its id when two job names are equal."""
    src = _source_of(item)
    who = (
        str(src.resolve())
        if src is not None
        else json.dumps(job.config.data, sort_keys=True, default=str)
    )
    return who + "\0" + json.dumps(job.params, sort_keys=True, default=str)


def _unique_ids(jobs: list["Job"], identities: list[str]) -> None:
    """Make job ids unique (also on case-insensitive file systems) and stable: ids that clash get
    ``-`` and 8 hex digits of a hash of their config file and sweep values (whatever the order of the
    configs, and never onto another job's id)."""
    groups: dict[str, list[int]] = {}
    for i, job in enumerate(jobs):
        groups.setdefault(job.id.casefold(), []).append(i)
    taken = {k for k, v in groups.items() if len(v) == 1}
    for members in groups.values():
        if len(members) == 1:
            continue
        for i in members:
            digest = hashlib.sha256(identities[i].encode()).hexdigest()
            new, n = f"{jobs[i].id}-{digest[:8]}", 1
            while (
                new.casefold() in taken
            ):  # (equal identities cannot occur: configs are deduplicated)
                n += 1
                new = f"{jobs[i].id}-{digest[:8]}-{n}"
            taken.add(new.casefold())
            jobs[i].id = new


def _weights_tag(weights) -> str:
    """A sweep job's name part for a weights table, from its values (``closeness0.5_planarity2``), so
    that editing the sweep's list leaves the other jobs' names, folders and results alone."""
    if not isinstance(weights, dict) or not weights:
        return "w-default" if isinstance(weights, dict) else _safe(str(weights))
    return "_".join(
        f"{k}{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else f"{k}{v}"
        for k, v in sorted(weights.items())
    )


def expand(configs: Sequence | str | os.PathLike) -> list[Job]:
    """Configs (files, folders of ``*.toml``, dicts) -> validated jobs, sweeps expanded.

    Raises
    ------
    ConfigError
        If any config (or any sweep combination) is invalid; nothing has run yet.
    """
    if isinstance(configs, (str, os.PathLike, dict, PipelineConfig)):
        configs = [configs]
    given = configs
    try:  # any iterable of them (a list, Path.glob(...))
        configs = list(configs)
    except TypeError:
        configs = [configs]
    if not all(isinstance(c, (str, os.PathLike, dict, PipelineConfig)) for c in configs):
        raise ConfigError(
            "configs must be config files, folders of them, dicts or PipelineConfigs "
            f"(or a list of them), got {type(given).__name__} {brief(given)}"
        )
    jobs: list[Job] = []
    identities: list[str] = []
    items = _config_files(configs)
    for item, name in zip(items, _id_bases(items)):
        cfg, unreadable = _load_config(item, allow_sweep=True)
        sweep = cfg.data.get("sweep", {})
        keys = [k for k in SWEEP_KEYS if k in sweep]
        if not keys:
            jobs.append(Job(name, _load_config(cfg.with_overrides({}), unreadable)[0], {}))
            identities.append(_identity(jobs[-1], item))
            continue
        base_weights = cfg.section("optimize").get("weights", {})
        for combo in itertools.product(*(list(enumerate(sweep[k])) for k in keys)):
            params, overrides, tags = {}, {}, []
            for key, (i, value) in zip(keys, combo):
                params[key] = value
                if key == "weights":
                    overrides[SWEEP_KEYS[key]] = {**base_weights, **value}
                    tags.append(_weights_tag(value))
                else:
                    overrides[SWEEP_KEYS[key]] = value
                    tags.append(f"{'it' if key == 'iterations' else ''}{value}")
            job_cfg = cfg.with_overrides(overrides)
            try:
                job_cfg = _load_config(job_cfg, unreadable)[0]
            except ConfigError as exc:
                raise ConfigError(
                    f"sweep combination {params}: {exc.reason}", path=cfg.source
                ) from None
            jobs.append(Job(_safe("__".join([name, *tags])), job_cfg, params))
            identities.append(_identity(jobs[-1], item))
    _unique_ids(jobs, identities)
    for job in jobs:
        job.input_hash = job.config.input_hash()
    return jobs


def _load_config(config, unreadable: bool = False, **options) -> tuple[PipelineConfig, bool]:
    """``(load_config(config), False)``; when only its base mesh is unreadable, the config
    validated without reading it and True: the job then fails when it runs, with the
    reader's message, and the other jobs go on."""
    if not unreadable:
        try:
            return load_config(config, **options), False
        except InputError:
            pass
    return load_config(config, read_inputs=False, **options), True


# --------------------------------------------------------------------------- one job
def _link_error(job_dir: Path) -> str | None:
    """Why a batch does not write into ``job_dir``: a symbolic link there (planted or not) would
    have it write wherever the link points."""
    if job_dir.is_symlink():
        return (
            f"{job_dir} is a symbolic link (to {os.readlink(job_dir)}): a batch does not write through "
            "links; remove it"
        )
    return None


def _execute(
    job_id: str, config: PipelineConfig, job_dir: str, params: dict, input_hash: str
) -> dict:
    """Run one job (in any process / on any worker); never raises, returns a JobResult dict."""
    t0 = time.perf_counter()
    out = Path(job_dir)
    result = JobResult(job_id, "failed", params=params, input_hash=input_hash)
    try:
        result.error = _link_error(out)
        if result.error is not None:
            return result.to_dict()
        out.mkdir(parents=True, exist_ok=True)
        (out / JOB_FILE).unlink(missing_ok=True)
        r = pipeline.run(config, out)  # looked up per call: tests replace it
        render(r.mesh, out / THUMBNAIL, size=THUMBNAIL_SIZE, title=job_id[-40:])
        result.status = "ok"
        result.metrics = dict(r.metrics)
        if (
            r.optimization is not None
        ):  # planar to the tolerance (and fold-free), as the optimizer says
            result.metrics["converged"] = bool(r.optimization.converged)
            result.warnings = [str(w) for w in r.optimization.warnings]
        if r.report.get("gate_warning"):
            result.warnings.append(str(r.report["gate_warning"]))
        if (
            r.gate is not None
        ):  # [gate]: the job ran; the summary marks it when the result fails the gate
            result.metrics["gate_passed"] = bool(r.gate["passed"])
            result.metrics["gate_failing_panels"] = int(r.gate["n_failing_panels"])
        result.outputs = {**{k: p.name for k, p in r.outputs.items()}, "thumbnail": THUMBNAIL}
        if r.manifest is not None:
            result.outputs["manifest"] = r.manifest.name
        # job.json, written last, records every output's sha256: a reuse checks the files are these
        result.files = {name: file_sha256(out / name) for name in result.outputs.values()}
    except PolypatError as exc:
        result.error = str(exc)
    except Exception as exc:  # a crashing job must not take the batch down
        result.error = f"{type(exc).__name__}: {exc}"
    result.elapsed = round(time.perf_counter() - t0, 4)
    d = result.to_dict()
    try:
        atomic_write_text(out / JOB_FILE, json.dumps(d, indent=2) + "\n")
    except OSError as exc:
        d["status"], d["error"] = "failed", f"cannot write {JOB_FILE}: {exc}"
    return d


def _previous(job: Job, job_dir: Path) -> JobResult | None:
    """The recorded result of an identical finished run, if its outputs are still those it wrote:
    ``job.json`` says ok with the same input hash, every output has the sha256 it recorded, and the
    run's manifest says its output set is complete."""
    if _link_error(job_dir) is not None:
        return None
    try:
        d = json.loads((job_dir / JOB_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(d, dict) or d.get("status") != "ok" or d.get("input_hash") != job.input_hash:
        return None
    outputs, files = d.get("outputs", {}), d.get("files")
    if not isinstance(files, dict) or set(files) != set(outputs.values()):
        return None  # a job.json of a version that recorded no checksums: run again
    try:
        if any(file_sha256(job_dir / name) != sha for name, sha in files.items()):
            return None
    except OSError:
        return None
    if "manifest" in outputs and not check_manifest(job_dir / outputs["manifest"]).complete:
        return None
    r = JobResult.from_dict(d)
    r.status = "skipped"
    return r


# --------------------------------------------------------------------------- progress
class _ProgressBar:
    """``[#####.....] 3/6 50% 0:04 elapsed, ETA 0:04  last: job (ok)`` on stderr."""

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total = max(total, 1)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.done = 0
        self.ran = 0

    @staticmethod
    def _clock(s: float) -> str:
        s = int(round(s))
        return (
            f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
            if s >= 3600
            else f"{s // 60}:{s % 60:02d}"
        )

    def update(self, result: JobResult) -> None:
        self.done += 1
        if result.status != "skipped":
            self.ran += 1
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        left = self.total - self.done
        eta = self._clock(el / self.ran * left) if self.ran else "?"
        n = 24
        fill = int(n * self.done / self.total)
        line = (
            f"[{'#' * fill}{'.' * (n - fill)}] {self.done}/{self.total} "
            f"{100 * self.done // self.total:3d}% {self._clock(el)} elapsed, ETA {eta}  "
            f"{result.id} ({result.status})"
        )
        if self.tty:
            self.stream.write("\r" + line[:160].ljust(100) + ("\n" if left == 0 else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


# --------------------------------------------------------------------------- executors
def _parse_scheduler(scheduler: str, jobs: int) -> tuple[str, int | str]:
    """``"local:N"`` -> ("local", N); ``"tcp://host:port"`` -> ("address", it). Checked before work."""
    if scheduler == "local" or scheduler.startswith("local:"):
        n = scheduler.partition(":")[2]
        if n and not (n.isdigit() and int(n) > 0):
            raise ConfigError(f"scheduler {scheduler!r}: expected local:N with N a positive number")
        return "local", int(n) if n else max(jobs, 1) if jobs > 1 else (os.cpu_count() or 1)
    if "://" not in scheduler:
        raise ConfigError(
            f"scheduler {scheduler!r}: expected tcp://HOST:PORT (a running Dask scheduler) "
            f"or local:N (start a local cluster of N workers)"
        )
    return "address", scheduler


def _scheduler_client(scheduler: str, jobs: int):
    kind, value = _parse_scheduler(scheduler, jobs)
    try:
        from dask.distributed import Client, LocalCluster  # lazy: dask is an optional extra
    except ImportError:
        raise ConfigError(
            message(
                "{} needs Dask: pip install 'polypat[distributed]'",
                Option("scheduler=", "--scheduler"),
            )
        ) from None
    if kind == "local":
        cluster = LocalCluster(
            n_workers=value,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
        )
        return Client(cluster), cluster
    try:
        return Client(value, timeout="10s"), None
    except (OSError, TimeoutError) as exc:
        raise PolypatError(f"cannot connect to the Dask scheduler {value}: {exc}") from None


_SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@contextmanager
def _environment(values: dict):
    """Set environment variables the user has not set, for the duration of the block."""
    added = [k for k in values if k not in os.environ]
    os.environ.update({k: values[k] for k in added})
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def _run_pending(pending: list[tuple[Job, Path]], jobs: int, scheduler, on_done: Callable) -> None:
    args = [(j.id, j.config, str(d), j.params, j.input_hash) for j, d in pending]
    if scheduler is not None:
        client, cluster = (
            (scheduler, None)
            if not isinstance(scheduler, str)
            else _scheduler_client(scheduler, jobs)
        )
        try:
            from dask.distributed import as_completed  # lazy: dask is an optional extra

            futures = {
                client.submit(_execute, *a, key=f"polypat-{a[0]}-{a[4][:12]}", pure=False): a
                for a in args
            }
            for fut in as_completed(futures):
                a = futures[fut]
                try:
                    on_done(fut.result())
                except Exception as exc:  # worker died, lost connection, ...
                    on_done(
                        JobResult(
                            a[0], "failed", a[3], error=f"worker failed: {exc}", input_hash=a[4]
                        ).to_dict()
                    )
        finally:
            if isinstance(scheduler, str):
                client.close()
                if cluster is not None:
                    cluster.close()
        return
    if jobs <= 1 or len(args) <= 1:
        for a in args:
            on_done(_execute(*a))
        return
    _run_processes(args, jobs, on_done)


#: how often a job whose worker process died is started again (a kill, the OOM killer)
RETRIES = 1


def _run_processes(args: list[tuple], jobs: int, on_done: Callable) -> None:
    """Run each job in its own worker process, ``jobs`` at a time.

    A worker that dies (killed, out of memory) costs only its own job: the job is started once more
    in a new process (:data:`RETRIES`), then marked failed with how the process ended; the other
    jobs run on. Workers end with the batch: on Ctrl-C / SIGTERM they are stopped, and when the
    batch's process dies (kill -9) they notice within a second and exit (see :func:`_worker`)."""
    method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    ctx = mp.get_context(method)
    # one BLAS thread per worker process (N workers x N BLAS threads oversubscribes the cores);
    # the fork server reads the environment when it starts, and imports polypat warm once
    with _environment(_SINGLE_THREADED):
        if method == "forkserver":
            ctx.set_forkserver_preload(["polypat._worker_warmup"])
            forkserver.ensure_running()
        queue = deque((a, 1) for a in args)
        running: dict = {}  # result connection -> (process, job args, attempt)
        try:
            while queue or running:
                while queue and len(running) < jobs:
                    a, attempt = queue.popleft()
                    recv, send = ctx.Pipe(duplex=False)
                    # (not daemonic: a job may start processes of its own, as in a process pool)
                    proc = ctx.Process(
                        target=_worker, args=(send, a, os.getpid()), name=f"polypat-job-{a[0]}"
                    )
                    proc.start()
                    send.close()
                    running[recv] = (proc, a, attempt)
                for conn in wait(list(running)):  # a result, or EOF: the worker ended without one
                    proc, a, attempt = running.pop(conn)
                    try:
                        d = conn.recv()
                    except (EOFError, OSError):
                        d = None
                    conn.close()
                    proc.join()
                    if d is not None:
                        d["attempts"] = attempt
                        on_done(d)
                    elif attempt <= RETRIES:
                        log.warning(
                            "job %s: its worker process %s; running it again", a[0], _death(proc)
                        )
                        queue.appendleft((a, attempt + 1))
                    else:
                        on_done(
                            JobResult(
                                a[0],
                                "failed",
                                a[3],
                                input_hash=a[4],
                                attempts=attempt,
                                error=f"its worker process {_death(proc)} ({attempt} times)",
                            ).to_dict()
                        )
        except BaseException:
            for (
                proc,
                _,
                _,
            ) in running.values():  # abandoned jobs wrote no job.json: they count as not run
                proc.terminate()
            for proc, _, _ in running.values():
                proc.join(timeout=5)
            raise


def _death(proc) -> str:
    """How a worker process ended, in words: ``was killed (SIGKILL)`` / ``exited with status 1``."""
    code = proc.exitcode
    if code is not None and code < 0:
        try:
            return f"was killed ({signal.Signals(-code).name})"
        except ValueError:
            return f"was killed (signal {-code})"
    return f"exited with status {code} without a result"


def _end_with(parent: int) -> None:
    """End this worker process when the batch's process ``parent`` dies: on Linux the kernel's
    parent-death signal (for the fork server, the worker's parent, which itself ends with the
    batch), everywhere a thread checking once a second that ``parent`` and this process's parent
    still run."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    ppid = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != ppid or not process_alive(parent):
                os._exit(137)

    threading.Thread(target=watch, name="polypat-parent-watch", daemon=True).start()

    if not process_alive(parent):
        os._exit(137)  # (the batch died before the signal was set)


def _worker(conn, a: tuple, parent: int) -> None:
    """A worker process: run one job, send its result."""
    _end_with(parent)
    _ignore_sigint()
    # the main process cancels what is queued and stops its workers (an interrupted worker holding a
    # lock could hang the batch)
    d = _execute(*a)
    conn.send(d)
    conn.close()


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def batch(
    configs,
    out_dir=None,
    *,
    jobs: int = 1,
    scheduler=None,
    resume: bool = True,
    progress: bool = True,
) -> BatchResult:
    """Run many pipelines (and sweeps), resumably, and write a summary.

    Parameters
    ----------
    configs : path, dict, or a sequence of them
        Config files, folders (every ``*.toml`` inside), or config dicts.
    out_dir : path, optional
        Output folder. Default: ``<config folder>/<name>-batch`` for one config,
        else ``./polypat-batch``.
    jobs : int
        Worker processes (1: run in this process).
    scheduler : str or dask.distributed.Client, optional
        Run on Dask instead: ``"tcp://HOST:PORT"`` (an existing scheduler),
        ``"local:N"`` (start a local cluster with N worker processes; plain ``"local"``:
        ``jobs`` workers if ``jobs > 1``, else one per core) or a ``Client``.
    resume : bool
        Skip jobs whose identical earlier run finished (see module docs).
    progress : bool
        Progress bar with ETA on stderr.

    Returns
    -------
    BatchResult
        ``results`` in job order; failed jobs carry their error message.

    Raises
    ------
    ConfigError
        Before any job runs, if any config is invalid.
    """
    t0 = time.perf_counter()
    jobs = _args.integer(jobs, "jobs", ConfigError, minimum=1)
    if isinstance(scheduler, str):
        _parse_scheduler(scheduler, jobs)
    all_jobs = expand(configs)
    if out_dir is None:
        items = configs if isinstance(configs, (list, tuple)) else [configs]
        first = all_jobs[0].config
        out_dir = (
            (first.base_dir / f"{first.name}-batch") if len(items) == 1 else Path("polypat-batch")
        )
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PolypatError(
            f"cannot create the output folder: {exc.strerror or exc}", path=out
        ) from None

    with FolderLock(out, "another polypat batch") as lock:
        if lock.stale_owner is not None:
            log.warning(
                "%s: the batch of process %d ended without finishing (killed?); its jobs that did not "
                "finish run again",
                out,
                lock.stale_owner,
            )
        sweep_temporaries(out)  # left by killed batches (summaries) and their jobs
        for job in all_jobs:
            if (out / job.id).is_dir() and not (out / job.id).is_symlink():
                sweep_temporaries(out / job.id)
        return _batch(all_jobs, out, jobs, scheduler, resume, progress, t0)


def _batch(
    all_jobs: list[Job], out: Path, jobs: int, scheduler, resume: bool, progress: bool, t0: float
) -> BatchResult:
    results: dict[str, JobResult] = {}
    bar = _ProgressBar(len(all_jobs), enabled=progress)
    pending = []
    for job in all_jobs:
        link = _link_error(out / job.id)
        prev = _previous(job, out / job.id) if resume and link is None else None
        if link is not None:  # never written through; the other jobs run
            results[job.id] = JobResult(
                job.id, "failed", job.params, error=link, input_hash=job.input_hash
            )
            bar.update(results[job.id])
        elif prev is not None:
            results[job.id] = prev
            bar.update(prev)
        else:
            pending.append((job, out / job.id))

    def on_done(d: dict) -> None:
        r = JobResult.from_dict(d)
        results[r.id] = r
        bar.update(r)

    try:
        _run_pending(pending, int(jobs), scheduler, on_done)
    finally:  # interrupted too: summarize what finished (the rest shows as "not run")
        ordered = [
            results.get(j.id) or JobResult(j.id, "not run", j.params, input_hash=j.input_hash)
            for j in all_jobs
        ]
        res = BatchResult(ordered, out, elapsed=time.perf_counter() - t0)
        res.summary = _write_summary(res, all_jobs)
    return res


# --------------------------------------------------------------------------- summary
def _param_text(value) -> str:
    return json.dumps(value, sort_keys=True) if isinstance(value, (dict, list)) else str(value)


def _write_summary(res: BatchResult, jobs: list[Job]) -> dict[str, Path]:
    out = res.out_dir
    # the "pattern" column already holds a swept pattern: no second "param:pattern" column
    param_keys = [
        k for k in SWEEP_KEYS if k != "pattern" and any(k in r.params for r in res.results)
    ]
    by_id = {j.id: j for j in jobs}
    rows = []
    for r in res.results:
        cfg = by_id[r.id].config
        row = {
            "job": r.id,
            "status": r.status,
            "config": str(cfg.source or ""),
            "pattern": r.params.get("pattern", cfg.section("pattern").get("name", "")),
            **{f"param:{k}": _param_text(r.params[k]) for k in param_keys if k in r.params},
            "converged": r.metrics.get("converged", ""),
            **(
                {"gate": _gate_text(r)}
                if any("gate_passed" in x.metrics for x in res.results)
                else {}
            ),
            **{m: r.metrics.get(m, "") for m in SUMMARY_METRICS},
            "elapsed_s": r.elapsed,
            "error": r.error or "",
            "thumbnail": f"{r.id}/{r.outputs['thumbnail']}" if "thumbnail" in r.outputs else "",
            "picture": f"{r.id}/{r.outputs.get('png', r.outputs.get('thumbnail', ''))}",
            "viewer": f"{r.id}/{r.outputs['view']}" if "view" in r.outputs else "",
        }
        rows.append(row)
    columns = list(dict.fromkeys(k for row in rows for k in row))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: row.get(k, "") for k in columns})
    paths = {"csv": out / "summary.csv", "json": out / "summary.json", "html": out / "index.html"}
    atomic_write_text(paths["csv"], buf.getvalue())
    atomic_write_text(
        paths["json"],
        json.dumps(
            res.to_dict() | {"summary": {k: p.name for k, p in paths.items()}},
            indent=2,
            default=str,
        )
        + "\n",
    )
    atomic_write_text(paths["html"], _html(rows, columns, res))
    return paths


def _html(rows: list[dict], columns: list[str], res: BatchResult) -> str:
    esc = html.escape
    shown = [c for c in columns if c not in ("thumbnail", "picture", "config", "viewer")]
    head = "".join(f"<th>{esc(c.removeprefix('param:'))}</th>" for c in ["picture", *shown])
    body = []
    for row in rows:
        # the thumbnail opens the job's 3D viewer where it has one, else the full-size picture
        target = row.get("viewer") or row["picture"]
        thumb = (
            f'<a href="{esc(target)}"><img src="{esc(row["thumbnail"])}" '
            f'alt="{esc(row["job"])}" width="{THUMBNAIL_SIZE[0]}" height="{THUMBNAIL_SIZE[1]}"></a>'
            if row["thumbnail"]
            else ""
        )
        if row.get("viewer"):
            thumb += f'<br><a class="viewer" href="{esc(row["viewer"])}">open in 3D</a>'

        cells = []
        for c in shown:
            v = row.get(c, "")
            text = f"{v:.3g}" if isinstance(v, float) else str(v)
            cells.append(f'<td class="{esc(c.replace(":", "-"))}">{esc(text)}</td>')
        cls = row["status"] + (
            " failed-gate" if str(row.get("gate", "")).startswith("failed") else ""
        )
        body.append(f'<tr class="{esc(cls)}"><td>{thumb}</td>{"".join(cells)}</tr>')
    counts = res.counts_line()
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>polypat batch</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; }}
table {{ border-collapse: collapse; }}
td, th {{ border: 1px solid #ccc; padding: 4px 8px; text-align: left; vertical-align: middle; }}
tr.failed td, tr.failed-gate td.gate {{ background: #fde8e8; }}
tr.skipped td {{ color: #555; }}
</style></head>
<body><h1>polypat batch</h1>
<p>{len(rows)} jobs: {esc(counts)}. Planarity: max vertex distance to the face's PCA plane / mean edge length
(paper tolerance 1e-2); closeness: distance to the reference / mean edge length.
Also as <a href="summary.csv">CSV</a> and <a href="summary.json">JSON</a>.</p>
<table><thead><tr>{head}</tr></thead><tbody>
{chr(10).join(body)}
</tbody></table></body></html>
"""
