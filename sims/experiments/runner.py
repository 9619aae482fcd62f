"""Running the neotaxis agent on a batch of simulated robots and recording what happened.

One call of :func:`simulate` runs ``B`` worlds (every run of a sweep: variants x seeds) as one batch:
one :class:`~sims.world.LightWorld`, one :class:`~neotorch.neotaxis.Neotaxis` holding ``B x sensors``
filters, one :class:`~neotorch.neotaxis.Agent` (for the chip's networks, ``onboard-*``, one
:class:`~neotorch.neotaxis.onboard.Onboard`: the 68HC11 firmware's fixed-point system, bit for bit).
Robot ``b``'s filters are drawn from its own seed, and the world's random streams are keyed by it, so a
run does not depend on the batch it is in.

Profiles (``--profile``, :func:`profile`): ``default`` is the project's documented configuration
(:class:`~neotorch.neotaxis.NeotaxisConfig` and :class:`~neotorch.neotaxis.agent.AgentConfig` defaults);
``paper`` is the paper's constants and comparator as written (their ``paper()`` constructors). The
settings of ``--config`` and ``--set`` (:mod:`sims.settings`) start from the profile's. The network and
the forgetting setting are the only things a sweep varies (:func:`for_batch`).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace

import torch
from torch import Tensor

from neotorch.neotaxis import Agent, AgentConfig, Neotaxis, NeotaxisConfig, network
from neotorch.neotaxis.onboard import Onboard
from sims.lights import LightSpec
from sims.scenario import Scenario, make_world
from sims.settings import Settings
from sims.sim_robot import SimRobot

__all__ = ["PROFILES", "Recording", "for_batch", "profile", "progress", "simulate"]

#: The profiles a sweep can run.
PROFILES = ("default", "paper")


def profile(name: str) -> Settings:
    """The settings of the profile ``name``: its system and agent (the other tables at their defaults).

    >>> profile("paper").system.confirm, profile("default").system.confirm  # (None: each network's own)
    (1, None)
    """
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; valid profiles: {', '.join(PROFILES)}")
    if name == "paper":
        return Settings(system=NeotaxisConfig.paper(), agent=AgentConfig.paper())
    return Settings(system=NeotaxisConfig(), agent=AgentConfig())


def for_batch(settings: Settings, network: str, forgetting: bool) -> Settings:
    """``settings`` for one batch of a sweep: its network and forgetting setting."""
    return replace(settings, system=replace(settings.system, network=network, forgetting=forgetting))


@dataclass(frozen=True)
class Recording:
    """Everything recorded, frame by frame, from a batch of ``B`` robots over ``T`` frames.

    Attributes:
        time: ``(T, B)`` float64 robot timestamps.
        heading: ``(T, B)`` float64 true headings (radians).
        offsets: ``(T, B, L)`` float64 each light's direction from the true heading.
        position: ``(T, B, 2)`` float64 true positions (metres).
        lit: ``(T, B, L)`` bool, which lights shine.
        readings: ``(T, B, S)`` sensor readings.
        novelty: ``(T, B, S)`` novelty per sensor.
        turn: ``(T, B)`` float64, radians of a comparator-driven turn commanded at the frame (0: none).
        turn_done: ``(T, B)`` bool, a comparator-driven turn ended at the frame.
        mode: ``(T, B)`` long, the agent's mode.
        decision: ``(T, B)`` long, the sensor acted on (-1: none).
    """

    time: Tensor
    heading: Tensor
    offsets: Tensor
    position: Tensor
    lit: Tensor
    readings: Tensor
    novelty: Tensor
    turn: Tensor
    turn_done: Tensor
    mode: Tensor
    decision: Tensor


def progress(total: int, label: str) -> Callable[[int], None]:
    """A progress bar on stderr, silent when stderr is not a terminal; call it with the steps done."""
    if not sys.stderr.isatty():
        return lambda done: None
    width = 30

    def show(done: int) -> None:
        filled = width * done // max(total, 1)
        end = "\n" if done >= total else ""
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}{end}")
        sys.stderr.flush()

    return show


def _agent(config: Settings, robot: SimRobot, seeds: Sequence[int]) -> Agent | Onboard:
    """What drives the robots: the float system and agent, or for the chip's networks (``onboard-*``) the
    onboard firmware's system in its own arithmetic; either turns at the simulated robot's rate."""
    agent = replace(config.agent, turn_rate_dps=math.degrees(robot.turn_rate))
    if network(config.system.network).onboard is not None:
        return Onboard.for_robots(config.system, agent, seeds, sensor_bearings=robot.sensor_bearings)
    system = Neotaxis(robot.batch_size, robot.sensors, config.system, seeds=list(seeds))
    return Agent(system, robot.sensor_bearings, agent)


def simulate(
    scenario: Scenario | Sequence[Scenario],
    lights: Sequence[Sequence[LightSpec]],
    seeds: Sequence[int],
    config: Settings,
    duration: float,
    *,
    on_frame: Callable[[int], None] | None = None,
) -> Recording:
    """Run ``len(seeds)`` robots, robot ``b`` in a world holding ``lights[b]``, for ``duration`` seconds.

    ``scenario`` gives the worlds' ``[world]`` values: one scenario for all, or one per robot (the draws
    of a family in one batch, :func:`sims.scenario.make_world`). Lights placed relative to the robot
    are placed by the world at their switch-on.
    """
    scenarios = [scenario] * len(seeds) if isinstance(scenario, Scenario) else list(scenario)
    world = make_world(scenarios, lights, seeds)
    robot = SimRobot(world)
    agent = _agent(config, robot, seeds)
    frames = math.ceil(duration / world.sample_period)
    names = [f.name for f in fields(Recording)]
    record: dict[str, list[Tensor]] = {name: [] for name in names}
    try:
        for k in range(frames):
            frame = robot.read()
            step = agent.step(frame)
            robot.drive(step.wheels)
            values = {
                "time": frame.timestamp,
                "heading": world.true_heading.clone(),
                "offsets": world.light_angles(),
                "position": world.pose[:, :2].clone(),
                "lit": world.lit(),
                "readings": frame.readings,
                "novelty": step.novelty,
                "turn": step.turn,
                "turn_done": step.turn_done,
                "mode": step.mode,
                "decision": step.decision,
            }
            for name in names:
                record[name].append(values[name])
            if on_frame is not None:
                on_frame(k + 1)
    finally:
        robot.stop()
    return Recording(**{name: torch.stack(record[name]) for name in names})
