"""The README's and the documentation's picture: one trial of the cell, its top image with the
silhouette's boundary and the two grasp points the policy chose, beside the side camera's last
frame with the object's measured lowest point and the grade.

    MUJOCO_GL=osmesa python scripts/readme_picture.py [--out docs/img/trial.png] [--object o2] [--seed 0]

Everything comes from the project's own code (:class:`grasp_cell.cell.control.Trial` with
``keep_images``, :func:`grasp_cell.vision.analyze`, :func:`grasp_cell.cell.grading.segment_side`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from grasp_cell._io import figure_png
from grasp_cell.cell import grading
from grasp_cell.cell.control import Trial

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "docs" / "img" / "trial.png"


def make_picture(out: Path = DEFAULT_OUT, obj: str = "o2", seed: int = 0, policy: str = "s5") -> Path:
    """Run one trial and write the two annotated images side by side as a PNG."""
    with Trial(obj) as t:
        rec = t.run(seed, policy, keep_images=True)
        view = t.side_view
    top = rec.images["top"]
    side = rec.images["side"][-1]
    labels = grading.segment_side(side, view)
    rows = np.flatnonzero((labels == grading.OBJECT).any(axis=1))
    fig = Figure(figsize=(9.0, 3.6), layout="constrained")
    ax_top, ax_side = fig.subplots(1, 2)
    ax_top.imshow(top, cmap="gray", vmin=0, vmax=255)
    if rec.p1_px is not None and rec.p2_px is not None:
        xs, ys = zip(rec.p1_px, rec.p2_px)
        ax_top.plot(xs, ys, "-", color="#ff9f1c", lw=1.5)
        ax_top.plot(xs, ys, "o", color="#ff9f1c", ms=6, mec="k")
    ax_top.set_title(f"top camera: {obj}, grasp points of {policy}", fontsize=9)
    ax_side.imshow(side)
    if rows.size:
        ax_side.axhline(rows[-1], color="#2ec4b6", lw=1.2, ls="--")
    height = "" if rec.min_height is None else f", measured height {1e3 * rec.min_height:.1f} mm"
    ax_side.set_title(f"side camera: grade {rec.grade:.0f}{height}", fontsize=9)
    for ax in (ax_top, ax_side):
        ax.set_axis_off()
    return figure_png(fig, out, dpi=80)


def main() -> None:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--object", default="o2")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(make_picture(args.out, args.object, args.seed))


if __name__ == "__main__":
    main()
