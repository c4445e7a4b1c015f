"""``polypat cache [--clear] [--json]``: where polypat's on-disk cache is, its size, and clearing it."""

from __future__ import annotations

import argparse

from . import add_json_flag, print_json

HELP = "show polypat's cache folder and its size, or clear it (--clear)"
DESCRIPTION = """\
polypat keeps results that depend only on its own code (the section-3 symmetry
table behind 'polypat symmetry suggest': seconds per pattern to compute) in the
platform's user cache folder: ~/.cache/polypat on Linux ($XDG_CACHE_HOME/polypat
when set), ~/Library/Caches/polypat on macOS, %LOCALAPPDATA%\\polypat\\Cache on
Windows. Entries are keyed by polypat's version and sources, so nothing stale is
read; clearing only costs the time to compute them again.

Environment: POLYPAT_CACHE_DIR=DIR uses DIR instead; POLYPAT_CACHE_DIR= (empty)
switches the cache off. --clear deletes only the files polypat wrote there."""

EPILOG = """\
examples:
  polypat cache
  polypat cache --clear
  POLYPAT_CACHE_DIR= polypat symmetry suggest pattern.usda   # no cache for this run"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "cache",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--clear",
        action="store_true",
        help="delete the cached files (they are computed again when needed)",
    )
    add_json_flag(p)
    p.set_defaults(func=run)


def _size(n: int) -> str:
    for unit in ("bytes", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1000
    return str(n)  # pragma: no cover


def run(args) -> int:
    from .. import _disk_cache

    info = _disk_cache.clear() if args.clear else _disk_cache.usage()
    if args.json:
        print_json(info)
        return 0
    if not info["enabled"]:
        print("cache: off (POLYPAT_CACHE_DIR is set and empty)")
        return 0
    where = f"{info['folder']}" + (
        " (from POLYPAT_CACHE_DIR)" if info["source"] != "platform" else ""
    )
    held = f"{info['files']} file{'s' if info['files'] != 1 else ''}, {_size(info['bytes'])}"
    if args.clear:
        print(f"cache: {where}: removed {info['removed']} of {held}")
    else:
        print(f"cache: {where}: {held}" + ("" if info["exists"] else " (not created yet)"))
    return 0
