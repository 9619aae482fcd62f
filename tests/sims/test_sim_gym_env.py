"""The Gymnasium environment passes Gymnasium's own checker."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env

from sims.gym_env import LightWorldEnv
from sims.lights import LightSpec
from sims.sensors import LightSensors


def make() -> LightWorldEnv:
    lights = [
        LightSpec(bearing_deg=90.0, distance=1.0),
        LightSpec(kind="flashing", bearing_deg=200.0, distance=1.0, schedule=((0.525, float("inf")),)),
    ]
    return LightWorldEnv(lights, max_steps=50, sensors=LightSensors(noise_lsb=1.0), sample_jitter=0.003)


def test_passes_check_env() -> None:
    check_env(make(), skip_render_check=True)


def test_seeded_episodes_repeat_and_truncate() -> None:
    env = make()
    runs = []
    for _ in range(2):
        observation, _ = env.reset(seed=42)
        trace = [observation]
        truncated = False
        while not truncated:
            observation, reward, terminated, truncated, _ = env.step(np.array([0.3, 1.0], dtype=np.float32))
            assert not terminated and reward == observation[0]
            trace.append(observation)
        runs.append(np.stack(trace))
    assert runs[0].shape == (51, 4)
    np.testing.assert_array_equal(runs[0], runs[1])
    observation, _ = env.reset(seed=43)
    other = [observation] + [env.step(np.array([0.3, 1.0], dtype=np.float32))[0] for _ in range(50)]
    assert not np.array_equal(np.stack(other), runs[0])  # another seed, other noise


def test_out_of_range_actions_are_clipped() -> None:
    env = make()
    env.reset(seed=0)
    env.step(np.array([5.0, -5.0], dtype=np.float32))
    assert env.world.wheels.tolist() == [[1.0, -1.0]]
