"""``grasp-cell objects``: list the objects (name, mass, size, convex pieces) of the registry, of
a set (a registry set, a shipped set or a TOML file) or mesh files; ``grasp-cell objects import``
turns URDF / MJCF / mesh folders into an object-set TOML (:mod:`grasp_cell.cell.objects.importers`)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from grasp_cell.cell.objects import lookup as objects
from grasp_cell.cli._args import OneLineParser, check_output_file, make_parent
from grasp_cell.errors import ConfigError


class _ObjectsParser(OneLineParser):
    """``objects``'s parser: ``objects import ...`` goes to the import parser (a positional list
    of names and an ``import`` sub-command cannot share one argparse parser)."""

    import_parser: argparse.ArgumentParser

    def parse_known_args(self, args: Sequence[str] | None = None, namespace: Any = None) -> Any:  # type: ignore[override]
        words = list(sys.argv[1:] if args is None else args)
        if words and words[0] == "import":
            return self.import_parser.parse_known_args(words[1:], namespace)
        return super().parse_known_args(words, namespace)


def _import_parser(prog: str) -> argparse.ArgumentParser:
    p = OneLineParser(
        prog=f"{prog} import",
        description="Import URDF files (collision/visual mesh, mesh scale, <inertial> mass), MJCF bodies "
        "with mesh geoms (meshdir, mesh scale, body/geom mass) and bare STL/OBJ/PLY meshes, from files "
        "and folders (walked), into an object-set TOML with each object's mass, scale, mesh sha256 "
        "and source. Files that cannot be read are listed one line each; the rest are imported.",
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="files or folders to import")
    p.add_argument("--out", required=True, metavar="SET.toml", help="the object set to write (atomically)")
    p.add_argument("--name-prefix", default="", metavar="P", help="put P before every object's name")
    m = p.add_mutually_exclusive_group()
    m.add_argument("--density", type=float, metavar="KG_M3",
                   help="mass = density x volume for objects whose file gives no mass")
    m.add_argument("--mass", type=float, metavar="KG", help="every object's mass (overrides the files')")
    p.add_argument("--scale", type=float, default=1.0, metavar="S",
                   help="multiply the files' scales (mesh units to metres; default 1)")
    p.add_argument("--fit-only", action="store_true",
                   help="keep only the objects the compiled cell can grasp and lift; list the others with the reason "
                   "(without it, an import with an object that does not fit writes nothing)")
    p.add_argument("--force", action="store_true", help="replace --out if it exists")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_import, prog=f"{prog} import")
    return p


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``objects`` command (and ``objects import``)."""
    from grasp_cell.cell.objects.sets import set_names  # noqa: PLC0415

    p = subparsers.add_parser(
        "objects",
        help="list the objects: name, mass, size, number of convex pieces; objects import: datasets to a set",
        description="List the registry's objects (or a set: a registry set, a shipped set or a TOML file, "
        "or mesh files) with mass, size and convex pieces. "
        "`grasp-cell objects import PATH... --out SET.toml` imports URDF/MJCF/mesh folders "
        "(see grasp-cell objects import --help).",
    )
    p.__class__ = _ObjectsParser
    p.import_parser = _import_parser(p.prog)
    p.add_argument("paths", nargs="*", metavar="NAME|PATH|SET|FILE.toml",
                   help="objects, mesh files, sets or set files to show (default: all registry objects)")
    p.add_argument("--set", dest="set_name", choices=list(set_names()), help="only the objects of this set")
    p.add_argument("--mass", type=float, help="mass [kg] for the given objects")
    p.add_argument("--scale", type=float, help="scale for the given objects (mesh units to metres)")
    p.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    p.set_defaults(func=run)


def _rows(args: argparse.Namespace) -> list[dict]:
    from grasp_cell.cell.objects.sets import load_object_set, set_names  # noqa: PLC0415

    items = list(args.paths) or ([args.set_name] if args.set_name else [])
    if not items:
        return [objects.summary(objects.get_object(n, mass=args.mass, scale=args.scale))
                for n in objects.object_names()]
    rows = []
    for item in items:
        if item in set_names() or item.lower().endswith(".toml"):
            # a set: each entry with its own mass and scale
            for ref in load_object_set(item):
                spec = objects.get_object(ref.source, mass=ref.mass, scale=ref.scale)
                row = objects.summary(spec)
                row["name"] = ref.name
                rows.append(row)
        else:
            rows.append(objects.summary(objects.get_object(item, mass=args.mass, scale=args.scale)))
    return rows


def run(args: argparse.Namespace) -> int:
    """Print one row per object."""
    rows = _rows(args)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'name':<14} {'mass_g':>7} {'size_mm (x y z)':>20} {'grasp_mm':>8} {'pieces':>6}  description")
    for r in rows:
        size = " ".join(f"{s:.0f}" for s in r["size_mm"])
        print(f"{r['name']:<14} {r['mass_kg'] * 1e3:>7.0f} {size:>20} {r['grasp_width_mm']:>8.0f} {r['pieces']:>6}"
              f"  {r['description']}")
    return 0


def run_import(args: argparse.Namespace) -> int:
    """Import, write the set, print one line per file that could not be read and per object
    that does not fit. The set holds only objects the cell can use: an object that does not fit
    is refused with the count unless ``--fit-only`` drops it."""
    from grasp_cell.cell.objects.importers import import_objects, write_set  # noqa: PLC0415

    out = check_output_file(args.out, "--out", (".toml",))
    if out.exists() and not args.force:
        raise ConfigError(f"--out {out}: the file exists; give --force to replace it")
    report = import_objects(args.paths, name_prefix=args.name_prefix, mass=args.mass, density=args.density,
                            scale=args.scale, progress=not args.no_progress)
    unfit = dict(report.unfit)
    for line in report.malformed:
        print(f"malformed: {line}", file=sys.stderr)
    if unfit and not args.fit_only:
        name, reason = report.unfit[0]
        raise ConfigError(f"--out {out}: {len(unfit)} of {len(report.objects)} object(s) do not fit the cell "
                          f"(first: {name}: {reason}); nothing written: --fit-only writes the "
                          f"{len(report.objects) - len(unfit)} that do")
    kept = [(o, m) for o, m in report.objects if o.name not in unfit]
    for name, reason in report.unfit:
        print(f"rejected: {name}: {reason}", file=sys.stderr)
    make_parent(args.out, "--out")
    given = [str(x) for x in args.paths]
    where = ", ".join(given) if len(given) <= 3 else f"{', '.join(given[:2])}, ... ({len(given)} paths)"
    path = write_set(kept, args.out, description=f"imported from {where}")
    print(f"wrote {path}: {len(kept)} object(s); {len(report.unfit)} that do not fit the cell"
          f"{' (left out)' if args.fit_only else ''}; {len(report.malformed)} malformed file(s)")
    return 0
