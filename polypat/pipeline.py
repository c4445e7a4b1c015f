"""Config-driven runs: a TOML file describes one whole polypat pipeline.

A config names its inputs (reference surface, base mesh or pattern), the
pattern and its options, strips and symmetries, energy weights and solver
options, and which outputs to write (USD, OBJ, PNG, JSON report); see
:data:`EXAMPLE_CONFIG` and ``schemas/config.schema.json`` for every key.

:func:`run` validates *everything* first -- the TOML syntax, the structure
against ``schemas/config.schema.json`` (unknown keys and wrong types are
errors naming the key path and the allowed keys or values), that the input
files exist, and that every pattern, symmetry, strip generator, energy term
(weights and ``optimize.options.terms``, with each term's options) and solver
name is known to the plugin registry -- and only then starts working.
Configs are data only: nothing in them is ever executed.

The run's provenance (the config, polypat and dependency versions, loaded
plugins, input file hashes, metrics, optimizer summary, timings) is written to
the output USD (mesh metadata ``run``, stored in the ``polypat:metadata``
attribute) and to the JSON report.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import importlib
import importlib.metadata as md
import inspect
import json
import logging
import os
import platform
import sys
import time
import tomllib
import uuid
from contextlib import nullcontext
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

import polypat

from . import symmetry
from ._version import __version__
from .errors import ConfigError, InputError, PatternError, PolypatError, naming
from .io import assume_units, format_for, load, load_reference, save
from .io.atomic import OutputSet, atomic_write_text, prepare_folder
from .io.guard import check_outputs
from .jsonutil import to_jsonable
from .lattice import kind_of
from .mesh import PolyMesh
from .metrics import compute
from .optimization import DEFAULT_TERMS, progress_line
from .patterns import resolve
from .registry import get_registry
from .render import render
from .viewer import MAX_FACES, view

__all__ = [
    "PipelineConfig",
    "RunResult",
    "load_config",
    "run",
    "config_schema",
    "provenance",
    "DEPENDENCIES",
    "EXAMPLE_CONFIG",
]

#: a complete small config (paths relative to the config file)
EXAMPLE_CONFIG = """\
[input]
reference = "surface.obj"   # reference surface (triangle mesh)
base = "hex_base.usda"      # base mesh; or: pattern = "finished_pattern.usda"

[pattern]
name = "3.4.6.4"

[optimize]
iterations = 30
weights = { planarity = 1.0, closeness = 0.1 }

[output]
usd = true
png = true
render = { color = "planarity", view = "iso", size = [800, 600] }
"""

#: distributions whose versions go into every report
DEPENDENCIES = (
    "numpy",
    "scipy",
    "usd-core",
    "trimesh",
    "pluggy",
    "embreex",
    "libigl",
    "pillow",
    "jsonschema",
)

#: [output] file kinds -> default file name suffix
OUTPUT_KINDS = {
    "usd": ".usda",
    "obj": ".obj",
    "png": ".png",
    "view": ".view.html",
    "report": ".report.json",
}
_DEFAULT_OUTPUTS = {"usd": True, "obj": False, "png": True, "view": True, "report": True}
#: the output set's manifest: ``<output name>.manifest.json`` in the output folder
MANIFEST_SUFFIX = ".manifest.json"

log = logging.getLogger(__name__)

Progress = Callable[[str], None]


# --------------------------------------------------------------------------- schema
def config_schema() -> dict:
    """The JSON Schema of pipeline configs (``schemas/config.schema.json``)."""
    return json.loads(files("polypat.schemas").joinpath("config.schema.json").read_text("utf-8"))


def _key_path(parts) -> str:
    return ".".join(str(p) for p in parts) or "(top level)"


_TYPE_NAMES = {
    "string": "a string",
    "integer": "an integer",
    "number": "a number",
    "boolean": "true or false",
    "object": "a table",
    "array": "a list",
}


_TOML_TYPES = (
    (bool, "boolean"),
    (int, "integer"),
    (float, "number"),
    (str, "string"),
    (dict, "table"),
    (list, "list"),
)


def _toml_type(value) -> str:
    return next((name for t, name in _TOML_TYPES if isinstance(value, t)), type(value).__name__)


def _schema_message(err) -> str:
    """One readable line for a jsonschema error, naming the key path and what is allowed."""
    path = list(err.absolute_path)
    where = _key_path(path)
    v, sch, inst = err.validator, err.schema, err.instance
    if v == "additionalProperties" and isinstance(inst, dict):
        allowed = sorted(sch.get("properties", {}))
        unknown = sorted(k for k in inst if k not in sch.get("properties", {}))
        keys = ", ".join(_key_path(path + [k]) for k in unknown)
        section = f"[{where}]" if path else "the top level"
        return (
            f"unknown key {keys}; allowed keys in {section}: {', '.join(allowed)}"
            if allowed
            else f"unknown key {keys}"
        )
    if v == "type":
        types = sch["type"] if isinstance(sch["type"], list) else [sch["type"]]
        want = " or ".join(_TYPE_NAMES.get(t, t) for t in types)
        return f"{where}: expected {want}, got {_toml_type(inst)} {json.dumps(inst, default=str)}"
    if v == "enum":
        return (
            f"{where}: {inst!r} is not allowed; allowed values: {', '.join(map(str, sch['enum']))}"
        )
    if v == "required":
        missing = [k for k in sch["required"] if k not in inst]
        return f"missing key {', '.join(_key_path(path + [k]) for k in missing)}"
    if v in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        return f"{where}: {inst!r} must be {'>=' if 'min' in v.lower() else '<='} {err.validator_value}"
    if v in ("minItems", "maxItems"):
        return f"{where}: needs {'at least' if v == 'minItems' else 'at most'} {err.validator_value} entries"
    if v == "pattern":
        return f"{where}: {inst!r} may only contain letters, digits, '.', '_' and '-'"
    if v == "minLength":
        return f"{where}: must not be empty"
    if v == "minProperties":
        return f"[{where}] must not be empty"
    return f"{where}: {err.message}"


@dataclass
class PipelineConfig:
    """A parsed and validated config.

    Attributes
    ----------
    data : dict
        The config as parsed (TOML tables as dicts), after validation.
    base_dir : pathlib.Path
        Folder relative paths are resolved against (the config file's folder).
    source : pathlib.Path or None
        The config file, if it came from one.
    """

    data: dict
    base_dir: Path
    source: Path | None = None

    @property
    def name(self) -> str:
        """Run name: ``name`` key, else the config file's stem, else ``"run"``."""
        return self.data.get("name") or (self.source.stem if self.source else "run")

    def section(self, key: str) -> dict:
        return self.data.get(key) or {}

    def input_path(self, key: str) -> Path | None:
        """The input file ``input.KEY`` (relative to the config's folder); None when not given or
        when ``input.reference`` names a built-in surface (:meth:`reference_input`)."""
        value = self.section("input").get(key)
        if value is None or (key == "reference" and self.reference_surface() is not None):
            return None
        return self.base_dir / value

    def reference_surface(self) -> str | None:
        """``input.reference`` when it names a built-in surface (``"roof"``) and no such file is next
        to the config, else None."""
        from .io import surface_named

        value = self.section("input").get("reference")
        if not isinstance(value, str) or (self.base_dir / value).exists():
            return None
        return value if surface_named(value) is not None else None

    def reference_input(self):
        """What :func:`polypat.load_reference` reads for ``input.reference``: a surface name or the path."""
        return self.reference_surface() or self.input_path("reference")

    def where(self) -> str:
        return str(self.source) if self.source else "config"

    def with_overrides(self, overrides: Mapping[str, Any]) -> "PipelineConfig":
        """A copy with dotted-key values replaced (``{"pattern.name": "ambo"}``); drops [sweep]."""
        data = copy.deepcopy(self.data)
        data.pop("sweep", None)
        for dotted, value in overrides.items():
            *parents, last = dotted.split(".")
            node = data
            for p in parents:
                node = node.setdefault(p, {})
            node[last] = copy.deepcopy(value)
        return PipelineConfig(data, self.base_dir, self.source)

    def input_hash(self) -> str:
        """sha256 over the config data, every input file's bytes, the polypat version and the
        distribution and version of every loaded plugin: what decides whether a finished batch
        job can be reused (a job run with plugin 1.0 is run again after an upgrade to 2.0)."""
        h = hashlib.sha256()
        h.update(json.dumps(self.data, sort_keys=True, default=str).encode())
        h.update(__version__.encode())
        plugins = sorted({(p.distribution, p.version) for p in _registry().plugins})
        h.update(json.dumps(plugins).encode())
        for key in ("reference", "base", "pattern"):
            p = self.input_path(key)
            if p is not None:
                h.update(key.encode())
                h.update(_file_sha256(p).encode())
        return h.hexdigest()


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def load_config(
    config, *, base_dir=None, allow_sweep: bool = False, read_inputs: bool = True
) -> PipelineConfig:
    """Parse and fully validate a config, without doing any work.

    Parameters
    ----------
    config : str, os.PathLike, dict or PipelineConfig
        A TOML file, or the config as a dict (then relative paths resolve
        against ``base_dir``, default the current folder).
    allow_sweep : bool
        Accept a ``[sweep]`` section (:func:`polypat.batch` expands it).
    read_inputs : bool
        Read the base mesh to check the pattern against its kind (default). Without,
        the pattern is not checked (unless ``pattern.options.base_kind`` gives the kind).

    Raises
    ------
    ConfigError
        Unreadable TOML, a schema violation (message names the key path and the
        allowed keys or values), a missing input file, or a name the registry
        does not know (message lists the known names).
    InputError
        The base mesh cannot be read (a :class:`ConfigError` too).
    """
    if isinstance(config, PipelineConfig):
        cfg = config
    elif isinstance(config, Mapping):
        cfg = PipelineConfig(copy.deepcopy(dict(config)), Path(base_dir or ".").resolve())
    elif isinstance(config, (str, os.PathLike)):
        path = Path(config)
        if not path.exists():
            raise ConfigError("no such config file", path=path)
        if path.is_dir():
            raise ConfigError("is a folder, expected a .toml config file", path=path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"not valid TOML: {exc}", path=path) from None
        except RecursionError:
            raise ConfigError(
                "not a usable config: arrays or inline tables nested too deeply", path=path
            ) from None
        except ValueError as exc:  # e.g. an integer of more than 4300 digits
            raise ConfigError(
                f"not valid TOML: {' '.join(str(exc).split())[:120]}", path=path
            ) from None
        except UnicodeDecodeError:
            raise ConfigError("not a text file (expected TOML)", path=path) from None
        cfg = PipelineConfig(
            data, path.resolve().parent if base_dir is None else Path(base_dir), path
        )
    else:
        hint = " (polypat.batch runs several)" if isinstance(config, (list, tuple)) else ""
        raise ConfigError(
            f"config must be a TOML file path, a dict or a PipelineConfig, got "
            f"{type(config).__name__}{hint}"
        )
    _validate(cfg, allow_sweep=allow_sweep, read_inputs=read_inputs)
    return cfg


#: how deeply a config's tables and arrays may nest (the schema's deepest is 4)
MAX_CONFIG_DEPTH = 16


def _check_values(data, where) -> None:
    """A :class:`ConfigError` for nesting deeper than :data:`MAX_CONFIG_DEPTH` (it would overflow
    the validator's recursion) or a NUL character in a key or string (no file name or pattern
    has one; it breaks the operating system's path calls)."""
    todo = [(data, (), 0)]
    while todo:
        value, path, depth = todo.pop()
        if depth > MAX_CONFIG_DEPTH:
            raise ConfigError(
                f"{_key_path(path[:3])}...: nested more than {MAX_CONFIG_DEPTH} levels deep",
                path=where,
            )
        if isinstance(value, dict):
            for k, v in value.items():
                if "\x00" in str(k):
                    raise ConfigError(
                        f"{_key_path(path + (k,))!r}: a key holds a NUL character", path=where
                    )
                todo.append((v, path + (k,), depth + 1))
        elif isinstance(value, list):
            todo.extend((v, path + (i,), depth + 1) for i, v in enumerate(value))
        elif isinstance(value, str) and "\x00" in value:
            raise ConfigError(f"{_key_path(path)}: {value!r} holds a NUL character", path=where)


def _validate(cfg: PipelineConfig, *, allow_sweep: bool, read_inputs: bool = True) -> None:
    import jsonschema  # lazy: jsonschema: start-up cost

    where = cfg.source
    _check_values(cfg.data, where)
    validator = jsonschema.Draft202012Validator(config_schema())
    errors = sorted(
        validator.iter_errors(cfg.data),
        key=lambda e: (list(map(str, e.absolute_path)), e.validator),
    )
    if errors:
        raise ConfigError("; ".join(_schema_message(e) for e in errors), path=where)
    data = cfg.data
    if "sweep" in data and not allow_sweep:
        raise ConfigError(
            "[sweep] expands to several runs: use 'polypat batch' (polypat.batch) for it",
            path=where,
        )
    inp = data["input"]
    if ("base" in inp) == ("pattern" in inp):
        raise ConfigError(
            "[input] needs exactly one of input.base (a base mesh to make a pattern from) "
            "or input.pattern (a finished pattern)",
            path=where,
        )
    for key in ("reference", "base", "pattern"):
        p = cfg.input_path(key)
        if p is not None and not p.is_file():
            raise ConfigError(
                f"input.{key}: file not found: {inp[key]} (relative to "
                f"{'the config file' if cfg.source else cfg.base_dir})",
                path=where,
            )
        if p is not None:
            _check_format(p, "read", f"input.{key}", where)
    out_sec = data.get("output", {})
    for kind in OUTPUT_KINDS:
        if isinstance(out_sec.get(kind), str):
            _check_output_name(kind, out_sec[kind], where)
    for key, stem in (("name", data.get("name")), ("output.name", out_sec.get("name"))):
        # the run name becomes the output files' stem: it must not lead out of the output folder
        if isinstance(stem, str) and (
            Path(stem).name != stem or stem in (".", "..") or not stem.strip()
        ):
            raise ConfigError(
                f"{key}: {stem!r} must be a plain name (it becomes the output files' name), "
                "not a path; use output.dir for the folder",
                path=where,
            )
    if "base" in inp and "pattern" not in data:
        raise ConfigError(
            "input.base needs a [pattern] section with pattern.name "
            "(or give input.pattern for a finished pattern)",
            path=where,
        )
    if "pattern" in inp and "pattern" in data:
        raise ConfigError(
            "input.pattern is already a pattern; remove the [pattern] section "
            "or give input.base instead",
            path=where,
        )
    sweep = data.get("sweep", {})
    if "pattern" in sweep and "base" not in inp:
        raise ConfigError(
            "sweep.pattern needs input.base (patterns are generated from a base mesh)", path=where
        )
    reg = _registry()
    for name in sweep.get("pattern", [data.get("pattern", {}).get("name")]):
        if name is not None:
            _check_pattern(
                name, "sweep.pattern" if "pattern" in sweep else "pattern.name", cfg, read_inputs
            )
    sym = data.get("symmetry", {})
    for name in sweep.get("symmetry", [sym.get("kind")]):
        if name is not None:
            _check_name(
                reg,
                "symmetry",
                name,
                "sweep.symmetry" if "symmetry" in sweep else "symmetry.kind",
                where,
                extra=("none",),
            )
    if "strips" in sym:
        method = sym["strips"].split(":")[0]  # a generator name, or a spec like "seed:12:x"
        if not method.isdigit():
            _check_name(reg, "strips", method, "symmetry.strips", where, extra=("none",))
    if sym.get("options"):
        _check_options(
            symmetry.configure,
            sym["options"],
            "symmetry.options",
            where,
            reserved={"mesh", "kind", "strips"},
        )
    opt = data.get("optimize", {})
    weight_sets = [(f"sweep.weights[{i}]", w) for i, w in enumerate(sweep.get("weights", []))]
    if "weights" in opt:
        weight_sets.append(("optimize.weights", opt["weights"]))
    for key, weights in weight_sets:
        for wname in weights:
            _check_name(reg, "energy", wname, f"{key}.{wname}", where, what="energy term")
    if "solver" in opt:
        _check_name(reg, "solver", opt["solver"], "optimize.solver", where)
    if opt and opt.get("enabled", True) and "reference" not in inp:
        raise ConfigError(
            "[optimize] needs input.reference (the surface to stay close to); "
            "set optimize.enabled = false to skip the optimizer",
            path=where,
        )
    if "reference" in inp and opt.get("enabled", True):
        _check_options(
            _api("optimize", "the optimizer"),
            opt.get("options", {}),
            "optimize.options",
            where,
            reserved=_OPTIMIZE_RESERVED,
        )
        if "terms" in opt.get("options", {}):
            _check_terms(reg, opt["options"]["terms"], "optimize.options.terms", where)
        if "term_options" in opt.get("options", {}):
            if not isinstance(opt["options"]["term_options"], Mapping):
                raise ConfigError(
                    "optimize.options.term_options: expected a table {name = {options}}", path=where
                )
            _check_terms(
                reg, opt["options"]["term_options"], "optimize.options.term_options", where
            )
    if "base" in inp:
        _api("generate", "pattern generation")
    if "gate" in data:
        from .quality_gate import gate_from_config

        try:
            gate_from_config(data["gate"])
        except ConfigError as exc:
            raise ConfigError(str(exc), path=where) from None
    render = data.get("output", {}).get("render", {})
    if render.get("color") == "closeness" and "reference" not in inp:
        raise ConfigError("output.render.color = 'closeness' needs input.reference", path=where)


def _check_format(path: Path, mode: str, key: str, where) -> None:
    """The file ending must be one a registered format can ``mode`` (read / write)."""
    try:
        format_for(path, mode=mode)
    except PolypatError as exc:
        raise ConfigError(f"{key}: {exc.reason}", path=where) from None


#: [output] kind -> the endings its file name may have (usd/obj: any format of that family)
_OUTPUT_ENDINGS = {
    "usd": (".usda", ".usdc", ".usd"),
    "obj": (".obj",),
    "png": (".png",),
    "view": (".html",),
    "report": (".json",),
}


def _check_output_name(kind: str, name: str, where) -> None:
    if Path(name).name != name:
        raise ConfigError(
            f"output.{kind}: {name!r} must be a file name, not a path "
            "(use output.dir for the folder)",
            path=where,
        )
    if not name.lower().endswith(_OUTPUT_ENDINGS[kind]):
        raise ConfigError(
            f"output.{kind}: {name!r} must end with {' or '.join(_OUTPUT_ENDINGS[kind])}",
            path=where,
        )


def _registry():
    return get_registry()


def _check_name(
    reg, kind: str, name: str, key: str, where, *, extra=(), what: str | None = None
) -> None:
    if name in extra or reg.find(kind, name) is not None:
        return
    known = list(extra) + reg.names(kind)
    raise ConfigError(
        f"{key}: unknown {what or kind} {name!r}; allowed values: "
        f"{', '.join(known) if known else '(none installed)'}",
        path=where,
    )


@functools.lru_cache(maxsize=64)
def _base_kind(path: str, mtime_ns: int, size: int, mesh_name: str | None) -> str | None:
    """tri / quad / hex of a base mesh file (cached per file version)."""
    return kind_of(load(path, mesh_name, validate=False, option="input.mesh"))


def _check_pattern(name: str, key: str, cfg: PipelineConfig, read_inputs: bool = True) -> None:
    """The pattern must be one the base mesh can give (reads the base file unless not
    ``read_inputs``, runs nothing). An unreadable base raises :class:`InputError`."""
    path = cfg.input_path("base")
    st = path.stat()
    kind = cfg.section("pattern").get("options", {}).get("base_kind")
    if not (kind or read_inputs):
        return  # nothing to check the pattern against: the run reads the base and fails
    try:
        detected = (
            _base_kind(str(path), st.st_mtime_ns, st.st_size, cfg.section("input").get("mesh"))
            if read_inputs
            else None
        )
        if kind and detected and kind != detected:
            raise ConfigError(
                f"pattern.options.base_kind = {kind!r} contradicts the base mesh {path}, which is a "
                f"{detected} mesh; remove base_kind (it is for bases whose kind is not detected)",
                path=cfg.source,
            )
        kind = kind or detected
        resolve(name, kind)
    except ConfigError:
        raise
    except PolypatError as exc:
        if not isinstance(exc, PatternError):
            raise InputError(f"input.base: {exc}", path=cfg.source) from None
        raise ConfigError(f"{key}: {exc.reason}", path=cfg.source) from None


def _api(name: str, what: str):
    """``polypat.<name>``, or a ConfigError if this installation lacks it."""
    try:
        obj = getattr(polypat, name)
        if inspect.ismodule(obj):  # the subpackage polypat.<name> shadows the lazy function
            obj = getattr(obj, name)
        return obj
    except (AttributeError, ImportError):
        raise ConfigError(
            f"{what} is not available in this installation (polypat.{name} missing)"
        ) from None


def _check_options(fn, options: Mapping, key: str, where, *, reserved=()) -> None:
    """Every key of ``options`` must be a keyword-only parameter of ``fn`` (minus ``reserved``)."""
    params = inspect.signature(fn).parameters
    allowed = sorted(
        n
        for n, p in params.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY and n not in reserved
    )
    for k in options:
        if k not in allowed:
            raise ConfigError(
                f"{key}.{k}: unknown option; allowed keys: {', '.join(allowed) or '(none)'}",
                path=where,
            )


def _check_terms(reg, terms, key: str, where) -> None:
    """``optimize(terms=...)`` from a config: a table ``{name = {options}}`` or an array of names and
    ``[name, {options}]``; every name must be a registered energy term and every option a keyword
    its factory takes (unless the factory takes ``**options``)."""
    specs = [(key, None, None)]  # (key, name, options)
    if isinstance(terms, Mapping):
        specs = [(f"{key}.{name}", name, opts) for name, opts in terms.items()]
    elif isinstance(terms, list):
        specs = []
        for i, t in enumerate(terms):
            name, opts = (
                (t, {})
                if isinstance(t, str)
                else t
                if isinstance(t, list) and len(t) == 2
                else (None, None)
            )
            specs.append((f"{key}[{i}]", name, opts))
    for k, name, opts in specs:
        if not isinstance(name, str) or not isinstance(opts, Mapping):
            raise ConfigError(
                f"{k}: expected a term name or [name, {{options}}] (or a table "
                "{name = {options}})",
                path=where,
            )
        _check_name(reg, "energy", name, k, where, what="energy term")
        try:
            params = list(inspect.signature(reg.get("energy", name).factory).parameters.values())[
                1:
            ]
        except (TypeError, ValueError):  # no signature to check against
            continue
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
            continue
        allowed = sorted(p.name for p in params if p.kind is not inspect.Parameter.VAR_POSITIONAL)
        for o in opts:
            if o not in allowed:
                raise ConfigError(
                    f"{k}.{o}: unknown option of energy term {name!r}; allowed keys: "
                    f"{', '.join(allowed) or '(none)'}",
                    path=where,
                )


#: optimize() parameters a config may not set through [optimize.options] (set elsewhere, or code)
_OPTIMIZE_RESERVED = {
    "mesh",
    "reference",
    "weights",
    "iterations",
    "solver",
    "callback",
    "verbose",
    "max_deviation",
    "band",
}


# --------------------------------------------------------------------------- provenance
def provenance() -> dict:
    """polypat, Python and dependency versions and the loaded plugins (JSON-friendly)."""
    versions = {}
    for dist in DEPENDENCIES:
        try:
            versions[dist] = md.version(dist)
        except md.PackageNotFoundError:
            versions[dist] = None
    reg = _registry()
    return {
        "polypat": __version__,
        "python": platform.python_version(),
        "platform": platform.platform(terse=True),
        "dependencies": versions,
        "plugins": [p.to_dict() for p in reg.plugins],
        "broken_plugins": [b.to_dict() for b in reg.broken],
        "blocked_plugins": [b.to_dict() for b in reg.blocked],
    }


# --------------------------------------------------------------------------- result
@dataclass
class RunResult:
    """What :func:`run` produced.

    Attributes
    ----------
    name : str
    mesh : PolyMesh
        The final pattern (optimized if the optimizer ran).
    metrics : dict
        :func:`polypat.metrics.compute` summary of the final mesh.
    outputs : dict of str to pathlib.Path
        Written files by kind (``usd``, ``obj``, ``png``, ``report``).
    report : dict
        The JSON report (also written to ``outputs['report']`` if enabled).
    optimization : object or None
        The optimizer's result (``OptimizeResult``), if it ran.
    elapsed : float
        Wall-clock seconds.
    manifest : pathlib.Path or None
        The output set's manifest (``NAME.manifest.json``: the files, their sha256, the run id;
        see :class:`polypat.io.atomic.OutputSet`).
    gate : dict or None
        The ``[gate]`` check of the result (:meth:`polypat.quality_gate.GateReport.to_dict`: ``passed``,
        the failing panels by ID), when the config has that section.
    """

    name: str
    mesh: PolyMesh
    metrics: dict
    outputs: dict[str, Path] = field(default_factory=dict)
    report: dict = field(default_factory=dict)
    optimization: Any = None
    elapsed: float = 0.0
    manifest: Path | None = None
    gate: dict | None = None

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "metrics": self.metrics,
            "outputs": {k: str(v) for k, v in self.outputs.items()},
            "elapsed": self.elapsed,
            "report": self.report,
            "manifest": str(self.manifest) if self.manifest else None,
            "gate": self.gate,
        }


def _json_safe(obj):
    return to_jsonable(obj, finite=True)


# --------------------------------------------------------------------------- run
def _out_dir(cfg: PipelineConfig, out_dir) -> Path:
    """The output folder: ``out_dir`` when given (the CLI's ``-o``: anywhere), else ``output.dir``
    or ``<name>-out``, which must stay inside the config's folder (see :func:`check_output_dir`)."""
    if out_dir is not None:
        return Path(out_dir)
    if "dir" in cfg.section("output"):
        return check_output_dir(cfg)
    return cfg.base_dir / f"{cfg.name}-out"


def check_output_dir(cfg: PipelineConfig) -> Path:
    """``output.dir`` of ``cfg`` as a path; a :class:`ConfigError` when it leads out of the config's
    folder (an absolute path, ``..`` above it, or a link to elsewhere). Every output path a config
    names stays inside its folder (``output.name``, ``usd``, ``report``... are plain file names);
    writing elsewhere takes an explicit output folder (``polypat run -o DIR``, ``run(cfg, out_dir)``)."""
    value = str(cfg.section("output")["dir"])
    path = cfg.base_dir / value
    base = cfg.base_dir.resolve()
    if Path(value).is_absolute() or not path.resolve().is_relative_to(base):
        raise ConfigError(
            f"output.dir: {value!r} leads out of the config's folder ({base}); output paths in a "
            "config stay inside it: give a folder below it, or pass the output folder explicitly "
            "(polypat run -o DIR)",
            path=cfg.source,
        )
    return path


def _output_paths(cfg: PipelineConfig, out: Path) -> dict[str, Path]:
    sec = cfg.section("output")
    stem = sec.get("name") or cfg.name
    paths = {}
    for kind, suffix in OUTPUT_KINDS.items():
        value = sec.get(kind, _DEFAULT_OUTPUTS[kind])
        if value is False:
            continue
        paths[kind] = out / (value if isinstance(value, str) else stem + suffix)
    return paths


def run(config, out_dir=None, *, progress: Progress | None = None, observer=None) -> RunResult:
    """Run one pipeline from a TOML config (or a dict / :class:`PipelineConfig`).

    Parameters
    ----------
    config : str, os.PathLike, dict or PipelineConfig
    out_dir : str or os.PathLike, optional
        Output folder (created). Default: ``[output].dir``, else
        ``<config folder>/<name>-out``.
    progress : callable, optional
        Called with a short message at the start of every stage.
    observer : object, optional
        Follows the optimization: ``start(mesh, reference)`` before it, ``callback(info)`` after
        every iteration, ``finish(result)`` and ``close()`` after it (e.g.
        :class:`polypat.viewer.live.Watch`, the live viewer of ``polypat run --watch``).

    Returns
    -------
    RunResult

    Raises
    ------
    ConfigError
        Before any work, for anything wrong in the config (see :func:`load_config`).
    PolypatError
        From the stages (unreadable input, pattern or optimizer errors).
    """
    t0 = time.perf_counter()
    cfg = load_config(config)
    say = progress or (lambda msg: None)
    out = _out_dir(cfg, out_dir)
    paths = _output_paths(cfg, out)

    manifest = out / f"{cfg.section('output').get('name') or cfg.name}{MANIFEST_SUFFIX}"
    check_outputs(
        [(f"output.{kind}", path) for kind, path in paths.items()] + [("the manifest", manifest)],
        [(f"input.{key}", cfg.input_path(key)) for key in ("base", "pattern", "reference")]
        + [("the config", cfg.source)],
    )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PolypatError(
            f"cannot create the output folder: {exc.strerror or exc}", path=out
        ) from None
    for note in prepare_folder(out):  # an earlier run's interrupted output set, stale temporaries
        log.info("%s", note)
    timings: dict[str, float] = {}

    def stage(name):
        timings[name] = time.perf_counter()
        say(name)

    def done(name):
        timings[name] = round(time.perf_counter() - timings[name], 4)

    inp = cfg.section("input")
    stage("load inputs")
    reference = (
        load_reference(
            cfg.reference_input(),
            inp.get("reference_mesh"),
            option="input.reference_mesh",
            up_axis=inp.get("up_axis"),
        )
        if "reference" in inp
        else None
    )
    start_path = cfg.input_path("base" if "base" in inp else "pattern")
    start = assume_units(
        load(start_path, inp.get("mesh"), option="input.mesh", up_axis=inp.get("up_axis")),
        inp.get("units"),
        start_path,
    )
    done("load inputs")

    mesh = start
    if "base" in inp:
        stage("generate pattern")
        with (
            naming(cfg.source, section="pattern"),
            naming(cfg.input_path("base"), "the base mesh"),
            _naming_reference(cfg),
        ):
            mesh = _generate(start, cfg, reference)
        done("generate pattern")

    sym = cfg.section("symmetry")
    extra_terms, symmetry_summary = [], None
    if sym.get("kind", "none") != "none" or sym.get("strips", "none") != "none":
        stage("configure symmetry")
        with naming(cfg.source, section="symmetry"):
            mesh, extra_terms, symmetry_summary = _configure_symmetry(mesh, cfg, reference)
        done("configure symmetry")

    optimization = None
    opt = cfg.section("optimize")
    if reference is not None and opt.get("enabled", True):
        stage("optimize")
        # errors about the reference name it; the others (a term option, a solver option, a
        # tolerance...) name the config and its section
        with naming(cfg.source, section="optimize"), _naming_reference(cfg):
            optimization = _optimize(mesh, reference, cfg, extra_terms, progress, observer)
        mesh = optimization.mesh
        done("optimize")

    stage("metrics")

    metrics = _json_safe(compute(mesh, reference=reference).summary)
    done("metrics")
    gate_report = None
    if "gate" in cfg.data and cfg.section("gate").get("enabled", True):
        stage("quality gate")
        from .quality_gate import check, gate_from_config

        gate_report = _json_safe(
            check(mesh, reference, gate_from_config(cfg.section("gate"))).to_dict()
        )
        done("quality gate")
    converged_but = (
        None  # a converged run that the default gate rejects says so (optimize does the same)
    )
    if optimization is not None and optimization.converged and gate_report is None:
        from .quality_gate import DEFAULT_GATE, check

        default = check(mesh, reference, DEFAULT_GATE)
        if not default.passed:
            converged_but = (
                "converged in mean edges, but the default quality gate rejects the result: "
                + default.message(3)
            )

    report = {
        "name": cfg.name,
        "run_id": uuid.uuid4().hex,
        "config": _json_safe(cfg.data),
        "config_file": str(cfg.source) if cfg.source else None,
        "input_hash": cfg.input_hash(),
        "inputs": {
            k: {"path": str(inp[k]), "sha256": _file_sha256(cfg.input_path(k))}
            for k in ("reference", "base", "pattern")
            if k in inp and cfg.input_path(k) is not None
        },
        "mesh": {
            "n_vertices": mesh.n_vertices,
            "n_faces": mesh.n_faces,
            "degrees": mesh.degree_histogram(),
            "pattern": mesh.metadata.get("pattern"),
        },
        "metrics": metrics,
        "symmetry": symmetry_summary,
        "optimization": _optimization_summary(optimization),
        "gate": gate_report,
        "gate_warning": converged_but,
        "provenance": provenance(),
        "outputs": {k: p.name for k, p in paths.items()},
    }
    mesh = mesh.copy(
        name=mesh.name or _prim_name(cfg.name),
        metadata={
            **mesh.metadata,
            "run": _json_safe({k: v for k, v in report.items() if k != "outputs"}),
        },
    )
    # the outputs are one set: all written to temporaries, then renamed under the manifest
    with OutputSet(manifest, run_id=report["run_id"]) as outputs:
        if "usd" in paths:
            stage("write USD")
            save(outputs.path(paths["usd"], "usd"), mesh)
            done("write USD")
        if "obj" in paths:
            stage("write OBJ")
            save(outputs.path(paths["obj"], "obj"), mesh)
            done("write OBJ")
        if "png" in paths:
            stage("render")
            _render(mesh, outputs.path(paths["png"], "png"), cfg, reference)
            done("render")
        if "view" in paths:
            stage("write viewer")
            if _view_fits(mesh, report):
                _view(mesh, outputs.path(paths["view"], "view"), cfg, reference)
            else:
                del paths["view"]
            done("write viewer")
        elapsed = time.perf_counter() - t0
        report["timings"] = timings
        report["elapsed"] = round(elapsed, 4)
        if "report" in paths:
            outputs.path(paths["report"], "report").write_text(
                json.dumps(_json_safe(report), indent=2) + "\n", encoding="utf-8"
            )
        outputs.commit(name=cfg.name, input_hash=report["input_hash"])
    return RunResult(
        cfg.name, mesh, metrics, paths, report, optimization, elapsed, manifest, gate_report
    )


def _prim_name(name: str) -> str:
    s = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return s if s and not s[0].isdigit() else f"m_{s}"


def _naming_reference(cfg: PipelineConfig):
    """Errors about the reference surface (other units, far away) name the config's reference."""
    inp = cfg.section("input")
    return (
        naming(cfg.reference_input(), "reference surface") if "reference" in inp else nullcontext()
    )


def _generate(base: PolyMesh, cfg: PipelineConfig, reference) -> PolyMesh:
    pat = cfg.section("pattern")
    kwargs = dict(pat.get("options", {}))
    for key in ("boundary", "hand"):
        if key in pat:
            kwargs[key] = pat[key]
    return _api("generate", "pattern generation")(base, pat["name"], reference=reference, **kwargs)


def _configure_symmetry(mesh: PolyMesh, cfg: PipelineConfig, reference):
    """Strip decomposition + symmetry configuration -> (mesh carrying it, extra energy terms, summary)."""
    sym = cfg.section("symmetry")
    strips = None
    if sym.get("strips", "none") != "none":
        strips = importlib.import_module("polypat.strips").decompose(
            mesh, sym["strips"], reference=reference
        )
    kind = sym.get("kind", "none")
    if kind == "none":
        return mesh, [], {"strips": sym.get("strips")}

    config = symmetry.configure(mesh, kind, strips=strips, **sym.get("options", {}))
    if not config.n_pairs:
        raise ConfigError(
            f"symmetry.kind = {kind!r}: {symmetry.no_pairs_reason(kind)}; nothing for it to keep "
            "('polypat symmetry suggest PATTERN' lists the kinds that apply)",
            path=cfg.source,
        )
    return config.attach(mesh), config.energy_terms(), _json_safe(config.summary())


def _optimize(
    mesh: PolyMesh, reference, cfg: PipelineConfig, extra_terms=(), progress=None, observer=None
):
    opt = cfg.section("optimize")
    kwargs = dict(opt.get("options", {}))
    if (
        progress is not None or observer is not None
    ):  # per-iteration life signs (quiet: progress is None)

        def callback(entry):
            if progress is not None:
                progress(f"optimize {progress_line(entry)}")
            if observer is not None:
                observer.callback(entry)

        kwargs["callback"] = callback
    for key in ("iterations", "weights", "solver", "max_deviation", "band"):
        if key in opt:
            kwargs[key] = opt[key]
    if extra_terms:
        terms = kwargs.get("terms") or list(DEFAULT_TERMS)
        if isinstance(terms, dict):  # {name: options}: keep the options
            terms = list(terms.items())
        kwargs["terms"] = [t if isinstance(t, (tuple, list)) else (t, {}) for t in terms] + list(
            extra_terms
        )
    if observer is None:
        return _api("optimize", "the optimizer")(mesh, reference, **kwargs)
    observer.start(mesh, reference)
    try:
        result = _api("optimize", "the optimizer")(mesh, reference, **kwargs)
        observer.finish(result)
        return result
    finally:
        observer.close()


def _optimization_summary(result) -> dict | None:
    if result is None:
        return None
    if hasattr(result, "to_dict"):
        d = dict(result.to_dict())
    else:
        d = {k: getattr(result, k, None) for k in ("converged", "message", "iterations")}
    d.pop("mesh", None)
    return _json_safe(d)


def _render(mesh: PolyMesh, path: Path, cfg: PipelineConfig, reference) -> None:
    r = cfg.section("output").get("render", {})
    color = r.get("color", "planarity")
    render(
        mesh,
        path,
        color=color,
        view=r.get("view", "iso"),
        size=tuple(r.get("size", (800, 600))),
        reference=reference if color == "closeness" else None,
        title=cfg.name,
        up=r.get("up", "z"),
    )


def _view_fits(mesh: PolyMesh, report: dict) -> bool:
    """Whether the job gets a viewer page; False (and a note in the report) for a mesh over its
    face limit."""
    if mesh.n_faces > MAX_FACES:
        report.setdefault("warnings", []).append(
            f"no viewer page: {mesh.n_faces:,} faces is more than its limit of {MAX_FACES:,}"
        )
        report["outputs"].pop("view", None)
        return False
    return True


def _view(mesh: PolyMesh, path: Path, cfg: PipelineConfig, reference) -> None:
    """Write the job's viewer page to ``path``."""
    view(mesh, path, reference=reference, title=cfg.name)


def main_progress(prefix: str = "polypat") -> Progress:
    """A progress callback printing ``polypat: <stage> ...`` lines to stderr."""

    def say(msg: str) -> None:
        print(f"{prefix}: {msg} ...", file=sys.stderr, flush=True)

    return say
