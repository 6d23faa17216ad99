"""``grasp-cell trial``: one grasping trial end to end in the cell."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from grasp_cell.cli._args import add_realism_argument, check_output_file, make_parent, realism_from_args, seed_arg
from grasp_cell.config import VIDEO_SUFFIXES
from grasp_cell.errors import ConfigError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``trial`` command."""
    p = subparsers.add_parser(
        "trial", help="one grasping trial: top image, grasp choice, safety, grasp, grade, put back",
        description="Place an object by hand (seeded), choose two grasp points on its top image "
                    "(policy s5 by default), grasp it, grade it at the side camera and put it back.",
        epilog="Exit status: 0 when every step ran (whatever the grade; a drop during the carry "
               "grades 0 and still exits 0), 1 when a step failed (no object seen, no grasp "
               "located, unsafe grasp, unreachable, descend blocked, nothing in the gripper: grade 0 "
               "and 'reason' says which), 2 on a user error (bad object, mass, scale, option). "
               "The same --seed gives the same JSON apart from the wall times (wall_s, timings_s).")
    p.add_argument("--object", default="o1", metavar="NAME|PATH",
                   help="registry object (grasp-cell objects) or mesh file .stl/.obj/.ply (default o1)")
    p.add_argument("--mass", type=float, metavar="KG", help="override the object's mass [kg]")
    p.add_argument("--scale", type=float, metavar="S", help="scale the object's size")
    p.add_argument("--seed", type=seed_arg, default=0, metavar="N", help="trial seed (default 0)")
    p.add_argument("--policy", metavar="NAME|module:Class",
                   help="grasp policy: s1..s5 (heuristics), learner (section 3.7, with --memory), "
                   "heuristic (the learner's s5 path), designed (section 5.4; designed-no-knowledge, -no-search, "
                   "-no-memory, -no-recognition), or your own class by import path (default s5)")
    p.add_argument("--strategy", metavar="s1..s5", help="heuristic strategy (the same as --policy s1..s5)")
    p.add_argument("--memory", type=Path, metavar="MEMORY.json",
                   help="load the learner's stored grasps from this file (with --policy learner)")
    p.add_argument("--f1", type=float, metavar="MM",
                   help="explicit f1 [mm] along the main axis from the centre of mass (with --f2)")
    p.add_argument("--f2", type=float, metavar="DEG",
                   help="explicit f2 [deg] from the internal normal at p1 (with --f1)")
    p.add_argument("--points", metavar="X1,Y1,X2,Y2",
                   help="explicit grasp points in top-image pixels (snapped to the boundary)")
    p.add_argument("--video", type=Path, metavar="OUT.mp4", help="write an MP4 of the trial")
    p.add_argument("--no-put-back", action="store_true",
                   help="end after grading: skip step 8 (put back, retreat); no grade or reason changes "
                   "(a --video always shows it)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_realism_argument(p)
    p.set_defaults(func=run)


def _policy(args: argparse.Namespace):
    from grasp_cell.grasping.policies import ExplicitParams, ExplicitPoints, make_policy  # noqa: PLC0415

    given = [n for n, v in (("--policy", args.policy), ("--strategy", args.strategy),
                            ("--f1/--f2", args.f1 is not None or args.f2 is not None),
                            ("--points", args.points)) if v]
    if len(given) > 1:
        raise ConfigError(f"choose one of {', '.join(given)}")
    if args.f1 is not None or args.f2 is not None:
        if args.f1 is None or args.f2 is None:
            raise ConfigError("--f1 and --f2 go together")
        return ExplicitParams(args.f1 / 1e3, math.radians(args.f2))
    if args.points:
        try:
            v = [float(s) for s in args.points.split(",")]
        except ValueError:
            v = []
        if len(v) != 4:
            raise ConfigError(f"--points {args.points!r}: expected X1,Y1,X2,Y2 in pixels")
        return ExplicitPoints((v[0], v[1]), (v[2], v[3]))
    policy = make_policy(args.policy or args.strategy or "s5")
    if args.memory is not None:
        policy.load(args.memory)
    return policy


def run(args: argparse.Namespace) -> int:
    """Handler of ``grasp-cell trial``; exit 0 when the trial ran (any grade), 1 when a step failed."""
    from grasp_cell.cell import control  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.cell.objects.lookup import get_object  # noqa: PLC0415
    policy = _policy(args)
    if args.video is not None:
        check_output_file(args.video, "--video", VIDEO_SUFFIXES)  # before the trial, not after it
    realism = realism_from_args(args)
    obj = get_object(args.object, mass=args.mass, scale=args.scale)
    with control.Trial(obj, realism=realism, put_back=not args.no_put_back) as trial:
        if args.video is not None:
            make_parent(args.video, "--video")
        rec = trial.run(args.seed, policy, video=args.video)
    out = rec.to_json()
    if args.json:
        print(json.dumps(out))
    else:
        print(f"trial {out['object']} seed {out['seed']}: grade {out['grade']:.1f}"
              + (f"  ({out['reason']})" if out["reason"] else f"  ({out['grading_reason']})"))
        for key in ("path", "p1_px", "p2_px", "f1_mm", "f2_deg", "a1_deg", "a2_deg", "d9", "safe",
                    "x_m", "y_m", "theta_deg", "gripper", "min_height_mm", "optimal_height_mm",
                    "sag_true_mm", "put_back", "wall_s"):
            print(f"  {key:18s} {out[key]}")
        if args.video:
            print(f"  video              {args.video}")
    return 0 if rec.reason is None else 1
