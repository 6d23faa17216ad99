"""Tables 1, 4 and 5 recomputed on physics grades, beside the mechanical model's and the paper's.

Input: the rows of a ``grasps.csv`` (:mod:`grasp_cell.benchmarks.physics`). Table 1 summarises each
strategy's cell grades (a grasp that could not be located, or found no safe draw, grades 0 as in
the cone study); Tables 4 and 5 run the study's own code (:func:`grasp_cell.study.tables.table4`,
:func:`~grasp_cell.study.tables.table5`) on the located s5 grasps' features and cell grades. The
mechanical model's column is the section 2 study itself (synthetic cones graded by Appendix A,
:class:`~grasp_cell.config.StudyConfig`); Table 1 also shows the Appendix A grade of the very
grasps the cell graded. Beyond the paper, (a1, a2, d9) is ranked among all 1140 triplets.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from scipy import stats

from grasp_cell._io import csv_text, write_atomic
from grasp_cell.config import StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping import features as feat
from grasp_cell.study import tables

__all__ = ["PhysicsTables", "WithinObjects", "compute_tables", "grasp_matrix", "model_tables",
           "table1_by_strategy", "triplet_rank", "within_objects", "write_physics_tables"]

PAPER_TRIPLET = ("a1", "a2", "d9")


def grasp_matrix(rows: Sequence[dict[str, Any]], strategy: str | None = "s5"
                 ) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]]]:
    """(features (n, 20), cell grades (n,), the rows) of the located grasps of ``strategy``
    (None: every strategy) whose 20 features are all defined."""
    keep = [r for r in rows if (strategy is None or r["strategy"] == strategy)
            and all(r[n] is not None for n in feat.FEATURE_NAMES)]
    f = np.array([[r[n] for n in feat.FEATURE_NAMES] for r in keep], float).reshape(-1, len(feat.FEATURE_NAMES))
    return f, np.array([r["grade"] for r in keep], float), keep


def table1_by_strategy(rows: Sequence[dict[str, Any]], key: str = "grade"
                       ) -> dict[str, tuple[float, ...]]:
    """Table 1 rows (mean, stdv, prob80..95) per strategy from column ``key`` (None -> 0)."""
    out = {}
    for s in sorted({r["strategy"] for r in rows}):
        g = np.array([r[key] or 0.0 for r in rows if r["strategy"] == s], float)
        if len(g) >= 2:
            out[s] = tables.summarize(g)
    return out


def triplet_rank(features: np.ndarray, grades: np.ndarray, triplet: tuple[str, ...] = PAPER_TRIPLET,
                 bins: int = 6, angle_bin: float | None = StudyConfig().angle_bin
                 ) -> tuple[int, int, float, tuple[tuple[str, ...], float]]:
    """Rank (1 = best) of ``triplet`` among all triplets of the 20 features by conditional
    average prediction; (rank, number of triplets, its prediction, (best triplet, prediction))."""
    b = tables.feature_bins(features, bins, angle_bin)
    names = feat.FEATURE_NAMES
    scores = {t: tables.prediction_quality(b[:, list(idx)], grades)
              for idx in itertools.combinations(range(len(names)), 3)
              for t in [tuple(names[i] for i in idx)]}
    order = sorted(scores, key=lambda t: (-scores[t], t))
    return order.index(triplet) + 1, len(order), scores[triplet], (order[0], scores[order[0]])


@dataclass(frozen=True)
class WithinObjects:
    """Conditional average prediction with the object as one more binning key."""

    object_only: float
    pairs: list[tuple[tuple[str, str], float]]  # every pair with the object, best first
    triplet: float  # object + a1 a2 d9
    best_triplet: tuple[tuple[str, ...], float]


def within_objects(features: np.ndarray, grades: np.ndarray, objects: Sequence[str],
                   pair_bins: int = 8, triplet_bins: int = 6,
                   angle_bin: float | None = StudyConfig().angle_bin) -> WithinObjects:
    """Table 5 within objects: pooled over objects, features that tell the objects apart (sizes
    in pixels, widths) predict the grade without saying where to grasp; with the object as a
    key they cannot. Every pair and triplet is binned as in :func:`tables.table5`."""
    codes = np.unique(np.asarray(objects), return_inverse=True)[1].reshape(-1, 1)
    pb = tables.feature_bins(features, pair_bins, angle_bin)
    tb = tables.feature_bins(features, triplet_bins, angle_bin)
    names = feat.FEATURE_NAMES

    def pq(b: np.ndarray, idx: Sequence[int]) -> float:
        return tables.prediction_quality(np.hstack([codes, b[:, list(idx)]]), grades)

    pairs = [((names[a], names[b]), pq(pb, (a, b))) for a, b in itertools.combinations(range(len(names)), 2)]
    pairs.sort(key=lambda r: (-r[1], r[0]))
    trip = {idx: pq(tb, idx) for idx in itertools.combinations(range(len(names)), 3)}
    best = max(trip, key=lambda idx: (trip[idx], tuple(-i for i in idx)))
    paper = cast(tuple[int, int, int], tuple(feat.INDEX[n] for n in PAPER_TRIPLET))
    return WithinObjects(tables.prediction_quality(codes, grades), pairs, trip[paper],
                         (tuple(names[i] for i in best), trip[best]))


@dataclass(frozen=True)
class PhysicsTables:
    """One column of the comparison: Table 1 rows, Table 4 results, Table 5, triplet rank."""

    label: str
    n_s5: int
    table1: dict[str, tuple[float, ...]]
    table4: tuple[list[tuple[str, float]], float, int]
    table5: tables.Table5
    triplet: tuple[int, int, float, tuple[tuple[str, ...], float]]
    within: WithinObjects | None = None  # physics only (every cone is its own object anyway)
    s5_vs_s4: dict[str, float] | None = None  # one-sided tests, physics only


def compute_tables(rows: Sequence[dict[str, Any]], study: StudyConfig = StudyConfig()) -> PhysicsTables:
    """Tables 1, 4, 5 and the triplet rank on the cell grades of ``rows``."""
    f, g, kept = grasp_matrix(rows, "s5")
    need = study.regression_max_vars + 2
    if len(g) < need or np.ptp(g) == 0:
        raise ConfigError(f"grasps.csv: {len(g)} located s5 grasps"
                          f"{' all of one grade' if len(g) >= need else ''}; Tables 4 and 5 need "
                          f"at least {need} with differing grades (raise --grasps)")
    t4 = tables.table4(f, g, study.regression_max_vars)
    t5 = tables.table5(f, g, study.pair_bins, study.triplet_bins, study.angle_bin)
    rank = triplet_rank(f, g, bins=study.triplet_bins, angle_bin=study.angle_bin)
    within = within_objects(f, g, [r["object"] for r in kept], study.pair_bins, study.triplet_bins,
                            study.angle_bin)
    grades = {s: np.array([r["grade"] for r in rows if r["strategy"] == s]) for s in ("s4", "s5")}
    test = None
    if len(grades["s4"]) >= 2 and len(grades["s5"]) >= 2:
        welch = stats.ttest_ind(grades["s5"], grades["s4"], equal_var=False, alternative="greater")
        mwu = stats.mannwhitneyu(grades["s5"], grades["s4"], alternative="greater")
        test = {"welch_t": float(welch.statistic), "welch_p": float(welch.pvalue),
                "mannwhitney_p": float(mwu.pvalue)}
    return PhysicsTables("physics", len(g), table1_by_strategy(rows), t4, t5, rank, within, test)


def model_tables(study: StudyConfig = StudyConfig()) -> PhysicsTables:
    """The same tables from the section 2 study on its cones (the mechanical model)."""
    objects = tables.prepare_objects(study)
    rows, _, sets = tables.table1(study, objects)
    s5 = sets["s5"]
    keep = ~np.isnan(s5.features).any(axis=1)
    f, g = s5.features[keep], s5.grade[keep]
    t4 = tables.table4(f, g, study.regression_max_vars)
    t5 = tables.table5(f, g, study.pair_bins, study.triplet_bins, study.angle_bin)
    rank = triplet_rank(f, g, bins=study.triplet_bins, angle_bin=study.angle_bin)
    return PhysicsTables("model", int(keep.sum()), rows, t4, t5, rank)


def _order(t1: Mapping[str, tuple[float, ...]]) -> str:
    return " < ".join(sorted(t1, key=lambda s: t1[s][0]))


def _table1_md(ph: PhysicsTables, same: dict[str, tuple[float, ...]], mo: PhysicsTables,
               counts: dict[str, int]) -> list[str]:
    cols = tables.TABLE1_COLUMNS[1:]
    lines = ["## Table 1: heuristic strategies", "",
             "Each cell: cell physics / Appendix A on the same grasps / model on the cones / paper.", "",
             "| strategy | grasps | " + " | ".join(cols) + " |", "|---|---|" + "---|" * len(cols)]
    for s, vals in ph.table1.items():
        a = same.get(s, (float("nan"),) * 6)
        m = mo.table1.get(s, (float("nan"),) * 6)
        p = tables.PAPER_TABLE1.get(s, ("",) * 6)
        cells = [f"{v:.0f} / {x:.0f} / {y:.0f} / {z}" for v, x, y, z in zip(vals, a, m, p)]
        lines.append(f"| {s} | {counts[s]} | " + " | ".join(cells) + " |")
    paper = {k: v for k, v in tables.PAPER_TABLE1.items() if k in ph.table1}
    lines += ["", f"Order by mean grade: physics {_order(ph.table1)}; model {_order(mo.table1)}; "
              f"paper {_order(paper)}.", ""]
    if ph.s5_vs_s4 is not None:
        t = ph.s5_vs_s4
        lines += [f"Physics s5 against s4, one-sided (s5 > s4): Welch t = {t['welch_t']:.2f}, "
                  f"p = {t['welch_p']:.3g}; Mann-Whitney p = {t['mannwhitney_p']:.3g}. Paper: "
                  "p < 0.01.", ""]
    return lines


def _table4_md(ph: PhysicsTables, mo: PhysicsTables) -> list[str]:
    (pr, pfull, _), (mr, mfull, _) = ph.table4, mo.table4
    lines = ["## Table 4: multivariate regression (forward selection with switching, MAXR)", "",
             f"s5 grasps: physics {ph.n_s5}, model {mo.n_s5}, paper 2000.", "",
             "| variables | physics | R^2 | model | R^2 | paper | R^2 |", "|---|---|---|---|---|---|---|"]
    for k in range(max(len(pr), len(mr))):
        a = pr[k] if k < len(pr) else ("", float("nan"))
        b = mr[k] if k < len(mr) else ("", float("nan"))
        c = tables.PAPER_TABLE4[k] if k < len(tables.PAPER_TABLE4) else ("", "")
        lines.append(f"| {k + 1} | {a[0]} | {a[1]:.3f} | {b[0]} | {b[1]:.3f} | {c[0]} | {c[1]} |")
    lines += [f"| full | | {pfull:.3f} | | {mfull:.3f} | 57 params | {tables.PAPER_FULL_R2} |", "",
              f"First regressor: physics {pr[0][0]}, model {mr[0][0]}, paper "
              f"{tables.PAPER_TABLE4[0][0]}.", ""]
    return lines


def _table5_md(ph: PhysicsTables, mo: PhysicsTables) -> list[str]:
    lines = ["## Table 5: conditional average prediction", "",
             "| rank | physics pair | prediction | model pair | prediction | paper pair | prediction |",
             "|---|---|---|---|---|---|---|"]
    for k in range(10):
        (a, qa), (b, qb) = ph.table5.pairs[k], mo.table5.pairs[k]
        c = tables.PAPER_TABLE5[k] if k < len(tables.PAPER_TABLE5) else (("", ""), "")
        lines.append(f"| {k + 1} | {' '.join(a)} | {qa:.3f} | {' '.join(b)} | {qb:.3f} | "
                     f"{' '.join(c[0])} | {c[1]} |")
    pp, mp = dict(ph.table5.pairs), dict(mo.table5.pairs)
    lines.append(f"| paper's best | a2 d9 | {pp[('a2', 'd9')]:.3f} | a2 d9 | {mp[('a2', 'd9')]:.3f} "
                 f"| a2 d9 | 0.95 |")
    lines += ["", f"Average over pairs: physics {ph.table5.pair_mean:.3f}, model "
              f"{mo.table5.pair_mean:.3f}, paper {tables.PAPER_PAIR_MEAN}.", ""]
    for t in (ph, mo):
        rank, n, q, (best, bq) = t.triplet
        lines.append(f"- {t.label}: a1 a2 d9 predicts {q:.3f}, rank {rank} of {n} triplets "
                     f"(best {' '.join(best)}: {bq:.3f}).")
    lines += [f"- paper: a1 a2 d9 predicts {tables.PAPER_TRIPLET}.", ""]
    if ph.within:
        w = ph.within
        rank = [p for p, _ in w.pairs].index(("a2", "d9")) + 1
        share = lambda v: (v - w.object_only) / (1 - w.object_only)  # noqa: E731
        top = ", ".join(f"{' '.join(p)} {q:.3f}" for p, q in w.pairs[:3])
        lines += ["Within objects (physics): the object is one more binning key; in brackets the "
                  "share of the variance left after the object that the features explain. "
                  "In-sample like Table 5, with fewer grasps per cell.", "",
                  f"- object alone: {w.object_only:.3f}",
                  f"- object + a pair, average over pairs: {np.mean([q for _, q in w.pairs]):.3f}; "
                  f"best pairs: {top}",
                  f"- object + a2 d9: {dict(w.pairs)[('a2', 'd9')]:.3f} "
                  f"({share(dict(w.pairs)[('a2', 'd9')]):.3f}), rank {rank} of {len(w.pairs)} pairs",
                  f"- object + a1 a2 d9: {w.triplet:.3f} ({share(w.triplet):.3f}); best triplet "
                  f"{' '.join(w.best_triplet[0])}: {w.best_triplet[1]:.3f}", ""]
    return lines


def write_physics_tables(out: str | Path, rows: Sequence[dict[str, Any]], ph: PhysicsTables,
                         mo: PhysicsTables, study: StudyConfig = StudyConfig()) -> list[Path]:
    """physics_tables.md (the comparison), table1.csv and the study's table4/5 files for the
    physics grades in ``out/physics`` and for the model in ``out/model``."""
    out = Path(out)
    same = table1_by_strategy(rows, "model_grade")
    counts = {s: sum(r["strategy"] == s for r in rows) for s in ph.table1}
    objs = sorted({r["object"] for r in rows})
    lines = ["# The section 2 study graded by physics", "",
             f"{len(rows)} grasps graded in the MuJoCo cell on {len(objs)} objects "
             f"({', '.join(objs)}).", ""]
    lines += _table1_md(ph, same, mo, counts) + _table4_md(ph, mo) + _table5_md(ph, mo)
    paths = [write_atomic(out / "physics_tables.md", "\n".join(lines))]
    paths.append(write_atomic(out / "table1.csv", csv_text([
        ("grades", *tables.TABLE1_COLUMNS),
        *((label, s, *(f"{v:.2f}" for v in vals)) for label, t1 in
          (("physics", ph.table1), ("appendix_a_same_grasps", same), ("model", mo.table1))
          for s, vals in t1.items())], "\n")))
    for t in (ph, mo):
        rows4, full, rank = t.table4
        paths += tables.write_table4(out / t.label, rows4, full, rank, t.n_s5)
        paths += tables.write_table5(out / t.label, t.table5, t.n_s5, study.pair_bins,
                                     study.triplet_bins, study.angle_bin)
    return paths
