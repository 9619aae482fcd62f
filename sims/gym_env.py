"""A Gymnasium environment around one light world (needs the optional extra ``gym``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray

from sims.lights import LightSpec
from sims.world import LightWorld

__all__ = ["LightWorldEnv"]


class LightWorldEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """One robot in a light world, stepped one sensor sample at a time.

    ==================  ===============================  ==============================================
    space               shape and type                   meaning
    ==================  ===============================  ==============================================
    observation         ``Box(0, 1, (sensors,))`` f32    the light sensors, A/D count / 255
    action              ``Box(-1, 1, (2,))`` f32         wheel commands ``(left, right)`` as fractions of
                                                         the maximum wheel speed, clipped into range
    ==================  ===============================  ==============================================

    **Dynamics.** A step holds the action as the wheel command and advances the world to its next
    sample time (:meth:`sims.world.LightWorld.sample`): ``sample_period`` seconds (0.05 by default), with
    the world's sampling jitter, integrated exactly along the arc.

    **Reward.** The forward sensor's reading (sensor 0), a plain phototaxis signal so that the
    environment is usable by any agent. The neotaxis agent ignores it: it is driven by novelty, not
    reward.

    **Episode.** Never terminates; truncated after ``max_steps`` steps.

    **Seeding.** ``reset(seed=s)`` rebuilds the world with world seed ``s``, so the same seed gives the
    same episode bit for bit; without a seed the next world seed is drawn from the environment's
    ``np_random``.

    **Info.** ``time`` (s), ``true_heading`` (rad) and ``lit`` (which lights shine) for telemetry.

    Args:
        lights: the world's lights.
        max_steps: steps before truncation.
        **world_options: further keyword arguments of :class:`~sims.world.LightWorld` (``drive``,
            ``sensors``, ``sample_period``, ``sample_jitter``, ``initial_pose``).

    Example:
        >>> env = LightWorldEnv([LightSpec(bearing_deg=0.0, distance=1.0)], max_steps=3)
        >>> observation, info = env.reset(seed=1)
        >>> observation
        array([0.5019608 , 0.10196079, 0.10196079, 0.10196079], dtype=float32)
        >>> observation, reward, terminated, truncated, info = env.step(np.array([-1.0, 1.0], np.float32))
        >>> round(info["time"], 2), terminated, truncated
        (0.1, False, False)
    """

    def __init__(self, lights: Sequence[LightSpec], max_steps: int = 1000, **world_options: Any) -> None:
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.metadata = {"render_modes": []}  # no rendering
        self._lights = list(lights)
        self._options = world_options
        self.max_steps = max_steps
        self.world = self._make_world(0)
        sensors = self.world.sensors
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(sensors,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._steps = 0

    def _make_world(self, seed: int) -> LightWorld:
        return LightWorld([self._lights], seeds=[seed], dtype=torch.float32, **self._options)

    def _observe(self) -> tuple[NDArray[np.float32], dict[str, Any]]:
        frame = self.world.sample()
        observation = frame.readings[0].numpy().astype(np.float32)
        info = {
            "time": float(frame.timestamp[0]),
            "true_heading": float(self.world.true_heading[0]),
            "lit": self.world.lit()[0].numpy().copy(),
        }
        return observation, info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        world_seed = seed if seed is not None else int(self.np_random.integers(0, 2**62))
        self.world = self._make_world(world_seed)
        self._steps = 0
        return self._observe()

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        wheels = np.clip(np.asarray(action, dtype=np.float64).reshape(1, 2), -1.0, 1.0)
        self.world.set_wheels(torch.from_numpy(wheels))
        observation, info = self._observe()
        self._steps += 1
        return observation, float(observation[0]), False, self._steps >= self.max_steps, info
