"""``grasp-cell study vision``: how stable vision and grading are under each realism profile
(:mod:`grasp_cell.study.vision_stability`)."""

from __future__ import annotations

import argparse

from grasp_cell.cli._args import check_output_dir, integer_at_least, seed_arg
from grasp_cell.errors import ConfigError


def cmd_vision(args: argparse.Namespace) -> int:
    """Run the study, write its table and figure, print the table.

    The command builds the run as every command does (:class:`~grasp_cell.experiments.spec.RunSpec`:
    the objects and the placements' seed, one run per profile, each checked); the study measures
    the profiles side by side (:func:`~grasp_cell.study.vision_stability.run_vision_study`, in
    the worlds' layer, takes the spec's parts)."""
    from grasp_cell.cell.camera.realism import load_profile  # noqa: PLC0415
    from grasp_cell.cell.objects.sets import load_object_set  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.experiments.spec import Execution, RunSpec  # noqa: PLC0415
    from grasp_cell.study.vision_stability import VisionStudyConfig, run_vision_study  # noqa: PLC0415

    check_output_dir(args.out)
    given = args.realism or ["clean", "paper", "harsh"]
    twice = sorted({g for g in given if given.count(g) > 1})
    if twice:
        raise ConfigError(f"--realism {twice[0]}: given twice (each profile is measured once)")
    profiles = [load_profile(p) for p in given]
    execution = Execution(progress=not args.no_progress)
    spec = RunSpec(run_seed=args.seed, objects=load_object_set(args.objects)).check(execution)
    for profile in profiles:
        spec.replace(realism=profile).check(execution)
    res = run_vision_study(spec.objects, profiles, args.out,
                           VisionStudyConfig(placements=args.placements, seed=spec.run_seed),
                           progress=execution.progress)
    print(res["paths"]["md"].read_text(encoding="utf-8"), end="")
    print(f"wrote {res['paths']['md']}, vision_stability.csv, vision_stability.png, placements.csv")
    return 0


def register(study_sub: argparse._SubParsersAction) -> None:
    """Add ``study vision``."""
    p = study_sub.add_parser(
        "vision", help="stability of vision and grading under the realism profiles (centre, axis, a1/a2/d9, grading)",
        description="For each object and realism profile, over N seeded placements (the same under every "
        "profile), one trial with one fixed physical grasp: the error of the centre of mass [mm] and of the "
        "main-axis direction [deg] against MuJoCo's truth, the spread of (a1, a2, d9), segmentation "
        "failures and the side camera's grading error [mm] against object_lowest_z; a table and a figure, "
        "and the most unstable feature (the paper names the main axis).")
    p.add_argument("--realism", metavar="NAME|FILE.toml", action="extend", nargs="+",
                   help="the profiles to measure: several after one flag or the flag repeated (default clean, "
                   "paper and harsh)")
    p.add_argument("--objects", metavar="SET|FILE.toml", default="experiment2",
                   help="object set or TOML file (default experiment2)")
    p.add_argument("--placements", metavar="N", type=integer_at_least(2), default=10,
                   help="seeded placements per object and profile (default 10)")
    p.add_argument("--seed", metavar="S", type=seed_arg, default=0, help="seed of the placements (default 0)")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_vision)
