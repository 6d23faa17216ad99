"""``report.md``: our tables and figures beside the paper's, and the claims with their targets.

Every part of ``grasp-cell reproduce`` writes its own files; this module only reads them (and the
run's ``reproduce.json``) and writes Markdown. Experiments come from the registry
(:mod:`grasp_cell.experiments.registry`), each with what the paper says about it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from grasp_cell._io import write_atomic
from grasp_cell.config import ExperimentConfig, LearningConfig, StudyConfig
from grasp_cell.experiments.registry import ExperimentEntry, get_entry
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.summary import GAIN_DEFINITION, SD_LABEL, session_last5

__all__ = ["examples_growth", "experiment_table", "part_names", "targets_met", "write_report"]

#: The issue's targets for the experiments: last five iterations minus the baseline.
TARGET_GAIN_GRADE = 10.0  # points of average grade
TARGET_GAIN_SUCCESS = 20.0  # points of success rate [%]
TARGET_WALL_S = 15 * 60.0  # a full reproduce on the 2-core machine
#: Sessions shorter than this say nothing about the examples levelling off (quick runs).
MIN_LEVEL_ITERATIONS = 6


def part_names(exps: dict[str, ExperimentConfig], vision: bool = False) -> tuple[str, ...]:
    """The parts of a reproduce run, in order: the study, each experiment, Table 3, with ``vision``
    Experiment 2 under a second realism profile (the cell's runs), the policy comparison, the
    generalisation to new objects, the report."""
    return ("table1", "tables45", *(f"experiment{k}" for k in exps), "table3", *(("vision",) if vision else ()),
            "comparison", "generalize", "report")


def _pm(mean: float, ci: float, nd: int = 1) -> str:
    return f"{mean:.{nd}f}" + (f" ± {ci:.{nd}f}" if ci > 0 else "")


def examples_growth(summary: dict[str, Any]) -> list[tuple[float, float]]:
    """Per session: stored examples added in the first and in the second half of its
    iterations (mean over seeds); levelling off means the second is the smaller."""
    out = []
    for s in summary["sessions"]:
        ex = s["curves"]["examples"]["mean"]
        half = len(ex) // 2
        mid = ex[half - 1] if half >= 1 else 0.0
        out.append((float(mid), float(ex[-1] - mid)))
    return out


def experiment_table(summary: dict[str, Any],
                     last5: Sequence[dict[str, tuple[float, float]]] | None = None) -> str:
    """Markdown: each session's last five iterations, the baseline and the gains. ``last5``
    (:func:`~grasp_cell.experiments.summary.session_last5`) gives the sessions' rows their 95 % CI."""
    seeds = summary["seeds"]
    band = " (mean ± 95% CI over seeds)" if seeds > 1 else ""
    lines = [f"| {summary['experiment']}{band} | average grade | minimal grade | "
             "success rate [%] | stored examples (end) |", "|---|---|---|---|---|"]
    for i, (s, (first, second)) in enumerate(zip(summary["sessions"], examples_growth(summary))):
        c = s["curves"]
        n = min(5, s["iterations"])
        ci = last5[i] if last5 is not None and i < len(last5) else {}
        cells = [_pm(s["last5"][m], ci[m][1]) if m in ci else f"{s['last5'][m]:.1f}"
                 for m in ("average", "minimum", "success")]
        ex_end = c["examples"]["mean"][-1]
        lines.append(f"| session {s['session'] + 1} ({s['iterations']} iterations), last {n} | "
                     + " | ".join(cells) + f" | {ex_end:.1f} ({first:+.1f}, then {second:+.1f}) |")
    if "baseline" in summary:
        b = summary["baseline"]
        cells = [_pm(b[m]["mean"], b[m]["ci95"]) for m in ("average", "minimum", "success")]
        lines.append("| heuristic baseline | " + " | ".join(cells) + " | – |")
    if "gain_last5" in summary:
        g = summary["gain_last5"]
        lines.append(
            f"| gain over baseline (target ≥ {TARGET_GAIN_GRADE:g} / ≥ {TARGET_GAIN_SUCCESS:g}) | "
            f"{_pm(g['average']['mean'], g['average']['ci95'])} (worst {g['average']['min']:.1f}) "
            f"| | {_pm(g['success']['mean'], g['success']['ci95'])} "
            f"(worst {g['success']['min']:.1f}) | |")
    paths = ", ".join(f"{k} {v}" for k, v in summary.get("paths", {}).items())
    lines += ["", f"Stored examples: added in the first half of each session, then in the second "
              f"half. Learning trials by the path that chose the grasp: {paths}."]
    if "gain_last5" in summary:
        lines += ["", f"The gains' {GAIN_DEFINITION}; their ± is the 95 % CI over those values."]
    return "\n".join(lines) + "\n"


def targets_met(summary: dict[str, Any]) -> dict[str, bool]:
    """The issue's targets on one experiment's summary: gains are means over seeds and
    sessions; levelling off is judged only on sessions of >= MIN_LEVEL_ITERATIONS."""
    met: dict[str, bool] = {}
    if "gain_last5" in summary:
        g = summary["gain_last5"]
        met["grade gain ≥ 10"] = g["average"]["mean"] >= TARGET_GAIN_GRADE
        met["success gain ≥ 20"] = g["success"]["mean"] >= TARGET_GAIN_SUCCESS
    if min(s["iterations"] for s in summary["sessions"]) >= MIN_LEVEL_ITERATIONS:
        growth = examples_growth(summary)
        met["examples level off"] = all(second < first for first, second in growth)
    return met


def _include(path: Path, level: int = 3) -> str:
    """A written table's Markdown with its headings moved down to ``level``."""
    if not path.exists():
        return f"*missing: {path.name}*\n"
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            hashes = len(line) - len(line.lstrip("#"))
            line = "#" * (level + hashes - 1) + line[hashes:]
        lines.append(line)
    return "\n".join(lines).strip() + "\n"


def _fmt_s(seconds: float | None) -> str:
    if seconds is None:
        return "–"
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def _yes(flag: bool) -> str:
    return "yes" if flag else "**no**"


def write_report(out: Path, state: dict[str, Any], exps: dict[str, ExperimentConfig],
                 study_cfg: StudyConfig, learning: LearningConfig | None = None) -> Path:
    """``report.md`` in ``out``: our tables and figures beside the paper's values."""
    learning = learning or LearningConfig()
    params = state["params"]
    summaries = {}
    for number in exps:
        p = out / f"experiment{number}" / "summary.json"
        if p.exists():
            summaries[number] = json.loads(p.read_text(encoding="utf-8"))
    lines = _report_head(params, state) + _claims(params, state, summaries)
    lines += _study_section(out, study_cfg)
    for number, cfg in exps.items():
        lines += _experiment_section(out, get_entry(number), cfg, summaries.get(number), learning.success_grade)
    lines += _table3_section(out, study_cfg)
    lines += _parts_section(out, params, state, exps)
    path = out / "report.md"
    write_atomic(path, "\n".join(lines))
    return path


def _report_head(params: dict[str, Any], state: dict[str, Any]) -> list[str]:
    run = state.get("last_run", {})
    parts = state.get("parts", {})
    mode = "quick (CI)" if params["quick"] else "full"
    compute_s = sum(p.get("seconds", 0.0) for p in parts.values())
    lines = [
        "# Learning to Grasp Using Visual Information: reproduced",
        "",
        "Each table and figure of the paper from `grasp-cell reproduce`, ours beside the paper's.",
        "",
        "| run | |", "|---|---|",
        f"| mode | {mode} |",
        f"| trial backend | {params['backend']} "
        + ("(the MuJoCo workcell)" if params["backend"] == "cell"
           else "(Appendix A mechanical model on the section 2 cones, no rendering)") + " |",
        f"| seed / seeds | {params['seed']} / {params['seeds']} |",
        f"| workers (last run) | {run.get('workers', '–')} |",
        f"| wall time (last invocation) | {_fmt_s(run.get('seconds'))} |",
        f"| compute time, all parts | {_fmt_s(compute_s)} |",
        f"| finished | {run.get('finished', '–')} |",
    ]
    for k, v in run.get("versions", {}).items():
        lines.append(f"| {k} | {v} |")
    return lines


def _claims(params: dict[str, Any], state: dict[str, Any], summaries: dict[str, Any]) -> list[str]:
    """The claims and targets, in one table."""
    run = state.get("last_run", {})
    compute_s = sum(p.get("seconds", 0.0) for p in state.get("parts", {}).values())
    lines = ["", "## Claims and targets", "",
             "| claim (paper) | measure | ours | met |", "|---|---|---|---|"]
    for number, s in summaries.items():
        met = targets_met(s)
        if "gain_last5" in s:
            g = s["gain_last5"]
            lines.append(f"| Exp. {number}: performance improves with experience (sec. 4) | "
                         "average grade, last 5 iterations of each session minus the baseline "
                         "(target ≥ 10) | "
                         f"{g['average']['mean']:+.1f} | {_yes(met['grade gain ≥ 10'])} |")
            lines.append(f"| Exp. {number}: more grasps succeed | success rate, last 5 "
                         f"iterations of each session minus the baseline (target ≥ 20 points) | "
                         f"{g['success']['mean']:+.1f} | {_yes(met['success gain ≥ 20'])} |")
        growth = examples_growth(s)
        txt = "; ".join(f"{a:+.1f} then {b:+.1f}" for a, b in growth)
        level = met.get("examples level off")
        lines.append(f"| Exp. {number}: new examples decrease with experience | examples added "
                     f"in the first / second half of each session | {txt} | "
                     + ("– (sessions too short)" if level is None else _yes(level)) + " |")
    if not params["quick"] and run.get("seconds") is not None:
        lines.append(f"| – | full reproduce wall time (target ≤ 15 min on 2 cores) | "
                     f"{_fmt_s(compute_s)} | {_yes(compute_s <= TARGET_WALL_S)} |")
    return lines


def _study_section(out: Path, study_cfg: StudyConfig) -> list[str]:
    lines = ["", "## Section 2: the study on synthetic cones", "",
              f"{study_cfg.objects} random generalized cones, {study_cfg.grasps_per_object} grasps "
              f"per cone and strategy, seed {study_cfg.seed}, graded by the Appendix A "
              "mechanical model. The paper: 20 cones x 100 grasps.", ""]
    if (out / "study" / "figure3.png").exists():
        lines += ["![Figure 3: the random generalized cones](study/figure3.png)", ""]
    lines.append(_include(out / "study" / "table1.md"))
    lines.append(_include(out / "study" / "table4.md"))
    lines.append(_include(out / "study" / "table5.md"))
    return lines


def _session_ci(folder: Path, cfg: ExperimentConfig, summary: dict[str, Any], success_grade: float
                ) -> list[dict[str, tuple[float, float]]] | None:
    """The sessions' last-five values with their 95 % CI over seeds, from ``trials.csv``."""
    path = folder / "trials.csv"
    if not path.exists():
        return None
    return session_last5(read_trials(path), len(cfg.iterations), summary["seeds"], success_grade)


def _experiment_section(out: Path, entry: ExperimentEntry, cfg: ExperimentConfig,
                        summary: dict[str, Any] | None, success_grade: float) -> list[str]:
    number, d = entry.key, f"experiment{entry.key}"
    its = ", ".join(map(str, cfg.iterations))
    title = f"Section {entry.section}: Experiment {number}" if entry.section else f"Experiment {number}"
    lines = ["", f"## {title}", "",
             f"Objects: {', '.join(cfg.objects)} "
             f"({'random order each iteration' if cfg.random_order else 'this order'}); "
             f"{len(cfg.iterations)} session(s) of {its} iterations, each from a fresh "
             f"`{cfg.policy}` policy; `{cfg.baseline_policy}` baseline of {cfg.baseline_iterations} "
             "iterations.", ""]
    if entry.paper:
        lines += [f"**Paper.** {entry.paper}", ""]
    fig = entry.figures or (None, None)
    if summary is not None:
        label = [f"Figure {f}: " if f else "" for f in fig]
        lines += [f"![{label[0]}average and minimal grade]({d}/grades.png)", "",
                  f"![{label[1]}success rate and stored examples]({d}/success_examples.png)", "",
                  experiment_table(summary, _session_ci(out / d, cfg, summary, success_grade))]
    else:
        lines.append(f"*missing: {d}/summary.json*")
    if entry.table2:
        lines += [f"### Table 2: acceptable ranges learned in Experiment {number}", "",
                  "Ours: the mean over seeds of each seed's final range; " + SD_LABEL + ", not a "
                  "confidence interval (claims.md gives the 95 % CI of the same ranges, from the same sample SD).",
                  "", _include(out / d / "table2.md")]
    lines.append(f"Files: [`{d}/trials.csv`]({d}/trials.csv) (one row per trial), "
                 f"[`{d}/summary.json`]({d}/summary.json), [`{d}/memory.json`]"
                 f"({d}/memory.json).")
    return lines


def _table3_section(out: Path, study_cfg: StudyConfig) -> list[str]:
    lines = ["", "## Section 5.3: Table 3, learning against the mechanical model", "",
              f"Experiment 2's memory (`experiment2/memory.json`, seed 0) judges the study's s5 "
              f"grasps ({study_cfg.objects} cones x {study_cfg.grasps_per_object}) by its ranges "
              "and stored examples; the mechanical model grades the same grasps.", "",
              _include(out / "table3" / "table3.md")]
    return lines


def _parts_section(out: Path, params: dict[str, Any], state: dict[str, Any],
                   exps: dict[str, ExperimentConfig]) -> list[str]:
    parts = state.get("parts", {})
    lines = ["## Parts", "", "| part | wall time | computed in the last invocation |",
             "|---|---|---|"]
    for name in part_names(exps, "vision" in parts):  # the report part too: claims.md is most of it
        p = parts.get(name, {})
        lines.append(f"| {name} | {_fmt_s(p.get('seconds'))} | "
                     f"{'yes' if p.get('ran') else 'no (reused)'} |")
    lines += ["", f"Reproduce with: `grasp-cell reproduce --out {out.name}"
              + (" --quick" if params["quick"] else "")
              + f" --seed {params['seed']} --seeds {params['seeds']} --backend "
              f"{params['backend']}`.", ""]
    return lines
