"""The grasp-policy benchmark: one versioned protocol, one result card per policy.

A protocol (``protocols/v1.toml`` beside this module, :func:`load_protocol`) fixes every size; its
sha256 goes into every card, and a later change is a new file (``v2``). :func:`run_benchmark`
runs it for one policy into a folder, each part a resumable run of
:func:`~grasp_cell.experiments.runner.run_experiment` (``<profile>/seen/<policy>/`` ...):

- **seen**: Experiment 2's objects, one learning session from the empty memory; per seed the
  success rate and mean grade over the last iterations, the trials until one iteration's window
  first reaches the target success (censored at the run's trials where it never does) and the
  area under the learning curve (the mean of each iteration's success rate);
- **unseen**: a fixed first part of the held-out set, from each seed's state at the end of its
  seen run, memory frozen and still learning (:mod:`.generalize`'s test seed: other placements);
- **realism**: both under every profile of the protocol;
- **difficulty**: the unseen objects in bins by the baseline's success on them (clean);
- **efficiency**: a few trials per seed with the seen state frozen, timed: simulated seconds
  per trial, simulated mean picks per hour (success x 3600 / simulated trial time), wall seconds
  per trial on the machine the card names.

Every measure is the mean and 95 % CI over seeds, paired against the baseline (s5) on the same
trials (the per-seed difference, its CI and a paired t-test). The card (``card.json``, validated
against ``card.schema.json``; ``card.md``; ``card.png``) records the protocol's sha256 and any
size override (:class:`Sizes`: such a card is not comparable to the full protocol's), the package
version and git commit, the object sets' sha256s, the realism profiles' parameters, the machine
and the wall time. :mod:`.leaderboard` ranks cards of one protocol.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import platform
import re
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell import __version__
from grasp_cell._io import figure_png, read_toml, write_atomic
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import Executor
from grasp_cell.experiments.registry import EXPERIMENTS, WORLDS
from grasp_cell.experiments.results import read_trials
from grasp_cell.experiments.runner import RunResult, check_params, run_experiment
from grasp_cell.experiments.spec import Execution, RunSpec, available_cores
from grasp_cell.experiments.summary import KIND_LEARN, ci95, integer_xticks
from grasp_cell.grasping.policies import POLICIES, PolicyEntry, make_policy
from grasp_cell.report.generalize import HELD_OUT_CONES, ObjectSetChoice, held_out_seed, resolve_set
from grasp_cell.trial import GraspPolicy, run_trial

__all__ = ["CARD_VERSION", "PROTOCOLS", "Protocol", "Sizes", "benchmark", "benchmark_env", "card_markdown",
           "load_protocol", "protocol_path", "read_card", "run_benchmark", "slug", "validate_card"]

#: the card format's version (card.schema.json's ``card_version``)
CARD_VERSION = 1
_HERE = resources.files("grasp_cell.report")
#: the shipped protocols, by name (files protocols/<name>.toml)
PROTOCOLS = ("v1",)
_BIN_NAMES = {1: ("all",), 2: ("easy", "hard"), 3: ("easy", "medium", "hard")}


def protocol_path(name: str) -> Path:
    """The file of the shipped protocol ``name``, or a one-line ConfigError listing them."""
    if name not in PROTOCOLS:
        raise ConfigError(f"--protocol {name!r}: unknown protocol; choose one of {', '.join(PROTOCOLS)}")
    return Path(str(_HERE / "protocols" / f"{name}.toml"))


@dataclass(frozen=True)
class Sizes:
    """A smaller protocol for tests and trials of a setup: each field set replaces the protocol's
    (``seen_objects``/``unseen_objects``: the sets' first objects; ``world="mechanical"``: the
    section 2 model, clean only). A card made with any of them records them and is not
    comparable to the full protocol's cards."""

    seen_objects: int | None = None
    seen_iterations: int | None = None
    last_iterations: int | None = None
    unseen_objects: int | None = None
    unseen_iterations: int | None = None
    efficiency_trials: int | None = None
    world: str | None = None

    def given(self) -> dict[str, Any]:
        """The fields set, by name."""
        return {k: v for k, v in asdict(self).items() if v is not None}


@dataclass(frozen=True)
class Protocol:
    """A protocol file's values (see ``protocols/v1.toml`` for what each means), with the file's
    sha256 and the size overrides applied (``overrides``: what :class:`Sizes` changed)."""

    name: str
    sha256: str
    baseline: str
    seeds: int
    run_seed: int
    success_grade: float
    seen_set: str
    seen_iterations: int
    last_iterations: int
    target_success: float
    unseen_set: str
    unseen_objects: int
    unseen_iterations: int
    profiles: tuple[str, ...]
    bins: int
    efficiency_trials: int
    score: tuple[str, ...]
    world: str = "cell"
    seen_objects: int | None = None
    overrides: dict[str, Any] = field(default_factory=dict)

    def identity(self) -> dict[str, Any]:
        """What two comparable cards share: the protocol's name, sha256 and overrides."""
        return {"name": self.name, "sha256": self.sha256, "overrides": dict(self.overrides)}


def _table(data: dict[str, Any], key: str, source: str) -> dict[str, Any]:
    t = data.get(key)
    if not isinstance(t, dict):
        raise ConfigError(f"{source}: no [{key}] table")
    return t


def _value(table: dict[str, Any], key: str, kind: type | tuple[type, ...], source: str) -> Any:
    v = table.get(key)
    if not isinstance(v, kind) or isinstance(v, bool):
        raise ConfigError(f"{source}: {key} = {v!r} is missing or not a {getattr(kind, '__name__', kind)}")
    return v


def load_protocol(name: str = "v1", sizes: Sizes | None = None) -> Protocol:
    """The shipped protocol ``name`` (:data:`PROTOCOLS`), with ``sizes`` applied."""
    path = protocol_path(name)
    raw = path.read_bytes()
    data = read_toml(path)
    src = f"protocol {name}"
    seen, unseen = _table(data, "seen", src), _table(data, "unseen", src)
    profiles = tuple(_value(_table(data, "realism", src), "profiles", list, src))
    pr = Protocol(
        name=_value(data, "name", str, src), sha256=hashlib.sha256(raw).hexdigest(),
        baseline=_value(data, "baseline", str, src), seeds=_value(data, "seeds", int, src),
        run_seed=_value(data, "run_seed", int, src),
        success_grade=float(_value(data, "success_grade", (int, float), src)),
        seen_set=_value(seen, "set", str, src), seen_iterations=_value(seen, "iterations", int, src),
        last_iterations=_value(seen, "last_iterations", int, src),
        target_success=float(_value(seen, "target_success", (int, float), src)),
        unseen_set=_value(unseen, "set", str, src), unseen_objects=_value(unseen, "objects", int, src),
        unseen_iterations=_value(unseen, "iterations", int, src), profiles=profiles,
        bins=_value(_table(data, "difficulty", src), "bins", int, src),
        efficiency_trials=_value(_table(data, "efficiency", src), "trials", int, src),
        score=tuple(_value(_table(data, "score", src), "measures", list, src)))
    return apply_sizes(pr, sizes) if sizes is not None else pr


def apply_sizes(pr: Protocol, sizes: Sizes) -> Protocol:
    """``pr`` with the sizes ``sizes`` sets, each checked; they are recorded in ``overrides``."""
    given = sizes.given()
    for k, v in given.items():
        if k != "world" and (not isinstance(v, int) or v < 1):
            raise ConfigError(f"benchmark size {k} = {v!r}: must be an integer >= 1")
    if "world" in given:
        WORLDS[given["world"]]
    given = {k: v for k, v in given.items() if getattr(pr, k) != v}  # the protocol's own value: no override
    changes = {k: v for k, v in given.items() if k != "seen_objects"}
    out = replace(pr, **changes, seen_objects=sizes.seen_objects, overrides={**pr.overrides, **given})
    if out.world == "mechanical":
        out = replace(out, profiles=("clean",))  # the mechanical model has no cameras
    if out.last_iterations > out.seen_iterations:
        raise ConfigError(f"benchmark sizes: last_iterations {out.last_iterations} > seen_iterations "
                          f"{out.seen_iterations}")
    return out


# ---- the runs -------------------------------------------------------------------------------------

def slug(policy: str) -> str:
    """A folder name for a policy name (an import path's colon and dots kept readable)."""
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", policy)


@dataclass(frozen=True)
class _Sets:
    seen: ObjectSetChoice
    unseen: ObjectSetChoice


def _sets(pr: Protocol) -> _Sets:
    seen = resolve_set(pr.seen_set, pr.world, pr.seen_objects, "protocol seen set")
    unseen_set = HELD_OUT_CONES if pr.world == "mechanical" else pr.unseen_set
    unseen = resolve_set(unseen_set, pr.world, pr.unseen_objects, "protocol unseen set")
    if len(unseen.names) < pr.bins:
        raise ConfigError(f"protocol {pr.name}: {len(unseen.names)} unseen object(s) for {pr.bins} difficulty bins")
    return _Sets(seen, unseen)


def _profile(name: str) -> Any:
    from grasp_cell.cell.camera.realism import active, load_profile  # noqa: PLC0415 (the cell's imports)

    return active(load_profile(name, "protocol realism"))


def _state_texts(states: dict[tuple[int, str, int], dict[str, Any] | None] | None) -> dict[int, str]:
    return {k: json.dumps(st, indent=1) + "\n" for (k, kind, _), st in sorted((states or {}).items())
            if kind == KIND_LEARN and st}


@dataclass
class _Arms:
    """Run folders of one realism profile: seen and unseen, of the policy and the baseline."""

    seen: Path
    seen_base: Path
    frozen: Path
    learning: Path
    unseen_base: Path
    states: dict[int, str]


def _run_profile(policy: str, pr: Protocol, sets: _Sets, base_spec: RunSpec, out: Path,
                 run: Callable[[RunSpec, Path], RunResult], base_out: Path) -> _Arms:
    """Run (or resume) one realism profile's seen and unseen runs of ``policy`` into ``out`` and
    the baseline's into ``base_out`` (``out`` itself, or the profile folder of a card that has them)."""
    seen_cfg = replace(EXPERIMENTS["2"].config, name="benchmark-seen", objects=sets.seen.names,
                       iterations=(pr.seen_iterations,), baseline_iterations=0)
    test_cfg = replace(seen_cfg, name="benchmark-unseen", objects=sets.unseen.names,
                       iterations=(pr.unseen_iterations,))
    seen_spec = base_spec.replace(objects=tuple(sets.seen.refs), baseline=False)
    test_spec = base_spec.replace(objects=tuple(sets.unseen.refs), baseline=False,
                                  run_seed=held_out_seed(base_spec.run_seed))
    folder = {p: slug(p) for p in (policy, pr.baseline)}
    seen_dirs = {}
    states: dict[int, str] = {}
    for p in dict.fromkeys((policy, pr.baseline)):
        d = (base_out if p == pr.baseline else out) / "seen" / folder[p]
        res = run(seen_spec.replace(experiment=replace(seen_cfg, policy=p)), d)
        seen_dirs[p] = d
        if p == policy:
            states = _state_texts(res.states)
    base = base_out / "unseen" / folder[pr.baseline]
    run(test_spec.replace(experiment=replace(test_cfg, policy=pr.baseline)), base)
    if states and policy != pr.baseline:
        arms = {}
        for mode in ("frozen", "learning"):
            d = out / "unseen" / f"{folder[policy]}-{mode}"
            run(test_spec.replace(experiment=replace(test_cfg, policy=policy), start_states=tuple(states.items()),
                                  frozen=mode == "frozen"), d)
            arms[mode] = d
        frozen, learning = arms["frozen"], arms["learning"]
    else:  # nothing learned to carry over: the unseen trials once, frozen and learning alike
        frozen = learning = (base_out if policy == pr.baseline else out) / "unseen" / folder[policy]
        if policy != pr.baseline:
            run(test_spec.replace(experiment=replace(test_cfg, policy=policy)), frozen)
    return _Arms(seen_dirs[policy], seen_dirs[pr.baseline], frozen, learning, base, states)


def _efficiency_sample(policy: str, pr: Protocol, sets: _Sets, spec: RunSpec, states: dict[int, str],
                       execution: Execution) -> dict[str, list[float]]:
    """Per seed, the mean simulated and wall seconds of ``pr.efficiency_trials`` trials on the seen
    objects, the seed's seen state frozen (trial seeds from the run seed: the baseline's are the same)."""
    from grasp_cell.experiments.units import close_world  # noqa: PLC0415

    world = spec.replace(objects=tuple(sets.seen.refs)).world_factory(execution)()
    sim: list[float] = []
    wall: list[float] = []
    try:
        for k in range(spec.seeds):
            p: GraspPolicy = make_policy(policy)
            if k in states:
                p.set_state(json.loads(states[k]), f"seed {k}'s seen state")
            p = p.frozen()
            s_sum = w_sum = 0.0
            for j in range(pr.efficiency_trials):
                seed = int(np.random.SeedSequence(spec.run_seed, spawn_key=(29, k, j)).generate_state(1)[0])
                obj = sets.seen.names[int(np.random.default_rng(seed).integers(len(sets.seen.names)))]
                t0 = time.perf_counter()
                res = run_trial(world, obj, p, np.random.default_rng((seed, 0)),
                                policy_rng=np.random.default_rng((seed, 1)))
                w_sum += time.perf_counter() - t0
                s_sum += float(res.record.sim_s)
            sim.append(s_sum / pr.efficiency_trials)
            wall.append(w_sum / pr.efficiency_trials)
    finally:
        close_world(world)
    return {"sim_s": sim, "wall_s": wall}


def machine() -> dict[str, Any]:
    """The machine a card was measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"host": platform.node(), "system": f"{platform.system()} {platform.release()}", "cpu": cpu,
            "cores": os.cpu_count() or 1, "usable_cores": available_cores(), "python": platform.python_version()}


def git_commit() -> str | None:
    """The package's git commit (with ``+dirty`` for uncommitted changes), None outside a checkout."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def run_benchmark(policy: str, out: str | os.PathLike[str], protocol: Protocol | None = None, *,
                  seeds: int | None = None, execution: Execution | None = None,
                  executor: Executor | None = None, baseline_from: str | os.PathLike[str] | None = None
                  ) -> dict[str, Any]:
    """Run (or resume) ``protocol`` (default v1) for the policy ``policy`` (a registry name or
    ``module:Class``) into ``out``; write and return the card (see the module docstring).
    ``seeds`` replaces the protocol's number of seeds (recorded in the card). ``baseline_from``:
    another card's folder of the same protocol and seeds, whose baseline runs this card reads
    (and completes) instead of making its own; the card is the same either way."""
    pr = protocol or load_protocol()
    execution = execution or Execution()
    make_policy(policy)  # an unknown policy, or one failing the contract, before anything is written
    make_policy(pr.baseline)
    n_seeds = pr.seeds if seeds is None else seeds
    base_spec = RunSpec(world=pr.world, seeds=n_seeds, run_seed=pr.run_seed).check(execution)
    sets = _sets(pr)
    profiles = {name: _profile(name) for name in pr.profiles}
    out = Path(out)
    params = {"policy": policy, "protocol": pr.identity(), "seeds": n_seeds, "world": pr.world}
    check_params(out, params, "benchmark.json", holds="another benchmark")
    t0 = time.perf_counter()
    commit = git_commit()  # the code that runs the trials (a commit made while it runs is not it)
    ran = 0

    def run(spec: RunSpec, folder: Path) -> RunResult:
        nonlocal ran
        res = run_experiment(spec, folder, execution=execution, executor=executor, figures=False)
        ran += res.trials
        return res

    base_root = out if baseline_from is None else Path(baseline_from)
    arms = {name: _run_profile(policy, pr, sets, base_spec.replace(realism=prof), out / name, run, base_root / name)
            for name, prof in profiles.items()}
    first = pr.profiles[0]
    eff_file = out / "efficiency.json"
    eff_key = {"trials": pr.efficiency_trials, "seeds": n_seeds}
    eff = json.loads(eff_file.read_text(encoding="utf-8")) if eff_file.exists() else None
    if eff is None or eff.get("key") != eff_key:
        clean_spec = base_spec.replace(realism=profiles[first])
        eff = {"key": eff_key,
               "policy": _efficiency_sample(policy, pr, sets, clean_spec, arms[first].states, execution),
               "baseline": _efficiency_sample(pr.baseline, pr, sets, clean_spec, {}, execution)}
        write_atomic(eff_file, json.dumps(eff, indent=1) + "\n")
    wall_file = out / "wall.json"
    walls = json.loads(wall_file.read_text(encoding="utf-8")) if wall_file.exists() else []
    walls.append({"wall_s": round(time.perf_counter() - t0, 3), "trials_run": ran, "machine": machine()["host"],
                  "git_commit": commit})
    write_atomic(wall_file, json.dumps(walls, indent=1) + "\n")
    card = build_card(policy, pr, sets, arms, eff, n_seeds, profiles, walls)
    write_card(card, out)
    return card


# ---- measures -------------------------------------------------------------------------------------

def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _measure(values: Sequence[float], base: Sequence[float] | None) -> dict[str, Any]:
    """Mean and 95 % CI over seeds, and against the baseline's per-seed values: the paired gain
    (per seed) with its CI and the paired t-test's p."""
    from scipy import stats  # noqa: PLC0415

    v = np.asarray(values, float)
    m, h = ci95(v.tolist())
    out: dict[str, Any] = {"mean": _finite(m), "ci95": _finite(h), "per_seed": [_finite(x) for x in v]}
    if base is not None:
        b = np.asarray(base, float)
        bm, bh = ci95(b.tolist())
        gm, gh = ci95((v - b).tolist())
        d = v - b
        p = math.nan  # undefined: one seed, or the same nonzero difference on every seed (no variance)
        if len(v) >= 2 and not np.allclose(d, d[0]):
            p = float(stats.ttest_rel(v, b).pvalue)
        elif len(v) >= 2 and np.allclose(d, 0.0):
            p = 1.0
        out.update({"baseline": {"mean": _finite(bm), "ci95": _finite(bh)},
                    "gain": {"mean": _finite(gm), "ci95": _finite(gh)}, "paired_p": _finite(p)})
    return out


def _by_seed(rows: Sequence[dict[str, Any]], seeds: int) -> list[list[dict[str, Any]]]:
    by: list[list[dict[str, Any]]] = [[] for _ in range(seeds)]
    for r in rows:
        if r["kind"] == KIND_LEARN and r["seed_index"] < seeds:
            by[r["seed_index"]].append(r)
    return by


def _rate(rows: Sequence[dict[str, Any]], grade: float) -> float:
    return 100.0 * float(np.mean([r["grade"] >= grade for r in rows])) if rows else math.nan


def _seen_values(folder: Path, pr: Protocol, seeds: int) -> dict[str, Any]:
    """Per seed: success and grade over the last iterations, trials to the target, AUC, the curve."""
    per = _by_seed(read_trials(folder / "trials.csv"), seeds)
    n_obj = None
    out: dict[str, list[Any]] = {"success": [], "grade": [], "trials_to_target": [], "auc": [], "curve": [],
                                 "reached": []}
    for rows in per:
        rows = sorted(rows, key=lambda r: (r["iteration"], r["position"]))
        n_obj = n_obj or len({r["object"] for r in rows}) or 1
        its = sorted({r["iteration"] for r in rows})
        curve = [_rate([r for r in rows if r["iteration"] == i], pr.success_grade) for i in its]
        last = [r for r in rows if r["iteration"] >= pr.seen_iterations - pr.last_iterations]
        ok = np.asarray([r["grade"] >= pr.success_grade for r in rows], float)
        window = np.convolve(ok, np.ones(n_obj), "valid") / n_obj if len(ok) >= n_obj else np.zeros(0)
        hit = np.nonzero(window * 100.0 >= pr.target_success - 1e-9)[0]
        out["success"].append(_rate(last, pr.success_grade))
        out["grade"].append(float(np.mean([r["grade"] for r in last])) if last else math.nan)
        out["trials_to_target"].append(float(hit[0] + n_obj) if len(hit) else float(len(ok)))
        out["auc"].append(float(np.mean(curve)) if curve else math.nan)
        out["curve"].append(curve)
        out["reached"].append(bool(len(hit)))
    return out


def _unseen_values(folder: Path, pr: Protocol, seeds: int, objects: Sequence[str] | None = None
                   ) -> dict[str, list[float]]:
    per = _by_seed(read_trials(folder / "trials.csv"), seeds)
    if objects is not None:
        keep = set(objects)
        per = [[r for r in rows if r["object"] in keep] for rows in per]
    return {"success": [_rate(rows, pr.success_grade) for rows in per],
            "grade": [float(np.mean([r["grade"] for r in rows])) if rows else math.nan for rows in per]}


def _bins(folder: Path, pr: Protocol, names: Sequence[str]) -> list[dict[str, Any]]:
    """The unseen objects in ``pr.bins`` bins by the baseline's success on them (pooled over seeds
    and iterations), easiest first, ties by name."""
    rows = [r for r in read_trials(folder / "trials.csv") if r["kind"] == KIND_LEARN]
    rate = {n: _rate([r for r in rows if r["object"] == n], pr.success_grade) for n in names}
    order = sorted(names, key=lambda n: (-rate[n], n))
    labels = _BIN_NAMES.get(pr.bins) or tuple(f"bin{i + 1}" for i in range(pr.bins))
    return [{"name": label, "objects": [str(n) for n in part],
             "baseline_success": _finite(float(np.mean([rate[n] for n in part])))}
            for label, part in zip(labels, np.array_split(np.asarray(order, dtype=object), pr.bins))]


def _set_record(choice: ObjectSetChoice) -> dict[str, Any]:
    from grasp_cell.experiments.provenance import object_records  # noqa: PLC0415 (the cell's imports)

    records = object_records(choice.names, choice.refs)
    text = json.dumps(records, sort_keys=True)
    return {"name": choice.label, "objects": list(choice.names), "sha256": hashlib.sha256(text.encode()).hexdigest()}


def build_card(policy: str, pr: Protocol, sets: _Sets, arms: dict[str, _Arms], eff: dict[str, Any], seeds: int,
               profiles: dict[str, Any], walls: list[dict[str, Any]]) -> dict[str, Any]:
    """The card of a finished benchmark (the runs' folders in ``arms``), validated."""
    seen: dict[str, Any] = {}
    unseen: dict[str, Any] = {}
    score_parts: list[np.ndarray] = []
    base_parts: list[np.ndarray] = []
    for name, a in arms.items():
        sv, sb = _seen_values(a.seen, pr, seeds), _seen_values(a.seen_base, pr, seeds)
        curve = np.asarray(sv["curve"], float)
        bcurve = np.asarray(sb["curve"], float)
        seen[name] = {m: _measure(sv[m], sb[m]) for m in ("success", "grade", "trials_to_target", "auc")}
        seen[name]["reached_target"] = int(sum(sv["reached"]))
        seen[name]["curve"] = {"mean": [_finite(x) for x in curve.mean(axis=0)],
                               "ci95": [_finite(ci95(c)[1]) for c in curve.T],
                               "baseline_mean": [_finite(x) for x in bcurve.mean(axis=0)]}
        ub = _unseen_values(a.unseen_base, pr, seeds)
        unseen[name] = {}
        for mode, d in (("frozen", a.frozen), ("learning", a.learning)):
            uv = _unseen_values(d, pr, seeds)
            unseen[name][mode] = {m: _measure(uv[m], ub[m]) for m in ("success", "grade")}
        parts = {"seen": (sv["success"], sb["success"]),
                 "unseen_frozen": (_unseen_values(a.frozen, pr, seeds)["success"], ub["success"]),
                 "unseen_learning": (_unseen_values(a.learning, pr, seeds)["success"], ub["success"])}
        for m in pr.score:
            score_parts.append(np.asarray(parts[m][0], float))
            base_parts.append(np.asarray(parts[m][1], float))
    first = arms[pr.profiles[0]]
    bins = _bins(first.unseen_base, pr, sets.unseen.names)
    for b in bins:
        ub = _unseen_values(first.unseen_base, pr, seeds, b["objects"])
        for mode, d in (("frozen", first.frozen), ("learning", first.learning)):
            b[mode] = _measure(_unseen_values(d, pr, seeds, b["objects"])["success"], ub["success"])
    success = np.asarray(_seen_values(first.seen, pr, seeds)["success"], float)
    bsuccess = np.asarray(_seen_values(first.seen_base, pr, seeds)["success"], float)

    def mpph(s: np.ndarray, sim: Sequence[float]) -> list[float]:
        return [float(x * 36.0 / t) if t > 0 else math.nan for x, t in zip(s, sim)]  # % x 3600 / 100

    p_eff, b_eff = eff["policy"], eff["baseline"]
    efficiency = {"trials_per_seed": pr.efficiency_trials,
                  "sim_s_per_trial": _measure(p_eff["sim_s"], b_eff["sim_s"]),
                  "mpph": _measure(mpph(success, p_eff["sim_s"]), mpph(bsuccess, b_eff["sim_s"])),
                  "wall_s_per_trial": _measure(p_eff["wall_s"], b_eff["wall_s"])}
    card: dict[str, Any] = {
        "card_version": CARD_VERSION, "policy": policy, "baseline": pr.baseline,
        "protocol": {**pr.identity(), "comparable": not pr.overrides},
        "seeds": seeds, "run_seed": pr.run_seed, "world": pr.world, "success_grade": pr.success_grade,
        "target_success": pr.target_success,
        "package": {"name": "grasp_cell", "version": __version__, "git_commit": walls[-1].get("git_commit")},
        "object_sets": {"seen": _set_record(sets.seen), "unseen": _set_record(sets.unseen)},
        "realism": {n: (None if p is None else p.parameters()) for n, p in profiles.items()},
        "machine": machine(),
        "wall_s": round(sum(w["wall_s"] for w in walls), 3),
        "trials": sum(w["trials_run"] for w in walls),
        "score": _measure(np.mean(score_parts, axis=0), np.mean(base_parts, axis=0)),
        "seen": seen, "unseen": unseen, "difficulty": bins, "efficiency": efficiency,
    }
    validate_card(card)
    return card


# ---- the card: schema, files ----------------------------------------------------------------------

def _schema() -> dict[str, Any]:
    return json.loads((_HERE / "card.schema.json").read_text(encoding="utf-8"))


def validate_card(card: Any, source: str = "card") -> None:
    """Raise a one-line ConfigError unless ``card`` validates against ``card.schema.json``."""
    import jsonschema  # noqa: PLC0415

    validator = jsonschema.Draft202012Validator(_schema())
    err = jsonschema.exceptions.best_match(validator.iter_errors(card))
    if err is not None:
        where = "/".join(str(p) for p in err.absolute_path) or "the top level"
        raise ConfigError(f"{source}: not a valid benchmark card (at {where}: {' '.join(err.message.split())[:200]})")


def read_card(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A card.json (or the card.json in a folder), validated."""
    p = Path(path)
    if p.is_dir():
        p = p / "card.json"
    try:
        card = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise ConfigError(f"{p}: not JSON ({exc})") from None
    validate_card(card, str(p))
    return card


def write_card(card: dict[str, Any], out: Path) -> None:
    """card.json, card.md and card.png in ``out``."""
    write_atomic(out / "card.json", json.dumps(card, indent=1) + "\n")
    write_atomic(out / "card.md", card_markdown(card) + "\n")
    plot_card(card, out / "card.png")


def _ci(m: dict[str, Any] | None, fmt: str = ".1f") -> str:
    if m is None or m.get("mean") is None:
        return "–"
    return f"{m['mean']:{fmt}} ± {m['ci95'] or 0.0:{fmt}}"


def _gain(m: dict[str, Any], fmt: str = ".1f") -> str:
    g = m.get("gain")
    if not g or g.get("mean") is None:
        return "–"
    p = m.get("paired_p")
    return f"{g['mean']:+{fmt}} ± {g['ci95'] or 0.0:{fmt}} (p {'–' if p is None else format(p, '.2g')})"


def card_markdown(card: dict[str, Any]) -> str:
    """The card as Markdown: what was measured, on what, and every measure against the baseline."""
    pr = card["protocol"]
    b = card["baseline"]
    note = "" if pr["comparable"] else (f" **Sizes overridden ({json.dumps(pr['overrides'])}): not comparable "
                                        f"to full {pr['name']} cards.**")
    lines = [f"# Benchmark card: {card['policy']}", "",
             f"Protocol {pr['name']} (sha256 `{pr['sha256'][:16]}…`), {card['seeds']} seed(s), world {card['world']}, "
             f"grasp_cell {card['package']['version']} at {card['package']['git_commit'] or 'no git commit'}; "
             f"{card['machine']['cpu']} ({card['machine']['usable_cores']} usable core(s)), "
             f"wall {card['wall_s']:.0f} s for {card['trials']} trial(s).{note}", "",
             f"Mean ± 95 % CI over seeds; gain: paired against {b} on the same trials (per seed), with the "
             f"paired t-test's p. Success: grade ≥ {card['success_grade']:g}.", "",
             f"**Score** (mean success of {'/'.join(['seen', 'unseen frozen', 'unseen learning'])} over every "
             f"realism profile): {_ci(card['score'])} %, {b} {_ci(card['score']['baseline'])} %, "
             f"gain {_gain(card['score'])}", "",
             f"| measure | realism | {card['policy']} | {b} | gain over {b} |", "|---|---|---|---|---|"]
    for prof, s in card["seen"].items():
        for key, label in (("success", "seen success, last iterations [%]"), ("grade", "seen grade, last iterations"),
                           ("trials_to_target", f"seen trials to {card['target_success']:g} % success"),
                           ("auc", "seen area under the curve [%]")):
            m = s[key]
            lines.append(f"| {label} | {prof} | {_ci(m)} | {_ci(m['baseline'])} | {_gain(m)} |")
        for mode in ("frozen", "learning"):
            for key in ("success", "grade"):
                m = card["unseen"][prof][mode][key]
                unit = " [%]" if key == "success" else ""
                lines.append(f"| unseen {key}, {mode}{unit} | {prof} | {_ci(m)} | {_ci(m['baseline'])} | {_gain(m)} |")
    first = next(iter(card["seen"]))
    for bn in card["difficulty"]:
        for mode in ("frozen", "learning"):
            m = bn[mode]
            lines.append(f"| unseen success, {bn['name']} ({len(bn['objects'])} object(s)), {mode} [%] | {first} | "
                         f"{_ci(m)} | {_ci(m['baseline'])} | {_gain(m)} |")
    e = card["efficiency"]
    for key, label, fmt in (("sim_s_per_trial", "simulated s per trial", ".2f"), ("mpph", "simulated MPPH", ".0f"),
                            ("wall_s_per_trial", "wall s per trial (this machine)", ".2f")):
        m = e[key]
        lines.append(f"| {label} | {first} | {_ci(m, fmt)} | {_ci(m['baseline'], fmt)} | {_gain(m, fmt)} |")
    sets = card["object_sets"]
    reached = ", ".join(f"{p}: {s['reached_target']}" for p, s in card["seen"].items())
    lines += ["", f"Seen: {sets['seen']['name']} ({len(sets['seen']['objects'])} objects, sha256 "
              f"`{sets['seen']['sha256'][:16]}…`); unseen: {sets['unseen']['name']} "
              f"({len(sets['unseen']['objects'])} objects, sha256 `{sets['unseen']['sha256'][:16]}…`). "
              f"Target success reached by {reached} "
              f"of {card['seeds']} seed(s) (else counted at the run's trials). Difficulty bins by {b}'s success on "
              f"the unseen objects ({first}): "
              + "; ".join(f"{bn['name']} {', '.join(bn['objects'])}" for bn in card["difficulty"]) + "."]
    return "\n".join(lines)


def plot_card(card: dict[str, Any], path: Path) -> Path:
    """card.png: the seen learning curve with its band beside the baseline's, and the success bars."""
    from matplotlib.figure import Figure  # noqa: PLC0415

    fig = Figure(figsize=(11, 4.4), layout="constrained")
    ax_c, ax_b = fig.subplots(1, 2, width_ratios=(1, 1.3))
    first = next(iter(card["seen"]))
    c = card["seen"][first]["curve"]
    mean = np.asarray([np.nan if v is None else v for v in c["mean"]], float)
    half = np.asarray([0.0 if v is None else v for v in c["ci95"]], float)
    x = np.arange(1, len(mean) + 1)
    ax_c.plot(x, mean, marker="o", ms=3, color="C0", label=card["policy"])
    ax_c.fill_between(x, np.clip(mean - half, 0, 100), np.clip(mean + half, 0, 100), color="C0", alpha=0.18)
    ax_c.plot(x, [np.nan if v is None else v for v in c["baseline_mean"]], ls="--", color="0.4", label=card["baseline"])
    ax_c.set_xlabel("seen iteration (every object once)")
    integer_xticks(ax_c, x.tolist())
    ax_c.set_ylabel("success [%]")
    ax_c.set_ylim(0, 105)
    ax_c.grid(alpha=0.3)
    ax_c.legend(fontsize=8)
    ax_c.set_title(f"learning curve, {first} (mean, 95% CI band)", fontsize=9)
    labels, ours, theirs = [], [], []
    for prof, s in card["seen"].items():
        for label, m in (("seen", s["success"]), ("unseen frozen", card["unseen"][prof]["frozen"]["success"]),
                         ("unseen learning", card["unseen"][prof]["learning"]["success"])):
            labels.append(f"{label}\n{prof}")
            ours.append(m)
            theirs.append(m["baseline"])
    xs = np.arange(len(labels))

    def vals(ms: list[dict[str, Any]]) -> tuple[list[float], list[float]]:
        return ([np.nan if m["mean"] is None else m["mean"] for m in ms], [m["ci95"] or 0.0 for m in ms])

    for off, ms, color, name in ((-0.2, ours, "C0", card["policy"]), (0.2, theirs, "0.6", card["baseline"])):
        v, e = vals(ms)
        mean_v, half_v = np.asarray(v, float), np.asarray(e, float)
        # the CI drawn within 0..100 % (a few seeds' t interval can reach past both ends)
        err = np.vstack([np.minimum(half_v, mean_v), np.minimum(half_v, 100.0 - mean_v)])
        ax_b.bar(xs + off, v, 0.4, yerr=err, capsize=3, color=color, label=name, ecolor="0.2")
    ax_b.set_xticks(xs, labels, fontsize=7)
    ax_b.set_ylabel("success [%]")
    ax_b.set_ylim(0, 105)
    ax_b.grid(axis="y", alpha=0.3)
    ax_b.legend(fontsize=8)
    pr = card["protocol"]
    fig.suptitle(f"{card['policy']}: protocol {pr['name']}{'' if pr['comparable'] else ' (sizes overridden)'}, "
                 f"{card['seeds']} seed(s)", fontsize=10)
    return figure_png(fig, path, dpi=110)


# ---- from Python ----------------------------------------------------------------------------------

def benchmark(policy: str | type | GraspPolicy, out: str | os.PathLike[str], *, protocol: str = "v1",
              sizes: Sizes | None = None, seeds: int | None = None,
              execution: Execution | None = None) -> dict[str, Any]:
    """Benchmark ``policy``: a registry name or ``module:Class``, a :class:`GraspPolicy` subclass
    (importable by its module), or a policy object (copied fresh for every unit; runs in this
    process only, one worker). Returns the card :func:`run_benchmark` writes into ``out``."""
    pr = load_protocol(protocol, sizes)
    execution = execution or Execution(progress=False)
    if isinstance(policy, str):
        return run_benchmark(policy, out, pr, seeds=seeds, execution=execution)
    if isinstance(policy, type):
        return run_benchmark(f"{policy.__module__}:{policy.__qualname__}", out, pr, seeds=seeds, execution=execution)
    if not isinstance(policy, GraspPolicy):
        raise ConfigError(f"benchmark: {type(policy).__name__} is not a GraspPolicy (nor a name or class of one)")
    if execution.workers != 1 or execution.executor != "local":
        raise ConfigError("benchmark: a policy object runs in this process; use workers=1 on the local "
                          "executor, or give its class by import path (module:Class)")
    name = f"{type(policy).__name__}@python"
    if name in POLICIES:
        raise ConfigError(f"benchmark: a policy named {name!r} is registered already")
    template = copy.deepcopy(policy)
    POLICIES[name] = PolicyEntry(lambda: copy.deepcopy(template))
    try:
        return run_benchmark(name, out, pr, seeds=seeds, execution=execution)
    finally:
        del POLICIES[name]


def benchmark_env(act: Any, out: str | os.PathLike[str], *, env_kwargs: dict[str, Any] | None = None,
                  protocol: str = "v1", sizes: Sizes | None = None, seeds: int | None = None) -> dict[str, Any]:
    """Benchmark ``act``, a function of the Gymnasium env's observation that returns its action
    (:class:`~grasp_cell.env.observation_policy.ObservationPolicy`, ``env_kwargs`` its settings)."""
    from grasp_cell.env.observation_policy import ObservationPolicy  # noqa: PLC0415 (the [env] extra)

    return benchmark(ObservationPolicy(act, **(env_kwargs or {})), out, protocol=protocol, sizes=sizes, seeds=seeds)
