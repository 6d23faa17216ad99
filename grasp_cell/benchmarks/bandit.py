"""A generic contextual-bandit learner, trained through :class:`~grasp_cell.env.gym.GraspCellEnv`.

:class:`KnnBandit` knows nothing of the paper: no quality parameters, no stored grasps, no s5.
It sees the environment's observation vector (the silhouette's summary) and the action's box,
and regresses reward on (observation, action) with k nearest neighbours (:class:`BanditConfig`).

:func:`train_bandit` trains it on an experiment's objects with the experiment's own schedule:
the same units (one per seed and session, each from a fresh learner), the same object order per
iteration and the same trial seeds as the runner gives the paper's learner
(:func:`grasp_cell.experiments.units.trial_seed`), so each of its trials sees the object placed
exactly where the paper's learner saw it. Its rows go to ``trials.csv`` in the runner's format;
a rerun resumes, recomputing the finished trials of an unfinished unit and checking that they
come out the same.
"""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell.config import BanditConfig, ExperimentConfig
from grasp_cell.env.gym import GraspCellEnv
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.results import CsvSink, read_trials
from grasp_cell.experiments.runner import check_params
from grasp_cell.experiments.spec import RunSpec
from grasp_cell.experiments.summary import KIND_LEARN
from grasp_cell.experiments.units import Unit, object_order, plan_units, trial_seed
from grasp_cell.progress import progress_bar
from grasp_cell.trial import REPLAY_OBSERVATIONS, GraspPolicy, GraspProposal, Learned, Observation, TrialRecord

__all__ = ["BANDIT_PATH", "KNN_FORMAT", "KnnBandit", "KnnBanditPolicy", "train_bandit"]

#: the ``path`` column of the bandit's trials
BANDIT_PATH = "knn"
#: the ``format`` field of :meth:`KnnBanditPolicy.state`
KNN_FORMAT = "grasp_cell.knn_bandit"


class KnnBandit:
    """k-NN regression of reward on (context, action), optimistic where it has no data.

    Contexts are standardised by the mean and spread of those seen so far, actions mapped to
    [-1, 1] by the action box; both blocks weigh the same in the distance (each divided by the
    root of its dimension). Every draw comes from the ``rng`` given to :meth:`act`.
    """

    def __init__(self, low: np.ndarray, high: np.ndarray, config: BanditConfig = BanditConfig()) -> None:
        if config.neighbours < 1 or config.candidates < 1 or config.warmup < 0:
            raise ConfigError(f"BanditConfig: neighbours, candidates >= 1 and warmup >= 0, got {config}")
        if not 0.0 <= config.epsilon <= 1.0 or not math.isfinite(config.bonus) or config.bonus < 0:
            raise ConfigError(f"BanditConfig: epsilon in [0, 1] and bonus >= 0, got {config}")
        self.low, self.high = np.asarray(low, np.float64), np.asarray(high, np.float64)
        self.config = config
        self.contexts: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []
        self.rewards: list[float] = []

    @property
    def n(self) -> int:
        """Trials learned from."""
        return len(self.rewards)

    def _uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(self.low, self.high, size=(n, len(self.low)))

    def _joint(self, contexts: np.ndarray, actions: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
        c = (contexts - mean) / std / math.sqrt(contexts.shape[1])
        a = (2.0 * (actions - self.low) / (self.high - self.low) - 1.0) / math.sqrt(actions.shape[1])
        return np.hstack([c, a])

    def scores(self, context: np.ndarray, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(predicted reward, mean neighbour distance) of each candidate action in ``context``."""
        ctx = np.asarray(context, np.float64)
        seen = np.vstack([*self.contexts, ctx])
        mean, std = seen.mean(axis=0), seen.std(axis=0)
        std[std == 0] = 1.0
        hist = self._joint(np.array(self.contexts), np.array(self.actions), mean, std)
        query = self._joint(np.repeat(ctx[None], len(candidates), axis=0), candidates, mean, std)
        d = np.linalg.norm(query[:, None, :] - hist[None, :, :], axis=2)
        k = min(self.config.neighbours, hist.shape[0])
        idx = np.argsort(d, axis=1, kind="stable")[:, :k]
        dk = np.take_along_axis(d, idx, axis=1)
        w = 1.0 / (dk + 1e-6)
        r = np.asarray(self.rewards)[idx]
        return (w * r).sum(axis=1) / w.sum(axis=1), dk.mean(axis=1)

    def act(self, context: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The action to try in ``context`` (float32, inside the box)."""
        cfg = self.config
        explore = rng.random() < cfg.epsilon  # drawn every step, so the stream does not depend on n
        candidates = self._uniform(rng, cfg.candidates)
        if self.n < max(cfg.warmup, 1) or explore:
            choice = candidates[0]
        else:
            pred, dist = self.scores(context, candidates)
            choice = candidates[int(np.argmax(pred + cfg.bonus * dist))]
        return np.clip(choice, self.low, self.high).astype(np.float32)

    def update(self, context: np.ndarray, action: np.ndarray, reward: float) -> None:
        """Learn one trial's outcome."""
        self.contexts.append(np.asarray(context, np.float64).copy())
        self.actions.append(np.asarray(action, np.float64).copy())
        self.rewards.append(float(reward))


def _row(unit: Unit, it: int, pos: int, name: str, seed: int, info: dict[str, Any], n: int) -> dict[str, Any]:
    return {
        "seed_index": unit.seed_index, "kind": unit.kind, "session": unit.session, "iteration": it,
        "position": pos, "object": name, "grade": float(info["grade"]), "path": BANDIT_PATH,
        "matched_example": None, "match_box": None, "source_example": None, "stored_example": None,
        "removed_example": None, "a1_rad": info["a1"], "a2_rad": info["a2"], "d9": info["d9"],
        "f1": info["f1_px"], "f2_rad": info["f2"], "n_examples": n, "trial_seed": seed,
        "reason": info["reason"],
    }


def run_bandit_unit(env: GraspCellEnv, experiment: ExperimentConfig, run_seed: int, unit: Unit,
                    config: BanditConfig, sink: Callable[[dict[str, Any]], None],
                    done: Sequence[dict[str, Any]] = ()) -> KnnBandit:
    """One unit (seed, session) from a fresh learner, on the runner's schedule and trial seeds.

    The first ``len(done)`` trials are run again without being written, and must give the
    logged grades (the run is deterministic); the rest go to ``sink``."""
    learner = KnnBandit(env.action_space.low, env.action_space.high, config)
    for it in range(unit.iterations):
        order = object_order(experiment, run_seed, unit.seed_index, unit.kind, unit.session, it)
        for pos, oi in enumerate(order):
            seed = trial_seed(run_seed, unit.seed_index, unit.kind, unit.session, it, oi)
            name = experiment.objects[oi]
            ctx, _ = env.reset(seed=seed, options={"object": name})
            # the learner's draws: the trial seed's second stream, as the runner gives a policy
            action = learner.act(ctx, np.random.default_rng((seed, 1)))
            _, reward, _, _, info = env.step(action)
            learner.update(ctx, action, float(reward))
            row = _row(unit, it, pos, name, seed, info, learner.n)
            i = it * len(order) + pos
            if i < len(done):
                if done[i]["grade"] != row["grade"] or done[i]["trial_seed"] != seed:
                    raise ConfigError(f"trials.csv: seed {unit.seed_index} session {unit.session} "
                                      f"iteration {it} {name}: the logged trial does not replay "
                                      f"(grade {done[i]['grade']} != {row['grade']}); use another --out")
            else:
                sink(row)
    return learner


def train_bandit(spec: RunSpec, out: str | Path, *, config: BanditConfig = BanditConfig(),
                 progress: bool = True) -> list[dict[str, Any]]:
    """Train :class:`KnnBandit` on the run ``spec`` describes (its experiment's every seed and
    session, ``spec.seeds`` and ``spec.run_seed``; the env on its objects, realism and success
    grade) into ``out`` (``run.json``, ``trials.csv``); returns all rows. Reruns resume."""
    experiment = spec.experiment
    if experiment is None:
        raise ConfigError("train_bandit: the spec has no experiment (RunSpec.experiment)")
    if spec.seeds < 1:
        raise ConfigError(f"seeds ({spec.seeds}) must be >= 1")
    seeds, run_seed = spec.seeds, spec.run_seed
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params: dict[str, Any] = {"experiment": asdict(experiment), "seeds": seeds, "run_seed": run_seed,
                              "learner": "KnnBandit", "bandit": asdict(config)}
    if spec.realism is not None:
        params["realism"] = spec.realism.to_dict()
    check_params(out, params)
    csv_path = out / "trials.csv"
    by_unit: dict[tuple[int, str, int], list[dict[str, Any]]] = defaultdict(list)
    for r in read_trials(csv_path):
        by_unit[(r["seed_index"], r["kind"], r["session"])].append(r)
    units = plan_units(experiment, seeds, baseline=False)
    per_unit = len(experiment.objects)
    env = GraspCellEnv(spec, observation="vector")
    sink = CsvSink(csv_path)
    total = sum(u.iterations for u in units) * per_unit
    bar = progress_bar(total, f"{experiment.name} knn", initial=sum(map(len, by_unit.values())),
                       enabled=progress)

    def take(row: dict[str, Any]) -> None:
        sink.write(row)
        bar.update(1)

    try:
        for u in units:
            done = sorted(by_unit.get(u.key, []), key=lambda r: (r["iteration"], r["position"]))
            if len(done) < u.iterations * per_unit:
                run_bandit_unit(env, experiment, run_seed, u, config, take, done)
    finally:
        bar.close()
        sink.close()
        env.close()
    return [r for r in read_trials(csv_path) if r["kind"] == KIND_LEARN]


class KnnBanditPolicy(GraspPolicy):
    """:class:`KnnBandit` as a :class:`~grasp_cell.trial.GraspPolicy` (registry name ``knn``), so the
    runner, the benchmark and the leaderboard score it on the same trials as every other policy.

    It sees what the env's agent sees: the env's observation vector
    (:meth:`~grasp_cell.env.gym.GraspCellEnv.observation_of`) and acts in its ``params`` box
    (f1 as a share of the half-length, f2 in rad), reward = grade / 100, the bandit's draws from
    the policy's ``rng``. Run by the runner it makes :func:`train_bandit`'s trials. A resumed run
    retells the logged trials with their observations rebuilt; the action of each is drawn again
    from the trial seed's policy stream (``(seed, 1)``, as the runner gives it), so the resumed
    bandit learns exactly what the uninterrupted one did.
    """

    name = "knn"
    replay = REPLAY_OBSERVATIONS

    def __init__(self, config: BanditConfig = BanditConfig()) -> None:
        self.env = GraspCellEnv(observation="vector")  # converts observations and actions; builds no cell
        self.bandit = KnnBandit(self.env.action_space.low, self.env.action_space.high, config)
        self._pending: tuple[Observation, np.ndarray] | None = None

    def propose(self, obs: Observation, rng: np.random.Generator) -> GraspProposal:
        """The bandit's action on the env's observation of ``obs``, as the grasp ``step`` makes of it."""
        action = self.bandit.act(self.env.observation_of(obs), rng)
        self._pending = (obs, action)
        proposal = self.env.policy_for(self.env.native_action(action), obs).propose(obs, rng)
        return dataclasses.replace(proposal, path=BANDIT_PATH)

    def update(self, obs: Observation | None, proposal: GraspProposal, record: TrialRecord) -> Learned:
        """Learn (observation, action, grade / 100) of one trial."""
        if obs is None:
            raise ConfigError(f"policy {self.name!r} learns from observations: replay it with "
                              "observe= (grasp_cell.experiments.units.replay_policy)")
        ctx = self.env.observation_of(obs)
        if self._pending is not None and self._pending[0] is obs:
            action = self._pending[1]
        elif record.seed is None:
            raise ConfigError(f"policy {self.name!r}: a retold trial without its seed cannot be learned again")
        else:  # a retold trial: the same draw again, from the trial seed's policy stream (the runner's)
            action = self.bandit.act(ctx, np.random.default_rng((int(record.seed), 1)))
        self._pending = None
        self.bandit.update(ctx, action, float(record.grade) / 100.0)
        return {"n_examples": self.bandit.n}

    def n_examples(self) -> int:
        """Trials learned from (the bandit keeps every one)."""
        return self.bandit.n

    def state(self) -> dict[str, Any] | None:
        b = self.bandit
        return {"format": KNN_FORMAT, "version": 1, "config": asdict(b.config),
                "contexts": [c.tolist() for c in b.contexts], "actions": [a.tolist() for a in b.actions],
                "rewards": list(b.rewards)}

    def set_state(self, state: dict[str, Any], source: str = "state") -> None:
        if not isinstance(state, dict) or state.get("format") != KNN_FORMAT:
            raise ConfigError(f"{source}: not a k-NN bandit state (format field)")
        try:
            contexts = [np.asarray(c, np.float64) for c in state["contexts"]]
            actions = [np.asarray(a, np.float64) for a in state["actions"]]
            rewards = [float(r) for r in state["rewards"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{source}: missing or invalid field ({exc!s})") from None
        if not len(contexts) == len(actions) == len(rewards) or any(
                c.shape != (6,) for c in contexts) or any(a.shape != (2,) for a in actions):
            raise ConfigError(f"{source}: contexts, actions and rewards must be as many, of 6 and 2 values")
        self.bandit.contexts, self.bandit.actions, self.bandit.rewards = contexts, actions, rewards

    def close(self) -> None:
        """Free the env (it holds no cell)."""
        self.env.close()
