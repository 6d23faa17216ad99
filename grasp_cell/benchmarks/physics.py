"""The section 2 study graded by physics: grasps tried in the MuJoCo cell, logged in grasps.csv.

Every grasp is one cell trial (:class:`grasp_cell.cell.control.Trial`: place, top image, vision,
the strategy's grasp, safety, grasp, lift, side-camera grade). Besides the cell's grade each row
keeps what the tables and the predictors need, so they never rerun a trial: the 20 features of
the grasp on the top image, the Appendix A model's grade of the same grasp (mass properties from
the silhouette), the object's pose when the grasp was chosen and the grasping line in robot
coordinates with the pads' contact height (for the analytic measures of
:mod:`grasp_cell.benchmarks.quality`).

Seeds: grasp ``i`` of (seed index ``k``, strategy ``s``, object ``o``) draws from a
:class:`numpy.random.SeedSequence` of the run seed with spawn key (k, strategy number, CRC-32 of
the object's name, i); so a grasp is the same whatever the workers, the chunking, the order or
the other objects of the set. The unit of work is :func:`grade_chunk`, a plain function over one
:class:`Chunk` (one object, strategy and seed, a range of grasp indices), so any executor can
dispatch it. The driver alone appends rows to ``grasps.csv`` (fsynced row by row); a rerun skips
the grasps already there.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import zlib
from collections.abc import Sequence
from collections.abc import Set as AbstractSet
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

# grasp_cell.cell chooses MUJOCO_GL (a user's value wins) before anything imports mujoco: first
from grasp_cell.cell.control import CellWorld, Trial  # isort: skip
import mujoco  # noqa: I001  (after the backend choice above)

from grasp_cell.cell.objects.sets import ObjectRef
from grasp_cell.cell.camera.realism import RealismProfile
from grasp_cell.config import MechanicsConfig, PhysicsStudyConfig, TrialConfig
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import Executor
from grasp_cell.experiments.results import CsvSink
from grasp_cell.experiments.runner import check_params
from grasp_cell.experiments.spec import Execution, RunSpec
from grasp_cell.experiments.units import InPlanOrder, process_world, release_process_world
from grasp_cell.grasping import features as feat
from grasp_cell.grasping.policies import make_policy
from grasp_cell.grasping.strategies import STRATEGIES
from grasp_cell.study import mechanics
from grasp_cell.progress import progress_bar
from grasp_cell.trial import complete_trial

__all__ = ["GRASP_FIELDS", "Chunk", "grade_chunk", "grasp_seed", "plan_chunks", "read_grasps",
           "run_physics", "PhysicsRun"]

_POSE = ("obj_x", "obj_y", "obj_z", "obj_qw", "obj_qx", "obj_qy", "obj_qz")
_LINE = ("line1_x", "line1_y", "line2_x", "line2_y", "contact_z")
GRASP_FIELDS: tuple[str, ...] = (
    "seed_index", "strategy", "object", "grasp", "trial_seed", "mass_kg", "grade", "reason",
    "grading_reason", "held", "path", "safe", "p1_x", "p1_y", "p2_x", "p2_y", "f1", "f2_rad",
    "m_per_px", "model_torque", "model_grade", *feat.FEATURE_NAMES, *_POSE, *_LINE,
)
_INT = {"seed_index", "grasp", "trial_seed"}
_TEXT = {"strategy", "object", "reason", "grading_reason", "path"}
_BOOL = {"held", "safe"}


def _strategy_number(name: str) -> int:
    return int(name[1:]) if name[1:].isdigit() else sum(map(ord, name))


def grasp_seed(run_seed: int, seed_index: int, strategy: str, object_name: str, grasp: int) -> int:
    """The integer seed of one graded grasp, a function of its coordinates only."""
    key = (seed_index, _strategy_number(strategy), zlib.crc32(object_name.encode()), grasp)
    return int(np.random.SeedSequence(run_seed, spawn_key=key).generate_state(1, np.uint64)[0])


@dataclass(frozen=True)
class Chunk:
    """One unit of work: grasps ``grasps`` of ``strategy`` on ``obj`` for seed index ``seed_index``."""

    obj: ObjectRef
    strategy: str
    seed_index: int
    grasps: tuple[int, ...]
    run_seed: int
    trial: TrialConfig = TrialConfig()
    mechanics: MechanicsConfig = MechanicsConfig()
    realism: RealismProfile | None = None  # the cell's cameras and lights (None: clean)


def _contact_line(t: Trial, p1: np.ndarray, p2: np.ndarray) -> dict[str, float]:
    """The grasping line in robot (x, y) [m] and the height [m] where the pads meet the object:
    the middle of the overlap of the pads' span at the grasping height and the object's."""
    xy = t.calib.image_to_robot(np.vstack([p1, p2]), t.map_height)
    g = t.cell.geometry
    pad_bottom = g.grasp_height - g.tcp_to_pad_bottom
    pad_top = pad_bottom + 2 * float(g.pad_half_size[2])
    pos, quat = t.cell.object_pose()
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    z = t.obj.vertices @ rot.reshape(3, 3).T[:, 2] + pos[2]
    lo, hi = max(pad_bottom, float(z.min())), min(pad_top, float(z.max()))
    return {"line1_x": float(xy[0, 0]), "line1_y": float(xy[0, 1]), "line2_x": float(xy[1, 0]),
            "line2_y": float(xy[1, 1]), "contact_z": (lo + hi) / 2 if hi > lo else math.nan}


def _one(t: Trial, chunk: Chunk, policy: Any, i: int) -> dict[str, Any]:
    """One graded grasp as a grasps.csv row."""
    seed = grasp_seed(chunk.run_seed, chunk.seed_index, chunk.strategy, chunk.obj.name, i)
    obs = t.observe(np.random.default_rng(seed), seed=seed)
    row: dict[str, Any] = dict.fromkeys(GRASP_FIELDS, None)

    def chosen(obs: Any, proposal: Any) -> None:
        """What the tables need of the grasp, read before ``act`` moves the object."""
        pos, quat = t.cell.object_pose()  # at rest where the grasp was chosen
        row.update(zip(_POSE, map(float, (*pos, *quat))))
        sil = obs.silhouette
        if sil is not None and proposal.located:
            f = feat.features(sil, proposal.p1, proposal.p2)
            row.update(f)
            pts = sil.boundary.astype(float)
            p1, p2 = pts[proposal.p1], pts[proposal.p2]
            row.update(p1_x=float(p1[0]), p1_y=float(p1[1]), p2_x=float(p2[0]), p2_y=float(p2[1]))
            props = mechanics.mass_properties(sil.mask, sil.center, sil.axis, t.m_per_px, chunk.mechanics)
            torque = float(mechanics.rotation_torque(props, p1, p2, t.m_per_px, chunk.mechanics)[0])
            row["model_torque"] = torque
            row["model_grade"] = float(mechanics.grade(f["a1"], f["a2"], torque, chunk.mechanics))
            row.update(_contact_line(t, p1, p2))

    result = complete_trial(obs, policy, np.random.default_rng((seed, 1)), t.act, before_act=chosen)
    proposal, rec = result.proposal, result.record
    row.update(seed_index=chunk.seed_index, strategy=chunk.strategy, object=chunk.obj.name,
               grasp=i, trial_seed=seed, mass_kg=float(t.obj.mass), grade=float(rec.grade),
               reason=rec.reason, grading_reason=rec.grading_reason or None, held=rec.held,
               path=proposal.path, safe=rec.safe, f1=proposal.f1, f2_rad=proposal.f2,
               m_per_px=float(t.m_per_px))
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in row.items()}


def grade_chunk(chunk: Chunk) -> list[dict[str, Any]]:
    """Grade the chunk's grasps in the cell; one grasps.csv row per grasp, in grasp order."""
    # one compiled object at a time per process keeps a worker's memory small
    world = process_world((chunk.trial, chunk.obj, chunk.realism),
                          functools.partial(CellWorld, chunk.trial, objects=(chunk.obj,), max_cells=1,
                                            realism=chunk.realism))
    t = world.trial(chunk.obj.name)
    policy = make_policy(chunk.strategy)
    return [_one(t, chunk, policy, i) for i in chunk.grasps]


# ---- grasps.csv ---------------------------------------------------------------------------------


def _fmt(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return repr(v) if isinstance(v, float) else str(v)


def _parse(key: str, s: str) -> Any:
    if key in _TEXT:
        return s or None
    if s == "":
        return None
    if key in _INT:
        return int(s)
    if key in _BOOL:
        return s == "True"
    return float(s)


def read_grasps(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a grasps.csv, typed (None where empty), sorted by (seed index, strategy, object,
    grasp) so that what is computed from them does not depend on the order workers finished;
    a truncated last line is dropped."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such grasps.csv")
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]  # an interrupted write
    rows = []
    reader = csv.DictReader(io.StringIO(text, newline=""))
    if reader.fieldnames is None or tuple(reader.fieldnames) != GRASP_FIELDS:
        raise ConfigError(f"{path}: not a grasps.csv of this version (columns differ)")
    for line, raw in enumerate(reader, start=2):
        if None in raw or any(v is None for v in raw.values()):
            raise ConfigError(f"{path}: line {line}: expected {len(GRASP_FIELDS)} fields")
        try:
            rows.append({k: _parse(k, raw[k]) for k in GRASP_FIELDS})
        except ValueError as exc:
            raise ConfigError(f"{path}: line {line}: invalid value ({exc})") from None
    return sorted(rows, key=lambda r: (r["seed_index"], r["strategy"], r["object"], r["grasp"]))


class _Sink(CsvSink):
    """grasps.csv rows (NaN written empty), counted, each ticking the progress bar."""

    def __init__(self, path: Path, bar: Any) -> None:
        super().__init__(path, GRASP_FIELDS)
        self.bar, self.written = bar, 0

    def write(self, row: dict[str, Any]) -> None:
        self._w.writerow([_fmt(row[k]) for k in self.fields])
        self._sync()
        self.written += 1
        self.bar.update(1)


# ---- the run ------------------------------------------------------------------------------------


def plan_chunks(objects: Sequence[ObjectRef], config: PhysicsStudyConfig,
                done: AbstractSet[tuple[int, str, str, int]] = frozenset(),
                trial: TrialConfig = TrialConfig(), realism: RealismProfile | None = None) -> list[Chunk]:
    """The chunks still to grade: every (seed index, strategy, object), grasps not in ``done``."""
    unknown = [s for s in config.strategies if s not in STRATEGIES]
    if unknown:
        raise ConfigError(f"--strategies {','.join(unknown)}: choose among {', '.join(STRATEGIES)}")
    out = []
    # object outermost: one worker compiles an object once for all its strategies and seeds
    for obj in objects:
        for s in config.strategies:
            n = config.grasps if s == "s5" else config.table1_grasps
            for k in range(config.seeds):
                todo = [i for i in range(n) if (k, s, obj.name, i) not in done]
                for a in range(0, len(todo), config.chunk):
                    out.append(Chunk(obj, s, k, tuple(todo[a:a + config.chunk]), config.seed, trial,
                                     realism=realism))
    return out


@dataclass(frozen=True)
class PhysicsRun:
    """A finished physics study: its folder, grasps.csv and how many grasps ran now."""

    out: Path
    grasps_csv: Path
    ran: int
    total: int


def run_physics(spec: RunSpec, out: str | Path, config: PhysicsStudyConfig = PhysicsStudyConfig(),
                execution: Execution | None = None, *, trial: TrialConfig = TrialConfig(),
                executor: Executor | None = None) -> PhysicsRun:
    """Grade (or finish grading) the study's grasps into ``out/grasps.csv``.

    ``spec`` is the run (:class:`~grasp_cell.experiments.spec.RunSpec`, checked as every
    command's): its ``objects``, its ``realism`` (the cell's cameras and lights) and its
    ``seeds`` and ``run_seed``, which are the study's (they replace ``config``'s ``seeds`` and
    ``seed``); all are recorded in run.json, which a resume compares. The chunks run where
    ``execution`` says (default: one local process), or on ``executor``, one already made; rows
    are sorted on read, so the tables do not depend on where or in which order chunks ran."""
    execution = execution or Execution(workers=1)
    spec = spec.check(execution)
    if spec.world != "cell" or spec.engine != "mujoco" or spec.cell is not None or spec.batch is not None:
        raise ConfigError("study physics: grades in the cell on MuJoCo's C library, with the scene's physics "
                          "(world='cell', engine='mujoco', no cell=)")
    config = replace(config, seeds=spec.seeds, seed=spec.run_seed)
    objects, realism = spec.objects, spec.realism
    if config.grasps < 1 or config.chunk < 1:
        raise ConfigError("--grasps and the chunk size must be >= 1")
    if not objects:
        raise ConfigError("--objects: the set is empty")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = {"study": asdict(config), "objects": [asdict(o) for o in objects], "trial": asdict(trial)}
    if realism is not None:
        params["realism"] = realism.to_dict()
    check_params(out, params)
    csv_path = out / "grasps.csv"
    done_rows = read_grasps(csv_path) if csv_path.exists() and csv_path.stat().st_size else []
    done = {(r["seed_index"], r["strategy"], r["object"], r["grasp"]) for r in done_rows}
    total = sum(len(c.grasps) for c in plan_chunks(objects, config, frozenset(), trial))
    chunks = plan_chunks(objects, config, done, trial, realism)
    bar = progress_bar(total, "physics study", initial=len(done), enabled=execution.progress, unit="grasp")
    sink = _Sink(csv_path, bar)
    # grasps.csv in the plan's order whatever order the chunks finish in: one worker's bytes
    chunk_of = {(c.seed_index, c.strategy, c.obj.name, g): i for i, c in enumerate(chunks) for g in c.grasps}
    ordered = InPlanOrder([(i, len(c.grasps)) for i, c in enumerate(chunks)],
                          lambda r: chunk_of[(r["seed_index"], r["strategy"], r["object"], r["grasp"])], sink.write)
    try:
        (executor or execution.make_executor()).map(grade_chunk, chunks, ordered.put, cleanup=release_process_world)
    finally:
        bar.close()
        sink.close()
    return PhysicsRun(out, csv_path, sink.written, total)
