"""``grasp-cell study ...``: the section 2 study (Tables 1, 4, 5, Figure 3).

Sub-commands: ``strategies`` (Table 1), ``features`` (Tables 4 and 5), ``cones`` (Figure 3).
Other modules may add sub-commands to the group: each name in :data:`EXTENSIONS` that can be
imported is asked to ``register(study_subparsers)`` (e.g. a later ``study compare``).
"""

from __future__ import annotations

import argparse
import importlib
from dataclasses import replace
from pathlib import Path

from grasp_cell.cli._args import check_output_dir, positive, seed_arg
from grasp_cell.config import StudyConfig
from grasp_cell.errors import ConfigError

#: Optional modules adding sub-commands to ``grasp-cell study``; skipped while absent.
EXTENSIONS = ("grasp_cell.cli.study_compare", "grasp_cell.cli.study_physics", "grasp_cell.cli.study_vision")


def _config(args: argparse.Namespace) -> StudyConfig:
    check_output_dir(args.out)  # every command calls this first: --out is checked before the work
    cfg = StudyConfig()
    changes = {"seed": args.seed}
    for name in ("objects", "grasps_per_object"):
        if getattr(args, name, None) is not None:
            changes[name] = getattr(args, name)
    if getattr(args, "apply_safety", False):
        changes["apply_safety"] = True
    return replace(cfg, **changes)


def _out(args: argparse.Namespace) -> Path:
    out = check_output_dir(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create the directory ({exc.strerror or exc})") from None
    return out


def cmd_strategies(args: argparse.Namespace) -> int:
    """Table 1: s1..s5 graded by the mechanical model, the paper's values beside ours."""
    from grasp_cell.study import tables as study

    cfg = _config(args)
    rows, test, sets = study.table1(cfg)
    csv_path, md_path = study.write_table1(_out(args), rows, test, sets, cfg)
    print(md_path.read_text(), end="")
    print(f"wrote {csv_path} and {md_path}")
    return 0


def cmd_features(args: argparse.Namespace) -> int:
    """Tables 4 and 5 from the s5 grasps."""
    from grasp_cell.study import tables as study

    cfg = _config(args)
    s5, (rows, full, rank), t5 = study.run_features(cfg)
    out = _out(args)
    n = study.located(s5)
    paths: tuple[Path, ...] = study.write_table4(out, rows, full, rank, n)
    paths += study.write_table5(out, t5, n, cfg.pair_bins, cfg.triplet_bins, cfg.angle_bin)
    for p in paths[1::2]:
        print(p.read_text(), end="")
    print("wrote " + ", ".join(map(str, paths)))
    return 0


def cmd_cones(args: argparse.Namespace) -> int:
    """Figure 3: the study's cones as one PNG."""
    from grasp_cell.study import cones
    from grasp_cell.study import tables as study

    cfg = _config(args)
    path = cones.figure3(study.study_cones(cfg), _out(args) / "figure3.png")
    print(f"wrote {path}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``study`` and its sub-commands to the top-level parser."""
    parser = subparsers.add_parser(
        "study", help="section 2 study: Tables 1, 4, 5 and Figure 3",
        description="The study of section 2 on 20 random generalized cones graded by the Appendix A "
        "mechanical model: Table 1 (strategies), Tables 4 and 5 (features), Figure 3 (the cones) "
        "and Table 3 (a memory file against the model).")
    sub = parser.add_subparsers(dest="study_command", metavar="STUDY_COMMAND")
    sub.required = True

    def common(p: argparse.ArgumentParser, out: str) -> None:
        p.add_argument("--seed", type=seed_arg, default=0, help="seed of cones and grasps (default 0)")
        p.add_argument("--out", default=out, help=f"output directory (default {out})")
        p.add_argument("--objects", type=positive, default=None, help="number of cones (20)")

    p = sub.add_parser(
        "strategies", help="Table 1: compare s1..s5 (table1.csv, table1.md)",
        description="Table 1: grade the grasps of strategies s1..s5 on the study's cones with the "
        "mechanical model, test s5 against s4, and write table1.csv and table1.md beside the "
        "paper's values.")
    common(p, "out/study")
    p.add_argument("--grasps-per-object", type=positive, default=None,
                   help="grasps per cone and strategy (100)")
    p.add_argument("--apply-safety", action="store_true",
                   help="grade grasps failing the Appendix B checks 0")
    p.set_defaults(func=cmd_strategies)

    p = sub.add_parser(
        "features", help="Tables 4 and 5 from 2000 s5 grasps",
        description="Tables 4 and 5: the 20 features of the s5 grasps, MAXR feature selection "
        "(table4.csv/.md) and the conditional average prediction of pairs and triplets "
        "(table5.csv/.md).")
    common(p, "out/study")
    p.add_argument("--grasps-per-object", type=positive, default=None,
                   help="s5 grasps per cone (100)")
    p.set_defaults(func=cmd_features)

    p = sub.add_parser(
        "cones", help="Figure 3: the random cones (figure3.png)",
        description="Figure 3: draw the study's random generalized cones into figure3.png.")
    common(p, "out/study")
    p.set_defaults(func=cmd_cones)

    for name in EXTENSIONS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(sub)
