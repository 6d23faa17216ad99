"""``grasp-cell study physics`` (Tables 1, 4, 5 graded in the cell) and ``study predictors``
(analytic and learned grasp-quality predictors against the physics grades)."""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

from grasp_cell.cli._args import add_realism_argument, non_negative, positive, realism_from_args, seed_arg
from grasp_cell.cli._executor import add_executor_arguments, execution_from_args
from grasp_cell.cli.study import _out
from grasp_cell.config import PhysicsStudyConfig, QualityConfig
from grasp_cell.errors import ConfigError


def _strategies(text: str) -> tuple[str, ...]:
    names = tuple(s.strip() for s in text.split(",") if s.strip())
    if not names:
        raise argparse.ArgumentTypeError("expected a comma-separated list such as s1,s5")
    return names


def cmd_physics(args: argparse.Namespace) -> int:
    """Grade the grasps in the cell (resumable), then print the three-way tables."""
    from grasp_cell.benchmarks import physics, physics_tables  # noqa: PLC0415
    from grasp_cell.cell.objects.sets import load_object_set  # noqa: PLC0415 (keep --help fast)
    from grasp_cell.experiments.spec import RunSpec  # noqa: PLC0415

    cfg = replace(PhysicsStudyConfig(), grasps=args.grasps, table1_grasps=args.table1_grasps,
                  strategies=args.strategies, seeds=args.seeds, seed=args.seed)
    if "s5" not in cfg.strategies:
        raise ConfigError("--strategies: s5 is needed (Tables 4 and 5 use its grasps)")
    execution = execution_from_args(args)
    # the objects are checked before --out is created, and every bad combination
    spec = RunSpec(seeds=args.seeds, run_seed=args.seed, objects=load_object_set(args.objects),
                   realism=realism_from_args(args)).check(execution)
    out = _out(args)
    t0 = time.perf_counter()
    run = physics.run_physics(spec, out, cfg, execution)
    graded = time.perf_counter() - t0
    rows = physics.read_grasps(run.grasps_csv)
    paths = physics_tables.write_physics_tables(out, rows, physics_tables.compute_tables(rows),
                                                physics_tables.model_tables())
    print(paths[0].read_text(encoding="utf-8"), end="")
    print(f"graded {run.ran} grasps now ({run.total} in all) in {graded:.0f} s with "
          f"{execution.workers} worker(s) ({execution.executor}); wrote {run.grasps_csv} and {paths[0]}")
    return 0


def cmd_predictors(args: argparse.Namespace) -> int:
    """Score the physics-graded grasps by each predictor; print the table."""
    from grasp_cell.benchmarks import predictors  # noqa: PLC0415 (keep --help fast)

    grasps = Path(args.grasps)
    if not grasps.is_file():
        raise ConfigError(f"--grasps {grasps}: no such file")
    if args.memory is not None and not Path(args.memory).is_file():
        raise ConfigError(f"--memory {args.memory}: no such file")
    if args.out is None:
        args.out = str(grasps.parent / "predictors")
    out = _out(args)
    cfg = replace(QualityConfig(), bootstrap=args.bootstrap)
    predictors.run_predictors(grasps, out, args.memory, cfg)
    print((out / "predictors.md").read_text(encoding="utf-8"), end="")
    print(f"wrote {out / 'predictors.csv'}, {out / 'predictors.md'}, {out / 'scores.csv'} and "
          f"{out / 'roc.png'}")
    return 0


def register(study_sub: argparse._SubParsersAction) -> None:
    """Add ``physics`` and ``predictors`` to the ``study`` group."""
    d = PhysicsStudyConfig()
    p = study_sub.add_parser(
        "physics", help="Tables 1, 4, 5 on grasps graded in the MuJoCo cell (grasps.csv)",
        description="Grade grasps of s1..s5 in the cell (each a full trial: top image, vision, "
        "safety, grasp, lift, side-camera grade) on an object set, keep them in grasps.csv "
        "(resumable: rerun the same command), and print Tables 1, 4 and 5 on the physics grades "
        "beside the mechanical model's and the paper's.")
    p.add_argument("--objects", metavar="SET|FILE.toml", default="experiment2",
                   help="object set or TOML file (default %(default)s)")
    p.add_argument("--grasps", type=positive, default=d.grasps,
                   help="s5 grasps per object and seed (default %(default)s)")
    p.add_argument("--table1-grasps", type=non_negative, default=d.table1_grasps,
                   help="grasps per object and seed of every other strategy (default %(default)s)")
    p.add_argument("--strategies", type=_strategies, default=d.strategies, metavar="s1,...,s5",
                   help="strategies to grade (default s1,s2,s3,s4,s5)")
    p.add_argument("--seeds", type=positive, default=d.seeds, help="seed indices (default %(default)s)")
    p.add_argument("--seed", type=seed_arg, default=d.seed, help="run seed (default %(default)s)")
    p.add_argument("--workers", type=positive, default=1, help="worker processes (default 1)")
    add_executor_arguments(p)
    p.add_argument("--out", default="out/study_physics", help="output folder (default %(default)s)")
    add_realism_argument(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_physics)

    p = study_sub.add_parser(
        "predictors", help="benchmark grasp-quality predictors on a physics study's grasps",
        description="Score every tried grasp of a grasps.csv by the Appendix A model, the learned "
        "knowledge of a memory file, force closure and the Ferrari-Canny epsilon of soft-finger "
        "contacts on the object's mesh, the gravity margin, and a cross-validated k-NN on "
        "(a1, a2, d9); ROC-AUC, Spearman (bootstrap 95% CIs), top-10% precision, ROC figure, "
        "for all, light and heavy objects.")
    p.add_argument("--grasps", required=True, metavar="DIR/grasps.csv",
                   help="grasps.csv of `grasp-cell study physics` (run.json beside it)")
    p.add_argument("--memory", default=None, help="memory.json of an Experiment 2 run (learned knowledge)")
    p.add_argument("--out", default=None, help="output folder (default: predictors/ beside grasps.csv)")
    p.add_argument("--bootstrap", type=positive, default=QualityConfig().bootstrap,
                   help="bootstrap resamples (default %(default)s)")
    p.set_defaults(func=cmd_predictors)
