"""``polypat plugins``: every loaded plugin, what it provides, and the broken ones."""

from __future__ import annotations

import argparse

from ..io import usd_schema
from ..registry import get_registry
from . import add_json_flag, print_json

HELP = (
    "list the plugins (built-in and third-party), their versions, what they provide, and failures"
)
DESCRIPTION = """\
Plugins are found through the 'polypat' entry-point group (built-ins are
registered the same way). For each: its registration name, distribution,
version and the components it provides (patterns, energy terms, solvers,
formats, ...). Plugins that failed to load are listed with their error.

Environment: POLYPAT_DISABLE_PLUGIN_AUTOLOAD=1 loads only polypat's own plugins;
POLYPAT_BLOCK_PLUGINS=a,b skips the named entry points (blocking a built-in
one is reported on every command)."""

EPILOG = """\
examples:
  polypat plugins
  polypat plugins --long --json"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plugins",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "-l",
        "--long",
        action="store_true",
        help="also list every component with its one-line description",
    )
    add_json_flag(p)
    p.set_defaults(func=run)


def plugin_report() -> dict:
    """The registry's plugins, components and failures as a JSON-friendly dict."""
    reg = get_registry()
    components = {}
    for kind in (
        "format",
        "pattern",
        "symmetry",
        "strips",
        "energy",
        "solver",
        "surface",
        "panel_writer",
    ):
        components[kind] = [{**d.info(), "plugin": reg.owner(kind, d.name)} for d in reg.all(kind)]
    return {
        "plugins": [p.to_dict() for p in reg.plugins],
        "broken": [b.to_dict() for b in reg.broken],
        "blocked": [b.to_dict() for b in reg.blocked],
        "blocked_unknown": list(reg.blocked_unknown),
        "components": components,
        "usd_schema": usd_schema.status(),
        "usd_schema_dir": usd_schema.schema_dir(),
    }


def run(args) -> int:
    report = plugin_report()
    if args.json:
        print_json(report)
        return 0
    rows = [
        (p["name"], f"{p['distribution']} {p['version']}".strip(), p["provides"])
        for p in report["plugins"]
    ]
    w0 = max([len(r[0]) for r in rows] + [6])
    w1 = max([len(r[1]) for r in rows] + [12])
    print(f"{'plugin':<{w0}}  {'distribution':<{w1}}  provides")
    for name, dist, provides in rows:
        what = "; ".join(f"{k}: {', '.join(v)}" for k, v in provides.items()) or "(nothing)"
        print(f"{name:<{w0}}  {dist:<{w1}}  {what}")
    if args.long:
        for kind, items in report["components"].items():
            if items:
                print(f"\n{kind}:")
                width = max(len(d["name"]) for d in items)
                for d in items:
                    print(f"  {d['name']:<{width}}  {d['description']}  [{d['plugin']}]")
    if report["broken"]:
        print("\nnot loaded:")
        for b in report["broken"]:
            print(f"  {b['name']} ({b['distribution']}): {b['error']}")
    if report["blocked"]:
        print("\nblocked by POLYPAT_BLOCK_PLUGINS:")
        for b in report["blocked"]:
            print(f"  {b['name']} ({b['distribution']}{', built-in' if b['builtin'] else ''})")
    if report["blocked_unknown"]:
        print(
            f"\nPOLYPAT_BLOCK_PLUGINS names no installed plugin (so blocks nothing): "
            f"{', '.join(report['blocked_unknown'])}"
        )
    print(
        f"\nUSD schema (PolypatPatternAPI, PolypatSymmetryAPI): {report['usd_schema']}; for USD tools that do "
        f"not import polypat: PXR_PLUGINPATH_NAME={report['usd_schema_dir']}"
    )
    return 0
