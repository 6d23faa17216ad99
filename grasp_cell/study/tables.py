"""The section 2 study: Table 1 (strategies), Table 4 (regression) and Table 5 (conditional
average prediction), with the paper's values beside ours.

Pipeline: seeded random cones -> their top images -> vision.analyse (segmentation, centre,
axis, boundary, normals) -> a strategy chooses grasps -> the 20 features, the Appendix B safety
checks (an unsafe grasp grades 0 when ``StudyConfig.apply_safety``) and the Appendix A grade.

Random streams: the cones come from ``default_rng([seed, 0])``, strategy s_k's draws from
``default_rng([seed, 1, k])``, so one strategy's draws do not depend on which others are run.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy import stats
from scipy.optimize import minimize

from grasp_cell import vision
from grasp_cell._io import csv_text, write_atomic
from grasp_cell.config import MechanicsConfig, StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.grasping import features as feat
from grasp_cell.grasping import safety, strategies
from grasp_cell.grasping.strategies import Failure
from grasp_cell.study import cones as cones_mod
from grasp_cell.study import mechanics
from grasp_cell.vision import Silhouette

#: Table 1 of the paper: mean, stdv, prob80, prob85, prob90, prob95 per strategy.
PAPER_TABLE1 = {
    "s1": (8, 21, 2, 2, 1, 0),
    "s2": (42, 35, 17, 11, 6, 2),
    "s3": (53, 34, 26, 18, 10, 4),
    "s4": (67, 31, 46, 35, 21, 9),
    "s5": (70, 32, 57, 45, 30, 14),
}
#: Table 4 of the paper: (added parameter, accumulated R^2); full model R^2 = 0.82 (57 params).
PAPER_TABLE4 = (("a2^2", 0.633), ("d1", 0.715), ("a7^2", 0.735), ("a2^3", 0.746), ("a1^2", 0.751))
PAPER_FULL_R2 = 0.82
#: Table 5 of the paper: best pairs; average over pairs 0.443; triplet a1, a2, d9: 0.97.
PAPER_TABLE5 = (
    (("a2", "d9"), 0.95), (("a2", "a5"), 0.94), (("a2", "d8"), 0.94), (("a2", "d1"), 0.93),
)
PAPER_PAIR_MEAN = 0.443
PAPER_TRIPLET = 0.97
TABLE1_COLUMNS = ("strategy", "mean", "stdv", "prob80", "prob85", "prob90", "prob95")


@dataclass(frozen=True)
class StudyObject:
    """One cone with its analysed silhouette and reconstructed mass properties."""

    cone: cones_mod.Cone
    sil: Silhouette
    props: mechanics.MassProperties


@dataclass(frozen=True)
class GraspSet:
    """Grasps of one strategy over all objects, with features and grades."""

    strategy: str
    object_index: np.ndarray  # (n,) int
    i1: np.ndarray
    i2: np.ndarray
    f1: np.ndarray  # px, NaN where unused
    f2: np.ndarray  # rad, NaN where unused
    features: np.ndarray  # (n, 20), columns features.FEATURE_NAMES
    safety: np.ndarray  # (n,) safety reason codes, -1 where no grasp was located
    torque: np.ndarray  # (n,) rotation torque M g |R| [N m], NaN where not located
    grade: np.ndarray  # (n,) 0..100
    failures: int  # objects x grasps for which no grasp could be located (graded 0)


def study_cones(config: StudyConfig = StudyConfig()) -> list[cones_mod.Cone]:
    """The study's random cones (Table 1 and Figure 3 draw the same ones: one seeded stream)."""
    return cones_mod.random_cones(config.objects, np.random.default_rng([config.seed, 0]), config.cones)


def prepare_objects(config: StudyConfig = StudyConfig()) -> list[StudyObject]:
    """The study's cones, analysed by vision, with their mass properties."""

    out = []
    for cone in study_cones(config):
        sil = vision.analyse(cone.image)
        props = mechanics.mass_properties(sil.mask, sil.center, sil.axis, config.cones.m_per_px,
                                          config.mechanics)
        out.append(StudyObject(cone, sil, props))
    return out


def run_strategy(
    objects: list[StudyObject], name: str, config: StudyConfig = StudyConfig()
) -> GraspSet:
    """``grasps_per_object`` grasps of strategy ``name`` on every object, graded."""
    k = int(name[1:]) if name[1:].isdigit() else sum(map(ord, name))
    rng = np.random.default_rng([config.seed, 1, k])
    strategy = strategies.get_strategy(name, config.strategies)
    m_per_px = config.cones.m_per_px
    parts = []
    failures = 0
    for j, obj in enumerate(objects):
        sil = obj.sil
        chosen = [strategy.choose(sil, rng) for _ in range(config.grasps_per_object)]
        ok = [g for g in chosen if not isinstance(g, Failure)]
        failures += len(chosen) - len(ok)
        n = len(ok)
        i1 = np.array([g.i1 for g in ok], np.int64)
        i2 = np.array([g.i2 for g in ok], np.int64)
        pts = sil.boundary.astype(float)
        f = feat.compute(pts[i1], pts[i2], sil.normals[i1], sil.normals[i2], sil.center, sil.axis,
                         sil.h1, sil.h2) if n else np.empty((0, len(feat.FEATURE_NAMES)))
        codes = (safety.check_batch(sil.mask, pts[i1], pts[i2], m_per_px, config.safety) if n
                 else np.empty(0, np.int64))
        torque = (mechanics.rotation_torque(obj.props, pts[i1], pts[i2], m_per_px, config.mechanics)
                  if n else np.empty(0))
        grade = mechanics.grade(f[:, 0], f[:, 1], torque, config.mechanics) if n else np.empty(0)
        if config.apply_safety:
            grade = np.where(codes == safety.OK, grade, 0.0)
        # A grasp that could not be located is a failed trial: grade 0, no features.
        nf = len(chosen) - n
        parts.append((
            np.full(len(chosen), j), np.concatenate([i1, np.full(nf, -1)]),
            np.concatenate([i2, np.full(nf, -1)]),
            np.concatenate([[g.f1 for g in ok], np.full(nf, np.nan)]),
            np.concatenate([[g.f2 for g in ok], np.full(nf, np.nan)]),
            np.vstack([f, np.full((nf, f.shape[1]), np.nan)]),
            np.concatenate([codes, np.full(nf, -1)]), np.concatenate([torque, np.full(nf, np.nan)]),
            np.concatenate([grade, np.zeros(nf)]),
        ))
    cols = [np.concatenate([p[c] for p in parts]) for c in range(9)]
    object_index, i1s, i2s, f1s, f2s, feats, codes_all, torques, grades = cols
    return GraspSet(name, object_index, i1s, i2s, f1s, f2s, feats, codes_all, torques, grades, failures)


def summarize(grades: np.ndarray) -> tuple[float, ...]:
    """(mean, stdv, prob80, prob85, prob90, prob95) with prob in percent (grade >= xx)."""
    g = np.asarray(grades, float)
    return (float(g.mean()), float(g.std(ddof=1)),
            *(100.0 * float((g >= t).mean()) for t in (80, 85, 90, 95)))


def table1(config: StudyConfig = StudyConfig(), objects: list[StudyObject] | None = None
           ) -> tuple[dict[str, tuple[float, ...]], dict[str, float], dict[str, GraspSet]]:
    """Table 1 rows by strategy, the s5-vs-s4 test (Welch one-sided t and Mann-Whitney U)."""
    objects = prepare_objects(config) if objects is None else objects
    sets = {name: run_strategy(objects, name, config) for name in strategies.STRATEGIES}
    rows = {name: summarize(s.grade) for name, s in sets.items()}
    g4, g5 = sets["s4"].grade, sets["s5"].grade
    welch = stats.ttest_ind(g5, g4, equal_var=False, alternative="greater")
    mwu = stats.mannwhitneyu(g5, g4, alternative="greater")
    test = {"welch_t": float(welch.statistic), "welch_p": float(welch.pvalue),
            "mannwhitney_u": float(mwu.statistic), "mannwhitney_p": float(mwu.pvalue)}
    return rows, test, sets


def table1_fit(rows: dict[str, tuple[float, ...]]) -> float:
    """RMS difference [grade points / percent] between our Table 1 and the paper's (30 cells)."""
    d = [a - b for n, p in PAPER_TABLE1.items() for a, b in zip(rows[n], p)]
    return float(np.sqrt(np.mean(np.square(d))))


def calibrate_mechanics(
    sets: dict[str, GraspSet], config: StudyConfig = StudyConfig()
) -> tuple[MechanicsConfig, float]:
    """Fit k_mus_force and sigma (best = 2 k_mus_force, mu kept) so that Table 1 from the
    given grasps comes closest to the paper's (least squares over the 30 cells, Nelder-Mead on
    the logarithms). Returns the fitted section and its :func:`table1_fit`. The torques do not
    depend on these parameters, so the grasps are graded again, not redrawn."""

    def rows_for(x: np.ndarray) -> dict[str, tuple[float, ...]]:
        k, sigma = float(np.exp(x[0])), float(np.exp(x[1]))
        m = replace(config.mechanics, k_mus_force=k, best=2 * k, sigma=sigma)
        out = {}
        for name, s in sets.items():
            torque = np.nan_to_num(s.torque, nan=np.inf)
            g = mechanics.grade(s.features[:, 0], s.features[:, 1], torque, m)
            if config.apply_safety:
                g = np.where(s.safety == safety.OK, g, 0.0)
            out[name] = summarize(np.where(s.safety >= 0, g, 0.0))
        return out

    x0 = np.log([config.mechanics.k_mus_force, config.mechanics.sigma])
    res = minimize(lambda x: table1_fit(rows_for(x)), x0, method="Nelder-Mead",
                   options={"xatol": 1e-4, "fatol": 1e-4, "maxiter": 400})
    k, sigma = float(np.exp(res.x[0])), float(np.exp(res.x[1]))
    fitted = replace(config.mechanics, k_mus_force=k, best=2 * k, sigma=sigma)
    return fitted, table1_fit(rows_for(res.x))


# ---- Table 4: forward selection maximising R^2 (SAS REG MAXR-like) ------------------------------


def design_matrix(features: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """x, x^2, x^3 of every feature, each standardised; returns (n, 60) and names."""
    cols, names = [], []
    for j, name in enumerate(feat.FEATURE_NAMES):
        x = features[:, j]
        for p in (1, 2, 3):
            c = x**p
            sd = c.std()
            cols.append((c - c.mean()) / (sd if sd > 0 else 1.0))
            names.append(name if p == 1 else f"{name}^{p}")
    return np.stack(cols, axis=1), names


def r_squared(X: np.ndarray, y: np.ndarray, cols: list[int] | tuple[int, ...]) -> float:
    """R^2 of the least-squares fit of y on an intercept and the columns ``cols`` of X."""
    yc = y - y.mean()
    sst = float(yc @ yc)
    if not cols:
        return 0.0
    A = X[:, list(cols)]
    coef, *_ = np.linalg.lstsq(A, yc, rcond=None)
    res = yc - A @ coef
    return 1.0 - float(res @ res) / sst


def maxr(X: np.ndarray, y: np.ndarray, max_vars: int) -> list[tuple[list[int], float]]:
    """Best model of each size 1..max_vars: forward step, then switches while R^2 improves."""
    model: list[int] = []
    out = []
    p = X.shape[1]
    for _ in range(max_vars):
        cand = [c for c in range(p) if c not in model]
        best = max(cand, key=lambda c: r_squared(X, y, model + [c]))
        model = model + [best]
        r2 = r_squared(X, y, model)
        improved = True
        while improved:
            improved = False
            for pos in range(len(model)):
                for c in range(p):
                    if c in model:
                        continue
                    trial = model[:pos] + [c] + model[pos + 1:]
                    r = r_squared(X, y, trial)
                    if r > r2 + 1e-12:
                        model, r2, improved = trial, r, True
        out.append((list(model), r2))
    return out


def table4(features: np.ndarray, grades: np.ndarray, max_vars: int = 9
           ) -> tuple[list[tuple[str, float]], float, int]:
    """Rows (parameter added, accumulated R^2) for 1..max_vars, the full R^2 and its rank."""
    keep = ~np.isnan(features).any(axis=1)
    X, names = design_matrix(features[keep])
    y = np.asarray(grades, float)[keep]
    models = maxr(X, y, max_vars)
    rows, prev = [], []
    for cols, r2 in models:
        added = [c for c in cols if c not in prev]
        label = names[added[0]] if len(added) == 1 else "+".join(names[c] for c in added)
        # With switching the best k-model need not contain the best (k-1)-model: show all new.
        rows.append((label, r2))
        prev = cols
    full = r_squared(X, y, list(range(X.shape[1])))
    rank = int(np.linalg.matrix_rank(X))
    return rows, full, rank


# ---- Table 5: conditional average prediction ----------------------------------------------------


def quantile_bins(x: np.ndarray, bins: int) -> np.ndarray:
    """Equal-frequency bin index 0..bins-1 of every value of ``x``."""
    edges = np.quantile(x, np.linspace(0, 1, bins + 1)[1:-1])
    return np.searchsorted(edges, x, side="right")


def feature_bins(features: np.ndarray, bins: int, angle_bin: float | None) -> np.ndarray:
    """(n, 20) bin index per feature: angles (a*) in fixed ``angle_bin`` [rad] bins with edges
    on its multiples (or equal-frequency when None), distances (d*) in ``bins`` quantile bins."""
    out = np.empty(features.shape, np.int64)
    for j, name in enumerate(feat.FEATURE_NAMES):
        x = features[:, j]
        if name.startswith("a") and angle_bin is not None:
            out[:, j] = np.floor(x / angle_bin).astype(np.int64)
        else:
            out[:, j] = quantile_bins(x, bins)
    return out


def prediction_quality(binned: np.ndarray, y: np.ndarray) -> float:
    """1 - SSE/SST with the bins' mean grade as prediction; ``binned`` (n, k) bin indices."""
    cell = np.unique(binned, axis=0, return_inverse=True)[1].ravel()
    count = np.bincount(cell)
    mean = np.bincount(cell, y) / count
    res = y - mean[cell]
    yc = y - y.mean()
    return 1.0 - float(res @ res) / float(yc @ yc)


@dataclass(frozen=True)
class Table5:
    """Conditional average prediction results."""

    pairs: list[tuple[tuple[str, str], float]]  # every pair, best first
    pair_mean: float
    triplets: list[tuple[tuple[str, ...], float]]  # best first
    quantile_only: dict[str, float]  # sensitivity: the same with every feature in quantile bins


def table5(features: np.ndarray, grades: np.ndarray, pair_bins: int = 8, triplet_bins: int = 6,
           angle_bin: float | None = math.radians(10)) -> Table5:
    """Every pair's prediction, the pairs' average, and triplets with a1, a2 or d9: (a1, a2, d9),
    the best pair plus each other feature, and (a2, d9) plus each other feature."""
    keep = ~np.isnan(features).any(axis=1)
    F, y = features[keep], np.asarray(grades, float)[keep]
    names = feat.FEATURE_NAMES
    ia = feat.INDEX
    pb = feature_bins(F, pair_bins, angle_bin)
    tb = feature_bins(F, triplet_bins, angle_bin)
    pairs = [((names[a], names[b]), prediction_quality(pb[:, [a, b]], y))
             for a, b in itertools.combinations(range(len(names)), 2)]
    pairs.sort(key=lambda r: (-r[1], r[0]))
    mean = float(np.mean([q for _, q in pairs]))
    triplets: set[tuple[str, ...]] = {("a1", "a2", "d9")}
    for base in (pairs[0][0], ("a2", "d9")):
        for n in names:
            if n not in base:
                triplets.add(tuple(sorted((*base, n), key=ia.__getitem__)))
    trip = [(t, prediction_quality(tb[:, [ia[n] for n in t]], y)) for t in triplets]
    trip.sort(key=lambda r: (-r[1], r[0]))
    qp, qt = feature_bins(F, pair_bins, None), feature_bins(F, triplet_bins, None)
    best_a, best_b = pairs[0][0]
    quantile_only = {
        f"{best_a} {best_b}": prediction_quality(qp[:, [ia[best_a], ia[best_b]]], y),
        "a2 d9": prediction_quality(qp[:, [ia["a2"], ia["d9"]]], y),
        "a1 a2 d9": prediction_quality(qt[:, [ia["a1"], ia["a2"], ia["d9"]]], y),
    }
    return Table5(pairs, mean, trip, quantile_only)


# ---- writers -----------------------------------------------------------------------------


def _fmt(v: float, nd: int = 3) -> str:
    return f"{v:.{nd}f}"


def write_table1(out: Path, rows: dict[str, tuple[float, ...]], test: dict[str, float],
                 sets: dict[str, GraspSet], config: StudyConfig) -> tuple[Path, Path]:
    """table1.csv (ours) and table1.md (ours beside the paper's, the s5-vs-s4 test)."""
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / "table1.csv", out / "table1.md"
    write_atomic(csv_path, csv_text([TABLE1_COLUMNS, *([name, *(_fmt(v, 2) for v in vals)]
                                                     for name, vals in rows.items())], "\n"))
    n = config.objects * config.grasps_per_object
    lines = [
        "# Table 1: comparing heuristic strategies",
        "",
        f"{config.objects} random cones x {config.grasps_per_object} grasps per strategy "
        f"(seed {config.seed}); prob_xx = percent of grasps with grade >= xx. "
        "Each cell: ours (paper).",
        "",
        "| " + " | ".join(TABLE1_COLUMNS) + " | unlocated | unsafe |",
        "|" + "---|" * (len(TABLE1_COLUMNS) + 2),
    ]
    for name, vals in rows.items():
        paper = PAPER_TABLE1[name]
        cells = [f"{v:.1f} ({p})" for v, p in zip(vals, paper)]
        s = sets[name]
        unsafe = int(((s.safety != safety.OK) & (s.safety >= 0)).sum())
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {s.failures} | {unsafe} |")
    lines += [
        "",
        f"s5 against s4 ({n} grasps each), one-sided (s5 > s4): Welch two-sample t-test "
        f"t = {test['welch_t']:.3f}, p = {test['welch_p']:.3g}; Mann-Whitney U test "
        f"U = {test['mannwhitney_u']:.0f}, p = {test['mannwhitney_p']:.3g}. Paper: p < 0.01.",
        "",
        "unlocated: draws for which no grasp was found in max_tries attempts (graded 0); "
        "unsafe: grasps failing the Appendix B checks"
        + (" (graded 0)." if config.apply_safety else " (not applied)."),
        "",
    ]
    write_atomic(md_path, "\n".join(lines))
    return csv_path, md_path


def write_table4(out: Path, rows: list[tuple[str, float]], full: float, rank: int,
                 n: int) -> tuple[Path, Path]:
    """table4.csv / table4.md: accumulated R^2 of the best 1..9-variable models."""
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / "table4.csv", out / "table4.md"
    write_atomic(csv_path, csv_text([
        ("variables", "parameter", "accumulated_r2", "percent_of_full"),
        *((k, name, _fmt(r2), _fmt(100 * r2 / full, 1)) for k, (name, r2) in enumerate(rows, 1)),
        ("full", f"all {rank}", _fmt(full), "100.0"),
    ], "\n"))
    lines = [
        "# Table 4: importance of features, multivariate regression",
        "",
        f"{n} s5 grasps; regressors x, x^2, x^3 of the 20 features (60, rank {rank}); forward "
        "selection with switching to maximise R^2 (like SAS REG MAXR).",
        "",
        "| variables | parameter | accumulated R^2 | percent of full | paper parameter "
        "| paper R^2 |",
        "|---|---|---|---|---|---|",
    ]
    for k, (name, r2) in enumerate(rows, 1):
        pp, pr = PAPER_TABLE4[k - 1] if k <= len(PAPER_TABLE4) else ("", "")
        lines.append(f"| {k} | {name} | {r2:.3f} | {100 * r2 / full:.0f} | {pp} | {pr} |")
    lines += [f"| full | all {rank} | {full:.3f} | 100 | 57 params | {PAPER_FULL_R2} |", ""]
    write_atomic(md_path, "\n".join(lines))
    return csv_path, md_path


def write_table5(out: Path, t5: Table5, n: int, pair_bins: int, triplet_bins: int,
                 angle_bin: float | None) -> tuple[Path, Path]:
    """table5.csv (every pair and triplet) / table5.md (best ones beside the paper's)."""
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / "table5.csv", out / "table5.md"
    write_atomic(csv_path, csv_text([
        ("features", "distance_bins", "prediction"),
        *((" ".join(names), pair_bins, _fmt(q)) for names, q in t5.pairs),
        ("average over pairs", pair_bins, _fmt(t5.pair_mean)),
        *((" ".join(names), triplet_bins, _fmt(q)) for names, q in t5.triplets),
    ], "\n"))
    paper = dict(PAPER_TABLE5)
    angle_text = ("angles (a*) in fixed bins of "
                  f"{math.degrees(angle_bin):g} deg with edges on its multiples (so on +-mu)"
                  if angle_bin is not None else "angles in equal-frequency bins like distances")
    lines = [
        "# Table 5: importance of features, conditional average prediction",
        "",
        f"{n} s5 grasps. Prediction = 1 - SSE/SST, the prediction of a grasp being the mean grade "
        f"of its bin. Binning: {angle_text}; distances (d*) in equal-frequency (quantile) bins, "
        f"{pair_bins} per feature for pairs, {triplet_bins} per feature for triplets.",
        "",
        "| feature 1 | feature 2 | prediction | paper |",
        "|---|---|---|---|",
    ]
    shown = dict(t5.pairs[:10])
    for (a, b), q in t5.pairs[:10]:
        lines.append(f"| {a} | {b} | {q:.3f} | {paper.get((a, b), '')} |")
    ours = dict(t5.pairs)
    for (a, b), q in PAPER_TABLE5:
        if (a, b) not in shown:
            lines.append(f"| {a} | {b} | {ours[(a, b)]:.3f} | {q} |")
    lines += ["", f"Average over all {len(t5.pairs)} pairs: {t5.pair_mean:.3f} "
              f"(paper {PAPER_PAIR_MEAN}).", "",
              "| triplet | prediction | paper |", "|---|---|---|"]
    for names, q in t5.triplets[:10]:
        mark = PAPER_TRIPLET if names == ("a1", "a2", "d9") else ""
        lines.append(f"| {' '.join(names)} | {q:.3f} | {mark} |")
    t = dict(t5.triplets)
    if ("a1", "a2", "d9") not in dict(t5.triplets[:10]):
        lines.append(f"| a1 a2 d9 | {t[('a1', 'a2', 'd9')]:.3f} | {PAPER_TRIPLET} |")
    lines += ["", "Sensitivity to the binning: with every feature (angles too) in equal-frequency "
              "bins the bin edges no longer fall on +-mu, where the grade drops to 0:", ""]
    lines += [f"- {k}: {q:.3f}" for k, q in t5.quantile_only.items()]
    lines.append("")
    write_atomic(md_path, "\n".join(lines))
    return csv_path, md_path


def run_features(config: StudyConfig = StudyConfig(), objects: list[StudyObject] | None = None
                 ) -> tuple[GraspSet, tuple[list[tuple[str, float]], float, int], Table5]:
    """s5 grasps -> (GraspSet, table4 results, table5 results)."""
    objects = prepare_objects(config) if objects is None else objects
    s5 = run_strategy(objects, "s5", config)
    keep = ~np.isnan(s5.features).any(axis=1)
    need = config.regression_max_vars + 2  # a 9-variable fit of fewer points is exact: R^2 = 1
    if keep.sum() < need or np.ptp(s5.grade[keep]) == 0:
        raise ConfigError(
            f"{int(keep.sum())} located s5 grasps ({'all of one grade' if keep.sum() >= need else 'too few'}): "
            f"Tables 4 and 5 need at least {need} with differing grades (raise --objects/--grasps-per-object)")
    t4 = table4(s5.features, s5.grade, config.regression_max_vars)
    t5 = table5(s5.features, s5.grade, config.pair_bins, config.triplet_bins, config.angle_bin)
    return s5, t4, t5


def located(s: GraspSet) -> int:
    """Number of grasps with features (located)."""
    return int((~np.isnan(s.features).any(axis=1)).sum())


__all__ = [
    "StudyObject", "GraspSet", "prepare_objects", "run_strategy", "summarize", "table1",
    "table4", "table5", "table1_fit", "calibrate_mechanics", "maxr", "r_squared",
    "prediction_quality", "quantile_bins",
    "write_table1", "write_table4", "write_table5", "run_features", "located", "Table5",
    "feature_bins",
]
