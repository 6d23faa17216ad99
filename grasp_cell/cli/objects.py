"""``grasp-cell objects``: list the objects (name, mass, size, convex pieces)."""

from __future__ import annotations

import argparse
import json

from grasp_cell.cell import objects


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``objects`` command."""
    p = subparsers.add_parser(
        "objects",
        help="list the objects: name, mass, size, number of convex pieces",
        description="List the registry's objects (or one set, or mesh files) with mass, size and convex pieces.",
    )
    p.add_argument("paths", nargs="*", metavar="NAME|PATH", help="objects or mesh files to show (default: all registry objects)")
    p.add_argument("--set", dest="set_name", choices=sorted(objects.OBJECT_SETS), help="only the objects of this set")
    p.add_argument("--mass", type=float, help="mass [kg] for the given objects")
    p.add_argument("--scale", type=float, help="scale for the given objects (mesh units to metres)")
    p.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print one row per object."""
    names = list(args.paths) or list(objects.object_names(args.set_name))
    rows = [objects.summary(objects.get_object(n, mass=args.mass, scale=args.scale)) for n in names]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'name':<14} {'mass_g':>7} {'size_mm (x y z)':>20} {'grasp_mm':>8} {'pieces':>6}  description")
    for r in rows:
        size = " ".join(f"{s:.0f}" for s in r["size_mm"])
        print(f"{r['name']:<14} {r['mass_kg'] * 1e3:>7.0f} {size:>20} {r['grasp_width_mm']:>8.0f} {r['pieces']:>6}  {r['description']}")
    return 0
