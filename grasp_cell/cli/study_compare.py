"""``grasp-cell study compare``: Table 3, learned knowledge against the mechanical model."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from grasp_cell.cli._args import check_output_dir, seed_arg
from grasp_cell.config import StudyConfig
from grasp_cell.errors import ConfigError


def cmd_compare(args: argparse.Namespace) -> int:
    """Judge the study's s5 grasps by a memory file and write table3.csv/.md."""
    from grasp_cell.grasping.learner.memory import Memory
    from grasp_cell.study import compare

    memory = Path(args.memory)
    if not memory.is_file():
        raise ConfigError(f"--memory {memory}: no such file")
    out = check_output_dir(args.out)
    Memory.load(memory)  # a bad file fails here, before --out is created
    out.mkdir(parents=True, exist_ok=True)
    compare.compare(memory, out, replace(StudyConfig(), seed=args.seed))
    print((out / "table3.md").read_text(encoding="utf-8"), end="")
    print(f"wrote {out / 'table3.csv'} and {out / 'table3.md'}")
    return 0


def register(study_sub: argparse._SubParsersAction) -> None:
    """Add ``compare`` to the ``study`` group."""
    p = study_sub.add_parser(
        "compare",
        help="Table 3: a memory file's ranges and stored grasps against the mechanical model",
        description="Check the learned ranges and stored grasps of a memory file (memory.json of "
        "an experiment) against the mechanical model on the study's 2000 s5 grasps of the 20 "
        "synthetic cones; writes table3.csv and table3.md beside the paper's Table 3.",
    )
    p.add_argument("--memory", required=True, help="memory.json written by an experiment")
    p.add_argument("--seed", type=seed_arg, default=StudyConfig().seed, help="study seed (default %(default)s)")
    p.add_argument("--out", default="out/study", help="output folder (default %(default)s)")
    p.set_defaults(func=cmd_compare)
