"""``grasp-cell realism``: the camera and lighting realism profiles, every parameter
with its unit; ``--check FILE.toml`` validates a profile of your own, ``--toml NAME`` prints one
as a TOML file to start from."""

from __future__ import annotations

import argparse
import math


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(value)
    return repr(value)


def profile_toml(profile) -> str:  # profile: RealismProfile (lazy import keeps --help fast)
    """``profile`` as a TOML file :func:`~grasp_cell.cell.camera.realism.load_profile` reads back."""
    d = profile.to_dict()
    lines = [f"{k} = {_toml_value(d[k])}" for k in ("name", "description", "seed", "calibration_error_mm")]
    for section in ("sensor", "lighting", "appearance", "geometry"):
        lines += ["", f"[{section}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in d[section].items() if v is not None]
    return "\n".join(lines) + "\n"


def cmd_realism(args: argparse.Namespace) -> int:
    """List the profiles, check a TOML profile or print one as TOML."""
    from grasp_cell.cell.camera.realism import PROFILES, describe, load_profile  # noqa: PLC0415

    if args.check is not None:
        p = load_profile(args.check)
        print("\n".join(describe(p)))
        print(f"{args.check}: ok ({'clean: changes nothing' if p.clean else 'digest ' + p.digest()})")
        return 0
    if args.toml is not None:
        print(profile_toml(load_profile(args.toml)), end="")
        return 0
    for p in PROFILES.values():
        print("\n".join(describe(p)))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``realism`` to the top-level parser."""
    p = subparsers.add_parser(
        "realism", help="camera and lighting realism profiles (clean, paper, harsh) and their parameters",
        description="List the realism profiles that --realism takes (render, trial, experiment, reproduce, "
        "compare, sweep, study physics, study vision), every parameter with its unit; docs/realism.md "
        "gives the source of the paper profile's numbers.")
    p.add_argument("--list", action="store_true", help="every parameter of every profile (the default)")
    p.add_argument("--check", metavar="FILE.toml", help="validate a profile file and print it")
    p.add_argument("--toml", metavar="NAME|FILE.toml", help="print a profile as TOML (a template to edit)")
    p.set_defaults(func=cmd_realism)
