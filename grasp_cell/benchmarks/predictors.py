"""A benchmark of grasp-quality predictors on physics-graded grasps (``grasp-cell study predictors``).

Every grasp of a ``grasps.csv`` (:mod:`grasp_cell.benchmarks.physics`) that the cell actually tried
(located, with its 20 features, not refused as unsafe) is scored by each predictor:

``appendix_a``     the section 2 mechanical model's grade of the grasp (Appendix A);
``learned``        the paper's learned knowledge from a memory file (section 5.3, Table 3): out of
                   the learned ranges 0, else the matched stored grasp's average grade, else (in
                   range, no match) the memory's mean stored grade;
``force_closure``  1 when two soft-finger contacts with the pads' friction are in force closure;
``epsilon``        the Ferrari-Canny epsilon of those contacts (:mod:`grasp_cell.benchmarks.quality`);
``gravity_margin`` the disturbance [N] still resisted on top of gravity with the pads' squeeze;
``knn_a1_a2_d9``   k-nearest-neighbour regression on standardised (a1, a2, d9), cross-validated
                   (each grasp predicted by a model that never saw it): the learned upper reference.

For success (grade >= ``PhysicsStudyConfig.success_grade``) each gets the ROC-AUC (Mann-Whitney
U / n1 n0), for the grade the Spearman correlation, both with percentile-bootstrap 95 % CIs, and
the success rate of its top 10 % grasps (ties at the cut shared in proportion); for all grasps
and for the light and heavy objects (section 5.1) apart.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from matplotlib.figure import Figure
from scipy import stats
from scipy.spatial import cKDTree

from grasp_cell._io import csv_text, figure_png, write_atomic
from grasp_cell.benchmarks import quality
from grasp_cell.benchmarks.physics import read_grasps
from grasp_cell.cell.objects import lookup as objects_mod
from grasp_cell.cell.objects.sets import ObjectRef
from grasp_cell.cell.workcell import Workcell
from grasp_cell.config import MechanicsConfig, PhysicsStudyConfig, QualityConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping.learner.memory import Memory
from grasp_cell.study.compare import judge

__all__ = ["PREDICTORS", "Metrics", "analytic_scores", "evaluate", "knn_cv", "learned_scores",
           "run_predictors", "scored_rows", "top_precision"]

PREDICTORS = ("appendix_a", "learned", "force_closure", "epsilon", "gravity_margin", "knn_a1_a2_d9")
_QUALITY = ("a1", "a2", "d9")


def scored_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The grasps the cell tried: located, all three quality parameters defined, not refused."""
    return [r for r in rows if all(r[k] is not None for k in _QUALITY)
            and r["line1_x"] is not None and not (r["reason"] or "").startswith("unsafe")]


def learned_scores(memory: Memory, q: np.ndarray) -> np.ndarray:
    """The learned knowledge's score of each (a1, a2, d9) row (see the module docstring)."""
    grades = [e.average for e in memory.examples] if memory.examples else [0.0]
    prior = float(np.mean(grades))
    out = np.empty(len(q))
    for i, row in enumerate(q):
        j = judge(memory, cast(tuple[float, float, float], tuple(map(float, row))))
        out[i] = 0.0 if not j.acceptable else (prior if j.learned_grade is None else j.learned_grade)
    return out


def knn_cv(x: np.ndarray, y: np.ndarray, k: int, folds: int, rng: np.random.Generator) -> np.ndarray:
    """Out-of-fold k-NN predictions (mean of the k nearest grades) on standardised ``x``."""
    z = (x - x.mean(axis=0)) / np.where(x.std(axis=0) > 0, x.std(axis=0), 1.0)
    fold = rng.permutation(len(y)) % folds
    out = np.empty(len(y))
    for f in range(folds):
        test, train = fold == f, fold != f
        kk = min(k, int(train.sum()))
        _, idx = cKDTree(z[train]).query(z[test], k=kk)
        out[test] = y[train][np.asarray(idx).reshape(int(test.sum()), kk)].mean(axis=1)
    return out


def _geometries(refs: Sequence[ObjectRef]) -> dict[str, quality.ObjectGeometry]:
    out = {}
    for r in refs:
        spec = objects_mod.get_object(r.source, mass=r.mass, scale=r.scale)
        out[r.name] = quality.ObjectGeometry.from_spec(spec)
    return out


def analytic_scores(rows: Sequence[dict[str, Any]], refs: Sequence[ObjectRef],
                    config: QualityConfig = QualityConfig(), g: float = MechanicsConfig().g
                    ) -> dict[str, np.ndarray]:
    """Force closure, epsilon and gravity margin of every row, from the object's mesh at its pose
    and the pads of the compiled cell."""
    with Workcell(None) as cell:
        pads = quality.ContactModel.from_cell(cell.model, cell.geometry)
    geoms = _geometries(refs)
    fc, eps, margin = (np.zeros(len(rows)) for _ in range(3))
    for i, r in enumerate(rows):
        geom = geoms.get(r["object"])
        if geom is None:
            raise ConfigError(f"grasps.csv: object {r['object']!r} is not in the study's run.json")
        if r["contact_z"] is None:  # the pads pass above or below the object: no contact
            fc[i], eps[i], margin[i] = 0.0, 0.0, -math.inf
            continue
        qual = quality.grasp_quality(
            geom, np.array([r["obj_x"], r["obj_y"], r["obj_z"]]),
            np.array([r["obj_qw"], r["obj_qx"], r["obj_qy"], r["obj_qz"]]),
            np.array([r["line1_x"], r["line1_y"]]), np.array([r["line2_x"], r["line2_y"]]),
            pads, g, config)
        fc[i], eps[i], margin[i] = float(qual.force_closure), qual.epsilon, qual.margin_n
    # a line that misses the object resists nothing: below every real margin, still finite
    margin[~np.isfinite(margin)] = np.min(margin[np.isfinite(margin)], initial=0.0) - 1.0
    return {"force_closure": fc, "epsilon": eps, "gravity_margin": margin}


# ---- metrics ------------------------------------------------------------------------------------


def _auc(score: np.ndarray, success: np.ndarray) -> float:
    pos, neg = score[success], score[~success]
    if len(pos) == 0 or len(neg) == 0:
        return math.nan
    return float(stats.mannwhitneyu(pos, neg).statistic) / (len(pos) * len(neg))


def _spearman(score: np.ndarray, grade: np.ndarray) -> float:
    if np.ptp(score) == 0 or np.ptp(grade) == 0:
        return math.nan
    return float(stats.spearmanr(score, grade).statistic)


def top_precision(score: np.ndarray, success: np.ndarray, fraction: float) -> float:
    """Success rate of the top ``fraction`` by score; grasps tied at the cut count in proportion."""
    n = len(score)
    k = max(1, math.ceil(fraction * n))
    cut = np.sort(score)[::-1][k - 1]
    above, at = score > cut, score == cut
    return float((success[above].sum() + (k - above.sum()) * success[at].mean()) / k)


@dataclass(frozen=True)
class Metrics:
    """One predictor on one class of grasps: estimates and bootstrap 95 % intervals."""

    n: int
    successes: int
    auc: float
    auc_ci: tuple[float, float]
    spearman: float
    spearman_ci: tuple[float, float]
    top_precision: float
    base_rate: float


def evaluate(score: np.ndarray, grade: np.ndarray, success_grade: float, rng: np.random.Generator,
             resamples: int, fraction: float) -> Metrics:
    """AUC (success) and Spearman (grade) with percentile-bootstrap CIs, top-fraction precision."""
    success = grade >= success_grade
    boot_a, boot_s = [], []
    for _ in range(resamples):
        i = rng.integers(0, len(score), len(score))
        boot_a.append(_auc(score[i], success[i]))
        boot_s.append(_spearman(score[i], grade[i]))

    def ci(v: list[float]) -> tuple[float, float]:
        fin = np.asarray(v)[np.isfinite(v)]
        lo, hi = (math.nan, math.nan) if len(fin) == 0 else map(float, np.percentile(fin, [2.5, 97.5]))
        return lo, hi

    return Metrics(len(score), int(success.sum()), _auc(score, success), ci(boot_a),
                   _spearman(score, grade), ci(boot_s), top_precision(score, success, fraction),
                   float(success.mean()))


def _roc(score: np.ndarray, success: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(-score, kind="stable")
    s, y = score[order], success[order]
    last = np.r_[np.nonzero(np.diff(s))[0], len(s) - 1]  # one point per distinct threshold
    tp, fp = np.cumsum(y)[last], np.cumsum(~y)[last]
    return np.r_[0, fp / max(1, (~y).sum())], np.r_[0, tp / max(1, y.sum())]


def _figure(scores: dict[str, np.ndarray], grade: np.ndarray, classes: dict[str, np.ndarray],
            success_grade: float, path: Path) -> Path:
    fig = Figure(figsize=(4.2 * len(classes), 4.2))
    for k, (label, sel) in enumerate(classes.items()):
        ax = fig.add_subplot(1, len(classes), k + 1)
        for name, s in scores.items():
            if sel.sum() and 0 < (grade[sel] >= success_grade).sum() < sel.sum():
                fpr, tpr = _roc(s[sel], grade[sel] >= success_grade)
                ax.plot(fpr, tpr, label=name, lw=1.2)
        ax.plot([0, 1], [0, 1], color="0.6", lw=0.8, ls="--")
        ax.set(title=f"{label} ({int(sel.sum())} grasps)", xlabel="false positive rate",
               ylabel="true positive rate", xlim=(0, 1), ylim=(0, 1), aspect="equal")
        if k == 0:
            ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"success = grade >= {success_grade:g}, physics-graded grasps")
    fig.tight_layout(rect=(0, 0, 1, 0.94))  # room for the suptitle
    return figure_png(fig, path, dpi=110)


# ---- the command ------------------------------------------------------------------------------


def _read_run(grasps_csv: Path) -> tuple[tuple[ObjectRef, ...], PhysicsStudyConfig]:
    run = grasps_csv.parent / "run.json"
    if not run.is_file():
        raise ConfigError(f"{run}: missing; predictors need the study's run.json beside grasps.csv")
    data = json.loads(run.read_text(encoding="utf-8"))
    try:
        refs = tuple(ObjectRef(**o) for o in data["objects"])
        study = PhysicsStudyConfig(**{**data["study"], "strategies": tuple(data["study"]["strategies"])})
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{run}: not a physics study's run.json ({exc})") from None
    return refs, study


def run_predictors(grasps_csv: str | Path, out: str | Path, memory: str | Path | None = None,
                   config: QualityConfig = QualityConfig()) -> dict[str, dict[str, Metrics]]:
    """Score every tried grasp of ``grasps_csv`` by each predictor; write scores.csv,
    predictors.csv, predictors.md and roc.png into ``out``. Returns ``metrics[class][predictor]``."""
    grasps_csv, out = Path(grasps_csv), Path(out)
    refs, study = _read_run(grasps_csv)
    rows = scored_rows(read_grasps(grasps_csv))
    if len(rows) < config.cv_folds:
        raise ConfigError(f"{grasps_csv}: {len(rows)} tried grasps; the benchmark needs at least "
                          f"{config.cv_folds}")
    grade = np.array([r["grade"] for r in rows])
    q = np.array([[r[k] for k in _QUALITY] for r in rows])
    rng = np.random.default_rng([study.seed, 12])
    scores = {"appendix_a": np.array([r["model_grade"] for r in rows])}
    if memory is not None:
        scores["learned"] = learned_scores(Memory.load(memory), q)
    scores.update(analytic_scores(rows, refs, config))
    scores["knn_a1_a2_d9"] = knn_cv(q, grade, config.knn_neighbours, config.cv_folds, rng)
    light = np.array([r["mass_kg"] < study.light_mass_kg for r in rows])
    classes = {"all": np.ones(len(rows), bool), "light": light, "heavy": ~light}
    metrics = {c: {n: evaluate(s[sel], grade[sel], study.success_grade, rng, config.bootstrap,
                               config.top_fraction)
                   for n, s in scores.items()} for c, sel in classes.items() if sel.sum() >= 2}
    _write(out, rows, scores, metrics, study, memory)
    _figure(scores, grade, classes, study.success_grade, out / "roc.png")
    return metrics


def _write(out: Path, rows: Sequence[dict[str, Any]], scores: dict[str, np.ndarray],
           metrics: dict[str, dict[str, Metrics]], study: PhysicsStudyConfig,
           memory: str | Path | None) -> None:
    names = list(scores)
    write_atomic(out / "scores.csv", csv_text([
        ("seed_index", "strategy", "object", "grasp", "grade", *names),
        *((r["seed_index"], r["strategy"], r["object"], r["grasp"], repr(r["grade"]),
           *(repr(float(scores[n][i])) for n in names)) for i, r in enumerate(rows))], "\n"))
    f = lambda v: "" if not math.isfinite(v) else f"{v:.3f}"  # noqa: E731
    write_atomic(out / "predictors.csv", csv_text([
        ("class", "predictor", "grasps", "successes", "auc", "auc_lo", "auc_hi", "spearman",
         "spearman_lo", "spearman_hi", "top10_precision", "base_rate"),
        *((c, n, m.n, m.successes, f(m.auc), f(m.auc_ci[0]), f(m.auc_ci[1]), f(m.spearman),
           f(m.spearman_ci[0]), f(m.spearman_ci[1]), f(m.top_precision), f(m.base_rate))
          for c, ms in metrics.items() for n, m in ms.items())], "\n"))
    lines = ["# Grasp-quality predictors on physics-graded grasps", "",
             f"Success: grade >= {study.success_grade:g}. Light objects: mass < "
             f"{study.light_mass_kg * 1e3:g} g. 95 % CIs: percentile bootstrap. "
             f"Learned knowledge: {memory if memory is not None else 'no --memory given'}.", ""]
    for c, ms in metrics.items():
        first = next(iter(ms.values()))
        lines += [f"## {c}: {first.n} grasps, {first.successes} successes "
                  f"(base rate {100 * first.base_rate:.0f} %)", "",
                  "| predictor | ROC-AUC (95 % CI) | Spearman (95 % CI) | top-10 % precision |",
                  "|---|---|---|---|"]
        for n, m in ms.items():
            lines.append(f"| {n} | {f(m.auc)} ({f(m.auc_ci[0])}-{f(m.auc_ci[1])}) | {f(m.spearman)} "
                         f"({f(m.spearman_ci[0])}-{f(m.spearman_ci[1])}) | "
                         f"{100 * m.top_precision:.0f} % |")
        lines.append("")
    write_atomic(out / "predictors.md", "\n".join(lines))

