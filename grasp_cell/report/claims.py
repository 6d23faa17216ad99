"""The paper's claims with ours beside them (mean and 95 % CI over seeds), and measured reasons.

Sources, all per seed: the section 2 study at ``study_seeds`` seeds (seed, seed + 1, ...: Table 1,
Table 4's first step and full model, Table 5's (a2, d9) pair and (a1, a2, d9) triplet); a
``reproduce`` folder's Experiments 1 and 2 (``trials.csv``: last-five gains over the baseline;
``memories/seedK-session0.json``: Table 2's ranges, the stored examples, Table 3's rows).

Each claim has a practical-equivalence margin set by its kind (:data:`MARGINS`: grades +- 5 points,
shares +- 10 points, R^2 +- 0.05, angles +- 5 deg, d9 +- 5 points, counts +- 25 %), fixed before
any number was looked at, and a verdict (:meth:`Claim.verdict`) as two one-sided tests (TOST) at
2.5 % each would give it: *agrees* when our 95 % CI lies inside the margin around the paper's value
(a target such as "gain >= 20": the CI lies above the target minus the margin), *differs* when the
CI lies entirely outside it, *inconclusive* otherwise; from one seed there is no interval and the
verdict is inconclusive. These claims get a diagnosis measured here, not argued: what the claim
becomes when the suspected cause is removed or read otherwise, on the same data:

* Table 4's first R^2 - the same a2 explained by its 10-degree bins' mean grade (a step, like
  Appendix A's friction cone) against the cubic polynomial terms the regression may use;
* Table 4's full model - the same 60 terms with the a1 and a2 bins added as indicators (steps),
  and the 60 terms on the grasps graded above 0 (no step to fit);
* Table 5's pair and triplet - the same measure with boxes twice as fine and twice as coarse (the
  paper does not state its boxes);
* Table 2's angle ranges - the examples' hull and the Portion margin, the extremes of the trials
  graded >= the storage grade and of all trials tried, and the range with Portion read by the
  stored examples instead of the good trials (:func:`portion_by_examples`);
* Table 2's d9 range - the stored examples' own d9 hull against the range after section 3.7.3's
  Portion margin, and the objects the out-of-range examples were stored on;
* the stored examples - the trials graded >= the storage grade (the paper's storage rule read
  literally), those stored and removed, the examples per successful trial against the paper's;
* Table 3's 81-90, 91-95 and 96-100 rows - which of the three learned ranges rules those grasps out,
  the share with the paper's Table 2 ranges in place of ours (:func:`paper_ranges`) and with Portion
  read by the examples, and (96-100) the share the designed policy's embedded ranges (derived from
  the study) rule out instead; the 96-100 matches - the top grasps matching any example, ours and
  under the paper's ranges;
* Experiment 2's success gain - each object's gain and the room its baseline left (100 - success).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, cast

import numpy as np

from grasp_cell._io import write_atomic
from grasp_cell.config import LearningConfig, StudyConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.summary import (
    GAIN_DEFINITION,
    KIND_BASELINE,
    KIND_LEARN,
    PAPER_TABLE2,
    ci95,
    iteration_stats,
    last5_gains,
)
from grasp_cell.grasping import features as feat
from grasp_cell.grasping.learner.memory import Memory, Ranges, acceptable_ranges
from grasp_cell.report.comparison import stat_text
from grasp_cell.study import compare
from grasp_cell.study import tables as study
from grasp_cell.study.knowledge import embedded_ranges

__all__ = [
    "AGREES",
    "DIFFERS",
    "INCONCLUSIVE",
    "MARGINS",
    "Claim",
    "Margin",
    "append_to_report",
    "claims_markdown",
    "experiment_claims",
    "generalize_claims",
    "margins_markdown",
    "paper_ranges",
    "portion_by_examples",
    "study_claims",
    "write_claims",
]

DEG = 180.0 / math.pi
SCALE = (DEG, DEG, 100.0)  # a1, a2 [deg], d9 [%]
QUALITY = ("a1", "a2", "d9")


@dataclass(frozen=True)
class Margin:
    """A practical-equivalence margin: +- ``value`` around the paper's value (``relative``: a
    fraction of the paper's value), in ``unit``, and why it is that wide."""

    value: float
    relative: bool
    unit: str
    why: str

    def around(self, paper: float) -> float:
        """The margin's half-width around ``paper`` [the claim's unit]."""
        return self.value * abs(paper) if self.relative else self.value


#: The margins by claim kind, fixed a priori (before any number of ours was looked at) and never
#: tuned to a result; "" is no margin (the paper's value alone: agreement needs a CI of zero width).
MARGINS: dict[str, Margin] = {
    "grade": Margin(5.0, False, "grade points", (
        "a twentieth of the 0-100 grade; the paper's own finest grade distinction is 5 points wide "
        "(Table 3's 91-95 and 96-100 rows), and its grades are read from one camera image of one run")),
    "share": Margin(10.0, False, "percentage points", (
        "success rates and shares of grasps; the paper's come from one run of 50-200 trials, and a "
        "binomial rate near 50 % from 100 trials has a 95 % CI of about ± 10 points, so the paper's "
        "own value is known no better than that")),
    "r2": Margin(0.05, False, "", (
        "R^2 and prediction quality (1 - SSE/SST) on their 0-1 scale; the paper gives them to two "
        "digits, and the steps it reports as meaningful (Table 4's first two steps, its 0.95 and "
        "0.97 of Table 5) are 0.02-0.08 apart")),
    "angle": Margin(5.0, False, "deg", (
        "learned angle ranges; half the 10-degree bins the paper's study puts angles in (section "
        "2.3), about the error of a boundary orientation from one segmented image")),
    "d9": Margin(5.0, False, "points of d9 [%]", (
        "the learned range of d9, the grasp line's distance from the centre of mass in % of the "
        "short half-length: 5 points is 1-2 mm on objects a few centimetres across")),
    "count": Margin(0.25, True, "of the paper's count", (
        "a count of one run (the stored examples), which depends on the objects' order and on "
        "which trials reach the storage grade: a quarter of the paper's count")),
    "": Margin(0.0, False, "", "no margin: the paper's value alone"),
}

#: The verdicts of :meth:`Claim.verdict`.
AGREES, DIFFERS, INCONCLUSIVE = "agrees", "differs", "inconclusive"


@dataclass(frozen=True)
class Claim:
    """One claim: the paper's value, ours (mean, 95 % CI half-width, n seeds), the kind that sets
    its margin (:data:`MARGINS`) and why they differ."""

    where: str
    what: str
    paper: float
    mean: float
    ci: float
    n: int
    target: bool = False  # the paper's value is a lower bound (">= paper")
    reason: str = ""
    kind: str = ""  # a key of MARGINS

    @property
    def margin(self) -> float:
        """The practical-equivalence margin around the paper's value [the claim's unit]."""
        return MARGINS[self.kind].around(self.paper)

    @property
    def verdict(self) -> str:
        """:data:`AGREES` when our 95 % CI lies inside paper +- margin (a target: above paper -
        margin), :data:`DIFFERS` when it lies entirely outside, :data:`INCONCLUSIVE` otherwise and
        from fewer than 2 seeds (no interval). The 95 % CI's ends are one-sided 97.5 % bounds, so
        this is TOST at 2.5 % each side (agrees) and its mirror, the margin rejected (differs)."""
        if not math.isfinite(self.mean) or self.n < 2:
            return INCONCLUSIVE
        lo, hi = self.mean - self.ci, self.mean + self.ci
        low = self.paper - self.margin
        high = math.inf if self.target else self.paper + self.margin
        if lo >= low and hi <= high:
            return AGREES
        if hi < low or lo > high:
            return DIFFERS
        return INCONCLUSIVE

    @property
    def differs(self) -> bool:
        """The verdict is :data:`DIFFERS`."""
        return self.verdict == DIFFERS

    @property
    def outside_ci(self) -> bool:
        """The paper's value lies outside our CI (a target: our mean misses it); never from fewer
        than 2 seeds. The statistical difference, whatever its size (no margin)."""
        if not math.isfinite(self.mean) or self.n < 2:
            return False
        if self.target:
            return self.mean < self.paper
        return abs(self.mean - self.paper) > self.ci

    def record(self) -> dict[str, Any]:
        """claims.json's entry: the fields, the margin and the verdict."""
        return self.__dict__ | {"margin": self.margin, "verdict": self.verdict, "differs": self.differs,
                                "outside_ci": self.outside_ci}


def _claim(where: str, what: str, paper: float, values: list[float], **kw: Any) -> Claim:
    v = [x for x in values if math.isfinite(x)]
    m, c = ci95(v) if v else (math.nan, math.nan)
    return Claim(where, what, float(paper), m, c, len(v), **kw)


# ---- the study ------------------------------------------------------------------------------------


#: Table 5's boxes in the diagnosis: each feature's bins this many times as fine as ours.
BOX_VARIANTS = {"fine": 2.0, "coarse": 0.5}


def _indicators(codes: np.ndarray) -> np.ndarray:
    """One centred indicator column per distinct value of ``codes`` (n,): a step function's basis."""
    values, inverse = np.unique(codes, return_inverse=True)
    onehot = (inverse.reshape(-1, 1) == np.arange(len(values))).astype(float)
    return onehot - onehot.mean(axis=0)


def _study_seed(cfg: StudyConfig) -> dict[str, float]:
    """One study seed's numbers behind Tables 1, 4, 5 and the Table 4 diagnosis."""
    objects = study.prepare_objects(cfg)
    sets = {n: study.run_strategy(objects, n, cfg) for n in ("s1", "s2", "s3", "s4", "s5")}
    out = {f"{n}_mean": float(s.grade.mean()) for n, s in sets.items()}
    out["s5_prob80"] = float(100.0 * np.mean(sets["s5"].grade >= 80))
    out["s5_minus_s4"] = out["s5_mean"] - out["s4_mean"]
    s5 = sets["s5"]
    keep = ~np.isnan(s5.features).any(axis=1)
    F, y = s5.features[keep], s5.grade[keep]
    X, names = study.design_matrix(F)
    singles = [study.r_squared(X, y, [j]) for j in range(X.shape[1])]
    out["t4_first"] = max(singles)
    out["t4_first_is_a2sq"] = float(names[int(np.argmax(singles))] == "a2^2")
    out["t4_a2_poly"] = study.r_squared(X, y, [names.index(n) for n in ("a2", "a2^2", "a2^3")])
    out["t4_full"] = study.r_squared(X, y, list(range(X.shape[1])))
    ia = feat.INDEX
    a2_bins = np.floor(F[:, [ia["a2"]]] / cfg.angle_bin).astype(np.int64)
    # the full model's diagnosis: the same terms with the angles' steps added as indicators, and
    # the same terms on the grasps graded above 0 (no step left to fit)
    steps = np.hstack([X, *(_indicators(np.floor(F[:, ia[n]] / cfg.angle_bin)) for n in ("a1", "a2"))])
    out["t4_full_steps"] = study.r_squared(steps, y, list(range(steps.shape[1])))
    above = y > 0.0
    Xa, _ = study.design_matrix(F[above])
    out["t4_full_above0"] = study.r_squared(Xa, y[above], list(range(Xa.shape[1])))
    out["t4_a2_binned"] = study.prediction_quality(a2_bins, y)
    pb = study.feature_bins(F, cfg.pair_bins, cfg.angle_bin)
    tb = study.feature_bins(F, cfg.triplet_bins, cfg.angle_bin)
    out["t5_a2_d9"] = study.prediction_quality(pb[:, [ia["a2"], ia["d9"]]], y)
    out["t5_triplet"] = study.prediction_quality(tb[:, [ia["a1"], ia["a2"], ia["d9"]]], y)
    # Table 5's diagnosis: the paper does not state its boxes; the same measure with boxes twice as
    # fine and twice as coarse as ours (distance bins x 2 or / 2, the angle bin / 2 or x 2)
    for label, f in BOX_VARIANTS.items():
        pb = study.feature_bins(F, max(2, round(cfg.pair_bins * f)), cfg.angle_bin / f)
        tb = study.feature_bins(F, max(2, round(cfg.triplet_bins * f)), cfg.angle_bin / f)
        out[f"t5_a2_d9_{label}"] = study.prediction_quality(pb[:, [ia["a2"], ia["d9"]]], y)
        out[f"t5_triplet_{label}"] = study.prediction_quality(tb[:, [ia["a1"], ia["a2"], ia["d9"]]], y)
    out["zero_share"] = float(100.0 * np.mean(y == 0.0))
    return out


def study_claims(config: StudyConfig, seeds: int) -> list[Claim]:
    """Tables 1, 4 and 5 at ``seeds`` study seeds (config.seed, config.seed + 1, ...)."""
    per = [_study_seed(replace(config, seed=config.seed + k)) for k in range(seeds)]
    col = {k: [p[k] for p in per] for k in per[0]}
    out = [
        _claim("Table 1", f"{n} mean grade", study.PAPER_TABLE1[n][0], col[f"{n}_mean"], kind="grade")
        for n in ("s1", "s2", "s3", "s4", "s5")
    ]
    out.append(_claim("Table 1", "s5 grasps graded >= 80 [%]", study.PAPER_TABLE1["s5"][2], col["s5_prob80"],
                      kind="share"))
    out.append(_claim("Table 1", "s5 better than s4 (mean difference)", 0.0, col["s5_minus_s4"], target=True,
                      kind="grade"))
    first_a2 = sum(col["t4_first_is_a2sq"])
    binned, poly = ci95(col["t4_a2_binned"]), ci95(col["t4_a2_poly"])
    reason = (
        f"a2 carries more than its polynomial shows: the mean grade of its 10-degree bins explains "
        f"R^2 = {binned[0]:.2f} ± {binned[1]:.2f}, its terms a2, a2^2, a2^3 together only "
        f"{poly[0]:.2f} ± {poly[1]:.2f}; Appendix A's grade is a step at the friction cone "
        f"({ci95(col['zero_share'])[0]:.0f} % of the s5 grasps grade 0), which no low-order "
        f"polynomial fits. a2^2 was the first variable in {first_a2:.0f} of {seeds} seeds."
    )
    out.append(
        _claim(
            "Table 4",
            "R^2 of the first variable (paper: a2^2)",
            study.PAPER_TABLE4[0][1],
            col["t4_first"],
            reason=reason,
            kind="r2",
        )
    )
    steps, above = ci95(col["t4_full_steps"]), ci95(col["t4_full_above0"])
    full_reason = (
        f"the grade is a step at the friction cone and x, x^2, x^3 are smooth: the same 60 terms with the "
        f"10-degree bins of a1 and a2 added as indicator columns (a step each) explain R^2 = "
        f"{steps[0]:.2f} ± {steps[1]:.2f}; on the grasps graded above 0 alone (no step to fit) the 60 terms "
        f"explain {above[0]:.2f} ± {above[1]:.2f}."
    )
    out.append(_claim("Table 4", "R^2 of the full model", study.PAPER_FULL_R2, col["t4_full"], kind="r2",
                      reason=full_reason))
    deg = math.degrees(config.angle_bin)

    def boxes(key: str, bins: int) -> str:
        fine, coarse = ci95(col[f"{key}_fine"]), ci95(col[f"{key}_coarse"])
        return (f"the paper does not state its boxes; ours are {bins} equal-frequency bins of d9 and "
                f"{deg:g}-degree bins of the angles. Twice as fine ({2 * bins} bins, {deg / 2:g} degrees) the "
                f"same measure is {fine[0]:.3f} ± {fine[1]:.3f}, twice as coarse ({max(2, round(bins / 2))} bins, "
                f"{2 * deg:g} degrees) {coarse[0]:.3f} ± {coarse[1]:.3f}: finer boxes leave fewer grasps per box "
                "and a larger share of the variance explained, so the unstated box size moves the value.")

    out.append(_claim("Table 5", "prediction quality of (a2, d9)", study.PAPER_TABLE5[0][1], col["t5_a2_d9"],
                      kind="r2", reason=boxes("t5_a2_d9", config.pair_bins)))
    out.append(
        _claim("Table 5", "prediction quality of (a1, a2, d9)", study.PAPER_TRIPLET, col["t5_triplet"],
               kind="r2", reason=boxes("t5_triplet", config.triplet_bins))
    )
    return out


# ---- the experiments ------------------------------------------------------------------------------


def _unit_stats(rows: list[dict[str, Any]]) -> dict[tuple[int, str], dict[str, Any]]:
    """Per (seed, kind): grades per iteration of the first session and per object."""
    by: dict[tuple[int, str], dict[str, Any]] = defaultdict(
        lambda: {"its": defaultdict(list), "obj": defaultdict(list)}
    )
    for r in rows:
        if r["session"] != 0:
            continue
        u = by[(r["seed_index"], r["kind"])]
        u["its"][r["iteration"]].append(r["grade"])
        u["obj"][r["object"]].append((r["iteration"], r["grade"]))
    return by


def _object_gains(
    rows: list[dict[str, Any]], success_grade: float
) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Per object, one value per seed (first session): the success gain of the last five
    iterations over the baseline, and the baseline's success."""
    st = _unit_stats(rows)
    obj_gain: dict[str, list[float]] = defaultdict(list)
    obj_base: dict[str, list[float]] = defaultdict(list)
    for k in sorted({k for k, _ in st}):
        learn, base = st.get((k, KIND_LEARN)), st.get((k, KIND_BASELINE))
        if learn is None or base is None:
            continue
        its = sorted(learn["its"])[-5:]
        for o, vals in learn["obj"].items():
            last = [g for i, g in vals if i in its]
            b = [g for _, g in base["obj"].get(o, [])]
            if last and b:
                bs = cast(float, 100.0 * np.mean(np.asarray(b) >= success_grade))
                obj_gain[o].append(100.0 * float(np.mean(np.asarray(last) >= success_grade)) - bs)
                obj_base[o].append(bs)
    return obj_gain, obj_base


def _memories(folder: Path) -> list[Memory]:
    return [Memory.load(p) for p in sorted((folder / "memories").glob("seed*-session0.json"))]


def _hull(mem: Memory) -> tuple[np.ndarray, np.ndarray]:
    q = np.array([e.quality for e in mem.examples]) * np.asarray(SCALE)
    return q.min(axis=0), q.max(axis=0)


def _d9_origins(rows: list[dict[str, Any]], limit: float) -> dict[str, int]:
    """Objects whose trials stored an example with d9 above ``limit`` (fraction), counted."""
    out: dict[str, int] = defaultdict(int)
    for r in rows:
        if (
            r["kind"] == KIND_LEARN
            and r["session"] == 0
            and r["stored_example"] is not None
            and r["d9"] is not None
            and r["d9"] > limit
        ):
            out[r["object"]] += 1
    # ties by name: the same words whatever order the trials were logged in
    return dict(sorted(out.items(), key=lambda kv: (-kv[1], kv[0])))


def _d9_reason(mems: list[Memory], rows: list[dict[str, Any]], d9_max: list[float]) -> str:
    """Table 2's d9 maximum: the examples' own hull, the Portion margin on top, where they came from."""
    with_ex = [(m, v) for m, v in zip(mems, d9_max) if m.examples]
    hull = ci95([_hull(m)[1][2] for m, _ in with_ex])
    margin = ci95([v - _hull(m)[1][2] for m, v in with_ex])
    good = ci95([float(m.n_good) for m in mems])
    limit = PAPER_TABLE2["d9"][1]
    above = sum(int(np.sum(np.array([e.d9 for e in m.examples]) * 100.0 > limit)) for m in mems)
    total = sum(len(m.examples) for m in mems)
    origins = _d9_origins(rows, limit / 100.0)
    top = ", ".join(f"{o} {n}" for o, n in list(origins.items())[:5])
    where = (
        f"{above} of the {total} final examples lie above the paper's {limit:g} %; the trials that stored "
        f"such examples were on: {top} (all seeds), each graded >= 95: grasps far from the centre of mass, "
        "in units of h1 (the short half-length), that held in this world."
        if above and top
        else f"none of the {total} final examples lies above the paper's {limit:g} %."
    )
    return (
        f"the range is the stored examples' own hull: their largest d9 is {hull[0]:.0f} ± {hull[1]:.0f} %, "
        f"and section 3.7.3's Portion margin adds {margin[0]:.1f} ± {margin[1]:.1f} points (n = "
        f"{good[0]:.0f} good trials). " + where
    )


def _learning_trials(rows: list[dict[str, Any]]) -> dict[int, list[dict[str, Any]]]:
    """The first session's learning trials, by seed."""
    out: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["kind"] == KIND_LEARN and r["session"] == 0:
            out[r["seed_index"]].append(r)
    return dict(sorted(out.items()))


def portion_by_examples(memory: Memory) -> Ranges:
    """Section 3.7.3's ranges with Portion = exp(-n / 10) read with n the stored examples (the
    text's "it decreases as the number of examples increases") instead of the good trials."""
    return acceptable_ranges(memory.examples, len(memory.examples), memory.config)


def _pm(values: Sequence[float], nd: int = 1) -> str:
    m, c = ci95(list(values)) if len(values) else (math.nan, math.nan)
    return f"{m:.{nd}f} ± {c:.{nd}f}"


def _angle_reason(mems: list[Memory], rows: list[dict[str, Any]], i: int, j: int) -> str:
    """Table 2's angle range ``i`` (a1, a2), side ``j`` (min, max): what the trials offered and the
    range with Portion read by the stored examples (:func:`portion_by_examples`)."""
    name, side = QUALITY[i], ("min", "max")[j]
    col = f"{name}_rad"
    ext = min if j == 0 else max
    store = mems[0].config.store_grade
    tried, good = [], []
    for trials in _learning_trials(rows).values():
        v = [r[col] * DEG for r in trials if r[col] is not None]
        g = [r[col] * DEG for r in trials if r[col] is not None and r["grade"] >= store]
        if v:
            tried.append(ext(v))
        if g:
            good.append(ext(g))
    with_ex = [m for m in mems if m.examples]
    hull = [_hull(m)[j][i] for m in with_ex]
    margin = [abs((m.ranges().low if j == 0 else m.ranges().high)[i] * DEG - h) for m, h in zip(with_ex, hull)]
    alt = [(portion_by_examples(m).low if j == 0 else portion_by_examples(m).high)[i] * DEG for m in with_ex]
    return (
        f"the stored examples' own {side} {name} is {_pm(hull)} deg and section 3.7.3's Portion margin, "
        f"exp(-good trials / 10), adds {_pm(margin)} deg. The trials: the {side} {name} among those graded "
        f">= {store:g} (the storable ones) is {_pm(good)} deg, among all trials tried {_pm(tried)} deg. With "
        f"Portion read by the stored examples instead (exp(-examples / 10), the text's \"decreases as the "
        f"number of examples increases\") the range's {side} becomes {_pm(alt)} deg."
    )


#: The paper's section 4.2: 52 stored examples after 199 successful trials of Experiment 2.
PAPER_STORED, PAPER_SUCCESSFUL = 52.0, 199.0


def _stored_reason(mems: list[Memory], rows: list[dict[str, Any]]) -> str:
    """The stored-example count: the trials that could be stored, the paper's storage rule read
    literally (every grasp graded >= the storage grade stored, none removed), the rate per success."""
    cfg = mems[0].config
    per = _learning_trials(rows).values()
    success = [float(sum(r["grade"] >= cfg.success_grade for r in t)) for t in per]
    storable = [float(sum(r["grade"] >= cfg.store_grade for r in t)) for t in per]
    added = [float(sum(r["stored_example"] is not None for r in t)) for t in per]
    removed = [float(sum(r["removed_example"] is not None for r in t)) for t in per]
    rate = [100.0 * len(m.examples) / s for m, s in zip(mems, success) if s > 0]
    literal = f"every grasp graded >= {cfg.store_grade:g} stored, none removed"
    return (
        f"per seed {_pm(success)} successful trials (the paper: {PAPER_SUCCESSFUL:g}), {_pm(storable)} of "
        f"them graded >= {cfg.store_grade:g}; {_pm(added)} were stored (a grasp inside the "
        f"{cfg.duplicate_box:g}-unit duplicate box of an example is not stored again) and {_pm(removed)} "
        f"removed after failed matches. The paper's rule read literally ({literal}) gives {_pm(storable)} "
        f"examples; without our duplicate box, with our removals, "
        f"{_pm([s - r for s, r in zip(storable, removed)])}. Ours keep {_pm(rate, 0)} % of the successful "
        f"trials as examples, the paper {100 * PAPER_STORED / PAPER_SUCCESSFUL:.0f} %."
    )


def _table2_claims(folder: Path, rows: list[dict[str, Any]]) -> list[Claim]:
    mems = _memories(folder)
    if not mems:
        return []
    ranges = [m.ranges() for m in mems]
    out = []
    for i, name in enumerate(QUALITY):
        for j, side in enumerate(("min", "max")):
            vals = [(r.low if j == 0 else r.high)[i] * SCALE[i] for r in ranges]
            reason = ""
            if name == "d9" and side == "max":
                reason = _d9_reason(mems, rows, vals)
            elif name != "d9":
                reason = _angle_reason(mems, rows, i, j)
            out.append(
                _claim(
                    "Table 2",
                    f"learned {name} {side} [{'%' if name == 'd9' else 'deg'}]",
                    PAPER_TABLE2[name][j],
                    vals,
                    reason=reason,
                    kind="d9" if name == "d9" else "angle",
                )
            )
    out.append(
        _claim(
            "Section 4.2",
            "stored examples at the end of Experiment 2",
            PAPER_STORED,
            [float(len(m.examples)) for m in mems],
            kind="count",
            reason=_stored_reason(mems, rows),
        )
    )
    return out


def paper_ranges() -> Ranges:
    """The paper's Table 2 ranges as acceptable ranges (a1, a2 [rad], d9 [fraction])."""
    low, high = zip(*(PAPER_TABLE2[n] for n in QUALITY))
    lo = [v / s for v, s in zip(low, SCALE)]
    hi = [v / s for v, s in zip(high, SCALE)]
    return Ranges((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]))


def _outside(mems: list[Memory], q: np.ndarray, sel: np.ndarray) -> str:
    """Of the grasps ``sel``, the share outside each learned range (mean ± CI over memories)."""
    out_of: dict[str, list[float]] = {n: [] for n in QUALITY}
    for m in mems:
        r = m.ranges()
        for i, n in enumerate(QUALITY):
            out_of[n].append(float(100.0 * np.mean((q[sel, i] < r.low[i]) | (q[sel, i] > r.high[i]))))
    return "; ".join(f"{n} {ci95(v)[0]:.0f} ± {ci95(v)[1]:.0f} %" for n, v in out_of.items())


def _matched(mems: list[Memory], q: np.ndarray, g: np.ndarray, sel: np.ndarray, ranges: Ranges | None
             ) -> tuple[list[float], list[float]]:
    """Per memory, of the grasps ``sel``: the share [%] in range and matching a stored example, and
    the share matching within 5 grade points (``ranges`` in place of each memory's own)."""
    any_match, within = [], []
    for m in mems:
        judged = [compare.judge(m, tuple(x), m.ranges() if ranges is None else ranges) for x in q[sel]]
        learned = np.array([np.nan if j.learned_grade is None else j.learned_grade for j in judged])
        any_match.append(float(100.0 * np.mean(np.isfinite(learned))))
        within.append(float(100.0 * np.mean(np.abs(learned - g[sel]) <= compare.DIFF_EDGES[0])))
    return any_match, within


def _table3_claims(mems: list[Memory], study_cfg: StudyConfig) -> list[Claim]:
    if not mems:
        return []
    q, g = compare.study_grasps(study_cfg)
    per = [compare.table3_rows(m, q, g) for m in mems]
    # the same memories judged with the paper's Table 2 ranges, and with Portion by the examples
    theirs = [compare.table3_rows(m, q, g, ranges=paper_ranges()) for m in mems]
    by_examples = [compare.table3_rows(m, q, g, ranges=portion_by_examples(m)) for m in mems]
    rounded = np.rint(g)
    top = rounded >= 96
    emb = embedded_ranges(study_cfg)
    emb_out = 100.0 * np.mean([not emb.contains(tuple(x)) for x in q[top]])

    def switched(k: int) -> str:
        return (f"With the paper's Table 2 ranges in place of ours (the same stored examples) "
                f"{_pm([float(p[k]['not_acceptable']) for p in theirs], 0)} % of the row is not acceptable; "
                f"with ours read with Portion by the stored examples, "
                f"{_pm([float(p[k]['not_acceptable']) for p in by_examples], 0)} %.")

    reasons = {}
    for k, row in enumerate(per[0]):
        lo, hi = (int(v) for v in str(row["range"]).split("-"))
        sel = (rounded >= lo) & (rounded <= hi)
        if row["range"] == "96-100":
            reasons[k] = (
                f"of the model's 96-100 grasps, outside each learned range: {_outside(mems, q, top)}. The "
                f"embedded ranges the designed policy derives from the study itself rule out {emb_out:.0f} %: "
                "the ranges Experiment 2 learned and the mechanical model disagree about which grasps are "
                "good. " + switched(k))
        elif lo >= 81 and sel.any():
            reasons[k] = (f"of the model's {row['range']} grasps, outside each learned range: "
                          f"{_outside(mems, q, sel)}. " + switched(k))
    ours_any, ours_5 = _matched(mems, q, g, top, None)
    paper_any, paper_5 = _matched(mems, q, g, top, paper_ranges())
    n_ex = [float(len(m.examples)) for m in mems]
    matched_reason = (
        f"of the model's 96-100 grasps {_pm(ours_any, 0)} % lie in our ranges and match a stored example "
        f"at all, {_pm(ours_5, 0)} % within 5; with the paper's Table 2 ranges {_pm(paper_any, 0)} % match, "
        f"{_pm(paper_5, 0)} % within 5. The memories hold {_pm(n_ex, 0)} examples (the paper: "
        f"{PAPER_STORED:g}), each matching a box around itself: most top grasps find no example to match."
    )
    out = []
    for k, row in enumerate(per[0]):
        out.append(
            _claim(
                "Table 3",
                f"{row['range']}: not acceptable [%]",
                compare.PAPER_TABLE3[str(row["range"])][0],
                [float(p[k]["not_acceptable"]) for p in per],
                reason=reasons.get(k, ""),
                kind="share",
            )
        )
    out.append(
        _claim(
            "Table 3",
            "96-100: matched within 5 [%]",
            compare.PAPER_TABLE3["96-100"][2],
            [float(p[-1]["diff5"]) for p in per],
            reason=matched_reason,
            kind="share",
        )
    )
    return out


def experiment_claims(folder: Path, key: str, learning: LearningConfig = LearningConfig()) -> list[Claim]:
    """Experiment ``key``'s gains (targets of the report: grade >= 10, success >= 20)."""
    csv = folder / "trials.csv"
    if not csv.exists():
        return []
    rows = read_trials(csv)
    obj_gain, obj_base = _object_gains(rows, learning.success_grade)
    # the gains as summary.json and report.md define them (GAIN_DEFINITION): one value, everywhere
    seeds = 1 + max(r["seed_index"] for r in rows)
    sessions = 1 + max(r["session"] for r in rows if r["kind"] == KIND_LEARN)
    gains = last5_gains(iteration_stats(rows, learning.success_grade), seeds, sessions)
    g, s = gains["average"], gains["success"]
    room = sorted(
        ((o, float(np.mean(v)), float(np.mean(obj_base[o]))) for o, v in obj_gain.items()), key=lambda t: (t[1], t[0])
    )
    low = ", ".join(f"{o} {gain:+.0f} (baseline {b:.0f} %)" for o, gain, b in room[:4])
    near = [o for o, _, b in room if b >= 80.0]
    reason = (
        f"per object (success gain, baseline success): lowest {low}. {len(near)} of {len(room)} objects "
        f"already succeed >= 80 % in the baseline ({', '.join(near) or 'none'}), so they leave "
        "under 20 points of room."
    )
    where = f"Experiment {key}"
    return [
        _claim(where, "grade gain over the baseline (last 5 iterations of each session)", 10.0, g, target=True,
               kind="grade"),
        _claim(
            where,
            "success gain over the baseline [points] (last 5 iterations of each session)",
            20.0,
            s,
            target=True,
            reason=reason if key == "2" else "",
            kind="share",
        ),
    ]


def generalize_claims(folder: Path) -> list[Claim]:
    """Section 4.2's "the system successfully grasped new objects": the test-set success gain
    over s5 [points] of the learner with its memory frozen after the train set (``generalize.json``
    of :mod:`grasp_cell.report.generalize`), paired per seed; target: > 0 (>= 0 here)."""
    path = folder / "generalize.json"
    if not path.exists():
        return []
    result = json.loads(path.read_text(encoding="utf-8"))
    arms, per = result["arms"], result["per_seed"]
    base = per[result["baseline"]]["success"]
    out = []
    for arm in ("learner (frozen)", "designed (frozen)"):
        if arm not in per:
            continue
        gain = [a - b for a, b in zip(per[arm]["success"], base)]
        e = arms[arm]
        reason = (f"on {result['test_objects']} unseen objects of {result['test']} after {result['train_iterations']} "
                  f"iterations on {result['train']}: {arm} {e['success']['mean']:.1f} ± {e['success']['ci95']:.1f} % "
                  f"success, s5 {arms[result['baseline']]['success']['mean']:.1f} ± "
                  f"{arms[result['baseline']]['success']['ci95']:.1f} %; Welch p = "
                  f"{stat_text(e['success_tests']['welch_p'])}")
        learning = arms.get(arm.replace("frozen", "learning"))
        if learning is not None:
            reason += (f"; still learning on the test set: {learning['success']['mean']:.1f} ± "
                       f"{learning['success']['ci95']:.1f} %")
        out.append(_claim("Section 4.2", f"new objects grasped: test-set success gain over s5, {arm} [points]",
                          0.0, gain, target=True, reason=reason,
                          kind="share"))
    return out


# ---- the report -----------------------------------------------------------------------------------


def _margin_text(c: Claim) -> str:
    m = MARGINS[c.kind]
    if m.value == 0.0:
        return "–"
    text = f"{'−' if c.target else '±'} {c.margin:.3g}"
    return text + (f" ({100 * m.value:.0f} %)" if m.relative else "")


def _verdict_text(c: Claim) -> str:
    if not math.isfinite(c.mean) or c.n == 0:
        return "–"
    if c.n < 2:
        return "– (one seed)"
    return f"**{DIFFERS}**" if c.differs else c.verdict


#: What claims.md's verdict column means, once under the table.
VERDICT_NOTE = (
    "margin: the practical-equivalence margin of the claim's kind, fixed before any result was seen "
    "(a target: how far below it still agrees); verdict, as two one-sided tests at 2.5 % each: "
    "*agrees* when our 95 % CI lies inside the paper's value ± the margin (a target: above it minus "
    "the margin), *differs* when the CI lies entirely outside, *inconclusive* otherwise (more seeds "
    "would decide it, or the CI is wider than the margin)."
)


def claims_markdown(claims: list[Claim]) -> str:
    """The claims as a table (the paper's value, the margin, ours with its CI, the verdict), then
    each measured reason for a difference."""
    lines = ["| where | claim | paper | margin | ours (mean ± 95 % CI) | n | verdict |",
             "|---|---|---|---|---|---|---|"]
    for c in claims:
        if not math.isfinite(c.mean):
            ours = "–"
        else:
            ours = f"{c.mean:.3g} ± {c.ci:.2g}" if c.n >= 2 else f"{c.mean:.3g} (no CI)"
        paper = f"≥ {c.paper:g}" if c.target else f"{c.paper:g}"
        lines.append(f"| {c.where} | {c.what} | {paper} | {_margin_text(c)} | {ours} | {c.n} | {_verdict_text(c)} |")
    counted = [c for c in claims if math.isfinite(c.mean) and c.n >= 2]
    tally = ", ".join(f"{sum(c.verdict == v for c in counted)} {word}"
                      for v, word in ((AGREES, "agree"), (DIFFERS, "differ"), (INCONCLUSIVE, "inconclusive")))
    head = f"{len(counted)} claims with an interval: {tally}. " if counted else "No claim has an interval (one seed). "
    lines += ["", head + VERDICT_NOTE,
              "", f"n: the values the CI is over, one per seed; for the experiments' gains one per seed and "
              f"session ({GAIN_DEFINITION}, as in report.md)."]
    why = [c for c in claims if c.reason]
    if why:
        lines += ["", "Measured diagnoses (given whatever the verdict at these seeds):", ""]
        lines += [
            f"- **{c.where}, {c.what}** ({c.verdict if c.n >= 2 else 'one seed: no CI'}): {c.reason}"
            for c in why
        ]
    rest = [c for c in claims if c.differs and not c.reason]
    if rest:
        lines += [
            "",
            "Differences without a measured reason yet: "
            + "; ".join(f"{c.where} {c.what}" for c in rest)
            + ".",
        ]
    return "\n".join(lines)


def margins_markdown() -> str:
    """The margins by claim kind as a Markdown table, with why each is that wide (the docs)."""
    lines = ["| kind | margin | why |", "|---|---|---|"]
    for kind, m in MARGINS.items():
        if not kind:
            continue
        width = f"± {100 * m.value:.0f} % {m.unit}" if m.relative else f"± {m.value:g} {m.unit}".rstrip()
        lines.append(f"| {kind} | {width} | {m.why} |")
    return "\n".join(lines)


def check_claims_folder(folder: Path) -> None:
    """Refuse, in one line, a folder ``write_claims`` cannot use; nothing is created."""
    if not folder.exists():
        raise ConfigError(f"{folder}: no such folder (give a grasp-cell reproduce output folder)")
    if not folder.is_dir():
        raise ConfigError(f"{folder}: not a folder (give a grasp-cell reproduce output folder)")
    if any((folder / f"experiment{k}" / "trials.csv").is_file() for k in ("1", "2")):
        return
    if (folder / "trials.csv").is_file():
        raise ConfigError(f"{folder}: one experiment's folder; give the folder that holds experiment1/ "
                          "and experiment2/ (a grasp-cell reproduce output folder)")
    raise ConfigError(f"{folder}: no experiment1/trials.csv or experiment2/trials.csv "
                      "(not a grasp-cell reproduce output folder)")


def write_claims(
    folder: str | Path, *, study_seeds: int | None = None, study_config: StudyConfig | None = None,
    extra: Sequence[Claim] = (),
) -> str:
    """claims.md and claims.json for a reproduce folder; returns the Markdown. A folder that holds
    no experiment run (missing, a file, empty, a bare experiment folder) is a one-line
    :class:`ConfigError`, before anything is written. ``extra``: further rows (section 4.2's
    under a realism profile: the folder's vision part,
    :func:`grasp_cell.report.realism_runs.vision_claims`, or another run,
    :func:`grasp_cell.report.realism_runs.folder_claims`)."""
    folder = Path(folder)
    check_claims_folder(folder)
    state_file = folder / "reproduce.json"
    # a folder of experiment runs (experiment1/, experiment2/) without reproduce.json works too
    params = json.loads(state_file.read_text(encoding="utf-8"))["params"] if state_file.exists() else {}
    if study_config is None:
        sizes = params.get("sizes", {})
        study_config = replace(StudyConfig(), seed=int(params.get("seed", 0)))
        if sizes.get("study_objects"):
            study_config = replace(study_config, objects=int(sizes["study_objects"]))
        if sizes.get("study_grasps_per_object"):
            study_config = replace(study_config, grasps_per_object=int(sizes["study_grasps_per_object"]))
    seeds = study_seeds or int(params.get("seeds", 1))
    e_seeds = sorted(
        {
            r["seed_index"]
            for k in ("1", "2")
            if (folder / f"experiment{k}" / "trials.csv").exists()
            for r in read_trials(folder / f"experiment{k}" / "trials.csv")
        }
    )
    claims = study_claims(study_config, seeds)
    for key in ("1", "2"):
        claims += experiment_claims(folder / f"experiment{key}", key)
    e2 = folder / "experiment2"
    if (e2 / "trials.csv").exists():
        rows = read_trials(e2 / "trials.csv")
        claims += _table2_claims(e2, rows)
        claims += _table3_claims(_memories(e2), study_config)
    claims += generalize_claims(folder / "generalize")
    claims += list(extra)
    text = (
        f"Claims of the paper beside ours: experiments on the {params.get('backend', 'given')} backend with "
        f"{len(e_seeds)} seed(s), the section 2 study with {seeds} seed(s).\n\n" + claims_markdown(claims)
    )
    write_atomic(folder / "claims.md", text + "\n")
    write_atomic(
        folder / "claims.json",
        json.dumps([c.record() for c in claims], indent=1) + "\n",
    )
    return text


def append_to_report(report: str | Path, sections: list[tuple[str, Path]]) -> Path:
    """Add each existing Markdown file of ``sections`` ((title, path)) to the end of ``report``."""
    report = Path(report)
    text = report.read_text(encoding="utf-8").rstrip("\n")
    for title, path in sections:
        if path.exists():
            text += f"\n\n## {title}\n\n" + path.read_text(encoding="utf-8").strip("\n")
    return write_atomic(report, text + "\n")
