"""Reading and writing meshes.

:func:`load` and :func:`save` dispatch on the file ending to a
:class:`~polypat.descriptors.FormatDescriptor` from the registry. The core
ships USD (native), polygon OBJ, OFF and PLY, plus STL and glTF/GLB through
trimesh (triangles, for reference surfaces). Third-party formats register through the
``polypat_register_formats`` hook.
"""

from __future__ import annotations

import math
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import surfaces
from .._spelling import Option, message
from ..errors import FormatError, MeshError, PolypatError
from ..mesh import PolyMesh
from ..registry import get_registry
from ..validation import ValidationReport, drop_degenerate, weld
from ._common import from_y_up, log, to_y_up, turned
from .atomic import atomic_path, sweep_temporaries
from .frame import UNITS, match_units

__all__ = [
    "load",
    "load_reference",
    "as_reference",
    "assume_units",
    "assume_up_axis",
    "match_units",
    "load_all",
    "save",
    "select",
    "choose",
    "format_for",
    "check_keeps",
    "atomic_path",
]


@contextmanager
def _naming_file(path, role: str):
    """Give polypat errors raised inside the block the file's name; report bad options as user errors."""
    try:
        yield
    except PolypatError as exc:
        if exc.path is None:
            raise type(exc)(exc.reason, path=path) from exc
        raise
    except TypeError as exc:
        if "unexpected keyword argument" not in str(exc):
            raise
        raise FormatError(f"{role}: {exc}", path=path) from None


def format_for(path, *, mode: str = "read", format: str | None = None):
    """The format descriptor for ``path`` (``mode`` is 'read' or 'write').

    ``format`` names a format explicitly (``"ply"``, ``"usd"``, ...); otherwise
    the longest matching file ending decides, and on a tie polypat's own
    formats win over third-party ones (which add endings, not replace them).
    """
    reg = get_registry()
    usable = (
        (lambda d: d.reader is not None) if mode == "read" else (lambda d: d.writer is not None)
    )
    if format is not None:
        d = reg.find("format", format)
        if d is None or not usable(d):
            known = ", ".join(x.name for x in reg.all("format") if usable(x))
            raise FormatError(f"no format {format!r} that can {mode}; known: {known}", path=path)
        return d
    name = Path(path).name.lower()
    candidates = [
        (len(ext), reg.owner("format", d.name) != "polypat.core", d.name, d)
        for d in reg.all("format")
        if usable(d)
        for ext in d.extensions
        if name.endswith(ext)
    ]
    if candidates:
        return min(candidates, key=lambda t: (-t[0], t[1], t[2]))[3]
    exts = sorted({e for d in reg.all("format") if usable(d) for e in d.extensions})
    raise FormatError(f"cannot {mode} this file type; supported: {', '.join(exts)}", path=path)


def check_keeps(
    path, what: str, *, metadata: bool = False, attributes: bool = False, for_: str = ""
):
    """Refuse to write ``what`` to ``path`` in a format that would drop it.

    Parameters
    ----------
    path : str or os.PathLike
        The output file; its ending picks the format.
    what : str
        What the output is for, for the message (e.g. ``"a symmetry configuration (vertex pairs
        and centres)"``).
    metadata, attributes : bool
        What the format must keep (:class:`~polypat.descriptors.FormatDescriptor`'s ``metadata``:
        USD; ``attributes``: per-face / per-vertex numbers, PLY and USD).
    for_ : str
        What the kept data is used by, appended to the message (``" for 'polypat optimize OUT
        --symmetry file'"``).

    Returns
    -------
    FormatDescriptor
        The output's format, when it keeps ``what``.

    Raises
    ------
    FormatError
        One line naming the file, its format and the formats that keep ``what``.
    """
    fmt = format_for(path, mode="write")
    if (not metadata or fmt.metadata) and (not attributes or fmt.attributes):
        return fmt
    keep = [
        d
        for d in get_registry().all("format")
        if d.writer is not None
        and (not metadata or d.metadata)
        and (not attributes or d.attributes)
    ]
    names = (
        " or ".join(f"{d.name.upper()} ({', '.join(d.extensions)})" for d in keep)
        or "none installed"
    )
    raise FormatError(
        f"{fmt.name.upper()} cannot hold {what}; write {names} to keep it{for_}", path=path
    )


def _as_path(path) -> Path:
    """``path`` as a :class:`~pathlib.Path` (a str or os.PathLike), else one FormatError."""
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)):
        raise FormatError(
            f"a file path (str or os.PathLike) is needed, got {type(path).__name__} {path!r}"
        )
    return Path(path)


def load_all(path, *, format: str | None = None, **options) -> list[PolyMesh]:
    """Read every mesh in ``path``.

    ``format`` forces a format by name (default: from the file ending); other
    keyword options go to the format's reader (``units=`` for USD, ``split=``
    for OBJ, ...).

    Raises
    ------
    FormatError
        Missing file, unknown ending, or unreadable content; a ``path`` that is no path.
    """
    p = _as_path(path)
    if not p.exists():
        raise FormatError("no such file", path=path)
    if p.is_dir():
        raise FormatError("is a directory, expected a mesh file", path=path)
    if not p.is_file():  # reading a FIFO blocks until someone writes to it
        raise FormatError("not a regular file (a FIFO, device or socket): not read", path=path)
    if p.stat().st_size == 0:
        raise FormatError("empty file", path=path)
    fmt = format_for(p, mode="read", format=format)
    try:
        with _naming_file(path, f"{fmt.name} reader"):
            meshes = fmt.reader(p, **options)
    except (OSError, ValueError, UnicodeDecodeError, IndexError, KeyError) as exc:
        raise FormatError(f"cannot read as {fmt.name}: {exc}", path=path) from exc
    if not meshes:
        raise FormatError("file holds no mesh", path=path)
    for mesh in meshes:
        _check_coordinates(mesh, path)
    return meshes


#: the largest coordinate magnitude polypat reads or writes: no model is this large (1e30 m is a
#: hundred thousand times the observable universe), products of coordinates stay far from
#: float64's overflow, and USD's float32 ``points`` (max 3.4e38) hold them
MAX_COORDINATE = 1e30


def _check_coordinates(mesh: PolyMesh, path, *, finite: bool = False) -> None:
    """A :class:`FormatError` for coordinates beyond :data:`MAX_COORDINATE` (and, with ``finite``,
    NaN or infinite ones; on read those are the validation's ``non-finite`` finding)."""
    V = mesh.vertices
    if not V.size:
        return
    bad = np.isfinite(V) & (np.abs(V) > MAX_COORDINATE)
    if finite:
        bad |= ~np.isfinite(V)
    if bad.any():
        i = int(np.argmax(bad.any(axis=1)))
        value = float(V[i][bad[i]][0])
        where = f" of mesh {mesh.name!r}" if mesh.name else ""
        raise FormatError(
            f"vertex {i}{where} has the coordinate {value:g}: "
            + (
                f"beyond +-{MAX_COORDINATE:g}, more than any model needs (its squares and products "
                "overflow); the numbers are corrupt, or in the wrong units"
                if math.isfinite(value)
                else "not a number; nothing was written"
            ),
            path=path,
        )


def select(meshes: Sequence[PolyMesh], name: str | None, path=None) -> list[PolyMesh]:
    """The meshes called ``name`` (mesh name or USD prim path); all of them if ``name`` is None.

    Raises
    ------
    FormatError
        No mesh has that name (the message lists the names there are).
    """
    if name is None:
        return list(meshes)
    chosen = [m for m in meshes if name in (m.name, m.metadata.get("prim_path"))]
    if not chosen:
        raise FormatError(
            f"no mesh named {name!r}; the file holds: {_mesh_names(meshes)}", path=path
        )
    return chosen


def _mesh_names(meshes: Sequence[PolyMesh]) -> str:
    """The meshes' USD prim paths (their names in other formats), comma-separated."""
    return ", ".join(str(m.metadata.get("prim_path") or m.name) for m in meshes)


def choose(
    meshes: Sequence[PolyMesh], name: str | None, path=None, *, option: str = "name="
) -> PolyMesh:
    """The one mesh of a file: the only one, or the one called ``name``.

    Parameters
    ----------
    meshes : sequence of PolyMesh
        What :func:`load_all` read.
    name : str, optional
        Mesh name or USD prim path; needed when there are several meshes.
    path : str or os.PathLike, optional
        The file, for the error message.
    option : str
        How the caller chooses a mesh (``"--name"``, ``"input.mesh"``), named in the error.

    Raises
    ------
    FormatError
        Several meshes and no ``name``, or a ``name`` that fits none or several of them
        (one line naming the file, listing the prim paths and ``option``).
    """
    chosen = select(meshes, name, path)
    if len(chosen) == 1:
        return chosen[0]
    what = f"{len(chosen)} meshes" if name is None else f"{len(chosen)} meshes named {name!r}"
    raise FormatError(
        f"holds {what} ({_mesh_names(chosen)}); choose one with {option} (prim path or name)",
        path=path,
    )


def load(
    path,
    name: str | None = None,
    *,
    validate: bool = True,
    repair: bool = False,
    option: str = "name=",
    up_axis: str | None = None,
    **options,
) -> PolyMesh:
    """Read one mesh.

    Parameters
    ----------
    path : str or os.PathLike
    name : str, optional
        Which mesh of a multi-mesh file (USD prim path or name, OBJ object
        name); needed when the file holds more than one mesh.
    validate : bool
        Raise :class:`~polypat.errors.MeshError` naming the file and the first
        problems if the mesh is invalid.
    repair : bool
        Fix what is safe to fix (repeated corners, collapsed and duplicate faces, unused
        vertices, orientation) before validating; what was dropped is logged.
    option : str
        How the caller chooses a mesh (e.g. ``"--name"``), named in the error
        for a file with several meshes.
    up_axis : {"z", "y"}, optional
        The up axis of a file that carries none (OBJ, PLY, OFF, STL); ``"y"`` turns it to
        polypat's Z-up and outputs are written back Y-up (:func:`assume_up_axis`).

    Returns
    -------
    PolyMesh

    Raises
    ------
    FormatError
        The file holds several meshes and ``name`` does not pick one (see :func:`choose`).
    """
    mesh = assume_up_axis(
        choose(load_all(path, **options), name, path, option=option), up_axis, path
    )
    if repair:
        mesh = _drop_degenerate(_weld(mesh, path), path)
        try:
            mesh = mesh.repaired()
        except PolypatError as exc:
            raise type(exc)(exc.reason, path=path) from exc
    if validate:
        report = mesh.validate()
        if not report.ok:
            hint = ""
            try:  # say so where the safe repair would fix it
                if mesh.repaired().validate().ok:
                    hint = message(
                        "; a safe repair fixes it: {}",
                        Option(
                            f"polypat.load({str(path)!r}, repair=True)",
                            f"polypat convert {path} FIXED --repair",
                        ),
                    )
            except PolypatError:
                pass
            raise MeshError("invalid mesh: " + report.summary() + hint, path=path)
    return mesh


#: findings a reference surface may have: a scan's pinched vertex, sliver or stray vertex does not
#: disturb closest-point queries; its orientation is made consistent on load
_REFERENCE_TOLERATED = {
    "non-manifold-vertex",
    "inconsistent-orientation",
    "zero-area-face",
    "unused-vertex",
}


def load_reference(
    path, name: str | None = None, *, option: str = "name=", up_axis: str | None = None, **options
) -> PolyMesh:
    """Read a reference surface: a triangle (or polygon) mesh to fit patterns to.

    Raises :class:`~polypat.errors.MeshError` naming the file for what breaks surface
    queries (no faces, NaN coordinates, bad indices, faces with < 3 corners or a repeated
    vertex, edges shared by more than two faces). Pinched vertices, slivers and unused
    vertices are accepted; repeated corners, collapsed and duplicate faces are dropped (with a
    warning) and an inconsistent orientation is repaired (faces re-oriented to agree with their
    neighbours), as the normals of the reference must agree. ``name`` and ``option`` choose the
    mesh of a multi-mesh file, and ``up_axis`` turns a Y-up file, as in :func:`load`.

    ``path`` may also name a built-in surface (``"roof"``, see ``polypat surface --list``) where no
    such file exists: its default parameters meshed at the default resolution (as
    ``polypat surface NAME`` writes it), in metres.
    """
    surface = surface_named(path)
    if surface is not None:  # "roof": the built-in surface, meshed as 'polypat surface roof' does
        if (
            name is not None or options
        ):  # (Z-up already: up_axis, which turns files that carry none, is moot)
            raise FormatError(
                f"{path!r} is a built-in surface (one mesh, in metres): "
                f"{option if name is not None else ', '.join(options)} applies to mesh files"
            )
        return surface.mesh()
    if (
        isinstance(path, str)
        and not Path(path).exists()
        and not Path(path).suffix
        and "/" not in path
    ):
        raise FormatError(
            f"no such file, nor a built-in surface name (surfaces: "
            f"{', '.join(get_registry().names('surface'))})",
            path=path,
        )
    raw = load(path, name, validate=False, option=option, up_axis=up_axis, **options)
    if raw.metadata.get("usd_subdivision"):
        log.warning(
            "%s: the mesh is authored as a %s subdivision surface: its control cage is used as the "
            "reference (no limit surface is evaluated); export it subdivided for a closer surface",
            path,
            raw.metadata["usd_subdivision"],
        )
    mesh = _drop_degenerate(_weld(raw, path), path)
    report = mesh.validate()
    fatal = [f for f in report.errors if f.code not in _REFERENCE_TOLERATED]
    if (
        fatal and mesh.n_vertices < raw.n_vertices
    ):  # welding made it so: keep the file's own vertices
        unwelded = _drop_degenerate(raw, path)
        report_raw = unwelded.validate()
        if not [f for f in report_raw.errors if f.code not in _REFERENCE_TOLERATED]:
            log.warning(
                "%s: left its coincident vertices unwelded: welding them gives %s",
                path,
                ValidationReport(fatal).summary(),
            )
            mesh, report, fatal = unwelded, report_raw, []
    if fatal:
        raise MeshError(
            "invalid reference surface: " + ValidationReport(fatal).summary(), path=path
        )
    if "unused-vertex" in report:  # stray points would count in the reference's size and extent
        n = report["unused-vertex"].count
        mesh = mesh.repaired(remove_unused=True, orient=False, degenerate=False, weld=False)
        log.warning("%s: dropped %d vertex(es) that no face uses", path, n)
        report = mesh.validate()
    if "inconsistent-orientation" in report:
        try:
            fixed = mesh.repaired(remove_unused=False, orient=True, weld=False)
        except PolypatError as exc:
            raise MeshError(f"invalid reference surface: {exc.reason}", path=path) from exc
        n = int(np.count_nonzero(np.einsum("ij,ij->i", fixed.face_normals, mesh.face_normals) < 0))
        log.warning("%s: re-oriented %d face(s) to agree with their neighbours", path, n)
        mesh = fixed
    return mesh


def surface_named(name):
    """The registered parametric surface ``name`` (default parameters) when ``name`` is a plain
    surface name and no file of that name exists, else None (``name`` is a path)."""
    if (
        not isinstance(name, str)
        or not name
        or Path(name).suffix
        or "/" in name
        or "\\" in name
        or Path(name).exists()
    ):
        return None
    if get_registry().find("surface", name) is None:
        return None
    return surfaces.get(name)


def assume_units(mesh: PolyMesh, units, path=None) -> PolyMesh:
    """``mesh`` marked as being in ``units`` (``'mm'``, ``'cm'``, ``'m'``, ``'in'``, ``'ft'``, ``'km'`` or
    metres per unit), for a file that carries none (OBJ, PLY, OFF, STL): USD outputs made from it then
    say so (``metersPerUnit``). A file that records other units (a USD stage) is a
    :class:`~polypat.errors.MeshError` naming it: ``units=`` on :func:`load` converts those."""
    if units is None:
        return mesh
    mpu = UNITS.get(units) if isinstance(units, str) else units
    if isinstance(mpu, bool) or not isinstance(mpu, (int, float)) or not mpu > 0:
        raise MeshError(
            f"unknown units {units!r}; use one of {', '.join(UNITS)} or metres per unit"
        )
    have = mesh.metadata.get("meters_per_unit")
    if have is not None and abs(float(have) - float(mpu)) > 1e-12 * float(mpu):
        raise MeshError(
            f"the file is in units of {float(have):g} m (metersPerUnit), not {units}; the units "
            "option is for files that carry none (OBJ, PLY, OFF, STL)",
            path=path,
        )
    out = mesh.copy()
    out.metadata = {**mesh.metadata, "meters_per_unit": float(mpu)}
    return out


#: ``up_axis=`` values: the up axis of a file that carries none
UP_AXES = ("z", "y")


def assume_up_axis(mesh: PolyMesh, up_axis, path=None) -> PolyMesh:
    """``mesh`` read from a file that carries no up axis (OBJ, PLY, OFF, STL) taken as ``up_axis``.

    ``"z"`` (polypat's frame, the default for such files) returns ``mesh`` as is. ``"y"`` (Maya,
    Houdini, Blender's Y-up exports) turns it to Z-up, ``(x, y, z) -> (x, -z, y)``, normals too,
    and records ``metadata["source_up_axis"] = "Y"``: USD outputs made from it are then Y-up
    stages and OBJ, PLY, OFF, STL outputs are written back Y-up, in the scene's own coordinates.
    A file that records an up axis (a USD stage, glTF) keeps its own: asking for the same one
    returns it as is, another one is a :class:`~polypat.errors.MeshError` naming the file.
    """
    if up_axis is None:
        return mesh
    axis = str(up_axis).lower() if isinstance(up_axis, str) else None
    if axis not in UP_AXES:
        raise MeshError(f"unknown up axis {up_axis!r}; use 'z' or 'y'", path=path)
    have = mesh.metadata.get("source_up_axis")
    if have is not None:
        if str(have).lower() != axis:
            raise MeshError(
                f"the file is {str(have).upper()}-up (it records its up axis), not {axis.upper()}-up; "
                "the up-axis option is for files that carry none (OBJ, PLY, OFF, STL)",
                path=path,
            )
        return mesh
    if axis == "z":
        return mesh

    out = turned(mesh, from_y_up)
    out.metadata["source_up_axis"] = "Y"
    return out


def _weld(mesh: PolyMesh, path) -> PolyMesh:
    """:func:`polypat.validation.weld`, logging what it merged (one line naming the file)."""
    out, merged = weld(mesh)
    if merged:
        log.warning(
            "%s: welded %d vertex(es) lying exactly on another one (the faces there did not share "
            "their corners)",
            path,
            merged,
        )
    return out


def _drop_degenerate(mesh: PolyMesh, path) -> PolyMesh:
    """:func:`polypat.validation.drop_degenerate`, logging what it dropped (one line naming the file)."""
    if mesh.n_corners and (
        mesh.face_indices.min() < 0 or mesh.face_indices.max() >= mesh.n_vertices
    ):
        return mesh  # validation names the bad indices
    out, dropped = drop_degenerate(mesh)
    what = [
        f"{n} {label}"
        for n, label in (
            (dropped["duplicate_faces"], "duplicate face(s)"),
            (dropped["collapsed_faces"], "face(s) of fewer than 3 vertices"),
            (dropped["repeated_corners"], "repeated corner(s)"),
        )
        if n
    ]
    if what:
        log.warning("%s: dropped %s", path, ", ".join(what))
    return out


def as_reference(reference, mesh: PolyMesh | None = None):
    """A reference surface as the functions taking one accept it: a path is read with
    :func:`load_reference`, and a mesh is scaled into ``mesh``'s units (:func:`match_units`)."""
    if isinstance(reference, (str, os.PathLike)):
        reference = load_reference(reference)
    return reference if mesh is None else match_units(reference, mesh)


def save(
    path, meshes: PolyMesh | Sequence[PolyMesh], *, format: str | None = None, **options
) -> Path:
    """Write one mesh, or several (formats that hold several, like USD), atomically.

    Stale temporary files of ended processes in the target's folder are removed first
    (:func:`polypat.io.atomic.sweep_temporaries`).

    ``format`` forces a format by name (default: from the file ending); other
    keyword options go to the writer (``binary=`` for PLY, ``meters_per_unit=``,
    ``history=`` for USD, ``color_by=`` and ``reference=`` for the panel formats, ...). A
    ``reference=`` path (or built-in surface name) is read here with :func:`load_reference`:
    the writers take surfaces, not files.

    Returns
    -------
    pathlib.Path
        The written path.
    """
    _as_path(path)
    if isinstance(meshes, (str, bytes)) or not isinstance(meshes, (PolyMesh, Sequence)):
        raise FormatError(
            f"meshes must be a PolyMesh or a sequence of them, got {type(meshes).__name__}",
            path=path,
        )
    items = [meshes] if isinstance(meshes, PolyMesh) else list(meshes)
    if not items:
        raise FormatError("nothing to write", path=path)
    bad = [type(m).__name__ for m in items if not isinstance(m, PolyMesh)]
    if bad:
        raise FormatError(f"meshes must be PolyMesh objects, got {bad[0]}", path=path)
    fmt = format_for(path, mode="write", format=format)
    if len(items) > 1 and not fmt.multiple:
        raise FormatError(f"{fmt.name} holds one mesh per file, got {len(items)}", path=path)
    p = Path(path)
    if p.parent and not p.parent.exists():
        raise FormatError("the folder does not exist", path=path)
    if not fmt.metadata and any(
        isinstance(m.metadata.get("symmetry"), dict) and "pairs" in m.metadata["symmetry"]
        for m in items
    ):
        log.warning(
            "%s: %s cannot hold the symmetry configuration (vertex pairs, centres); not written: %s",
            path,
            fmt.name.upper(),
            message(
                "a USD output keeps it for {}",
                Option(
                    "polypat.symmetry.from_mesh(polypat.load(path))", "optimize --symmetry file"
                ),
            ),
        )
    if not fmt.records_up_axis and all(
        str(m.metadata.get("source_up_axis", "Z")).upper() == "Y" for m in items
    ):
        items = [turned(m, to_y_up) for m in items]  # back in the Y-up scene's coordinates
    for m in items:
        _check_coordinates(m, path, finite=True)

    if isinstance(options.get("reference"), (str, os.PathLike)):
        options["reference"] = load_reference(options["reference"])
    sweep_temporaries(p.parent or ".")  # left by killed writers (ended processes only)
    try:
        with _naming_file(path, f"{fmt.name} writer"):
            fmt.writer(p, items, **options)
    except OSError as exc:
        raise FormatError(f"cannot write: {exc.strerror or exc}", path=path) from exc
    return p
