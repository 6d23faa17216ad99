"""Parameter sweeps: an experiment over a grid of physical or learning parameters x seeds.

``grasp-cell sweep --experiment 2 --set gripper.pad_torsion=0.004,0.007,0.01 --seeds 5 --out DIR``
runs the experiment once per grid point, each in its own folder ``DIR/pointNN`` (a complete,
resumable experiment run: :func:`~grasp_cell.experiments.runner.run_experiment`, with every
seed's units), and writes

- ``sweep.json``: the grid (checked when a sweep resumes in the same ``DIR``);
- ``sweep.csv``: one row per grid point x seed: the baseline's and the learned mean grade and
  success rate (learned: the last five iterations of each session, as in ``summary.json``'s
  gain), the gains and the examples stored at the end of the last session;
- ``sweep.md``: mean and 95% confidence half-width over seeds per grid point;
- ``sweep.png``: the gains against each swept parameter with 95% bands (a heatmap of the grade
  gain for two parameters).

Physical parameters (``gripper.*``, ``object.mass_scale``) change the compiled cell through ``MjSpec``
(:class:`~grasp_cell.config.WorkcellConfig`); learning parameters (``learning.*``) the
:class:`~grasp_cell.config.LearningConfig`. Every name and value is checked before any trial.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from grasp_cell._io import csv_text, figure_png, write_atomic
from grasp_cell.cell.objects.fit import cell_limits
from grasp_cell.cell.objects.lookup import get_object
from grasp_cell.cell.workcell import PAD_GEOMS, CellGeometry, CellNames, check_liftable, compile_cell, scaled_mass
from grasp_cell.config import ExperimentConfig, LearningConfig, ObjectsConfig, WorkcellConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import Executor
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.runner import check_params, run_experiment
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.experiments.summary import KIND_BASELINE, KIND_LEARN, ci95, iteration_stats, mean_ci_text
from grasp_cell.progress import PartsProgress
from grasp_cell.registry import Registry

__all__ = ["MEASURES", "PARAMETERS", "SweepParameter", "SweepResult", "configs", "current_values", "grid",
           "parse_set", "plot_sweep", "run_sweep", "seed_measures", "write_outputs"]


@dataclass(frozen=True)
class SweepParameter:
    """A parameter ``--set`` accepts: its unit, the sane range and what it is."""

    name: str
    unit: str
    low: float
    high: float
    what: str
    integer: bool = False

    @property
    def physical(self) -> bool:
        """Changes the compiled cell (so needs ``--backend cell``)."""
        return self.name.startswith(("gripper.", "object."))


#: The sweepable parameters. Ranges: where the model still means what it says (the pads' torsion
#: (2/3) mu a for a contact patch radius a up to the pad's 17 mm half-diagonal at mu up to 2.5;
#: the grip servo saturates, an exact force, up to 64 N: WorkcellConfig.grip_force).
PARAMETERS: Registry[SweepParameter] = Registry("--set", {p.name: p for p in (
    SweepParameter("gripper.pad_friction", "-", 0.1, 3.0, "pads' sliding friction coefficient"),
    SweepParameter("gripper.pad_torsion", "m", 0.0, 0.03,
                   "pads' torsional friction: soft-finger resistance to spin about the grip axis"),
    SweepParameter("gripper.force", "N", 1.0, 64.0, "squeeze per pad when the gripper is closed"),
    SweepParameter("gripper.pad_solref", "s", 0.004, 0.05,
                   "pads' contact time constant (solref[0]): longer is softer; 0.004 = 2 x timestep, the stiffest"),
    SweepParameter("object.mass_scale", "-", 0.1, 5.0, "every object's mass times this"),
    SweepParameter("learning.store_grade", "grade", 50.0, 100.0, "a trial graded >= this is stored"),
    SweepParameter("learning.remove_average", "grade", 0.0, 100.0,
                   "an example whose average falls below this is removed"),
    SweepParameter("learning.portion_trials", "trials", 1.0, 1000.0,
                   "Portion = exp(-n / portion_trials): how soon stored grasps take over"),
    SweepParameter("learning.max_heuristic_tries", "candidates", 1, 200,
                   "failed candidates before the plain heuristic", integer=True),
)}, hint="; grasp-cell sweep --list shows them")

MEASURES = ("baseline_grade", "learned_grade", "gain_grade", "baseline_success", "learned_success",
            "gain_success", "examples")


def current_values(cell: WorkcellConfig = WorkcellConfig(),
                   learning: LearningConfig = LearningConfig()) -> dict[str, float]:
    """Every parameter's value now: the physical ones read from the compiled cell."""
    values = {k: v for k, v in _cell_values(cell).items() if k in PARAMETERS}
    for f in fields(LearningConfig):
        if f"learning.{f.name}" in PARAMETERS:
            values[f"learning.{f.name}"] = float(getattr(learning, f.name))
    return values


def _cell_values(cell: WorkcellConfig) -> dict[str, float]:
    """The pads' friction (sliding, torsional, rolling) and solref, the grip force of the compiled
    cell, and the object mass scale."""
    model = compile_cell(None, cell)
    geometry = CellGeometry.read(model, CellNames.resolve(model))
    pad = model.geom(PAD_GEOMS[0]).id
    friction = model.geom_friction[pad]
    return {"gripper.pad_friction": float(friction[0]), "gripper.pad_torsion": float(friction[1]),
            "gripper.pad_rolling": float(friction[2]), "gripper.force": float(geometry.grip_force),
            "gripper.pad_solref": float(model.geom_solref[pad][0]),
            "gripper.pad_dampratio": float(model.geom_solref[pad][1]), "object.mass_scale": cell.object_mass_scale}


def parse_set(text: str) -> tuple[str, tuple[float, ...]]:
    """``"gripper.force=5,10,20"`` -> ("gripper.force", (5.0, 10.0, 20.0)), each value checked."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not raw.strip():
        raise ConfigError(f"--set {text!r}: expected NAME=V1[,V2...]")
    param = PARAMETERS.get(name)
    if param is None:
        raise ConfigError(f"--set {name}: unknown parameter; grasp-cell sweep --list shows them "
                          f"({', '.join(PARAMETERS)})")
    values = []
    for v in raw.split(","):
        try:
            x = float(v)
        except ValueError:
            raise ConfigError(f"--set {name}: {v.strip()!r} is not a number") from None
        if not (math.isfinite(x) and param.low <= x <= param.high):
            raise ConfigError(f"--set {name}={v.strip()}: outside the sane range "
                              f"[{param.low:g}, {param.high:g}] {param.unit}")
        if param.integer and not x.is_integer():
            raise ConfigError(f"--set {name}={v.strip()}: must be an integer")
        values.append(x)
    if len(set(values)) != len(values):
        raise ConfigError(f"--set {name}: a value is given twice")
    return name, tuple(values)


def grid(sets: Sequence[tuple[str, Sequence[float]]], backend: str) -> list[dict[str, float]]:
    """The grid points (the first parameter varies slowest), checked against ``backend``."""
    names = [n for n, _ in sets]
    if not names:
        raise ConfigError("sweep: give at least one --set NAME=V1[,V2...]")
    if len(set(names)) != len(names):
        raise ConfigError(f"--set: a parameter is set twice ({', '.join(names)})")
    for n in names:
        if PARAMETERS[n].physical and backend != "cell":
            raise ConfigError(f"--set {n}: a parameter of the MuJoCo cell; use --backend cell")
    return [dict(zip(names, combo)) for combo in itertools.product(*(v for _, v in sets))]


def configs(point: dict[str, float], learning: LearningConfig = LearningConfig()
            ) -> tuple[WorkcellConfig | None, LearningConfig]:
    """The cell physics (None: unchanged) and the learning config of one grid point."""
    physical = {k: v for k, v in point.items() if PARAMETERS[k].physical}
    cell = None
    if physical:
        now = _cell_values(WorkcellConfig())
        friction = (physical.get("gripper.pad_friction", now["gripper.pad_friction"]),
                    physical.get("gripper.pad_torsion", now["gripper.pad_torsion"]),
                    now["gripper.pad_rolling"])
        solref = (None if "gripper.pad_solref" not in physical else
                  (physical["gripper.pad_solref"], now["gripper.pad_dampratio"]))
        cell = WorkcellConfig(pad_friction=friction, grip_force=physical.get("gripper.force"), pad_solref=solref,
                              object_mass_scale=physical.get("object.mass_scale", 1.0))
    changes: dict[str, Any] = {k.split(".", 1)[1]: (int(v) if PARAMETERS[k].integer else v)
               for k, v in point.items() if k.startswith("learning.")}
    return cell, replace(learning, **changes)


def check_objects_liftable(experiment: ExperimentConfig, points: list[dict[str, float]],
                           point_configs: list[tuple[WorkcellConfig | None, LearningConfig]]) -> None:
    """A grid point whose pads cannot hold one of the experiment's objects at all (weak grip,
    slippery pads: :func:`~grasp_cell.cell.workcell.check_liftable`) is refused before any trial."""
    specs = [get_object(name) for name in experiment.objects]
    for point, (cell, _) in zip(points, point_configs):
        if cell is None:
            continue
        geometry = cell_limits(ObjectsConfig(), cell).geometry
        for spec in specs:
            try:
                check_liftable(scaled_mass(spec, cell.object_mass_scale), geometry)
            except ConfigError as exc:
                raise ConfigError(f"--set {_point_label(point)}: {exc}".split("; give a")[0]) from None


def seed_measures(rows: Sequence[dict[str, Any]], experiment: ExperimentConfig, seeds: int,
                  learning: LearningConfig) -> list[dict[str, float]]:
    """Per seed: baseline and learned (last five iterations of each session) mean grade and
    success rate [%], their gains, and the examples stored at the end of the last session."""
    st = iteration_stats(rows, learning.success_grade)
    out = []
    last = len(experiment.iterations) - 1
    for k in range(seeds):
        m: dict[str, float] = {}
        for measure, col in (("average", "grade"), ("success", "success")):
            base = float(np.mean([x[measure] for x in st[(k, KIND_BASELINE, 0)]]))
            learned = float(np.mean([np.mean([x[measure] for x in st[(k, KIND_LEARN, s)][-5:]])
                                     for s in range(last + 1)]))
            m[f"baseline_{col}"], m[f"learned_{col}"], m[f"gain_{col}"] = base, learned, learned - base
        m["examples"] = st[(k, KIND_LEARN, last)][-1]["examples"]
        out.append(m)
    return out


# ---- the sweep ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepResult:
    """Where a sweep wrote its files, and its rows (one per grid point x seed)."""

    out: Path
    rows: list[dict[str, Any]]
    trials: int  # trials run now (not replayed)


def _point_label(point: dict[str, float]) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in point.items())


def run_sweep(
    spec: RunSpec,
    sets: Sequence[tuple[str, Sequence[float]]],
    out: str | os.PathLike[str],
    *,
    execution: Execution | None = None,
    executor: Executor | None = None,
) -> SweepResult:
    """Run (or resume) ``spec``'s experiment at every grid point of ``sets`` with its seeds into
    ``out``; see the module docstring for the files. Its realism is the cell's cameras and lights
    at every point (recorded in sweep.json and each point's run.json); its learning parameters
    are those a point does not set."""
    execution = execution or Execution()
    spec = spec.check(execution)
    experiment, backend, learning, realism = spec.experiment, spec.world, spec.learning, spec.realism
    if experiment is None:
        raise ConfigError("sweep: the spec has no experiment (RunSpec.experiment)")
    points = grid(sets, backend)
    if experiment.baseline_iterations < 1:
        raise ConfigError("sweep: the gains are against the baseline; give --baseline-iterations >= 1")
    point_configs = [configs(p, learning) for p in points]  # every value checked before a trial
    if backend == "cell":
        check_objects_liftable(experiment, points, point_configs)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = {"experiment": asdict(experiment), "grid": points, "seeds": spec.seeds,
              "run_seed": spec.run_seed, "backend": backend, "learning": asdict(learning)}
    if realism is not None:
        params["realism"] = realism.to_dict()
    check_params(out, params, "sweep.json", "another sweep")
    trials = sum(experiment.iterations) + experiment.baseline_iterations
    bar = PartsProgress({f"point {i}": spec.seeds * trials * len(experiment.objects) for i in range(len(points))},
                        "sweep", enabled=execution.progress)
    executor = executor if executor is not None else execution.make_executor()
    with bar, executor:
        rows, ran = _run_points(spec, points, point_configs, out, bar, execution, executor)
    write_outputs(out, points, rows, spec.seeds)
    return SweepResult(out=out, rows=rows, trials=ran)


def _run_points(spec: RunSpec, points: list[dict[str, float]],
                point_configs: list[tuple[WorkcellConfig | None, LearningConfig]], out: Path,
                bar: PartsProgress, execution: Execution, executor: Executor) -> tuple[list[dict[str, Any]], int]:
    """Each grid point's experiment (resumed from its folder); its rows per seed."""
    assert spec.experiment is not None
    rows: list[dict[str, Any]] = []
    ran = 0
    for i, (point, (cell, learn)) in enumerate(zip(points, point_configs)):
        bar.set_postfix_str(f"point {i}: {_point_label(point)}")
        # the physics go into run.json through the variant: a resume checks them too
        variant = _point_label({k: v for k, v in point.items() if PARAMETERS[k].physical}) if cell is not None else ""
        name = f"{spec.experiment.name} [{_point_label(point)}]"
        point_spec = spec.replace(experiment=replace(spec.experiment, name=name),
                                  learning=learn, cell=cell, variant=variant)
        res = run_experiment(point_spec, out / f"point{i:02d}", execution=execution, executor=executor, figures=False)
        bar.update(1)
        ran += res.trials
        trial_rows = read_trials(out / f"point{i:02d}" / "trials.csv")
        for k, m in enumerate(seed_measures(trial_rows, spec.experiment, spec.seeds, learn)):
            rows.append({"point": i, **point, "seed": k, **m})
    return rows, ran


def write_outputs(out: Path, points: list[dict[str, float]], rows: list[dict[str, Any]], seeds: int) -> None:
    """sweep.csv, sweep.md and sweep.png from the rows of every grid point x seed."""
    names = list(points[0])
    header = ["point", *names, "seed", *MEASURES]
    write_atomic(out / "sweep.csv", csv_text([header, *[[_fmt(r[h]) for h in header] for r in rows]]))
    lines = [f"# Sweep: {len(points)} grid points x {seeds} seed(s)", "",
             ("Mean ± 95% confidence half-width over seeds (Student t). " if seeds >= 2 else
              "Mean of one seed: no confidence interval (run --seeds 2 or more for one). ") + "Learned: the last five "
             "iterations of each session; gain: learned minus the heuristic baseline; "
             "grades 0-100, success rates in %.", "",
             "| point | " + " | ".join(f"{n} [{PARAMETERS[n].unit}]" for n in names) + " | "
             + " | ".join(MEASURES) + " |",
             "|" + "---|" * (2 + len(names) + len(MEASURES) - 1)]
    for i, p in enumerate(points):
        pr = [r for r in rows if r["point"] == i]
        cells = []
        for m in MEASURES:
            values = [r[m] for r in pr]
            cells.append(mean_ci_text(*ci95(values), len(values)))
        lines.append(f"| {i} | " + " | ".join(f"{p[n]:g}" for n in names) + " | " + " | ".join(cells) + " |")
    write_atomic(out / "sweep.md", "\n".join(lines) + "\n")
    plot_sweep(out / "sweep.png", points, rows)


def _fmt(v: Any) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def plot_sweep(path: Path, points: list[dict[str, float]], rows: list[dict[str, Any]]) -> Path:
    """The grade and success gains against each parameter (mean over the other parameters'
    values and the seeds, 95% band); with two parameters, a heatmap of the grade gain."""
    names = list(points[0])
    heat = len(names) == 2
    fig = Figure(figsize=(4.5 * (len(names) + heat), 3.8))
    axes = np.atleast_1d(fig.subplots(1, len(names) + heat))
    for ax, n in zip(axes, names):
        xs = sorted({p[n] for p in points})
        for m, label in (("gain_grade", "grade gain"), ("gain_success", "success gain [%]")):
            ci = [ci95([r[m] for r in rows if r[n] == x]) for x in xs]
            mean, half = np.array([c[0] for c in ci]), np.array([c[1] for c in ci])
            line, = ax.plot(xs, mean, marker="o", label=label)
            ax.fill_between(xs, mean - half, mean + half, color=line.get_color(), alpha=0.2)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel(f"{n} [{PARAMETERS[n].unit}]")
        ax.set_ylabel("learned - baseline")
        ax.legend(fontsize=8)
    if heat:
        a, b = names
        xa, xb = sorted({p[a] for p in points}), sorted({p[b] for p in points})
        z = np.array([[np.mean([r["gain_grade"] for r in rows if r[a] == va and r[b] == vb])
                       for va in xa] for vb in xb])
        im = axes[-1].imshow(z, origin="lower", aspect="auto", cmap="viridis")
        axes[-1].set_xticks(range(len(xa)), [f"{v:g}" for v in xa])
        axes[-1].set_yticks(range(len(xb)), [f"{v:g}" for v in xb])
        axes[-1].set_xlabel(a)
        axes[-1].set_ylabel(b)
        axes[-1].set_title("grade gain (mean over seeds)")
        fig.colorbar(im, ax=axes[-1])
    fig.tight_layout()
    return figure_png(fig, path, dpi=100)
