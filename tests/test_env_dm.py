"""The dm_env adapter (grasp_cell.env.dm): dm_env's own conformance mixin, and a round trip."""

from __future__ import annotations

import unittest

import numpy as np
import pytest

pytest.importorskip("gymnasium")
dm_env = pytest.importorskip("dm_env")

from dm_env import test_utils  # noqa: E402

from grasp_cell.env.dm import DmGraspCell  # noqa: E402


class DmGraspCellConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's checks: specs, FIRST/MID/LAST steps, longer sequences (20 steps, 3 attempts)."""

    def make_object_under_test(self):
        return DmGraspCell(objects=["o2"], attempts=3, seed=0)


def test_round_trip_matches_the_gymnasium_env():
    dm = DmGraspCell(objects=["o2", "cup"], seed=3)
    try:
        specs = dm.observation_spec()
        assert set(specs) == {"image", "vector"} and specs["image"].shape == (576, 768)
        action = dm.action_spec()
        assert action.shape == (2,) and action.name == "f1_f2"
        first = dm.reset()
        assert first.first() and first.reward is None
        for name, spec in specs.items():
            spec.validate(first.observation[name])
        last = dm.step(np.zeros(2, np.float32))
        assert last.last() and last.discount == 0.0
        dm.reward_spec().validate(last.reward)
        assert last.reward == pytest.approx(dm.info["grade"] / 100)
        again = dm.step(np.zeros(2, np.float32))  # after LAST: a new episode
        assert again.first()
        # the same seed through Gymnasium gives the same first observation and reward
        obs, _ = dm.env.reset(seed=3)
        assert np.array_equal(obs["image"], first.observation["image"])
        _, reward, _, _, _ = dm.env.step(np.zeros(2, np.float32))
        assert reward == last.reward
    finally:
        dm.close()


def test_vector_only_spec():
    dm = DmGraspCell(objects=["o2"], observation="vector", seed=0)
    try:
        spec = dm.observation_spec()
        step = dm.reset()
        spec.validate(step.observation)
        assert spec.shape == (6,) and spec.name == "vector"
    finally:
        dm.close()
